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

/// field-polygon (L-shaped, 3075): the lap turns on the spot in the concave corners and
/// backtracks round the convex one, and one pass along the bottom is all the depth check allows
/// (measured: 88.2 % covered, 25.2 % overlap; docs/coverage.md says why).
#[test]
fn field_polygon_numbers() {
    let (scenario, _) = load("field-polygon", &[], None).expect("built-in");
    let m = run(scenario);
    let c = m.coverage.expect("coverage");
    assert!((c.region_area.unwrap() - 3075.0).abs() <= 250.0 * 0.1, "{:?}", c.region_area);
    assert!(c.covered_fraction.unwrap() > 0.85, "{:?}", c.covered_fraction);
    assert!(c.overlap_fraction < 0.3, "{}", c.overlap_fraction);
    let segments: Vec<&str> = c.progress.iter().map(|s| s.segment.as_str()).collect();
    assert_eq!(segments, ["lap 1", "pass 1", "done", "end"]);
}
