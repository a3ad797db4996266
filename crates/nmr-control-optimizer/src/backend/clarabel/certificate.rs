//! Contradictions: naming the rows of Clarabel's infeasibility certificate.

use faer::MatRef;

use super::ClarabelSolver;
use crate::{Constraint, ProblemRef, Solution, Status};

/// Relative threshold on a dual of the infeasibility certificate for its row to be named.
pub(super) const CERTIFICATE_TOLERANCE: f64 = 1e-7;

impl ClarabelSolver {
    /// Names the rows of Clarabel's infeasibility certificate (and the equality rows of a least-squares
    /// residual certificate when the equalities alone are contradictory).
    ///
    /// An interior-point certificate y (K^T y = 0, b^T y < 0 in Clarabel's form) is dense: rows that play no
    /// part carry tiny duals. The rows whose weighted dual y_i ||k_i|| is above 1e-5 of the largest are named
    /// when that pruned certificate is still valid (its residual ||sum y_i k_i|| below 1e-6 of
    /// sum |y_i| ||k_i|| and its b^T y still negative), otherwise every row above 1e-7 of the largest.
    /// Turns `out` into a proven contradiction: Clarabel's infeasibility certificate z names the rows, x is
    /// zero, and the status says whether the equalities were contradictory too (`eq`, their projection, is
    /// there).
    pub(super) fn report_contradiction(
        &self,
        p: ProblemRef<'_>,
        z: &[f64],
        eq: Option<&(Vec<f64>, Vec<f64>)>,
        iterations: usize,
        out: &mut Solution,
    ) {
        out.reset(p.num_vars(), p.a.nrows(), p.e.nrows());
        out.iterations = iterations;
        out.status = if eq.is_some() {
            Status::ContradictoryBoth
        } else {
            Status::ContradictoryInequalities
        };
        self.certificate(p, z, eq.map(|e| &e.1[..]), out);
        out.objective = p.objective(out.x.as_ref());
    }

    pub(super) fn certificate(
        &self,
        p: ProblemRef<'_>,
        z: &[f64],
        eq_residual: Option<&[f64]>,
        out: &mut Solution,
    ) {
        let n = p.num_vars();
        let (me, ma) = (p.e.nrows(), p.a.nrows());
        // Every stacked row: (constraint, dual, row norm, whether its dual may be negative).
        let mut rows: Vec<(Constraint, f64, f64, bool)> = Vec::with_capacity(z.len());
        let norm = |m: MatRef<'_, f64>, i: usize| -> f64 {
            (0..m.ncols())
                .map(|j| m[(i, j)].powi(2))
                .sum::<f64>()
                .sqrt()
        };
        for i in 0..me {
            rows.push((Constraint::Equality(i), z[i], norm(p.e, i), true));
        }
        for i in 0..ma {
            rows.push((Constraint::Inequality(i), z[me + i], norm(p.a, i), false));
        }
        let mut k = me + ma;
        for j in 0..n {
            if p.lower[j].is_finite() {
                rows.push((Constraint::Lower(j), z[k], 1.0, false));
                k += 1;
            }
        }
        for j in 0..n {
            if p.upper[j].is_finite() {
                rows.push((Constraint::Upper(j), z[k], 1.0, false));
                k += 1;
            }
        }
        let weight = |r: &(Constraint, f64, f64, bool)| {
            if r.3 {
                r.1.abs() * r.2
            } else {
                r.1.max(0.0) * r.2
            }
        };
        let wmax = rows.iter().map(weight).fold(0.0f64, f64::max);
        // The residual and b^T y of the certificate restricted to rows with weight above `t`.
        let check = |t: f64| -> bool {
            let mut res = vec![0.0; n];
            let mut total = 0.0;
            let mut by = 0.0;
            for r in rows.iter().filter(|r| weight(r) > t) {
                let y = r.1;
                total += y.abs() * r.2;
                match r.0 {
                    Constraint::Equality(i) => {
                        for (j, rj) in res.iter_mut().enumerate() {
                            *rj += y * p.e[(i, j)];
                        }
                        by += y * p.f[i];
                    }
                    Constraint::Inequality(i) => {
                        for (j, rj) in res.iter_mut().enumerate() {
                            *rj -= y * p.a[(i, j)];
                        }
                        by -= y * p.b[i];
                    }
                    Constraint::Lower(j) => {
                        res[j] -= y;
                        by -= y * p.lower[j];
                    }
                    Constraint::Upper(j) => {
                        res[j] += y;
                        by += y * p.upper[j];
                    }
                }
            }
            let rmax = res.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            rmax <= 1e-6 * total && by < 0.0
        };
        let t = if check(1e-5 * wmax) {
            1e-5 * wmax
        } else {
            CERTIFICATE_TOLERANCE * wmax
        };
        if let Some(r) = eq_residual {
            let rmax = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            out.conflicting.extend(
                (0..me)
                    .filter(|&i| r[i].abs() > CERTIFICATE_TOLERANCE * rmax)
                    .map(Constraint::Equality),
            );
        }
        for r in rows.iter().filter(|r| weight(r) > t) {
            if !out.conflicting.contains(&r.0) {
                out.conflicting.push(r.0);
            }
        }
    }
}
