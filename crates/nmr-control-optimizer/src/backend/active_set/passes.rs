//! The regularisation of a rank-deficient R and the proximal-point passes (step 2): the null basis V, the
//! unconstrained optimum for a centre, the passes' loop and its stopping test, and the refinement on the face.

use super::pricing::residuals;
use super::tuning::{
    MAX_PASSES, NEGLIGIBLE_MOVE, PASS_MAX_RATE, PASS_TOL, ROWS_PER_PASS, TIKHONOV,
};
use super::{ActiveSetSolver, Outcome};
use crate::Solution;
use crate::dense::null_space::{null_space_trapezoid, null_space_upper};
use crate::dense::simd::{LONG_COLUMNS, axpy, dot, gemv_acc, gemv_t, norm2};
use crate::dense::triangular::{solve_upper, solve_upper_transpose, upper_times_acc};

/// Whether the proximal passes are done, from the change chg of the last pass, prev_chg of the one before
/// (0 for none) and the scale of R z and g: when chg is negligible, or, on a fixed active face (`same_face`),
/// when the passes contract linearly at the rate rho = chg / prev_chg and the distance left to the limit, at
/// most rho / (1 - rho) chg, is already negligible (the confirming pass is then skipped).
#[inline]
pub(super) fn passes_done(chg: f64, prev_chg: f64, scale: f64, same_face: bool) -> bool {
    if chg <= PASS_TOL * scale || chg == 0.0 {
        return true;
    }
    if !same_face || prev_chg.is_nan() || prev_chg <= 0.0 {
        return false;
    }
    let rho = chg / prev_chg;
    rho < PASS_MAX_RATE && chg * rho / (1.0 - rho) <= PASS_TOL * scale
}

/// The weight eps of the Tikhonov term for R's largest column norm rmax (1 with no objective).
#[inline]
pub(super) fn tikhonov_eps(rmax: f64) -> f64 {
    if rmax == 0.0 {
        1.0
    } else {
        TIKHONOV * rmax * rmax
    }
}

impl ActiveSetSolver {
    /// One complete solve of the problem held in the workspace (with fvec possibly replaced). Returns the
    /// outcome and whether a dependent equality was inconsistent.
    pub(super) fn run(
        &mut self,
        rank_def: bool,
        use_warm: bool,
        out: &mut Solution,
    ) -> (Outcome, bool) {
        let n = self.n;
        self.reset_factor();
        let eq_bad = self.build_active(use_warm, out);
        if eq_bad {
            return (Outcome::Optimal, true);
        }
        self.zk[..n].fill(0.0);
        let mut outcome;
        let mut pass = 0;
        let mut prev_chg = 0.0;
        loop {
            let iterations_before = self.iterations;
            self.unconstrained(rank_def);
            self.solve_eqp_dual_feasible();
            outcome = self.iterate(out);
            if outcome != Outcome::Optimal || !rank_def {
                break;
            }
            // With the regularisation on null(R) only, the pass's optimum is the problem's own (its KKT
            // residual is eps V V^T x) once x has no null-space component that the active normals reach: the
            // rest of V^T x is rounding in directions the objective and the active constraints ignore, which
            // the polish projects away.
            if self.k_null > 0 && !self.null_coupled_exceeds(NEGLIGIBLE_MOVE * self.feas_tol) {
                break;
            }
            let (chg, scale) = self.pass_change();
            pass += 1;
            let same_face = self.iterations == iterations_before;
            if pass >= MAX_PASSES || passes_done(chg, prev_chg, scale, same_face) {
                break;
            }
            prev_chg = chg;
            self.zk[..n].copy_from_slice(&self.x[..n]);
            if pass == 1 && self.next_pass_on_the_face(prev_chg) {
                break;
            }
        }
        if outcome == Outcome::Optimal && rank_def {
            self.refine_on_the_face();
            self.min_norm_polish();
        }
        (outcome, false)
    }

    /// x_unc for the proximal centre zk: zk + H_e^{-1} R^T (g - R zk) (full rank: R^{-1} g).
    pub(super) fn unconstrained(&mut self, rank_def: bool) {
        let n = self.n;
        if !rank_def {
            self.xunc[..n].copy_from_slice(&self.objective.g[..n]);
            // (Full rank: R_e is R.)
            solve_upper(&self.re, n, n, &self.re_inv[..n], &mut self.xunc);
            return;
        }
        // t = g - R zk
        self.tmp[..n].copy_from_slice(&self.objective.g[..n]);
        upper_times_acc(
            &self.objective.r,
            n,
            -1.0,
            &self.zk[..n],
            &mut self.tmp[..n],
        );
        // v = R^T t
        for j in 0..n {
            self.tmp2[j] = dot(&self.objective.r[j * n..j * n + j + 1], &self.tmp[..j + 1]);
        }
        solve_upper_transpose(&self.re, n, n, &self.re_inv[..n], &mut self.tmp2);
        solve_upper(&self.re, n, n, &self.re_inv[..n], &mut self.tmp2);
        for j in 0..n {
            self.xunc[j] = self.zk[j] + self.tmp2[j];
        }
    }

    /// ||R v|| for v = x - zk, and max(||R x||, ||g||).
    pub(super) fn pass_change(&mut self) -> (f64, f64) {
        let n = self.n;
        if n < LONG_COLUMNS {
            // Short rows: both products in one walk of R's rows costs less than two column passes and their
            // set-up.
            let (mut num, mut rx) = (0.0, 0.0);
            for i in 0..n {
                let (mut a, mut b) = (0.0, 0.0);
                for j in i..n {
                    let rij = self.objective.r[j * n + i];
                    a += rij * (self.x[j] - self.zk[j]);
                    b += rij * self.x[j];
                }
                num += a * a;
                rx += b * b;
            }
            return (num.sqrt(), rx.sqrt().max(norm2(&self.objective.g[..n])));
        }
        // Long rows: by contiguous column updates, far cheaper than a walk with stride n. (zv and tmp2 are
        // free here: after the iterations, and in the polish's
        // project_once, which holds tmp.)
        for ((d, x), z) in self.zv[..n].iter_mut().zip(&self.x[..n]).zip(&self.zk[..n]) {
            *d = x - z;
        }
        self.tmp2[..n].fill(0.0);
        upper_times_acc(
            &self.objective.r,
            n,
            1.0,
            &self.zv[..n],
            &mut self.tmp2[..n],
        );
        let num = norm2(&self.tmp2[..n]);
        self.tmp2[..n].fill(0.0);
        upper_times_acc(&self.objective.r, n, 1.0, &self.x[..n], &mut self.tmp2[..n]);
        let rx = norm2(&self.tmp2[..n]);
        (num, rx.max(norm2(&self.objective.g[..n])))
    }

    /// Pass 1 as one step on the active face, when that step is the whole pass and the last: taken (x and u
    /// moved, true) when the multipliers stay valid, the pricing scan finds nothing violated, and the passes'
    /// test then ends them; else x is left as it was (false) and the pass runs in full. zk holds the centre
    /// x0 = x (pass 0's optimum); `prev_chg` is pass 0's change.
    ///
    /// Pass 1 differs from pass 0 only by its centre, so on an unchanged active set its optimum is x0 + dx with
    /// H_e dx = eps V V^T x0 + N du and N^T dx = 0: with h = R_e^{-T} eps V V^T x0, dx = R_e^{-1} (I - Q Q^T) h
    /// and du = -R_act^{-1} Q^T h. That is two triangular solves with R_e and two passes over Q in place of the
    /// full pass's new unconstrained optimum and face solve (its scan stays). Uses zv, rv and tmp2.
    /// (Kept out of `run`, which every solve runs: inlined there, its code slows the small full-rank problems
    /// that never reach it.)
    #[inline(never)]
    pub(super) fn next_pass_on_the_face(&mut self, prev_chg: f64) -> bool {
        let (n, k, q) = (self.n, self.k_null, self.active.len());
        if k == 0 {
            return false;
        }
        // h = R_e^{-T} eps V (V^T x).
        gemv_t(&self.vnull, n, k, &self.x[..n], &mut self.tmp2[..k]);
        self.zv[..n].fill(0.0);
        let eps = tikhonov_eps(self.objective.r_max);
        gemv_acc(&self.vnull, n, k, eps, &self.tmp2[..k], &mut self.zv[..n]);
        solve_upper_transpose(&self.re, n, n, &self.re_inv[..n], &mut self.zv);
        // c = Q^T h, h - Q c, then dx = R_e^{-1} (h - Q c) and -du = R_act^{-1} c.
        gemv_t(&self.qm, n, q, &self.zv[..n], &mut self.rv[..q]);
        gemv_acc(&self.qm, n, q, -1.0, &self.rv[..q], &mut self.zv[..n]);
        solve_upper(&self.re, n, n, &self.re_inv[..n], &mut self.zv);
        solve_upper(&self.ra, n, q, &self.ra_inv[..q], &mut self.rv);
        if (self.q_eq..q).any(|j| {
            let u = self.u[j] - self.rv[j];
            u.is_nan() || u < 0.0
        }) {
            return false;
        }
        axpy(1.0, &self.zv[..n], &mut self.x[..n]);
        // (The scan leaves rv alone; pass_change uses zv and tmp2, and measures x - zk = dx.)
        let done = self.most_violated().is_none() && {
            let (chg, scale) = self.pass_change();
            passes_done(chg, prev_chg, scale, true)
        };
        if !done {
            self.x[..n].copy_from_slice(&self.zk[..n]);
            return false;
        }
        for j in 0..q {
            self.u[j] -= self.rv[j];
        }
        true
    }

    /// One step of iterative refinement on the active face: with r = rhs_A - N_A^T x, the residual of the active
    /// constraints at x, x += R_e^{-1} Q R_act^{-T} r and u += R_act^{-1} R_act^{-T} r, the correction of
    /// smallest H_e-norm that makes N_A^T x = rhs_A and keeps H_e x - N_A u as it was. With a Tikhonov term
    /// R_e is conditioned 1e5 and worse, and the face's x computed from the unconstrained optimum carries
    /// errors of that size: on a 32-variable problem with 17 objective rows the active rows were met only
    /// to 1.8e-8 of their norm, 1e-15 after one step.
    pub(super) fn refine_on_the_face(&mut self) {
        let n = self.n;
        let q = self.active.len();
        if q == 0 {
            return;
        }
        let ma = self.ma;
        // Many active rows: A's rows by one column-major pass, not one strided dot product each.
        let by_pass = ROWS_PER_PASS * q >= ma;
        if by_pass {
            residuals(
                &self.acol,
                &self.bvec[..ma],
                &self.x[..n],
                &mut self.ares[..ma],
            );
            self.scan_x[..n].copy_from_slice(&self.x[..n]);
            self.scan_x_valid = true;
        }
        let mut rmax: f64 = 0.0;
        for j in 0..q {
            let id = self.active[j];
            let r = match self.ids().as_row(id) {
                Some(i) if by_pass => -self.ares[i],
                _ => self.rhs(id) - self.ndot(id, &self.x),
            };
            self.rv[j] = r;
            rmax = rmax.max(r.abs());
        }
        if rmax == 0.0 || !rmax.is_finite() {
            return;
        }
        self.face_step(false);
        axpy(1.0, &self.zv[..n], &mut self.x[..n]);
        for j in 0..q {
            let v = self.u[j] + self.rv[j];
            // (An inequality's multiplier stays non-negative.)
            self.u[j] = if j >= self.q_eq { v.max(0.0) } else { v };
        }
    }

    /// An orthonormal basis of the null space of R into vnull (n x k); returns k. A row of R within
    /// rank_tolerance max ||R e_j|| of the span of the rows before it is dependent ([`null_space_upper`]). R's
    /// pivots are no shortcut: the QR has no pivoting, and after a dependent column the next pivot can be
    /// small although its column is independent (a singular arm shows more small pivots than its null space
    /// has dimensions).
    #[inline(never)]
    pub(super) fn null_basis(&mut self) -> usize {
        let (n, mc) = (self.n, self.mc);
        let tol_r = self.dep_tol * self.objective.r_max;
        if mc < n {
            // (R's rows from mc on are zero.)
            let (coef, scratch) = self.tmp.split_at_mut(n);
            if let Some(k) = null_space_trapezoid(
                &self.objective.r,
                n,
                mc,
                tol_r,
                &mut self.vnull,
                coef,
                scratch,
            ) {
                return k;
            }
        }
        null_space_upper(
            &self.objective.r,
            self.n,
            tol_r,
            &mut self.nb,
            &mut self.rv,
            &mut self.vnull,
        )
    }
}
