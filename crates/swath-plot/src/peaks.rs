//! Where the formation errors peak, against the shape of the wall (docs/peaks.md).
//!
//! A [`Track`] holds, per recorded period, the leader's position and every follower's
//! `(Δd, Δβ, γ)`: [`Track::read`] takes them from a run folder, [`TrackRecorder`] from a
//! simulation as it runs. [`analyse`] places each error peak after the settling time on the
//! wall, at the point of the wall nearest to the leader:
//!
//! - **ellipse** `x = cx + a cos t, y = cy + b sin t`: by the parameter `t` of that point
//!   ([`Wall::ellipse_parameter`]). The curvature is highest at the ends of the major axis
//!   (`t = 0, π` when `a ≥ b`: the ends `x = cx ± a`). The run is cut into laps of the
//!   leader's unwrapped parameter, each starting where it crosses a point of lowest curvature
//!   (`t = ±π/2`), so that each lap holds both ends whole; in each lap, each signal's two
//!   largest maxima at least a quarter lap apart are its peaks, with their signed offset from
//!   the nearest end (positive: past it, in the direction of travel), in degrees of parameter
//!   and in arc length along the wall.
//! - **sine** `y = y0 + A sin(f x)`: by the `x` of that point. Seen from the robots' side the
//!   wall bulges toward them (convex, like the ellipse seen from outside) where its curvature
//!   turns it toward them, and recedes (non-convex: the robots are inside the bend) where it
//!   turns away: with `y'' = −A f² sin(f x)` and the robots below the wall, the wall is
//!   non-convex where `y'' < 0` (the crests) and convex where `y'' > 0` (the troughs); above
//!   it, the other way round. The run is cut into periods `2π/f` of `x`, starting where
//!   `f x` is a multiple of `2π`; each signal's peak in a period is its largest value there.
//!
//! Other walls have no landmarks here: [`analyse`] returns `None`.

use std::collections::HashMap;
use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::path::Path;

use serde::Serialize;
use swath_core::math::{Vec2, wrap_angle};
use swath_sim::scenario::Scenario;
use swath_sim::sim::{Observer, StepView};
use swath_sim::wall::{Wall, WallShape};

use crate::error::PlotError;
use swath_sim::csv_reader::CsvReader;

const TRAJECTORY_HEADER: [&str; 7] = ["t", "robot", "x", "y", "phi", "v", "omega"];
const ERRORS_HEADER: [&str; 6] = ["t", "robot", "d_err", "beta_err", "gamma", "wall_err"];

/// Largest offset from an end of the ellipse, degrees of its parameter, at which a peak counts
/// as at the end (the paper's "at the points of highest curvature").
pub const ENDS_WINDOW_DEG: f64 = 20.0;

/// The leader's position and the followers' errors, one entry per recorded period.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Track {
    /// Times, seconds.
    pub t: Vec<f64>,
    /// The leader's world position at each time, length unit.
    pub leader: Vec<Vec2>,
    /// Per follower (robot 2 first), per time: `[Δd, Δβ, γ]` (length unit, radians, radians).
    pub followers: Vec<Vec<[f64; 3]>>,
}

impl Track {
    /// Reads `trajectory.csv` (the leader's rows) and `errors.csv` (the followers' rows) of the
    /// run folder `dir`, for a run of `robots` robots. Times at which the leader's row is
    /// missing are skipped.
    pub fn read(dir: &Path, robots: usize) -> Result<Track, PlotError> {
        let path = dir.join("trajectory.csv");
        let mut csv = CsvReader::open(&path, &TRAJECTORY_HEADER)?;
        let mut leader = HashMap::new();
        while let Some(rec) = csv.next_record(&TRAJECTORY_HEADER, false)? {
            let t = rec.number(0)?;
            if rec.robot(1, robots)? == 1 {
                leader.insert(t.to_bits(), Vec2::new(rec.number(2)?, rec.number(3)?));
            }
        }
        let path = dir.join("errors.csv");
        let mut csv = CsvReader::open(&path, &ERRORS_HEADER)?;
        let followers = robots.saturating_sub(1);
        let mut track = Track { followers: vec![Vec::new(); followers], ..Track::default() };
        let mut row = vec![[0.0; 3]; followers];
        let mut row_t = None;
        while let Some(rec) = csv.next_record(&ERRORS_HEADER, false)? {
            let t = rec.number(0)?;
            let robot = rec.robot(1, robots)?;
            if robot == 1 {
                continue;
            }
            if row_t.is_some_and(|t0: f64| t0 != t) {
                track.close_row(row_t, &leader, &row);
            }
            row_t = Some(t);
            row[robot - 2] = [rec.number(2)?, rec.number(3)?, rec.number(4)?];
        }
        track.close_row(row_t, &leader, &row);
        Ok(track)
    }

    fn close_row(&mut self, t: Option<f64>, leader: &HashMap<u64, Vec2>, row: &[[f64; 3]]) {
        if let Some((t, &p)) = t.and_then(|t| leader.get(&t.to_bits()).map(|p| (t, p))) {
            self.push(t, p, row);
        }
    }

    /// Appends one time: the leader at `leader`, follower `k` with errors `errors[k]`.
    pub fn push(&mut self, t: f64, leader: Vec2, errors: &[[f64; 3]]) {
        self.t.push(t);
        self.leader.push(leader);
        if self.followers.len() < errors.len() {
            self.followers.resize(errors.len(), Vec::new());
        }
        for (f, e) in self.followers.iter_mut().zip(errors) {
            f.push(*e);
        }
    }
}

/// An [`Observer`] that keeps a [`Track`] of every `every`-th period (as `record_every`).
#[derive(Debug, Clone)]
pub struct TrackRecorder {
    /// What was recorded.
    pub track: Track,
    every: u64,
    row: Vec<[f64; 3]>,
}

impl TrackRecorder {
    /// Records every `every`-th period (at least every period).
    pub fn new(every: u32) -> TrackRecorder {
        TrackRecorder { track: Track::default(), every: u64::from(every.max(1)), row: Vec::new() }
    }
}

impl Observer for TrackRecorder {
    fn on_step(&mut self, view: &StepView<'_>) -> std::io::Result<()> {
        if !view.step.is_multiple_of(self.every) || view.robots.is_empty() {
            return Ok(());
        }
        self.row.clear();
        self.row.extend(
            view.errors
                .iter()
                .skip(1)
                .map(|e| [e.d_err.unwrap_or(0.0), e.beta_err.unwrap_or(0.0), e.gamma.unwrap_or(0.0)]),
        );
        self.track.push(view.t, view.robots[0].pose.position(), &self.row);
        Ok(())
    }
}

/// The wall's landmarks a peak is placed against.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WallKind {
    /// An ellipse: peaks by parameter, against the ends of the major axis.
    Ellipse,
    /// A sine: peaks by x, against its convex and non-convex parts.
    Sine,
}

/// Which of the two angle errors a peak belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Signal {
    /// `|Δβ|`, radians.
    BetaErr,
    /// `|γ|`, radians.
    Gamma,
}

impl Signal {
    /// Both, in the order reported.
    pub const ALL: [Signal; 2] = [Signal::BetaErr, Signal::Gamma];

    fn column(self) -> usize {
        match self {
            Signal::BetaErr => 1,
            Signal::Gamma => 2,
        }
    }

    /// `|Δβ|` or `|γ|`.
    pub fn label(self) -> &'static str {
        match self {
            Signal::BetaErr => "|Δβ|",
            Signal::Gamma => "|γ|",
        }
    }
}

/// One window of the run: a lap of the ellipse or a period of the sine.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Window {
    /// Time the leader entered it, seconds.
    pub t_start: f64,
    /// Time the leader left it, seconds.
    pub t_end: f64,
}

/// Where on the wall a peak is (the point nearest to the leader at the time of the peak).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Place {
    /// On an ellipse.
    Ellipse {
        /// Parameter of the point, degrees in (−180, 180].
        parameter_deg: f64,
        /// Signed offset from the nearest end (`t = 0, π` when `a ≥ b`), degrees of
        /// parameter; positive past the end in the direction of travel.
        from_end_deg: f64,
        /// The same offset as arc length along the wall, length unit.
        from_end_arc: f64,
    },
    /// On a sine.
    Sine {
        /// x of the point, length unit.
        x: f64,
        /// Whether the wall is non-convex there as seen from the robots' side.
        non_convex: bool,
        /// Signed offset from the nearest point of highest curvature on the non-convex side
        /// (a crest when the robots are below), along x in the direction of travel.
        from_non_convex_apex: f64,
        /// The same from the nearest apex on the convex side (a trough when they are below).
        from_convex_apex: f64,
    },
}

impl Place {
    /// Whether the place is where the paper puts its peaks: within [`ENDS_WINDOW_DEG`] of an
    /// end of the ellipse, or on a non-convex part of the sine.
    pub fn at_paper_peak(&self) -> bool {
        match *self {
            Place::Ellipse { from_end_deg, .. } => from_end_deg.abs() <= ENDS_WINDOW_DEG,
            Place::Sine { non_convex, .. } => non_convex,
        }
    }
}

/// One peak of one signal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Peak {
    /// Index of its window in [`PeakReport::windows`].
    pub window: usize,
    /// Time, seconds.
    pub t: f64,
    /// The error's absolute value there, radians.
    pub value: f64,
    /// Where on the wall.
    pub place: Place,
}

/// The peaks of one signal of one follower.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SignalPeaks {
    /// Which signal.
    pub signal: Signal,
    /// Its largest absolute value after the settling time, radians.
    pub max: f64,
    /// Its largest absolute value where the paper puts the peaks (see
    /// [`Place::at_paper_peak`]), after the settling time, radians.
    pub max_at_paper_peaks: f64,
    /// Its largest absolute value elsewhere, after the settling time, radians.
    pub max_elsewhere: f64,
    /// Two per lap of an ellipse, one per period of a sine, in time order.
    pub peaks: Vec<Peak>,
}

/// The peaks of one follower.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FollowerPeaks {
    /// Robot number (2 is the first follower).
    pub robot: usize,
    /// `|Δβ|` then `|γ|`.
    pub signals: Vec<SignalPeaks>,
}

/// Where every follower's angle errors peak: what `peaks.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PeakReport {
    /// The wall's kind.
    pub wall: WallKind,
    /// Peaks are looked for from this time on, seconds (the scenario's settling time).
    pub settle_time: f64,
    /// [`ENDS_WINDOW_DEG`] for an ellipse; `None` for a sine.
    pub ends_window_deg: Option<f64>,
    /// For a sine, whether the robots are below it; `None` for an ellipse.
    pub robots_below: Option<bool>,
    /// The complete laps (ellipse) or periods (sine) after the settling time.
    pub windows: Vec<Window>,
    /// One entry per follower.
    pub followers: Vec<FollowerPeaks>,
}

impl PeakReport {
    /// The peaks of `robot`'s `signal`.
    pub fn signal(&self, robot: usize, signal: Signal) -> Option<&SignalPeaks> {
        self.followers.iter().find(|f| f.robot == robot)?.signals.iter().find(|s| s.signal == signal)
    }
}

/// Where the wall's landmarks are, and how a leader position maps onto them.
enum Geometry {
    Ellipse {
        wall: Wall,
        a: f64,
        b: f64,
        /// Parameter of the first end (0 when `a ≥ b`, π/2 otherwise).
        end: f64,
    },
    Sine {
        wall: Wall,
        amplitude: f64,
        frequency: f64,
    },
}

impl Geometry {
    fn new(shape: &WallShape) -> Option<Geometry> {
        let wall = Wall::new(shape).ok()?;
        match *shape {
            WallShape::Ellipse { semi_axes, .. } => Some(Geometry::Ellipse {
                wall,
                a: semi_axes.x,
                b: semi_axes.y,
                end: if semi_axes.x >= semi_axes.y { 0.0 } else { FRAC_PI_2 },
            }),
            WallShape::Sine { amplitude, frequency, .. } if amplitude != 0.0 && frequency > 0.0 => {
                Some(Geometry::Sine { wall, amplitude, frequency })
            }
            _ => None,
        }
    }

    /// The leader's coordinate along the wall: the ellipse parameter (radians) of the nearest
    /// point, or its x.
    fn coordinate(&self, p: Vec2) -> f64 {
        match self {
            Geometry::Ellipse { wall, .. } => wall.ellipse_parameter(p).unwrap_or(0.0),
            Geometry::Sine { wall, .. } => wall.closest_point(p).x,
        }
    }
}

/// Places the peaks of every follower's `|Δβ|` and `|γ|` of `track` after `scenario`'s
/// settling time on `scenario`'s wall (see the module docs); `None` for a wall that is not an
/// ellipse or a non-flat sine, or without any follower.
pub fn analyse(scenario: &Scenario, track: &Track) -> Option<PeakReport> {
    let geometry = Geometry::new(scenario.wall.as_ref()?)?;
    if track.followers.is_empty() || track.t.is_empty() {
        return None;
    }
    let settle = scenario.metrics.settle_time;
    let first = track.t.iter().position(|&t| t >= settle)?;
    // The coordinate, unwrapped for the ellipse, and the direction of travel.
    let mut u: Vec<f64> = Vec::with_capacity(track.t.len());
    for &p in &track.leader {
        let c = geometry.coordinate(p);
        u.push(match (&geometry, u.last()) {
            (Geometry::Ellipse { .. }, Some(&prev)) => prev + wrap_angle(c - prev),
            _ => c,
        });
    }
    let last = *u.last()?;
    let direction = if last >= u[first] { 1.0 } else { -1.0 };

    // Windows: from the first boundary ahead of the leader at the settling time, one period
    // (2π of parameter, or 2π/f of x) each, complete ones only.
    let (period, boundary) = match &geometry {
        Geometry::Ellipse { end, .. } => (TAU, end + FRAC_PI_2),
        Geometry::Sine { frequency, .. } => (TAU / frequency, 0.0),
    };
    // Boundaries repeat every half lap on the ellipse (both points of lowest curvature).
    let step = match geometry {
        Geometry::Ellipse { .. } => PI,
        Geometry::Sine { .. } => period,
    };
    let s0 = direction * u[first];
    let k = ((s0 - direction * boundary) / step).ceil();
    let mut start = direction * boundary + k * step;
    let mut windows = Vec::new();
    let mut ranges = Vec::new();
    while start + period <= direction * last {
        let idx: Vec<usize> =
            (first..u.len()).filter(|&i| (start..start + period).contains(&(direction * u[i]))).collect();
        if let (Some(&i0), Some(&i1)) = (idx.first(), idx.last()) {
            windows.push(Window { t_start: track.t[i0], t_end: track.t[i1] });
            ranges.push(idx);
        }
        start += period;
    }

    let robots_below = match &geometry {
        Geometry::Sine { wall, .. } => {
            let p = track.leader[first];
            Some(p.y < wall.closest_point(p).y)
        }
        Geometry::Ellipse { .. } => None,
    };
    let place = |i: usize| -> Place {
        match geometry {
            Geometry::Ellipse { a, b, end, .. } => {
                let t = wrap_angle(u[i]);
                // Nearest end: `end` or `end + π`.
                let from = [end, end + PI]
                    .map(|e| wrap_angle(t - e))
                    .into_iter()
                    .min_by(|x, y| x.abs().total_cmp(&y.abs()))
                    .unwrap_or(0.0);
                let e = t - from;
                Place::Ellipse {
                    parameter_deg: t.to_degrees(),
                    from_end_deg: direction * from.to_degrees(),
                    from_end_arc: direction * from.signum() * ellipse_arc(a, b, e, t),
                }
            }
            Geometry::Sine { amplitude, frequency, .. } => {
                let x = u[i];
                let curvature = -amplitude * frequency * frequency * (frequency * x).sin();
                let below = robots_below.unwrap_or(true);
                let non_convex = if below { curvature < 0.0 } else { curvature > 0.0 };
                // Apexes: sin(f x) = ±1. For A > 0 and robots below, the crests (sin = 1)
                // are the non-convex apexes.
                let crest_sign = if (amplitude > 0.0) == below { 1.0 } else { -1.0 };
                let apex = |s: f64| {
                    let phase = if s > 0.0 { FRAC_PI_2 } else { -FRAC_PI_2 };
                    let nearest = ((frequency * x - phase) / TAU).round() * TAU + phase;
                    direction * (x - nearest / frequency)
                };
                Place::Sine {
                    x,
                    non_convex,
                    from_non_convex_apex: apex(crest_sign),
                    from_convex_apex: apex(-crest_sign),
                }
            }
        }
    };

    let followers = track
        .followers
        .iter()
        .enumerate()
        .map(|(k, errors)| {
            let signals = Signal::ALL
                .iter()
                .map(|&signal| {
                    let value = |i: usize| errors[i][signal.column()].abs();
                    let (mut max, mut at, mut away) = (0.0_f64, 0.0_f64, 0.0_f64);
                    for i in first..errors.len() {
                        max = max.max(value(i));
                        if place(i).at_paper_peak() {
                            at = at.max(value(i));
                        } else {
                            away = away.max(value(i));
                        }
                    }
                    let wanted = match geometry {
                        Geometry::Ellipse { .. } => 2,
                        Geometry::Sine { .. } => 1,
                    };
                    let mut peaks = Vec::new();
                    for (w, idx) in ranges.iter().enumerate() {
                        let mut order = idx.clone();
                        order.sort_by(|&i, &j| value(j).total_cmp(&value(i)));
                        let mut picked: Vec<usize> = Vec::new();
                        for i in order {
                            // A quarter lap apart, on the circle of the parameter.
                            let apart = picked.iter().all(|&j| wrap_angle(u[i] - u[j]).abs() >= FRAC_PI_2);
                            if apart {
                                picked.push(i);
                            }
                            if picked.len() == wanted {
                                break;
                            }
                        }
                        picked.sort_unstable();
                        peaks.extend(picked.into_iter().map(|i| Peak {
                            window: w,
                            t: track.t[i],
                            value: value(i),
                            place: place(i),
                        }));
                    }
                    SignalPeaks { signal, max, max_at_paper_peaks: at, max_elsewhere: away, peaks }
                })
                .collect();
            FollowerPeaks { robot: k + 2, signals }
        })
        .collect();
    Some(PeakReport {
        wall: match geometry {
            Geometry::Ellipse { .. } => WallKind::Ellipse,
            Geometry::Sine { .. } => WallKind::Sine,
        },
        settle_time: settle,
        ends_window_deg: matches!(geometry, Geometry::Ellipse { .. }).then_some(ENDS_WINDOW_DEG),
        robots_below,
        windows,
        followers,
    })
}

/// Arc length of the ellipse `(a cos t, b sin t)` between parameters `t0` and `t1` (|t1 − t0|
/// at most π), by Simpson's rule on 64 intervals: the integrand `√(a² sin² t + b² cos² t)` is
/// smooth, so the error is far below what is reported.
pub fn ellipse_arc(a: f64, b: f64, t0: f64, t1: f64) -> f64 {
    let f = |t: f64| (a * a * t.sin().powi(2) + b * b * t.cos().powi(2)).sqrt();
    let n = 64;
    let h = (t1 - t0) / f64::from(n);
    let mut sum = f(t0) + f(t1);
    for k in 1..n {
        sum += f(t0 + h * f64::from(k)) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    (sum * h / 3.0).abs()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A built-in whose peaks are looked for from t = 0.
    fn scenario(name: &str) -> Scenario {
        swath_sim::scenario::load(name, &["metrics.settle_time=0".into()], None).expect("built-in").0
    }

    #[test]
    fn quarter_ellipse_arc() {
        // A circle of radius 2: a quarter is π.
        assert!((ellipse_arc(2.0, 2.0, 0.0, FRAC_PI_2) - PI).abs() < 1e-12);
        // Ellipse 20 × 10: the perimeter by Ramanujan's formula is 96.884; a quarter 24.221.
        let h: f64 = (10.0_f64 / 30.0).powi(2);
        let ramanujan = PI * 30.0 * (1.0 + 3.0 * h / (10.0 + (4.0 - 3.0 * h).sqrt()));
        assert!((4.0 * ellipse_arc(20.0, 10.0, 0.0, FRAC_PI_2) - ramanujan).abs() < 1e-3);
    }

    /// A synthetic lap: a leader 5 outside the paper's ellipse, going round it
    /// counter-clockwise, with an error that peaks 10° after each end.
    #[test]
    fn ellipse_peaks_are_placed_against_the_ends() {
        let sc = scenario("paper-convex");
        let mut track = Track::default();
        for k in 0..=3000 {
            // From the bottom (−π/2), two and a half laps.
            let t = -FRAC_PI_2 + 5.0 * PI * f64::from(k) / 3000.0;
            let n = Vec2::new(10.0 * t.cos(), 20.0 * t.sin());
            let n = n * (1.0 / n.norm());
            let p = Vec2::new(20.0 * t.cos(), 15.0 + 10.0 * t.sin()) + n * 5.0;
            let bump = |c: f64| (-(wrap_angle(t - c) / 0.05).powi(2)).exp();
            let e = 0.1 * (bump(10_f64.to_radians()) + bump(PI + 10_f64.to_radians()));
            track.push(f64::from(k), p, &[[0.0, e, -e]]);
        }
        let report = analyse(&sc, &track).expect("an ellipse");
        assert_eq!(report.wall, WallKind::Ellipse);
        // Laps start at the first ±π/2 after t = 0, i.e. at −π/2 itself: two whole laps.
        assert_eq!(report.windows.len(), 2, "{:?}", report.windows);
        for signal in Signal::ALL {
            let s = report.signal(2, signal).expect("robot 2");
            assert_eq!(s.peaks.len(), 4);
            for p in &s.peaks {
                let Place::Ellipse { from_end_deg, from_end_arc, .. } = p.place else { panic!() };
                // The bump is sampled every 0.3°: the peak within half a sample of +10°.
                assert!((from_end_deg - 10.0).abs() < 0.4, "{p:?}");
                // 10° of parameter at the end of the 20 × 10 ellipse: about b·0.1745 = 1.75.
                assert!((from_end_arc - 1.75).abs() < 0.05, "{p:?}");
                assert!(p.place.at_paper_peak());
            }
            assert!(s.max_elsewhere < 1e-3 && s.max_at_paper_peaks > 0.099);
        }
    }

    /// Below the paper's sine, heading +x: the crests (sin(0.1 x) = 1) are non-convex.
    #[test]
    fn sine_parts_seen_from_below() {
        let sc = scenario("paper-nonconvex");
        let mut track = Track::default();
        for k in 0..=1500 {
            let x = 0.1 * f64::from(k);
            // A peak at the crest x = 5π + 20π = 25π ≈ 78.5 and a smaller one at the trough 15π.
            let bump = |c: f64| (-((x - c) / 2.0).powi(2)).exp();
            let e = bump(25.0 * PI) + 0.5 * bump(15.0 * PI);
            track.push(x, Vec2::new(x, -5.0), &[[0.0, e, e]]);
        }
        let report = analyse(&sc, &track).expect("a sine");
        assert_eq!(report.robots_below, Some(true));
        // Periods of 20π ≈ 62.8 from x = 0: [0, 62.8) and [62.8, 125.7) is past the end.
        assert_eq!(report.windows.len(), 2);
        let s = report.signal(2, Signal::BetaErr).expect("robot 2");
        let Place::Sine { x, non_convex, from_non_convex_apex, from_convex_apex } = s.peaks[1].place else {
            panic!()
        };
        assert!((x - 25.0 * PI).abs() < 0.1 && non_convex && from_non_convex_apex.abs() < 0.1, "{s:?}");
        assert!((from_convex_apex.abs() - 10.0 * PI).abs() < 0.1);
        let Place::Sine { non_convex, .. } = s.peaks[0].place else { panic!() };
        assert!(!non_convex, "the trough's bump leads the first period: {s:?}");
        assert!((s.max_at_paper_peaks - 1.0).abs() < 1e-3 && (s.max_elsewhere - 0.5).abs() < 1e-2);
    }
}
