//! Small residuals and counts on the original data: row slacks, the stationarity residual, cone rows.

use faer::{Col, MatRef};

use super::subspaces::row_norm;
use crate::{ProblemRef, Solution};

/// The number of rows in the nonnegative cone: inequalities and finite bounds.
pub(super) fn cone_rows(p: ProblemRef<'_>) -> usize {
    let n = p.num_columns();
    p.a.nrows()
        + (0..n).filter(|&j| p.lower[j].is_finite()).count()
        + (0..n).filter(|&j| p.upper[j].is_finite()).count()
}

pub(super) fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Normalised slack of inequality row i at z (negative when violated).
pub(super) fn row_slack(m: MatRef<'_, f64>, rhs: f64, i: usize, z: &Col<f64>) -> f64 {
    let mut r = -rhs;
    let mut nrm = 0.0;
    for j in 0..m.ncols() {
        r += m[(i, j)] * z[j];
        nrm += m[(i, j)] * m[(i, j)];
    }
    if nrm > 0.0 { r / nrm.sqrt() } else { r }
}

/// The stationarity residual ||C^T (C z - d) - A^T lambda - E^T mu - nu||_inf and the scale it is judged on.
pub(super) fn stationarity(p: ProblemRef<'_>, out: &Solution) -> (f64, f64) {
    let n = p.num_columns();
    let mut r: Vec<f64> = vec![0.0; p.c.nrows()];
    for (i, ri) in r.iter_mut().enumerate() {
        *ri = -p.d[i];
        for j in 0..n {
            *ri += p.c[(i, j)] * out.x[j];
        }
    }
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 1.0;
    for j in 0..n {
        let mut g = 0.0;
        for (i, ri) in r.iter().enumerate() {
            g += p.c[(i, j)] * ri;
        }
        let mut h = out.bound_multipliers[j];
        for i in 0..p.a.nrows() {
            h += p.a[(i, j)] * out.inequality_multipliers[i];
        }
        for i in 0..p.e.nrows() {
            h += p.e[(i, j)] * out.equality_multipliers[i];
        }
        scale = scale.max(g.abs()).max(h.abs());
        worst = worst.max((g - h).abs());
    }
    (worst, scale)
}

/// The scale of the constraints' right-hand sides as a power of two: the largest distance of a row's
/// hyperplane from the origin (|b_i| / ||a_i||, |f_i| / ||e_i||, |bound|), rounded to the nearest power of
/// two, or 1 when there is none (or it is not a normal number).
pub(super) fn rhs_scale(p: ProblemRef<'_>) -> f64 {
    let mut scale: f64 = 0.0;
    let mut reach = |rhs: f64, norm: f64| {
        if norm > 0.0 && rhs.is_finite() {
            scale = scale.max(rhs.abs() / norm);
        }
    };
    for i in 0..p.a.nrows() {
        reach(p.b[i], row_norm(p.a, i));
    }
    for i in 0..p.e.nrows() {
        reach(p.f[i], row_norm(p.e, i));
    }
    for j in 0..p.num_columns() {
        reach(p.lower[j], 1.0);
        reach(p.upper[j], 1.0);
    }
    if !scale.is_normal() {
        return 1.0;
    }
    2f64.powi(scale.log2().round() as i32)
}
