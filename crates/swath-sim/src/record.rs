//! Streaming the run to disk (DESIGN.md §6): rows are written as they happen, so memory does not
//! grow with the duration, and the output folder appears only when complete.
//!
//! Files are written into a hidden sibling folder (`.<name>.partial-<pid>`) and renamed into place
//! at the end; a run that fails leaves nothing behind.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;
use swath_core::math::Pose;

use crate::metrics::Metrics;
use crate::scenario::Scenario;
use crate::sim::{Observer, SimError, Simulation, StepView};

/// Writes `bytes` to `.<name>.partial-<pid>-<serial>` beside `path`, then renames it to `path`,
/// so that a reader never sees a half-written file (the temporary is removed on failure).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static SERIAL: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let serial = SERIAL.fetch_add(1, Ordering::Relaxed);
    let partial = path.with_file_name(format!(".{name}.partial-{}-{serial}", std::process::id()));
    let result = File::create(&partial)
        .and_then(|mut f| {
            f.write_all(bytes)?;
            f.sync_all()
        })
        .and_then(|()| fs::rename(&partial, path));
    if result.is_err() {
        let _ = fs::remove_file(&partial);
    }
    result
}

/// Time for output files: `step · dt` rounded to 1e-9 s, so that `0.1 · 3` prints as `0.3`.
pub fn display_time(t: f64) -> f64 {
    (t * 1e9).round() / 1e9
}

/// Writes `trajectory.csv`, `errors.csv`, `frames.csv` and `events.csv` as the run goes.
pub struct CsvRecorder {
    trajectory: BufWriter<File>,
    errors: BufWriter<File>,
    frames: BufWriter<File>,
    events: BufWriter<File>,
    /// `debug.csv`, when asked for ([`RunOptions::debug`]).
    debug: Option<BufWriter<File>>,
    record_every: u64,
}

/// What `run_to_dir_with` records beyond DESIGN.md §6's files.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RunOptions {
    /// Also write `debug.csv` (`t,robot,kind,index,x,y`, world frame, at the recorded steps):
    /// the leader's wall-sensor hits (`hit`, index = sensor), its virtual vehicle (`vv`) and
    /// points of its fitted offset path (`path`, index in order), for viewers.
    pub debug: bool,
}

impl CsvRecorder {
    /// Creates the files in `dir` with their headers (`debug.csv` too when `options.debug`).
    pub fn create(dir: &Path, record_every: u32, options: RunOptions) -> io::Result<Self> {
        let open = |name: &str, header: &str| -> io::Result<BufWriter<File>> {
            let mut w = BufWriter::with_capacity(1 << 16, File::create(dir.join(name))?);
            writeln!(w, "{header}")?;
            Ok(w)
        };
        Ok(CsvRecorder {
            trajectory: open("trajectory.csv", "t,robot,x,y,phi,v,omega")?,
            errors: open("errors.csv", "t,robot,d_err,beta_err,gamma,wall_err")?,
            frames: open("frames.csv", "t,x,y,phi")?,
            events: open("events.csv", "t,robot,event")?,
            debug: if options.debug { Some(open("debug.csv", "t,robot,kind,index,x,y")?) } else { None },
            record_every: u64::from(record_every.max(1)),
        })
    }

    /// Flushes every file.
    pub fn finish(mut self) -> io::Result<()> {
        self.trajectory.flush()?;
        self.errors.flush()?;
        self.frames.flush()?;
        if let Some(d) = &mut self.debug {
            d.flush()?;
        }
        self.events.flush()
    }
}

/// A number in its shortest form that parses back to the same f64 (ryu: `1.5`, `-2.5e-14`).
struct Num(f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(ryu::Buffer::new().format(self.0))
    }
}

/// An empty cell where a value does not apply (never NaN).
struct Cell(Option<f64>);

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(v) if v.is_finite() => Num(v).fmt(f),
            _ => Ok(()),
        }
    }
}

impl Observer for CsvRecorder {
    fn wants_step(&self, step: u64) -> bool {
        step.is_multiple_of(self.record_every)
    }

    fn wants_leader_debug(&self, step: u64) -> bool {
        self.debug.is_some() && step.is_multiple_of(self.record_every)
    }

    fn on_step(&mut self, view: &StepView<'_>) -> io::Result<()> {
        if !view.step.is_multiple_of(self.record_every) {
            return Ok(());
        }
        let t = Num(display_time(view.t));
        if let (Some(out), Some(leader)) = (&mut self.debug, &view.leader) {
            for (k, p) in leader.hits {
                writeln!(out, "{t},1,hit,{k},{},{}", Num(p.x), Num(p.y))?;
            }
            if let Some(p) = leader.virtual_vehicle {
                writeln!(out, "{t},1,vv,0,{},{}", Num(p.x), Num(p.y))?;
            }
            for (k, p) in leader.path.iter().enumerate() {
                writeln!(out, "{t},1,path,{k},{},{}", Num(p.x), Num(p.y))?;
            }
        }
        for (i, (r, e)) in view.robots.iter().zip(view.errors).enumerate() {
            let robot = i + 1;
            let (p, c) = (r.pose, r.command);
            writeln!(
                self.trajectory,
                "{t},{robot},{},{},{},{},{}",
                Num(p.x),
                Num(p.y),
                Num(p.phi),
                Num(c.v),
                Num(c.omega)
            )?;
            writeln!(
                self.errors,
                "{t},{robot},{},{},{},{}",
                Cell(e.d_err),
                Cell(e.beta_err),
                Cell(e.gamma),
                Cell(e.wall_err)
            )?;
        }
        Ok(())
    }

    fn on_frame_switch(&mut self, t: f64, p: Pose) -> io::Result<()> {
        writeln!(self.frames, "{},{},{},{}", Num(display_time(t)), Num(p.x), Num(p.y), Num(p.phi))
    }

    fn on_event(&mut self, t: f64, robot: usize, event: &str) -> io::Result<()> {
        writeln!(self.events, "{},{robot},{event}", Num(display_time(t)))
    }
}

/// Machine-dependent figures of a run, kept apart from `metrics.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    /// Wall-clock time of the simulation loop, seconds.
    pub wall_clock_seconds: f64,
    /// Robots × control periods per wall-clock second.
    pub robot_steps_per_second: f64,
    /// Threads used.
    pub threads: usize,
}

/// What a completed run produced.
#[derive(Debug)]
pub struct RunOutput {
    /// The output folder.
    pub dir: PathBuf,
    /// The metrics written to `metrics.json`.
    pub metrics: Metrics,
    /// The timing written to `timing.json`.
    pub timing: Timing,
}

/// Why a run to disk failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The simulation stopped.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The path involved.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// The output folder exists and is not a previous run (no `scenario.toml` in it).
    #[error("{0}: exists and is not a swath run folder; choose another --out or remove it")]
    NotARunFolder(PathBuf),
    /// The output names no folder of its own ([`write_dir_atomic`]).
    #[error(transparent)]
    Unnamed(#[from] UnnamedFolder),
}

impl RunError {
    /// Whether the error is the caller's choice of output folder (not a failure of the run).
    pub fn is_bad_input(&self) -> bool {
        matches!(self, RunError::NotARunFolder(_) | RunError::Unnamed(_))
    }
}

/// An output path that names no folder of its own (`.`, `..`, a path ending in one), refused
/// by [`write_dir_atomic`]: its partial folder would sit inside it, and the rename would empty
/// it.
#[derive(Debug, thiserror::Error)]
#[error("{0}: names no folder of its own; give a folder's name")]
pub struct UnnamedFolder(pub PathBuf);

/// Runs `scenario` and writes the files of DESIGN.md §6 into `out`, atomically.
///
/// `scenario_toml` is the scenario exactly as run (overrides applied). An existing `out` is
/// replaced only if it holds a previous run (a `scenario.toml`).
pub fn run_to_dir(scenario: Scenario, scenario_toml: &str, out: &Path) -> Result<RunOutput, RunError> {
    run_to_dir_with(scenario, scenario_toml, out, RunOptions::default())
}

/// [`run_to_dir`] with extra recording ([`RunOptions`]).
pub fn run_to_dir_with(
    scenario: Scenario,
    scenario_toml: &str,
    out: &Path,
    options: RunOptions,
) -> Result<RunOutput, RunError> {
    if out.exists() && !out.join("scenario.toml").is_file() {
        return Err(RunError::NotARunFolder(out.to_path_buf()));
    }
    let (metrics, timing) = write_dir_atomic(
        out,
        |path, source| RunError::Io { path, source },
        |partial| write_run(scenario, scenario_toml, partial, options),
    )?;
    Ok(RunOutput { dir: out.to_path_buf(), metrics, timing })
}

/// Runs `write` into a fresh hidden sibling folder of `out` (`.<name>.partial-<pid>`, its
/// parent folders created) and, where it succeeds, puts that folder at `out`: a previous `out`
/// is first renamed aside (`.<name>.old-<pid>`), then the partial folder renamed to `out`,
/// then the old one removed, so that at no moment is `out` half-written or gone with nothing in
/// its place (if the second rename fails, the old folder is renamed back). Where anything
/// fails, the partial folder is removed and `out` is left as it was. An `out` that names no
/// folder of its own (`.`, `..`, a path ending in one) is refused with [`UnnamedFolder`]: its
/// partial folder would sit inside it. `io_err` makes the error of a failed folder operation on
/// a path.
pub fn write_dir_atomic<T, E: From<UnnamedFolder>>(
    out: &Path,
    io_err: impl Fn(PathBuf, io::Error) -> E,
    write: impl FnOnce(&Path) -> Result<T, E>,
) -> Result<T, E> {
    let on = |path: &Path| {
        let path = path.to_path_buf();
        let io_err = &io_err;
        move |source| io_err(path, source)
    };
    // A last component `.` is dropped from `file_name` (`out/.` names `out`, yet cannot be
    // renamed): refused as well.
    let raw = out.as_os_str().to_string_lossy();
    let raw = raw.trim_end_matches('/');
    let name = out.file_name().filter(|_| raw != "." && !raw.ends_with("/."));
    let Some(name) = name.map(|n| n.to_string_lossy().into_owned()) else {
        return Err(UnnamedFolder(out.to_path_buf()).into());
    };
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    fs::create_dir_all(&parent).map_err(on(&parent))?;
    let partial = parent.join(format!(".{name}.partial-{}", std::process::id()));
    let _ = fs::remove_dir_all(&partial);
    fs::create_dir(&partial).map_err(on(&partial))?;
    let result = write(&partial).and_then(|value| {
        let old = parent.join(format!(".{name}.old-{}", std::process::id()));
        let replaced = out.exists();
        if replaced {
            let _ = fs::remove_dir_all(&old);
            fs::rename(out, &old).map_err(on(out))?;
        }
        if let Err(e) = fs::rename(&partial, out) {
            if replaced {
                let _ = fs::rename(&old, out);
            }
            return Err(on(out)(e));
        }
        if replaced {
            // The new folder is in place; an old one that will not go is only litter.
            let _ = fs::remove_dir_all(&old);
        }
        Ok(value)
    });
    if result.is_err() {
        let _ = fs::remove_dir_all(&partial);
    }
    result
}

fn write_run(
    scenario: Scenario,
    scenario_toml: &str,
    dir: &Path,
    options: RunOptions,
) -> Result<(Metrics, Timing), RunError> {
    let io_err = |name: &str| {
        let path = dir.join(name);
        move |source| RunError::Io { path, source }
    };
    fs::write(dir.join("scenario.toml"), scenario_toml).map_err(io_err("scenario.toml"))?;
    let mut recorder =
        CsvRecorder::create(dir, scenario.record_every, options).map_err(io_err("trajectory.csv"))?;
    let robots = scenario.formation.followers + 1;
    let mut sim = Simulation::new(scenario)?;
    let start = Instant::now();
    while !sim.is_done() {
        sim.step(&mut recorder)?;
    }
    let metrics = sim.metrics();
    let elapsed = start.elapsed().as_secs_f64();
    if let Some(pgm) = sim.coverage().and_then(|c| c.to_pgm()) {
        fs::write(dir.join("coverage.pgm"), pgm).map_err(io_err("coverage.pgm"))?;
    }
    recorder.finish().map_err(io_err("trajectory.csv"))?;
    let timing = Timing {
        wall_clock_seconds: elapsed,
        robot_steps_per_second: if elapsed > 0.0 {
            (robots as u64 * metrics.steps) as f64 / elapsed
        } else {
            0.0
        },
        threads: 1,
    };
    fs::write(dir.join("metrics.json"), to_pretty_json(&metrics)).map_err(io_err("metrics.json"))?;
    fs::write(dir.join("timing.json"), to_pretty_json(&timing)).map_err(io_err("timing.json"))?;
    Ok((metrics, timing))
}

/// Pretty JSON with a trailing newline. Serialising these plain structs of numbers, strings and
/// options cannot fail; serde_json writes a non-finite number as `null`, never as NaN.
fn to_pretty_json<T: Serialize>(value: &T) -> String {
    let mut s = serde_json::to_string_pretty(value).unwrap_or_default();
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names in `dir`, sorted.
    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    /// `write_dir_atomic` replaces a folder whole, leaves it as it was when the writing fails,
    /// refuses a path that names no folder of its own (which would have emptied that folder),
    /// and leaves nothing beside it.
    #[test]
    fn folders_are_replaced_whole_or_not_at_all() {
        /// What a failed call reports: the unnamed folder, or an operation's path and kind.
        #[derive(Debug, PartialEq)]
        enum Failed {
            Unnamed(PathBuf),
            Io(PathBuf, io::ErrorKind),
        }
        impl From<UnnamedFolder> for Failed {
            fn from(UnnamedFolder(path): UnnamedFolder) -> Failed {
                Failed::Unnamed(path)
            }
        }
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("out");
        fs::create_dir(&out).unwrap();
        fs::write(out.join("old.txt"), "old").unwrap();
        let io = |path: PathBuf, source: io::Error| Failed::Io(path, source.kind());

        let failed: Result<(), _> = write_dir_atomic(&out, io, |partial| {
            fs::write(partial.join("half.txt"), "half").unwrap();
            Err(Failed::Io(partial.to_path_buf(), io::ErrorKind::Other))
        });
        assert!(failed.is_err());
        assert_eq!(names(&out), ["old.txt"]);
        assert_eq!(names(root.path()), ["out"]);

        write_dir_atomic(&out, io, |partial| {
            fs::write(partial.join("new.txt"), "new").map_err(|e| io(partial.into(), e))
        })
        .unwrap();
        assert_eq!(names(&out), ["new.txt"]);
        assert_eq!(names(root.path()), ["out"]);

        for unnamed in [out.join("."), out.join(".."), PathBuf::from("."), PathBuf::from("a/b/.")] {
            let refused = write_dir_atomic(&unnamed, io, |_| Ok(()));
            assert_eq!(refused, Err(Failed::Unnamed(unnamed.clone())));
        }
        assert_eq!(names(&out), ["new.txt"]);
        assert_eq!(names(root.path()), ["out"]);
    }
}
