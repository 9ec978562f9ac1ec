//! Every experiment file shipped in `experiments/` and `examples/slurm/` validates (keys,
//! ranges, and every axis value on its scenario), with the run count its comment states.

use std::path::Path;

use swath_sweep::Experiment;

#[test]
fn shipped_experiments_validate_with_their_run_counts() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for (file, runs) in [
        ("experiments/gains.toml", 100),
        ("experiments/noise.toml", 80),
        ("experiments/initial-offset.toml", 243),
        ("experiments/excitation.toml", 9),
        ("examples/slurm/experiment.toml", 36),
    ] {
        let e = Experiment::load(&root.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(e.runs(), runs, "{file}");
        // The as-run text loads back to the same runs.
        let again = Experiment::from_toml_str(
            &e.as_run_toml()
                .replace("scenario = \"scenario.toml\"", &format!("scenario = {:?}", "straight-wall")),
            "x",
            Path::new("."),
            "as-run",
        )
        .unwrap();
        assert_eq!(again.runs(), runs);
        assert_eq!(again.spec(runs - 1), e.spec(runs - 1), "{file}");
    }
}
