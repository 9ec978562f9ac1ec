//! swath-plot: the figures of a run folder written by `swath run`, as SVG and PNG.
//!
//! [`plot_run`] reads `scenario.toml`, `trajectory.csv`, `errors.csv` and `frames.csv` and
//! writes, each as SVG and PNG (see [`Figure`]):
//!
//! - `paths`: the paths of all robots, the wall dotted, the leader solid and the followers
//!   dashed, on equal axis scales (paper Fig. 7 and 10);
//! - `frames`: the same with the semi-local frame drawn at each switch and the robots at
//!   regular times, the formation's line joining them (paper Fig. 8 and 11);
//! - `errors`: each follower's distance error Δd (left) and angle errors Δβ and γ (right)
//!   against time (paper Fig. 9 and 12);
//! - `coverage`, when the run folder has a `coverage.pgm`: the cells covered once, twice or
//!   more, and missed inside the field, with the numbers of `metrics.json` in the caption;
//! - `coverage-progress`, for a coverage mission: covered and overlap fractions at the end of
//!   each lap and pass.
//!
//! The CSV files are streamed, one row in memory at a time, and each curve is decimated to at
//! most [`MAX_POINTS_PER_CURVE`] points: an error signal keeps the first, last, smallest and
//! largest value of every bucket of samples, so that peaks stay visible; a path keeps points a
//! tolerance apart, the tolerance doubling as needed. Memory does not grow with the length of
//! the run. Text is drawn with DejaVu Sans, embedded (`fonts/`), so PNGs need no system font
//! library. Every file appears under its final name only when complete.
//!
//! [`reproduce::reproduce`] (`swath reproduce`) runs the paper's two cases and writes their
//! figures with the paper's figure numbers and a self-contained `report.html`
//! ([`report`]); [`peaks`] places the angle-error peaks on the wall (docs/peaks.md).
//!
//! ```no_run
//! use std::path::Path;
//! use swath_plot::{PlotOptions, plot_run};
//!
//! let written = plot_run(Path::new("runs/convex"), Path::new("runs/convex/figures"), &PlotOptions::default())?;
//! assert_eq!(written.len(), 8);
//! # Ok::<(), swath_plot::PlotError>(())
//! ```
#![warn(missing_docs)]

mod coverage_map;
mod data;
mod decimate;
mod draw;
mod error;
mod figures;
pub mod peaks;
mod raster;
pub mod report;
pub mod reproduce;
pub mod study;

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::{DrawingArea, DrawingBackend, IntoDrawingArea, SVGBackend};

pub use data::{MAX_FRAMES, MAX_POINTS_PER_CURVE};
pub use draw::DrawResult;
pub use error::{CsvErrorKind, PlotError};
pub use figures::Figure;
pub use swath_sim::csv_reader::{MAX_LINE as MAX_CSV_LINE, MAX_VALUE as MAX_CSV_VALUE};

/// The embedded font (DejaVu Sans 2.37, see `fonts/LICENSE-DejaVu.txt`).
static FONT: &[u8] = include_bytes!("../../../fonts/DejaVuSans.ttf");

/// Smallest figure width or height, pixels.
pub const MIN_SIZE: u32 = 320;
/// Largest figure width or height, pixels.
pub const MAX_SIZE: u32 = 8192;

/// How the figures are made.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlotOptions {
    /// Text put before each figure's caption line, e.g. `"Fig. 7."`; `None`: nothing.
    pub caption_prefix: Option<String>,
    /// Width of the figures, pixels (the SVG's user units too); in [`MIN_SIZE`]..=[`MAX_SIZE`].
    pub width: u32,
    /// Height of the figures, pixels; in [`MIN_SIZE`]..=[`MAX_SIZE`].
    pub height: u32,
}

impl Default for PlotOptions {
    /// No caption prefix, 1200 × 900 pixels.
    fn default() -> PlotOptions {
        PlotOptions { caption_prefix: None, width: 1200, height: 900 }
    }
}

impl PlotOptions {
    fn validate(&self) -> Result<(), PlotError> {
        check_size((self.width, self.height))
    }
}

/// A figure's `(width, height)` in [`MIN_SIZE`]..=[`MAX_SIZE`] pixels, else the error naming
/// the first out of range.
fn check_size((width, height): (u32, u32)) -> Result<(), PlotError> {
    for (field, value) in [("width", width), ("height", height)] {
        if !(MIN_SIZE..=MAX_SIZE).contains(&value) {
            return Err(PlotError::Option {
                field,
                value: value.into(),
                min: MIN_SIZE.into(),
                max: MAX_SIZE.into(),
            });
        }
    }
    Ok(())
}

/// Reads the run folder `run_dir` and writes every [`Figure`] into `out_dir` (created if
/// needed) as `<stem>.svg` and `<stem>.png`; returns the paths written, in [`Figure::ALL`]
/// order, SVG before PNG.
///
/// All input is read and checked before anything is written. Each file is written under a
/// hidden temporary name in `out_dir` and renamed when complete; existing figures are replaced.
pub fn plot_run(run_dir: &Path, out_dir: &Path, opts: &PlotOptions) -> Result<Vec<PathBuf>, PlotError> {
    opts.validate()?;
    let data = data::load(run_dir)?;
    fs::create_dir_all(out_dir).map_err(|source| PlotError::Io { path: out_dir.to_path_buf(), source })?;
    let mut written = Vec::with_capacity(2 * Figure::ALL.len());
    let size = (opts.width, opts.height);
    for figure in Figure::ALL {
        let prefix = opts.caption_prefix.as_deref();
        let picture = figures::RunFigure { figure, data: &data, prefix };
        written.extend(write_svg_and_png(&picture, size, out_dir, figure.stem())?.0);
    }
    let map_path = run_dir.join("coverage.pgm");
    if map_path.is_file() {
        let map = coverage_map::CoverageMap::read(&map_path)?;
        let summary = coverage_summary(&run_dir.join("metrics.json"))?;
        let prefix = opts.caption_prefix.as_deref().map(|p| format!("{} ", p.trim())).unwrap_or_default();
        let picture = coverage_map::MapPicture { data: &data, map: &map, summary: &summary, prefix: &prefix };
        written.extend(write_svg_and_png(&picture, size, out_dir, "coverage")?.0);
        let progress = coverage_progress(&run_dir.join("metrics.json"))?;
        if progress.iter().any(|p| p.segment != "end") {
            let picture = coverage_map::ProgressPicture { data: &data, progress: &progress, prefix: &prefix };
            written.extend(write_svg_and_png(&picture, size, out_dir, "coverage-progress")?.0);
        }
    }
    Ok(written)
}

/// The coverage progress of `metrics.json` (laps and passes of a mission, then the end).
fn coverage_progress(path: &Path) -> Result<Vec<coverage_map::Progress>, PlotError> {
    let text = fs::read_to_string(path).map_err(|e| PlotError::from_open(path, e))?;
    let m: serde_json::Value = serde_json::from_str(&text).map_err(|_| PlotError::Malformed {
        path: path.to_path_buf(),
        what: "not the metrics.json of a swath run",
    })?;
    Ok(m["coverage"]["progress"]
        .as_array()
        .map(|a| a.as_slice())
        .unwrap_or_default()
        .iter()
        .filter_map(|s| {
            let (t, covered) = (s["t"].as_f64()?, s["covered_fraction"].as_f64()?);
            let overlap = s["overlap_fraction"].as_f64()?;
            let segment = s["segment"].as_str()?.to_owned();
            [t, covered, overlap].iter().all(|v| v.is_finite()).then_some(coverage_map::Progress {
                segment,
                t,
                covered,
                overlap,
            })
        })
        .collect())
}

/// One sentence of the coverage numbers of `metrics.json`, for the map's caption.
fn coverage_summary(path: &Path) -> Result<String, PlotError> {
    let text = fs::read_to_string(path).map_err(|e| PlotError::from_open(path, e))?;
    let bad =
        || PlotError::Malformed { path: path.to_path_buf(), what: "not the metrics.json of a swath run" };
    let m: serde_json::Value = serde_json::from_str(&text).map_err(|_| bad())?;
    let c = &m["coverage"];
    let num = |k: &str| c[k].as_f64();
    let pct = |x: f64| format!("{:.1}\u{a0}%", 100.0 * x);
    let mut parts = Vec::new();
    if let (Some(f), Some(a), Some(r)) =
        (num("covered_fraction"), num("region_covered_area"), num("region_area"))
    {
        parts.push(format!("Covered {} of the field ({a:.0} of {r:.0} length unit²)", pct(f)));
    } else if let Some(a) = num("covered_area") {
        parts.push(format!("Covered {a:.0} length unit²"));
    }
    if let Some(o) = num("overlap_fraction") {
        parts.push(format!("{} of it twice or more", pct(o)));
    }
    if let (Some(w), Some(i)) = (num("swath_width"), num("ideal_swath_width")) {
        parts.push(format!("swath width {w:.2} (ideal {i})"));
    }
    if let (Some(w), Some(cell)) = (num("tool_width"), num("cell")) {
        parts.push(format!("tool width {w}, cell {cell}"));
    }
    let progress: Vec<String> = c["progress"]
        .as_array()
        .map(|a| a.as_slice())
        .unwrap_or_default()
        .iter()
        .filter_map(|s| Some(format!("{} {}", s["segment"].as_str()?, pct(s["covered_fraction"].as_f64()?))))
        .collect();
    let mut text = parts.join("; ") + ".";
    if progress.len() > 1 {
        text += &format!(" By segment: {}.", progress.join(", "));
    }
    Ok(text)
}

/// Registers the embedded font with plotters (which measures text with it, and draws the SVGs'
/// layout from it), once per process; returns it for the PNG text.
fn register_font() -> Result<&'static ab_glyph::FontRef<'static>, PlotError> {
    static FONT_REF: OnceLock<Option<ab_glyph::FontRef<'static>>> = OnceLock::new();
    FONT_REF
        .get_or_init(|| {
            plotters::style::register_font(draw::FAMILY, plotters::style::FontStyle::Normal, FONT).ok()?;
            ab_glyph::FontRef::try_from_slice(FONT).ok()
        })
        .as_ref()
        .ok_or(PlotError::Font { name: "DejaVuSans.ttf" })
}

/// A picture that plotters can draw on any backend, so that it can be written both as SVG and
/// as PNG ([`write_svg_and_png`]).
pub trait Picture {
    /// Draws the picture on `root`, the whole drawing area.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Draws `picture` at `size` (pixels) into `<dir>/<stem>.svg`, then into `<dir>/<stem>.png`
/// (its text in the embedded font), each written under a hidden temporary name and renamed
/// when complete; returns their paths (SVG first) and the PNG's bytes. `dir` must exist; a
/// width or height outside [`MIN_SIZE`]`..=`[`MAX_SIZE`] (as [`PlotOptions`] allows) is refused.
pub fn write_svg_and_png(
    picture: &impl Picture,
    size: (u32, u32),
    dir: &Path,
    stem: &str,
) -> Result<([PathBuf; 2], Vec<u8>), PlotError> {
    check_size(size)?;
    let font = register_font()?;
    let svg_path = dir.join(format!("{stem}.svg"));
    let mut svg = String::new();
    drawn(picture, &svg_path, &SVGBackend::with_string(&mut svg, size).into_drawing_area())?;
    write_atomic(&svg_path, svg.as_bytes())?;
    drop(svg);

    let png_path = dir.join(format!("{stem}.png"));
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    drawn(picture, &png_path, &raster::TextBitmap::new(&mut rgb, size, font.clone()).into_drawing_area())?;
    let png = encode_png(&rgb, size).map_err(|source| PlotError::Draw { path: png_path.clone(), source })?;
    write_atomic(&png_path, &png)?;
    Ok(([svg_path, png_path], png))
}

/// Draws `picture` on `root` and presents it; a failure names `path`, the file it was for.
fn drawn<DB: DrawingBackend>(
    picture: &impl Picture,
    path: &Path,
    root: &DrawingArea<DB, Shift>,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    picture
        .draw(root)
        .and_then(|()| Ok(root.present()?))
        .map_err(|source| PlotError::Draw { path: path.to_path_buf(), source })
}

/// An 8-bit RGB image as PNG bytes.
fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, Box<dyn std::error::Error + Send + Sync>> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(out)
}

/// [`swath_sim::record::write_atomic`], with the error naming `path`.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), PlotError> {
    swath_sim::record::write_atomic(path, bytes)
        .map_err(|source| PlotError::Io { path: path.to_path_buf(), source })
}
