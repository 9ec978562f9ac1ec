//! Relative sensing between neighbours: the follower's `(d, β)` of its predecessor and the
//! predecessor's bearing of its follower, from which `α = −bearing` (DESIGN.md §3).
//!
//! Two modes ([`RelativeMode`]):
//! - **range and bearing**: a dedicated sensor like the e-puck range-and-bearing board
//!   (Gutiérrez et al., ICRA 2009), which measures range and bearing of another robot's
//!   emitter: [`RangeBearing`] adds Gaussian range and bearing noise and limits range and field
//!   of view. It sees through other robots (no occlusion).
//! - **ring**: no dedicated sensor; `(d, β)` come from the robot's own range ring
//!   ([`RangeRing::estimate_relative`]).
//!
//! In both, [`RelativeDevice`] samples at most every `update_period` seconds and holds the
//! last value in between.

use core::f64::consts::TAU;

use swath_core::follower::RelativeMeasurement;
use swath_core::math::{Pose, Vec2, wrap_angle};

use super::range::RangeRing;
use crate::rng::Rng;

/// How a robot measures its neighbours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RelativeMode {
    /// A range-and-bearing sensor ([`RangeBearing`]).
    #[default]
    RangeBearing,
    /// Derived from the robot's range ring ([`RangeRing::estimate_relative`]).
    Ring,
}

/// Parameters of the relative sensing (`sensing.relative.*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeParams {
    /// Range and bearing sensor, or the ring.
    pub mode: RelativeMode,
    /// Range-and-bearing: σ of the Gaussian range error, length; >= 0.
    pub range_noise: f64,
    /// Range-and-bearing: σ of the Gaussian bearing error, radians; >= 0.
    pub bearing_noise: f64,
    /// Range-and-bearing: largest range seen, length; > 0, `f64::INFINITY` for no limit.
    pub max_range: f64,
    /// Range-and-bearing: full field of view centred on the heading, radians, in (0, 2π].
    pub fov: f64,
    /// Time between samples, seconds; >= 0 (0: every control period). In between, the last
    /// value is held.
    pub update_period: f64,
}

impl RelativeParams {
    /// Exact `(d, β)` every period, unlimited: today's behaviour.
    pub const IDEAL: RelativeParams = RelativeParams {
        mode: RelativeMode::RangeBearing,
        range_noise: 0.0,
        bearing_noise: 0.0,
        max_range: f64::INFINITY,
        fov: TAU,
        update_period: 0.0,
    };
}

impl Default for RelativeParams {
    fn default() -> Self {
        RelativeParams::IDEAL
    }
}

/// `(d, β)` of `target` seen from `observer`, exact (DESIGN.md §3: `β = wrap(θ − φ)`).
pub fn true_relative(observer: Pose, target: Vec2) -> RelativeMeasurement {
    let delta = target - observer.position();
    RelativeMeasurement { range: delta.norm(), bearing: wrap_angle(delta.angle() - observer.phi) }
}

/// A measurement's error against the truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeError {
    /// Measured minus true range, length.
    pub range: f64,
    /// Measured minus true bearing, wrapped to (−π, π], radians.
    pub bearing: f64,
}

/// The error of `measured` against the true `(d, β)` of `target` (centre, world frame) seen
/// from `observer`.
pub fn relative_error(measured: RelativeMeasurement, observer: Pose, target: Vec2) -> RelativeError {
    let truth = true_relative(observer, target);
    RelativeError {
        range: measured.range - truth.range,
        bearing: wrap_angle(measured.bearing - truth.bearing),
    }
}

/// A range-and-bearing sensor: noise, range limit and field of view; stateless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeBearing {
    params: RelativeParams,
}

impl RangeBearing {
    /// A sensor with `params` (validated; `mode` is not used).
    pub fn new(params: RelativeParams) -> RangeBearing {
        RangeBearing { params }
    }

    /// `(d, β)` of `target` (world frame) from `observer`: `None` beyond `max_range` or outside
    /// the field of view (both judged on the true values; NaN passes through); else the true values plus
    /// `N(0, range_noise²)` (clamped at 0) and `N(0, bearing_noise²)` (wrapped). Draws only
    /// for non-zero noise: a range draw, then a bearing draw.
    pub fn measure(&self, observer: Pose, target: Vec2, rng: &mut Rng) -> Option<RelativeMeasurement> {
        self.measure_truth(true_relative(observer, target), rng)
    }

    /// Whether a target at the true `(d, β)` is within range and in the field of view. NaN
    /// passes, as in the ideal sensor, for the loop's finiteness checks to report it.
    #[inline]
    fn sees(&self, truth: RelativeMeasurement) -> bool {
        let p = &self.params;
        !(truth.range > p.max_range || truth.bearing.abs() > 0.5 * p.fov)
    }

    /// [`measure`](Self::measure) from the target's true `(d, β)`, already computed.
    pub fn measure_truth(&self, truth: RelativeMeasurement, rng: &mut Rng) -> Option<RelativeMeasurement> {
        let p = &self.params;
        if !self.sees(truth) {
            return None;
        }
        let range = if p.range_noise == 0.0 {
            truth.range
        } else {
            (truth.range + rng.gaussian(p.range_noise)).max(0.0)
        };
        let bearing = if p.bearing_noise == 0.0 {
            truth.bearing
        } else {
            wrap_angle(truth.bearing + rng.gaussian(p.bearing_noise))
        };
        Some(RelativeMeasurement { range, bearing })
    }
}

/// Sample-and-hold at a fixed period: a fresh value at the first call at or after each
/// multiple of the period, the last value in between.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleHold<T> {
    period: f64,
    /// Time of the next sample, seconds; `None` before the first.
    next: Option<f64>,
    held: Option<T>,
}

impl<T: Copy> SampleHold<T> {
    /// Sampling every `period` seconds (0: at every call).
    pub fn new(period: f64) -> Self {
        SampleHold { period, next: None, held: None }
    }

    /// Whether a call at time `t` (seconds) takes a fresh sample.
    pub fn is_due(&self, t: f64) -> bool {
        match self.next {
            None => true,
            // Relative slack, so that `k·dt` a rounding error below `period` still counts.
            Some(next) => self.period == 0.0 || t >= next - 1e-9 * self.period,
        }
    }

    /// The value at time `t`: `fresh()` if a sample is due, else the held value.
    pub fn sample(&mut self, t: f64, fresh: impl FnOnce() -> Option<T>) -> Option<T> {
        if self.is_due(t) {
            self.held = fresh();
            self.next = Some(if self.period > 0.0 {
                (libm::floor((t + 1e-9 * self.period) / self.period) + 1.0) * self.period
            } else {
                t
            });
        }
        self.held
    }

    /// The held value.
    pub fn held(&self) -> Option<T> {
        self.held
    }
}

/// What a robot wants to measure with its relative sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeTarget {
    /// The target robot's centre, world frame (range-and-bearing mode).
    pub position: Vec2,
    /// The target's body radius, length (ring mode: added to the shortest return).
    pub radius: f64,
    /// Where the target should be, body frame, radians (ring mode: centre of the half ring
    /// searched). `σπ/2` for a follower looking at its predecessor, `−σπ/2` for a
    /// predecessor looking at its follower.
    pub expected_bearing: f64,
}

/// One relative sensor of one robot (toward its predecessor, or toward its follower), in
/// either mode, with its sample-and-hold.
///
/// What every call reads (the flag, the mode and the hold; 64 bytes) comes first, on a line
/// of memory of its own (`repr(C)`, aligned to 64): one line fetched a call, not three.
#[derive(Debug, Clone)]
#[repr(C, align(64))]
pub struct RelativeDevice {
    /// A noiseless range-and-bearing sensor sampled every period (the ideal one): each call
    /// is the truth through the sensor's limits, and the hold is not used.
    every_period_noiseless: bool,
    /// `params.mode`, fixed with them.
    mode: RelativeMode,
    hold: SampleHold<RelativeMeasurement>,
    params: RelativeParams,
    sensor: RangeBearing,
}

impl RelativeDevice {
    /// A device with `params` (validated).
    pub fn new(params: RelativeParams) -> RelativeDevice {
        RelativeDevice {
            mode: params.mode,
            params,
            sensor: RangeBearing::new(params),
            hold: SampleHold::new(params.update_period),
            every_period_noiseless: params.mode == RelativeMode::RangeBearing
                && params.range_noise == 0.0
                && params.bearing_noise == 0.0
                && params.update_period == 0.0,
        }
    }

    /// Its parameters.
    pub fn params(&self) -> &RelativeParams {
        &self.params
    }

    /// The measurement at time `t` (seconds) of `target` by a robot at `observer` (world
    /// frame), or the held one between samples.
    ///
    /// Range-and-bearing mode draws from `rng` (the device's stream:
    /// [`crate::rng::Device::RelativeToPredecessor`] or `RelativeToFollower`) and ignores
    /// `ring`. Ring mode reads the latest readings of `ring`, the observer's own range ring
    /// (so measure the ring first, this period; `None` gives no measurement), and draws
    /// nothing: its noise is the ring's.
    pub fn measure(
        &mut self,
        t: f64,
        observer: Pose,
        target: &RelativeTarget,
        ring: Option<&RangeRing>,
        rng: &mut Rng,
    ) -> Option<RelativeMeasurement> {
        self.sample(t, || true_relative(observer, target.position), target, ring, rng)
    }

    /// [`measure`](Self::measure) given the target's true `(d, β)` from the observer (the loop
    /// shares one [`LinkTruth`](super::LinkTruth) per link); `target.position` is not used.
    #[inline]
    pub fn measure_truth(
        &mut self,
        t: f64,
        truth: RelativeMeasurement,
        target: &RelativeTarget,
        ring: Option<&RangeRing>,
        rng: &mut Rng,
    ) -> Option<RelativeMeasurement> {
        if self.every_period_noiseless {
            // What `sample` does here, without its tests: a hold of period 0 takes a fresh value
            // at every call, and a sensor without noise draws nothing and reads the truth
            // wherever it sees the target ([`RangeBearing::measure_truth`] with both noises 0).
            // Such a device never reads its hold (it returns every sample as it takes it, and
            // its parameters never change), so the sample is not stored there.
            return self.sensor.sees(truth).then_some(truth);
        }
        self.sample_truth(t, truth, target, ring, rng)
    }

    /// [`measure_truth`](Self::measure_truth) of a device with noise, a period or a ring: out
    /// of line, so that the ideal device's path stays small where it is inlined.
    #[inline(never)]
    fn sample_truth(
        &mut self,
        t: f64,
        truth: RelativeMeasurement,
        target: &RelativeTarget,
        ring: Option<&RangeRing>,
        rng: &mut Rng,
    ) -> Option<RelativeMeasurement> {
        self.sample(t, || truth, target, ring, rng)
    }

    fn sample(
        &mut self,
        t: f64,
        truth: impl FnOnce() -> RelativeMeasurement,
        target: &RelativeTarget,
        ring: Option<&RangeRing>,
        rng: &mut Rng,
    ) -> Option<RelativeMeasurement> {
        let (mode, sensor) = (self.mode, &self.sensor);
        self.hold.sample(t, || match mode {
            RelativeMode::RangeBearing => sensor.measure_truth(truth(), rng),
            RelativeMode::Ring => ring?.estimate_relative(target.expected_bearing, target.radius),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_hold_with_a_period_that_is_not_a_multiple_of_dt() {
        // dt = 0.03, period 0.1: samples at the first step at or after 0, 0.1, 0.2, …:
        // t = 0, 0.12, 0.21, 0.3, 0.42, …
        let mut hold = SampleHold::new(0.1);
        let mut fresh_at = Vec::new();
        for step in 0..15u32 {
            let t = f64::from(step) * 0.03;
            if hold.is_due(t) {
                fresh_at.push(step);
            }
            hold.sample(t, || Some(step));
        }
        assert_eq!(fresh_at, [0, 4, 7, 10, 14]);
        assert_eq!(hold.held(), Some(14));
    }

    /// The ideal device's shortcut gives what the general path gives, call after call.
    #[test]
    fn noiseless_every_period_device_matches_the_general_path() {
        let mut fast =
            RelativeDevice::new(RelativeParams { max_range: 3.0, fov: 2.0, ..RelativeParams::IDEAL });
        assert!(fast.every_period_noiseless);
        let mut general = fast.clone();
        general.every_period_noiseless = false;
        let mut rng = crate::rng::stream(7, 2, crate::rng::Device::RelativeToPredecessor);
        let target = RelativeTarget { position: Vec2::ZERO, radius: 0.1, expected_bearing: 1.0 };
        for (k, (range, bearing)) in
            [(1.0, 0.5), (3.5, 0.1), (2.0, -0.99), (2.0, 1.2), (f64::NAN, 0.0)].into_iter().enumerate()
        {
            let truth = RelativeMeasurement { range, bearing };
            let t = 0.01 * k as f64;
            let (a, b) = (
                fast.measure_truth(t, truth, &target, None, &mut rng),
                general.measure_truth(t, truth, &target, None, &mut rng),
            );
            assert_eq!(format!("{a:?}"), format!("{b:?}"));
        }
    }

    #[test]
    fn zero_period_samples_every_call() {
        let mut hold = SampleHold::new(0.0);
        for step in 0..5u32 {
            assert_eq!(hold.sample(0.5, || Some(step)), Some(step));
        }
    }
}
