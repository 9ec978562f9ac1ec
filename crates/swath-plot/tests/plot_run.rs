//! End-to-end: a short simulation written by `swath_sim::record::run_to_dir`, plotted, and the
//! six files checked as a reader would (SVG parses and names its legend; PNG decodes at the
//! stated size and shows text and curves); malformed run folders give errors naming file and
//! line.

use std::collections::HashSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use swath_plot::{CsvErrorKind, PlotError, PlotOptions, plot_run};

/// One 40 s run of the convex case, made once for every test in this file.
fn run_dir() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    let (_, dir) = DIR.get_or_init(|| {
        let tmp = tempfile::tempdir().expect("temp dir");
        let dir = tmp.path().join("run");
        let (scenario, toml) = swath_sim::scenario::load(
            "paper-convex",
            &["duration=40".into(), "metrics.settle_time=10".into()],
            None,
        )
        .expect("built-in scenario");
        swath_sim::record::run_to_dir(scenario, &toml, &dir).expect("simulation");
        (tmp, dir)
    });
    dir
}

/// A copy of the run folder in which `file` has `edit` applied.
fn corrupted(file: &str, edit: impl FnOnce(String) -> String) -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path().join("run");
    fs::create_dir(&dir).expect("mkdir");
    for entry in fs::read_dir(run_dir()).expect("run dir") {
        let entry = entry.expect("entry");
        fs::copy(entry.path(), dir.join(entry.file_name())).expect("copy");
    }
    let path = dir.join(file);
    let text = fs::read_to_string(&path).expect("read");
    fs::write(&path, edit(text)).expect("write");
    (tmp, dir)
}

/// Replaces line `line` (1-based) of `text` by `f(line)`.
fn edit_line(text: &str, line: usize, f: impl FnOnce(&str) -> String) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    lines[line - 1] = f(&lines[line - 1]);
    lines.join("\n") + "\n"
}

fn svg_texts(path: &Path) -> (roxmltree::Document<'static>, Vec<String>) {
    let text: &'static str = Box::leak(fs::read_to_string(path).expect("svg").into_boxed_str());
    let doc = roxmltree::Document::parse(text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let texts = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect();
    (doc, texts)
}

struct Png {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Png {
    fn read(path: &Path) -> Png {
        let decoder = png::Decoder::new(std::io::BufReader::new(fs::File::open(path).expect("png")));
        let mut reader = decoder.read_info().expect("png header");
        let mut rgb = vec![0; reader.output_buffer_size().expect("size")];
        let info = reader.next_frame(&mut rgb).expect("png data");
        assert_eq!((info.color_type, info.bit_depth), (png::ColorType::Rgb, png::BitDepth::Eight));
        rgb.truncate(info.buffer_size());
        Png { width: info.width, height: info.height, rgb }
    }

    fn pixels(&self) -> impl Iterator<Item = [u8; 3]> + '_ {
        self.rgb.chunks_exact(3).map(|p| [p[0], p[1], p[2]])
    }

    /// Pixels within `tol` of `c` on every channel.
    fn count_near(&self, c: [u8; 3], tol: u8) -> usize {
        self.pixels().filter(|p| p.iter().zip(c).all(|(a, b)| a.abs_diff(b) <= tol)).count()
    }
}

#[test]
fn eight_figures_that_a_reader_can_read() {
    let out = tempfile::tempdir().expect("temp dir");
    let opts = PlotOptions { caption_prefix: Some("Fig. 7.".into()), ..PlotOptions::default() };
    let written = plot_run(run_dir(), out.path(), &opts).expect("plot");
    let names: Vec<_> =
        written.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(
        names,
        [
            "paths.svg",
            "paths.png",
            "frames.svg",
            "frames.png",
            "errors.svg",
            "errors.png",
            "coverage.svg",
            "coverage.png"
        ]
    );
    // Nothing else is left behind (no temporary files).
    let mut listed: Vec<_> = fs::read_dir(out.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    listed.sort();
    let mut expected = names.clone();
    expected.sort();
    assert_eq!(listed, expected);

    let legends: [(&str, &[&str]); 3] = [
        ("paths", &["wall", "leader R1", "follower R2", "follower R3", "x [length unit]", "y [length unit]"]),
        ("frames", &["wall", "leader R1", "follower R3", "frame x axis", "frame y axis", "robots every 5 s"]),
        (
            "errors",
            &["R2", "R3", "R2 Δβ", "R2 γ", "R3 Δβ", "R3 γ", "t [s]", "Δd [length unit]", "Δβ, γ [rad]"],
        ),
    ];
    for (stem, legend) in legends {
        let path = out.path().join(format!("{stem}.svg"));
        let (doc, texts) = svg_texts(&path);
        let root = doc.root_element();
        assert_eq!(root.tag_name().name(), "svg");
        assert_eq!((root.attribute("width"), root.attribute("height")), (Some("1200"), Some("900")));
        for label in legend {
            assert!(texts.iter().any(|t| t == label), "{stem}.svg: no text {label:?} in {texts:?}");
        }
        assert!(texts.iter().any(|t| t.starts_with("Fig. 7. paper-convex")), "{stem}.svg: caption prefix");

        let png = Png::read(&out.path().join(format!("{stem}.png")));
        assert_eq!((png.width, png.height), (1200, 900), "{stem}.png");
        let distinct: HashSet<[u8; 3]> = png.pixels().collect();
        // Anti-aliased text alone gives hundreds of grey levels; a blank image has one colour.
        assert!(distinct.len() > 200, "{stem}.png: {} colours", distinct.len());
        let white = png.count_near([255, 255, 255], 0);
        let total = (png.width * png.height) as usize;
        assert!(white > total / 2 && white < total * 99 / 100, "{stem}.png: {white} of {total} white");
        // Text and the leader (black), and the first follower's blue (31, 119, 180), are drawn.
        assert!(png.count_near([0, 0, 0], 40) > 2000, "{stem}.png: too little black");
        assert!(png.count_near([31, 119, 180], 30) > 300, "{stem}.png: no first follower");
        if stem == "frames" {
            assert!(png.count_near([214, 39, 40], 30) > 300, "frames.png: no frame x axes");
            assert!(png.count_near([44, 160, 44], 30) > 300, "frames.png: no frame y axes");
        }
        if stem != "errors" {
            assert!(png.count_near([90, 90, 90], 20) > 100, "{stem}.png: no wall");
        }
    }
}

/// Every figure is a pure function of the run folder and the options.
#[test]
fn plotting_twice_gives_the_same_bytes() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let opts = PlotOptions { width: 480, height: 360, ..PlotOptions::default() };
    let fa = plot_run(run_dir(), a.path(), &opts).expect("plot");
    let fb = plot_run(run_dir(), b.path(), &opts).expect("plot");
    for (x, y) in fa.iter().zip(&fb) {
        assert_eq!(fs::read(x).unwrap(), fs::read(y).unwrap(), "{}", x.display());
    }
    let png = Png::read(&a.path().join("paths.png"));
    assert_eq!((png.width, png.height), (480, 360));
}

fn csv_error(err: PlotError) -> (PathBuf, u64, Option<&'static str>, CsvErrorKind) {
    match err {
        PlotError::Csv { path, line, column, kind } => (path, line, column, kind),
        other => panic!("expected a CSV error, got {other:?}"),
    }
}

#[test]
fn a_malformed_number_names_file_line_and_column() {
    let (_tmp, dir) = corrupted("trajectory.csv", |t| edit_line(&t, 5, |l| l.replacen(",0.", ",zero.", 1)));
    let out = dir.join("figures");
    let err = plot_run(&dir, &out, &PlotOptions::default()).unwrap_err();
    let message = err.to_string();
    let (path, line, column, kind) = csv_error(err);
    assert!(path.ends_with("trajectory.csv"));
    assert_eq!(line, 5);
    assert!(column.is_some());
    assert!(matches!(kind, CsvErrorKind::NotANumber { .. }), "{kind:?}");
    assert!(message.contains("trajectory.csv:5: column "), "{message}");
    // Input is checked before anything is written.
    assert!(!out.exists());
}

#[test]
fn malformed_rows_and_headers_are_refused() {
    // A row with a cell too many.
    let (_t1, dir) = corrupted("errors.csv", |t| edit_line(&t, 7, |l| format!("{l},1")));
    let (path, line, _, kind) =
        csv_error(plot_run(&dir, &dir.join("f"), &PlotOptions::default()).unwrap_err());
    assert!(path.ends_with("errors.csv"));
    assert_eq!((line, kind), (7, CsvErrorKind::CellCount { expected: 6, found: 7 }));

    // A robot the scenario does not have (it has 3).
    let (_t2, dir) = corrupted("trajectory.csv", |t| edit_line(&t, 3, |l| l.replacen(",2,", ",4,", 1)));
    let (_, line, column, kind) =
        csv_error(plot_run(&dir, &dir.join("f"), &PlotOptions::default()).unwrap_err());
    assert_eq!((line, column), (3, Some("robot")));
    assert_eq!(kind, CsvErrorKind::BadRobot { text: "4".into(), robots: 3 });

    // NaN never appears in a run's output.
    let (_t3, dir) = corrupted("frames.csv", |t| edit_line(&t, 2, |l| l.replacen(',', ",NaN,", 1)));
    let err = plot_run(&dir, &dir.join("f"), &PlotOptions::default()).unwrap_err();
    assert!(err.to_string().starts_with(&format!("{}:2:", dir.join("frames.csv").display())), "{err}");

    // A wrong header.
    let (_t4, dir) = corrupted("frames.csv", |t| t.replacen("t,x,y,phi", "t,x,y", 1));
    let (_, line, column, kind) =
        csv_error(plot_run(&dir, &dir.join("f"), &PlotOptions::default()).unwrap_err());
    assert_eq!((line, column), (1, None));
    assert!(matches!(kind, CsvErrorKind::BadHeader { .. }));

    // An empty file, and one line far too long.
    let (_t5, dir) = corrupted("errors.csv", |_| String::new());
    let (_, line, _, _) = csv_error(plot_run(&dir, &dir.join("f"), &PlotOptions::default()).unwrap_err());
    assert_eq!(line, 1);
    let (_t6, dir) = corrupted("errors.csv", |t| edit_line(&t, 4, |l| format!("{l}{}", " ".repeat(10_000))));
    let (_, line, _, kind) = csv_error(plot_run(&dir, &dir.join("f"), &PlotOptions::default()).unwrap_err());
    assert_eq!((line, kind), (4, CsvErrorKind::LineTooLong { max: swath_plot::MAX_CSV_LINE }));
}

#[test]
fn missing_files_bad_scenarios_and_bad_options_are_errors() {
    let empty = tempfile::tempdir().unwrap();
    let err = plot_run(empty.path(), &empty.path().join("f"), &PlotOptions::default()).unwrap_err();
    assert!(matches!(&err, PlotError::Missing { path } if path.ends_with("scenario.toml")), "{err:?}");

    let (_t, dir) = corrupted("frames.csv", |t| t);
    fs::remove_file(dir.join("frames.csv")).unwrap();
    let err = plot_run(&dir, &dir.join("f"), &PlotOptions::default()).unwrap_err();
    assert!(matches!(&err, PlotError::Missing { path } if path.ends_with("frames.csv")), "{err:?}");

    let (_t, dir) = corrupted("scenario.toml", |t| t.replacen("spacing = 4.0", "spacing = -4.0", 1));
    let err = plot_run(&dir, &dir.join("f"), &PlotOptions::default()).unwrap_err();
    assert!(matches!(err, PlotError::Scenario { .. }), "{err:?}");
    assert!(err.to_string().contains("formation.spacing"), "{err}");

    let err =
        plot_run(run_dir(), &empty.path().join("f"), &PlotOptions { width: 10, ..PlotOptions::default() })
            .unwrap_err();
    assert_eq!(err.to_string(), "width = 10: must be within [320, 8192]");
}

/// A long trajectory (10⁵ rows per robot) with one spike: the SVG stays small (each curve is
/// decimated to at most 5000 points) and the spike is still drawn.
#[test]
fn long_runs_are_decimated_and_keep_their_peaks() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    fs::copy(run_dir().join("scenario.toml"), dir.join("scenario.toml")).unwrap();
    let n = 100_000u32;
    let mut traj = String::from("t,robot,x,y,phi,v,omega\n");
    let mut errs = String::from("t,robot,d_err,beta_err,gamma,wall_err\n");
    for i in 0..n {
        let t = f64::from(i) * 0.01;
        let spike = if i == 77_777 { 1000.0 } else { 0.0 };
        for r in 1..=3 {
            let y = -4.0 * f64::from(r - 1) + (t * 0.1).sin();
            traj.push_str(&format!("{t},{r},{},{y},0,1,0\n", t * 0.1));
            if r == 1 {
                errs.push_str(&format!("{t},1,,,,0\n"));
            } else {
                errs.push_str(&format!("{t},{r},{},0,0,\n", spike + (t * 0.3).sin()));
            }
        }
    }
    fs::write(dir.join("trajectory.csv"), traj).unwrap();
    fs::write(dir.join("errors.csv"), errs).unwrap();
    fs::write(dir.join("frames.csv"), "t,x,y,phi\n0,0,0,0\n").unwrap();
    let out = dir.join("figures");
    plot_run(dir, &out, &PlotOptions { width: 640, height: 480, ..PlotOptions::default() }).expect("plot");
    let svg = fs::read_to_string(out.join("errors.svg")).unwrap();
    assert!(svg.len() < 3_000_000, "errors.svg: {} bytes", svg.len());
    // The y axis reaches the spike: a tick label of at least 1000 is drawn.
    let (_, texts) = svg_texts(&out.join("errors.svg"));
    assert!(texts.iter().any(|t| t.parse::<f64>().is_ok_and(|v| v >= 1000.0)), "{texts:?}");
}

/// A leader alone: no follower curves, and the error panels say so.
#[test]
fn a_leader_alone_is_plotted() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let (scenario, toml) = swath_sim::scenario::load(
        "straight-wall",
        &[
            "formation.followers=0".into(),
            "formation.initial_offsets=[]".into(),
            "duration=5".into(),
            "metrics.settle_time=1".into(),
        ],
        None,
    )
    .expect("scenario");
    swath_sim::record::run_to_dir(scenario, &toml, &dir).expect("simulation");
    let out = tmp.path().join("figures");
    let opts = PlotOptions { width: 400, height: 320, ..PlotOptions::default() };
    // Three figures and the coverage map, SVG and PNG each.
    assert_eq!(plot_run(&dir, &out, &opts).expect("plot").len(), 8);
    let (_, texts) = svg_texts(&out.join("errors.svg"));
    assert!(texts.iter().any(|t| t == "no followers"), "{texts:?}");
    let (_, texts) = svg_texts(&out.join("paths.svg"));
    assert!(texts.iter().any(|t| t == "leader R1") && !texts.iter().any(|t| t.starts_with("follower")));
}

/// Degenerate data (every robot at one point at one instant, no errors, no frames, values at
/// the limit of what is accepted) still gives six figures; beyond the limit is an error.
#[test]
fn degenerate_data_is_drawn_and_absurd_values_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    fs::copy(run_dir().join("scenario.toml"), dir.join("scenario.toml")).unwrap();
    fs::write(dir.join("errors.csv"), "t,robot,d_err,beta_err,gamma,wall_err\n").unwrap();
    fs::write(dir.join("frames.csv"), "t,x,y,phi\n").unwrap();
    let opts = PlotOptions { width: 320, height: 320, ..PlotOptions::default() };
    for (x, t) in [("3", "0"), ("1e15", "1e15"), ("-1e15", "0")] {
        let rows: String = (1..=3).map(|r| format!("{t},{r},{x},{x},0,0,0\n")).collect();
        fs::write(dir.join("trajectory.csv"), format!("t,robot,x,y,phi,v,omega\n{rows}")).unwrap();
        let out = dir.join(format!("figures-{x}"));
        assert_eq!(plot_run(dir, &out, &opts).unwrap_or_else(|e| panic!("x = {x}: {e}")).len(), 6);
    }
    fs::write(dir.join("trajectory.csv"), "t,robot,x,y,phi,v,omega\n0,1,1e300,0,0,0,0\n").unwrap();
    let (_, line, column, kind) = csv_error(plot_run(dir, &dir.join("f"), &opts).unwrap_err());
    assert_eq!((line, column), (2, Some("x")));
    assert!(matches!(kind, CsvErrorKind::TooLarge { .. }), "{kind:?}");
}

/// plotters widens a line into one polygon filled even-odd, so a path retracing itself (a
/// second lap) came out hollow where it overlapped. A leader going twice round a circle must
/// blacken as many pixels as one going round once.
#[test]
fn regression_retraced_paths_are_not_hollow() {
    // Black pixels of paths.png when the leader makes `laps` laps of a circle of radius 20.
    let black_pixels = |laps: f64| {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        fs::copy(run_dir().join("scenario.toml"), dir.join("scenario.toml")).unwrap();
        fs::write(dir.join("errors.csv"), "t,robot,d_err,beta_err,gamma,wall_err\n").unwrap();
        fs::write(dir.join("frames.csv"), "t,x,y,phi\n").unwrap();
        let mut traj = String::from("t,robot,x,y,phi,v,omega\n");
        let n = 2000;
        for k in 0..=n {
            let a = laps * std::f64::consts::TAU * f64::from(k) / f64::from(n);
            let t = f64::from(k) * 0.1;
            for r in 1..=3 {
                let radius = 20.0 + 4.0 * f64::from(r - 1);
                traj.push_str(&format!("{t},{r},{},{},0,1,0\n", radius * a.cos(), 15.0 + radius * a.sin()));
            }
        }
        fs::write(dir.join("trajectory.csv"), traj).unwrap();
        let out = dir.join("figures");
        // At 1200 × 900 lines are 2 pixels wide: widened by plotters, not drawn as 1-pixel lines.
        plot_run(dir, &out, &PlotOptions::default()).expect("plot");
        Png::read(&out.join("paths.png")).count_near([0, 0, 0], 10)
    };
    // Text and axes are black too: count the path's pixels above a leader that stays put.
    let text = black_pixels(0.0);
    let (once, twice) = (black_pixels(1.0) - text, black_pixels(2.0) - text);
    assert!(once > 2000, "{once} black pixels for one lap");
    assert!(twice as f64 >= 0.9 * once as f64, "one lap {once}, two laps {twice} black pixels");
}

/// A picture of one filled rectangle, for `write_svg_and_png`.
struct Square;

impl swath_plot::Picture for Square {
    fn draw<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    ) -> swath_plot::DrawResult
    where
        DB::ErrorType: 'static,
    {
        use plotters::prelude::*;
        root.fill(&WHITE)?;
        root.draw(&Rectangle::new([(10, 10), (110, 60)], RED.filled()))?;
        Ok(())
    }
}

/// `write_svg_and_png` writes the picture twice, at the size asked, and nothing else; it refuses
/// a size that `PlotOptions` would, naming the field, before writing anything.
#[test]
fn a_picture_is_written_as_svg_and_png() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let ([svg, png], bytes) =
        swath_plot::write_svg_and_png(&Square, (400, 330), tmp.path(), "square").unwrap();
    assert_eq!(
        (svg.file_name().unwrap(), png.file_name().unwrap()),
        ("square.svg".as_ref(), "square.png".as_ref())
    );
    assert_eq!(fs::read(&png).unwrap(), bytes);
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut rgb = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut rgb).unwrap();
    assert_eq!((info.width, info.height), (400, 330));
    // The rectangle's inside is red, the rest white.
    let at = |x: usize, y: usize| &rgb[3 * (y * 400 + x)..3 * (y * 400 + x) + 3];
    assert_eq!((at(50, 30), at(200, 200)), (&[255, 0, 0][..], &[255, 255, 255][..]));
    let svg_text = fs::read_to_string(&svg).unwrap();
    assert!(roxmltree::Document::parse(&svg_text).unwrap().descendants().any(|n| n.has_tag_name("rect")));
    let mut names: Vec<_> = fs::read_dir(tmp.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    names.sort();
    assert_eq!(names, ["square.png", "square.svg"]);

    let refused = swath_plot::write_svg_and_png(&Square, (100, 330), tmp.path(), "small");
    assert!(matches!(refused, Err(PlotError::Option { field: "width", .. })), "{refused:?}");
    assert!(!tmp.path().join("small.svg").exists());
}
