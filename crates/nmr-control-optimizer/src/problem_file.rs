//! Problem files: JSON with keys `C`, `d`, `A`, `b`, `E`, `f` (row-major nested lists; `A`, `b`, `E`, `f`
//! optional or `[]`), optional `lower` and `upper` (`null` entries mean unbounded) and an optional `name`.
//! The number of variables is the number of columns of `C` (for a file with no objective rows, `C` may be
//! `[]` when `A` or `E` has rows, and n is then taken from those). Other keys are ignored. The file is one
//! JSON object (a leading byte-order mark is skipped); its sizes are checked against the limits
//! ([`MAX_VARIABLES`](crate::MAX_VARIABLES), ...) before any matrix is allocated.

use std::path::{Path, PathBuf};

use faer::{Col, Mat};
use serde::{Deserialize, Serialize};

use crate::limits::{check_size, sum};
use crate::{Error, Problem};

#[derive(Deserialize, Serialize)]
struct ProblemFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    name: Option<String>,
    #[serde(rename = "C")]
    c: Vec<Vec<f64>>,
    d: Vec<f64>,
    #[serde(rename = "A", default)]
    a: Vec<Vec<f64>>,
    #[serde(default)]
    b: Vec<f64>,
    #[serde(rename = "E", default)]
    e: Vec<Vec<f64>>,
    #[serde(default)]
    f: Vec<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    lower: Option<Vec<Option<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    upper: Option<Vec<Option<f64>>>,
}

fn shape_err(path: &Option<PathBuf>, key: &'static str, message: String) -> Error {
    Error::FileShape {
        path: path.clone(),
        key,
        message,
    }
}

fn to_mat(
    rows: &[Vec<f64>],
    n: usize,
    key: &'static str,
    path: &Option<PathBuf>,
) -> Result<Mat<f64>, Error> {
    for (i, r) in rows.iter().enumerate() {
        if r.len() != n {
            return Err(shape_err(
                path,
                key,
                format!("row {i} has {} entries, expected {n}", r.len()),
            ));
        }
    }
    Ok(Mat::from_fn(rows.len(), n, |i, j| rows[i][j]))
}

fn to_col(
    v: &[f64],
    m: usize,
    key: &'static str,
    matrix: &str,
    path: &Option<PathBuf>,
) -> Result<Col<f64>, Error> {
    if v.len() != m {
        return Err(shape_err(
            path,
            key,
            format!("has {} entries, but {matrix} has {m} rows", v.len()),
        ));
    }
    Ok(Col::from_fn(m, |i| v[i]))
}

fn to_bounds(
    v: &Option<Vec<Option<f64>>>,
    n: usize,
    key: &'static str,
    inf: f64,
    path: &Option<PathBuf>,
) -> Result<Col<f64>, Error> {
    match v {
        None => Ok(Col::full(n, inf)),
        Some(v) if v.is_empty() => Ok(Col::full(n, inf)),
        Some(v) => {
            if v.len() != n {
                return Err(shape_err(
                    path,
                    key,
                    format!("has {} entries, expected n = {n}", v.len()),
                ));
            }
            Ok(Col::from_fn(n, |i| v[i].unwrap_or(inf)))
        }
    }
}

fn serialize_rows(m: &Mat<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

fn serialize_col(c: &Col<f64>) -> Vec<f64> {
    (0..c.nrows()).map(|i| c[i]).collect()
}

/// Deserialises the file, with the key path of a type error (`C[0][1]`; `None` at the top level).
fn read_problem_file(text: &str) -> Result<ProblemFile, (Option<String>, serde_json::Error)> {
    let mut de = serde_json::Deserializer::from_str(text);
    let file: ProblemFile = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let key = e.path().to_string();
        let key = (key != ".").then_some(key);
        (key, e.into_inner())
    })?;
    de.end().map_err(|e| (None, e))?;
    Ok(file)
}

/// serde's message without the " at line L column C" it appends (the error gives the position apart).
fn bare_message(e: &serde_json::Error) -> String {
    let full = e.to_string();
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    match full.strip_suffix(&suffix) {
        Some(m) => m.to_string(),
        None => full,
    }
}

/// The 1-based line and column of byte `offset` of `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset];
    let line = 1 + before.matches('\n').count();
    let column = 1 + before.rfind('\n').map_or(offset, |p| offset - p - 1);
    (line, column)
}

/// What a JSON value that is not an object is, from its first character.
fn json_kind(body: &str) -> &'static str {
    match body.as_bytes()[0] {
        b'[' => "an array",
        b'"' => "a string",
        b't' | b'f' => "a boolean",
        b'n' => "null",
        b'-' | b'0'..=b'9' => "a number",
        _ => "something that is not JSON",
    }
}

impl Problem {
    /// Parses a problem from JSON text.
    pub fn from_json_str(text: &str) -> Result<Problem, Error> {
        Self::parse(text, None)
    }

    /// Reads a problem file.
    pub fn from_json_file(path: impl AsRef<Path>) -> Result<Problem, Error> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, Some(path.to_path_buf()))
    }

    fn parse(text: &str, path: Option<PathBuf>) -> Result<Problem, Error> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let body = text.trim_start();
        if !body.is_empty() && !body.starts_with('{') {
            let (line, column) = line_column(text, text.len() - body.len());
            return Err(Error::Json {
                path,
                key: None,
                message: format!(
                    "a problem file is one JSON object {{\"C\": ..., \"d\": ...}}, found {}",
                    json_kind(body)
                ),
                line,
                column,
            });
        }
        let file = read_problem_file(text).map_err(|(key, e)| Error::Json {
            path: path.clone(),
            key,
            message: bare_message(&e),
            line: e.line(),
            column: e.column(),
        })?;
        let n = file
            .c
            .first()
            .or(file.a.first())
            .or(file.e.first())
            .map(|r| r.len())
            .or_else(|| file.lower.as_ref().map(|l| l.len()))
            .unwrap_or(0);
        check_size(n, sum(&[file.c.len(), file.a.len(), file.e.len()]))?;
        let c = to_mat(&file.c, n, "C", &path)?;
        let d = to_col(&file.d, c.nrows(), "d", "C", &path)?;
        let a = to_mat(&file.a, n, "A", &path)?;
        let b = to_col(&file.b, a.nrows(), "b", "A", &path)?;
        let e = to_mat(&file.e, n, "E", &path)?;
        let f = to_col(&file.f, e.nrows(), "f", "E", &path)?;
        let lower = to_bounds(&file.lower, n, "lower", f64::NEG_INFINITY, &path)?;
        let upper = to_bounds(&file.upper, n, "upper", f64::INFINITY, &path)?;
        Ok(Problem {
            name: file.name,
            c,
            d,
            a,
            b,
            e,
            f,
            lower,
            upper,
        })
    }

    /// The problem as JSON text (the format [`Problem::from_json_str`] reads; infinite bounds become `null`).
    pub fn to_json_string(&self) -> String {
        let bounds = |c: &Col<f64>| -> Option<Vec<Option<f64>>> {
            if (0..c.nrows()).all(|i| c[i].is_infinite()) {
                None
            } else {
                Some(
                    (0..c.nrows())
                        .map(|i| if c[i].is_finite() { Some(c[i]) } else { None })
                        .collect(),
                )
            }
        };
        let file = ProblemFile {
            name: self.name.clone(),
            c: serialize_rows(&self.c),
            d: serialize_col(&self.d),
            a: serialize_rows(&self.a),
            b: serialize_col(&self.b),
            e: serialize_rows(&self.e),
            f: serialize_col(&self.f),
            lower: bounds(&self.lower),
            upper: bounds(&self.upper),
        };
        serde_json::to_string(&file).expect("a problem of finite numbers always serialises")
    }

    /// Writes the problem to a JSON file.
    pub fn to_json_file(&self, path: impl AsRef<Path>) -> Result<(), Error> {
        let path = path.as_ref();
        std::fs::write(path, self.to_json_string()).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}
