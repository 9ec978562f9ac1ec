//! The time loop: world → sensors → controllers → actuator limits → exact integration → world.
//!
//! Each control period the chain is computed in order `R_1, R_2, …`: the leader's command is
//! limited by its wheels and the *applied* command goes into its message to `R_2`, with the `α_2`
//! it measures; `R_2` then computes its command from its own `(d_2, β_2)` and that message, and so
//! on. Then every robot moves along the exact arc of its applied command (DESIGN.md §2).
//! Observers see the state; nothing they do feeds back.
//!
//! A period runs in three phases of one formation's state: sense and control (the rings see the
//! wall and the bodies as the period starts), show (the observer's [`StepView`]), move. A
//! [`Simulation`] runs them back to back for its one formation; a
//! [`Crowd`](crate::crowd::Crowd) runs each formation's control and move in one parallel task,
//! with rays that see every formation's robots as the period starts, and shows the observer
//! the same sequence afterwards.

use core::f64::consts::{FRAC_PI_2, PI};

use swath_core::follower::{Command, FollowerLaw, FormationErrors, PredecessorMessage, relative_heading};
use swath_core::math::{Pose, Vec2, wrap_angle};
use swath_core::scripted::{ScriptEntry, ScriptedLeader};
use swath_core::servo::{ServoEvent, ServoInput, ServoMode, WallReturn, WallServo};

use crate::actuators::DiffDrive;
use crate::coverage::Coverage;
use crate::metrics::{Metrics, MetricsAccumulator};
use crate::mission::{Mission, Plan};
use crate::rng::{Device, Rng, stream};
use crate::scenario::{Fault, FaultKind, LeaderMode, Scenario};
use crate::sensing::{
    BodyGrid, Link, LinkTruth, Odometry, RangeRing, RayWorld, RelativeDevice, RelativeMode, RelativeTarget,
    RingScratch, alpha_from_bearing,
};
use crate::wall::{NearestHint, Wall};

/// A run that had to stop.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A quantity became NaN or infinite.
    #[error("robot {robot}: {quantity} became non-finite at t = {t} s")]
    NonFinite {
        /// Robot index (1 is the leader).
        robot: usize,
        /// What went bad.
        quantity: &'static str,
        /// Simulated time, seconds.
        t: f64,
    },
    /// The scenario's wall could not be built.
    #[error(transparent)]
    Wall(#[from] crate::wall::WallError),
    /// An observer failed (e.g. a full disk).
    #[error("writing output: {0}")]
    Io(#[from] std::io::Error),
}

/// One robot's state this period, as observers see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotRow {
    /// Ground-truth pose at the start of the period, world frame.
    pub pose: Pose,
    /// Command applied over the period (after actuator limits).
    pub command: Command,
}

/// Ground-truth errors of one robot this period; `None` where a field does not apply.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ErrorRow {
    /// Follower's `Δd`, length unit.
    pub d_err: Option<f64>,
    /// Follower's `Δβ`, radians.
    pub beta_err: Option<f64>,
    /// Follower's `γ`, radians.
    pub gamma: Option<f64>,
    /// Leader's distance to the wall minus `d_w`, length unit.
    pub wall_err: Option<f64>,
}

impl ErrorRow {
    /// A follower's row: its formation errors.
    #[inline]
    fn of_follower(e: FormationErrors) -> ErrorRow {
        ErrorRow { d_err: Some(e.d_err), beta_err: Some(e.beta_err), gamma: Some(e.gamma), wall_err: None }
    }
}

/// What an observer is shown each period.
#[derive(Debug, Clone, Copy)]
pub struct StepView<'a> {
    /// Index of the period, from 0.
    pub step: u64,
    /// Time at the start of the period, seconds (`step · dt`).
    pub t: f64,
    /// Robots in chain order (leader first).
    pub robots: &'a [RobotRow],
    /// Their ground-truth errors.
    pub errors: &'a [ErrorRow],
    /// What the leader believes, placed in the world; only when the observer asked for it
    /// ([`Observer::wants_leader_debug`]) and the leader servoes a wall.
    pub leader: Option<LeaderDebug<'a>>,
}

/// The servoing leader's view of the wall this period, in the world frame: its belief (in its
/// semi-local frame, from odometry) placed at its true pose, so that a viewer draws it where the
/// leader acts on it.
#[derive(Debug, Clone, Copy)]
pub struct LeaderDebug<'a> {
    /// The wall-sensor returns the leader used, as `(mount index in its ring, point)`.
    pub hits: &'a [(usize, Vec2)],
    /// The virtual vehicle, when tracking.
    pub virtual_vehicle: Option<Vec2>,
    /// Points along the current fitted offset path, in order, over the x range of the wall points.
    pub path: &'a [Vec2],
}

/// Points drawn along the fitted path for [`LeaderDebug::path`].
const DEBUG_PATH_POINTS: usize = 24;

/// Watches a run (recorders, plotters). Methods default to doing nothing.
pub trait Observer {
    /// Called once per period that [`Observer::wants_step`], before the robots move.
    fn on_step(&mut self, _view: &StepView<'_>) -> std::io::Result<()> {
        Ok(())
    }
    /// Whether to call [`Observer::on_step`] for period `step` (by default, every period). A
    /// recorder of every k-th period says no to the others, and an observer that ignores the
    /// view to all: then a [`Crowd`](crate::crowd::Crowd) need not gather its formations'
    /// rows and errors into one view.
    fn wants_step(&self, _step: u64) -> bool {
        true
    }
    /// Whether to fill [`StepView::leader`] for period `step` (costs a few dozen path evaluations).
    fn wants_leader_debug(&self, _step: u64) -> bool {
        false
    }
    /// Called when the leader moves its semi-local frame; `world_pose` is the new frame's origin.
    fn on_frame_switch(&mut self, _t: f64, _world_pose: Pose) -> std::io::Result<()> {
        Ok(())
    }
    /// Called when leader `robot` moves its semi-local frame: robot 1 in a [`Simulation`], the
    /// first robot of each formation in a [`Crowd`](crate::crowd::Crowd). By default
    /// [`Observer::on_frame_switch`], which does not say which leader.
    fn on_leader_frame_switch(&mut self, t: f64, _robot: usize, world_pose: Pose) -> std::io::Result<()> {
        self.on_frame_switch(t, world_pose)
    }
    /// Called when something happens to a robot (`robot` 1 is the leader): a servo state change
    /// (`lost`, `backtrack`, `reacquire`, `resume`, `corner`, `stalled`) or a fault.
    fn on_event(&mut self, _t: f64, _robot: usize, _event: &str) -> std::io::Result<()> {
        Ok(())
    }
}

/// An observer that ignores everything.
impl Observer for () {
    fn wants_step(&self, _step: u64) -> bool {
        false
    }
}

enum LeaderController {
    Servo { servo: Box<WallServo>, odometry: Box<(Odometry, Rng)> },
    Scripted(ScriptedLeader),
}

/// The sensing and communication of one follower `R_i` and its predecessor `R_{i−1}`.
///
/// Laid out in this order (`repr(C)`): what every period reads, the devices and the link,
/// together, and their generators, which only noise, loss and some links draw from, after
/// them, so that a crowd's period fetches fewer lines of memory.
#[repr(C)]
struct FollowerLink {
    /// On `R_i`, toward `R_{i−1}`: `(d, β)`.
    to_predecessor: RelativeDevice,
    /// On `R_{i−1}`, toward `R_i`: the bearing whose negative is `α_i`.
    to_follower: RelativeDevice,
    /// `R_{i−1}` → `R_i`.
    link: Link,
    /// The generators of `to_predecessor`, `to_follower` and `link`.
    to_predecessor_rng: Rng,
    to_follower_rng: Rng,
    link_rng: Rng,
}

/// Oldest held message a follower acts on, seconds; older, it stops (the link went silent).
pub const STALE_MESSAGE: f64 = 0.5;

/// Which of the leader's sensors look at the wall: those from straight ahead round to the wall
/// side (`σ_w·mount` in [−0.2, π/2 + 0.2] rad). The others face the formation or backward and
/// would turn followers into wall points.
fn faces_wall(wall_sign: f64, mount_angle: f64) -> bool {
    (-0.2..=FRAC_PI_2 + 0.2).contains(&(wall_sign * wrap_angle(mount_angle)))
}

/// A simulation of one scenario: one formation alone with its wall.
pub struct Simulation {
    wall: Option<Wall>,
    formation: Formation,
}

/// Which other robots a formation's rays can hit this period.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Neighbours<'a> {
    /// Its own robots only: a formation alone ([`Simulation`]).
    Own,
    /// Every robot of a crowd ([`crate::crowd::Crowd`]): the bodies as they are at the start of
    /// the period, world order (this formation's are `bodies[offset..offset + n]`), their
    /// grid, and the bodies near each robot when the crowd keeps such lists.
    Crowd {
        /// Discs `(centre, radius)`, world frame, length unit.
        bodies: &'a [(Vec2, f64)],
        /// The grid of `bodies`.
        grid: &'a BodyGrid,
        /// Per robot of this formation, a list of `bodies` holding every body its ring's grid
        /// query would visit (`crate::crowd::Crowd::hold_lists` says why), or `None`.
        near: Option<&'a crate::crowd::NearLists>,
    },
}

/// One formation's robots, controllers, sensors and metrics, stepped in phases: sense and
/// control ([`Formation::sense_and_control`]), show ([`Formation::show`]), move
/// ([`Formation::advance`]). The wall is not its own: a [`Simulation`] or a crowd passes it in.
/// Robot `i` of the formation (1-based, as in its scenario) is robot `offset + i` of the world:
/// in its random streams, its events and its errors.
pub(crate) struct Formation {
    scenario: Scenario,
    /// Robots of the world before this formation's leader (0 alone).
    offset: usize,
    leader: LeaderController,
    laws: Vec<FollowerLaw>,
    links: Vec<FollowerLink>,
    /// Every robot's range ring: the leader's always (its wall sensors), the others' in ring mode.
    rings: Vec<Option<RangeRing>>,
    /// Whether any robot has a ring (else there is nothing to measure: no rays, as in W3).
    any_ring: bool,
    /// Whether any ring's rays see robots' bodies (else no ray reads [`Formation::bodies`], as
    /// in W1, whose leader's wall sensors see only the wall).
    rings_see_robots: bool,
    /// Whether every follower's link is ideal, for the whole run: noiseless relative devices
    /// sampled every period, of unlimited range and full field of view, links without latency
    /// or loss, no faults, no wheel limits, and every pose finite at the start. The followers
    /// then take [`ideal_command`] (as in W3), else [`FollowerSensing::command`].
    ideal_followers: bool,
    /// Robots' discs `(centre, radius)` this period, for rays that see bodies: this formation's
    /// own, for a formation alone (a crowd's rings take theirs from its grid as it lists them:
    /// `RangeRing::measure_listed`).
    bodies: Vec<(Vec2, f64)>,
    /// The storage a crowd's rings list their bodies into, one for all of them.
    ring_scratch: RingScratch,
    /// Per robot, its last exactly computed wall distance and where it was, for the rings: a
    /// ring whose reach is below a lower bound on the wall distance skips its wall casts.
    ray_anchors: Vec<Option<(Vec2, f64)>>,
    /// How far inside a ring's reach the wall's distance bound must stay for a skip (rounding of
    /// the distance, the wall's sampling tolerance and its on-wall snap), length unit.
    ray_margin: f64,
    drive: Option<DiffDrive>,
    rows: Vec<RobotRow>,
    errors: Vec<ErrorRow>,
    returns: Vec<WallReturn>,
    /// The mount index (in the leader's ring) of each of `returns`.
    return_mounts: Vec<usize>,
    /// Body radius of each robot, length unit.
    radii: Vec<f64>,
    /// Twice the largest of `radii`: no two robots farther apart touch, length unit.
    max_contact_reach: f64,
    /// Whether each robot was against the wall last period (collisions count as they begin).
    touching_wall: Vec<bool>,
    /// Each robot's distance to the wall this period, or a bound on it (empty without a wall).
    wall_distances: Vec<WallClearance>,
    /// Each robot's last exactly computed wall distance and where it was, length unit.
    wall_anchors: Vec<Option<(Vec2, f64)>>,
    /// Each robot's closest-point search on the wall, kept from one exact distance to the next
    /// ([`Wall::distance_from`]).
    wall_hints: Vec<NearestHint>,
    /// Per robot, whether its wheels saturated (last period, this period): onsets are events.
    saturated: Vec<(bool, bool)>,
    /// Pairs of robots in contact last period, sorted.
    robot_contacts: Vec<(usize, usize)>,
    /// Robots sorted along the wider axis for the pairwise sweeps, kept from period to period.
    sweep: Vec<SweepEntry>,
    /// Whether `sweep` holds the robots' present positions, sorted: set by the contacts'
    /// sweep at the end of a period, cleared when the robots move (poses change nowhere else),
    /// so that the ground truth of the next period sweeps without sorting or checking.
    sweep_current: bool,
    /// A lower bound on the distance between any two robots' centres as they are now (the true
    /// distance between their float positions), when known: the last exactly computed minimum
    /// less what the robots have moved since ([`pair_floor_after`]). While it clears the run's
    /// minimum so far and the contact reach, neither sweep can find anything.
    pair_floor: Option<f64>,
    /// Scratch for the contacts found this period.
    sweep_contacts: Vec<(usize, usize)>,
    /// How many of the scenario's faults (sorted by time) have been announced.
    faults_announced: usize,
    /// Scratch for [`LeaderDebug`]: sensor returns and path points, world frame.
    debug_hits: Vec<(usize, Vec2)>,
    debug_path: Vec<Vec2>,
    step: u64,
    metrics: MetricsAccumulator,
    /// The coverage raster (crate::coverage), swept by every robot's move.
    coverage: Option<Coverage>,
    /// The coverage mission (crate::mission), when the scenario has one.
    mission: Option<Box<Mission>>,
}

impl Simulation {
    /// Sets up the world and the robots of a validated scenario.
    pub fn new(scenario: Scenario) -> Result<Self, SimError> {
        let wall = scenario.wall.as_ref().map(Wall::new).transpose()?;
        let margin = wall.as_ref().map_or(0.0, ray_margin);
        let formation = Formation::new(scenario, wall.as_ref(), margin, 0);
        Ok(Simulation { wall, formation })
    }

    /// The scenario being run.
    pub fn scenario(&self) -> &Scenario {
        &self.formation.scenario
    }

    /// The wall, if any.
    pub fn wall(&self) -> Option<&Wall> {
        self.wall.as_ref()
    }

    /// Robots' present state (leader first).
    pub fn robots(&self) -> &[RobotRow] {
        &self.formation.rows
    }

    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.formation.time()
    }

    /// True when the scenario's duration has been simulated.
    pub fn is_done(&self) -> bool {
        self.formation.is_done()
    }

    /// The leader's servo mode (servo leaders only).
    pub fn servo_mode(&self) -> Option<ServoMode> {
        self.formation.servo_mode()
    }

    /// Runs one control period, showing it to `observer`.
    pub fn step(&mut self, observer: &mut dyn Observer) -> Result<(), SimError> {
        let wall = self.wall.as_ref();
        self.formation.sense_and_control(wall, Neighbours::Own, observer)?;
        self.formation.show(observer)?;
        self.formation.advance(wall, observer)
    }

    /// Runs to the end of the scenario and returns its metrics.
    pub fn run(mut self, observer: &mut dyn Observer) -> Result<Metrics, SimError> {
        while !self.is_done() {
            self.step(observer)?;
        }
        Ok(self.metrics())
    }

    /// Metrics so far.
    pub fn metrics(&self) -> Metrics {
        self.formation.metrics()
    }

    /// The coverage raster, when coverage is measured.
    pub fn coverage(&self) -> Option<&Coverage> {
        self.formation.coverage.as_ref()
    }
}

/// How far inside a ring's reach a lower bound on the wall distance must stay for the ring to
/// skip its wall casts ([`Formation::measure_rings`]), length unit: the rounding of a computed
/// distance ([`WALL_BOUND_SLACK`]), the distance's and the casts' sampling error (sines: within
/// 3 × [`Wall::tolerance`] together) and the casts' on-wall snap
/// ([`crate::wall::ON_WALL_RELATIVE`] × the wall's largest coordinate, taken here from its
/// outline with a factor 4 to spare).
pub(crate) fn ray_margin(wall: &Wall) -> f64 {
    let scale = wall.outline().iter().fold(0.0_f64, |m, p| m.max(p.x.abs()).max(p.y.abs()));
    WALL_BOUND_SLACK + 3.0 * wall.tolerance() + 4.0 * crate::wall::ON_WALL_RELATIVE * scale
}

impl Formation {
    /// Sets up the robots of a validated scenario as robots `offset + 1 …` of a world whose wall
    /// is `wall` (the scenario's, built) and whose [`ray_margin`] is `ray_margin`.
    pub(crate) fn new(scenario: Scenario, wall: Option<&Wall>, ray_margin: f64, offset: usize) -> Formation {
        let f = &scenario.formation;
        let leader_start = scenario.leader.start;
        let leader = match &scenario.leader.mode {
            LeaderMode::Servo(s) => {
                // The odometry frame is where the leader starts; its estimate starts exact.
                let odometry = Odometry::new(leader_start, scenario.sensing.odometry)
                    .with_integration(scenario.integration);
                LeaderController::Servo {
                    servo: Box::new(WallServo::new(s.params, odometry.pose())),
                    odometry: Box::new((odometry, stream(scenario.seed, offset + 1, Device::Odometry))),
                }
            }
            LeaderMode::Scripted(cmds) => LeaderController::Scripted(ScriptedLeader::new(
                cmds.iter().map(|c| ScriptEntry { t: c.t, v: c.v, omega: c.omega }).collect(),
            )),
        };
        // Followers start at their equilibrium poses (L to the side of the predecessor's
        // equilibrium pose, same heading) plus their offsets, in that predecessor's body frame.
        let sigma = f.side.sign();
        let mut rows = Vec::with_capacity(f.followers + 1);
        rows.push(RobotRow { pose: leader_start, command: Command::STOP });
        let mut nominal = leader_start;
        for k in 0..f.followers {
            let off = f.initial_offsets.get(k).copied().unwrap_or_default();
            let pose = nominal.compose(Pose::new(off.x, -sigma * f.spacing + off.y, off.phi));
            nominal = nominal.compose(Pose::new(0.0, -sigma * f.spacing, 0.0));
            rows.push(RobotRow { pose, command: Command::STOP });
        }
        let edge_start = rows.last().map_or(leader_start, |r| r.pose);
        let law = FollowerLaw { spacing: f.spacing, side: f.side, gains: f.gains };
        let has_wall_error = wall.is_some() && matches!(leader, LeaderController::Servo { .. });
        let metrics = MetricsAccumulator::new(
            scenario.metrics.settle_time,
            scenario.metrics.tolerance,
            f.followers,
            has_wall_error,
        );
        let drive = scenario.actuators.as_ref().map(|a| DiffDrive {
            wheel_base: a.wheel_base,
            max_wheel_speed: a.max_wheel_speed,
            max_wheel_accel: a.max_wheel_accel,
            saturation: a.saturation,
        });
        let sensing = &scenario.sensing;
        let seed = scenario.seed;
        let links = (2..=f.followers + 1)
            .map(|i| FollowerLink {
                to_predecessor: RelativeDevice::new(sensing.relative),
                to_follower: RelativeDevice::new(sensing.relative),
                link: Link::new(sensing.link),
                to_predecessor_rng: stream(seed, offset + i, Device::RelativeToPredecessor),
                to_follower_rng: stream(seed, offset + i - 1, Device::RelativeToFollower),
                link_rng: stream(seed, offset + i - 1, Device::LinkToFollower),
            })
            .collect();
        let ring_mode = sensing.relative.mode == RelativeMode::Ring;
        let rings: Vec<Option<RangeRing>> = (1..=f.followers + 1)
            .map(|i| {
                let wanted =
                    if i == 1 { matches!(leader, LeaderController::Servo { .. }) } else { ring_mode };
                wanted.then(|| RangeRing::new(&sensing.range, seed, offset + i))
            })
            .collect();
        let any_ring = rings.iter().any(Option::is_some);
        let rings_see_robots = rings.iter().flatten().any(RangeRing::detects_robots);
        let (relative, link) = (&sensing.relative, &sensing.link);
        let ideal_followers = scenario.faults.is_empty()
            && drive.is_none()
            && relative.mode == RelativeMode::RangeBearing
            && relative.range_noise == 0.0
            && relative.bearing_noise == 0.0
            && relative.update_period == 0.0
            && relative.max_range == f64::INFINITY
            && 0.5 * relative.fov >= PI
            && link.latency == 0
            && link.loss <= 0.0
            && rows.iter().all(|r| r.pose.is_finite());
        let radii: Vec<f64> = std::iter::once(scenario.leader.radius)
            .chain(std::iter::repeat_n(f.radius, f.followers))
            .collect();
        Formation {
            offset,
            leader,
            laws: vec![law; f.followers],
            links,
            rings,
            any_ring,
            rings_see_robots,
            ideal_followers,
            bodies: Vec::with_capacity(f.followers + 1),
            ring_scratch: RingScratch::default(),
            ray_anchors: vec![None; f.followers + 1],
            ray_margin,
            drive,
            errors: vec![ErrorRow::default(); rows.len()],
            rows,
            returns: Vec::with_capacity(3),
            return_mounts: Vec::with_capacity(3),
            max_contact_reach: 2.0 * radii.iter().copied().fold(0.0, f64::max),
            radii,
            touching_wall: vec![false; f.followers + 1],
            wall_distances: Vec::with_capacity(f.followers + 1),
            wall_anchors: vec![None; f.followers + 1],
            wall_hints: vec![NearestHint::default(); f.followers + 1],
            saturated: vec![(false, false); f.followers + 1],
            robot_contacts: Vec::new(),
            sweep: Vec::with_capacity(f.followers + 1),
            sweep_current: false,
            pair_floor: None,
            sweep_contacts: Vec::new(),
            faults_announced: 0,
            debug_hits: Vec::new(),
            debug_path: Vec::new(),
            step: 0,
            metrics,
            coverage: scenario.coverage.clone().map(|c| Coverage::new(c, f.followers + 1)),
            mission: match (&scenario.mission, &scenario.leader.mode) {
                (Some(m), LeaderMode::Servo(s)) => {
                    Some(Box::new(Mission::new(&scenario, *m, s.params, edge_start)))
                }
                _ => None,
            },
            scenario,
        }
    }

    /// The scenario being run.
    pub(crate) fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Robots' present state (leader first).
    pub(crate) fn rows(&self) -> &[RobotRow] {
        &self.rows
    }

    /// Robots' ground-truth errors of the period last sensed.
    pub(crate) fn errors(&self) -> &[ErrorRow] {
        &self.errors
    }

    /// Body radius of each robot, length unit.
    pub(crate) fn radii(&self) -> &[f64] {
        &self.radii
    }

    /// Simulated time, seconds.
    pub(crate) fn time(&self) -> f64 {
        self.step as f64 * self.scenario.dt
    }

    /// True when the scenario's duration has been simulated.
    pub(crate) fn is_done(&self) -> bool {
        self.step >= self.scenario.steps
    }

    /// The largest reach of a range ring of this formation that sees bodies (0 if none does),
    /// length unit: how near another robot must be for its rays to matter.
    pub(crate) fn body_reach(&self) -> f64 {
        self.rings.iter().flatten().filter(|r| r.detects_robots()).map(RangeRing::reach).fold(0.0, f64::max)
    }

    /// The leader's servo mode (servo leaders only).
    pub(crate) fn servo_mode(&self) -> Option<ServoMode> {
        match &self.leader {
            LeaderController::Servo { servo, .. } => Some(servo.mode()),
            LeaderController::Scripted(_) => None,
        }
    }

    /// Whether robot `robot` (1-based) has a fault of `kind` at time `t`.
    fn faulty(&self, robot: usize, kind: FaultKind, t: f64) -> bool {
        faulty(&self.scenario.faults, robot, kind, t)
    }

    /// The first phase of a control period: faults, sensing (the rings see `wall` and the
    /// bodies of `neighbours` as they are at the start of the period), the leader's and the
    /// followers' commands through their limits, and the ground truth. Reads nothing of the
    /// world but `wall` and `neighbours`; events go to `observer`.
    pub(crate) fn sense_and_control(
        &mut self,
        wall: Option<&Wall>,
        neighbours: Neighbours<'_>,
        observer: &mut dyn Observer,
    ) -> Result<(), SimError> {
        let t = self.time();
        let offset = self.offset;
        while let Some(f) = self.scenario.faults.get(self.faults_announced).copied().filter(|f| f.t <= t) {
            observer.on_event(t, offset + f.robot, f.kind.name())?;
            self.faults_announced += 1;
        }

        if self.any_ring {
            self.measure_rings(wall, neighbours);
        }

        // Leader.
        let leader_blind = self.faulty(1, FaultKind::Sensor, t);
        let (command, frame_switch, event) = match &mut self.leader {
            LeaderController::Servo { servo, odometry, .. } => 'leader: {
                // A coverage mission decides what the leader servoes (or drives) this period.
                let estimate = odometry.0.pose();
                let plan = match self.mission.as_deref_mut() {
                    Some(m) => {
                        let plan = m.plan(estimate);
                        if let Some(params) = m.take_restart() {
                            **servo = WallServo::new(params, estimate);
                        }
                        plan
                    }
                    None => Plan::ServoReal,
                };
                if let Plan::Drive(command) = plan {
                    break 'leader (command, None, None);
                }
                if let (Plan::ServoVirtual, Some(ring), Some(m)) =
                    (plan, self.rings[0].as_mut(), self.mission.as_deref())
                {
                    // The virtual wall is a map: rays from the leader's own pose estimate,
                    // through its own sensor model, see it and nothing else.
                    let world = RayWorld { wall: m.virtual_wall(), bodies: &[], skip: None };
                    ring.measure(&world, estimate);
                }
                let sign = servo.params().wall_sign();
                self.returns.clear();
                self.return_mounts.clear();
                if let Some(ring) = self.rings[0].as_ref().filter(|_| !leader_blind) {
                    for (k, r) in ring.readings().iter().enumerate() {
                        if let Some(r) = r.filter(|r| faces_wall(sign, r.mount_angle)) {
                            self.returns.push(r);
                            self.return_mounts.push(k);
                        }
                    }
                }
                // The leader knows its pose only from odometry (in the frame where it started).
                let out = servo.step(ServoInput { odometry: odometry.0.pose(), returns: &self.returns });
                self.metrics.lost_contact_events += u64::from(out.event == Some(ServoEvent::Lost));
                if let Some(m) = self.mission.as_deref_mut() {
                    match out.event {
                        Some(ServoEvent::Lost) => m.servo_lost(),
                        Some(ServoEvent::Stalled) => m.servo_stalled(),
                        _ => {}
                    }
                }
                self.metrics.fold_rejections += u64::from(out.fold_rejected);
                (out.command, out.frame_switch, out.event)
            }
            LeaderController::Scripted(script) => (script.command(t), None, None),
        };
        if let Some(e) = event {
            observer.on_event(t, offset + 1, e.name())?;
        }
        for e in self.mission.as_deref_mut().map(Mission::take_events).unwrap_or_default() {
            observer.on_event(t, offset + 1, e.name)?;
            if let Some(c) = &mut self.coverage {
                c.snapshot(&e.ended, t);
            }
        }
        self.rows[0].command = self.apply_limits(0, command);
        if self.faulty(1, FaultKind::Stop, t) {
            self.rows[0].command = Command::STOP;
        }
        if let Some(origin) = frame_switch {
            self.metrics.frame_switches += 1;
            observer.on_leader_frame_switch(t, offset + 1, origin)?;
        }

        self.follow(t);

        // Only wheel limits saturate (`apply_limits`): without them every flag stays false.
        if self.drive.is_some() {
            for (i, s) in self.saturated.iter_mut().enumerate() {
                if s.1 && !s.0 {
                    observer.on_event(t, offset + i + 1, "saturation")?;
                }
                *s = (s.1, false);
            }
        }
        self.ground_truth(wall, t);
        Ok(())
    }

    /// The followers' sensing, messages and commands of period `t`, in chain order, with their
    /// ground truth: by [`ideal_command`] where the links are ideal (`ideal_followers`), else
    /// through the devices and the links ([`FollowerSensing::command`]).
    fn follow(&mut self, t: f64) {
        let ideal = self.ideal_followers;
        // The loop borrows the formation's parts apart: follower `k + 1` (0-based row) with its
        // law and link; its predecessor's row is the one before, whose command was applied just
        // before.
        let Formation {
            scenario, rows, laws, links, radii, rings, errors, metrics, drive, saturated, ..
        } = self;
        let n = laws.len().min(links.len());
        let (rows, errors, saturated) = (&mut rows[..=n], &mut errors[..=n], &mut saturated[..=n]);
        let mut sensing = FollowerSensing {
            faults: &scenario.faults,
            radii: &radii[..=n],
            rings: &rings[..=n],
            drive: drive.as_ref(),
            metrics,
            t,
            dt: scenario.dt,
        };
        for (k, (law, l)) in laws.iter().zip(links.iter_mut()).enumerate() {
            let (pred, me) = (rows[k], rows[k + 1]);
            // The one call of `LinkTruth::new` for both ways: with one in each, LLVM kept it out
            // of line (its poses through the stack: +23 instructions a follower in W3).
            let truth = LinkTruth::new(pred.pose, me.pose);
            let e = if ideal {
                let (command, e) = ideal_command(law, &truth, pred.command);
                rows[k + 1].command = command;
                e
            } else {
                rows[k + 1].command = sensing.command(k, law, l, (pred, me), truth, &mut saturated[k + 1].1);
                FormationErrors::new(law.spacing, law.side, truth.to_predecessor, truth.alpha)
            };
            // The ground truth of this follower: its errors from the link's true geometry (each
            // follower's go to its own accumulator, so their order among the metrics' updates
            // does not matter).
            sensing.metrics.add_follower(k, t, e.d_err, e.beta_err, e.gamma);
            errors[k + 1] = ErrorRow::of_follower(e);
        }
    }

    /// The rings of this period: each sees `wall` (unless it is surely out of reach) and, if it
    /// detects robots, the bodies of `neighbours` but its own.
    // Not inlined: in `sense_and_control` its crowd branch cost the formations alone (W1, W3)
    // a few instructions a period in register moves (W3 +0.6 % inlined, +0.3 % not).
    #[inline(never)]
    fn measure_rings(&mut self, wall: Option<&Wall>, neighbours: Neighbours<'_>) {
        if let (Neighbours::Own, true) = (neighbours, self.rings_see_robots) {
            self.bodies.clear();
            self.bodies
                .extend(self.rows.iter().zip(&self.radii).map(|(r, &radius)| (r.pose.position(), radius)));
        }
        for (i, ring) in self.rings.iter_mut().enumerate() {
            let Some(ring) = ring else { continue };
            let pose = self.rows[i].pose;
            let reach = ring.reach();
            let wall = wall.filter(|w| {
                !wall_out_of_reach(&mut self.ray_anchors[i], w, pose.position(), reach, self.ray_margin)
            });
            let world = match neighbours {
                // Without a ring that sees robots the bodies are not listed: no ray would read them.
                Neighbours::Own if !self.rings_see_robots => RayWorld { wall, bodies: &[], skip: None },
                Neighbours::Own => RayWorld { wall, bodies: &self.bodies, skip: Some(i) },
                Neighbours::Crowd { bodies, grid, near } => {
                    // Every body a ray could hit within its range (and no other): the nearest hit
                    // is the same as among all of them. The robot's list, when there is one,
                    // holds every body the grid's query visits: the same bodies. The ring takes
                    // them as the grid lists them, and is measured here.
                    let me = self.offset + i;
                    ring.measure_listed(&mut self.ring_scratch, wall, pose, |listed| {
                        let keep = |j: usize| {
                            if let Some(&(c, r)) = bodies.get(j).filter(|_| j != me) {
                                listed.push(c, r);
                            }
                        };
                        match near.and_then(|n| n.of(i)) {
                            Some(list) => {
                                grid.for_each_listed_near(bodies, list, pose.position(), reach, keep)
                            }
                            None => grid.for_each_near(bodies, pose.position(), reach, keep),
                        }
                    });
                    continue;
                }
            };
            ring.measure(&world, pose);
        }
    }

    /// The second phase: shows the period to `observer` (the robots as they start it, their
    /// commands and errors; the leader's belief if asked for).
    pub(crate) fn show(&mut self, observer: &mut dyn Observer) -> Result<(), SimError> {
        if !observer.wants_step(self.step) {
            return Ok(());
        }
        let t = self.time();
        let virtual_vehicle = if observer.wants_leader_debug(self.step) { self.leader_debug() } else { None };
        let leader = match &self.leader {
            LeaderController::Servo { .. } if observer.wants_leader_debug(self.step) => {
                Some(LeaderDebug { hits: &self.debug_hits, virtual_vehicle, path: &self.debug_path })
            }
            _ => None,
        };
        observer.on_step(&StepView {
            step: self.step,
            t,
            robots: &self.rows,
            errors: &self.errors,
            leader,
        })?;
        Ok(())
    }

    /// The last phase: every robot moves along its arc (stopped by the wall), then contacts
    /// between this formation's robots; the period ends.
    pub(crate) fn advance(
        &mut self,
        wall: Option<&Wall>,
        observer: &mut dyn Observer,
    ) -> Result<(), SimError> {
        let dt = self.scenario.dt;
        let t = self.time();
        let offset = self.offset;
        self.sweep_current = false;
        // Taken now, so that a move cut short by an error leaves no bound behind.
        let pair_floor = self.pair_floor.take();
        // The box of the computed displacements, for `pair_floor_after`.
        let mut moves = MoveBox::new();
        // The loop borrows the formation's parts apart, so that its slices are bounds-checked
        // once and their lengths are not reloaded after every store.
        let Formation {
            scenario, rows, radii, wall_distances, touching_wall, metrics, leader, coverage, ..
        } = self;
        let integration = scenario.integration;
        let n = rows.len();
        let (radii, touching_wall) = (&radii[..n], &mut touching_wall[..n]);
        for (i, row) in rows.iter_mut().enumerate() {
            let from = *row;
            let mut next = integration.step(from.pose, from.command.v, from.command.omega, dt);
            // The command and the pose it leads to checked by one test of the pose (the step
            // is a pure function, so taking it first changes nothing; which one went bad, only
            // then). A command or pose that is not finite leads to a pose that is not: `φ + ω·dt`
            // is ±∞ or NaN for such an `ω` or `φ` (and `wrap_angle` returns it as it is), and
            // for a finite `ω` and `φ` the chord's factor `sinc` and its direction are finite,
            // so `x + v·dt·sinc·cos(…)` is ±∞ or NaN for such a `v` or `x` (`∞·0` is NaN), and
            // so is `y`; Euler's step likewise, with `cos φ` and `sin φ`
            // (`non_finite_commands_give_non_finite_poses` checks every case).
            if !all_finite([next.x, next.y, next.phi]) {
                let quantity = if from.command.is_finite() { "pose" } else { "command" };
                return Err(SimError::NonFinite { robot: offset + i + 1, quantity, t });
            }
            let stepped = next;
            let blocked = wall.is_some_and(|w| blocks(w, from.pose, next, radii[i], wall_distances[i]));
            if blocked {
                // The wall stops the body; the wheels can still turn it on the spot.
                next = Pose::new(from.pose.x, from.pose.y, next.phi);
            }
            if blocked && !touching_wall[i] {
                metrics.wall_collisions += 1;
                observer.on_event(t, offset + i + 1, "wall_collision")?;
            }
            touching_wall[i] = blocked;
            if i == 0 {
                metrics.path_length += (next.position() - from.pose.position()).norm();
                if let LeaderController::Servo { odometry, .. } = leader {
                    let (odo, rng) = &mut **odometry;
                    // The encoders measure the wheels' motion: blocked by a wall, they slip.
                    let world_step = (integration, from.pose, stepped);
                    odo.update_after(from.command, dt, rng, world_step);
                }
            }
            if let Some(c) = coverage {
                c.sweep(i, from.pose, next);
            }
            moves.add(next.position() - from.pose.position());
            row.pose = next;
        }
        self.pair_floor = pair_floor.map(|floor| pair_floor_after(floor, &moves));
        if let Some(c) = &mut self.coverage {
            c.end_period(t + dt);
        }
        if let (Some(m), Some(edge)) = (self.mission.as_deref_mut(), self.rows.last()) {
            m.after_move(edge.command, dt);
        }
        self.robot_contacts(t, observer)?;
        self.step += 1;
        Ok(())
    }

    /// Counts robot–robot contacts (discs overlapping) as they begin; bodies are not pushed apart.
    fn robot_contacts(&mut self, t: f64, observer: &mut dyn Observer) -> Result<(), SimError> {
        let max_reach = self.max_contact_reach;
        let now = &mut self.sweep_contacts;
        now.clear();
        // Robots surely farther apart than any two radii: no contacts, and nothing to sweep.
        let apart = self.pair_floor.is_some_and(|floor| surely_farther(floor, max_reach));
        let sweep: &[SweepEntry] = if apart {
            &[]
        } else {
            self.sweep_current = true;
            sort_along_wider_axis(&mut self.sweep, &self.rows)
        };
        for (k, a) in sweep.iter().enumerate() {
            for b in &sweep[k + 1..] {
                if b.key - a.key > max_reach {
                    break;
                }
                let (i, j, p, q) = (a.robot, b.robot, a.position, b.position);
                let reach = self.radii[i] + self.radii[j];
                if !clearly_farther(p - q, reach) && (p - q).norm() < reach {
                    now.push((i.min(j), i.max(j)));
                }
            }
        }
        now.sort_unstable();
        for &(i, j) in now.iter() {
            if self.robot_contacts.binary_search(&(i, j)).is_err() {
                self.metrics.robot_collisions += 1;
                observer.on_event(
                    t,
                    self.offset + i + 1,
                    &format!("robot_collision:{}", self.offset + j + 1),
                )?;
            }
        }
        core::mem::swap(&mut self.robot_contacts, &mut self.sweep_contacts);
        Ok(())
    }

    /// Fills `debug_hits` and `debug_path` with the leader's belief placed at its true pose, and
    /// returns its virtual vehicle there.
    fn leader_debug(&mut self) -> Option<Vec2> {
        self.debug_hits.clear();
        self.debug_path.clear();
        let LeaderController::Servo { servo, odometry } = &self.leader else { return None };
        let truth = self.rows[0].pose;
        for (&k, r) in self.return_mounts.iter().zip(&self.returns) {
            self.debug_hits.push((k, truth.transform_point(Vec2::from_angle(r.mount_angle) * r.range)));
        }
        // Frame coordinates → the leader's body (its believed pose in the frame) → the world.
        let believed = servo.frame_origin().relative(odometry.0.pose());
        let to_world = |p: Vec2| truth.transform_point(believed.inverse_transform_point(p));
        if let Some(path) = servo.path() {
            let (lo, hi) = servo
                .wall_points()
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.x), hi.max(p.x)));
            if lo < hi {
                for k in 0..DEBUG_PATH_POINTS {
                    let s = lo + (hi - lo) * k as f64 / (DEBUG_PATH_POINTS - 1) as f64;
                    if let Ok(point) = path.eval(s) {
                        self.debug_path.push(to_world(point.position));
                    }
                }
            }
        }
        servo.virtual_vehicle().map(to_world)
    }

    /// Robot `i`'s command through its wheels; `rows[i].command` still holds last period's.
    fn apply_limits(&mut self, i: usize, command: Command) -> Command {
        let previous = self.rows[i].command;
        limited(
            self.drive.as_ref(),
            previous,
            command,
            self.scenario.dt,
            &mut self.metrics,
            &mut self.saturated[i].1,
        )
    }

    /// The rest of the ground truth of this period (before the move): the leader's wall error and
    /// the distances, into `self.errors` and the metrics (the followers' errors are found in
    /// their loop).
    fn ground_truth(&mut self, wall: Option<&Wall>, t: f64) {
        self.wall_clearances(wall);
        let wall_err = match (&self.leader, self.wall_distances.first()) {
            (LeaderController::Servo { servo, .. }, Some(d)) => {
                Some(d.distance - servo.params().wall_distance)
            }
            _ => None,
        };
        self.errors[0] = ErrorRow { wall_err, ..ErrorRow::default() };
        if let Some(e) = wall_err {
            self.metrics.add_wall_error(t, e);
        }
        // Only a distance below the run's minimum so far can change the metrics: where every
        // pair is surely farther apart, the minimum stays what it is.
        let unchanged = self
            .pair_floor
            .zip(self.metrics.min_robot_distance())
            .is_some_and(|(floor, least)| surely_farther(floor, least));
        if self.rows.len() >= 2 && !unchanged {
            let sweep = if self.sweep_current {
                &self.sweep
            } else {
                sort_along_wider_axis(&mut self.sweep, &self.rows)
            };
            let least = min_pairwise_distance(sweep);
            self.pair_floor = Some(least * (1.0 - DISTANCE_SLACK));
            self.metrics.add_robot_distance(least);
        }
    }

    /// Each robot's distance to the wall this period into `wall_distances` and the metrics'
    /// minimum: the collision check of the move uses it too.
    ///
    /// Closest points on an ellipse are the loop's dearest query, and only two things need the
    /// exact value: the servoing leader's wall error, and a distance that could lower the
    /// minimum so far. The distance to a set is 1-Lipschitz, so from a robot's last exact
    /// distance `d₀` at `p₀` it is at least `d₀ − |p − p₀|` now; where that bound is no lower
    /// than the minimum so far, the exact value could not change the metrics, and the bound is
    /// kept instead (the collision check computes the exact value when the bound is too low for
    /// it). The metrics are the same bit for bit as with every distance exact; `WALL_BOUND_SLACK`
    /// covers the rounding of the computed distances.
    fn wall_clearances(&mut self, wall: Option<&Wall>) {
        self.wall_distances.clear();
        let Some(wall) = wall else { return };
        let servo_leader = matches!(self.leader, LeaderController::Servo { .. });
        for (i, row) in self.rows.iter().enumerate() {
            let p = row.pose.position();
            // The servoing leader's distance is always exact: its bound would go unused.
            let bound = if i == 0 && servo_leader {
                None
            } else {
                self.wall_anchors[i].map(|(at, d)| d - Self::moved_at_most(p - at) - WALL_BOUND_SLACK)
            };
            let floor = self.metrics.min_wall_distance();
            let bound_suffices = bound.zip(floor).is_some_and(|(bound, floor)| bound >= floor);
            let clearance = match bound {
                Some(bound) if bound_suffices => WallClearance { distance: bound, exact: false },
                _ => {
                    let hint = &mut self.wall_hints[i];
                    // A ring's wall segments, kept near the robot, usually answer it.
                    let d = match self.rings.get(i).and_then(Option::as_ref) {
                        Some(ring) => wall.distance_near(p, ring.near_scratch(), hint),
                        None => wall.distance_from(p, hint),
                    };
                    self.wall_anchors[i] = Some((p, d));
                    self.metrics.add_wall_distance(d);
                    WallClearance { distance: d, exact: true }
                }
            };
            self.wall_distances.push(clearance);
        }
    }

    /// An upper bound on `|v|` (length unit) for the bound of [`Formation::wall_clearances`],
    /// without `hypot`: `√(v·v)` is within a few ulps of `|v|` (its three roundings are
    /// relative, at most 2⁻⁵³ each), enlarged by 2⁻⁵⁰ of itself to cover them. Where a square
    /// underflows the root may fall short of `|v|` by at most 2⁻⁵¹¹ (below 10⁻¹⁵³), which
    /// [`WALL_BOUND_SLACK`] covers; where one overflows it is ∞, and the bound −∞ asks for the
    /// exact distance. Any lower bound on the distance keeps the metrics exact (they only
    /// compare it with the minimum), and so does the collision check (`blocks`).
    fn moved_at_most(v: Vec2) -> f64 {
        // 1 + 2⁻⁵⁰ (`f64::EPSILON` is 2⁻⁵²; 1 + 2⁻⁵⁴ would round to 1 and enlarge nothing).
        libm::sqrt(v.dot(v)) * (1.0 + 4.0 * f64::EPSILON)
    }

    /// Metrics so far.
    pub(crate) fn metrics(&self) -> Metrics {
        let mut m = self.metrics.finish(&self.scenario.name, self.scenario.seed, self.scenario.dt, self.step);
        m.coverage = self.coverage.as_ref().map(|c| {
            let f = &self.scenario.formation;
            let ideal = f.followers as f64 * f.spacing + c.spec().tool_width;
            c.finish(self.time(), m.leader.path_length, ideal)
        });
        m
    }
}

/// True when every one of `values` is finite, by one comparison: `x − x` is exactly 0 for a
/// finite `x` and NaN for an infinite or NaN one, and a sum of zeros is 0 while a NaN stays NaN.
#[expect(clippy::eq_op, reason = "x − x is the test: 0 for a finite x, NaN otherwise")]
fn all_finite<const N: usize>(values: [f64; N]) -> bool {
    values.iter().fold(0.0, |sum, &x| sum + (x - x)) == 0.0
}

/// Whether robot `robot` (1-based) has a fault of `kind` at time `t`, among `faults`.
fn faulty(faults: &[Fault], robot: usize, kind: FaultKind, t: f64) -> bool {
    faults.iter().any(|f| f.robot == robot && f.kind == kind && f.t <= t)
}

/// `command` through the wheels `drive` (none: as it is), from last period's `previous`;
/// a saturation is counted in `metrics` and flagged in `saturated` (this period's flag).
fn limited(
    drive: Option<&DiffDrive>,
    previous: Command,
    command: Command,
    dt: f64,
    metrics: &mut MetricsAccumulator,
    saturated: &mut bool,
) -> Command {
    match drive {
        Some(d) => {
            let (c, now) = d.limit(previous, command, dt);
            metrics.saturation_events += u64::from(now);
            *saturated = now;
            c
        }
        None => command,
    }
}

/// What a follower's sensing reads besides its own link, and the metrics it counts in, for
/// [`FollowerSensing::command`].
struct FollowerSensing<'a> {
    faults: &'a [Fault],
    /// Every robot's body radius, length unit.
    radii: &'a [f64],
    /// Every robot's range ring, if it has one.
    rings: &'a [Option<RangeRing>],
    drive: Option<&'a DiffDrive>,
    metrics: &'a mut MetricsAccumulator,
    /// The period's time and length, seconds.
    t: f64,
    dt: f64,
}

impl FollowerSensing<'_> {
    /// The command of follower `k` (0-based; robot `k + 2`) with `law` and `link`, the rows
    /// `(predecessor, follower)` as the period starts and `truth` their link's geometry: the
    /// predecessor's bearing of it and its message through the link, the follower's own
    /// measurement, the law, the faults and the wheel limits (a saturation flagged in
    /// `saturated`).
    #[inline]
    fn command(
        &mut self,
        k: usize,
        law: &FollowerLaw,
        link: &mut FollowerLink,
        (pred, me): (RobotRow, RobotRow),
        truth: LinkTruth,
        saturated: &mut bool,
    ) -> Command {
        let (t, dt, l) = (self.t, self.dt, link);
        let sigma = law.side.sign();
        let (link_silent, blind, stopped) = (
            faulty(self.faults, k + 1, FaultKind::Link, t),
            faulty(self.faults, k + 2, FaultKind::Sensor, t),
            faulty(self.faults, k + 2, FaultKind::Stop, t),
        );
        // R_{i−1} measures the bearing of R_i (expected at −σπ/2) and sends α with its applied
        // command of this period.
        let target = RelativeTarget {
            position: me.pose.position(),
            radius: self.radii[k + 1],
            expected_bearing: -sigma * FRAC_PI_2,
        };
        let (dev, rng) = (&mut l.to_follower, &mut l.to_follower_rng);
        if let Some(seen) = dev
            .measure_truth(t, truth.to_follower, &target, self.rings[k].as_ref(), rng)
            .filter(|_| !link_silent)
        {
            let message = PredecessorMessage {
                v: pred.command.v,
                omega: pred.command.omega,
                alpha: alpha_from_bearing(seen.bearing),
            };
            l.link.send(message, &mut l.link_rng);
        }
        // A held message older than STALE_MESSAGE describes a predecessor that may have stopped
        // long ago: following it would run away, so it counts as no message. (Age 0, a message
        // of this period, is fresh for any dt: 0 · dt = 0; without the conversion.)
        let fresh = |age: Option<u64>| age.is_some_and(|a| a == 0 || a as f64 * dt <= STALE_MESSAGE);
        let message = l.link.receive().filter(|_| fresh(l.link.age()));
        let target = RelativeTarget {
            position: pred.pose.position(),
            radius: self.radii[k],
            expected_bearing: sigma * FRAC_PI_2,
        };
        let (dev, rng) = (&mut l.to_predecessor, &mut l.to_predecessor_rng);
        let measurement = dev
            .measure_truth(t, truth.to_predecessor, &target, self.rings[k + 1].as_ref(), rng)
            .filter(|_| !blind);
        // Fallback without a measurement or a message: stop (bounded, and never runs away).
        let command = match (measurement, message) {
            (Some(m), Some(msg)) => law.command(m, msg),
            _ => Command::STOP,
        };
        if stopped {
            Command::STOP
        } else {
            limited(self.drive, me.command, command, dt, self.metrics, saturated)
        }
    }
}

/// [`FollowerSensing::command`] of a follower whose link is ideal (`ideal_followers`), from
/// its link's geometry `truth` and its predecessor's applied `command`, with its ground-truth
/// errors: the same command and errors, bit for bit, without the devices, the link and the
/// limits, which change nothing there:
///
/// - each relative device is noiseless and sampled every period, so it returns the truth
///   wherever it sees the target ([`RelativeDevice::measure_truth`]); and it always does: its
///   range is unlimited (`range > ∞` is false, NaN included), and the bearing is
///   `wrap_angle(θ − φ)` with `θ` an `atan2` (within [−π, π], or NaN) and `φ` finite (the poses
///   are checked at the start and every pose a move stores has passed [`all_finite`]), so it is
///   within (−π, π] or NaN, never beyond the half field of view `fov/2 ≥ π`;
/// - the link has no latency and no loss: the message is received in the period it is sent, at
///   age 0 (fresh), and nothing else reads the link (so it is not kept up to date: a formation
///   is ideal or not for its whole run, and only [`FollowerSensing::command`] reads it);
/// - no faults (no silent link, blind sensor or stopped follower) and no wheel limits
///   (`limited` returns the command as it is).
///
/// The law's errors are the ground truth's but for `γ`: the same measurement (the truth), with
/// the `α` of the message rather than the true one.
#[inline]
fn ideal_command(law: &FollowerLaw, truth: &LinkTruth, predecessor: Command) -> (Command, FormationErrors) {
    let message = PredecessorMessage {
        v: predecessor.v,
        omega: predecessor.omega,
        alpha: alpha_from_bearing(truth.to_follower.bearing),
    };
    let seen = law.errors(truth.to_predecessor, message);
    let e = FormationErrors { gamma: relative_heading(truth.alpha, truth.to_predecessor.bearing), ..seen };
    (law.command_from(seen, message), e)
}

/// Slack on the Lipschitz bound of [`Formation::wall_clearances`], length unit: far above the
/// rounding of a computed wall distance, far below any distance the metrics report.
const WALL_BOUND_SLACK: f64 = 1e-9;

/// How far, as a share of a ring's reach, a robot moves before [`wall_out_of_reach`] computes
/// its exact wall distance again when the bound from the last one no longer clears the reach.
const RAY_ANCHOR_REFRESH: f64 = 0.05;

/// True when no ray of a ring reaching `reach` from the robot's centre `p` (its range plus its
/// mounts' offsets) can hit `wall`: when a lower bound on the wall distance exceeds
/// `reach + margin` ([`ray_margin`]). A hit at distance `t ≤` range from a mount is a wall
/// point within `reach` of `p`, so with such a bound every cast would return `None`: skipping
/// them changes no reading.
///
/// The bound is `d₀ − |p − p₀|` from the last exact distance `d₀`, computed at `p₀` (the
/// distance to a set is 1-Lipschitz), compared on squares without a root. Where it falls short,
/// the exact distance is computed again once the robot has moved [`RAY_ANCHOR_REFRESH`] of the
/// reach since the last one; robots that stay near the wall pay one comparison a period.
fn wall_out_of_reach(
    anchor: &mut Option<(Vec2, f64)>,
    wall: &Wall,
    p: Vec2,
    reach: f64,
    margin: f64,
) -> bool {
    let clear = reach + margin;
    if let Some((at, d)) = *anchor {
        let moved = p - at;
        let moved_sq = moved.dot(moved);
        // |p − p₀| < d₀ − clear, judged with a relative slack that covers the rounding of the
        // squares: then d₀ − |p − p₀| > clear for certain.
        let room = d - clear;
        if room > 0.0 && moved_sq < room * room * (1.0 - 1e-12) {
            return true;
        }
        let refresh = RAY_ANCHOR_REFRESH * reach;
        if moved_sq < refresh * refresh {
            return false;
        }
    }
    let d = wall.distance(p);
    *anchor = Some((p, d));
    d > clear
}

/// A robot's distance to the wall this period: exact, or a lower bound on it.
#[derive(Debug, Clone, Copy)]
struct WallClearance {
    /// Length unit.
    distance: f64,
    /// Whether `distance` is the exact one (else it is a lower bound).
    exact: bool,
}

/// True when moving a body of `radius` from `from` (whose wall distance, or a lower bound on
/// it, is `clearance`) to `to` would cross the wall or bring it closer to the wall than its radius (a body already that close may
/// still move away).
fn blocks(wall: &Wall, from: Pose, to: Pose, radius: f64, clearance: WallClearance) -> bool {
    let step = to.position() - from.position();
    // The test below on `reach = distance − length`, made first with `2(|Δx| + |Δy|)` for the
    // length: that is at least the computed length (`Vec2::norm` is within 2.3e-16 of
    // |Δ| ≤ |Δx| + |Δy|, relative, or an ulp for tiny parts, the sum loses at most half an
    // ulp, and doubling covers both, subnormal steps included), and subtraction rounds
    // monotonically, so where this test passes, the one with the length passes too (and a
    // zero length returns false as well). Most steps end here, without the root.
    let reach_below = clearance.distance - 2.0 * (step.x.abs() + step.y.abs());
    if reach_below >= radius && reach_below > 0.0 {
        return false;
    }
    let length = step.norm();
    if length == 0.0 {
        return false;
    }
    // The step cannot come closer than (distance − length) to the wall (triangle inequality),
    // so when that is positive and at least the radius it neither crosses nor touches it.
    let reach = clearance.distance - length;
    if reach >= radius && reach > 0.0 {
        return false;
    }
    if wall.cast_ray(from.position(), step.angle(), length).is_some() {
        return true;
    }
    let from_distance = if clearance.exact { clearance.distance } else { wall.distance(from.position()) };
    if from_distance - length >= radius {
        return false;
    }
    let d = wall.distance(to.position());
    d < radius && d < from_distance
}

/// One robot in a pairwise sweep: its centre and that centre's coordinate along the sweep.
#[derive(Debug, Clone, Copy)]
struct SweepEntry {
    /// x or y of `position`, whichever axis the robots spread wider on.
    key: f64,
    /// Robot index (0 is the leader).
    robot: usize,
    /// Its centre, world frame.
    position: Vec2,
}

/// The robots sorted along the axis on which they spread wider. A sweep along x alone degrades
/// to all pairs for a long chain abreast of a leader heading along x (every robot at the same
/// x). `sweep` keeps its order from the last call: robots move little in a period, so an
/// insertion pass sorts it ([`sort_kept_order`]). Whatever order ties end in, the sweeps'
/// results are the same.
///
/// When no robot has moved since the last call (the contacts at the end of a period and the
/// ground truth of the next see the same poses), `sweep` is returned as it is: the same
/// positions give the same axis and keys, and the kept order is already sorted by them, which
/// a stable sort leaves as it is.
fn sort_along_wider_axis<'a>(sweep: &'a mut Vec<SweepEntry>, rows: &[RobotRow]) -> &'a [SweepEntry] {
    if sweep.len() == rows.len()
        && sweep.iter().all(|e| rows.get(e.robot).is_some_and(|r| e.position.same_bits(r.pose.position())))
    {
        return sweep;
    }
    if sweep.len() != rows.len() {
        sweep.clear();
        sweep.extend((0..rows.len()).map(|robot| SweepEntry { key: 0.0, robot, position: Vec2::ZERO }));
    }
    let (mut lo, mut hi) =
        (Vec2::new(f64::INFINITY, f64::INFINITY), Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY));
    // Comparisons rather than `f64::min` and `max` (cheaper: one instruction each): the same
    // bounds but for the sign of a zero, which the differences below do not see (x − (±0)
    // differ only in a zero's sign, and the comparison ignores it); both skip a NaN.
    let pick = |keep: bool, new: f64, old: f64| if keep { new } else { old };
    for r in rows {
        let (x, y) = (r.pose.x, r.pose.y);
        (lo.x, lo.y, hi.x, hi.y) = (
            pick(x < lo.x, x, lo.x),
            pick(y < lo.y, y, lo.y),
            pick(x > hi.x, x, hi.x),
            pick(y > hi.y, y, hi.y),
        );
    }
    let along_y = hi.y - lo.y > hi.x - lo.x;
    for e in sweep.iter_mut() {
        e.position = rows[e.robot].pose.position();
        e.key = if along_y { e.position.y } else { e.position.x };
    }
    sort_kept_order(sweep);
    sweep
}

/// Sorts `sweep` by key ([`f64::total_cmp`]), stably: by insertion, which is linear on the
/// nearly sorted order kept from the last period; after `8n + 64` moves (a reshuffle, or the
/// first sort of a large formation) it hands the rest to std's stable sort. Both are stable
/// sorts under one total order, and an insertion step only swaps neighbours strictly out of
/// order (never equal keys), so the result is the one `sort_by` gives: the same bytes.
fn sort_kept_order(sweep: &mut [SweepEntry]) {
    // `total_cmp(a, b) == Greater`, deciding the usual case (keys that compare, and differ) by
    // one comparison: there the total order is the numeric one; equal keys (±0 among them) and
    // NaN are left to `total_cmp`.
    let greater = |a: f64, b: f64| {
        if a < b {
            false
        } else if a > b {
            true
        } else {
            a.total_cmp(&b) == core::cmp::Ordering::Greater
        }
    };
    let budget = 8 * sweep.len() + 64;
    let mut moves = 0;
    for i in 1..sweep.len() {
        let mut j = i;
        while j > 0 && greater(sweep[j - 1].key, sweep[j].key) {
            sweep.swap(j - 1, j);
            j -= 1;
            moves += 1;
            if moves > budget {
                sweep.sort_by(|a, b| a.key.total_cmp(&b.key));
                return;
            }
        }
    }
}

/// The smallest distance between two robots' centres ([`Vec2::norm`] of their difference),
/// exactly: a sweep along the wider axis (`sweep`, from [`sort_along_wider_axis`]) prunes the
/// pairs farther apart on it than the best so far (a pair `gap` apart on the axis is at least
/// `gap` apart, and the norm is at least its larger component, a float below the true length;
/// [`clearly_farther`] never rejects a pair closer than the best). O(n log n) for
/// spread-out formations; infinite for fewer than two robots.
fn min_pairwise_distance(sweep: &[SweepEntry]) -> f64 {
    let mut best = f64::INFINITY;
    for (k, a) in sweep.iter().enumerate() {
        for b in &sweep[k + 1..] {
            if b.key - a.key >= best {
                break;
            }
            let delta = b.position - a.position;
            if !clearly_farther(delta, best) {
                best = best.min(delta.norm());
            }
        }
    }
    best
}

/// Relative slack between a computed distance between two robots and the true distance between
/// their float positions, and on the other roundings of [`pair_floor_after`]: far above the
/// error of [`Vec2::norm`] (2.3e-16, relative; a faithful `hypot`'s ulp for tiny parts) of a
/// difference rounded once per component (half an ulp each), far below any distance the
/// metrics report.
const DISTANCE_SLACK: f64 = 1e-13;

/// True when every two robots whose true distance is at least `floor` ([`Formation`]'s
/// `pair_floor`) have a computed distance ([`Vec2::norm`] of their difference, in
/// [`min_pairwise_distance`] and in the contacts) greater than `distance`: neither sweep can
/// then find a pair at or below it.
fn surely_farther(floor: f64, distance: f64) -> bool {
    floor * (1.0 - 2.0 * DISTANCE_SLACK) > distance
}

/// The bound on the robots' distances after a move whose computed displacements span the box
/// `moves`, from the bound `floor` before it: two robots' distance changes by at most the
/// length of the difference of their moves (the triangle inequality), which is at most the sum
/// of their lengths and at most the box's diagonal. The box gives both: no displacement is
/// longer than its farthest corner from the origin (`longest`, taken twice), and no two differ
/// by more than its diagonal; a formation moving together, as most do, changes its distances
/// far less than it moves, and the diagonal shows it. The slack covers the rounding of this
/// difference, of the roots and squares, and of the box's sides: each computed displacement is
/// within `2⁻⁵³` of the exact one a component, so two exact ones differ by at most their
/// computed difference plus `2⁻⁵²·longest` a component, and a computed side `hi − lo` is within
/// `2⁻⁵³` of itself; `DISTANCE_SLACK` (10⁻¹³) of the diagonal and of the longest move covers
/// these many times over. Negative: no bound worth the name (every test against it fails).
fn pair_floor_after(floor: f64, moves: &MoveBox) -> f64 {
    let (lo, hi) = (moves.lo, moves.hi);
    let corner = Vec2::new((-lo.x).max(hi.x), (-lo.y).max(hi.y));
    let longest = corner.dot(corner).sqrt() * (1.0 + DISTANCE_SLACK);
    let spread = hi - lo;
    let diagonal = spread.dot(spread).sqrt() * (1.0 + DISTANCE_SLACK) + DISTANCE_SLACK * longest;
    (floor - diagonal.min(2.0 * longest)) - DISTANCE_SLACK * floor.abs()
}

/// The box of a period's computed displacements, for [`pair_floor_after`]. Empty (its
/// corners at ±∞ the wrong way round, which `pair_floor_after` takes as no bound) until
/// [`MoveBox::add`] takes one in.
#[derive(Debug, Clone, Copy)]
struct MoveBox {
    lo: Vec2,
    hi: Vec2,
}

impl MoveBox {
    /// The empty box.
    fn new() -> MoveBox {
        MoveBox {
            lo: Vec2::new(f64::INFINITY, f64::INFINITY),
            hi: Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        }
    }

    /// Takes in the displacement `d` (finite). (Comparisons rather than `f64::min` and `max`:
    /// cheaper, and there is no NaN to skip.)
    #[inline]
    fn add(&mut self, d: Vec2) {
        let pick = |keep: bool, new: f64, old: f64| if keep { new } else { old };
        (self.lo.x, self.lo.y, self.hi.x, self.hi.y) = (
            pick(d.x < self.lo.x, d.x, self.lo.x),
            pick(d.y < self.lo.y, d.y, self.lo.y),
            pick(d.x > self.hi.x, d.x, self.hi.x),
            pick(d.y > self.hi.y, d.y, self.hi.y),
        );
    }
}

/// True when `|delta| > distance` for certain, judged on the squared length without a square
/// root: a cheap filter in front of [`Vec2::norm`], which decides every case it lets through.
/// The squared length is within a few ulps of `|delta|²`, far inside the factor `1 + 1e-12`,
/// so the filter never rejects a pair that the norm would count, and results are unchanged.
pub(crate) fn clearly_farther(delta: Vec2, distance: f64) -> bool {
    delta.dot(delta) > distance * distance * (1.0 + 1e-12)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// `blocks` before its root-free first test: the reference for the test below.
    fn blocks_with_length(wall: &Wall, from: Pose, to: Pose, radius: f64, clearance: WallClearance) -> bool {
        let step = to.position() - from.position();
        let length = step.norm();
        if length == 0.0 {
            return false;
        }
        let reach = clearance.distance - length;
        if reach >= radius && reach > 0.0 {
            return false;
        }
        if wall.cast_ray(from.position(), step.angle(), length).is_some() {
            return true;
        }
        let from_distance = if clearance.exact { clearance.distance } else { wall.distance(from.position()) };
        if from_distance - length >= radius {
            return false;
        }
        let d = wall.distance(to.position());
        d < radius && d < from_distance
    }

    proptest! {
        /// The root-free first test of `blocks` never changes its answer: steps of every size
        /// (subnormal to long), clearances just above and below radius + length, exact or bounds.
        #[test]
        fn blocks_first_test_keeps_the_answer(
            start in (-30.0f64..30.0, -5.0f64..40.0, -3.2f64..3.2),
            step in (-1.0f64..1.0, -1.0f64..1.0),
            size in proptest::sample::select(vec![0.0, 1e-310, 1e-12, 0.012, 1.0, 30.0]),
            radius in 0.0f64..1.0,
            slack in proptest::sample::select(vec![-1e-3, -1e-15, 0.0, 1e-15, 1e-3, 1.0, 10.0]),
            exact in proptest::bool::ANY,
        ) {
            let wall = Wall::new(&crate::wall::WallShape::Ellipse {
                center: Vec2::new(0.0, 15.0),
                semi_axes: Vec2::new(20.0, 10.0),
            })
            .unwrap();
            let from = Pose::new(start.0, start.1, start.2);
            let to = Pose::new(start.0 + size * step.0, start.1 + size * step.1, start.2);
            let length = (to.position() - from.position()).norm();
            let true_distance = wall.distance(from.position());
            for distance in [true_distance, radius + length + slack, radius + 2.0 * length + slack] {
                let clearance = WallClearance { distance, exact };
                prop_assert_eq!(
                    blocks(&wall, from, to, radius, clearance),
                    blocks_with_length(&wall, from, to, radius, clearance)
                );
            }
        }

        /// Where `wall_out_of_reach` lets a ring skip its wall casts, no cast within the reach
        /// hits the wall and the exact distance clears the reach: robots walking straight at
        /// a point near the wall from afar (the bound from an old anchor is what gets tested as
        /// they close in), on a polyline with a notch, a sine and a circle.
        #[test]
        fn skipped_wall_casts_would_all_have_missed(
            shape in 0usize..3,
            start in (-60.0f64..60.0, -60.0f64..60.0),
            target in (-20.0f64..35.0, -10.0f64..25.0),
            step in proptest::sample::select(vec![0.004, 0.05, 0.3, 1.5]),
            reach in 0.5f64..15.0,
        ) {
            let shape = match shape {
                0 => crate::wall::WallShape::Polyline {
                    points: [(0.0, 0.0), (30.0, 0.0), (30.0, 20.0), (15.0, 8.0), (0.0, 20.0)]
                        .map(|(x, y)| Vec2::new(x, y))
                        .to_vec(),
                    closed: true,
                },
                1 => crate::wall::WallShape::Sine {
                    offset: 5.0,
                    amplitude: 3.0,
                    frequency: 0.5,
                    x_range: (-30.0, 30.0),
                },
                _ => crate::wall::WallShape::Circle { center: Vec2::new(5.0, 5.0), radius: 12.0 },
            };
            let wall = Wall::new(&shape).unwrap();
            let margin = ray_margin(&wall);
            let (start, target) = (Vec2::new(start.0, start.1), Vec2::new(target.0, target.1));
            let toward = target - start;
            let Some(unit) = (toward.norm() > 0.0).then(|| toward * (1.0 / toward.norm())) else {
                return Ok(());
            };
            let mut anchor = None;
            for k in 0..400 {
                let p = start + unit * (step * f64::from(k));
                if !wall_out_of_reach(&mut anchor, &wall, p, reach, margin) {
                    continue;
                }
                prop_assert!(wall.distance(p) > reach, "{p:?}: distance {} ≤ reach {reach}", wall.distance(p));
                for j in 0..64 {
                    let angle = core::f64::consts::TAU * f64::from(j) / 64.0;
                    prop_assert_eq!(wall.cast_ray(p, angle, reach), None, "{:?} at angle {}", p, angle);
                }
            }
        }
    }

    /// The move's finiteness test sees only the next pose: it fails exactly where the command
    /// or the pose is not finite as well, for both integrations, every kind of speed, turn
    /// rate, pose component and period.
    #[test]
    fn non_finite_commands_give_non_finite_poses() {
        use crate::motion::Integration;
        let kinds =
            [0.0, -0.0, 1.5, -0.02, 1e-300, 3e300, -f64::MAX, f64::INFINITY, f64::NEG_INFINITY, f64::NAN];
        let poses = [(0.0, 0.0, 0.0), (1e3, -2.0, 3.1), (1e308, 1.0, -0.2), (0.0, 0.0, 1e300)];
        for integration in [Integration::Exact, Integration::Euler] {
            for dt in [0.01, 0.0, 1e-310, 1e10] {
                for &(x, y, phi) in &poses {
                    for bad in [None, Some(0), Some(1), Some(2)] {
                        for v in kinds {
                            for omega in kinds {
                                let mut pose = [x, y, phi];
                                if let Some(k) = bad {
                                    pose[k] = f64::NAN;
                                }
                                let from = Pose::new(pose[0], pose[1], pose[2]);
                                let next = integration.step(from, v, omega, dt);
                                let every = all_finite([
                                    v, omega, from.x, from.y, from.phi, next.x, next.y, next.phi,
                                ]);
                                assert_eq!(
                                    all_finite([next.x, next.y, next.phi]),
                                    every,
                                    "{integration:?} dt {dt:e} from {from:?} v {v:e} ω {omega:e}: {next:?}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    /// The one-comparison test is `is_finite` of each value, with every kind of value in every
    /// place.
    #[test]
    fn all_finite_is_every_is_finite() {
        let kinds = [0.0, -0.0, 1.5, -3e300, f64::MAX, 5e-324, f64::INFINITY, f64::NEG_INFINITY, f64::NAN];
        for a in kinds {
            for b in kinds {
                for c in kinds {
                    let values = [a, 1.0, b, -2.0, c];
                    assert_eq!(all_finite(values), values.iter().all(|v| v.is_finite()), "{values:?}");
                }
            }
        }
    }

    proptest! {
        /// The root-free bound of `wall_clearances` is at least `hypot`'s length, less
        /// `WALL_BOUND_SLACK` where a square underflows: components from subnormal to huge, of
        /// either sign, one of them zero or not.
        #[test]
        fn moved_at_most_bounds_the_length(
            v in (-1.0f64..1.0, -1.0f64..1.0),
            exponents in (-1074i32..1000, -1074i32..1000),
            zero in proptest::sample::select(vec![None, Some(0), Some(1)]),
        ) {
            let mut v = Vec2::new(libm::ldexp(v.0, exponents.0), libm::ldexp(v.1, exponents.1));
            match zero {
                Some(0) => v.x = 0.0,
                Some(_) => v.y = 0.0,
                None => {}
            }
            let bound = Formation::moved_at_most(v);
            prop_assert!(bound >= v.norm() - WALL_BOUND_SLACK, "{:?}: {} < {}", v, bound, v.norm());
            if v.x.abs().max(v.y.abs()) > 1e-150 {
                prop_assert!(bound >= v.norm(), "{:?}: {} < {}", v, bound, v.norm());
            }
            // The enlargement is one: the bound is above the bare root wherever that is a
            // normal number.
            let root = libm::sqrt(v.dot(v));
            if root.is_normal() {
                prop_assert!(bound > root, "{:?}: {} not above {}", v, bound, root);
            }
        }
    }

    fn robot_order(sweep: &[SweepEntry]) -> Vec<usize> {
        sweep.iter().map(|e| e.robot).collect()
    }

    fn entries(keys: &[f64]) -> Vec<SweepEntry> {
        keys.iter().enumerate().map(|(robot, &key)| SweepEntry { key, robot, position: Vec2::ZERO }).collect()
    }

    proptest! {
        /// The insertion pass, within its budget or past it, gives `sort_by`'s order exactly,
        /// with ties, ±0 and NaN keys among few distinct values.
        #[test]
        fn sort_kept_order_is_sort_by(picks in proptest::collection::vec(0usize..7, 0..200)) {
            let values = [-1.5, -0.0, 0.0, 0.25, 3.0, f64::NAN, -f64::NAN];
            let keys: Vec<f64> = picks.iter().map(|&k| values[k]).collect();
            let mut want = entries(&keys);
            want.sort_by(|a, b| a.key.total_cmp(&b.key));
            let mut got = entries(&keys);
            sort_kept_order(&mut got);
            prop_assert_eq!(robot_order(&got), robot_order(&want));
        }

        /// Moving robots a little, or not at all, between calls: the kept sweep is what a fresh
        /// sort of the same rows gives, entry for entry.
        #[test]
        fn kept_sweep_is_a_fresh_sweep(
            start in proptest::collection::vec((-50.0..50.0f64, -5.0..5.0f64), 2..40),
            moves in proptest::collection::vec(proptest::collection::vec((-0.5..0.5f64, -0.5..0.5f64), 40), 1..6),
        ) {
            let row = |(x, y): (f64, f64)| RobotRow { pose: Pose::new(x, y, 0.0), command: Command::STOP };
            let mut rows: Vec<RobotRow> = start.iter().map(|&p| row(p)).collect();
            let mut kept = Vec::new();
            for step in &moves {
                for twice in [false, true] {
                    if !twice {
                        for (r, &(dx, dy)) in rows.iter_mut().zip(step) {
                            r.pose.x += dx;
                            r.pose.y += dy;
                        }
                    }
                    let got: Vec<(usize, u64, u64, u64)> = sort_along_wider_axis(&mut kept, &rows)
                        .iter()
                        .map(|e| (e.robot, e.key.to_bits(), e.position.x.to_bits(), e.position.y.to_bits()))
                        .collect();
                    let mut fresh = Vec::new();
                    let want: Vec<(usize, u64, u64, u64)> = sort_along_wider_axis(&mut fresh, &rows)
                        .iter()
                        .map(|e| (e.robot, e.key.to_bits(), e.position.x.to_bits(), e.position.y.to_bits()))
                        .collect();
                    let keys = |v: &[(usize, u64, u64, u64)]| v.iter().map(|e| e.1).collect::<Vec<_>>();
                    // Same keys in the same order; robots of equal keys may differ in order
                    // between a kept and a fresh sweep, which the sweeps do not depend on.
                    prop_assert_eq!(keys(&got), keys(&want));
                    let (mut got, mut want) = (got, want);
                    got.sort_unstable();
                    want.sort_unstable();
                    prop_assert_eq!(got, want);
                }
            }
        }
    }

    proptest! {
        /// The sweep's minimum is the minimum of every pair's norm bit for bit, with robots on
        /// a coarse grid (ties on the axis, equal distances, coincident robots) or spread; and the
        /// bound it leaves, carried through moves, stays below every pair's computed distance
        /// (std's `hypot` and `Vec2::norm`) after them: moves apart, or together (one
        /// displacement for all, each robot's own up to 10⁻⁶ of it or none, where the box of
        /// the moves is tiny and rounding is all that is left of it).
        #[test]
        fn min_pairwise_distance_and_its_floor_hold_over_all_pairs(
            points in proptest::collection::vec((-20i32..20, -6i32..6), 2..30),
            scale in proptest::sample::select(vec![0.5, 0.37, 1.0, 1e4 + 0.3]),
            jitter in proptest::collection::vec((-1e-3..1e-3f64, -1e-3..1e-3f64), 30),
            jittered in proptest::bool::ANY,
            moves in proptest::collection::vec(proptest::collection::vec((-0.05..0.05f64, -0.05..0.05f64), 30), 0..4),
            together in proptest::option::of((-0.05..0.05f64, -0.05..0.05f64, prop_oneof![Just(0.0), Just(1e-9), Just(1e-6)])),
        ) {
            let mut rows: Vec<RobotRow> = points
                .iter()
                .zip(&jitter)
                .map(|(&(x, y), &(dx, dy))| {
                    let (dx, dy) = if jittered { (dx, dy) } else { (0.0, 0.0) };
                    let pose = Pose::new(f64::from(x) * scale + dx, f64::from(y) * scale + dy, 0.0);
                    RobotRow { pose, command: Command::STOP }
                })
                .collect();
            let every_pair = |rows: &[RobotRow], distance: &dyn Fn(Vec2) -> f64| {
                let mut least = f64::INFINITY;
                for (i, a) in rows.iter().enumerate() {
                    for b in &rows[i + 1..] {
                        least = least.min(distance(b.pose.position() - a.pose.position()));
                    }
                }
                least
            };
            let (std_hypot, norm) = (|d: Vec2| d.x.hypot(d.y), |d: Vec2| d.norm());
            let exact = every_pair(&rows, &norm);
            let mut sweep = Vec::new();
            let least = min_pairwise_distance(sort_along_wider_axis(&mut sweep, &rows));
            prop_assert_eq!(least.to_bits(), exact.to_bits());
            let mut floor = least * (1.0 - DISTANCE_SLACK);
            for step in &moves {
                let mut moves = MoveBox::new();
                for (r, &(dx, dy)) in rows.iter_mut().zip(step) {
                    let (dx, dy) = match together {
                        Some((x, y, own)) => (x + own * dx, y + own * dy),
                        None => (dx, dy),
                    };
                    let next = Pose::new(r.pose.x + dx, r.pose.y + dy, 0.0);
                    moves.add(next.position() - r.pose.position());
                    r.pose = next;
                }
                floor = pair_floor_after(floor, &moves);
                let (std_least, norm_least) = (every_pair(&rows, &std_hypot), every_pair(&rows, &norm));
                prop_assert!(!surely_farther(floor, std_least), "floor {} against {}", floor, std_least);
                prop_assert!(!surely_farther(floor, norm_least), "floor {} against {}", floor, norm_least);
            }
        }
    }

    /// The ideal followers' loop gives the general loop's bits, step after step: W3's chains
    /// (turning left and right first), mirrored to the left, and with large initial offsets
    /// (bearings and headings near ±π, where the angles wrap); every pose, command and
    /// ground-truth error, and the metrics at the end.
    #[test]
    fn ideal_followers_match_the_general_loop() {
        use swath_core::follower::Side;
        let offsets = vec![Pose::new(1.5, 2.5, 3.0), Pose::new(-2.0, 3.9, -3.1), Pose::new(0.5, -1.0, 3.1)];
        for (k, side, wide) in [
            (0, Side::Right, false),
            (1, Side::Right, false),
            (2, Side::Left, false),
            (3, Side::Left, true),
            (4, Side::Right, true),
        ] {
            let mut scenario = crate::bench::w3_chain(k, 1_500).unwrap();
            scenario.formation.side = side;
            if wide {
                scenario.formation.initial_offsets = offsets.clone();
            }
            let mut fast = Simulation::new(scenario.clone()).unwrap();
            let mut general = Simulation::new(scenario).unwrap();
            assert!(fast.formation.ideal_followers);
            general.formation.ideal_followers = false;
            let bits = |sim: &Simulation| {
                let f = &sim.formation;
                let rows: Vec<[u64; 5]> = f
                    .rows
                    .iter()
                    .map(|r| [r.pose.x, r.pose.y, r.pose.phi, r.command.v, r.command.omega].map(f64::to_bits))
                    .collect();
                let errors: Vec<[Option<u64>; 4]> = f
                    .errors
                    .iter()
                    .map(|e| [e.d_err, e.beta_err, e.gamma, e.wall_err].map(|x| x.map(f64::to_bits)))
                    .collect();
                (rows, errors)
            };
            while !fast.is_done() {
                fast.step(&mut ()).unwrap();
                general.step(&mut ()).unwrap();
                assert_eq!(bits(&fast), bits(&general), "chain {k}, {side:?}, step {}", fast.formation.step);
            }
            assert_eq!(format!("{:?}", fast.metrics()), format!("{:?}", general.metrics()));
        }
    }

    /// A formation with noise, a link latency or a fault takes the general loop.
    #[test]
    fn only_ideal_formations_take_the_ideal_loop() {
        let ideal = crate::bench::w3_chain(0, 10).unwrap();
        assert!(Formation::new(ideal.clone(), None, 0.0, 0).ideal_followers);
        let mut noisy = ideal.clone();
        noisy.sensing.relative.bearing_noise = 0.01;
        let mut late = ideal.clone();
        late.sensing.link.latency = 1;
        let mut narrow = ideal.clone();
        narrow.sensing.relative.fov = 3.0;
        for scenario in [noisy, late, narrow] {
            assert!(!Formation::new(scenario, None, 0.0, 0).ideal_followers);
        }
    }

    /// Two robots heading straight at each other, each by the longest move: the bound after it
    /// is the new distance less the slack, so it is sound and tight (at 1e-11 relative), at
    /// distances from 1e-3 to 1e4 and positions up to 1e6.
    #[test]
    fn pair_floor_after_a_head_on_move_is_tight() {
        for (x, d, step) in
            [(0.0, 2.0, 0.019), (1e6, 2.0, 0.019), (-3e3, 1e4, 7.0), (5.0, 1e-3, 1e-4), (0.1, 0.3, 0.1)]
        {
            let (a, b) = (Vec2::new(x, 1.0), Vec2::new(x + d, 1.0));
            let (a2, b2) = (Vec2::new(x + step, 1.0), Vec2::new(x + d - step, 1.0));
            let least = (b - a).x.hypot((b - a).y);
            let moved = a2 - a;
            let mut moves = MoveBox::new();
            moves.add(moved);
            moves.add(b2 - b);
            let floor = pair_floor_after(least * (1.0 - DISTANCE_SLACK), &moves);
            let now = b2 - a2;
            for distance in [now.x.hypot(now.y), now.norm()] {
                assert!(!surely_farther(floor, distance), "{x} {d} {step}");
                assert!(surely_farther(floor, distance * (1.0 - 1e-11)), "{x} {d} {step}");
            }
        }
    }
}
