//! Experiment files, checked in two stages like scenarios: [`RawExperiment`] mirrors the file
//! (unknown keys refused), [`Experiment`] is what a sweep expands.
//!
//! The format is documented in `docs/experiments.md`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use swath_sim::scenario::{self, ScenarioError};
use toml::Value;

use crate::error::SweepError;
use crate::random::Draws;

/// Most runs one experiment may expand to.
pub const MAX_RUNS: u64 = 100_000_000;

/// Most values of one grid axis (`steps`, or the length of `values`).
pub const MAX_AXIS_VALUES: i64 = 1_000_000;

/// The experiment file, key for key.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawExperiment {
    /// Name of the experiment (default: the file's stem).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The base scenario: a built-in name, or a file path relative to the experiment file.
    pub scenario: String,
    /// Overrides applied to every run, `key.path=value` as for `swath run --set`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set: Vec<String>,
    /// Seeds (replicates) per parameter point, >= 1 (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<i64>,
    /// Seed of the first replicate (default 0); replicate r runs with `first_seed + r`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_seed: Option<i64>,
    /// Grid axes; the runs are their Cartesian product (the last axis varies fastest).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub grid: Vec<RawGridAxis>,
    /// Random axes, drawn `samples` times at every grid point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub random: Option<RawRandom>,
}

/// One `[[grid]]` axis: `values`, or `from`, `to` and `steps`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawGridAxis {
    /// The dotted key it sets (as for `--set`).
    pub key: String,
    /// The values, any TOML values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<Value>>,
    /// First value of a range.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<Value>,
    /// Last value of a range.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to: Option<Value>,
    /// Number of values of a range, >= 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<i64>,
    /// `"linear"` (default) or `"log"` spacing of a range.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<String>,
}

/// The `[random]` table.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawRandom {
    /// Draws per grid point, >= 1.
    pub samples: i64,
    /// Seed of the draws (default 0), independent of the runs' seeds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<i64>,
    /// The random axes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub axis: Vec<RawRandomAxis>,
}

/// One `[[random.axis]]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawRandomAxis {
    /// The dotted key it sets.
    pub key: String,
    /// `"uniform"` (low, high), `"log-uniform"` (low, high), `"normal"` (mean, std) or
    /// `"choice"` (values).
    pub distribution: String,
    /// Lower end (uniform, log-uniform).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub low: Option<f64>,
    /// Upper end (uniform, log-uniform).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub high: Option<f64>,
    /// Mean (normal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean: Option<f64>,
    /// Standard deviation (normal), >= 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std: Option<f64>,
    /// The values to choose among, uniformly (choice).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<Value>>,
}

/// A grid axis, expanded.
#[derive(Debug, Clone, PartialEq)]
pub struct GridAxis {
    /// The dotted key.
    pub key: String,
    /// Its values, in order (at least one).
    pub values: Vec<Value>,
}

/// A distribution of a random axis.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Uniform on `[low, high)`.
    Uniform {
        /// Lower end.
        low: f64,
        /// Upper end, > low.
        high: f64,
    },
    /// `exp` of a uniform on `[ln low, ln high)`.
    LogUniform {
        /// Lower end, > 0.
        low: f64,
        /// Upper end, > low.
        high: f64,
    },
    /// Gaussian.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation, >= 0.
        std: f64,
    },
    /// One of the values, each with the same probability.
    Choice(Vec<Value>),
}

/// A random axis.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomAxis {
    /// The dotted key.
    pub key: String,
    /// What it draws from.
    pub distribution: Distribution,
}

/// The random part of an experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct Random {
    /// Draws per grid point.
    pub samples: u64,
    /// Seed of the draws.
    pub seed: u64,
    /// The axes.
    pub axes: Vec<RandomAxis>,
}

/// A validated experiment: the base scenario, the fixed overrides and the axes.
///
/// Runs are numbered `0..runs()` in the order of the table: grid point (last axis fastest),
/// then random sample, then replicate (seed).
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// Name.
    pub name: String,
    /// The base scenario's TOML text, as read.
    pub scenario_text: String,
    /// The fixed overrides.
    pub set: Vec<String>,
    /// Replicates per point.
    pub seeds: u64,
    /// Seed of replicate 0.
    pub first_seed: u64,
    /// Grid axes.
    pub grid: Vec<GridAxis>,
    /// Random axes, if any.
    pub random: Option<Random>,
    raw: RawExperiment,
    runs: u64,
}

/// One run of an experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Run index, `0..runs()`: the row's position in the table.
    pub run: u64,
    /// Parameter point: grid point × random sample, `run / seeds`.
    pub point: u64,
    /// Seed of the run.
    pub seed: u64,
    /// `(key, value)` of every axis, grid axes first.
    pub params: Vec<(String, Value)>,
}

impl RunSpec {
    /// The overrides of this run after the experiment's `set` (the seed is passed apart).
    pub fn overrides(&self, set: &[String]) -> Vec<String> {
        set.iter().cloned().chain(self.params.iter().map(|(k, v)| format!("{k}={}", toml_text(v)))).collect()
    }
}

/// A TOML value as it is written in a file (`1.5`, `"text"`, `[1, 2]`).
pub fn toml_text(v: &Value) -> String {
    v.to_string()
}

impl Experiment {
    /// Reads and validates the experiment file at `path`.
    pub fn load(path: &Path) -> Result<Experiment, SweepError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| SweepError::Io { path: path.to_path_buf(), source })?;
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Experiment::from_toml_str(&text, &stem, &base, &path.display().to_string())
    }

    /// Validates an experiment's text. `stem` is the default name, `base` the folder that a
    /// scenario path is relative to, `origin` the file's name in error messages.
    pub fn from_toml_str(
        text: &str,
        stem: &str,
        base: &Path,
        origin: &str,
    ) -> Result<Experiment, SweepError> {
        let raw: RawExperiment = toml::from_str(text)
            .map_err(|e| SweepError::Parse { origin: origin.to_owned(), message: toml_error(&e, text) })?;
        Experiment::validate(raw, stem, base, origin)
    }

    /// The second stage: every range checked, the scenario read and every axis value tried on it.
    pub fn validate(
        mut raw: RawExperiment,
        stem: &str,
        base: &Path,
        origin: &str,
    ) -> Result<Experiment, SweepError> {
        let bad = |field: &str, value: &dyn std::fmt::Display, allowed: &str| SweepError::OutOfRange {
            origin: origin.to_owned(),
            field: field.to_owned(),
            value: value.to_string(),
            allowed: allowed.to_owned(),
        };
        let invalid = |field: &str, message: String| SweepError::Invalid {
            origin: origin.to_owned(),
            field: field.to_owned(),
            message,
        };
        let name = raw.name.clone().unwrap_or_else(|| stem.to_owned());
        if name.is_empty() || name.chars().any(char::is_control) {
            return Err(bad("name", &format!("{name:?}"), "a non-empty name without control characters"));
        }
        raw.name = Some(name.clone());
        let scenario_text = read_scenario(&raw.scenario, base)
            .map_err(|message| invalid("scenario", format!("{:?}: {message}", raw.scenario)))?;
        let seeds = raw.seeds.unwrap_or(1);
        if !(1..=MAX_RUNS as i64).contains(&seeds) {
            return Err(bad("seeds", &seeds, &format!("in 1..={MAX_RUNS}")));
        }
        let first_seed = raw.first_seed.unwrap_or(0);
        if first_seed < 0 || first_seed > i64::MAX - (seeds - 1) {
            return Err(bad(
                "first_seed",
                &first_seed,
                &format!("in 0..={} (with seeds = {seeds})", i64::MAX - (seeds - 1)),
            ));
        }
        let mut keys: Vec<String> = Vec::new();
        let mut check_key = |field: &str, key: &str| -> Result<(), SweepError> {
            let key = key.trim();
            if key == "seed" {
                return Err(invalid(
                    field,
                    "`seed` is set by `seeds` and `first_seed`, not by an axis".into(),
                ));
            }
            if key.is_empty() {
                return Err(invalid(field, "empty key; give a dotted key such as formation.spacing".into()));
            }
            if keys.iter().any(|k| k == key) {
                return Err(invalid(
                    field,
                    format!("`{key}` is already an axis; each key may vary on one axis only"),
                ));
            }
            keys.push(key.to_owned());
            Ok(())
        };
        let mut grid = Vec::with_capacity(raw.grid.len());
        for (i, axis) in raw.grid.iter().enumerate() {
            let field = format!("grid[{i}]");
            check_key(&format!("{field}.key"), &axis.key)?;
            grid.push(GridAxis {
                key: axis.key.trim().to_owned(),
                values: grid_values(axis, &field, origin)?,
            });
        }
        let random = match &raw.random {
            None => None,
            Some(r) => {
                if !(1..=MAX_RUNS as i64).contains(&r.samples) {
                    return Err(bad("random.samples", &r.samples, &format!("in 1..={MAX_RUNS}")));
                }
                let seed = r.seed.unwrap_or(0);
                if seed < 0 {
                    return Err(bad("random.seed", &seed, &format!("in 0..={}", i64::MAX)));
                }
                if r.axis.is_empty() {
                    return Err(invalid("random.axis", "empty; give at least one [[random.axis]]".into()));
                }
                let mut axes = Vec::with_capacity(r.axis.len());
                for (i, axis) in r.axis.iter().enumerate() {
                    let field = format!("random.axis[{i}]");
                    check_key(&format!("{field}.key"), &axis.key)?;
                    axes.push(RandomAxis {
                        key: axis.key.trim().to_owned(),
                        distribution: distribution(axis, &field, origin)?,
                    });
                }
                Some(Random { samples: r.samples as u64, seed: seed as u64, axes })
            }
        };
        let mut runs: u64 = seeds as u64;
        for n in grid.iter().map(|a| a.values.len() as u64).chain(random.as_ref().map(|r| r.samples)) {
            runs = runs.checked_mul(n).filter(|&r| r <= MAX_RUNS).ok_or_else(|| {
                invalid("grid", format!("the experiment expands to more than {MAX_RUNS} runs; split it"))
            })?;
        }
        let experiment = Experiment {
            name,
            scenario_text,
            set: raw.set.clone(),
            seeds: seeds as u64,
            first_seed: first_seed as u64,
            grid,
            random,
            raw,
            runs,
        };
        experiment.check_scenarios(origin)?;
        Ok(experiment)
    }

    /// Tries the base scenario with `set`, then every grid value (the other axes at their first
    /// value) and the first draw of every random axis, so that an unknown key or a value out of
    /// range is reported, by its axis, before anything runs.
    fn check_scenarios(&self, origin: &str) -> Result<(), SweepError> {
        let fail = |field: String, e: &ScenarioError| SweepError::Invalid {
            origin: origin.to_owned(),
            field,
            message: scenario_message(e),
        };
        // The overrides together (one alone may be out of range until the next is applied).
        scenario::load_text(&self.scenario_text, &self.set, None).map_err(|e| fail("set".into(), &e))?;
        let first = self.spec(0);
        for (a, axis) in self.grid.iter().enumerate() {
            for (j, value) in axis.values.iter().enumerate() {
                let mut spec = first.clone();
                spec.params[a].1 = value.clone();
                scenario::load_text(&self.scenario_text, &spec.overrides(&self.set), Some(spec.seed))
                    .map_err(|e| {
                        fail(format!("grid[{a}] ({} = {}, value {j})", axis.key, toml_text(value)), &e)
                    })?;
            }
        }
        if self.random.is_some() {
            scenario::load_text(&self.scenario_text, &first.overrides(&self.set), Some(first.seed))
                .map_err(|e| fail("random.axis (the first draw of each)".into(), &e))?;
        }
        Ok(())
    }

    /// Number of runs.
    pub fn runs(&self) -> u64 {
        self.runs
    }

    /// Run `run` (in `0..runs()`): its point, seed and axis values.
    pub fn spec(&self, run: u64) -> RunSpec {
        let replicate = run % self.seeds;
        let point = run / self.seeds;
        let samples = self.random.as_ref().map_or(1, |r| r.samples);
        let sample = point % samples;
        let mut grid_point = point / samples;
        let mut params = vec![(String::new(), Value::Boolean(false)); self.grid.len()];
        for (a, axis) in self.grid.iter().enumerate().rev() {
            let n = axis.values.len() as u64;
            params[a] = (axis.key.clone(), axis.values[(grid_point % n) as usize].clone());
            grid_point /= n;
        }
        if let Some(r) = &self.random {
            let draws = Draws::new(r.seed);
            for (a, axis) in r.axes.iter().enumerate() {
                params.push((axis.key.clone(), draws.draw(a as u64, sample, &axis.distribution)));
            }
        }
        RunSpec { run, point, seed: self.first_seed + replicate, params }
    }

    /// The keys of the axes, grid axes first: the table's parameter columns.
    pub fn axis_keys(&self) -> Vec<&str> {
        self.grid
            .iter()
            .map(|a| a.key.as_str())
            .chain(self.random.iter().flat_map(|r| r.axes.iter().map(|a| a.key.as_str())))
            .collect()
    }

    /// The experiment as run, for `experiment.toml` in the output folder: the file's content
    /// with the name filled in and `scenario = "scenario.toml"` (the base scenario is written
    /// beside it), so that the folder repeats the experiment by itself.
    pub fn as_run_toml(&self) -> String {
        let mut raw = self.raw.clone();
        raw.scenario = SCENARIO_FILE.to_owned();
        let body = toml::to_string(&raw).unwrap_or_default();
        format!("# As run by swath sweep; the base scenario is scenario.toml beside this file.\n{body}")
    }
}

/// Name of the base scenario's copy in an output folder.
pub const SCENARIO_FILE: &str = "scenario.toml";

fn read_scenario(source: &str, base: &Path) -> Result<String, String> {
    if let Some(text) = scenario::builtin(source) {
        return Ok(text.to_owned());
    }
    let path = PathBuf::from(source);
    let path = if path.is_relative() { base.join(path) } else { path };
    std::fs::read_to_string(&path).map_err(|e| {
        let names: Vec<&str> = scenario::builtins().iter().map(|b| b.0).collect();
        format!(
            "not a built-in and cannot read {}: {e} (built-ins: {}; a path is relative to the experiment file)",
            path.display(),
            names.join(", ")
        )
    })
}

/// A scenario error on one line, without positions in the generated TOML text (which the user
/// never sees).
pub(crate) fn scenario_message(e: &ScenarioError) -> String {
    match e {
        ScenarioError::Parse { key: Some(key), message, .. } => format!("{key}: {message}"),
        ScenarioError::Parse { message, .. } => message.clone(),
        other => other.to_string(),
    }
}

/// A TOML error on one line with its position: `line 3, column 1: unknown field ...`.
fn toml_error(e: &toml::de::Error, text: &str) -> String {
    let message = e.message().lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join("; ");
    match e.span() {
        Some(span) => {
            let before = text.get(..span.start).unwrap_or(text);
            let line = before.matches('\n').count() + 1;
            let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            format!("line {line}, column {column}: {message}")
        }
        None => message,
    }
}

fn grid_values(axis: &RawGridAxis, field: &str, origin: &str) -> Result<Vec<Value>, SweepError> {
    let invalid = |key: &str, message: String| SweepError::Invalid {
        origin: origin.to_owned(),
        field: format!("{field}{key}"),
        message,
    };
    let bad = |key: &str, value: String, allowed: String| SweepError::OutOfRange {
        origin: origin.to_owned(),
        field: format!("{field}.{key}"),
        value,
        allowed,
    };
    let range = axis.from.is_some() || axis.to.is_some() || axis.steps.is_some() || axis.scale.is_some();
    match (&axis.values, range) {
        (Some(_), true) => Err(invalid("", "give either values or from, to and steps, not both".into())),
        (None, false) => Err(invalid("", "give values = [...] or from, to and steps".into())),
        (Some(values), false) => {
            if values.is_empty() {
                return Err(invalid(".values", "empty; give at least one value".into()));
            }
            if values.len() as i64 > MAX_AXIS_VALUES {
                return Err(bad(
                    "values",
                    format!("{} values", values.len()),
                    format!("at most {MAX_AXIS_VALUES}"),
                ));
            }
            Ok(values.clone())
        }
        (None, true) => {
            let number = |key: &str, v: &Option<Value>| -> Result<(f64, bool), SweepError> {
                match v {
                    None => Err(invalid(&format!(".{key}"), "missing, required with steps".into())),
                    Some(Value::Integer(i)) => Ok((*i as f64, true)),
                    Some(Value::Float(x)) if x.is_finite() => Ok((*x, false)),
                    Some(other) => Err(bad(key, toml_text(other), "a finite number".into())),
                }
            };
            let (from, from_int) = number("from", &axis.from)?;
            let (to, to_int) = number("to", &axis.to)?;
            let Some(steps) = axis.steps else {
                return Err(invalid(".steps", "missing, required with from and to".into()));
            };
            if !(1..=MAX_AXIS_VALUES).contains(&steps) {
                return Err(bad("steps", steps.to_string(), format!("in 1..={MAX_AXIS_VALUES}")));
            }
            let log = match axis.scale.as_deref() {
                None | Some("linear") => false,
                Some("log") => true,
                Some(other) => {
                    return Err(bad("scale", format!("{other:?}"), "\"linear\" or \"log\"".into()));
                }
            };
            if log {
                for (key, v) in [("from", from), ("to", to)] {
                    if v <= 0.0 {
                        return Err(bad(
                            key,
                            ryu::Buffer::new().format(v).to_owned(),
                            "> 0 with scale = \"log\"".into(),
                        ));
                    }
                }
            }
            let steps = steps as usize;
            if steps == 1 {
                return Ok(vec![axis.from.clone().unwrap_or(Value::Float(from))]);
            }
            let n = (steps - 1) as f64;
            let integers = !log
                && from_int
                && to_int
                && matches!((&axis.from, &axis.to), (Some(Value::Integer(a)), Some(Value::Integer(b)))
                    if (b - a) % (steps as i64 - 1) == 0);
            let values = (0..steps)
                .map(|i| {
                    if integers
                        && let (Some(Value::Integer(a)), Some(Value::Integer(b))) = (&axis.from, &axis.to)
                    {
                        return Value::Integer(a + (b - a) / (steps as i64 - 1) * i as i64);
                    }
                    let t = i as f64 / n;
                    let x = if i == 0 {
                        from
                    } else if i == steps - 1 {
                        to
                    } else if log {
                        libm::exp(libm::log(from) + t * (libm::log(to) - libm::log(from)))
                    } else {
                        from + (to - from) * t
                    };
                    Value::Float(round12(x))
                })
                .collect();
            Ok(values)
        }
    }
}

fn distribution(axis: &RawRandomAxis, field: &str, origin: &str) -> Result<Distribution, SweepError> {
    let invalid = |key: &str, message: String| SweepError::Invalid {
        origin: origin.to_owned(),
        field: format!("{field}.{key}"),
        message,
    };
    let bad = |key: &str, value: f64, allowed: String| SweepError::OutOfRange {
        origin: origin.to_owned(),
        field: format!("{field}.{key}"),
        value: ryu::Buffer::new().format(value).to_owned(),
        allowed,
    };
    let kind = axis.distribution.as_str();
    let given = [
        ("low", axis.low.is_some()),
        ("high", axis.high.is_some()),
        ("mean", axis.mean.is_some()),
        ("std", axis.std.is_some()),
        ("values", axis.values.is_some()),
    ];
    let wanted: &[&str] = match kind {
        "uniform" | "log-uniform" => &["low", "high"],
        "normal" => &["mean", "std"],
        "choice" => &["values"],
        other => {
            return Err(SweepError::OutOfRange {
                origin: origin.to_owned(),
                field: format!("{field}.distribution"),
                value: format!("{other:?}"),
                allowed: "\"uniform\", \"log-uniform\", \"normal\" or \"choice\"".into(),
            });
        }
    };
    for (key, present) in given {
        if present && !wanted.contains(&key) {
            return Err(invalid(
                key,
                format!("not used by distribution = \"{kind}\" (it takes {})", wanted.join(", ")),
            ));
        }
        if !present && wanted.contains(&key) {
            return Err(invalid(key, format!("missing, required by distribution = \"{kind}\"")));
        }
    }
    let finite = |key: &str, v: Option<f64>| -> Result<f64, SweepError> {
        let v = v.unwrap_or(f64::NAN);
        if v.is_finite() { Ok(v) } else { Err(bad(key, v, "finite".into())) }
    };
    match kind {
        "uniform" | "log-uniform" => {
            let low = finite("low", axis.low)?;
            let high = finite("high", axis.high)?;
            if kind == "log-uniform" && low <= 0.0 {
                return Err(bad("low", low, "> 0 for distribution = \"log-uniform\"".into()));
            }
            if high <= low {
                return Err(bad("high", high, format!("> low = {}", ryu::Buffer::new().format(low))));
            }
            Ok(if kind == "uniform" {
                Distribution::Uniform { low, high }
            } else {
                Distribution::LogUniform { low, high }
            })
        }
        "normal" => {
            let mean = finite("mean", axis.mean)?;
            let std = finite("std", axis.std)?;
            if std < 0.0 {
                return Err(bad("std", std, ">= 0".into()));
            }
            Ok(Distribution::Normal { mean, std })
        }
        _ => {
            let values = axis.values.clone().unwrap_or_default();
            if values.is_empty() {
                return Err(invalid("values", "empty; give at least one value".into()));
            }
            Ok(Distribution::Choice(values))
        }
    }
}

/// `x` rounded to 12 significant digits, so that a range's interior values read as written
/// (`1` rather than `0.9999999999999999` between 0.5 and 4 on a log scale).
fn round12(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}
