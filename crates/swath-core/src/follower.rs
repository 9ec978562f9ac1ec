//! Parallel formation keeping: the follower law of the paper's section 2.
//!
//! Robot `R_i` follows `R_{i−1}` and sees only its own range and bearing to it, plus a short
//! message from it. Angles follow DESIGN.md §3:
//!
//! - `β_i = wrap(θ_i − φ_i)`: bearing of the predecessor from the follower's heading;
//! - `α_i = wrap(φ_{i−1} − θ_i − π)`: minus the bearing at which `R_{i−1}` sees `R_i`
//!   (measured by the predecessor and sent in its message);
//! - `γ_i = wrap(φ_i − φ_{i−1}) = wrap(π − α_i − β_i)` (paper: `α_i = π − γ_i − β_i`).
//!
//! With these the paper's eq. (6) holds exactly:
//! `ḋ = −v_i cos β_i − v_{i−1} cos α_i`, `β̇ = −ω_i + (v_i sin β_i − v_{i−1} sin α_i)/d_i`.

use core::f64::consts::{FRAC_PI_2, PI};

use crate::math::wrap_angle;

/// Which side of its predecessor a follower keeps, seen along the predecessor's heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// σ = −1: on the predecessor's left.
    Left,
    /// σ = +1: on the predecessor's right (the paper's case: its eq. (9) letter for letter).
    Right,
}

impl Side {
    /// The sign σ: +1 for right, −1 for left.
    #[inline]
    pub fn sign(self) -> f64 {
        match self {
            Side::Right => 1.0,
            Side::Left => -1.0,
        }
    }

    /// The other side.
    pub fn opposite(self) -> Side {
        match self {
            Side::Right => Side::Left,
            Side::Left => Side::Right,
        }
    }
}

/// Positive gains `a_i, b_i, c_i` of eq. (9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerGains {
    /// Bearing gain, 1/s: `Δβ` decays as `e^{−a t}` in the linearisation.
    pub a: f64,
    /// Distance gain, 1/length²: enters as `b·v_{i−1}²` in `s² + c s + b v_{i−1}²`.
    pub b: f64,
    /// Relative-heading damping, 1/s.
    pub c: f64,
}

impl Default for FollowerGains {
    /// `a = 2, b = 1, c = 2`: with a predecessor speed of 1 the linearised loop has poles at
    /// −2 (bearing) and a double pole at −1 (distance and heading), critically damped.
    fn default() -> Self {
        FollowerGains { a: 2.0, b: 1.0, c: 2.0 }
    }
}

/// What the follower's own relative sensor gives: range and bearing to its predecessor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeMeasurement {
    /// `d_i`, distance between the robots' centres, length unit.
    pub range: f64,
    /// `β_i`, bearing of the predecessor from the follower's heading, radians (counter-clockwise).
    pub bearing: f64,
}

/// The short message from `R_{i−1}` to `R_i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredecessorMessage {
    /// `v_{i−1}`, the predecessor's applied speed this period, length/s.
    pub v: f64,
    /// `ω_{i−1}`, the predecessor's applied turn rate this period, rad/s.
    pub omega: f64,
    /// `α_i`, minus the bearing at which the predecessor sees the follower, radians.
    pub alpha: f64,
}

/// A unicycle command `(v, ω)`, held over one control period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Forward speed, length/s.
    pub v: f64,
    /// Turn rate, rad/s, counter-clockwise.
    pub omega: f64,
}

impl Command {
    /// Standing still.
    pub const STOP: Command = Command { v: 0.0, omega: 0.0 };

    /// A command from its parts.
    pub const fn new(v: f64, omega: f64) -> Self {
        Command { v, omega }
    }

    /// True when both parts are finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        self.v.is_finite() && self.omega.is_finite()
    }
}

/// The formation errors of one follower, as its law sees them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FormationErrors {
    /// `Δd = d − L`, length unit.
    pub d_err: f64,
    /// `Δβ = wrap(σπ/2 − β)`, radians.
    pub beta_err: f64,
    /// `γ = wrap(π − α − β)`, relative heading `φ_i − φ_{i−1}`, radians.
    pub gamma: f64,
}

impl FormationErrors {
    /// Errors from a measurement and the predecessor's `α`, for a follower on `side` at spacing `L`.
    ///
    /// `Δβ` is wrapped: a raw `σπ/2 − β` jumps by 2π when the predecessor is seen near ±π, and
    /// the law would then drive the wrong way round.
    #[inline]
    pub fn new(spacing: f64, side: Side, measurement: RelativeMeasurement, alpha: f64) -> Self {
        FormationErrors {
            d_err: measurement.range - spacing,
            beta_err: wrap_angle(side.sign() * FRAC_PI_2 - measurement.bearing),
            gamma: relative_heading(alpha, measurement.bearing),
        }
    }
}

/// `γ = wrap(π − α − β)` ([`FormationErrors::gamma`]) from `α` and `β`, radians.
#[inline]
pub fn relative_heading(alpha: f64, beta: f64) -> f64 {
    wrap_angle(PI - alpha - beta)
}

/// The parallel-formation law of the paper, eq. (9), for a follower on either side.
///
/// ```text
/// ω_i = σ·b_i·v_{i−1}·Δd_i − c_i·γ_i + ω_{i−1}
/// v_i = σ·a_i·L·Δβ_i + σ·L·ω_i + v_{i−1}
/// ```
///
/// For σ = +1 (follower on the right) this is the paper's law letter for letter; σ = −1 mirrors
/// it. Linearised about the equilibrium (`Δd = Δβ = γ = 0`) it gives
/// `Δβ̇ = −a Δβ + (ω_{i−1}/L) Δd` (the paper's eq. (11) omits the second term) and, for a
/// predecessor on a straight line at speed `v`, the characteristic polynomial
/// `(s + a)(s² + c s + b v²)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerLaw {
    /// Desired distance `L` to the predecessor, length unit (> 0).
    pub spacing: f64,
    /// Side of the predecessor to keep.
    pub side: Side,
    /// Gains `a, b, c` (> 0).
    pub gains: FollowerGains,
}

impl FollowerLaw {
    /// The formation errors this law acts on.
    #[inline]
    pub fn errors(&self, measurement: RelativeMeasurement, message: PredecessorMessage) -> FormationErrors {
        FormationErrors::new(self.spacing, self.side, measurement, message.alpha)
    }

    /// The command of eq. (9) from the follower's measurement and its predecessor's message.
    #[inline]
    pub fn command(&self, measurement: RelativeMeasurement, message: PredecessorMessage) -> Command {
        self.command_from(self.errors(measurement, message), message)
    }

    /// [`FollowerLaw::command`] from the errors it acts on, `e` = [`FollowerLaw::errors`] of
    /// the measurement and `message`.
    #[inline]
    pub fn command_from(&self, e: FormationErrors, message: PredecessorMessage) -> Command {
        let sigma = self.side.sign();
        let FollowerGains { a, b, c } = self.gains;
        let omega = sigma * b * message.v * e.d_err - c * e.gamma + message.omega;
        let v = sigma * a * self.spacing * e.beta_err + sigma * self.spacing * omega + message.v;
        Command { v, omega }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{Pose, Vec2};

    /// Ground-truth measurement and α for two poses, by DESIGN.md §3's definitions.
    fn truth(pred: Pose, me: Pose) -> (RelativeMeasurement, f64) {
        let delta = pred.position() - me.position();
        let theta = delta.angle();
        let m = RelativeMeasurement { range: delta.norm(), bearing: wrap_angle(theta - me.phi) };
        (m, wrap_angle(pred.phi - theta - PI))
    }

    #[test]
    fn equilibrium_on_the_right_gives_same_turn_centre() {
        // Predecessor at the origin heading +x, follower L = 4 to its right, same heading.
        let law = FollowerLaw { spacing: 4.0, side: Side::Right, gains: FollowerGains::default() };
        let (m, alpha) = truth(Pose::new(0.0, 0.0, 0.0), Pose::new(0.0, -4.0, 0.0));
        let e = law.errors(m, PredecessorMessage { v: 1.0, omega: 0.25, alpha });
        assert!(e.d_err.abs() < 1e-15 && e.beta_err.abs() < 1e-15 && e.gamma.abs() < 1e-15);
        let cmd = law.command(m, PredecessorMessage { v: 1.0, omega: 0.25, alpha });
        // Same turn rate; speed v + Lω so that the turn centre (radius 4 to the left) is shared.
        assert!((cmd.omega - 0.25).abs() < 1e-15);
        assert!((cmd.v - 2.0).abs() < 1e-15);
        let _ = Vec2::ZERO;
    }

    #[test]
    fn equilibrium_on_the_left_mirrors() {
        let law = FollowerLaw { spacing: 4.0, side: Side::Left, gains: FollowerGains::default() };
        let (m, alpha) = truth(Pose::new(0.0, 0.0, 0.0), Pose::new(0.0, 4.0, 0.0));
        let cmd = law.command(m, PredecessorMessage { v: 1.0, omega: 0.25, alpha });
        assert!((cmd.omega - 0.25).abs() < 1e-15);
        assert!((cmd.v - 0.0).abs() < 1e-15);
    }

    #[test]
    fn gamma_from_alpha_and_beta_equals_relative_heading() {
        let pred = Pose::new(1.0, 2.0, 2.9);
        let me = Pose::new(-0.5, 0.3, -2.8);
        let (m, alpha) = truth(pred, me);
        let e = FormationErrors::new(1.0, Side::Right, m, alpha);
        assert!(wrap_angle(e.gamma - (me.phi - pred.phi)).abs() < 1e-12);
    }

    #[test]
    fn beta_error_is_wrapped_near_pi() {
        // Predecessor seen almost straight behind, just right of the tail: raw π/2 − β = π/2 + 3.1
        // = 4.67 > π; the shorter way round is 4.67 − 2π = −1.612.
        let m = RelativeMeasurement { range: 1.0, bearing: -3.1 };
        let e = FormationErrors::new(1.0, Side::Right, m, 0.0);
        assert!((e.beta_err - (FRAC_PI_2 + 3.1 - 2.0 * PI)).abs() < 1e-15);
    }

    /// Paper eq. (6), checked by finite differences of the definitions in DESIGN.md §3.
    #[test]
    fn eq6_holds_by_finite_differences() {
        let (v1, w1, v2, w2) = (1.1, 0.3, 0.7, -0.4);
        let pred = Pose::new(0.3, 0.2, 0.4);
        let me = Pose::new(-0.5, -3.0, 0.9);
        let h = 1e-6;
        let step = |p: Pose, v: f64, w: f64| crate::math::arc_step(p, v, w, h);
        let (m0, a0) = truth(pred, me);
        let (m1, _) = truth(step(pred, v1, w1), step(me, v2, w2));
        let d_dot = (m1.range - m0.range) / h;
        let b_dot = wrap_angle(m1.bearing - m0.bearing) / h;
        let d_dot_eq6 = -v2 * libm::cos(m0.bearing) - v1 * libm::cos(a0);
        let b_dot_eq6 = -w2 + (v2 * libm::sin(m0.bearing) - v1 * libm::sin(a0)) / m0.range;
        assert!((d_dot - d_dot_eq6).abs() < 1e-5, "{d_dot} vs {d_dot_eq6}");
        assert!((b_dot - b_dot_eq6).abs() < 1e-5, "{b_dot} vs {b_dot_eq6}");
    }
}
