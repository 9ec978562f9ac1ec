//! Terrain servoing of the leader: the paper's section 3.
//!
//! Each control period the leader
//! 1. turns its wall-sensor returns into points of the **semi-local frame** (a frame fixed at its
//!    own pose at the last switch; its pose inside the frame comes from odometry) and keeps the
//!    last `m` of them ([`PointBuffer`]);
//! 2. every `refit_every` periods fits `f(x) = a x² + b x + c` to them, outliers trimmed
//!    ([`PointBuffer::fit_quadratic_trimmed`], from sums kept as points come and go), and
//!    re-projects its virtual vehicle onto the new offset path ([`OffsetPath`]);
//! 3. at the switch times `t_{k+1} = t_k + clamp(τ₁ − τ₂|a|, Δt_min, Δt_max)` moves the frame to its
//!    present pose, carrying points and virtual vehicle along (`p' = R(ψ)(p − p_R1)`);
//! 4. drives its look-ahead point onto the virtual vehicle with the law of eq. (13).
//!
//! Faults (paper 3.1, extended). When no wall sensor has returned for `lost_contact_time`, contact
//! is lost ([`ServoEvent::Lost`]): the leader first keeps going along its last fitted path, which
//! crosses short gaps; after `keep_going` of travel without a return it reverses
//! ([`ServoEvent::Backtrack`]: v < 0, so the formation reverses with it, and turning round would
//! put the wall on the other side) along its own recorded track until a return comes back
//! ([`ServoEvent::Reacquire`]); then it drives an arc of radius `d_w` toward the wall side — the
//! offset of a convex corner or of a wall's end is such an arc — until a sensor ahead of its side
//! sensor sees the wall, and resumes ([`ServoEvent::Resume`]) in a new frame. A wall ahead closer
//! than `d_w` is a concave corner ([`ServoEvent::Corner`]): it turns in place away from the wall
//! until the front is clear, then resumes. A corner entered again within `d_w` of where the last
//! one began (no progress since) goes on with that one's turn, so that a full turn in one place
//! stalls ([`ServoEvent::Stalled`]) however often a noisy front reading let it resume in between.
//! No input produces a non-finite command.

use alloc::collections::VecDeque;
use alloc::vec::Vec;

use core::f64::consts::{FRAC_PI_2, TAU};

use crate::fit::{PointBuffer, Quadratic};
use crate::follower::{Command, Side};
use crate::math::{Pose, Rotation, Vec2, wrap_angle};
use crate::path::OffsetPath;

/// Parameters of the wall-servoing leader. Units in each field's doc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoParams {
    /// Which side of the leader the wall is on.
    pub wall_side: Side,
    /// `d_w`, distance to keep from the wall, length unit (> 0).
    pub wall_distance: f64,
    /// `v_0`, desired speed along the path, length/s (> 0).
    pub speed: f64,
    /// `ℓ`, look-ahead of the reference point on the robot's axis, length unit (> 0).
    pub lookahead: f64,
    /// `k`, gain of the look-ahead point toward the virtual vehicle, 1/s (> 0).
    pub gain: f64,
    /// `α` in `v_T = v_0 e^{−α ρ_L}`, 1/length (≥ 0).
    pub slowdown: f64,
    /// `m`, number of wall points kept for the fit (≥ 3).
    pub fit_points: usize,
    /// Refit every this many control periods (≥ 1).
    pub refit_every: u32,
    /// Outlier gate of the fit, length unit (≥ 0; 0: plain least squares): points farther
    /// from the first fit than this and than three robust standard deviations are dropped
    /// ([`crate::fit::fit_quadratic_trimmed`]).
    pub fit_gate: f64,
    /// `τ₁` of the switch rule, seconds.
    pub frame_tau1: f64,
    /// `τ₂` of the switch rule, seconds·length (≥ 0): larger |a| (curvature) switches sooner.
    pub frame_tau2: f64,
    /// Shortest time between frame switches, seconds.
    pub frame_min: f64,
    /// Longest time between frame switches, seconds.
    pub frame_max: f64,
    /// Time without any wall return after which contact counts as lost, seconds.
    pub lost_contact_time: f64,
    /// Distance to keep going along the last path after contact is lost, length unit (≥ 0).
    pub keep_going: f64,
    /// Speed while backtracking and while turning to reacquire the wall, length/s (> 0).
    pub backtrack_speed: f64,
    /// Control period, seconds (> 0).
    pub dt: f64,
}

impl ServoParams {
    /// `σ_w`: +1 when the wall is on the left.
    pub fn wall_sign(&self) -> f64 {
        -self.wall_side.sign()
    }
}

/// One wall-sensor return.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallReturn {
    /// Direction of the sensor's ray in the body frame, radians counter-clockwise from the heading.
    pub mount_angle: f64,
    /// Measured distance along the ray, length unit.
    pub range: f64,
}

/// What the leader knows this period.
#[derive(Debug, Clone, Copy)]
pub struct ServoInput<'a> {
    /// Its pose from odometry, in the odometry frame (fixed where odometry started).
    pub odometry: Pose,
    /// The wall sensors that returned this period.
    pub returns: &'a [WallReturn],
}

/// The leader's state of mind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServoMode {
    /// No wall fit yet: driving straight ahead.
    Approach,
    /// Following the offset path with the virtual vehicle.
    Track,
    /// Contact lost: still following the last fitted path, for up to `keep_going`.
    KeepGoing,
    /// Contact lost beyond `keep_going`: reversing along the recorded track.
    Backtrack,
    /// Contact back: an arc of radius `d_w` toward the wall side until a sensor ahead sees it.
    Turn,
    /// A wall ahead closer than `d_w` (a concave corner): turning in place away from the wall.
    Corner,
    /// The track is used up, or a full turn found nothing (nor cleared a concave corner):
    /// standing still.
    Stalled,
}

/// A change of the leader's state, for event logs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServoEvent {
    /// No return for `lost_contact_time`: keeping going along the last path.
    Lost,
    /// Kept going for `keep_going` without a return: reversing along the track.
    Backtrack,
    /// A return while reversing: turning toward the wall.
    Reacquire,
    /// Tracking the wall again.
    Resume,
    /// A concave corner: turning in place away from the wall.
    Corner,
    /// Nothing more to try: standing still.
    Stalled,
}

impl ServoEvent {
    /// A short lower-case name, for files.
    pub fn name(self) -> &'static str {
        match self {
            ServoEvent::Lost => "lost",
            ServoEvent::Backtrack => "backtrack",
            ServoEvent::Reacquire => "reacquire",
            ServoEvent::Resume => "resume",
            ServoEvent::Corner => "corner",
            ServoEvent::Stalled => "stalled",
        }
    }
}

/// What the leader did this period, besides its command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoOutput {
    /// The commanded `(v, ω)`, always finite.
    pub command: Command,
    /// Mode after this period.
    pub mode: ServoMode,
    /// The frame moved this period; the pose is the new frame's origin in odometry coordinates.
    pub frame_switch: Option<Pose>,
    /// The state change of this period, if any (at most one per period).
    pub event: Option<ServoEvent>,
    /// A new fit was refused because its offset path folds at the virtual vehicle.
    pub fold_rejected: bool,
}

/// Spacing of the recorded track used for backtracking, in look-ahead lengths.
const TRACK_SPACING: f64 = 0.25;
/// Most track points kept (older ones are forgotten): bounded memory on any duration.
const TRACK_CAPACITY: usize = 4096;
/// Sensors within this angle of the heading count as "front" (concave-corner detection), radians.
const FRONT_CONE: f64 = 0.2;
/// A sensor ends the reacquiring turn when it looks ahead of the side sensor by at least this, radians.
const AHEAD_MARGIN: f64 = 0.2;
/// The front is clear again when its return is farther than this many `d_w`.
const CORNER_CLEAR: f64 = 2.0;
/// Mount directions remembered (the paper's leader has three wall sensors).
const MOUNT_MEMO: usize = 4;

/// The wall-servoing leader.
#[derive(Debug, Clone)]
pub struct WallServo {
    params: ServoParams,
    points: PointBuffer,
    /// Scratch for the trimmed fit's residuals (kept to avoid allocating each refit).
    residuals: Vec<f64>,
    /// Origin of the semi-local frame in odometry coordinates.
    frame_origin: Pose,
    /// The rotation by `−frame_origin.phi` (odometry → frame), kept with the origin: set only
    /// through [`WallServo::set_frame_origin`].
    from_odometry: Rotation,
    /// Body-frame unit vectors of the wall sensors' mounts seen so far, by the bits of their
    /// angle: `Vec2::from_angle` of a mount angle, which is the same every period.
    mount_directions: [Option<(u64, Vec2)>; MOUNT_MEMO],
    fit: Option<Quadratic>,
    /// Virtual-vehicle parameter on the current path.
    s: f64,
    mode: ServoMode,
    t: f64,
    step: u64,
    next_switch: f64,
    last_contact: f64,
    ever_contact: bool,
    since_contact: f64,
    last_odometry: Pose,
    track: VecDeque<Vec2>,
    turned: f64,
    /// Where (odometry) the concave corner being turned in began: a corner entered again
    /// closer than `d_w` to it is the same one, and its turn goes on counting.
    corner_at: Option<Vec2>,
}

impl WallServo {
    /// A leader that starts with its semi-local frame at its initial odometry pose.
    pub fn new(params: ServoParams, initial_odometry: Pose) -> Self {
        WallServo {
            params,
            points: PointBuffer::new(params.fit_points),
            residuals: Vec::new(),
            frame_origin: initial_odometry,
            from_odometry: Rotation::new(-initial_odometry.phi),
            mount_directions: [None; MOUNT_MEMO],
            fit: None,
            s: 0.0,
            mode: ServoMode::Approach,
            t: 0.0,
            step: 0,
            next_switch: params.frame_max,
            last_contact: 0.0,
            ever_contact: false,
            since_contact: 0.0,
            last_odometry: initial_odometry,
            track: VecDeque::new(),
            turned: 0.0,
            corner_at: None,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &ServoParams {
        &self.params
    }

    /// Current mode.
    pub fn mode(&self) -> ServoMode {
        self.mode
    }

    /// Current wall fit, in the semi-local frame.
    pub fn fit(&self) -> Option<Quadratic> {
        self.fit
    }

    /// Origin of the semi-local frame, in odometry coordinates.
    pub fn frame_origin(&self) -> Pose {
        self.frame_origin
    }

    /// The offset path of the current fit.
    pub fn path(&self) -> Option<OffsetPath> {
        self.fit.map(|wall| OffsetPath {
            wall,
            wall_sign: self.params.wall_sign(),
            distance: self.params.wall_distance,
        })
    }

    /// The wall points kept for the fit, in the semi-local frame.
    pub fn wall_points(&self) -> &[Vec2] {
        self.points.points()
    }

    /// The virtual vehicle's position in the semi-local frame, when tracking.
    pub fn virtual_vehicle(&self) -> Option<Vec2> {
        self.path().and_then(|p| p.eval(self.s).ok()).map(|p| p.position)
    }

    /// One control period.
    pub fn step(&mut self, input: ServoInput<'_>) -> ServoOutput {
        // `frame_origin.relative(odometry)` and `frame_pose.transform_point(…)` of each return,
        // with the rotations computed once (the same bits: see `Rotation`).
        let origin = self.frame_origin;
        let p = self.from_odometry.apply(input.odometry.position() - origin.position());
        let frame_pose = Pose::new(p.x, p.y, wrap_angle(input.odometry.phi - origin.phi));
        let to_frame = Rotation::new(frame_pose.phi);
        for r in input.returns {
            if r.range.is_finite() && r.mount_angle.is_finite() {
                let body = self.mount_direction(r.mount_angle) * r.range;
                self.points.push(frame_pose.position() + to_frame.apply(body));
            }
        }
        let last_odometry = core::mem::replace(&mut self.last_odometry, input.odometry);
        if input.returns.is_empty() {
            let moved = (input.odometry.position() - last_odometry.position()).norm();
            self.since_contact += if moved.is_finite() { moved } else { 0.0 };
        } else {
            self.last_contact = self.t;
            self.since_contact = 0.0;
            self.ever_contact = true;
        }
        let mut out = ServoOutput {
            command: Command::STOP,
            mode: self.mode,
            frame_switch: None,
            event: None,
            fold_rejected: false,
        };
        let command = match self.mode {
            ServoMode::Approach | ServoMode::Track | ServoMode::KeepGoing => {
                self.servo(input, frame_pose, to_frame, &mut out)
            }
            ServoMode::Backtrack => self.backtrack(input, &mut out),
            ServoMode::Turn => self.turn(input, &mut out),
            ServoMode::Corner => self.corner(input, &mut out),
            ServoMode::Stalled => Command::STOP,
        };
        out.command = if command.is_finite() { command } else { Command::STOP };
        out.mode = self.mode;
        self.t += self.params.dt;
        self.step += 1;
        out
    }

    /// `heading` is the rotation by `frame_pose.phi`.
    fn servo(
        &mut self,
        input: ServoInput<'_>,
        mut frame_pose: Pose,
        mut heading: Rotation,
        out: &mut ServoOutput,
    ) -> Command {
        let p = self.params;
        let has_return = !input.returns.is_empty();
        if self.mode == ServoMode::KeepGoing {
            if has_return {
                self.mode = ServoMode::Track;
                out.event = Some(ServoEvent::Resume);
            } else if self.since_contact > p.keep_going {
                self.mode = ServoMode::Backtrack;
                out.event = Some(ServoEvent::Backtrack);
                return self.backtrack_along_track(input.odometry, out);
            }
        } else if self.ever_contact && self.t - self.last_contact > p.lost_contact_time {
            self.mode = ServoMode::KeepGoing;
            out.event = Some(ServoEvent::Lost);
        }
        let front_blocked = input
            .returns
            .iter()
            .any(|r| libm::fabs(wrap_angle(r.mount_angle)) < FRONT_CONE && r.range < p.wall_distance);
        if front_blocked && out.event.is_none() {
            self.mode = ServoMode::Corner;
            out.event = Some(ServoEvent::Corner);
            self.points.clear();
            // A resume on a single clear front reading (a dropout, an outlier) meets the same
            // wall the next period: without progress since the corner began, its turn goes on
            // toward the full turn that stalls, so corner ↔ resume cannot repeat forever.
            let here = input.odometry.position();
            if self.corner_at.is_none_or(|at| at_least(here - at, p.wall_distance)) {
                self.corner_at = Some(here);
                self.turned = 0.0;
            }
            return self.corner(input, out);
        }
        if self.mode != ServoMode::KeepGoing {
            self.record_track(input.odometry.position());
        }

        if self.fit.is_some() && self.t >= self.next_switch {
            self.switch_frame(input.odometry, frame_pose);
            frame_pose = Pose::new(0.0, 0.0, 0.0);
            heading = Rotation::new(0.0);
            out.frame_switch = Some(input.odometry);
        } else if has_return && self.step.is_multiple_of(u64::from(p.refit_every.max(1))) {
            let target = self.virtual_vehicle().unwrap_or_else(|| self.lookahead_point(frame_pose));
            if !self.refit(target) {
                out.fold_rejected = self.fit.is_some();
            }
        }

        let Some(path) = self.path() else {
            return Command::new(p.speed, 0.0);
        };
        if self.mode == ServoMode::Approach {
            self.mode = ServoMode::Track;
        }
        match path.eval(self.s) {
            Ok(vv) => {
                let (command, ds) = law_with_heading(&p, frame_pose, heading, vv.position, vv.tangent);
                // Advance the virtual vehicle unless it would step into a fold.
                if path.eval(self.s + ds * p.dt).is_ok() {
                    self.s += ds * p.dt;
                }
                command
            }
            Err(_) => Command::new(0.0, 0.0),
        }
    }

    /// Refits the wall and re-projects the virtual vehicle (closest point to `target`).
    /// Returns false when the fit is refused (too few points) or its path folds there.
    ///
    /// Without a fit yet (at the start, and after a fault cleared the points) it waits for
    /// half of `fit_points`: the first points come in two tight clusters, one per sensor, whose
    /// noise would otherwise set an arbitrary curvature.
    fn refit(&mut self, target: Vec2) -> bool {
        if self.fit.is_none() && self.points.len() < self.params.fit_points.div_ceil(2) {
            return false;
        }
        let Ok(fit) = self.points.fit_quadratic_trimmed(self.params.fit_gate, &mut self.residuals) else {
            return false;
        };
        let path =
            OffsetPath { wall: fit, wall_sign: self.params.wall_sign(), distance: self.params.wall_distance };
        match path.project(target, target.x) {
            Ok(s) => {
                self.fit = Some(fit);
                self.s = s;
                true
            }
            Err(_) => false,
        }
    }

    /// Moves the semi-local frame to the robot's present pose (`frame_pose` in the old frame).
    fn switch_frame(&mut self, odometry: Pose, frame_pose: Pose) {
        let vv_old = self.virtual_vehicle();
        self.points.change_frame(frame_pose);
        self.set_frame_origin(odometry);
        let target = match vv_old {
            Some(v) => frame_pose.inverse_transform_point(v),
            None => Vec2::new(self.params.lookahead, 0.0),
        };
        if !self.refit(target) {
            // Keep a usable path: the old fit is meaningless in the new frame, so drop it and
            // drive on until the next refit succeeds.
            self.fit = None;
        }
        let a = self.fit.map_or(0.0, |f| f.a);
        let p = self.params;
        let dt = (p.frame_tau1 - p.frame_tau2 * libm::fabs(a)).clamp(p.frame_min, p.frame_max);
        self.next_switch = self.t + dt;
    }

    /// Moves the semi-local frame's origin (odometry coordinates), with its rotation.
    fn set_frame_origin(&mut self, odometry: Pose) {
        self.frame_origin = odometry;
        self.from_odometry = Rotation::new(-odometry.phi);
    }

    /// `Vec2::from_angle(mount_angle)`, remembered for the first [`MOUNT_MEMO`] mounts.
    fn mount_direction(&mut self, mount_angle: f64) -> Vec2 {
        let bits = mount_angle.to_bits();
        for slot in &mut self.mount_directions {
            match *slot {
                Some((b, direction)) if b == bits => return direction,
                Some(_) => {}
                None => {
                    let direction = Vec2::from_angle(mount_angle);
                    *slot = Some((bits, direction));
                    return direction;
                }
            }
        }
        Vec2::from_angle(mount_angle)
    }

    fn lookahead_point(&self, frame_pose: Pose) -> Vec2 {
        frame_pose.position() + frame_pose.heading() * self.params.lookahead
    }

    fn record_track(&mut self, position: Vec2) {
        let spacing = TRACK_SPACING * self.params.lookahead;
        if self.track.back().is_none_or(|last| at_least(position - *last, spacing)) {
            if self.track.len() == TRACK_CAPACITY {
                self.track.pop_front();
            }
            self.track.push_back(position);
        }
    }

    /// Reversing: until a return comes back, then the reacquiring turn.
    fn backtrack(&mut self, input: ServoInput<'_>, out: &mut ServoOutput) -> Command {
        if !input.returns.is_empty() {
            self.mode = ServoMode::Turn;
            out.event = Some(ServoEvent::Reacquire);
            self.points.clear();
            self.turned = 0.0;
            self.corner_at = None;
            return self.turn(input, out);
        }
        self.backtrack_along_track(input.odometry, out)
    }

    /// Reverse along the recorded track, in odometry coordinates, by pure pursuit of its points.
    fn backtrack_along_track(&mut self, pose: Pose, out: &mut ServoOutput) -> Command {
        let reach = TRACK_SPACING * self.params.lookahead;
        while self.track.back().is_some_and(|p| (*p - pose.position()).norm() < reach) {
            self.track.pop_back();
        }
        let Some(target) = self.track.back().copied() else {
            self.mode = ServoMode::Stalled;
            out.event = Some(ServoEvent::Stalled);
            return Command::STOP;
        };
        let to = target - pose.position();
        // Travelling backward the direction of travel is φ + π; pure pursuit steers it with
        // curvature 2 sin(err)/distance, and dφ/dt turns the travel direction equally.
        let err = wrap_angle(to.angle() - (pose.phi + core::f64::consts::PI));
        let vb = self.params.backtrack_speed;
        Command::new(-vb, vb * 2.0 * libm::sin(err) / to.norm().max(reach))
    }

    /// An arc of radius `d_w` toward the wall side, until a sensor ahead of the side one returns.
    fn turn(&mut self, input: ServoInput<'_>, out: &mut ServoOutput) -> Command {
        let p = self.params;
        let sign = p.wall_sign();
        let ahead_sees = input.returns.iter().any(|r| {
            let toward_wall = sign * wrap_angle(r.mount_angle);
            (-FRONT_CONE..FRAC_PI_2 - AHEAD_MARGIN).contains(&toward_wall)
        });
        if ahead_sees {
            self.resume(input.odometry, out);
            return Command::STOP;
        }
        if self.stall_after_full_turn(out) {
            return Command::STOP;
        }
        let v = p.backtrack_speed;
        let omega = sign * v / p.wall_distance;
        self.turned += libm::fabs(omega) * p.dt;
        Command::new(v, omega)
    }

    /// Turning in place away from the wall until the front is clear.
    fn corner(&mut self, input: ServoInput<'_>, out: &mut ServoOutput) -> Command {
        let p = self.params;
        let front_clear = !input.returns.iter().any(|r| {
            libm::fabs(wrap_angle(r.mount_angle)) < FRONT_CONE && r.range < CORNER_CLEAR * p.wall_distance
        });
        if front_clear && self.turned > 0.0 {
            self.points.clear();
            self.resume(input.odometry, out);
            return Command::STOP;
        }
        if self.stall_after_full_turn(out) {
            return Command::STOP;
        }
        let omega = -p.wall_sign() * p.speed / p.wall_distance;
        self.turned += libm::fabs(omega) * p.dt;
        Command::new(0.0, omega)
    }

    /// A full turn without finding the wall: give up and stand still.
    fn stall_after_full_turn(&mut self, out: &mut ServoOutput) -> bool {
        if self.turned >= TAU {
            self.mode = ServoMode::Stalled;
            out.event = Some(ServoEvent::Stalled);
        }
        self.turned >= TAU
    }

    /// Back to tracking from the present pose: a new frame here, a fit of the points seen since
    /// the fault (or, without enough of them, straight ahead until the next refit).
    fn resume(&mut self, odometry: Pose, out: &mut ServoOutput) {
        let frame_pose = self.frame_origin.relative(odometry);
        self.points.change_frame(frame_pose);
        self.set_frame_origin(odometry);
        out.frame_switch = Some(odometry);
        self.fit = None;
        self.mode = if self.refit(Vec2::new(self.params.lookahead, 0.0)) {
            ServoMode::Track
        } else {
            ServoMode::Approach
        };
        self.next_switch = self.t + self.params.frame_min;
        self.last_contact = self.t;
        self.track.clear();
        out.event = Some(ServoEvent::Resume);
    }
}

/// `v.norm() >= length`, without the norm where `2(|v.x| + |v.y|) < length`: `|v|` is at
/// most `|v.x| + |v.y|`, whose computed sum is within half an ulp of it, and [`Vec2::norm`]
/// is within 2.3·10⁻¹⁶ of `|v|`, relative (within an ulp for tiny parts, libm's `hypot`, an
/// ulp of a subnormal being the absolute `2⁻¹⁰⁷⁴`), so the computed length is at most twice
/// the computed sum, and below `length`. Otherwise (NaN components included) it is the norm
/// comparison itself.
fn at_least(v: Vec2, length: f64) -> bool {
    if 2.0 * (libm::fabs(v.x) + libm::fabs(v.y)) < length {
        return false;
    }
    v.norm() >= length
}

/// The path-following law of the paper's eq. (13), with the `v_0/ℓ` of its ω line corrected to
/// `v_T/ℓ` (the derivation gives the same feed-forward in both lines):
///
/// ```text
/// v_T = v_0 e^{−α ρ_L},  ρ_L = |(p, q) − x_L|,  x_L = x + ℓ (cos φ, sin φ)
/// ṡ   = v_T / √(p'² + q'²)
/// v   = k (ρ cos Δφ − ℓ) + v_T cos(θ_r − φ)
/// ω   = (k ρ / ℓ) sin Δφ + (v_T / ℓ) sin(θ_r − φ)
/// ```
///
/// Derivation: `ẋ_L` in the body frame is `(v, ℓω)`; asking `ẋ_L = k (x_T − x_L) + ẋ_T` with
/// `x_T − x_L = (ρ cos Δφ − ℓ, ρ sin Δφ)` and `ẋ_T = v_T (cos(θ_r − φ), sin(θ_r − φ))` in the
/// body frame gives the two lines. Returns the command and `ṡ`.
///
/// Computed in that vector form, without the angles: with `h = (cos φ, sin φ)`,
/// `ρ (cos Δφ, sin Δφ) = (h · (x_T − x), h × (x_T − x))` and
/// `(cos(θ_r − φ), sin(θ_r − φ)) = (h · t̂, h × t̂)` for the unit tangent `t̂` (`(1, 0)`, the
/// angle 0 of `atan2(0, 0)`, for a zero tangent). The same law, in fewer roundings, for 42 %
/// of the instructions of the round trips through the angles (two `atan2`, two `sincos` and a
/// `hypot`; 246 against 587 a call in W1).
pub fn virtual_vehicle_law(p: &ServoParams, pose: Pose, target: Vec2, tangent: Vec2) -> (Command, f64) {
    law_with_heading(p, pose, Rotation::new(pose.phi), target, tangent)
}

/// [`virtual_vehicle_law`] with `heading`, the rotation by `pose.phi`, already computed.
fn law_with_heading(
    p: &ServoParams,
    pose: Pose,
    heading: Rotation,
    target: Vec2,
    tangent: Vec2,
) -> (Command, f64) {
    let ell = p.lookahead;
    let x_l = pose.position() + heading.unit() * ell;
    let rho_l = (target - x_l).norm();
    let v_t = p.speed * libm::exp(-p.slowdown * rho_l);
    let speed_along = tangent.norm();
    let ds = v_t / speed_along;
    let unit_tangent = if speed_along > 0.0 {
        Vec2::new(tangent.x / speed_along, tangent.y / speed_along)
    } else {
        Vec2::new(1.0, 0.0)
    };
    // `ρ (cos Δφ, sin Δφ)` and `(cos(θ_r − φ), sin(θ_r − φ))`: body-frame components.
    let to = target - pose.position();
    let (toward, along) = (heading.apply_inverse(to), heading.apply_inverse(unit_tangent));
    let v = p.gain * (toward.x - ell) + v_t * along.x;
    let omega = p.gain / ell * toward.y + v_t / ell * along.y;
    (Command::new(v, omega), ds)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::arc_step;
    use alloc::vec::Vec;

    fn params() -> ServoParams {
        ServoParams {
            wall_side: Side::Left,
            wall_distance: 2.0,
            speed: 1.0,
            lookahead: 0.5,
            gain: 2.0,
            slowdown: 0.5,
            fit_points: 200,
            refit_every: 5,
            fit_gate: 0.2,
            frame_tau1: 2.0,
            frame_tau2: 0.0,
            frame_min: 0.2,
            frame_max: 2.0,
            lost_contact_time: 1.0,
            keep_going: 1.0,
            backtrack_speed: 0.5,
            dt: 0.01,
        }
    }

    #[test]
    fn law_on_the_path_is_pure_feed_forward() {
        // Robot on a straight path heading +x, virtual vehicle ℓ ahead: v = v_0, ω = 0, ṡ = v_0.
        let p = params();
        let (c, ds) =
            virtual_vehicle_law(&p, Pose::new(0.0, 0.0, 0.0), Vec2::new(0.5, 0.0), Vec2::new(1.0, 0.0));
        assert!((c.v - 1.0).abs() < 1e-15 && c.omega.abs() < 1e-15 && (ds - 1.0).abs() < 1e-15);
    }

    #[test]
    fn look_ahead_point_velocity_matches_the_design() {
        // The law makes ẋ_L = k (x_T − x_L) + ẋ_T exactly; check by differentiating x_L.
        let p = params();
        let pose = Pose::new(0.3, -0.2, 0.4);
        let target = Vec2::new(1.5, 0.7);
        let tangent = Vec2::new(0.8, 0.3);
        let (c, ds) = virtual_vehicle_law(&p, pose, target, tangent);
        let h = 1e-7;
        let next = arc_step(pose, c.v, c.omega, h);
        let xl = |q: Pose| q.position() + q.heading() * p.lookahead;
        let xl_dot = (xl(next) - xl(pose)) * (1.0 / h);
        let want = (target - xl(pose)) * p.gain + tangent * ds;
        assert!((xl_dot - want).norm() < 1e-5, "{xl_dot:?} vs {want:?}");
    }

    proptest::proptest! {
        /// `at_least` is the `hypot` comparison: components from subnormal to huge, lengths
        /// around the vector's own, NaN and infinite ones too.
        #[test]
        fn at_least_is_the_hypot_comparison(
            v in (-1.0f64..1.0, -1.0f64..1.0),
            exponent in -1074i32..1000,
            ratio in proptest::sample::select(alloc::vec![
                0.0, 0.5, 0.999_999_999, 1.0, 1.000_000_001, 1.4, 1.5, 2.0, 2.000_000_001, 3.0,
            ]),
            odd in proptest::sample::select(alloc::vec![None, Some(f64::NAN), Some(f64::INFINITY)]),
        ) {
            let mut v = Vec2::new(libm::ldexp(v.0, exponent), libm::ldexp(v.1, exponent));
            let sum = libm::fabs(v.x) + libm::fabs(v.y);
            for length in [v.norm() * ratio, sum * ratio, libm::ldexp(ratio, exponent), 2.0 * sum] {
                proptest::prop_assert_eq!(at_least(v, length), v.norm() >= length, "{:?} {}", v, length);
            }
            if let Some(x) = odd {
                v.x = x;
                proptest::prop_assert_eq!(at_least(v, 1.0), v.norm() >= 1.0);
            }
        }
    }

    /// Drive the servo along the straight wall y = 0 (on the left), ideal sensors, exact motion.
    fn run_straight(start: Pose, steps: usize) -> (Pose, WallServo, Vec<ServoOutput>) {
        let p = params();
        let mut servo = WallServo::new(p, start);
        let mut pose = start;
        let mut outs = Vec::new();
        for _ in 0..steps {
            let mut returns = Vec::new();
            for mount in [0.0, core::f64::consts::FRAC_PI_4, FRAC_PI_2] {
                let dir = pose.phi + mount;
                let sy = libm::sin(dir);
                if sy > 1e-9 {
                    let r = -pose.y / sy;
                    if r < 6.0 {
                        returns.push(WallReturn { mount_angle: mount, range: r });
                    }
                }
            }
            let out = servo.step(ServoInput { odometry: pose, returns: &returns });
            pose = arc_step(pose, out.command.v, out.command.omega, p.dt);
            outs.push(out);
        }
        (pose, servo, outs)
    }

    /// The wall points come out with the bits of `relative` and `transform_point`, for more
    /// mounts than are remembered and after the frame has moved.
    #[test]
    fn wall_points_have_the_bits_of_the_pose_transforms() {
        // Frames switch every 0.1 s once a fit exists (after 150 points, 25 periods).
        let p = ServoParams { fit_points: 300, frame_max: 0.1, frame_min: 0.05, ..params() };
        let mut servo = WallServo::new(p, Pose::new(0.3, -1.7, 0.4));
        let mounts = [0.0, 0.7, core::f64::consts::FRAC_PI_4, FRAC_PI_2, 1.3, -0.2];
        let mut switched = false;
        for k in 0..45 {
            let odometry =
                Pose::new(0.3 + 0.05 * f64::from(k), -1.7 + 0.01 * f64::from(k), 0.4 - 0.003 * f64::from(k));
            let returns: Vec<WallReturn> = mounts
                .iter()
                .map(|&m| WallReturn { mount_angle: m, range: 2.0 + m + 0.01 * f64::from(k) })
                .collect();
            let frame_pose = servo.frame_origin().relative(odometry);
            let want: Vec<Vec2> = returns
                .iter()
                .map(|r| frame_pose.transform_point(Vec2::from_angle(r.mount_angle) * r.range))
                .collect();
            let before = servo.frame_origin();
            servo.step(ServoInput { odometry, returns: &returns });
            if servo.frame_origin() == before {
                let got = &servo.wall_points()[servo.wall_points().len() - want.len()..];
                let bits = |v: &[Vec2]| v.iter().map(|p| (p.x.to_bits(), p.y.to_bits())).collect::<Vec<_>>();
                assert_eq!(bits(got), bits(&want), "step {k}");
            } else {
                switched = true;
            }
        }
        assert!(switched, "the frame moved during the test");
    }

    #[test]
    fn converges_to_the_offset_of_a_straight_wall() {
        // Starts 0.5 too close, heading slightly into the wall; after 20 s it is on y = −2.
        let (pose, servo, outs) = run_straight(Pose::new(0.0, -1.5, 0.1), 2000);
        assert_eq!(servo.mode(), ServoMode::Track);
        assert!((pose.y + 2.0).abs() < 1e-3, "y = {}", pose.y);
        assert!(pose.phi.abs() < 1e-3);
        assert!(outs.iter().filter(|o| o.frame_switch.is_some()).count() >= 9);
        assert!(outs.iter().all(|o| o.command.is_finite()));
    }

    /// Regression (corner-loop): a concave corner whose front reading went missing now and then
    /// (the Robotarium preset's dropouts and outliers) resumed on each such reading, met the
    /// wall again the next period and began a new turn count: at field-ellipse's pass-2 start
    /// (two robots, robotarium) the leader turned on the spot from 482.6 s to the end at 600 s,
    /// 219 corners, and never stalled. Corners entered again in place now share one turn.
    #[test]
    fn corner_resumed_on_missing_front_readings_stalls_after_one_full_turn() {
        // The wall 1 ahead (< d_w = 2) in every direction, the front reading missing one
        // period in ten: nine turning periods at ω = v_0/d_w = 0.5 rad/s (0.005 rad a period),
        // then a resume. A full turn is ⌈2π/0.005⌉ = 1257 turning periods, 139·9 + 6: 140
        // corners, the stall in the 140th, at period 139·10 + 6 = 1396 (checked before turning).
        let p = params();
        let mut servo = WallServo::new(p, Pose::default());
        let mut pose = Pose::default();
        let side = WallReturn { mount_angle: FRAC_PI_2, range: 1.0 };
        let front = WallReturn { mount_angle: 0.0, range: 1.0 };
        let (mut corners, mut resumes, mut stalled_at) = (0, 0, None);
        for k in 0..10_000_u32 {
            let returns = if k % 10 == 9 { alloc::vec![side] } else { alloc::vec![front, side] };
            let out = servo.step(ServoInput { odometry: pose, returns: &returns });
            corners += usize::from(out.event == Some(ServoEvent::Corner));
            resumes += usize::from(out.event == Some(ServoEvent::Resume));
            if out.event == Some(ServoEvent::Stalled) {
                stalled_at = Some(k);
                break;
            }
            pose = arc_step(pose, out.command.v, out.command.omega, p.dt);
        }
        assert_eq!(stalled_at, Some(1396), "{corners} corners, {resumes} resumes");
        assert_eq!((corners, resumes), (140, 139));
        assert_eq!(servo.mode(), ServoMode::Stalled);
        // It turned in place: one full turn (the last partial cycle included), never moving.
        assert!(pose.position().norm() < 1e-12, "{pose:?}");
    }

    /// A corner entered d_w or more from where the last one began is a new corner: its turn
    /// counts from 0 (two corners of three quarter turns each, 2 apart, do not stall).
    #[test]
    fn corner_after_progress_counts_its_turn_afresh() {
        let p = params();
        let mut servo = WallServo::new(p, Pose::default());
        let front = WallReturn { mount_angle: 0.0, range: 1.0 };
        let side = WallReturn { mount_angle: FRAC_PI_2, range: 1.0 };
        // 0.75·2π at 0.005 rad a period: 943 turning periods, then the front clears.
        let mut stalled = false;
        for at in [Pose::new(0.0, 0.0, 0.0), Pose::new(p.wall_distance, 0.0, 0.0)] {
            let mut pose = at;
            for k in 0..944 {
                let returns = if k < 943 { alloc::vec![front, side] } else { alloc::vec![side] };
                let out = servo.step(ServoInput { odometry: pose, returns: &returns });
                stalled |= out.event == Some(ServoEvent::Stalled);
                pose = arc_step(pose, out.command.v, out.command.omega, p.dt);
            }
            assert_ne!(servo.mode(), ServoMode::Corner, "the front cleared");
        }
        assert!(!stalled);
    }

    #[test]
    fn lost_wall_backtracks_then_stalls_without_nan() {
        // No returns ever after the first second: the leader must reverse, never produce NaN.
        let p = params();
        let mut servo = WallServo::new(p, Pose::default());
        let mut pose = Pose::default();
        let mut modes = Vec::new();
        for k in 0..2000 {
            let returns = if k < 100 {
                alloc::vec![WallReturn { mount_angle: FRAC_PI_2, range: 2.0 }]
            } else {
                Vec::new()
            };
            let out = servo.step(ServoInput { odometry: pose, returns: &returns });
            assert!(out.command.is_finite());
            modes.push(out.mode);
            pose = arc_step(pose, out.command.v, out.command.omega, p.dt);
        }
        assert!(modes.contains(&ServoMode::Backtrack));
        assert_eq!(*modes.last().unwrap(), ServoMode::Stalled);
        // It reversed to (about) where it started.
        assert!(pose.position().norm() < 0.2, "{pose:?}");
    }
}
