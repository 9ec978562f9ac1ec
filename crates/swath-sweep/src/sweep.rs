//! Running an experiment into a folder, resuming it, and merging shards.
//!
//! A sweep folder holds:
//! - `experiment.toml` and `scenario.toml`: the experiment as run and its base scenario, so
//!   that the folder repeats the experiment by itself (`swath sweep DIR/experiment.toml`);
//! - `runs/<run>.json`: one record per finished run (its point, seed, axis values, metrics or
//!   error, and its wall-clock time), each written under a temporary name and renamed, so a
//!   record is there whole or not at all;
//! - `results.csv`, `results.parquet`: the table ([`crate::table`]) of the folder's runs,
//!   assembled from the records once all of them are there;
//! - `timings.csv` (`run,wall_clock_seconds`) and `timing.json` (this invocation's totals):
//!   machine-dependent figures, kept out of the tables so that those compare byte for byte.
//!
//! A sweep that is killed loses the runs in flight only; run again, it skips the runs that have
//! a record. The tables are a function of the experiment and the records alone, which is what
//! makes a resumed, a sharded-and-merged and an uninterrupted sweep give the same bytes.

use std::fs;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::Value as Json;
use swath_sim::record::write_atomic;
use swath_sim::scenario;
use swath_sim::sim::Simulation;

use crate::error::SweepError;
use crate::experiment::{Experiment, SCENARIO_FILE, scenario_message};
use crate::shard::Shard;
use crate::table::{Row, Table};

/// The experiment as run, in a sweep folder.
pub const EXPERIMENT_FILE: &str = "experiment.toml";
/// The folder of run records.
pub const RUNS_DIR: &str = "runs";
/// The table as CSV.
pub const CSV_FILE: &str = "results.csv";
/// The table as Parquet.
pub const PARQUET_FILE: &str = "results.parquet";
/// Per-run wall-clock times.
pub const TIMINGS_FILE: &str = "timings.csv";
/// Totals of the last invocation.
pub const TIMING_FILE: &str = "timing.json";
/// The lock a sweep or merge holds on its output folder while it writes there (removed at the end).
pub const LOCK_FILE: &str = ".swath-sweep.lock";

/// How a sweep runs.
#[derive(Debug, Clone, Copy)]
pub struct SweepOptions {
    /// Worker threads, >= 1.
    pub threads: usize,
    /// The part of the runs to do.
    pub shard: Shard,
    /// When set (by a signal handler, say), no further run starts: the runs in flight finish
    /// and are recorded, and the sweep returns [`SweepError::Interrupted`] without tables.
    pub stop: Option<&'static AtomicBool>,
}

/// What a sweep reports as it goes, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// Before the first run: runs of the shard, and how many of them already have a record.
    Start {
        /// Runs of this shard.
        total: u64,
        /// Already done (resumed).
        done: u64,
    },
    /// A run finished (its record is written).
    Finished {
        /// Its index.
        run: u64,
        /// Whether it failed (its row has an error).
        failed: bool,
    },
}

/// What a sweep did.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSummary {
    /// Runs of the shard (rows of the table).
    pub runs: u64,
    /// Runs that already had a record.
    pub resumed: u64,
    /// Runs made now.
    pub ran: u64,
    /// Rows with an error (of all `runs`).
    pub failed: u64,
    /// Wall-clock time of the runs made now, seconds.
    pub wall_clock_seconds: f64,
    /// The files written, tables first.
    pub written: Vec<PathBuf>,
}

/// One finished run, as `runs/<run>.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Run index.
    pub run: u64,
    /// Parameter point.
    pub point: u64,
    /// Seed.
    pub seed: u64,
    /// Axis values, for a reader of the record (the table takes them from the experiment).
    pub params: serde_json::Map<String, Json>,
    /// Why the run failed; `None` when it completed.
    pub error: Option<String>,
    /// `metrics.json` of the run; `None` when it failed.
    pub metrics: Option<Json>,
    /// Wall-clock time of the run (loading the scenario included), seconds.
    pub wall_clock_seconds: f64,
}

/// Path of run `run`'s record in `dir`.
pub fn record_path(dir: &Path, run: u64) -> PathBuf {
    dir.join(RUNS_DIR).join(format!("{run:08}.json"))
}

/// Reads run `run`'s record from `dir`; `None` if it is absent or not a whole record of that run.
pub fn read_record(dir: &Path, run: u64) -> Option<Record> {
    let bytes = fs::read(record_path(dir, run)).ok()?;
    serde_json::from_slice::<Record>(&bytes).ok().filter(|r| r.run == run)
}

/// Runs one run of `experiment`: never panics, a failure is the record's `error`.
pub fn run_one(experiment: &Experiment, run: u64) -> Record {
    let spec = experiment.spec(run);
    let start = Instant::now();
    let outcome = catch_unwind(AssertUnwindSafe(|| -> Result<Json, String> {
        let (s, _) =
            scenario::load_text(&experiment.scenario_text, &spec.overrides(&experiment.set), Some(spec.seed))
                .map_err(|e| scenario_message(&e))?;
        let metrics = Simulation::new(s).and_then(|sim| sim.run(&mut ())).map_err(|e| e.to_string())?;
        serde_json::to_value(&metrics).map_err(|e| e.to_string())
    }))
    .unwrap_or_else(|panic| {
        let text = panic
            .downcast_ref::<&str>()
            .map(|s| (*s).to_owned())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        Err(format!("the simulation panicked (a bug in swath): {text}"))
    });
    let wall_clock_seconds = start.elapsed().as_secs_f64();
    let params =
        spec.params.iter().map(|(k, v)| (k.clone(), serde_json::to_value(v).unwrap_or(Json::Null))).collect();
    let (metrics, error) = match outcome {
        Ok(m) => (Some(m), None),
        Err(e) => (None, Some(e)),
    };
    Record { run, point: spec.point, seed: spec.seed, params, error, metrics, wall_clock_seconds }
}

/// Runs `experiment`'s runs of `options.shard` into `out`, resuming from the records already
/// there, then writes the tables of all of the shard's runs.
///
/// `out` is created if needed; an existing `out` must be a sweep folder of the same experiment
/// (same `experiment.toml` and `scenario.toml`) or an empty folder.
pub fn sweep(
    experiment: &Experiment,
    out: &Path,
    options: &SweepOptions,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<SweepSummary, SweepError> {
    let _lock = prepare_folder(experiment, out)?;
    // From here on, the experiment as run: what a merge of this folder will read.
    let experiment = Experiment::load(&out.join(EXPERIMENT_FILE))?;
    let selected: Vec<u64> = options.shard.runs(experiment.runs()).collect();
    let pending: Vec<u64> = selected.iter().copied().filter(|&r| read_record(out, r).is_none()).collect();
    let resumed = (selected.len() - pending.len()) as u64;
    progress(Progress::Start { total: selected.len() as u64, done: resumed });

    let threads = options.threads.max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SweepError::ThreadPool { threads, message: e.to_string() })?;
    let start = Instant::now();
    let stopped = || options.stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let work = |&run: &u64| -> Result<(), SweepError> {
        if stopped() {
            return Ok(());
        }
        let record = run_one(&experiment, run);
        let path = record_path(out, run);
        let mut json = serde_json::to_vec(&record)
            .map_err(|e| SweepError::Io { path: path.clone(), source: e.into() })?;
        json.push(b'\n');
        write_record(&path, &json)?;
        progress(Progress::Finished { run, failed: record.error.is_some() });
        Ok(())
    };
    pool.install(|| pending.par_iter().with_max_len(1).try_for_each(work))?;
    let wall_clock_seconds = start.elapsed().as_secs_f64();
    if stopped() {
        let done = selected.iter().filter(|&&r| record_path(out, r).is_file()).count() as u64;
        if done < selected.len() as u64 {
            return Err(SweepError::Interrupted {
                dir: out.to_path_buf(),
                done,
                total: selected.len() as u64,
            });
        }
    }

    let (mut written, failed) = write_tables(&experiment, &[out.to_path_buf()], out, &selected)?;
    let timing = serde_json::json!({
        "shard": options.shard.to_string(),
        "runs": selected.len(),
        "resumed": resumed,
        "ran": pending.len(),
        "threads": threads,
        "wall_clock_seconds": wall_clock_seconds,
        "runs_per_second": if wall_clock_seconds > 0.0 { pending.len() as f64 / wall_clock_seconds } else { 0.0 },
    });
    let path = out.join(TIMING_FILE);
    let mut text = serde_json::to_string_pretty(&timing).unwrap_or_default();
    text.push('\n');
    write_atomic(&path, text.as_bytes()).map_err(SweepError::io(&path))?;
    written.push(path);
    Ok(SweepSummary {
        runs: selected.len() as u64,
        resumed,
        ran: pending.len() as u64,
        failed,
        wall_clock_seconds,
        written,
    })
}

/// A record under a temporary name, renamed into place. Unlike `write_atomic`, no `fsync`: the
/// rename already guarantees that a killed process leaves a whole record or none (a power cut
/// could lose the last records, which a rerun makes again), and syncing every run would cost
/// the sweep a disk flush per run.
fn write_record(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    use std::sync::atomic::AtomicU64;
    static SERIAL: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let serial = SERIAL.fetch_add(1, Ordering::Relaxed);
    let partial = path.with_file_name(format!(".{name}.partial-{}-{serial}", std::process::id()));
    let result = fs::write(&partial, bytes).and_then(|()| fs::rename(&partial, path));
    if result.is_err() {
        let _ = fs::remove_file(&partial);
    }
    result.map_err(SweepError::io(path))
}

/// An exclusive lock on a sweep folder ([`LOCK_FILE`]): a second sweep or merge into the same
/// folder is refused while one runs, instead of racing it on the tables. An advisory `flock`,
/// so it dies with the process: a killed sweep leaves no stale lock, only the file, which the
/// next one reuses.
struct FolderLock {
    path: PathBuf,
    /// Held open: closing it releases the lock.
    _file: Option<fs::File>,
}

impl FolderLock {
    fn take(out: &Path) -> Result<FolderLock, SweepError> {
        let path = out.join(LOCK_FILE);
        let file = fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(SweepError::io(&path))?;
        match file.try_lock() {
            Ok(()) => Ok(FolderLock { path, _file: Some(file) }),
            Err(fs::TryLockError::WouldBlock) => Err(SweepError::Folder {
                dir: out.to_path_buf(),
                message: "another swath sweep or merge is writing to this folder; wait for it to finish \
                          or choose another --out"
                    .into(),
            }),
            // A file system without locks (some network mounts): go on unlocked, as before.
            Err(fs::TryLockError::Error(e)) if e.kind() == std::io::ErrorKind::Unsupported => {
                Ok(FolderLock { path, _file: None })
            }
            Err(fs::TryLockError::Error(e)) => Err(SweepError::Io { path, source: e }),
        }
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Removed while still held, so no other sweep can have taken it in between.
        let _ = fs::remove_file(&self.path);
    }
}

/// Makes `out` a sweep folder of `experiment`, or checks that it is one, and locks it for the
/// caller until the returned guard is dropped.
fn prepare_folder(experiment: &Experiment, out: &Path) -> Result<FolderLock, SweepError> {
    let as_run = experiment.as_run_toml();
    let folder = |message: &str| SweepError::Folder { dir: out.to_path_buf(), message: message.to_owned() };
    let experiment_path = out.join(EXPERIMENT_FILE);
    let scenario_path = out.join(SCENARIO_FILE);
    if experiment_path.is_file() {
        let same = fs::read_to_string(&experiment_path).is_ok_and(|t| t == as_run)
            && fs::read_to_string(&scenario_path).is_ok_and(|t| t == experiment.scenario_text);
        if !same {
            return Err(folder(
                "holds another experiment (its experiment.toml or scenario.toml differ from this one's); \
                 choose another --out or remove it",
            ));
        }
    } else if out.exists() {
        let entries = fs::read_dir(out).map_err(|_| folder("exists and is not a folder"))?;
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name != RUNS_DIR && name != SCENARIO_FILE && name != LOCK_FILE && !name.contains(".partial-") {
                return Err(folder(
                    "exists and is not a sweep folder (no experiment.toml); choose another --out or remove it",
                ));
            }
        }
    }
    let runs = out.join(RUNS_DIR);
    fs::create_dir_all(&runs).map_err(SweepError::io(&runs))?;
    let lock = FolderLock::take(out)?;
    // Temporaries of a killed sweep (their records are made again).
    if let Ok(entries) = fs::read_dir(&runs) {
        for entry in entries.flatten() {
            if entry.file_name().to_string_lossy().contains(".partial-") {
                let _ = fs::remove_file(entry.path());
            }
        }
    }
    if !scenario_path.is_file() {
        write_atomic(&scenario_path, experiment.scenario_text.as_bytes())
            .map_err(SweepError::io(&scenario_path))?;
    }
    if !experiment_path.is_file() {
        write_atomic(&experiment_path, as_run.as_bytes()).map_err(SweepError::io(&experiment_path))?;
    }
    Ok(lock)
}

/// Writes the tables of `runs` into `out`, reading each run's record from the first folder of
/// `sources` that has it; returns the files written and the number of failed runs.
fn write_tables(
    experiment: &Experiment,
    sources: &[PathBuf],
    out: &Path,
    runs: &[u64],
) -> Result<(Vec<PathBuf>, u64), SweepError> {
    let mut records = Vec::with_capacity(runs.len());
    let mut missing = Vec::new();
    for &run in runs {
        match sources.iter().find_map(|dir| read_record(dir, run)) {
            Some(r) => records.push(r),
            None => missing.push(run),
        }
    }
    if let Some(first) = missing.first() {
        return Err(SweepError::Folder {
            dir: sources.first().cloned().unwrap_or_default(),
            message: format!(
                "{} of {} runs have no record (first: run {first}); run the shards that hold them, \
                 or `swath sweep` the experiment into one of the folders to make them",
                missing.len(),
                runs.len()
            ),
        });
    }
    let specs: Vec<_> = runs.iter().map(|&r| experiment.spec(r)).collect();
    let rows: Vec<Row<'_>> = records
        .iter()
        .zip(&specs)
        .map(|(r, s)| Row {
            run: r.run,
            point: s.point,
            seed: s.seed,
            params: &s.params,
            error: r.error.as_deref(),
            metrics: r.metrics.as_ref(),
        })
        .collect();
    let table = Table::build(&experiment.axis_keys(), &rows);
    let failed = records.iter().filter(|r| r.error.is_some()).count() as u64;
    let mut written = Vec::new();
    let csv_path = out.join(CSV_FILE);
    write_atomic(&csv_path, table.to_csv().as_bytes()).map_err(SweepError::io(&csv_path))?;
    written.push(csv_path);
    #[cfg(feature = "parquet")]
    {
        let path = out.join(PARQUET_FILE);
        let bytes = crate::table::to_parquet(&table)
            .map_err(|message| SweepError::Parquet { path: path.clone(), message })?;
        write_atomic(&path, &bytes).map_err(SweepError::io(&path))?;
        written.push(path);
    }
    let mut timings = String::from("run,wall_clock_seconds\n");
    for r in &records {
        timings.push_str(&format!("{},{}\n", r.run, ryu::Buffer::new().format(r.wall_clock_seconds)));
    }
    let path = out.join(TIMINGS_FILE);
    write_atomic(&path, timings.as_bytes()).map_err(SweepError::io(&path))?;
    written.push(path);
    Ok((written, failed))
}

/// What a merge did.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeSummary {
    /// Rows of the merged table (every run of the experiment).
    pub runs: u64,
    /// Failed runs among them.
    pub failed: u64,
    /// The files written, tables first.
    pub written: Vec<PathBuf>,
}

/// Joins the sweep folders `dirs` (shards of one experiment) into `out`: the records of every
/// run, copied, and the tables of the whole experiment, byte for byte those of an unsharded
/// sweep. Every run must have a record in some folder; a run in several is taken from the first.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<MergeSummary, SweepError> {
    let Some(first) = dirs.first() else {
        return Err(SweepError::Folder { dir: out.to_path_buf(), message: "no folder to merge".into() });
    };
    let read = |dir: &Path, name: &str| -> Result<String, SweepError> {
        fs::read_to_string(dir.join(name)).map_err(|_| SweepError::Folder {
            dir: dir.to_path_buf(),
            message: format!("not a sweep folder (no readable {name})"),
        })
    };
    let (experiment_text, scenario_text) = (read(first, EXPERIMENT_FILE)?, read(first, SCENARIO_FILE)?);
    for dir in &dirs[1..] {
        if read(dir, EXPERIMENT_FILE)? != experiment_text || read(dir, SCENARIO_FILE)? != scenario_text {
            return Err(SweepError::Folder {
                dir: dir.clone(),
                message: format!(
                    "holds another experiment than {} (experiment.toml or scenario.toml differ)",
                    first.display()
                ),
            });
        }
    }
    let experiment = Experiment::load(&first.join(EXPERIMENT_FILE))?;
    let runs: Vec<u64> = (0..experiment.runs()).collect();
    // Check completeness before writing anything.
    if let Some(run) = runs.iter().copied().find(|&r| !dirs.iter().any(|d| record_path(d, r).is_file())) {
        let missing = runs.iter().filter(|&&r| !dirs.iter().any(|d| record_path(d, r).is_file())).count();
        return Err(SweepError::Folder {
            dir: first.clone(),
            message: format!(
                "{missing} of {} runs have no record in these folders (first: run {run}); finish the shards \
                 that hold them (rerun their swath sweep) and merge again",
                runs.len()
            ),
        });
    }
    let _lock = prepare_folder(&experiment, out)?;
    for &run in &runs {
        let target = record_path(out, run);
        if target.is_file() {
            continue;
        }
        if let Some(source) = dirs.iter().map(|d| record_path(d, run)).find(|p| p.is_file()) {
            let bytes = fs::read(&source).map_err(SweepError::io(&source))?;
            write_record(&target, &bytes)?;
        }
    }
    let (written, failed) = write_tables(&experiment, &[out.to_path_buf()], out, &runs)?;
    Ok(MergeSummary { runs: runs.len() as u64, failed, written })
}
