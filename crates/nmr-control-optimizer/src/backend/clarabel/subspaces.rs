//! The subspaces the backend needs from thin SVDs: the range of E (for contradictory equalities) and the
//! row space of a rank-deficient C (for the minimum-norm stage).

use faer::{Mat, MatRef};

use crate::{ProblemRef, Settings};

/// The least-squares consistency of E z = f: `None` when consistent, else the projection of f onto range(E)
/// and the residual f - projection (the projection unweighted, so that z minimises ||E z - f||).
///
/// Rows of full row rank are consistent whatever f is. That is decided first on the rows normalised (row i
/// divided by ||e_i||): the rank decision compares singular values with the largest one, and a row scaled far
/// above the others (1e90 beside 1) would otherwise make the others look like rounding and their right-hand
/// sides like a contradiction.
pub(super) fn equality_projection(p: ProblemRef<'_>, s: &Settings) -> Option<(Vec<f64>, Vec<f64>)> {
    let me = p.e.nrows();
    if me == 0 {
        return None;
    }
    let n = p.num_columns();
    if full_row_rank(p.e, s.rank_tolerance) {
        return None;
    }
    let mut proj = vec![0.0; me];
    if n > 0 {
        let svd = p.e.thin_svd().ok()?;
        let (u, sv) = (svd.U(), svd.S().column_vector());
        let smax = (0..sv.nrows()).map(|k| sv[k]).fold(0.0, f64::max);
        for k in 0..sv.nrows() {
            if smax > 0.0 && sv[k] > s.rank_tolerance * smax {
                let mut dot = 0.0;
                for i in 0..me {
                    dot += u[(i, k)] * p.f[i];
                }
                for (i, pi) in proj.iter_mut().enumerate() {
                    *pi += u[(i, k)] * dot;
                }
            }
        }
    }
    let residual: Vec<f64> = (0..me).map(|i| p.f[i] - proj[i]).collect();
    let mut scale: f64 = 1.0;
    let mut worst: f64 = 0.0;
    for i in 0..me {
        let nrm = (0..n).map(|j| p.e[(i, j)].powi(2)).sum::<f64>().sqrt();
        let nrm = if nrm > 0.0 { nrm } else { 1.0 };
        scale = scale.max(p.f[i].abs() / nrm);
        worst = worst.max(residual[i].abs() / nrm);
    }
    if worst > 1e3 * s.feasibility_tolerance * scale {
        Some((proj, residual))
    } else {
        None
    }
}

/// Whether the rows of m, each normalised to unit length, are linearly independent (no singular value below
/// `rank_tol` times the largest). Zero rows make it false.
fn full_row_rank(m: MatRef<'_, f64>, rank_tol: f64) -> bool {
    let (rows, n) = (m.nrows(), m.ncols());
    if rows > n {
        return false;
    }
    let mut norms = Vec::with_capacity(rows);
    for i in 0..rows {
        let v = row_norm(m, i);
        if !(v > 0.0 && v.is_finite()) {
            return false;
        }
        norms.push(v);
    }
    let normalised = Mat::from_fn(rows, n, |i, j| m[(i, j)] / norms[i]);
    let Ok(sv) = normalised.singular_values() else {
        return false;
    };
    let smax = sv.iter().fold(0.0, |a: f64, &v| a.max(v));
    sv.len() == rows && sv.iter().all(|&v| v > rank_tol * smax)
}

/// The rank-r row space of C: V_r^T (r x n), or `None` when C has full column rank.
pub(super) fn deficient_row_space(c: MatRef<'_, f64>, s: &Settings) -> Option<Mat<f64>> {
    let n = c.ncols();
    if c.nrows() == 0 {
        return Some(Mat::zeros(0, n));
    }
    let svd = c.thin_svd().ok()?;
    let (v, sv) = (svd.V(), svd.S().column_vector());
    let smax = (0..sv.nrows()).map(|k| sv[k]).fold(0.0, f64::max);
    let keep: Vec<usize> = (0..sv.nrows())
        .filter(|&k| smax > 0.0 && sv[k] > s.rank_tolerance * smax)
        .collect();
    if keep.len() >= n {
        return None;
    }
    Some(Mat::from_fn(keep.len(), n, |r, j| v[(j, keep[r])]))
}

/// The Euclidean norm of row i of m, without overflow or underflow for entries of any finite size.
pub(super) fn row_norm(m: MatRef<'_, f64>, i: usize) -> f64 {
    let amax = (0..m.ncols()).map(|j| m[(i, j)].abs()).fold(0.0, f64::max);
    if amax == 0.0 || !amax.is_finite() {
        return amax;
    }
    amax * (0..m.ncols())
        .map(|j| (m[(i, j)] / amax).powi(2))
        .sum::<f64>()
        .sqrt()
}
