//! Why a figure could not be made.

use std::io;
use std::path::{Path, PathBuf};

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

/// What is wrong with a line of a CSV file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CsvErrorKind {
    /// The first line is not the expected header.
    #[error("header {found:?}, expected {expected:?}")]
    BadHeader {
        /// The header the file must have.
        expected: String,
        /// The first line found (empty for an empty file), cut to 200 characters.
        found: String,
    },
    /// A row with the wrong number of cells.
    #[error("{found} cells, expected {expected}")]
    CellCount {
        /// Cells in the header.
        expected: usize,
        /// Cells in the row.
        found: usize,
    },
    /// A cell that must hold a number is empty.
    #[error("empty, expected a number")]
    Empty,
    /// A cell that is not a number.
    #[error("{text:?} is not a number")]
    NotANumber {
        /// The cell, cut to 40 characters.
        text: String,
    },
    /// A cell holding an infinite or NaN value (a run never writes one).
    #[error("{text:?} is not finite")]
    NotFinite {
        /// The cell.
        text: String,
    },
    /// A number too large in magnitude to be a position, time or error of a run.
    #[error("{text:?} is beyond ±{max:e}")]
    TooLarge {
        /// The cell, cut to 40 characters.
        text: String,
        /// The largest magnitude accepted, [`crate::MAX_CSV_VALUE`].
        max: f64,
    },
    /// A robot number outside the scenario's robots.
    #[error("robot {text:?}: must be an integer in 1..={robots}")]
    BadRobot {
        /// The cell, cut to 40 characters.
        text: String,
        /// Number of robots in the scenario.
        robots: usize,
    },
    /// A cell that must be empty (the leader's formation errors) holds a value.
    #[error("must be empty for the leader")]
    NotEmpty,
    /// A line longer than [`crate::MAX_CSV_LINE`] bytes.
    #[error("line longer than {max} bytes")]
    LineTooLong {
        /// The limit, bytes.
        max: usize,
    },
    /// A line that is not UTF-8.
    #[error("not UTF-8 text")]
    NotUtf8,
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
