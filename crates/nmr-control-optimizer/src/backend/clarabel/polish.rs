//! The polish: the exact solution on the face Clarabel's iterate points to, taken when it is a verified KKT
//! point (see the parent module's docs, Polish).

use faer::{Col, Mat, MatRef};

use super::residuals::{all_finite, row_slack};
use crate::{ProblemRef, Settings, Solution};

/// The row kinds held as equalities by the polish.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Held {
    Eq(usize),
    Ineq(usize),
    Lower(usize),
    Upper(usize),
}

/// Pseudo-inverse solve: the minimum-norm least-squares solution of M v = r (singular values below
/// `rank_tol` times the larger of the largest one and `scale` dropped: `scale` is the size of the matrix M
/// derives from, so that an M of rounding noise counts as zero), and the orthonormal basis of null(M)
/// (n x (n - rank)).
pub(super) fn pinv_solve(
    m: MatRef<'_, f64>,
    r: &[f64],
    rank_tol: f64,
    scale: f64,
) -> Option<(Vec<f64>, Mat<f64>)> {
    let (rows, n) = (m.nrows(), m.ncols());
    if n == 0 {
        return Some((vec![], Mat::zeros(0, 0)));
    }
    if rows == 0 {
        return Some((vec![0.0; n], Mat::identity(n, n)));
    }
    // The full V is needed for the null space: pad M with zero rows when it is wide.
    let padded;
    let mm = if rows < n {
        padded = Mat::from_fn(n, n, |i, j| if i < rows { m[(i, j)] } else { 0.0 });
        padded.as_ref()
    } else {
        m
    };
    let svd = mm.thin_svd().ok()?;
    let (u, sv, v) = (svd.U(), svd.S().column_vector(), svd.V());
    let smax = (0..sv.nrows()).map(|k| sv[k]).fold(scale, f64::max);
    let mut x = vec![0.0; n];
    let mut null = Vec::new();
    for k in 0..sv.nrows() {
        if smax > 0.0 && sv[k] > rank_tol * smax {
            let mut dot = 0.0;
            for i in 0..rows {
                dot += u[(i, k)] * r[i];
            }
            let c = dot / sv[k];
            for (j, xj) in x.iter_mut().enumerate() {
                *xj += v[(j, k)] * c;
            }
        } else {
            null.push(k);
        }
    }
    let nb = Mat::from_fn(n, null.len(), |j, c| v[(j, null[c])]);
    if !all_finite(&x) {
        return None;
    }
    Some((x, nb))
}

/// Solves min ||C z - d||^2 subject to the held rows as equalities; returns z (minimum norm on that face)
/// the multipliers of the held rows and the relative stationarity residual ||g - W^T y|| / (1 + ||g||).
pub(super) fn face_solve(
    p: ProblemRef<'_>,
    held: &[Held],
    rank_tol: f64,
) -> Option<(Col<f64>, Vec<f64>, f64)> {
    let n = p.num_columns();
    let k = held.len();
    let w = Mat::from_fn(k, n, |i, j| match held[i] {
        Held::Eq(r) => p.e[(r, j)],
        Held::Ineq(r) => p.a[(r, j)],
        Held::Lower(c) | Held::Upper(c) => {
            if c == j {
                1.0
            } else {
                0.0
            }
        }
    });
    let rhs: Vec<f64> = held
        .iter()
        .map(|h| match *h {
            Held::Eq(r) => p.f[r],
            Held::Ineq(r) => p.b[r],
            Held::Lower(c) => p.lower[c],
            Held::Upper(c) => p.upper[c],
        })
        .collect();
    // Rows normalised (badly scaled rows must not look rank deficient).
    let scale: Vec<f64> = (0..k)
        .map(|i| {
            let nrm = (0..n).map(|j| w[(i, j)].powi(2)).sum::<f64>().sqrt();
            if nrm > 0.0 { 1.0 / nrm } else { 1.0 }
        })
        .collect();
    let w = Mat::from_fn(k, n, |i, j| w[(i, j)] * scale[i]);
    let rhs: Vec<f64> = (0..k).map(|i| rhs[i] * scale[i]).collect();
    let (zp, nb) = pinv_solve(w.as_ref(), &rhs, rank_tol, 1.0)?;
    let zp = Col::from_fn(n, |j| zp[j]);
    // u = (C N)^+ (d - C zp).
    let cn = p.c * &nb;
    let czp = p.c * &zp;
    let res: Vec<f64> = (0..p.c.nrows()).map(|i| p.d[i] - czp[i]).collect();
    let cscale = (0..n)
        .map(|j| {
            (0..p.c.nrows())
                .map(|i| p.c[(i, j)].powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max);
    let (u, _) = pinv_solve(cn.as_ref(), &res, rank_tol, cscale)?;
    let u = Col::from_fn(nb.ncols(), |c| u[c]);
    let z = &zp + &nb * &u;
    // Multipliers: W^T y = C^T (C z - d).
    let r = p.c * &z - p.d;
    let g = p.c.transpose() * &r;
    let wt = w.transpose().to_owned();
    let gv: Vec<f64> = (0..n).map(|j| g[j]).collect();
    let (y, _) = pinv_solve(wt.as_ref(), &gv, rank_tol, 1.0)?;
    if !all_finite(&y) || z.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let yc = Col::from_fn(k, |i| y[i]);
    let back = &wt * &yc;
    let gmax = gv.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let stat = (0..n)
        .map(|j| (gv[j] - back[j]).abs())
        .fold(0.0f64, f64::max)
        / (1.0 + gmax);
    let y = (0..k).map(|i| y[i] * scale[i]).collect();
    Some((z, y, stat))
}

/// Replaces out.x (and the multipliers) by the exact solution on the face Clarabel found, when that is a
/// verified KKT point at least as good. See the module docs.
pub(super) fn polish(p: ProblemRef<'_>, s: &Settings, out: &mut Solution) -> bool {
    let n = p.num_columns();
    let tol_act = 1e-6;
    let lmax = (0..p.a.nrows())
        .map(|i| out.inequality_multipliers[i])
        .chain((0..n).map(|j| out.bound_multipliers[j].abs()))
        .fold(0.0f64, f64::max);
    let mtol = 1e-6 * (1.0 + lmax);
    let base: Vec<Held> = (0..p.e.nrows()).map(Held::Eq).collect();
    let mut by_slack = base.clone();
    let mut by_mult = base;
    for i in 0..p.a.nrows() {
        let slack = row_slack(p.a, p.b[i], i, &out.x);
        let strong = out.inequality_multipliers[i] > mtol;
        if strong || slack <= tol_act * (1.0 + p.b[i].abs()) {
            by_slack.push(Held::Ineq(i));
        }
        if strong {
            by_mult.push(Held::Ineq(i));
        }
    }
    for j in 0..n {
        let (x, lo, hi, nu) = (out.x[j], p.lower[j], p.upper[j], out.bound_multipliers[j]);
        if lo.is_finite() {
            if nu > mtol || x - lo <= tol_act * (1.0 + lo.abs()) {
                by_slack.push(Held::Lower(j));
            }
            if nu > mtol {
                by_mult.push(Held::Lower(j));
            }
        }
        if hi.is_finite() {
            if nu < -mtol || hi - x <= tol_act * (1.0 + hi.abs()) {
                by_slack.push(Held::Upper(j));
            }
            if nu < -mtol {
                by_mult.push(Held::Upper(j));
            }
        }
    }
    let current = p.objective(out.x.as_ref());
    let feas = 10.0 * s.feasibility_tolerance;
    let budget = 2 * (p.a.nrows() + n) + 2;
    let mut attempts = 0;
    let mut queue = vec![by_mult, by_slack];
    while let Some(held) = queue.pop() {
        attempts += 1;
        if attempts > budget {
            break;
        }
        let Some((z, y, stat)) = face_solve(p, &held, s.rank_tolerance) else {
            continue;
        };
        // A held row that is violated means the held rows are inconsistent (W rank deficient and w outside
        // its range, e.g. more rows than a duplicated column leaves room for): the face's point is a
        // least-squares compromise and its multipliers mean nothing. The held row farthest from active at
        // Clarabel's point is released (holding the violated row twice would only reweight it). Otherwise a
        // held row of the wrong sign is released (one at a time) and the face solved again; a violated row is
        // held next.
        let violated = most_violated(p, &z, feas);
        let ymax = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let sign_tol = 1e-9 * (1.0 + ymax);
        let wrong = held.iter().zip(&y).position(|(h, &v)| match h {
            Held::Eq(_) => false,
            Held::Ineq(_) | Held::Lower(_) => v < -sign_tol,
            Held::Upper(_) => v > sign_tol,
        });
        let release = match violated {
            Some(v) if held.contains(&v) => match loosest(p, &held, v, &out.x) {
                Some(r) => Some(r),
                None => continue,
            },
            _ => wrong,
        };
        if let Some(r) = release {
            if queue.is_empty() {
                let mut next = held.clone();
                next.remove(r);
                queue.push(next);
            }
            continue;
        }
        if let Some(v) = violated {
            if queue.is_empty() {
                let mut next = held.clone();
                next.push(v);
                queue.push(next);
            }
            continue;
        }
        if stat > 1e-9 {
            continue;
        }
        if p.max_violation(z.as_ref()) > feas {
            continue;
        }
        let obj = p.objective(z.as_ref());
        if obj > current + 1e-6 * (1.0 + current) {
            continue;
        }
        let ymax = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let sign_tol = 1e-9 * (1.0 + ymax);
        let signs_ok = held.iter().zip(&y).all(|(h, &v)| match h {
            Held::Eq(_) => true,
            Held::Ineq(_) | Held::Lower(_) => v >= -sign_tol,
            Held::Upper(_) => v <= sign_tol,
        });
        if !signs_ok {
            continue;
        }
        out.x.copy_from(&z);
        out.inequality_multipliers.fill(0.0);
        out.equality_multipliers.fill(0.0);
        out.bound_multipliers.fill(0.0);
        // Summed as in W^T y (the two bounds of a variable share nu).
        for (h, &v) in held.iter().zip(&y) {
            match *h {
                Held::Eq(i) => out.equality_multipliers[i] += v,
                Held::Ineq(i) => out.inequality_multipliers[i] += v.max(0.0),
                Held::Lower(j) => out.bound_multipliers[j] += v.max(0.0),
                Held::Upper(j) => out.bound_multipliers[j] += v.min(0.0),
            }
        }
        return true;
    }
    false
}

/// The position in `held` of the inequality or bound row, other than `keep`, with the largest normalised slack
/// at z (equalities are never released).
pub(super) fn loosest(p: ProblemRef<'_>, held: &[Held], keep: Held, z: &Col<f64>) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (k, h) in held.iter().enumerate() {
        if *h == keep {
            continue;
        }
        let slack = match *h {
            Held::Eq(_) => continue,
            Held::Ineq(i) => row_slack(p.a, p.b[i], i, z),
            Held::Lower(j) => z[j] - p.lower[j],
            Held::Upper(j) => p.upper[j] - z[j],
        };
        if best.is_none_or(|(_, s)| slack > s) {
            best = Some((k, slack));
        }
    }
    best.map(|(k, _)| k)
}

/// The most violated row at z (normalised), if any is violated beyond `tol`.
pub(super) fn most_violated(p: ProblemRef<'_>, z: &Col<f64>, tol: f64) -> Option<Held> {
    let mut worst = tol;
    let mut which = None;
    for i in 0..p.a.nrows() {
        let v = -row_slack(p.a, p.b[i], i, z);
        if v > worst {
            worst = v;
            which = Some(Held::Ineq(i));
        }
    }
    for j in 0..p.num_columns() {
        if p.lower[j] - z[j] > worst {
            worst = p.lower[j] - z[j];
            which = Some(Held::Lower(j));
        }
        if z[j] - p.upper[j] > worst {
            worst = z[j] - p.upper[j];
            which = Some(Held::Upper(j));
        }
    }
    which
}
