//! The command-line solver: its answers on the regression corpus with both backends (the same answers as the
//! library's, graded against the references), its exit codes and output on small cases, and (ignored unless
//! asked for with --ignored) the development sets beside the workspace graded by their own Python checkers.

#[path = "../../nmr-control-optimizer/tests/common/problem_sets.rs"]
mod problem_sets;

use std::path::{Path, PathBuf};
use std::process::Command;

use nmr_control_optimizer::{BackendKind, Constraint, Settings, Status};
use problem_sets::{ProblemSet, Tolerances, grade, problem_dir, read_set};

const BIN: &str = env!("CARGO_BIN_EXE_nmr-solve");

/// The CLI's answer held to what the library's own tests hold the backend to.
fn tolerances(backend: BackendKind) -> Tolerances {
    match backend {
        BackendKind::Clarabel => Tolerances {
            objective: 1e-6,
            violation: 1e-7,
            x: 1e-4,
            contradiction_kind: false,
        },
        _ => Tolerances {
            objective: 1e-8,
            violation: 1e-7,
            x: 1e-9,
            contradiction_kind: true,
        },
    }
}

/// The status the CLI's `detail` names.
fn status_of(detail: &str) -> Status {
    match detail {
        "OK" => Status::Optimal,
        "EQ_CONTRADICTION" => Status::ContradictoryEqualities,
        "INEQ_CONTRADICTION" => Status::ContradictoryInequalities,
        "BOTH_CONTRADICTION" => Status::ContradictoryBoth,
        "ITERATION_LIMIT" => Status::IterationLimit,
        other => panic!("unknown detail {other}"),
    }
}

/// The CLI's name of a constraint (`A3`, `E0`, `lower2`, `upper5`).
fn constraint_name(c: &Constraint) -> String {
    match *c {
        Constraint::Inequality(i) => format!("A{i}"),
        Constraint::Equality(i) => format!("E{i}"),
        Constraint::Lower(j) => format!("lower{j}"),
        Constraint::Upper(j) => format!("upper{j}"),
    }
}

/// Runs the CLI on every corpus file: its exit code and status match its answer, its answer passes the
/// corpus grading, and its x, objective and conflicting rows are exactly the library's.
fn cli_on_the_corpus(backend: BackendKind, flag: &str) {
    let dir = problem_dir(ProblemSet::Corpus);
    let settings = Settings {
        backend,
        ..Settings::default()
    };
    let mut failures = vec![];
    for file in read_set(ProblemSet::Corpus) {
        let path = dir.join(format!("{}.json", file.name));
        let (code, v) = run(&path, &["--backend", flag]);
        let status = status_of(v["detail"].as_str().unwrap());
        let x: Vec<f64> = v["x"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t.as_f64().unwrap())
            .collect();
        let want_code = if status.is_infeasible() { 1 } else { 0 };
        let lib = file.problem.solve_with(&settings).unwrap();
        let lib_x: Vec<f64> = (0..lib.x.nrows()).map(|i| lib.x[i]).collect();
        let rows: Vec<String> = v["conflicting_rows"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t.as_str().unwrap().to_string())
            .collect();
        let lib_rows: Vec<String> = lib.conflicting.iter().map(constraint_name).collect();
        let verdict = if code != want_code {
            Err(format!("exit code {code} with status {status:?}"))
        } else if status != lib.status || x != lib_x || rows != lib_rows {
            Err(format!(
                "differs from the library ({status:?} vs {:?})",
                lib.status
            ))
        } else if status.is_optimal() && v["objective"].as_f64() != Some(lib.objective) {
            Err("objective differs from the library's".into())
        } else {
            grade(&file, &x, status, tolerances(backend))
        };
        if let Err(m) = verdict {
            failures.push(format!("{}: {m}", file.name));
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn active_set_backend_on_the_corpus() {
    cli_on_the_corpus(BackendKind::ActiveSet, "active-set");
}

#[test]
fn clarabel_backend_on_the_corpus() {
    cli_on_the_corpus(BackendKind::Clarabel, "clarabel");
}

fn run_checker(script: PathBuf, dir: PathBuf) -> String {
    let out = Command::new("python3")
        .arg(script)
        .arg(format!("{BIN} {{}}"))
        .arg(dir)
        .output()
        .expect("python3 runs");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    eprintln!("{text}");
    text
}

#[test]
#[ignore = "needs ../shared/problems beside the workspace and python3"]
fn development_set_passes_check_py() {
    let dir = problem_dir(ProblemSet::Development);
    let text = run_checker(dir.join("check.py"), dir.clone());
    assert_eq!(text.lines().last(), Some("59 passed, 0 failed"));
}

#[test]
#[ignore = "needs ../shared/problems/hard beside the workspace and python3"]
fn hard_set_passes_check_x_py() {
    let dir = problem_dir(ProblemSet::Hard);
    let text = run_checker(dir.join("check_x.py"), dir.clone());
    assert_eq!(text.lines().last(), Some("24 passed, 0 failed"));
}

fn run(file: &Path, extra: &[&str]) -> (i32, serde_json::Value) {
    let out = Command::new(BIN).arg(file).args(extra).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let last = stdout.lines().last().expect("a last line");
    (
        out.status.code().unwrap(),
        serde_json::from_str(last).expect("JSON last line"),
    )
}

#[test]
fn exit_codes_and_output() {
    let dir = std::env::temp_dir().join(format!("nmr-solve-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Optimal: min (x0 - 1)^2 + (x1 - 2)^2 s.t. x0 + x1 <= 2  ->  x = (0.5, 1.5), objective 0.5.
    let ok = dir.join("ok.json");
    std::fs::write(
        &ok,
        r#"{"C": [[1, 0], [0, 1]], "d": [1, 2], "A": [[-1, -1]], "b": [-2]}"#,
    )
    .unwrap();
    let (code, v) = run(&ok, &[]);
    assert_eq!(code, 0);
    assert_eq!(v["status"], "optimal");
    let x: Vec<f64> = v["x"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_f64().unwrap())
        .collect();
    assert!(
        (x[0] - 0.5).abs() < 1e-12 && (x[1] - 1.5).abs() < 1e-12,
        "{x:?}"
    );
    assert!((v["objective"].as_f64().unwrap() - 0.5).abs() < 1e-12);
    // --repeat adds the timings.
    let (code, v) = run(&ok, &["--repeat", "50"]);
    assert_eq!(code, 0);
    assert!(v["us_per_solve"].as_f64().unwrap() > 0.0);
    assert!(v["us_per_solve_warm"].as_f64().unwrap() > 0.0);
    // Infeasible: x0 >= 1 and x0 <= 0.
    let bad = dir.join("infeasible.json");
    std::fs::write(
        &bad,
        r#"{"C": [[1, 0]], "d": [0], "A": [[1, 0], [-1, 0]], "b": [1, 0]}"#,
    )
    .unwrap();
    let (code, v) = run(&bad, &[]);
    assert_eq!(code, 1);
    assert_eq!(v["status"], "infeasible");
    let mut rows: Vec<String> = v["conflicting_rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap().to_string())
        .collect();
    rows.sort();
    assert_eq!(rows, vec!["A0".to_string(), "A1".to_string()]);
    // Bad input: ragged rows, missing file, invalid JSON.
    let ragged = dir.join("ragged.json");
    std::fs::write(&ragged, r#"{"C": [[1, 0], [1]], "d": [0, 0]}"#).unwrap();
    for f in [ragged, dir.join("missing.json")] {
        let (code, v) = run(&f, &[]);
        assert_eq!(code, 2);
        assert_eq!(v["status"], "error");
    }
    let junk = dir.join("junk.json");
    std::fs::write(&junk, "not json").unwrap();
    let (code, v) = run(&junk, &[]);
    assert_eq!(code, 2);
    assert_eq!(v["status"], "error");
    let _ = std::fs::remove_dir_all(&dir);
}
