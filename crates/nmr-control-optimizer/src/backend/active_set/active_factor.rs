//! The active factor: the thin orthonormal basis Q and the triangle R_act with R_e^{-T} N = Q R_act for the
//! active normals N (step 3 of the method), grown by Gram-Schmidt on an add and kept triangular by plane
//! rotations on a drop; and the optimum on the active face that the factor gives.

use super::constraints::ConstraintId;
use super::tuning::NEGATIVE_MULTIPLIER;
use super::{ActiveSetSolver, Coords};
use crate::dense::rotations::givens;
use crate::dense::rotations::rotate_columns;
use crate::dense::simd::{axpy, gemv_acc, norm2, orthogonalize};
use crate::dense::triangular::{
    reciprocals, solve_upper, solve_upper_transpose, solve_upper_transpose_from,
};

/// Column `col` of the column-major `m` (leading dimension w.len()) <- w / norm: a new orthonormal basis column
/// from a Gram-Schmidt remainder and its norm.
#[inline]
pub(super) fn set_unit_column(m: &mut [f64], col: usize, w: &[f64], norm: f64) {
    let n = w.len();
    let inv = 1.0 / norm;
    for (o, v) in m[col * n..col * n + n].iter_mut().zip(w) {
        *o = v * inv;
    }
}

impl ActiveSetSolver {
    /// The thin factor's view of constraint id: m = R_e^{-T} n_id, its coefficients dv[..q] = Q^T m on the
    /// active basis, the remainder zy = m - Q Q^T m orthogonal to it, and the norms d2 = ||zy||, dm = ||m||.
    ///
    /// In Goldfarb-Idnani terms J = R_e^{-1} [Q Q2] and dv = J^T n; only the q active columns Q are kept, so an
    /// add costs two triangular solves and O(n q) instead of forming R_e^{-1} and updating all n columns of
    /// J. A row's leading zeros (one arm of two, a bound) are skipped by the forward substitution.
    pub(super) fn fill_dv(&mut self, id: ConstraintId) {
        let n = self.n;
        if self.mv_id != Some(id) {
            self.fill_mv(id);
            self.mv_id = Some(id);
        }
        let q = self.active.len();
        self.zy[..n].copy_from_slice(&self.mv[..n]);
        let (dm, d2) = orthogonalize(&self.qm, q, &mut self.zy[..n], &mut self.dv, &mut self.tmp2);
        self.d2 = d2;
        self.dm = dm;
    }

    /// mv <- m = R_e^{-T} n_id. It depends on the constraint alone (R_e is fixed for a solve), so a constraint
    /// re-examined after drops reuses it.
    pub(super) fn fill_mv(&mut self, id: ConstraintId) {
        let (n, ma) = (self.n, self.ma);
        if let Some(i) = self
            .ids()
            .as_row(id)
            .filter(|_| self.transformed.images_ready)
        {
            // Row i of M = A R_e^{-1}.
            for (j, v) in self.mv[..n].iter_mut().enumerate() {
                *v = self.transformed.ym[j * ma + i];
            }
            return;
        }
        let mut mv = std::mem::take(&mut self.mv);
        self.normal_into(id, &mut mv);
        let start = mv[..n].iter().position(|&v| v != 0.0).unwrap_or(n);
        solve_upper_transpose_from(&self.re, n, n, start, &self.re_inv[..n], &mut mv[..n]);
        self.mv = mv;
    }

    /// With fill_dv done: whether n is (numerically) in the span of the active normals, and ||zy||.
    pub(super) fn dv_dependent(&self) -> (bool, f64) {
        let q = self.active.len();
        let d2 = self.d2;
        (q >= self.n || d2 <= self.dep_tol * self.dm || d2 == 0.0, d2)
    }

    /// Appends constraint id to the factor (fill_dv must have been called for it, and it must be
    /// independent): the new basis column is zy / ||zy||, and R_act gains the column [dv[..q]; ||zy||].
    pub(super) fn add_to_factor(&mut self, id: ConstraintId) {
        let n = self.n;
        let q = self.active.len();
        set_unit_column(&mut self.qm, q, &self.zy[..n], self.d2);
        self.ra[q * n..q * n + q].copy_from_slice(&self.dv[..q]);
        self.ra[q * n + q] = self.d2;
        self.ra_inv[q] = 1.0 / self.d2;
        self.active.push(id);
        self.is_active[id.index()] = true;
        #[cfg(debug_assertions)]
        self.check_factor();
    }

    /// Removes the active constraint at position l (its multiplier too), and with `keep_dv` carries fill_dv's
    /// view of the constraint being added over to the smaller basis instead of computing it again.
    ///
    /// The drop rotates Q's columns l..q (Q G) and lets the last one go. The coefficients dv = Q^T m rotate
    /// with them (G^T dv, the same rotations on a vector of q), and the remainder regains the component on the
    /// column let go: zy' = zy + (G^T dv)_(q-1) (Q G) e_(q-1). That is O(q + n) where Gram-Schmidt against
    /// the new basis is 4 n q; its rounding is of the same order, eps ||m||, since dv carries that already.
    pub(super) fn drop_from_factor_keeping(&mut self, l: usize, keep_dv: bool) {
        let n = self.n;
        let q = self.active.len();
        let id = self.active.remove(l);
        self.u.remove(l);
        self.is_active[id.index()] = false;
        // Shift columns l+1..q of R_act left.
        for j in l..q - 1 {
            let (a, b) = self.ra.split_at_mut((j + 1) * n);
            a[j * n..j * n + j + 2].copy_from_slice(&b[..j + 2]);
        }
        // Restore the triangle: column j has a sub-diagonal entry at row j+1.
        for j in l..q - 1 {
            let a = self.ra[j * n + j];
            let b = self.ra[j * n + j + 1];
            if b == 0.0 {
                continue;
            }
            let (c, s, h) = givens(a, b);
            self.ra[j * n + j] = h;
            self.ra[j * n + j + 1] = 0.0;
            for k in j + 1..q - 1 {
                let (x, y) = (self.ra[k * n + j], self.ra[k * n + j + 1]);
                self.ra[k * n + j] = c * x + s * y;
                self.ra[k * n + j + 1] = c * y - s * x;
            }
            rotate_columns(&mut self.qm, n, j, j + 1, c, s);
            if keep_dv {
                let (x, y) = (self.dv[j], self.dv[j + 1]);
                self.dv[j] = c * x + s * y;
                self.dv[j + 1] = c * y - s * x;
            }
        }
        reciprocals(&self.ra, n, q - 1, &mut self.ra_inv);
        if keep_dv {
            let last = self.dv[q - 1];
            axpy(last, &self.qm[(q - 1) * n..q * n], &mut self.zy[..n]);
            self.d2 = norm2(&self.zy[..n]);
        }
        #[cfg(debug_assertions)]
        self.check_factor();
    }

    /// Removes the active constraint at position l (its multiplier too).
    pub(super) fn drop_from_factor(&mut self, l: usize) {
        self.drop_from_factor_keeping(l, false);
    }

    /// Resets the factor to an empty active set.
    pub(super) fn reset_factor(&mut self) {
        self.is_active.fill(false);
        self.active.clear();
        self.u.clear();
        self.q_eq = 0;
        self.x_on_face = false;
    }

    /// Whether the normal of constraint id lies in the span of the active normals, judged in the original
    /// space: ||n - P n|| <= rank_tolerance ||n||, P the orthogonal projection on the active normals (two-pass
    /// Gram-Schmidt into nb). This is the dependence test without R_e's distortion; it costs O(n q^2) and runs
    /// only when the test on the images has claimed a dependence that would decide the outcome. Uses tmp, tmp2,
    /// zv and nb; leaves dv, rv, zy and the factor alone.
    pub(super) fn spans_normal(&mut self, id: ConstraintId) -> bool {
        let n = self.n;
        let q = self.active.len();
        let mut w = std::mem::take(&mut self.tmp);
        let mut rank = 0;
        for k in 0..q {
            self.normal_into(self.active[k], &mut w);
            let (_, nw) = orthogonalize(&self.nb, rank, &mut w[..n], &mut self.zv, &mut self.tmp2);
            // The active normals are independent (the factor holds them); a zero remainder is skipped all
            // the same.
            if nw > 0.0 {
                set_unit_column(&mut self.nb, rank, &w[..n], nw);
                rank += 1;
            }
        }
        self.normal_into(id, &mut w);
        let (n0, nw) = orthogonalize(&self.nb, rank, &mut w[..n], &mut self.zv, &mut self.tmp2);
        self.tmp = w;
        nw <= self.dep_tol * n0
    }

    /// x and u from the current factor: the optimum subject to the active constraints held as equalities.
    pub(super) fn solve_eqp(&mut self) {
        let n = self.n;
        let q = self.active.len();
        if self.transformed.coords == Coords::YAhead {
            self.transformed.coords = Coords::Y;
        }
        self.x_on_face = true;
        if q == 0 {
            self.x[..n].copy_from_slice(&self.xunc[..n]);
            if self.transformed.eligible {
                self.transformed.yv[..n].fill(0.0);
            }
            return;
        }
        for j in 0..q {
            let id = self.active[j];
            let b = self.rhs(id);
            self.rv[j] = b - self.ndot(id, &self.xunc);
        }
        // x = xunc + R_e^{-1} Q R_act^{-T} rv; y (for `enter_y_space`) is Q R_act^{-T} rv.
        self.face_step(self.transformed.eligible);
        for ((x, xu), wi) in self.x[..n]
            .iter_mut()
            .zip(&self.xunc[..n])
            .zip(&self.zv[..n])
        {
            *x = xu + wi;
        }
        self.u[..q].copy_from_slice(&self.rv[..q]);
    }

    /// The step on the active face for the active constraints' residuals r in rv[..q]: zv <- R_e^{-1} Q
    /// R_act^{-T} r (the step of smallest H_e-norm with N_A^T zv = r) and rv <- R_act^{-1} R_act^{-T} r (the
    /// multipliers' change, H_e zv = N_A rv); with `keep_y`, yv <- Q R_act^{-T} r (the step in y).
    pub(super) fn face_step(&mut self, keep_y: bool) {
        let (n, q) = (self.n, self.active.len());
        solve_upper_transpose(&self.ra, n, q, &self.ra_inv[..q], &mut self.rv);
        let w = &mut self.zv[..n];
        w.fill(0.0);
        gemv_acc(&self.qm, n, q, 1.0, &self.rv[..q], w);
        if keep_y {
            self.transformed.yv[..n].copy_from_slice(w);
        }
        solve_upper(&self.re, n, n, &self.re_inv[..n], w);
        solve_upper(&self.ra, n, q, &self.ra_inv[..q], &mut self.rv);
    }

    /// solve_eqp, then drop negative inequality multipliers one at a time.
    pub(super) fn solve_eqp_dual_feasible(&mut self) {
        loop {
            self.solve_eqp();
            let q = self.active.len();
            let mut worst = 0.0;
            let mut l = usize::MAX;
            let umax = self.u[..q].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for j in self.q_eq..q {
                if self.u[j] < -NEGATIVE_MULTIPLIER * umax && self.u[j] < worst {
                    worst = self.u[j];
                    l = j;
                }
            }
            if l == usize::MAX {
                for j in self.q_eq..q {
                    if self.u[j] < 0.0 {
                        self.u[j] = 0.0;
                    }
                }
                return;
            }
            self.drop_from_factor(l);
            self.iterations += 1;
        }
    }
}
