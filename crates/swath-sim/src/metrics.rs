//! Ground-truth metrics of a run, accumulated step by step in constant memory.

use serde::Serialize;

/// Running max and RMS of one error, after the settling time.
#[derive(Debug, Clone, Copy, Default)]
struct Stat {
    max: f64,
    sum_sq: f64,
    n: u64,
}

impl Stat {
    fn add(&mut self, x: f64) {
        let a = x.abs();
        // A comparison rather than `f64::max` (cheaper): the same maximum, as both skip a NaN
        // and `a` is never −0.
        if a > self.max {
            self.max = a;
        }
        self.sum_sq += a * a;
        self.n += 1;
    }

    fn summary(&self) -> ErrorSummary {
        ErrorSummary {
            max: self.max,
            rms: if self.n == 0 { 0.0 } else { (self.sum_sq / self.n as f64).sqrt() },
        }
    }
}

/// Max and RMS of an absolute error after the settling time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorSummary {
    /// Largest absolute value.
    pub max: f64,
    /// Root mean square.
    pub rms: f64,
}

/// Metrics of one follower.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FollowerMetrics {
    /// Robot index (2 is the first follower).
    pub robot: usize,
    /// `|Δd|` after the settling time, length unit.
    pub d_err: ErrorSummary,
    /// `|Δβ|` after the settling time, radians.
    pub beta_err: ErrorSummary,
    /// `|γ|` after the settling time, radians.
    pub gamma: ErrorSummary,
    /// Time from which all three errors stay within the tolerance to the end, seconds;
    /// `null` if they are outside it at the end.
    pub settle_time: Option<f64>,
}

/// Metrics of the leader.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LeaderMetrics {
    /// `|distance to wall − d_w|` after the settling time (servo mode with a wall; else `null`).
    pub wall_err: Option<ErrorSummary>,
    /// Number of semi-local frame switches.
    pub frame_switches: u64,
    /// Number of times contact with the wall was declared lost.
    pub lost_contact_events: u64,
    /// Number of refits refused because the offset path folded at the virtual vehicle.
    pub fold_rejections: u64,
    /// Distance travelled, length unit.
    pub path_length: f64,
}

/// The summary written to `metrics.json`: nothing here depends on the machine.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Scenario name.
    pub scenario: String,
    /// Seed of the run.
    pub seed: u64,
    /// Control period, seconds.
    pub dt: f64,
    /// Number of control periods simulated.
    pub steps: u64,
    /// Number of robots (leader included).
    pub robots: usize,
    /// Errors are summarised from this time on, seconds.
    pub settle_time: f64,
    /// Tolerance of the settling-time criterion, length unit and radians.
    pub tolerance: f64,
    /// The leader.
    pub leader: LeaderMetrics,
    /// The followers, in chain order.
    pub followers: Vec<FollowerMetrics>,
    /// Smallest centre-to-centre distance between any two robots over the run, length unit
    /// (`null` with a single robot).
    pub min_robot_distance: Option<f64>,
    /// Smallest distance from any robot's centre to the wall over the run (`null` without a wall).
    pub min_wall_distance: Option<f64>,
    /// Robot-periods whose command had to be saturated by the wheel limits.
    pub saturation_events: u64,
    /// Times a robot's body ran into the wall (and was stopped there).
    pub wall_collisions: u64,
    /// Times two robots' bodies began to overlap.
    pub robot_collisions: u64,
    /// Coverage of every robot's tool (crate::coverage); `null` when `coverage.enabled = false`.
    pub coverage: Option<crate::coverage::CoverageMetrics>,
}

/// Accumulates [`Metrics`] as the run goes.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    settle_time: f64,
    tolerance: f64,
    followers: Vec<FollowerAcc>,
    wall: Option<Stat>,
    min_robot_distance: Option<f64>,
    min_wall_distance: Option<f64>,
    /// Counted by the loop.
    pub frame_switches: u64,
    /// Counted by the loop.
    pub lost_contact_events: u64,
    /// Counted by the loop.
    pub fold_rejections: u64,
    /// Counted by the loop.
    pub saturation_events: u64,
    /// Counted by the loop.
    pub wall_collisions: u64,
    /// Counted by the loop.
    pub robot_collisions: u64,
    /// Counted by the loop.
    pub path_length: f64,
}

#[derive(Debug, Clone, Copy, Default)]
struct FollowerAcc {
    d: Stat,
    beta: Stat,
    gamma: Stat,
    /// End of the last period in which some error exceeded the tolerance.
    last_outside: Option<f64>,
    outside_at_end: bool,
}

impl MetricsAccumulator {
    /// An accumulator for `followers` followers; `has_wall_error` when the leader servoes a wall.
    pub fn new(settle_time: f64, tolerance: f64, followers: usize, has_wall_error: bool) -> Self {
        MetricsAccumulator {
            settle_time,
            tolerance,
            followers: vec![FollowerAcc::default(); followers],
            wall: has_wall_error.then(Stat::default),
            min_robot_distance: None,
            min_wall_distance: None,
            frame_switches: 0,
            lost_contact_events: 0,
            fold_rejections: 0,
            saturation_events: 0,
            wall_collisions: 0,
            robot_collisions: 0,
            path_length: 0.0,
        }
    }

    /// Errors of follower `k` (0-based) at time `t`.
    pub fn add_follower(&mut self, k: usize, t: f64, d_err: f64, beta_err: f64, gamma: f64) {
        let tol = self.tolerance;
        let settle = self.settle_time;
        let Some(f) = self.followers.get_mut(k) else { return };
        let outside = d_err.abs() > tol || beta_err.abs() > tol || gamma.abs() > tol;
        if outside {
            f.last_outside = Some(t);
        }
        f.outside_at_end = outside;
        if t >= settle {
            f.d.add(d_err);
            f.beta.add(beta_err);
            f.gamma.add(gamma);
        }
    }

    /// The leader's wall error at time `t`.
    pub fn add_wall_error(&mut self, t: f64, err: f64) {
        if t >= self.settle_time
            && let Some(w) = &mut self.wall
        {
            w.add(err);
        }
    }

    /// A robot-to-robot distance seen this period.
    pub fn add_robot_distance(&mut self, d: f64) {
        self.min_robot_distance = Some(self.min_robot_distance.map_or(d, |m| m.min(d)));
    }

    /// The smallest robot-to-robot distance added so far.
    pub fn min_robot_distance(&self) -> Option<f64> {
        self.min_robot_distance
    }

    /// The smallest robot-to-wall distance added so far.
    pub fn min_wall_distance(&self) -> Option<f64> {
        self.min_wall_distance
    }

    /// A robot-to-wall distance seen this period.
    pub fn add_wall_distance(&mut self, d: f64) {
        self.min_wall_distance = Some(self.min_wall_distance.map_or(d, |m| m.min(d)));
    }

    /// The summary, after `steps` periods of `dt`.
    pub fn finish(&self, scenario: &str, seed: u64, dt: f64, steps: u64) -> Metrics {
        Metrics {
            scenario: scenario.to_owned(),
            seed,
            dt,
            steps,
            robots: self.followers.len() + 1,
            settle_time: self.settle_time,
            tolerance: self.tolerance,
            leader: LeaderMetrics {
                wall_err: self.wall.map(|w| w.summary()),
                frame_switches: self.frame_switches,
                lost_contact_events: self.lost_contact_events,
                fold_rejections: self.fold_rejections,
                path_length: self.path_length,
            },
            followers: self
                .followers
                .iter()
                .enumerate()
                .map(|(k, f)| FollowerMetrics {
                    robot: k + 2,
                    d_err: f.d.summary(),
                    beta_err: f.beta.summary(),
                    gamma: f.gamma.summary(),
                    settle_time: if f.outside_at_end {
                        None
                    } else {
                        Some(f.last_outside.map_or(0.0, |t| t + dt))
                    },
                })
                .collect(),
            min_robot_distance: self.min_robot_distance,
            min_wall_distance: self.min_wall_distance,
            saturation_events: self.saturation_events,
            wall_collisions: self.wall_collisions,
            robot_collisions: self.robot_collisions,
            coverage: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settle_time_and_rms() {
        let mut m = MetricsAccumulator::new(1.0, 0.1, 1, false);
        // Error 1.0 until t = 0.5, then 0.05: settles at 0.5 + dt.
        for k in 0..20 {
            let t = k as f64 * 0.1;
            let e = if t <= 0.5 { 1.0 } else { 0.05 };
            m.add_follower(0, t, e, 0.0, 0.0);
        }
        let s = m.finish("x", 0, 0.1, 20);
        assert!((s.followers[0].settle_time.unwrap() - 0.6).abs() < 1e-12);
        assert!((s.followers[0].d_err.rms - 0.05).abs() < 1e-12);
        assert_eq!(s.followers[0].d_err.max, 0.05);
    }
}
