//! Stage two: from [`RawScenario`] to [`Scenario`], checking every range.

use swath_core::follower::{FollowerGains, Side};
use swath_core::math::{Pose, Vec2};
use swath_core::servo::ServoParams;

use super::raw::*;
use super::{
    ActuatorSpec, Fault, FaultKind, FoldTest, FormationSpec, Integration, LeaderMode, LeaderSpec,
    MetricsSpec, MissionSpec, Saturation, Scenario, ScenarioError, ScriptedCommand, ServoSpec,
};
use crate::coverage::{CoverageSpec, MAX_TILES, TILE};
use crate::wall::{Wall, WallShape};

pub(super) mod sensing;

type Result<T> = core::result::Result<T, ScenarioError>;

/// Most control steps a run may have: a guard against `dt` typed in the wrong unit.
pub const MAX_STEPS: u64 = 1_000_000_000;
/// Most followers in a formation.
pub const MAX_FOLLOWERS: i64 = 1000;
/// Most wall points in the leader's fit.
pub const MAX_FIT_POINTS: i64 = 100_000;

/// What a number must satisfy besides being finite.
#[derive(Clone, Copy)]
enum Bound {
    Any,
    Positive,
    NonNegative,
}

impl Bound {
    fn holds(self, v: f64) -> bool {
        match self {
            Bound::Any => true,
            Bound::Positive => v > 0.0,
            Bound::NonNegative => v >= 0.0,
        }
    }

    fn describe(self) -> &'static str {
        match self {
            Bound::Any => "finite",
            Bound::Positive => "> 0",
            Bound::NonNegative => ">= 0",
        }
    }
}

/// `value` if it is finite and within `bound`, else an error naming `field`.
fn number(field: &str, value: f64, bound: Bound) -> Result<f64> {
    if !value.is_finite() {
        let allowed = match bound {
            Bound::Any => "finite".to_owned(),
            b => format!("finite and {}", b.describe()),
        };
        return Err(ScenarioError::out_of_range(field, value, allowed));
    }
    if !bound.holds(value) {
        return Err(ScenarioError::out_of_range(field, value, bound.describe()));
    }
    Ok(value)
}

/// Every entry of a fixed array finite, named `field[i]`.
fn finite_array<const N: usize>(field: &str, values: [f64; N]) -> Result<[f64; N]> {
    for (i, v) in values.iter().enumerate() {
        number(&format!("{field}[{i}]"), *v, Bound::Any)?;
    }
    Ok(values)
}

fn vec2(field: &str, v: [f64; 2]) -> Result<Vec2> {
    let [x, y] = finite_array(field, v)?;
    Ok(Vec2::new(x, y))
}

fn pose(field: &str, v: [f64; 3]) -> Result<Pose> {
    let [x, y, phi] = finite_array(field, v)?;
    Ok(Pose::new(x, y, phi))
}

/// `value` if it is in `lo..=hi`.
fn integer(field: &str, value: i64, lo: i64, hi: i64) -> Result<i64> {
    if (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(ScenarioError::out_of_range(field, value, format!("in {lo}..={hi}")))
    }
}

fn side(raw: RawSide) -> Side {
    match raw {
        RawSide::Left => Side::Left,
        RawSide::Right => Side::Right,
    }
}

impl RawScenario {
    /// Checks every range and fills in the defaults: stage two of loading.
    ///
    /// The first problem found is returned; keys are checked in file order (top level, wall,
    /// leader, formation, actuators, metrics).
    pub fn validate(&self) -> Result<Scenario> {
        if self.name.is_empty() {
            return Err(ScenarioError::out_of_range("name", "\"\"", "a non-empty string"));
        }
        let duration = number("duration", self.duration, Bound::Positive)?;
        let dt = number("dt", self.dt, Bound::Positive)?;
        if dt > duration {
            return Err(ScenarioError::out_of_range("dt", dt, format!("<= duration ({duration})")));
        }
        let ratio = duration / dt;
        if ratio > MAX_STEPS as f64 + 0.5 {
            return Err(ScenarioError::out_of_range(
                "dt",
                dt,
                format!(
                    ">= duration / {MAX_STEPS} = {} (at most {MAX_STEPS} steps)",
                    duration / MAX_STEPS as f64
                ),
            ));
        }
        // In 1..=MAX_STEPS: dt <= duration and the guard above.
        let steps = (ratio.round() as u64).max(1);
        let seed = integer("seed", self.seed, 0, i64::MAX)? as u64;
        let record_every = integer("record_every", self.record_every, 1, u32::MAX.into())? as u32;

        let wall = self.wall.as_ref().map(wall_shape).transpose()?;
        let built_wall = wall.as_ref().map(Wall::new).transpose()?;

        let leader = leader(&self.leader, built_wall.as_ref(), dt)?;
        let formation = formation(&self.formation, &leader)?;
        let actuators = self.actuators.as_ref().map(actuators).transpose()?;
        let metrics = metrics(&self.metrics, duration)?;
        let sensing = sensing::sensing(self.sensing.as_ref(), &leader, &formation, actuators.as_ref())?;
        let mut faults = self
            .faults
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let robots = formation.followers as i64 + 1;
                Ok(Fault {
                    t: number(&format!("faults[{k}].t"), f.t, Bound::NonNegative)?,
                    robot: integer(&format!("faults[{k}].robot"), f.robot, 1, robots)? as usize,
                    kind: match f.kind {
                        RawFaultKind::Stop => FaultKind::Stop,
                        RawFaultKind::Sensor => FaultKind::Sensor,
                        RawFaultKind::Link => FaultKind::Link,
                    },
                })
            })
            .collect::<Result<Vec<_>>>()?;
        faults.sort_by(|a, b| a.t.total_cmp(&b.t));
        let coverage = coverage(self.coverage.as_ref(), &leader, &formation, built_wall.as_ref())?;
        let mission = self
            .mission
            .as_ref()
            .map(|m| mission(m, &leader, &formation, coverage.as_ref(), built_wall.as_ref()))
            .transpose()?;

        Ok(Scenario {
            name: self.name.clone(),
            duration,
            dt,
            seed,
            record_every,
            steps,
            integration: match self.integration {
                RawIntegration::Exact => Integration::Exact,
                RawIntegration::Euler => Integration::Euler,
            },
            wall,
            leader,
            formation,
            actuators,
            metrics,
            sensing,
            faults,
            coverage,
            mission,
        })
    }
}

/// The wall's numbers checked for finiteness; its geometry is checked by [`Wall::new`].
fn wall_shape(raw: &RawWall) -> Result<WallShape> {
    Ok(match raw {
        RawWall::Ellipse { center, semi_axes } => WallShape::Ellipse {
            center: vec2("wall.center", *center)?,
            semi_axes: vec2("wall.semi_axes", *semi_axes)?,
        },
        RawWall::Sine { offset, amplitude, frequency, x_range } => {
            let [x0, x1] = finite_array("wall.x_range", *x_range)?;
            WallShape::Sine {
                offset: number("wall.offset", *offset, Bound::Any)?,
                amplitude: number("wall.amplitude", *amplitude, Bound::Any)?,
                frequency: number("wall.frequency", *frequency, Bound::Any)?,
                x_range: (x0, x1),
            }
        }
        RawWall::Polyline { points, closed } => WallShape::Polyline {
            points: points
                .iter()
                .enumerate()
                .map(|(i, p)| vec2(&format!("wall.points[{i}]"), *p))
                .collect::<Result<_>>()?,
            closed: *closed,
        },
        RawWall::Circle { center, radius } => WallShape::Circle {
            center: vec2("wall.center", *center)?,
            radius: number("wall.radius", *radius, Bound::Any)?,
        },
        RawWall::Composite { parts } => {
            WallShape::Composite { parts: parts.iter().map(wall_shape).collect::<Result<_>>()? }
        }
    })
}

fn leader(raw: &RawLeader, wall: Option<&Wall>, dt: f64) -> Result<LeaderSpec> {
    let start = pose("leader.start", raw.start)?;
    let radius = number("leader.radius", raw.radius, Bound::Positive)?;
    let mode = match raw.mode {
        RawLeaderMode::Servo => {
            if raw.commands.is_some() {
                return Err(ScenarioError::NotApplicable {
                    field: "leader.commands".into(),
                    reason: "only used when leader.mode = \"scripted\" (this leader is \"servo\")".into(),
                });
            }
            let Some(wall) = wall else {
                return Err(ScenarioError::Missing {
                    field: "wall".into(),
                    reason: "required when leader.mode = \"servo\" (the leader follows it)".into(),
                });
            };
            let servo = servo(raw, dt)?;
            check_fold(&servo, start, wall)?;
            LeaderMode::Servo(servo)
        }
        RawLeaderMode::Scripted => {
            if let Some(key) = raw.servo_keys_present().next() {
                return Err(ScenarioError::NotApplicable {
                    field: format!("leader.{key}"),
                    reason: "only used when leader.mode = \"servo\" (this leader is \"scripted\")".into(),
                });
            }
            LeaderMode::Scripted(commands(raw.commands.as_deref())?)
        }
    };
    Ok(LeaderSpec { start, radius, mode })
}

fn required<T: Copy>(field: &str, value: Option<T>) -> Result<T> {
    value.ok_or_else(|| ScenarioError::Missing {
        field: field.into(),
        reason: "required when leader.mode = \"servo\"".into(),
    })
}

fn servo(raw: &RawLeader, dt: f64) -> Result<ServoSpec> {
    let opt = |field: &str, value: Option<f64>, default: f64, bound: Bound| {
        number(field, value.unwrap_or(default), bound)
    };
    let wall_side = side(required("leader.wall_side", raw.wall_side)?);
    let wall_distance = number(
        "leader.wall_distance",
        required("leader.wall_distance", raw.wall_distance)?,
        Bound::Positive,
    )?;
    let speed = opt("leader.speed", raw.speed, DEFAULT_SPEED, Bound::Positive)?;
    let lookahead = opt("leader.lookahead", raw.lookahead, DEFAULT_LOOKAHEAD, Bound::Positive)?;
    let gain = opt("leader.gain", raw.gain, DEFAULT_GAIN, Bound::Positive)?;
    let slowdown = opt("leader.slowdown", raw.slowdown, DEFAULT_SLOWDOWN, Bound::NonNegative)?;
    let fit_points =
        integer("leader.fit_points", raw.fit_points.unwrap_or(DEFAULT_FIT_POINTS), 3, MAX_FIT_POINTS)?
            as usize;
    let refit_every =
        integer("leader.refit_every", raw.refit_every.unwrap_or(DEFAULT_REFIT_EVERY), 1, u32::MAX.into())?
            as u32;
    let frame_tau1 = opt("leader.frame_tau1", raw.frame_tau1, DEFAULT_FRAME_TAU1, Bound::Positive)?;
    let frame_tau2 = opt("leader.frame_tau2", raw.frame_tau2, DEFAULT_FRAME_TAU2, Bound::NonNegative)?;
    let frame_min = opt("leader.frame_min", raw.frame_min, DEFAULT_FRAME_MIN, Bound::Positive)?;
    let frame_max = opt("leader.frame_max", raw.frame_max, DEFAULT_FRAME_MAX, Bound::Positive)?;
    if frame_max < frame_min {
        return Err(ScenarioError::out_of_range(
            "leader.frame_max",
            frame_max,
            format!(">= leader.frame_min ({frame_min})"),
        ));
    }
    let wall_sensor_range = opt(
        "leader.wall_sensor_range",
        raw.wall_sensor_range,
        DEFAULT_SENSOR_RANGE_FACTOR * wall_distance,
        Bound::Positive,
    )?;
    if wall_sensor_range <= wall_distance {
        return Err(ScenarioError::out_of_range(
            "leader.wall_sensor_range",
            wall_sensor_range,
            format!("> leader.wall_distance ({wall_distance}), or no sensor reaches the wall from the path"),
        ));
    }
    let lost_contact_time =
        opt("leader.lost_contact_time", raw.lost_contact_time, DEFAULT_LOST_CONTACT_TIME, Bound::Positive)?;
    let keep_going = opt(
        "leader.keep_going",
        raw.keep_going,
        DEFAULT_KEEP_GOING_FACTOR * wall_distance,
        Bound::NonNegative,
    )?;
    let backtrack_speed = opt("leader.backtrack_speed", raw.backtrack_speed, 0.5 * speed, Bound::Positive)?;
    let fit_gate = opt("leader.fit_gate", raw.fit_gate, 0.1 * wall_distance, Bound::NonNegative)?;
    let params = ServoParams {
        wall_side,
        wall_distance,
        speed,
        lookahead,
        gain,
        slowdown,
        fit_points,
        refit_every,
        fit_gate,
        frame_tau1,
        frame_tau2,
        frame_min,
        frame_max,
        lost_contact_time,
        keep_going,
        backtrack_speed,
        dt,
    };
    Ok(ServoSpec { params, wall_sensor_range })
}

/// The offset path `wall_distance` from a smooth wall folds where the wall's radius of
/// curvature on the robot's side is at most `wall_distance` (DESIGN.md §4: `p' ≤ 0`).
///
/// On the convex side (outside a closed ellipse or circle) the offset never folds. Inside one,
/// the smallest radius of the curve is on the robot's side. A sine bends both ways, so its
/// smallest radius is on either side. Walls without a radius of curvature (polylines) are
/// not checked here: their corners are the lost-contact case.
fn check_fold(servo: &ServoSpec, start: Pose, wall: &Wall) -> Result<()> {
    let Some(radius) = wall.min_radius_of_curvature() else {
        return Ok(());
    };
    let concave_side = match wall.shape() {
        WallShape::Sine { .. } => true,
        _ => wall.contains(start.position()) == Some(true),
    };
    if concave_side && servo.params.wall_distance >= radius {
        return Err(ScenarioError::out_of_range(
            "leader.wall_distance",
            servo.params.wall_distance,
            format!(
                "< {}, the wall's smallest radius of curvature on the robot's side \
                 (the offset path would fold)",
                significant(radius)
            ),
        ));
    }
    Ok(())
}

/// `x` rounded to 12 significant digits, printed in its shortest form: `1/(4·0.1²)` prints as
/// `25`, not `24.999999999999996`.
fn significant(x: f64) -> String {
    format!("{x:.11e}").parse::<f64>().unwrap_or(x).to_string()
}

fn commands(raw: Option<&[[f64; 3]]>) -> Result<Vec<ScriptedCommand>> {
    let Some(raw) = raw else {
        return Err(ScenarioError::Missing {
            field: "leader.commands".into(),
            reason: "required when leader.mode = \"scripted\"".into(),
        });
    };
    if raw.is_empty() {
        return Err(ScenarioError::out_of_range(
            "leader.commands",
            "[]",
            "a non-empty array of [t, v, omega]",
        ));
    }
    let mut out: Vec<ScriptedCommand> = Vec::with_capacity(raw.len());
    for (i, entry) in raw.iter().enumerate() {
        let [t, v, omega] = finite_array(&format!("leader.commands[{i}]"), *entry)?;
        let t_field = format!("leader.commands[{i}][0]");
        match out.last() {
            None if t != 0.0 => {
                return Err(ScenarioError::out_of_range(t_field, t, "0 (the first command starts at t = 0)"));
            }
            Some(prev) if t <= prev.t => {
                return Err(ScenarioError::out_of_range(
                    t_field,
                    t,
                    format!("> {} (leader.commands[{}][0]: times strictly increasing)", prev.t, i - 1),
                ));
            }
            _ => {}
        }
        out.push(ScriptedCommand { t, v, omega });
    }
    Ok(out)
}

fn formation(raw: &RawFormation, leader: &LeaderSpec) -> Result<FormationSpec> {
    let followers = integer("formation.followers", raw.followers, 0, MAX_FOLLOWERS)? as usize;
    let spacing = number("formation.spacing", raw.spacing, Bound::Positive)?;
    let side = match (raw.side, &leader.mode) {
        (Some(s), _) => side(s),
        (None, LeaderMode::Servo(servo)) => servo.params.wall_side.opposite(),
        (None, LeaderMode::Scripted(_)) => Side::Right,
    };
    let gains = FollowerGains {
        a: number("formation.gains.a", raw.gains.a, Bound::Positive)?,
        b: number("formation.gains.b", raw.gains.b, Bound::Positive)?,
        c: number("formation.gains.c", raw.gains.c, Bound::Positive)?,
    };
    let radius = number("formation.radius", raw.radius, Bound::Positive)?;
    if raw.initial_offsets.len() > followers {
        return Err(ScenarioError::out_of_range(
            "formation.initial_offsets",
            format!("{} entries", raw.initial_offsets.len()),
            format!("at most formation.followers = {followers} entries"),
        ));
    }
    let mut initial_offsets = raw
        .initial_offsets
        .iter()
        .enumerate()
        .map(|(i, o)| pose(&format!("formation.initial_offsets[{i}]"), *o))
        .collect::<Result<Vec<_>>>()?;
    initial_offsets.resize(followers, Pose::default());
    Ok(FormationSpec { followers, spacing, side, gains, radius, initial_offsets })
}

/// Published figures of the actuator presets: (wheel base m, max wheel speed m/s, max wheel
/// acceleration m/s²).
///
/// - Khepera I/II: wheels 53 mm apart, top speed 1 m/s (K-Team, *Khepera II User Manual*,
///   "Mechanical" specifications).
/// - Khepera III: wheels 88.41 mm apart, top speed 0.5 m/s (K-Team, *Khepera III User Manual*
///   v3.5, section 3.2 "Motors and motor control").
///
/// Neither manual publishes an acceleration limit: the motor controllers ramp speed with a
/// programmable profile. We take 1 m/s² for both (full speed of the Khepera II in 1 s), an
/// assumption to override with `actuators.max_wheel_accel` when you know your firmware's ramp.
fn actuator_preset(p: RawActuatorPreset) -> (f64, f64, f64) {
    match p {
        RawActuatorPreset::Khepera2 => (0.053, 1.0, 1.0),
        RawActuatorPreset::Khepera3 => (0.08841, 0.5, 1.0),
    }
}

fn actuators(raw: &RawActuators) -> Result<ActuatorSpec> {
    let preset = raw.preset.map(actuator_preset);
    let required = |field: &str, value: Option<f64>, default: Option<f64>| {
        value.or(default).ok_or_else(|| ScenarioError::Missing {
            field: field.to_owned(),
            reason: "required without actuators.preset (\"khepera2\" or \"khepera3\")".to_owned(),
        })
    };
    let wheel_base = required("actuators.wheel_base", raw.wheel_base, preset.map(|p| p.0))?;
    let max_wheel_speed = required("actuators.max_wheel_speed", raw.max_wheel_speed, preset.map(|p| p.1))?;
    let max_wheel_accel = match raw.max_wheel_accel.or(preset.map(|p| p.2)) {
        Some(a) => Some(number("actuators.max_wheel_accel", a, Bound::Positive)?),
        None => None,
    };
    Ok(ActuatorSpec {
        wheel_base: number("actuators.wheel_base", wheel_base, Bound::Positive)?,
        max_wheel_speed: number("actuators.max_wheel_speed", max_wheel_speed, Bound::Positive)?,
        max_wheel_accel,
        saturation: match raw.saturation {
            RawSaturation::PerWheel => Saturation::PerWheel,
            RawSaturation::KeepCurvature => Saturation::KeepCurvature,
        },
    })
}

fn metrics(raw: &RawMetrics, duration: f64) -> Result<MetricsSpec> {
    let settle_time = number(
        "metrics.settle_time",
        raw.settle_time.unwrap_or(DEFAULT_SETTLE_TIME.min(0.5 * duration)),
        Bound::NonNegative,
    )?;
    if settle_time >= duration {
        return Err(ScenarioError::out_of_range(
            "metrics.settle_time",
            settle_time,
            format!(">= 0 and < duration ({duration})"),
        ));
    }
    let tolerance = number("metrics.tolerance", raw.tolerance.unwrap_or(DEFAULT_TOLERANCE), Bound::Positive)?;
    Ok(MetricsSpec { settle_time, tolerance })
}

/// Most cells a region of interest may span (its bounding box), so that its raster fits the
/// tile cap ([`MAX_TILES`]).
const MAX_REGION_CELLS: f64 = (MAX_TILES as i64 * TILE * TILE) as f64 / 2.0;

fn coverage(
    raw: Option<&RawCoverage>,
    leader: &LeaderSpec,
    formation: &FormationSpec,
    wall: Option<&Wall>,
) -> Result<Option<CoverageSpec>> {
    let raw = raw.copied().unwrap_or_default();
    if raw.enabled == Some(false) {
        return Ok(None);
    }
    let default_width = if formation.followers > 0 { formation.spacing } else { 2.0 * leader.radius };
    let tool_width = number("coverage.tool_width", raw.tool_width.unwrap_or(default_width), Bound::Positive)?;
    let cell = number("coverage.cell", raw.cell.unwrap_or(tool_width / 20.0), Bound::Positive)?;
    if !(tool_width / 1000.0..=tool_width).contains(&cell) {
        return Err(ScenarioError::out_of_range(
            "coverage.cell",
            cell,
            format!(
                "in [coverage.tool_width / 1000, coverage.tool_width] = [{}, {tool_width}]",
                tool_width / 1000.0
            ),
        ));
    }
    let region = match raw.region.unwrap_or_default() {
        RawRegion::None => Vec::new(),
        RawRegion::Wall => {
            let closed: Vec<_> = wall
                .map(|w| w.outlines())
                .unwrap_or_default()
                .into_iter()
                .filter(|o| o.len() > 3 && o.first() == o.last())
                .map(|mut o| {
                    o.pop();
                    o
                })
                .collect();
            if closed.is_empty() {
                return Err(ScenarioError::out_of_range(
                    "coverage.region",
                    "\"wall\"",
                    "\"none\", or \"wall\" with a wall that has a closed part (ellipse, circle, closed polyline)",
                ));
            }
            closed
        }
    };
    let (mut lo, mut hi) =
        (Vec2::new(f64::INFINITY, f64::INFINITY), Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY));
    for p in region.iter().flatten() {
        lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
        hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
    }
    if !region.is_empty() && (hi.x - lo.x) * (hi.y - lo.y) / (cell * cell) > MAX_REGION_CELLS {
        let min = ((hi.x - lo.x) * (hi.y - lo.y) / MAX_REGION_CELLS).sqrt();
        return Err(ScenarioError::out_of_range(
            "coverage.cell",
            cell,
            format!(
                ">= {} (the region's bounding box in at most {MAX_REGION_CELLS} cells)",
                significant(min)
            ),
        ));
    }
    Ok(Some(CoverageSpec { tool_width, cell, region }))
}

/// Most laps of a field mission (`mission.max_laps`), also its default: the fold test ends the
/// laps long before on any field that fits in a raster.
const MAX_LAPS: i64 = 1000;

fn mission(
    raw: &RawMission,
    leader: &LeaderSpec,
    formation: &FormationSpec,
    coverage: Option<&CoverageSpec>,
    wall: Option<&Wall>,
) -> Result<MissionSpec> {
    let RawMissionKind::Field = raw.kind;
    let LeaderMode::Servo(servo) = &leader.mode else {
        return Err(ScenarioError::out_of_range(
            "mission.kind",
            "\"field\"",
            "a servoing leader (leader.mode = \"servo\")",
        ));
    };
    let Some(wall) = wall.filter(|w| w.is_closed()) else {
        return Err(ScenarioError::out_of_range(
            "mission.kind",
            "\"field\"",
            "a closed wall (ellipse, circle or closed polyline): the field's boundary",
        ));
    };
    let Some(coverage) = coverage else {
        return Err(ScenarioError::out_of_range("mission.kind", "\"field\"", "coverage.enabled = true"));
    };
    let overlap = number("mission.overlap", raw.overlap.unwrap_or(0.0), Bound::NonNegative)?;
    if overlap >= coverage.tool_width {
        return Err(ScenarioError::out_of_range(
            "mission.overlap",
            overlap,
            format!(">= 0 and < coverage.tool_width ({})", coverage.tool_width),
        ));
    }
    if overlap >= formation.spacing {
        return Err(ScenarioError::out_of_range(
            "mission.overlap",
            overlap,
            format!(
                ">= 0 and < formation.spacing ({}): later laps and passes servo the last track at \
                 formation.spacing − mission.overlap",
                formation.spacing
            ),
        ));
    }
    let max_laps = integer("mission.max_laps", raw.max_laps.unwrap_or(MAX_LAPS), 1, MAX_LAPS)? as u32;
    // The formation must fit across the field on its first lap: from the boundary, the leader's
    // distance, the formation's width and the innermost robot's half tool.
    let width = 2.0 * inradius(wall);
    let reach = |followers: f64| {
        servo.params.wall_distance + followers * formation.spacing + 0.5 * coverage.tool_width
    };
    if reach(formation.followers as f64) > width {
        let most = ((width - reach(0.0)) / formation.spacing).floor();
        let allowed = format!(
            "<= {} (the field is {} across at its narrowest: leader.wall_distance + followers · \
             formation.spacing + coverage.tool_width / 2 must not exceed it)",
            most.max(0.0),
            (10.0 * width).floor() / 10.0
        );
        return Err(ScenarioError::out_of_range("formation.followers", formation.followers, allowed));
    }
    let fold_test = match raw.fold_test.unwrap_or(RawFoldTest::Curvature) {
        RawFoldTest::Curvature => FoldTest::Curvature,
        RawFoldTest::Width => FoldTest::Width,
    };
    Ok(MissionSpec { overlap, max_laps, fold_test })
}

/// Radius of the largest circle inside a closed wall, length unit: exact for circles and
/// ellipses (the smaller semi-axis); else sampled on a 128 × 128 grid over the bounding box
/// (an underestimate by at most a grid step's half-diagonal).
fn inradius(wall: &Wall) -> f64 {
    match wall.shape() {
        WallShape::Ellipse { semi_axes, .. } => semi_axes.x.min(semi_axes.y),
        WallShape::Circle { radius, .. } => *radius,
        _ => {
            const N: usize = 128;
            let outline = wall.outline();
            let (lo, hi) = outline.iter().fold(
                (Vec2::new(f64::INFINITY, f64::INFINITY), Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY)),
                |(lo, hi), p| {
                    (Vec2::new(lo.x.min(p.x), lo.y.min(p.y)), Vec2::new(hi.x.max(p.x), hi.y.max(p.y)))
                },
            );
            let mut best = 0.0_f64;
            for i in 0..N {
                for j in 0..N {
                    let p = Vec2::new(
                        lo.x + (hi.x - lo.x) * (i as f64 + 0.5) / N as f64,
                        lo.y + (hi.y - lo.y) * (j as f64 + 0.5) / N as f64,
                    );
                    if wall.contains(p) == Some(true) {
                        best = best.max(wall.distance(p));
                    }
                }
            }
            best
        }
    }
}
