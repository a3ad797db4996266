//! Building the initial active set (steps 3 and 5): the equalities first (a dependent one checked for
//! consistency), then the previous solve's active set.

use super::ActiveSetSolver;
use crate::Solution;
use crate::dense::triangular::solve_upper;

impl ActiveSetSolver {
    /// Adds the equalities and the warm constraints to an empty factor. Returns whether a dependent equality
    /// is inconsistent with the earlier ones (then out.conflicting holds the certificate: that row and the
    /// equalities it combines).
    pub(super) fn build_active(&mut self, use_warm: bool, out: &mut Solution) -> bool {
        let (n, ma, me) = (self.n, self.ma, self.me);
        let mut bad = false;
        for i in 0..me {
            let id = ma + 2 * n + i;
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
                    let fj = self.fvec[self.active[j] - ma - 2 * n];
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
            for w in 0..self.warm.len() {
                let id = self.warm[w];
                if id >= ma + 2 * n || self.is_active[id] {
                    continue;
                }
                if id >= ma && id < ma + n && self.lo[id - ma] == f64::NEG_INFINITY {
                    continue;
                }
                if id >= ma + n && self.hi[id - ma - n] == f64::INFINITY {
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
