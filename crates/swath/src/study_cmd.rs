//! `swath study <name>`: runs one of the built-in studies (`experiments/*.toml`) and draws its
//! figure from the results table.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use swath_core::math::Vec2;
use swath_plot::study::{HeatPanel, LinePanel, Panel, Series, StudyFigure, write_study_figure};
use swath_sweep::{Experiment, Shard, SweepOptions};

use crate::sweep_cmd;

/// The studies: name, experiment file (embedded), one line on what it shows.
pub const STUDIES: [(&str, &str, &str); 4] = [
    (
        "gains",
        include_str!("../../../experiments/gains.toml"),
        "settling time and peak relative heading over a grid of the gains (a, b, c)",
    ),
    (
        "noise",
        include_str!("../../../experiments/noise.toml"),
        "formation errors against relative-sensor noise and message latency",
    ),
    (
        "initial-offset",
        include_str!("../../../experiments/initial-offset.toml"),
        "fraction of runs that converge against the initial offset (region of attraction)",
    ),
    (
        "excitation",
        include_str!("../../../experiments/excitation.toml"),
        "errors as the leader's speed falls toward zero (excitation condition (8))",
    ),
];

/// Flags of `swath study`.
#[derive(clap::Args)]
pub struct StudyArgs {
    /// The study: gains, noise, initial-offset or excitation.
    #[arg(value_parser = ["gains", "noise", "initial-offset", "excitation"])]
    name: String,
    /// Output folder (default: `studies/<name>`): the sweep, and `<name>.svg` and `<name>.png`.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: one per core).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    threads: Option<u32>,
}

/// Runs `swath study`.
pub fn study(args: StudyArgs, out: &mut impl Write) -> anyhow::Result<()> {
    let Some(&(name, text, _)) = STUDIES.iter().find(|s| s.0 == args.name) else {
        anyhow::bail!("study `{}`: must be gains, noise, initial-offset or excitation", args.name);
    };
    let origin = format!("experiments/{name}.toml");
    let experiment = Experiment::from_toml_str(text, name, Path::new("."), &origin)?;
    let dir = args.out.unwrap_or_else(|| PathBuf::from("studies").join(name));
    let options = SweepOptions {
        threads: sweep_cmd::threads(args.threads),
        shard: Shard::ALL,
        stop: Some(sweep_cmd::stop_on_signals()?),
    };
    let summary = sweep_cmd::run_with_progress(&experiment, &dir, &options, &format!("swath study {name}"))?;
    let csv = std::fs::read_to_string(dir.join(swath_sweep::sweep::CSV_FILE))
        .with_context(|| format!("reading {}", dir.display()))?;
    let table = parse_csv(&csv);
    let figure = match name {
        "gains" => gains(&table),
        "noise" => noise(&table),
        "initial-offset" => initial_offset(&table),
        _ => excitation(&table),
    };
    let written = write_study_figure(&figure, &dir, name)?;
    writeln!(
        out,
        "{name}: {} runs ({} resumed, {} run now in {:.2} s, {} failed) -> {}",
        summary.runs,
        summary.resumed,
        summary.ran,
        summary.wall_clock_seconds,
        summary.failed,
        dir.display()
    )?;
    for path in summary.written.iter().chain(&written) {
        writeln!(out, "{}", path.display())?;
    }
    Ok(())
}

/// The CSV written by the sweep, read back as named columns (`num`: `None` where a cell is
/// empty or not a number).
struct Columns {
    names: Vec<String>,
    rows: Vec<Vec<String>>,
}

fn parse_csv(text: &str) -> Columns {
    let mut lines = text.lines();
    let names = lines.next().unwrap_or_default().split(',').map(String::from).collect();
    Columns { names, rows: lines.map(split_csv_line).collect() }
}

/// One CSV line into fields (quotes honoured).
fn split_csv_line(line: &str) -> Vec<String> {
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => fields.push(std::mem::take(&mut field)),
            (c, _) => field.push(c),
        }
    }
    fields.push(field);
    fields
}

impl Columns {
    fn num(&self, name: &str) -> Vec<Option<f64>> {
        let i = self.names.iter().position(|n| n == name);
        self.rows.iter().map(|r| i.and_then(|i| r.get(i)).and_then(|s| s.parse().ok())).collect()
    }

    fn text(&self, name: &str) -> Vec<String> {
        let i = self.names.iter().position(|n| n == name);
        self.rows.iter().map(|r| i.and_then(|i| r.get(i)).cloned().unwrap_or_default()).collect()
    }
}

/// Distinct values in order of appearance.
fn distinct(values: &[Option<f64>]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for v in values.iter().flatten() {
        if !out.contains(v) {
            out.push(*v);
        }
    }
    out
}

/// Mean of `y` over the rows whose keys equal `key` (rows with no `y` skipped); `None` if none.
fn mean_where(keys: &[&[Option<f64>]], key: &[f64], y: &[Option<f64>]) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for (r, y) in y.iter().enumerate() {
        if keys.iter().zip(key).all(|(k, v)| k[r] == Some(*v))
            && let Some(y) = y
        {
            sum += y;
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f64)
}

/// Whether every run with these keys has a value of `y`: `None` cells mean "never" (e.g. never
/// settled), so a mean over the others would hide them.
fn all_present(keys: &[&[Option<f64>]], key: &[f64], y: &[Option<f64>]) -> bool {
    y.iter().enumerate().all(|(r, y)| !keys.iter().zip(key).all(|(k, v)| k[r] == Some(*v)) || y.is_some())
}

fn range_of(panels: &[&[Vec<Option<f64>>]]) -> Option<(f64, f64)> {
    let values = panels.iter().flat_map(|p| p.iter().flatten().flatten().copied());
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    lo.is_finite().then_some((lo, hi))
}

fn gains(t: &Columns) -> StudyFigure {
    let (a, b, c) = (t.num("formation.gains.a"), t.num("formation.gains.b"), t.num("formation.gains.c"));
    let settle = t.num("followers[0].settle_time");
    let peak = t.num("followers[0].gamma.max");
    let (bs, cs) = (distinct(&b), distinct(&c));
    let mut settle_grids = Vec::new();
    let mut peak_grids = Vec::new();
    let a_values = distinct(&a);
    for &av in &a_values {
        let grid = |y: &[Option<f64>], need_all: bool| -> Vec<Vec<Option<f64>>> {
            cs.iter()
                .map(|&cv| {
                    bs.iter()
                        .map(|&bv| {
                            let key = [av, bv, cv];
                            let keys: [&[Option<f64>]; 3] = [&a, &b, &c];
                            if need_all && !all_present(&keys, &key, y) {
                                None
                            } else {
                                mean_where(&keys, &key, y)
                            }
                        })
                        .collect()
                })
                .collect()
        };
        settle_grids.push(grid(&settle, true));
        peak_grids.push(grid(&peak, false));
    }
    let settle_range = range_of(&settle_grids.iter().map(Vec::as_slice).collect::<Vec<_>>());
    let peak_range = range_of(&peak_grids.iter().map(Vec::as_slice).collect::<Vec<_>>());
    let heat = |title: String, values: Vec<Vec<Option<f64>>>, range| {
        Panel::Heat(HeatPanel {
            title,
            x_label: "b".into(),
            y_label: "c".into(),
            xs: bs.clone(),
            ys: cs.clone(),
            values,
            range,
        })
    };
    let mut panels: Vec<Panel> = a_values
        .iter()
        .zip(settle_grids)
        .map(|(av, g)| heat(format!("settling time (s), a = {av}"), g, settle_range))
        .collect();
    panels.extend(
        a_values
            .iter()
            .zip(peak_grids)
            .map(|(av, g)| heat(format!("peak |γ| (rad), a = {av}"), g, peak_range)),
    );
    StudyFigure {
        title: "Study gains: the follower law over its gains (a, b, c)".into(),
        caption: format!(
            "straight-wall, one follower started off by (0.3, −0.2, 0.1), 20 s, ideal sensing; {} runs. \
             Top: time from which |Δd|, |Δβ|, |γ| stay below 1e-3 (grey: not by the end). Bottom: peak \
             relative heading |γ| over the run (0.1 at the start; more is overshoot). Linearised rates: (s + a)(s² + c s + b v₁²), v₁ = 1.",
            t.rows.len()
        ),
        columns: a_values.len().max(1),
        panels,
        size: (1800, 1000),
    }
}

fn noise(t: &Columns) -> StudyFigure {
    let noise = t.num("sensing.relative.range_noise");
    let latency = t.num("sensing.link.latency");
    let panel = |metric: &str, title: &str, y_label: &str| {
        let y = t.num(metric);
        let series = distinct(&latency)
            .into_iter()
            .map(|l| Series {
                label: format!("latency {l} periods"),
                points: distinct(&noise)
                    .into_iter()
                    .filter_map(|n| mean_where(&[&noise, &latency], &[n, l], &y).map(|m| (n, m)))
                    .collect(),
            })
            .collect();
        Panel::Line(LinePanel {
            title: title.into(),
            x_label: "relative range noise (σ, length)".into(),
            y_label: y_label.into(),
            log_x: false,
            log_y: false,
            series,
        })
    };
    StudyFigure {
        title: "Study noise: formation errors against sensor noise and message latency".into(),
        caption: format!(
            "paper-convex (the ellipse: the leader turns, so a late message is a wrong one), robotarium \
             sensing preset, 40 s; first follower's RMS errors from t = 20 s, mean over 4 seeds; {} runs.",
            t.rows.len()
        ),
        columns: 2,
        panels: vec![
            panel("followers[0].d_err.rms", "RMS distance error |Δd|", "RMS |Δd| (length)"),
            panel("followers[0].beta_err.rms", "RMS bearing error |Δβ|", "RMS |Δβ| (rad)"),
        ],
        size: (1600, 800),
    }
}

fn initial_offset(t: &Columns) -> StudyFigure {
    let dx = t.num("formation.initial_offsets[0][0]");
    let dy = t.num("formation.initial_offsets[0][1]");
    let settle = t.num("followers[0].settle_time");
    let (walls, robots) = (t.num("wall_collisions"), t.num("robot_collisions"));
    let errors = t.text("error");
    let converged: Vec<Option<f64>> = (0..t.rows.len())
        .map(|r| {
            let ok = errors[r].is_empty()
                && settle[r].is_some()
                && walls[r] == Some(0.0)
                && robots[r] == Some(0.0);
            Some(if ok { 1.0 } else { 0.0 })
        })
        .collect();
    let (xs, ys) = (distinct(&dx), distinct(&dy));
    let values = ys
        .iter()
        .map(|&y| xs.iter().map(|&x| mean_where(&[&dx, &dy], &[x, y], &converged)).collect())
        .collect();
    // Against the size of the offset: runs binned by |(dx, dy)| rounded to a whole number.
    let mut bins: BTreeMap<i64, (f64, usize)> = BTreeMap::new();
    for r in 0..t.rows.len() {
        if let (Some(x), Some(y), Some(c)) = (dx[r], dy[r], converged[r]) {
            // `Vec2::norm`, not the platform's `hypot`: the same bins on every machine.
            let e = bins.entry(Vec2::new(x, y).norm().round() as i64).or_default();
            e.0 += c;
            e.1 += 1;
        }
    }
    let curve = bins.into_iter().map(|(k, (s, n))| (k as f64, s / n as f64)).collect();
    StudyFigure {
        title: "Study initial-offset: where the formation converges".into(),
        caption: format!(
            "straight-wall (wall 2 to the leader's left), one follower started off its equilibrium by (dx, dy) in \
             the leader's frame and a heading offset drawn uniformly in [−1.5, 1.5] rad; converged: errors \
             below 1e-3 at 40 s and no collision. {} runs.",
            t.rows.len()
        ),
        columns: 2,
        panels: vec![
            Panel::Heat(HeatPanel {
                title: "fraction converged".into(),
                x_label: "dx (forward)".into(),
                y_label: "dy (left: toward the leader and the wall)".into(),
                xs,
                ys,
                values,
                range: Some((0.0, 1.0)),
            }),
            Panel::Line(LinePanel {
                title: "fraction converged against |(dx, dy)|".into(),
                x_label: "initial offset |(dx, dy)| (rounded)".into(),
                y_label: "fraction converged".into(),
                log_x: false,
                log_y: false,
                series: vec![Series { label: String::new(), points: curve }],
            }),
        ],
        size: (1600, 800),
    }
}

fn excitation(t: &Columns) -> StudyFigure {
    let v = t.num("leader.speed");
    let line = |metric: &str, label: &str| Series {
        label: label.into(),
        points: v.iter().zip(t.num(metric)).filter_map(|(x, y)| Some(((*x)?, y?))).collect(),
    };
    let settle = line("followers[0].settle_time", "settling time");
    let never: Vec<String> = v
        .iter()
        .zip(t.num("followers[0].settle_time"))
        .filter(|(_, s)| s.is_none())
        .filter_map(|(x, _)| x.map(|x| format!("{x:.3}")))
        .collect();
    StudyFigure {
        title: "Study excitation: the formation as the leader's speed falls toward zero".into(),
        caption: format!(
            "straight-wall, one follower started off by (0.5, −0.5, 0.2), gains (1, 1, 1.6); largest errors over \
             t = 50–60 s. The slow root of s² + c s + b v₁² is ≈ −b v₁²/c: Δd and γ (coupled through it) stop \
             converging as v₁ → 0, while Δβ (rate a) still does. Not settled within 60 s at v₁ = {}.",
            if never.is_empty() { "none".to_string() } else { never.join(", ") }
        ),
        columns: 2,
        panels: vec![
            Panel::Line(LinePanel {
                title: "errors over the last 10 s".into(),
                x_label: "leader speed v₁".into(),
                y_label: "max |error|".into(),
                log_x: true,
                log_y: true,
                series: vec![
                    line("followers[0].d_err.max", "|Δd|"),
                    line("followers[0].beta_err.max", "|Δβ|"),
                    line("followers[0].gamma.max", "|γ|"),
                ],
            }),
            Panel::Line(LinePanel {
                title: "settling time (errors below 1e-3)".into(),
                x_label: "leader speed v₁".into(),
                y_label: "settling time (s)".into(),
                log_x: true,
                log_y: false,
                series: vec![settle],
            }),
        ],
        size: (1600, 800),
    }
}
