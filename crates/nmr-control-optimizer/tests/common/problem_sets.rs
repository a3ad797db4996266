//! The problem sets the tests grade: the regression corpus in the repository (`tests/corpus`, written by
//! `tools/corpus/generate.py`) and the development sets beside the workspace (`../shared/problems` and its
//! `hard/`), which a fresh clone does not have (the tests on them are `#[ignore]`d).
//!
//! `NMR_PROBLEMS_DIR` points the corpus tests at another folder of problem files of the same format (for
//! example `NMR_PROBLEMS_DIR=../shared/problems`). Every file holds the problem and its `expected` answer:
//! `status` ("optimal" | "infeasible"), `objective`, `x`, and where the reference says so `x_kind` ("unique"
//! when x is graded), `x_tol` (relative), `x_digits` (x to 34 digits) and `contradiction` ("equalities",
//! "inequalities" or "both").
//!
//! Shared by the optimizer's tests and the CLI's (which includes this file by path): it names no faer type.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use nmr_control_optimizer::{Problem, Status};

/// The environment variable that replaces the corpus folder.
pub const PROBLEMS_DIR_VAR: &str = "NMR_PROBLEMS_DIR";

/// The families the corpus must cover (at least one problem each).
pub const CORPUS_FAMILIES: &[&str] = &[
    "robot",
    "robot_eq",
    "robot_dual",
    "slack",
    "slack_infeasible_unless_slack",
    "infeasible",
    "inconsistent_equalities",
    "degenerate",
    "rank_deficient",
    "badly_scaled",
    "random_dense",
    "accuracy_ill_conditioned",
    "accuracy_near_singular_arm",
    "accuracy_nearly_parallel",
];

/// Which set of problem files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProblemSet {
    /// The regression corpus in the repository (or `$NMR_PROBLEMS_DIR`).
    Corpus,
    /// `../shared/problems` beside the workspace (59 problems).
    Development,
    /// `../shared/problems/hard` (24 problems with 50-digit references).
    Hard,
}

/// True when the corpus tests read the repository's corpus (`$NMR_PROBLEMS_DIR` unset): only then are its
/// size and families checked.
pub fn corpus_in_repository() -> bool {
    std::env::var_os(PROBLEMS_DIR_VAR).is_none()
}

/// The folder of a problem set. Panics, saying where it looked, when it is absent: a missing corpus is a
/// failure, and the tests on the external sets are ignored unless asked for.
pub fn problem_dir(set: ProblemSet) -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = match set {
        ProblemSet::Corpus => match std::env::var_os(PROBLEMS_DIR_VAR) {
            Some(d) => PathBuf::from(d),
            // The CLI's tests include this file too: the corpus lives in the optimizer crate.
            None => manifest
                .parent()
                .expect("crates/<name>")
                .join("nmr-control-optimizer/tests/corpus"),
        },
        ProblemSet::Development | ProblemSet::Hard => {
            let shared = manifest
                .ancestors()
                .skip(2)
                .map(|a| a.join("shared/problems"))
                .find(|d| d.join("_index.txt").is_file())
                .unwrap_or_else(|| {
                    panic!(
                        "no shared/problems above {} (these tests need the development set beside the \
                         workspace)",
                        manifest.display()
                    )
                });
            if set == ProblemSet::Hard {
                shared.join("hard")
            } else {
                shared
            }
        }
    };
    assert!(
        dir.is_dir(),
        "problem set {set:?} not found at {} (the corpus is written by tools/corpus/generate.py; \
         ${PROBLEMS_DIR_VAR} points elsewhere)",
        dir.display()
    );
    dir
}

/// The reference answer of a problem file.
#[derive(Clone, Debug)]
pub struct Expected {
    /// "optimal" or "infeasible".
    pub status: String,
    /// The optimal objective ||C x - d||^2.
    pub objective: Option<f64>,
    /// The reference x (any optimal point unless `x_unique`).
    pub x: Vec<f64>,
    /// True when x is the unique optimum and is graded.
    pub x_unique: bool,
    /// Relative tolerance on x (||x - x_ref|| <= x_tol ||x_ref||).
    pub x_tol: f64,
    /// x to 34 digits (the accuracy subset), as text.
    pub x_digits: Vec<String>,
    /// "equalities", "inequalities" or "both" for an infeasible problem, when the file says.
    pub contradiction: Option<String>,
}

/// One problem file.
pub struct ProblemFile {
    /// The file name without `.json`.
    pub name: String,
    /// The `family` key, or "" when absent.
    pub family: String,
    /// The problem.
    pub problem: Problem,
    /// Its reference answer.
    pub expected: Expected,
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().map(|t| t.as_f64().expect("a number")).collect())
        .unwrap_or_default()
}

/// Reads one problem file with its `expected` entry.
pub fn read_problem_file(path: &Path) -> ProblemFile {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let doc: serde_json::Value =
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let problem =
        Problem::from_json_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let e = &doc["expected"];
    let expected = Expected {
        status: e["status"].as_str().expect("expected.status").to_string(),
        objective: e["objective"].as_f64(),
        x: floats(&e["x"]),
        x_unique: e["x_kind"] == "unique",
        x_tol: e["x_tol"].as_f64().unwrap_or(1e-8),
        x_digits: e["x_digits"]
            .as_array()
            .map(|a| a.iter().map(|t| t.as_str().unwrap().to_string()).collect())
            .unwrap_or_default(),
        contradiction: e["contradiction"].as_str().map(str::to_string),
    };
    ProblemFile {
        name: path.file_stem().unwrap().to_string_lossy().to_string(),
        family: doc["family"].as_str().unwrap_or("").to_string(),
        problem,
        expected,
    }
}

/// Every `*.json` of a set, sorted by name. For the corpus the names must be exactly those of its
/// `_index.txt`, so a lost or stray file fails the tests.
pub fn read_set(set: ProblemSet) -> Vec<ProblemFile> {
    let dir = problem_dir(set);
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    assert!(!paths.is_empty(), "no problem files in {}", dir.display());
    let index = dir.join("_index.txt");
    if index.is_file() {
        let mut listed: Vec<String> = std::fs::read_to_string(&index)
            .unwrap()
            .lines()
            .filter_map(|l| l.split_whitespace().next().map(str::to_string))
            .collect();
        listed.sort();
        let found: Vec<String> = paths
            .iter()
            .map(|p| p.file_stem().unwrap().to_string_lossy().to_string())
            .collect();
        assert_eq!(
            found,
            listed,
            "{}: files differ from _index.txt",
            dir.display()
        );
    }
    paths.iter().map(|p| read_problem_file(p)).collect()
}

/// The status a reference implies, or None when only "some contradiction" is known.
pub fn expected_status(e: &Expected) -> Option<Status> {
    match (e.status.as_str(), e.contradiction.as_deref()) {
        ("optimal", _) => Some(Status::Optimal),
        ("infeasible", Some("equalities")) => Some(Status::ContradictoryEqualities),
        ("infeasible", Some("inequalities")) => Some(Status::ContradictoryInequalities),
        ("infeasible", Some("both")) => Some(Status::ContradictoryBoth),
        _ => None,
    }
}

/// ||x - x_ref|| / max(||x_ref||, 1).
pub fn relative_x_error(x: &[f64], reference: &[f64]) -> f64 {
    assert_eq!(x.len(), reference.len(), "length of x");
    let diff = x
        .iter()
        .zip(reference)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    diff / reference.iter().map(|v| v * v).sum::<f64>().sqrt().max(1.0)
}

/// The absolute part of the objective's tolerance, relative to ||d||^2 (the objective at x = 0).
pub const OBJECTIVE_FLOOR: f64 = 1e-13;

/// How closely an answer must match a reference.
#[derive(Clone, Copy, Debug)]
pub struct Tolerances {
    /// |obj - ref| <= objective |ref| + OBJECTIVE_FLOOR ||d||^2 (the floor grades a zero optimum).
    pub objective: f64,
    /// Every row's violation / ||row|| (and bound violation).
    pub violation: f64,
    /// x: max(this, the file's x_tol) relative, when x is unique.
    pub x: f64,
    /// True when the kind of contradiction must match (else any contradiction passes).
    pub contradiction_kind: bool,
}

/// Grades the status, objective, feasibility and (when unique) x of a solution against the reference;
/// the KKT conditions and certificates are graded by the callers that have the multipliers.
pub fn grade(file: &ProblemFile, x: &[f64], status: Status, tol: Tolerances) -> Result<(), String> {
    let e = &file.expected;
    if x.iter().any(|v| !v.is_finite()) {
        return Err("non-finite x".into());
    }
    match expected_status(e) {
        Some(Status::Optimal) => {
            if status != Status::Optimal {
                return Err(format!("status {status:?}, expected optimal"));
            }
        }
        Some(want) if tol.contradiction_kind => {
            if status != want {
                return Err(format!("status {status:?}, expected {want:?}"));
            }
            return Ok(());
        }
        _ => {
            if !status.is_infeasible() {
                return Err(format!("status {status:?}, expected a contradiction"));
            }
            return Ok(());
        }
    }
    let p = &file.problem;
    let d2: f64 = (0..p.d.nrows()).map(|i| p.d[i] * p.d[i]).sum();
    let reference = e.objective.expect("expected.objective");
    let obj = objective_of(p, x);
    if (obj - reference).abs() > tol.objective * reference.abs() + OBJECTIVE_FLOOR * d2 {
        return Err(format!("objective {obj:e} vs reference {reference:e}"));
    }
    let viol = max_violation_of(p, x);
    if viol > tol.violation {
        return Err(format!("normalised violation {viol:e}"));
    }
    if e.x_unique {
        let err = relative_x_error(x, &e.x);
        let allowed = tol.x.max(e.x_tol);
        if err > allowed {
            return Err(format!("x relative error {err:e} > {allowed:e}"));
        }
    }
    Ok(())
}

/// ||C x - d||^2 of a plain vector.
pub fn objective_of(p: &Problem, x: &[f64]) -> f64 {
    (0..p.c.nrows())
        .map(|i| {
            let r: f64 = (0..p.c.ncols()).map(|j| p.c[(i, j)] * x[j]).sum::<f64>() - p.d[i];
            r * r
        })
        .sum()
}

/// The largest violation of a row of A, E (divided by the row's norm) or of a bound.
pub fn max_violation_of(p: &Problem, x: &[f64]) -> f64 {
    let n = x.len();
    let row = |m: &dyn Fn(usize, usize) -> f64, i: usize| -> (f64, f64) {
        let dot = (0..n).map(|j| m(i, j) * x[j]).sum::<f64>();
        let norm = (0..n).map(|j| m(i, j).powi(2)).sum::<f64>().sqrt();
        (dot, norm.max(1e-300))
    };
    let mut worst: f64 = 0.0;
    for i in 0..p.a.nrows() {
        let (dot, norm) = row(&|i, j| p.a[(i, j)], i);
        worst = worst.max((p.b[i] - dot) / norm);
    }
    for i in 0..p.e.nrows() {
        let (dot, norm) = row(&|i, j| p.e[(i, j)], i);
        worst = worst.max((dot - p.f[i]).abs() / norm);
    }
    for j in 0..n {
        worst = worst.max(p.lower[j] - x[j]).max(x[j] - p.upper[j]);
    }
    worst
}

/// The nearest double of each 34-digit reference entry.
pub fn digits(e: &Expected) -> Vec<f64> {
    e.x_digits
        .iter()
        .map(|s| s.parse::<f64>().expect("a decimal"))
        .collect()
}
