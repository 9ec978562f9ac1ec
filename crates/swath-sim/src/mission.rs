//! The coverage mission over a closed field (`[mission] kind = "field"`).
//!
//! **Laps.** The leader servoes the field's boundary (the real wall) with the formation inside
//! it: lap 1. The robot at the inner edge of the swath, `R_n`, records its own track from its
//! **own odometry** (it starts where it was placed, then dead-reckons with the scenario's
//! odometry model, so its points drift as it does) and sends each point, spaced
//! [`TRACK_SPACING`] apart, to the leader over a message link with the scenario's latency and
//! loss (`sensing.link`; lost points are simply missing). The leader keeps what arrives: the
//! **virtual wall**. The real wall is soon out of its sensors' reach, so every later lap and
//! pass servoes a virtual wall: the leader computes its range returns by casting its own
//! sensors' rays (same mounts, range limits and noise model as its real ring) against the
//! recorded points, **from its own odometry pose** — so the two robots' drifts both enter.
//!
//! A lap ends back where it began, its odometry heading a full turn on. The next lap would put
//! `R_n` a further `n·L − overlap` inward; an inward offset folds once it exceeds the
//! boundary's smallest radius of curvature (`b²/a` for an ellipse), so the leader estimates the
//! smallest radius of curvature of the last lap's inner track (circumradius of point triples
//! one swath apart) and switches to passes when the next lap's offset would exceed it, or when
//! twice the offset would not fit across the core (its narrowest chord along the track's inward
//! normals), or after `mission.max_laps` laps (by default the fold test alone decides).
//! `mission.fold_test = "width"` keeps only the width test, for polygonal fields, whose corners
//! have radius 0 while inward offsets of their straight sides only shrink. Otherwise it **steps in**:
//! an arc toward the followers of radius `(n − ½)·L` (the innermost robot still moving
//! forward), at most a quarter turn, then straight on, until its odometry position is
//! `L − overlap` inside the last lap's inner track (a closed polygon, the leader's own map);
//! the servo then takes the track over. (A fixed quarter turn, as before, ends outside the
//! track on a curved field: forward along the tangent is outward of the curve.) The new lap
//! begins, and `R_n`'s new track with it, once the leader has settled on the track (a swath
//! travelled and within `L/10` of its distance), so that the lap closes on itself.
//!
//! When the laps stop and the core's median width across is less than two tools (less than a
//! tool left between the inner robot's swaths), the mission ends: no pass is worth such a sliver.
//!
//! **Passes.** The remaining core (inside the last lap's inner track) is swept back and forth.
//! A quarter turn toward the followers (radius `(n − ½)·L`) points the formation along the
//! core; pass 1 servoes the part of the lap's inner track ahead of the leader on its wall side
//! (when there is none, the core being narrow against the turn — field-ellipse with four or
//! five robots — the leader steps in as for a lap, then turns back to the quarter turn's
//! heading, away from the followers);
//! at its end the formation makes a U-turn toward the uncovered side. The formation keeps its side (followers stay on the same
//! side of the leader), so passes alternate: a *near* pass has the leader next to the previous
//! swath (it servoes the previous pass's outermost track, the leader's own, with the track on
//! the lap's wall side); a *far* pass has the leader on the far edge and servoes the previous
//! pass's outermost track, `R_n`'s, shifted by `(n − 1)·L` toward the new swath (so that it
//! lies at `L` from the leader, within its sensors' reach), with the track on the other side.
//! A U-turn after a near pass turns toward the followers with radius `(n − ½)·L − overlap/2`; after a
//! far pass away from them with radius `(L − overlap)/2`, slowed so the outermost robot keeps
//! the servo speed. A pass ends when the point a tool width ahead of the formation's middle
//! leaves the core (the last lap's inner track, a closed polygon), once it has been in it (or
//! two swaths on), or when the servo loses the virtual wall, or at once when it stalls (it then
//! stands still; a stalled lap ends the mission). After each pass the leader
//! estimates, by casting from the edge of its new swath across the core, how much uncovered
//! depth another pass would find; it stops (mission done) when the mean depth is below half a
//! swath, where a pass would add more overlap than coverage, or when the pass was shorter than
//! two swaths (as long as the U-turns round it).

use std::collections::VecDeque;

use core::f64::consts::{PI, TAU};

use swath_core::follower::Command;
use swath_core::math::{Pose, Vec2, wrap_angle};
use swath_core::servo::ServoParams;

use crate::rng::{Device, Rng, stream};
use crate::scenario::{FoldTest, MissionSpec, Scenario};
use crate::sensing::{LinkParams, Odometry};
use crate::wall::{Wall, WallShape};

/// Spacing of recorded track points, length unit.
pub const TRACK_SPACING: f64 = 0.5;
/// Longest step in toward the next lap, in swaths, before the core is deemed too narrow for it.
const STEP_IN_LIMIT: f64 = 2.0;
/// Most points kept per track (bounded memory on any field).
const MAX_TRACK_POINTS: usize = 200_000;

/// What the leader does this period, as the mission decides it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Plan {
    /// Servo the real wall (lap 1) with the servo as it is.
    ServoReal,
    /// Servo the virtual wall ([`Mission::virtual_wall`]), ranges from the odometry pose.
    ServoVirtual,
    /// Drive this command (U-turns, standing still when done).
    Drive(Command),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Lap,
    Pass {
        far: bool,
    },
    /// An arc of `angle` radians toward `sign` (+1 left), then a pass.
    Turn {
        sign: f64,
        radius: f64,
        speed: f64,
        angle: f64,
        next_far: bool,
    },
    /// Into the next lap, or into the core when the quarter turn left pass 1 no track to servo:
    /// an arc toward the followers (`sign`, +1 left) of `radius`, at most a quarter turn, then
    /// straight, until the leader is `L − overlap` inside the last lap's inner track.
    StepIn {
        sign: f64,
        radius: f64,
        speed: f64,
        /// Pass 1 follows instead of a lap (after a turn back to the quarter turn's heading).
        into_core: bool,
    },
    Done,
}

/// A state change of the mission, for `events.csv` and the coverage progress.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionEvent {
    /// `lap 1`, `pass 2`, …: the segment that ended.
    pub ended: String,
    /// The event name for `events.csv` (`mission:lap_end`, `mission:pass_end`, `mission:done`).
    pub name: &'static str,
}

/// The mission's state, run on the leader (and `R_n`'s odometry and link).
pub struct Mission {
    spec: MissionSpec,
    base: ServoParams,
    robots: usize,
    spacing: f64,
    tool: f64,
    phase: Phase,
    laps: u32,
    passes: u32,
    /// `R_n`'s odometry (the robot at the swath's inner edge) and the link of its points.
    edge_odometry: (Odometry, Rng),
    link: LinkParams,
    link_rng: Rng,
    in_flight: VecDeque<(u64, Vec2)>,
    period: u64,
    last_sent: Option<Vec2>,
    /// Points received this segment (R_n's track) and the leader's own estimated track.
    received: Vec<Vec2>,
    own: Vec<Vec2>,
    /// The last lap's inner track (closed polygon): the core's boundary.
    core: Option<Wall>,
    core_points: Vec<Vec2>,
    /// The wall the leader servoes now, when virtual.
    virtual_wall: Option<Wall>,
    /// Unwrapped odometry heading, and its value at the segment's start.
    heading: f64,
    last_phi: Option<f64>,
    segment_heading: f64,
    pending_restart: Option<ServoParams>,
    events: Vec<MissionEvent>,
    /// The outermost track of the pass just ended, and whether that pass was far.
    next_wall: Option<(Vec<Vec2>, bool)>,
    /// The servo declared the wall lost last period.
    lost: bool,
    /// The servo stalled last period: it stands still from now on.
    stalled: bool,
    /// The leader has stepped into the core once, for pass 1.
    stepped_in: bool,
    /// The pass's probe (a tool ahead of the formation's middle) has been inside the core.
    probe_was_inside: bool,
    /// Where the lap under way began (odometry position, unwrapped heading): lap 1 where the
    /// leader starts, a later lap where the leader has settled on the inner track after the
    /// step in. `None` while it settles.
    home: Option<(Vec2, f64)>,
    /// Length travelled in this segment, length unit.
    travelled: f64,
    last_position: Option<Vec2>,
}

impl Mission {
    /// The mission of a validated scenario (a servo leader on a closed wall, coverage on).
    pub fn new(scenario: &Scenario, spec: MissionSpec, base: ServoParams, edge_start: Pose) -> Mission {
        let robots = scenario.formation.followers + 1;
        let tool = scenario.coverage.as_ref().map_or(scenario.formation.spacing, |c| c.tool_width);
        Mission {
            spec,
            base,
            robots,
            spacing: scenario.formation.spacing,
            tool,
            phase: Phase::Lap,
            laps: 0,
            passes: 0,
            edge_odometry: (
                Odometry::new(edge_start, scenario.sensing.odometry),
                stream(scenario.seed, robots, Device::Odometry),
            ),
            link: scenario.sensing.link,
            link_rng: stream(scenario.seed, robots, Device::TrackLink),
            in_flight: VecDeque::new(),
            period: 0,
            last_sent: None,
            received: Vec::new(),
            own: Vec::new(),
            core: None,
            core_points: Vec::new(),
            virtual_wall: None,
            heading: 0.0,
            last_phi: None,
            segment_heading: 0.0,
            pending_restart: None,
            events: Vec::new(),
            next_wall: None,
            lost: false,
            stalled: false,
            stepped_in: false,
            probe_was_inside: false,
            home: None,
            travelled: 0.0,
            last_position: None,
        }
    }

    /// The virtual wall being servoed, in the leader's odometry frame (= the world frame of
    /// its initial pose).
    pub fn virtual_wall(&self) -> Option<&Wall> {
        self.virtual_wall.as_ref()
    }

    /// Servo parameters to restart the leader's servo with before this period's step, if a new
    /// segment begins.
    pub fn take_restart(&mut self) -> Option<ServoParams> {
        self.pending_restart.take()
    }

    /// Events of the last [`Mission::plan`] call.
    pub fn take_events(&mut self) -> Vec<MissionEvent> {
        std::mem::take(&mut self.events)
    }

    /// The leader's servo declared the (virtual) wall lost this period.
    pub fn servo_lost(&mut self) {
        self.lost = true;
    }

    /// The leader's servo stalled this period (a full turn found no wall, or did not clear a
    /// concave corner): the segment under way ends, since the servo stands still from now on.
    pub fn servo_stalled(&mut self) {
        self.stalled = true;
    }

    /// Laps and passes completed.
    pub fn counts(&self) -> (u32, u32) {
        (self.laps, self.passes)
    }

    /// The swath of the formation: from the leader's tool edge to `R_n`'s.
    fn swath(&self) -> f64 {
        (self.robots - 1) as f64 * self.spacing + self.tool
    }

    /// `+1` when the lap's wall is on the leader's left.
    fn lap_wall_sign(&self) -> f64 {
        self.base.wall_sign()
    }

    fn params(&self, far: bool) -> ServoParams {
        let mut p = self.base;
        p.wall_distance = self.spacing - self.spec.overlap;
        if far {
            p.wall_side = p.wall_side.opposite();
        }
        p
    }

    /// Decides this period's plan from the leader's odometry pose `est` and whether its servo
    /// lost the wall this period.
    pub fn plan(&mut self, est: Pose) -> Plan {
        let servo_lost = std::mem::take(&mut self.lost);
        let servo_stalled = std::mem::take(&mut self.stalled);
        if let Some(last) = self.last_phi {
            self.heading += wrap_angle(est.phi - last);
        }
        self.last_phi = Some(est.phi);
        if let Some(q) = self.last_position {
            self.travelled += (est.position() - q).norm();
        }
        self.last_position = Some(est.position());
        push_spaced(&mut self.own, est.position());
        let sign = self.lap_wall_sign();
        match self.phase {
            Phase::Lap => {
                if servo_stalled {
                    // No lap can close with a servo that stands still.
                    self.finish();
                    return self.plan_after_change();
                }
                if self.home.is_none() && self.settled(est) {
                    // R_n's track of this lap starts here too, so that it closes on itself.
                    self.home = Some((est.position(), self.heading));
                    self.received.clear();
                }
                // The lap's wall on the right (sign −1) means the field is on the left: the
                // heading grows by a full turn per lap. A lap ends back where it began, a full
                // turn later.
                if let Some((at, heading)) = self.home
                    && -sign * (self.heading - heading) >= TAU
                    && (est.position() - at).norm() <= 0.5 * self.swath()
                {
                    self.end_lap();
                    return self.plan_after_change();
                }
                if self.laps == 0 { Plan::ServoReal } else { Plan::ServoVirtual }
            }
            Phase::StepIn { sign: turn_sign, radius, speed, into_core } => {
                let p = est.position();
                let depth = self.core.as_ref().filter(|c| c.contains(p) == Some(true)).map(|c| c.distance(p));
                if depth.is_some_and(|d| d >= self.spacing - self.spec.overlap) {
                    if into_core {
                        // Back to the quarter turn's heading, so that pass 1's track is on the
                        // leader's wall side, within its sensors' reach: a turn away from the
                        // followers as after a far pass.
                        let back = (turn_sign * (self.heading - self.segment_heading)).max(0.0);
                        self.begin_segment();
                        self.phase = self.turn_away(back, false);
                    } else {
                        self.start_lap();
                    }
                    return self.plan_after_change();
                }
                if self.travelled > STEP_IN_LIMIT * self.swath() {
                    // The core is too narrow to hold the next lap (the fold test let it
                    // through): stop rather than sweep the lap's band again.
                    self.finish();
                    return self.plan_after_change();
                }
                self.step_in_command(turn_sign, radius, speed)
            }
            Phase::Pass { far } => {
                let side = -sign; // followers' side: +1 left
                let middle = est.position()
                    + Vec2::from_angle(est.phi + side * PI / 2.0)
                        * (0.5 * (self.robots - 1) as f64 * self.spacing);
                let probe = middle + Vec2::from_angle(est.phi) * self.tool;
                let outside = self.core.as_ref().and_then(|c| c.contains(probe)) == Some(false);
                self.probe_was_inside |= !outside;
                // Not at the pass's start, where the probe may not be in the core yet: once it
                // has been in, or two swaths on.
                let under_way = self.probe_was_inside || self.travelled > 2.0 * self.swath();
                // A stalled servo ends the pass wherever it is (it stands still from now on).
                if servo_stalled || ((outside || servo_lost) && under_way && self.travelled > self.tool) {
                    self.end_pass(far);
                    return self.plan_after_change();
                }
                Plan::ServoVirtual
            }
            Phase::Turn { sign: turn_sign, radius, speed, angle, next_far } => {
                if turn_sign * (self.heading - self.segment_heading) >= angle - 1e-9 {
                    self.start_pass(est, next_far);
                    return self.plan_after_change();
                }
                Plan::Drive(Command { v: speed, omega: turn_sign * speed / radius })
            }
            Phase::Done => Plan::Drive(Command::STOP),
        }
    }

    /// The plan of the phase just entered.
    fn plan_after_change(&self) -> Plan {
        match self.phase {
            Phase::Done => Plan::Drive(Command::STOP),
            Phase::Turn { sign, radius, speed, .. } => {
                Plan::Drive(Command { v: speed, omega: sign * speed / radius })
            }
            Phase::StepIn { sign, radius, speed, .. } => self.step_in_command(sign, radius, speed),
            Phase::Lap | Phase::Pass { .. } => Plan::ServoVirtual,
        }
    }

    /// The step in's arc until it has turned a quarter turn, then straight on.
    fn step_in_command(&self, sign: f64, radius: f64, speed: f64) -> Plan {
        if sign * (self.heading - self.segment_heading) >= PI / 2.0 {
            Plan::Drive(Command { v: speed, omega: 0.0 })
        } else {
            Plan::Drive(Command { v: speed, omega: sign * speed / radius })
        }
    }

    /// A later lap has settled on its virtual wall: a swath travelled since the step in and the
    /// leader within a tenth of `L` of its servo distance. (Lap 1 starts settled.)
    fn settled(&self, est: Pose) -> bool {
        if self.laps == 0 {
            return true;
        }
        let target = self.spacing - self.spec.overlap;
        let off =
            self.virtual_wall.as_ref().map_or(f64::INFINITY, |w| (w.distance(est.position()) - target).abs());
        self.travelled >= self.swath() && (off <= 0.1 * self.spacing || self.travelled >= 4.0 * self.swath())
    }

    /// The quarter turn toward the followers into the core, before pass 1: radius `(n − ½)·L`,
    /// which keeps the innermost robot moving forward.
    fn turn_into_core(&self) -> Phase {
        Phase::Turn {
            sign: -self.lap_wall_sign(),
            radius: (self.robots as f64 - 0.5) * self.spacing,
            speed: self.base.speed,
            angle: PI / 2.0,
            next_far: false,
        }
    }

    fn begin_segment(&mut self) {
        self.segment_heading = self.heading;
        self.probe_was_inside = false;
        self.travelled = 0.0;
        self.received.clear();
        self.own.clear();
    }

    fn end_lap(&mut self) {
        self.laps += 1;
        self.events.push(MissionEvent { ended: format!("lap {}", self.laps), name: "mission:lap_end" });
        let track = std::mem::take(&mut self.received);
        self.core = closed_wall(&track);
        self.core_points = track;
        self.home = None;
        if self.core.is_none() {
            self.finish();
            return;
        }
        // The next lap's inner track would lie n·L − overlap further in: it folds where that
        // exceeds this track's radius of curvature (`mission.fold_test = "curvature"`), and
        // it does not fit where the core is narrower than twice that (both tests).
        let inward = self.robots as f64 * self.spacing - self.spec.overlap;
        let widths =
            self.core.as_ref().and_then(|core| core_widths(core, &self.core_points, -self.lap_wall_sign()));
        // The 10th percentile: a single noisy point or a corner (where the normal is
        // ill-defined) does not set it.
        let narrow = widths.as_ref().is_none_or(|w| 2.0 * inward >= w[w.len() / 10]);
        let sharp = self.spec.fold_test == FoldTest::Curvature
            && min_radius_of_curvature(&self.core_points, self.swath()).is_none_or(|r| inward >= r);
        let fold = narrow || sharp;
        // The inner robot's tool covers half a tool inside its track on both sides of the core:
        // where what is left across is narrower than one tool along most of it (the median),
        // the core is a sliver no pass is worth (a wide formation on a small field; turning
        // into it would only run the leader into the wall).
        if fold && widths.as_ref().is_none_or(|w| w[w.len() / 2] - self.tool < self.tool) {
            self.finish();
            return;
        }
        self.begin_segment();
        self.next_wall = None;
        self.phase = if fold || self.laps >= self.spec.max_laps {
            // Into the core: pass 1 along the lap's inner track.
            self.turn_into_core()
        } else {
            // Inward to the next lap, which servoes this lap's inner track: the leader turns
            // toward the followers (radius (n − ½)·L keeps the innermost robot moving forward),
            // at most a quarter turn, then goes straight until it is L − overlap inside the
            // track, where the servo takes over. (A fixed quarter turn ends outside the track
            // on a curved field: forward along the tangent is outward of the curve.)
            self.step_in(false)
        };
    }

    fn end_pass(&mut self, far: bool) {
        self.passes += 1;
        self.events.push(MissionEvent { ended: format!("pass {}", self.passes), name: "mission:pass_end" });
        // The previous swath's outermost track toward the uncovered side: R_n's after a near
        // pass, the leader's own after a far one.
        let side = -self.lap_wall_sign(); // followers' side, +1 left
        let outer: Vec<Vec2> = if far { self.own.clone() } else { std::mem::take(&mut self.received) };
        // Uncovered depth beyond the swath's outer edge, across the core.
        let normal_sign = if far { -side } else { side };
        // The swath's outer edge is half a tool beyond the outermost track.
        let edge = 0.5 * self.tool;
        let depth = self
            .core
            .as_ref()
            .map_or(0.0, |core| mean_depth(core, &outer, normal_sign, edge, self.tool, self.swath()));
        // A pass shorter than two swaths is as long as the U-turns round it: another would add
        // turns, not passes (the core's part here is covered, or too small to hold a pass).
        let length: f64 = outer.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        if depth < 0.5 * self.swath() || outer.len() < 4 || length < 2.0 * self.swath() {
            self.finish();
            return;
        }
        self.next_wall = Some((outer, far));
        // U-turn toward the uncovered side.
        let l = self.spacing;
        let n = self.robots as f64;
        self.begin_segment();
        self.phase = if far {
            self.turn_away(PI, false)
        } else {
            let radius = (n - 0.5) * l - 0.5 * self.spec.overlap;
            Phase::Turn { sign: side, radius, speed: self.base.speed, angle: PI, next_far: true }
        };
    }

    /// A turn of `angle` away from the followers, the leader inside it: radius
    /// `(L − overlap)/2`, slowed so that the outermost robot keeps the servo speed.
    fn turn_away(&self, angle: f64, next_far: bool) -> Phase {
        let r = 0.5 * (self.spacing - self.spec.overlap).max(1e-3);
        let outer = r + (self.robots - 1) as f64 * self.spacing;
        Phase::Turn {
            sign: self.lap_wall_sign(),
            radius: r,
            speed: self.base.speed * r / outer,
            angle,
            next_far,
        }
    }

    /// The step in toward the followers, into the next lap or (`into_core`) into the core.
    fn step_in(&self, into_core: bool) -> Phase {
        Phase::StepIn {
            sign: -self.lap_wall_sign(),
            radius: (self.robots as f64 - 0.5) * self.spacing,
            speed: self.base.speed,
            into_core,
        }
    }

    /// Pass 1: the part of the lap's inner track ahead of the leader on its wall side. When
    /// there is none (a core narrow against the quarter turn's radius, which then ends outside
    /// it: field-ellipse with four or five robots), the leader steps in first (once), then
    /// turns back to the quarter turn's heading.
    fn start_first_pass(&mut self, est: Pose) {
        let points = ahead_on_side(&self.core_points, est, self.lap_wall_sign(), 0.5 * self.spacing);
        self.begin_segment();
        self.virtual_wall = open_wall(&points);
        if self.virtual_wall.is_none() {
            if !self.stepped_in {
                self.stepped_in = true;
                self.phase = self.step_in(true);
            } else {
                self.finish();
            }
            return;
        }
        self.phase = Phase::Pass { far: false };
        self.pending_restart = Some(self.params(false));
    }

    fn start_pass(&mut self, est: Pose, far: bool) {
        let Some((outer, prev_far)) = self.next_wall.take() else {
            self.start_first_pass(est);
            return;
        };
        let side = -self.lap_wall_sign();
        // Travel reverses: the track is walked backward. A far pass's wall is R_n's track moved
        // (n − 1)·L toward the new swath.
        let mut outer = outer;
        if far && !prev_far {
            let shift = (self.robots - 1) as f64 * self.spacing;
            outer = shifted(&outer, side * shift);
        }
        let points: Vec<Vec2> = outer.into_iter().rev().collect();
        self.begin_segment();
        self.virtual_wall = open_wall(&points);
        self.phase = Phase::Pass { far };
        self.pending_restart = Some(self.params(far));
    }

    fn start_lap(&mut self) {
        self.begin_segment();
        self.virtual_wall = closed_wall(&self.core_points);
        self.phase = Phase::Lap;
        self.pending_restart = Some(self.params(false));
        if self.virtual_wall.is_none() {
            self.finish();
        }
    }

    fn finish(&mut self) {
        self.phase = Phase::Done;
        self.virtual_wall = None;
        self.events.push(MissionEvent { ended: "done".into(), name: "mission:done" });
    }

    /// After every robot moved: `R_n` dead-reckons its applied `command` over `dt` and sends
    /// its estimated position when it has moved [`TRACK_SPACING`]; points arriving at the
    /// leader this period are kept.
    pub fn after_move(&mut self, edge_command: Command, dt: f64) {
        let (odo, rng) = &mut self.edge_odometry;
        let p = odo.update(edge_command, dt, rng).position();
        if self.last_sent.is_none_or(|q| (p - q).norm() >= TRACK_SPACING) {
            self.last_sent = Some(p);
            if !self.link_rng.chance(self.link.loss) {
                self.in_flight.push_back((self.period, p));
            }
        }
        let latency = u64::from(self.link.latency);
        while let Some(&(sent, q)) = self.in_flight.front() {
            if sent + latency > self.period {
                break;
            }
            self.in_flight.pop_front();
            if self.received.len() < MAX_TRACK_POINTS {
                self.received.push(q);
            }
        }
        self.period += 1;
    }
}

/// Appends `p` when it is [`TRACK_SPACING`] from the last point.
fn push_spaced(track: &mut Vec<Vec2>, p: Vec2) {
    if track.len() < MAX_TRACK_POINTS && track.last().is_none_or(|q| (p - *q).norm() >= TRACK_SPACING) {
        track.push(p);
    }
}

/// Points with consecutive duplicates dropped (a wall refuses zero-length segments).
fn deduplicated(points: &[Vec2]) -> Vec<Vec2> {
    let mut out: Vec<Vec2> = Vec::with_capacity(points.len());
    for &p in points {
        if p.is_finite() && out.last().is_none_or(|q| (p - *q).norm() > 1e-6) {
            out.push(p);
        }
    }
    out
}

fn open_wall(points: &[Vec2]) -> Option<Wall> {
    let points = deduplicated(points);
    (points.len() >= 2).then(|| Wall::new(&WallShape::Polyline { points, closed: false }).ok()).flatten()
}

fn closed_wall(points: &[Vec2]) -> Option<Wall> {
    let mut points = deduplicated(points);
    while points.len() > 3 && points.first().zip(points.last()).is_some_and(|(a, b)| (*a - *b).norm() < 1e-6)
    {
        points.pop();
    }
    (points.len() >= 3).then(|| Wall::new(&WallShape::Polyline { points, closed: true }).ok()).flatten()
}

/// Smallest circumradius of point triples `step` apart along a track (length unit).
fn min_radius_of_curvature(track: &[Vec2], step: f64) -> Option<f64> {
    let k = ((step / TRACK_SPACING).round() as usize).max(1);
    let mut best: Option<f64> = None;
    for i in k..track.len().saturating_sub(k) {
        let (a, b, c) = (track[i - k], track[i], track[i + k]);
        let cross = (b - a).cross(c - a).abs();
        if cross <= 1e-12 {
            continue;
        }
        let r = (b - a).norm() * (c - b).norm() * (c - a).norm() / (2.0 * cross);
        best = Some(best.map_or(r, |m: f64| m.min(r)));
    }
    best
}

/// The core's widths across, length unit, sorted: from each point of its boundary `track`, the
/// distance along the inward normal (toward `inward_sign`, +1 left of the track's direction) to
/// the far side. `None` when no ray crosses the core.
fn core_widths(core: &Wall, track: &[Vec2], inward_sign: f64) -> Option<Vec<f64>> {
    // From half a track spacing inside, so that the ray does not meet the track's own wiggles.
    let inset = 0.5 * TRACK_SPACING;
    let mut widths: Vec<f64> = track
        .windows(5)
        .filter_map(|w| {
            let t = w[4] - w[0];
            if t.norm() <= 0.0 {
                return None;
            }
            let angle = t.angle() + inward_sign * PI / 2.0;
            let from = w[2] + Vec2::from_angle(angle) * inset;
            core.cast_ray(from, angle, 1e6).map(|d| d + inset)
        })
        .collect();
    if widths.is_empty() {
        return None;
    }
    widths.sort_by(f64::total_cmp);
    Some(widths)
}

/// The longest run (in the closed track's order) of points ahead of `est` and more than
/// `margin` to its wall side (`wall_sign` +1: left), ordered along the leader's heading.
fn ahead_on_side(track: &[Vec2], est: Pose, wall_sign: f64, margin: f64) -> Vec<Vec2> {
    let n = track.len();
    let ok = |p: Vec2| {
        let b = est.inverse_transform_point(p);
        b.x > 0.0 && wall_sign * b.y > margin
    };
    let Some(gap) = (0..n).find(|&i| !ok(track[i])) else { return track.to_vec() };
    let (mut best, mut run): (Vec<Vec2>, Vec<Vec2>) = (Vec::new(), Vec::new());
    for k in 1..=n {
        let p = track[(gap + k) % n];
        if ok(p) {
            run.push(p);
        } else {
            if run.len() > best.len() {
                best = std::mem::take(&mut run);
            }
            run.clear();
        }
    }
    if run.len() > best.len() {
        best = run;
    }
    let along = |p: &Vec2| est.inverse_transform_point(*p).x;
    if best.len() >= 2 && along(&best[0]) > along(&best[best.len() - 1]) {
        best.reverse();
    }
    best
}

/// `points` moved by `offset` along their left normal (negative: right).
fn shifted(points: &[Vec2], offset: f64) -> Vec<Vec2> {
    let n = points.len();
    (0..n)
        .map(|i| {
            let (a, b) = (points[i.saturating_sub(2)], points[(i + 2).min(n - 1)]);
            let t = b - a;
            let len = t.norm();
            if len <= 0.0 { points[i] } else { points[i] + Vec2::new(-t.y, t.x) * (offset / len) }
        })
        .collect()
}

/// Mean uncovered depth across the core beyond a swath's outer edge: from each point of the
/// track, `edge` out along the normal toward `normal_sign` (+1 left of the track's direction),
/// the distance to the core's boundary less half a tool, clamped to `[0, swath]`.
fn mean_depth(core: &Wall, track: &[Vec2], normal_sign: f64, edge: f64, tool: f64, swath: f64) -> f64 {
    let mut sum = 0.0;
    let mut count = 0usize;
    for w in track.windows(3) {
        let t = w[2] - w[0];
        if t.norm() <= 0.0 {
            continue;
        }
        let angle = t.angle() + normal_sign * PI / 2.0;
        let from = w[1] + Vec2::from_angle(angle) * edge;
        if core.contains(from) != Some(true) {
            count += 1;
            continue;
        }
        let d = core.cast_ray(from, angle, 10.0 * swath).unwrap_or(10.0 * swath) - 0.5 * tool;
        sum += d.clamp(0.0, swath);
        count += 1;
    }
    if count == 0 { 0.0 } else { sum / count as f64 }
}
