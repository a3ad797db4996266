//! The active factor's invariants, checked after every add and drop in builds with debug assertions (so in
//! `cargo test`, whose profile keeps them on) and compiled out of release builds:
//!
//! - Q's q columns are orthonormal;
//! - R_e^{-T} N = Q R_act, column by column: the image m_j = R_e^{-T} n_j of each active normal, recomputed from
//!   the normal, is Q times column j of R_act, and R_act's diagonal is positive;
//! - while x is the optimum on the active face (after `solve_eqp`, and through the steps in x that follow), every
//!   active constraint holds with equality at x.
//!
//! The tolerances are loose against rounding (R_e's conditioning enters the images) and tight against a
//! wrong column or a lost rotation, which break the identities at the size of the entries. Non-finite data,
//! which the solve reports as an error, is not checked; nor is an identity whose own evaluation overflows
//! (finite data near the ends of the double range, e.g. rows of norm 1e300): floating point cannot state it
//! there, and the front end's answer check and equilibrated re-solve are what guard such problems.

use super::{ActiveSetSolver, Coords};
use crate::dense::simd::{dot, norm2};
use crate::dense::triangular::solve_upper_transpose;

/// The magnitudes of data entries within which the invariants are checked (see `check_factor`).
const CHECKABLE_MIN: f64 = 1e-60;
/// See [`CHECKABLE_MIN`].
const CHECKABLE_MAX: f64 = 1e60;
/// Largest |Q^T Q - I| entry.
const ORTHONORMAL_TOL: f64 = 1e-8;
/// Largest ||m_j - Q R_act e_j|| relative to ||m_j||.
const FACTOR_TOL: f64 = 1e-6;
/// Largest |n_j . x - rhs_j| relative to ||n_j|| (||x|| + ||x_unc||) + |rhs_j| + 1.
const TIGHT_TOL: f64 = 1e-6;

impl ActiveSetSolver {
    /// Panics when an invariant of the active factor fails (see the module doc).
    pub(super) fn check_factor(&mut self) {
        let (n, q) = (self.n, self.active.len());
        // Non-finite data (reported to the caller after the solve) spoils the factor: nothing to check.
        let (ma, me) = (self.ma, self.me);
        // Nor data whose entries span more than the identities' tolerances can absorb: there the solve's
        // rounding is itself at the size of the entries, and the front end's answer check and equilibrated
        // re-solve are what guard the result.
        let checkable = |v: &[f64]| {
            v.iter().all(|x| {
                x.is_finite() && (*x == 0.0 || (CHECKABLE_MIN..=CHECKABLE_MAX).contains(&x.abs()))
            })
        };
        if !(checkable(&self.acol[..ma * n])
            && checkable(&self.bvec[..ma])
            && checkable(&self.erow[..me * n])
            && checkable(&self.fvec[..me])
            && checkable(&self.re[..n * n])
            && checkable(&self.g[..n]))
        {
            return;
        }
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
            let err = m
                .iter()
                .zip(&qr[..n])
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt();
            let mn = norm2(m);
            if !(err.is_finite() && mn.is_finite()) {
                continue;
            }
            assert!(
                err <= FACTOR_TOL * mn,
                "R_e^-T n - Q R_act e = {err} against ||m|| = {mn} for active {j} (constraint {id})"
            );
        }
        self.check = w;
        if self.x_on_face && self.coords != Coords::YAhead {
            let scale_x = norm2(&self.x[..n]) + norm2(&self.xunc[..n]);
            for &id in &self.active {
                let (r, rhs) = (self.ndot(id, &self.x), self.rhs(id));
                let mut nv = std::mem::take(&mut self.check);
                self.normal_into(id, &mut nv[..n]);
                let nn = norm2(&nv[..n]);
                self.check = nv;
                let scale = nn * scale_x + rhs.abs();
                if !((r - rhs).is_finite() && scale.is_finite()) {
                    continue;
                }
                assert!(
                    (r - rhs).abs() <= TIGHT_TOL * (nn * scale_x + rhs.abs() + 1.0),
                    "active constraint {id} not tight: n . x - rhs = {}",
                    r - rhs
                );
            }
        }
    }
}
