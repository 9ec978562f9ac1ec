//! The one error type of sweeps.

use std::path::PathBuf;

/// Why an experiment could not be loaded, run or merged.
///
/// Every `Display` is one line; input errors name the file, the key and what is allowed there:
/// `gains.toml: grid[0].steps = 0: must be in 1..=1000000`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// The experiment file is not TOML, or not the shape of an experiment (unknown key, wrong type).
    #[error("{origin}: {message}")]
    Parse {
        /// The file.
        origin: String,
        /// The parser's message with its line and column.
        message: String,
    },
    /// A value outside its allowed range.
    #[error("{origin}: {field} = {value}: must be {allowed}")]
    OutOfRange {
        /// The file.
        origin: String,
        /// Dotted key: `grid[0].steps`.
        field: String,
        /// The value as written.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A key that is missing, contradicts another, or that the scenario refuses.
    #[error("{origin}: {field}: {message}")]
    Invalid {
        /// The file.
        origin: String,
        /// Dotted key, with the axis value when the scenario refused it.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A `--shard K/N` that is not one.
    #[error("--shard {value}: {message}")]
    Shard {
        /// As given.
        value: String,
        /// What is allowed.
        message: String,
    },
    /// An output or input folder that cannot be used as it is.
    #[error("{}: {message}", .dir.display())]
    Folder {
        /// The folder.
        dir: PathBuf,
        /// Why, and what to do.
        message: String,
    },
    /// The sweep was asked to stop (`SweepOptions::stop`) before every run had a record; the
    /// records made so far are kept, and the same sweep resumes from them.
    #[error("{}: interrupted with {done} of {total} runs recorded; run the same command again to resume", .dir.display())]
    Interrupted {
        /// The sweep folder.
        dir: PathBuf,
        /// Runs of the shard with a record.
        done: u64,
        /// Runs of the shard.
        total: u64,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The Parquet table could not be written.
    #[error("{}: {message}", .path.display())]
    Parquet {
        /// The file.
        path: PathBuf,
        /// arrow-rs's message.
        message: String,
    },
    /// rayon's thread pool could not be built.
    #[error("thread pool of {threads} threads: {message}")]
    ThreadPool {
        /// Threads asked for.
        threads: usize,
        /// rayon's message.
        message: String,
    },
}

impl SweepError {
    /// Whether the error is the user's input (exit code 2): a bad experiment file, shard or
    /// folder, as opposed to a failure while writing.
    pub fn is_bad_input(&self) -> bool {
        match self {
            SweepError::Parse { .. }
            | SweepError::OutOfRange { .. }
            | SweepError::Invalid { .. }
            | SweepError::Shard { .. }
            | SweepError::Folder { .. } => true,
            // An experiment file that does not exist is bad input too.
            SweepError::Io { source, .. } => source.kind() == std::io::ErrorKind::NotFound,
            SweepError::Parquet { .. } | SweepError::ThreadPool { .. } | SweepError::Interrupted { .. } => {
                false
            }
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> SweepError {
        let path = path.into();
        move |source| SweepError::Io { path, source }
    }
}
