//! Long chains (issue 5, `docs/chains.md`): peak formation error against robot index, and the
//! wheel-speed bound on a chain in a steady turn.
//!
//! `cargo run --release -p swath-plot --example chains -- docs/chains` runs the chains of
//! [`swath_sim::chains`] and writes `docs/chains.csv` (one row per case and follower),
//! `docs/chains-errors.svg` and `docs/chains-turn.svg` (and PNGs of both), and prints the numbers that
//! `docs/chains.md` quotes.
//!
//! - straight leader, robot 2 perturbed, chains of 10, 100 and 1 000 followers, ideal and
//!   limited information (40 s);
//! - steady turn, no perturbation, wheel limit 2 with wheel base 0.5, at turn rates inside and
//!   outside the closed-form bound (20 s).

use std::fmt::Write as _;

use plotters::coord::Shift;
use plotters::prelude::*;
use swath_plot::{DrawResult, Picture, write_svg_and_png};
use swath_sim::chains::{
    ChainError, ChainRun, Divergence, FollowerPeaks, Information, SPACING, Wheels, longest_chain_in_turn,
    turn_speed,
};

const WHEELS: Wheels = Wheels { wheel_base: 0.5, max_wheel_speed: 2.0 };
/// Smallest value drawn on the log axes (exact zeros are drawn there).
const FLOOR: f64 = 1e-17;
/// Pixels of the errors figure: the chart, and below it a legend of one line per series.
const ERRORS_SIZE: (u32, u32) = (1100, 880);
const ERRORS_LEGEND_HEIGHT: u32 = 175;

struct Case {
    name: String,
    run: ChainRun,
    peaks: Vec<FollowerPeaks>,
    diverged: Option<Divergence>,
}

impl Case {
    fn new(name: String, run: ChainRun) -> Result<Case, ChainError> {
        eprintln!("running {name}");
        let outcome = run.outcome()?;
        Ok(Case { name, run, peaks: outcome.peaks, diverged: outcome.diverged })
    }
}

const USAGE: &str = "usage: cargo run --release -p swath-plot --example chains -- [STEM]\n\
    writes STEM.csv, STEM-errors.svg/.png and STEM-turn.svg/.png (default STEM: docs/chains)";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let stem = match std::env::args_os().nth(1).map(std::ffi::OsString::into_string) {
        None => "docs/chains".to_owned(),
        Some(Ok(stem)) => stem,
        Some(Err(_)) => {
            eprintln!("error: the output stem is not UTF-8\n{USAGE}");
            std::process::exit(2);
        }
    };
    if stem == "-h" || stem == "--help" {
        println!("{USAGE}");
        return Ok(());
    }
    // A flag, or a folder that is not there: refused before the minute of runs.
    let folder = std::path::Path::new(&stem).parent().filter(|p| !p.as_os_str().is_empty());
    // The stem's file name, before which the figures' suffixes go.
    let name = &stem[stem.rfind('/').map_or(0, |i| i + 1)..];
    let problem = if std::env::args_os().count() > 2 {
        Some("one output stem expected".to_owned())
    } else if stem.starts_with('-') || folder.is_some_and(|f| !f.is_dir()) || matches!(name, "" | "." | "..")
    {
        Some(format!("{stem}: not an output stem in an existing folder"))
    } else {
        None
    };
    if let Some(problem) = problem {
        eprintln!("error: {problem}\n{USAGE}");
        std::process::exit(2);
    }
    let mut cases = Vec::new();
    for information in [Information::Noise, Information::Latency] {
        for perturb_first in [true, false] {
            let run = ChainRun { followers: 1000, information, perturb_first, ..ChainRun::default() };
            let name = format!("straight-{information:?}-1000-perturbed-{perturb_first}").to_lowercase();
            cases.push(Case::new(name, run)?);
        }
    }
    let run = ChainRun {
        followers: 1000,
        information: Information::Limited,
        perturb_first: false,
        ..ChainRun::default()
    };
    cases.push(Case::new("straight-limited-1000-perturbed-false".into(), run)?);
    for information in [Information::Ideal, Information::Limited] {
        for followers in [10, 100, 1000] {
            let run = ChainRun { followers, information, ..ChainRun::default() };
            let name = format!("straight-{information:?}-{followers}").to_lowercase();
            cases.push(Case::new(name, run)?);
        }
    }
    let turns = [(30, 0.05), (1000, 4.5e-4), (1000, 6e-4)];
    for (followers, omega) in turns {
        let run = ChainRun {
            followers,
            duration: 20.0,
            leader_turn_rate: omega,
            perturb_first: false,
            wheels: Some(WHEELS),
            ..ChainRun::default()
        };
        let name = format!("turn-{omega:e}-{followers}");
        cases.push(Case::new(name, run)?);
    }

    let mut csv = String::from(
        "case,followers,robot,peak_d_err,peak_beta_err,peak_gamma,rms_d_err_after_20s,top_speed,saturated_at\n",
    );
    // Every robot up to 21, then every tenth: enough to redraw the figures.
    let kept = |robot: usize| robot <= 21 || robot % 10 == 1;
    for c in &cases {
        for p in c.peaks.iter().filter(|p| kept(p.robot)) {
            let sat = p.saturated_at.map_or(String::new(), |t| format!("{t}"));
            writeln!(
                csv,
                "{},{},{},{:.3e},{:.3e},{:.3e},{:.3e},{:.3e},{sat}",
                c.name, c.run.followers, p.robot, p.d_err, p.beta_err, p.gamma, p.d_err_rms, p.speed
            )?;
        }
    }
    write_atomic(&format!("{stem}.csv"), csv.as_bytes())?;

    report(&cases);
    let dir = folder.unwrap_or(std::path::Path::new(""));
    write_svg_and_png(&ErrorsFigure(&cases), ERRORS_SIZE, dir, &format!("{name}-errors"))?;
    write_svg_and_png(&TurnFigure(&cases), (1100, 800), dir, &format!("{name}-turn"))?;
    Ok(())
}

/// Writes `bytes` to `path` through a temporary name ([`swath_sim::record::write_atomic`]).
fn write_atomic(path: &str, bytes: &[u8]) -> Result<(), Box<dyn std::error::Error>> {
    swath_sim::record::write_atomic(std::path::Path::new(path), bytes)
        .map_err(|e| format!("{path}: {e}").into())
}

/// The peak errors against robot index of the straight chains, as a [`Picture`].
struct ErrorsFigure<'a>(&'a [Case]);

impl Picture for ErrorsFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        errors_figure(root, self.0)
    }
}

/// The speeds along the chains in a steady turn, as a [`Picture`].
struct TurnFigure<'a>(&'a [Case]);

impl Picture for TurnFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        turn_figure(root, self.0)
    }
}

/// The numbers `docs/chains.md` quotes.
fn report(cases: &[Case]) {
    let max_of = |p: &[FollowerPeaks], f: fn(&FollowerPeaks) -> f64| p.iter().map(f).fold(0.0, f64::max);
    for c in cases.iter().filter(|c| c.name.starts_with("straight")) {
        let p = &c.peaks;
        let at = |robot: usize| p.iter().find(|q| q.robot == robot);
        if let Some(d) = c.diverged {
            println!("{}: DIVERGED: robot {}'s command non-finite at t = {} s", c.name, d.robot, d.t);
        }
        println!(
            "{}: robot 2 peak |Δd| {:.3e}, |Δβ| {:.3e}; robots ≥ 3: max peak |Δd| {:.3e}, |Δβ| {:.3e}, |γ| {:.3e}",
            c.name,
            p[0].d_err,
            p[0].beta_err,
            max_of(&p[1..], |q| q.d_err),
            max_of(&p[1..], |q| q.beta_err),
            max_of(&p[1..], |q| q.gamma),
        );
        for robot in [2, 3, 5, 11, 21, 51, 101, 201, 301, 401, 501, 701, 1001] {
            if let Some(q) = at(robot) {
                println!(
                    "    robot {robot}: peak |Δd| {:.3e}, rms Δd after 20 s {:.3e}, peak |Δβ| {:.3e}, top speed {:.3e}",
                    q.d_err, q.d_err_rms, q.beta_err, q.speed
                );
            }
        }
    }
    // A chain's first robots do not depend on the robots behind them (information flows one
    // way, and every robot's noise has its own stream): the shorter chains are prefixes.
    for information in ["ideal", "limited"] {
        let get = |n: usize| {
            cases.iter().find(|c| c.name == format!("straight-{information}-{n}")).map(|c| &c.peaks)
        };
        if let (Some(a), Some(b), Some(c)) = (get(10), get(100), get(1000)) {
            println!(
                "{information}: 10 a prefix of 100: {}, of 1000: {}; 100 of 1000: {}",
                a[..] == b[..10],
                a[..] == c[..10],
                b[..] == c[..100]
            );
        }
    }
    for c in cases.iter().filter(|c| c.name.starts_with("turn")) {
        let omega = c.run.leader_turn_rate;
        let bound = longest_chain_in_turn(c.run.leader_speed, omega, WHEELS);
        let first = c.peaks.iter().find(|p| p.saturated_at.is_some()).map(|p| p.robot);
        let holding = c.peaks.iter().take_while(|p| p.saturated_at.is_none()).collect::<Vec<_>>();
        println!(
            "{}: ω₁ = {omega}, closed-form bound {bound:?} followers (robots up to {:?}); first robot to saturate: {first:?}; \
             max peak |Δd| of the robots before it {:.3e}; peak |Δd| of it {:.3e}",
            c.name,
            bound.map(|b| b + 1),
            max_of(&holding.iter().map(|p| **p).collect::<Vec<_>>(), |q| q.d_err),
            first.and_then(|r| c.peaks.iter().find(|p| p.robot == r)).map_or(0.0, |p| p.d_err),
        );
    }
}

/// One quantity of a follower's peaks.
type Measure = fn(&FollowerPeaks) -> f64;

fn series(peaks: &[FollowerPeaks], f: Measure) -> Vec<(f64, f64)> {
    peaks.iter().map(|p| (p.robot as f64, f(p).max(FLOOR))).collect()
}

fn errors_figure<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, cases: &[Case]) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(
        "Peak formation error against robot index over 40 s: straight leader, robot 2 perturbed",
        ("sans-serif", 22),
    )?;
    let (plot, legend) = root.split_vertically(root.dim_in_pixel().1 - ERRORS_LEGEND_HEIGHT);
    let mut chart = ChartBuilder::on(&plot)
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d((1.8f64..1100.0).log_scale(), (FLOOR..1e4).log_scale())?;
    chart
        .configure_mesh()
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .x_desc("robot index i (2 is the perturbed first follower)")
        .y_desc("error (length unit or rad)")
        .label_style(("sans-serif", 16))
        .draw()?;
    let pick = |name: &str| cases.iter().find(|c| c.name == name);
    let until = |c: &Case| {
        c.diverged
            .map_or(String::new(), |d| format!(" (until robot {} overflowed at t = {} s)", d.robot, d.t))
    };
    let d_err: Measure = |p| p.d_err;
    let mut lines: Vec<(&[FollowerPeaks], Measure, RGBColor, String)> = Vec::new();
    let styles = [
        ("straight-ideal-1000", d_err, RGBColor(31, 119, 180), "ideal: peak |Δd|"),
        ("straight-ideal-1000", (|p| p.beta_err) as Measure, RGBColor(120, 170, 220), "ideal: peak |Δβ|"),
        (
            "straight-limited-100",
            d_err,
            RGBColor(214, 39, 40),
            "latency, noise, loss, 100 followers: peak |Δd|",
        ),
        (
            "straight-limited-1000",
            d_err,
            RGBColor(240, 150, 150),
            "latency, noise, loss, 1 000 followers: peak |Δd|",
        ),
        (
            "straight-noise-1000-perturbed-false",
            d_err,
            RGBColor(44, 160, 44),
            "noise only, robot 2 not perturbed: peak |Δd|",
        ),
        (
            "straight-latency-1000-perturbed-false",
            d_err,
            RGBColor(148, 103, 189),
            "latency and loss only, not perturbed: peak |Δd|",
        ),
    ];
    for (name, f, color, label) in styles {
        if let Some(c) = pick(name) {
            // Past the robot whose command overflowed, the chain's numbers mean nothing: the
            // line stops at the last robot before it.
            let end = c.diverged.map_or(c.peaks.len(), |d| c.peaks.partition_point(|p| p.robot < d.robot));
            lines.push((&c.peaks[..end], f, color, format!("{label}{}", until(c))));
        }
    }
    let mut entries = Vec::new();
    for (peaks, f, color, label) in lines {
        chart.draw_series(LineSeries::new(series(peaks, f), color.stroke_width(2)))?;
        entries.push((color, label));
    }
    // The legend goes under the chart: every part of the chart has a curve that matters.
    let x0 = 100;
    for (k, (color, label)) in entries.into_iter().enumerate() {
        let y = 12 + 26 * k as i32;
        legend.draw(&PathElement::new(vec![(x0, y), (x0 + 32, y)], color.stroke_width(3)))?;
        legend.draw(&Text::new(label, (x0 + 44, y), ("sans-serif", 16)))?;
    }
    Ok(())
}

fn turn_figure<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, cases: &[Case]) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(
        "Steady turn, 1 000 followers outside it: wheel limit 2, wheel base 0.5, leader at speed 1",
        ("sans-serif", 22),
    )?;
    let (top, bottom) = root.split_vertically(380);
    let turns: Vec<&Case> =
        cases.iter().filter(|c| c.name.starts_with("turn") && c.run.followers == 1000).collect();
    let colors = [RGBColor(31, 119, 180), RGBColor(214, 39, 40)];
    let mut chart = ChartBuilder::on(&top)
        .margin(20)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(0f64..1002.0, 0f64..2.8)?;
    chart
        .configure_mesh()
        .x_label_formatter(&|v| format!("{v:.0}"))
        .x_desc("robot index i")
        .y_desc("faster wheel's speed")
        .label_style(("sans-serif", 16))
        .draw()?;
    let half_base = 0.5 * WHEELS.wheel_base;
    for (c, color) in turns.iter().zip(colors) {
        let omega = c.run.leader_turn_rate;
        let need = (1..=1001).map(|i| (i as f64, turn_speed(1.0, omega, i) + omega * half_base));
        let bound = longest_chain_in_turn(1.0, omega, WHEELS).map_or(0, |b| b + 1);
        chart
            .draw_series(LineSeries::new(need, color.stroke_width(2)))?
            .label(format!(
                "ω₁ = {omega}: v₁ + (i − 1)Lω₁ + ω₁b/2 (L = {SPACING}); holds up to robot {}",
                bound.min(1001)
            ))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2)));
    }
    chart
        .draw_series(LineSeries::new([(0.0, 2.0), (1002.0, 2.0)], BLACK.stroke_width(1)))?
        .label("wheel limit")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 16))
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()?;

    let mut chart = ChartBuilder::on(&bottom)
        .margin(20)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(0f64..1002.0, (FLOOR..100.0).log_scale())?;
    chart
        .configure_mesh()
        .x_label_formatter(&|v| format!("{v:.0}"))
        .x_desc("robot index i")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .y_desc("peak |Δd| over 20 s")
        .label_style(("sans-serif", 16))
        .draw()?;
    for (c, color) in turns.iter().zip(colors) {
        let omega = c.run.leader_turn_rate;
        chart
            .draw_series(LineSeries::new(series(&c.peaks, |p| p.d_err), color.stroke_width(2)))?
            .label(format!("ω₁ = {omega}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 16))
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()?;
    Ok(())
}
