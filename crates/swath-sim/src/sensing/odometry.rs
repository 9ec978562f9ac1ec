//! Wheel odometry of the leader: encoders with a resolution and proportional slip, integrated
//! with the exact arc of the measured wheel travel.

use swath_core::follower::Command;
use swath_core::math::Pose;

use crate::motion::Integration;

use crate::rng::Rng;

/// Parameters of the odometry (`sensing.odometry.*`, wheel base from `actuators`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryParams {
    /// Encoder resolution: wheel travel per tick, length; 0: exact (no quantisation).
    pub resolution: f64,
    /// σ of the proportional slip: each control period each wheel's travel is measured as
    /// `travel · (1 + N(0, slip²))`, dimensionless; >= 0. Independent between periods, so the
    /// drift over a distance `D` covered in `n` equal periods has σ `slip · D / √n`: it
    /// depends on the control period.
    pub slip: f64,
    /// Wheel base `b`, length; > 0. `actuators.wheel_base` when given, else
    /// [`default_wheel_base`].
    pub wheel_base: f64,
}

/// The wheel base assumed when the scenario has no `[actuators]`: the body's diameter, wheels
/// at the rim (`2 × leader.radius`).
pub fn default_wheel_base(body_radius: f64) -> f64 {
    2.0 * body_radius
}

impl OdometryParams {
    /// Exact odometry.
    pub fn ideal(wheel_base: f64) -> OdometryParams {
        OdometryParams { resolution: 0.0, slip: 0.0, wheel_base }
    }

    /// True when the odometry is exact: [`Odometry::update`] then integrates the command
    /// exactly as the world does.
    pub fn is_ideal(&self) -> bool {
        self.resolution == 0.0 && self.slip == 0.0
    }
}

/// Dead reckoning from wheel encoders.
///
/// Each period the applied command `(v, ω)` turns the wheels by `(v ∓ ω b/2)·dt` (left,
/// right); slip scales each by `1 + N(0, slip²)`; the encoders keep the cumulative measured
/// travel and count whole ticks of it (`floor(travel / resolution)`), so quantisation never
/// accumulates: the error of each wheel stays below one tick. The pose moves by the arc (or Euler step)
/// of the counted travel, `Δs = (Δl + Δr)/2`, `Δφ = (Δr − Δl)/b`.
///
/// With [`OdometryParams::is_ideal`] the pose is `integration.step(pose, v, ω, dt)`, the
/// world's own integration ([`Odometry::with_integration`]; the exact arc by default), so an
/// odometry started at the true pose tracks it bit for bit.
#[derive(Debug, Clone, PartialEq)]
pub struct Odometry {
    params: OdometryParams,
    pose: Pose,
    /// Cumulative measured travel (with slip) of the left and right wheels, length.
    travel: [f64; 2],
    /// Ticks counted so far on each wheel.
    ticks: [f64; 2],
    /// How the counted travel becomes a pose: as the world integrates.
    integration: Integration,
}

impl Odometry {
    /// Odometry whose frame is fixed at `initial` (pass the robot's true start pose for an
    /// odometry frame equal to the world frame).
    pub fn new(initial: Pose, params: OdometryParams) -> Odometry {
        Odometry { params, pose: initial, travel: [0.0; 2], ticks: [0.0; 2], integration: Integration::Exact }
    }

    /// The same odometry integrating as `integration` does (the world's motion model).
    pub fn with_integration(self, integration: Integration) -> Odometry {
        Odometry { integration, ..self }
    }

    /// Its parameters.
    pub fn params(&self) -> &OdometryParams {
        &self.params
    }

    /// The current estimate, odometry frame.
    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// [`Odometry::update`] by `applied` over `dt`, when the caller has just taken the step
    /// `world_step = (integration, from, to)` with the same command and period: an ideal odometry
    /// that integrates the same way and is at `from` (the same bits) lands at `to` without
    /// taking the step again. Else, or not ideal, it is `update` itself.
    pub(crate) fn update_after(
        &mut self,
        applied: Command,
        dt: f64,
        rng: &mut Rng,
        world_step: (Integration, Pose, Pose),
    ) -> Pose {
        let (integration, from, to) = world_step;
        if self.params.is_ideal() && integration == self.integration && self.pose.same_bits(from) {
            // `update` would take `integration.step(from, applied.v, applied.omega, dt)`: `to`.
            self.pose = to;
            return to;
        }
        self.update(applied, dt, rng)
    }

    /// Advances over one control period of `dt` seconds in which `applied` (after actuator
    /// limits) was held, drawing the slip of the left then the right wheel from `rng` (the
    /// [`crate::rng::Device::Odometry`] stream; no draws when `slip` is 0). Returns the new
    /// estimate.
    pub fn update(&mut self, applied: Command, dt: f64, rng: &mut Rng) -> Pose {
        let p = self.params;
        if p.is_ideal() {
            self.pose = self.integration.step(self.pose, applied.v, applied.omega, dt);
            return self.pose;
        }
        let half = 0.5 * p.wheel_base * applied.omega;
        let mut wheel = [(applied.v - half) * dt, (applied.v + half) * dt];
        if p.slip > 0.0 {
            for w in &mut wheel {
                *w *= 1.0 + rng.gaussian(p.slip);
            }
        }
        if p.resolution > 0.0 {
            for ((w, travel), ticks) in wheel.iter_mut().zip(&mut self.travel).zip(&mut self.ticks) {
                *travel += *w;
                let counted = libm::floor(*travel / p.resolution);
                *w = (counted - *ticks) * p.resolution;
                *ticks = counted;
            }
        }
        let [left, right] = wheel;
        self.pose =
            self.integration.step(self.pose, 0.5 * (left + right), (right - left) / p.wheel_base, 1.0);
        self.pose
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Device, stream};

    /// Given the world's own step, an ideal odometry at its start lands where `update` would,
    /// bit for bit, with either integration; a noisy one, one elsewhere or one integrating
    /// otherwise takes its own step (and the same draws).
    #[test]
    fn update_after_the_worlds_step_is_update() {
        let noisy = OdometryParams { resolution: 0.001, slip: 0.05, wheel_base: 0.4 };
        for k in 0..400 {
            let x = f64::from(k);
            let from = Pose::new(libm::sin(x) * 30.0, libm::cos(1.3 * x) * 20.0, libm::sin(0.7 * x) * 3.1);
            let applied = Command { v: 1.0 + libm::sin(2.1 * x), omega: 2.0 * libm::cos(0.9 * x) };
            let elsewhere = Pose::new(from.x, -0.0 * from.y, from.phi);
            for (params, world, odometry, start) in [
                (OdometryParams::ideal(0.4), Integration::Exact, Integration::Exact, from),
                (OdometryParams::ideal(0.4), Integration::Euler, Integration::Euler, from),
                (OdometryParams::ideal(0.4), Integration::Euler, Integration::Exact, from),
                (OdometryParams::ideal(0.4), Integration::Exact, Integration::Exact, elsewhere),
                (noisy, Integration::Exact, Integration::Exact, from),
            ] {
                let to = world.step(from, applied.v, applied.omega, 0.01);
                let odo = Odometry::new(start, params).with_integration(odometry);
                let (mut taken, mut given) = (odo.clone(), odo);
                let (mut r1, mut r2) = (stream(3, 1, Device::Odometry), stream(3, 1, Device::Odometry));
                let want = taken.update(applied, 0.01, &mut r1);
                let got = given.update_after(applied, 0.01, &mut r2, (world, from, to));
                let bits = |p: Pose| [p.x.to_bits(), p.y.to_bits(), p.phi.to_bits()];
                assert_eq!(bits(got), bits(want), "{k}: {params:?} {world:?} {odometry:?}");
                assert_eq!(r1.gaussian(1.0).to_bits(), r2.gaussian(1.0).to_bits(), "{k}: draws");
            }
        }
    }
}
