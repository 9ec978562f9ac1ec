//! Scenarios: TOML files, checked in two stages.
//!
//! Stage one, [`RawScenario`] and the other `Raw*` types, mirrors the file key for key (serde,
//! `deny_unknown_fields`, and the source of `scenario.schema.json`). Stage two,
//! [`RawScenario::validate`], checks every range and fills in defaults, giving a [`Scenario`]:
//! plain data that the simulator uses. Errors are [`ScenarioError`]s whose one-line message
//! names the dotted key and the allowed range (`formation.spacing = -1: must be > 0`).
//!
//! [`load`] reads a built-in ([`builtins`]) or a file, applies `key.path=value` overrides to
//! the parsed table before validation, and returns the scenario together with the TOML as run.
//!
//! ```
//! use swath_sim::scenario::{LeaderMode, Scenario, load};
//!
//! let (scenario, as_run) = load("straight-wall", &["formation.followers=3".into()], Some(7))?;
//! assert_eq!(scenario.formation.followers, 3);
//! assert_eq!(scenario.formation.initial_offsets.len(), 3);
//! assert_eq!(scenario.seed, 7);
//! assert!(matches!(scenario.leader.mode, LeaderMode::Servo(_)));
//! // The TOML as run reproduces the run.
//! assert_eq!(Scenario::from_toml_str(&as_run)?, scenario);
//! # Ok::<(), swath_sim::scenario::ScenarioError>(())
//! ```

mod error;
mod overrides;
mod raw;
mod raw_sensing;
mod validate;

use swath_core::follower::{FollowerGains, Side};
use swath_core::math::Pose;
use swath_core::servo::ServoParams;

pub use error::ScenarioError;
pub use raw::{
    RawActuatorPreset, RawActuators, RawCoverage, RawFault, RawFaultKind, RawFoldTest, RawFormation,
    RawGains, RawIntegration, RawLeader, RawLeaderMode, RawMetrics, RawMission, RawMissionKind, RawRegion,
    RawSaturation, RawScenario, RawSide, RawWall,
};
pub use raw_sensing::{
    RawLink, RawMount, RawOdometry, RawPlacedMount, RawPreset, RawRange, RawRelative, RawRelativeMode,
    RawResponse, RawSensing,
};
pub use validate::sensing::{MAX_MOUNTS, MAX_RAYS};
pub use validate::{MAX_FIT_POINTS, MAX_FOLLOWERS, MAX_STEPS};

pub use crate::actuators::Saturation;
pub use crate::motion::Integration;
pub use crate::sensing::SensingSpec;
use crate::wall::WallShape;

/// A validated scenario: everything the simulator needs, with defaults filled in.
///
/// Lengths are in the scenario's length unit, times in seconds, angles in radians
/// counter-clockwise from the world's +x axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Name of the scenario.
    pub name: String,
    /// Simulated time, seconds; > 0.
    pub duration: f64,
    /// Control period, seconds; commands are held over it. In (0, duration].
    pub dt: f64,
    /// Seed of the scenario's random generator.
    pub seed: u64,
    /// Record every n-th control step; >= 1.
    pub record_every: u32,
    /// Number of control steps, `round(duration / dt)`; in 1..=[`MAX_STEPS`].
    pub steps: u64,
    /// How poses advance over a period: exact arcs unless the scenario asks for Euler steps.
    pub integration: Integration,
    /// The wall, already checked by [`crate::wall::Wall::new`]. Always present for a servo leader.
    pub wall: Option<WallShape>,
    /// The leader R_1.
    pub leader: LeaderSpec,
    /// The followers.
    pub formation: FormationSpec,
    /// Differential-drive limits; `None`: commands are applied as computed.
    pub actuators: Option<ActuatorSpec>,
    /// How the summary metrics are measured.
    pub metrics: MetricsSpec,
    /// Sensing, communication and odometry models (`[sensing]`), presets resolved; ideal when
    /// the section is absent.
    pub sensing: SensingSpec,
    /// Faults injected during the run (`[[faults]]`), sorted by time.
    pub faults: Vec<Fault>,
    /// Coverage measurement (`[coverage]`); `None` when `coverage.enabled = false`.
    pub coverage: Option<crate::coverage::CoverageSpec>,
    /// The coverage mission (`[mission]`), if any.
    pub mission: Option<MissionSpec>,
}

/// A coverage mission over a closed field (`[mission] kind = "field"`), validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionSpec {
    /// Width by which each swath overlaps the previous one, length; in [0, tool width).
    pub overlap: f64,
    /// Most laps before the back-and-forth passes; in 1..=1000 (default 1000: as many as the
    /// fold test allows).
    pub max_laps: u32,
    /// When the next lap would fold (default [`FoldTest::Curvature`]).
    pub fold_test: FoldTest,
}

/// When the next lap of a field mission would fold (`mission.fold_test`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum FoldTest {
    /// Beyond the last lap's inner track's smallest radius of curvature, or too wide for the
    /// core: smooth boundaries.
    Curvature,
    /// Too wide for the core only: polygonal boundaries.
    Width,
}

/// A fault injected at a time: what a robustness study switches on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// When it starts, seconds.
    pub t: f64,
    /// The robot, 1-based (1 is the leader).
    pub robot: usize,
    /// What breaks.
    pub kind: FaultKind,
}

/// What breaks in a [`Fault`]; each lasts to the end of the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// The motors stop: the applied command is (0, 0).
    Stop,
    /// The robot's sensor dies: a follower's relative sensor, or the leader's wall sensors.
    Sensor,
    /// The link from the robot to its follower goes silent.
    Link,
}

impl FaultKind {
    /// The name used in `events.csv` (`fault:stop`, …).
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Stop => "fault:stop",
            FaultKind::Sensor => "fault:sensor",
            FaultKind::Link => "fault:link",
        }
    }
}

/// The leader R_1.
#[derive(Debug, Clone, PartialEq)]
pub struct LeaderSpec {
    /// Initial world pose (length, length, radians).
    pub start: Pose,
    /// Body radius, length; > 0.
    pub radius: f64,
    /// How it moves.
    pub mode: LeaderMode,
}

/// How the leader moves.
#[derive(Debug, Clone, PartialEq)]
pub enum LeaderMode {
    /// Terrain servoing along the wall (paper section 3).
    Servo(ServoSpec),
    /// Open-loop commands, sorted by strictly increasing time, the first at t = 0.
    Scripted(Vec<ScriptedCommand>),
}

/// One scripted command, held from `t` until the next command's `t` (or the end of the run).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScriptedCommand {
    /// Start time, seconds; >= 0.
    pub t: f64,
    /// Forward speed, length/s.
    pub v: f64,
    /// Turn rate, radians/s, counter-clockwise.
    pub omega: f64,
}

/// Parameters of terrain servoing (paper section 3, DESIGN.md §4): the leader's control law
/// exactly as `swath-core` takes it, and the range of its wall sensors.
#[derive(Debug, Clone, PartialEq)]
pub struct ServoSpec {
    /// The servo's parameters (units in [`ServoParams`]'s docs); `dt` is the scenario's. Ranges
    /// checked: d_w > 0 and below the wall's smallest radius of curvature on the robot's side;
    /// speed, lookahead, gain, frame_tau1, frame_min, backtrack_speed, lost_contact_time > 0;
    /// slowdown, frame_tau2, keep_going, fit_gate >= 0; fit_points in 3..=[`MAX_FIT_POINTS`];
    /// refit_every >= 1; frame_max >= frame_min.
    pub params: ServoParams,
    /// Range of the wall sensors, length; > `params.wall_distance`.
    pub wall_sensor_range: f64,
}

/// The followers R_2 … R_{n+1}.
#[derive(Debug, Clone, PartialEq)]
pub struct FormationSpec {
    /// Number of followers, in 0..=[`MAX_FOLLOWERS`].
    pub followers: usize,
    /// Desired distance L to the predecessor, length; > 0.
    pub spacing: f64,
    /// Side of its predecessor each follower keeps.
    pub side: Side,
    /// Gains of eq. (9), each > 0.
    pub gains: FollowerGains,
    /// Body radius of every follower, length; > 0.
    pub radius: f64,
    /// One offset per follower (length `followers`), added to its equilibrium pose in its
    /// predecessor's body frame (x forward, y left; length, length, radians).
    pub initial_offsets: Vec<Pose>,
}

/// Differential-drive limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorSpec {
    /// Wheel base b, length; > 0. Wheel speeds are `v ± ω b / 2`.
    pub wheel_base: f64,
    /// Largest wheel speed, length/s; > 0.
    pub max_wheel_speed: f64,
    /// Largest change of a wheel's speed, length/s²; `None`: unlimited.
    pub max_wheel_accel: Option<f64>,
    /// How too-fast wheel speeds are brought back.
    pub saturation: Saturation,
}

/// How the summary metrics are measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsSpec {
    /// Time after which errors count as steady state, seconds; in [0, duration).
    pub settle_time: f64,
    /// Error below which a robot counts as settled (length or radians); > 0.
    pub tolerance: f64,
}

impl Scenario {
    /// Parses and validates a scenario file's text.
    pub fn from_toml_str(text: &str) -> Result<Scenario, ScenarioError> {
        let raw: RawScenario = toml::from_str(text).map_err(|e| ScenarioError::from_toml(&e, text))?;
        raw.validate()
    }
}

impl TryFrom<&RawScenario> for Scenario {
    type Error = ScenarioError;
    fn try_from(raw: &RawScenario) -> Result<Scenario, ScenarioError> {
        raw.validate()
    }
}

static BUILTINS: [(&str, &str, &str); 16] = [
    (
        "paper-convex",
        "The paper's ellipse, followed from outside by a servoing leader and two followers",
        include_str!("../../../../scenarios/paper-convex.toml"),
    ),
    (
        "paper-nonconvex",
        "The paper's sine wall, followed from below by a servoing leader and two followers",
        include_str!("../../../../scenarios/paper-nonconvex.toml"),
    ),
    (
        "straight-wall",
        "A straight wall: the linearised follower rates hold exactly",
        include_str!("../../../../scenarios/straight-wall.toml"),
    ),
    (
        "pillar",
        "A rectangular box circled from outside: four convex corners, the lost-contact cycle",
        include_str!("../../../../scenarios/pillar.toml"),
    ),
    (
        "l-room",
        "An L-shaped room followed from inside: concave corners and one convex corner",
        include_str!("../../../../scenarios/l-room.toml"),
    ),
    (
        "wall-end",
        "An isolated straight wall: the leader rounds its end and follows the other side",
        include_str!("../../../../scenarios/wall-end.toml"),
    ),
    (
        "wall-gap",
        "A straight wall with a gap longer than the sensor range: the leader keeps going across",
        include_str!("../../../../scenarios/wall-gap.toml"),
    ),
    (
        "paper-convex-noisy",
        "paper-convex with the robotarium sensing preset, noisy relative sensing and messages",
        include_str!("../../../../scenarios/paper-convex-noisy.toml"),
    ),
    (
        "paper-nonconvex-noisy",
        "paper-nonconvex with the robotarium sensing preset, noisy relative sensing and messages",
        include_str!("../../../../scenarios/paper-nonconvex-noisy.toml"),
    ),
    (
        "khepera-ellipse",
        "The paper's ellipse in a Khepera arena (metres): Khepera IR ring and Khepera II drive",
        include_str!("../../../../scenarios/khepera-ellipse.toml"),
    ),
    (
        "paper-convex-limited",
        "paper-convex with a top wheel speed: peaks at the ends, outer follower only (docs/peaks.md)",
        include_str!("../../../../scenarios/paper-convex-limited.toml"),
    ),
    (
        "paper-nonconvex-limited",
        "paper-nonconvex with a top wheel speed: peaks on the convex parts (docs/peaks.md)",
        include_str!("../../../../scenarios/paper-nonconvex-limited.toml"),
    ),
    (
        "paper-convex-euler",
        "paper-convex with Euler steps: two angle-error peaks per lap at the ends (swath reproduce)",
        include_str!("../../../../scenarios/paper-convex-euler.toml"),
    ),
    (
        "paper-nonconvex-euler",
        "paper-nonconvex with Euler steps: peaks on the non-convex parts (swath reproduce)",
        include_str!("../../../../scenarios/paper-nonconvex-euler.toml"),
    ),
    (
        "field-ellipse",
        "Cover an elliptical field (40 × 25) with three robots: a lap along the boundary, then passes",
        include_str!("../../../../scenarios/field-ellipse.toml"),
    ),
    (
        "field-polygon",
        "Cover a non-convex (L-shaped) field of similar area with three robots",
        include_str!("../../../../scenarios/field-polygon.toml"),
    ),
];

/// The built-in scenarios: `(name, one-line description, TOML text)`, from `scenarios/*.toml`.
pub fn builtins() -> &'static [(&'static str, &'static str, &'static str)] {
    &BUILTINS
}

/// The TOML text of the built-in scenario `name`.
pub fn builtin(name: &str) -> Option<&'static str> {
    BUILTINS.iter().find(|b| b.0 == name).map(|b| b.2)
}

/// Loads a scenario: `source` is a built-in name (see [`builtins`]) or else a file path.
///
/// Each override `key.path=value` is applied in order to the parsed table before validation;
/// `value` is a TOML value (`3`, `"text"`, `[0.0, 1.0]`, `{ shape = "circle", ... }`) and
/// missing intermediate tables are created. `seed`, if given, then replaces `seed`.
///
/// Returns the scenario and the TOML as run: the table after overrides, serialised (without
/// the file's comments). Loading that text gives an equal scenario. Positions in
/// [`ScenarioError::Parse`] refer to the file when there are no overrides and no seed, and to
/// the TOML as run otherwise.
pub fn load(
    source: &str,
    overrides: &[String],
    seed: Option<u64>,
) -> Result<(Scenario, String), ScenarioError> {
    match builtin(source) {
        Some(text) => load_text(text, overrides, seed),
        None => {
            let text = std::fs::read_to_string(source).map_err(|e| ScenarioError::Read {
                path: source.into(),
                source: e,
                builtins: BUILTINS.map(|b| b.0).join(", "),
            })?;
            load_text(&text, overrides, seed)
        }
    }
}

/// [`load`] for a scenario's TOML text already in memory.
pub fn load_text(
    text: &str,
    overrides: &[String],
    seed: Option<u64>,
) -> Result<(Scenario, String), ScenarioError> {
    let mut table: toml::Table = toml::from_str(text).map_err(|e| ScenarioError::from_toml(&e, text))?;
    for arg in overrides {
        overrides::apply(&mut table, arg)?;
    }
    if let Some(seed) = seed {
        overrides::set_seed(&mut table, seed)?;
    }
    let as_run = toml::to_string(&table).map_err(|e| ScenarioError::Parse {
        line: None,
        column: None,
        key: None,
        message: format!("the scenario cannot be written back as TOML: {}", error::one_line(&e.to_string())),
    })?;
    // Without changes, parse the original so that error positions point into it.
    let unchanged = overrides.is_empty() && seed.is_none();
    let scenario = Scenario::from_toml_str(if unchanged { text } else { &as_run })?;
    Ok((scenario, as_run))
}

/// The JSON Schema of the scenario file (pretty JSON, ending with a newline): what is committed
/// as `scenario.schema.json`.
pub fn json_schema() -> String {
    let schema = schemars::schema_for!(RawScenario);
    let mut json = serde_json::to_string_pretty(&schema).expect("a JSON schema always serialises to JSON");
    json.push('\n');
    json
}
