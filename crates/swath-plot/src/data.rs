//! Loading a run folder: the scenario, and the CSV files streamed into bounded summaries.

use std::path::Path;

use swath_sim::scenario::{LeaderMode, Scenario};
use swath_sim::wall::{Wall, WallShape};

use crate::decimate::{Decimator, PathDecimator};
use crate::error::{CsvErrorKind, PlotError};
use swath_sim::csv_reader::CsvReader;

/// Points kept per curve at most (a curve is one robot's path or one error signal).
pub const MAX_POINTS_PER_CURVE: usize = 5000;
/// Points kept over all curves of one file at most, so that memory stays bounded with many
/// followers; each curve keeps at least [`MIN_POINTS_PER_CURVE`].
const MAX_POINTS_PER_FILE: usize = 600_000;
/// Fewest points kept per curve.
const MIN_POINTS_PER_CURVE: usize = 240;
/// Most semi-local frames drawn; beyond, every k-th frame is drawn (k a power of two).
pub const MAX_FRAMES: usize = 400;
/// Most robot snapshots drawn in the frames figure.
const MAX_SNAPSHOTS: usize = 40;
/// Snapshots of the robots aimed at over a run.
const SNAPSHOTS_WANTED: f64 = 9.0;

const TRAJECTORY_HEADER: [&str; 7] = ["t", "robot", "x", "y", "phi", "v", "omega"];
const ERRORS_HEADER: [&str; 6] = ["t", "robot", "d_err", "beta_err", "gamma", "wall_err"];
const FRAMES_HEADER: [&str; 4] = ["t", "x", "y", "phi"];

/// A world pose: length units and radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub phi: f64,
}

/// An axis-aligned box in data units; empty when `x0 > x1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
}

impl Bounds {
    pub const EMPTY: Bounds =
        Bounds { x0: f64::INFINITY, x1: f64::NEG_INFINITY, y0: f64::INFINITY, y1: f64::NEG_INFINITY };

    pub fn include(&mut self, (x, y): (f64, f64)) {
        self.x0 = self.x0.min(x);
        self.x1 = self.x1.max(x);
        self.y0 = self.y0.min(y);
        self.y1 = self.y1.max(y);
    }

    pub fn is_empty(&self) -> bool {
        !(self.x0 <= self.x1 && self.y0 <= self.y1)
    }

    pub fn contains(&self, (x, y): (f64, f64)) -> bool {
        (self.x0..=self.x1).contains(&x) && (self.y0..=self.y1).contains(&y)
    }

    pub fn width(&self) -> f64 {
        self.x1 - self.x0
    }

    pub fn height(&self) -> f64 {
        self.y1 - self.y0
    }

    /// Grown by `m` on every side.
    pub fn grown(&self, m: f64) -> Bounds {
        Bounds { x0: self.x0 - m, x1: self.x1 + m, y0: self.y0 - m, y1: self.y1 + m }
    }
}

/// The wall as drawn: one part for a simple wall, one per part for a composite.
#[derive(Debug, Clone)]
pub struct WallDrawing {
    pub parts: Vec<WallPart>,
}

/// One connected part of the wall.
#[derive(Debug, Clone)]
pub struct WallPart {
    /// Vertices (decimated for very long polylines), world frame, length units.
    pub outline: Vec<(f64, f64)>,
    /// Whether the part is a closed curve.
    pub closed: bool,
}

/// All robots at one recorded instant.
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// Time, seconds.
    pub t: f64,
    /// Pose of robot `i + 1`, if it has a row at `t`.
    pub poses: Vec<Option<Pose>>,
}

/// Error signals of one follower, decimated; each point is `(t [s], value)`.
#[derive(Debug, Clone)]
pub struct FollowerErrors {
    /// Robot number (2 for the first follower).
    pub robot: usize,
    /// Δd, length units.
    pub d_err: Vec<(f64, f64)>,
    /// Δβ, radians.
    pub beta_err: Vec<(f64, f64)>,
    /// γ, radians.
    pub gamma: Vec<(f64, f64)>,
}

/// What the figures need from a run folder.
#[derive(Debug, Clone)]
pub struct RunData {
    /// Scenario name.
    pub name: String,
    /// Robots, leader included.
    pub robots: usize,
    /// Desired spacing L, length units.
    pub spacing: f64,
    /// Leader's wall distance d_w (servo leaders), length units.
    pub wall_distance: Option<f64>,
    /// Body radius of robot `i + 1`, length units.
    pub radii: Vec<f64>,
    /// The wall, if the scenario has one.
    pub wall: Option<WallDrawing>,
    /// Path of robot `i + 1`, decimated, length units.
    pub paths: Vec<Vec<(f64, f64)>>,
    /// Box around every recorded robot position (exact, not decimated).
    pub robot_bounds: Bounds,
    /// First and last time of `trajectory.csv`, seconds.
    pub time_span: Option<(f64, f64)>,
    /// Robots at regular times, `snapshot_interval` apart.
    pub snapshots: Vec<Snapshot>,
    /// Time between snapshots, seconds.
    pub snapshot_interval: f64,
    /// Semi-local frames drawn (every `frame_stride`-th of the file), world poses.
    pub frames: Vec<Pose>,
    /// Frames in `frames.csv`.
    pub frame_count: u64,
    /// One frame of this many is drawn.
    pub frame_stride: u64,
    /// Errors of each follower, in robot order.
    pub errors: Vec<FollowerErrors>,
    /// The scenario's settling time (`metrics.settle_time`), seconds: the error figure draws
    /// the errors after it again, on their own scale.
    pub settle_time: f64,
}

/// Reads the run folder `dir`: `scenario.toml`, `trajectory.csv`, `errors.csv`, `frames.csv`.
pub fn load(dir: &Path) -> Result<RunData, PlotError> {
    let scenario_path = dir.join("scenario.toml");
    let text =
        std::fs::read_to_string(&scenario_path).map_err(|e| PlotError::from_open(&scenario_path, e))?;
    let scenario = Scenario::from_toml_str(&text)
        .map_err(|source| PlotError::Scenario { path: scenario_path.clone(), source })?;
    drop(text);
    let robots = scenario.formation.followers + 1;
    let wall = match &scenario.wall {
        Some(shape) => {
            let wall =
                Wall::new(shape).map_err(|source| PlotError::Wall { path: scenario_path.clone(), source })?;
            // A composite wall is drawn part by part, so that the gaps between parts stay open.
            let closed: Vec<bool> = match shape {
                WallShape::Composite { parts } => {
                    parts.iter().map(|p| Wall::new(p).is_ok_and(|w| w.is_closed())).collect()
                }
                _ => vec![wall.is_closed()],
            };
            let outlines = wall.outlines();
            let budget = (4 * MAX_POINTS_PER_CURVE / outlines.len().max(1)).max(MIN_POINTS_PER_CURVE);
            let parts = outlines
                .iter()
                .zip(closed.iter().chain(std::iter::repeat(&false)))
                .map(|(outline, &closed)| {
                    let mut d = PathDecimator::new(budget);
                    for v in outline {
                        d.push((v.x, v.y));
                    }
                    WallPart { outline: d.points(), closed }
                })
                .collect();
            Some(WallDrawing { parts })
        }
        None => None,
    };
    let wall_distance = match &scenario.leader.mode {
        LeaderMode::Servo(s) => Some(s.params.wall_distance),
        LeaderMode::Scripted(_) => None,
    };
    let mut radii = vec![scenario.formation.radius; robots];
    radii[0] = scenario.leader.radius;
    let snapshot_interval = nice_interval(scenario.duration / SNAPSHOTS_WANTED);

    let mut data = RunData {
        name: scenario.name.clone(),
        robots,
        spacing: scenario.formation.spacing,
        wall_distance,
        radii,
        wall,
        paths: Vec::new(),
        robot_bounds: Bounds::EMPTY,
        time_span: None,
        snapshots: Vec::new(),
        snapshot_interval,
        frames: Vec::new(),
        frame_count: 0,
        frame_stride: 1,
        errors: Vec::new(),
        settle_time: scenario.metrics.settle_time,
    };
    read_trajectory(&dir.join("trajectory.csv"), &mut data)?;
    read_errors(&dir.join("errors.csv"), &mut data)?;
    read_frames(&dir.join("frames.csv"), &mut data)?;
    Ok(data)
}

fn per_curve(curves: usize) -> usize {
    (MAX_POINTS_PER_FILE / curves.max(1)).clamp(MIN_POINTS_PER_CURVE, MAX_POINTS_PER_CURVE)
}

fn read_trajectory(path: &Path, data: &mut RunData) -> Result<(), PlotError> {
    let mut csv = CsvReader::open(path, &TRAJECTORY_HEADER)?;
    let mut paths = vec![PathDecimator::new(per_curve(data.robots)); data.robots];
    let mut next_snapshot = 0.0;
    while let Some(rec) = csv.next_record(&TRAJECTORY_HEADER, false)? {
        let t = rec.number(0)?;
        let robot = rec.robot(1, data.robots)?;
        let pose = Pose { x: rec.number(2)?, y: rec.number(3)?, phi: rec.number(4)? };
        rec.number(5)?;
        rec.number(6)?;
        paths[robot - 1].push((pose.x, pose.y));
        data.robot_bounds.include((pose.x, pose.y));
        data.time_span = Some(match data.time_span {
            Some((t0, t1)) => (t0.min(t), t1.max(t)),
            None => (t, t),
        });
        // Rows come grouped by time: a snapshot holds every row of the first time at or past
        // the next multiple of the interval.
        let room = data.snapshots.len() < MAX_SNAPSHOTS;
        match data.snapshots.last_mut() {
            Some(s) if s.t == t => s.poses[robot - 1] = Some(pose),
            _ if t >= next_snapshot && room => {
                let mut poses = vec![None; data.robots];
                poses[robot - 1] = Some(pose);
                data.snapshots.push(Snapshot { t, poses });
                next_snapshot = (t / data.snapshot_interval).floor() * data.snapshot_interval
                    + data.snapshot_interval * (1.0 - 1e-9);
            }
            _ => {}
        }
    }
    data.paths = paths.iter().map(PathDecimator::points).collect();
    Ok(())
}

fn read_errors(path: &Path, data: &mut RunData) -> Result<(), PlotError> {
    let mut csv = CsvReader::open(path, &ERRORS_HEADER)?;
    let followers = data.robots - 1;
    let d = Decimator::new(per_curve(3 * followers));
    let mut curves = vec![[d.clone(), d.clone(), d]; followers];
    while let Some(rec) = csv.next_record(&ERRORS_HEADER, false)? {
        let t = rec.number(0)?;
        let robot = rec.robot(1, data.robots)?;
        let values = [rec.optional(2)?, rec.optional(3)?, rec.optional(4)?];
        rec.optional(5)?;
        if robot == 1 {
            if let Some(i) = values.iter().position(Option::is_some) {
                return Err(rec.error(2 + i, CsvErrorKind::NotEmpty).into());
            }
            continue;
        }
        // An empty cell (a value that does not apply) is skipped: the curve joins across it.
        for (curve, v) in curves[robot - 2].iter_mut().zip(values) {
            if let Some(v) = v {
                curve.push((t, v));
            }
        }
    }
    data.errors = curves
        .iter()
        .enumerate()
        .map(|(i, [d, b, g])| FollowerErrors {
            robot: i + 2,
            d_err: d.points(),
            beta_err: b.points(),
            gamma: g.points(),
        })
        .collect();
    Ok(())
}

fn read_frames(path: &Path, data: &mut RunData) -> Result<(), PlotError> {
    let mut csv = CsvReader::open(path, &FRAMES_HEADER)?;
    while let Some(rec) = csv.next_record(&FRAMES_HEADER, false)? {
        rec.number(0)?;
        let pose = Pose { x: rec.number(1)?, y: rec.number(2)?, phi: rec.number(3)? };
        if data.frame_count.is_multiple_of(data.frame_stride) {
            data.frames.push(pose);
            if data.frames.len() > MAX_FRAMES {
                // Keep every other one: the kept frames are every (2 · stride)-th of the file.
                data.frames = data.frames.iter().step_by(2).copied().collect();
                data.frame_stride *= 2;
            }
        }
        data.frame_count += 1;
    }
    Ok(())
}

/// The number of the form {1, 2, 5} · 10^k nearest to `x` (> 0) on a log scale; 1 for bad input.
pub fn nice_interval(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let k = x.log10().floor();
    let base = 10f64.powf(k);
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * base)
        .min_by(|a, b| (x / a).ln().abs().total_cmp(&(x / b).ln().abs()))
        .unwrap_or(base)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_intervals() {
        assert_eq!(nice_interval(150.0 / 9.0), 20.0);
        assert_eq!(nice_interval(4.4), 5.0);
        assert_eq!(nice_interval(1.2), 1.0);
        assert_eq!(nice_interval(0.3), 0.2);
        assert_eq!(nice_interval(f64::NAN), 1.0);
    }
}
