//! The benchmark workloads of issue 5, as library code: what `swath bench` and the criterion
//! benches (`crates/swath-sim/benches/`) measure.
//!
//! - [`Workload::W1`], the paper case: the built-in `paper-convex` with its sensing, no
//!   recording, one thread.
//! - [`Workload::W2`], a crowd: 1 000 robots as 100 formations of 10 in one [`Crowd`] along a
//!   closed wall of 1 200 segments (one wall, one BVH), every robot casting an 8-ray ring that
//!   sees the wall and every robot of every formation (through a [`BodyGrid`](crate::sensing::BodyGrid)
//!   rebuilt each period); formations sensed, controlled and moved in parallel ([`w2_crowd`]).
//!   [`run_recording`] runs it recording every 100th step to a folder (the memory figure).
//! - [`Workload::W3`], the formation law only: 10⁴ robots as 1 000 independent chains of 10
//!   behind scripted leaders (straight and turning), ideal relative sensing, no rays.
//! - [`Workload::W4`], a batch: 1 000 independent runs of `paper-convex`, 150 s each.
//!
//! All at the scenarios' dt = 0.01 s. [`run`] measures one workload at a [`Size`] on a number
//! of threads and returns a [`Figure`]: robot-steps (or runs) and wall-clock time, with a
//! [`Figure::digest`] of the final state that is the same whatever the thread count (every
//! simulation, and every formation of W2's crowd, is deterministic and reads nothing another
//! one writes in the same phase, and results are combined in a fixed order).
//!
//! ```
//! use swath_sim::bench::{Workload, run};
//!
//! let quick = Workload::W3.quick_size();
//! let one = run(Workload::W3, quick, 1)?;
//! let two = run(Workload::W3, quick, 2)?;
//! assert_eq!(one.digest, two.digest);
//! assert!(one.robot_steps_per_second() > 0.0);
//! # Ok::<(), swath_sim::bench::BenchError>(())
//! ```

use core::f64::consts::FRAC_PI_4;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;
use swath_core::math::Vec2;

use crate::crowd::{Crowd, CrowdError};
use crate::record::{CsvRecorder, RunOptions, UnnamedFolder, write_dir_atomic};
use crate::scenario::{Scenario, ScenarioError, load, load_text};
use crate::sim::{Observer, SimError, Simulation};

/// Why a workload could not be measured.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// A workload's scenario did not validate (a bug in this module, or a size out of range).
    #[error("benchmark scenario: {0}")]
    Scenario(#[from] ScenarioError),
    /// A simulation stopped.
    #[error("benchmark simulation: {0}")]
    Sim(#[from] SimError),
    /// rayon's thread pool could not be built.
    #[error("thread pool of {threads} threads: {message}")]
    ThreadPool {
        /// Threads asked for.
        threads: usize,
        /// rayon's message.
        message: String,
    },
    /// A size that the workload cannot run.
    #[error("{workload}: {problem}")]
    BadSize {
        /// The workload's name.
        workload: &'static str,
        /// What is wrong.
        problem: &'static str,
    },
    /// W2's crowd could not be built.
    #[error("benchmark crowd: {0}")]
    Crowd(#[from] CrowdError),
    /// Only W2 records ([`run_recording`]).
    #[error("{workload}: only W2 records (every 100th step)")]
    NoRecording {
        /// The workload's name.
        workload: &'static str,
    },
    /// A recording could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The recording's folder exists and is not a previous recording (it has files but no
    /// `trajectory.csv`): it is left as it is ([`run_recording`]).
    #[error(
        "{0}: exists and is not a bench recording (no trajectory.csv); choose another --record or remove it"
    )]
    NotARecording(PathBuf),
    /// The recording's path is a file ([`run_recording`]): it is left as it is.
    #[error("{0}: is a file, not a folder; a recording is a folder: choose another --record")]
    RecordingIsAFile(PathBuf),
    /// The recording's folder names no folder of its own ([`write_dir_atomic`]).
    #[error(transparent)]
    Unnamed(#[from] UnnamedFolder),
}

impl BenchError {
    /// Whether the error is the caller's choice of size or folder (not a failure of the
    /// measurement itself).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            BenchError::BadSize { .. }
                | BenchError::NoRecording { .. }
                | BenchError::NotARecording(_)
                | BenchError::RecordingIsAFile(_)
                | BenchError::Unnamed(_)
        )
    }
}

/// One of the issue's workloads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Workload {
    /// The paper case (`paper-convex`), single thread.
    W1,
    /// A crowd along a long closed wall: 100 formations in one world, 8-ray rings that see
    /// every robot.
    W2,
    /// The formation law only: many chains behind scripted leaders.
    W3,
    /// A batch of `paper-convex` runs.
    W4,
}

/// How big a run of a workload is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size {
    /// Control steps of each simulation.
    pub steps: u64,
    /// Simulations: formations of the one crowd (W2), independent chains (W3) or runs (W4); 1
    /// for W1.
    pub count: usize,
}

impl Workload {
    /// Every workload, in order.
    pub const ALL: [Workload; 4] = [Workload::W1, Workload::W2, Workload::W3, Workload::W4];

    /// `"W1"` … `"W4"`.
    pub fn name(self) -> &'static str {
        match self {
            Workload::W1 => "W1",
            Workload::W2 => "W2",
            Workload::W3 => "W3",
            Workload::W4 => "W4",
        }
    }

    /// The workload named `name` (`"W1"` … `"W4"`, any case).
    pub fn from_name(name: &str) -> Option<Workload> {
        Workload::ALL.into_iter().find(|w| w.name().eq_ignore_ascii_case(name))
    }

    /// One line on what it runs.
    pub fn description(self) -> &'static str {
        match self {
            Workload::W1 => "paper-convex, its sensing, no recording, no coverage raster",
            Workload::W2 => {
                "one crowd: formations of 10 on a shared 1200-segment closed wall, 8-ray rings seeing the wall and every robot"
            }
            Workload::W3 => "chains of 10 behind scripted leaders, ideal relative sensing, no rays",
            Workload::W4 => "independent paper-convex runs",
        }
    }

    /// Whether the workload uses more than one thread when given them (W1 is single-threaded).
    pub fn is_parallel(self) -> bool {
        self != Workload::W1
    }

    /// The issue's size: W1 150 s; W2 100 formations × 10⁴ steps; W3 1 000 chains × 1 000
    /// steps; W4 1 000 runs of 150 s. (10⁴ steps of W2 is the issue's memory figure; 1 000
    /// steps of W3 already make 10⁷ robot-steps.)
    pub fn full_size(self) -> Size {
        match self {
            Workload::W1 => Size { steps: PAPER_CONVEX_STEPS, count: 1 },
            Workload::W2 => Size { steps: 10_000, count: 100 },
            Workload::W3 => Size { steps: 1_000, count: 1_000 },
            Workload::W4 => Size { steps: PAPER_CONVEX_STEPS, count: 1_000 },
        }
    }

    /// A tiny size for smoke tests (well under a second each in a debug build).
    pub fn quick_size(self) -> Size {
        match self {
            Workload::W1 => Size { steps: 200, count: 1 },
            Workload::W2 => Size { steps: 50, count: 4 },
            Workload::W3 => Size { steps: 100, count: 20 },
            Workload::W4 => Size { steps: 100, count: 4 },
        }
    }
}

/// Steps of the built-in `paper-convex` (150 s at dt = 0.01 s).
pub const PAPER_CONVEX_STEPS: u64 = 15_000;

/// Robots in each formation of W2 and each chain of W3 (leader included).
pub const CHAIN_ROBOTS: usize = 10;

/// Segments of W2's closed wall (the issue asks for at least 1 000).
pub const W2_WALL_SEGMENTS: usize = 1_200;

/// Radius of the circle through W2's wall vertices, length units: a perimeter of about 1 257,
/// room for 100 formations 12.9 apart along the leaders' path.
pub const W2_WALL_RADIUS: f64 = 200.0;

/// Most formations W2 places along its wall (their leaders start 12.9 apart).
pub const W2_MAX_FORMATIONS: usize = 100;

/// What one measurement gave.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figure {
    /// The workload.
    pub workload: Workload,
    /// Threads it ran on (1 for W1 whatever was asked).
    pub threads: usize,
    /// Simulations run: W2's formations (all in one crowd), W3's chains, W4's runs; 1 for W1.
    pub simulations: usize,
    /// Robots in all the simulations together.
    pub robots: usize,
    /// Control steps of each simulation.
    pub steps: u64,
    /// Robot-steps: robots × steps.
    pub robot_steps: u64,
    /// Wall-clock time before the measured part, s: parsing the scenarios and
    /// `Simulation::new` (W4 builds each run inside the measured part, so only the parsing of
    /// its one scenario counts here).
    pub setup_seconds: f64,
    /// Wall-clock time of the measured part, s.
    pub wall_seconds: f64,
    /// FNV-1a hash of every simulation's final poses and applied commands and its metrics
    /// (JSON), in simulation order: equal digests mean equal results.
    pub digest: u64,
}

impl Figure {
    /// Robot-steps per second of wall-clock time.
    pub fn robot_steps_per_second(&self) -> f64 {
        self.robot_steps as f64 / self.wall_seconds.max(f64::MIN_POSITIVE)
    }

    /// Simulations (runs) per second of wall-clock time: W4's figure.
    pub fn runs_per_second(&self) -> f64 {
        self.simulations as f64 / self.wall_seconds.max(f64::MIN_POSITIVE)
    }
}

/// Measures `workload` at `size` on `threads` threads (W1 always runs on one).
pub fn run(workload: Workload, size: Size, threads: usize) -> Result<Figure, BenchError> {
    if size.steps == 0 || size.count == 0 {
        return Err(BenchError::BadSize {
            workload: workload.name(),
            problem: "needs at least one step and one simulation",
        });
    }
    match workload {
        Workload::W1 => w1(size.steps),
        Workload::W2 => {
            if size.count > W2_MAX_FORMATIONS {
                return Err(BenchError::BadSize {
                    workload: "W2",
                    problem: "at most 100 formations fit on its wall",
                });
            }
            w2(size, threads, None)
        }
        Workload::W3 => many(workload, size, threads, w3_chain),
        Workload::W4 => w4(size, threads),
    }
}

/// Every workload runs with the coverage raster off: the workloads measure the simulation as
/// issue 5 defines it (sensing, control, motion, no recording), and the raster is a recording of
/// the swept area. Its own cost is measured apart (BENCHMARKS.md).
pub const NO_COVERAGE: &str = "coverage.enabled=false";

/// `paper-convex` shortened (or lengthened) to `steps` control steps; the built-in as it is for
/// [`PAPER_CONVEX_STEPS`]. Shorter runs measure errors from half-way (`metrics.settle_time`).
pub fn paper_convex(steps: u64) -> Result<Scenario, BenchError> {
    let (scenario, _) = load("paper-convex", &[NO_COVERAGE.to_owned()], None)?;
    if steps == scenario.steps {
        return Ok(scenario);
    }
    let duration = steps as f64 * scenario.dt;
    let settle = scenario.metrics.settle_time.min(0.5 * duration);
    let overrides =
        [NO_COVERAGE.to_owned(), format!("duration={duration:?}"), format!("metrics.settle_time={settle:?}")];
    Ok(load("paper-convex", &overrides, None)?.0)
}

/// Chain `k` of W3: a scripted leader and 9 followers on its right at spacing 2, gains
/// (2, 1, 2), the first follower started off its equilibrium by (0.3, −0.2, 0.1). The leader
/// drives at speed 1, alternating 5 s straight and 5 s turning at ±0.05 rad/s (radius 20, wider
/// than the chain's 18, so no follower has to reverse); even chains turn left first, odd
/// chains right. No wall, ideal sensing: no ray is cast.
pub fn w3_chain(k: usize, steps: u64) -> Result<Scenario, BenchError> {
    let dt = 0.01;
    let duration = steps as f64 * dt;
    let first_turn = if k.is_multiple_of(2) { 0.05 } else { -0.05 };
    let mut commands = String::new();
    let mut t = 0.0;
    let mut segment = 0u32;
    while t < duration || segment == 0 {
        let omega = match segment % 4 {
            1 => first_turn,
            3 => -first_turn,
            _ => 0.0,
        };
        let _ = write!(commands, "[{t:?}, 1.0, {omega:?}], ");
        segment += 1;
        t = 5.0 * f64::from(segment);
    }
    let text = format!(
        r#"
name = "w3-chain-{k}"
duration = {duration:?}
dt = {dt:?}
seed = {k}
[leader]
mode = "scripted"
start = [0.0, {y:?}, 0.0]
commands = [{commands}]
[formation]
followers = {followers}
spacing = 2.0
side = "right"
gains = {{ a = 2.0, b = 1.0, c = 2.0 }}
initial_offsets = [[0.3, -0.2, 0.1]]
"#,
        y = 100.0 * k as f64,
        followers = CHAIN_ROBOTS - 1,
    );
    Ok(load_text(&text, &[NO_COVERAGE.to_owned()], None)?.0)
}

/// [`run`] of W2, recording every 100th step into the folder `dir`: `trajectory.csv`,
/// `errors.csv`, `frames.csv` and `events.csv` of every robot of the crowd, robots numbered
/// through the world (see [`crate::crowd`]). The recording is inside the measured time. Other
/// workloads do not record ([`BenchError::NoRecording`]).
///
/// The files are written into a hidden sibling folder and renamed to `dir` once complete, so
/// a failed run leaves `dir` as it was. An existing `dir` is replaced only if it is empty or
/// holds a previous recording (a `trajectory.csv`); else [`BenchError::NotARecording`] (or
/// [`BenchError::RecordingIsAFile`] for a file), before anything runs.
pub fn run_recording(
    workload: Workload,
    size: Size,
    threads: usize,
    dir: &Path,
) -> Result<Figure, BenchError> {
    if workload != Workload::W2 {
        return Err(BenchError::NoRecording { workload: workload.name() });
    }
    if size.steps == 0 || size.count == 0 || size.count > W2_MAX_FORMATIONS {
        return run(workload, size, threads);
    }
    check_recording_folder(dir)?;
    write_dir_atomic(
        dir,
        |path, source| BenchError::Io { path, source },
        |partial| w2(size, threads, Some(partial)),
    )
}

/// Whether [`run_recording`] may write its recording at `dir`: a path not there yet, an empty
/// folder or a previous recording (a `trajectory.csv`); else [`BenchError::RecordingIsAFile`]
/// or [`BenchError::NotARecording`] (or the error of reading the folder). `swath bench` asks
/// it before anything runs.
pub fn check_recording_folder(dir: &Path) -> Result<(), BenchError> {
    if dir.is_file() {
        return Err(BenchError::RecordingIsAFile(dir.to_path_buf()));
    }
    if dir.exists() {
        let io = |source| BenchError::Io { path: dir.to_path_buf(), source };
        let empty = dir.read_dir().map_err(io)?.next().is_none();
        if !(empty || dir.join("trajectory.csv").is_file()) {
            return Err(BenchError::NotARecording(dir.to_path_buf()));
        }
    }
    Ok(())
}

/// W2's crowd: formations `0..count` of [`w2_formation`] (at most [`W2_MAX_FORMATIONS`]) in
/// one world, `steps` control steps.
pub fn w2_crowd(count: usize, steps: u64) -> Result<Crowd, BenchError> {
    let formations = (0..count).map(|k| w2_formation(k, steps)).collect::<Result<Vec<_>, _>>()?;
    Ok(Crowd::new(formations)?)
}

/// Formation `k` of W2 (of at most [`W2_MAX_FORMATIONS`]): a closed polyline of
/// [`W2_WALL_SEGMENTS`] segments with its vertices on a circle of radius [`W2_WALL_RADIUS`]
/// about the origin; the leader servoes it from outside at d_w = 5, counter-clockwise (wall on
/// its left), starting on its path at angle `2πk/100`, with paper-convex's servo settings; 9
/// followers on its right at spacing 2. Every robot has an ideal 8-ray ring (rays every π/4
/// from the heading, range 12) that sees the wall and robots, and the followers take their
/// `(d, β)` and `α` from it (`relative.mode = "ring"`). Seed 0 for all (a crowd shares its
/// seed; the ideal sensing draws nothing anyway); `record_every = 100`.
///
/// Leaders 12.9 apart along the path and followers abreast put the nearest robots of two
/// formations about 12.9 apart: just beyond the rings' range, so every ray is tested against
/// the bodies near it and the formations hold as they would alone (a test checks that, byte
/// for byte), which keeps the workload a working crowd rather than a pile-up.
pub fn w2_formation(k: usize, steps: u64) -> Result<Scenario, BenchError> {
    let dt = 0.01;
    let duration = steps as f64 * dt;
    let n = W2_WALL_SEGMENTS;
    let mut points = String::new();
    for j in 0..n {
        let a = core::f64::consts::TAU * j as f64 / n as f64;
        // libm's cosine and sine (`Vec2::from_angle`): the same wall on every machine.
        let u = Vec2::from_angle(a);
        let _ = write!(points, "[{:?}, {:?}], ", W2_WALL_RADIUS * u.x, W2_WALL_RADIUS * u.y);
    }
    // The polyline's inscribed radius (at the segments' midpoints) is R cos(π/n); the leader
    // starts d_w outside a vertex, which is within R(1 − cos(π/n)) ≈ 7e-4 of its path.
    let wall_distance = 5.0;
    let angle = core::f64::consts::TAU * k as f64 / W2_MAX_FORMATIONS as f64;
    let r = W2_WALL_RADIUS + wall_distance;
    let u = Vec2::from_angle(angle);
    let (x, y, phi) = (r * u.x, r * u.y, angle + core::f64::consts::FRAC_PI_2);
    let mounts: Vec<String> = (0..8).map(|j| format!("{:?}", f64::from(j - 3) * FRAC_PI_4)).collect();
    let text = format!(
        r#"
name = "w2-formation-{k}"
duration = {duration:?}
dt = {dt:?}
seed = 0
record_every = 100
[wall]
shape = "polyline"
closed = true
points = [{points}]
[leader]
mode = "servo"
start = [{x:?}, {y:?}, {phi:?}]
wall_side = "left"
wall_distance = {wall_distance:?}
speed = 1.2
lookahead = 0.5
gain = 2.0
slowdown = 0.5
fit_points = 300
refit_every = 5
frame_tau1 = 2.0
frame_tau2 = 4.0
frame_min = 0.25
frame_max = 2.0
wall_sensor_range = 12.0
[formation]
followers = {followers}
spacing = 2.0
side = "right"
gains = {{ a = 2.0, b = 1.0, c = 2.0 }}
[sensing]
range = {{ mounts = [{mounts}], max_range = 12.0, detect_robots = true }}
relative = {{ mode = "ring" }}
"#,
        followers = CHAIN_ROBOTS - 1,
        mounts = mounts.join(", "),
    );
    Ok(load_text(&text, &[NO_COVERAGE.to_owned()], None)?.0)
}

/// Steps `sim` to the end of its scenario.
fn run_to_end(sim: &mut Simulation) -> Result<(), SimError> {
    while !sim.is_done() {
        sim.step(&mut ())?;
    }
    Ok(())
}

/// FNV-1a, 64 bits: a stable hash of results (not for security).
#[derive(Debug, Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    const fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn f64(&mut self, x: f64) {
        self.bytes(&x.to_bits().to_le_bytes());
    }

    /// The final state of `sim`: every robot's pose and applied command, and its metrics.
    fn simulation(&mut self, sim: &Simulation) {
        self.robots(sim.robots());
        // Metrics serialise to JSON without fail (plain numbers and strings).
        self.bytes(serde_json::to_string(&sim.metrics()).unwrap_or_default().as_bytes());
    }

    fn robots(&mut self, robots: &[crate::sim::RobotRow]) {
        for r in robots {
            for x in [r.pose.x, r.pose.y, r.pose.phi, r.command.v, r.command.omega] {
                self.f64(x);
            }
        }
    }

    /// The final state of a crowd: each formation as [`Fnv::simulation`] hashes one, in order,
    /// then the crowd's metrics (contacts across formations).
    fn crowd(&mut self, crowd: &Crowd) {
        let metrics = crowd.metrics();
        for (k, m) in metrics.formations.iter().enumerate() {
            self.robots(crowd.formation_robots(k).unwrap_or_default());
            self.bytes(serde_json::to_string(m).unwrap_or_default().as_bytes());
        }
        self.bytes(&metrics.cross_formation_collisions.to_le_bytes());
    }
}

/// A pool of `threads` rayon threads.
fn pool(threads: usize) -> Result<rayon::ThreadPool, BenchError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| BenchError::ThreadPool { threads, message: e.to_string() })
}

fn w1(steps: u64) -> Result<Figure, BenchError> {
    let start = Instant::now();
    let mut sim = Simulation::new(paper_convex(steps)?)?;
    let setup_seconds = start.elapsed().as_secs_f64();
    let start = Instant::now();
    run_to_end(&mut sim)?;
    let wall_seconds = start.elapsed().as_secs_f64();
    let robots = sim.robots().len();
    let mut digest = Fnv::new();
    digest.simulation(&sim);
    Ok(Figure {
        workload: Workload::W1,
        threads: 1,
        simulations: 1,
        robots,
        steps,
        robot_steps: robots as u64 * steps,
        setup_seconds,
        wall_seconds,
        digest: digest.0,
    })
}

/// W2: the crowd of `size.count` formations built (not timed), then stepped to the end on a pool
/// of `threads` threads (timed), recording into `record` if given.
fn w2(size: Size, threads: usize, record: Option<&Path>) -> Result<Figure, BenchError> {
    let start = Instant::now();
    let mut crowd = w2_crowd(size.count, size.steps)?;
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| BenchError::Io { path, source }
    };
    let mut recorder = match record {
        Some(dir) => {
            let every = crowd.scenario(0).map_or(1, |s| s.record_every);
            Some(CsvRecorder::create(dir, every, RunOptions::default()).map_err(io(dir))?)
        }
        None => None,
    };
    let setup_seconds = start.elapsed().as_secs_f64();
    let threads = threads.max(1);
    let pool = pool(threads)?;
    let start = Instant::now();
    pool.install(|| {
        let observer: &mut dyn Observer = match &mut recorder {
            Some(r) => r,
            None => &mut (),
        };
        while !crowd.is_done() {
            crowd.step(observer)?;
        }
        Ok::<(), SimError>(())
    })?;
    if let (Some(r), Some(dir)) = (recorder, record) {
        r.finish().map_err(io(dir))?;
    }
    let wall_seconds = start.elapsed().as_secs_f64();
    let mut digest = Fnv::new();
    digest.crowd(&crowd);
    let robots = crowd.robot_count();
    Ok(Figure {
        workload: Workload::W2,
        threads,
        simulations: size.count,
        robots,
        steps: size.steps,
        robot_steps: robots as u64 * size.steps,
        setup_seconds,
        wall_seconds,
        digest: digest.0,
    })
}

/// W3: `size.count` simulations built by `build(k, steps)` (not timed), then all stepped
/// to the end (timed), in parallel over simulations when `threads > 1`.
fn many(
    workload: Workload,
    size: Size,
    threads: usize,
    build: fn(usize, u64) -> Result<Scenario, BenchError>,
) -> Result<Figure, BenchError> {
    let start = Instant::now();
    let mut sims = (0..size.count)
        .map(|k| Ok(Simulation::new(build(k, size.steps)?)?))
        .collect::<Result<Vec<_>, BenchError>>()?;
    let setup_seconds = start.elapsed().as_secs_f64();
    let threads = threads.max(1);
    let start = Instant::now();
    if threads == 1 {
        sims.iter_mut().try_for_each(run_to_end)?;
    } else {
        // Every result is kept and the first error in simulation order returned, so that even
        // a failure does not depend on the schedule.
        let results: Vec<Result<(), SimError>> =
            pool(threads)?.install(|| sims.par_iter_mut().map(run_to_end).collect());
        results.into_iter().collect::<Result<(), SimError>>()?;
    }
    let wall_seconds = start.elapsed().as_secs_f64();
    let mut digest = Fnv::new();
    let mut robots = 0;
    for sim in &sims {
        digest.simulation(sim);
        robots += sim.robots().len();
    }
    Ok(Figure {
        workload,
        threads,
        simulations: size.count,
        robots,
        steps: size.steps,
        robot_steps: robots as u64 * size.steps,
        setup_seconds,
        wall_seconds,
        digest: digest.0,
    })
}

/// W4: `size.count` runs of `paper-convex` (seed = run index; its ideal sensing draws nothing,
/// so every run is the same work), each built, run and dropped inside the clock.
fn w4(size: Size, threads: usize) -> Result<Figure, BenchError> {
    let start = Instant::now();
    let scenario = paper_convex(size.steps)?;
    let robots = scenario.formation.followers + 1;
    let setup_seconds = start.elapsed().as_secs_f64();
    let threads = threads.max(1);
    let one_run = |i: usize| -> Result<u64, BenchError> {
        let mut s = scenario.clone();
        s.seed = i as u64;
        let mut sim = Simulation::new(s)?;
        run_to_end(&mut sim)?;
        let mut digest = Fnv::new();
        digest.simulation(&sim);
        Ok(digest.0)
    };
    let start = Instant::now();
    let digests: Vec<Result<u64, BenchError>> = if threads == 1 {
        (0..size.count).map(one_run).collect()
    } else {
        pool(threads)?.install(|| (0..size.count).into_par_iter().map(one_run).collect())
    };
    let wall_seconds = start.elapsed().as_secs_f64();
    let mut digest = Fnv::new();
    for d in digests {
        digest.bytes(&d?.to_le_bytes());
    }
    Ok(Figure {
        workload: Workload::W4,
        threads,
        simulations: size.count,
        robots: robots * size.count,
        steps: size.steps,
        robot_steps: (robots * size.count) as u64 * size.steps,
        setup_seconds,
        wall_seconds,
        digest: digest.0,
    })
}

/// Peak resident memory of this process so far, bytes: `VmHWM` of `/proc/self/status`
/// (Linux); `None` where that cannot be read.
pub fn peak_resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.trim_start_matches("VmHWM:").trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The issue: identical results whatever the thread count. Each workload, at its quick
    /// size, on 1 and 2 threads.
    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        for w in Workload::ALL {
            let size = w.quick_size();
            let one = run(w, size, 1).unwrap();
            let two = run(w, size, 2).unwrap();
            assert_eq!(one.digest, two.digest, "{}", w.name());
            assert_eq!(one.robot_steps, two.robot_steps, "{}", w.name());
        }
    }

    #[test]
    fn robot_steps_count_every_robot_of_every_simulation() {
        let f = run(Workload::W3, Size { steps: 7, count: 3 }, 1).unwrap();
        assert_eq!((f.simulations, f.robots, f.robot_steps), (3, 30, 210));
        let f = run(Workload::W1, Size { steps: 5, count: 1 }, 2).unwrap();
        assert_eq!((f.threads, f.robots, f.robot_steps), (1, 3, 15));
    }

    /// The W2 formation holds together on its 8-ray ring for 20 s (no collision, errors bounded),
    /// so that the workload measures a working formation and not robots that have stopped.
    #[test]
    fn w2_formation_keeps_formation_on_its_ring() {
        let mut sim = Simulation::new(w2_formation(3, 2_000).unwrap()).unwrap();
        run_to_end(&mut sim).unwrap();
        let m = sim.metrics();
        assert_eq!((m.robot_collisions, m.wall_collisions), (0, 0));
        assert!(m.followers.iter().all(|f| f.d_err.max < 1.0), "{:?}", m.followers);
    }

    /// W2 recording every 100th step: one header and 10 robots × 4 formations × 3 recorded
    /// steps (0, 100, 200) of rows, and the same digest as without recording.
    #[test]
    fn w2_records_every_100th_step_without_changing_results() {
        let dir = tempfile::tempdir().unwrap();
        let size = Size { steps: 250, count: 4 };
        let recorded = run_recording(Workload::W2, size, 2, dir.path()).unwrap();
        assert_eq!(recorded.digest, run(Workload::W2, size, 1).unwrap().digest);
        let trajectory = std::fs::read_to_string(dir.path().join("trajectory.csv")).unwrap();
        assert_eq!(trajectory.lines().count(), 1 + 40 * 3);
        assert!(trajectory.lines().last().unwrap().starts_with("2.0,40,"), "robots numbered 1 … 40");
        assert!(matches!(
            run_recording(Workload::W3, size, 1, dir.path()),
            Err(BenchError::NoRecording { workload: "W3" })
        ));
    }

    /// A recording's path that is a file, or a folder of other files, is refused before W2
    /// runs, each by its own error, and left as it was.
    #[test]
    fn recordings_replace_nothing_but_recordings() {
        let root = tempfile::tempdir().unwrap();
        let size = Size { steps: 10, count: 1 };
        let file = root.path().join("afile");
        std::fs::write(&file, "kept").unwrap();
        let refused = run_recording(Workload::W2, size, 1, &file);
        assert!(
            matches!(&refused, Err(e @ BenchError::RecordingIsAFile(p)) if p == &file && e.is_bad_input())
        );
        assert!(refused.unwrap_err().to_string().contains("is a file, not a folder"));
        let folder = root.path().join("precious");
        std::fs::create_dir(&folder).unwrap();
        std::fs::write(folder.join("notes.txt"), "kept").unwrap();
        let refused = run_recording(Workload::W2, size, 1, &folder);
        assert!(
            matches!(&refused, Err(e @ BenchError::NotARecording(p)) if p == &folder && e.is_bad_input())
        );
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "kept");
        assert_eq!(std::fs::read_to_string(folder.join("notes.txt")).unwrap(), "kept");
    }

    #[test]
    fn workload_names_round_trip() {
        for w in Workload::ALL {
            assert_eq!(Workload::from_name(&w.name().to_lowercase()), Some(w));
        }
        assert_eq!(Workload::from_name("W5"), None);
    }

    #[test]
    fn peak_memory_is_read_on_linux() {
        if cfg!(target_os = "linux") {
            assert!(peak_resident_bytes().is_some_and(|b| b > 0));
        }
    }
}
