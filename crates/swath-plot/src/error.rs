//! Why a figure could not be made.

use std::io;
use std::path::{Path, PathBuf};

pub use swath_sim::csv_reader::CsvErrorKind;
use swath_sim::csv_reader::ReadError;
use swath_sim::scenario::ScenarioError;
use swath_sim::wall::WallError;

/// Why [`crate::plot_run`] failed. Every variant names the file involved.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// A file of the run folder is not there.
    #[error("{path}: missing (is the folder the output of `swath run`?)")]
    Missing {
        /// The file looked for.
        path: PathBuf,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// A CSV file is malformed.
    #[error("{path}:{line}: {}{kind}", column.map(|c| format!("column {c}: ")).unwrap_or_default())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line number (the header is line 1).
        line: u64,
        /// Name of the column, when one cell is at fault.
        column: Option<&'static str>,
        /// What is wrong.
        kind: CsvErrorKind,
    },
    /// `scenario.toml` does not parse or validate.
    #[error("{path}: {source}")]
    Scenario {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: ScenarioError,
    },
    /// The wall of `scenario.toml` is refused.
    #[error("{path}: {source}")]
    Wall {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: WallError,
    },
    /// An option is outside its range.
    #[error("{field} = {value}: must be within [{min}, {max}]")]
    Option {
        /// Name of the field of [`crate::PlotOptions`].
        field: &'static str,
        /// The value given.
        value: u64,
        /// Smallest allowed.
        min: u64,
        /// Largest allowed.
        max: u64,
    },
    /// A file that is not what the run writes (e.g. a damaged `coverage.pgm`).
    #[error("{path}: {what}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What it should be.
        what: &'static str,
    },
    /// The embedded font could not be loaded (a build defect, not an input error).
    #[error("the embedded font {name} could not be loaded")]
    Font {
        /// File name of the font.
        name: &'static str,
    },
    /// Drawing or encoding a figure failed.
    #[error("{path}: drawing failed: {source}")]
    Draw {
        /// The figure being written.
        path: PathBuf,
        /// The cause.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

impl PlotError {
    /// The error for a file that could not be opened: [`PlotError::Missing`] if it is not there.
    pub(crate) fn from_open(path: &Path, source: io::Error) -> PlotError {
        if source.kind() == io::ErrorKind::NotFound {
            PlotError::Missing { path: path.to_path_buf() }
        } else {
            PlotError::Io { path: path.to_path_buf(), source }
        }
    }
}

/// The reader's errors keep their place among [`PlotError`]'s variants: a missing file is
/// [`PlotError::Missing`] (with this crate's hint), a malformed line [`PlotError::Csv`].
impl From<ReadError> for PlotError {
    fn from(e: ReadError) -> PlotError {
        match e {
            ReadError::Missing { path } => PlotError::Missing { path },
            ReadError::Io { path, source } => PlotError::Io { path, source },
            ReadError::Csv { path, line, column, kind } => PlotError::Csv { path, line, column, kind },
        }
    }
}
