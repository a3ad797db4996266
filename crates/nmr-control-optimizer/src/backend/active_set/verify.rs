//! The last pricing scan as the check of an `Optimal` answer.
//!
//! The iterations stop when a scan of A x - b finds no row violated, so the residual of every row of A at
//! the final x has already been computed, in the rows' own scale, from the caller's A and b. When x has not
//! moved since (no refinement on the face, no polish, no refresh after the scan), the front end's check of A
//! can read those residuals instead of evaluating A z once more. A row passes when
//!
//! ```text
//! b_i - a_i x <= feasibility_tolerance (||a_i||_2 + |b_i|)
//! ```
//!
//! (active and accepted rows included), which implies the front end's test with its margin: the 1-norm is
//! at least the 2-norm, and the scan's rounding is within the front end's allowance for evaluating a_i z. A
//! residual or norm that is not finite fails, and so does anything this check cannot vouch for: the front
//! end then runs its full check, so the answer a caller sees is the same either way.

use faer::ColRef;

use super::ActiveSetSolver;
use crate::backend::conditioning::SAFE_MAX;
use crate::dense::simd::norm2;

impl ActiveSetSolver {
    /// Whether the last solve's scan shows every row of A held at `x` (the answer's x), and C's entries
    /// within the safe range (its largest column norm, which bounds every entry, at most half of
    /// [`SAFE_MAX`]: the half covers the rounding of the factor's column norms). False means only "not
    /// shown here".
    pub(crate) fn rows_verified(&mut self, x: ColRef<'_, f64>) -> bool {
        let (n, ma) = (self.n, self.ma);
        if !self.scan_x_valid || x.nrows() != n {
            return false;
        }
        // (Not r_max: its max skips a NaN. Written so that a NaN fails.)
        if !(0..n).all(|j| norm2(&self.objective.r[j * n..j * n + j + 1]) <= 0.5 * SAFE_MAX) {
            return false;
        }
        // Bit for bit the scan's x: a NaN in either fails.
        if (0..n).any(|j| x[j] != self.scan_x[j]) {
            return false;
        }
        for i in 0..ma {
            let s = self.ares[i];
            if s >= 0.0 {
                continue;
            }
            let nrm = self.a_row_norm(i);
            let allowed = self.feas_tol * (nrm + self.bvec[i].abs());
            if !(allowed.is_finite() && -s <= allowed) {
                return false;
            }
        }
        true
    }
}
