//! What a user reads when a problem file is wrong (the reliability issue, 2.12) and the size limits (2.6):
//! the key of a type error, the position once, a byte-order mark, bounds in short form, a top-level array,
//! files that claim gigabytes.

use nmr_control_optimizer::{
    BlockSize, ControlOptimizer, Error, MAX_ROWS, MAX_VARIABLES, Problem, Settings, Solution,
    Solver,
};

#[test]
fn a_type_error_names_its_key_and_gives_the_position_once() {
    let e = Problem::from_json_str("{\"C\": \"abc\", \"d\": []}").unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("key C: "), "{msg}");
    assert!(msg.contains("invalid type: string \"abc\""), "{msg}");
    assert_eq!(msg.matches("line 1").count(), 1, "{msg}");
    assert!(!msg.contains(" at line "), "{msg}");
    // Deep inside a key: the path to the entry.
    let e =
        Problem::from_json_str("{\"C\": [[1, 2]], \"d\": [0], \"lower\": [0, \"x\"]}").unwrap_err();
    match &e {
        Error::Json { key, line, .. } => {
            assert_eq!(key.as_deref(), Some("lower[1]"));
            assert_eq!(*line, 1);
        }
        other => panic!("expected Json, got {other:?}"),
    }
}

#[test]
fn a_byte_order_mark_is_skipped() {
    let p = Problem::from_json_str("\u{feff}{\"C\": [[2]], \"d\": [4]}").unwrap();
    let s = p.solve().unwrap();
    assert!((s.x[0] - 2.0).abs() < 1e-12);
    // From a file too (read_to_string keeps the mark).
    let path = std::env::temp_dir().join(format!("nmr-bom-{}.json", std::process::id()));
    std::fs::write(&path, "\u{feff}{\"C\": [[1]], \"d\": [3]}").unwrap();
    let p = Problem::from_json_file(&path).unwrap();
    std::fs::remove_file(&path).ok();
    assert_eq!(p.d[0], 3.0);
}

#[test]
fn a_top_level_array_is_not_a_problem() {
    // serde would read a struct from a sequence of its fields in order.
    let e = Problem::from_json_str("  [[[1]], [1]]").unwrap_err();
    match &e {
        Error::Json {
            message,
            line,
            column,
            ..
        } => {
            assert!(message.contains("one JSON object"), "{message}");
            assert!(message.contains("found an array"), "{message}");
            assert_eq!((*line, *column), (1, 3));
        }
        other => panic!("expected Json, got {other:?}"),
    }
    assert!(
        Problem::from_json_str("\n 12")
            .unwrap_err()
            .to_string()
            .contains("a number")
    );
}

#[test]
fn bounds_print_in_short_form() {
    let e = Problem::from_json_str(
        "{\"C\": [[1]], \"d\": [0], \"lower\": [1e308], \"upper\": [-1e308]}",
    )
    .unwrap()
    .solve()
    .unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("1e308") && msg.contains("-1e308"), "{msg}");
    assert!(msg.len() < 120, "{msg}");
}

#[test]
fn a_file_claiming_a_huge_size_is_refused_before_allocating() {
    // One row of C with 50 000 zeros: 50 000 variables (a 20 GB factor).
    let row = vec!["0"; 50_000].join(",");
    let e = Problem::from_json_str(&format!("{{\"C\": [[{row}]], \"d\": [0]}}")).unwrap_err();
    assert!(
        matches!(e, Error::TooLarge { what: "variables", requested: 50_000, limit } if limit == MAX_VARIABLES),
        "{e}"
    );
    // C = [] with 150 000 nulls in lower: 150 000 variables.
    let lower = vec!["null"; 150_000].join(",");
    let e = Problem::from_json_str(&format!("{{\"C\": [], \"d\": [], \"lower\": [{lower}]}}"))
        .unwrap_err();
    assert!(
        matches!(
            e,
            Error::TooLarge {
                what: "variables",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("150000"), "{e}");
}

#[test]
fn the_solver_refuses_a_problem_beyond_the_limits() {
    let p = Problem::feasibility(MAX_VARIABLES + 1);
    let mut solver = Solver::new(Settings::default()).unwrap();
    let mut s = Solution::default();
    assert!(matches!(
        solver.solve(p.as_ref(), &mut s),
        Err(Error::TooLarge {
            what: "variables",
            ..
        })
    ));
    // At the limit it is solved.
    let p = Problem::feasibility(64);
    solver.solve(p.as_ref(), &mut s).unwrap();
    assert!(s.status.is_optimal());
}

#[test]
fn a_tableau_asked_for_usize_max_rows_refuses_without_wrapping() {
    let mut opt = ControlOptimizer::new(3);
    opt.reset_indices();
    opt.reserve_space(BlockSize::new(1, 1, 0));
    opt.reserve_space(BlockSize::inequality(usize::MAX));
    opt.reserve_space(BlockSize::new(1, 1, 1).with_slacks(usize::MAX));
    let e = opt.try_allocate().unwrap_err();
    assert!(
        matches!(
            e,
            Error::TooLarge {
                requested: usize::MAX,
                ..
            }
        ),
        "{e}"
    );
    // allocate() keeps its signature: the refusal comes back from block and solve.
    opt.allocate();
    opt.reset_indices();
    assert!(matches!(
        opt.block(BlockSize::new(1, 1, 0)),
        Err(Error::TooLarge { .. })
    ));
    assert!(matches!(opt.solve(), Err(Error::TooLarge { .. })));
    // A block beyond a small tableau whose sum would wrap is a protocol error, not a panic.
    opt.reset_indices();
    opt.reserve_space(BlockSize::new(1, 1, 0));
    opt.try_allocate().unwrap();
    opt.reset_indices();
    opt.block(BlockSize::new(1, 0, 0)).unwrap();
    assert!(matches!(
        opt.block(BlockSize::objective(usize::MAX)),
        Err(Error::Protocol(_))
    ));
    // Rows beyond MAX_ROWS.
    opt.reset_indices();
    opt.reserve_space(BlockSize::inequality(MAX_ROWS + 1));
    assert!(matches!(
        opt.try_allocate(),
        Err(Error::TooLarge { what: "rows", .. })
    ));
    // And it recovers with a normal size.
    opt.reset_indices();
    opt.reserve_space(BlockSize::new(3, 0, 0));
    opt.try_allocate().unwrap();
    opt.reset_indices();
    let mut b = opt.block(BlockSize::new(3, 0, 0)).unwrap();
    for i in 0..3 {
        b.objective.x[(i, i)] = 1.0;
        b.objective.rhs[i] = i as f64;
    }
    let s = opt.solve().unwrap();
    assert!(s.status.is_optimal() && (s.x[2] - 2.0).abs() < 1e-12);
    assert_eq!(opt.objective_rows(), 3);
}

#[test]
fn a_nan_slack_limit_names_the_slack_limits() {
    let size = BlockSize::new(1, 1, 0).with_slacks(1);
    let mut opt = ControlOptimizer::new(2);
    opt.reset_indices();
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    let mut b = opt.block(size).unwrap();
    b.set_slack(0, 1.0, f64::NAN);
    let e = opt.solve().unwrap_err();
    assert!(
        matches!(
            e,
            Error::NonFinite {
                part: nmr_control_optimizer::Part::SlackLimits,
                row: 0,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("slack limits"), "{e}");
    // objective_rows counts the fixtures' rows, not the slack-cost row below them.
    assert_eq!(opt.objective_rows(), 1);
    assert_eq!(opt.objective_matrix().nrows(), 2);
    assert_eq!(opt.num_vars(), 2);
    assert_eq!(opt.num_columns(), 3);
}
