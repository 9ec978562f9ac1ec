//! `swath sweep`, `swath merge` and `swath study`: flags, progress and printing over swath-sweep.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use swath_sweep::{Experiment, Progress, Shard, SweepOptions, SweepSummary};

/// Flags of `swath sweep`.
#[derive(clap::Args)]
pub struct SweepArgs {
    /// The experiment file (format: docs/experiments.md).
    experiment: PathBuf,
    /// Output folder (default: `sweeps/<experiment name>`). Rerunning into it resumes.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: one per core).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    threads: Option<u32>,
    /// Run only shard K of N (1-based, round-robin over the runs), e.g. --shard 2/3.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
}

/// Flags of `swath merge`.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// Sweep folders of shards of one experiment.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder of the merged sweep.
    #[arg(long, default_value = "merged")]
    out: PathBuf,
}

/// The threads to use: as asked, or one per core.
pub fn threads(asked: Option<u32>) -> usize {
    asked.map_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()), |n| n as usize)
}

/// The flag that SIGINT (Ctrl-C) and SIGTERM (what Slurm sends at a job's time limit) set: a
/// sweep then starts no further run, lets the runs in flight finish and be recorded, and exits
/// with [`swath_sweep::SweepError::Interrupted`]. A second signal exits at once, with status
/// 130, as an unhandled one would. Installed once per process.
pub fn stop_on_signals() -> anyhow::Result<&'static AtomicBool> {
    static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    if let Some(stop) = STOP.get() {
        return Ok(stop);
    }
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // The exit is registered first, so it sees the flag before the first signal sets it.
        signal_hook::flag::register_conditional_shutdown(signal, 130, Arc::clone(&stop))
            .context("installing the signal handler")?;
        signal_hook::flag::register(signal, Arc::clone(&stop)).context("installing the signal handler")?;
    }
    Ok(STOP.get_or_init(|| stop))
}

/// Runs `swath sweep`.
pub fn sweep(args: SweepArgs, out: &mut impl Write) -> anyhow::Result<()> {
    let shard = match &args.shard {
        Some(s) => s.parse::<Shard>()?,
        None => Shard::ALL,
    };
    let experiment = Experiment::load(&args.experiment)?;
    let dir = args.out.unwrap_or_else(|| PathBuf::from("sweeps").join(&experiment.name));
    let options = SweepOptions { threads: threads(args.threads), shard, stop: Some(stop_on_signals()?) };
    let summary = run_with_progress(&experiment, &dir, &options, "swath sweep")?;
    print_summary(out, &experiment.name, &dir, &summary, shard)
}

/// Runs a sweep with a progress bar on stderr (plain lines when stderr is not a terminal).
pub fn run_with_progress(
    experiment: &Experiment,
    dir: &Path,
    options: &SweepOptions,
    label: &str,
) -> anyhow::Result<SweepSummary> {
    let reporter = Reporter::new(label);
    let summary = swath_sweep::sweep(experiment, dir, options, &|p| reporter.report(p))
        .with_context(|| format!("sweeping {} into {}", experiment.name, dir.display()));
    reporter.finish();
    summary
}

fn print_summary(
    out: &mut impl Write,
    name: &str,
    dir: &Path,
    s: &SweepSummary,
    shard: Shard,
) -> anyhow::Result<()> {
    let shard = if shard == Shard::ALL { String::new() } else { format!(" (shard {shard})") };
    writeln!(
        out,
        "{name}{shard}: {} runs ({} resumed, {} run now in {:.2} s, {} failed) -> {}",
        s.runs,
        s.resumed,
        s.ran,
        s.wall_clock_seconds,
        s.failed,
        dir.display()
    )?;
    for path in &s.written {
        writeln!(out, "{}", path.display())?;
    }
    Ok(())
}

/// Runs `swath merge`.
pub fn merge(args: MergeArgs, out: &mut impl Write) -> anyhow::Result<()> {
    let summary = swath_sweep::merge(&args.dirs, &args.out)?;
    writeln!(
        out,
        "merged {} folders: {} runs ({} failed) -> {}",
        args.dirs.len(),
        summary.runs,
        summary.failed,
        args.out.display()
    )?;
    for path in &summary.written {
        writeln!(out, "{}", path.display())?;
    }
    Ok(())
}

/// A progress bar with rate and ETA at a terminal; otherwise a plain line at most every 5 s.
struct Reporter {
    label: String,
    bar: Option<ProgressBar>,
    plain: Mutex<Plain>,
}

struct Plain {
    total: u64,
    done: u64,
    resumed: u64,
    failed: u64,
    start: Instant,
    last: Instant,
}

impl Reporter {
    fn new(label: &str) -> Reporter {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
            let style = ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} runs  {per_sec}  ETA {eta}  {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar());
            bar.set_style(style);
            bar.set_prefix(label.to_owned());
            bar
        });
        let now = Instant::now();
        Reporter {
            label: label.to_owned(),
            bar,
            plain: Mutex::new(Plain { total: 0, done: 0, resumed: 0, failed: 0, start: now, last: now }),
        }
    }

    fn report(&self, p: Progress) {
        let Ok(mut s) = self.plain.lock() else { return };
        match p {
            Progress::Start { total, done } => {
                (s.total, s.done, s.resumed) = (total, done, done);
                s.start = Instant::now();
                if let Some(bar) = &self.bar {
                    bar.set_length(total);
                    bar.set_position(done);
                    bar.reset_eta();
                } else {
                    eprintln!("{}: {total} runs, {done} already done", self.label);
                }
            }
            Progress::Finished { failed, .. } => {
                s.done += 1;
                s.failed += u64::from(failed);
                if let Some(bar) = &self.bar {
                    bar.inc(1);
                    if s.failed > 0 {
                        bar.set_message(format!("{} failed", s.failed));
                    }
                } else if s.last.elapsed() >= Duration::from_secs(5) || s.done == s.total {
                    s.last = Instant::now();
                    let elapsed = s.start.elapsed().as_secs_f64();
                    let made = (s.done - s.resumed) as f64;
                    let rate = if elapsed > 0.0 { made / elapsed } else { 0.0 };
                    let eta = if rate > 0.0 { (s.total - s.done) as f64 / rate } else { 0.0 };
                    eprintln!(
                        "{}: {}/{} runs ({:.0} %), {rate:.2} runs/s, ETA {eta:.0} s, {} failed",
                        self.label,
                        s.done,
                        s.total,
                        100.0 * s.done as f64 / s.total.max(1) as f64,
                        s.failed
                    );
                }
            }
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish();
        }
    }
}
