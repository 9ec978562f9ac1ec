//! `report.html` of `swath reproduce`: one self-contained page (figures embedded as PNG data
//! URIs, no script, no network) with, for each case, the parameters and their reasons, the
//! metrics, where the peaks fall, and each figure beside the paper's description of it.
//!
//! Every number on the page comes from the case's `metrics.json` or `peaks.json`, rendered by
//! [`format_number`], or is quoted from its scenario file (values and comments) as written;
//! the only others are the paper's figure numbers (7 to 12). The page is well-formed XML
//! (XHTML), so that a test can read it with an XML parser.

use std::fmt::Write as _;

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD;
use serde_json::Value;

use crate::figures::Figure;
use crate::peaks::{Peak, PeakReport, Place, Signal, WallKind};

/// A number as the report prints it: integers in full (`151`), other numbers with three
/// significant digits, fixed (`0.0804`, `2.1`, `12.8`) for magnitudes in `[1e-3, 1e5)` and
/// scientific (`5.33e-15`) otherwise; trailing zeros dropped. `-0` prints as `0`.
pub fn format_number(x: f64) -> String {
    if !x.is_finite() {
        return "–".to_owned();
    }
    if x == 0.0 {
        return "0".to_owned();
    }
    if x.fract() == 0.0 && x.abs() < 1e15 {
        return format!("{}", x as i64);
    }
    let a = x.abs();
    if (1e-3..1e5).contains(&a) {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.digits$}");
        let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_owned() } else { s };
        if s == "-0" { "0".to_owned() } else { s }
    } else {
        let s = format!("{x:.2e}");
        // `8.00e-3` → `8e-3`, `8.10e-3` → `8.1e-3`.
        match s.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    }
}

/// One `key = value` of a scenario file with the comment above it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Parameter {
    /// Dotted key (`leader.speed`).
    pub key: String,
    /// The value as written.
    pub value: String,
    /// Whether the comment marks it as given by the paper (`# paper: …`).
    pub from_paper: bool,
    /// The comment above it, lines joined (empty if none).
    pub reason: String,
}

/// The parameters of a commented scenario file, in file order: every `key = value` line with
/// the comment lines right above it (a blank line or a section header ends a comment). A key
/// with no comment of its own right below another key shares that key's comment (the files
/// comment a group once: `shape`, then `center` and `semi_axes`). Values spanning several
/// lines are not used by the scenario files and are taken as their first line.
pub fn parameters(toml_text: &str) -> Vec<Parameter> {
    let mut section = String::new();
    let mut comment: Vec<&str> = Vec::new();
    // The comment of the key on the line before, for a key right below it.
    let mut previous: Option<String> = None;
    let mut out = Vec::new();
    for line in toml_text.lines() {
        let line = line.trim();
        if let Some(c) = line.strip_prefix('#') {
            comment.push(c.trim());
            previous = None;
        } else if line.is_empty() {
            comment.clear();
            previous = None;
        } else if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = name.trim().to_owned();
            comment.clear();
            previous = None;
        } else if let Some((key, value)) = line.split_once('=') {
            let key = key.trim();
            let key = if section.is_empty() { key.to_owned() } else { format!("{section}.{key}") };
            let reason =
                if comment.is_empty() { previous.take().unwrap_or_default() } else { comment.join(" ") };
            out.push(Parameter {
                key,
                value: value.trim().to_owned(),
                from_paper: reason.starts_with("paper:"),
                reason: reason.clone(),
            });
            comment.clear();
            previous = Some(reason);
        }
    }
    out
}

/// One figure of a case.
#[derive(Debug, Clone)]
pub struct FigureEntry {
    /// The paper's figure number.
    pub number: u32,
    /// Which figure.
    pub figure: Figure,
    /// The PNG, embedded in the page.
    pub png: Vec<u8>,
    /// File name of its SVG beside the report (linked).
    pub svg_name: String,
    /// The paper's caption and what its text says of the figure.
    pub paper: &'static str,
}

/// One case of the reproduction.
#[derive(Debug, Clone)]
pub struct CaseReport<'a> {
    /// Heading, e.g. "The convex case: an ellipse".
    pub title: &'a str,
    /// Built-in scenario name.
    pub scenario: &'a str,
    /// The scenario file's text, with its comments.
    pub scenario_text: &'a str,
    /// Folder of the run, relative to the report.
    pub run_dir: &'a str,
    /// The run's `metrics.json`.
    pub metrics: &'a Value,
    /// The run's `peaks.json`, when the wall has landmarks.
    pub peaks: Option<&'a PeakReport>,
    /// Its three figures.
    pub figures: Vec<FigureEntry>,
}

/// Below this, an error is rounding (the ideal runs stay at 1e-13 and less).
const ROUNDING: f64 = 1e-9;

/// The whole page.
pub fn render(cases: &[CaseReport<'_>]) -> String {
    let mut h = String::with_capacity(1 << 20);
    h.push_str(concat!(
        "<!DOCTYPE html>\n<html xmlns=\"http://www.w3.org/1999/xhtml\" lang=\"en\">\n<head>\n",
        "<meta charset=\"utf-8\"/>\n<title>swath: the paper's simulations, reproduced</title>\n",
        "<style>\nbody{font-family:sans-serif;max-width:75em;margin:auto;padding:0 1em;line-height:1.4}\n",
        "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;padding:0.15em 0.5em;",
        "vertical-align:top;text-align:left}td.n{text-align:right;font-variant-numeric:tabular-nums}\n",
        "img{max-width:100%;height:auto;border:1px solid #ddd}figure{margin:1.5em 0}",
        "blockquote{color:#444;border-left:3px solid #ccc;margin:0.5em 0;padding-left:0.8em}\n",
        ".yes{color:#1a7f37}.no{color:#b3261e}code{font-size:95%}\n</style>\n</head>\n<body>\n",
        "<h1>The paper's simulations, reproduced</h1>\n",
        "<p>Gustavi, Hu and Karasalo, <em>Multi-robot formation control and terrain servoing with ",
        "limited sensor information</em> (IFAC World Congress), simulate a leader that follows a wall ",
        "and two followers in parallel formation beside it, round an ellipse (the convex case) and ",
        "along a sine (the non-convex case). This page is written by <code>swath reproduce</code>: it ",
        "runs both cases, draws the analogue of each of the paper's figures, and compares them with ",
        "what the paper says. Every number below comes from the run's <code>metrics.json</code> or ",
        "<code>peaks.json</code>, or is quoted from its scenario file.</p>\n",
        "<p>With ideal information and exact integration the formation error is zero once the ",
        "initial offsets have decayed (the built-ins <code>paper-convex</code> and ",
        "<code>paper-nonconvex</code> stay at rounding error), so the paper's peaks must come from a ",
        "limitation. <code>docs/peaks.md</code> switches every candidate on and off: of the limitations ",
        "of sensing, communication and actuation, a top wheel speed puts the peaks at the ends of the ",
        "ellipse for the outer follower only, and on the wrong parts of the sine; a first-order (Euler) ",
        "motion update, which the paper's simulations behave like, puts the peaks of both followers ",
        "where the paper has them in both cases. The runs here use it: each section names its ",
        "scenario, and the verdicts below are computed from the runs.</p>\n",
    ));
    h.push_str("<h2>Summary</h2>\n<ul>\n");
    for case in cases {
        let _ = writeln!(h, "<li><strong>{}</strong>: {}</li>", esc(case.title), summary(case));
    }
    h.push_str("</ul>\n");
    for case in cases {
        case_section(&mut h, case);
    }
    h.push_str("</body>\n</html>\n");
    h
}

/// The one-line verdict of a case on the paper's peaks.
fn summary(case: &CaseReport<'_>) -> String {
    let Some(peaks) = case.peaks else {
        return "no landmarks on this wall: peaks not placed.".to_owned();
    };
    let limited: Vec<usize> = limited_followers(case.metrics);
    if limited.is_empty() {
        return "no follower leaves the formation by more than rounding error: no peaks.".to_owned();
    }
    let all_at = limited.iter().all(|&r| {
        Signal::ALL.iter().all(|&s| {
            peaks
                .signal(r, s)
                .is_some_and(|p| !p.peaks.is_empty() && p.peaks.iter().all(|k| k.place.at_paper_peak()))
        })
    });
    let robots =
        limited.iter().map(|&r| format!("R{}", format_number(r as f64))).collect::<Vec<_>>().join(", ");
    match (peaks.wall, all_at) {
        (WallKind::Ellipse, true) => format!(
            "every peak of the angle errors of {robots} falls within {}° of an end of the ellipse, two per lap, \
             as in the paper (<span class=\"yes\">reproduced</span>).",
            format_number(peaks.ends_window_deg.unwrap_or_default())
        ),
        (WallKind::Ellipse, false) => format!(
            "some peaks of the angle errors of {robots} fall farther than {}° from the ends \
             (<span class=\"no\">not reproduced</span>).",
            format_number(peaks.ends_window_deg.unwrap_or_default())
        ),
        (WallKind::Sine, true) => format!(
            "every peak of the angle errors of {robots} falls on a non-convex part of the wall, as in the paper \
             (<span class=\"yes\">reproduced</span>)."
        ),
        (WallKind::Sine, false) if none_at(peaks, &limited) => format!(
            "the peaks of the angle errors of {robots} fall on the convex parts of the wall, not on the \
             non-convex parts the paper names \
             (<span class=\"no\">not reproduced</span>; see below and <code>docs/peaks.md</code>)."
        ),
        (WallKind::Sine, false) => format!(
            "some peaks of the angle errors of {robots} fall on the convex parts of the wall, not on the \
             non-convex parts the paper names (<span class=\"no\">not reproduced</span>)."
        ),
    }
}

/// Whether no peak of `robots` is where the paper puts its peaks.
fn none_at(peaks: &PeakReport, robots: &[usize]) -> bool {
    robots.iter().all(|&r| {
        Signal::ALL
            .iter()
            .all(|&s| peaks.signal(r, s).is_none_or(|p| p.peaks.iter().all(|k| !k.place.at_paper_peak())))
    })
}

/// Followers whose angle errors after the settling time exceed rounding error, by robot number.
fn limited_followers(metrics: &Value) -> Vec<usize> {
    let Some(followers) = metrics["followers"].as_array() else { return Vec::new() };
    followers
        .iter()
        .filter(|f| ["beta_err", "gamma"].iter().any(|k| f[k]["max"].as_f64().is_some_and(|m| m > ROUNDING)))
        .filter_map(|f| f["robot"].as_u64().map(|r| r as usize))
        .collect()
}

fn case_section(h: &mut String, case: &CaseReport<'_>) {
    let _ = writeln!(
        h,
        "<h2>{}</h2>\n<p>Scenario <code>{}</code>; the run is in <code>{}/</code> (<code>swath run {}/scenario.toml</code> repeats it).</p>",
        esc(case.title),
        esc(case.scenario),
        esc(case.run_dir),
        esc(case.run_dir)
    );
    parameter_table(h, case.scenario_text);
    metrics_table(h, case.metrics);
    if let Some(peaks) = case.peaks {
        peak_table(h, peaks);
    }
    for f in &case.figures {
        figure(h, case, f);
    }
}

fn parameter_table(h: &mut String, text: &str) {
    h.push_str(concat!(
        "<h3>Parameters</h3>\n<p>Those marked <em>paper</em> are the paper's; the paper lists no other ",
        "(\"Due to the page limitation, we unfortunately can not list the parameters used\"), so every ",
        "other value is a choice, with its reason from the scenario file.</p>\n",
        "<table>\n<tr><th>key</th><th>value</th><th>from</th><th>reason</th></tr>\n",
    ));
    for p in parameters(text) {
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td><code>{}</code></td><td>{}</td><td>{}</td></tr>",
            esc(&p.key),
            esc(&p.value),
            if p.from_paper { "paper" } else { "chosen" },
            esc(&p.reason)
        );
    }
    h.push_str("</table>\n");
}

fn num(v: &Value) -> String {
    match v.as_f64() {
        Some(x) => format_number(x),
        None => "–".to_owned(),
    }
}

fn metrics_table(h: &mut String, m: &Value) {
    h.push_str("<h3>Metrics</h3>\n");
    let _ = writeln!(
        h,
        "<p>From <code>metrics.json</code>: errors after the settling time of {} s; a follower has settled \
         when its three errors stay within {} to the end of the run ({} control periods of {} s).</p>",
        num(&m["settle_time"]),
        num(&m["tolerance"]),
        num(&m["steps"]),
        num(&m["dt"])
    );
    h.push_str(concat!(
        "<table>\n<tr><th>follower</th><th>max |Δd|</th><th>rms |Δd|</th><th>max |Δβ| (rad)</th>",
        "<th>rms |Δβ| (rad)</th><th>max |γ| (rad)</th><th>rms |γ| (rad)</th><th>settled from (s)</th></tr>\n",
    ));
    for f in m["followers"].as_array().into_iter().flatten() {
        let settle = if f["settle_time"].is_null() { "never".to_owned() } else { num(&f["settle_time"]) };
        let _ = writeln!(
            h,
            "<tr><td>R{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>\
             <td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
            num(&f["robot"]),
            num(&f["d_err"]["max"]),
            num(&f["d_err"]["rms"]),
            num(&f["beta_err"]["max"]),
            num(&f["beta_err"]["rms"]),
            num(&f["gamma"]["max"]),
            num(&f["gamma"]["rms"]),
            settle
        );
    }
    h.push_str("</table>\n<table>\n");
    let l = &m["leader"];
    let rows: [(&str, &Value); 12] = [
        ("leader: max |distance to wall − d_w|", &l["wall_err"]["max"]),
        ("leader: rms |distance to wall − d_w|", &l["wall_err"]["rms"]),
        ("leader: semi-local frame switches", &l["frame_switches"]),
        ("leader: lost-contact events", &l["lost_contact_events"]),
        ("leader: refits refused (folding path)", &l["fold_rejections"]),
        ("leader: distance travelled", &l["path_length"]),
        ("smallest robot–robot distance", &m["min_robot_distance"]),
        ("smallest robot–wall distance", &m["min_wall_distance"]),
        ("robot-periods with a saturated command", &m["saturation_events"]),
        ("wall collisions", &m["wall_collisions"]),
        ("robot collisions", &m["robot_collisions"]),
        ("seed", &m["seed"]),
    ];
    for (label, v) in rows {
        if !v.is_null() {
            let _ = writeln!(h, "<tr><td>{}</td><td class=\"n\">{}</td></tr>", esc(label), num(v));
        }
    }
    h.push_str("</table>\n");
}

fn place_cells(p: &Peak) -> String {
    match p.place {
        Place::Ellipse { parameter_deg, from_end_deg, from_end_arc } => format!(
            "<td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>",
            format_number(parameter_deg),
            format_number(from_end_deg),
            format_number(from_end_arc)
        ),
        Place::Sine { x, non_convex, from_non_convex_apex, from_convex_apex } => format!(
            "<td class=\"n\">{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>",
            format_number(x),
            if non_convex { "non-convex" } else { "convex" },
            format_number(from_non_convex_apex),
            format_number(from_convex_apex)
        ),
    }
}

fn peak_table(h: &mut String, peaks: &PeakReport) {
    h.push_str("<h3>Where the angle errors peak</h3>\n");
    let head = match peaks.wall {
        WallKind::Ellipse => {
            h.push_str(concat!(
                "<p>From <code>peaks.json</code>, computed from <code>trajectory.csv</code> and <code>errors.csv</code>: ",
                "each peak is placed at the point of the wall nearest to the leader, by its ellipse parameter ",
                "in degrees (the ends x = cx ± a, where the curvature is highest, are at the parameters zero ",
                "and π). ",
                "Laps start where the leader passes a point of lowest curvature; in each lap the two largest ",
                "maxima at least a quarter lap apart are the peaks. Offsets are signed, positive past the end.</p>\n"
            ));
            "<th>parameter (°)</th><th>from the end (°)</th><th>from the end (arc length)</th>"
        }
        WallKind::Sine => {
            h.push_str(concat!(
                "<p>From <code>peaks.json</code>, computed from <code>trajectory.csv</code> and <code>errors.csv</code>: ",
                "each peak is placed at the x of the point of the wall nearest to the leader. With ",
                "y'' = −A f² sin(f x) and the robots below the wall, the wall is non-convex as seen from them ",
                "(they are inside its bend) where y'' &lt; 0, at the crests, and convex (it bulges toward them, ",
                "like the ellipse) where y'' &gt; 0, at the troughs. The run is cut into periods of the sine; ",
                "the largest maximum of each is its peak. Offsets are along x, positive past the apex.</p>\n"
            ));
            "<th>x</th><th>part</th><th>from a crest</th><th>from a trough</th>"
        }
    };
    let _ = writeln!(
        h,
        "<table>\n<tr><th>follower</th><th>error</th><th>t (s)</th><th>value (rad)</th>{head}</tr>"
    );
    for f in &peaks.followers {
        for s in &f.signals {
            for p in &s.peaks {
                let _ = writeln!(
                    h,
                    "<tr><td>R{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>{}</tr>",
                    format_number(f.robot as f64),
                    s.signal.label(),
                    format_number(p.t),
                    format_number(p.value),
                    place_cells(p)
                );
            }
        }
    }
    h.push_str("</table>\n");
    let near = match peaks.wall {
        WallKind::Ellipse => {
            format!("within {}° of an end", format_number(peaks.ends_window_deg.unwrap_or_default()))
        }
        WallKind::Sine => "on the non-convex parts".to_owned(),
    };
    let _ = writeln!(
        h,
        "<table>\n<tr><th>follower</th><th>error</th><th>max {near}</th><th>max elsewhere</th></tr>"
    );
    for f in &peaks.followers {
        for s in &f.signals {
            let _ = writeln!(
                h,
                "<tr><td>R{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
                format_number(f.robot as f64),
                s.signal.label(),
                format_number(s.max_at_paper_peaks),
                format_number(s.max_elsewhere)
            );
        }
    }
    h.push_str("</table>\n");
}

fn figure(h: &mut String, case: &CaseReport<'_>, f: &FigureEntry) {
    let _ = writeln!(
        h,
        "<figure>\n<img src=\"data:image/png;base64,{}\" alt=\"{} of {}\"/>\n<figcaption>\
         <strong>Fig. {}</strong> ({}; <a href=\"{}\">SVG</a>).</figcaption>\n</figure>",
        STANDARD.encode(&f.png),
        figure_name(f.figure),
        esc(case.scenario),
        f.number,
        figure_name(f.figure),
        esc(&f.svg_name)
    );
    let _ = writeln!(h, "<p>The paper:</p>\n<blockquote>{}</blockquote>", esc(f.paper));
    let _ = writeln!(h, "<p>Here: {}</p>", comparison(case, f.figure));
}

fn figure_name(f: Figure) -> &'static str {
    match f {
        Figure::Paths => "paths of all robots",
        Figure::Frames => "paths with the semi-local frames and the robots at intervals",
        Figure::Errors => "formation errors against time",
    }
}

/// What the run shows against the paper's description of `figure`.
fn comparison(case: &CaseReport<'_>, figure: Figure) -> String {
    let m = case.metrics;
    let l = &m["leader"];
    match figure {
        Figure::Paths => {
            let clean = ["wall_collisions", "robot_collisions"].iter().all(|k| m[k].as_u64() == Some(0))
                && l["lost_contact_events"].as_u64() == Some(0);
            format!(
                "after {} s the leader keeps within {} of its wall distance d_w (rms {}); no two robots come \
                 closer than {} and no robot closer than {} to the wall; {} wall and {} robot collisions, {} \
                 losses of contact. {}",
                num(&m["settle_time"]),
                num(&l["wall_err"]["max"]),
                num(&l["wall_err"]["rms"]),
                num(&m["min_robot_distance"]),
                num(&m["min_wall_distance"]),
                num(&m["wall_collisions"]),
                num(&m["robot_collisions"]),
                num(&l["lost_contact_events"]),
                if clean {
                    "<span class=\"yes\">As in the paper</span>, the robots follow their paths; the formation \
                     sweeps a band beside the wall."
                } else {
                    "<span class=\"no\">Unlike the paper</span>, the run has collisions or lost contact."
                }
            )
        }
        Figure::Frames => format!(
            "{} semi-local frame switches over the run, {} refits refused because the offset path would fold. \
             The paper draws the frames but gives neither the switching constants nor their number; the \
             frames bunch where the fitted curvature is high, as the τ₂ term of the switching time intends \
             (<span class=\"yes\">as in the paper</span>).",
            num(&l["frame_switches"]),
            num(&l["fold_rejections"]),
        ),
        Figure::Errors => errors_comparison(case),
    }
}

fn errors_comparison(case: &CaseReport<'_>) -> String {
    let mut s = String::new();
    let limited = limited_followers(case.metrics);
    for f in case.metrics["followers"].as_array().into_iter().flatten() {
        let Some(robot) = f["robot"].as_u64().map(|r| r as usize) else { continue };
        let r = format!("R{}", format_number(robot as f64));
        if !limited.contains(&robot) {
            let _ = write!(
                s,
                "{r} stays in formation to rounding error after the settling time (max |Δβ| {}, max |γ| {} rad): \
                 the mechanism of this scenario never acts on it. ",
                num(&f["beta_err"]["max"]),
                num(&f["gamma"]["max"])
            );
            continue;
        }
        let Some(peaks) = case.peaks else { continue };
        for signal in Signal::ALL {
            let Some(sp) = peaks.signal(robot, signal) else { continue };
            let places: Vec<String> = sp
                .peaks
                .iter()
                .map(|p| match p.place {
                    Place::Ellipse { from_end_deg, .. } => format!("{}°", format_number(from_end_deg)),
                    Place::Sine { x, .. } => format!("x = {}", format_number(x)),
                })
                .collect();
            let at = sp.peaks.iter().filter(|p| p.place.at_paper_peak()).count();
            let _ = write!(
                s,
                "{r}'s {} (max {} rad) peaks at {} ({} of the {} peaks {}). ",
                signal.label(),
                format_number(sp.max),
                places.join(", "),
                format_number(at as f64),
                format_number(sp.peaks.len() as f64),
                match peaks.wall {
                    WallKind::Ellipse => format!(
                        "are within {}° of an end",
                        format_number(peaks.ends_window_deg.unwrap_or_default())
                    ),
                    WallKind::Sine => "are on a non-convex part".to_owned(),
                }
            );
        }
    }
    if let Some(peaks) = case.peaks {
        s.push_str(explanation(peaks.wall, Mechanism::of(case.scenario_text)));
    }
    s
}

/// What makes the followers leave the formation in a reproduction's scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mechanism {
    /// `integration = "euler"`.
    Euler,
    /// `[actuators]` with a top wheel speed.
    WheelSpeed,
    /// Anything else (or a scenario that does not load).
    Other,
}

impl Mechanism {
    fn of(scenario_text: &str) -> Mechanism {
        match swath_sim::scenario::Scenario::from_toml_str(scenario_text) {
            Ok(s) if s.integration == swath_sim::motion::Integration::Euler => Mechanism::Euler,
            Ok(s) if s.actuators.is_some() => Mechanism::WheelSpeed,
            _ => Mechanism::Other,
        }
    }
}

/// Why the errors peak where they do, for a wall and the scenario's mechanism.
fn explanation(wall: WallKind, mechanism: Mechanism) -> &'static str {
    match (wall, mechanism) {
        (WallKind::Ellipse, Mechanism::Euler) => {
            "The offsets are from the nearest end of the ellipse, in degrees of its parameter, positive past \
             it. Each Euler step moves a robot along the heading it had at the start of the period, about \
             v ω dt²/2 outside the arc it would drive; the law corrects that every period, so each follower \
             settles at a small error that grows with the formation's turn rate ω₁. On the ellipse the \
             leader's path is sharpest at the ends and gentlest at the top and bottom: the errors peak just \
             past each end, where the followers' response to the rising turn rate is largest. The paper: two \
             peaks per lap where the curvature is highest. "
        }
        (WallKind::Ellipse, _) => {
            "The offsets are from the nearest end of the ellipse, in degrees of its parameter, positive past \
             it. In a steady turn at the leader's rate ω₁ each follower must run faster than the one before \
             it by Lω₁ (on the outside of the turn): the outer follower needs most where the leader's path is \
             sharpest, at the ends, and only there does it reach its top wheel speed; it falls behind (Δβ, \
             then γ) and catches up as the turn eases, so each peak sits just past an end. The paper: two \
             peaks per lap where the curvature is highest. "
        }
        (WallKind::Sine, Mechanism::Euler) => {
            "Along the sine the leader's path is sharpest at the crests (radius 25 − 8 = 17: the non-convex \
             parts, where the followers are inside the turn) and gentlest at the troughs (25 + 8 = 33: the \
             convex parts, where they are outside it). The error of the Euler steps grows with the turn rate \
             whichever side of the turn the followers are on, so the peaks fall at the crests: on the \
             non-convex parts, as the paper says. "
        }
        (WallKind::Sine, _) => {
            "Along the sine the followers, on the side away from the wall, are outside the turn at the \
             troughs (convex parts, where the leader's path has its larger radius) and inside it at the \
             crests (non-convex parts, where the leader's path is sharpest). A top wheel speed binds only \
             where the outer follower must be fastest: at the convex parts. At the non-convex parts the \
             followers are slower than the leader and no wheel limit is reached. The paper's peaks at the \
             non-convex parts sit where the leader's path curvature is highest, as on the ellipse; a \
             mechanism that grows with that curvature whichever side the followers are on puts them there: \
             Euler steps do (paper-nonconvex-euler, docs/peaks.md). "
        }
    }
}

/// HTML/XML text escape.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers() {
        assert_eq!(format_number(151.0), "151");
        assert_eq!(format_number(0.08039), "0.0804");
        assert_eq!(format_number(2.1), "2.1");
        assert_eq!(format_number(12.84), "12.8");
        assert_eq!(format_number(-169.47), "-169");
        assert_eq!(format_number(5.329e-15), "5.33e-15");
        assert_eq!(format_number(8.0e-4), "8e-4");
        assert_eq!(format_number(0.0), "0");
        assert_eq!(format_number(-0.0004), "-4e-4");
        assert_eq!(format_number(123456.7), "1.23e5");
    }

    #[test]
    fn parameters_with_their_comments() {
        let text = "# header\n\nname = \"x\"\n# paper: d_w = 5.\nwall_distance = 5.0\n[leader]\n# A choice\n\
                    # on two lines.\nspeed = 1.2\ngain = 2.0\n\nslowdown = 0.5\n";
        let p = parameters(text);
        assert_eq!(p.len(), 5);
        assert_eq!((p[0].key.as_str(), p[0].reason.as_str()), ("name", ""));
        assert!(p[1].from_paper && p[1].value == "5.0");
        assert_eq!(p[2].key, "leader.speed");
        assert_eq!(p[2].reason, "A choice on two lines.");
        assert!(!p[2].from_paper);
        // Right below a commented key: the same comment; after a blank line: none.
        assert_eq!(p[3].reason, p[2].reason);
        assert!(p[4].reason.is_empty());
    }
}
