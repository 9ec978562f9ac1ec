//! criterion benches of the inner loop: `cargo bench -p swath-sim` (not run by `cargo test`).
//!
//! - `w1_paper_convex_1000_steps`: W1 shortened to 10 s (3 robots × 1 000 steps), building
//!   the simulation outside the clock.
//! - `paper_convex_one_step`: one control period of paper-convex (leader's three ray casts,
//!   servo, two followers, ground truth, moves), mid-run.
//! - `w3_chain_one_step`: one period of a W3 chain (scripted leader and 9 followers, no rays).
//! - `w2_crowd_one_step/1_thread`, `…/2_threads`: one period of W2's crowd (100 formations of
//!   10 robots, 8 rays each seeing the wall and every robot, one 1 200-segment wall), stepped
//!   inside the pool as a run steps it.
//! - `body_index/*`: which bodies each of W2's 1 000 robots can reach with its ring (range 12),
//!   from W2's crowd after 1 s: a scan of every body (`brute_force`) against a [`BodyGrid`]
//!   rebuilt and queried with cells of half, one and two ring reaches (the crowd uses one).
//! - `follower_law`: the follower law of paper eq. (9) alone.
//! - `leader_fit_300_points`: W1's wall fit (`fit_quadratic_trimmed`, gate 0.2) over 300 points
//!   of the paper's ellipse in a frame beside it, as the leader refits every fifth period.
//! - `ellipse_distance`: the exact distance to the paper's ellipse (Eberly's method, its root by
//!   bracketed Newton) from points near the leader's offset path, W1's ground truth every period.
//! - `w2_wall_rays/*`: the 8 rays of each of W2's 1 000 rings (range 12, from W2's crowd after
//!   1 s) against its wall: a BVH cast per ray (`cast_ray`), and the ring's patch
//!   (`near`: the segment grid's query, then each ray among those segments), same bits. Each
//!   ring keeps its own scratch, as in the crowd, so `near` reuses its kept segments (the
//!   robots stand still here: every query after the first is a reuse).

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use swath_core::fit::fit_quadratic_trimmed;
use swath_core::follower::{FollowerGains, FollowerLaw, PredecessorMessage, RelativeMeasurement, Side};
use swath_core::math::Vec2;
use swath_sim::bench::{paper_convex, w2_crowd, w3_chain};
use swath_sim::crowd::Crowd;
use swath_sim::scenario::Scenario;
use swath_sim::sensing::BodyGrid;
use swath_sim::sim::Simulation;
use swath_sim::wall::{Wall, WallShape};

/// A simulation of `scenario` advanced by `warm_up` steps (past the start-up transient).
fn started(scenario: Scenario, warm_up: u64) -> Simulation {
    let mut sim = Simulation::new(scenario).expect("benchmark scenario starts");
    for _ in 0..warm_up {
        sim.step(&mut ()).expect("benchmark step");
    }
    sim
}

/// Benches one step of the simulations `make` builds, starting a fresh one when a run ends.
fn one_step(c: &mut Criterion, name: &str, make: impl Fn() -> Simulation) {
    let mut sim = make();
    c.bench_function(name, |b| {
        b.iter(|| {
            if sim.is_done() {
                sim = make();
            }
            sim.step(&mut ()).expect("benchmark step");
        })
    });
}

/// A crowd advanced by `warm_up` steps.
fn started_crowd(mut crowd: Crowd, warm_up: u64) -> Crowd {
    for _ in 0..warm_up {
        crowd.step(&mut ()).expect("benchmark step");
    }
    crowd
}

/// The bodies within `reach` of each robot, for every robot of W2's crowd after 1 s: by
/// scanning every body, and through a grid (rebuilt inside the clock) of each cell size.
fn body_index(c: &mut Criterion) {
    let crowd = started_crowd(w2_crowd(100, 1_000).expect("W2 crowd builds"), 100);
    let bodies: Vec<(Vec2, f64)> = crowd.bodies().to_vec();
    let reach = 12.0;
    let mut group = c.benchmark_group("body_index");
    group.bench_function("brute_force", |b| {
        b.iter(|| {
            let mut found = 0usize;
            for &(p, _) in &bodies {
                for &(q, r) in &bodies {
                    let d = q - p;
                    found += usize::from(d.dot(d) <= (reach + r) * (reach + r));
                }
            }
            black_box(found)
        })
    });
    for (name, cell) in
        [("grid_half_reach", 0.5 * reach), ("grid_reach", reach), ("grid_twice_reach", 2.0 * reach)]
    {
        let mut grid = BodyGrid::new();
        group.bench_function(name, |b| {
            b.iter(|| {
                grid.rebuild(&bodies, cell);
                let mut found = 0usize;
                for &(p, _) in &bodies {
                    grid.for_each_near(&bodies, p, reach, |_| found += 1);
                }
                black_box(found)
            })
        });
    }
    group.finish();
}

fn benches(c: &mut Criterion) {
    c.bench_function("w1_paper_convex_1000_steps", |b| {
        b.iter_batched(
            || Simulation::new(paper_convex(1_000).expect("paper-convex loads")).expect("starts"),
            |sim| sim.run(&mut ()).expect("runs"),
            BatchSize::SmallInput,
        )
    });
    // Long runs, so that a fresh simulation (and its transient) is rarely needed.
    one_step(c, "paper_convex_one_step", || started(paper_convex(1_000_000).expect("loads"), 3_000));
    one_step(c, "w3_chain_one_step", || started(w3_chain(1, 1_000_000).expect("loads"), 100));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
        let name = format!("w2_crowd_one_step/{threads}_thread{}", if threads == 1 { "" } else { "s" });
        let make = || started_crowd(w2_crowd(100, 1_000_000).expect("W2 crowd builds"), 100);
        let mut crowd = make();
        // Timed inside the pool, as a run steps its crowd: an `install` a period would also
        // time handing each period to the pool and back.
        c.bench_function(&name, |b| {
            b.iter_custom(|periods| {
                pool.install(|| {
                    let start = Instant::now();
                    for _ in 0..periods {
                        if crowd.is_done() {
                            crowd = make();
                        }
                        crowd.step(&mut ()).expect("benchmark step");
                    }
                    start.elapsed()
                })
            })
        });
    }
    body_index(c);

    let law =
        FollowerLaw { spacing: 4.0, side: Side::Right, gains: FollowerGains { a: 2.0, b: 1.0, c: 2.0 } };
    let m = RelativeMeasurement { range: 4.1, bearing: 1.5 };
    let msg = PredecessorMessage { v: 1.2, omega: 0.1, alpha: 1.6 };
    c.bench_function("follower_law", |b| b.iter(|| black_box(&law).command(black_box(m), black_box(msg))));

    // 300 points, 0.004 rad apart, of x = 20 sin(t), y = 10 (1 − cos t) + 5 round its lowest point.
    let window: Vec<Vec2> = (0..300)
        .map(|i| -0.6 + 0.004 * i as f64)
        .map(|t: f64| Vec2::new(20.0 * t.sin(), 5.0 + 10.0 * (1.0 - t.cos())))
        .collect();
    let mut scratch = Vec::new();
    c.bench_function("leader_fit_300_points", |b| {
        b.iter(|| fit_quadratic_trimmed(black_box(&window), 0.2, &mut scratch).expect("fit"))
    });
    let wall =
        Wall::new(&WallShape::Ellipse { center: Vec2::new(0.0, 15.0), semi_axes: Vec2::new(20.0, 10.0) })
            .expect("paper ellipse");
    // 10 007 points 4.5 to 5.5 outside the ellipse (along its normal at parameter t), all the
    // way round: enough distinct points that the branch predictor cannot learn the root finder's
    // turns, which W1 never repeats.
    let path: Vec<Vec2> = (0..10_007)
        .map(|k| (std::f64::consts::TAU * k as f64 / 10_007.0, 4.5 + (k * 7_919 % 10_007) as f64 / 10_007.0))
        .map(|(t, d): (f64, f64)| {
            let n = Vec2::new(t.cos() / 20.0, t.sin() / 10.0);
            Vec2::new(20.0 * t.cos(), 15.0 + 10.0 * t.sin()) + n * (d / n.norm())
        })
        .collect();
    c.bench_function("ellipse_distance", |b| {
        let mut k = 0;
        b.iter(|| {
            k = (k + 1) % path.len();
            wall.distance(black_box(path[k]))
        })
    });
}

criterion_group! {
    name = step;
    // Short: these are guides for the optimisation work, not publication figures.
    config = Criterion::default().warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
    targets = benches, w2_wall_rays
}
criterion_main!(step);

/// The 8 rays (range 12) of every robot of W2's crowd after 1 s against W2's wall, cast one by
/// one through the BVH and through the ring's patch of nearby segments (`Wall::near`).
fn w2_wall_rays(c: &mut Criterion) {
    use swath_sim::wall::NearScratch;
    let crowd = started_crowd(w2_crowd(100, 1_000).expect("W2 crowd builds"), 100);
    let wall = crowd.wall().expect("W2 has a wall").clone();
    let poses: Vec<_> = (0..crowd.formation_count())
        .flat_map(|k| crowd.formation_robots(k).unwrap_or(&[]).to_vec())
        .map(|r| r.pose)
        .collect();
    let angles: Vec<f64> = (0..8).map(|j| f64::from(j - 3) * core::f64::consts::FRAC_PI_4).collect();
    let mut group = c.benchmark_group("w2_wall_rays");
    group.bench_function("cast_ray", |b| {
        b.iter(|| {
            let mut hits = 0usize;
            for p in &poses {
                for a in &angles {
                    hits += usize::from(wall.cast_ray(p.position(), p.phi + a, 12.0).is_some());
                }
            }
            black_box(hits)
        })
    });
    // One scratch per robot, as each ring keeps its own: its kept segments serve its next query.
    let mut scratches = vec![NearScratch::default(); poses.len()];
    group.bench_function("near", |b| {
        b.iter(|| {
            let mut hits = 0usize;
            for (p, scratch) in poses.iter().zip(&mut scratches) {
                let near = wall.near(p.position(), 12.0, scratch);
                for a in &angles {
                    let dir = Vec2::from_angle(p.phi + a);
                    hits += usize::from(near.cast_ray_toward(p.position(), dir, 12.0).is_some());
                }
            }
            black_box(hits)
        })
    });
    group.finish();
}
