//! Dense factorisations on column-major slices: Householder QR, triangular solves and inverses, and the plane
//! rotations that keep the active set's factors up to date.

use super::kernels::{axpy, dot, givens, norm2, rotate};

/// In-place Householder QR of the m x ncols column-major matrix `w` (leading dimension m). Reflections are
/// generated from the first `nref` columns (k < min(m, nref)) and applied to every later column, so a trailing
/// right-hand-side column comes out as Q^T d. On return the upper triangle holds R (below-diagonal entries are
/// left as scratch).
pub fn householder_qr(w: &mut [f64], m: usize, ncols: usize, nref: usize) {
    let kmax = m.min(nref);
    for k in 0..kmax {
        let (head, tail) = w.split_at_mut((k + 1) * m);
        let col = &mut head[k * m + k..k * m + m];
        let alpha = norm2(col);
        if alpha == 0.0 {
            continue;
        }
        // v = col + sign(col0) alpha e0, stored in col; R_kk = -sign(col0) alpha.
        let beta = if col[0] >= 0.0 { -alpha } else { alpha };
        col[0] -= beta;
        let vtv = col[0] * col[0] + dot(&col[1..], &col[1..]);
        if vtv == 0.0 {
            col[0] = beta;
            continue;
        }
        let scale = 2.0 / vtv;
        // The reflector's support ends at its last non-zero entry: structured C (block-diagonal two-arm
        // problems, damping rows) has many exact zeros, and skipping them changes no result.
        let mut last = col.len();
        while last > 1 && col[last - 1] == 0.0 {
            last -= 1;
        }
        let v = &col[..last];
        for j in 0..ncols - k - 1 {
            let cj = &mut tail[j * m + k..j * m + k + last];
            let t = scale * dot(v, cj);
            if t != 0.0 {
                axpy(-t, v, cj);
            }
        }
        col[0] = beta;
        for v in col[1..].iter_mut() {
            *v = 0.0;
        }
    }
}

/// Solves R x = b in place (R upper triangular n x n, column-major, leading dimension ld). A zero pivot gives a
/// zero component (never a NaN).
pub fn solve_upper(r: &[f64], ld: usize, n: usize, x: &mut [f64]) {
    for j in (0..n).rev() {
        let piv = r[j * ld + j];
        let xj = if piv != 0.0 { x[j] / piv } else { 0.0 };
        x[j] = xj;
        if xj != 0.0 {
            axpy(-xj, &r[j * ld..j * ld + j], &mut x[..j]);
        }
    }
}

/// Solves R^T x = b in place (R upper triangular, so R^T is lower triangular).
pub fn solve_upper_transpose(r: &[f64], ld: usize, n: usize, x: &mut [f64]) {
    for j in 0..n {
        let s = x[j] - dot(&r[j * ld..j * ld + j], &x[..j]);
        let piv = r[j * ld + j];
        x[j] = if piv != 0.0 { s / piv } else { 0.0 };
    }
}

/// out <- R^{-1} (n x n, column-major, leading dimension n; zero below the diagonal).
pub fn upper_inverse(r: &[f64], n: usize, out: &mut [f64]) {
    out[..n * n].fill(0.0);
    for j in 0..n {
        // column j of the inverse: solve R y = e_j, y has support 0..=j.
        let col = &mut out[j * n..j * n + n];
        col[j] = 1.0;
        solve_upper(r, n, j + 1, col);
    }
}

/// Adds the rows sqrt(eps) e_j^T (j = 0..n) to the upper triangular R (n x n, ld n) by rotations: on return
/// R^T R is the old R^T R + eps I.
pub fn add_tikhonov(r: &mut [f64], n: usize, eps: f64, row: &mut [f64]) {
    let se = eps.sqrt();
    for j in 0..n {
        row[..n].fill(0.0);
        row[j] = se;
        for k in j..n {
            if row[k] == 0.0 {
                continue;
            }
            let (c, s, h) = givens(r[k * n + k], row[k]);
            r[k * n + k] = h;
            row[k] = 0.0;
            for l in k + 1..n {
                let (a, b) = (r[l * n + k], row[l]);
                r[l * n + k] = c * a + s * b;
                row[l] = c * b - s * a;
            }
        }
    }
}

/// Rotates columns a and b (a < b) of the column-major matrix `m` with leading dimension ld.
#[inline]
pub fn rotate_columns(m: &mut [f64], ld: usize, a: usize, b: usize, c: f64, s: f64) {
    let (lo, hi) = m.split_at_mut(b * ld);
    rotate(c, s, &mut lo[a * ld..a * ld + ld], &mut hi[..ld]);
}
