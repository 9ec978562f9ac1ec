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
//!   against time (paper Fig. 9 and 12).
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
//! assert_eq!(written.len(), 6);
//! # Ok::<(), swath_plot::PlotError>(())
//! ```
#![warn(missing_docs)]

mod csv;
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

use plotters::prelude::{IntoDrawingArea, SVGBackend};

pub use csv::{MAX_LINE as MAX_CSV_LINE, MAX_VALUE as MAX_CSV_VALUE};
pub use data::{MAX_FRAMES, MAX_POINTS_PER_CURVE};
pub use error::{CsvErrorKind, PlotError};
pub use figures::Figure;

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
        for (field, value) in [("width", self.width), ("height", self.height)] {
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
}

/// Reads the run folder `run_dir` and writes every [`Figure`] into `out_dir` (created if
/// needed) as `<stem>.svg` and `<stem>.png`; returns the paths written, in [`Figure::ALL`]
/// order, SVG before PNG.
///
/// All input is read and checked before anything is written. Each file is written under a
/// hidden temporary name in `out_dir` and renamed when complete; existing figures are replaced.
pub fn plot_run(run_dir: &Path, out_dir: &Path, opts: &PlotOptions) -> Result<Vec<PathBuf>, PlotError> {
    opts.validate()?;
    let font = register_font()?;
    let data = data::load(run_dir)?;
    fs::create_dir_all(out_dir).map_err(|source| PlotError::Io { path: out_dir.to_path_buf(), source })?;
    let mut written = Vec::with_capacity(2 * Figure::ALL.len());
    for figure in Figure::ALL {
        let size = (opts.width, opts.height);
        let prefix = opts.caption_prefix.as_deref();

        let path = out_dir.join(format!("{}.svg", figure.stem()));
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
            figures::draw(figure, &root, &data, prefix)
                .and_then(|()| Ok(root.present()?))
                .map_err(|source| PlotError::Draw { path: path.clone(), source })?;
        }
        write_atomic(&path, svg.as_bytes())?;
        drop(svg);
        written.push(path);

        let path = out_dir.join(format!("{}.png", figure.stem()));
        let mut rgb = vec![0u8; opts.width as usize * opts.height as usize * 3];
        {
            let root = raster::TextBitmap::new(&mut rgb, size, font.clone()).into_drawing_area();
            figures::draw(figure, &root, &data, prefix)
                .and_then(|()| Ok(root.present()?))
                .map_err(|source| PlotError::Draw { path: path.clone(), source })?;
        }
        let png = encode_png(&rgb, size).map_err(|source| PlotError::Draw { path: path.clone(), source })?;
        write_atomic(&path, &png)?;
        written.push(path);
    }
    Ok(written)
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
