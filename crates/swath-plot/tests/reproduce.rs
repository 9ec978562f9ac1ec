//! `swath_plot::reproduce::reproduce` end to end, run once into a temporary folder: the twelve
//! figures parse and decode and are not blank, the report is self-contained and every number
//! in it comes from the runs' `metrics.json` / `peaks.json` or the scenario files, and the
//! peaks fall where the paper says — checked from the runs' CSV files with
//! code independent of `swath_plot::peaks`.

use std::collections::BTreeSet;
use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use swath_core::math::{Vec2, wrap_angle};
use swath_plot::report::format_number;
use swath_plot::reproduce::{CASES, ReproduceError, reproduce};
use swath_sim::scenario::{Scenario, builtin};
use swath_sim::wall::{Wall, WallShape};

/// The reproduction, made once for every test of this file: its folder and the files listed.
fn output() -> &'static (PathBuf, Vec<PathBuf>) {
    static OUT: OnceLock<(tempfile::TempDir, (PathBuf, Vec<PathBuf>))> = OnceLock::new();
    let (_, out) = OUT.get_or_init(|| {
        let tmp = tempfile::tempdir().expect("temp dir");
        let dir = tmp.path().join("repro");
        let mut lines = Vec::new();
        let written = reproduce(&dir, &mut |l| lines.push(l.to_owned())).expect("reproduce");
        assert!(!lines.is_empty(), "progress is reported");
        (tmp, (dir, written))
    });
    out
}

#[test]
fn twelve_figures_and_the_report_are_listed_and_nothing_is_left_over() {
    let (dir, written) = output();
    let names: Vec<String> =
        written.iter().map(|p| p.strip_prefix(dir).unwrap().to_string_lossy().into_owned()).collect();
    let mut expected = Vec::new();
    for case in &CASES {
        for (n, stem) in case.figures.iter().zip(["paths", "frames", "errors"]) {
            for ext in ["svg", "png"] {
                expected.push(format!("fig{n}-{}-{stem}.{ext}", case.key));
            }
        }
    }
    expected.push("report.html".to_owned());
    assert_eq!(names, expected);
    let listing: BTreeSet<String> =
        fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    let mut want: BTreeSet<String> = expected.into_iter().collect();
    want.extend(CASES.iter().map(|c| c.key.to_owned()));
    assert_eq!(listing, want, "exactly the figures, the report and the two run folders");
    let parent: Vec<String> = fs::read_dir(dir.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(parent, ["repro"], "no partial folder left beside it");
    for case in &CASES {
        for f in ["metrics.json", "peaks.json", "scenario.toml", "errors.csv", "trajectory.csv"] {
            assert!(dir.join(case.key).join(f).is_file(), "{}/{f}", case.key);
        }
    }
}

/// Each SVG is XML with the stated size and a caption naming the paper's figure; each PNG
/// decodes at that size, 1200 × 900, and is not blank (text and curves: many non-white pixels
/// and several colours).
#[test]
fn every_figure_parses_decodes_at_its_size_and_is_not_blank() {
    let (_, written) = output();
    for path in written.iter().filter(|p| p.extension().is_some_and(|e| e == "svg")) {
        let text = fs::read_to_string(path).unwrap();
        let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let root = doc.root_element();
        assert_eq!((root.attribute("width"), root.attribute("height")), (Some("1200"), Some("900")));
        let name = path.file_name().unwrap().to_string_lossy();
        let number = name.trim_start_matches("fig").split('-').next().unwrap();
        let caption = format!("Fig. {number}.");
        let texts: String = doc.descendants().filter(|n| n.is_text()).filter_map(|n| n.text()).collect();
        assert!(texts.contains(&caption), "{name}: no caption {caption:?}");
    }
    for path in written.iter().filter(|p| p.extension().is_some_and(|e| e == "png")) {
        let decoder = png::Decoder::new(std::io::BufReader::new(fs::File::open(path).unwrap()));
        let mut reader = decoder.read_info().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut buf = vec![0; reader.output_buffer_size().expect("size")];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (1200, 900), "{}", path.display());
        let pixels = &buf[..info.buffer_size()];
        let channels = info.color_type.samples();
        let mut colours = BTreeSet::new();
        let mut ink = 0usize;
        for px in pixels.chunks(channels) {
            if px[..3] != [255, 255, 255] {
                ink += 1;
            }
            if colours.len() < 64 {
                colours.insert(px[..3].to_vec());
            }
        }
        // Axes, labels and curves cover far more than 1 % of the picture.
        assert!(ink > 1200 * 900 / 100, "{}: {ink} non-white pixels", path.display());
        assert!(colours.len() >= 8, "{}: {} colours", path.display(), colours.len());
    }
}

/// The report, parsed as XML (its `<!DOCTYPE html>` is a DTD to the parser).
fn parse_html(text: &str) -> roxmltree::Document<'_> {
    let opts = roxmltree::ParsingOptions { allow_dtd: true, ..roxmltree::ParsingOptions::default() };
    roxmltree::Document::parse_with_options(text, opts).expect("report.html is well-formed XML")
}

/// The report is one XHTML page: no script, no external resource, every figure embedded.
#[test]
fn report_is_self_contained() {
    let (dir, _) = output();
    let text = fs::read_to_string(dir.join("report.html")).unwrap();
    let doc = parse_html(&text);
    assert!(doc.descendants().all(|n| !n.has_tag_name("script") && !n.has_tag_name("link")));
    let images: Vec<_> = doc.descendants().filter(|n| n.has_tag_name("img")).collect();
    assert_eq!(images.len(), 6);
    for img in images {
        assert!(img.attribute("src").unwrap().starts_with("data:image/png;base64,"));
    }
    for n in doc.descendants().filter(|n| n.is_element()) {
        for a in ["src", "href"] {
            if let Some(v) = n.attribute(a) {
                assert!(!v.contains("://"), "{a}={v}: no network resource");
            }
        }
    }
    let style: String =
        doc.descendants().filter(|n| n.has_tag_name("style")).filter_map(|n| n.text()).collect();
    assert!(!style.contains("url(") && !style.contains("@import"), "the style loads nothing");
    for n in 7..=12 {
        assert!(text.contains(&format!("Fig. {n}")), "Fig. {n} is named");
    }
}

/// Numbers written in running text: digits with an optional fraction and exponent (`2.15`,
/// `5.33e-15`), signs left off.
fn numbers(text: &str) -> Vec<String> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if !b[i].is_ascii_digit() {
            i += 1;
            continue;
        }
        let start = i;
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        if i + 1 < b.len() && b[i] == b'.' && b[i + 1].is_ascii_digit() {
            i += 1;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
        }
        if i + 1 < b.len() && (b[i] == b'e' || b[i] == b'E') {
            let mut j = i + 1;
            if j < b.len() && (b[j] == b'-' || b[j] == b'+') {
                j += 1;
            }
            if j < b.len() && b[j].is_ascii_digit() {
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
                i = j;
            }
        }
        out.push(text[start..i].to_owned());
    }
    out
}

fn json_numbers(v: &serde_json::Value, out: &mut Vec<f64>) {
    match v {
        serde_json::Value::Number(n) => out.extend(n.as_f64()),
        serde_json::Value::Array(a) => a.iter().for_each(|v| json_numbers(v, out)),
        serde_json::Value::Object(o) => o.values().for_each(|v| json_numbers(v, out)),
        _ => {}
    }
}

/// The text of the page a reader sees: every text node outside `<style>`, and the `alt` texts.
fn visible_text(html: &str) -> String {
    let doc = parse_html(html);
    let mut s = String::new();
    for n in doc.descendants() {
        if n.is_text() && !n.ancestors().any(|a| a.has_tag_name("style")) {
            s.push_str(n.text().unwrap_or(""));
            s.push(' ');
        }
        if let Some(alt) = n.attribute("alt") {
            s.push_str(alt);
            s.push(' ');
        }
    }
    s
}

/// Every number on the page is a value of metrics.json or peaks.json as `format_number`
/// prints it (or exactly), a number written in one of the scenario files (values and the
/// comments that justify them), or one of the paper's figure numbers 7 to 12; and the metrics
/// it reports are there, in that format.
#[test]
fn every_number_in_the_report_comes_from_the_runs_or_the_scenarios() {
    let (dir, _) = output();
    let html = fs::read_to_string(dir.join("report.html")).unwrap();
    let text = visible_text(&html);
    let mut values = Vec::new();
    let mut allowed_tokens = BTreeSet::new();
    for case in &CASES {
        for file in ["metrics.json", "peaks.json"] {
            let json: serde_json::Value =
                serde_json::from_str(&fs::read_to_string(dir.join(case.key).join(file)).unwrap()).unwrap();
            json_numbers(&json, &mut values);
        }
        allowed_tokens.extend(numbers(builtin(case.scenario).unwrap()));
    }
    let rendered: BTreeSet<String> = values.iter().map(|&v| format_number(v.abs())).collect();
    let figure_numbers: BTreeSet<String> = (7..=12).map(|n: u32| n.to_string()).collect();
    let exact: Vec<f64> =
        values.iter().map(|v| v.abs()).chain(allowed_tokens.iter().filter_map(|t| t.parse().ok())).collect();
    let mut stray = Vec::new();
    for token in numbers(&text) {
        let ok = rendered.contains(&token)
            || allowed_tokens.contains(&token)
            || figure_numbers.contains(&token)
            || token.parse::<f64>().is_ok_and(|x| exact.contains(&x));
        if !ok {
            stray.push(token);
        }
    }
    assert!(stray.is_empty(), "numbers in report.html from nowhere: {stray:?}");

    // The metrics are rendered: each follower's maxima and the leader's wall error.
    for case in &CASES {
        let m: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(dir.join(case.key).join("metrics.json")).unwrap())
                .unwrap();
        let mut want =
            vec![m["leader"]["wall_err"]["max"].as_f64().unwrap(), m["saturation_events"].as_f64().unwrap()];
        for f in m["followers"].as_array().unwrap() {
            for k in ["d_err", "beta_err", "gamma"] {
                want.push(f[k]["max"].as_f64().unwrap());
                want.push(f[k]["rms"].as_f64().unwrap());
            }
        }
        for v in want {
            let s = format_number(v);
            assert!(text.contains(&s), "{}: {s} (from {v}) is not in the report", case.key);
        }
    }
    // Every parameter of each scenario file is listed with its reason.
    for case in &CASES {
        for p in swath_plot::report::parameters(builtin(case.scenario).unwrap()) {
            assert!(text.contains(&p.key), "{}: parameter {} missing", case.key, p.key);
            if !p.reason.is_empty() {
                assert!(text.contains(&p.reason), "{}: reason of {} missing", case.key, p.key);
            }
        }
    }
}

// -------------------------------------------------------------------------------------------
// The peaks, from the CSV files.

/// The leader's position and every follower's `|Δβ|`, `|γ|` per recorded time, after `settle`.
struct Series {
    leader: Vec<Vec2>,
    /// `[follower][time] = (|Δβ|, |γ|)`.
    errors: Vec<Vec<(f64, f64)>>,
}

fn series(run: &Path, settle: f64, followers: usize) -> Series {
    let rows = |file: &str| -> Vec<Vec<f64>> {
        fs::read_to_string(run.join(file))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|c| c.parse().unwrap_or(f64::NAN)).collect())
            .filter(|r: &Vec<f64>| r[0] >= settle)
            .collect()
    };
    let leader: Vec<Vec2> =
        rows("trajectory.csv").iter().filter(|r| r[1] == 1.0).map(|r| Vec2::new(r[2], r[3])).collect();
    let mut errors = vec![Vec::new(); followers];
    for r in rows("errors.csv").iter().filter(|r| r[1] >= 2.0) {
        errors[r[1] as usize - 2].push((r[3].abs(), r[4].abs()));
    }
    for e in &errors {
        assert_eq!(e.len(), leader.len(), "one error row per follower per leader row");
    }
    Series { leader, errors }
}

fn scenario(name: &str) -> (Scenario, Wall) {
    let s = Scenario::from_toml_str(builtin(name).unwrap()).unwrap();
    let wall = Wall::new(s.wall.as_ref().unwrap()).unwrap();
    (s, wall)
}

/// The convex case. After the settling time, lap by lap (laps of the leader's nearest-wall-point
/// ellipse parameter, from its first crossing of ±π/2), the two largest maxima a quarter lap
/// apart of |Δβ| and of |γ| of each follower lie within 20° of the parameters 0 and π (the
/// ends x = ±20, where the curvature is highest) — one at each end. With Euler steps both
/// followers leave the formation by far more than rounding error (the exact run, paper-convex,
/// stays below 1e-12).
#[test]
fn convex_peaks_of_both_followers_are_within_20_degrees_of_the_ends() {
    let (dir, _) = output();
    let (s, wall) = scenario(CASES[0].scenario);
    let run = series(&dir.join("convex"), s.metrics.settle_time, 2);
    let mut u = Vec::new();
    for &p in &run.leader {
        let t = wall.ellipse_parameter(p).unwrap();
        u.push(u.last().map_or(t, |&prev: &f64| prev + wrap_angle(t - prev)));
    }
    assert!(u.last().unwrap() > &u[0], "counter-clockwise");
    let first = ((u[0] - FRAC_PI_2) / PI).ceil() * PI + FRAC_PI_2;
    let laps: Vec<Vec<usize>> = (0..)
        .map(|k| first + TAU * f64::from(k))
        .take_while(|start| start + TAU <= *u.last().unwrap())
        .map(|start| (0..u.len()).filter(|&i| (start..start + TAU).contains(&u[i])).collect())
        .collect();
    assert_eq!(laps.len(), 2, "two whole laps after the settling time");

    for (k, e) in run.errors.iter().enumerate() {
        let robot = k + 2;
        for (name, pick) in [("|Δβ|", 0), ("|γ|", 1)] {
            let value = |i: usize| if pick == 0 { e[i].0 } else { e[i].1 };
            let max = (0..e.len()).map(value).fold(0.0, f64::max);
            assert!(max > 1e-6, "R{robot} {name} {max}: the Euler steps act on every follower");
            for lap in &laps {
                let mut order = lap.clone();
                order.sort_by(|&i, &j| value(j).total_cmp(&value(i)));
                let top = order[0];
                let second = *order
                    .iter()
                    .find(|&&i| wrap_angle(u[i] - u[top]).abs() >= FRAC_PI_2)
                    .expect("a second peak");
                let mut ends = Vec::new();
                for i in [top, second] {
                    let t = wrap_angle(u[i]);
                    let (to_zero, to_pi) = (t.abs(), PI - t.abs());
                    assert!(
                        to_zero.min(to_pi) <= 20_f64.to_radians(),
                        "R{robot} {name}: peak {} at parameter {:.1}°, {:.1}° from an end",
                        value(i),
                        t.to_degrees(),
                        to_zero.min(to_pi).to_degrees()
                    );
                    ends.push(to_zero < to_pi);
                }
                assert_ne!(ends[0], ends[1], "R{robot} {name}: one peak at each end");
            }
        }
    }
}

/// The non-convex case, as the paper has it. The robots are below y = 5 + 4 sin(0.1 x), with
/// y'' = −0.04 sin(0.1 x): where y'' > 0 (troughs) the wall bulges toward them, convex as the
/// ellipse seen from outside; where y'' < 0 (crests) they are inside its bend, non-convex. In
/// each period 20π of x after the settling time, the largest |Δβ| and |γ| of each follower are
/// where y'' < 0, and their largest values on the convex parts are below half of those on the
/// non-convex ones.
#[test]
fn nonconvex_peaks_of_both_followers_fall_on_the_non_convex_parts() {
    let (dir, _) = output();
    let (s, wall) = scenario(CASES[1].scenario);
    let WallShape::Sine { offset, amplitude, frequency, .. } = s.wall.clone().unwrap() else {
        panic!("a sine")
    };
    let run = series(&dir.join("nonconvex"), s.metrics.settle_time, 2);
    let x: Vec<f64> = run.leader.iter().map(|&p| wall.closest_point(p).x).collect();
    assert!(
        run.leader.iter().zip(&x).all(|(p, &x)| p.y < offset + amplitude * (frequency * x).sin()),
        "below"
    );
    let y2 = |x: f64| -amplitude * frequency * frequency * (frequency * x).sin();
    let period = TAU / frequency;
    let first = (x[0] / period).ceil() * period;
    let windows: Vec<Vec<usize>> = (0..)
        .map(|k| first + period * f64::from(k))
        .take_while(|start| start + period <= *x.last().unwrap())
        .map(|start| (0..x.len()).filter(|&i| (start..start + period).contains(&x[i])).collect())
        .collect();
    assert_eq!(windows.len(), 2, "two whole periods after the settling time");
    for (k, e) in run.errors.iter().enumerate() {
        let robot = k + 2;
        for (name, pick) in [("|Δβ|", 0), ("|γ|", 1)] {
            let value = |i: usize| if pick == 0 { e[i].0 } else { e[i].1 };
            for w in &windows {
                let top = *w.iter().max_by(|&&i, &&j| value(i).total_cmp(&value(j))).unwrap();
                assert!(
                    y2(x[top]) < 0.0,
                    "R{robot} {name}: peak at x = {:.1} where y'' = {:.4}",
                    x[top],
                    y2(x[top])
                );
            }
            let (mut convex, mut non_convex) = (0.0_f64, 0.0_f64);
            for (i, &xi) in x.iter().enumerate() {
                if y2(xi) > 0.0 {
                    convex = convex.max(value(i));
                } else {
                    non_convex = non_convex.max(value(i));
                }
            }
            assert!(non_convex > 1e-7, "R{robot} {name} {non_convex}: the Euler steps act on it");
            assert!(
                convex < 0.5 * non_convex,
                "R{robot} {name}: convex {convex} against non-convex {non_convex}"
            );
        }
    }
}

/// An existing folder that is not a reproduction is refused and left alone; a previous
/// reproduction is replaced as a whole.
#[test]
fn out_folder_rules() {
    let tmp = tempfile::tempdir().unwrap();
    let mine = tmp.path().join("mine");
    fs::create_dir(&mine).unwrap();
    fs::write(mine.join("notes.txt"), "keep").unwrap();
    let err = reproduce(&mine, &mut |_| {}).unwrap_err();
    assert!(matches!(err, ReproduceError::NotAReproduction(_)), "{err}");
    assert!(err.to_string().contains("not the output of `swath reproduce`"), "{err}");
    assert_eq!(fs::read_to_string(mine.join("notes.txt")).unwrap(), "keep");
    let file = tmp.path().join("file");
    fs::write(&file, "x").unwrap();
    assert!(matches!(reproduce(&file, &mut |_| {}), Err(ReproduceError::NotAReproduction(_))));
}
