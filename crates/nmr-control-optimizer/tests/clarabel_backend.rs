//! The Clarabel backend on small problems with known answers: statuses, multipliers (sign convention),
//! minimum norm, contradictions and their certificates.

mod common;

use common::{clarabel, col};
use faer::{Mat, mat};
use nmr_control_optimizer::{Constraint, Problem, Settings, Status};

/// Upstream's TestSolve tableau as a problem (slack limit as a bound).
fn upstream_t4() -> Problem {
    Problem::new(
        mat![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0]],
        col(&[1.0, 2.0, 0.0]),
    )
    .with_inequalities(mat![[-1.0, -1.0, 1.0], [0.0, 1.0, 0.0]], col(&[-0.5, 0.0]))
    .with_equalities(mat![[0.0, 1.0, 0.0]], col(&[2.0]))
    .with_bounds(
        col(&[f64::NEG_INFINITY, f64::NEG_INFINITY, 0.0]),
        col(&[f64::INFINITY, f64::INFINITY, 1.0]),
    )
}

#[test]
fn upstream_t4_with_multipliers() {
    let p = upstream_t4();
    let s = p.solve_with(&clarabel()).unwrap();
    assert_eq!(s.status, Status::Optimal);
    let expect = [-1.0, 2.0, 0.5];
    for j in 0..3 {
        assert!((s.x[j] - expect[j]).abs() < 1e-7, "x = {:?}", s.x);
    }
    // Stationarity: C^T (C z - d) = A^T lambda + E^T mu + nu.
    // At the optimum C^T(Cz - d) = (2(-2)/2 .. ) computed directly:
    let g = [s.x[0] - 1.0, s.x[1] - 2.0, 4.0 * s.x[2]];
    // lambda_0 from the x1 component: g0 = -lambda_0.
    assert!((s.inequality_multipliers[0] - 2.0).abs() < 1e-6);
    assert!(s.inequality_multipliers[1].abs() < 1e-9);
    // x2 component: g1 = -lambda_0 + mu.
    assert!((s.equality_multipliers[0] - (g[1] + 2.0)).abs() < 1e-6);
    assert!((g[2] - s.inequality_multipliers[0]).abs() < 1e-6);
    assert!(s.bound_multipliers[2].abs() < 1e-9);
    assert!(s.active_set.contains(&Constraint::Inequality(0)));
    assert!(s.active_set.contains(&Constraint::Equality(0)));
    assert!(!s.active_set.contains(&Constraint::Inequality(1)));
    assert!((s.objective - p.as_ref().objective(s.x.as_ref())).abs() < 1e-12);
}

#[test]
fn bound_multiplier_signs() {
    // min (x0 - 2)^2 + (x1 + 2)^2 with -1 <= x <= 1: x = (1, -1); nu_0 = x0 - 2 = -1 (upper), nu_1 = 1 (lower).
    let p = Problem::new(Mat::identity(2, 2), col(&[2.0, -2.0]))
        .with_bounds(col(&[-1.0, -1.0]), col(&[1.0, 1.0]));
    let s = p.solve_with(&clarabel()).unwrap();
    assert_eq!(s.status, Status::Optimal);
    assert!((s.x[0] - 1.0).abs() < 1e-7 && (s.x[1] + 1.0).abs() < 1e-7);
    assert!((s.bound_multipliers[0] + 1.0).abs() < 1e-6);
    assert!((s.bound_multipliers[1] - 1.0).abs() < 1e-6);
    assert!(s.active_set.contains(&Constraint::Upper(0)));
    assert!(s.active_set.contains(&Constraint::Lower(1)));
}

#[test]
fn minimum_norm_of_rank_deficient_objective() {
    // min (x0 + x1 - 2)^2 + (x2)^2 s.t. x0 >= -5: the optimal set is x0 + x1 = 2, x2 = 0; min norm (1, 1, 0).
    let p = Problem::new(mat![[1.0, 1.0, 0.0], [0.0, 0.0, 1.0]], col(&[2.0, 0.0]))
        .with_inequalities(mat![[1.0, 0.0, 0.0]], col(&[-5.0]));
    let s = p.solve_with(&clarabel()).unwrap();
    assert_eq!(s.status, Status::Optimal);
    for (j, e) in [1.0, 1.0, 0.0].iter().enumerate() {
        assert!((s.x[j] - e).abs() < 1e-7, "x = {:?}", s.x);
    }
}

#[test]
fn constraint_only_gives_minimum_norm_feasible_point() {
    // x0 + x1 >= 2 with no objective: min-norm feasible point (1, 1).
    let p = Problem::feasibility(2).with_inequalities(mat![[1.0, 1.0]], col(&[2.0]));
    let s = p.solve_with(&clarabel()).unwrap();
    assert_eq!(s.status, Status::Optimal);
    assert!((s.x[0] - 1.0).abs() < 1e-7 && (s.x[1] - 1.0).abs() < 1e-7);
    assert_eq!(s.objective, 0.0);
}

#[test]
fn contradictory_inequalities_with_certificate() {
    // x0 >= 1 and -x0 >= 0 hidden with a harmless row x1 >= -3.
    let p = Problem::new(Mat::identity(2, 2), col(&[0.0, 0.0])).with_inequalities(
        mat![[0.0, 1.0], [1.0, 0.0], [-1.0, 0.0]],
        col(&[-3.0, 1.0, 0.0]),
    );
    let s = p.solve_with(&clarabel()).unwrap();
    assert_eq!(s.status, Status::ContradictoryInequalities);
    let mut c = s.conflicting.clone();
    c.sort();
    assert_eq!(
        c,
        vec![Constraint::Inequality(1), Constraint::Inequality(2)]
    );
    assert!(s.x.iter().all(|v| *v == 0.0));
}

#[test]
fn contradictory_equalities_least_squares_compromise() {
    // x0 = 1 and x0 = 3 (inconsistent): least squares x0 = 2, then min (x1 - 5)^2 with x1 <= 4.
    let p = Problem::new(mat![[0.0, 1.0]], col(&[5.0]))
        .with_equalities(mat![[1.0, 0.0], [1.0, 0.0]], col(&[1.0, 3.0]))
        .with_inequalities(mat![[0.0, -1.0]], col(&[-4.0]));
    let s = p.solve_with(&clarabel()).unwrap();
    assert_eq!(s.status, Status::ContradictoryEqualities);
    assert!(
        (s.x[0] - 2.0).abs() < 1e-7 && (s.x[1] - 4.0).abs() < 1e-7,
        "{:?}",
        s.x
    );
    let mut c = s.conflicting.clone();
    c.sort();
    assert_eq!(c, vec![Constraint::Equality(0), Constraint::Equality(1)]);
}

#[test]
fn contradictory_both() {
    let p = Problem::new(mat![[0.0, 1.0]], col(&[5.0]))
        .with_equalities(mat![[1.0, 0.0], [1.0, 0.0]], col(&[1.0, 3.0]))
        .with_inequalities(mat![[0.0, -1.0], [0.0, 1.0]], col(&[-4.0, 4.5]));
    let s = p.solve_with(&clarabel()).unwrap();
    assert_eq!(s.status, Status::ContradictoryBoth);
    assert!(s.conflicting.contains(&Constraint::Inequality(0)));
    assert!(s.conflicting.contains(&Constraint::Inequality(1)));
}

#[test]
fn iteration_limit_never_nan() {
    let p = upstream_t4();
    let s = p
        .solve_with(&Settings {
            max_iterations: 1,
            ..clarabel()
        })
        .unwrap();
    // One interior-point iteration is far from optimal; the polish may still find the optimal face and
    // prove it (a verified KKT point is reported optimal), else the status is the iteration limit.
    assert!(s.x.iter().all(|v| v.is_finite()));
    match s.status {
        Status::Optimal => assert!((s.x[0] + 1.0).abs() < 1e-9 && (s.x[2] - 0.5).abs() < 1e-9),
        Status::IterationLimit => {}
        other => panic!("status {other:?}"),
    }
}

#[test]
fn empty_problem() {
    let p = Problem::feasibility(0);
    let s = p.solve_with(&clarabel()).unwrap();
    assert_eq!(s.status, Status::Optimal);
    assert_eq!(s.x.nrows(), 0);
}

/// No objective, a x >= 0 and -a x >= 1, and one equality row 3.8e-5 rad from a: min ||z||^2 ran off along
/// null(a) without Clarabel's infeasibility test firing (`MaxIterations` at x ~ 3e54, then `NumericalError`
/// without equilibration: `IterationLimit`). The feasibility LP proves it infeasible; the certificate names the
/// two inequality rows.
#[test]
fn nearly_parallel_equality_does_not_hide_a_contradiction() {
    let p = Problem::feasibility(2)
        .with_inequalities(
            mat![
                [0.6394154373022432, -0.5285639321231921],
                [-0.6394154373022432, 0.5285639321231921]
            ],
            col(&[0.0, 1.0]),
        )
        .with_equalities(
            mat![[0.6146941834774675, -0.5080891908845724]],
            col(&[-0.29387093121040786]),
        );
    let s = p.solve_with(&clarabel()).unwrap();
    assert_eq!(s.status, Status::ContradictoryInequalities);
    assert!(s.x.iter().all(|v| v.is_finite()));
    assert!(
        s.conflicting.contains(&Constraint::Inequality(0)),
        "{:?}",
        s.conflicting
    );
    assert!(
        s.conflicting.contains(&Constraint::Inequality(1)),
        "{:?}",
        s.conflicting
    );
}
