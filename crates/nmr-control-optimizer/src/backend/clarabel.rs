//! The Clarabel backend: the same problem as a conic program, solved by Clarabel's interior-point method.
//!
//! It is the cross-check of the native solver and the fallback for large problems; it allocates on every
//! solve (it is not the real-time path).
//!
//! # The conic program
//!
//! ```text
//! minimise   1/2 z^T P z + q^T z,   P = C^T C (upper triangle, every entry stored),  q = -C^T d
//! subject to E z + s = f,           s in the zero cone
//!            -A z + s = -b,         s >= 0            (A z >= b)
//!            -z_j + s = -lower_j,   s >= 0            (finite lower bounds only)
//!             z_j + s = upper_j,    s >= 0            (finite upper bounds only)
//! ```
//!
//! Clarabel's stationarity P z + q + K^T y = 0 (K the stacked constraint matrix, y its duals) becomes the
//! crate's convention C^T (C z - d) = A^T lambda + E^T mu + nu with lambda = y_A, mu = -y_E,
//! nu = y_lower - y_upper.
//!
//! # Minimum norm
//!
//! When C is rank deficient the optimal z is not unique; the crate's contract is the minimum-norm one. A
//! second Clarabel solve minimises 1/2 ||z||^2 over the optimal set {z feasible : V_r^T z = V_r^T z*}
//! (C = U_r S_r V_r^T, a thin SVD truncated at `Settings::rank_tolerance`), which is exactly the optimal set
//! since C z is unique at the optimum. Its answer replaces z* only when it is feasible and its objective is
//! within 1e-6 relative (C z is held by construction); the multipliers of the first solve stay (for a convex QP
//! any dual optimum is complementary to any primal optimum). A problem with no objective rows is solved by the
//! second stage alone.
//!
//! When there are inequality or bound rows, the first solve carries a proximal term
//! 1e-9 max_j ||c_j||^2 ||z||^2/2 so that the iterates do not drift along null(C). Without them it does not:
//! Clarabel's answer is then its first KKT solve, and a curvature along null(C) of the size of Clarabel's static
//! regularisation (1e-8) defeats that solve's iterative refinement; with nothing but the zero cone the
//! iterations that follow diverge (seen: NaN after 152 iterations on a duplicated column).
//!
//! # Polish
//!
//! An interior point approaches a weakly active constraint only as the square root of the duality gap (1e-5
//! at a gap of 1e-10). So the answer is polished: with the rows Clarabel finds active (small slack or clearly
//! positive multiplier) held as equalities W z = w, the equality-constrained least-squares problem is solved
//! exactly by a null-space method (z = W^+ w + N u, u = (C N)^+ (d - C W^+ w), both pseudo-inverses by thin
//! SVD, so z is the minimum-norm point of that face), and its multipliers by least squares from
//! C^T (C z - d) = W^T y. The polished point replaces Clarabel's only when every row holds to 10 times
//! `Settings::feasibility_tolerance`, the multipliers have their signs and stationarity holds to 1e-9 (a
//! verified KKT point, hence optimal). When the first face fails, the polish starts from the rows with clearly
//! positive multipliers and, a bounded number of times, releases a held row of the wrong sign or holds the most
//! violated row. A held row that is violated means the held rows are inconsistent (more of them than the rank
//! of W, as a duplicated column makes likely), so the face's point is a least-squares compromise: the held
//! inequality or bound with the largest slack at Clarabel's point is released instead. Skipped when the
//! equalities are contradictory.
//!
//! # Retry
//!
//! A solve that ends in [`Status::IterationLimit`] is run once more with Clarabel's equilibration off, and the
//! retry's answer is taken when it is proven (any other status); the iterations of both count. Equilibration
//! has been seen to trap Clarabel in a cycle of four iterates (a duplicated column's problem and the same
//! problem without the copy: relative gap between 1.4e-2 and 4.1e-2 for 200 iterations; solved in 14 without
//! equilibration) and, with a singular C, to end in `DualInfeasible` on an objective bounded below.
//!
//! # Feasibility LP
//!
//! A solve that is still [`Status::IterationLimit`] after the retry, with inequality or bound rows, is followed
//! by the feasibility problem as a linear program (P = 0, q = 0, the same rows; with and, unless Clarabel
//! finds it feasible, without equilibration). Only its `PrimalInfeasible` or `AlmostPrimalInfeasible`
//! is taken: the status becomes a contradiction with that certificate's rows (x zero; the iterations of
//! every solve count); anything else leaves the iteration limit. Clarabel tests for infeasibility only once
//! the kappa/tau of its homogeneous embedding exceeds 1e9, and with a quadratic objective that can fail to
//! happen. Seen: no objective (so min ||z||^2/2, P = I), a x >= 0, -a x >= 1 and one equality row 3.8e-5 rad
//! from a. There kappa/tau peaked at 3e10 in iteration 6 (without the test passing) and then fell to 1e-226,
//! while x ran off along null(a) (x ~ 3e54 after 200 iterations; `NumericalError` after 187 without
//! equilibration). The same problem with P = 0 (or any P = p I with p <= 0.1) is `PrimalInfeasible` in 5 to 10
//! iterations. The same behaviour (kappa/tau falling, x growing) was seen without equality rows (inequalities
//! and bounds, no objective); in a sweep of random infeasible problems the LP also proved the ones with an
//! objective that had ended in the iteration limit.
//!
//! # Contradictions
//!
//! The equalities are checked first with a least-squares solve (thin SVD of E): when E z = f is inconsistent,
//! f is replaced by its projection onto range(E), so that z minimises ||E z - f|| first (as LSEI's MODE 1),
//! and the status becomes [`Status::ContradictoryEqualities`] or, when the rest is still infeasible,
//! [`Status::ContradictoryBoth`]. The equality rows with a nonzero residual form their certificate
//! (E^T r = 0, f^T r > 0).
//!
//! # Status mapping
//!
//! - `Solved` -> [`Status::Optimal`].
//! - `AlmostSolved`, `MaxIterations`, `MaxTime`, `InsufficientProgress`, `NumericalError` with a finite
//!   iterate: [`Status::Optimal`] when the polish (below) turns the iterate into a verified KKT point; an
//!   unpolished `AlmostSolved` point is still [`Status::Optimal`] when its normalised constraint violation is
//!   below 1e-7 and its stationarity residual ||C^T (C z - d) - A^T lambda - E^T mu - nu||_inf is below 1e-7
//!   times the scale of the data; otherwise [`Status::IterationLimit`] with the last iterate.
//! - `PrimalInfeasible`, `AlmostPrimalInfeasible` -> [`Status::ContradictoryInequalities`] (x zero);
//!   `conflicting` holds the rows whose certificate dual is clearly positive (see `certificate`). Only with
//!   inequality or bound rows: without them the (consistent or projected) equalities are feasible, and the
//!   claim, seen with a singular C, is a numerical failure (as below).
//!   When such a point (or even a `Solved` one) violates the constraints by more than 1e-7, the strongly
//!   convex feasibility problem min ||z||^2 is solved as well, and its infeasibility certificate, if it finds one, makes the status a contradiction
//!   (Clarabel can miss an infeasibility when C is singular).
//! - a [`Status::IterationLimit`] left after the retry, with inequality or bound rows, becomes a contradiction
//!   when the feasibility LP is proven infeasible (see Feasibility LP).
//! - everything else (`DualInfeasible` cannot hold since the objective is bounded below, but has been seen
//!   with a singular C) -> [`Status::IterationLimit`] with x zero.
//!
//! x is never NaN: a non-finite iterate is replaced by zero with [`Status::IterationLimit`].

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use faer::{Col, Mat, MatRef};

use crate::{Constraint, Error, ProblemRef, Settings, Solution, Status};

/// Largest number of Clarabel iterations per solve (Settings::max_iterations counts active-set changes; an
/// interior-point method converges in tens of iterations or not at all).
const MAX_CLARABEL_ITERATIONS: usize = 200;

/// Relative threshold on a dual of the infeasibility certificate for its row to be named.
const CERTIFICATE_TOLERANCE: f64 = 1e-7;

/// A row counts as active when its normalised slack is below this.
const ACTIVE_TOLERANCE: f64 = 1e-7;

/// Acceptance threshold of an `AlmostSolved` answer (violation and relative stationarity).
const ALMOST_TOLERANCE: f64 = 1e-7;

/// How one attempt configures Clarabel; see the module docs (Retry).
#[derive(Clone, Copy, Debug)]
struct Tuning {
    /// Clarabel's Ruiz equilibration of the KKT system.
    equilibrate: bool,
}

impl Tuning {
    /// The first attempt: Clarabel's defaults.
    const DEFAULT: Tuning = Tuning { equilibrate: true };
    /// The retry after an unproven first attempt.
    const RETRY: Tuning = Tuning { equilibrate: false };
}

/// Clarabel's workspace. Clarabel's solver object is rebuilt on every solve (it is the cross-check, not the
/// real-time path), so the workspace holds nothing between solves.
#[derive(Debug, Default)]
pub struct ClarabelSolver {}

/// The objective of one Clarabel solve.
enum Objective<'a> {
    /// 1/2 ||C z - d||^2 + reg/2 ||z||^2.
    LeastSquares(MatRef<'a, f64>, &'a [f64], f64),
    /// 1/2 ||z||^2.
    MinNorm,
    /// None (P = 0, q = 0): the feasibility problem as a linear program.
    Zero,
}

/// What one Clarabel solve returned.
struct Outcome {
    status: SolverStatus,
    x: Vec<f64>,
    /// Duals, in the order E rows, extra equality rows, A rows, lower-bound rows, upper-bound rows.
    z: Vec<f64>,
    iterations: usize,
}

/// The stacked constraint rows of one solve: the problem's plus optional extra equality rows.
struct Rows<'a> {
    p: ProblemRef<'a>,
    f: &'a [f64],
    extra: Option<(MatRef<'a, f64>, &'a [f64])>,
}

impl Rows<'_> {
    fn extra_rows(&self) -> usize {
        self.extra.map_or(0, |(m, _)| m.nrows())
    }
}

fn col_to_vec(c: faer::ColRef<'_, f64>) -> Vec<f64> {
    (0..c.nrows()).map(|i| c[i]).collect()
}

/// Builds the conic program and runs Clarabel.
fn run(obj: Objective<'_>, rows: &Rows<'_>, s: &Settings, t: Tuning) -> Result<Outcome, Error> {
    let p = rows.p;
    let n = p.num_vars();
    let me = p.e.nrows();
    let mx = rows.extra_rows();
    let ma = p.a.nrows();
    let lower_idx: Vec<usize> = (0..n).filter(|&j| p.lower[j].is_finite()).collect();
    let upper_idx: Vec<usize> = (0..n).filter(|&j| p.upper[j].is_finite()).collect();
    let (nl, nu) = (lower_idx.len(), upper_idx.len());
    let m = me + mx + ma + nl + nu;

    // P (upper triangle, dense pattern) and q.
    let mut pcol = Vec::with_capacity(n + 1);
    let mut prow = Vec::with_capacity(n * (n + 1) / 2);
    let mut pval = Vec::with_capacity(n * (n + 1) / 2);
    let mut q = vec![0.0; n];
    pcol.push(0);
    match obj {
        Objective::LeastSquares(c, d, reg) => {
            for j in 0..n {
                for i in 0..=j {
                    let mut v = if i == j { reg } else { 0.0 };
                    for k in 0..c.nrows() {
                        v += c[(k, i)] * c[(k, j)];
                    }
                    prow.push(i);
                    pval.push(v);
                }
                pcol.push(prow.len());
                let mut v = 0.0;
                for k in 0..c.nrows() {
                    v += c[(k, j)] * d[k];
                }
                q[j] = -v;
            }
        }
        Objective::MinNorm => {
            for j in 0..n {
                for i in 0..=j {
                    prow.push(i);
                    pval.push(if i == j { 1.0 } else { 0.0 });
                }
                pcol.push(prow.len());
            }
        }
        Objective::Zero => pcol.extend(std::iter::repeat_n(0, n)),
    }
    let pm = CscMatrix::new(n, n, pcol, prow, pval);

    // The constraint matrix, column by column (rows sorted within each column).
    let mut acol = Vec::with_capacity(n + 1);
    let mut arow = Vec::with_capacity(n * (me + mx + ma) + nl + nu);
    let mut aval = Vec::with_capacity(n * (me + mx + ma) + nl + nu);
    acol.push(0);
    let mut lower_row = vec![usize::MAX; n];
    let mut upper_row = vec![usize::MAX; n];
    for (k, &j) in lower_idx.iter().enumerate() {
        lower_row[j] = me + mx + ma + k;
    }
    for (k, &j) in upper_idx.iter().enumerate() {
        upper_row[j] = me + mx + ma + nl + k;
    }
    for j in 0..n {
        for i in 0..me {
            arow.push(i);
            aval.push(p.e[(i, j)]);
        }
        if let Some((x, _)) = rows.extra {
            for i in 0..mx {
                arow.push(me + i);
                aval.push(x[(i, j)]);
            }
        }
        for i in 0..ma {
            arow.push(me + mx + i);
            aval.push(-p.a[(i, j)]);
        }
        if lower_row[j] != usize::MAX {
            arow.push(lower_row[j]);
            aval.push(-1.0);
        }
        if upper_row[j] != usize::MAX {
            arow.push(upper_row[j]);
            aval.push(1.0);
        }
        acol.push(arow.len());
    }
    let am = CscMatrix::new(m, n, acol, arow, aval);

    let mut b = Vec::with_capacity(m);
    b.extend_from_slice(rows.f);
    if let Some((_, rhs)) = rows.extra {
        b.extend_from_slice(rhs);
    }
    b.extend((0..ma).map(|i| -p.b[i]));
    b.extend(lower_idx.iter().map(|&j| -p.lower[j]));
    b.extend(upper_idx.iter().map(|&j| p.upper[j]));

    let mut cones = Vec::with_capacity(2);
    if me + mx > 0 {
        cones.push(ZeroConeT(me + mx));
    }
    if ma + nl + nu > 0 {
        cones.push(NonnegativeConeT(ma + nl + nu));
    }
    let cones: Vec<SupportedConeT<f64>> = cones;

    let tol = s.clarabel_tolerance;
    let settings = DefaultSettings::<f64> {
        verbose: false,
        presolve_enable: false,
        max_iter: s.max_iterations.clamp(1, MAX_CLARABEL_ITERATIONS) as u32,
        tol_gap_abs: tol,
        tol_gap_rel: tol,
        tol_feas: tol,
        equilibrate_enable: t.equilibrate,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&pm, &q, &am, &b, &cones, settings)
        .map_err(|e| Error::Clarabel(e.to_string()))?;
    solver.solve();
    let sol = &solver.solution;
    Ok(Outcome {
        status: sol.status,
        x: sol.x.clone(),
        z: sol.z.clone(),
        iterations: sol.iterations as usize,
    })
}

/// The least-squares consistency of E z = f: `None` when consistent, else the projection of f onto range(E)
/// and the residual f - projection.
fn equality_projection(p: ProblemRef<'_>, s: &Settings) -> Option<(Vec<f64>, Vec<f64>)> {
    let me = p.e.nrows();
    if me == 0 {
        return None;
    }
    let n = p.num_vars();
    let mut proj = vec![0.0; me];
    if n > 0 {
        let svd = p.e.thin_svd().ok()?;
        let (u, sv) = (svd.U(), svd.S().column_vector());
        let smax = (0..sv.nrows()).map(|k| sv[k]).fold(0.0, f64::max);
        for k in 0..sv.nrows() {
            if smax > 0.0 && sv[k] > s.rank_tolerance * smax {
                let mut dot = 0.0;
                for i in 0..me {
                    dot += u[(i, k)] * p.f[i];
                }
                for (i, pi) in proj.iter_mut().enumerate() {
                    *pi += u[(i, k)] * dot;
                }
            }
        }
    }
    let residual: Vec<f64> = (0..me).map(|i| p.f[i] - proj[i]).collect();
    let mut scale: f64 = 1.0;
    let mut worst: f64 = 0.0;
    for i in 0..me {
        let nrm = (0..n).map(|j| p.e[(i, j)].powi(2)).sum::<f64>().sqrt();
        let nrm = if nrm > 0.0 { nrm } else { 1.0 };
        scale = scale.max(p.f[i].abs() / nrm);
        worst = worst.max(residual[i].abs() / nrm);
    }
    if worst > 1e3 * s.feasibility_tolerance * scale {
        Some((proj, residual))
    } else {
        None
    }
}

/// The rank-r row space of C: V_r^T (r x n), or `None` when C has full column rank.
fn deficient_row_space(c: MatRef<'_, f64>, s: &Settings) -> Option<Mat<f64>> {
    let n = c.ncols();
    if c.nrows() == 0 {
        return Some(Mat::zeros(0, n));
    }
    let svd = c.thin_svd().ok()?;
    let (v, sv) = (svd.V(), svd.S().column_vector());
    let smax = (0..sv.nrows()).map(|k| sv[k]).fold(0.0, f64::max);
    let keep: Vec<usize> = (0..sv.nrows())
        .filter(|&k| smax > 0.0 && sv[k] > s.rank_tolerance * smax)
        .collect();
    if keep.len() >= n {
        return None;
    }
    Some(Mat::from_fn(keep.len(), n, |r, j| v[(j, keep[r])]))
}

/// The row kinds held as equalities by the polish.
#[derive(Clone, Copy, PartialEq)]
enum Held {
    Eq(usize),
    Ineq(usize),
    Lower(usize),
    Upper(usize),
}

/// Pseudo-inverse solve: the minimum-norm least-squares solution of M v = r (singular values below
/// `rank_tol` times the larger of the largest one and `scale` dropped: `scale` is the size of the matrix M
/// derives from, so that an M of rounding noise counts as zero), and the orthonormal basis of null(M)
/// (n x (n - rank)).
fn pinv_solve(
    m: MatRef<'_, f64>,
    r: &[f64],
    rank_tol: f64,
    scale: f64,
) -> Option<(Vec<f64>, Mat<f64>)> {
    let (rows, n) = (m.nrows(), m.ncols());
    if n == 0 {
        return Some((vec![], Mat::zeros(0, 0)));
    }
    if rows == 0 {
        return Some((vec![0.0; n], Mat::identity(n, n)));
    }
    // The full V is needed for the null space: pad M with zero rows when it is wide.
    let padded;
    let mm = if rows < n {
        padded = Mat::from_fn(n, n, |i, j| if i < rows { m[(i, j)] } else { 0.0 });
        padded.as_ref()
    } else {
        m
    };
    let svd = mm.thin_svd().ok()?;
    let (u, sv, v) = (svd.U(), svd.S().column_vector(), svd.V());
    let smax = (0..sv.nrows()).map(|k| sv[k]).fold(scale, f64::max);
    let mut x = vec![0.0; n];
    let mut null = Vec::new();
    for k in 0..sv.nrows() {
        if smax > 0.0 && sv[k] > rank_tol * smax {
            let mut dot = 0.0;
            for i in 0..rows {
                dot += u[(i, k)] * r[i];
            }
            let c = dot / sv[k];
            for (j, xj) in x.iter_mut().enumerate() {
                *xj += v[(j, k)] * c;
            }
        } else {
            null.push(k);
        }
    }
    let nb = Mat::from_fn(n, null.len(), |j, c| v[(j, null[c])]);
    if !all_finite(&x) {
        return None;
    }
    Some((x, nb))
}

/// Solves min ||C z - d||^2 subject to the held rows as equalities; returns z (minimum norm on that face)
/// the multipliers of the held rows and the relative stationarity residual ||g - W^T y|| / (1 + ||g||).
fn face_solve(
    p: ProblemRef<'_>,
    held: &[Held],
    rank_tol: f64,
) -> Option<(Col<f64>, Vec<f64>, f64)> {
    let n = p.num_vars();
    let k = held.len();
    let w = Mat::from_fn(k, n, |i, j| match held[i] {
        Held::Eq(r) => p.e[(r, j)],
        Held::Ineq(r) => p.a[(r, j)],
        Held::Lower(c) | Held::Upper(c) => {
            if c == j {
                1.0
            } else {
                0.0
            }
        }
    });
    let rhs: Vec<f64> = held
        .iter()
        .map(|h| match *h {
            Held::Eq(r) => p.f[r],
            Held::Ineq(r) => p.b[r],
            Held::Lower(c) => p.lower[c],
            Held::Upper(c) => p.upper[c],
        })
        .collect();
    // Rows normalised (badly scaled rows must not look rank deficient).
    let scale: Vec<f64> = (0..k)
        .map(|i| {
            let nrm = (0..n).map(|j| w[(i, j)].powi(2)).sum::<f64>().sqrt();
            if nrm > 0.0 { 1.0 / nrm } else { 1.0 }
        })
        .collect();
    let w = Mat::from_fn(k, n, |i, j| w[(i, j)] * scale[i]);
    let rhs: Vec<f64> = (0..k).map(|i| rhs[i] * scale[i]).collect();
    let (zp, nb) = pinv_solve(w.as_ref(), &rhs, rank_tol, 1.0)?;
    let zp = Col::from_fn(n, |j| zp[j]);
    // u = (C N)^+ (d - C zp).
    let cn = p.c * &nb;
    let czp = p.c * &zp;
    let res: Vec<f64> = (0..p.c.nrows()).map(|i| p.d[i] - czp[i]).collect();
    let cscale = (0..n)
        .map(|j| {
            (0..p.c.nrows())
                .map(|i| p.c[(i, j)].powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max);
    let (u, _) = pinv_solve(cn.as_ref(), &res, rank_tol, cscale)?;
    let u = Col::from_fn(nb.ncols(), |c| u[c]);
    let z = &zp + &nb * &u;
    // Multipliers: W^T y = C^T (C z - d).
    let r = p.c * &z - p.d;
    let g = p.c.transpose() * &r;
    let wt = w.transpose().to_owned();
    let gv: Vec<f64> = (0..n).map(|j| g[j]).collect();
    let (y, _) = pinv_solve(wt.as_ref(), &gv, rank_tol, 1.0)?;
    if !all_finite(&y) || z.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let yc = Col::from_fn(k, |i| y[i]);
    let back = &wt * &yc;
    let gmax = gv.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let stat = (0..n)
        .map(|j| (gv[j] - back[j]).abs())
        .fold(0.0f64, f64::max)
        / (1.0 + gmax);
    let y = (0..k).map(|i| y[i] * scale[i]).collect();
    Some((z, y, stat))
}

/// Replaces out.x (and the multipliers) by the exact solution on the face Clarabel found, when that is a
/// verified KKT point at least as good. See the module docs.
fn polish(p: ProblemRef<'_>, s: &Settings, out: &mut Solution) -> bool {
    let n = p.num_vars();
    let tol_act = 1e-6;
    let lmax = (0..p.a.nrows())
        .map(|i| out.inequality_multipliers[i])
        .chain((0..n).map(|j| out.bound_multipliers[j].abs()))
        .fold(0.0f64, f64::max);
    let mtol = 1e-6 * (1.0 + lmax);
    let base: Vec<Held> = (0..p.e.nrows()).map(Held::Eq).collect();
    let mut by_slack = base.clone();
    let mut by_mult = base;
    for i in 0..p.a.nrows() {
        let slack = row_slack(p.a, p.b[i], i, &out.x);
        let strong = out.inequality_multipliers[i] > mtol;
        if strong || slack <= tol_act * (1.0 + p.b[i].abs()) {
            by_slack.push(Held::Ineq(i));
        }
        if strong {
            by_mult.push(Held::Ineq(i));
        }
    }
    for j in 0..n {
        let (x, lo, hi, nu) = (out.x[j], p.lower[j], p.upper[j], out.bound_multipliers[j]);
        if lo.is_finite() {
            if nu > mtol || x - lo <= tol_act * (1.0 + lo.abs()) {
                by_slack.push(Held::Lower(j));
            }
            if nu > mtol {
                by_mult.push(Held::Lower(j));
            }
        }
        if hi.is_finite() {
            if nu < -mtol || hi - x <= tol_act * (1.0 + hi.abs()) {
                by_slack.push(Held::Upper(j));
            }
            if nu < -mtol {
                by_mult.push(Held::Upper(j));
            }
        }
    }
    let current = p.objective(out.x.as_ref());
    let feas = 10.0 * s.feasibility_tolerance;
    let budget = 2 * (p.a.nrows() + n) + 2;
    let mut attempts = 0;
    let mut queue = vec![by_mult, by_slack];
    while let Some(held) = queue.pop() {
        attempts += 1;
        if attempts > budget {
            break;
        }
        let Some((z, y, stat)) = face_solve(p, &held, s.rank_tolerance) else {
            continue;
        };
        // A held row that is violated means the held rows are inconsistent (W rank deficient and w outside
        // its range, e.g. more rows than a duplicated column leaves room for): the face's point is a
        // least-squares compromise and its multipliers mean nothing. The held row farthest from active at
        // Clarabel's point is released (holding the violated row twice would only reweight it). Otherwise a
        // held row of the wrong sign is released (one at a time) and the face solved again; a violated row is
        // held next.
        let violated = most_violated(p, &z, feas);
        let ymax = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let sign_tol = 1e-9 * (1.0 + ymax);
        let wrong = held.iter().zip(&y).position(|(h, &v)| match h {
            Held::Eq(_) => false,
            Held::Ineq(_) | Held::Lower(_) => v < -sign_tol,
            Held::Upper(_) => v > sign_tol,
        });
        let release = match violated {
            Some(v) if held.contains(&v) => match loosest(p, &held, v, &out.x) {
                Some(r) => Some(r),
                None => continue,
            },
            _ => wrong,
        };
        if let Some(r) = release {
            if queue.is_empty() {
                let mut next = held.clone();
                next.remove(r);
                queue.push(next);
            }
            continue;
        }
        if let Some(v) = violated {
            if queue.is_empty() {
                let mut next = held.clone();
                next.push(v);
                queue.push(next);
            }
            continue;
        }
        if stat > 1e-9 {
            continue;
        }
        if p.max_violation(z.as_ref()) > feas {
            continue;
        }
        let obj = p.objective(z.as_ref());
        if obj > current + 1e-6 * (1.0 + current) {
            continue;
        }
        let ymax = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let sign_tol = 1e-9 * (1.0 + ymax);
        let signs_ok = held.iter().zip(&y).all(|(h, &v)| match h {
            Held::Eq(_) => true,
            Held::Ineq(_) | Held::Lower(_) => v >= -sign_tol,
            Held::Upper(_) => v <= sign_tol,
        });
        if !signs_ok {
            continue;
        }
        out.x.copy_from(&z);
        out.inequality_multipliers.fill(0.0);
        out.equality_multipliers.fill(0.0);
        out.bound_multipliers.fill(0.0);
        // Summed as in W^T y (the two bounds of a variable share nu).
        for (h, &v) in held.iter().zip(&y) {
            match *h {
                Held::Eq(i) => out.equality_multipliers[i] += v,
                Held::Ineq(i) => out.inequality_multipliers[i] += v.max(0.0),
                Held::Lower(j) => out.bound_multipliers[j] += v.max(0.0),
                Held::Upper(j) => out.bound_multipliers[j] += v.min(0.0),
            }
        }
        return true;
    }
    false
}

/// The position in `held` of the inequality or bound row, other than `keep`, with the largest normalised slack
/// at z (equalities are never released).
fn loosest(p: ProblemRef<'_>, held: &[Held], keep: Held, z: &Col<f64>) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (k, h) in held.iter().enumerate() {
        if *h == keep {
            continue;
        }
        let slack = match *h {
            Held::Eq(_) => continue,
            Held::Ineq(i) => row_slack(p.a, p.b[i], i, z),
            Held::Lower(j) => z[j] - p.lower[j],
            Held::Upper(j) => p.upper[j] - z[j],
        };
        if best.is_none_or(|(_, s)| slack > s) {
            best = Some((k, slack));
        }
    }
    best.map(|(k, _)| k)
}

/// The most violated row at z (normalised), if any is violated beyond `tol`.
fn most_violated(p: ProblemRef<'_>, z: &Col<f64>, tol: f64) -> Option<Held> {
    let mut worst = tol;
    let mut which = None;
    for i in 0..p.a.nrows() {
        let v = -row_slack(p.a, p.b[i], i, z);
        if v > worst {
            worst = v;
            which = Some(Held::Ineq(i));
        }
    }
    for j in 0..p.num_vars() {
        if p.lower[j] - z[j] > worst {
            worst = p.lower[j] - z[j];
            which = Some(Held::Lower(j));
        }
        if z[j] - p.upper[j] > worst {
            worst = z[j] - p.upper[j];
            which = Some(Held::Upper(j));
        }
    }
    which
}

/// The number of rows in the nonnegative cone: inequalities and finite bounds.
fn cone_rows(p: ProblemRef<'_>) -> usize {
    let n = p.num_vars();
    p.a.nrows()
        + (0..n).filter(|&j| p.lower[j].is_finite()).count()
        + (0..n).filter(|&j| p.upper[j].is_finite()).count()
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Normalised slack of inequality row i at z (negative when violated).
fn row_slack(m: MatRef<'_, f64>, rhs: f64, i: usize, z: &Col<f64>) -> f64 {
    let mut r = -rhs;
    let mut nrm = 0.0;
    for j in 0..m.ncols() {
        r += m[(i, j)] * z[j];
        nrm += m[(i, j)] * m[(i, j)];
    }
    if nrm > 0.0 { r / nrm.sqrt() } else { r }
}

/// The stationarity residual ||C^T (C z - d) - A^T lambda - E^T mu - nu||_inf and the scale it is judged on.
fn stationarity(p: ProblemRef<'_>, out: &Solution) -> (f64, f64) {
    let n = p.num_vars();
    let mut r: Vec<f64> = vec![0.0; p.c.nrows()];
    for (i, ri) in r.iter_mut().enumerate() {
        *ri = -p.d[i];
        for j in 0..n {
            *ri += p.c[(i, j)] * out.x[j];
        }
    }
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 1.0;
    for j in 0..n {
        let mut g = 0.0;
        for (i, ri) in r.iter().enumerate() {
            g += p.c[(i, j)] * ri;
        }
        let mut h = out.bound_multipliers[j];
        for i in 0..p.a.nrows() {
            h += p.a[(i, j)] * out.inequality_multipliers[i];
        }
        for i in 0..p.e.nrows() {
            h += p.e[(i, j)] * out.equality_multipliers[i];
        }
        scale = scale.max(g.abs()).max(h.abs());
        worst = worst.max((g - h).abs());
    }
    (worst, scale)
}

impl ClarabelSolver {
    /// An empty workspace.
    pub fn new() -> Self {
        ClarabelSolver {}
    }

    /// Solves a validated problem. See the module docs for the formulation and the status mapping.
    pub fn solve(
        &mut self,
        p: ProblemRef<'_>,
        s: &Settings,
        out: &mut Solution,
    ) -> Result<(), Error> {
        let n = p.num_vars();
        let (me, ma) = (p.e.nrows(), p.a.nrows());
        out.reset(n, ma, me);

        let eq = equality_projection(p, s);
        let f_used: Vec<f64> = match &eq {
            Some((proj, _)) => proj.clone(),
            None => col_to_vec(p.f),
        };
        let eq_conflict = eq.is_some();

        if n == 0 {
            // Nothing to solve for: only the right-hand sides decide.
            let ineq_bad: Vec<usize> = (0..ma).filter(|&i| p.b[i] > 0.0).collect();
            out.status = match (eq_conflict, ineq_bad.is_empty()) {
                (false, true) => Status::Optimal,
                (true, true) => Status::ContradictoryEqualities,
                (false, false) => Status::ContradictoryInequalities,
                (true, false) => Status::ContradictoryBoth,
            };
            if let Some((_, r)) = &eq {
                out.conflicting
                    .extend((0..me).filter(|&i| r[i] != 0.0).map(Constraint::Equality));
            }
            out.conflicting
                .extend(ineq_bad.into_iter().map(Constraint::Inequality));
            out.active_set.extend((0..me).map(Constraint::Equality));
            out.objective = p.objective(out.x.as_ref());
            return Ok(());
        }

        self.attempt(p, s, &f_used, eq.as_ref(), Tuning::DEFAULT, out)?;
        // Unproven: once more without equilibration (see the module docs, Retry).
        if out.status == Status::IterationLimit {
            let mut retry = Solution::default();
            self.attempt(p, s, &f_used, eq.as_ref(), Tuning::RETRY, &mut retry)?;
            let iterations = out.iterations + retry.iterations;
            if retry.status != Status::IterationLimit {
                std::mem::swap(out, &mut retry);
            }
            out.iterations = iterations;
        }
        // Still unproven: the feasibility problem as a linear program (see the module docs, Feasibility LP).
        if out.status == Status::IterationLimit && cone_rows(p) > 0 {
            self.feasibility_lp(p, s, &f_used, eq.as_ref(), out)?;
        }
        Ok(())
    }

    /// Solves the feasibility problem of `p` (equalities' right-hand side `f_used`) as a linear program, with
    /// and then without equilibration, and turns `out` into a contradiction when Clarabel proves it
    /// infeasible; otherwise only adds the iterations. See the module docs (Feasibility LP).
    fn feasibility_lp(
        &self,
        p: ProblemRef<'_>,
        s: &Settings,
        f_used: &[f64],
        eq: Option<&(Vec<f64>, Vec<f64>)>,
        out: &mut Solution,
    ) -> Result<(), Error> {
        let rows = Rows {
            p,
            f: f_used,
            extra: None,
        };
        for t in [Tuning::DEFAULT, Tuning::RETRY] {
            let lp = run(Objective::Zero, &rows, s, t)?;
            out.iterations += lp.iterations;
            match lp.status {
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
                    if all_finite(&lp.z) =>
                {
                    let iterations = out.iterations;
                    self.report_contradiction(p, &lp.z, eq, iterations, out);
                    return Ok(());
                }
                // Feasible, as far as Clarabel can tell: nothing to prove.
                SolverStatus::Solved => return Ok(()),
                _ => {}
            }
        }
        Ok(())
    }

    /// One attempt at a problem with at least one variable, with the equalities' right-hand side `f_used`
    /// (f, or its projection onto range(E) when `eq`, the projection and its residual, says they are
    /// contradictory) and Clarabel tuned by `t`.
    fn attempt(
        &mut self,
        p: ProblemRef<'_>,
        s: &Settings,
        f_used: &[f64],
        eq: Option<&(Vec<f64>, Vec<f64>)>,
        t: Tuning,
        out: &mut Solution,
    ) -> Result<(), Error> {
        let n = p.num_vars();
        let (me, ma) = (p.e.nrows(), p.a.nrows());
        out.reset(n, ma, me);
        let eq_conflict = eq.is_some();
        let rows = Rows {
            p,
            f: f_used,
            extra: None,
        };
        let null_space = deficient_row_space(p.c, s);
        let no_objective = null_space.as_ref().is_some_and(|v| v.nrows() == 0);

        // Rows in the nonnegative cone; with none the problem is feasible (E z = f is consistent or projected).
        let cone_rows = cone_rows(p);

        // Stage 1: the least-squares problem (skipped when the objective is identically zero).
        let d = col_to_vec(p.d);
        let first = if no_objective {
            run(Objective::MinNorm, &rows, s, t)?
        } else {
            // With a rank-deficient C the interior point drifts along null(C) (seen: 1e13 on a duplicated
            // column); a proximal term of 1e-9 times the largest diagonal entry of C^T C holds it. Its bias
            // is below Clarabel's tolerance, and the second stage and the polish remove it. Not without cone
            // rows: there is no interior point to drift, and the term, below Clarabel's static regularisation,
            // spoils its KKT solve (seen: NaN after 152 iterations on a duplicated column).
            let reg = if null_space.is_some() && cone_rows > 0 {
                let dmax = (0..n)
                    .map(|j| (0..p.c.nrows()).map(|i| p.c[(i, j)].powi(2)).sum::<f64>())
                    .fold(1.0, f64::max);
                1e-9 * dmax
            } else {
                0.0
            };
            run(Objective::LeastSquares(p.c, &d, reg), &rows, s, t)?
        };
        out.iterations = first.iterations;

        if !all_finite(&first.x) || !all_finite(&first.z) {
            out.status = Status::IterationLimit;
            out.x.fill(0.0);
            out.objective = p.objective(out.x.as_ref());
            return Ok(());
        }

        match first.status {
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
                if cone_rows > 0 =>
            {
                self.report_contradiction(p, &first.z, eq, first.iterations, out);
                return Ok(());
            }
            SolverStatus::Solved
            | SolverStatus::AlmostSolved
            | SolverStatus::MaxIterations
            | SolverStatus::MaxTime
            | SolverStatus::InsufficientProgress
            | SolverStatus::NumericalError => {}
            _ => {
                out.status = Status::IterationLimit;
                out.objective = p.objective(out.x.as_ref());
                return Ok(());
            }
        }

        for j in 0..n {
            out.x[j] = first.x[j];
        }
        if !no_objective {
            self.multipliers(p, &first.z, 0, out);
        }

        // Stage 2: the minimum-norm point of the optimal set.
        if let (Some(v), false) = (&null_space, no_objective) {
            let target: Vec<f64> = (0..v.nrows())
                .map(|r| (0..n).map(|j| v[(r, j)] * out.x[j]).sum())
                .collect();
            let rows2 = Rows {
                p,
                f: f_used,
                extra: Some((v.as_ref(), &target)),
            };
            let second = run(Objective::MinNorm, &rows2, s, t)?;
            out.iterations += second.iterations;
            if second.status == SolverStatus::Solved && all_finite(&second.x) {
                let z2 = Col::from_fn(n, |j| second.x[j]);
                let (o1, o2) = (p.objective(out.x.as_ref()), p.objective(z2.as_ref()));
                let (v1, v2) = (
                    p.max_violation(out.x.as_ref()),
                    p.max_violation(z2.as_ref()),
                );
                if o2 <= o1 + 1e-6 * (1.0 + o1) && v2 <= v1.max(1e-9) {
                    out.x.copy_from(&z2);
                }
            }
        }

        let polished = !eq_conflict && polish(p, s, out);
        out.objective = p.objective(out.x.as_ref());
        self.active_set(p, s, out);

        out.status = if eq_conflict {
            Status::ContradictoryEqualities
        } else {
            Status::Optimal
        };
        if let Some((_, r)) = eq {
            let rmax = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            out.conflicting.extend(
                (0..me)
                    .filter(|&i| r[i].abs() > CERTIFICATE_TOLERANCE * rmax)
                    .map(Constraint::Equality),
            );
        }
        // Clarabel's tolerances are relative to the size of its iterate: with a singular C on an infeasible
        // problem it has been seen to report Solved at x ~ 1e9 with violations of 0.3. So a point that
        // violates the constraints is never taken as optimal, whatever the status.
        let pf = ProblemRef {
            f: faer::ColRef::from_slice(f_used),
            ..p
        };
        let viol = pf.max_violation(out.x.as_ref());
        if !polished && (first.status != SolverStatus::Solved || viol > ALMOST_TOLERANCE) {
            let (stat, scale) = stationarity(p, out);
            if first.status != SolverStatus::AlmostSolved
                || eq_conflict
                || viol > ALMOST_TOLERANCE
                || stat > ALMOST_TOLERANCE * scale
            {
                out.status = Status::IterationLimit;
                // Clarabel can miss an infeasibility when C is singular (seen: AlmostSolved at x ~ 1e9);
                // the strongly convex feasibility problem min ||z||^2 tells.
                if viol > ALMOST_TOLERANCE && !no_objective {
                    let check = run(Objective::MinNorm, &rows, s, t)?;
                    out.iterations += check.iterations;
                    if matches!(
                        check.status,
                        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
                    ) && all_finite(&check.z)
                    {
                        let iterations = first.iterations + check.iterations;
                        self.report_contradiction(p, &check.z, eq, iterations, out);
                        return Ok(());
                    }
                }
            }
        }
        Ok(())
    }

    /// Maps Clarabel's duals (stacked E rows, `extra` rows, A rows, lower rows, upper rows) to the crate's
    /// multipliers.
    fn multipliers(&self, p: ProblemRef<'_>, z: &[f64], extra: usize, out: &mut Solution) {
        let n = p.num_vars();
        let (me, ma) = (p.e.nrows(), p.a.nrows());
        for i in 0..me {
            out.equality_multipliers[i] = -z[i];
        }
        for i in 0..ma {
            out.inequality_multipliers[i] = z[me + extra + i].max(0.0);
        }
        let mut k = me + extra + ma;
        for j in 0..n {
            if p.lower[j].is_finite() {
                out.bound_multipliers[j] += z[k].max(0.0);
                k += 1;
            }
        }
        for j in 0..n {
            if p.upper[j].is_finite() {
                out.bound_multipliers[j] -= z[k].max(0.0);
                k += 1;
            }
        }
    }

    /// Active rows at out.x: equalities, then inequalities and bounds with a small slack or a clearly
    /// positive multiplier. Multipliers of inactive rows are set to zero.
    fn active_set(&self, p: ProblemRef<'_>, s: &Settings, out: &mut Solution) {
        let n = p.num_vars();
        let tol = ACTIVE_TOLERANCE.max(s.feasibility_tolerance);
        let lmax = (0..p.a.nrows())
            .map(|i| out.inequality_multipliers[i])
            .chain((0..n).map(|j| out.bound_multipliers[j].abs()))
            .fold(0.0f64, f64::max);
        let mtol = 1e-6 * (1.0 + lmax);
        out.active_set
            .extend((0..p.e.nrows()).map(Constraint::Equality));
        for i in 0..p.a.nrows() {
            let slack = row_slack(p.a, p.b[i], i, &out.x);
            if slack <= tol * (1.0 + p.b[i].abs()) || out.inequality_multipliers[i] > mtol {
                out.active_set.push(Constraint::Inequality(i));
            } else {
                out.inequality_multipliers[i] = 0.0;
            }
        }
        for j in 0..n {
            let x = out.x[j];
            let (lo, hi) = (p.lower[j], p.upper[j]);
            let nu = out.bound_multipliers[j];
            let lo_active = lo.is_finite() && (x - lo <= tol * (1.0 + lo.abs()) || nu > mtol);
            let hi_active = hi.is_finite() && (hi - x <= tol * (1.0 + hi.abs()) || nu < -mtol);
            if lo_active {
                out.active_set.push(Constraint::Lower(j));
            }
            if hi_active {
                out.active_set.push(Constraint::Upper(j));
            }
            if !lo_active && !hi_active {
                out.bound_multipliers[j] = 0.0;
            }
        }
    }

    /// Names the rows of Clarabel's infeasibility certificate (and the equality rows of a least-squares
    /// residual certificate when the equalities alone are contradictory).
    ///
    /// An interior-point certificate y (K^T y = 0, b^T y < 0 in Clarabel's form) is dense: rows that play no
    /// part carry tiny duals. The rows whose weighted dual y_i ||k_i|| is above 1e-5 of the largest are named
    /// when that pruned certificate is still valid (its residual ||sum y_i k_i|| below 1e-6 of
    /// sum |y_i| ||k_i|| and its b^T y still negative), otherwise every row above 1e-7 of the largest.
    /// Turns `out` into a proven contradiction: Clarabel's infeasibility certificate z names the rows, x is
    /// zero, and the status says whether the equalities were contradictory too (`eq`, their projection, is
    /// there).
    fn report_contradiction(
        &self,
        p: ProblemRef<'_>,
        z: &[f64],
        eq: Option<&(Vec<f64>, Vec<f64>)>,
        iterations: usize,
        out: &mut Solution,
    ) {
        out.reset(p.num_vars(), p.a.nrows(), p.e.nrows());
        out.iterations = iterations;
        out.status = if eq.is_some() {
            Status::ContradictoryBoth
        } else {
            Status::ContradictoryInequalities
        };
        self.certificate(p, z, eq.map(|e| &e.1[..]), out);
        out.objective = p.objective(out.x.as_ref());
    }

    fn certificate(
        &self,
        p: ProblemRef<'_>,
        z: &[f64],
        eq_residual: Option<&[f64]>,
        out: &mut Solution,
    ) {
        let n = p.num_vars();
        let (me, ma) = (p.e.nrows(), p.a.nrows());
        // Every stacked row: (constraint, dual, row norm, whether its dual may be negative).
        let mut rows: Vec<(Constraint, f64, f64, bool)> = Vec::with_capacity(z.len());
        let norm = |m: MatRef<'_, f64>, i: usize| -> f64 {
            (0..m.ncols())
                .map(|j| m[(i, j)].powi(2))
                .sum::<f64>()
                .sqrt()
        };
        for i in 0..me {
            rows.push((Constraint::Equality(i), z[i], norm(p.e, i), true));
        }
        for i in 0..ma {
            rows.push((Constraint::Inequality(i), z[me + i], norm(p.a, i), false));
        }
        let mut k = me + ma;
        for j in 0..n {
            if p.lower[j].is_finite() {
                rows.push((Constraint::Lower(j), z[k], 1.0, false));
                k += 1;
            }
        }
        for j in 0..n {
            if p.upper[j].is_finite() {
                rows.push((Constraint::Upper(j), z[k], 1.0, false));
                k += 1;
            }
        }
        let weight = |r: &(Constraint, f64, f64, bool)| {
            if r.3 {
                r.1.abs() * r.2
            } else {
                r.1.max(0.0) * r.2
            }
        };
        let wmax = rows.iter().map(weight).fold(0.0f64, f64::max);
        // The residual and b^T y of the certificate restricted to rows with weight above `t`.
        let check = |t: f64| -> bool {
            let mut res = vec![0.0; n];
            let mut total = 0.0;
            let mut by = 0.0;
            for r in rows.iter().filter(|r| weight(r) > t) {
                let y = r.1;
                total += y.abs() * r.2;
                match r.0 {
                    Constraint::Equality(i) => {
                        for (j, rj) in res.iter_mut().enumerate() {
                            *rj += y * p.e[(i, j)];
                        }
                        by += y * p.f[i];
                    }
                    Constraint::Inequality(i) => {
                        for (j, rj) in res.iter_mut().enumerate() {
                            *rj -= y * p.a[(i, j)];
                        }
                        by -= y * p.b[i];
                    }
                    Constraint::Lower(j) => {
                        res[j] -= y;
                        by -= y * p.lower[j];
                    }
                    Constraint::Upper(j) => {
                        res[j] += y;
                        by += y * p.upper[j];
                    }
                }
            }
            let rmax = res.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            rmax <= 1e-6 * total && by < 0.0
        };
        let t = if check(1e-5 * wmax) {
            1e-5 * wmax
        } else {
            CERTIFICATE_TOLERANCE * wmax
        };
        if let Some(r) = eq_residual {
            let rmax = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            out.conflicting.extend(
                (0..me)
                    .filter(|&i| r[i].abs() > CERTIFICATE_TOLERANCE * rmax)
                    .map(Constraint::Equality),
            );
        }
        for r in rows.iter().filter(|r| weight(r) > t) {
            if !out.conflicting.contains(&r.0) {
                out.conflicting.push(r.0);
            }
        }
    }
}
