//! The `swath` binary as a user runs it: exit codes, what is printed where, and the files of
//! DESIGN.md §6.
//!
//! Every test runs the built binary in a fresh temporary folder (its working directory), so
//! that default output folders and stray partial folders are visible and cleaned up. Runs are
//! shortened with `--set duration=...` to keep the whole file to a few seconds.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use serde_json::Value;
use tempfile::TempDir;

/// The exit code of bad input (clap's usage-error code).
const BAD_INPUT: i32 = 2;

/// The files of a run folder, DESIGN.md §6.
const RUN_FILES: [&str; 8] = [
    "coverage.pgm",
    "errors.csv",
    "events.csv",
    "frames.csv",
    "metrics.json",
    "scenario.toml",
    "timing.json",
    "trajectory.csv",
];

/// The files that must be byte-identical between runs of one scenario and seed (all but timing).
const DETERMINISTIC_FILES: [&str; 7] = [
    "trajectory.csv",
    "errors.csv",
    "frames.csv",
    "events.csv",
    "metrics.json",
    "scenario.toml",
    "coverage.pgm",
];

/// `swath ARGS` run in `cwd`.
fn swath(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_swath"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .output()
        .expect("the swath binary starts")
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("stdout is UTF-8")
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).expect("stderr is UTF-8")
}

/// Asserts a zero exit and an empty stderr, and returns stdout.
#[track_caller]
fn ok(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(0), "exit code; stderr:\n{}", stderr(o));
    assert_eq!(stderr(o), "", "stderr of a successful command");
    stdout(o)
}

/// Names in `dir`, hidden ones included.
fn listing(dir: &Path) -> BTreeSet<String> {
    fs::read_dir(dir)
        .expect("listable folder")
        .map(|e| e.expect("folder entry").file_name().to_string_lossy().into_owned())
        .collect()
}

/// Asserts that no `.NAME.partial-PID` folder was left in `dir`.
#[track_caller]
fn no_partial(dir: &Path) {
    let partial: Vec<_> = listing(dir).into_iter().filter(|n| n.contains(".partial-")).collect();
    assert!(partial.is_empty(), "leftover partial folders in {}: {partial:?}", dir.display());
}

/// Asserts that `swath ARGS`, run in `cwd`, is refused as bad input: exit code 2, nothing on
/// stdout, exactly one line on stderr starting with `error: `, and `cwd` unchanged (no output
/// folder, no partial folder). Returns that line without `error: ` and the newline.
#[track_caller]
fn bad_input(cwd: &Path, args: &[&str]) -> String {
    let before = listing(cwd);
    let o = swath(cwd, args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(BAD_INPUT), "exit code of {args:?}; stderr:\n{err}");
    assert_eq!(stdout(&o), "", "stdout of {args:?}");
    assert!(
        err.ends_with('\n') && err.matches('\n').count() == 1,
        "stderr of {args:?} is not one line:\n{err}"
    );
    let line = err
        .strip_prefix("error: ")
        .unwrap_or_else(|| panic!("stderr of {args:?} starts with `error: `: {err}"));
    assert_eq!(listing(cwd), before, "{args:?} changed the working folder");
    line.trim_end().to_owned()
}

/// A run into `cwd/out`, which must succeed; returns the output folder.
#[track_caller]
fn run_ok(cwd: &Path, out: &str, args: &[&str]) -> PathBuf {
    let mut all = vec!["run"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", out]);
    ok(&swath(cwd, &all));
    cwd.join(out)
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn metrics(dir: &Path) -> Value {
    serde_json::from_str(&read(&dir.join("metrics.json"))).expect("metrics.json is JSON")
}

fn scenario_as_run(dir: &Path) -> toml::Table {
    read(&dir.join("scenario.toml")).parse().expect("scenario.toml is TOML")
}

/// A TOML number (integer or float) as f64.
fn toml_number(v: &toml::Value) -> f64 {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64)).expect("a TOML number")
}

/// The header and rows of a CSV file (no quoting in these files).
fn csv(path: &Path) -> (String, Vec<Vec<String>>) {
    let text = read(path);
    let mut lines = text.lines();
    let header = lines.next().expect("a header line").to_owned();
    let rows = lines.map(|l| l.split(',').map(str::to_owned).collect()).collect();
    (header, rows)
}

fn tmp() -> TempDir {
    tempfile::tempdir().expect("a temporary folder")
}

// ---------------------------------------------------------------------------------------------
// 1, 2, 8: help, listing, check, schema

/// No arguments: clap's help on stderr (it names every subcommand) and exit code 2, so that a
/// script calling `swath` by mistake fails; `--help` prints the same to stdout and exits 0.
#[test]
fn no_arguments_prints_help_and_fails_help_succeeds() {
    let dir = tmp();
    let o = swath(dir.path(), &[]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(stdout(&o), "");
    let help = stderr(&o);
    assert!(help.contains("Usage: swath <COMMAND>"), "{help}");
    for sub in ["run", "scenarios", "check", "schema"] {
        assert!(help.lines().any(|l| l.trim_start().starts_with(sub)), "{sub} missing from help:\n{help}");
    }

    let help = ok(&swath(dir.path(), &["--help"]));
    assert!(help.contains("Usage: swath <COMMAND>"), "{help}");
    assert!(help.contains("Gustavi"), "the about line cites the paper:\n{help}");
    assert!(listing(dir.path()).is_empty());
}

/// `swath scenarios` lists exactly the three built-ins, one per line, each with a description.
#[test]
fn scenarios_lists_the_builtins() {
    let dir = tmp();
    let out = ok(&swath(dir.path(), &["scenarios"]));
    let names: Vec<&str> = out.lines().map(|l| l.split_whitespace().next().unwrap_or("")).collect();
    assert_eq!(
        names,
        [
            "paper-convex",
            "paper-nonconvex",
            "straight-wall",
            "pillar",
            "l-room",
            "wall-end",
            "wall-gap",
            "paper-convex-noisy",
            "paper-nonconvex-noisy",
            "khepera-ellipse",
            "paper-convex-limited",
            "paper-nonconvex-limited",
            "paper-convex-euler",
            "paper-nonconvex-euler",
            "field-ellipse",
            "field-polygon",
        ]
    );
    for line in out.lines() {
        assert!(line.split_whitespace().count() > 3, "no description: {line}");
    }
}

/// `swath check` validates without writing anything; bad input is refused as for `run`.
#[test]
fn check_validates_only() {
    let dir = tmp();
    let out = ok(&swath(dir.path(), &["check", "paper-convex"]));
    // 150 s at dt = 0.01: 15000 steps; a leader and two followers.
    assert_eq!(out, "paper-convex: ok (paper-convex, 3 robots, 15000 steps of 0.01 s)\n");
    assert!(listing(dir.path()).is_empty(), "check wrote files");
    assert_eq!(
        bad_input(dir.path(), &["check", "paper-convex", "--set", "formation.spacing=0"]),
        "formation.spacing = 0: must be > 0"
    );
}

/// `swath schema` prints the committed `scenario.schema.json`, byte for byte.
#[test]
fn schema_is_the_committed_file() {
    let dir = tmp();
    let committed = read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenario.schema.json"));
    let printed = ok(&swath(dir.path(), &["schema"]));
    assert!(printed == committed, "`swath schema` differs from scenario.schema.json: regenerate it");
    let json: Value = serde_json::from_str(&printed).expect("the schema is JSON");
    assert!(json["properties"]["formation"].is_object() || json["$defs"].is_object(), "{json:#}");
}

/// A reader that stops early (`swath schema | head -1`) closes the pipe: that is not an error,
/// so no panic message and exit 0 (Rust ignores SIGPIPE, so `print!` would panic).
#[test]
fn closed_stdout_is_not_an_error() {
    let dir = tmp();
    for args in [&["scenarios"][..], &["schema"], &["check", "straight-wall"]] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_swath"))
            .args(args)
            .current_dir(dir.path())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the swath binary starts");
        // Close the read end before the child gets to write.
        drop(child.stdout.take());
        let o = child.wait_with_output().expect("swath finishes");
        assert_eq!(stderr(&o), "", "{args:?}");
        assert_eq!(o.status.code(), Some(0), "{args:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// 3: a run and its files

/// `swath run straight-wall --out DIR` writes exactly the six files of DESIGN.md §6, with the
/// documented headers, no NaN or infinity anywhere, empty cells where a value does not apply,
/// and metrics.json holding what the printed summary reads.
#[test]
fn run_writes_the_documented_files() {
    let dir = tmp();
    // 25 s: past the scenario's settle_time of 20 s, so the steady-state figures exist.
    let out = run_ok(dir.path(), "r", &["straight-wall", "--set", "duration=25"]);
    assert_eq!(listing(dir.path()), BTreeSet::from(["r".to_owned()]), "only the run folder, no partial");
    assert_eq!(listing(&out), RUN_FILES.iter().map(|s| s.to_string()).collect());

    let (header, trajectory) = csv(&out.join("trajectory.csv"));
    assert_eq!(header, "t,robot,x,y,phi,v,omega");
    let (header, errors) = csv(&out.join("errors.csv"));
    assert_eq!(header, "t,robot,d_err,beta_err,gamma,wall_err");
    let (header, frames) = csv(&out.join("frames.csv"));
    assert_eq!(header, "t,x,y,phi");
    // The straight wall never loses contact: the event log holds its header only.
    let (header, events) = csv(&out.join("events.csv"));
    assert_eq!(header, "t,robot,event");
    assert!(events.is_empty(), "{events:?}");

    // 2500 steps recorded every 10th: t = 0, 0.1, ..., 24.9, for 3 robots.
    assert_eq!(trajectory.len(), 250 * 3);
    assert_eq!(errors.len(), 250 * 3);
    // frame_tau1 = 2 s with frame_tau2 = 0 on a straight wall: frames every 2 s or so.
    assert!((5..=25).contains(&frames.len()), "{} frames", frames.len());

    for (name, rows, width) in
        [("trajectory.csv", &trajectory, 7), ("errors.csv", &errors, 6), ("frames.csv", &frames, 4)]
    {
        for row in rows.iter() {
            assert_eq!(row.len(), width, "{name}: {row:?}");
            for cell in row.iter().filter(|c| !c.is_empty()) {
                let v: f64 = cell.parse().unwrap_or_else(|_| panic!("{name}: `{cell}` is not a number"));
                assert!(v.is_finite(), "{name}: {cell}");
            }
        }
    }
    for row in &trajectory {
        assert!(row.iter().all(|c| !c.is_empty()), "trajectory.csv has no empty cells: {row:?}");
    }
    for row in &errors {
        let filled: Vec<bool> = row[2..].iter().map(|c| !c.is_empty()).collect();
        match row[1].as_str() {
            "1" => assert_eq!(filled, [false, false, false, true], "leader row: {row:?}"),
            "2" | "3" => assert_eq!(filled, [true, true, true, false], "follower row: {row:?}"),
            r => panic!("robot {r} in a three-robot run"),
        }
    }

    let m = metrics(&out);
    assert_eq!(m["scenario"], "straight-wall");
    assert_eq!(m["seed"], 0);
    assert_eq!(m["steps"], 2500);
    assert_eq!(m["robots"], 3);
    assert_eq!(m["settle_time"], 20.0);
    assert_eq!(m["tolerance"], 1e-3);
    // The leader starts on its path along a straight wall: its wall error stays at rounding level.
    assert!(m["leader"]["wall_err"]["max"].as_f64().expect("leader.wall_err.max") < 1e-6, "{m:#}");
    assert!(m["leader"]["wall_err"]["rms"].is_f64());
    assert_eq!(m["leader"]["frame_switches"].as_u64(), Some(frames.len() as u64));
    assert_eq!(m["leader"]["lost_contact_events"], 0);
    let followers = m["followers"].as_array().expect("followers");
    assert_eq!(followers.len(), 2);
    for (i, f) in followers.iter().enumerate() {
        assert_eq!(f["robot"], i + 2);
        for key in ["d_err", "beta_err", "gamma"] {
            // Slowest mode e^{-0.8 t} from an offset of 0.3: ~1e-8 by t = 20 s.
            let max = f[key]["max"].as_f64().unwrap_or_else(|| panic!("followers[{i}].{key}.max"));
            assert!(max < 1e-3, "followers[{i}].{key}.max = {max}");
            assert!(f[key]["rms"].as_f64().is_some_and(|rms| rms <= max));
        }
        // Settled within 1e-3 well before 20 s (about 7 s).
        assert!(f["settle_time"].as_f64().is_some_and(|t| t > 0.0 && t < 20.0), "{f}");
    }
    // Spacing 2, the first follower starting 0.2 closer: never closer than ~1.8.
    let min_robot = m["min_robot_distance"].as_f64().expect("min_robot_distance");
    assert!(min_robot > 1.5 && min_robot <= 2.0, "{min_robot}");
    // The leader keeps d_w = 2 from the wall; the followers are farther out.
    let min_wall = m["min_wall_distance"].as_f64().expect("min_wall_distance");
    assert!((min_wall - 2.0).abs() < 1e-6, "{min_wall}");
    assert!(m["saturation_events"].is_u64());

    let timing: Value = serde_json::from_str(&read(&out.join("timing.json"))).expect("timing.json is JSON");
    for key in ["wall_clock_seconds", "robot_steps_per_second", "threads"] {
        assert!(timing[key].is_number(), "timing.json {key}: {timing}");
    }
}

/// Without `--out`, the run goes to `runs/<scenario name>` under the working folder.
#[test]
fn default_output_folder_is_runs_name() {
    let dir = tmp();
    ok(&swath(dir.path(), &["run", "straight-wall", "--set", "duration=21"]));
    assert_eq!(listing(dir.path()), BTreeSet::from(["runs".to_owned()]));
    assert_eq!(listing(&dir.path().join("runs")), BTreeSet::from(["straight-wall".to_owned()]));
    assert_eq!(metrics(&dir.path().join("runs/straight-wall"))["steps"], 2100);
}

// ---------------------------------------------------------------------------------------------
// 4: determinism

fn assert_same_bytes(a: &Path, b: &Path) {
    for file in DETERMINISTIC_FILES {
        let (x, y) = (fs::read(a.join(file)).expect("file"), fs::read(b.join(file)).expect("file"));
        assert!(x == y, "{file} differs between {} and {}", a.display(), b.display());
    }
}

/// Same scenario and seed → the same bytes in every file but timing.json; and the
/// scenario.toml a run writes repeats that run exactly.
#[test]
fn runs_are_deterministic_and_scenario_toml_repeats_them() {
    let dir = tmp();
    let args = ["paper-nonconvex", "--set", "duration=40", "--seed", "3"];
    let a = run_ok(dir.path(), "a", &args);
    let b = run_ok(dir.path(), "b", &args);
    assert_same_bytes(&a, &b);
    // Something actually happened: 4000 steps, frames switched.
    assert_eq!(metrics(&a)["steps"], 4000);
    assert!(metrics(&a)["leader"]["frame_switches"].as_u64().is_some_and(|n| n > 5));

    let again = a.join("scenario.toml");
    let c = run_ok(dir.path(), "c", &[again.to_str().expect("UTF-8 path")]);
    assert_same_bytes(&a, &c);
    no_partial(dir.path());
}

// ---------------------------------------------------------------------------------------------
// 5: overrides

/// `--set formation.spacing=3` is written into scenario.toml as run and moves the robots apart.
#[test]
fn spacing_override_is_recorded_and_changes_the_run() {
    let dir = tmp();
    let base = run_ok(dir.path(), "base", &["straight-wall", "--set", "duration=21"]);
    let wide = run_ok(
        dir.path(),
        "wide",
        &["straight-wall", "--set", "duration=21", "--set", "formation.spacing=3"],
    );
    let as_run = scenario_as_run(&wide);
    assert_eq!(toml_number(&as_run["formation"]["spacing"]), 3.0);
    assert_eq!(toml_number(&scenario_as_run(&base)["formation"]["spacing"]), 2.0);
    let (m_base, m_wide) = (metrics(&base), metrics(&wide));
    assert_ne!(m_base, m_wide);
    // The closest approach grows by the change in spacing, 1 (the initial offsets are the same).
    let d = |m: &Value| m["min_robot_distance"].as_f64().expect("min_robot_distance");
    assert!((d(&m_wide) - d(&m_base) - 1.0).abs() < 0.1, "{} -> {}", d(&m_base), d(&m_wide));
}

/// A whole table as an override: paper-convex round a circle of radius 9 centred at (0, 12),
/// whose lowest point (0, 3) is d_w = 3 above the leader's start, so it starts on its path
/// outside the circle (where the offset cannot fold).
#[test]
fn wall_table_override() {
    let dir = tmp();
    let out = run_ok(
        dir.path(),
        "circle",
        &[
            "paper-convex",
            "--set",
            r#"wall={shape="circle",center=[0.0,12.0],radius=9.0}"#,
            "--set",
            "leader.wall_distance=3",
            "--set",
            "duration=35",
        ],
    );
    let as_run = scenario_as_run(&out);
    assert_eq!(as_run["wall"]["shape"].as_str(), Some("circle"));
    assert_eq!(toml_number(&as_run["wall"]["radius"]), 9.0);
    assert!(as_run["wall"].get("semi_axes").is_none(), "the ellipse's keys are replaced, not merged");
    let m = metrics(&out);
    // After 30 s on a circle of radius 12 (offset path), the leader is within 5 % of d_w.
    let wall_err = m["leader"]["wall_err"]["max"].as_f64().expect("leader.wall_err.max");
    assert!(wall_err < 0.15, "{wall_err}");
    let min_wall = m["min_wall_distance"].as_f64().expect("min_wall_distance");
    assert!((min_wall - 3.0).abs() < 0.15, "{min_wall}");
}

/// `--seed 7` replaces the scenario's seed, in metrics.json and in scenario.toml as run.
#[test]
fn seed_flag() {
    let dir = tmp();
    let out = run_ok(dir.path(), "s", &["straight-wall", "--set", "duration=21", "--seed", "7"]);
    assert_eq!(metrics(&out)["seed"], 7);
    assert_eq!(scenario_as_run(&out)["seed"].as_integer(), Some(7));
}

/// Zero followers is a leader alone: it runs, metrics has no followers and no robot-robot
/// distance, and every row of the CSV files is robot 1. (The built-in's two initial offsets
/// have to go too: at most one per follower.)
#[test]
fn zero_followers_is_a_leader_alone() {
    let dir = tmp();
    let out = run_ok(
        dir.path(),
        "alone",
        &[
            "straight-wall",
            "--set",
            "duration=21",
            "--set",
            "formation.followers=0",
            "--set",
            "formation.initial_offsets=[]",
        ],
    );
    let m = metrics(&out);
    assert_eq!(m["robots"], 1);
    assert_eq!(m["followers"], Value::Array(vec![]));
    assert_eq!(m["min_robot_distance"], Value::Null);
    assert!(m["leader"]["wall_err"]["max"].is_f64());
    for file in ["trajectory.csv", "errors.csv"] {
        let (_, rows) = csv(&out.join(file));
        assert_eq!(rows.len(), 210, "{file}: 2100 steps recorded every 10th");
        assert!(rows.iter().all(|r| r[1] == "1"), "{file} has a row of another robot");
    }
}

// ---------------------------------------------------------------------------------------------
// 6: bad input

/// A scenario file that is not TOML: the message gives the line and column in that file.
#[test]
fn malformed_toml_file() {
    let dir = tmp();
    let text = read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/straight-wall.toml"));
    let line = text.lines().position(|l| l == "spacing = 2.0").expect("the spacing line") + 1;
    fs::write(dir.path().join("bad.toml"), text.replace("spacing = 2.0\n", "spacing = 2.0.0\n")).unwrap();
    let msg = bad_input(dir.path(), &["run", "bad.toml", "--out", "out"]);
    // Column 14 is the second `.` of `2.0.0`.
    assert!(msg.starts_with(&format!("line {line}, column 14: ")), "{msg}");

    fs::write(dir.path().join("bad.toml"), text.replace("[formation]\n", "[formation\n")).unwrap();
    let msg = bad_input(dir.path(), &["run", "bad.toml", "--out", "out"]);
    assert!(msg.contains("line ") && msg.contains(", column "), "{msg}");
}

/// An unknown key, in a file (position in the file) and from --set: named, with the keys allowed.
#[test]
fn unknown_key() {
    let dir = tmp();
    let text = read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/straight-wall.toml"));
    let line = text.lines().position(|l| l == "spacing = 2.0").expect("the spacing line") + 1;
    fs::write(dir.path().join("typo.toml"), text.replace("spacing = 2.0\n", "spacng = 2.0\n")).unwrap();
    let msg = bad_input(dir.path(), &["run", "typo.toml", "--out", "out"]);
    assert!(
        msg.starts_with(&format!("line {line}, column 1: formation.spacng: unknown field `spacng`")),
        "{msg}"
    );
    assert!(msg.contains("`spacing`"), "the allowed keys are listed: {msg}");

    let msg = bad_input(dir.path(), &["run", "straight-wall", "--out", "out", "--set", "formation.spacng=1"]);
    assert!(msg.contains("formation.spacng: unknown field `spacng`, expected one of"), "{msg}");
}

/// Out-of-range and non-finite numbers: the exact message, naming key, value and range.
#[test]
fn out_of_range_values() {
    let dir = tmp();
    let cases = [
        ("formation.spacing=0", "formation.spacing = 0: must be > 0"),
        ("formation.spacing=-1", "formation.spacing = -1: must be > 0"),
        ("dt=0", "dt = 0: must be > 0"),
        ("leader.wall_distance=-1", "leader.wall_distance = -1: must be > 0"),
        ("duration=nan", "duration = NaN: must be finite and > 0"),
        ("formation.followers=-1", "formation.followers = -1: must be in 0..=1000"),
        ("formation.followers=1000000000", "formation.followers = 1000000000: must be in 0..=1000"),
        (
            "formation.followers=0",
            "formation.initial_offsets = 2 entries: must be at most formation.followers = 0 entries",
        ),
        (r#"wall={shape="polyline",points=[[0.0,0.0]]}"#, "wall.points: 1 points, at least 2 needed"),
    ];
    for (set, expected) in cases {
        assert_eq!(
            bad_input(dir.path(), &["run", "straight-wall", "--out", "out", "--set", set]),
            expected,
            "--set {set}"
        );
    }
}

/// A file that does not exist: named once, with the OS reason once and the built-in names.
#[test]
fn nonexistent_file() {
    let dir = tmp();
    let msg = bad_input(dir.path(), &["run", "no-such.toml", "--out", "out"]);
    assert!(msg.starts_with("cannot read scenario file `no-such.toml`: "), "{msg}");
    assert!(msg.contains("paper-convex, paper-nonconvex, straight-wall"), "{msg}");
    assert_eq!(msg.matches("No such file or directory").count(), 1, "the cause is printed once: {msg}");
}

/// `--set` with a value that is not TOML (an unquoted string) says so and how to quote it.
#[test]
fn override_value_not_toml() {
    let dir = tmp();
    let msg = bad_input(dir.path(), &["run", "straight-wall", "--out", "out", "--set", "name=foo"]);
    assert!(msg.starts_with("override `name=foo`: `foo` is not a TOML value"), "{msg}");
    assert!(msg.contains("strings need quotes"), "{msg}");
    let msg = bad_input(dir.path(), &["run", "straight-wall", "--out", "out", "--set", "spacing"]);
    assert!(msg.starts_with("override `spacing`: expected key.path=value"), "{msg}");
}

/// The paper's ellipse (semi-axes 20 and 10) followed from inside: the smallest radius of
/// curvature is b²/a = 5, so d_w = 5 (the paper's) and d_w = 6 would fold the offset path.
#[test]
fn folding_offset_path() {
    let dir = tmp();
    for d_w in ["5", "6"] {
        let msg = bad_input(
            dir.path(),
            &[
                "run",
                "paper-convex",
                "--out",
                "out",
                "--set",
                "leader.start=[0.0,15.0,0.0]",
                "--set",
                &format!("leader.wall_distance={d_w}"),
            ],
        );
        assert!(msg.starts_with(&format!("leader.wall_distance = {d_w}: must be < 5, ")), "{msg}");
        assert!(msg.contains("fold"), "{msg}");
    }
    // Just inside the bound it runs.
    run_ok(
        dir.path(),
        "inside",
        &[
            "paper-convex",
            "--set",
            "leader.start=[0.0,15.0,0.0]",
            "--set",
            "leader.wall_distance=4.5",
            "--set",
            "duration=31",
        ],
    );
}

/// A run that fails in the simulation (not the input) exits 1, prints one line naming the robot
/// and quantity, and leaves no folder behind. A scripted leader at 1e308 per second overflows its
/// position to infinity within seconds.
#[test]
fn simulation_failure_exits_1_and_leaves_nothing() {
    let dir = tmp();
    let scenario = r#"
name = "overflow"
duration = 10.0
dt = 0.01

[leader]
mode = "scripted"
start = [0.0, 0.0, 0.0]
commands = [[0.0, 1e308, 0.0]]

[formation]
followers = 1
spacing = 2.0
"#;
    fs::write(dir.path().join("overflow.toml"), scenario).unwrap();
    let o = swath(dir.path(), &["run", "overflow.toml", "--out", "out"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.matches('\n').count(), 1, "{err}");
    assert!(err.starts_with("error: running overflow: robot 1: ") && err.contains("non-finite"), "{err}");
    assert_eq!(listing(dir.path()), BTreeSet::from(["overflow.toml".to_owned()]));
}

// ---------------------------------------------------------------------------------------------
// 7: the output folder

/// An existing folder that is not a run (no scenario.toml) is refused and left as it was;
/// so is an existing file.
#[test]
fn out_that_is_not_a_run_is_refused() {
    let dir = tmp();
    let mine = dir.path().join("mine");
    fs::create_dir(&mine).unwrap();
    fs::write(mine.join("notes.txt"), "keep me").unwrap();
    let msg = bad_input(dir.path(), &["run", "straight-wall", "--set", "duration=21", "--out", "mine"]);
    assert!(msg.contains("mine") && msg.contains("not a swath run folder"), "{msg}");
    assert_eq!(listing(&mine), BTreeSet::from(["notes.txt".to_owned()]));
    assert_eq!(read(&mine.join("notes.txt")), "keep me");

    let msg =
        bad_input(dir.path(), &["run", "straight-wall", "--set", "duration=21", "--out", "mine/notes.txt"]);
    assert!(msg.contains("not a swath run folder"), "{msg}");
    assert_eq!(read(&mine.join("notes.txt")), "keep me");
    no_partial(&mine);
}

/// An existing run folder is replaced as a whole by the new run.
#[test]
fn previous_run_is_replaced() {
    let dir = tmp();
    let out = run_ok(dir.path(), "r", &["straight-wall", "--set", "duration=21", "--seed", "1"]);
    assert_eq!(metrics(&out)["seed"], 1);
    fs::write(out.join("stale.txt"), "from before").unwrap();
    run_ok(dir.path(), "r", &["straight-wall", "--set", "duration=22", "--seed", "2"]);
    assert_eq!(metrics(&out)["seed"], 2);
    assert_eq!(metrics(&out)["steps"], 2200);
    assert_eq!(listing(&out), RUN_FILES.iter().map(|s| s.to_string()).collect());
    assert_eq!(listing(dir.path()), BTreeSet::from(["r".to_owned()]));
}

/// An output folder that cannot be created (its parent is a file) is an I/O failure, not bad
/// input: exit 1, one line naming the path, the OS reason printed once.
#[test]
fn unwritable_out_exits_1() {
    let dir = tmp();
    fs::write(dir.path().join("afile"), "").unwrap();
    let o = swath(dir.path(), &["run", "straight-wall", "--set", "duration=21", "--out", "afile/sub"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(stdout(&o), "");
    assert_eq!(err.matches('\n').count(), 1, "{err}");
    assert!(err.starts_with("error: running straight-wall: afile: "), "{err}");
    assert_eq!(err.matches("(os error").count(), 1, "the cause is printed once: {err}");
    assert_eq!(listing(dir.path()), BTreeSet::from(["afile".to_owned()]));
}

/// `swath plot RUN` writes the eight figure files (three figures and the coverage map, each SVG
/// and PNG) beside the run and lists them; a folder that
/// is not a run is bad input (exit 2, one line).
#[test]
fn plot_draws_a_run_and_refuses_a_non_run() {
    let dir = tmp();
    let out = run_ok(dir.path(), "r", &["straight-wall", "--set", "duration=25"]);
    let o = swath(dir.path(), &["plot", "r", "--out", "figs"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let listed: Vec<String> = String::from_utf8(o.stdout).unwrap().lines().map(str::to_owned).collect();
    assert_eq!(listed.len(), 8, "{listed:?}");
    for stem in ["paths", "frames", "errors", "coverage"] {
        for ext in ["svg", "png"] {
            let f = dir.path().join("figs").join(format!("{stem}.{ext}"));
            assert!(f.metadata().map(|m| m.len() > 1000).unwrap_or(false), "{}", f.display());
        }
    }
    assert!(out.join("trajectory.csv").exists());
    let bad = swath(dir.path(), &["plot", "nowhere"]);
    assert_eq!(bad.status.code(), Some(BAD_INPUT));
    let err = String::from_utf8(bad.stderr).unwrap();
    assert!(err.starts_with("error: ") && err.lines().count() == 1, "{err}");
}

/// `swath run` prints the coverage summary (covered and overlap %, missed area, swath width
/// against the ideal, path length, time, coverage by segment); on a field mission it leaves out
/// the leader's error against the boundary, which it stops servoing after lap 1 (it read ~13
/// there: the distance to the boundary while servoing the lap's inner track).
#[test]
fn run_prints_the_coverage_summary_and_no_boundary_error_on_a_mission() {
    let dir = tmp();
    let o = swath(dir.path(), &["run", "field-ellipse", "--out", "f"]);
    ok(&o);
    let text = stdout(&o);
    assert!(!text.contains("wall error"), "{text}");
    assert!(text.contains("servoes recorded tracks after lap 1"), "{text}");
    // 97.7 % and 9.2 % measured (docs/coverage.md); the ideal swath (n − 1)·L + w = 12.
    assert!(text.contains("coverage 97.") && text.contains("of the field (3141.1)"), "{text}");
    assert!(
        text.contains("(ideal 12)") && text.contains("path length") && text.contains("time 600 s"),
        "{text}"
    );
    assert!(text.contains("by segment: lap 1 64.6 % at 194 s, pass 1"), "{text}");
    // A run without a mission keeps its wall-error line and reports areas without a region.
    let o = swath(dir.path(), &["run", "straight-wall", "--out", "s"]);
    ok(&o);
    let text = stdout(&o);
    assert!(text.contains("leader  wall error after"), "{text}");
    assert!(text.contains("(no region of interest)") && !text.contains("by segment"), "{text}");
}
