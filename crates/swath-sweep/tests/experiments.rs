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

/// A scenario file is found relative to the experiment file; integer ranges stay integers;
/// `choice` and `normal` draw what they say, the same on every call.
#[test]
fn relative_scenarios_integer_ranges_and_other_distributions() {
    let tmp = tempfile::tempdir().unwrap();
    let sub = tmp.path().join("sub");
    std::fs::create_dir(&sub).unwrap();
    std::fs::write(sub.join("base.toml"), swath_sim::scenario::builtin("straight-wall").unwrap()).unwrap();
    let text = r#"
scenario = "base.toml"
set = ["duration=1.0", "metrics.settle_time=0.5", "formation.initial_offsets=[]"]
[[grid]]
key = "formation.followers"
from = 1
to = 3
steps = 3
[random]
samples = 4
[[random.axis]]
key = "formation.side"
distribution = "choice"
values = ["left", "right"]
[[random.axis]]
key = "formation.spacing"
distribution = "normal"
mean = 2.0
std = 0.0
"#;
    let path = sub.join("exp.toml");
    std::fs::write(&path, text).unwrap();
    let e = Experiment::load(&path).unwrap();
    assert_eq!((e.name.as_str(), e.runs()), ("exp", 12));
    let followers: Vec<_> = (0..12).step_by(4).map(|r| e.spec(r).params[0].1.clone()).collect();
    assert_eq!(followers, ["1", "2", "3"].map(|v| v.parse::<toml::Value>().unwrap()));
    for r in 0..12 {
        let s = e.spec(r);
        assert!(matches!(s.params[1].1.as_str(), Some("left" | "right")));
        assert_eq!(s.params[2].1, toml::Value::Float(2.0), "std = 0 gives the mean");
        assert_eq!(s, e.spec(r));
    }
}
