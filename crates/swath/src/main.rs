//! `swath`: command-line glue over swath-sim. Flag parsing, printing and exit codes only.

use std::io::{self, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use swath_plot::PlotError;
use swath_sim::record::{RunError, RunOptions, run_to_dir_with};
use swath_sim::scenario::{self, ScenarioError};
use swath_view::ViewError;

mod bench_cmd;
mod study_cmd;
mod sweep_cmd;

/// Multi-robot parallel formation keeping and terrain servoing with limited sensor information
/// (after Gustavi, Hu and Karasalo, IFAC 2005).
#[derive(Parser)]
#[command(name = "swath", version, arg_required_else_help = true)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario and write its trajectory, errors, frames and metrics to a folder.
    Run {
        /// A scenario file, or the name of a built-in (see `swath scenarios`).
        #[arg(default_value = "paper-convex")]
        scenario: String,
        /// Output folder (default: `runs/<scenario name>`). Replaced if it holds a previous run.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace the value at a dotted key with a TOML value before validation,
        /// e.g. --set formation.spacing=3 or --set 'wall={shape="circle",center=[0.0,12.0],radius=9.0}';
        /// an index picks an entry of an existing array: `--set formation.initial_offsets[0][1]=0.5`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Replace the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Also record debug.csv: the leader's sensor hits, fitted path and virtual vehicle
        /// (for `swath view`).
        #[arg(long)]
        debug: bool,
    },
    /// Draw a run's figures (paths, semi-local frames, formation errors, coverage map) as SVG and PNG.
    Plot {
        /// A folder written by `swath run`.
        run_dir: PathBuf,
        /// Where to write the figures (default: the run folder itself).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Reproduce the paper's simulations: run its two cases (the Euler-stepped built-ins), draw its
    /// Fig. 7 to 12 as SVG and PNG, and write a self-contained report.html, into one folder.
    Reproduce {
        /// Output folder. Replaced if it holds a previous reproduction.
        #[arg(long, default_value = "reproduce")]
        out: PathBuf,
    },
    /// List the built-in scenarios.
    Scenarios,
    /// Validate a scenario (file or built-in) without running it.
    Check {
        /// A scenario file, or the name of a built-in.
        scenario: String,
        /// Overrides, as for `run`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
    },
    /// Print the JSON Schema of scenario files.
    Schema,
    /// Write a run's viewer: one self-contained HTML page to open offline, play and scrub.
    View {
        /// A folder written by `swath run` (`swath run --debug` adds sensor rays, fit and
        /// virtual vehicle).
        run_dir: PathBuf,
        /// The page to write (default: `<run-dir>/view.html`).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Animate a run as a GIF: at most 300 frames, 160 to 1280 pixels wide.
    Animate {
        /// A folder written by `swath run`.
        run_dir: PathBuf,
        /// The GIF to write.
        #[arg(long)]
        gif: PathBuf,
        /// Frames per second, 1 to 50.
        #[arg(long, default_value_t = 10)]
        fps: u32,
        /// Width in pixels; the height follows the scene (0.4 to 1 times the width).
        #[arg(long, default_value_t = 640)]
        width: u32,
        /// Start, seconds of run time (default: the start of the run).
        #[arg(long)]
        from: Option<f64>,
        /// End, seconds of run time (default: the end of the run).
        #[arg(long)]
        to: Option<f64>,
        /// Seconds of run time per second of GIF (default: the span in 12 s).
        #[arg(long)]
        speed: Option<f64>,
    },
    /// Measure the workloads of issue 5 (robot-steps/s, runs/s) and write them to bench.json.
    Bench(bench_cmd::BenchArgs),
    /// Run an experiment (a parameter sweep, Monte Carlo): one row per run in results.csv and
    /// results.parquet; rerun to resume; --shard K/N for a cluster (docs/experiments.md).
    Sweep(sweep_cmd::SweepArgs),
    /// Join the folders of a sharded sweep into one, with the table of an unsharded sweep.
    Merge(sweep_cmd::MergeArgs),
    /// Run a built-in study (experiments/*.toml: gains, noise, initial-offset, excitation) and
    /// draw its figure as SVG and PNG.
    Study(study_cmd::StudyArgs),
}

/// Exit code for bad input (a scenario or flag that does not validate), as clap uses.
const EXIT_BAD_INPUT: u8 = 2;

/// Exit code of a sweep stopped by SIGINT or SIGTERM (128 + SIGINT, as a shell reports Ctrl-C).
const EXIT_INTERRUPTED: u8 = 130;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli, &mut io::stdout().lock()) {
        Ok(()) => ExitCode::SUCCESS,
        // Only writes to stdout return a bare `io::Error` (everything else carries its own type
        // or a context): a reader that stopped early (`swath schema | head`) is not a failure.
        Err(err)
            if err.downcast_ref::<io::Error>().is_some_and(|e| e.kind() == io::ErrorKind::BrokenPipe) =>
        {
            ExitCode::SUCCESS
        }
        Err(err) => {
            eprintln!("error: {}", one_line(&err));
            let bad_input = err.chain().any(|e| {
                e.downcast_ref::<ScenarioError>().is_some()
                    || e.downcast_ref::<bench_cmd::BadFlag>().is_some()
                    || e.downcast_ref::<swath_sim::bench::BenchError>().is_some_and(|e| e.is_bad_input())
                    || e.downcast_ref::<swath_sweep::SweepError>()
                        .is_some_and(swath_sweep::SweepError::is_bad_input)
                    || e.downcast_ref::<ViewError>().is_some_and(ViewError::is_bad_input)
                    || e.downcast_ref::<RunError>().is_some_and(RunError::is_bad_input)
                    || matches!(
                        e.downcast_ref::<swath_plot::reproduce::ReproduceError>(),
                        Some(swath_plot::reproduce::ReproduceError::NotAReproduction(_))
                    )
                    || matches!(
                        e.downcast_ref::<PlotError>(),
                        Some(
                            PlotError::Missing { .. }
                                | PlotError::Csv { .. }
                                | PlotError::Scenario { .. }
                                | PlotError::Wall { .. }
                        )
                    )
            });
            let interrupted = err.chain().any(|e| {
                matches!(
                    e.downcast_ref::<swath_sweep::SweepError>(),
                    Some(swath_sweep::SweepError::Interrupted { .. })
                )
            });
            ExitCode::from(if interrupted {
                EXIT_INTERRUPTED
            } else if bad_input {
                EXIT_BAD_INPUT
            } else {
                1
            })
        }
    }
}

/// The error and its causes as one line, `context: error: cause`, like anyhow's `{:#}`, but
/// without a cause whose text is already in the line: some errors (`ScenarioError::Read`,
/// `RunError::Io`) print their source in their own message and also return it as `source()`.
fn one_line(err: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line.lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join("; ")
}

fn run(cli: Cli, out: &mut impl Write) -> anyhow::Result<()> {
    match cli.command {
        Cmd::Run { scenario: source, out: dir, overrides, seed, debug } => {
            let (scenario, as_run) = scenario::load(&source, &overrides, seed)?;
            let dir = dir.unwrap_or_else(|| PathBuf::from("runs").join(&scenario.name));
            let name = scenario.name.clone();
            let mission = scenario.mission.is_some();
            let result = run_to_dir_with(scenario, &as_run, &dir, RunOptions { debug })
                .with_context(|| format!("running {name}"))?;
            print_summary(out, &result, mission)?;
        }
        Cmd::Plot { run_dir, out: dir } => {
            let dir = dir.unwrap_or_else(|| run_dir.clone());
            let written = swath_plot::plot_run(&run_dir, &dir, &swath_plot::PlotOptions::default())?;
            for path in written {
                writeln!(out, "{}", path.display())?;
            }
        }
        Cmd::Reproduce { out: dir } => {
            // Progress only for a person watching; stdout lists the files written.
            let watched = std::io::IsTerminal::is_terminal(&io::stderr());
            let mut progress = |line: &str| {
                if watched {
                    eprintln!("swath reproduce: {line}");
                }
            };
            let written = swath_plot::reproduce::reproduce(&dir, &mut progress)
                .context("reproducing the paper's simulations")?;
            for path in written {
                writeln!(out, "{}", path.display())?;
            }
        }
        Cmd::Scenarios => {
            for (name, description, _) in scenario::builtins() {
                writeln!(out, "{name:<18} {description}")?;
            }
        }
        Cmd::Check { scenario: source, overrides } => {
            let (scenario, _) = scenario::load(&source, &overrides, None)?;
            writeln!(
                out,
                "{source}: ok ({}, {} robots, {} steps of {} s)",
                scenario.name,
                scenario.formation.followers + 1,
                scenario.steps,
                scenario.dt
            )?;
        }
        Cmd::Schema => write!(out, "{}", scenario::json_schema())?,
        Cmd::View { run_dir, out: file } => {
            let file = file.unwrap_or_else(|| run_dir.join("view.html"));
            let page = swath_view::write_view(&run_dir, &file)?;
            let decimated =
                if page.stride > 1 { format!(", every {}th step shown", page.stride) } else { String::new() };
            let debug = if page.debug { ", with debug.csv" } else { "" };
            writeln!(out, "{} ({} bytes{decimated}{debug})", page.path.display(), page.bytes)?;
        }
        Cmd::Animate { run_dir, gif, fps, width, from, to, speed } => {
            let opts = swath_view::GifOptions { fps, width, from, to, speed };
            let gif = swath_view::write_gif(&run_dir, &gif, &opts)?;
            writeln!(
                out,
                "{} ({} frames, {}x{} px, {} bytes; t = {} to {} s at {:.3}x)",
                gif.path.display(),
                gif.frames,
                gif.width,
                gif.height,
                gif.bytes,
                gif.span.0,
                gif.span.1,
                gif.speed
            )?;
        }
        Cmd::Bench(args) => bench_cmd::run(args, out)?,
        Cmd::Sweep(args) => sweep_cmd::sweep(args, out)?,
        Cmd::Merge(args) => sweep_cmd::merge(args, out)?,
        Cmd::Study(args) => study_cmd::study(args, out)?,
    }
    out.flush()?;
    Ok(())
}

/// The run's summary. On a coverage `mission` the leader servoes virtual walls (recorded tracks)
/// after lap 1, so its error against the real wall (`errors.csv`'s `wall_err`) says nothing
/// about its servoing there: the line is left out, and the mission's coverage says how it did.
fn print_summary(out: &mut impl Write, r: &swath_sim::record::RunOutput, mission: bool) -> io::Result<()> {
    let m = &r.metrics;
    writeln!(out, "{}: {} steps, {} robots -> {}", m.scenario, m.steps, m.robots, r.dir.display())?;
    match m.leader.wall_err {
        Some(w) if !mission => writeln!(
            out,
            "  leader  wall error after {} s: max {:.3e}, rms {:.3e}; {} frame switches, {} lost-contact events",
            m.settle_time, w.max, w.rms, m.leader.frame_switches, m.leader.lost_contact_events
        )?,
        Some(_) => writeln!(
            out,
            "  leader  servoes recorded tracks after lap 1 (its error against the boundary does not \
             apply); {} frame switches, {} lost-contact events",
            m.leader.frame_switches, m.leader.lost_contact_events
        )?,
        None => {}
    }
    if let Some(c) = &m.coverage {
        print_coverage(out, c)?;
    }
    for f in &m.followers {
        let settle = f.settle_time.map_or("never".to_string(), |t| format!("{t:.2} s"));
        writeln!(
            out,
            "  robot {} max |Δd| {:.2e}, |Δβ| {:.2e}, |γ| {:.2e}; within {:.0e} from {settle}",
            f.robot, f.d_err.max, f.beta_err.max, f.gamma.max, m.tolerance
        )?;
    }
    writeln!(
        out,
        "  {:.3e} robot-steps/s ({:.2} s wall clock)",
        r.timing.robot_steps_per_second, r.timing.wall_clock_seconds
    )
}

/// Covered and overlapping area (inside the region when there is one), missed area, swath width
/// achieved against the ideal, path length, time, and the mission's progress.
fn print_coverage(out: &mut impl Write, c: &swath_sim::coverage::CoverageMetrics) -> io::Result<()> {
    let pct = |f: f64| format!("{:.1} %", 100.0 * f);
    match (c.covered_fraction, c.region_area, c.region_uncovered_area) {
        (Some(f), Some(region), Some(missed)) => writeln!(
            out,
            "  coverage {} of the field ({:.1}), {} of it twice or more; missed {missed:.1}",
            pct(f),
            region,
            pct(c.overlap_fraction)
        )?,
        _ => writeln!(
            out,
            "  coverage {:.1} area covered, {} of it twice or more (no region of interest)",
            c.covered_area,
            pct(c.overlap_fraction)
        )?,
    }
    let t95 = c.time_to_95.map_or(String::new(), |t| format!(", 95 % at {t:.1} s"));
    writeln!(
        out,
        "           swath width {:.2} (ideal {}), path length {:.1} (all robots), time {} s{t95}",
        c.swath_width, c.ideal_swath_width, c.total_path_length, c.time
    )?;
    let steps: Vec<String> = c
        .progress
        .iter()
        .filter(|s| s.segment != "end")
        .map(|s| match s.covered_fraction {
            Some(f) => format!("{} {} at {:.0} s", s.segment, pct(f), s.t),
            None => format!("{} at {:.0} s", s.segment, s.t),
        })
        .collect();
    if !steps.is_empty() {
        writeln!(out, "           by segment: {}", steps.join(", "))?;
    }
    if c.truncated {
        writeln!(out, "           the raster was truncated: sweeps beyond its 4096 tiles were dropped")?;
    }
    Ok(())
}
