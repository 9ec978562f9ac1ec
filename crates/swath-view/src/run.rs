//! Loading a run folder into memory, decimated to bounded sizes as it streams.

use std::path::{Path, PathBuf};

use swath_sim::scenario::{LeaderMode, Scenario};
use swath_sim::wall::Wall;

use crate::error::{CsvErrorKind, ViewError};
use swath_sim::csv_reader::{CsvReader, short};

/// Robot-samples (one robot at one recorded time) kept at most: beyond, every k-th recorded time
/// is kept, k a power of two. 250 000 keeps a 3-robot run whole up to 83 000 recorded steps and
/// the page near 3 MB at worst.
pub const MAX_POSE_SAMPLES: usize = 250_000;
/// Rows of `debug.csv` kept at most (sensor hits, virtual vehicle, fitted-path points); beyond,
/// the debug drawing is kept at every k-th kept time, k a power of two.
pub const MAX_DEBUG_ROWS: usize = 200_000;
/// Semi-local frames kept at most; beyond, every k-th frame, k a power of two.
pub const MAX_FRAMES: usize = 20_000;
/// Events kept at most (the first ones); the page says how many were left out.
pub const MAX_EVENTS: usize = 10_000;
/// Wall vertices kept at most per part (every k-th beyond, ends kept).
pub const MAX_WALL_POINTS: usize = 20_000;
/// Largest `debug.csv` index (sensor number or path point number) accepted.
pub const MAX_DEBUG_INDEX: u32 = 1_000_000;

const TRAJECTORY_HEADER: [&str; 7] = ["t", "robot", "x", "y", "phi", "v", "omega"];
const ERRORS_HEADER: [&str; 6] = ["t", "robot", "d_err", "beta_err", "gamma", "wall_err"];
const FRAMES_HEADER: [&str; 4] = ["t", "x", "y", "phi"];
const EVENTS_HEADER: [&str; 3] = ["t", "robot", "event"];
const DEBUG_HEADER: [&str; 6] = ["t", "robot", "kind", "index", "x", "y"];

/// A world pose: length units and radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// x, world frame, length units.
    pub x: f64,
    /// y, world frame, length units.
    pub y: f64,
    /// Heading, world frame, radians in (−π, π].
    pub phi: f64,
}

/// One connected part of the wall, as drawn.
#[derive(Debug, Clone)]
pub struct WallPart {
    /// Vertices, world frame, length units.
    pub points: Vec<(f64, f64)>,
    /// Whether the part is a closed curve.
    pub closed: bool,
}

/// The error columns of `errors.csv`.
pub const ERROR_COLUMNS: [&str; 4] = ["d_err", "beta_err", "gamma", "wall_err"];

/// One error signal of one robot at the kept times.
#[derive(Debug, Clone)]
pub struct ErrorSeries {
    /// Robot number (1 the leader).
    pub robot: usize,
    /// Column of `errors.csv`: one of [`ERROR_COLUMNS`].
    pub column: &'static str,
    /// Value at each kept time; `None` where the cell is empty or the row absent.
    pub values: Vec<Option<f64>>,
}

/// One line of `events.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Time, seconds.
    pub t: f64,
    /// Robot number.
    pub robot: usize,
    /// The event as written (`lost`, `robot_collision:3`, `fault:stop`, …).
    pub name: String,
}

/// What a row of `debug.csv` is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DebugKind {
    /// A wall-sensor return point; the index is the sensor number.
    Hit = 0,
    /// The virtual vehicle; index 0.
    VirtualVehicle = 1,
    /// A point of the current fitted offset path; indices in order along the path.
    Path = 2,
}

/// One kept row of `debug.csv`, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DebugRow {
    /// Index into [`Run::times`].
    pub step: usize,
    /// Robot number.
    pub robot: usize,
    /// What the point is.
    pub kind: DebugKind,
    /// Sensor number or path point number.
    pub index: u32,
    /// x, length units.
    pub x: f64,
    /// y, length units.
    pub y: f64,
}

/// The debug recording (`debug.csv`), when the run was made with `--debug`.
#[derive(Debug, Clone)]
pub struct Debug {
    /// The kept rows, in file order.
    pub rows: Vec<DebugRow>,
    /// Rows in the file.
    pub total_rows: u64,
    /// Debug points are kept at every `stride`-th kept time.
    pub stride: usize,
}

/// A run folder in memory, decimated for display.
#[derive(Debug, Clone)]
pub struct Run {
    /// The folder.
    pub dir: PathBuf,
    /// Scenario name.
    pub name: String,
    /// Robots, leader included.
    pub robots: usize,
    /// Body radius of robot `i + 1`, length units.
    pub radii: Vec<f64>,
    /// Desired spacing L, length units.
    pub spacing: f64,
    /// Leader's wall distance d_w (servo leaders), length units.
    pub wall_distance: Option<f64>,
    /// The scenario's duration, seconds.
    pub duration: f64,
    /// The wall, part by part (empty without a wall).
    pub wall: Vec<WallPart>,
    /// Distinct times in `trajectory.csv`.
    pub recorded_times: u64,
    /// Every `stride`-th recorded time is kept (1: all).
    pub stride: u64,
    /// The kept times, seconds, increasing.
    pub times: Vec<f64>,
    /// `poses[r][k]`: robot `r + 1` at `times[k]` (`None` if it has no row then).
    pub poses: Vec<Vec<Option<Pose>>>,
    /// Error signals that have at least one value, robot by robot, in [`ERROR_COLUMNS`] order.
    pub errors: Vec<ErrorSeries>,
    /// Semi-local frames kept: `(t [s], world pose)`.
    pub frames: Vec<(f64, Pose)>,
    /// Frames in `frames.csv`.
    pub frame_count: u64,
    /// One frame of this many is kept.
    pub frame_stride: u64,
    /// The first [`MAX_EVENTS`] events.
    pub events: Vec<Event>,
    /// Events in `events.csv`.
    pub event_count: u64,
    /// `debug.csv`, if present.
    pub debug: Option<Debug>,
    /// `metrics.json`, if present.
    pub metrics: Option<serde_json::Value>,
}

impl Run {
    /// The pose of robot `robot` (1-based) at time `t`, seconds: linear between the kept samples
    /// around `t` (the heading along the shorter arc), clamped to the first and last; `None`
    /// outside the robots or where a sample is missing.
    pub fn pose_at(&self, robot: usize, t: f64) -> Option<Pose> {
        let poses = self.poses.get(robot.checked_sub(1)?)?;
        let k = self.times.partition_point(|&s| s <= t);
        if k == 0 {
            return poses.first().copied().flatten();
        }
        if k == self.times.len() {
            return poses.last().copied().flatten();
        }
        let (a, b) = (poses[k - 1]?, poses[k]?);
        let f = (t - self.times[k - 1]) / (self.times[k] - self.times[k - 1]);
        Some(Pose {
            x: a.x + f * (b.x - a.x),
            y: a.y + f * (b.y - a.y),
            phi: wrap(a.phi + f * wrap(b.phi - a.phi)),
        })
    }

    /// Index of the last kept time at or before `t` (0 before the first).
    pub fn step_at(&self, t: f64) -> usize {
        self.times.partition_point(|&s| s <= t).saturating_sub(1)
    }

    /// First and last kept time, seconds.
    pub fn time_span(&self) -> (f64, f64) {
        (self.times.first().copied().unwrap_or(0.0), self.times.last().copied().unwrap_or(0.0))
    }

    /// A box around the wall and every kept robot position: `(x0, y0, x1, y1)`.
    pub fn bounds(&self) -> (f64, f64, f64, f64) {
        let mut b = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut include = |x: f64, y: f64| {
            b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
        };
        for part in &self.wall {
            for &(x, y) in &part.points {
                include(x, y);
            }
        }
        for (r, poses) in self.poses.iter().enumerate() {
            let radius = self.radii[r];
            for p in poses.iter().flatten() {
                include(p.x - radius, p.y - radius);
                include(p.x + radius, p.y + radius);
            }
        }
        if b.0 > b.2 { (-1.0, -1.0, 1.0, 1.0) } else { b }
    }
}

/// An angle wrapped to (−π, π].
pub fn wrap(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = a - TAU * ((a + PI) / TAU).floor();
    if w <= -PI { w + TAU } else { w }
}

/// Reads the run folder `dir`: `scenario.toml`, `trajectory.csv`, `errors.csv`, `frames.csv`,
/// `events.csv`, and `debug.csv` and `metrics.json` if present.
pub fn load(dir: &Path) -> Result<Run, ViewError> {
    if !dir.is_dir() {
        return Err(ViewError::NotAFolder { path: dir.to_path_buf() });
    }
    let scenario_path = dir.join("scenario.toml");
    let text =
        std::fs::read_to_string(&scenario_path).map_err(|e| ViewError::from_open(&scenario_path, e))?;
    let scenario = Scenario::from_toml_str(&text)
        .map_err(|source| ViewError::Scenario { path: scenario_path.clone(), source })?;
    let robots = scenario.formation.followers + 1;
    let wall = match &scenario.wall {
        Some(shape) => {
            let wall =
                Wall::new(shape).map_err(|source| ViewError::Wall { path: scenario_path.clone(), source })?;
            wall.outlines()
                .iter()
                .map(|outline| {
                    let closed = outline.len() > 2 && outline.first() == outline.last();
                    let stride = outline.len().div_ceil(MAX_WALL_POINTS).max(1);
                    let mut points: Vec<(f64, f64)> =
                        outline.iter().step_by(stride).map(|v| (v.x, v.y)).collect();
                    if let Some(v) = outline.last().filter(|_| !(outline.len() - 1).is_multiple_of(stride)) {
                        points.push((v.x, v.y));
                    }
                    WallPart { points, closed }
                })
                .collect()
        }
        None => Vec::new(),
    };
    let wall_distance = match &scenario.leader.mode {
        LeaderMode::Servo(s) => Some(s.params.wall_distance),
        LeaderMode::Scripted(_) => None,
    };
    let mut radii = vec![scenario.formation.radius; robots];
    radii[0] = scenario.leader.radius;
    // The stride that the scenario's recorded steps need, so that the file is read once.
    let expected_times = scenario.steps / u64::from(scenario.record_every.max(1)) + 1;
    let budget_times = (MAX_POSE_SAMPLES / robots).max(2) as u64;
    let mut stride = 1;
    while expected_times.div_ceil(stride) > budget_times {
        stride *= 2;
    }
    let mut run = Run {
        dir: dir.to_path_buf(),
        name: scenario.name.clone(),
        robots,
        radii,
        spacing: scenario.formation.spacing,
        wall_distance,
        duration: scenario.duration,
        wall,
        recorded_times: 0,
        stride,
        times: Vec::new(),
        poses: vec![Vec::new(); robots],
        errors: Vec::new(),
        frames: Vec::new(),
        frame_count: 0,
        frame_stride: 1,
        events: Vec::new(),
        event_count: 0,
        debug: None,
        metrics: None,
    };
    read_trajectory(&dir.join("trajectory.csv"), &mut run, budget_times as usize)?;
    read_errors(&dir.join("errors.csv"), &mut run)?;
    read_frames(&dir.join("frames.csv"), &mut run)?;
    read_events(&dir.join("events.csv"), &mut run)?;
    let debug_path = dir.join("debug.csv");
    if debug_path.exists() {
        run.debug = Some(read_debug(&debug_path, &run)?);
    }
    let metrics_path = dir.join("metrics.json");
    if metrics_path.exists() {
        let text =
            std::fs::read_to_string(&metrics_path).map_err(|e| ViewError::from_open(&metrics_path, e))?;
        run.metrics = Some(
            serde_json::from_str(&text).map_err(|source| ViewError::Json { path: metrics_path, source })?,
        );
    }
    Ok(run)
}

/// Checks that times do not go backwards; returns whether `t` starts a new time.
fn advance(
    previous: &mut Option<f64>,
    t: f64,
    err: impl FnOnce(CsvErrorKind) -> ViewError,
) -> Result<bool, ViewError> {
    match *previous {
        Some(p) if t < p => Err(err(CsvErrorKind::TimeBackwards { t, previous: p })),
        Some(p) if t == p => Ok(false),
        _ => {
            *previous = Some(t);
            Ok(true)
        }
    }
}

fn read_trajectory(path: &Path, run: &mut Run, budget_times: usize) -> Result<(), ViewError> {
    let mut csv = CsvReader::open(path, &TRAJECTORY_HEADER)?;
    let mut previous = None;
    let mut kept = false;
    while let Some(rec) = csv.next_record(&TRAJECTORY_HEADER, false)? {
        let t = rec.number(0)?;
        let robot = rec.robot(1, run.robots)?;
        let pose = Pose { x: rec.number(2)?, y: rec.number(3)?, phi: rec.number(4)? };
        rec.number(5)?;
        rec.number(6)?;
        if advance(&mut previous, t, |kind| rec.error(0, kind).into())? {
            let index = run.recorded_times;
            run.recorded_times += 1;
            kept = index.is_multiple_of(run.stride);
            if kept {
                if run.times.len() == budget_times {
                    // Keep every other kept time: the kept ones are every (2 · stride)-th.
                    run.stride *= 2;
                    keep_even(&mut run.times);
                    run.poses.iter_mut().for_each(keep_even);
                    kept = index.is_multiple_of(run.stride);
                }
                if kept {
                    run.times.push(t);
                    run.poses.iter_mut().for_each(|p| p.push(None));
                }
            }
        }
        if kept && let Some(slot) = run.poses[robot - 1].last_mut() {
            *slot = Some(pose);
        }
    }
    if run.times.is_empty() {
        return Err(ViewError::NoRows { path: path.to_path_buf() });
    }
    Ok(())
}

fn keep_even<T: Copy>(v: &mut Vec<T>) {
    let mut i = 0;
    v.retain(|_| {
        i += 1;
        i % 2 == 1
    });
}

/// Maps a file's times to kept times: a cursor over [`Run::times`] (both increase).
struct TimeCursor<'a> {
    times: &'a [f64],
    next: usize,
    previous: Option<f64>,
}

impl<'a> TimeCursor<'a> {
    fn new(times: &'a [f64]) -> Self {
        TimeCursor { times, next: 0, previous: None }
    }

    /// The kept index whose time is `t`, if any.
    fn find(
        &mut self,
        t: f64,
        err: impl FnOnce(CsvErrorKind) -> ViewError,
    ) -> Result<Option<usize>, ViewError> {
        advance(&mut self.previous, t, err)?;
        while self.next < self.times.len() && self.times[self.next] < t {
            self.next += 1;
        }
        Ok((self.times.get(self.next) == Some(&t)).then_some(self.next))
    }
}

fn read_errors(path: &Path, run: &mut Run) -> Result<(), ViewError> {
    let mut csv = CsvReader::open(path, &ERRORS_HEADER)?;
    let n = run.times.len();
    // Allocated on first value: a column that is empty for a robot costs nothing.
    let mut series: Vec<[Option<Vec<Option<f64>>>; 4]> = vec![[None, None, None, None]; run.robots];
    let mut cursor = TimeCursor::new(&run.times);
    while let Some(rec) = csv.next_record(&ERRORS_HEADER, false)? {
        let t = rec.number(0)?;
        let robot = rec.robot(1, run.robots)?;
        let values = [rec.optional(2)?, rec.optional(3)?, rec.optional(4)?, rec.optional(5)?];
        let Some(k) = cursor.find(t, |kind| rec.error(0, kind).into())? else { continue };
        for (slot, v) in series[robot - 1].iter_mut().zip(values) {
            if let Some(v) = v {
                slot.get_or_insert_with(|| vec![None; n])[k] = Some(v);
            }
        }
    }
    run.errors = series
        .into_iter()
        .enumerate()
        .flat_map(|(r, columns)| {
            columns.into_iter().zip(ERROR_COLUMNS).filter_map(move |(values, column)| {
                values.map(|values| ErrorSeries { robot: r + 1, column, values })
            })
        })
        .collect();
    Ok(())
}

fn read_frames(path: &Path, run: &mut Run) -> Result<(), ViewError> {
    let mut csv = CsvReader::open(path, &FRAMES_HEADER)?;
    let mut previous = None;
    while let Some(rec) = csv.next_record(&FRAMES_HEADER, false)? {
        let t = rec.number(0)?;
        let pose = Pose { x: rec.number(1)?, y: rec.number(2)?, phi: rec.number(3)? };
        advance(&mut previous, t, |kind| rec.error(0, kind).into())?;
        if run.frame_count.is_multiple_of(run.frame_stride) {
            run.frames.push((t, pose));
            if run.frames.len() > MAX_FRAMES {
                keep_even(&mut run.frames);
                run.frame_stride *= 2;
            }
        }
        run.frame_count += 1;
    }
    Ok(())
}

fn read_events(path: &Path, run: &mut Run) -> Result<(), ViewError> {
    let mut csv = CsvReader::open(path, &EVENTS_HEADER)?;
    while let Some(rec) = csv.next_record(&EVENTS_HEADER, true)? {
        let t = rec.number(0)?;
        let robot = rec.robot(1, run.robots)?;
        let name = rec.text(2);
        if name.is_empty() {
            return Err(rec.error(2, CsvErrorKind::EmptyEvent).into());
        }
        if run.events.len() < MAX_EVENTS {
            run.events.push(Event { t, robot, name: name.chars().take(200).collect() });
        }
        run.event_count += 1;
    }
    Ok(())
}

fn read_debug(path: &Path, run: &Run) -> Result<Debug, ViewError> {
    let mut csv = CsvReader::open(path, &DEBUG_HEADER)?;
    let mut debug = Debug { rows: Vec::new(), total_rows: 0, stride: 1 };
    let mut cursor = TimeCursor::new(&run.times);
    while let Some(rec) = csv.next_record(&DEBUG_HEADER, false)? {
        let t = rec.number(0)?;
        let robot = rec.robot(1, run.robots)?;
        let kind = match rec.text(2) {
            "hit" => DebugKind::Hit,
            "vv" => DebugKind::VirtualVehicle,
            "path" => DebugKind::Path,
            other => return Err(rec.error(2, CsvErrorKind::BadKind { text: short(other) }).into()),
        };
        let index = rec.index(3, MAX_DEBUG_INDEX)?;
        let (x, y) = (rec.number(4)?, rec.number(5)?);
        debug.total_rows += 1;
        let Some(step) = cursor.find(t, |kind| rec.error(0, kind).into())? else { continue };
        if !step.is_multiple_of(debug.stride) {
            continue;
        }
        if debug.rows.len() >= MAX_DEBUG_ROWS {
            if debug.stride < run.times.len() {
                debug.stride *= 2;
                let stride = debug.stride;
                debug.rows.retain(|r| r.step.is_multiple_of(stride));
            }
            // Still full: one kept time holds more rows than the budget; the rest are dropped.
            if debug.rows.len() >= MAX_DEBUG_ROWS || !step.is_multiple_of(debug.stride) {
                continue;
            }
        }
        debug.rows.push(DebugRow { step, robot, kind, index, x, y });
    }
    Ok(debug)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_keeps_the_half_open_interval() {
        use std::f64::consts::PI;
        assert_eq!(wrap(PI), PI);
        assert!((wrap(-PI) - PI).abs() < 1e-15);
        assert!((wrap(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert_eq!(wrap(0.25), 0.25);
    }

    #[test]
    fn keep_even_keeps_first_of_each_pair() {
        let mut v = vec![0, 1, 2, 3, 4];
        keep_even(&mut v);
        assert_eq!(v, [0, 2, 4]);
    }
}
