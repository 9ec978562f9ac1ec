//! Coverage metrics against exact areas, and the field missions' numbers (docs/coverage.md).

use swath_core::math::Vec2;
use swath_sim::coverage::{Coverage, CoverageSpec};
use swath_sim::metrics::Metrics;
use swath_sim::scenario::{Scenario, load};
use swath_sim::sim::Simulation;

fn run(scenario: Scenario) -> Metrics {
    Simulation::new(scenario).expect("scenario").run(&mut ()).expect("run")
}

/// A scripted robot driving straight at 1 for 20 s with a 2-wide tool sweeps exactly 20 × 2 = 40
/// (plus the tool's own zero-length ends); the raster may differ by half a cell (0.05) along the
/// perimeter (44), i.e. by 2.2, and nothing is covered twice.
#[test]
fn straight_run_through_the_simulator_covers_the_exact_area() {
    let text = r#"
name = "straight"
duration = 20.0
dt = 0.01
[leader]
mode = "scripted"
start = [0.3, 0.7, 0.0]
commands = [[0.0, 1.0, 0.0]]
[formation]
followers = 0
spacing = 1.0
[coverage]
tool_width = 2.0
cell = 0.1
"#;
    let m = run(Scenario::from_toml_str(text).expect("valid"));
    let c = m.coverage.expect("coverage is on by default");
    assert!((c.covered_area - 40.0).abs() <= 44.0 * 0.05, "{}", c.covered_area);
    assert_eq!(c.overlap_area, 0.0);
    assert!((c.total_path_length - 20.0).abs() < 1e-9);
    assert!((c.swath_width - 2.0).abs() <= 0.11, "{}", c.swath_width);
    assert_eq!(c.ideal_swath_width, 2.0);
    assert_eq!(c.time, 20.0);
}

/// Two robots side by side, L = 3 apart with 4-wide tools, 30 long: they cover 30 × 7 = 210
/// and overlap on a band 1 wide, 30; the ideal swath is (n − 1)·L + w = 7.
#[test]
fn formation_overlap_of_wide_tools_is_the_band_they_share() {
    let text = r#"
name = "pair"
duration = 30.0
dt = 0.01
[leader]
mode = "scripted"
start = [0.0, 0.0, 0.0]
commands = [[0.0, 1.0, 0.0]]
[formation]
followers = 1
spacing = 3.0
[coverage]
tool_width = 4.0
cell = 0.1
"#;
    let c = run(Scenario::from_toml_str(text).expect("valid")).coverage.expect("coverage");
    // Perimeters: union 74, shared band 62; half a cell each.
    assert!((c.covered_area - 210.0).abs() <= 74.0 * 0.05, "{}", c.covered_area);
    assert!((c.overlap_area - 30.0).abs() <= 62.0 * 0.05, "{}", c.overlap_area);
    assert_eq!(c.ideal_swath_width, 7.0);
}

/// A field of 10⁶ cells (200 × 200 at 0.2) takes 245 tiles of 4096 one-byte cells: 1 003 520
/// bytes, the figure the module docs state.
#[test]
fn a_field_of_a_million_cells_takes_about_a_megabyte() {
    let square =
        vec![Vec2::new(0.0, 0.0), Vec2::new(200.0, 0.0), Vec2::new(200.0, 200.0), Vec2::new(0.0, 200.0)];
    let c = Coverage::new(CoverageSpec { tool_width: 4.0, cell: 0.2, region: vec![square] }, 3);
    let m = c.finish(0.0, 0.0, 12.0);
    assert!((m.region_area.unwrap() - 40_000.0).abs() < 1e-6);
    // 1000 cells a side from the origin: 15.6 tiles, so 16 × 16 = 256 allocated here (245 when
    // the field is aligned to tiles).
    assert!(c.cell_bytes() <= 256 * 4096, "{}", c.cell_bytes());
}

/// field-ellipse (semi-axes 40 × 25, three robots, L = 4, tool 4): one lap then two passes
/// cover at least 95 % of the field with under 15 % overlap (measured: 97.7 % and 9.2 %).
#[test]
fn field_ellipse_covers_95_percent_with_under_15_percent_overlap() {
    let (scenario, _) = load("field-ellipse", &[], None).expect("built-in");
    let m = run(scenario);
    let c = m.coverage.expect("coverage");
    let covered = c.covered_fraction.expect("the field is the region");
    assert!(covered >= 0.95, "covered {covered}");
    assert!(c.overlap_fraction < 0.15, "overlap {}", c.overlap_fraction);
    let segments: Vec<&str> = c.progress.iter().map(|s| s.segment.as_str()).collect();
    assert_eq!(segments, ["lap 1", "pass 1", "pass 2", "done", "end"]);
    // One lap alone covers the boundary band: ~65 %, with almost no overlap.
    let lap = &c.progress[0];
    assert!(lap.covered_fraction.unwrap() > 0.6 && lap.overlap_fraction < 0.01, "{lap:?}");
    assert_eq!(m.wall_collisions, 0);
    assert_eq!(m.robot_collisions, 0);
}

/// The same with the Robotarium's noise model (3 % range noise, dropouts, outliers, encoder
/// ticks for the odometry of the leader and of R_n), its range kept at 12: measured 97.2 %, 9.3 %.
#[test]
fn field_ellipse_with_robotarium_sensing() {
    let (scenario, _) =
        load("field-ellipse", &["sensing.preset=\"robotarium\"".into()], None).expect("built-in");
    let c = run(scenario).coverage.expect("coverage");
    assert!(c.covered_fraction.unwrap() >= 0.95, "{:?}", c.covered_fraction);
    assert!(c.overlap_fraction < 0.15, "{}", c.overlap_fraction);
}

/// Counts the leader's events by name.
#[derive(Default)]
struct Events(Vec<(f64, String)>);

impl swath_sim::sim::Observer for Events {
    fn on_event(&mut self, t: f64, robot: usize, event: &str) -> std::io::Result<()> {
        if robot == 1 {
            self.0.push((t, event.to_owned()));
        }
        Ok(())
    }
}

impl Events {
    fn count(&self, name: &str) -> usize {
        self.0.iter().filter(|(_, e)| e == name).count()
    }
}

/// Regression (corner-loop): field-ellipse, two robots, robotarium. Pass 2's virtual wall (R_n's
/// pass-1 track shifted by L) has a spurious segment 1.1 ahead of the leader where it starts
/// (482.6 s), closer than d_w = 4: a concave corner. Each missing or outlying front reading
/// (3.5 % dropouts, 1.4 % outliers) let the corner resume and the next period enter it again
/// with its turn count reset, so the full turn that stalls never came: 219 corners there (239 in
/// the run), the leader turning on the spot until 600 s, the mission never done (97.2 %).
/// Re-entries in place now share one turn: it stalls after a full turn (measured at 511.3 s, 80
/// corners in the run, 60 of them there), and a stalled servo ends the pass, whose few metres
/// end the mission.
#[test]
fn corner_loop_at_a_pass_start_stalls_and_the_mission_ends() {
    let set = ["formation.followers=1".to_string(), "sensing.preset=\"robotarium\"".to_string()];
    let (scenario, _) = load("field-ellipse", &set, None).expect("built-in");
    let mut events = Events::default();
    let m = Simulation::new(scenario).expect("scenario").run(&mut events).expect("run");
    let c = m.coverage.expect("coverage");
    let done = c.progress.iter().find(|s| s.segment == "done").expect("the mission ends");
    // One full turn in place at ω = v_0/d_w = 0.25 rad/s is 25 s of turning.
    assert!(done.t < 540.0, "done at {} s", done.t);
    assert_eq!(segments(&c, "pass "), 2, "{:?}", c.progress);
    assert_eq!(events.count("stalled"), 1);
    // 239 in the run before, 80 now (20 of them before pass 2, which the change leaves alone).
    assert!(events.count("corner") <= 100, "{} corners", events.count("corner"));
    assert!(c.covered_fraction.unwrap() >= 0.97, "{:?}", c.covered_fraction);
    assert_eq!((m.wall_collisions, m.robot_collisions), (0, 0));
}

/// Laps the fold test allows on a field whose smallest radius of curvature is `rho`: lap k's
/// inner track (`R_n`'s) lies `o_k = d_w + (n − 1)·L + (k − 1)·(n·L − overlap)` inside the
/// boundary, and another lap is made while `o_{k+1}` stays under `rho` (lap 1 always).
fn laps_by_fold_arithmetic(n: u32, d_w: f64, l: f64, overlap: f64, rho: f64) -> u32 {
    let mut laps = 1;
    let mut offset = d_w + f64::from(n - 1) * l;
    while offset + f64::from(n) * l - overlap < rho {
        offset += f64::from(n) * l - overlap;
        laps += 1;
    }
    laps
}

fn segments(c: &swath_sim::coverage::CoverageMetrics, prefix: &str) -> usize {
    c.progress.iter().filter(|s| s.segment.starts_with(prefix)).count()
}

/// field-ellipse with two to five robots (`formation.followers` 1 to 4): the laps are as many as
/// the fold test allows against b²/a = 25²/40 = 15.6 (d_w = 2, L = 4: n = 2 gives inner tracks
/// at 6 and 14, then 22 would fold: two laps; n = 3, 4, 5 put lap 2's at 22, 30, 38: one lap),
/// and every n covers at least 95 %. Measured (docs/coverage.md): 96.6 / 13.2 %, 97.7 / 9.2 %,
/// 97.9 / 14.4 %, 98.0 / 30.4 % (five robots: a swath of 20 on a core 14 wide, so pass 1 sweeps
/// the lap's band again).
#[test]
fn field_ellipse_with_two_to_five_robots() {
    let rho = 25.0_f64 * 25.0 / 40.0;
    for n in 2..=5_u32 {
        let (scenario, _) =
            load("field-ellipse", &[format!("formation.followers={}", n - 1)], None).expect("built-in");
        let m = run(scenario);
        let c = m.coverage.expect("coverage");
        let laps = segments(&c, "lap ");
        assert_eq!(laps as u32, laps_by_fold_arithmetic(n, 2.0, 4.0, 0.0, rho), "n = {n}: {:?}", c.progress);
        assert!(segments(&c, "pass ") >= 1, "n = {n}: {:?}", c.progress);
        assert_eq!(segments(&c, "done"), 1, "n = {n}: the mission ends");
        let covered = c.covered_fraction.expect("region");
        assert!(covered >= 0.95, "n = {n}: covered {covered}");
        let most_overlap = if n == 5 { 0.35 } else { 0.15 };
        assert!(c.overlap_fraction < most_overlap, "n = {n}: overlap {}", c.overlap_fraction);
        assert_eq!((m.wall_collisions, m.robot_collisions), (0, 0), "n = {n}");
    }
    assert_eq!(laps_by_fold_arithmetic(2, 2.0, 4.0, 0.0, rho), 2);
}

/// Six and seven robots on field-ellipse: lap 1 puts R_n's track 22 and 26 in from a boundary
/// 50 across at its narrowest, so the core left is at most 6 and 0 across, less than the inner
/// tool's half on each side plus one tool (4 + 4): the mission ends with the lap (the turn into
/// such a core used to run the leader into the boundary, 16 times with six robots).
#[test]
fn a_formation_too_wide_for_a_pass_ends_after_its_lap() {
    for followers in [5, 6] {
        let (scenario, _) =
            load("field-ellipse", &[format!("formation.followers={followers}")], None).expect("built-in");
        let m = run(scenario);
        let c = m.coverage.expect("coverage");
        let names: Vec<&str> = c.progress.iter().map(|s| s.segment.as_str()).collect();
        assert_eq!(names[..2], ["lap 1", "done"], "{followers} followers: {:?}", c.progress);
        assert!(c.covered_fraction.expect("region") >= 0.99, "{followers} followers");
        assert_eq!((m.wall_collisions, m.robot_collisions), (0, 0), "{followers} followers");
    }
}

/// Laps the width test allows on a field whose narrowest part is `width` across (between two
/// parallel sides): lap k's inner track lies `o_k` in from both sides (as in
/// [`laps_by_fold_arithmetic`]), so the core is `width − 2·o_k` across, and another lap is made
/// while twice its inward step `n·L − overlap` fits in that.
fn laps_by_width_arithmetic(n: u32, d_w: f64, l: f64, overlap: f64, width: f64) -> u32 {
    let step = f64::from(n) * l - overlap;
    let mut laps = 1;
    let mut offset = d_w + f64::from(n - 1) * l;
    while 2.0 * step < width - 2.0 * offset {
        offset += step;
        laps += 1;
    }
    laps
}

/// field-polygon with two to five robots (`mission.fold_test = "width"`: its corners have radius
/// 0). Its wing is 30 across: two robots' inner tracks at 6 then 14 leave a core 18 then 2
/// across, against the 16 a next lap needs: two laps; three to five robots leave 10, 2 and −6
/// after lap 1: one lap. Measured (docs/coverage.md): 92.9 / 20.0 %, 93.1 / 24.0 %,
/// 98.3 / 34.2 %, 99.0 / 53.6 % (four and five robots touch the boundary in the corners).
/// Two robots leave a core at the sliver limit, a knife-edge that builds rounding differently
/// have tipped either way (93.9, 94.8, 94.4 and 92.9 % so far: docs/coverage.md).
#[test]
fn field_polygon_with_two_to_five_robots() {
    let least = [0.92, 0.92, 0.97, 0.97];
    let most_overlap = [0.21, 0.26, 0.37, 0.56];
    for n in 2..=5_u32 {
        let (scenario, _) =
            load("field-polygon", &[format!("formation.followers={}", n - 1)], None).expect("built-in");
        let m = run(scenario);
        let c = m.coverage.expect("coverage");
        let laps = segments(&c, "lap ") as u32;
        assert_eq!(laps, laps_by_width_arithmetic(n, 2.0, 4.0, 0.0, 30.0), "n = {n}: {:?}", c.progress);
        assert_eq!(segments(&c, "done"), 1, "n = {n}: the mission ends");
        let k = (n - 2) as usize;
        let covered = c.covered_fraction.expect("region");
        assert!(covered >= least[k], "n = {n}: covered {covered}");
        assert!(c.overlap_fraction < most_overlap[k], "n = {n}: overlap {}", c.overlap_fraction);
    }
    assert_eq!(laps_by_width_arithmetic(2, 2.0, 4.0, 0.0, 30.0), 2);
}

/// Regression (issue 8): the step into a next lap was a fixed quarter turn, which on a curved
/// field ends outside the last lap's inner track (forward along the tangent is outward of the
/// curve); the leader then servoed the track from outside and pushed the formation against the
/// boundary. A circle of radius 30 with three robots: inner tracks at 10 and 22, then 34 would
/// fold, so two laps; lap 2 covers the next band (64 % → 96 %, measured), without collisions.
#[test]
fn issue_8_next_lap_steps_in_inside_the_track_on_a_circle() {
    let circle = [
        "wall={shape=\"circle\", center=[0.0, 0.0], radius=30.0}".to_string(),
        "leader.start=[-28.0, 0.0, -1.5707963267948966]".to_string(),
    ];
    let (scenario, _) = load("field-ellipse", &circle, None).expect("valid");
    let m = run(scenario);
    let c = m.coverage.expect("coverage");
    assert_eq!(segments(&c, "lap ") as u32, laps_by_fold_arithmetic(3, 2.0, 4.0, 0.0, 30.0));
    assert_eq!(segments(&c, "lap "), 2, "{:?}", c.progress);
    let lap2 = &c.progress[1];
    assert_eq!(lap2.segment, "lap 2");
    assert!(lap2.covered_fraction.unwrap() > 0.95 && lap2.overlap_fraction < 0.13, "{lap2:?}");
    assert_eq!((m.wall_collisions, m.robot_collisions), (0, 0));
}

/// Regression (issue 8): a later lap ended only back at the point where the step in handed over
/// to the servo, a full turn later — a point off the lap's path, so the leader went round twice.
/// It now starts once the leader has settled on the track: field-ellipse with two robots goes
/// round its 30 × 15 second lap (~150 long at speed 1) once, in under 200 s (300 before).
#[test]
fn issue_8_later_lap_goes_round_once() {
    let (scenario, _) = load("field-ellipse", &["formation.followers=1".into()], None).expect("built-in");
    let c = run(scenario).coverage.expect("coverage");
    let (lap1, lap2) = (&c.progress[0], &c.progress[1]);
    assert_eq!((lap1.segment.as_str(), lap2.segment.as_str()), ("lap 1", "lap 2"));
    assert!(lap2.t - lap1.t < 200.0, "lap 2 took {} s", lap2.t - lap1.t);
    assert!(lap2.overlap_fraction < 0.1, "{lap2:?}");
}

/// Regression (issue 8): after a far pass the U-turn (away from the followers) was followed by
/// another far pass instead of a near one, so from pass 3 on the leader servoed the wrong track
/// (field-ellipse, two robots, one lap: 97.6 % covered but 32.7 % overlap, never done). Now the
/// passes alternate and the mission ends: measured 97.3 % and 7.7 % after four passes.
#[test]
fn issue_8_passes_alternate_after_a_far_u_turn() {
    let set = ["formation.followers=1".to_string(), "mission.max_laps=1".to_string()];
    let (scenario, _) = load("field-ellipse", &set, None).expect("built-in");
    let c = run(scenario).coverage.expect("coverage");
    assert!(segments(&c, "pass ") >= 4, "{:?}", c.progress);
    assert_eq!(segments(&c, "done"), 1, "{:?}", c.progress);
    assert!(c.covered_fraction.unwrap() >= 0.95, "{:?}", c.covered_fraction);
    assert!(c.overlap_fraction < 0.10, "{}", c.overlap_fraction);
}

/// field-polygon (L-shaped, 3075): the lap turns on the spot in the concave corners and
/// backtracks round the convex one (lap 1: 75 % covered, 20 % overlap), and one pass along the
/// core's long bottom part is all the depth check allows; the core's upper-left block stays
/// missed (measured: 93.1 % covered, 24.0 % overlap; docs/coverage.md says why).
#[test]
fn field_polygon_numbers() {
    let (scenario, _) = load("field-polygon", &[], None).expect("built-in");
    let m = run(scenario);
    let c = m.coverage.expect("coverage");
    assert!((c.region_area.unwrap() - 3075.0).abs() <= 250.0 * 0.1, "{:?}", c.region_area);
    assert!(c.covered_fraction.unwrap() > 0.92, "{:?}", c.covered_fraction);
    assert!(c.overlap_fraction < 0.26, "{}", c.overlap_fraction);
    let segments: Vec<&str> = c.progress.iter().map(|s| s.segment.as_str()).collect();
    assert_eq!(segments, ["lap 1", "pass 1", "done", "end"]);
    assert_eq!((m.wall_collisions, m.robot_collisions), (0, 0));
}
