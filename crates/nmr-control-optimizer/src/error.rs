//! Misuse of the API: wrong shapes, non-finite input, malformed files.
//!
//! A mathematical outcome (optimal, contradictory constraints, iteration limit) is never an error: it is a
//! [`Status`](crate::Status) inside an `Ok` [`Solution`](crate::Solution).

use std::path::PathBuf;

/// Which part of a problem or tableau an error refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Part {
    /// The objective matrix C.
    ObjectiveMatrix,
    /// The objective vector d.
    ObjectiveVector,
    /// The inequality matrix A (A z >= b).
    InequalityMatrix,
    /// The inequality vector b.
    InequalityVector,
    /// The equality matrix E (E z = f).
    EqualityMatrix,
    /// The equality vector f.
    EqualityVector,
    /// The lower bounds on z.
    LowerBounds,
    /// The upper bounds on z.
    UpperBounds,
    /// The slack costs of the tableau.
    SlackCosts,
    /// The slack limits of the tableau.
    SlackLimits,
}

impl std::fmt::Display for Part {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = match self {
            Part::ObjectiveMatrix => "objective matrix C",
            Part::ObjectiveVector => "objective vector d",
            Part::InequalityMatrix => "inequality matrix A",
            Part::InequalityVector => "inequality vector b",
            Part::EqualityMatrix => "equality matrix E",
            Part::EqualityVector => "equality vector f",
            Part::LowerBounds => "lower bounds",
            Part::UpperBounds => "upper bounds",
            Part::SlackCosts => "slack costs",
            Part::SlackLimits => "slack limits",
        };
        f.write_str(s)
    }
}

/// Everything that can go wrong through misuse. Never returned for a mathematical outcome.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A matrix or vector has the wrong number of rows or columns.
    #[error(
        "shape mismatch in the {part}: expected {expected_rows} x {expected_cols}, found {rows} x {cols}"
    )]
    ShapeMismatch {
        /// The offending part.
        part: Part,
        /// Rows expected.
        expected_rows: usize,
        /// Columns expected.
        expected_cols: usize,
        /// Rows found.
        rows: usize,
        /// Columns found.
        cols: usize,
    },
    /// A NaN or an infinity where only finite numbers are allowed (bounds may be infinite, never NaN).
    #[error("non-finite value {} in the {part} at row {row}, column {col}", short(*.value))]
    NonFinite {
        /// The offending part.
        part: Part,
        /// Row of the entry.
        row: usize,
        /// Column of the entry (0 for vectors).
        col: usize,
        /// The value found.
        value: f64,
    },
    /// A lower bound above its upper bound, or a negative slack limit (index n + j for slack j).
    #[error("invalid bounds on variable {index}: lower {} > upper {}", short(*.lower), short(*.upper))]
    InvalidBounds {
        /// The variable.
        index: usize,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
    },
    /// The tableau protocol was not followed: a block requested beyond the allocated tableau, or (reported
    /// by a caller that owns the tableau) a number of variables changed under that caller.
    #[error("tableau protocol violated: {0}")]
    Protocol(&'static str),
    /// A setting is out of its documented range.
    #[error("invalid setting {name}: {why}")]
    InvalidSetting {
        /// The setting's field name.
        name: &'static str,
        /// Why it is rejected.
        why: &'static str,
    },
    /// A problem file could not be read.
    #[error("cannot read problem file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A problem file is not valid JSON, not a JSON object, or does not have the expected keys and types.
    #[error(
        "malformed problem file{}: {}{message} (line {line}, column {column})",
        path_suffix(.path),
        key_prefix(.key)
    )]
    Json {
        /// The file, if read from one.
        path: Option<PathBuf>,
        /// The key and position inside it where the error is (`C[0][1]`, `lower[3]`), when it is inside one.
        key: Option<String>,
        /// serde's message, without its position (given by `line` and `column`).
        message: String,
        /// serde's line (1-based).
        line: usize,
        /// serde's column (1-based).
        column: usize,
    },
    /// A problem file's key holds data of an inconsistent shape (ragged rows, wrong lengths).
    #[error("malformed problem file{}: key {key:?}: {message}", path_suffix(.path))]
    FileShape {
        /// The file, if read from one.
        path: Option<PathBuf>,
        /// The key ("C", "d", "A", ...).
        key: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// The Clarabel backend failed to set up (not a mathematical outcome).
    #[error("clarabel backend: {0}")]
    Clarabel(String),
    /// A problem or tableau beyond the documented size limits ([`MAX_VARIABLES`](crate::MAX_VARIABLES),
    /// [`MAX_ROWS`](crate::MAX_ROWS), [`MAX_ENTRIES`](crate::MAX_ENTRIES)), rejected before any allocation.
    #[error("problem too large: {what} is {requested}, the limit is {limit}")]
    TooLarge {
        /// What is counted ("variables", "rows", "matrix entries"; "variables" include the slacks).
        what: &'static str,
        /// The size asked for (saturated at `usize::MAX` when the sum itself overflows).
        requested: usize,
        /// The limit.
        limit: usize,
    },
}

/// A number as `Display` prints it, or in exponent form when that is long (1e308 has 309 digits).
fn short(v: f64) -> String {
    let plain = v.to_string();
    if plain.len() > 20 {
        format!("{v:e}")
    } else {
        plain
    }
}

fn key_prefix(k: &Option<String>) -> String {
    match k {
        Some(k) => format!("key {k}: "),
        None => String::new(),
    }
}

fn path_suffix(p: &Option<PathBuf>) -> String {
    match p {
        Some(p) => format!(" {}", p.display()),
        None => String::new(),
    }
}
