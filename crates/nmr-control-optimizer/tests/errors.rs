//! Every [`Error`] variant, reached through the public API, with its message.
//!
//! `Error::Clarabel` is not reachable from user data: the backend builds Clarabel's data itself from a
//! validated problem and validated settings, so Clarabel's set-up cannot fail (it is kept for a failure of
//! Clarabel's own set-up, which would be a bug).

mod common;

use common::{col, mat};
use faer::{Col, Mat};
use nmr_control_optimizer::{Error, Part, Problem, Settings, Solution, Solver};

fn base() -> Problem {
    Problem::new(mat(&[&[1.0, 0.0], &[0.0, 1.0]]), col(&[1.0, 2.0]))
        .with_inequalities(mat(&[&[1.0, 1.0]]), col(&[0.0]))
        .with_equalities(mat(&[&[1.0, -1.0]]), col(&[0.0]))
}

fn solve(p: &Problem) -> Result<Solution, Error> {
    p.solve_with(&common::clarabel())
}

fn shape(e: Result<Solution, Error>) -> (Part, usize, usize, usize, usize) {
    match e {
        Err(Error::ShapeMismatch {
            part,
            expected_rows,
            expected_cols,
            rows,
            cols,
        }) => (part, expected_rows, expected_cols, rows, cols),
        other => panic!("expected ShapeMismatch, got {other:?}"),
    }
}

#[test]
fn shape_mismatch_of_each_part() {
    assert!(solve(&base()).is_ok());
    let mut p = base();
    p.d = col(&[1.0]);
    assert_eq!(shape(solve(&p)), (Part::ObjectiveVector, 2, 1, 1, 1));
    let mut p = base();
    p.a = Mat::zeros(1, 3);
    assert_eq!(shape(solve(&p)), (Part::InequalityMatrix, 1, 2, 1, 3));
    let mut p = base();
    p.b = col(&[0.0, 1.0]);
    assert_eq!(shape(solve(&p)), (Part::InequalityVector, 1, 1, 2, 1));
    let mut p = base();
    p.e = Mat::zeros(1, 1);
    assert_eq!(shape(solve(&p)), (Part::EqualityMatrix, 1, 2, 1, 1));
    let mut p = base();
    p.f = Col::zeros(0);
    assert_eq!(shape(solve(&p)), (Part::EqualityVector, 1, 1, 0, 1));
    let mut p = base();
    p.lower = Col::zeros(3);
    assert_eq!(shape(solve(&p)), (Part::LowerBounds, 2, 1, 3, 1));
    let mut p = base();
    p.upper = Col::zeros(1);
    assert_eq!(shape(solve(&p)), (Part::UpperBounds, 2, 1, 1, 1));
    let msg = Error::ShapeMismatch {
        part: Part::InequalityMatrix,
        expected_rows: 1,
        expected_cols: 2,
        rows: 1,
        cols: 3,
    }
    .to_string();
    assert_eq!(
        msg,
        "shape mismatch in the inequality matrix A: expected 1 x 2, found 1 x 3"
    );
}

/// Writes a value into one entry of a problem.
type Setter = fn(&mut Problem, f64);

#[test]
fn non_finite_in_each_part() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let cases: [(Part, Setter); 6] = [
            (Part::ObjectiveMatrix, |p, v| p.c[(1, 0)] = v),
            (Part::ObjectiveVector, |p, v| p.d[1] = v),
            (Part::InequalityMatrix, |p, v| p.a[(0, 1)] = v),
            (Part::InequalityVector, |p, v| p.b[0] = v),
            (Part::EqualityMatrix, |p, v| p.e[(0, 1)] = v),
            (Part::EqualityVector, |p, v| p.f[0] = v),
        ];
        for (part, set) in cases {
            let mut p = base();
            set(&mut p, bad);
            match solve(&p) {
                Err(Error::NonFinite {
                    part: got, value, ..
                }) => {
                    assert_eq!(got, part);
                    assert!(value.is_nan() == bad.is_nan());
                }
                other => panic!("{part:?} {bad}: expected NonFinite, got {other:?}"),
            }
        }
    }
    // Bounds: infinities pointing the right way are "no bound"; NaN, +inf lower and -inf upper are errors.
    let mut p = base();
    p.lower[0] = f64::NEG_INFINITY;
    p.upper[0] = f64::INFINITY;
    assert!(solve(&p).is_ok());
    for (lo, hi, part) in [
        (f64::NAN, 1.0, Part::LowerBounds),
        (f64::INFINITY, f64::INFINITY, Part::LowerBounds),
        (0.0, f64::NAN, Part::UpperBounds),
        (f64::NEG_INFINITY, f64::NEG_INFINITY, Part::UpperBounds),
    ] {
        let mut p = base();
        p.lower[1] = lo;
        p.upper[1] = hi;
        match solve(&p) {
            Err(Error::NonFinite {
                part: got, row: 1, ..
            }) => assert_eq!(got, part),
            other => panic!("bounds ({lo}, {hi}): expected NonFinite, got {other:?}"),
        }
    }
    let msg = Error::NonFinite {
        part: Part::ObjectiveMatrix,
        row: 1,
        col: 0,
        value: f64::NAN,
    }
    .to_string();
    assert_eq!(
        msg,
        "non-finite value NaN in the objective matrix C at row 1, column 0"
    );
}

#[test]
fn invalid_bounds() {
    let mut p = base();
    p.lower[1] = 2.0;
    p.upper[1] = 1.0;
    match solve(&p) {
        Err(e @ Error::InvalidBounds { index: 1, .. }) => {
            assert_eq!(
                e.to_string(),
                "invalid bounds on variable 1: lower 2 > upper 1"
            );
        }
        other => panic!("expected InvalidBounds, got {other:?}"),
    }
}

#[test]
fn protocol() {
    let mut opt = nmr_control_optimizer::ControlOptimizer::new(2);
    let e = opt
        .block(nmr_control_optimizer::BlockSize::objective(1))
        .unwrap_err();
    assert!(matches!(e, Error::Protocol(_)));
    assert!(e.to_string().starts_with("tableau protocol violated: "));
}

#[test]
fn invalid_setting_for_each_field() {
    let cases: [(&str, Settings); 5] = [
        (
            "feasibility_tolerance",
            Settings {
                feasibility_tolerance: 0.0,
                ..Settings::default()
            },
        ),
        (
            "rank_tolerance",
            Settings {
                rank_tolerance: f64::NAN,
                ..Settings::default()
            },
        ),
        (
            "clarabel_tolerance",
            Settings {
                clarabel_tolerance: 1.0,
                ..Settings::default()
            },
        ),
        (
            "clarabel_tolerance",
            Settings {
                clarabel_tolerance: -1e-9,
                ..Settings::default()
            },
        ),
        (
            "max_iterations",
            Settings {
                max_iterations: 0,
                ..Settings::default()
            },
        ),
    ];
    for (field, s) in cases {
        match Solver::new(s.clone()) {
            Err(Error::InvalidSetting { name, .. }) => assert_eq!(name, field),
            other => panic!("{field}: expected InvalidSetting, got {other:?}"),
        }
        assert!(matches!(
            base().solve_with(&s),
            Err(Error::InvalidSetting { .. })
        ));
        let mut solver = Solver::new(Settings::default()).unwrap();
        assert!(solver.set_settings(s).is_err());
    }
}

#[test]
fn io_error_names_the_file() {
    let path = std::env::temp_dir().join("nmr-no-such-dir-12345/problem.json");
    match Problem::from_json_file(&path) {
        Err(e @ Error::Io { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("nmr-no-such-dir-12345/problem.json"), "{msg}");
            assert!(std::error::Error::source(&e).is_some());
        }
        other => panic!("expected Io, got {other:?}"),
    }
    let p = base();
    assert!(matches!(p.to_json_file(&path), Err(Error::Io { .. })));
}

fn json_err(text: &str) -> (String, usize, usize) {
    match Problem::from_json_str(text) {
        Err(Error::Json {
            message,
            line,
            column,
            ..
        }) => (message, line, column),
        other => panic!("expected Json for {text:?}, got {other:?}"),
    }
}

#[test]
fn json_syntax_and_type_errors_with_line_and_column() {
    // A syntax error on line 3.
    let (_, line, column) = json_err("{\n  \"C\": [[1, 2]],\n  \"d\": [1,, 2]\n}");
    assert_eq!(line, 3);
    assert!((10..=12).contains(&column), "column {column}");
    // A non-number in C (line 2).
    let (message, line, _) = json_err("{\"d\": [1],\n \"C\": [[1, \"x\"]]}");
    assert!(message.contains("invalid type"), "{message}");
    assert_eq!(line, 2);
    // A missing key "C".
    let (message, _, _) = json_err("{\"d\": [1]}");
    assert!(message.contains("missing field `C`"), "{message}");
    let e = Problem::from_json_str("{\"d\": [1]}").unwrap_err();
    assert!(
        e.to_string()
            .starts_with("malformed problem file: missing field `C`"),
        "{e}"
    );
}

fn file_shape(text: &str) -> (&'static str, String) {
    match Problem::from_json_str(text) {
        Err(Error::FileShape { key, message, .. }) => (key, message),
        other => panic!("expected FileShape for {text:?}, got {other:?}"),
    }
}

#[test]
fn file_shape_names_the_key() {
    assert_eq!(
        file_shape(r#"{"C": [[1, 2], [3]], "d": [1, 2]}"#),
        ("C", "row 1 has 1 entries, expected 2".to_string())
    );
    assert_eq!(
        file_shape(r#"{"C": [[1, 2]], "d": [1, 2]}"#),
        ("d", "has 2 entries, but C has 1 rows".to_string())
    );
    assert_eq!(
        file_shape(r#"{"C": [[1, 2]], "d": [1], "A": [[1]], "b": [0]}"#).0,
        "A"
    );
    assert_eq!(
        file_shape(r#"{"C": [[1, 2]], "d": [1], "A": [[1, 1]], "b": []}"#).0,
        "b"
    );
    assert_eq!(
        file_shape(r#"{"C": [[1, 2]], "d": [1], "E": [[1, 1, 1]], "f": [0]}"#).0,
        "E"
    );
    assert_eq!(
        file_shape(r#"{"C": [[1, 2]], "d": [1], "E": [[1, 1]], "f": [0, 1]}"#).0,
        "f"
    );
    assert_eq!(
        file_shape(r#"{"C": [[1, 2]], "d": [1], "lower": [0]}"#).0,
        "lower"
    );
    assert_eq!(
        file_shape(r#"{"C": [[1, 2]], "d": [1], "upper": [0, null, 1]}"#).0,
        "upper"
    );
    // The message names the file when read from one.
    let path = std::env::temp_dir().join(format!("nmr-ragged-{}.json", std::process::id()));
    std::fs::write(&path, r#"{"C": [[1, 2], [3]], "d": [1, 2]}"#).unwrap();
    let e = Problem::from_json_file(&path).unwrap_err();
    std::fs::remove_file(&path).ok();
    let msg = e.to_string();
    assert!(
        msg.contains(&path.display().to_string()) && msg.contains("key \"C\""),
        "{msg}"
    );
}

#[test]
fn a_valid_file_with_null_bounds() {
    let p = Problem::from_json_str(
        r#"{"name": "t", "C": [[1, 0], [0, 1]], "d": [1, 2], "lower": [null, 0], "upper": [1, null]}"#,
    )
    .unwrap();
    assert_eq!(p.name.as_deref(), Some("t"));
    assert_eq!((p.lower[0], p.lower[1]), (f64::NEG_INFINITY, 0.0));
    assert_eq!((p.upper[0], p.upper[1]), (1.0, f64::INFINITY));
    let s = solve(&p).unwrap();
    assert!((s.x[0] - 1.0).abs() < 1e-7 && (s.x[1] - 2.0).abs() < 1e-7);
}

/// The active-set backend detects non-finite data from its own factors and residuals rather than scanning
/// every entry first: every entry of every part, NaN or infinite, must still be reported exactly, cold and
/// after a warm start that re-adds active rows, through both of its QR methods.
#[test]
fn active_set_reports_every_non_finite_entry_exactly() {
    use nmr_control_optimizer::BackendKind;
    let n = 8;
    // A structured C (two task rows over a damping diagonal: the rotation QR) and a dense one (Householder).
    let mut structured = Mat::zeros(2 + n, n);
    let mut dense = Mat::zeros(n + 2, n);
    for j in 0..n {
        structured[(0, j)] = 1.0 + j as f64;
        structured[(1, j)] = (j as f64).cos();
        structured[(2 + j, j)] = 0.1;
        for i in 0..n + 2 {
            dense[(i, j)] = ((i * n + j) as f64 * 0.7).sin() + if i == j { 2.0 } else { 0.0 };
        }
    }
    let settings = Settings {
        backend: BackendKind::ActiveSet,
        ..Settings::default()
    };
    for c in [structured, dense] {
        let m = c.nrows();
        let d = Col::from_fn(m, |i| 1.0 + i as f64);
        // Rows that are active at the optimum (x_j <= 0.01 pushes against the pull of d).
        let a = Mat::from_fn(3, n, |i, j| {
            if j == i {
                -1.0
            } else if j == i + 3 {
                0.5
            } else {
                0.0
            }
        });
        let b = Col::from_fn(3, |_| -0.01);
        let e = Mat::from_fn(1, n, |_, j| if j == n - 1 { 1.0 } else { 0.0 });
        let f = Col::from_fn(1, |_| 0.2);
        let clean = Problem::new(c, d)
            .with_inequalities(a, b)
            .with_equalities(e, f);
        let mut solver = Solver::new(settings.clone()).unwrap();
        let mut sol = Solution::default();
        solver.solve(clean.as_ref(), &mut sol).unwrap();
        assert!(!sol.active_set.is_empty());
        let parts: [(Part, usize, usize); 6] = [
            (Part::ObjectiveMatrix, clean.c.nrows(), n),
            (Part::ObjectiveVector, clean.c.nrows(), 1),
            (Part::InequalityMatrix, 3, n),
            (Part::InequalityVector, 3, 1),
            (Part::EqualityMatrix, 1, n),
            (Part::EqualityVector, 1, 1),
        ];
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for (part, rows, cols) in parts {
                for i in 0..rows {
                    for j in 0..cols {
                        let mut p = clean.clone();
                        match part {
                            Part::ObjectiveMatrix => p.c[(i, j)] = bad,
                            Part::ObjectiveVector => p.d[i] = bad,
                            Part::InequalityMatrix => p.a[(i, j)] = bad,
                            Part::InequalityVector => p.b[i] = bad,
                            Part::EqualityMatrix => p.e[(i, j)] = bad,
                            _ => p.f[i] = bad,
                        }
                        for warm in [false, true] {
                            if warm {
                                solver.solve(clean.as_ref(), &mut sol).unwrap();
                            } else {
                                solver.forget_warm_start();
                            }
                            match solver.solve(p.as_ref(), &mut sol) {
                                Err(Error::NonFinite {
                                    part: got,
                                    row,
                                    col,
                                    value,
                                }) => {
                                    assert_eq!((got, row, col), (part, i, j), "{bad} warm={warm}");
                                    assert_eq!(value.is_nan(), bad.is_nan());
                                }
                                other => {
                                    panic!("{part:?} ({i}, {j}) {bad} warm={warm}: got {other:?}")
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}
