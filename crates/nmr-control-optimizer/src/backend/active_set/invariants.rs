//! The active factor's invariants, checked after every add and drop in builds with debug assertions (so in
//! `cargo test`, whose profile keeps them on) and compiled out of release builds:
//!
//! - Q's q columns are orthonormal;
//! - R_e^{-T} N = Q R_act, column by column: the image m_j = R_e^{-T} n_j of each active normal, recomputed from
//!   the normal, is Q times column j of R_act, and R_act's diagonal is positive;
//! - while x is the optimum on the active face (after `solve_eqp`, and through the steps in x that follow), every
//!   active constraint holds with equality at x.
//!
//! Every tolerance is relative to the data: Q's columns are unit whatever the scale; the second identity is
//! measured against ||m_j||, the third against ||n_j|| (||x|| + ||x_unc||) + |rhs_j|, each divided through so
//! that rows of norm 1e155 or 1e-200 are checked without overflow. The last two also grow with the rounding
//! that R_e's conditioning puts into the images and the face's x (about n eps kappa(R_e), kappa estimated by
//! the ratio of R_e's extreme diagonal entries): loose against rounding, tight against a wrong column or a
//! lost rotation, which break the identities at the size of the entries. An identity whose operands are not
//! finite (non-finite data, reported as an error after the solve, or images that overflow the doubles) is
//! not checked: the front end's answer check and equilibrated re-solve guard that solve.

use super::{ActiveSetSolver, Coords};
use crate::dense::simd::{dot, norm2};
use crate::dense::triangular::solve_upper_transpose;

/// Largest |Q^T Q - I| entry.
const ORTHONORMAL_TOL: f64 = 1e-8;
/// Largest ||m_j - Q R_act e_j|| relative to ||m_j||, on a well-conditioned R_e.
const FACTOR_TOL: f64 = 1e-6;
/// Largest |n_j . x - rhs_j| relative to ||n_j|| (||x|| + ||x_unc||) + |rhs_j| + 1, on a well-conditioned
/// R_e.
const TIGHT_TOL: f64 = 1e-6;

impl ActiveSetSolver {
    /// Panics when an invariant of the active factor fails (see the module doc).
    pub(super) fn check_factor(&mut self) {
        let (n, q) = (self.n, self.active.len());
        let (ma, me) = (self.ma, self.me);
        // Non-finite data (reported to the caller after the solve) spoils the factor: nothing to check.
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !(finite(&self.acol[..ma * n])
            && finite(&self.bvec[..ma])
            && finite(&self.erow[..me * n])
            && finite(&self.fvec[..me])
            && finite(&self.re[..n * n])
            && finite(&self.objective.g[..n]))
        {
            return;
        }
        // The rounding that R_e's conditioning adds to the images and to the face's x.
        let (mut dmin, mut dmax) = (f64::INFINITY, 0.0f64);
        for j in 0..n {
            let d = self.re[j * n + j].abs();
            dmin = dmin.min(d);
            dmax = dmax.max(d);
        }
        let rounding = n as f64 * f64::EPSILON * (dmax / dmin);
        let (factor_tol, tight_tol) = (FACTOR_TOL + rounding, TIGHT_TOL + rounding);
        assert!(q <= n, "{q} active constraints for {n} variables");
        for a in 0..q {
            for b in 0..=a {
                let qq = dot(&self.qm[a * n..a * n + n], &self.qm[b * n..b * n + n]);
                let want = if a == b { 1.0 } else { 0.0 };
                if !qq.is_finite() {
                    // The factor overflowed on finite data: the answer check reports that solve.
                    return;
                }
                assert!(
                    (qq - want).abs() <= ORTHONORMAL_TOL,
                    "Q^T Q - I = {} at ({a}, {b}), q = {q}",
                    qq - want
                );
            }
        }
        let mut w = std::mem::take(&mut self.check);
        let (m, qr) = w.split_at_mut(n);
        for j in 0..q {
            let id = self.active[j];
            assert!(self.ra[j * n + j] > 0.0, "R_act's diagonal at {j}");
            self.normal_into(id, m);
            solve_upper_transpose(&self.re, n, n, &self.re_inv[..n], m);
            qr[..n].fill(0.0);
            for i in 0..=j {
                let rij = self.ra[j * n + i];
                for (o, v) in qr[..n].iter_mut().zip(&self.qm[i * n..i * n + n]) {
                    *o += rij * v;
                }
            }
            for (d, v) in qr[..n].iter_mut().zip(m.iter()) {
                *d = v - *d;
            }
            // (Both norms scaled against overflow: images of rows of norm 1e155 are checked too.)
            let (err, mn) = (norm2(&qr[..n]), norm2(m));
            if !(err.is_finite() && mn.is_finite()) {
                continue;
            }
            assert!(
                err <= factor_tol * mn,
                "R_e^-T n - Q R_act e = {err} against ||m|| = {mn} for active {j} ({id:?})"
            );
        }
        self.check = w;
        if self.x_on_face && self.transformed.coords != Coords::YAhead {
            let scale_x = norm2(&self.x[..n]) + norm2(&self.xunc[..n]);
            for &id in &self.active {
                let (r, rhs) = (self.ndot(id, &self.x), self.rhs(id));
                let mut nv = std::mem::take(&mut self.check);
                self.normal_into(id, &mut nv[..n]);
                let nn = norm2(&nv[..n]);
                self.check = nv;
                // |r - rhs| <= tol (nn scale_x + |rhs| + 1), divided by nn so that it cannot overflow.
                let res = (r - rhs).abs();
                let nn1 = if nn > 0.0 { nn } else { 1.0 };
                let allowed = tight_tol * (scale_x + rhs.abs() / nn1 + 1.0 / nn1);
                if !(res.is_finite() && allowed.is_finite()) {
                    continue;
                }
                assert!(
                    res / nn1 <= allowed,
                    "active constraint {id:?} not tight: n . x - rhs = {}",
                    r - rhs
                );
            }
        }
    }
}
