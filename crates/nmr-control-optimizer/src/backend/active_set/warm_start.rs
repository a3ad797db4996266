//! Building the initial active set (steps 3 and 5): the equalities first (a dependent one checked for
//! consistency), then the previous solve's active set.

use super::ActiveSetSolver;
use super::constraints::ConstraintId;
use crate::Constraint;
use crate::Solution;
use crate::dense::triangular::solve_upper;

/// The previous solve's active set (equalities left out) and the sizes (n, ma, me) it belongs to.
#[derive(Debug, Default)]
pub(super) struct WarmStart {
    pub(super) ids: Vec<ConstraintId>,
    pub(super) dims: Option<(usize, usize, usize)>,
}

impl ActiveSetSolver {
    /// Adds the equalities and the warm constraints to an empty factor. Returns whether a dependent equality
    /// is inconsistent with the earlier ones (then out.conflicting holds the certificate: that row and the
    /// equalities it combines).
    pub(super) fn build_active(&mut self, use_warm: bool, out: &mut Solution) -> bool {
        let (n, me, ids) = (self.n, self.me, self.ids());
        let mut bad = false;
        for i in 0..me {
            let id = ids.equality(i);
            self.fill_dv(id);
            let (mut dep, d2) = self.dv_dependent();
            // As in `iterate`: a dependence seen through R_e^{-T} is confirmed on the normals themselves.
            if dep && self.active.len() < n && d2 > 0.0 && !self.spans_normal(id) {
                dep = false;
            }
            self.eq_dep[i] = dep;
            if dep {
                let q = self.active.len();
                self.rv[..q].copy_from_slice(&self.dv[..q]);
                solve_upper(&self.ra, n, q, &self.ra_inv[..q], &mut self.rv);
                let mut comb = 0.0;
                let mut scale = self.fvec[i].abs() + self.enorm[i];
                for j in 0..q {
                    // (Only equalities are active yet.)
                    let Constraint::Equality(e) = ids.kind(self.active[j]) else {
                        unreachable!("an inequality before the equalities")
                    };
                    let fj = self.fvec[e];
                    comb += self.rv[j] * fj;
                    scale += (self.rv[j] * fj).abs();
                }
                if (self.fvec[i] - comb).abs() > self.feas_tol * scale && !bad {
                    bad = true;
                    if out.conflicting.is_empty() {
                        self.certificate(id, out);
                    }
                }
            } else {
                self.add_to_factor(id);
                self.u.push(0.0);
            }
        }
        self.q_eq = self.active.len();
        if use_warm {
            for w in 0..self.warm.ids.len() {
                let id = self.warm.ids[w];
                // (An equality is never kept in the warm start; a bound may have become infinite.)
                let skip = self.is_active[id.index()]
                    || match ids.kind(id) {
                        Constraint::Inequality(_) => false,
                        Constraint::Lower(j) => self.lo[j] == f64::NEG_INFINITY,
                        Constraint::Upper(j) => self.hi[j] == f64::INFINITY,
                        Constraint::Equality(_) => true,
                    };
                if skip {
                    continue;
                }
                if self.active.len() >= n {
                    break;
                }
                self.fill_dv(id);
                let (dep, _) = self.dv_dependent();
                if !dep {
                    self.add_to_factor(id);
                    self.u.push(0.0);
                }
            }
        }
        bad
    }
}
