//! `swath bench`: the workloads of `swath_sim::bench`, printed and written to `bench.json`.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde_json::{Value, json};
use swath_sim::bench::{self, Figure, Workload};

/// Flags of `swath bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// W1, W2, W3, W4 or all.
    #[arg(long, default_value = "all", ignore_case = true, value_parser = ["W1", "W2", "W3", "W4", "all"])]
    workload: String,
    /// Threads of the parallel workloads (W2–W4), or a list such as 1,2 to run each count in
    /// turn; W1 always runs on one.
    #[arg(long, value_delimiter = ',', default_value = "1", value_parser = clap::value_parser!(u32).range(1..=1024))]
    threads: Vec<u32>,
    /// Control steps of each simulation (default: the size of each workload).
    #[arg(long, conflicts_with = "quick", value_parser = clap::value_parser!(u64).range(1..=1_000_000_000))]
    steps: Option<u64>,
    /// Simulations of W2 (formations of its crowd, at most 100), W3 (chains) and W4 (runs).
    #[arg(long, conflicts_with = "quick", value_parser = clap::value_parser!(u32).range(1..))]
    count: Option<u32>,
    /// Tiny sizes, for a smoke test: the figures mean little.
    #[arg(long)]
    quick: bool,
    /// W2 only: record every 100th step of the crowd into this folder (trajectory.csv,
    /// errors.csv, frames.csv, events.csv), inside the measured time: the memory figure.
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// Where to write the figures as JSON.
    #[arg(long, default_value = "bench.json")]
    out: PathBuf,
}

/// Runs `swath bench`.
pub fn run(args: BenchArgs, out: &mut impl Write) -> anyhow::Result<()> {
    let workloads = if args.workload.eq_ignore_ascii_case("all") {
        Workload::ALL.to_vec()
    } else {
        match Workload::from_name(&args.workload) {
            Some(w) => vec![w],
            None => bail!("--workload {}: must be W1, W2, W3, W4 or all", args.workload),
        }
    };
    if args.record.is_some() && workloads != [Workload::W2] {
        bail!("--record: only W2 records (every 100th step); add --workload W2");
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    writeln!(out, "swath bench on {cores} cores ({})", cpu_model().unwrap_or_else(|| "unknown CPU".into()))?;
    let mut figures = Vec::new();
    for w in workloads {
        let mut size = if args.quick { w.quick_size() } else { w.full_size() };
        if let Some(steps) = args.steps {
            size.steps = steps;
        }
        if let (Some(count), true) = (args.count, w.is_parallel()) {
            size.count = count as usize;
        }
        let mut threads: Vec<usize> =
            if w.is_parallel() { args.threads.iter().map(|&n| n as usize).collect() } else { vec![1] };
        threads.dedup();
        for n in threads {
            let figure = match &args.record {
                Some(dir) => bench::run_recording(w, size, n, dir),
                None => bench::run(w, size, n),
            }
            .with_context(|| format!("benchmark {}", w.name()))?;
            print_figure(out, &figure, cores)?;
            figures.push(figure);
        }
    }
    let peak = bench::peak_resident_bytes();
    let peak_text = peak.map_or_else(|| "unknown".to_string(), |b| format!("{:.1} MB", b as f64 / 1e6));
    writeln!(out, "peak resident memory of the whole bench process (VmHWM): {peak_text}")?;
    let report = json!({
        "swath_version": env!("CARGO_PKG_VERSION"),
        "cores": cores,
        "cpu": cpu_model(),
        "quick": args.quick,
        "peak_resident_bytes": peak,
        "peak_resident": peak_text,
        "figures": figures.iter().map(|f| figure_json(f, cores)).collect::<Result<Vec<_>, _>>()?,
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
        "{}  {} thread{} of {cores} cores  {} × {} robots × {} steps: {:.3e} robot-steps/s{per_run}  ({:.3} s, setup {:.3} s; digest {:016x})\n    {}",
        f.workload.name(),
        f.threads,
        if f.threads == 1 { "" } else { "s" },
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

    #[test]
    fn record_is_refused_for_other_workloads() {
        let args = BenchArgs {
            workload: "W3".into(),
            threads: vec![1],
            steps: Some(2),
            count: Some(1),
            quick: false,
            record: Some(PathBuf::from("unused")),
            out: PathBuf::from("unused.json"),
        };
        let e = run(args, &mut Vec::new()).unwrap_err();
        assert!(format!("{e:#}").contains("--record: only W2 records"), "{e:#}");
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
