//! Large dense problems (n = 16..40, about two rows of A per variable, a third to a half of them violated at
//! the unconstrained optimum): the native solver runs these iterations in the transformed coordinates
//! y = R_e (x - x_unc). Its answers must satisfy the KKT conditions, agree with Clarabel, and agree with the
//! same problem solved in the original coordinates (forced by a finite bound that never binds: bounds keep
//! the iterations in x).

mod common;

use common::{Rng, clarabel, mul, native, native_against_clarabel, rows_through};
use faer::{Col, Mat};
use nmr_control_optimizer::{Problem, Settings, Solution, Solver, Status};
use proptest::prelude::*;

/// A random dense problem with z0 feasible (a third of the rows active there) and the objective's
/// unconstrained optimum pulled away from z0, so that many rows are violated at it. C has full column rank
/// or (one case in three) fewer rows than columns; up to three equalities.
fn dense(seed: u64) -> Problem {
    let mut r = Rng(seed);
    let n = 16 + (r.next_u64() % 25) as usize;
    let mc = if r.next_u64().is_multiple_of(3) {
        n / 2 + (r.next_u64() % (n as u64 / 2)) as usize
    } else {
        n + (r.next_u64() % 4) as usize
    };
    let ma = 2 * n;
    let me = (r.next_u64() % 4) as usize;
    let z0 = r.col(n, -1.0, 1.0);
    let w = r.col(n, -3.0, 3.0);
    let c = r.mat(mc, n, -1.0, 1.0);
    let d = mul(&c, &Col::from_fn(n, |j| z0[j] + w[j]));
    let (a, b, e, f) = rows_through(&mut r, &z0, ma, me, 0.3);
    Problem::new(c, d)
        .with_inequalities(a, b)
        .with_equalities(e, f)
}

/// p with a lower bound of -1e300 on its first variable: never binding, but a bound keeps the iterations in
/// the original coordinates.
fn in_original_coordinates(p: &Problem) -> Problem {
    let n = p.num_columns();
    let lower = Col::from_fn(n, |j| if j == 0 { -1e300 } else { f64::NEG_INFINITY });
    p.clone().with_bounds(lower, Col::full(n, f64::INFINITY))
}

/// p with two contradictory rows a x >= 1 and -a x >= 0 appended.
fn contradictory(seed: u64) -> Problem {
    let p = dense(seed);
    let mut r = Rng(seed ^ 0x5A5A);
    let (n, ma) = (p.num_columns(), p.a.nrows());
    let av = r.col(n, -1.0, 1.0);
    let a = Mat::from_fn(ma + 2, n, |i, j| match i {
        _ if i < ma => p.a[(i, j)],
        _ if i == ma => av[j],
        _ => -av[j],
    });
    let b = Col::from_fn(ma + 2, |i| match i {
        _ if i < ma => p.b[i],
        _ if i == ma => 1.0,
        _ => 0.0,
    });
    p.with_inequalities(a, b)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / (1.0 + a.abs().max(b.abs()))
}

fn max_dx(a: &Solution, b: &Solution) -> f64 {
    (0..a.x.nrows())
        .map(|j| (a.x[j] - b.x[j]).abs())
        .fold(0.0, f64::max)
}

/// A rank-deficient C makes R_e conditioned 1e5 and worse, and the face's x, computed from the
/// unconstrained optimum, carried errors of that order: this problem's active rows were met only to 1.8e-8
/// of their norm before the refinement on the face (`refine_on_the_face`). Now the active rows of every
/// rank-deficient problem of the generator are met to rounding (2 000 cases: 1.3e-15 at most).
#[test]
fn rank_deficient_faces_are_met_to_rounding() {
    let mut seeds = vec![2826044933830666743u64, 2440873275565192184];
    let mut r = Rng(0xface);
    while seeds.len() < 40 {
        let seed = r.next_u64();
        if dense(seed).c.nrows() < dense(seed).num_columns() {
            seeds.push(seed);
        }
    }
    for seed in seeds {
        let p = dense(seed);
        let s = p.solve_with(&native()).unwrap();
        assert_eq!(s.status, Status::Optimal, "seed {seed}");
        let v = p.as_ref().max_violation(s.x.as_ref());
        assert!(v < 1e-13, "seed {seed}: violation {v:e}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 48,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x1a26_e0de_2026_1215),
        ..ProptestConfig::default()
    })]

    #[test]
    fn native_satisfies_kkt_and_matches_clarabel(seed in any::<u64>()) {
        let p = dense(seed);
        let (s, c) = native_against_clarabel(&p, 1e-8).map_err(TestCaseError::fail)?;
        prop_assume!(c.status == Status::Optimal);
        if p.c.nrows() >= p.num_columns() {
            // Full rank: one optimum.
            prop_assert!(max_dx(&s, &c) < 1e-4, "x differs from clarabel's by {}", max_dx(&s, &c));
        } else {
            // Rank-deficient: the minimum-norm optimum.
            prop_assert!(s.x.norm_l2() <= c.x.norm_l2() + 1e-6, "||x|| {} > clarabel {}",
                s.x.norm_l2(), c.x.norm_l2());
        }
    }

    #[test]
    fn transformed_and_original_coordinates_agree(seed in any::<u64>()) {
        let p = dense(seed);
        let y = p.solve_with(&native()).unwrap();
        let x = in_original_coordinates(&p).solve_with(&native()).unwrap();
        prop_assert_eq!(y.status, x.status);
        // (Rank-deficient C: R_e is conditioned 1e5 and worse; 2 000 cases agreed to 5.5e-12.)
        let (tol_obj, tol) = if p.c.nrows() >= p.num_columns() { (1e-12, 1e-10) } else { (1e-10, 1e-9) };
        prop_assert!(rel(y.objective, x.objective) < tol_obj, "{} vs {}", y.objective, x.objective);
        prop_assert!(max_dx(&y, &x) < tol, "x differs by {} (C {} x {})", max_dx(&y, &x), p.c.nrows(), p.num_columns());
        prop_assert_eq!(&y.active_set, &x.active_set);
    }

    #[test]
    fn contradictory_rows_are_certified(seed in any::<u64>()) {
        let p = contradictory(seed);
        let s = p.solve_with(&native()).unwrap();
        prop_assert!(s.status.is_infeasible(), "status {:?}", s.status);
        prop_assert!(s.x.iter().all(|v| *v == 0.0));
        // The named rows admit no point on their own.
        let named: Vec<usize> = s
            .conflicting
            .iter()
            .filter_map(|c| match c {
                nmr_control_optimizer::Constraint::Inequality(i) => Some(*i),
                _ => None,
            })
            .collect();
        prop_assert!(!named.is_empty());
        let n = p.num_columns();
        let sub = Problem::new(Mat::zeros(0, n), Col::zeros(0))
            .with_inequalities(
                Mat::from_fn(named.len(), n, |i, j| p.a[(named[i], j)]),
                Col::from_fn(named.len(), |i| p.b[named[i]]),
            )
            .with_equalities(p.e.clone(), p.f.clone());
        let check = sub.solve_with(&clarabel()).unwrap();
        prop_assert!(check.status.is_infeasible(), "rows {:?} are feasible on their own", named);
    }

    #[test]
    fn warm_and_cold_starts_agree(seed in any::<u64>()) {
        let p = dense(seed);
        let mut r = Rng(seed.rotate_left(29));
        let mut q = p.clone();
        for i in 0..q.a.nrows() {
            for j in 0..q.a.ncols() {
                q.a[(i, j)] += r.uniform(-1e-2, 1e-2);
            }
        }
        let mut warm = Solver::new(native()).unwrap();
        let mut s = Solution::default();
        warm.solve(p.as_ref(), &mut s).unwrap();
        warm.solve(q.as_ref(), &mut s).unwrap();
        let cold = q
            .solve_with(&Settings { warm_start: false, ..native() })
            .unwrap();
        prop_assert_eq!(s.status, cold.status);
        prop_assert!(rel(s.objective, cold.objective) < 1e-9);
        prop_assert!(max_dx(&s, &cold) < 1e-7, "warm and cold x differ by {}", max_dx(&s, &cold));
    }
}
