//! Scenario files: built-ins, error messages, overrides, the committed JSON Schema, and no
//! panics on any input.

use std::path::PathBuf;

use proptest::prelude::*;
use swath_core::follower::Side;
use swath_core::math::{Pose, Vec2};
use swath_sim::scenario::{
    Integration, LeaderMode, Saturation, Scenario, ScenarioError, builtin, builtins, json_schema, load,
    load_text,
};
use swath_sim::wall::WallShape;

/// A minimal servo scenario: every servo key but wall_side and wall_distance defaulted.
const BASE: &str = r#"
name = "base"
duration = 10.0
dt = 0.1

[wall]
shape = "polyline"
points = [[-10.0, 0.0], [100.0, 0.0]]

[leader]
mode = "servo"
start = [0.0, -2.0, 0.0]
wall_side = "left"
wall_distance = 2.0

[formation]
followers = 2
spacing = 2.0
"#;

/// A minimal scripted scenario without a wall.
const SCRIPTED: &str = r#"
name = "scripted"
duration = 10.0
dt = 0.1

[leader]
mode = "scripted"
start = [0.0, 0.0, 0.0]
commands = [[0.0, 1.0, 0.0], [5.0, 1.0, 0.2]]

[formation]
followers = 1
spacing = 2.0
"#;

fn overridden(text: &str, overrides: &[&str]) -> Result<Scenario, ScenarioError> {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    load_text(text, &overrides, None).map(|(s, _)| s)
}

/// The error's message, checked to be one line.
fn message(result: Result<Scenario, ScenarioError>) -> String {
    let err = result.expect_err("expected an error");
    let msg = err.to_string();
    assert!(!msg.contains('\n'), "message is not one line: {msg:?}");
    msg
}

fn bad(text: &str, overrides: &[&str]) -> String {
    message(overridden(text, overrides))
}

// ---------------------------------------------------------------------------------------------
// Built-ins

#[test]
fn builtins_parse_and_are_named_after_their_files() {
    // Every file in scenarios/ is a built-in, and every built-in is a file there.
    let mut names: Vec<String> = builtins().iter().map(|b| b.0.to_owned()).collect();
    names.sort();
    let mut files: Vec<String> = std::fs::read_dir(repo_root().join("scenarios"))
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().to_str()?.strip_suffix(".toml").map(str::to_owned))
        .collect();
    files.sort();
    assert_eq!(names, files);
    for core in ["paper-convex", "paper-nonconvex", "straight-wall"] {
        assert!(names.iter().any(|n| n == core), "{core} must stay a built-in");
    }
    for (name, description, text) in builtins() {
        let s = Scenario::from_toml_str(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(s.name, *name);
        assert!(!description.is_empty() && !description.contains('\n'));
        // The embedded text is the file in scenarios/.
        let path = repo_root().join("scenarios").join(format!("{name}.toml"));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), *text, "{}", path.display());
    }
}

#[test]
fn every_builtin_round_trips_through_the_toml_as_run() {
    for (name, _, text) in builtins() {
        let (scenario, as_run) = load(name, &[], None).unwrap();
        assert_eq!(scenario, Scenario::from_toml_str(text).unwrap());
        let again = Scenario::from_toml_str(&as_run).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(again, scenario, "{name}");
        // And loading the as-run text with load_text gives the same text back.
        let (_, as_run_again) = load_text(&as_run, &[], None).unwrap();
        assert_eq!(as_run_again, as_run);
    }
}

#[test]
fn every_file_in_scenarios_is_a_builtin() {
    for entry in std::fs::read_dir(repo_root().join("scenarios")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let stem = path.file_stem().unwrap().to_str().unwrap();
            assert!(builtin(stem).is_some(), "{} is not in builtins()", path.display());
        }
    }
}

#[test]
fn paper_convex_values() {
    let (s, _) = load("paper-convex", &[], None).unwrap();
    assert_eq!(s.steps, 15_000); // 150 s / 0.01 s
    assert_eq!(s.record_every, 10);
    assert_eq!(
        s.wall,
        Some(WallShape::Ellipse { center: Vec2::new(0.0, 15.0), semi_axes: Vec2::new(20.0, 10.0) })
    );
    let LeaderMode::Servo(spec) = &s.leader.mode else { panic!("servo leader expected") };
    let servo = &spec.params;
    assert_eq!(servo.wall_side, Side::Left);
    assert_eq!(servo.wall_distance, 5.0);
    assert_eq!(servo.frame_tau2, 4.0);
    assert_eq!(servo.lost_contact_time, 1.0); // default
    assert_eq!(servo.backtrack_speed, 0.6); // default speed / 2
    assert_eq!(s.formation.side, Side::Right);
    assert_eq!(s.formation.initial_offsets, vec![Pose::new(0.5, -0.5, 0.2); 2]);
    assert_eq!(s.leader.radius, 0.5);
    assert_eq!(s.actuators, None);
}

#[test]
fn minimal_servo_file_gets_the_documented_defaults() {
    let s = Scenario::from_toml_str(BASE).unwrap();
    assert_eq!(s.seed, 0);
    assert_eq!(s.record_every, 1);
    assert_eq!(s.steps, 100);
    let LeaderMode::Servo(spec) = &s.leader.mode else { panic!("servo leader expected") };
    let v = &spec.params;
    assert_eq!(
        (v.speed, v.lookahead, v.gain, v.slowdown, v.fit_points, v.refit_every),
        (1.0, 0.5, 2.0, 0.5, 300, 5)
    );
    assert_eq!((v.frame_tau1, v.frame_tau2, v.frame_min, v.frame_max), (2.0, 0.0, 0.2, 4.0));
    assert_eq!(spec.wall_sensor_range, 6.0); // 3 × wall_distance
    assert_eq!((v.lost_contact_time, v.backtrack_speed), (1.0, 0.5));
    // Away from the wall: wall on the left, followers on the right; and the other way round.
    assert_eq!(s.formation.side, Side::Right);
    let right = overridden(BASE, &["leader.wall_side=\"right\""]).unwrap();
    assert_eq!(right.formation.side, Side::Left);
    assert_eq!((s.formation.gains.a, s.formation.gains.b, s.formation.gains.c), (2.0, 1.0, 2.0));
    assert_eq!(s.formation.initial_offsets, vec![Pose::default(); 2]);
    // settle_time: 30, or duration / 2 if smaller (duration is 10 here).
    assert_eq!((s.metrics.settle_time, s.metrics.tolerance), (5.0, 1e-3));
}

#[test]
fn scripted_leader_needs_no_wall() {
    let s = Scenario::from_toml_str(SCRIPTED).unwrap();
    assert_eq!(s.wall, None);
    assert_eq!(s.formation.side, Side::Right);
    let LeaderMode::Scripted(c) = &s.leader.mode else { panic!("scripted leader expected") };
    assert_eq!(c.len(), 2);
    assert_eq!((c[1].t, c[1].v, c[1].omega), (5.0, 1.0, 0.2));
}

#[test]
fn actuators_table() {
    let s = overridden(BASE, &["actuators={wheel_base=0.3, max_wheel_speed=1.5, saturation=\"per_wheel\"}"])
        .unwrap();
    let a = s.actuators.unwrap();
    assert_eq!((a.wheel_base, a.max_wheel_speed, a.saturation), (0.3, 1.5, Saturation::PerWheel));
    let s = overridden(BASE, &["actuators={wheel_base=0.3, max_wheel_speed=1.5}"]).unwrap();
    assert_eq!(s.actuators.unwrap().saturation, Saturation::KeepCurvature);
}

/// The motion model is exact unless a file asks for Euler steps; only those two are known, and
/// an exact scenario as run (`scenario.toml`) does not mention it.
#[test]
fn integration_key() {
    assert_eq!(overridden(BASE, &[]).unwrap().integration, Integration::Exact);
    let s = overridden(BASE, &["integration=\"euler\""]).unwrap();
    assert_eq!(s.integration, Integration::Euler);
    let msg = bad(BASE, &["integration=\"rk4\""]);
    assert!(msg.contains("integration: unknown variant `rk4`, expected `exact` or `euler`"), "{msg}");
    let (_, as_run) = load_text(BASE, &[], None).unwrap();
    assert!(!as_run.contains("integration"), "{as_run}");
    let (_, as_run) = load_text(BASE, &["integration=\"euler\"".into()], None).unwrap();
    assert!(as_run.contains("integration = \"euler\""), "{as_run}");
}

// ---------------------------------------------------------------------------------------------
// Bad input: each gives one line naming the key and what is allowed.

#[test]
fn malformed_toml_gives_line_and_column() {
    let err = Scenario::from_toml_str("name = \"x\"\nduration = = 3\n").unwrap_err();
    let ScenarioError::Parse { line, column, .. } = &err else { panic!("{err:?}") };
    assert_eq!((*line, *column), (Some(2), Some(12)));
    let msg = err.to_string();
    assert!(msg.starts_with("line 2, column 12: "), "{msg}");
    assert!(!msg.contains('\n'));
}

#[test]
fn unknown_top_level_key() {
    let text = BASE.replace("dt = 0.1", "dt = 0.1\nspacng = 3");
    let msg = message(Scenario::from_toml_str(&text));
    // Line 5 of BASE (which starts with a newline).
    assert!(msg.starts_with("line 5, column 1: spacng: unknown field `spacng`, expected one of"), "{msg}");
    assert!(msg.contains("`duration`"), "{msg}");
}

#[test]
fn unknown_nested_key() {
    let text = BASE.replace("spacing = 2.0", "spacng = 2.0");
    let msg = message(Scenario::from_toml_str(&text));
    assert!(msg.starts_with("line 18, column 1: formation.spacng: unknown field `spacng`"), "{msg}");
    assert!(msg.contains("`spacing`"), "{msg}");
    // Inside the internally tagged [wall] table too.
    let text = BASE.replace("shape = \"polyline\"", "shape = \"polyline\"\nradius = 3.0");
    let msg = message(Scenario::from_toml_str(&text));
    assert_eq!(
        msg,
        "line 6, column 1: wall.radius: unknown field `radius` for shape = \"polyline\", \
         expected one of `points`, `closed`"
    );
}

#[test]
fn spacing_must_be_positive() {
    assert_eq!(bad(BASE, &["formation.spacing=0"]), "formation.spacing = 0: must be > 0");
    assert_eq!(bad(BASE, &["formation.spacing=-1"]), "formation.spacing = -1: must be > 0");
}

#[test]
fn dt_must_be_positive_and_at_most_duration() {
    assert_eq!(bad(BASE, &["dt=0"]), "dt = 0: must be > 0");
    assert_eq!(bad(BASE, &["dt=20.0"]), "dt = 20: must be <= duration (10)");
    assert!(bad(BASE, &["dt=1e-12"]).starts_with("dt = 0.000000000001: must be >= duration / "));
}

#[test]
fn wall_distance_must_be_positive() {
    assert_eq!(bad(BASE, &["leader.wall_distance=-1"]), "leader.wall_distance = -1: must be > 0");
}

#[test]
fn non_finite_numbers_name_their_key() {
    let text = BASE.replace("duration = 10.0", "duration = nan");
    assert_eq!(message(Scenario::from_toml_str(&text)), "duration = NaN: must be finite and > 0");
    assert_eq!(bad(BASE, &["formation.gains.b=inf"]), "formation.gains.b = inf: must be finite and > 0");
    assert_eq!(bad(BASE, &["leader.start=[0.0, -inf, 0.0]"]), "leader.start[1] = -inf: must be finite");
    assert_eq!(
        bad(BASE, &["wall.points=[[0.0, 0.0], [nan, 1.0]]"]),
        "wall.points[1][0] = NaN: must be finite"
    );
    assert_eq!(
        bad(SCRIPTED, &["leader.commands=[[0.0, nan, 0.0]]"]),
        "leader.commands[0][1] = NaN: must be finite"
    );
}

#[test]
fn follower_count_range() {
    assert_eq!(bad(BASE, &["formation.followers=-1"]), "formation.followers = -1: must be in 0..=1000");
    assert_eq!(
        bad(BASE, &["formation.followers=1000000000"]),
        "formation.followers = 1000000000: must be in 0..=1000"
    );
    let alone = overridden(BASE, &["formation.followers=0"]).unwrap();
    assert_eq!(alone.formation.followers, 0);
    assert!(alone.formation.initial_offsets.is_empty());
}

#[test]
fn other_integer_ranges() {
    assert_eq!(bad(BASE, &["seed=-1"]), "seed = -1: must be in 0..=9223372036854775807");
    assert_eq!(bad(BASE, &["record_every=0"]), "record_every = 0: must be in 1..=4294967295");
    assert_eq!(bad(BASE, &["leader.fit_points=2"]), "leader.fit_points = 2: must be in 3..=100000");
    assert_eq!(bad(BASE, &["leader.refit_every=0"]), "leader.refit_every = 0: must be in 1..=4294967295");
}

#[test]
fn polyline_with_one_point() {
    let err = overridden(BASE, &["wall.points=[[0.0, 0.0]]"]).unwrap_err();
    assert!(matches!(err, ScenarioError::Wall(_)), "{err:?}");
    assert_eq!(err.to_string(), "wall.points: 1 points, at least 2 needed");
}

#[test]
fn servo_leader_without_a_wall() {
    let text = BASE.replace("[wall]\nshape = \"polyline\"\npoints = [[-10.0, 0.0], [100.0, 0.0]]", "");
    assert_eq!(
        message(Scenario::from_toml_str(&text)),
        "wall: missing, required when leader.mode = \"servo\" (the leader follows it)"
    );
    let text = BASE.replace("wall_distance = 2.0", "");
    assert_eq!(
        message(Scenario::from_toml_str(&text)),
        "leader.wall_distance: missing, required when leader.mode = \"servo\""
    );
}

#[test]
fn keys_of_the_other_mode_are_refused_by_name() {
    assert_eq!(
        bad(SCRIPTED, &["leader.lookahead=0.5"]),
        "leader.lookahead: not applicable, only used when leader.mode = \"servo\" (this leader is \"scripted\")"
    );
    assert_eq!(
        bad(BASE, &["leader.commands=[[0.0, 1.0, 0.0]]"]),
        "leader.commands: not applicable, only used when leader.mode = \"scripted\" (this leader is \"servo\")"
    );
    assert_eq!(
        bad(BASE, &["leader.mode=\"scripted\""]),
        "leader.wall_side: not applicable, only used when leader.mode = \"servo\" (this leader is \"scripted\")"
    );
}

#[test]
fn commands_must_start_at_zero_and_increase() {
    assert_eq!(
        bad(SCRIPTED, &["leader.commands=[[0.0, 1.0, 0.0], [2.0, 1.0, 0.0], [2.0, 0.0, 0.0]]"]),
        "leader.commands[2][0] = 2: must be > 2 (leader.commands[1][0]: times strictly increasing)"
    );
    assert_eq!(
        bad(SCRIPTED, &["leader.commands=[[0.5, 1.0, 0.0]]"]),
        "leader.commands[0][0] = 0.5: must be 0 (the first command starts at t = 0)"
    );
    assert_eq!(
        bad(SCRIPTED, &["leader.commands=[]"]),
        "leader.commands = []: must be a non-empty array of [t, v, omega]"
    );
    let text = SCRIPTED.replace("commands = [[0.0, 1.0, 0.0], [5.0, 1.0, 0.2]]", "");
    assert_eq!(
        message(Scenario::from_toml_str(&text)),
        "leader.commands: missing, required when leader.mode = \"scripted\""
    );
}

#[test]
fn initial_offsets_longer_than_followers() {
    assert_eq!(
        bad(BASE, &["formation.initial_offsets=[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]"]),
        "formation.initial_offsets = 3 entries: must be at most formation.followers = 2 entries"
    );
}

#[test]
fn other_ranges() {
    assert_eq!(
        bad(BASE, &["leader.frame_min=1.0", "leader.frame_max=0.5"]),
        "leader.frame_max = 0.5: must be >= leader.frame_min (1)"
    );
    assert_eq!(
        bad(BASE, &["leader.wall_sensor_range=2.0"]),
        "leader.wall_sensor_range = 2: must be > leader.wall_distance (2), or no sensor reaches the wall from the path"
    );
    assert_eq!(
        bad(BASE, &["metrics.settle_time=10.0"]),
        "metrics.settle_time = 10: must be >= 0 and < duration (10)"
    );
    assert_eq!(bad(BASE, &["leader.slowdown=-0.1"]), "leader.slowdown = -0.1: must be >= 0");
    assert_eq!(bad(BASE, &["name=\"\""]), "name = \"\": must be a non-empty string");
    assert_eq!(
        bad(BASE, &["wall={shape=\"circle\", center=[0.0, 0.0], radius=-1.0}"]),
        "wall.radius = -1: must be finite and within [1e-9, 1e9]"
    );
    let msg = bad(BASE, &["wall.shape=\"square\""]);
    assert!(
        msg.contains("unknown variant `square`, expected one of `ellipse`, `sine`, `polyline`, `circle`"),
        "{msg}"
    );
}

/// The offset path folds where d_w reaches the wall's radius of curvature on the robot's side.
#[test]
fn fold_check_ellipse_inside() {
    // b²/a = 10²/20 = 5: a leader inside at d_w = 5 would fold, d_w = 4.9 does not.
    let inside = [
        "wall={shape=\"ellipse\", center=[0.0, 15.0], semi_axes=[20.0, 10.0]}",
        "leader.start=[0.0, 15.0, 0.0]",
        "leader.wall_distance=5.0",
    ];
    let err = overridden(BASE, &inside).unwrap_err();
    assert!(matches!(&err, ScenarioError::OutOfRange { field, .. } if field == "leader.wall_distance"));
    assert_eq!(
        err.to_string(),
        "leader.wall_distance = 5: must be < 5, the wall's smallest radius of curvature on the \
         robot's side (the offset path would fold)"
    );
    let mut ok = inside;
    ok[2] = "leader.wall_distance=4.9";
    overridden(BASE, &ok).unwrap();
    // Outside, the same distance is fine (paper-convex does just that).
    let mut outside = inside;
    outside[1] = "leader.start=[0.0, 0.0, 0.0]";
    overridden(BASE, &outside).unwrap();
    // A circle of radius 9 from inside: d_w = 9 folds.
    let circle = [
        "wall={shape=\"circle\", center=[0.0, 0.0], radius=9.0}",
        "leader.start=[0.0, 0.0, 0.0]",
        "leader.wall_distance=9.0",
    ];
    assert!(bad(BASE, &circle).starts_with("leader.wall_distance = 9: must be < 9, "));
}

#[test]
fn fold_check_sine_either_side() {
    // 1/(A f²) = 1/(4 · 0.1²) = 25, on both sides of a sine.
    let wall = "wall={shape=\"sine\", offset=5.0, amplitude=4.0, frequency=0.1, x_range=[-20.0, 200.0]}";
    for start in ["leader.start=[15.707963, 1.0, 0.0]", "leader.start=[15.707963, 20.0, 0.0]"] {
        let msg = bad(BASE, &[wall, start, "leader.wall_distance=25.0"]);
        assert_eq!(
            msg,
            "leader.wall_distance = 25: must be < 25, the wall's smallest radius of curvature on \
             the robot's side (the offset path would fold)"
        );
        overridden(BASE, &[wall, start, "leader.wall_distance=24.0"]).unwrap();
    }
}

// ---------------------------------------------------------------------------------------------
// Overrides

#[test]
fn override_number_string_array() {
    let (s, as_run) = load(
        "straight-wall",
        &["formation.spacing=3".into(), "name=\"renamed\"".into(), "leader.start=[1.0, -2.0, 0.25]".into()],
        None,
    )
    .unwrap();
    assert_eq!(s.formation.spacing, 3.0); // a TOML integer is accepted for a float key
    assert_eq!(s.name, "renamed");
    assert_eq!(s.leader.start, Pose::new(1.0, -2.0, 0.25));
    assert!(as_run.contains("spacing = 3\n"), "{as_run}");
    assert_eq!(Scenario::from_toml_str(&as_run).unwrap(), s);
}

#[test]
fn override_inline_table_replaces_the_wall() {
    let (s, as_run) =
        load("paper-convex", &["wall={shape=\"circle\",center=[0.0,12.0],radius=9.0}".into()], None).unwrap();
    assert_eq!(s.wall, Some(WallShape::Circle { center: Vec2::new(0.0, 12.0), radius: 9.0 }));
    assert!(!as_run.contains("semi_axes"), "the old wall's keys are gone: {as_run}");
    assert_eq!(Scenario::from_toml_str(&as_run).unwrap(), s);
}

#[test]
fn override_creates_missing_tables() {
    let (s, as_run) = load(
        "straight-wall",
        &["actuators.wheel_base=0.3".into(), "actuators.max_wheel_speed=2.0".into()],
        None,
    )
    .unwrap();
    let a = s.actuators.unwrap();
    assert_eq!((a.wheel_base, a.max_wheel_speed), (0.3, 2.0));
    assert!(as_run.contains("[actuators]"), "{as_run}");
    assert_eq!(Scenario::from_toml_str(&as_run).unwrap(), s);
}

#[test]
fn overrides_apply_in_order_and_seed_last() {
    let (s, as_run) = load(
        "straight-wall",
        &["seed=3".into(), "formation.spacing=3".into(), "formation.spacing=4".into()],
        Some(42),
    )
    .unwrap();
    assert_eq!((s.seed, s.formation.spacing), (42, 4.0));
    assert!(as_run.contains("seed = 42\n"), "{as_run}");
    let msg = message(load("straight-wall", &[], Some(u64::MAX)).map(|r| r.0));
    assert_eq!(
        msg,
        "override `seed=18446744073709551615`: seed must be in 0..=9223372036854775807 (TOML integers are signed 64-bit)"
    );
}

#[test]
fn override_bad_value_says_strings_need_quotes() {
    let err = overridden(BASE, &["name=renamed"]).unwrap_err();
    assert!(matches!(&err, ScenarioError::Override { arg, .. } if arg == "name=renamed"));
    let msg = err.to_string();
    assert!(msg.starts_with("override `name=renamed`: `renamed` is not a TOML value"), "{msg}");
    assert!(msg.contains("strings need quotes"), "{msg}");
    assert!(!msg.contains('\n'));
    assert!(bad(BASE, &["formation.spacing"]).contains("expected key.path=value"));
    assert!(bad(BASE, &["formation..spacing=1"]).contains("is not a dotted key"));
    assert_eq!(
        bad(BASE, &["leader.start.x=1"]),
        "override `leader.start.x=1`: `leader.start` is an array, not a table"
    );
    // A value that is one TOML value only: no smuggled second key.
    assert!(bad(BASE, &["formation.spacing=3\nseed = 4"]).contains("is not a TOML value"));
}

#[test]
fn override_of_an_unknown_key_is_reported_with_its_name() {
    let msg = bad(BASE, &["formation.spacng=3"]);
    assert!(msg.contains("unknown field `spacng`"), "{msg}");
}

#[test]
fn file_sources_and_read_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mine.toml");
    std::fs::write(&path, BASE).unwrap();
    let (s, _) = load(path.to_str().unwrap(), &[], None).unwrap();
    assert_eq!(s.name, "base");
    let missing = dir.path().join("nope.toml");
    let err = load(missing.to_str().unwrap(), &[], None).unwrap_err();
    assert!(matches!(&err, ScenarioError::Read { path, .. } if *path == missing));
    let msg = err.to_string();
    assert!(msg.starts_with("cannot read scenario file `"), "{msg}");
    assert!(msg.contains("nope.toml") && msg.contains("paper-convex, paper-nonconvex, straight-wall"));
    assert!(!msg.contains('\n'));
}

// ---------------------------------------------------------------------------------------------
// The committed JSON Schema

fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn committed_schema_is_up_to_date() {
    let path = repo_root().join("scenario.schema.json");
    let generated = json_schema();
    if std::env::var_os("SWATH_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&path, &generated).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "scenario.schema.json differs from swath_sim::scenario::json_schema(); regenerate it with \
         `SWATH_BLESS=1 cargo test -p swath-sim --test scenarios committed_schema_is_up_to_date` \
         and commit the result"
    );
}

#[test]
fn schema_documents_keys_with_units_and_defaults() {
    let schema: serde_json::Value = serde_json::from_str(&json_schema()).unwrap();
    let leader = &schema["$defs"]["RawLeader"]["properties"];
    assert_eq!(leader["speed"]["default"], 1.0);
    assert!(leader["speed"]["description"].as_str().unwrap().contains("length/s"));
    // Option<T> is "may be absent", never null: TOML has no null.
    assert_eq!(leader["speed"]["type"], "number");
    let formation = &schema["$defs"]["RawFormation"]["properties"];
    assert_eq!(formation["followers"]["maximum"], 1000);
    assert_eq!(schema["properties"]["seed"]["default"], 0);
    assert_eq!(schema["additionalProperties"], false);
}

// ---------------------------------------------------------------------------------------------
// No panics from any input

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn random_text_never_panics(text in "\\PC{0,200}") {
        one_line_if_err(Scenario::from_toml_str(&text))?;
    }

    #[test]
    fn mutated_builtins_never_panic(
        which in 0usize..3,
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0u8..3), 1..8),
    ) {
        let mut bytes = builtins()[which].2.as_bytes().to_vec();
        for (at, byte, kind) in edits {
            if bytes.is_empty() {
                break;
            }
            let i = at.index(bytes.len());
            match kind {
                0 => bytes[i] = byte,
                1 => { bytes.remove(i); }
                _ => bytes.insert(i, byte),
            }
        }
        let text = String::from_utf8_lossy(&bytes);
        one_line_if_err(Scenario::from_toml_str(&text))?;
    }

    #[test]
    fn random_overrides_never_panic(
        key in "[a-z_.]{0,24}",
        value in "\\PC{0,40}",
        which in 0usize..3,
    ) {
        one_line_if_err(load_text(builtins()[which].2, &[format!("{key}={value}")], None))?;
    }

    #[test]
    fn numeric_overrides_never_panic(
        key in prop::sample::select(vec![
            "duration", "dt", "seed", "record_every", "leader.wall_distance", "leader.speed",
            "leader.fit_points", "leader.frame_min", "leader.frame_max", "formation.followers",
            "formation.spacing", "metrics.settle_time", "wall.radius", "wall.frequency",
        ]),
        value in prop_oneof![
            any::<i64>().prop_map(|v| v.to_string()),
            any::<f64>().prop_map(|v| format!("{v:?}")),
            Just("nan".to_owned()), Just("-inf".to_owned()),
        ],
        which in 0usize..3,
    ) {
        one_line_if_err(load_text(builtins()[which].2, &[format!("{key}={value}")], None))?;
    }
}

/// Any result is fine; an error must print on one line.
fn one_line_if_err<T>(result: Result<T, ScenarioError>) -> Result<(), TestCaseError> {
    if let Err(e) = result {
        let msg = e.to_string();
        prop_assert!(!msg.contains('\n'), "{:?}", msg);
    }
    Ok(())
}

/// Every coverage and mission key refuses bad values with its name and allowed range.
#[test]
fn bad_coverage_and_mission_keys_name_the_field() {
    assert_eq!(bad(BASE, &["coverage.tool_width=0.0"]), "coverage.tool_width = 0: must be > 0");
    assert_eq!(bad(BASE, &["coverage.tool_width=-2.0"]), "coverage.tool_width = -2: must be > 0");
    assert_eq!(
        bad(BASE, &["coverage.tool_width=4.0", "coverage.cell=5.0"]),
        "coverage.cell = 5: must be in [coverage.tool_width / 1000, coverage.tool_width] = [0.004, 4]"
    );
    assert_eq!(bad(BASE, &["coverage.cell=nan"]), "coverage.cell = NaN: must be finite and > 0");
    // BASE's wall is an open polyline: there is no field inside it.
    assert!(
        bad(BASE, &["coverage.region=\"wall\""])
            .starts_with("coverage.region = \"wall\": must be \"none\", or"),
        "{}",
        bad(BASE, &["coverage.region=\"wall\""])
    );
    let msg = bad(BASE, &["coverage.region=\"square\""]);
    assert!(msg.contains("coverage.region") && msg.contains("unknown variant `square`"), "{msg}");
    let msg = bad(BASE, &["coverage.width=1.0"]);
    assert!(msg.contains("unknown field `width`"), "{msg}");
    assert!(
        bad(BASE, &["mission.kind=\"field\""]).starts_with("mission.kind = \"field\": must be a closed wall")
    );
    let field = "wall={shape=\"circle\", center=[0.0, 10.0], radius=30.0}";
    assert_eq!(
        bad(BASE, &[field, "mission.kind=\"field\"", "coverage.enabled=false"]),
        "mission.kind = \"field\": must be coverage.enabled = true"
    );
    assert_eq!(
        bad(BASE, &[field, "mission.kind=\"field\"", "mission.overlap=2.0"]),
        "mission.overlap = 2: must be >= 0 and < coverage.tool_width (2)"
    );
    assert_eq!(
        bad(BASE, &[field, "mission.kind=\"field\"", "mission.max_laps=0"]),
        "mission.max_laps = 0: must be in 1..=1000"
    );
    assert_eq!(
        bad(BASE, &[field, "mission.kind=\"field\"", "coverage.tool_width=3.0", "mission.overlap=2.5"]),
        "mission.overlap = 2.5: must be >= 0 and < formation.spacing (2): later laps and passes \
         servo the last track at formation.spacing − mission.overlap"
    );
    assert_eq!(
        bad(BASE, &[field, "mission.kind=\"field\"", "mission.max_laps=1001"]),
        "mission.max_laps = 1001: must be in 1..=1000"
    );
    // A field too small for one lap of the formation: 60 across, and 80 followers 2 apart
    // (plus the leader's distance and half a tool) do not fit.
    let msg = bad(BASE, &[field, "mission.kind=\"field\"", "formation.followers=80"]);
    assert!(msg.starts_with("formation.followers = 80: must be <= "), "{msg}");
    assert!(msg.contains("the field is 60 across at its narrowest"), "{msg}");
    // A region too large for the raster cap at this cell size names the cell size it needs.
    let big = "wall={shape=\"circle\", center=[0.0, 10.0], radius=1000.0}";
    let msg = bad(BASE, &[big, "coverage.region=\"wall\"", "coverage.cell=0.01"]);
    assert!(msg.starts_with("coverage.cell = 0.01: must be >= 0.69"), "{msg}");
}
