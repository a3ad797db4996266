//! The solver as a whole: the choice of coordinates.

use super::*;
use crate::Problem;
use crate::dense::simd::tests::data;
use faer::{Col, Mat};

/// A dense n-variable problem with 2n rows, c_rows rows of C, the objective's unconstrained optimum
/// violating about half of them.
fn dense(n: usize, c_rows: usize, seed: u64) -> Problem {
    let c = data(c_rows * n, seed);
    let a = data(2 * n * n, seed + 1);
    let w = data(n, seed + 2);
    let c = Mat::from_fn(c_rows, n, |i, j| c[j * c_rows + i]);
    let a = Mat::from_fn(2 * n, n, |i, j| a[j * 2 * n + i]);
    // d = C w: the unconstrained optimum is w (full rank); b = A w + |row| puts each row with a . w
    // near zero or positive on the wrong side of it.
    let d = Col::from_fn(c_rows, |i| (0..n).map(|j| c[(i, j)] * 30.0 * w[j]).sum());
    let b = Col::from_fn(2 * n, |i| {
        let aw: f64 = (0..n).map(|j| a[(i, j)] * 30.0 * w[j]).sum();
        if i % 2 == 0 { aw + 1.0 } else { aw - 1.0 }
    });
    Problem::new(c, d).with_inequalities(a, b)
}

fn solve(p: &Problem) -> (ActiveSetSolver, Solution) {
    let mut s = ActiveSetSolver::new();
    let mut out = Solution::default();
    s.solve(p.as_ref(), &Settings::default(), &mut out).unwrap();
    (s, out)
}

/// The iterations move to y = R_e (x - x_unc) on a large dense problem with many violated rows, and not
/// on a small one, one with bounds, or one started close to its optimum (few violated rows); both
/// coordinates give the same answer.
#[test]
fn transformed_coordinates_are_taken_when_they_pay() {
    for (n, c_rows) in [(24, 30), (40, 40), (40, 25)] {
        let p = dense(n, c_rows, n as u64);
        let (s, y) = solve(&p);
        assert!(
            s.transformed.images_ready,
            "n={n}: the images M were not formed"
        );
        assert_eq!(s.transformed.coords, Coords::X, "n={n}: left in y");
        assert_eq!(y.status, Status::Optimal);
        assert!(y.iterations > n / 2, "n={n}: {} iterations", y.iterations);
        let lower = Col::from_fn(n, |j| if j == 1 { -1e300 } else { f64::NEG_INFINITY });
        let bounded = p.clone().with_bounds(lower, Col::full(n, f64::INFINITY));
        let (s, x) = solve(&bounded);
        assert!(
            !s.transformed.images_ready,
            "n={n}: bounds keep the iterations in x"
        );
        assert_eq!(x.status, Status::Optimal);
        let dx = (0..n).map(|j| (x.x[j] - y.x[j]).abs()).fold(0.0, f64::max);
        let tol = if c_rows >= n { 1e-11 } else { 1e-7 };
        assert!(dx < tol * (1.0 + y.x.norm_l2()), "n={n}: x differs by {dx}");
        assert_eq!(x.active_set, y.active_set, "n={n}");
        // Re-solving from the previous active set leaves few rows violated: the images would not pay.
        let mut s = ActiveSetSolver::new();
        let mut out = Solution::default();
        s.solve(p.as_ref(), &Settings::default(), &mut out).unwrap();
        s.solve(p.as_ref(), &Settings::default(), &mut out).unwrap();
        assert!(
            !s.transformed.images_ready,
            "n={n}: a warm re-solve formed M"
        );
    }
    let p = dense(12, 12, 3);
    let (s, out) = solve(&p);
    assert!(
        !s.transformed.images_ready && out.iterations > 3,
        "n=12 is below Y_MIN_N"
    );
}

/// The tests run with debug assertions, so every add and drop of every solve they make checks the active
/// factor's invariants (`invariants`).
#[test]
#[allow(clippy::assertions_on_constants)] // (The constant is the build's profile, which is what is tested.)
fn the_tests_check_the_factor_invariants() {
    assert!(
        cfg!(debug_assertions),
        "the test profile must keep debug assertions on"
    );
}

/// The invariant check accepts the solver's own factor and catches a basis column that is no longer unit.
#[cfg(debug_assertions)]
#[test]
#[should_panic(expected = "Q^T Q - I")]
fn the_invariant_check_catches_a_basis_that_is_not_orthonormal() {
    let (mut s, out) = solve(&dense(12, 12, 3));
    assert!(!out.active_set.is_empty());
    s.check_factor();
    let n = s.n;
    for v in &mut s.qm[..n] {
        *v *= 1.001;
    }
    s.check_factor();
}

/// ... and a triangle R_act that no longer reproduces the images of the active normals.
#[cfg(debug_assertions)]
#[test]
#[should_panic(expected = "Q R_act")]
fn the_invariant_check_catches_a_wrong_triangle() {
    let (mut s, out) = solve(&dense(12, 12, 3));
    assert!(out.active_set.len() >= 2);
    s.check_factor();
    s.ra[s.n] += 1e-3 * s.ra[s.n + 1].abs().max(1.0);
    s.check_factor();
}
