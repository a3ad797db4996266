//! Clarabel's duals as the crate's multipliers, and the active set read from them.

use super::residuals::row_slack;
use super::{ACTIVE_TOLERANCE, ClarabelSolver};
use crate::{Constraint, ProblemRef, Settings, Solution};

impl ClarabelSolver {
    /// Maps Clarabel's duals (stacked E rows, `extra` rows, A rows, lower rows, upper rows) to the crate's
    /// multipliers.
    pub(super) fn multipliers(
        &self,
        p: ProblemRef<'_>,
        z: &[f64],
        extra: usize,
        out: &mut Solution,
    ) {
        let n = p.num_columns();
        let (me, ma) = (p.e.nrows(), p.a.nrows());
        for i in 0..me {
            out.equality_multipliers[i] = -z[i];
        }
        for i in 0..ma {
            out.inequality_multipliers[i] = z[me + extra + i].max(0.0);
        }
        let mut k = me + extra + ma;
        for j in 0..n {
            if p.lower[j].is_finite() {
                out.bound_multipliers[j] += z[k].max(0.0);
                k += 1;
            }
        }
        for j in 0..n {
            if p.upper[j].is_finite() {
                out.bound_multipliers[j] -= z[k].max(0.0);
                k += 1;
            }
        }
    }

    /// Active rows at out.x: equalities, then inequalities and bounds with a small slack or a clearly
    /// positive multiplier. Multipliers of inactive rows are set to zero.
    pub(super) fn active_set(&self, p: ProblemRef<'_>, s: &Settings, out: &mut Solution) {
        let n = p.num_columns();
        let tol = ACTIVE_TOLERANCE.max(s.feasibility_tolerance);
        let lmax = (0..p.a.nrows())
            .map(|i| out.inequality_multipliers[i])
            .chain((0..n).map(|j| out.bound_multipliers[j].abs()))
            .fold(0.0f64, f64::max);
        let mtol = 1e-6 * (1.0 + lmax);
        out.active_set
            .extend((0..p.e.nrows()).map(Constraint::Equality));
        for i in 0..p.a.nrows() {
            let slack = row_slack(p.a, p.b[i], i, &out.x);
            if slack <= tol * (1.0 + p.b[i].abs()) || out.inequality_multipliers[i] > mtol {
                out.active_set.push(Constraint::Inequality(i));
            } else {
                out.inequality_multipliers[i] = 0.0;
            }
        }
        for j in 0..n {
            let x = out.x[j];
            let (lo, hi) = (p.lower[j], p.upper[j]);
            let nu = out.bound_multipliers[j];
            let lo_active = lo.is_finite() && (x - lo <= tol * (1.0 + lo.abs()) || nu > mtol);
            let hi_active = hi.is_finite() && (hi - x <= tol * (1.0 + hi.abs()) || nu < -mtol);
            if lo_active {
                out.active_set.push(Constraint::Lower(j));
            }
            if hi_active {
                out.active_set.push(Constraint::Upper(j));
            }
            if !lo_active && !hi_active {
                out.bound_multipliers[j] = 0.0;
            }
        }
    }
}
