//! Crowds (`swath_sim::crowd`): a formation far from the others behaves exactly as alone, the
//! bytes do not depend on the thread count, rays and contacts cross formations, the body grid
//! finds what a scan of every body finds, and a bad crowd is refused with the field named.

mod common;

use std::path::Path;

use common::{Trace, builtin, from_text};
use proptest::prelude::*;
use swath_core::math::Vec2;
use swath_sim::bench::{w2_crowd, w2_formation};
use swath_sim::crowd::{Crowd, CrowdError};
use swath_sim::record::{CsvRecorder, RunOptions};
use swath_sim::scenario::Scenario;
use swath_sim::sensing::{BodyGrid, RayWorld};
use swath_sim::sim::{Observer, Simulation};

/// Every period of every robot of a crowd, and its events.
#[derive(Default)]
struct Log {
    trace: Trace,
    events: Vec<(f64, usize, String)>,
}

impl Observer for Log {
    fn on_step(&mut self, view: &swath_sim::sim::StepView<'_>) -> std::io::Result<()> {
        self.trace.on_step(view)
    }
    fn on_event(&mut self, t: f64, robot: usize, event: &str) -> std::io::Result<()> {
        self.events.push((t, robot, event.to_owned()));
        Ok(())
    }
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

/// Runs `crowd` on `threads` threads, keeping every period.
fn run_crowd(mut crowd: Crowd, threads: usize) -> (Crowd, Log) {
    let mut log = Log::default();
    pool(threads).install(|| {
        while !crowd.is_done() {
            crowd.step(&mut log).unwrap();
        }
    });
    (crowd, log)
}

/// Runs `scenario` alone, keeping every period.
fn run_alone(scenario: Scenario) -> (Simulation, Log) {
    let mut sim = Simulation::new(scenario).unwrap();
    let mut log = Log::default();
    while !sim.is_done() {
        sim.step(&mut log).unwrap();
    }
    (sim, log)
}

/// Asserts that formation `k` of a crowd (robots `offset + 1 ..`) went through exactly the
/// periods of `alone`: every pose, command and error, bit for bit, and the same metrics.
fn assert_same_as_alone(crowd: &Crowd, log: &Log, k: usize, offset: usize, alone: &(Simulation, Log)) {
    let (sim, solo) = alone;
    let n = sim.robots().len();
    assert_eq!(log.trace.robots.len(), solo.trace.robots.len());
    for (step, (all, mine)) in log.trace.robots.iter().zip(&solo.trace.robots).enumerate() {
        assert_eq!(&all[offset..offset + n], &mine[..], "formation {k}, step {step}: robots");
    }
    for (step, (all, mine)) in log.trace.errors.iter().zip(&solo.trace.errors).enumerate() {
        assert_eq!(&all[offset..offset + n], &mine[..], "formation {k}, step {step}: errors");
    }
    assert_eq!(crowd.metrics().formations[k], sim.metrics(), "formation {k}: metrics");
    assert_eq!(crowd.formation_robots(k).unwrap(), sim.robots());
}

/// The issue's crowd, 4 formations for 3 s: their nearest robots stay about 12.9 apart, beyond
/// the rings' range 12, so each must go exactly as alone, though every ray is tested against
/// the bodies of all formations near it.
#[test]
fn w2_formations_in_a_crowd_behave_exactly_as_alone() {
    let steps = 300;
    let (crowd, log) = run_crowd(w2_crowd(4, steps).unwrap(), 1);
    assert_eq!(crowd.robot_count(), 40);
    for k in 0..4 {
        assert_same_as_alone(&crowd, &log, k, 10 * k, &run_alone(w2_formation(k, steps).unwrap()));
    }
    assert_eq!(crowd.metrics().cross_formation_collisions, 0);
    // The nearest robots of two formations: beyond the rings' reach (12) all along.
    let nearest = log
        .trace
        .robots
        .iter()
        .flat_map(|rows| {
            (0..40).flat_map(move |i| {
                (i + 1..40)
                    .filter(move |j| i / 10 != j / 10)
                    .map(move |j| (rows[i].pose.position() - rows[j].pose.position()).norm())
            })
        })
        .fold(f64::INFINITY, f64::min);
    assert!(nearest > 12.5 && nearest < 13.5, "{nearest}");
}

/// A noisy formation (robotarium preset: dropout, outliers, 3 % noise on 7 rays that see robots)
/// with a scripted formation far away: formation 0 is numbered as alone, so it draws the same
/// numbers and goes exactly as alone. The same noisy scenario as formation 1 draws from its
/// world numbers (4, 5, 6): other noise, so another run.
#[test]
fn a_noisy_formation_draws_from_its_world_robot_numbers() {
    let short = ["duration=20", "metrics.settle_time=10"];
    let noisy = builtin("paper-convex-noisy", &short);
    let far = from_text(
        r#"
name = "far"
duration = 20.0
dt = 0.01
[wall]
shape = "ellipse"
center = [0.0, 15.0]
semi_axes = [20.0, 10.0]
[leader]
mode = "scripted"
start = [0.0, -1000.0, 0.0]
commands = [[0.0, 1.0, 0.0]]
[formation]
followers = 2
spacing = 2.0
"#,
    );
    assert_eq!(noisy.seed, far.seed);
    let alone = run_alone(noisy.clone());
    let (crowd, log) = run_crowd(Crowd::new(vec![noisy.clone(), far.clone()]).unwrap(), 2);
    assert_same_as_alone(&crowd, &log, 0, 0, &alone);

    let (crowd, log) = run_crowd(Crowd::new(vec![far, noisy]).unwrap(), 2);
    let last = log.trace.robots.last().unwrap();
    assert_ne!(&last[3..6], alone.0.robots(), "formation 1 drew formation 0's numbers");
    // Still a working formation: the leader keeps to its wall.
    let wall_err = crowd.metrics().formations[1].leader.wall_err.unwrap();
    assert!(wall_err.max < 0.5, "{wall_err:?}");
}

/// Formation `k` of two crossing at speed 1: `A` from (0, 0) heading +x, `B` from (12, y_b)
/// heading −x; two followers each on their right at spacing 2; ideal range-and-bearing sensing.
fn crossing(k: usize, y_b: f64) -> Scenario {
    crossing_at(k, 0.0, y_b, 12.0)
}

/// [`crossing`] with A's leader starting at `(0, y0)` (B's at `(12, y0 + y_b)`), for `duration` s.
fn crossing_at(k: usize, y0: f64, y_b: f64, duration: f64) -> Scenario {
    let (x, y, phi) = if k == 0 { (0.0, y0, 0.0) } else { (12.0, y0 + y_b, core::f64::consts::PI) };
    from_text(&format!(
        r#"
name = "crossing-{k}"
duration = {duration:?}
dt = 0.01
seed = 3
[leader]
mode = "scripted"
start = [{x:?}, {y:?}, {phi:?}]
commands = [[0.0, 1.0, 0.0]]
[formation]
followers = 2
spacing = 2.0
side = "right"
"#
    ))
}

/// Leaders 0.6 apart across their paths, bodies of radius 0.5: they overlap once, while the
/// centres are within 1 of each other; the followers pass ≥ 1.4 from anyone. Centres at
/// x = t + dt and 12 − (t + dt) after the move of period t are within 1 of each other
/// (distance √((12 − 2(t + dt))² + 0.36) < 1 ⇔ |12 − 2(t + dt)| < 0.8) from t + dt > 5.6:
/// the onset is reported at t ≈ 5.59, by robot 1 (A's leader) of robot 4 (B's leader).
#[test]
fn contacts_across_formations_are_counted_as_they_begin() {
    let crowd = Crowd::new(vec![crossing(0, 0.6), crossing(1, 0.6)]).unwrap();
    let (crowd, log) = run_crowd(crowd, 1);
    let m = crowd.metrics();
    assert_eq!(m.cross_formation_collisions, 1);
    assert_eq!(m.formations.iter().map(|f| f.robot_collisions).sum::<u64>(), 0);
    let contacts: Vec<_> = log.events.iter().filter(|e| e.2.starts_with("robot_collision")).collect();
    assert_eq!(contacts.len(), 1, "{contacts:?}");
    let (t, robot, event) = contacts[0];
    assert_eq!((*robot, event.as_str()), (1, "robot_collision:4"));
    assert!((t - 5.59).abs() < 0.015, "{t}");
}

/// Pairs of formations crossing as in [`crossing`], 40 apart in y, with the second leader's
/// offset across its path from a clear overlap (0.6) through grazing (0.999, 1.001: the bodies'
/// reach is 1) to a clear miss (1.5), and one pair of pairs that cross each other too: the
/// contacts across formations counted each period are those of a test of every pair of robots
/// of different formations in the snapshot (`|p − q| < r_p + r_q`, onsets only).
#[test]
fn contacts_across_formations_are_those_of_every_pair() {
    let offsets = [(0.0, 0.6), (40.0, 0.999), (80.0, 1.001), (120.0, 1.5), (160.0, 0.6), (161.0, 0.6)];
    let formations: Vec<Scenario> = offsets
        .iter()
        .flat_map(|&(y0, y_b)| [crossing_at(0, y0, y_b, 8.0), crossing_at(1, y0, y_b, 8.0)])
        .collect();
    let formation_of: Vec<usize> = (0..formations.len()).flat_map(|k| [k; 3]).collect();
    let mut crowd = Crowd::new(formations).unwrap();
    let mut log = Log::default();
    let mut before: Vec<(usize, usize)> = Vec::new();
    let mut onsets = 0;
    while !crowd.is_done() {
        crowd.step(&mut log).unwrap();
        let bodies = crowd.bodies();
        let mut now = Vec::new();
        for (i, &(p, r)) in bodies.iter().enumerate() {
            for (j, &(q, s)) in bodies.iter().enumerate().skip(i + 1) {
                if formation_of[i] != formation_of[j] && (p - q).norm() < r + s {
                    now.push((i, j));
                }
            }
        }
        onsets += now.iter().filter(|c| !before.contains(c)).count() as u64;
        before = now;
        assert_eq!(crowd.metrics().cross_formation_collisions, onsets, "t = {}", crowd.time());
    }
    // The clear overlaps (two pairs, and the pairs crossing each other) and the graze at 0.999.
    assert!(onsets >= 3, "{onsets}");
    let events = log.events.iter().filter(|e| e.2.starts_with("robot_collision")).count() as u64;
    assert_eq!(events, onsets);
}

/// A scripted pair on W2's wall (seed 0, as W2's formations) that drives down through
/// formation 0 of W2 (leader at (205, 0) heading +y, followers abreast at x = 207 … 223): its
/// leader from (x, 8) heading −y at speed 1 (x = 214: between A's robots at x = 213 and 215),
/// its follower on its right at x − 2.
fn intruder(x: f64, steps: u64) -> Scenario {
    let mut s = from_text(&format!(
        r#"
name = "intruder"
duration = {duration:?}
dt = 0.01
seed = 0
[leader]
mode = "scripted"
start = [{x:?}, 8.0, {phi:?}]
commands = [[0.0, 1.0, 0.0]]
[formation]
followers = 1
spacing = 2.0
side = "right"
"#,
        duration = steps as f64 * 0.01,
        phi = -core::f64::consts::FRAC_PI_2,
    ));
    s.wall = w2_formation(0, steps).unwrap().wall;
    s
}

/// Largest |Δd| of the followers `range` of a log, over the run.
fn max_d_err(log: &Log, range: std::ops::Range<usize>) -> f64 {
    log.trace
        .errors
        .iter()
        .flat_map(|e| e[range.clone()].iter().filter_map(|r| r.d_err))
        .fold(0.0, |m, d| m.max(d.abs()))
}

/// With rings that see robots, another formation's bodies passing through a formation's rings
/// change what its followers measure (the ring takes the nearest return in the half where it
/// looks for its predecessor as the predecessor): formation 0 of W2 goes otherwise than alone,
/// and its distance errors grow several times.
#[test]
fn rays_see_the_bodies_of_other_formations() {
    let steps = 800;
    let alone = run_alone(w2_formation(0, steps).unwrap());
    let crowd = Crowd::new(vec![w2_formation(0, steps).unwrap(), intruder(214.0, steps)]).unwrap();
    let (crowd, log) = run_crowd(crowd, 1);
    assert_ne!(&log.trace.robots.last().unwrap()[..10], alone.0.robots());
    let (crossed, quiet) = (max_d_err(&log, 1..10), max_d_err(&alone.1, 1..10));
    assert!(crossed > 5.0 * quiet && crossed > 0.05, "{crossed} vs {quiet}");
    let _ = crowd;
}

/// Records `crowd` on `threads` threads into `dir` (every step) and returns the files' bytes.
fn recorded(crowd: Crowd, threads: usize, dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut crowd = crowd;
    let mut recorder = CsvRecorder::create(dir, 1, RunOptions::default()).unwrap();
    pool(threads).install(|| {
        while !crowd.is_done() {
            crowd.step(&mut recorder).unwrap();
        }
    });
    recorder.finish().unwrap();
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap())
        })
        .collect();
    files.sort();
    let metrics = serde_json::to_vec(&crowd.metrics()).unwrap();
    files.push(("metrics".into(), metrics));
    files
}

/// The issue: the same bytes whatever the thread count, for a crowd whose formations see and
/// touch each other (W2's formation 0 crossed by the intruder, whose leader passes 0.6 from one
/// of its robots: bodies of radius 0.5 overlap) and for W2's.
#[test]
fn crowd_bytes_do_not_depend_on_the_thread_count() {
    let make = || {
        Crowd::new(vec![w2_formation(0, 500).unwrap(), intruder(213.6, 500), w2_formation(1, 500).unwrap()])
            .unwrap()
    };
    let dirs: Vec<_> = (0..4).map(|_| tempfile::tempdir().unwrap()).collect();
    let one = recorded(make(), 1, dirs[0].path());
    let two = recorded(make(), 2, dirs[1].path());
    assert_eq!(one, two);
    let events = &one.iter().find(|f| f.0 == "events.csv").unwrap().1;
    assert!(String::from_utf8_lossy(events).contains("robot_collision"), "the crowd has contacts");
    let one = recorded(w2_crowd(3, 100).unwrap(), 1, dirs[2].path());
    let two = recorded(w2_crowd(3, 100).unwrap(), 2, dirs[3].path());
    assert_eq!(one, two);
    let trajectory = &one.iter().find(|f| f.0 == "trajectory.csv").unwrap().1;
    // A header and one row per robot per step: 30 robots × 100 steps.
    assert_eq!(trajectory.iter().filter(|&&b| b == b'\n').count(), 1 + 30 * 100);
}

#[test]
fn bad_crowds_are_refused_with_the_field_named() {
    assert!(matches!(Crowd::new(Vec::new()), Err(CrowdError::NoFormations)));
    let a = crossing(0, 0.6);
    let mut b = crossing(1, 0.6);
    b.dt = 0.02;
    let e = Crowd::new(vec![a.clone(), b]).err().unwrap();
    assert_eq!(
        e.to_string(),
        "formations[1].dt = 0.02: must equal formations[0].dt = 0.01 (a crowd shares it)"
    );
    let mut b = crossing(1, 0.6);
    b.seed = 9;
    let e = Crowd::new(vec![a.clone(), b]).err().unwrap();
    assert!(e.to_string().starts_with("formations[1].seed = 9: must equal formations[0].seed = 3"), "{e}");
    let e = Crowd::new(vec![a, w2_formation(0, 1200).unwrap()]).err().unwrap();
    assert!(
        e.to_string().starts_with("formations[1].wall = a wall: must equal formations[0].wall = no wall"),
        "{e}"
    );
    let field = builtin("field-ellipse", &[]);
    let e = Crowd::new(vec![field]).err().unwrap();
    assert_eq!(e.to_string(), "formations[0].mission: a crowd does not run coverage missions");
}

/// Bodies: up to 60 discs in a 40 × 40 box (some on top of each other), radii in [0.05, 1].
fn bodies() -> impl Strategy<Value = Vec<(Vec2, f64)>> {
    prop::collection::vec(((-20.0..20.0f64), (-20.0..20.0f64), (0.05..1.0f64)), 0..60).prop_map(|v| {
        let mut b: Vec<(Vec2, f64)> = v.into_iter().map(|(x, y, r)| (Vec2::new(x, y), r)).collect();
        if let Some(&first) = b.first() {
            b.push(first); // a duplicate centre
        }
        b
    })
}

proptest! {
    /// The grid visits every body whose disc comes within `reach` of the centre, each once, and
    /// none farther than a hair beyond (whatever the cell size, down to cells so small the grid
    /// must enlarge them, and for centres outside the bodies' box).
    #[test]
    fn grid_finds_what_a_scan_finds(
        bodies in bodies(),
        cx in -30.0..30.0f64, cy in -30.0..30.0f64,
        reach in 0.0..15.0f64,
        cell in prop::sample::select(vec![1e-6, 0.3, 2.0, 12.0, 1e3]),
    ) {
        let mut grid = BodyGrid::new();
        grid.rebuild(&bodies, cell);
        let centre = Vec2::new(cx, cy);
        let mut seen = Vec::new();
        grid.for_each_near(&bodies, centre, reach, |i| seen.push(i));
        let mut sorted = seen.clone();
        sorted.sort_unstable();
        sorted.dedup();
        prop_assert_eq!(sorted.len(), seen.len(), "a body visited twice");
        for (i, &(c, r)) in bodies.iter().enumerate() {
            let d = (c - centre).norm();
            if d <= reach + r - 1e-9 {
                prop_assert!(sorted.binary_search(&i).is_ok(), "missed body {} at {}", i, d);
            }
            if d > reach + r + 1e-6 {
                prop_assert!(sorted.binary_search(&i).is_err(), "body {} at {} is too far", i, d);
            }
        }
        prop_assert!(grid.cell_size() >= cell);
    }

    /// A ray cast against the bodies the grid gives for its origin and range returns the same
    /// distance, bit for bit, as against every body.
    #[test]
    fn rays_through_the_grid_equal_rays_against_every_body(
        bodies in bodies(),
        ox in -25.0..25.0f64, oy in -25.0..25.0f64,
        angle in -4.0..4.0f64,
        range in 0.1..20.0f64,
    ) {
        let mut grid = BodyGrid::new();
        grid.rebuild(&bodies, range);
        let origin = Vec2::new(ox, oy);
        let mut near = Vec::new();
        grid.for_each_near(&bodies, origin, range, |i| near.push(bodies[i]));
        let all = RayWorld { wall: None, bodies: &bodies, skip: None };
        let local = RayWorld { wall: None, bodies: &near, skip: None };
        let (a, b) = (all.cast(origin, angle, range, true), local.cast(origin, angle, range, true));
        prop_assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
    }
}

#[test]
fn an_empty_grid_finds_nothing_and_spread_bodies_keep_the_grid_small() {
    let mut grid = BodyGrid::new();
    grid.rebuild(&[], 1.0);
    let mut found = 0;
    grid.for_each_near(&[], Vec2::ZERO, 10.0, |_| found += 1);
    assert_eq!(found, 0);
    // Two bodies 2e9 apart with cells of 1: 4e18 cells would be needed; the grid doubles its
    // cells until at most 4 per body (8) cover the box, so the cell is at least 2e9 / 2.
    let far = [(Vec2::new(-1e9, -1e9), 0.5), (Vec2::new(1e9, 1e9), 0.5)];
    grid.rebuild(&far, 1.0);
    assert!(grid.cell_size() >= 1e9, "{}", grid.cell_size());
    let mut seen = Vec::new();
    grid.for_each_near(&far, Vec2::new(1e9, 1e9 - 3.0), 3.0, |i| seen.push(i));
    assert_eq!(seen, [1]);
}
