//! The proof of infeasibility (step 4): a violated constraint whose normal the active normals span with
//! no multiplier that can shrink, the check that the proof exceeds its own rounding, and the certificate written
//! to the solution.

use super::ActiveSetSolver;
use super::constraints::ConstraintId;
use super::tuning::{CERTIFICATE_MEMBER, CERTIFICATE_ROUNDING};
use crate::Solution;
use crate::dense::simd::norm2;

impl ActiveSetSolver {
    /// Whether the certificate for the violated constraint p (violation sp < 0 at x, rv holding
    /// n_p = sum_j r_j n_j over the active set) proves more than its own rounding error.
    ///
    /// The active constraints hold on the face, so the combination fixes n_p . x there at sum_j r_j rhs_j, and
    /// the certificate's own measure of the violation is sc = sum_j r_j rhs_j - rhs_p, which needs no x. Both
    /// it and sp must exceed their rounding:
    /// - sc carries an error of about EPSILON (|rhs_p| + sum_j |r_j rhs_j|). At a degenerate vertex (three
    ///   constraints through one point in the plane) it is zero up to that, while sp can be 2e-10: x is the
    ///   vertex recomputed from an unconstrained optimum 4.5e5 away (C with condition 1.3e6), and the
    ///   cancellation leaves x that far off.
    /// - sp carries an error of about EPSILON (||n_p|| ||x|| + |b_p| + sum_j |r_j| (||n_j|| ||x|| + |rhs_j|))
    ///   from the combination's large coefficients at an ill-conditioned vertex.
    pub(super) fn certificate_significant(&mut self, p: ConstraintId, sp: f64) -> bool {
        let xn = norm2(&self.x[..self.n]);
        let mut scale = self.normal_norm(p) * xn + self.rhs(p).abs();
        let mut sc = -self.rhs(p);
        let mut sc_scale = self.rhs(p).abs();
        for j in 0..self.active.len() {
            let id = self.active[j];
            let rj = self.rv[j];
            scale += rj.abs() * (self.normal_norm(id) * xn + self.rhs(id).abs());
            let t = rj * self.rhs(id);
            sc += t;
            sc_scale += t.abs();
        }
        let rounding = CERTIFICATE_ROUNDING * f64::EPSILON;
        -sp > rounding * scale && -sc > rounding * sc_scale
    }

    /// Whether constraint id has been accepted as met on the current active set.
    pub(super) fn is_accepted(&self, id: ConstraintId) -> bool {
        self.accepted_at == self.iterations && self.accepted.contains(&id)
    }

    /// Fills out.conflicting for the violated constraint p whose normal is sum_j r_j n_j over the active set
    /// with r_j <= 0 for every active inequality (rv holds r).
    pub(super) fn certificate(&self, p: ConstraintId, out: &mut Solution) {
        out.conflicting.clear();
        let ids = self.ids();
        out.conflicting.push(ids.kind(p));
        let q = self.active.len();
        let rmax = self.rv[..q].iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for j in 0..q {
            if self.rv[j].abs() > CERTIFICATE_MEMBER * rmax {
                out.conflicting.push(ids.kind(self.active[j]));
            }
        }
    }
}
