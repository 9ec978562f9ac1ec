//! Why a view or an animation could not be made.

use std::io;
use std::path::{Path, PathBuf};

pub use swath_sim::csv_reader::CsvErrorKind;
use swath_sim::csv_reader::ReadError;
use swath_sim::scenario::ScenarioError;
use swath_sim::wall::WallError;

/// Why [`crate::write_view`] or [`crate::write_gif`] failed. Every variant about input names the
/// file (or option) involved, so that its `Display` is one line a user can act on.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ViewError {
    /// The run folder is not there or is not a folder.
    #[error("{path}: not a folder (give the output folder of `swath run`)")]
    NotAFolder {
        /// The path given.
        path: PathBuf,
    },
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
    /// `trajectory.csv` has no rows: there is nothing to show.
    #[error("{path}: no rows (the run recorded nothing)")]
    NoRows {
        /// The file.
        path: PathBuf,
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
    /// `metrics.json` is not JSON.
    #[error("{path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: serde_json::Error,
    },
    /// An option is outside its range.
    #[error("{field} = {value}: must be {allowed}")]
    Option {
        /// Name of the option, as the command line spells it (`fps`, `width`, `from`, `to`).
        field: &'static str,
        /// The value given.
        value: String,
        /// What is allowed, e.g. `within [1, 50]`.
        allowed: String,
    },
    /// Rasterising or encoding the output failed (not an input error).
    #[error("{path}: {message}")]
    Encode {
        /// The file being written.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

impl ViewError {
    /// Whether the error is the input's fault (a folder, file or option to fix) rather than the
    /// machine's (I/O, encoding): the command line exits with code 2 for these.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            ViewError::NotAFolder { .. }
                | ViewError::Missing { .. }
                | ViewError::Csv { .. }
                | ViewError::NoRows { .. }
                | ViewError::Scenario { .. }
                | ViewError::Wall { .. }
                | ViewError::Json { .. }
                | ViewError::Option { .. }
        )
    }

    /// The error for a file that could not be opened: [`ViewError::Missing`] if it is not there.
    pub(crate) fn from_open(path: &Path, source: io::Error) -> ViewError {
        if source.kind() == io::ErrorKind::NotFound {
            ViewError::Missing { path: path.to_path_buf() }
        } else {
            ViewError::Io { path: path.to_path_buf(), source }
        }
    }
}

/// The reader's errors keep their place among [`ViewError`]'s variants: a missing file is
/// [`ViewError::Missing`] (with this crate's hint), a malformed line [`ViewError::Csv`].
impl From<ReadError> for ViewError {
    fn from(e: ReadError) -> ViewError {
        match e {
            ReadError::Missing { path } => ViewError::Missing { path },
            ReadError::Io { path, source } => ViewError::Io { path, source },
            ReadError::Csv { path, line, column, kind } => ViewError::Csv { path, line, column, kind },
        }
    }
}
