//! `swath bench`: the workloads of `swath_sim::bench`, printed and written to `bench.json`.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::{Value, json};
use swath_sim::bench::{self, Figure, Workload};

/// Flags of `swath bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// W1, W2, W3, W4 or all.
    #[arg(long, default_value = "all", ignore_case = true, value_parser = ["W1", "W2", "W3", "W4", "all"])]
    workload: String,
    /// Threads of the parallel workloads (W2–W4), or a list such as 1,2: each round of runs
    /// then takes the counts in turn, and the scaling from the first count to each other (the
    /// median over the rounds of a run's speed over the first count's run of the same round)
    /// is printed and written. W1 always runs on one.
    #[arg(long, value_delimiter = ',', default_value = "1", value_parser = clap::value_parser!(u32).range(1..=1024))]
    threads: Vec<u32>,
    /// Control steps of each simulation (default: the size of each workload).
    #[arg(long, conflicts_with = "quick", value_parser = clap::value_parser!(u64).range(1..=1_000_000_000))]
    steps: Option<u64>,
    /// Simulations of W2 (formations of its crowd, at most 100), W3 (chains) and W4 (runs).
    #[arg(long, conflicts_with = "quick", value_parser = clap::value_parser!(u32).range(1..=100_000))]
    count: Option<u32>,
    /// Tiny sizes, for a smoke test: the figures mean little.
    #[arg(long)]
    quick: bool,
    /// Runs of each figure, for a machine whose speed swings: the median run is printed and
    /// written, with the range of all; every run must give the same digest. Default: 21 for
    /// W1 (a run of the paper case takes about 10 ms, so one alone measures a cold start and
    /// any hiccup of the machine), 1 for the others.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1000))]
    repeat: Option<u32>,
    /// W2 only: record every 100th step of the crowd into this folder (trajectory.csv,
    /// errors.csv, frames.csv, events.csv), inside the measured time: the memory figure.
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// Where to write the figures as JSON.
    #[arg(long, default_value = "bench.json")]
    out: PathBuf,
}

/// Runs of W1's figure unless `--repeat` says otherwise ([`BenchArgs::repeat`]).
const W1_REPEAT: u32 = 21;

/// A flag of `swath bench` that cannot be run as given (exit code 2, like clap's own).
#[derive(Debug)]
pub struct BadFlag(String);

impl std::fmt::Display for BadFlag {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadFlag {}

/// Returns early with a [`BadFlag`] of the formatted message.
macro_rules! bad_flag {
    ($($message:tt)*) => {
        return Err(BadFlag(format!($($message)*)).into())
    };
}

/// Runs `swath bench`.
pub fn run(args: BenchArgs, out: &mut impl Write) -> anyhow::Result<()> {
    let workloads = if args.workload.eq_ignore_ascii_case("all") {
        Workload::ALL.to_vec()
    } else {
        match Workload::from_name(&args.workload) {
            Some(w) => vec![w],
            None => bad_flag!("--workload {}: must be W1, W2, W3, W4 or all", args.workload),
        }
    };
    if args.record.is_some() && workloads != [Workload::W2] {
        bad_flag!("--record: only W2 records (every 100th step); add --workload W2");
    }
    if args.record.is_some() && args.repeat.is_some_and(|r| r > 1) {
        bad_flag!("--record runs W2 once (its memory figure): leave out --repeat");
    }
    if args.record.is_some() && args.threads.windows(2).any(|pair| pair[0] != pair[1]) {
        bad_flag!("--record runs W2 once (its memory figure): give one thread count, such as --threads 2");
    }
    if let Some(count) = args.count.filter(|&c| c as usize > bench::W2_MAX_FORMATIONS)
        && workloads.contains(&Workload::W2)
    {
        bad_flag!(
            "--count {count}: W2 takes 1..={} formations (its wall has room for no more); \
             measure W3 and W4 apart (--workload W3) for larger counts",
            bench::W2_MAX_FORMATIONS
        );
    }
    if let Some(dir) = &args.record {
        bench::check_recording_folder(dir)?;
    }
    check_out(&args.out)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    writeln!(out, "swath bench on {cores} cores ({})", cpu_model().unwrap_or_else(|| "unknown CPU".into()))?;
    let mut figures = Vec::new();
    let mut scalings = Vec::new();
    let plans: Vec<Plan> = workloads.into_iter().map(|w| Plan::of(w, &args)).collect();
    let progress = Progress::new(plans.iter().map(|p| u64::from(p.repeat) * p.threads.len() as u64).sum());
    for plan in plans {
        let w = plan.workload;
        // Round by round, every thread count in turn: a scaling is the median of ratios of
        // runs made back to back, so the machine's slow swings cancel in it.
        let mut runs: Vec<Vec<Figure>> = vec![Vec::new(); plan.threads.len()];
        for _ in 0..plan.repeat {
            for (i, &n) in plan.threads.iter().enumerate() {
                progress.running(w, n);
                let figure = match &args.record {
                    Some(dir) => bench::run_recording(w, plan.size, n, dir),
                    None => bench::run(w, plan.size, n),
                }
                .with_context(|| format!("benchmark {}", w.name()))?;
                check_digest(&figure, runs.iter().flatten())?;
                runs[i].push(figure);
                progress.ran();
            }
        }
        let plan_scalings = scalings_of(w, &plan.threads, &runs);
        for on_n in runs {
            let repeated = Repeated::of(on_n);
            progress.suspend(|| -> std::io::Result<()> {
                print_figure(out, &repeated.median, cores)?;
                if repeated.rates.count > 1 {
                    writeln!(
                        out,
                        "    median of {} runs; range {:.3e}–{:.3e} robot-steps/s",
                        repeated.rates.count, repeated.rates.min, repeated.rates.max
                    )?;
                }
                Ok(())
            })?;
            figures.push(repeated);
        }
        for s in &plan_scalings {
            progress.suspend(|| print_scaling(out, s))?;
        }
        scalings.extend(plan_scalings);
    }
    drop(progress);
    let peak = bench::peak_resident_bytes();
    let peak_text = peak.map_or_else(|| "unknown".to_string(), |b| format!("{:.1} MB", b as f64 / 1e6));
    writeln!(out, "peak resident memory of the whole bench process (VmHWM): {peak_text}")?;
    let report = json!({
        "swath_version": env!("CARGO_PKG_VERSION"),
        "unix_time": std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()),
        "cores": cores,
        "cpu": cpu_model(),
        "quick": args.quick,
        "flags": {
            "workload": args.workload,
            "threads": args.threads,
            "steps": args.steps,
            "count": args.count,
            "repeat": args.repeat,
            "record": args.record.as_ref().map(|d| d.display().to_string()),
        },
        "peak_resident_bytes": peak,
        "peak_resident": peak_text,
        "figures": figures.iter().map(|f| repeated_json(f, cores)).collect::<Result<Vec<_>, _>>()?,
        "scalings": scalings.iter().map(scaling_json).collect::<Vec<_>>(),
    });
    let mut text = serde_json::to_string_pretty(&report)?;
    text.push('\n');
    write_atomic(&args.out, &text)?;
    writeln!(out, "figures written to {}", args.out.display())?;
    Ok(())
}

fn print_figure(out: &mut impl Write, f: &Figure, cores: usize) -> std::io::Result<()> {
    let per_run = if f.workload == Workload::W4 {
        format!(", {:.2} runs/s", f.runs_per_second())
    } else {
        String::new()
    };
    writeln!(
        out,
        "{}  {} of {cores} cores  {} × {} robots × {} steps: {:.3e} robot-steps/s{per_run}  ({:.3} s, setup {:.3} s; digest {:016x})\n    {}",
        f.workload.name(),
        threads_text(f.threads),
        f.simulations,
        f.robots / f.simulations.max(1),
        f.steps,
        f.robot_steps_per_second(),
        f.wall_seconds,
        f.setup_seconds,
        f.digest,
        f.workload.description(),
    )
}

/// What `swath bench` runs of one workload: its size, thread counts (each once, in the order
/// given) and runs of each.
struct Plan {
    workload: Workload,
    size: bench::Size,
    threads: Vec<usize>,
    repeat: u32,
}

impl Plan {
    fn of(workload: Workload, args: &BenchArgs) -> Plan {
        let mut size = if args.quick { workload.quick_size() } else { workload.full_size() };
        if let Some(steps) = args.steps {
            size.steps = steps;
        }
        if let (Some(count), true) = (args.count, workload.is_parallel()) {
            size.count = count as usize;
        }
        let mut threads = Vec::new();
        if workload.is_parallel() {
            for n in args.threads.iter().map(|&n| n as usize) {
                if !threads.contains(&n) {
                    threads.push(n);
                }
            }
        } else {
            threads.push(1);
        }
        let repeat = args.repeat.unwrap_or(if workload == Workload::W1 { W1_REPEAT } else { 1 });
        Plan { workload, size, threads, repeat }
    }
}

/// Refuses `figure` when an earlier run of its workload gave another digest: on as many
/// threads, the results are not deterministic; on another count, they depend on it.
fn check_digest<'a>(figure: &Figure, earlier: impl IntoIterator<Item = &'a Figure>) -> anyhow::Result<()> {
    let differing: Vec<&Figure> = earlier.into_iter().filter(|f| f.digest != figure.digest).collect();
    // A run on as many threads that differs says more than one on another count.
    let Some(other) = differing.iter().find(|f| f.threads == figure.threads).or(differing.first()) else {
        return Ok(());
    };
    let name = figure.workload.name();
    if other.threads == figure.threads {
        bail!(
            "benchmark {name} on {}: runs gave digests {:016x} and {:016x}: the results are not deterministic",
            threads_text(figure.threads),
            other.digest,
            figure.digest
        );
    }
    bail!(
        "benchmark {name}: {} gave digest {:016x} and {} gave {:016x}: the results depend on the thread count",
        threads_text(other.threads),
        other.digest,
        threads_text(figure.threads),
        figure.digest
    )
}

/// "1 thread", "2 threads".
fn threads_text(n: usize) -> String {
    format!("{n} thread{}", if n == 1 { "" } else { "s" })
}

/// The robot-steps/s of `runs`, in the order they ran.
fn rates(runs: &[Figure]) -> Vec<f64> {
    runs.iter().map(Figure::robot_steps_per_second).collect()
}

/// The median (the upper one of an even count) and the range of some values.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Spread {
    median: f64,
    min: f64,
    max: f64,
    count: usize,
}

impl Spread {
    /// Of at least one value (`--repeat` is at least 1); NaN for none.
    fn of(mut values: Vec<f64>) -> Spread {
        values.sort_by(f64::total_cmp);
        let at = |i: Option<usize>| i.and_then(|i| values.get(i)).copied().unwrap_or(f64::NAN);
        let count = values.len();
        Spread { median: at(Some(count / 2)), min: at(Some(0)), max: at(count.checked_sub(1)), count }
    }
}

/// The runs of one figure ([`BenchArgs::repeat`]): the median run (the upper one of an even
/// count) and the spread of their robot-steps/s.
struct Repeated {
    median: Figure,
    rates: Spread,
}

impl Repeated {
    /// From at least one run (`--repeat` is at least 1).
    fn of(mut runs: Vec<Figure>) -> Repeated {
        let rates = Spread::of(rates(&runs));
        runs.sort_by(|a, b| a.robot_steps_per_second().total_cmp(&b.robot_steps_per_second()));
        let median = runs.swap_remove(runs.len() / 2);
        Repeated { median, rates }
    }
}

/// How much faster a workload ran on `to` threads than on `from`: the spread, over the
/// rounds, of the ratio of a round's two runs (made back to back).
struct Scaling {
    workload: Workload,
    from: usize,
    to: usize,
    ratios: Spread,
}

/// The scaling from `threads[0]` to each later count, from `runs[i]`, the runs on
/// `threads[i]` in the order of their rounds: a round's runs are paired.
fn scalings_of(workload: Workload, threads: &[usize], runs: &[Vec<Figure>]) -> Vec<Scaling> {
    let Some(base) = runs.first().map(|r| rates(r)) else { return Vec::new() };
    threads
        .iter()
        .zip(runs)
        .skip(1)
        .map(|(&to, on_to)| Scaling {
            workload,
            from: threads[0],
            to,
            ratios: Spread::of(base.iter().zip(rates(on_to)).map(|(b, r)| r / b).collect()),
        })
        .collect()
}

fn print_scaling(out: &mut impl Write, s: &Scaling) -> std::io::Result<()> {
    let r = &s.ratios;
    let how = if r.count > 1 {
        format!(
            "the median of {} rounds, each a run on {} and on {} back to back; range {:.2}–{:.2}×",
            r.count,
            threads_text(s.from),
            threads_text(s.to),
            r.min,
            r.max
        )
    } else {
        "one run of each, back to back".to_string()
    };
    writeln!(
        out,
        "{}  scaling {} → {}: {:.2}×  ({how})",
        s.workload.name(),
        s.from,
        threads_text(s.to),
        r.median
    )
}

fn scaling_json(s: &Scaling) -> Value {
    json!({
        "workload": s.workload.name(),
        "from_threads": s.from,
        "to_threads": s.to,
        "rounds": s.ratios.count,
        "scaling": s.ratios.median,
        "scaling_min": s.ratios.min,
        "scaling_max": s.ratios.max,
    })
}

/// A progress bar of the runs on stderr at a terminal (not in tests); nothing otherwise. It
/// is drawn only as a run starts and ends (no ticking thread to share the cores with the runs).
struct Progress(Option<ProgressBar>);

impl Progress {
    fn new(runs: u64) -> Progress {
        Progress((std::io::stderr().is_terminal() && !cfg!(test)).then(|| {
            let bar = ProgressBar::with_draw_target(Some(runs), ProgressDrawTarget::stderr());
            let style =
                ProgressStyle::with_template("bench [{elapsed_precise}] {wide_bar} {pos}/{len} runs  {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar());
            bar.set_style(style);
            bar
        }))
    }

    fn running(&self, w: Workload, threads: usize) {
        if let Some(bar) = &self.0 {
            bar.set_message(format!("{} on {}", w.name(), threads_text(threads)));
        }
    }

    fn ran(&self) {
        if let Some(bar) = &self.0 {
            bar.inc(1);
        }
    }

    /// Runs `f` (which prints) with the bar hidden.
    fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        match &self.0 {
            Some(bar) => bar.suspend(f),
            None => f(),
        }
    }
}

/// The bar goes when the bench ends, by error too, so that nothing is printed after it on its line.
impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(bar) = &self.0 {
            bar.finish_and_clear();
        }
    }
}

/// [`figure_json`] of the median run, with the number of runs and the range.
fn repeated_json(r: &Repeated, cores: usize) -> serde_json::Result<Value> {
    let mut v = figure_json(&r.median, cores)?;
    if let Value::Object(map) = &mut v {
        map.insert("repeat".into(), r.rates.count.into());
        map.insert("robot_steps_per_second_min".into(), r.rates.min.into());
        map.insert("robot_steps_per_second_max".into(), r.rates.max.into());
    }
    Ok(v)
}

fn figure_json(f: &Figure, cores: usize) -> serde_json::Result<Value> {
    let mut v = serde_json::to_value(f)?;
    if let Value::Object(map) = &mut v {
        map.insert("description".into(), f.workload.description().into());
        map.insert("cores".into(), cores.into());
        map.insert("robot_steps_per_second".into(), f.robot_steps_per_second().into());
        map.insert("runs_per_second".into(), f.runs_per_second().into());
        // As hex text: JSON readers may hold numbers as f64, which cannot hold every u64.
        map.insert("digest".into(), format!("{:016x}", f.digest).into());
    }
    Ok(v)
}

/// Refuses an `--out` that cannot be written, before anything is measured: a folder, or a
/// file in a folder that does not exist.
fn check_out(path: &Path) -> Result<(), BadFlag> {
    let bad = |why: String| Err(BadFlag(format!("--out {}: {why}", path.display())));
    // An empty path has no file name either.
    if path.file_name().is_none() {
        return bad("names no file; give a file name such as bench.json".into());
    }
    if path.is_dir() {
        return bad("is a folder; give a file name such as bench.json".into());
    }
    match path.parent().filter(|p| !p.as_os_str().is_empty()) {
        Some(parent) if parent.is_file() => bad(format!("{} is a file, not a folder", parent.display())),
        Some(parent) if !parent.is_dir() => bad(format!("the folder {} does not exist", parent.display())),
        _ => Ok(()),
    }
}

/// `model name` of /proc/cpuinfo (Linux).
fn cpu_model() -> Option<String> {
    let info = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("model name"))?;
    Some(line.split_once(':')?.1.trim().to_string())
}

/// Writes `text` to a temporary name beside `path`, then renames it into place.
fn write_atomic(path: &Path, text: &str) -> anyhow::Result<()> {
    swath_sim::record::write_atomic(path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The flags of `swath bench --workload <workload> --steps 2 --count 1 --out <out>`.
    fn small(workload: &str, out: PathBuf) -> BenchArgs {
        BenchArgs {
            workload: workload.into(),
            threads: vec![1],
            steps: Some(2),
            count: Some(1),
            quick: false,
            repeat: None,
            record: None,
            out,
        }
    }

    #[test]
    fn record_is_refused_for_other_workloads() {
        let args =
            BenchArgs { record: Some(PathBuf::from("unused")), ..small("W3", PathBuf::from("unused.json")) };
        let e = run(args, &mut Vec::new()).unwrap_err();
        assert!(format!("{e:#}").contains("--record: only W2 records"), "{e:#}");
    }

    /// `--repeat 3`: one figure, the median of three runs of the same digest, with the range
    /// around it in the text and the JSON; `--record` with it is refused.
    #[test]
    fn repeat_gives_the_median_and_the_range() {
        let dir = std::env::temp_dir().join(format!("swath-bench-repeat-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("bench.json");
        let args = BenchArgs { steps: Some(5), count: Some(2), repeat: Some(3), ..small("W3", out.clone()) };
        let mut text = Vec::new();
        run(args, &mut text).unwrap();
        let text = String::from_utf8(text).unwrap();
        assert_eq!(text.matches("W3  1 thread").count(), 1, "{text}");
        assert!(text.contains("median of 3 runs; range "), "{text}");
        let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        let f = &v["figures"][0];
        assert_eq!(f["repeat"], 3);
        let (lo, mid, hi) = (
            f["robot_steps_per_second_min"].as_f64().unwrap(),
            f["robot_steps_per_second"].as_f64().unwrap(),
            f["robot_steps_per_second_max"].as_f64().unwrap(),
        );
        assert!(lo <= mid && mid <= hi, "{lo} {mid} {hi}");
        let args = BenchArgs { repeat: Some(2), record: Some(dir.join("rec")), ..small("W2", out.clone()) };
        let e = run(args, &mut Vec::new()).unwrap_err();
        assert!(format!("{e:#}").contains("--record runs W2 once"), "{e:#}");
        let args =
            BenchArgs { threads: vec![1, 2], record: Some(dir.join("rec")), ..small("W2", out.clone()) };
        let e = run(args, &mut Vec::new()).unwrap_err();
        assert!(format!("{e:#}").contains("give one thread count"), "{e:#}");
        assert!(!dir.join("rec").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// `--threads 1,2`: a scaling line and a `scalings` entry; with one round it is the ratio
    /// of the two figures exactly, with more the median of the rounds' ratios, inside their range.
    #[test]
    fn threads_in_turn_give_the_scaling() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("bench.json");
        for repeat in [1, 3] {
            let args = BenchArgs {
                threads: vec![1, 2, 1],
                steps: Some(5),
                count: Some(4),
                repeat: Some(repeat),
                ..small("W3", out.clone())
            };
            let mut text = Vec::new();
            run(args, &mut text).unwrap();
            let text = String::from_utf8(text).unwrap();
            assert_eq!(text.matches("W3  scaling 1 → 2 threads: ").count(), 1, "{text}");
            let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
            let figures = v["figures"].as_array().unwrap();
            assert_eq!(figures.len(), 2, "one figure a thread count: {v}");
            let s = &v["scalings"][0];
            assert_eq!(
                (s["workload"].as_str(), s["from_threads"].as_u64(), s["to_threads"].as_u64()),
                (Some("W3"), Some(1), Some(2))
            );
            assert_eq!(s["rounds"], repeat);
            let rate = |f: &Value| f["robot_steps_per_second"].as_f64().unwrap();
            let (lo, mid, hi) = (
                s["scaling_min"].as_f64().unwrap(),
                s["scaling"].as_f64().unwrap(),
                s["scaling_max"].as_f64().unwrap(),
            );
            if repeat == 1 {
                assert!(text.contains("(one run of each, back to back)"), "{text}");
                let ratio = rate(&figures[1]) / rate(&figures[0]);
                assert!((mid - ratio).abs() <= 1e-12 * ratio, "{mid} against {ratio}");
                assert_eq!((lo, hi), (mid, mid));
            } else {
                assert!(
                    text.contains("the median of 3 rounds, each a run on 1 thread and on 2 threads"),
                    "{text}"
                );
                assert!(lo <= mid && mid <= hi, "{lo} {mid} {hi}");
            }
        }
    }

    /// A scaling pairs each round's runs: paired, the ratios 8, 0.5 and 2 (median 2, range
    /// 0.5–8); the runs sorted before pairing would give 2 every round.
    #[test]
    fn a_scaling_pairs_the_runs_of_each_round() {
        let f = bench::run(Workload::W3, bench::Size { steps: 3, count: 2 }, 1).unwrap();
        let at =
            |threads, rate: f64| Figure { threads, wall_seconds: f.robot_steps as f64 / rate, ..f.clone() };
        let runs = vec![vec![at(1, 1.0), at(1, 4.0), at(1, 2.0)], vec![at(2, 8.0), at(2, 2.0), at(2, 4.0)]];
        let s = scalings_of(Workload::W3, &[1, 2], &runs);
        assert_eq!(s.len(), 1);
        assert_eq!((s[0].from, s[0].to, s[0].ratios.count), (1, 2, 3));
        let r = s[0].ratios;
        for (got, want) in [(r.median, 2.0), (r.min, 0.5), (r.max, 8.0)] {
            assert!((got - want).abs() < 1e-12, "{r:?}");
        }
        assert!(scalings_of(Workload::W3, &[1], &runs[..1]).is_empty());
    }

    #[test]
    fn a_spread_is_the_upper_median_and_the_range() {
        let s = Spread::of(vec![3.0, 1.0, 5.0, 2.0]);
        assert_eq!(s, Spread { median: 3.0, min: 1.0, max: 5.0, count: 4 });
        assert_eq!(Spread::of(vec![2.5]), Spread { median: 2.5, min: 2.5, max: 2.5, count: 1 });
        let none = Spread::of(Vec::new());
        assert!(none.median.is_nan() && none.min.is_nan() && none.max.is_nan() && none.count == 0);
    }

    #[test]
    fn digests_must_agree_across_runs_and_thread_counts() {
        let f = bench::run(Workload::W3, bench::Size { steps: 3, count: 2 }, 1).unwrap();
        let same = Figure { threads: 2, ..f.clone() };
        check_digest(&f, [&f, &same]).unwrap();
        let other = Figure { digest: f.digest ^ 1, ..f.clone() };
        let e = check_digest(&other, [&f]).unwrap_err().to_string();
        assert!(e.contains("W3 on 1 thread: runs gave digests") && e.contains("not deterministic"), "{e}");
        let e = check_digest(&Figure { threads: 2, ..other.clone() }, [&f]).unwrap_err().to_string();
        assert!(
            e.contains("1 thread gave digest")
                && e.contains("2 threads gave")
                && e.contains("depend on the thread count"),
            "{e}"
        );
        // Runs on as many threads that differ are named first: the results are not deterministic.
        let third = Figure { threads: 2, digest: f.digest ^ 2, ..f.clone() };
        let e = check_digest(&third, [&f, &Figure { threads: 2, ..other }]).unwrap_err().to_string();
        assert!(e.contains("W3 on 2 threads: runs gave digests") && e.contains("not deterministic"), "{e}");
    }

    #[test]
    fn size_and_json_keys() {
        let f = bench::run(Workload::W3, bench::Size { steps: 3, count: 2 }, 1).unwrap();
        let v = figure_json(&f, 2).unwrap();
        assert_eq!(v["workload"], "W3");
        assert_eq!(v["robot_steps"], 60);
        assert_eq!(v["digest"].as_str().map(str::len), Some(16));
    }
}
