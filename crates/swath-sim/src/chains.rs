//! Long chains (issue 5): how a disturbance travels along a chain of followers, and what bounds
//! the length of a chain in a turn. `docs/chains.md` has the figures and the numbers.
//!
//! The paper proves stability link by link, not along the chain. A [`ChainRun`] is one chain
//! behind a scripted leader that drives straight or in a steady turn; [`ChainRun::run`] returns
//! each follower's peak errors ([`FollowerPeaks`]) against its robot index.
//!
//! - **A disturbance at robot 2.** With `perturb_first`, robot 2 starts off its equilibrium
//!   by [`FIRST_OFFSET`] (in the leader's body frame), and robots 3, 4, … start at their
//!   equilibria behind the *perturbed* robot 2. Robot `i` feeds forward its predecessor's
//!   `(v, ω)` (paper eq. (9)), so with ideal information a robot at its equilibrium moves
//!   rigidly with its predecessor whatever that one does (every robot turns about the same
//!   instantaneous centre, DESIGN.md §2): the disturbance should not travel past robot 2 at
//!   all, and the errors of robots 3, 4, … stay at rounding level.
//! - **Limited information** ([`Information::Limited`]): noisy range-and-bearing sensing
//!   sampled at 20 Hz and a message link with one period of latency and 2 % loss, the values of
//!   `paper-convex-noisy` scaled to this spacing. The feed-forward then carries each robot's
//!   noise-driven corrections (a period late) to the robot behind it.
//! - **A steady turn** at `ω₁` with the followers on the outside: robot `i` must drive at
//!   `v₁ + (i − 1) L ω₁` ([`turn_speed`]), so a wheel limit bounds the chain
//!   ([`longest_chain_in_turn`]).
//!
//! ```
//! use swath_sim::chains::{ChainRun, Information};
//!
//! let run = ChainRun { followers: 4, duration: 5.0, ..ChainRun::default() };
//! let peaks = run.run()?;
//! assert_eq!(peaks.len(), 4);
//! assert!(peaks[0].d_err > 0.1); // robot 2, perturbed
//! assert!(peaks[1..].iter().all(|p| p.d_err < 1e-12)); // robots 3–5 do not notice
//! # Ok::<(), swath_sim::chains::ChainError>(())
//! ```

use std::fmt::Write as _;

use swath_core::math::Pose;

use crate::scenario::{Scenario, ScenarioError, load_text};
use crate::sim::{Observer, SimError, Simulation, StepView};

/// Spacing `L` of the chains, length unit.
pub const SPACING: f64 = 2.0;

/// Robot 2's initial offset from its equilibrium, `(x, y, φ)` in the leader's body frame
/// (length unit, radians): the offset of the W3 chains.
pub const FIRST_OFFSET: [f64; 3] = [0.3, -0.2, 0.1];

/// Time after which [`FollowerPeaks::d_err_rms`] is measured, seconds: robot 2's own transient
/// (rates 2 and a double pole at 1 for the gains (2, 1, 2) at speed 1) is below 1e-7 by then.
pub const SETTLE_TIME: f64 = 20.0;

/// Why a chain could not be run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ChainError {
    /// The chain's scenario did not validate (e.g. more followers than a scenario allows).
    #[error("chain scenario: {0}")]
    Scenario(#[from] ScenarioError),
    /// The simulation stopped.
    #[error("chain simulation: {0}")]
    Sim(#[from] SimError),
}

/// What the followers know.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Information {
    /// Exact `(d, β)` and `α` every period, messages in the same period.
    #[default]
    Ideal,
    /// [`Information::Noise`] and [`Information::Latency`] together.
    Limited,
    /// Range σ 0.04 (2 % of L), bearing σ 0.02 rad, sampled every 0.05 s.
    Noise,
    /// Messages one period late, 2 % lost (the last one held).
    Latency,
}

/// A differential drive's wheel limit, applied to every robot (speeds clipped keeping the
/// curvature, no acceleration limit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wheels {
    /// Distance between the wheels `b`, length unit.
    pub wheel_base: f64,
    /// Largest wheel speed, length/s.
    pub max_wheel_speed: f64,
}

/// One chain: a scripted leader at `(v₁, ω₁)` from t = 0 and `followers` robots on its right
/// at [`SPACING`], gains `(a, b, c) = (2, 1, 2)`, dt = 0.01 s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainRun {
    /// Followers (robots 2 … followers + 1); at most 1 000.
    pub followers: usize,
    /// Simulated time, seconds.
    pub duration: f64,
    /// Leader's speed `v₁`, length/s.
    pub leader_speed: f64,
    /// Leader's turn rate `ω₁`, rad/s (positive: to the left, away from the followers, so
    /// that they are on the outside of the turn).
    pub leader_turn_rate: f64,
    /// Whether robot 2 starts off its equilibrium by [`FIRST_OFFSET`].
    pub perturb_first: bool,
    /// What the followers know.
    pub information: Information,
    /// Wheel limits, if any.
    pub wheels: Option<Wheels>,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for ChainRun {
    /// Ten followers for 40 s behind a leader driving straight at speed 1, robot 2 perturbed,
    /// ideal information, no wheel limit.
    fn default() -> Self {
        ChainRun {
            followers: 10,
            duration: 40.0,
            leader_speed: 1.0,
            leader_turn_rate: 0.0,
            perturb_first: true,
            information: Information::Ideal,
            wheels: None,
            seed: 0,
        }
    }
}

/// One follower's errors over a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerPeaks {
    /// Robot index (2 is the first follower).
    pub robot: usize,
    /// Largest `|Δd|` over the whole run, length unit.
    pub d_err: f64,
    /// Largest `|Δβ|`, radians.
    pub beta_err: f64,
    /// Largest `|γ|`, radians.
    pub gamma: f64,
    /// Root mean square of `Δd` after [`SETTLE_TIME`] (0 for a shorter run), length unit.
    pub d_err_rms: f64,
    /// When its wheels first saturated, seconds; `None` if never.
    pub saturated_at: Option<f64>,
    /// Largest `|v|` it drove at, length/s.
    pub speed: f64,
}

/// The speed robot `i` (1 is the leader) needs to hold its place abreast of the leader in a
/// steady turn, with the followers on the outside: `v₁ + (i − 1) L ω₁`. Every robot turns at
/// `ω₁` about the leader's centre of rotation, at radius `v₁/ω₁ + (i − 1) L`.
pub fn turn_speed(leader_speed: f64, turn_rate: f64, robot: usize) -> f64 {
    leader_speed + (robot as f64 - 1.0) * SPACING * turn_rate
}

/// The most followers that can hold a steady turn within the wheel limit, in closed form.
///
/// Robot `i`'s faster wheel runs at `v₁ + (i − 1) L ω₁ + ω₁ b/2` (for `v₁, ω₁ ≥ 0`), which
/// must not exceed the limit `w`; so the chain holds up to robot
/// `1 + ⌊(w − v₁ − ω₁ b/2) / (L ω₁)⌋`, and that many minus one followers. `None` when the
/// turn rate is not positive (a straight leader: the bound is the leader's own speed), or the
/// leader itself is over the limit.
pub fn longest_chain_in_turn(leader_speed: f64, turn_rate: f64, wheels: Wheels) -> Option<usize> {
    let headroom = wheels.max_wheel_speed - leader_speed - 0.5 * turn_rate * wheels.wheel_base;
    if turn_rate <= 0.0 || headroom < 0.0 {
        return None;
    }
    Some((headroom / (SPACING * turn_rate)).floor() as usize)
}

impl ChainRun {
    /// The scenario of this chain.
    pub fn scenario(&self) -> Result<Scenario, ScenarioError> {
        let mut text = format!(
            r#"
name = "chain-{followers}"
duration = {duration:?}
dt = 0.01
seed = {seed}
[leader]
mode = "scripted"
start = [0.0, 0.0, 0.0]
commands = [[0.0, {v:?}, {omega:?}]]
[formation]
followers = {followers}
spacing = {SPACING:?}
side = "right"
gains = {{ a = 2.0, b = 1.0, c = 2.0 }}
initial_offsets = [{offsets}]
[metrics]
settle_time = {settle:?}
"#,
            followers = self.followers,
            duration = self.duration,
            seed = self.seed,
            v = self.leader_speed,
            omega = self.leader_turn_rate,
            offsets = if self.perturb_first { self.offsets() } else { String::new() },
            settle = SETTLE_TIME.min(0.5 * self.duration),
        );
        if matches!(self.information, Information::Limited | Information::Noise) {
            text.push_str(
                "\n[sensing.relative]\nrange_noise = 0.04\nbearing_noise = 0.02\nupdate_period = 0.05\n",
            );
        }
        if matches!(self.information, Information::Limited | Information::Latency) {
            text.push_str("\n[sensing.link]\nlatency = 1\nloss = 0.02\n");
        }
        if let Some(w) = self.wheels {
            let _ = write!(
                text,
                "\n[actuators]\nwheel_base = {:?}\nmax_wheel_speed = {:?}\n",
                w.wheel_base, w.max_wheel_speed
            );
        }
        Ok(load_text(&text, &[], None)?.0)
    }

    /// Initial offsets that put robot 2 at [`FIRST_OFFSET`] and every later robot at its
    /// equilibrium behind its (perturbed) predecessor.
    ///
    /// The simulation places follower `k` at `N_{k−1} ∘ (x, −L + y, φ)` for offset `(x, y, φ)`,
    /// with `N_j` the equilibrium chain behind the leader; so the offset that puts it at pose
    /// `P` is `N_{k−1}⁻¹ ∘ P` with `L` added back to `y`. The poses are composed as the
    /// simulation composes them, so the tail is at equilibrium to rounding error.
    fn offsets(&self) -> String {
        let right = |y: f64| Pose::new(0.0, y, 0.0);
        let mut nominal = Pose::default(); // N_{k−1}, from the leader's start
        let mut predecessor = Pose::default(); // P_{k−1}, where the simulation put it
        let mut out = String::new();
        for k in 0..self.followers {
            let wanted = if k == 0 {
                let [x, y, phi] = FIRST_OFFSET;
                nominal.compose(Pose::new(x, -SPACING + y, phi))
            } else {
                predecessor.compose(right(-SPACING))
            };
            let rel = nominal.relative(wanted);
            let offset = Pose::new(rel.x, rel.y + SPACING, rel.phi);
            let _ = write!(out, "[{:?}, {:?}, {:?}], ", offset.x, offset.y, offset.phi);
            predecessor = nominal.compose(Pose::new(offset.x, -SPACING + offset.y, offset.phi));
            nominal = nominal.compose(right(-SPACING));
        }
        out
    }

    /// Runs the chain and returns each follower's peaks, robot 2 first (see [`ChainRun::outcome`]
    /// for a chain that may diverge: here divergence is an error).
    pub fn run(&self) -> Result<Vec<FollowerPeaks>, ChainError> {
        let outcome = self.outcome()?;
        match outcome.diverged {
            Some(d) => {
                Err(ChainError::Sim(SimError::NonFinite { robot: d.robot, quantity: "command", t: d.t }))
            }
            None => Ok(outcome.peaks),
        }
    }

    /// Runs the chain to its end, or until a robot's command or pose becomes non-finite (a chain
    /// whose errors grow along it until some robot's speed overflows): the peaks are those seen
    /// until then.
    pub fn outcome(&self) -> Result<ChainOutcome, ChainError> {
        let mut sim = Simulation::new(self.scenario()?)?;
        let mut peaks = PeakObserver {
            settle: SETTLE_TIME,
            peaks: (2..=self.followers + 1)
                .map(|robot| FollowerPeaks {
                    robot,
                    d_err: 0.0,
                    beta_err: 0.0,
                    gamma: 0.0,
                    d_err_rms: 0.0,
                    saturated_at: None,
                    speed: 0.0,
                })
                .collect(),
            settled_steps: 0,
        };
        let mut diverged = None;
        while !sim.is_done() {
            match sim.step(&mut peaks) {
                Ok(()) => {}
                Err(SimError::NonFinite { robot, t, .. }) => {
                    diverged = Some(Divergence { robot, t });
                    break;
                }
                Err(e) => return Err(e.into()),
            }
        }
        let n = peaks.settled_steps.max(1) as f64;
        let peaks = peaks
            .peaks
            .into_iter()
            .map(|p| FollowerPeaks { d_err_rms: (p.d_err_rms / n).sqrt(), ..p })
            .collect();
        Ok(ChainOutcome { peaks, diverged })
    }
}

/// What [`ChainRun::outcome`] saw.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainOutcome {
    /// Each follower's peaks until the end (or the divergence), robot 2 first.
    pub peaks: Vec<FollowerPeaks>,
    /// The first robot whose command or pose became non-finite, if one did.
    pub diverged: Option<Divergence>,
}

/// Where and when a chain's errors grew until a number overflowed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Divergence {
    /// Robot index.
    pub robot: usize,
    /// Simulated time, seconds.
    pub t: f64,
}

/// Collects [`FollowerPeaks`] (with the sum of squares in `d_err_rms` until the end).
struct PeakObserver {
    settle: f64,
    peaks: Vec<FollowerPeaks>,
    settled_steps: u64,
}

impl Observer for PeakObserver {
    fn on_step(&mut self, view: &StepView<'_>) -> std::io::Result<()> {
        let settled = view.t >= self.settle;
        self.settled_steps += u64::from(settled);
        for ((p, e), r) in self.peaks.iter_mut().zip(&view.errors[1..]).zip(&view.robots[1..]) {
            p.speed = p.speed.max(r.command.v.abs());
            let (d, beta, gamma) =
                (e.d_err.unwrap_or(0.0), e.beta_err.unwrap_or(0.0), e.gamma.unwrap_or(0.0));
            p.d_err = p.d_err.max(d.abs());
            p.beta_err = p.beta_err.max(beta.abs());
            p.gamma = p.gamma.max(gamma.abs());
            if settled {
                p.d_err_rms += d * d;
            }
        }
        Ok(())
    }

    fn on_event(&mut self, t: f64, robot: usize, event: &str) -> std::io::Result<()> {
        if event == "saturation"
            && let Some(p) = robot.checked_sub(2).and_then(|k| self.peaks.get_mut(k))
        {
            p.saturated_at.get_or_insert(t);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tail_starts_at_equilibrium_behind_the_perturbed_robot() {
        let run = ChainRun { followers: 30, duration: 0.01, ..ChainRun::default() };
        let peaks = run.run().unwrap();
        assert!(peaks[0].d_err > 0.1);
        // Coordinates up to 60 units: rounding of the composed poses is ~1e-14.
        assert!(peaks[1..].iter().all(|p| p.d_err < 1e-13 && p.beta_err < 1e-13), "{peaks:?}");
    }

    #[test]
    fn closed_form_bound() {
        let wheels = Wheels { wheel_base: 0.5, max_wheel_speed: 2.0 };
        // (2 − 1 − 0.05·0.25) / (2·0.05) = 9.875: robots up to 10, 9 followers.
        assert_eq!(longest_chain_in_turn(1.0, 0.05, wheels), Some(9));
        assert_eq!(longest_chain_in_turn(1.0, 0.0, wheels), None);
        assert_eq!(longest_chain_in_turn(2.5, 0.05, wheels), None);
        assert!((turn_speed(1.0, 0.05, 10) - 1.9).abs() < 1e-15);
    }

    #[test]
    fn more_followers_than_a_scenario_allows_is_an_error() {
        let run = ChainRun { followers: 1001, duration: 0.01, ..ChainRun::default() };
        assert!(matches!(run.run(), Err(ChainError::Scenario(_))));
    }
}
