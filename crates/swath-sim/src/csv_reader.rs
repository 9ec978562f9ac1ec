//! Reading a run's CSV files back: a strict, streaming reader for the files [`crate::record`]
//! writes (a fixed header, then rows of plain comma-separated cells, no quoting), one row in
//! memory at a time, with errors that name the file, the line and the column.
//!
//! Shared by `swath plot` (swath-plot) and `swath view` / `swath animate` (swath-view), which
//! each turn a [`ReadError`] into their own error type.

use std::fs::File;
use std::io::{self, BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

/// Longest line accepted, bytes: far more than any row `swath run` writes (7 numbers).
pub const MAX_LINE: usize = 4096;

/// Largest magnitude of a number accepted: a million times the largest wall coordinate a
/// scenario allows (1e9). It keeps every plot's axis range finite and well-conditioned, and the
/// viewer's quantised values exact in a JavaScript number.
pub const MAX_VALUE: f64 = 1e15;

/// Why a run's CSV file could not be read. Exhaustive, so that a new variant must find its place
/// in the errors of swath-plot and swath-view.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file is not there.
    #[error("{path}: missing")]
    Missing {
        /// The file looked for.
        path: PathBuf,
    },
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// A line of the file is malformed.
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
}

/// What is wrong with a line of a run's CSV file.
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
        /// The largest magnitude accepted, [`MAX_VALUE`].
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
    /// A time earlier than the row before it (rows are written in time order).
    #[error("time {t} is before the previous row's {previous}")]
    TimeBackwards {
        /// The time of this row, seconds.
        t: f64,
        /// The time of the row before, seconds.
        previous: f64,
    },
    /// A `debug.csv` kind other than `hit`, `vv` and `path`.
    #[error("{text:?}: must be hit, vv or path")]
    BadKind {
        /// The cell, cut to 40 characters.
        text: String,
    },
    /// A `debug.csv` index that is not a small non-negative integer.
    #[error("{text:?}: must be an integer in 0..={max}")]
    BadIndex {
        /// The cell, cut to 40 characters.
        text: String,
        /// The largest index accepted.
        max: u32,
    },
    /// An empty `events.csv` event.
    #[error("empty, expected an event name")]
    EmptyEvent,
    /// A line longer than [`MAX_LINE`] bytes.
    #[error("line longer than {max} bytes")]
    LineTooLong {
        /// The limit, bytes.
        max: usize,
    },
    /// A line that is not UTF-8.
    #[error("not UTF-8 text")]
    NotUtf8,
}

/// Reads one CSV file row by row.
pub struct CsvReader {
    path: PathBuf,
    reader: BufReader<File>,
    /// 1-based number of the line in `buf`.
    line: u64,
    buf: Vec<u8>,
}

/// One row split into its `N` cells, able to parse them with errors naming file, line and column.
pub struct Record<'a, const N: usize> {
    path: &'a Path,
    line: u64,
    header: &'static [&'static str; N],
    cells: [&'a str; N],
}

impl CsvReader {
    /// Opens `path` and checks that its first line is `header` joined by commas.
    pub fn open<const N: usize>(
        path: &Path,
        header: &'static [&'static str; N],
    ) -> Result<CsvReader, ReadError> {
        let file = File::open(path).map_err(|source| {
            if source.kind() == io::ErrorKind::NotFound {
                ReadError::Missing { path: path.to_path_buf() }
            } else {
                ReadError::Io { path: path.to_path_buf(), source }
            }
        })?;
        let mut reader = CsvReader {
            path: path.to_path_buf(),
            reader: BufReader::with_capacity(1 << 16, file),
            line: 0,
            buf: Vec::with_capacity(256),
        };
        let expected = header.join(",");
        if !reader.read_line()? {
            return Err(reader.error(CsvErrorKind::BadHeader { expected, found: String::new() }));
        }
        let found = reader.text()?;
        if found != expected {
            let found = found.chars().take(200).collect();
            return Err(reader.error(CsvErrorKind::BadHeader { expected, found }));
        }
        Ok(reader)
    }

    /// The next non-blank row, split into exactly `N` cells; `None` at the end of the file.
    /// With `rest_in_last`, the last cell takes the rest of the line, commas included (the
    /// free text of `events.csv`).
    pub fn next_record<const N: usize>(
        &mut self,
        header: &'static [&'static str; N],
        rest_in_last: bool,
    ) -> Result<Option<Record<'_, N>>, ReadError> {
        loop {
            if !self.read_line()? {
                return Ok(None);
            }
            if !self.text()?.trim().is_empty() {
                break;
            }
        }
        let text = self.text()?;
        let mut cells = [""; N];
        let mut found = 0;
        let split: Box<dyn Iterator<Item = &str>> =
            if rest_in_last { Box::new(text.splitn(N, ',')) } else { Box::new(text.split(',')) };
        for cell in split {
            if found < N {
                cells[found] = cell;
            }
            found += 1;
        }
        if found != N {
            return Err(self.error(CsvErrorKind::CellCount { expected: N, found }));
        }
        Ok(Some(Record { path: &self.path, line: self.line, header, cells }))
    }

    /// Reads the next line into `buf` without its line ending; false at the end of the file.
    fn read_line(&mut self) -> Result<bool, ReadError> {
        self.buf.clear();
        self.line += 1;
        let limit = MAX_LINE as u64 + 2;
        let n = (&mut self.reader)
            .take(limit)
            .read_until(b'\n', &mut self.buf)
            .map_err(|source| ReadError::Io { path: self.path.clone(), source })?;
        if n == 0 {
            return Ok(false);
        }
        if self.buf.last() == Some(&b'\n') {
            self.buf.pop();
            if self.buf.last() == Some(&b'\r') {
                self.buf.pop();
            }
        }
        if self.buf.len() > MAX_LINE {
            return Err(self.error(CsvErrorKind::LineTooLong { max: MAX_LINE }));
        }
        Ok(true)
    }

    fn text(&self) -> Result<&str, ReadError> {
        std::str::from_utf8(&self.buf).map_err(|_| self.error(CsvErrorKind::NotUtf8))
    }

    fn error(&self, kind: CsvErrorKind) -> ReadError {
        ReadError::Csv { path: self.path.clone(), line: self.line, column: None, kind }
    }
}

impl<const N: usize> Record<'_, N> {
    /// Cell `i` as a number within ±[`MAX_VALUE`]; an error if it is empty.
    pub fn number(&self, i: usize) -> Result<f64, ReadError> {
        self.optional(i)?.ok_or_else(|| self.error(i, CsvErrorKind::Empty))
    }

    /// Cell `i` as a number within ±[`MAX_VALUE`], or `None` if it is empty.
    pub fn optional(&self, i: usize) -> Result<Option<f64>, ReadError> {
        let text = self.cells[i].trim();
        if text.is_empty() {
            return Ok(None);
        }
        match text.parse::<f64>() {
            Ok(v) if v.abs() <= MAX_VALUE => Ok(Some(v)),
            Ok(v) if v.is_finite() => {
                Err(self.error(i, CsvErrorKind::TooLarge { text: short(text), max: MAX_VALUE }))
            }
            Ok(_) => Err(self.error(i, CsvErrorKind::NotFinite { text: short(text) })),
            Err(_) => Err(self.error(i, CsvErrorKind::NotANumber { text: short(text) })),
        }
    }

    /// Cell `i` as a robot number in `1..=robots`.
    pub fn robot(&self, i: usize, robots: usize) -> Result<usize, ReadError> {
        let text = self.cells[i].trim();
        match text.parse::<usize>() {
            Ok(r) if (1..=robots).contains(&r) => Ok(r),
            _ => Err(self.error(i, CsvErrorKind::BadRobot { text: short(text), robots })),
        }
    }

    /// Cell `i` as an integer in `0..=max`.
    pub fn index(&self, i: usize, max: u32) -> Result<u32, ReadError> {
        let text = self.cells[i].trim();
        match text.parse::<u32>() {
            Ok(k) if k <= max => Ok(k),
            _ => Err(self.error(i, CsvErrorKind::BadIndex { text: short(text), max })),
        }
    }

    /// Cell `i` as trimmed text.
    pub fn text(&self, i: usize) -> &str {
        self.cells[i].trim()
    }

    /// An error about cell `i` of this row.
    pub fn error(&self, i: usize, kind: CsvErrorKind) -> ReadError {
        ReadError::Csv { path: self.path.to_path_buf(), line: self.line, column: Some(self.header[i]), kind }
    }
}

/// At most 40 characters of a cell, for error messages.
pub fn short(text: &str) -> String {
    let mut s: String = text.chars().take(40).collect();
    if s.len() < text.len() {
        s.push('…');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: [&str; 3] = ["t", "robot", "note"];

    fn file(text: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        std::io::Write::write_all(&mut f, text.as_bytes()).unwrap();
        f
    }

    #[test]
    fn rows_parse_and_errors_name_line_and_column() {
        let f = file("t,robot,note\n0.5,2,a,b\n\n1e16,1,x\r\nNaN,1,y\n");
        let mut csv = CsvReader::open(f.path(), &HEADER).unwrap();
        let rec = csv.next_record(&HEADER, true).unwrap().unwrap();
        assert_eq!((rec.number(0).unwrap(), rec.robot(1, 3).unwrap(), rec.text(2)), (0.5, 2, "a,b"));
        assert!(matches!(
            rec.robot(1, 1),
            Err(ReadError::Csv { line: 2, column: Some("robot"), kind: CsvErrorKind::BadRobot { .. }, .. })
        ));
        // The blank line 3 is skipped; line 4 ends in CRLF.
        let rec = csv.next_record(&HEADER, false).unwrap().unwrap();
        assert!(matches!(
            rec.number(0),
            Err(ReadError::Csv { line: 4, kind: CsvErrorKind::TooLarge { max: MAX_VALUE, .. }, .. })
        ));
        assert_eq!(rec.text(2), "x");
        let rec = csv.next_record(&HEADER, false).unwrap().unwrap();
        assert!(matches!(rec.number(0), Err(ReadError::Csv { kind: CsvErrorKind::NotFinite { .. }, .. })));
        assert!(csv.next_record(&HEADER, false).unwrap().is_none());
    }

    #[test]
    fn bad_files_are_refused_with_the_reason() {
        let f = file("t,robot\n");
        let err = CsvReader::open(f.path(), &HEADER).err().unwrap();
        assert!(matches!(err, ReadError::Csv { line: 1, kind: CsvErrorKind::BadHeader { .. }, .. }));
        let long = format!("t,robot,note\n{}\n", "1".repeat(MAX_LINE + 1));
        let f = file(&long);
        let mut csv = CsvReader::open(f.path(), &HEADER).unwrap();
        let err = csv.next_record(&HEADER, false).err().unwrap();
        assert!(matches!(err, ReadError::Csv { line: 2, kind: CsvErrorKind::LineTooLong { .. }, .. }));
        let f = file("t,robot,note\n1,2\n");
        let mut csv = CsvReader::open(f.path(), &HEADER).unwrap();
        let err = csv.next_record(&HEADER, false).err().unwrap();
        assert!(matches!(
            err,
            ReadError::Csv { kind: CsvErrorKind::CellCount { expected: 3, found: 2 }, .. }
        ));
        let dir = tempfile::tempdir().unwrap();
        let err = CsvReader::open(&dir.path().join("none.csv"), &HEADER).err().unwrap();
        assert!(matches!(err, ReadError::Missing { .. }));
    }

    #[test]
    fn short_cuts_long_cells() {
        assert_eq!(short("abc"), "abc");
        assert_eq!(short(&"é".repeat(50)), format!("{}…", "é".repeat(40)));
    }
}
