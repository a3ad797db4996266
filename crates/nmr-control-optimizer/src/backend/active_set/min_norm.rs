//! The minimum-norm polish of a rank-deficient solve (end of step 2): x loses its component in
//! null(R) ∩ null(binding normals), where the passes' rounding is amplified by 1/eps.

use super::ActiveSetSolver;
use super::active_factor::set_unit_column;
use super::constraints::ConstraintId;
use super::pricing::residuals;
use super::tuning::{BINDING_PREFILTER, BROKEN_COORDS, NEGLIGIBLE_MOVE, PASS_TOL};
use crate::dense::simd::{dot, gemv_acc, gemv_t, norm2, orthogonalize};

impl ActiveSetSolver {
    /// The coordinates on the null basis V of every normal that binds at x: an orthonormal basis B of their span
    /// in R^k (into wb, k x kb, leading dimension k; returns kb).
    ///
    /// Binding are, besides the active constraints, the inactive rows and bounds that hold with equality at x
    /// (slack within the violation tolerance, from the last pricing scan, which priced this x). A constraint
    /// with a zero multiplier at a degenerate optimum is dropped or kept by rounding (cold and warm solves
    /// differed so), and the minimum-norm point keeps it all the same.
    pub(super) fn binding_null_coords(&mut self) -> usize {
        let (n, ma, tol, ids) = (self.n, self.ma, self.feas_tol, self.ids());
        let mut w = std::mem::take(&mut self.tmp);
        let mut kb = 0;
        for a in 0..self.active.len() {
            self.add_null_coords(self.active[a], self.dep_tol, &mut kb, &mut w);
        }
        for i in 0..ma {
            // (A slack below 1e4 tol (1 + |b_i|) first, so that only candidates need their norm: a row with a
            // larger norm that binds is left to the polish's own check.)
            let s = self.ares[i];
            if !self.is_active[ids.row(i).index()]
                && s <= BINDING_PREFILTER * tol * (1.0 + self.bvec[i].abs())
                && s <= tol * (self.a_row_norm(i) + self.bvec[i].abs())
            {
                self.add_null_coords(ids.row(i), self.dep_tol, &mut kb, &mut w);
            }
        }
        for j in 0..n {
            let (xj, lo, hi) = (self.x[j], self.lo[j], self.hi[j]);
            // (An infinite bound never binds: inf <= inf would say it does.)
            if lo > f64::NEG_INFINITY
                && !self.is_active[ids.lower(j).index()]
                && xj - lo <= tol * (1.0 + lo.abs())
            {
                self.add_null_coords(ids.lower(j), self.dep_tol, &mut kb, &mut w);
            }
            if hi < f64::INFINITY
                && !self.is_active[ids.upper(j).index()]
                && hi - xj <= tol * (1.0 + hi.abs())
            {
                self.add_null_coords(ids.upper(j), self.dep_tol, &mut kb, &mut w);
            }
        }
        self.tmp = w;
        kb
    }

    /// Whether the part of x's null-space coordinates c = V^T x that the active normals reach, ||B^T c|| with B
    /// an orthonormal basis of their coordinates (as `binding_null_coords` builds it, active normals only),
    /// exceeds tol; B is built one normal at a time and the sum stops as soon as it does. Uses dv for c.
    #[inline(never)]
    pub(super) fn null_coupled_exceeds(&mut self, tol: f64) -> bool {
        let (n, k) = (self.n, self.k_null);
        gemv_t(&self.vnull, n, k, &self.x[..n], &mut self.dv[..k]);
        let mut w = std::mem::take(&mut self.tmp);
        let (mut kb, mut sum) = (0, 0.0);
        let mut exceeds = false;
        for a in 0..self.active.len() {
            if self.add_null_coords(self.active[a], self.dep_tol, &mut kb, &mut w) {
                let t = dot(&self.wb[(kb - 1) * k..kb * k], &self.dv[..k]);
                sum += t * t;
                if sum.sqrt() > tol {
                    exceeds = true;
                    break;
                }
            }
        }
        self.tmp = w;
        exceeds
    }

    /// Adds constraint id's normal to the basis B of `binding_null_coords` (kb columns so far), unless B
    /// already spans R^k or the normal's coordinates are within tol ||n|| of its span (with tol =
    /// rank_tolerance, a normal whose coordinates V^T n are that small lies in R's row space and adds
    /// nothing). Returns whether B grew. `w` (n) is scratch.
    pub(super) fn add_null_coords(
        &mut self,
        id: ConstraintId,
        tol: f64,
        kb: &mut usize,
        w: &mut [f64],
    ) -> bool {
        let (n, k) = (self.n, self.k_null);
        if *kb == k {
            return false;
        }
        self.normal_into(id, w);
        let n0 = norm2(&w[..n]);
        let c = &mut self.zy[..k];
        gemv_t(&self.vnull, n, k, &w[..n], c);
        let (_, cw) = orthogonalize(&self.wb, *kb, c, &mut self.rv, &mut self.tmp2);
        if cw > tol * n0 {
            set_unit_column(&mut self.wb, *kb, c, cw);
            *kb += 1;
            return true;
        }
        false
    }

    /// The part of x's null-space coordinates c = V^T x that B's kb columns (`binding_null_coords`) do not
    /// reach, which lies in K = null(R) ∩ null(binding normals): left in zy[..k], and its norm returned.
    pub(super) fn null_free_part(&mut self, kb: usize) -> f64 {
        let (n, k) = (self.n, self.k_null);
        let c = &mut self.zy[..k];
        gemv_t(&self.vnull, n, k, &self.x[..n], c);
        orthogonalize(&self.wb, kb, c, &mut self.rv, &mut self.tmp2).1
    }

    /// The last step of a rank-deficient solve: x <- its component in the row space of [R; N_act^T], that is
    /// x minus its projection on K = null(R) ∩ null(N_act^T) = V null(B^T) (`null_free_part`).
    ///
    /// Points that differ from x by a vector of K have the same objective and the same active constraints, so
    /// the component of x in K is pure excess norm. The proximal passes keep it at zero in exact arithmetic,
    /// but a direction of curvature eps keeps the first pass's rounding error amplified by 1/eps (seen: 2e-3
    /// on duplicated columns with one objective row, 2e-7 on a singular arm). The projection removes it
    /// outright. It is kept only if it leaves the objective and every constraint as they were (within the
    /// tolerances). With V known this costs O(n k q) instead of a basis of the whole row space.
    #[inline(never)]
    pub(super) fn min_norm_polish(&mut self) {
        let (n, k) = (self.n, self.k_null);
        if k == 0 {
            // R's rows span everything: the optimum is unique and x is it.
            return;
        }
        let mut kb = self.binding_null_coords();
        let mut w = std::mem::take(&mut self.tmp);
        // A broken constraint joins B however small its coordinates (down to BROKEN_COORDS): the move broke
        // it, so at this move's length they matter (a row within 1e-9 of R's row space, moved 0.8 along K,
        // changes by 1e-9).
        let tol = BROKEN_COORDS;
        // At most k rounds: each adds a direction to B or ends.
        while kb < k && self.project_once(kb) {
            // The projection broke an inactive constraint that binds at x (a zero multiplier at a degenerate
            // optimum, dropped or kept by rounding): its normal joins B, and the projection is tried again.
            let (ma, ids, mut grew) = (self.ma, self.ids(), false);
            for i in 0..ma {
                if self.row_broken(i) {
                    grew |= self.add_null_coords(ids.row(i), tol, &mut kb, &mut w);
                }
            }
            for j in 0..n {
                let (below, above) = self.bound_broken(j);
                if below {
                    grew |= self.add_null_coords(ids.lower(j), tol, &mut kb, &mut w);
                }
                if above {
                    grew |= self.add_null_coords(ids.upper(j), tol, &mut kb, &mut w);
                }
            }
            if !grew {
                break;
            }
        }
        self.tmp = w;
    }

    /// One try of the polish with B's kb columns: x_mn = x - V c_K into zk. Applies it (x <- x_mn) and returns
    /// false when it is negligible or keeps the objective and every constraint; returns true, x unchanged,
    /// when it breaks an inequality or bound (then ares holds A x_mn - b); false, x unchanged, when it breaks
    /// the objective or an equality.
    pub(super) fn project_once(&mut self, kb: usize) -> bool {
        let (n, k) = (self.n, self.k_null);
        let moved = self.null_free_part(kb);
        // x_mn = x - V c_K, into zk (free after the passes); ||x - x_mn|| = ||c_K||.
        self.zk[..n].copy_from_slice(&self.x[..n]);
        gemv_acc(&self.vnull, n, k, -1.0, &self.zy[..k], &mut self.zk[..n]);
        // Nothing to remove (the passes already converged to the minimum-norm point): keep x without the
        // checks below. (Not "the projection is no shorter": a null-space error of 2e-7 on an x of norm 7.8
        // shortens it by 3e-15, within the rounding of the norms, and was kept.)
        if moved <= NEGLIGIBLE_MOVE * self.feas_tol {
            return false;
        }
        // Same objective: ||R (x - x_mn)|| negligible against ||R x|| and ||g|| (the passes' own test, with
        // x_mn in zk as the centre).
        let (chg, scale) = self.pass_change();
        if chg > PASS_TOL * scale {
            return false;
        }
        // Every constraint still holds: rows and bounds within the violation test, equalities as well.
        let (ma, me) = (self.ma, self.me);
        for i in 0..me {
            let r = dot(&self.erow[i * n..i * n + n], &self.zk[..n]) - self.fvec[i];
            if r.abs() > self.feas_tol * (self.enorm[i] + self.fvec[i].abs()) {
                return false;
            }
        }
        residuals(
            &self.acol,
            &self.bvec[..ma],
            &self.zk[..n],
            &mut self.ares[..ma],
        );
        self.scan_x_valid = false;
        for i in 0..ma {
            if self.row_broken(i) {
                return true;
            }
        }
        for j in 0..n {
            if self.bound_broken(j) != (false, false) {
                return true;
            }
        }
        self.x[..n].copy_from_slice(&self.zk[..n]);
        false
    }

    /// Whether the polish's candidate x_mn (in zk) breaks variable j's lower and upper bound.
    pub(super) fn bound_broken(&self, j: usize) -> (bool, bool) {
        let (z, lo, hi) = (self.zk[j], self.lo[j], self.hi[j]);
        (
            lo - z > self.feas_tol * (1.0 + lo.abs()),
            z - hi > self.feas_tol * (1.0 + hi.abs()),
        )
    }
}
