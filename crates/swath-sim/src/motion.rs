//! How a robot's pose advances over one control period: the world's motion model.
//!
//! [`Integration::Exact`] is the simulator's model (DESIGN.md §2): the command is held over the
//! period and the robot moves along the exact arc ([`arc_step`]). A formation at its equilibrium
//! then turns rigidly about one centre and stays there to rounding error.
//!
//! [`Integration::Euler`] is the forward Euler step of eq. (1), `x += v cos φ dt`,
//! `y += v sin φ dt`, `φ += ω dt`: the robot moves along its heading at the start of the period
//! and turns only afterwards. No robot moves like this; it is offered to reproduce simulations
//! that integrated eq. (1) this way, which the paper's (section 4) behave like: each step leaves
//! every robot off the arc by about `v ω dt²/2`, sideways toward the outside of the turn, so a
//! formation no longer turns rigidly and the followers settle at errors that grow with the
//! leader's turn rate on either side of the turn (docs/peaks.md).

use swath_core::math::{Pose, arc_step, wrap_angle};

/// The motion model of the robots (and of an ideal odometry, which integrates as the world does).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integration {
    /// The exact arc of the held command ([`arc_step`]).
    #[default]
    Exact,
    /// One forward Euler step of eq. (1).
    Euler,
}

impl Integration {
    /// The pose after `dt` seconds of `(v, ω)` from `pose`.
    #[inline(always)]
    pub fn step(self, pose: Pose, v: f64, omega: f64, dt: f64) -> Pose {
        match self {
            Integration::Exact => arc_step(pose, v, omega, dt),
            Integration::Euler => Pose::new(
                pose.x + v * dt * libm::cos(pose.phi),
                pose.y + v * dt * libm::sin(pose.phi),
                wrap_angle(pose.phi + omega * dt),
            ),
        }
    }

    /// Its name in a scenario file: `exact` or `euler`.
    pub fn name(self) -> &'static str {
        match self {
            Integration::Exact => "exact",
            Integration::Euler => "euler",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swath_core::math::Vec2;

    /// Straight motion is the same under both; in a turn Euler ends `v ω dt²/2` off the arc,
    /// toward the outside, and its heading is the arc's.
    #[test]
    fn euler_leaves_the_arc_by_half_v_omega_dt_squared() {
        let p = Pose::new(1.0, 2.0, 0.3);
        assert_eq!(Integration::Euler.step(p, 2.0, 0.0, 0.1), Integration::Exact.step(p, 2.0, 0.0, 0.1));
        let (v, w, dt) = (1.5, 0.4, 0.01);
        let exact = Integration::Exact.step(p, v, w, dt);
        let euler = Integration::Euler.step(p, v, w, dt);
        assert!((exact.phi - euler.phi).abs() < 1e-15);
        // Left of the heading at mid-step is the inside of a left turn (ω > 0).
        let left = Vec2::from_angle(p.phi + 0.5 * w * dt + core::f64::consts::FRAC_PI_2);
        let off = (euler.position() - exact.position()).dot(left);
        let want = -0.5 * v * w * dt * dt;
        assert!((off - want).abs() < 1e-3 * want.abs(), "{off} vs {want}");
    }
}
