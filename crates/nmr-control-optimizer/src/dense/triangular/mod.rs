//! Triangular solves with an upper triangular R: R x = b, R^T y = b (from a first non-zero), M R = B, and
//! the product R v.

use crate::dense::simd::{
    axpy, dot, dot4, gemv_acc_body, madd, simd_dispatch, simd_dispatch_fused,
};

/// Triangles smaller than this are solved column by column: the blocked loops' set-up costs more than the
/// passes they save.
pub(crate) const BLOCKED_MIN: usize = 20;

/// s / piv, or 0 for a zero pivot (a rank-deficient factor gives a zero component, never a NaN).
#[inline(always)]
fn pivot_div(s: f64, piv: f64) -> f64 {
    if piv != 0.0 { s / piv } else { 0.0 }
}

/// The pivot step of a triangular solve for column j: s times the stored reciprocal inv[j] when the caller
/// keeps the reciprocals of the diagonal ([`reciprocals`]), else s / piv. A division's latency is several
/// multiplications', and the substitution is a chain of them.
#[inline(always)]
fn pivot(s: f64, piv: f64, inv: &[f64], j: usize) -> f64 {
    if inv.is_empty() {
        pivot_div(s, piv)
    } else {
        s * inv[j]
    }
}

/// inv[j] = 1 / R_jj, or 0 for a zero pivot (as [`pivot_div`] gives), for the n x n upper triangle R
/// (leading dimension ld).
pub fn reciprocals(r: &[f64], ld: usize, n: usize, inv: &mut [f64]) {
    for (j, o) in inv[..n].iter_mut().enumerate() {
        let d = r[j * ld + j];
        *o = if d != 0.0 { 1.0 / d } else { 0.0 };
    }
}

/// The first four entries of a slice (at least four long), as an array.
#[inline(always)]
fn block4(v: &[f64]) -> [f64; 4] {
    [v[0], v[1], v[2], v[3]]
}

/// Solves R x = b in place (R upper triangular n x n, column-major, leading dimension ld). A zero pivot gives a
/// zero component (never a NaN).
///
/// Blocked by four columns: the 4 x 4 diagonal block is solved entry by entry, then its four columns update
/// the rows above in one pass (instead of four short passes).
#[inline(always)]
fn solve_upper_body<const FUSED: bool>(r: &[f64], ld: usize, n: usize, inv: &[f64], x: &mut [f64]) {
    if n < BLOCKED_MIN {
        for j in (0..n).rev() {
            let xj = pivot(x[j], r[j * ld + j], inv, j);
            x[j] = xj;
            if xj != 0.0 {
                axpy(-xj, &r[j * ld..j * ld + j], &mut x[..j]);
            }
        }
        return;
    }
    let mut end = n;
    while end > 0 {
        let j0 = end.saturating_sub(4);
        let mut coef = [0.0; 4];
        if end - j0 == 4 {
            // The full 4 x 4 block, unrolled (same operations, in the same order, as the loop below).
            let c = |j: usize| -> [f64; 4] { block4(&r[j * ld + j0..]) };
            let (c1, c2, c3) = (c(j0 + 1), c(j0 + 2), c(j0 + 3));
            let r00 = r[j0 * ld + j0];
            let b = block4(&x[j0..]);
            let x3 = pivot(b[3], c3[3], inv, j0 + 3);
            let x2 = pivot(b[2] - x3 * c3[2], c2[2], inv, j0 + 2);
            let x1 = pivot(b[1] - x3 * c3[1] - x2 * c2[1], c1[1], inv, j0 + 1);
            let x0 = pivot(b[0] - x3 * c3[0] - x2 * c2[0] - x1 * c1[0], r00, inv, j0);
            coef = [x0, x1, x2, x3];
            x[j0..end].copy_from_slice(&coef);
        } else {
            for j in (j0..end).rev() {
                let xj = pivot(x[j], r[j * ld + j], inv, j);
                x[j] = xj;
                coef[j - j0] = xj;
                for i in j0..j {
                    x[i] -= xj * r[j * ld + i];
                }
            }
        }
        gemv_acc_body::<FUSED>(&r[j0 * ld..], ld, end - j0, -1.0, &coef, &mut x[..j0]);
        end = j0;
    }
}

simd_dispatch_fused! {
    /// [`solve_upper_body`], compiled for the baseline, for AVX2, and for AVX2 with FMA. `inv`: the reciprocals of R's diagonal
    /// ([`reciprocals`]), or empty to divide.
    pub fn solve_upper(r: &[f64], ld: usize, n: usize, inv: &[f64], x: &mut [f64]) => solve_upper_body
}

/// out += R (alpha v) for the upper triangular R (n x n, column-major, leading dimension n), by columns: column j
/// adds (alpha v_j) R_{0..=j, j} to out[..=j], a contiguous update in vector lanes where a row-by-row product
/// would walk R's rows with stride n. Entry i still sums its terms in the order j = i, i + 1, ...
#[inline(always)]
fn upper_times_acc_body(r: &[f64], n: usize, alpha: f64, v: &[f64], out: &mut [f64]) {
    for j in 0..n {
        let f = alpha * v[j];
        for (o, rij) in out[..=j].iter_mut().zip(&r[j * n..j * n + j + 1]) {
            *o += rij * f;
        }
    }
}

simd_dispatch! {
    /// [`upper_times_acc_body`], compiled for the baseline and for AVX2.
    pub fn upper_times_acc(r: &[f64], n: usize, alpha: f64, v: &[f64], out: &mut [f64]) => upper_times_acc_body
}

/// Solves M R = B in place for the m x n column-major M (leading dimension m; B on entry), R upper triangular
/// n x n (column-major, leading dimension ld): row i of M is then R^{-T} applied to row i of B, for all m rows
/// at once. Column j of M is (B_j - sum_{k<j} R_kj M_k) / R_jj, column updates of length m, two solved columns
/// per pass over the earlier ones ([`update2`], four of those per sweep): the same substitution as m calls of
/// [`solve_upper_transpose`], in long contiguous updates instead of m short dot products per column. A zero
/// pivot gives a zero column (as [`pivot`]).
#[inline(always)]
fn solve_upper_right_body<const FUSED: bool>(
    r: &[f64],
    ld: usize,
    n: usize,
    inv: &[f64],
    mm: &mut [f64],
    m: usize,
) {
    // Two columns of M per pass over the ones solved before: each of those is loaded once for both (the
    // update is bound by its loads), then column j + 1 takes column j's share.
    let mut j = 0;
    while j + 2 <= n {
        let (done, rest) = mm.split_at_mut(j * m);
        let (c0, rest) = rest.split_at_mut(m);
        let c1 = &mut rest[..m];
        let (r0, r1) = (&r[j * ld..j * ld + j], &r[(j + 1) * ld..(j + 1) * ld + j]);
        update2::<FUSED>(done, m, j, r0, r1, c0, c1);
        let (piv0, piv1, r01) = (r[j * ld + j], r[(j + 1) * ld + j + 1], r[(j + 1) * ld + j]);
        for v in c0.iter_mut() {
            *v = pivot(*v, piv0, inv, j);
        }
        for (v, w) in c1.iter_mut().zip(c0.iter()) {
            *v = pivot(madd::<FUSED>(-r01, *w, *v), piv1, inv, j + 1);
        }
        j += 2;
    }
    if j < n {
        let (done, rest) = mm.split_at_mut(j * m);
        let col = &mut rest[..m];
        gemv_acc_body::<FUSED>(done, m, j, -1.0, &r[j * ld..j * ld + j], col);
        let piv = r[j * ld + j];
        for v in col.iter_mut() {
            *v = pivot(*v, piv, inv, j);
        }
    }
}

/// y0 -= sum_k f0[k] col_k and y1 -= sum_k f1[k] col_k over the `ncols` columns of the column-major `a`
/// (leading dimension `ld`, rows y0.len()): [`gemv_acc_body`] for two right-hand sides at once, each column
/// loaded once for both (four columns per sweep, then one at a time).
#[inline(always)]
fn update2<const FUSED: bool>(
    a: &[f64],
    ld: usize,
    ncols: usize,
    f0: &[f64],
    f1: &[f64],
    y0: &mut [f64],
    y1: &mut [f64],
) {
    let n = y0.len();
    let y1 = &mut y1[..n];
    let mut k = 0;
    while k + 4 <= ncols {
        let c = |t: usize| &a[(k + t) * ld..(k + t) * ld + n];
        let (c0, c1, c2, c3) = (c(0), c(1), c(2), c(3));
        let f = [-f0[k], -f0[k + 1], -f0[k + 2], -f0[k + 3]];
        let g = [-f1[k], -f1[k + 1], -f1[k + 2], -f1[k + 3]];
        for i in 0..n {
            let (x0, x1, x2, x3) = (c0[i], c1[i], c2[i], c3[i]);
            if FUSED {
                let t = madd::<true>(f[1], x1, madd::<true>(f[0], x0, y0[i]));
                y0[i] = madd::<true>(f[3], x3, madd::<true>(f[2], x2, t));
                let u = madd::<true>(g[1], x1, madd::<true>(g[0], x0, y1[i]));
                y1[i] = madd::<true>(g[3], x3, madd::<true>(g[2], x2, u));
            } else {
                y0[i] += (f[0] * x0 + f[1] * x1) + (f[2] * x2 + f[3] * x3);
                y1[i] += (g[0] * x0 + g[1] * x1) + (g[2] * x2 + g[3] * x3);
            }
        }
        k += 4;
    }
    for k in k..ncols {
        let (f, g) = (-f0[k], -f1[k]);
        for ((v0, v1), x) in y0.iter_mut().zip(y1.iter_mut()).zip(&a[k * ld..k * ld + n]) {
            *v0 = madd::<FUSED>(f, *x, *v0);
            *v1 = madd::<FUSED>(g, *x, *v1);
        }
    }
}

simd_dispatch_fused! {
    /// [`solve_upper_right_body`], compiled for the baseline, for AVX2, and for AVX2 with FMA. `inv`: the reciprocals of R's
    /// diagonal ([`reciprocals`]), or empty to divide.
    pub fn solve_upper_right(r: &[f64], ld: usize, n: usize, inv: &[f64], mm: &mut [f64], m: usize) => solve_upper_right_body
}

/// Solves R^T x = b in place (R upper triangular, so R^T is lower triangular).
#[inline]
pub fn solve_upper_transpose(r: &[f64], ld: usize, n: usize, inv: &[f64], x: &mut [f64]) {
    solve_upper_transpose_from(r, ld, n, 0, inv, x);
}

/// Solves R^T x = b in place when b (and so x) is zero before `start`: the substitution begins there.
///
/// Blocked by four columns: the block's four dot products with the solved part run in one pass, then the 4 x 4
/// diagonal block is solved entry by entry.
#[inline(always)]
fn solve_upper_transpose_from_body(
    r: &[f64],
    ld: usize,
    n: usize,
    start: usize,
    inv: &[f64],
    x: &mut [f64],
) {
    if n - start.min(n) < BLOCKED_MIN {
        for j in start..n {
            let s = x[j] - dot(&r[j * ld + start..j * ld + j], &x[start..j]);
            x[j] = pivot(s, r[j * ld + j], inv, j);
        }
        return;
    }
    let mut j0 = start;
    while j0 < n {
        let j1 = (j0 + 4).min(n);
        {
            let (head, tail) = x.split_at_mut(j0);
            let v = &head[start..];
            let col = |j: usize| &r[j * ld + start..j * ld + j0];
            if j1 - j0 == 4 {
                let s = dot4(v, col(j0), col(j0 + 1), col(j0 + 2), col(j0 + 3));
                for k in 0..4 {
                    tail[k] -= s[k];
                }
            } else {
                for j in j0..j1 {
                    tail[j - j0] -= dot(col(j), v);
                }
            }
        }
        if j1 - j0 == 4 {
            // The full 4 x 4 block, unrolled (same operations, in the same order, as the loop below).
            let c = |j: usize| -> [f64; 4] { block4(&r[j * ld + j0..]) };
            let (c1, c2, c3) = (c(j0 + 1), c(j0 + 2), c(j0 + 3));
            let r00 = r[j0 * ld + j0];
            let b = block4(&x[j0..]);
            let x0 = pivot(b[0], r00, inv, j0);
            let x1 = pivot(b[1] - c1[0] * x0, c1[1], inv, j0 + 1);
            let x2 = pivot(b[2] - c2[0] * x0 - c2[1] * x1, c2[2], inv, j0 + 2);
            let x3 = pivot(
                b[3] - c3[0] * x0 - c3[1] * x1 - c3[2] * x2,
                c3[3],
                inv,
                j0 + 3,
            );
            x[j0..j1].copy_from_slice(&[x0, x1, x2, x3]);
        } else {
            for j in j0..j1 {
                let mut s = x[j];
                for i in j0..j {
                    s -= r[j * ld + i] * x[i];
                }
                x[j] = pivot(s, r[j * ld + j], inv, j);
            }
        }
        j0 = j1;
    }
}

simd_dispatch! {
    /// [`solve_upper_transpose_from_body`], compiled for the baseline and for AVX2.
    pub fn solve_upper_transpose_from(r: &[f64], ld: usize, n: usize, start: usize, inv: &[f64], x: &mut [f64]) => solve_upper_transpose_from_body
}

#[cfg(test)]
mod tests;
