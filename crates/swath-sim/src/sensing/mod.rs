//! What the robots can know: range sensors, the relative sensing between neighbours, the
//! message link and the leader's odometry — the "limited sensor information" of the paper.
//!
//! Each model is a type built from validated parameters (the scenario's [`SensingSpec`]) with
//! a `measure`-style step that takes the ground truth and draws its noise from its own
//! [`Rng`](crate::rng::Rng) stream ([`crate::rng::stream`]). With the ideal parameters (the
//! default) nothing is drawn and every output is exactly today's ideal one.
//!
//! - [`range`]: [`RangeFinder`] (one ray-cast sensor against the wall and the robots' bodies,
//!   with aperture, noise, quantisation, dropout, outliers, an infrared response) and
//!   [`RangeRing`] (all of a robot's sensors, one stream each); the [`Preset`]s.
//! - [`relative`]: [`RelativeDevice`], the `(d, β)` of the predecessor and the bearing of the
//!   follower (for `α`), by a range-and-bearing sensor or from the ring, with sample-and-hold.
//! - [`link`]: [`Link`], latency in periods, loss, hold-last-value.
//! - [`odometry`]: [`Odometry`], encoder ticks and slip, exact-arc dead reckoning.
//!
//! # Use in the control loop
//!
//! Streams: `rng::stream(scenario.seed, robot, device)`, `robot` 1 for the leader. Set up,
//! per robot `i` (1-based): a [`RangeRing::new`]`(&spec.range, seed, i)` (it owns its
//! [`Device::Range`](crate::rng::Device::Range) streams); per follower `i ≥ 2`: a
//! [`RelativeDevice`] on `i` toward its predecessor (stream `RelativeToPredecessor` of `i`),
//! one on `i − 1` toward `i` (stream `RelativeToFollower` of `i − 1`) and a [`Link`] from
//! `i − 1` (stream `LinkToFollower` of `i − 1`); for the leader an
//! [`Odometry::new`]`(leader.start, spec.odometry)` (stream `Odometry` of 1). Then each period
//! at time `t`, with `bodies` the robots' discs in chain order:
//!
//! 1. rings: `ring.measure(&RayWorld { wall, bodies, skip: Some(i − 1) }, pose)` for the
//!    leader, and for every robot if `spec.relative.mode` is `Ring`;
//! 2. leader: `ServoInput { odometry: odometry.pose(), returns: &ring.returns().collect() }`;
//!    its command through the actuator limits;
//! 3. for each follower in chain order: α from the predecessor's `RelativeToFollower` device
//!    (`alpha_from_bearing(m.bearing)`, target: the follower, expected bearing `−σπ/2`), the
//!    predecessor's applied command and α into `link.send`, then `link.receive()`; `(d, β)`
//!    from the follower's `RelativeToPredecessor` device (expected bearing `σπ/2`); its law;
//!    its limits;
//! 4. move every robot; `odometry.update(leader_applied, dt, &mut odometry_rng)`.
//!
//! The legacy ideal types [`RangeSensor`], [`RelativeSensor`] and [`MessageLink`] are kept
//! for the present loop; each equals the ideal case of its model.

use core::f64::consts::PI;

use swath_core::follower::{PredecessorMessage, RelativeMeasurement};
use swath_core::math::{Pose, Rotation, Vec2, wrap_angle};
use swath_core::servo::WallReturn;

use crate::wall::Wall;

pub mod link;
pub mod odometry;
pub mod range;
pub mod relative;

pub use link::{Link, LinkParams};
pub use odometry::{Odometry, OdometryParams};
pub use range::{
    BodyGrid, Mount, Preset, RangeFinder, RangeParams, RangeRing, RangeSpec, RayWorld, Response, RingScratch,
};
pub use relative::{
    RangeBearing, RelativeDevice, RelativeError, RelativeMode, RelativeParams, RelativeTarget, SampleHold,
    relative_error, true_relative,
};

/// Everything about sensing, communication and odometry that a scenario sets
/// (`[sensing]`), presets resolved. [`SensingSpec::ideal`] is the default.
#[derive(Debug, Clone, PartialEq)]
pub struct SensingSpec {
    /// The preset the values started from.
    pub preset: Preset,
    /// Every robot's range sensors (the leader's wall sensors; the ring in ring mode).
    pub range: RangeSpec,
    /// The relative sensing between neighbours.
    pub relative: RelativeParams,
    /// Every link from a robot to its follower.
    pub link: LinkParams,
    /// The leader's odometry.
    pub odometry: OdometryParams,
}

impl SensingSpec {
    /// Today's ideal sensing: the leader's three exact wall sensors at `0, σ_w π/4, σ_w π/2`
    /// (`wall_sign` = σ_w) with range `max_range`, exact `(d, β)` and `α`, messages in the
    /// same period, exact odometry.
    pub fn ideal(wall_sign: f64, max_range: f64, wheel_base: f64) -> SensingSpec {
        SensingSpec {
            preset: Preset::Ideal,
            range: Preset::Ideal.range(wall_sign, max_range),
            relative: RelativeParams::IDEAL,
            link: LinkParams::default(),
            odometry: OdometryParams::ideal(wheel_base),
        }
    }
}

/// A single-ray range sensor on a robot's body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeSensor {
    /// Direction of the ray in the body frame, radians counter-clockwise from the heading.
    pub mount_angle: f64,
    /// Largest range that returns, length unit.
    pub max_range: f64,
}

impl RangeSensor {
    /// The return of this sensor on a robot at `pose` (world frame), if the wall is within range.
    /// Its ray is the mount's unit vector turned by the heading, as a [`RangeFinder`]'s.
    pub fn measure(&self, wall: &Wall, pose: Pose) -> Option<WallReturn> {
        let dir = Rotation::new(pose.phi).apply(Vec2::from_angle(self.mount_angle));
        wall.cast_ray_toward(pose.position(), dir, self.max_range)
            .map(|range| WallReturn { mount_angle: self.mount_angle, range })
    }
}

/// The follower's sensor of its predecessor: range and bearing (ideal).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RelativeSensor;

impl RelativeSensor {
    /// `(d, β)` of `target` seen from `observer` (DESIGN.md §3: `β = wrap(θ − φ)`).
    pub fn measure(&self, observer: Pose, target: Pose) -> Option<RelativeMeasurement> {
        let delta = target.position() - observer.position();
        Some(RelativeMeasurement { range: delta.norm(), bearing: wrap_angle(delta.angle() - observer.phi) })
    }
}

/// `α_i` as the predecessor measures it: minus the bearing at which it sees its follower.
pub fn alpha_from_bearing(bearing_of_follower: f64) -> f64 {
    wrap_angle(-bearing_of_follower)
}

/// `α_i = wrap(φ_{i−1} − θ_i − π)` from ground truth, for the error files.
pub fn true_alpha(predecessor: Pose, follower: Pose) -> f64 {
    let theta = (predecessor.position() - follower.position()).angle();
    wrap_angle(predecessor.phi - theta - PI)
}

/// The true geometry of one link `R_{i−1}`–`R_i` this period: what each robot's relative
/// sensor reads without noise, and the `α_i` of the error files. The loop computes it once per
/// link and period and shares it between the two sensors and the ground truth (one `atan`
/// and one norm instead of four `atan2` and three norms); each part equals, bit for bit, what
/// [`true_relative`] and [`true_alpha`] give.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkTruth {
    /// `(d_i, β_i)`: the predecessor seen from the follower.
    pub to_predecessor: RelativeMeasurement,
    /// The follower seen from the predecessor (its bearing is `−α_i`).
    pub to_follower: RelativeMeasurement,
    /// `α_i`, radians.
    pub alpha: f64,
}

impl LinkTruth {
    /// The link from `predecessor` to `follower` (world poses).
    #[inline]
    pub fn new(predecessor: Pose, follower: Pose) -> LinkTruth {
        let delta = predecessor.position() - follower.position();
        let range = delta.norm();
        // −delta is follower − predecessor exactly (IEEE subtraction is antisymmetric), and
        // the norm ignores signs, so the range is the same one; its angle comes with delta's.
        let (theta, theta_back) = delta.angle_and_opposite();
        LinkTruth {
            to_predecessor: RelativeMeasurement { range, bearing: wrap_angle(theta - follower.phi) },
            to_follower: RelativeMeasurement { range, bearing: wrap_angle(theta_back - predecessor.phi) },
            alpha: wrap_angle(predecessor.phi - theta - PI),
        }
    }
}

/// The link from a robot to its follower (ideal: delivered in the same control period).
#[derive(Debug, Clone, Default)]
pub struct MessageLink {
    last: Option<PredecessorMessage>,
}

impl MessageLink {
    /// Puts this period's message on the link.
    pub fn send(&mut self, message: PredecessorMessage) {
        self.last = Some(message);
    }

    /// What the follower receives this period.
    pub fn receive(&mut self) -> Option<PredecessorMessage> {
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alpha_from_the_predecessors_bearing_equals_the_definition() {
        let pred = Pose::new(1.0, 0.5, 0.3);
        let me = Pose::new(-0.7, -2.0, 1.1);
        let seen = RelativeSensor.measure(pred, me).unwrap();
        assert!(wrap_angle(alpha_from_bearing(seen.bearing) - true_alpha(pred, me)).abs() < 1e-12);
    }

    /// The shared link geometry is the per-sensor truth bit for bit, in every quadrant.
    #[test]
    fn link_truth_equals_true_relative_and_true_alpha() {
        for k in 0..200 {
            let a = f64::from(k) * 0.377;
            let pred = Pose::new(3.0 * libm::cos(a), -2.0 + libm::sin(2.0 * a), wrap_angle(5.0 * a));
            let me = Pose::new(-1.0 + 0.1 * f64::from(k), 0.5 * libm::cos(a), wrap_angle(-3.0 * a));
            let link = LinkTruth::new(pred, me);
            assert_eq!(link.to_predecessor, true_relative(me, pred.position()));
            assert_eq!(link.to_follower, true_relative(pred, me.position()));
            assert_eq!(link.alpha.to_bits(), true_alpha(pred, me).to_bits());
        }
    }
}
