//! `swath sweep` and `swath merge` through the binary: row counts and values, resume after
//! SIGINT and SIGKILL, shards merged, thread counts, and bad experiment files.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn swath() -> Command {
    Command::new(env!("CARGO_BIN_EXE_swath"))
}

fn run(args: &[&str]) -> Output {
    swath().args(args).output().unwrap()
}

fn ok(args: &[&str]) -> String {
    let out = run(args);
    assert!(out.status.success(), "swath {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    fs::write(&path, text).unwrap();
    path
}

/// The issue's 2×3×4 grid with 5 seeds, on straight-wall shortened to 2 s (200 steps).
const GRID: &str = r#"
scenario = "straight-wall"
set = ["duration=2.0", "metrics.settle_time=1.0"]
seeds = 5
first_seed = 10
[[grid]]
key = "formation.gains.a"
values = [1.0, 2.0]
[[grid]]
key = "formation.gains.b"
from = 0.5
to = 1.5
steps = 3
[[grid]]
key = "formation.gains.c"
from = 0.5
to = 4.0
steps = 4
scale = "log"
"#;

/// The CSV as a header and rows of fields (no field here is quoted).
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    (header, lines.map(|l| l.split(',').map(String::from).collect()).collect())
}

/// The tables of a sweep folder: results.csv, and results.parquet when built with it.
fn tables(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut t = vec![("results.csv".to_string(), fs::read(dir.join("results.csv")).unwrap())];
    if let Ok(bytes) = fs::read(dir.join("results.parquet")) {
        t.push(("results.parquet".into(), bytes));
    }
    assert_eq!(t.len(), if cfg!(feature = "parquet") { 2 } else { 1 });
    t
}

#[test]
fn a_2x3x4_grid_with_5_seeds_gives_120_rows_with_their_values() {
    let tmp = tempfile::tempdir().unwrap();
    let exp = write(tmp.path(), "grid.toml", GRID);
    let out = tmp.path().join("out");
    ok(&["sweep", exp.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let (header, rows) = csv(&out.join("results.csv"));
    assert_eq!(rows.len(), 120);
    assert_eq!(
        header[..7],
        ["run", "point", "seed", "formation.gains.a", "formation.gains.b", "formation.gains.c", "error"]
    );
    // Every metric of metrics.json is a column, flattened.
    for metric in
        ["leader.wall_err.max", "followers[0].d_err.max", "followers[1].settle_time", "wall_collisions"]
    {
        assert!(header.iter().any(|h| h == metric), "{metric} in {header:?}");
    }
    let mut combos: BTreeMap<(String, String, String), Vec<u64>> = BTreeMap::new();
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row.len(), header.len());
        assert_eq!(row[0], i.to_string(), "rows sorted by run");
        assert_eq!(row[1], (i / 5).to_string(), "point = run / seeds");
        assert_eq!(row[2], (10 + i % 5).to_string(), "seed = first_seed + replicate");
        assert_eq!(row[6], "", "no error");
        combos
            .entry((row[3].clone(), row[4].clone(), row[5].clone()))
            .or_default()
            .push(row[2].parse().unwrap());
    }
    // 24 points, each with seeds 10..=14; the last axis varies fastest; the log axis doubles
    // from 0.5 to 4 and its interior values read as written.
    assert_eq!(combos.len(), 24);
    assert!(combos.values().all(|s| s == &[10, 11, 12, 13, 14]));
    let values = |k: usize| {
        let mut v: Vec<&str> = rows.iter().map(|r| r[k].as_str()).collect();
        v.dedup();
        v.sort();
        v.dedup();
        v
    };
    assert_eq!(values(3), ["1.0", "2.0"]);
    assert_eq!(values(4), ["0.5", "1.0", "1.5"]);
    assert_eq!(values(5), ["0.5", "1.0", "2.0", "4.0"]);
    assert_eq!(
        (&rows[0][3..6], &rows[5][3..6]),
        (&["1.0", "0.5", "0.5"].map(String::from)[..], &["1.0", "0.5", "1.0"].map(String::from)[..])
    );
    // The folder repeats the experiment by itself, and a rerun resumes with nothing to do.
    let again = ok(&["sweep", out.join("experiment.toml").to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(again.contains("120 runs (120 resumed, 0 run now"), "{again}");
    // Timings are apart from the table.
    assert_eq!(fs::read_to_string(out.join("timings.csv")).unwrap().lines().count(), 121);
}

#[test]
fn three_shards_merged_equal_the_unsharded_sweep_on_one_and_two_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let exp = write(
        tmp.path(),
        "mc.toml",
        &format!(
            "{GRID}\n[random]\nsamples = 2\nseed = 3\n[[random.axis]]\nkey = \"formation.initial_offsets[0][1]\"\ndistribution = \"uniform\"\nlow = -0.5\nhigh = 0.5\n"
        ),
    );
    let exp = exp.to_str().unwrap();
    let dir = |name: &str| tmp.path().join(name).to_str().unwrap().to_owned();
    ok(&["sweep", exp, "--out", &dir("one"), "--threads", "1"]);
    ok(&["sweep", exp, "--out", &dir("two"), "--threads", "2"]);
    assert_eq!(tables(&tmp.path().join("one")), tables(&tmp.path().join("two")), "1 and 2 threads");
    for k in 1..=3 {
        ok(&["sweep", exp, "--out", &dir(&format!("shard{k}")), "--shard", &format!("{k}/3")]);
    }
    let (_, shard2) = csv(&tmp.path().join("shard2/results.csv"));
    assert_eq!(shard2.len(), 80, "240 runs, round-robin");
    assert!(shard2.iter().all(|r| r[0].parse::<u64>().unwrap() % 3 == 1));
    // A merge with a shard missing says how many runs it lacks, and writes nothing.
    let partial = run(&["merge", &dir("shard1"), &dir("shard3"), "--out", &dir("merged")]);
    assert_eq!(partial.status.code(), Some(2));
    let err = String::from_utf8_lossy(&partial.stderr);
    assert!(err.contains("80 of 240 runs have no record") && err.contains("first: run 1"), "{err}");
    assert!(!tmp.path().join("merged").exists());
    ok(&["merge", &dir("shard1"), &dir("shard2"), &dir("shard3"), "--out", &dir("merged")]);
    assert_eq!(tables(&tmp.path().join("merged")), tables(&tmp.path().join("one")), "merged = unsharded");
    let (header, rows) = csv(&tmp.path().join("one/results.csv"));
    let k = header.iter().position(|h| h == "formation.initial_offsets[0][1]").unwrap();
    let draws: Vec<f64> = rows.iter().map(|r| r[k].parse().unwrap()).collect();
    assert!(draws.iter().all(|x| (-0.5..0.5).contains(x)));
    // Two samples per grid point, the same at every grid point, each with the 5 seeds.
    assert_eq!(draws[0], draws[10]);
    assert_ne!(draws[0], draws[5]);
}

/// Kills a sweep with `signal` once a few runs are recorded, checks that nothing is
/// half-written, reruns it, and compares with an uninterrupted sweep. SIGINT is caught (the
/// sweep stops between runs); SIGKILL cannot be.
fn killed_and_resumed_equals_uninterrupted(signal: &str) {
    let tmp = tempfile::tempdir().unwrap();
    // 400 runs of 1 000 steps: seconds on one thread, so the signal lands mid-sweep.
    let exp = write(
        tmp.path(),
        "kill.toml",
        "scenario = \"paper-convex\"\nset = [\"duration=10.0\", \"metrics.settle_time=5.0\"]\nseeds = 400\n",
    );
    let exp = exp.to_str().unwrap();
    let reference = tmp.path().join("reference");
    ok(&["sweep", exp, "--out", reference.to_str().unwrap(), "--threads", "2"]);

    let out = tmp.path().join("out");
    let child = swath()
        .args(["sweep", exp, "--out", out.to_str().unwrap(), "--threads", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let records = |dir: &Path| -> usize {
        fs::read_dir(dir.join("runs"))
            .map_or(0, |d| d.flatten().filter(|e| !e.file_name().to_string_lossy().starts_with('.')).count())
    };
    // Waits for progress, not for a time: the bound only keeps a broken build from hanging.
    let start = Instant::now();
    while records(&out) < 3 && start.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(10));
    }
    let killed = Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
    assert!(killed.success());
    let output = child.wait_with_output().unwrap();
    assert!(!output.status.success(), "the sweep was killed before it finished ({signal})");
    let done = records(&out);
    if signal == "-INT" {
        // Caught: the run in flight is finished and recorded, and the sweep says how to resume.
        assert_eq!(output.status.code(), Some(130));
        let err = String::from_utf8_lossy(&output.stderr);
        let expected =
            format!("interrupted with {done} of 400 runs recorded; run the same command again to resume");
        assert!(err.contains(&expected), "{err}");
    }
    assert!((3..400).contains(&done), "{done} records");
    // Nothing half-written: no table yet, and every record is whole.
    assert!(!out.join("results.csv").exists());
    for entry in fs::read_dir(out.join("runs")).unwrap().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if !name.starts_with('.') {
            let text = fs::read_to_string(entry.path()).unwrap();
            assert!(serde_json::from_str::<serde_json::Value>(&text).is_ok(), "{name} is whole");
        }
    }
    let rerun = ok(&["sweep", exp, "--out", out.to_str().unwrap(), "--threads", "2"]);
    assert!(rerun.contains(&format!("400 runs ({done} resumed, {} run now", 400 - done)), "{rerun}");
    assert_eq!(tables(&out), tables(&reference));
    let (_, rows) = csv(&out.join("results.csv"));
    assert_eq!(rows.len(), 400, "no row duplicated");
    assert!(
        fs::read_dir(out.join("runs"))
            .unwrap()
            .flatten()
            .all(|e| !e.file_name().to_string_lossy().starts_with('.'))
    );
}

#[test]
fn a_sweep_killed_by_sigint_resumes_to_the_uninterrupted_table() {
    killed_and_resumed_equals_uninterrupted("-INT");
}

#[test]
fn a_sweep_killed_by_sigkill_resumes_to_the_uninterrupted_table() {
    killed_and_resumed_equals_uninterrupted("-KILL");
}

/// Bad input: exit code 2, one line naming the key and what is allowed, no output folder.
#[test]
fn bad_experiment_files_name_the_key_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let base = "scenario = \"straight-wall\"\nset = [\"duration=2.0\", \"metrics.settle_time=1.0\"]\n";
    let cases: &[(&str, &str)] = &[
        (
            "[[grid]]\nkey = \"formation.spacng\"\nvalues = [1.0]\n",
            "grid[0] (formation.spacng = 1.0, value 0): formation.spacng: unknown field `spacng`",
        ),
        (
            "[[grid]]\nkey = \"formation.spacing\"\nvalues = []\n",
            "grid[0].values: empty; give at least one value",
        ),
        (
            "[[grid]]\nkey = \"formation.spacing\"\nfrom = 1.0\nto = 2.0\nsteps = 0\n",
            "grid[0].steps = 0: must be in 1..=1000000",
        ),
        (
            "[[grid]]\nkey = \"formation.spacing\"\nfrom = 0.0\nto = 2.0\nsteps = 3\nscale = \"log\"\n",
            "grid[0].from = 0.0: must be > 0 with scale = \"log\"",
        ),
        (
            "[[grid]]\nkey = \"formation.spacing\"\nvalues = [-1.0]\n",
            "grid[0] (formation.spacing = -1.0, value 0): formation.spacing = -1: must be > 0",
        ),
        (
            "[[grid]]\nkey = \"formation.spacing\"\nvalues = [1.0]\nsteps = 2\n",
            "grid[0]: give either values or from, to and steps, not both",
        ),
        ("seeds = 0\n", "seeds = 0: must be in 1..=100000000"),
        ("gird = 1\n", "unknown field `gird`"),
        (
            "[random]\nsamples = 2\n[[random.axis]]\nkey = \"formation.spacing\"\ndistribution = \"uniform\"\nlow = 1.0\n",
            "random.axis[0].high: missing, required by distribution = \"uniform\"",
        ),
        (
            "[random]\nsamples = 2\n[[random.axis]]\nkey = \"formation.spacing\"\ndistribution = \"beta\"\n",
            "random.axis[0].distribution = \"beta\": must be \"uniform\", \"log-uniform\", \"normal\" or \"choice\"",
        ),
        (
            "[[grid]]\nkey = \"seed\"\nvalues = [1]\n",
            "grid[0].key: `seed` is set by `seeds` and `first_seed`",
        ),
    ];
    for (i, (extra, expected)) in cases.iter().enumerate() {
        let exp = write(tmp.path(), &format!("bad{i}.toml"), &format!("{base}{extra}"));
        let out = tmp.path().join(format!("out{i}"));
        let r = run(&["sweep", exp.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{extra}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(expected), "{extra}:\n{err}\nexpected: {expected}");
        assert!(!out.exists(), "nothing written for {extra}");
    }
    let good = write(tmp.path(), "good.toml", base);
    let out = tmp.path().join("shard");
    let r = run(&["sweep", good.to_str().unwrap(), "--out", out.to_str().unwrap(), "--shard", "4/3"]);
    assert_eq!(r.status.code(), Some(2));
    assert_eq!(
        String::from_utf8_lossy(&r.stderr),
        "error: --shard 4/3: K must be in 1..=3 (shards are numbered from 1)\n"
    );
    assert!(!out.exists());
    // Another experiment into a folder that holds one: refused, the folder left as it was.
    ok(&["sweep", good.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let other = write(tmp.path(), "other.toml", &format!("{base}seeds = 2\n"));
    let r = run(&["sweep", other.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("holds another experiment"));
    assert_eq!(csv(&out.join("results.csv")).1.len(), 1);
}

/// A sweep into a folder that another sweep holds (here: this test holding its lock) is refused
/// and changes nothing; once the lock is released the same sweep runs, and leaves no lock file.
#[test]
fn a_second_sweep_into_a_busy_folder_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let exp = write(
        tmp.path(),
        "e.toml",
        "scenario = \"straight-wall\"\nset = [\"duration=1.0\", \"metrics.settle_time=0.5\"]\n",
    );
    let out = tmp.path().join("out");
    let args = ["sweep", exp.to_str().unwrap(), "--out", out.to_str().unwrap()];
    ok(&args);
    let before = tables(&out);
    let lock_path = out.join(".swath-sweep.lock");
    assert!(!lock_path.exists(), "the lock file is removed when the sweep ends");
    let held = fs::File::create(&lock_path).unwrap();
    held.try_lock().unwrap();
    for args in [&args[..], &["merge", out.to_str().unwrap(), "--out", out.to_str().unwrap()]] {
        let r = run(args);
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains("another swath sweep or merge is writing to this folder"), "{err}");
        assert_eq!(tables(&out), before);
    }
    drop(held);
    ok(&args);
    assert_eq!(tables(&out), before);
}

/// The smallest built-in study runs and draws its figure (the others take longer than a test
/// should; swath-sweep's tests check that their files validate).
#[test]
fn the_excitation_study_runs_and_draws_its_figure() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("excitation");
    let stdout = ok(&["study", "excitation", "--out", out.to_str().unwrap()]);
    assert!(stdout.contains("excitation: 9 runs"), "{stdout}");
    let png = fs::read(out.join("excitation.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(fs::read_to_string(out.join("excitation.svg")).unwrap().contains("leader speed"));
    // The slow root ≈ −b v²/c: at the lowest speed Δd has not settled, at v = 1 it has.
    let (header, rows) = csv(&out.join("results.csv"));
    let k = header.iter().position(|h| h == "followers[0].settle_time").unwrap();
    assert_eq!(rows[0][k], "", "v = 0.01 never settles");
    assert_ne!(rows[8][k], "", "v = 1 settles");
}
