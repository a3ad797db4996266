//! Contradictions: naming the rows of Clarabel's infeasibility certificate.

use faer::MatRef;

use super::ClarabelSolver;
use crate::{Constraint, ProblemRef, Solution, Status};

/// Relative threshold on a dual of the infeasibility certificate for its row to be named.
pub(super) const CERTIFICATE_TOLERANCE: f64 = 1e-7;

/// A certificate is believed when its Farkas radius (see [`farkas_radius`]) is this many times the distance
/// of the farthest row's hyperplane from the origin: it then rules out every point that far beyond the data's
/// own scale. The certificates of genuinely infeasible problems clear it by orders of magnitude; the false
/// ones Clarabel has been seen to return after a single iteration, with right-hand sides of very different
/// sizes, are about at that scale (they rule out nothing beyond the rows' own distances).
const FARKAS_MARGIN: f64 = 1e4;

impl ClarabelSolver {
    /// Turns `out` into a proven contradiction when Clarabel's infeasibility certificate z holds on the
    /// original data (its Farkas radius is at least [`FARKAS_MARGIN`] times the data's scale): z names the
    /// rows, x is zero, and the status says whether the equalities were contradictory too (`eq`, their
    /// projection, is there). Returns false, with `out` untouched, when the certificate does not hold: the
    /// caller then treats the claim as unproven (another tuning, the feasibility LP, or the iteration limit).
    pub(super) fn report_contradiction(
        &self,
        p: ProblemRef<'_>,
        z: &[f64],
        eq: Option<&(Vec<f64>, Vec<f64>)>,
        iterations: usize,
        out: &mut Solution,
    ) -> bool {
        let f: Vec<f64> = match eq {
            Some((proj, _)) => proj.clone(),
            None => (0..p.f.nrows()).map(|i| p.f[i]).collect(),
        };
        let (radius, scale) = farkas_radius(p, &f, z);
        if radius <= FARKAS_MARGIN * scale {
            return false;
        }
        out.reset(p.num_columns(), p.a.nrows(), p.e.nrows());
        out.iterations = iterations;
        out.status = if eq.is_some() {
            Status::ContradictoryBoth
        } else {
            Status::ContradictoryInequalities
        };
        self.certificate(p, z, eq.map(|e| &e.1[..]), out);
        out.objective = p.objective(out.x.as_ref());
        true
    }

    /// Names the rows of Clarabel's infeasibility certificate (and the equality rows of a least-squares
    /// residual certificate when the equalities alone are contradictory).
    ///
    /// An interior-point certificate y (K^T y = 0, b^T y < 0 in Clarabel's form) is dense: rows that play no
    /// part carry tiny duals. The rows whose weighted dual y_i ||k_i|| is above 1e-5 of the largest are named
    /// when that pruned certificate is still valid (its residual ||sum y_i k_i|| below 1e-6 of
    /// sum |y_i| ||k_i|| and its b^T y still negative), otherwise every row above 1e-7 of the largest.
    pub(super) fn certificate(
        &self,
        p: ProblemRef<'_>,
        z: &[f64],
        eq_residual: Option<&[f64]>,
        out: &mut Solution,
    ) {
        let n = p.num_columns();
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

/// How strongly Clarabel's dual vector `z` (stacked E rows, A rows, lower rows, upper rows, in Clarabel's
/// form K z + s = h) proves the rows of `p` (equalities' right-hand side `f`) infeasible, measured on the
/// original data: the radius rho = -h^T y / ||K^T y||_inf, with y the duals of the nonnegative cone clipped
/// at zero. Every point that satisfies the rows has ||x||_1 >= rho (y^T s >= 0 gives (K^T y)^T x <= h^T y),
/// so a large radius proves the claim for every point of a plausible size, and a radius of zero (h^T y >= 0)
/// proves nothing. Returns rho and the scale it is judged against: the largest distance of a row's
/// hyperplane from the origin, |h_i| / ||k_i||.
pub(super) fn farkas_radius(p: ProblemRef<'_>, f: &[f64], z: &[f64]) -> (f64, f64) {
    let n = p.num_columns();
    let (me, ma) = (p.e.nrows(), p.a.nrows());
    let mut r = vec![0.0; n];
    let mut hy = 0.0;
    let mut scale: f64 = 0.0;
    let mut reach = |rhs: f64, norm: f64| {
        if norm > 0.0 {
            scale = scale.max(rhs.abs() / norm);
        }
    };
    for i in 0..me {
        let y = z[i];
        let mut nrm = 0.0;
        for (j, rj) in r.iter_mut().enumerate() {
            *rj += y * p.e[(i, j)];
            nrm += p.e[(i, j)].powi(2);
        }
        hy += y * f[i];
        reach(f[i], nrm.sqrt());
    }
    for i in 0..ma {
        let y = z[me + i].max(0.0);
        let mut nrm = 0.0;
        for (j, rj) in r.iter_mut().enumerate() {
            *rj -= y * p.a[(i, j)];
            nrm += p.a[(i, j)].powi(2);
        }
        hy -= y * p.b[i];
        reach(p.b[i], nrm.sqrt());
    }
    let mut k = me + ma;
    for j in 0..n {
        if p.lower[j].is_finite() {
            let y = z[k].max(0.0);
            r[j] -= y;
            hy -= y * p.lower[j];
            reach(p.lower[j], 1.0);
            k += 1;
        }
    }
    for j in 0..n {
        if p.upper[j].is_finite() {
            let y = z[k].max(0.0);
            r[j] += y;
            hy += y * p.upper[j];
            reach(p.upper[j], 1.0);
            k += 1;
        }
    }
    let rmax = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let radius = if hy >= 0.0 || !hy.is_finite() {
        0.0
    } else if rmax == 0.0 {
        f64::INFINITY
    } else {
        -hy / rmax
    };
    (radius, scale)
}
