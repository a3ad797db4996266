//! Pricing: the scan of A x - b (or M y - b') and the bounds for the most violated constraint, by the
//! scale-invariant violation test.

use super::constraints::ConstraintId;
use super::{ActiveSetSolver, Coords};
use crate::dense::simd::gemv_acc;

/// What the first pricing scan of a solve found in A x - b: a non-finite entry of A or b (or an x spoiled
/// by one) makes its residual non-finite, and the exact entry is then found by `validate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(super) enum AScan {
    /// No scan yet in this solve (a run that never priced, after an equality contradiction).
    #[default]
    NotYet,
    /// Every residual finite.
    Finite,
    /// Some residual not finite.
    NonFinite,
}

/// out = A z - b for the column-major A (b.len() rows, z.len() columns), by columns four per sweep: contiguous,
/// vectorisable updates instead of one short dot per row.
#[inline]
pub(super) fn residuals(acol: &[f64], b: &[f64], z: &[f64], out: &mut [f64]) {
    for (r, bi) in out.iter_mut().zip(b) {
        *r = -bi;
    }
    gemv_acc(acol, b.len(), z.len(), 1.0, z, out);
}

impl ActiveSetSolver {
    /// ||a_i||, computed on first use in a solve (most rows are never violated, so most norms are never
    /// needed) and cached.
    pub(super) fn a_row_norm(&mut self, i: usize) -> f64 {
        let mut nrm = self.anorm[i];
        if nrm < 0.0 {
            let ma = self.ma;
            let mut ss = 0.0;
            for j in 0..self.n {
                let v = self.acol[j * ma + i];
                ss += v * v;
            }
            nrm = ss.sqrt();
            self.anorm[i] = nrm;
        }
        nrm
    }

    /// The most violated inactive inequality or bound at x that has not been accepted as met, or None.
    pub(super) fn most_violated(&mut self) -> Option<(ConstraintId, f64)> {
        let best = self.scan_violations::<false>();
        match best {
            // (Rare: only after an insignificant certificate. The check stays out of the common scan,
            // where it costs more than the scan.)
            Some((id, _)) if self.is_accepted(id) => self.scan_violations::<true>(),
            _ => best,
        }
    }

    /// most_violated's scan, skipping the accepted constraints if SKIP_ACCEPTED.
    pub(super) fn scan_violations<const SKIP_ACCEPTED: bool>(
        &mut self,
    ) -> Option<(ConstraintId, f64)> {
        let (n, ma, ids) = (self.n, self.ma, self.ids());
        let mut best = None;
        let mut worst = 0.0;
        if self.transformed.coords != Coords::X {
            residuals(
                &self.transformed.ym[..ma * n],
                &self.transformed.bp[..ma],
                &self.transformed.yv[..n],
                &mut self.ares[..ma],
            );
            self.scan_x_valid = false;
        } else {
            self.face_verified = false;
            residuals(
                &self.acol,
                &self.bvec[..ma],
                &self.x[..n],
                &mut self.ares[..ma],
            );
            self.scan_x[..n].copy_from_slice(&self.x[..n]);
            self.scan_x_valid = true;
        }
        let ares = &self.ares[..ma];
        if self.a_scan == AScan::NotYet {
            // A non-finite entry of A or b (or an x spoiled by one through a warm-started row) makes its
            // residual non-finite: inf * 0 is NaN, and NaN and inf propagate. The exact entry is found
            // afterwards by validate().
            self.a_scan = if ares.iter().fold(0.0, |acc, r| acc + r * 0.0) == 0.0 {
                AScan::Finite
            } else {
                AScan::NonFinite
            };
        }
        for i in 0..ma {
            let s = self.ares[i];
            if s < 0.0 && !self.is_active[ids.row(i).index()] {
                let nrm = self.a_row_norm(i);
                if -s > self.feas_tol * (nrm + self.bvec[i].abs()) {
                    // -s / nrm > worst, tested as -s > worst nrm: a division only for a new worst row,
                    // not for every violated one (a dense scan finds dozens).
                    let nrm1 = if nrm > 0.0 { nrm } else { 1.0 };
                    if -s > worst * nrm1 && (!SKIP_ACCEPTED || !self.is_accepted(ids.row(i))) {
                        worst = -s / nrm1;
                        best = Some((ids.row(i), s));
                    }
                }
            }
        }
        if !self.has_bounds {
            return best;
        }
        for j in 0..n {
            let xj = self.x[j];
            let lo = self.lo[j];
            if lo > f64::NEG_INFINITY && !self.is_active[ids.lower(j).index()] {
                let s = xj - lo;
                if -s > self.feas_tol * (1.0 + lo.abs())
                    && -s > worst
                    && (!SKIP_ACCEPTED || !self.is_accepted(ids.lower(j)))
                {
                    worst = -s;
                    best = Some((ids.lower(j), s));
                }
            }
            let hi = self.hi[j];
            if hi < f64::INFINITY && !self.is_active[ids.upper(j).index()] {
                let s = hi - xj;
                if -s > self.feas_tol * (1.0 + hi.abs())
                    && -s > worst
                    && (!SKIP_ACCEPTED || !self.is_accepted(ids.upper(j)))
                {
                    worst = -s;
                    best = Some((ids.upper(j), s));
                }
            }
        }
        best
    }

    /// The inactive rows of A that the last scan found violated (its residuals are in ares).
    pub(super) fn count_violated(&mut self) -> usize {
        let (mut count, ids) = (0, self.ids());
        for i in 0..self.ma {
            if !self.is_active[ids.row(i).index()] && self.row_broken(i) {
                count += 1;
            }
        }
        count
    }

    /// Whether row i is violated by the residual in ares (the last scan's, or the polish's candidate's
    /// A x_mn - b), by the violation test.
    pub(super) fn row_broken(&mut self, i: usize) -> bool {
        let s = self.ares[i];
        s < 0.0 && -s > self.feas_tol * (self.a_row_norm(i) + self.bvec[i].abs())
    }
}
