//! criterion benches of the coverage raster: `cargo bench -p swath-sim --bench coverage`.
//!
//! - `coverage_sweep_arc_1000_periods`: one robot with paper-convex's tool (width 4, cell 0.2)
//!   sweeping 1 000 periods of an arc of radius 10 at speed 1.2 (dt = 0.01), the raster built
//!   outside the clock.
//! - `paper_convex_coverage_on_1000_steps` and `…_off_…`: W1 shortened to 10 s with the raster
//!   on (every run's default) and off (as `swath bench` runs it): their difference is the
//!   raster's cost inside the loop.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use swath_core::math::{Pose, arc_step};
use swath_sim::bench::paper_convex;
use swath_sim::coverage::{Coverage, CoverageSpec};
use swath_sim::scenario::load;
use swath_sim::sim::Simulation;

fn benches(c: &mut Criterion) {
    let spec = CoverageSpec { tool_width: 4.0, cell: 0.2, region: vec![] };
    c.bench_function("coverage_sweep_arc_1000_periods", |b| {
        b.iter_batched(
            || Coverage::new(spec.clone(), 1),
            |mut cov| {
                let mut pose = Pose::new(0.0, 0.0, 0.3);
                for _ in 0..1_000 {
                    let next = arc_step(pose, 1.2, 0.12, 0.01);
                    cov.sweep(0, pose, next);
                    pose = next;
                }
                cov
            },
            BatchSize::SmallInput,
        )
    });
    let on = || {
        let overrides = ["duration=10.0".to_owned(), "metrics.settle_time=5.0".to_owned()];
        load("paper-convex", &overrides, None).expect("paper-convex loads").0
    };
    c.bench_function("paper_convex_coverage_on_1000_steps", |b| {
        b.iter_batched(
            || Simulation::new(on()).expect("starts"),
            |sim| sim.run(&mut ()).expect("runs"),
            BatchSize::SmallInput,
        )
    });
    c.bench_function("paper_convex_coverage_off_1000_steps", |b| {
        b.iter_batched(
            || Simulation::new(paper_convex(1_000).expect("paper-convex loads")).expect("starts"),
            |sim| sim.run(&mut ()).expect("runs"),
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(raster, benches);
criterion_main!(raster);
