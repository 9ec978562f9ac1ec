//! Stage one: serde structs that mirror the scenario file key for key.
//!
//! These types accept anything of the right shape; [`RawScenario::validate`] checks ranges and
//! the keys that depend on the leader's mode. Integers are `i64`, as TOML has them, so that a
//! negative or huge count is reported by validation with its key and range rather than as a
//! serde type error. Keys whose default depends on other keys, and the servo keys (which are
//! an error in scripted mode), are `Option`s here; their defaults are in their docs and are
//! filled in by validation.
//!
//! The doc comments here become the descriptions of `scenario.schema.json`.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::raw_sensing::RawSensing;

/// Body radius of every robot unless given, length unit.
pub const DEFAULT_BODY_RADIUS: f64 = 0.5;
/// Default servo speed `v_0`, length/s.
pub const DEFAULT_SPEED: f64 = 1.0;
/// Default look-ahead `ℓ`, length.
pub const DEFAULT_LOOKAHEAD: f64 = 0.5;
/// Default servo gain `k`, 1/s.
pub const DEFAULT_GAIN: f64 = 2.0;
/// Default slow-down `α`, 1/length.
pub const DEFAULT_SLOWDOWN: f64 = 0.5;
/// Default number of wall points in the fit `m`.
pub const DEFAULT_FIT_POINTS: i64 = 300;
/// Default refit period, control steps.
pub const DEFAULT_REFIT_EVERY: i64 = 5;
/// Default `τ_1`, seconds.
pub const DEFAULT_FRAME_TAU1: f64 = 2.0;
/// Default `τ_2`, seconds·length.
pub const DEFAULT_FRAME_TAU2: f64 = 0.0;
/// Default shortest frame period, seconds.
pub const DEFAULT_FRAME_MIN: f64 = 0.2;
/// Default longest frame period, seconds.
pub const DEFAULT_FRAME_MAX: f64 = 4.0;
/// Default wall sensor range, as a multiple of the wall distance.
pub const DEFAULT_SENSOR_RANGE_FACTOR: f64 = 3.0;
/// Default time without wall contact before backtracking, seconds.
pub const DEFAULT_LOST_CONTACT_TIME: f64 = 1.0;
/// Default `leader.keep_going`, in units of `leader.wall_distance`.
pub const DEFAULT_KEEP_GOING_FACTOR: f64 = 3.0;
/// Default follower gains `a, b, c` of eq. (9).
pub const DEFAULT_GAINS: [f64; 3] = [2.0, 1.0, 2.0];
/// Default longest settle time, seconds (at most half the duration).
pub const DEFAULT_SETTLE_TIME: f64 = 30.0;
/// Default metric tolerance.
pub const DEFAULT_TOLERANCE: f64 = 1e-3;

/// A swath scenario file (TOML). Lengths are in the scenario's length unit (the paper's own
/// unit for its examples), times in seconds, angles in radians counter-clockwise from +x.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(
    title = "swath scenario",
    extend("if" = {
        "properties": { "leader": { "properties": { "mode": { "const": "servo" } } } }
    }, "then" = { "required": ["wall"] })
)]
pub struct RawScenario {
    /// Name of the scenario, used in reports.
    #[schemars(length(min = 1))]
    pub name: String,
    /// Simulated time, seconds; > 0.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub duration: f64,
    /// Control period (commands are held over it), seconds; > 0 and <= duration. The run has
    /// round(duration / dt) steps, at most 10^9.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub dt: f64,
    /// Seed of the scenario's random generator; integer >= 0. Default 0.
    #[serde(default)]
    #[schemars(range(min = 0))]
    pub seed: i64,
    /// Record every n-th control step; integer >= 1. Default 1 (every step).
    #[serde(default = "default_record_every")]
    #[schemars(range(min = 1, max = 4294967295u32))]
    pub record_every: i64,
    /// Motion model: "exact" (default: the exact arc of the held command, DESIGN.md §2) or
    /// "euler" (one forward Euler step of eq. (1) per period; for reproducing simulations that
    /// integrated that way, such as the paper's: docs/peaks.md).
    #[serde(default, skip_serializing_if = "RawIntegration::is_exact")]
    pub integration: RawIntegration,
    /// The wall. Optional when the leader is scripted; required for leader.mode = "servo".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "RawWall")]
    pub wall: Option<RawWall>,
    /// The leader R_1.
    pub leader: RawLeader,
    /// The followers R_2 … R_{n+1}, each beside its predecessor.
    pub formation: RawFormation,
    /// Differential-drive limits. Absent: commands are applied without limits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "RawActuators")]
    pub actuators: Option<RawActuators>,
    /// How the summary metrics are measured. Optional.
    #[serde(default)]
    pub metrics: RawMetrics,
    /// Sensing, communication and odometry models. Optional: absent, everything is ideal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "RawSensing")]
    pub sensing: Option<RawSensing>,
    /// Faults injected during the run: `[[faults]]` tables with t, robot and kind. Optional.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<RawFault>,
    /// Coverage measurement: every robot's tool and the raster. Optional: absent, coverage is
    /// measured with the defaults of its keys.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "RawCoverage")]
    pub coverage: Option<RawCoverage>,
    /// A coverage mission over a closed field boundary. Optional: absent, the leader servoes
    /// the wall for the whole run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "RawMission")]
    pub mission: Option<RawMission>,
}

/// Where coverage is judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RawRegion {
    /// No region of interest: only covered and overlap areas are reported.
    #[default]
    None,
    /// The inside of the wall's closed parts (even-odd: a field minus its holes).
    Wall,
}

/// Coverage measurement (`[coverage]`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawCoverage {
    /// Measure coverage (and write coverage.pgm). Default true.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "bool")]
    pub enabled: Option<bool>,
    /// Width of every robot's tool across its heading, length; > 0. Default formation.spacing
    /// (neighbouring tools abut), or twice leader.radius without followers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0))]
    pub tool_width: Option<f64>,
    /// Side of a raster cell, length; in [tool_width / 1000, tool_width]. Default tool_width / 20.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0))]
    pub cell: Option<f64>,
    /// Region of interest: "none" or "wall" (the inside of the wall's closed parts). Default "none".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "RawRegion")]
    pub region: Option<RawRegion>,
}

/// What a mission does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RawMissionKind {
    /// Cover a closed field: laps inward along the boundary, then back-and-forth passes over
    /// the core.
    Field,
}

/// When the next lap would fold (`mission.fold_test`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RawFoldTest {
    /// The next lap's inward offset would exceed the smallest radius of curvature of the last
    /// lap's inner track (`b²/a` for an ellipse's boundary), or it would not fit across the
    /// core. For smooth boundaries.
    Curvature,
    /// Only the width: the next lap would not fit across the core (twice its inward offset
    /// beyond the core's narrowest width). For polygonal boundaries, whose corners have radius
    /// 0 (the curvature test would refuse every second lap) while inward offsets of their
    /// straight sides only shrink.
    Width,
}

/// A coverage mission (`[mission]`): needs a servoing leader, a closed wall and coverage on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawMission {
    /// "field".
    pub kind: RawMissionKind,
    /// Width by which each lap's or pass's swath overlaps the previous one, length; >= 0 and
    /// < coverage.tool_width and < formation.spacing. Default 0 (swaths abut): a margin against
    /// odometry drift.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("minimum" = 0))]
    pub overlap: Option<f64>,
    /// Most laps before the passes, integer in 1..=1000. Default 1000: laps go on inward until
    /// the next would fold (its inward offset beyond the last lap's inner track's smallest
    /// radius of curvature) or until this many.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "i64", range(min = 1, max = 1000))]
    pub max_laps: Option<i64>,
    /// When the next lap would fold: "curvature" (default) or "width".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "RawFoldTest")]
    pub fold_test: Option<RawFoldTest>,
}

/// What breaks in a fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RawFaultKind {
    /// The robot's motors stop: its applied command is (0, 0) from then on (and its message says so).
    Stop,
    /// The robot's sensor dies: a follower's relative sensor toward its predecessor, or the
    /// leader's wall sensors, return nothing from then on.
    Sensor,
    /// The link from the robot to its follower delivers nothing from then on.
    Link,
}

/// One injected fault.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawFault {
    /// When it happens, seconds; >= 0.
    #[schemars(extend("minimum" = 0))]
    pub t: f64,
    /// Which robot (1 is the leader); in 1..=followers + 1.
    #[schemars(range(min = 1))]
    pub robot: i64,
    /// "stop", "sensor" or "link".
    pub kind: RawFaultKind,
}

fn default_record_every() -> i64 {
    1
}

/// The wall the leader follows, tagged by `shape`. Lengths in the length unit.
// `Deserialize` is written by hand (below) so that an error inside the table names its key
// (`wall.radius: invalid type: …`): serde's derive for internally tagged enums buffers the
// table and loses both the key and the position.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
#[serde(tag = "shape", rename_all = "lowercase", deny_unknown_fields)]
pub enum RawWall {
    /// An axis-aligned ellipse: (cx + a cos t, cy + b sin t).
    Ellipse {
        /// Centre [cx, cy], length.
        center: [f64; 2],
        /// Semi-axes [a, b] along x and y, length; each > 0.
        semi_axes: [f64; 2],
    },
    /// The graph y = offset + amplitude · sin(frequency · x) for x in x_range.
    Sine {
        /// Mean height, length.
        offset: f64,
        /// Amplitude A, length.
        amplitude: f64,
        /// Angular frequency f, radians per length unit.
        frequency: f64,
        /// [x0, x1] with x0 < x1, length.
        x_range: [f64; 2],
    },
    /// Straight segments through the points, in order.
    Polyline {
        /// Vertices [[x, y], ...], length.
        points: Vec<[f64; 2]>,
        /// Whether the last point joins the first. Default false.
        #[serde(default)]
        closed: bool,
    },
    /// A circle.
    Circle {
        /// Centre [cx, cy], length.
        center: [f64; 2],
        /// Radius, length; > 0.
        radius: f64,
    },
    /// Several walls at once (a wall with a gap, a room with a pillar): parts = [{ shape = … }, …],
    /// at least one, none of them composite.
    Composite {
        /// The parts, each a wall table.
        parts: Vec<RawWall>,
    },
}

const SHAPES: &str = "`ellipse`, `sine`, `polyline`, `circle`, `composite`";

impl<'de> Deserialize<'de> for RawWall {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let table = toml::Table::deserialize(deserializer)?;
        RawWall::from_table(table).map_err(serde::de::Error::custom)
    }
}

impl RawWall {
    /// The wall from its table, with the same rules as serde's derive (tag `shape`, unknown
    /// keys refused, `closed` defaults to false); messages start with the dotted key.
    fn from_table(mut table: toml::Table) -> Result<RawWall, String> {
        let shape = match table.remove("shape") {
            Some(toml::Value::String(shape)) => shape,
            Some(other) => {
                return Err(format!(
                    "wall.shape: invalid type: {}, expected one of {SHAPES}",
                    other.type_str()
                ));
            }
            None => return Err(format!("wall.shape: missing, expected one of {SHAPES}")),
        };
        let keys: &[&str] = match shape.as_str() {
            "ellipse" => &["center", "semi_axes"],
            "sine" => &["offset", "amplitude", "frequency", "x_range"],
            "polyline" => &["points", "closed"],
            "circle" => &["center", "radius"],
            "composite" => &["parts"],
            other => {
                return Err(format!(
                    "wall.shape: unknown variant `{}`, expected one of {SHAPES}",
                    other.escape_debug()
                ));
            }
        };
        if let Some(unknown) = table.keys().find(|k| !keys.contains(&k.as_str())) {
            let expected: Vec<String> = keys.iter().map(|k| format!("`{k}`")).collect();
            return Err(format!(
                "wall.{0}: unknown field `{0}` for shape = \"{shape}\", expected one of {1}",
                unknown.escape_debug(),
                expected.join(", ")
            ));
        }
        let mut field = Fields(table);
        Ok(match shape.as_str() {
            "ellipse" => RawWall::Ellipse {
                center: field.required("center")?,
                semi_axes: field.required("semi_axes")?,
            },
            "sine" => RawWall::Sine {
                offset: field.required("offset")?,
                amplitude: field.required("amplitude")?,
                frequency: field.required("frequency")?,
                x_range: field.required("x_range")?,
            },
            "polyline" => RawWall::Polyline {
                points: field.required("points")?,
                closed: field.optional("closed")?.unwrap_or(false),
            },
            "composite" => RawWall::Composite { parts: field.required("parts")? },
            _ => RawWall::Circle { center: field.required("center")?, radius: field.required("radius")? },
        })
    }
}

/// The remaining keys of a wall table, taken one by one.
struct Fields(toml::Table);

impl Fields {
    fn optional<T: serde::de::DeserializeOwned>(&mut self, key: &str) -> Result<Option<T>, String> {
        self.0
            .remove(key)
            .map(|value| {
                value.try_into().map_err(|e: toml::de::Error| format!("wall.{key}: {}", e.message()))
            })
            .transpose()
    }

    fn required<T: serde::de::DeserializeOwned>(&mut self, key: &str) -> Result<T, String> {
        self.optional(key)?.ok_or_else(|| format!("wall.{key}: missing field `{key}`"))
    }
}

/// Which side: of the leader for the wall, of the predecessor for a follower (seen along its
/// heading).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum RawSide {
    /// On the left.
    Left,
    /// On the right.
    Right,
}

/// How the leader moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum RawLeaderMode {
    /// Terrain servoing along the wall (paper section 3): the servo keys apply.
    Servo,
    /// Open-loop commands from `commands`.
    Scripted,
}

/// The leader. The servo keys (wall_side … backtrack_speed) apply only to mode = "servo" and
/// are an error with mode = "scripted"; `commands` applies only to mode = "scripted".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("if" = { "properties": { "mode": { "const": "servo" } } },
    "then" = { "required": ["wall_side", "wall_distance"], "not": { "required": ["commands"] } },
    "else" = {
        "required": ["commands"],
        "propertyNames": { "enum": ["mode", "start", "radius", "commands"] }
    }))]
pub struct RawLeader {
    /// "servo" (follow the wall) or "scripted" (follow `commands`).
    pub mode: RawLeaderMode,
    /// Initial world pose [x, y, phi]: length, length, radians.
    pub start: [f64; 3],
    /// Body radius, length; > 0. Default 0.5.
    #[serde(default = "default_body_radius")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub radius: f64,

    /// Servo: side of the leader the wall is on, seen along its heading. Required in servo mode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "RawSide")]
    pub wall_side: Option<RawSide>,
    /// Servo: distance d_w to keep from the wall, length; > 0. Required in servo mode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0))]
    pub wall_distance: Option<f64>,
    /// Servo: nominal speed v_0 of the virtual vehicle, length/s; > 0. Default 1.0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0, "default" = DEFAULT_SPEED))]
    pub speed: Option<f64>,
    /// Servo: look-ahead ℓ of the reference point x_L = x + ℓ (cos φ, sin φ), length; > 0.
    /// Default 0.5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0, "default" = DEFAULT_LOOKAHEAD))]
    pub lookahead: Option<f64>,
    /// Servo: gain k of eq. (13), 1/s; > 0. Default 2.0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0, "default" = DEFAULT_GAIN))]
    pub gain: Option<f64>,
    /// Servo: slow-down α in v_T = v_0 exp(−α ρ_L), 1/length; >= 0. Default 0.5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("minimum" = 0, "default" = DEFAULT_SLOWDOWN))]
    pub slowdown: Option<f64>,
    /// Servo: number m of recent wall points in the quadratic fit; integer in 3..=100000.
    /// Default 300.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "i64", range(min = 3, max = 100000), extend("default" = DEFAULT_FIT_POINTS))]
    pub fit_points: Option<i64>,
    /// Servo: refit the wall every n control steps; integer >= 1. Default 5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(
        with = "i64",
        range(min = 1, max = 4294967295u32),
        extend("default" = DEFAULT_REFIT_EVERY)
    )]
    pub refit_every: Option<i64>,
    /// Servo: τ_1 of the frame period Δt = clamp(τ_1 − τ_2 |a|, frame_min, frame_max),
    /// seconds; > 0. Default 2.0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0, "default" = DEFAULT_FRAME_TAU1))]
    pub frame_tau1: Option<f64>,
    /// Servo: τ_2 of the frame period (shortens it where the fitted curvature |a| is high),
    /// seconds·length; >= 0. Default 0.0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("minimum" = 0, "default" = DEFAULT_FRAME_TAU2))]
    pub frame_tau2: Option<f64>,
    /// Servo: shortest frame period, seconds; > 0. Default 0.2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0, "default" = DEFAULT_FRAME_MIN))]
    pub frame_min: Option<f64>,
    /// Servo: longest frame period, seconds; >= frame_min. Default 4.0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0, "default" = DEFAULT_FRAME_MAX))]
    pub frame_max: Option<f64>,
    /// Servo: range of the wall sensors, length; > wall_distance. Default 3 × wall_distance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0))]
    pub wall_sensor_range: Option<f64>,
    /// Servo: time without any wall return before contact counts as lost, seconds; > 0.
    /// Default 1.0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(
        with = "f64",
        extend("exclusiveMinimum" = 0, "default" = DEFAULT_LOST_CONTACT_TIME)
    )]
    pub lost_contact_time: Option<f64>,
    /// Servo: outlier gate of the wall fit, length; >= 0 (0: plain least squares). Points
    /// farther from a first fit than this and than three robust standard deviations are left
    /// out of the refit. Default wall_distance / 10.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("minimum" = 0))]
    pub fit_gate: Option<f64>,
    /// Servo: distance to keep going along the last fitted path after contact is lost, before
    /// reversing (crosses gaps shorter than this), length; >= 0. Default 3 × wall_distance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("minimum" = 0))]
    pub keep_going: Option<f64>,
    /// Servo: speed while backtracking along the recorded track, length/s; > 0.
    /// Default speed / 2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0))]
    pub backtrack_speed: Option<f64>,

    /// Scripted: commands [[t, v, omega], ...] (s, length/s, rad/s), each held from its time t
    /// to the next one's; t strictly increasing, the first t = 0, at least one entry.
    /// Required in scripted mode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "Vec<[f64; 3]>", length(min = 1))]
    pub commands: Option<Vec<[f64; 3]>>,
}

fn default_body_radius() -> f64 {
    DEFAULT_BODY_RADIUS
}

impl RawLeader {
    /// The servo keys that are present, by name.
    pub(crate) fn servo_keys_present(&self) -> impl Iterator<Item = &'static str> {
        [
            ("wall_side", self.wall_side.is_some()),
            ("wall_distance", self.wall_distance.is_some()),
            ("speed", self.speed.is_some()),
            ("lookahead", self.lookahead.is_some()),
            ("gain", self.gain.is_some()),
            ("slowdown", self.slowdown.is_some()),
            ("fit_points", self.fit_points.is_some()),
            ("refit_every", self.refit_every.is_some()),
            ("frame_tau1", self.frame_tau1.is_some()),
            ("frame_tau2", self.frame_tau2.is_some()),
            ("frame_min", self.frame_min.is_some()),
            ("frame_max", self.frame_max.is_some()),
            ("wall_sensor_range", self.wall_sensor_range.is_some()),
            ("lost_contact_time", self.lost_contact_time.is_some()),
            ("keep_going", self.keep_going.is_some()),
            ("fit_gate", self.fit_gate.is_some()),
            ("backtrack_speed", self.backtrack_speed.is_some()),
        ]
        .into_iter()
        .filter_map(|(key, present)| present.then_some(key))
    }
}

/// The followers: R_{i+1} keeps `spacing` beside R_i, on `side`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawFormation {
    /// Number of followers; integer in 0..=1000 (0: the leader alone).
    #[schemars(range(min = 0, max = 1000))]
    pub followers: i64,
    /// Desired distance L between a robot and its predecessor, length; > 0.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub spacing: f64,
    /// Side of its predecessor each follower keeps, seen along the predecessor's heading.
    /// Default: away from the wall (wall_side "left" gives "right" and vice versa); "right" for
    /// a scripted leader.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "RawSide")]
    pub side: Option<RawSide>,
    /// Gains of the follower law, paper eq. (9). Default { a = 2, b = 1, c = 2 }.
    #[serde(default)]
    pub gains: RawGains,
    /// Body radius of every follower, length; > 0. Default 0.5.
    #[serde(default = "default_body_radius")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub radius: f64,
    /// Start offsets [[dx, dy, dphi], ...] (length, length, radians), one per follower in order,
    /// at most `followers` entries (missing ones are zero). Each is added to the follower's
    /// equilibrium pose, expressed in its predecessor's body frame (x forward, y left).
    #[serde(default)]
    pub initial_offsets: Vec<[f64; 3]>,
}

/// Positive gains of the follower law, paper eq. (9).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawGains {
    /// Bearing gain a, 1/s; > 0. Default 2.
    #[serde(default = "default_gain_a")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub a: f64,
    /// Distance gain b, 1/length²; > 0. Default 1.
    #[serde(default = "default_gain_b")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub b: f64,
    /// Relative-heading damping c, 1/s; > 0. Default 2.
    #[serde(default = "default_gain_c")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub c: f64,
}

impl Default for RawGains {
    fn default() -> Self {
        RawGains { a: default_gain_a(), b: default_gain_b(), c: default_gain_c() }
    }
}

fn default_gain_a() -> f64 {
    DEFAULT_GAINS[0]
}
fn default_gain_b() -> f64 {
    DEFAULT_GAINS[1]
}
fn default_gain_c() -> f64 {
    DEFAULT_GAINS[2]
}

/// The motion model of `integration`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RawIntegration {
    /// The exact arc of the held command.
    #[default]
    Exact,
    /// One forward Euler step of eq. (1) per control period.
    Euler,
}

impl RawIntegration {
    fn is_exact(&self) -> bool {
        *self == RawIntegration::Exact
    }
}

/// How wheel speeds beyond the limit are brought back.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RawSaturation {
    /// Clip each wheel on its own (changes the curvature of the motion).
    PerWheel,
    /// Scale both wheels by one factor, keeping the curvature v/ω.
    #[default]
    KeepCurvature,
}

/// A real robot's drive, whose figures become the defaults of `[actuators]` (in metres).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RawActuatorPreset {
    /// Khepera I/II (K-Team): wheel base 53 mm, wheel speed up to 1 m/s.
    Khepera2,
    /// Khepera III (K-Team): wheel base 88.41 mm, wheel speed up to 0.5 m/s.
    Khepera3,
}

/// Differential-drive limits applied to every robot's commands.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawActuators {
    /// A robot whose published figures fill the keys left out (lengths in metres):
    /// "khepera2" or "khepera3". Without a preset, wheel_base and max_wheel_speed are required.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "RawActuatorPreset")]
    pub preset: Option<RawActuatorPreset>,
    /// Distance between the wheels b, length; > 0. Wheel speeds are v ± ω b / 2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0))]
    pub wheel_base: Option<f64>,
    /// Largest wheel speed, length/s; > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0))]
    pub max_wheel_speed: Option<f64>,
    /// Largest change of a wheel's speed, length/s²; > 0. Default: no limit (or the preset's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0))]
    pub max_wheel_accel: Option<f64>,
    /// "per_wheel" or "keep_curvature". Default "keep_curvature".
    #[serde(default)]
    pub saturation: RawSaturation,
}

/// How the summary metrics are measured.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawMetrics {
    /// Time after which errors count as steady state, seconds; >= 0 and < duration.
    /// Default 30, or duration / 2 if smaller.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("minimum" = 0))]
    pub settle_time: Option<f64>,
    /// Error below which a robot counts as settled (length or radians); > 0. Default 1e-3.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "f64", extend("exclusiveMinimum" = 0, "default" = DEFAULT_TOLERANCE))]
    pub tolerance: Option<f64>,
}
