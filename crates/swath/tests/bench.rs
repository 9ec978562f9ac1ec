//! `swath bench` as a user runs it, at its `--quick` sizes: what it prints and the keys and
//! figures of `bench.json`. No timing thresholds: the figures only have to be positive.

use std::path::Path;
use std::process::{Command, Output, Stdio};

use serde_json::Value;

/// `swath ARGS` run in `cwd`.
fn swath(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_swath"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .output()
        .expect("the swath binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn quick_w1_writes_bench_json_with_positive_figures() {
    let dir = tempfile::tempdir().unwrap();
    let out = swath(dir.path(), &["bench", "--workload", "W1", "--quick"]);
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    let text = stdout(&out);
    let cores = std::thread::available_parallelism().unwrap().get();
    assert!(text.contains(&format!("{cores} cores")), "core count not printed: {text}");
    assert!(text.contains("robot-steps/s"), "{text}");
    assert!(text.contains("peak resident memory"), "{text}");

    // Written atomically: the file and no temporary beside it.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["bench.json"]);
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("bench.json")).unwrap()).unwrap();
    for key in ["swath_version", "cores", "cpu", "quick", "peak_resident_bytes", "peak_resident", "figures"] {
        assert!(json.get(key).is_some(), "bench.json has no {key}: {json}");
    }
    assert_eq!(json["cores"].as_u64(), Some(cores as u64));
    assert_eq!(json["quick"], true);
    if cfg!(target_os = "linux") {
        assert!(json["peak_resident_bytes"].as_u64().is_some_and(|b| b > 0), "{json}");
    }
    let figures = json["figures"].as_array().unwrap();
    assert_eq!(figures.len(), 1);
    let f = &figures[0];
    assert_eq!(f["workload"], "W1");
    assert_eq!(f["threads"], 1);
    // paper-convex has 3 robots; --quick runs 200 steps.
    assert_eq!((f["robots"].as_u64(), f["steps"].as_u64()), (Some(3), Some(200)));
    assert_eq!(f["robot_steps"].as_u64(), Some(600));
    // W1's figure is the median of 21 runs unless --repeat says otherwise.
    assert_eq!(f["repeat"].as_u64(), Some(21), "{f}");
    assert!(text.contains("median of 21 runs"), "{text}");
    assert!(json["flags"]["repeat"].is_null(), "{json}");
    for key in ["robot_steps_per_second", "runs_per_second", "wall_seconds"] {
        assert!(f[key].as_f64().is_some_and(|x| x > 0.0 && x.is_finite()), "{key} = {}", f[key]);
    }
    assert!(f["setup_seconds"].as_f64().is_some_and(|x| x >= 0.0));
    assert_eq!(f["digest"].as_str().map(str::len), Some(16));
}

#[test]
fn bad_flags_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["bench", "--workload", "W9"][..],
        &["bench", "--threads", "0"],
        &["bench", "--quick", "--steps", "5"],
        &["bench", "--repeat", "0"],
        &["bench", "--workload", "W3", "--count", "4294967295"],
        &["bench", "--workload", "W2", "--count", "101"],
        &["bench", "--count", "500", "--steps", "3"],
        &["bench", "--workload", "W3", "--quick", "--record", "rec"],
        &["bench", "--workload", "W1", "--quick", "--out", "missing/bench.json"],
    ] {
        let out = swath(dir.path(), args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let message = String::from_utf8_lossy(&out.stderr);
        // clap's own errors add a usage hint after the line; swath's are one line.
        assert!(message.starts_with("error: "), "{args:?}: {message}");
        assert!(message.contains("--"), "{args:?}: the flag is named: {message}");
    }
    assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none(), "nothing written");
}

/// `--record` refuses a file and a folder that is not a recording (both left as they were),
/// and replaces a previous recording through a partial folder, none of which stays behind.
#[test]
fn recordings_replace_only_recordings() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("afile"), "keep").unwrap();
    std::fs::create_dir(dir.path().join("precious")).unwrap();
    std::fs::write(dir.path().join("precious/notes.txt"), "keep").unwrap();
    for (target, named) in [("afile", "is a file"), ("precious", "is not a bench recording")] {
        let out = swath(dir.path(), &["bench", "--workload", "W2", "--quick", "--record", target]);
        assert_eq!(out.status.code(), Some(2), "{target}");
        assert!(String::from_utf8_lossy(&out.stderr).contains(named), "{target}");
    }
    assert_eq!(std::fs::read_to_string(dir.path().join("afile")).unwrap(), "keep");
    assert_eq!(std::fs::read_to_string(dir.path().join("precious/notes.txt")).unwrap(), "keep");
    let out = swath(dir.path(), &["bench", "--workload", "W2", "--quick", "--out", "precious"]);
    assert_eq!(out.status.code(), Some(2), "--out a folder");
    for _ in 0..2 {
        let out = swath(dir.path(), &["bench", "--workload", "W2", "--quick", "--record", "rec"]);
        assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    }
    let mut files: Vec<String> = std::fs::read_dir(dir.path().join("rec"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files, ["errors.csv", "events.csv", "frames.csv", "trajectory.csv"]);
    // From inside the recording, `--record .` names no folder of its own: refused, the
    // recording kept (replacing it would have emptied the folder the partial one was in).
    let inside = swath(&dir.path().join("rec"), &["bench", "--workload", "W2", "--quick", "--record", "."]);
    assert_eq!(inside.status.code(), Some(2), "stderr: {}", String::from_utf8_lossy(&inside.stderr));
    assert!(String::from_utf8_lossy(&inside.stderr).contains("names no folder"));
    assert_eq!(std::fs::read_dir(dir.path().join("rec")).unwrap().count(), 4);
    let mut top: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    top.sort();
    assert_eq!(top, ["afile", "bench.json", "precious", "rec"], "no partial folder left");
}

/// Issue 5: the same results whatever the thread count, as a user sees them: every workload at
/// its quick size on 1 and 2 threads, compared by the digests in `bench.json` (FNV-1a of every
/// simulation's final poses, commands and metrics; W1 runs on one thread either way).
#[test]
fn quick_workloads_give_the_same_digests_on_1_and_2_threads() {
    let dir = tempfile::tempdir().unwrap();
    let out = swath(dir.path(), &["bench", "--quick", "--threads", "1,2"]);
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("bench.json")).unwrap()).unwrap();
    let figures = json["figures"].as_array().unwrap();
    for workload in ["W1", "W2", "W3", "W4"] {
        let runs: Vec<&Value> = figures.iter().filter(|f| f["workload"] == workload).collect();
        assert!(!runs.is_empty(), "{workload} missing: {json}");
        for f in &runs {
            assert_eq!(f["digest"], runs[0]["digest"], "{workload}: {runs:?}");
            assert_eq!(f["robot_steps"], runs[0]["robot_steps"], "{workload}");
        }
        if workload != "W1" {
            let threads: Vec<u64> = runs.iter().filter_map(|f| f["threads"].as_u64()).collect();
            assert_eq!(threads, [1, 2], "{workload}");
        }
    }
}
