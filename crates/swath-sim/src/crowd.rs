//! A crowd: many formations in one world, sharing one wall, whose rays see every robot.
//!
//! A [`Crowd`] is built from one validated [`Scenario`] per formation. They share the wall
//! (built once: one acceleration structure), the control period, the duration, the motion
//! model and the seed. Robots are numbered through the world: formation `k`'s robot `i`
//! (1-based in its scenario) is robot `offset_k + i`, where `offset_k` counts the robots of the
//! formations before it. That number names the robot's random streams
//! ([`rng::stream`](crate::rng::stream)`(seed, robot, device)`), its rows in the observer's
//! [`StepView`] and its events. Formation 0 is numbered as it would be alone, so with its
//! own scenario and seed it draws the same numbers as a [`Simulation`](crate::sim::Simulation).
//!
//! # A period in phases
//!
//! 1. **Snapshot**: every robot's body `(centre, radius)` as it starts the period, in world
//!    order, and a [`BodyGrid`] of them, rebuilt when an epoch of the near lists begins (no
//!    body has moved far since the last: a few dozen periods; see `Crowd::hold_lists`).
//! 2. **Sense, control and move**, formation by formation, in parallel on the current rayon
//!    pool: each ring sees the wall and the bodies of the snapshot within its reach (through
//!    its robot's list of the bodies near it, made from the grid once an epoch; its own body
//!    excepted), each formation computes its commands, ground truth and
//!    metrics exactly as alone, keeps the view of its rows, then moves (arcs, wall stops,
//!    contacts within the formation). A formation reads nothing of the others but the
//!    snapshot, so its move need not wait for the others' control: one parallel phase a period
//!    (two, with a join between them, scaled 1.68× on 2 threads; see BENCHMARKS.md).
//! 3. **Show**: the formations' control events, in formation order, then one [`StepView`] of
//!    every robot between control and move ([`StepView::leader`] is `None`: a crowd shows no
//!    leader's belief), then their move events in formation order: what the observer would
//!    see if the phases ran one after the other.
//! 4. **Contacts across formations**, from the new snapshot (which is the next period's): a
//!    pair of robots of different formations that begins to overlap is an event
//!    `robot_collision:<j>` of the lower-numbered robot and counts in
//!    [`CrowdMetrics::cross_formation_collisions`] (searched among each formation's candidates
//!    of the epoch). Bodies are not pushed apart.
//!
//! Nothing a formation computes depends on how the formations are spread over threads, and
//! events reach the observer in a fixed order, so a crowd gives the same bytes on any number
//! of threads. A formation whose rings see no body of another formation behaves exactly as it
//! would alone (same commands, errors and metrics, bit for bit): the only coupling is through
//! the rays.
//!
//! ```
//! use swath_sim::crowd::Crowd;
//! use swath_sim::scenario::load_text;
//!
//! // Two copies of a scenario without a wall, the second 100 units up: too far apart to see
//! // each other, so each behaves as it would alone.
//! let text = |y: f64| format!(r#"
//! name = "pair"
//! duration = 2.0
//! dt = 0.01
//! [leader]
//! mode = "scripted"
//! start = [0.0, {y:?}, 0.0]
//! commands = [[0.0, 1.0, 0.0]]
//! [formation]
//! followers = 2
//! spacing = 2.0
//! "#);
//! let formations = [0.0, 100.0]
//!     .map(|y| load_text(&text(y), &[], None).map(|(s, _)| s))
//!     .into_iter()
//!     .collect::<Result<Vec<_>, _>>()?;
//! let metrics = Crowd::new(formations)?.run(&mut ())?;
//! assert_eq!(metrics.robots, 6);
//! assert_eq!(metrics.cross_formation_collisions, 0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rayon::prelude::*;
use serde::Serialize;
use swath_core::math::{Pose, Vec2};

use crate::metrics::Metrics;
use crate::scenario::Scenario;
use crate::sensing::BodyGrid;
use crate::sim::{
    ErrorRow, Formation, Neighbours, Observer, RobotRow, SimError, StepView, clearly_farther, ray_margin,
};
use crate::wall::Wall;

/// Why a crowd could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CrowdError {
    /// No formation was given.
    #[error("formations: a crowd needs at least one formation")]
    NoFormations,
    /// A formation's scenario differs from the first one's where a crowd shares a value.
    #[error(
        "formations[{formation}].{field} = {value}: must equal formations[0].{field} = {expected} (a crowd shares it)"
    )]
    Mismatch {
        /// Index of the formation, from 0.
        formation: usize,
        /// The scenario field.
        field: &'static str,
        /// Its value there.
        value: String,
        /// Formation 0's value.
        expected: String,
    },
    /// A formation asks for something a crowd does not run.
    #[error("formations[{formation}].{field}: {reason}")]
    Unsupported {
        /// Index of the formation, from 0.
        formation: usize,
        /// The scenario field.
        field: &'static str,
        /// Why.
        reason: &'static str,
    },
    /// More robots than a crowd can number (`u32::MAX`).
    #[error("formations: {robots} robots in all: must be at most {max}")]
    TooManyRobots {
        /// Robots asked for.
        robots: usize,
        /// The most allowed.
        max: usize,
    },
    /// The shared wall could not be built, or the simulation stopped.
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// What a crowd's run measured: every formation's own metrics (as alone), and the contacts
/// between formations.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrowdMetrics {
    /// Robots in all formations.
    pub robots: usize,
    /// Control periods simulated.
    pub steps: u64,
    /// Times two robots of different formations began to overlap (contacts within a formation
    /// count in its own `robot_collisions`).
    pub cross_formation_collisions: u64,
    /// Each formation's metrics, in order; robot numbers in them are the formation's own
    /// (1 is its leader).
    pub formations: Vec<Metrics>,
}

/// One formation of a crowd, and what it told its observer and showed of itself this period.
struct Member {
    formation: Formation,
    /// Its robots, as a range of world indices.
    robots: core::ops::Range<usize>,
    /// Its rings' longest reach among those that see bodies ([`Formation::body_reach`]).
    reach: f64,
    /// The bodies near each of its robots, for its rings ([`NearLists`]).
    near: NearLists,
    /// What the formation told its observer while it sensed and controlled, and while it moved.
    log: EventLog,
    move_log: EventLog,
    /// The formation's rows and errors between control and move: what the observer's view of
    /// the period shows (the move runs in the same task, right after).
    view_rows: Vec<RobotRow>,
    view_errors: Vec<ErrorRow>,
    /// The outcomes of the period's two parts, kept so that the first error in formation order
    /// is the one returned, whatever the schedule (a control error before any move error).
    controlled: Result<(), SimError>,
    moved: Result<(), SimError>,
}

/// Many formations in one world with one wall (module docs).
pub struct Crowd {
    wall: Option<Wall>,
    members: Vec<Member>,
    /// Every robot's body `(centre, radius)`, world order, at the start of the period.
    bodies: Vec<(Vec2, f64)>,
    grid: BodyGrid,
    /// Side of the grid's cells asked for, length unit.
    cell: f64,
    /// The formation of each robot (world order).
    formation_of: Vec<u32>,
    /// Each formation's robots, as a range of world indices.
    robots_of: Vec<core::ops::Range<usize>>,
    /// Largest body radius of all robots, length unit.
    max_radius: f64,
    /// The longest reach of a ring that sees bodies, length unit.
    reach: f64,
    /// The margin of the formations' [`NearLists`], length unit ([`Crowd::SKIN_PER_REACH`]).
    skin: f64,
    /// The bodies' centres when the lists' epoch began, world order.
    anchor: Vec<Vec2>,
    /// The lists' epoch: lists built in it hold for its snapshots ([`Crowd::hold_lists`]).
    epoch: u64,
    /// Whether the formations' rings take their bodies from the lists in this epoch (else from
    /// the grid).
    lists_hold: bool,
    /// Whether the snapshot began the epoch (the lists are built from it).
    epoch_began: bool,
    /// Whether `grid` is of the snapshot (else of the one that began the epoch).
    grid_fresh: bool,
    /// Per formation, the bodies of other formations that may touch one of its robots in this
    /// epoch (world indices; [`Crowd::contact_candidates`]), while the lists hold.
    candidates: Vec<Vec<u32>>,
    /// Scratch for the observer's view: every robot's row and errors.
    rows: Vec<RobotRow>,
    errors: Vec<ErrorRow>,
    /// Pairs of robots of different formations in contact after the last move, sorted.
    contacts: Vec<(usize, usize)>,
    /// Scratch for this period's pairs.
    contacts_now: Vec<(usize, usize)>,
    cross_formation_collisions: u64,
    step: u64,
}

impl Crowd {
    /// Sets up one formation per scenario in one world.
    ///
    /// Every scenario must have formation 0's `wall`, `dt`, `steps` (its duration), `integration`
    /// and `seed`; none may have a coverage `mission` (its streams are numbered per formation,
    /// which a crowd cannot share yet). Each scenario's other settings (leader, formation,
    /// sensing, actuators, faults, coverage raster, metrics) are its own.
    pub fn new(formations: Vec<Scenario>) -> Result<Crowd, CrowdError> {
        let first = formations.first().ok_or(CrowdError::NoFormations)?;
        for (k, s) in formations.iter().enumerate().skip(1) {
            let mismatch = |field, value: String, expected: String| CrowdError::Mismatch {
                formation: k,
                field,
                value,
                expected,
            };
            if s.wall != first.wall {
                let describe =
                    |w: &Option<_>| if w.is_some() { "a wall".to_owned() } else { "no wall".to_owned() };
                let (value, expected) = if s.wall.is_some() && first.wall.is_some() {
                    ("another wall".to_owned(), "its wall".to_owned())
                } else {
                    (describe(&s.wall), describe(&first.wall))
                };
                return Err(mismatch("wall", value, expected));
            }
            if s.dt.to_bits() != first.dt.to_bits() {
                return Err(mismatch("dt", format!("{:?}", s.dt), format!("{:?}", first.dt)));
            }
            if s.steps != first.steps {
                return Err(mismatch(
                    "duration",
                    format!("{:?}", s.duration),
                    format!("{:?}", first.duration),
                ));
            }
            if s.integration != first.integration {
                return Err(mismatch(
                    "integration",
                    s.integration.name().to_owned(),
                    first.integration.name().to_owned(),
                ));
            }
            if s.seed != first.seed {
                return Err(mismatch("seed", s.seed.to_string(), first.seed.to_string()));
            }
        }
        if let Some(k) = formations.iter().position(|s| s.mission.is_some()) {
            return Err(CrowdError::Unsupported {
                formation: k,
                field: "mission",
                reason: "a crowd does not run coverage missions",
            });
        }
        let robots: usize = formations.iter().map(|s| s.formation.followers + 1).sum();
        let max = u32::MAX as usize;
        if robots > max {
            return Err(CrowdError::TooManyRobots { robots, max });
        }
        let wall = first.wall.as_ref().map(Wall::new).transpose().map_err(SimError::from)?;
        let margin = wall.as_ref().map_or(0.0, ray_margin);
        let mut offset = 0;
        let mut formation_of = Vec::with_capacity(robots);
        let mut robots_of = Vec::with_capacity(formations.len());
        let members: Vec<Member> = formations
            .into_iter()
            .enumerate()
            .map(|(k, scenario)| {
                let n = scenario.formation.followers + 1;
                let formation = Formation::new(scenario, wall.as_ref(), margin, offset);
                robots_of.push(offset..offset + n);
                let robots = offset..offset + n;
                offset += n;
                formation_of.extend(std::iter::repeat_n(k as u32, n));
                Member {
                    reach: formation.body_reach(),
                    formation,
                    robots,
                    near: NearLists::default(),
                    log: EventLog::default(),
                    move_log: EventLog::default(),
                    view_rows: Vec::new(),
                    view_errors: Vec::new(),
                    controlled: Ok(()),
                    moved: Ok(()),
                }
            })
            .collect();
        // Cells as wide as the longest reach: a ring's query covers at most 3 × 3 cells (the
        // bench `body_index` compares sizes). Without rings that see bodies, the contacts'
        // reach (a body's diameter) sets it.
        let reach = members.iter().map(|m| m.formation.body_reach()).fold(0.0, f64::max);
        let max_radius = members.iter().flat_map(|m| m.formation.radii().iter().copied()).fold(0.0, f64::max);
        let cell = reach.max(4.0 * max_radius);
        let mut crowd = Crowd {
            wall,
            members,
            bodies: Vec::with_capacity(robots),
            grid: BodyGrid::new(),
            cell,
            formation_of,
            robots_of,
            max_radius,
            reach,
            skin: Crowd::SKIN_PER_REACH * reach,
            anchor: Vec::with_capacity(robots),
            epoch: 0,
            lists_hold: false,
            epoch_began: false,
            grid_fresh: false,
            candidates: Vec::new(),
            rows: Vec::with_capacity(robots),
            errors: Vec::with_capacity(robots),
            contacts: Vec::new(),
            contacts_now: Vec::new(),
            cross_formation_collisions: 0,
            step: 0,
        };
        crowd.snapshot();
        Ok(crowd)
    }

    /// The shared wall, if any.
    pub fn wall(&self) -> Option<&Wall> {
        self.wall.as_ref()
    }

    /// Number of formations.
    pub fn formation_count(&self) -> usize {
        self.members.len()
    }

    /// Formation `k`'s scenario (`None` past the last formation).
    pub fn scenario(&self, k: usize) -> Option<&Scenario> {
        self.members.get(k).map(|m| m.formation.scenario())
    }

    /// Formation `k`'s robots' present state, leader first (`None` past the last formation).
    pub fn formation_robots(&self, k: usize) -> Option<&[RobotRow]> {
        self.members.get(k).map(|m| m.formation.rows())
    }

    /// Every robot's body `(centre, radius)` as it is now (world frame, length unit), in world
    /// order: what the rings of the next period see.
    pub fn bodies(&self) -> &[(Vec2, f64)] {
        &self.bodies
    }

    /// Robots in all formations.
    pub fn robot_count(&self) -> usize {
        self.formation_of.len()
    }

    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.members.first().map_or(0.0, |m| m.formation.time())
    }

    /// True when the formations' duration has been simulated.
    pub fn is_done(&self) -> bool {
        self.members.first().is_none_or(|m| m.formation.is_done())
    }

    /// Runs one control period (the phases of the module docs), showing it to `observer`.
    ///
    /// Formations are sensed, controlled and moved in parallel on the current rayon pool (run
    /// it inside `ThreadPool::install` to choose the threads); with one thread, in order.
    /// Step a whole run inside one `install`, as `swath bench` does: called from outside the
    /// pool, each period is handed to the pool and back: W2 on 2 threads took 334–344 µs a
    /// period so, against 242–243 µs inside (BENCHMARKS.md, "Thirteenth pass").
    pub fn step(&mut self, observer: &mut dyn Observer) -> Result<(), SimError> {
        let t = self.time();
        // A formation without this epoch's lists asks the grid: then it must be of the snapshot.
        if !self.grid_fresh && self.members.iter().any(|m| m.near.epoch != Some(self.epoch)) {
            self.grid.rebuild(&self.bodies, self.cell);
            self.grid_fresh = true;
        }
        let wall = self.wall.as_ref();
        let (bodies, grid) = (&self.bodies, &self.grid);
        let (epoch, skin) = (self.lists_hold.then_some(self.epoch), self.skin);
        // Lists are built only from the snapshot that began their epoch (`hold_lists`); a
        // formation that missed it (a period cut short by an error) asks the grid.
        let fresh = self.epoch_began;
        // The formations' rows and errors are gathered into a view only when it is shown.
        let shown = observer.wants_step(self.step);
        // One parallel phase: each formation senses and controls (reading only the snapshot of
        // every body, taken before), keeps the view of its rows, then moves. No formation reads
        // another's state, so the moves need not wait for every formation's control; the
        // observer still sees control events, the view and move events in that order.
        for_each_member(&mut self.members, |m| {
            if let Some(epoch) = epoch.filter(|&e| fresh && m.near.epoch != Some(e)) {
                m.near.rebuild(epoch, bodies, grid, m.robots.clone(), m.reach + skin);
            }
            let near = epoch.filter(|&e| m.near.epoch == Some(e)).map(|_| &m.near);
            let neighbours = Neighbours::Crowd { bodies, grid, near };
            m.controlled = m.formation.sense_and_control(wall, neighbours, &mut m.log);
            if m.controlled.is_ok() {
                if shown {
                    m.view_rows.clear();
                    m.view_rows.extend_from_slice(m.formation.rows());
                    m.view_errors.clear();
                    m.view_errors.extend_from_slice(m.formation.errors());
                }
                m.moved = m.formation.advance(wall, &mut m.move_log);
            }
        });
        // Until this period ends, the pool's other threads spin rather than sleep: the next
        // parallel phase starts without waiting for them to wake.
        let _awake = KeepAwake::new();
        first_error(&mut self.members, |m| &mut m.controlled)?;
        replay(&mut self.members, |m| &mut m.log, observer)?;

        if shown {
            self.rows.clear();
            self.errors.clear();
            for m in &self.members {
                self.rows.extend_from_slice(&m.view_rows);
                self.errors.extend_from_slice(&m.view_errors);
            }
            observer.on_step(&StepView {
                step: self.step,
                t,
                robots: &self.rows,
                errors: &self.errors,
                leader: None,
            })?;
        }

        first_error(&mut self.members, |m| &mut m.moved)?;
        replay(&mut self.members, |m| &mut m.move_log, observer)?;

        self.snapshot();
        self.cross_formation_contacts(t, observer)?;
        self.step += 1;
        Ok(())
    }

    /// Runs to the end and returns the metrics (on several threads, fastest inside the pool:
    /// [`Crowd::step`]).
    pub fn run(mut self, observer: &mut dyn Observer) -> Result<CrowdMetrics, SimError> {
        while !self.is_done() {
            self.step(observer)?;
        }
        Ok(self.metrics())
    }

    /// Metrics so far.
    pub fn metrics(&self) -> CrowdMetrics {
        CrowdMetrics {
            robots: self.robot_count(),
            steps: self.step,
            cross_formation_collisions: self.cross_formation_collisions,
            formations: self.members.iter().map(|m| m.formation.metrics()).collect(),
        }
    }

    /// Every robot's body as it is now; the lists' epoch goes on while they hold
    /// ([`Crowd::hold_lists`]), else a new one begins with a grid of the bodies (which the
    /// epoch's lists and contact candidates are found in; [`Crowd::step`] rebuilds it for a
    /// formation without lists).
    fn snapshot(&mut self) {
        self.bodies.clear();
        for m in &self.members {
            let f = &m.formation;
            self.bodies
                .extend(f.rows().iter().zip(f.radii()).map(|(r, &radius)| (r.pose.position(), radius)));
        }
        self.epoch_began = !self.hold_lists();
        self.grid_fresh = self.epoch_began;
        if self.epoch_began {
            self.grid.rebuild(&self.bodies, self.cell);
            self.anchor.clear();
            self.anchor.extend(self.bodies.iter().map(|&(c, _)| c));
            self.epoch += 1;
            // The slack condition of `hold_lists`, for this epoch.
            self.lists_hold = self.skin.is_finite() && 8.0 * self.grid.max_slack(self.reach) < self.skin;
            if self.lists_hold {
                self.contact_candidates();
            }
        }
    }

    /// Each formation's contact candidates for the epoch that begins: the bodies of other
    /// formations within `h + 2 r_max + skin` of the centre `c` of the box of its (finite)
    /// centres, `h` the box's half-diagonal (with its slack: [`Crowd::round_formation`]).
    ///
    /// Why they are all. While the epoch lasts every body stays within `3·skin/8` of where it
    /// began ([`Crowd::hold_lists`]). A body `j` in contact with robot `i` of the formation then
    /// has `|p_j − p_i| < r_i + r_j ≤ 2 r_max`, so at the epoch's start
    /// `|p_j − c| < h + 2 r_max + 3·skin/4` (`|p_i − c| ≤ h` for a centre finite then; a centre
    /// NaN then fails the hold, and is in contact with nothing now: the contact test is false
    /// for NaN), within the query's reach, which the grid misses nothing of.
    fn contact_candidates(&mut self) {
        let mut candidates = core::mem::take(&mut self.candidates);
        candidates.resize_with(self.robots_of.len(), Vec::new);
        for (k, list) in candidates.iter_mut().enumerate() {
            list.clear();
            let Some((centre, reach)) = self.round_formation(k, self.skin) else {
                continue; // no finite centre: no contact
            };
            let formation_of = &self.formation_of;
            self.grid.for_each_near(&self.bodies, centre, reach, |j| {
                if formation_of[j] as usize != k {
                    list.push(j as u32);
                }
            });
        }
        self.candidates = candidates;
    }

    /// The margin of the near lists, per unit of the longest reach: a ring's list holds the
    /// bodies within its reach and a twelfth more (W2: 1), and holds while no body moves
    /// 3/8 of that (a few dozen periods of W2).
    const SKIN_PER_REACH: f64 = 1.0 / 12.0;

    /// Whether the near lists of this epoch still hold for the snapshot: every body within
    /// `3·skin/8` of where it was when the epoch began (and the epoch's slack condition).
    ///
    /// Why they hold. A formation builds its lists from the snapshot that began the epoch,
    /// each robot's the bodies [`BodyGrid::for_each_near`] visits within `reach + skin` of it
    /// (`reach` the formation's longest, ≥ its ring's `R`): all those with
    /// `|c_j − p| ≤ reach + skin + r_j` then. In a later snapshot of the epoch, a body the
    /// ring's grid query visits has `|c_j − p| ≤ L(1 + 3ε)`, `L = R + r_j + σ` with `σ` its
    /// slack (`ε = 2⁻⁵³`: the rounding of the test), and each of the two bodies has moved less
    /// than `3·skin/8 (1 + 2ε)` since (the rounding of the test here): so then
    /// `|c_j − p| < R + r_j + σ + 3εL + 3·skin/4 (1 + 2ε)`, within `reach + skin + r_j` because
    /// `σ < skin/5`: the epoch began with `8·max_slack < skin`, and a centre moved by less than
    /// `3·skin/8` since adds at most `10⁻⁹·skin` to it. So the list holds every body the grid
    /// query visits, and [`BodyGrid::for_each_listed_near`] finds exactly those (in another
    /// order, which no reading depends on: the nearest hit is a minimum).
    fn hold_lists(&self) -> bool {
        let q = self.skin * 0.375;
        self.lists_hold
            && self.anchor.len() == self.bodies.len()
            && self.bodies.iter().zip(&self.anchor).all(|(&(c, _), &a)| {
                let moved = c - a;
                moved.dot(moved) < q * q
            })
    }

    /// Contacts between robots of different formations in the snapshot, counted as they begin
    /// (the test is the one a formation applies to its own robots).
    ///
    /// Each robot's contacts are searched in the grid, but only in formations that another
    /// formation's body comes near ([`Crowd::alone_in_its_neighbourhood`]): a pair in contact
    /// is found from its lower-numbered robot, whose formation such a pair makes not alone, so
    /// the pairs are those of a search from every robot.
    fn cross_formation_contacts(&mut self, t: f64, observer: &mut dyn Observer) -> Result<(), SimError> {
        let mut now = core::mem::take(&mut self.contacts_now);
        now.clear();
        if self.lists_hold {
            // Each pair from its lower-numbered robot, among its formation's candidates.
            let bodies = &self.bodies;
            for (k, list) in self.candidates.iter().enumerate() {
                for i in self.robots_of[k].clone().filter(|_| !list.is_empty()) {
                    let (p, radius) = bodies[i];
                    for &j in list {
                        let j = j as usize;
                        let (q, other) = bodies[j];
                        let reach = radius + other;
                        if j > i && !clearly_farther(p - q, reach) && (p - q).norm() < reach {
                            now.push((i, j));
                        }
                    }
                }
            }
        }
        for k in (0..self.robots_of.len()).filter(|_| !self.lists_hold) {
            if self.alone_in_its_neighbourhood(k) {
                continue;
            }
            let (bodies, formation_of) = (&self.bodies, &self.formation_of);
            for i in self.robots_of[k].clone() {
                let (p, radius) = bodies[i];
                self.grid.for_each_near(bodies, p, radius, |j| {
                    let (q, other) = bodies[j];
                    let reach = radius + other;
                    if j > i
                        && formation_of[j] != formation_of[i]
                        && !clearly_farther(p - q, reach)
                        && (p - q).norm() < reach
                    {
                        now.push((i, j));
                    }
                });
            }
        }
        now.sort_unstable();
        for &(i, j) in now.iter() {
            if self.contacts.binary_search(&(i, j)).is_err() {
                self.cross_formation_collisions += 1;
                observer.on_event(t, i + 1, &format!("robot_collision:{}", j + 1))?;
            }
        }
        self.contacts_now = core::mem::replace(&mut self.contacts, now);
        Ok(())
    }

    /// True when no body of another formation comes within reach of a contact with formation
    /// `k`'s robots in the snapshot, for certain; one grid query round the formation, where a
    /// search from each of its robots makes one each.
    ///
    /// Why it is safe. A body `j` in contact with robot `i` of the formation has
    /// `|p_i − p_j| < r_i + r_j ≤ 2 r_max`, so it is within the reach of
    /// [`Crowd::round_formation`] (margin 0) from its centre, and the grid misses no body within
    /// reach ([`BodyGrid::for_each_near`]): a body of another formation that could be in contact
    /// is found, and the formation is not alone.
    fn alone_in_its_neighbourhood(&self, k: usize) -> bool {
        let Some(own) = self.bodies.get(self.robots_of[k].clone()) else { return false };
        // The box skips NaN centres: with one, search from every robot.
        if own.iter().any(|(p, _)| !p.is_finite()) {
            return false;
        }
        let Some((centre, reach)) = self.round_formation(k, 0.0) else { return false };
        let mut alone = true;
        let formation_of = &self.formation_of;
        self.grid.for_each_near(&self.bodies, centre, reach, |j| {
            alone &= formation_of[j] as usize == k;
        });
        alone
    }

    /// A query round formation `k` for bodies that may touch one of its robots: the centre `c`
    /// of the box of its finite centres, and the reach `h + 2 r_max + margin` (`h` the box's
    /// half-diagonal) enlarged by a relative 10⁻⁹ and 10⁻⁹ of the coordinates' size, far above
    /// the rounding of `c`, `h` and of a contact test's `p_i − p_j`; `None` without a finite
    /// centre. Every robot `i` of it has `|p_i − c| ≤ h`, so a body within `2 r_max + margin` of
    /// one is within the reach of `c`.
    fn round_formation(&self, k: usize, margin: f64) -> Option<(Vec2, f64)> {
        let own = self.bodies.get(self.robots_of.get(k)?.clone())?;
        let inf = f64::INFINITY;
        let (mut lo, mut hi) = (Vec2::new(inf, inf), Vec2::new(-inf, -inf));
        for &(p, _) in own {
            (lo.x, lo.y, hi.x, hi.y) = (lo.x.min(p.x), lo.y.min(p.y), hi.x.max(p.x), hi.y.max(p.y));
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return None;
        }
        let centre = (lo + hi) * 0.5;
        let half_diagonal = ((hi - lo) * 0.5).norm();
        let size = lo.x.abs().max(lo.y.abs()).max(hi.x.abs()).max(hi.y.abs());
        // (`margin` 0 adds nothing: the sum before it is +0 or positive.)
        let reach = (half_diagonal + 2.0 * self.max_radius + margin) * (1.0 + 1e-9) + 1e-9 * size;
        Some((centre, reach))
    }
}

/// Runs `task` on every member: in parallel on the current rayon pool when it has more than one
/// thread, else in order, stopping after a control error (the moves of the others still run
/// when one move fails, so that the observer's view of the period is whole, as in parallel).
///
/// In parallel, each member is a job of its own (`with_max_len(1)`): rayon's own split leaves
/// pieces of up to a quarter of the members, and a thread that has finished its pieces waits
/// for the other's last one (W2 on 2 threads lost 45 µs of its 260 µs periods so; see
/// BENCHMARKS.md, "Thirteenth pass"). A job costs far less than a formation's period.
fn for_each_member(members: &mut [Member], task: impl Fn(&mut Member) + Sync) {
    if rayon::current_num_threads() > 1 {
        members.par_iter_mut().with_max_len(1).for_each(&task);
    } else {
        for m in members.iter_mut() {
            task(m);
            if m.controlled.is_err() {
                break;
            }
        }
    }
}

/// Keeps all but one of the current rayon pool's threads awake while it lives: each spins on
/// a job of its own until it is dropped, for at most [`KeepAwake::LONGEST`] from its creation.
///
/// Between two parallel phases a crowd's period has a serial part (events, the snapshot,
/// contacts: about 9 µs for W2's 1 000 robots). A rayon thread that finds no work soon
/// sleeps, and on a virtual machine waking it takes tens of microseconds, during which the
/// next phase runs on one thread (W2's periods on 2 threads: 15 µs idle with this, 32 µs
/// without; BENCHMARKS.md, "Thirteenth pass"). Spinning costs the pool's threads only the
/// serial part, which they could not have shared; the bound stops a thread spinning through
/// an observer's slow write. (Crowds stepped side by side on one pool may lend each other a
/// spinner, which then holds its thread for as long, at most the bound, each period.)
struct KeepAwake {
    /// Set when the serial part is over; `None` when no other thread would spin.
    over: Option<Arc<AtomicBool>>,
}

impl KeepAwake {
    /// The longest a thread spins.
    const LONGEST: Duration = Duration::from_micros(200);

    fn new() -> KeepAwake {
        KeepAwake::for_at_most(Self::LONGEST)
    }

    /// Spinners on all but one of the pool's threads, until the guard goes or `longest` from
    /// now. All but one: from inside the pool, the one that runs the serial part; from outside
    /// (where the caller runs it), one left asleep, so that the caller has a core of its own.
    fn for_at_most(longest: Duration) -> KeepAwake {
        let spinners = rayon::current_num_threads() - 1;
        if spinners == 0 {
            return KeepAwake { over: None };
        }
        let over = Arc::new(AtomicBool::new(false));
        // One deadline for all: a spinner that starts late stops with the others.
        let deadline = Instant::now().checked_add(longest);
        for _ in 0..spinners {
            let over = Arc::clone(&over);
            rayon::spawn(move || spin_until(&over, deadline));
        }
        KeepAwake { over: Some(over) }
    }
}

/// Spins until `over` is set or the `deadline` has passed (`None`: no deadline).
fn spin_until(over: &AtomicBool, deadline: Option<Instant>) {
    // The clock is read every 64 spins (a read costs tens of spins).
    for spin in 0u32.. {
        if over.load(Ordering::Acquire) || (spin % 64 == 0 && deadline.is_some_and(|d| Instant::now() > d)) {
            return;
        }
        core::hint::spin_loop();
    }
}

impl Drop for KeepAwake {
    fn drop(&mut self) {
        if let Some(over) = &self.over {
            over.store(true, Ordering::Release);
        }
    }
}

/// The first error, in formation order, among the members' `outcome`s (all reset to `Ok`).
fn first_error(
    members: &mut [Member],
    outcome: impl Fn(&mut Member) -> &mut Result<(), SimError>,
) -> Result<(), SimError> {
    members.iter_mut().map(|m| core::mem::replace(outcome(m), Ok(()))).collect::<Result<Vec<()>, _>>()?;
    Ok(())
}

/// Hands every member's events in `log` to `observer`, in formation order, and clears them.
fn replay(
    members: &mut [Member],
    log: impl Fn(&mut Member) -> &mut EventLog,
    observer: &mut dyn Observer,
) -> Result<(), SimError> {
    for m in members {
        for entry in log(m).entries.drain(..) {
            match entry {
                Logged::Event { t, robot, event } => observer.on_event(t, robot, &event)?,
                Logged::FrameSwitch { t, robot, world_pose } => {
                    observer.on_leader_frame_switch(t, robot, world_pose)?;
                }
            }
        }
    }
    Ok(())
}

/// The bodies near each robot of a formation (world indices, itself excepted), from a grid
/// query of its formation's longest reach plus the crowd's skin when the epoch began
/// ([`Crowd::hold_lists`]): a ring's query for the bodies within its reach needs only look
/// through its list.
#[derive(Debug, Default)]
pub(crate) struct NearLists {
    /// The epoch the lists were built in (`None`: never).
    epoch: Option<u64>,
    /// `starts[i]..starts[i + 1]` is robot `i`'s run of `entries` (0-based in the formation).
    starts: Vec<u32>,
    entries: Vec<u32>,
}

impl NearLists {
    /// The lists of the robots `robots` (world indices) in the snapshot `bodies` and its
    /// `grid`: the bodies within `reach` of each.
    fn rebuild(
        &mut self,
        epoch: u64,
        bodies: &[(Vec2, f64)],
        grid: &BodyGrid,
        robots: core::ops::Range<usize>,
        reach: f64,
    ) {
        self.epoch = Some(epoch);
        self.starts.clear();
        self.entries.clear();
        self.starts.push(0);
        for me in robots {
            let centre = bodies.get(me).map_or(Vec2::new(f64::NAN, f64::NAN), |b| b.0);
            let start = self.entries.len();
            grid.for_each_near(bodies, centre, reach, |j| {
                if j != me {
                    self.entries.push(j as u32);
                }
            });
            // Nearest first: a ray that hits a near body then skips the farther ones by a
            // bound, without their exact test (the order changes no reading).
            let distance = |j: &u32| {
                let d = bodies[*j as usize].0 - centre;
                d.dot(d)
            };
            self.entries[start..].sort_unstable_by(|i, j| distance(i).total_cmp(&distance(j)));
            self.starts.push(self.entries.len() as u32);
        }
    }

    /// Robot `i`'s list (0-based in the formation); `None` past the last robot.
    pub(crate) fn of(&self, i: usize) -> Option<&[u32]> {
        let (start, end) = (*self.starts.get(i)?, *self.starts.get(i + 1)?);
        self.entries.get(start as usize..end as usize)
    }
}

/// What a formation told its observer during one phase, kept for the crowd's observer.
#[derive(Debug, Default)]
struct EventLog {
    entries: Vec<Logged>,
}

#[derive(Debug)]
enum Logged {
    Event { t: f64, robot: usize, event: String },
    FrameSwitch { t: f64, robot: usize, world_pose: Pose },
}

impl Observer for EventLog {
    fn on_event(&mut self, t: f64, robot: usize, event: &str) -> std::io::Result<()> {
        self.entries.push(Logged::Event { t, robot, event: event.to_owned() });
        Ok(())
    }

    fn on_leader_frame_switch(&mut self, t: f64, robot: usize, world_pose: Pose) -> std::io::Result<()> {
        self.entries.push(Logged::FrameSwitch { t, robot, world_pose });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::bench::w2_formation;
    use crate::scenario::load_text;

    /// A period's serial part keeps all but one thread of the pool spinning, none on one
    /// thread. The spinners end when the guard goes (with no deadline to end them), and by their
    /// deadline when it never does: every thread of the pool then runs a job of `broadcast`,
    /// which would wait for ever on a spinner that did not end (hence the 60 s watch, a
    /// deadlock's bound, not a speed).
    #[test]
    fn the_pool_is_kept_awake_until_the_guard_goes() {
        let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
        assert!(pool(1).install(KeepAwake::new).over.is_none());
        let pool = Arc::new(pool(3));
        let all_run_a_job = |pool: &Arc<rayon::ThreadPool>| {
            let (tx, rx) = std::sync::mpsc::channel();
            let pool = Arc::clone(pool);
            std::thread::spawn(move || tx.send(pool.broadcast(|c| c.index())));
            rx.recv_timeout(Duration::from_secs(60)).expect("every thread of the pool free")
        };
        let awake = pool.install(|| KeepAwake::for_at_most(Duration::MAX));
        let over = Arc::clone(awake.over.as_ref().unwrap());
        drop(awake);
        assert_eq!(all_run_a_job(&pool), vec![0, 1, 2]);
        // A thread runs its own queued jobs before a broadcast's, and a spinner's `over` goes
        // when it ends: both spinners have run and ended.
        assert_eq!(Arc::strong_count(&over), 1, "every spinner has ended");
        core::mem::forget(pool.install(|| KeepAwake::for_at_most(Duration::from_millis(1))));
        assert_eq!(all_run_a_job(&pool), vec![0, 1, 2]);
        spin_until(&AtomicBool::new(false), Instant::now().checked_add(Duration::from_micros(50)));
        spin_until(&AtomicBool::new(true), None);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Lists built from one snapshot, then every body moved by less than `3·skin/8` (some by
        /// nearly that, toward the robot, from just outside its list's reach): each robot's
        /// listed query finds exactly the bodies its grid query finds.
        #[test]
        fn near_lists_find_what_the_grid_finds_while_they_hold(
            raw in proptest::collection::vec((-30.0..30.0f64, -30.0..30.0f64, 0.05..1.0f64), 2..40),
            moves in proptest::collection::vec((-1.0..1.0f64, -1.0..1.0f64), 40),
            rim in proptest::collection::vec((-3.2..3.2f64, 0.0..1.0f64), 8),
            reach in 0.5..12.0f64,
            skin_per_reach in 0.01..0.5f64,
        ) {
            let skin = skin_per_reach * reach;
            let q = 0.375 * skin;
            let mut bodies: Vec<(Vec2, f64)> = raw.iter().map(|&(x, y, r)| (Vec2::new(x, y), r)).collect();
            // Bodies on the rim of robot 0's list (reach + skin + r from it), about to come in.
            let p0 = bodies[0].0;
            for &(angle, r) in &rim {
                let r = 0.05 + r;
                bodies.push((p0 + Vec2::from_angle(angle) * ((reach + skin + r) * (1.0 + 1e-12)), r));
            }
            let robots = 0..bodies.len().min(12);
            let mut grid = BodyGrid::new();
            grid.rebuild(&bodies, reach);
            let mut lists = NearLists::default();
            lists.rebuild(1, &bodies, &grid, robots.clone(), reach + skin);
            // Every body moves by less than q; the rim bodies straight in, by nearly q, and
            // robot 0 toward them too (a pair closing by nearly 2q).
            let n = bodies.len();
            for (k, (c, _)) in bodies.iter_mut().enumerate() {
                let step = if k >= n - rim.len() {
                    (p0 - *c) * (q * (1.0 - 1e-9) / (p0 - *c).norm())
                } else {
                    let (dx, dy) = moves[k % moves.len()];
                    Vec2::new(dx, dy) * (q * 0.7)
                };
                *c = *c + step;
            }
            grid.rebuild(&bodies, reach);
            for me in robots {
                let centre = bodies[me].0;
                let (mut by_grid, mut by_list) = (Vec::new(), Vec::new());
                grid.for_each_near(&bodies, centre, reach, |j| if j != me { by_grid.push(j) });
                grid.for_each_listed_near(&bodies, lists.of(me).unwrap(), centre, reach, |j| by_list.push(j));
                by_grid.sort_unstable();
                by_list.sort_unstable();
                prop_assert_eq!(by_grid, by_list, "robot {}", me);
            }
        }
    }

    /// An intruding pair driving through formation 0 of W2 (its bodies in and out of the rings,
    /// the lists' epochs turning over), between two of its robots or through one: with the near
    /// lists and contact candidates, every period's poses, commands, errors and events (contacts
    /// across formations among them) are those of the grid's queries, bit for bit.
    #[test]
    fn near_lists_give_the_grid_queries_bits() {
        for x in [214.0, 213.4] {
            near_lists_give_the_grid_queries_bits_with_an_intruder_at(x);
        }
    }

    fn near_lists_give_the_grid_queries_bits_with_an_intruder_at(x: f64) {
        let steps = 600;
        let intruder = || {
            let text = format!(
                r#"
name = "intruder"
duration = {duration:?}
dt = 0.01
seed = 0
[leader]
mode = "scripted"
start = [{x:?}, 8.0, {phi:?}]
commands = [[0.0, 1.0, 0.0]]
[formation]
followers = 1
spacing = 2.0
side = "right"
[sensing]
range = {{ mounts = [0.0, 1.5707963267948966, -1.5707963267948966, 3.141592653589793], max_range = 12.0, detect_robots = true }}
"#,
                duration = steps as f64 * 0.01,
                phi = -core::f64::consts::FRAC_PI_2,
            );
            let mut s = load_text(&text, &[], None).unwrap().0;
            s.wall = w2_formation(0, steps).unwrap().wall;
            s
        };
        let crowd = || {
            let formations =
                vec![w2_formation(0, steps).unwrap(), w2_formation(1, steps).unwrap(), intruder()];
            Crowd::new(formations).unwrap()
        };
        #[derive(Default)]
        struct Seen(Vec<u64>, Vec<String>);
        impl Observer for Seen {
            fn on_step(&mut self, view: &StepView<'_>) -> std::io::Result<()> {
                for r in view.robots {
                    self.0.extend(
                        [r.pose.x, r.pose.y, r.pose.phi, r.command.v, r.command.omega].map(f64::to_bits),
                    );
                }
                for e in view.errors {
                    self.0.extend(
                        [e.d_err, e.beta_err, e.gamma, e.wall_err].map(|x| x.map_or(1, f64::to_bits)),
                    );
                }
                Ok(())
            }
            fn on_event(&mut self, t: f64, robot: usize, event: &str) -> std::io::Result<()> {
                self.1.push(format!("{t:?} {robot} {event}"));
                Ok(())
            }
        }
        let (mut with, mut without) = (crowd(), crowd());
        (without.skin, without.lists_hold) = (0.0, false);
        let (mut seen_with, mut seen_without) = (Seen::default(), Seen::default());
        let mut held = 0;
        while !with.is_done() {
            with.step(&mut seen_with).unwrap();
            without.step(&mut seen_without).unwrap();
            held += u64::from(with.lists_hold);
            assert!(!without.lists_hold);
        }
        assert_eq!(seen_with.0, seen_without.0);
        assert_eq!(seen_with.1, seen_without.1);
        assert_eq!(with.metrics(), without.metrics());
        // Contacts across formations (its bodies and theirs overlap on the way through).
        assert!(with.metrics().cross_formation_collisions > 0, "{x}");
        // The lists were used in nearly every period, over several epochs.
        assert!(held >= steps - 1 && with.epoch >= 4, "{held} {}", with.epoch);
    }
}
