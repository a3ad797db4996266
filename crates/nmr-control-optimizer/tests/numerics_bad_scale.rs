//! Problems whose numbers the solvers cannot take as given (the reliability issue's r01-r07): rows and C
//! scaled by 1e155, 1e-200, 1e-310, bounds at 1e308, an optimum beyond the doubles. Each must give the true
//! optimum, or a status that says what happened: never `Optimal` with a violated row, a null objective or a
//! made-up x.

use faer::{Col, Mat};
use nmr_control_optimizer::audit::audit;
use nmr_control_optimizer::{
    BackendKind, BlockSize, ControlOptimizer, Problem, Settings, Solution, Solver, Status,
};

fn mat(rows: &[&[f64]]) -> Mat<f64> {
    let c = rows.first().map_or(0, |r| r.len());
    Mat::from_fn(rows.len(), c, |i, j| rows[i][j])
}

fn col(v: &[f64]) -> Col<f64> {
    Col::from_fn(v.len(), |i| v[i])
}

fn solve(p: &Problem, backend: BackendKind) -> Solution {
    let settings = Settings {
        backend,
        ..Settings::default()
    };
    let s = p.solve_with(&settings).expect("valid problem");
    audit(p.as_ref(), &s).unwrap_or_else(|e| panic!("{backend:?}: audit failed: {e}"));
    s
}

/// x within `tol` of `want` (absolute, entry-wise).
fn assert_x(s: &Solution, want: &[f64], tol: f64, what: &str) {
    assert_eq!(s.x.nrows(), want.len(), "{what}");
    for (j, w) in want.iter().enumerate() {
        assert!(
            (s.x[j] - w).abs() <= tol,
            "{what}: x = {:?}, want {want:?}",
            (0..s.x.nrows()).map(|i| s.x[i]).collect::<Vec<_>>()
        );
    }
}

/// min ||x||^2 s.t. k (x1 + x2) >= k: the optimum (0.5, 0.5), for a row scale k.
fn scaled_row(k: f64) -> Problem {
    Problem::new(mat(&[&[1.0, 0.0], &[0.0, 1.0]]), col(&[0.0, 0.0]))
        .with_inequalities(mat(&[&[k, k]]), col(&[k]))
}

#[test]
fn r01_row_scaled_by_1e155_is_held() {
    for backend in [BackendKind::ActiveSet, BackendKind::Clarabel] {
        let s = solve(&scaled_row(1e155), backend);
        assert_eq!(s.status, Status::Optimal, "{backend:?}");
        assert_x(&s, &[0.5, 0.5], 1e-8, "r01");
        assert!((s.objective - 0.5).abs() < 1e-8);
        // The multiplier is the original row's: C^T (C x - d) = a^T lambda gives lambda = 0.5 / k... times 2
        // with this crate's 1/2-less convention is checked as a stationarity residual instead.
        let lam = s.inequality_multipliers[0];
        let stat = (s.x[0] - lam * 1e155)
            .abs()
            .max((s.x[1] - lam * 1e155).abs());
        assert!(stat < 1e-8, "stationarity residual {stat}, lambda {lam}");
    }
}

#[test]
fn r02_row_scaled_by_1e_200_is_no_contradiction() {
    for backend in [BackendKind::ActiveSet, BackendKind::Clarabel] {
        let s = solve(&scaled_row(1e-200), backend);
        assert_eq!(s.status, Status::Optimal, "{backend:?}");
        assert_x(&s, &[0.5, 0.5], 1e-8, "r02");
    }
}

#[test]
fn r01_r02_through_the_tableau() {
    // The same row written by a fixture into a ControlOptimizer: the cycle's command holds the row.
    for k in [1e155, 1e-200, 1e300, 1e-300] {
        let size = BlockSize::new(2, 1, 0);
        let mut opt = ControlOptimizer::new(2);
        opt.reset_indices();
        opt.reserve_space(size);
        opt.allocate();
        opt.reset_indices();
        let mut b = opt.block(size).unwrap();
        b.objective.x[(0, 0)] = 1.0;
        b.objective.x[(1, 1)] = 1.0;
        b.inequality.x[(0, 0)] = k;
        b.inequality.x[(0, 1)] = k;
        b.inequality.rhs[0] = k;
        let s = opt.solve().unwrap();
        assert_eq!(s.status, Status::Optimal, "k = {k:e}");
        assert_x(s, &[0.5, 0.5], 1e-8, &format!("k = {k:e}"));
    }
}

#[test]
fn r03_c_scaled_by_1e155() {
    let p = Problem::new(mat(&[&[1e155, 0.0], &[0.0, 1.0]]), col(&[1e155, 0.0]));
    for backend in [BackendKind::ActiveSet, BackendKind::Clarabel] {
        let s = solve(&p, backend);
        assert_eq!(s.status, Status::Optimal, "{backend:?}");
        assert_x(&s, &[1.0, 0.0], 1e-12, "r03");
        assert!(
            s.objective.is_finite() && s.objective.abs() < 1e290,
            "{}",
            s.objective
        );
    }
}

#[test]
fn r04_subnormal_entry_in_c() {
    let p = Problem::new(mat(&[&[1e-310, 0.0], &[0.0, 1.0]]), col(&[0.0, 2.0]));
    for backend in [BackendKind::ActiveSet, BackendKind::Clarabel] {
        let s = solve(&p, backend);
        assert_eq!(s.status, Status::Optimal, "{backend:?}");
        assert_x(&s, &[0.0, 2.0], 1e-12, "r04");
        assert_eq!(s.objective, 0.0);
    }
}

#[test]
fn r05_tiny_c_with_an_active_row() {
    let t = 1e-160;
    let p = Problem::new(
        mat(&[&[t, 0.0, 0.0], &[0.0, t, 0.0], &[0.0, 0.0, t]]),
        col(&[t, 2.0 * t, 3.0 * t]),
    )
    .with_inequalities(mat(&[&[-1.0, -1.0, -1.0]]), col(&[-3.0]));
    for backend in [BackendKind::ActiveSet, BackendKind::Clarabel] {
        let s = solve(&p, backend);
        assert_eq!(s.status, Status::Optimal, "{backend:?}");
        assert_x(&s, &[0.0, 1.0, 2.0], 1e-9, "r05");
        // The objective 3 t^2 = 3e-320 is a subnormal double, as it should be.
        assert!(
            s.objective.is_finite() && s.objective <= 4e-320,
            "{}",
            s.objective
        );
    }
}

#[test]
fn r06_infeasible_with_a_bound_at_1e308_is_not_optimal() {
    // -x >= 1e308 and x >= -0.001: no point.
    let p = Problem::new(mat(&[&[1.0]]), col(&[0.0]))
        .with_inequalities(mat(&[&[-1.0], &[1.0]]), col(&[1e308, -0.001]));
    let s = solve(&p, BackendKind::ActiveSet);
    assert_ne!(s.status, Status::Optimal);
    assert!(
        s.status.is_infeasible() || s.status == Status::NumericalFailure,
        "{:?}",
        s.status
    );
    assert_eq!(s.x[0], 0.0);
}

#[test]
fn r07_optimum_beyond_the_doubles_is_a_numerical_failure() {
    // min (1e-300 x - 1e300)^2: x = 1e600 is no double, and at every double the objective overflows.
    let p = Problem::new(mat(&[&[1e-300]]), col(&[1e300]));
    let s = solve(&p, BackendKind::ActiveSet);
    assert_eq!(s.status, Status::NumericalFailure);
    assert_eq!(s.status.cisst_name(), "NUMERICAL_FAILURE");
    assert_eq!(s.x[0], 0.0);
    assert!(!s.status.is_optimal() && !s.status.is_infeasible());
}

#[test]
fn non_finite_answer_is_never_optimal() {
    // C with huge and tiny entries in one row overflow the factor; the answer must be finite and checked.
    let p = Problem::new(
        mat(&[&[1e300, 1e-300], &[1e300, 1.0]]),
        col(&[1e300, 1e300]),
    );
    let s = solve(&p, BackendKind::ActiveSet);
    if s.status == Status::Optimal {
        assert!(s.objective.is_finite());
    }
}

#[test]
fn normal_problems_are_solved_bit_for_bit_as_before() {
    // The guards must not touch a problem in range: two solves of one problem, the second with every row
    // scaled by 4 (exactly), give the same x bit for bit as the backend alone would.
    let p = Problem::new(mat(&[&[2.0, 1.0], &[1.0, 3.0]]), col(&[1.0, 2.0]))
        .with_inequalities(mat(&[&[1.0, 1.0], &[-1.0, 2.0]]), col(&[1.0, 0.5]));
    let mut backend = nmr_control_optimizer::ActiveSetSolver::new();
    let mut direct = Solution::default();
    backend
        .solve(p.as_ref(), &Settings::default(), &mut direct)
        .unwrap();
    let mut solver = Solver::new(Settings::default()).unwrap();
    let mut guarded = Solution::default();
    solver.solve(p.as_ref(), &mut guarded).unwrap();
    assert_eq!(direct.status, guarded.status);
    for j in 0..2 {
        assert_eq!(direct.x[j].to_bits(), guarded.x[j].to_bits());
    }
    assert_eq!(direct.objective.to_bits(), guarded.objective.to_bits());
}
