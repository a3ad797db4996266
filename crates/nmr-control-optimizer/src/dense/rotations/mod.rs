//! Plane rotations, and rows added to an upper triangular factor by rotations (or reflections for a large
//! one): R_e^T R_e = R^T R + W W^T.

use crate::dense::simd::{SAFE_SQ_MAX, SAFE_SQ_MIN, simd_dispatch};
use crate::dense::triangular::BLOCKED_MIN;

/// Applies the plane rotation [c s; -s c] to the pair of slices (a, b): a <- c a + s b, b <- -s a + c b.
#[inline(always)]
pub fn rotate(c: f64, s: f64, a: &mut [f64], b: &mut [f64]) {
    for (ai, bi) in a.iter_mut().zip(b.iter_mut()) {
        let (x, y) = (*ai, *bi);
        *ai = c * x + s * y;
        *bi = c * y - s * x;
    }
}

/// A rotation (c, s, h) with c a + s b = h = hypot(a, b) and -s a + c b = 0.
#[inline(always)]
pub fn givens(a: f64, b: f64) -> (f64, f64, f64) {
    if b == 0.0 {
        if a >= 0.0 {
            (1.0, 0.0, a)
        } else {
            (-1.0, 0.0, -a)
        }
    } else {
        let ss = a * a + b * b;
        // hypot is a slow library call; the plain root is exact enough when nothing over- or underflowed.
        let h = if (SAFE_SQ_MIN..=SAFE_SQ_MAX).contains(&ss) {
            ss.sqrt()
        } else {
            a.hypot(b)
        };
        let inv = 1.0 / h;
        (a * inv, b * inv, h)
    }
}

/// Adds the rows sqrt(eps) e_j^T (j = 0..n) to the upper triangular R (n x n, ld n) by rotations: on return
/// R^T R is the old R^T R + eps I. `rows` (n x n) and `rt` (n x n) are scratch.
#[inline(always)]
fn add_tikhonov_body(r: &mut [f64], n: usize, eps: f64, rows: &mut [f64], rt: &mut [f64]) {
    let se = eps.sqrt();
    rotate_rows_in(r, n, n, rows, rt, |j, row| {
        row.fill(0.0);
        row[j] = se;
    });
}

/// Adds the rows scale w_l^T, for the k columns w_l of the column-major n x k `w`, to the upper triangular R
/// (n x n, leading dimension n): on return R^T R is the old R^T R + scale^2 W W^T. `rows` (k x n), `rt`
/// (n x n) and `s` (n) are scratch.
///
/// A small R takes the rows in by rotations ([`rotate_rows_in`]). A large one by one Householder reflection
/// per pivot of the stacked [R; scale W^T] ([`reflect_rows_in`]): k + 1 long vector updates per pivot in place
/// of k rotations, each of which waits on a root and a division.
#[inline(always)]
fn add_rows_body(
    r: &mut [f64],
    n: usize,
    w: &[f64],
    k: usize,
    scale: f64,
    rows: &mut [f64],
    rt: &mut [f64],
    s: &mut [f64],
) {
    let fill = |l: usize, row: &mut [f64]| {
        for (o, v) in row.iter_mut().zip(&w[l * n..l * n + n]) {
            *o = scale * v;
        }
    };
    if n < BLOCKED_MIN {
        rotate_rows_in(r, n, k, rows, rt, fill);
    } else {
        reflect_rows_in(r, n, k, rows, rt, s, fill);
    }
}

/// R (n x n upper triangular, column-major, ld n) into `rt` as its transpose (row-major R): row operations on
/// R are then contiguous slices.
#[inline(always)]
fn transpose_upper_into(r: &[f64], n: usize, rt: &mut [f64]) {
    // (Row i of rt against column j of r, zipped: no index arithmetic or bounds check per entry.)
    for (j, col) in r[..n * n].chunks_exact(n).enumerate() {
        for (rt_row, v) in rt[..n * n].chunks_exact_mut(n).zip(&col[..=j]) {
            rt_row[j] = *v;
        }
    }
}

/// The columns c..c+W of [`reflect_rows_in`]'s pivot j, their s in registers.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn reflect_block<const W: usize>(
    rt: &mut [f64],
    rows: &mut [f64],
    n: usize,
    j: usize,
    c: usize,
    vt: &[f64],
    v0: f64,
    t: f64,
) {
    let mut acc = [0.0; W];
    let rj = &mut rt[j * n + c..j * n + c + W];
    for (a, x) in acc.iter_mut().zip(rj.iter()) {
        *a = v0 * x;
    }
    for (v, row) in vt.iter().zip(rows.chunks_exact(n)) {
        for (a, x) in acc.iter_mut().zip(&row[c..c + W]) {
            *a += v * x;
        }
    }
    for a in &mut acc {
        *a *= t;
    }
    for (x, a) in rj.iter_mut().zip(&acc) {
        *x -= v0 * a;
    }
    for (v, row) in vt.iter().zip(rows.chunks_exact_mut(n)) {
        for (x, a) in row[c..c + W].iter_mut().zip(&acc) {
            *x -= v * a;
        }
    }
}

/// The inverse of [`transpose_upper_into`]: R's upper triangle back from `rt`.
#[inline(always)]
fn transpose_upper_from(rt: &[f64], n: usize, r: &mut [f64]) {
    for (j, col) in r[..n * n].chunks_exact_mut(n).enumerate() {
        for (v, rt_row) in col[..=j].iter_mut().zip(rt[..n * n].chunks_exact(n)) {
            *v = rt_row[j];
        }
    }
}

/// Folds `count` rows into the upper triangular R (n x n, ld n) by Householder reflections of the stacked
/// [R; B], B the rows (`fill(l, row)` writes row l, n entries, into `rows`, count x n); `s` (n) is scratch.
///
/// At pivot j the reflection H = I - t v v^T maps x = [R_jj; B_0j .. B_(count-1)j] to [||x||; 0] (v = x -
/// ||x|| e_0, its head computed as -sigma / (x_0 + ||x||) when x_0 > 0 so that nothing cancels, which also
/// keeps the diagonal non-negative, as the rotations do), and is applied to the columns after j: s = v_0
/// R_j,(j+1..) + sum_l B_lj B_l,(j+1..), then R_j,(j+1..) -= t v_0 s and B_l,(j+1..) -= t B_lj s: 2 (count + 1)
/// vector updates along the rows, on R's transpose `rt` and the row-major B. Against rotating the rows in
/// (count rotations per pivot, each with a root and a division the next one waits on), the same work is long
/// independent vector operations, about twice as fast for a large R.
#[inline(always)]
fn reflect_rows_in(
    r: &mut [f64],
    n: usize,
    count: usize,
    rows: &mut [f64],
    rt: &mut [f64],
    s: &mut [f64],
    mut fill: impl FnMut(usize, &mut [f64]),
) {
    transpose_upper_into(r, n, rt);
    let rows = &mut rows[..count * n];
    for (l, row) in rows.chunks_exact_mut(n).enumerate() {
        fill(l, row);
    }
    for j in 0..n {
        let x0 = rt[j * n + j];
        let mut sigma = 0.0;
        for row in rows.chunks_exact(n) {
            sigma += row[j] * row[j];
        }
        if sigma == 0.0 {
            // Nothing to fold in at this pivot.
            continue;
        }
        // The scale of x, against over- and underflow of its squares (1 when they are safe).
        let ss = x0 * x0 + sigma;
        let m = if (SAFE_SQ_MIN..=SAFE_SQ_MAX).contains(&ss) {
            1.0
        } else {
            let mut m = x0.abs();
            for row in rows.chunks_exact(n) {
                m = m.max(row[j].abs());
            }
            if m == 0.0 || !m.is_finite() {
                // (Non-finite data: the caller's finiteness check reports it.)
                continue;
            }
            m
        };
        let inv_m = 1.0 / m;
        let x0 = x0 * inv_m;
        if m != 1.0 {
            sigma = 0.0;
            for row in rows.chunks_exact_mut(n) {
                row[j] *= inv_m;
                sigma += row[j] * row[j];
            }
        }
        let alpha = (x0 * x0 + sigma).sqrt();
        let v0 = if x0 > 0.0 {
            -sigma / (x0 + alpha)
        } else {
            x0 - alpha
        };
        let t = 2.0 / (v0 * v0 + sigma);
        rt[j * n + j] = m * alpha;
        // v's tail (B's column j) gathered once; then the columns after j four at a time, their s in
        // registers: s = v_0 R_j,c + sum_l v_l B_l,c, f = t s, R_j,c -= v_0 f, B_l,c -= v_l f.
        let vt = &mut s[..count];
        for (v, row) in vt.iter_mut().zip(rows.chunks_exact(n)) {
            *v = row[j];
        }
        let vt = &s[..count];
        let mut c = j + 1;
        while c + 4 <= n {
            reflect_block::<4>(rt, rows, n, j, c, vt, v0, t);
            c += 4;
        }
        for c in c..n {
            reflect_block::<1>(rt, rows, n, j, c, vt, v0, t);
        }
    }
    transpose_upper_from(rt, n, r);
}

/// Rotates `count` rows into the upper triangular R (n x n, ld n): `fill(l, row)` writes row l (n entries)
/// into `row`. `rows` holds count x n entries (n for a small R).
///
/// Rotation (k, l) zeroes row l's entry k against R's row k, and needs rotations (k - 1, l) and (k, l - 1)
/// done first. Taken row after row, every rotation waits on the one before it (a root and a division in
/// each), and the next row's independent ones lie too far ahead for the processor to start them. So a large
/// R goes by anti-diagonals k + l = d instead, whose rotations are independent: the same rotations on the same
/// operands in an order that respects those dependencies, hence the same bits, and faster for a large R
/// despite the extra loop overhead.
#[inline(always)]
fn rotate_rows_in(
    r: &mut [f64],
    n: usize,
    count: usize,
    rows: &mut [f64],
    rt: &mut [f64],
    mut fill: impl FnMut(usize, &mut [f64]),
) {
    if n < BLOCKED_MIN {
        // Small R: rotate in place, walking its columns (the transposes below would cost more), row after
        // row through one buffer.
        let row = &mut rows[..n];
        for l in 0..count {
            fill(l, row);
            rotate_row_in_place(r, n, row);
        }
        return;
    }
    // Rotations combine rows, so they run on R's transpose (row-major R): each rotation is then two contiguous
    // slices, in vector lanes, instead of two strided walks down R's columns. The arithmetic is the same.
    transpose_upper_into(r, n, rt);
    let rows = &mut rows[..count * n];
    for (l, row) in rows.chunks_exact_mut(n).enumerate() {
        fill(l, row);
    }
    for d in 0..n + count - 1 {
        for l in d.saturating_sub(n - 1)..count.min(d + 1) {
            let k = d - l;
            let row = &mut rows[l * n..l * n + n];
            rotate_pivot(rt, n, row, k);
        }
    }
    transpose_upper_from(rt, n, r);
}

/// One rotation of [`rotate_rows_in`] on the row-major R: zeroes row[k] against R's row k (nothing when it is
/// already zero).
#[inline(always)]
fn rotate_pivot(m: &mut [f64], n: usize, row: &mut [f64], k: usize) {
    if row[k] == 0.0 {
        return;
    }
    let (c, s, h) = givens(m[k * n + k], row[k]);
    m[k * n + k] = h;
    row[k] = 0.0;
    rotate(c, s, &mut m[k * n + k + 1..k * n + n], &mut row[k + 1..n]);
}

simd_dispatch! {
    /// [`add_rows_body`], compiled for the baseline and for AVX2.
    pub fn add_rows(r: &mut [f64], n: usize, w: &[f64], k: usize, scale: f64, rows: &mut [f64], rt: &mut [f64], s: &mut [f64]) => add_rows_body
}

/// Rotates `row` into the column-major upper triangular R (n x n, leading dimension n) in place, one
/// rotation per non-zero entry, in column order (the small-R path of [`rotate_rows_in`]).
#[inline(always)]
fn rotate_row_in_place(m: &mut [f64], n: usize, row: &mut [f64]) {
    for k in 0..n {
        if row[k] == 0.0 {
            continue;
        }
        let (c, s, h) = givens(m[k * n + k], row[k]);
        m[k * n + k] = h;
        row[k] = 0.0;
        for l in k + 1..n {
            let (a, b) = (m[l * n + k], row[l]);
            m[l * n + k] = c * a + s * b;
            row[l] = c * b - s * a;
        }
    }
}

simd_dispatch! {
    /// [`add_tikhonov_body`], compiled for the baseline and for AVX2.
    pub fn add_tikhonov(r: &mut [f64], n: usize, eps: f64, rows: &mut [f64], rt: &mut [f64]) => add_tikhonov_body
}

/// Rotates columns a and b (a < b) of the column-major matrix `m` with leading dimension ld.
#[inline]
pub fn rotate_columns(m: &mut [f64], ld: usize, a: usize, b: usize, c: f64, s: f64) {
    let (lo, hi) = m.split_at_mut(b * ld);
    rotate(c, s, &mut lo[a * ld..a * ld + ld], &mut hi[..ld]);
}

#[cfg(test)]
mod tests;
