//! Property tests on random problems (modest case counts): KKT conditions of the native solver with its own
//! multipliers, agreement with Clarabel, infeasibility certificates, warm against cold starts and the
//! minimum-norm answer of rank-deficient problems.

mod common;

use common::{Rng, clarabel, kkt, native, native_against_clarabel, rows_through};
use faer::{Col, Mat};
use nmr_control_optimizer::{Constraint, Problem, Solution, Solver, Status};
use proptest::prelude::*;

/// A random feasible problem: z0 is feasible by construction (b <= A z0, f = E z0, lower <= z0 <= upper),
/// some rows active at z0.
fn feasible(seed: u64) -> Problem {
    let mut r = Rng(seed);
    let n = 2 + (r.next_u64() % 7) as usize;
    let mc = (r.next_u64() % (n as u64 + 3)) as usize + 1;
    let ma = (r.next_u64() % (2 * n as u64 + 1)) as usize;
    let me = (r.next_u64() % (n as u64 / 2 + 1)) as usize;
    let z0 = r.col(n, -1.0, 1.0);
    let c = r.mat(mc, n, -2.0, 2.0);
    let d = r.col(mc, -3.0, 3.0);
    let (a, b, e, f) = rows_through(&mut r, &z0, ma, me, 0.5);
    let mut lower = Col::full(n, f64::NEG_INFINITY);
    let mut upper = Col::full(n, f64::INFINITY);
    for j in 0..n {
        if r.next_u64().is_multiple_of(3) {
            lower[j] = z0[j] - r.uniform(0.0, 0.5);
            upper[j] = z0[j] + r.uniform(0.0, 0.5);
        }
    }
    Problem::new(c, d)
        .with_inequalities(a, b)
        .with_equalities(e, f)
        .with_bounds(lower, upper)
}

/// A random infeasible problem: a x >= 1 and -a x >= 0 hidden among feasible random rows.
fn infeasible(seed: u64) -> (Problem, usize, usize) {
    let mut p = feasible(seed);
    let mut r = Rng(seed ^ 0xABCD);
    let n = p.num_columns();
    let ma = p.a.nrows();
    let i1 = (r.next_u64() % (ma as u64 + 1)) as usize;
    let i2 = (r.next_u64() % (ma as u64 + 2)) as usize;
    let av = r.col(n, -1.0, 1.0);
    let mut rows: Vec<(Vec<f64>, f64)> = (0..ma)
        .map(|i| ((0..n).map(|j| p.a[(i, j)]).collect(), p.b[i]))
        .collect();
    rows.insert(i1, ((0..n).map(|j| av[j]).collect(), 1.0));
    let i2 = i2.min(rows.len());
    rows.insert(i2, ((0..n).map(|j| -av[j]).collect(), 0.0));
    let i1 = if i2 <= i1 { i1 + 1 } else { i1 };
    p.a = Mat::from_fn(rows.len(), n, |i, j| rows[i].0[j]);
    p.b = Col::from_fn(rows.len(), |i| rows[i].1);
    (p, i1, i2)
}

/// The constraints named in `conflicting` as a feasibility problem of their own.
fn named_rows(p: &Problem, s: &Solution) -> Problem {
    let n = p.num_columns();
    let (mut a, mut b, mut e, mut f) = (vec![], vec![], vec![], vec![]);
    let mut lower = Col::full(n, f64::NEG_INFINITY);
    let mut upper = Col::full(n, f64::INFINITY);
    for c in &s.conflicting {
        match *c {
            Constraint::Inequality(i) => {
                a.push((0..n).map(|j| p.a[(i, j)]).collect::<Vec<_>>());
                b.push(p.b[i]);
            }
            Constraint::Equality(i) => {
                e.push((0..n).map(|j| p.e[(i, j)]).collect::<Vec<_>>());
                f.push(p.f[i]);
            }
            Constraint::Lower(j) => lower[j] = p.lower[j],
            Constraint::Upper(j) => upper[j] = p.upper[j],
        }
    }
    Problem::feasibility(n)
        .with_inequalities(
            Mat::from_fn(a.len(), n, |i, j| a[i][j]),
            Col::from_fn(b.len(), |i| b[i]),
        )
        .with_equalities(
            Mat::from_fn(e.len(), n, |i, j| e[i][j]),
            Col::from_fn(f.len(), |i| f[i]),
        )
        .with_bounds(lower, upper)
}

/// A feasible problem and the same problem with one column duplicated (in C, A and E alike, the copy
/// and the column both unbounded): C loses rank, the optimal value stays.
fn duplicated(seed: u64) -> (Problem, Problem) {
    let mut p0 = feasible(seed);
    let n = p0.num_columns();
    let k = (seed % n as u64) as usize;
    // Column k must be unbounded, or the copy would relax its bounds.
    p0.lower[k] = f64::NEG_INFINITY;
    p0.upper[k] = f64::INFINITY;
    let dup =
        |m: &Mat<f64>| Mat::from_fn(m.nrows(), n + 1, |i, j| m[(i, if j < n { j } else { k })]);
    let mut p = p0.clone();
    p.c = dup(&p0.c);
    p.a = dup(&p0.a);
    p.e = dup(&p0.e);
    p.lower = Col::from_fn(n + 1, |j| {
        if j < n {
            p0.lower[j]
        } else {
            f64::NEG_INFINITY
        }
    });
    p.upper = Col::from_fn(n + 1, |j| if j < n { p0.upper[j] } else { f64::INFINITY });
    (p0, p)
}

/// A solve warm-started from p's answer and a cold solve of a perturbed p agree.
fn warm_cold(seed: u64) -> Result<(), TestCaseError> {
    let p = feasible(seed);
    let mut r = Rng(seed.rotate_left(17));
    let mut q = p.clone();
    for i in 0..q.c.nrows() {
        for j in 0..q.c.ncols() {
            q.c[(i, j)] += r.uniform(-1e-2, 1e-2);
        }
    }
    for i in 0..q.a.nrows() {
        for j in 0..q.a.ncols() {
            q.a[(i, j)] += r.uniform(-1e-2, 1e-2);
        }
        q.b[i] -= 0.05;
    }
    let mut warm = Solver::new(native()).unwrap();
    let mut s = Solution::default();
    warm.solve(p.as_ref(), &mut s).unwrap();
    warm.solve(q.as_ref(), &mut s).unwrap();
    let mut cold_solver = Solver::new(nmr_control_optimizer::Settings {
        warm_start: false,
        ..native()
    })
    .unwrap();
    let mut cold = Solution::default();
    cold_solver.solve(q.as_ref(), &mut cold).unwrap();
    prop_assert_eq!(s.status, cold.status);
    if s.status.is_optimal() {
        prop_assert!(rel(s.objective, cold.objective) < 1e-9);
        let dx = (0..q.num_columns())
            .map(|j| (s.x[j] - cold.x[j]).abs())
            .fold(0.0, f64::max);
        prop_assert!(dx < 1e-7, "warm and cold x differ by {}", dx);
    }
    Ok(())
}

/// An infeasible problem is reported infeasible by the backend, with named rows that admit no point on
/// their own (checked by Clarabel).
fn check_infeasible(
    name: &str,
    settings: nmr_control_optimizer::Settings,
    seed: u64,
) -> Result<(), TestCaseError> {
    let (p, i1, i2) = infeasible(seed);
    let s = p.solve_with(&settings).unwrap();
    prop_assert!(s.status.is_infeasible(), "{}: status {:?}", name, s.status);
    prop_assert!(!s.conflicting.is_empty(), "{}: no certificate", name);
    prop_assert!(s.x.iter().all(|v| v.is_finite()));
    let sub = named_rows(&p, &s);
    let check = sub.solve_with(&clarabel()).unwrap();
    prop_assert!(
        check.status.is_infeasible(),
        "{}: rows {:?} (planted {}, {}) are feasible on their own",
        name,
        s.conflicting,
        i1,
        i2
    );
    Ok(())
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / (1.0 + a.abs().max(b.abs()))
}

// A fixed seed: the same 64 cases on every run, so that CI is reproducible. Explore further with another
// seed and more cases, e.g. by editing `RngSeed::Fixed` and `cases` here (3000 random cases have been run:
// they found the rounding error in a rank-deficient solve's null space that the minimum-norm polish now
// removes, and a duplicated-column problem on which Clarabel, the oracle, stopped at its iteration limit; that
// one and the other Clarabel failures of a sweep of 1.1 million seeds are the regression tests below).
proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_1234_abcd_0001),
        ..ProptestConfig::default()
    })]

    #[test]
    fn clarabel_satisfies_kkt_on_feasible_problems(seed in any::<u64>()) {
        let p = feasible(seed);
        let s = p.solve_with(&clarabel()).unwrap();
        prop_assert_eq!(s.status, Status::Optimal);
        if let Err(m) = kkt(&p, &s, 1e-6) {
            return Err(TestCaseError::fail(format!("clarabel: {m}")));
        }
    }

    #[test]
    fn native_satisfies_kkt_and_matches_clarabel(seed in any::<u64>()) {
        native_against_clarabel(&feasible(seed), 1e-8).map_err(TestCaseError::fail)?;
    }

    #[test]
    fn clarabel_certifies_infeasible_problems(seed in any::<u64>()) {
        check_infeasible("clarabel", clarabel(), seed)?;
    }

    #[test]
    fn native_certifies_infeasible_problems(seed in any::<u64>()) {
        check_infeasible("native", native(), seed)?;
    }

    #[test]
    fn warm_and_cold_starts_agree(seed in any::<u64>()) {
        warm_cold(seed)?;
    }

    #[test]
    fn clarabel_handles_duplicate_columns(seed in any::<u64>()) {
        let (p0, p) = duplicated(seed);
        let c = p.solve_with(&clarabel()).unwrap();
        prop_assert_eq!(c.status, Status::Optimal);
        let c0 = p0.solve_with(&clarabel()).unwrap();
        prop_assert!(rel(c.objective, c0.objective) < 1e-6, "{} vs {}", c.objective, c0.objective);
        if let Err(m) = kkt(&p, &c, 1e-6) {
            return Err(TestCaseError::fail(format!("clarabel: {m}")));
        }
    }

    #[test]
    fn rank_deficient_problems_give_minimum_norm_x(seed in any::<u64>()) {
        let (_, p) = duplicated(seed);
        let c = p.solve_with(&clarabel()).unwrap();
        // The oracle must have an answer to compare with.
        prop_assume!(c.status == Status::Optimal);
        let s = p.solve_with(&native()).unwrap();
        prop_assert_eq!(s.status, Status::Optimal);
        prop_assert!(rel(s.objective, c.objective) < 1e-6, "{} vs {}", s.objective, c.objective);
        prop_assert!(s.x.norm_l2() <= c.x.norm_l2() + 1e-6, "||x|| {} > clarabel {}",
            s.x.norm_l2(), c.x.norm_l2());
        prop_assert!(p.as_ref().max_violation(s.x.as_ref()) < 1e-8);
    }
}

/// Solves p with the native backend and with Clarabel; both must be optimal with the same objective (1e-6
/// relative). Returns (native, Clarabel).
fn both_optimal(p: &Problem, what: &str) -> (Solution, Solution) {
    let s = p.solve_with(&native()).unwrap();
    let c = p.solve_with(&clarabel()).unwrap();
    assert_eq!(s.status, Status::Optimal, "{what}: native");
    assert_eq!(c.status, Status::Optimal, "{what}: clarabel");
    assert!(
        rel(s.objective, c.objective) < 1e-6,
        "{what}: objective {} (native) vs {} (clarabel)",
        s.objective,
        c.objective
    );
    (s, c)
}

/// A duplicated-column problem on which Clarabel once failed: Clarabel must now solve it to optimality, with
/// the native backend's objective (to 1e-6 relative), a feasible x and multipliers that satisfy the KKT
/// conditions.
fn check_duplicated(seed: u64) {
    let (_, p) = duplicated(seed);
    let (_, c) = both_optimal(&p, &format!("seed {seed}"));
    let viol = p.as_ref().max_violation(c.x.as_ref());
    assert!(viol < 1e-8, "seed {seed}: violation {viol:e}");
    if let Err(m) = kkt(&p, &c, 1e-6) {
        panic!("seed {seed}: {m}");
    }
}

/// Equalities only (9 columns, C of rank 2): the proximal term defeated Clarabel's KKT solve, and with only the
/// zero cone its iterations diverged to NaN after 152 (`IterationLimit`, x zero). Now solved at Clarabel's
/// first KKT solve and polished.
#[test]
fn clarabel_duplicated_column_seed_12058596844353724495() {
    check_duplicated(12058596844353724495);
}

/// The other duplicated-column failures of Clarabel in a sweep of 1.1 million random seeds.
#[test]
fn clarabel_duplicated_column_regressions() {
    for seed in [
        // Equalities only: NaN (NumericalError), DualInfeasible then NaN, and a false PrimalInfeasible
        // (reported as ContradictoryInequalities) after 2 and after 117 iterations.
        16809743470181383656,
        6132936557615639545,
        3743643145446206227,
        2758821570913906803,
        // DualInfeasible on bounds and equalities; Clarabel's four-iterate cycle under equilibration (also
        // without the copy). Solved by the retry.
        3599151425886062596,
        9092639686757281618,
        // The polish held a violated row again on an inconsistent face and kept one copy's share of its
        // multiplier; and cycled on such a face, leaving the interior point's multiplier on an inactive
        // bound.
        1217835022697506021,
        4787571883745633401,
        15085223573962776430,
        2209401571399684871,
    ] {
        check_duplicated(seed);
    }
}

/// Problems (C with one row, and the same with a duplicated column) that the native backend once reported
/// contradictory: R's largest diagonal entry, which scaled the rank test and the Tikhonov term, was tiny
/// (C = [1e-4, 0.6]) while C was not. The native answer must be optimal, match Clarabel's objective, be
/// feasible, and (for the duplicated problem) be no longer than Clarabel's x.
#[test]
fn native_one_row_c_regressions() {
    for seed in [
        1925749938013888779u64,
        16802773071552274885,
        10658183645624399260,
        14340415058458974016,
        16344467045915789755,
        5203086338039438253,
        15025513865186870588,
        2680542336845453836,
        6114355390397449530,
        2130093786785475214,
        4508530959027461556,
        6289077511828103108,
        16558846513290767570,
        11706452998609828244,
    ] {
        let (p0, p) = duplicated(seed);
        for (name, q) in [("original", &p0), ("duplicated", &p)] {
            let (s, c) = both_optimal(q, &format!("seed {seed} ({name})"));
            assert!(
                q.as_ref().max_violation(s.x.as_ref()) < 1e-8,
                "seed {seed} ({name})"
            );
            assert!(
                s.x.norm_l2() <= c.x.norm_l2() + 1e-6,
                "seed {seed} ({name}): ||x|| {} > clarabel {}",
                s.x.norm_l2(),
                c.x.norm_l2()
            );
        }
    }
}

/// Feasible problems that the native backend once reported contradictory, and an infeasible one whose
/// certificate named rows that are feasible on their own. All have a rank-deficient C, so R_e carries the
/// Tikhonov term and is conditioned about 1e5: through R_e^{-T} an independent normal looked dependent
/// (feasible(13839771645003896584): four normals of singular values down to 1.6e-5 gave a relative remainder
/// of 3e-10), or a vertex that ill-conditioned left a rounding-level violation (7.5e-10 against multipliers
/// of 5e5) that its certificate could not prove.
#[test]
fn native_false_contradiction_regressions() {
    let (p0, p) = duplicated(10080515197839072735);
    for (what, q) in [
        ("duplicated(10080515197839072735), original", p0),
        ("duplicated(10080515197839072735), duplicated", p),
        (
            "feasible(13839771645003896584)",
            feasible(13839771645003896584),
        ),
        // A degenerate vertex (an equality and two rows through one point of the plane) under C of condition
        // 1.3e6: x recomputed from the unconstrained optimum 4.5e5 away violated the third row by 2e-10, and
        // that was taken for a contradiction.
        (
            "feasible(6651778488532205424)",
            feasible(6651778488532205424),
        ),
    ] {
        let (s, _) = both_optimal(&q, what);
        assert!(q.as_ref().max_violation(s.x.as_ref()) < 1e-8, "{what}");
        if let Err(m) = kkt(&q, &s, 1e-8) {
            panic!("{what}: {m}");
        }
    }
    check_infeasible("native", native(), 16028938544892036638).unwrap();
}

/// Warm and cold starts that once gave different x's:
/// - 12960225322888070729 (2.2e-7 apart; C with one row, two equalities, bounds; objective 0): the minimum-norm
///   polish kept an x whose projection was "no shorter", the two norms differing by 3e-15, below their
///   rounding.
/// - 13085630855323451138 and 3171021773284776280 (2e-6 and 3.6e-7): at a degenerate optimum one start ended
///   with a zero-multiplier constraint dropped from the active set, and the polish, projecting on the active
///   normals only, would have broken it; it now keeps every constraint that binds at x.
#[test]
fn warm_and_cold_regressions() {
    for seed in [
        12960225322888070729,
        13085630855323451138,
        3171021773284776280,
    ] {
        warm_cold(seed).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    }
}

/// The infeasible problems that Clarabel missed in a sweep of 2 million seeds (31 of them): `IterationLimit`
/// on the problem, or on the rows its certificate names checked on their own. The feasibility LP after the
/// retry proves them all.
#[test]
fn clarabel_infeasible_regressions() {
    for seed in [
        1706614705187516889,
        6183769924589346375,
        917167034137223929,
        10400598670076607375,
        2846686799897299320,
        12928366959450859470,
        17858021383771321142,
        11935525558988895544,
        8182281100675272406,
        16752288077871509620,
        1143966428981572207,
        18228309097469410228,
        9615113291374404986,
        11902244354548283363,
        945026741177207866,
        3984623895967394967,
        18121200650313431165,
        1382316697664547062,
        3670201427452360009,
        7670646194537755121,
        2400850721076587163,
        17901844005856532639,
        8351300168650892646,
        1275140292432267204,
        7683678443928655685,
        3237339554896732285,
        7231577072517343605,
        12044859133360598500,
        16564381556970960649,
        1797850365874305501,
        3854607660412580471,
    ] {
        if let Err(e) = check_infeasible("clarabel", clarabel(), seed) {
            panic!("seed {seed}: {e}");
        }
    }
}
