//! An `Optimal` answer holds every row to the feasibility tolerance also when C is ill-conditioned: the
//! face solve's rounding grows with cond(C), and the active rows (equalities among them) must be refined
//! until they hold, not left at cond(C) eps. Checked on generated problems with cond(C) from 1e6 to 1e10,
//! equalities and inequalities active at the optimum, warm and cold, against the KKT conditions and
//! Clarabel's objective.

mod common;

use common::{Rng, kkt, native, native_against_clarabel, rows_through};
use faer::{Col, Mat};
use nmr_control_optimizer::{Problem, Solution, Solver, Status};

/// Q from the QR (Gram-Schmidt) of a random n x n matrix: a random orthogonal matrix.
fn orthogonal(r: &mut Rng, n: usize) -> Mat<f64> {
    let mut q = r.mat(n, n, -1.0, 1.0);
    for j in 0..n {
        for _ in 0..2 {
            for k in 0..j {
                let d: f64 = (0..n).map(|i| q[(i, j)] * q[(i, k)]).sum();
                for i in 0..n {
                    q[(i, j)] -= d * q[(i, k)];
                }
            }
        }
        let nrm = (0..n).map(|i| q[(i, j)].powi(2)).sum::<f64>().sqrt();
        for i in 0..n {
            q[(i, j)] /= nrm;
        }
    }
    q
}

/// min ||C z - d||^2 with C = U diag(s) V^T (s from 1 down to 1 / cond, geometrically), an unconstrained
/// optimum far outside the rows, 2n inequality rows and `me` equalities through a point z0 (every third
/// inequality active there).
fn ill_conditioned(seed: u64, n: usize, me: usize, cond: f64) -> Problem {
    let mut r = Rng(seed);
    let (u, v) = (orthogonal(&mut r, n), orthogonal(&mut r, n));
    let s: Vec<f64> = (0..n)
        .map(|k| cond.powf(-(k as f64) / (n - 1) as f64))
        .collect();
    let c = Mat::from_fn(n, n, |i, j| {
        (0..n).map(|k| u[(i, k)] * s[k] * v[(j, k)]).sum()
    });
    let d = r.col(n, -1.0, 1.0);
    let z0 = r.col(n, -1.0, 1.0);
    let (a, b, e, f) = rows_through(&mut r, &z0, 2 * n, me, 0.1);
    Problem::new(c, d)
        .with_inequalities(a, b)
        .with_equalities(e, f)
}

/// The largest violation of a row of A z >= b or E z = f at z, each relative to ||row||_2 + |rhs| (the
/// solver's own violation test).
fn worst_row(p: &Problem, z: &Col<f64>) -> f64 {
    let n = p.num_columns();
    let rel = |m: &Mat<f64>, rhs: &Col<f64>, i: usize| {
        let dot: f64 = (0..n).map(|j| m[(i, j)] * z[j]).sum();
        let nrm = (0..n).map(|j| m[(i, j)].powi(2)).sum::<f64>().sqrt();
        (rhs[i] - dot, nrm + rhs[i].abs())
    };
    let mut worst: f64 = 0.0;
    for i in 0..p.a.nrows() {
        let (r, s) = rel(&p.a, &p.b, i);
        worst = worst.max(r / s);
    }
    for i in 0..p.e.nrows() {
        let (r, s) = rel(&p.e, &p.f, i);
        worst = worst.max(r.abs() / s);
    }
    worst
}

const CASES: &[(usize, usize, f64)] = &[
    (7, 2, 1e6),
    (7, 2, 1e8),
    (7, 3, 1e10),
    (13, 3, 1e8),
    (13, 4, 1e10),
    (20, 5, 1e9),
];

#[test]
fn optimal_answers_hold_every_row_at_high_condition_numbers() {
    let tol = native().feasibility_tolerance;
    let mut failures = vec![];
    for &(n, me, cond) in CASES {
        for seed in 0..8 {
            let p = ill_conditioned(1000 * n as u64 + seed, n, me, cond);
            let s = p.solve_with(&native()).unwrap();
            assert_eq!(s.status, Status::Optimal, "n {n} cond {cond:e} seed {seed}");
            let w = worst_row(&p, &s.x);
            if w > tol {
                failures.push(format!(
                    "n {n} cond {cond:e} seed {seed}: row violated by {w:e}"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The refinement keeps the answer optimal: the KKT conditions with the refined multipliers, and the
/// objective Clarabel finds.
#[test]
fn refined_answers_keep_the_kkt_conditions_and_the_objective() {
    for &(n, me, cond) in CASES.iter().filter(|c| c.2 <= 1e8) {
        for seed in 0..4 {
            let p = ill_conditioned(1000 * n as u64 + seed, n, me, cond);
            if let Err(m) = native_against_clarabel(&p, 1e-8) {
                panic!("n {n} cond {cond:e} seed {seed}: {m}");
            }
        }
    }
}

/// One solver over the whole sequence, warm: the same rows hold, the KKT conditions (to cond(C) 1e8), and the
/// warm answer is the cold one to 1000 cond(C) eps.
#[test]
fn warm_solves_hold_every_row_too() {
    let tol = native().feasibility_tolerance;
    let mut solver = Solver::new(native()).unwrap();
    let mut sol = Solution::default();
    for &(n, me, cond) in CASES {
        for seed in 0..8 {
            let p = ill_conditioned(1000 * n as u64 + seed, n, me, cond);
            // Twice: the second solve starts from the first one's active set.
            for _ in 0..2 {
                solver.solve(p.as_ref(), &mut sol).unwrap();
                assert_eq!(sol.status, Status::Optimal);
                let w = worst_row(&p, &sol.x);
                assert!(w <= tol, "n {n} cond {cond:e} seed {seed}: warm, {w:e}");
            }
            let cold = p.solve_with(&native()).unwrap();
            if cond <= 1e8 {
                kkt(&p, &sol, 1e-8).unwrap_or_else(|m| panic!("n {n} seed {seed}: {m}"));
            }
            let dx = (0..n)
                .map(|j| (sol.x[j] - cold.x[j]).abs())
                .fold(0.0, f64::max);
            let xn = (0..n).map(|j| cold.x[j].abs()).fold(1.0, f64::max);
            assert!(
                dx <= 1e3 * cond * f64::EPSILON * xn,
                "n {n} cond {cond:e} seed {seed}: warm and cold differ by {dx:e}"
            );
        }
    }
}
