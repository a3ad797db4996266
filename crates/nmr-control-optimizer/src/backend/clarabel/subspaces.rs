//! The subspaces the backend needs from thin SVDs: the range of E (for contradictory equalities) and the
//! row space of a rank-deficient C (for the minimum-norm stage).

use faer::{Mat, MatRef};

use crate::{ProblemRef, Settings};

/// The least-squares consistency of E z = f: `None` when consistent, else the projection of f onto range(E)
/// and the residual f - projection.
pub(super) fn equality_projection(p: ProblemRef<'_>, s: &Settings) -> Option<(Vec<f64>, Vec<f64>)> {
    let me = p.e.nrows();
    if me == 0 {
        return None;
    }
    let n = p.num_vars();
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
