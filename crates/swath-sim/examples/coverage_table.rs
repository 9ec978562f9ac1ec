//! The field missions with two to five robots, with ideal sensing and with the `robotarium`
//! preset: laps, passes, coverage, overlap and missed area, as the Markdown table of
//! docs/coverage.md.
//!
//! `cargo run --release -p swath-sim --example coverage_table`
//!
//! (The same runs as `swath sweep experiments/field-ellipse-robots.toml` and
//! `experiments/field-polygon-robots.toml`, whose results.csv hold every figure of metrics.json.)

use swath_sim::scenario::load;
use swath_sim::sim::Simulation;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!(
        "| field | sensing | robots | swath (ideal) | laps | passes | covered | overlap | missed | after the laps | done at | wall contacts |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (name, sensing) in [
        ("field-ellipse", "ideal"),
        ("field-ellipse", "robotarium"),
        ("field-polygon", "ideal"),
        ("field-polygon", "robotarium"),
    ] {
        for n in 2..=5_usize {
            let mut set = vec![format!("formation.followers={}", n - 1)];
            if sensing != "ideal" {
                set.push(format!("sensing.preset=\"{sensing}\""));
            }
            let (scenario, _) = load(name, &set, None)?;
            let m = Simulation::new(scenario)?.run(&mut ())?;
            let c = m.coverage.ok_or("coverage is on in the field scenarios")?;
            let count = |prefix: &str| c.progress.iter().filter(|s| s.segment.starts_with(prefix)).count();
            let pct = |f: Option<f64>| f.map_or("—".to_owned(), |f| format!("{:.1} %", 100.0 * f));
            let laps_end = c.progress.iter().rev().find(|s| s.segment.starts_with("lap "));
            let done = c.progress.iter().find(|s| s.segment == "done");
            println!(
                "| `{name}` | {sensing} | {n} | {:.2} ({}) | {} | {} | {} | {:.1} % | {:.1} | {} | {} | {} |",
                c.swath_width,
                c.ideal_swath_width,
                count("lap "),
                count("pass "),
                pct(c.covered_fraction),
                100.0 * c.overlap_fraction,
                c.region_uncovered_area.unwrap_or(f64::NAN),
                pct(laps_end.and_then(|s| s.covered_fraction)),
                done.map_or("not done".to_owned(), |s| format!("{:.0} s", s.t)),
                m.wall_collisions,
            );
        }
    }
    Ok(())
}
