//! swath-view: see a run folder written by `swath run`.
//!
//! - [`write_view`] writes one self-contained HTML page (style, script and data inline; no
//!   network) that plays the run: the wall, the robots as discs with their heading, their
//!   trails, the semi-local frames, the formation links and the events; with `debug.csv` (runs
//!   made with `swath run --debug`) also the leader's sensor rays and hits, its fitted path and
//!   virtual vehicle. Play, pause, step, speed, a timeline to scrub, wheel zoom and drag pan,
//!   and a plot of the formation and wall errors with a cursor at the current time. The page
//!   exposes a read-only `window.swathView` (`duration`, `times`, `robotPose(robot, t)`,
//!   `seek(t)`, `play()`, `pause()`, `currentTime()`) for tests.
//! - [`write_gif`] writes an animated GIF of the same scene, for slides and READMEs, within
//!   [`MAX_GIF_FRAMES`] frames of at most [`MAX_GIF_WIDTH`] pixels.
//!
//! [`load`] reads a run into a [`Run`], decimated as it streams: at most
//! [`MAX_POSE_SAMPLES`] robot-samples (every k-th recorded time, k a power of two, beyond),
//! [`MAX_DEBUG_ROWS`] debug rows, [`MAX_FRAMES`] frames and [`MAX_EVENTS`] events; the page says
//! what it left out. Its numbers are embedded quantised and delta-encoded ([`codec`], [`html`]):
//! positions to 1e-4, headings to 1e-4 rad, errors to 1e-6, times to 1e-6 s. Both outputs
//! appear under their final name only when complete.
//!
//! ```no_run
//! use std::path::Path;
//! use swath_view::{GifOptions, write_gif, write_view};
//!
//! let page = write_view(Path::new("runs/paper-convex"), Path::new("runs/paper-convex/view.html"))?;
//! println!("{} bytes", page.bytes);
//! let gif = write_gif(Path::new("runs/paper-convex"), Path::new("convex.gif"), &GifOptions::default())?;
//! assert!(gif.frames <= swath_view::MAX_GIF_FRAMES);
//! # Ok::<(), swath_view::ViewError>(())
//! ```
#![warn(missing_docs)]

mod anim;
pub mod codec;
mod error;
pub mod html;
mod raster;
mod run;

use std::path::{Path, PathBuf};

pub use anim::{
    DEFAULT_GIF_SECONDS, GifOptions, GifSummary, MAX_GIF_FPS, MAX_GIF_FRAMES, MAX_GIF_WIDTH, MIN_GIF_WIDTH,
    write_gif,
};
pub use error::{CsvErrorKind, ViewError};
pub use run::{
    Debug, DebugKind, DebugRow, ERROR_COLUMNS, ErrorSeries, Event, MAX_DEBUG_INDEX, MAX_DEBUG_ROWS,
    MAX_EVENTS, MAX_FRAMES, MAX_POSE_SAMPLES, MAX_WALL_POINTS, Pose, Run, WallPart, load,
};
pub use swath_sim::csv_reader::{MAX_LINE as MAX_CSV_LINE, MAX_VALUE as MAX_CSV_VALUE};

/// What [`write_view`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ViewSummary {
    /// The page.
    pub path: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
    /// Every `stride`-th recorded time is shown (1: all).
    pub stride: u64,
    /// Whether `debug.csv` was found and embedded.
    pub debug: bool,
}

/// Reads the run folder `run_dir` and writes its viewer page to `out`.
///
/// Everything is read and checked before anything is written; the page is written under a
/// hidden temporary name beside `out` and renamed when complete.
pub fn write_view(run_dir: &Path, out: &Path) -> Result<ViewSummary, ViewError> {
    let run = load(run_dir)?;
    let page = html::page(&run);
    write_atomic(out, page.as_bytes())?;
    Ok(ViewSummary {
        path: out.to_path_buf(),
        bytes: page.len() as u64,
        stride: run.stride,
        debug: run.debug.is_some(),
    })
}

/// [`swath_sim::record::write_atomic`], with the error naming `path`.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ViewError> {
    swath_sim::record::write_atomic(path, bytes)
        .map_err(|source| ViewError::Io { path: path.to_path_buf(), source })
}
