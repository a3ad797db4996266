//! The workspace's set-up for one solve: the problem's data copied, C factored, the buffers sized (growing
//! only when a problem is larger than every earlier one), and the finiteness check of the factors.

use super::passes::tikhonov_eps;
use super::tuning::Y_MIN_N;
use super::{ActiveSetSolver, Coords};
use crate::backend::conditioning::SAFE_MAX;
use crate::columns::{copy_col, copy_mat};
use crate::dense::rotations::{add_rows, add_tikhonov};
use crate::dense::simd::norm2;
use crate::dense::triangular::reciprocals;
use crate::{ProblemRef, Settings};

#[inline]
pub(super) fn grow(v: &mut Vec<f64>, len: usize) {
    if v.len() != len {
        v.resize(len, 0.0);
    }
}

impl ActiveSetSolver {
    /// Copies the data and factors C. Returns (rank_deficient, eps).
    pub(super) fn setup(&mut self, p: &ProblemRef<'_>, s: &Settings) -> (bool, f64) {
        self.mv_id = None;
        let n = p.num_columns();
        let (mc, ma, me) = (p.c.nrows(), p.a.nrows(), p.e.nrows());
        self.n = n;
        self.mc = mc;
        self.ma = ma;
        self.me = me;
        self.max_iterations = s.max_iterations;
        self.feas_tol = s.feasibility_tolerance;
        self.dep_tol = s.rank_tolerance;
        grow(&mut self.objective.qr, mc * (n + 1));
        copy_mat(&mut self.objective.qr[..mc * n], p.c);
        copy_col(&mut self.objective.qr[mc * n..mc * (n + 1)], p.d);
        grow(&mut self.objective.r, n * n);
        grow(&mut self.objective.g, n);
        grow(&mut self.objective.cres, mc);
        // The scratch of every way of factoring C (the rotations' and the regularisation's included), grown
        // whichever one this solve takes: a later solve of the same sizes may take another, and must not
        // allocate.
        grow(&mut self.objective.rr, n * n);
        grow(&mut self.objective.qr_row, n);
        if self.objective.rend.len() < n {
            self.objective.rend.resize(n, 0);
        }
        if self.objective.row_first.len() < mc {
            self.objective.row_first.resize(mc, 0);
            self.objective.row_last.resize(mc, 0);
            self.objective.placed.resize(mc, false);
        }
        self.factor_objective();
        // The scale of R is its largest column norm (= C's largest column norm), not its largest diagonal
        // entry: without pivoting a diagonal can be tiny while its row is not (C = [1e-4, 0.6] gives
        // R_11 = 1e-4), and a Tikhonov term scaled by such a diagonal leaves R_e so close to singular that
        // independent constraints look dependent (a feasible problem was reported contradictory).
        let mut rmax: f64 = 0.0;
        let mut rmin = f64::INFINITY;
        self.objective.r_in_range = true;
        for j in 0..n {
            let c = norm2(&self.objective.r[j * n..j * n + j + 1]);
            rmax = rmax.max(c);
            rmin = rmin.min(self.objective.r[j * n + j].abs());
            // (Written so that a NaN fails: `max` above skips one.)
            self.objective.r_in_range &= c <= 0.5 * SAFE_MAX;
        }
        let rank_def = n > 0 && (rmax == 0.0 || rmin <= s.rank_tolerance * rmax);
        self.objective.r_max = rmax;
        let eps = tikhonov_eps(rmax);
        grow(&mut self.re, n * n);
        self.re.copy_from_slice(&self.objective.r);
        grow(&mut self.tmp, n.max(me) + n + 1);
        grow(&mut self.tmp2, n + 1);
        for v in [
            &mut self.mv,
            &mut self.zy,
            &mut self.x,
            &mut self.xunc,
            &mut self.zk,
            &mut self.dv,
            &mut self.zv,
            &mut self.rv,
        ] {
            grow(v, n.max(1));
        }
        grow(&mut self.nb, n * n);
        grow(&mut self.vnull, n * n);
        grow(&mut self.wb, n * n);
        self.k_null = 0;
        if rank_def {
            // The regularisation goes on R's null space only, R_e^T R_e = R^T R + eps V V^T: directions that the
            // objective determines are left unbiased, so a solve whose active normals do not reach into the null
            // space is exact after one pass. If R's rows span everything after all (a small pivot on an
            // independent column), eps I instead.
            self.k_null = self.null_basis();
            if self.k_null > 0 {
                let k = self.k_null;
                // (nb, n x n, is free after null_basis: the rows' scratch.)
                add_rows(
                    &mut self.re,
                    n,
                    &self.vnull,
                    k,
                    eps.sqrt(),
                    &mut self.nb,
                    &mut self.objective.rr,
                    &mut self.tmp2,
                );
            } else {
                add_tikhonov(&mut self.re, n, eps, &mut self.nb, &mut self.objective.rr);
            }
        }
        grow(&mut self.re_inv, n);
        reciprocals(&self.re, n, n, &mut self.re_inv);
        grow(&mut self.qm, n * n);
        grow(&mut self.ra, n * n);
        grow(&mut self.ra_inv, n);

        grow(&mut self.acol, ma * n);
        grow(&mut self.bvec, ma);
        grow(&mut self.anorm, ma);
        grow(&mut self.ares, ma);
        grow(&mut self.scan_x, n);
        self.scan_x_valid = false;
        grow(&mut self.transformed.ym, ma * n);
        grow(&mut self.transformed.bp, ma);
        grow(&mut self.transformed.yv, n.max(1));
        #[cfg(debug_assertions)]
        grow(&mut self.check, 2 * n.max(1));
        self.transformed.images_ready = false;
        self.transformed.coords = Coords::X;
        copy_mat(&mut self.acol, p.a);
        copy_col(&mut self.bvec, p.b);
        self.anorm.fill(-1.0);
        grow(&mut self.erow, me * n);
        grow(&mut self.fvec, me);
        grow(&mut self.enorm, me);
        for j in 0..n {
            let col = p.e.col(j);
            for i in 0..me {
                self.erow[i * n + j] = col[i];
            }
        }
        for i in 0..me {
            self.fvec[i] = p.f[i];
            self.enorm[i] = norm2(&self.erow[i * n..i * n + n]);
        }
        grow(&mut self.lo, n);
        grow(&mut self.hi, n);
        copy_col(&mut self.lo, p.lower);
        copy_col(&mut self.hi, p.upper);
        self.has_bounds = self.lo[..n].iter().any(|&v| v > f64::NEG_INFINITY)
            || self.hi[..n].iter().any(|&v| v < f64::INFINITY);
        self.transformed.eligible = n >= Y_MIN_N && !self.has_bounds;
        let nid = self.ids().count(me);
        if self.is_active.len() != nid {
            self.is_active.resize(nid, false);
        }
        if self.eq_dep.len() != me {
            self.eq_dep.resize(me, false);
        }
        if self.active.capacity() < n + 1 {
            self.active.reserve(n + 1 - self.active.len());
        }
        if self.u.capacity() < n + 1 {
            self.u.reserve(n + 1 - self.u.len());
        }
        if self.accepted.capacity() < nid {
            self.accepted.reserve(nid - self.accepted.len());
        }
        if self.warm.ids.capacity() < n + 1 {
            self.warm.ids.reserve(n + 1 - self.warm.ids.len());
        }
        (rank_def, eps)
    }

    /// Whether the factors of C and d, and E and f, are finite: a non-finite entry of C or d reaches R, g or
    /// the residual through the QR (NaN and inf propagate through its sums and products), one of E a row norm.
    pub(super) fn factors_finite(&self) -> bool {
        let (n, me) = (self.n, self.me);
        let mut acc = self.objective.rss * 0.0;
        for j in 0..n {
            acc += self.objective.r[j * n..j * n + j + 1]
                .iter()
                .fold(0.0, |a, v| a + v * 0.0);
        }
        acc += self.objective.g[..n].iter().fold(0.0, |a, v| a + v * 0.0);
        acc += self.enorm[..me].iter().fold(0.0, |a, v| a + v * 0.0);
        acc += self.fvec[..me].iter().fold(0.0, |a, v| a + v * 0.0);
        acc == 0.0
    }
}
