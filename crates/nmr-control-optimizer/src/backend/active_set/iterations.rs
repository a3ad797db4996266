//! The dual active-set iterations (step 3): from a dual-feasible start, add the most violated constraint,
//! dropping the active ones whose multipliers would turn negative, until none is violated, infeasibility is
//! proven, or the iteration limit is reached.

use super::pricing::AScan;
use super::tuning::{
    FACE_REFINEMENTS, IMAGE_ROUNDING, NEGLIGIBLE_MOVE, STEPS_WITHOUT_REFRESH, Y_VIOLATED_DIV,
};
use super::{ActiveSetSolver, Coords, Outcome};
use crate::Solution;
use crate::dense::simd::{axpy, dot};
use crate::dense::triangular::solve_upper;

/// The full step t2 = -sp / ||zy||^2 that makes a violated constraint (violation sp < 0) tight along its
/// remainder zy. The square of ||zy|| overflows for a row of norm near 1e155 (and underflows near 1e-155)
/// where the step itself is an ordinary number: a zero (or infinite) step would add the constraint without
/// reaching it, and x would leave the active face. Outside that range the quotient is taken in two
/// divisions; inside it, as one, so that the usual problems round as they always have.
#[inline]
pub(super) fn full_step(sp: f64, d2: f64) -> f64 {
    let d2sq = d2 * d2;
    if d2sq.is_finite() && d2sq >= f64::MIN_POSITIVE {
        -sp / d2sq
    } else {
        (-sp / d2) / d2
    }
}

impl ActiveSetSolver {
    /// The dual active-set iterations from a dual-feasible start (x optimal on the active set, u >= 0, just
    /// computed by solve_eqp_dual_feasible). On return x is current, whichever coordinates the iterations ran
    /// in.
    pub(super) fn iterate(&mut self, out: &mut Solution) -> Outcome {
        let n = self.n;
        // The caller has just computed x from the factor (solve_eqp_dual_feasible); x and u are refreshed
        // from it again only after more than STEPS_WITHOUT_REFRESH incremental steps.
        let mut refreshed_at = self.iterations;
        let mut first_scan = true;
        let mut refinements = FACE_REFINEMENTS;
        let outcome = 'run: loop {
            let found = self.most_violated();
            if first_scan {
                first_scan = false;
                if self.transformed.eligible
                    && found.is_some()
                    && self.a_scan != AScan::NonFinite
                    && self.count_violated() * Y_VIOLATED_DIV >= self.ma
                {
                    self.enter_y_space();
                }
            }
            let Some((p, mut sp)) = found else {
                if self.transformed.coords != Coords::X {
                    // The scan in y priced M y - b', whose rounding R_e's conditioning amplifies (1e5 and more
                    // with a Tikhonov term): the verdict is taken on A x - b, in x, where the iterations go on
                    // if a row is still violated there.
                    self.sync_x();
                    self.transformed.coords = Coords::X;
                    continue;
                }
                if self.iterations - refreshed_at <= STEPS_WITHOUT_REFRESH {
                    if self.refined_at_exit(true, &mut refinements) {
                        refreshed_at = self.iterations;
                        continue;
                    }
                    break 'run Outcome::Optimal;
                }
                // Recompute x from the factor to shed the drift of the incremental steps, then re-check,
                // unless the refresh dropped nothing and moved x by at most a hundredth of the violation
                // tolerance: |a . dx| <= ||a|| ||dx||, so no row or bound can then be violated by more than
                // 1.01 times the tolerance the scan just accepted.
                let before = self.iterations;
                self.sync_x();
                self.tmp2[..n].copy_from_slice(&self.x[..n]);
                self.solve_eqp_dual_feasible();
                if self.iterations == before {
                    let mut d2 = 0.0;
                    for (a, b) in self.x[..n].iter().zip(&self.tmp2[..n]) {
                        d2 += (a - b) * (a - b);
                    }
                    if d2.sqrt() <= NEGLIGIBLE_MOVE * self.feas_tol {
                        if self.refined_at_exit(false, &mut refinements) {
                            refreshed_at = self.iterations;
                            continue;
                        }
                        break 'run Outcome::Optimal;
                    }
                }
                refreshed_at = self.iterations;
                continue;
            };
            let mut up = 0.0;
            // Whether dv and zy still describe p against the current basis (carried over a drop).
            let mut dv_current = false;
            loop {
                if self.iterations >= self.max_iterations {
                    break 'run Outcome::IterationLimit;
                }
                let q = self.active.len();
                if !dv_current {
                    self.fill_dv(p);
                }
                let (mut dependent, d2) = self.dv_dependent();
                // r = R_act^{-1} d1
                self.rv[..q].copy_from_slice(&self.dv[..q]);
                solve_upper(&self.ra, n, q, &self.ra_inv[..q], &mut self.rv);
                let mut t1 = f64::INFINITY;
                let mut l = usize::MAX;
                for j in self.q_eq..q {
                    let rj = self.rv[j];
                    if rj > 0.0 {
                        let t = self.u[j] / rj;
                        if t < t1 {
                            t1 = t;
                            l = j;
                        }
                    }
                }
                // A dependent normal with no droppable multiplier proves infeasibility, but the test above
                // works on the images m = R_e^{-T} n, where R_e's conditioning (1e5 with a Tikhonov term) can
                // shrink an angle between independent normals below the tolerance. Such a claim is checked
                // on the normals themselves before it becomes a certificate.
                if dependent && t1 == f64::INFINITY && q < n && d2 > 0.0 && !self.spans_normal(p) {
                    if d2 <= IMAGE_ROUNDING * f64::EPSILON * self.dm {
                        // Independent normals whose images R_e^{-T} n differ by rounding only: R_e is too
                        // ill-conditioned for the factor to hold p apart from the active ones, and adding
                        // it would make Q's new column a copy of the old ones. No answer from this factor.
                        break 'run Outcome::NumericalFailure;
                    }
                    dependent = false;
                }
                let t2 = if dependent {
                    f64::INFINITY
                } else {
                    full_step(sp, d2)
                };
                let t = t1.min(t2);
                if t == f64::INFINITY {
                    self.sync_x();
                    if !self.certificate_significant(p, sp) {
                        // p's violation is rounding at an ill-conditioned vertex: p is accepted as met
                        // until the active set changes, and the scan goes on.
                        if self.accepted_at != self.iterations {
                            self.accepted.clear();
                            self.accepted_at = self.iterations;
                        }
                        self.accepted.push(p);
                        break;
                    }
                    self.certificate(p, out);
                    break 'run Outcome::Infeasible;
                }
                for j in 0..q {
                    self.u[j] -= t * self.rv[j];
                }
                up += t;
                if dependent {
                    self.u[l] = 0.0;
                    self.drop_from_factor_keeping(l, true);
                    dv_current = true;
                    self.iterations += 1;
                    continue;
                }
                if self.transformed.coords != Coords::X {
                    axpy(t, &self.zy[..n], &mut self.transformed.yv[..n]);
                    self.transformed.coords = Coords::YAhead;
                } else {
                    // The primal step direction z = R_e^{-1} zy.
                    self.zv[..n].copy_from_slice(&self.zy[..n]);
                    solve_upper(&self.re, n, n, &self.re_inv[..n], &mut self.zv);
                    axpy(t, &self.zv[..n], &mut self.x[..n]);
                }
                if t2 <= t1 {
                    self.add_to_factor(p);
                    self.u.push(up);
                    self.iterations += 1;
                    break;
                }
                self.u[l] = 0.0;
                self.drop_from_factor_keeping(l, true);
                dv_current = true;
                self.iterations += 1;
                sp = match self.ids().as_row(p) {
                    // (mv holds m_p: fill_dv(p) above.)
                    Some(i) if self.transformed.coords != Coords::X => {
                        dot(&self.mv[..n], &self.transformed.yv[..n]) - self.transformed.bp[i]
                    }
                    _ => {
                        self.sync_x();
                        let b = self.rhs(p);
                        self.ndot(p, &self.x) - b
                    }
                };
                if sp >= 0.0 {
                    break;
                }
            }
        };
        self.sync_x();
        self.transformed.coords = Coords::X;
        outcome
    }
}
