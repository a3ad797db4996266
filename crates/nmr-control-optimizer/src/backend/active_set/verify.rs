//! The end of the iterations as the check of an `Optimal` answer: the active constraints refined until they
//! hold, and the last pricing scan's residuals for the front end.
//!
//! # The active constraints
//!
//! The pricing scan tests the inactive rows and bounds only: the active ones hold on the face by
//! construction, up to the rounding of the face solve, which R_e's conditioning amplifies (at cond(C) = 1e8
//! an equality was met only to a few times 1e-8 of its norm). So when a scan finds nothing violated, the
//! residuals r = rhs_A - N_A^T x of the active constraints are tested by the same violation test
//! (equalities on both sides):
//!
//! ```text
//! r_j <= feasibility_tolerance (||n_j||_2 + |rhs_j|)      (|r_j| for an equality)
//! ```
//!
//! A constraint that fails it gets a step of iterative refinement on the face, x += R_e^{-1} Q R_act^{-T} r and
//! u += R_act^{-1} R_act^{-T} r (the correction of smallest H_e-norm that makes N_A^T x = rhs_A and keeps
//! the stationarity H_e x - N_A u as it was), and the iterations scan again. The residual is computed in
//! full precision and the correction through the same factor, so a step gains about as many digits as
//! 1 / (cond eps); `FACE_REFINEMENTS` steps at most. An answer that meets the test is left as it is, bit
//! for bit.
//!
//! # The front end's check
//!
//! After that scan the residual of every row of A at x has been computed, in the rows' own scale, from the
//! caller's A and b, the inactive rows and bounds have passed the scan's test and the active ones (every
//! independent equality among them) the test above. When x has not moved since (no refinement on the face
//! of a rank-deficient solve, no polish, no refresh after the scan), the front end reads that instead of
//! evaluating A, E and the bounds at z once more. Each test implies the front end's with its margin: the
//! 1-norm is at least the 2-norm, and the scan's rounding is within the front end's allowance for
//! evaluating a_i z. A residual or norm that is not finite fails, and so does anything this check cannot
//! vouch for (a constraint accepted as met by `certificate_significant`, a dependent equality out of
//! tolerance): the front end then runs its own check, so the answer a caller sees is the same either way.

use faer::ColRef;

use super::ActiveSetSolver;
use crate::dense::simd::{axpy, dot};

/// What the last solve's end shows about its answer (`verified`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Vouched {
    /// Nothing: the front end checks everything.
    Nothing,
    /// Every row of A, and C's range.
    RowsOfA,
    /// Every row of A and E, every bound, and C's range.
    Everything,
}

impl ActiveSetSolver {
    /// Called when a scan of the iterations has found nothing violated (x current, in x coordinates;
    /// `ares_current`: the scan priced this x, so ares holds A x - b). Tests the active constraints at x
    /// (module doc); when one fails and `budget` (decremented) allows, takes one refinement step on the face
    /// and returns true: the caller scans again. Otherwise returns false, and records whether they held.
    pub(super) fn refined_at_exit(&mut self, ares_current: bool, budget: &mut usize) -> bool {
        let (n, q) = (self.n, self.active.len());
        let (mut off, mut unshown) = (false, false);
        for j in 0..q {
            let id = self.active[j];
            let rhs = self.rhs(id);
            let r = if let Some(i) = self.ids().as_row(id).filter(|_| ares_current) {
                -self.ares[i]
            } else {
                rhs - self.ndot(id, &self.x)
            };
            self.rv[j] = r;
            let excess = if j < self.q_eq { r.abs() } else { r };
            let allowed = self.feas_tol * (self.normal_norm(id) + rhs.abs());
            // (A norm that overflows shows nothing, and is no reason to refine.)
            if !allowed.is_finite() {
                unshown = true;
            } else if excess.is_nan() || excess > allowed {
                off = true;
            }
        }
        self.face_verified = ares_current && !off && !unshown;
        if !off || *budget == 0 || !self.rv[..q].iter().all(|r| r.is_finite()) {
            return false;
        }
        *budget -= 1;
        self.face_step(false);
        axpy(1.0, &self.zv[..n], &mut self.x[..n]);
        for j in 0..q {
            let v = self.u[j] + self.rv[j];
            // (An inequality's multiplier stays non-negative.)
            self.u[j] = if j >= self.q_eq { v.max(0.0) } else { v };
        }
        true
    }

    /// What the last solve's end vouches for at `x` (the answer's x): see the module doc. Not vouched means
    /// only "not shown here".
    pub(crate) fn verified(&mut self, x: ColRef<'_, f64>) -> Vouched {
        let (n, ma) = (self.n, self.ma);
        if !self.scan_x_valid || x.nrows() != n {
            return Vouched::Nothing;
        }
        // C's entries within the safe range (its column norms, from the set-up).
        if !self.objective.r_in_range {
            return Vouched::Nothing;
        }
        // Bit for bit the scan's x: a NaN in either fails.
        if (0..n).any(|j| x[j] != self.scan_x[j]) {
            return Vouched::Nothing;
        }
        // (Every row whose residual is negative, active or not: the scan's own test passes a row whose norm
        // overflows.)
        for i in 0..ma {
            let s = self.ares[i];
            if s >= 0.0 {
                continue;
            }
            let nrm = self.a_row_norm(i);
            let allowed = self.feas_tol * (nrm + self.bvec[i].abs());
            if !(allowed.is_finite() && -s <= allowed) {
                return Vouched::Nothing;
            }
        }
        let none_accepted = self.accepted_at != self.iterations || self.accepted.is_empty();
        if self.face_verified && none_accepted && self.dependent_equalities_hold() {
            Vouched::Everything
        } else {
            Vouched::RowsOfA
        }
    }

    /// Whether the equalities left out of the factor as dependent on the others hold at x to the
    /// violation test (the independent ones are active, and tested at the exit).
    fn dependent_equalities_hold(&self) -> bool {
        let n = self.n;
        (0..self.me).filter(|&i| self.eq_dep[i]).all(|i| {
            let r = dot(&self.erow[i * n..i * n + n], &self.x[..n]) - self.fvec[i];
            let allowed = self.feas_tol * (self.enorm[i] + self.fvec[i].abs());
            allowed.is_finite() && r.abs() <= allowed
        })
    }
}
