//! QR by plane rotations, row by row, for a C whose rows have few non-zeros; and the operation counts that
//! choose between it and Householder reflections.

use crate::dense::rotations::givens;
use crate::dense::rotations::rotate;
use crate::dense::simd::simd_dispatch;

/// The zero pattern of the rows of a column-major m x n matrix: for each row its first and last non-zero column
/// (both n for an all-zero row). One pass down the columns with selects instead of branches, so it vectorises.
#[inline(always)]
pub(super) fn row_supports_body(
    c: &[f64],
    m: usize,
    n: usize,
    first: &mut [usize],
    last: &mut [usize],
) {
    let (first, last) = (&mut first[..m], &mut last[..m]);
    first.fill(n);
    last.fill(n);
    for j in 0..n {
        let col = &c[j * m..j * m + m];
        for ((f, l), v) in first.iter_mut().zip(last.iter_mut()).zip(col) {
            let nz = *v != 0.0;
            *f = if nz && *f == n { j } else { *f };
            *l = if nz { j } else { *l };
        }
    }
}

simd_dispatch! {
    /// [`row_supports_body`], compiled for the baseline and for AVX2.
    pub fn row_supports(c: &[f64], m: usize, n: usize, first: &mut [usize], last: &mut [usize]) => row_supports_body
}

/// Rough operation counts of the two QR methods for [C | d] with the given row supports: (Householder,
/// rotations). Householder works on the whole trailing matrix; rotations touch only each row's support (and
/// the fill it meets), and a row with one non-zero that lands on an empty row of R costs nothing.
pub fn qr_costs(m: usize, n: usize, first: &[usize], last: &[usize]) -> (usize, usize) {
    let mut hh = 0;
    for k in 0..m.min(n) {
        hh += 4 * (m - k) * (n + 1 - k);
    }
    let mut rot = 0;
    for i in 0..m {
        if first[i] < n {
            let w = last[i] - first[i] + 1;
            rot += if w == 1 { 4 } else { 3 * w * w + 20 * w };
        }
    }
    (hh, rot)
}

/// QR of [C | d] row by row with plane rotations, for structured C (a task Jacobian over a diagonal of damping
/// rows, block-diagonal two-arm problems): each row is rotated into R only over its own non-zero span and the
/// span R's rows have already filled, so the zeros of C cost nothing. Rows with one non-zero go first and
/// land on empty rows of R exactly.
///
/// `c` is column-major m x n (leading dimension m) followed by d (column n); `first` / `last` are the row
/// supports from [`row_supports`]. On return `rr` holds R row-major (n x n upper triangular; a row of R that no
/// row of C reached is zero) and `g` holds (Q^T d)_{1..n}; the result is ||d||^2 - ||g||^2, the squared
/// residual that no choice of z can reduce, accumulated as a sum of squares. `w` (n), `rend` (n) and `placed`
/// (m) are scratch.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn givens_qr_body(
    c: &[f64],
    m: usize,
    n: usize,
    first: &[usize],
    last: &[usize],
    rr: &mut [f64],
    g: &mut [f64],
    w: &mut [f64],
    rend: &mut [usize],
    placed: &mut [bool],
) -> f64 {
    const EMPTY: usize = usize::MAX;
    rr[..n * n].fill(0.0);
    g[..n].fill(0.0);
    rend[..n].fill(EMPTY);
    let d = &c[n * m..n * m + m];
    let mut rss = 0.0;
    // Rows with a single non-zero, onto empty rows of R.
    for i in 0..m {
        let f = first[i];
        placed[i] = f == n || (f == last[i] && rend[f] == EMPTY);
        if f == n {
            rss += d[i] * d[i];
        } else if placed[i] {
            rr[f * n + f] = c[f * m + i];
            g[f] = d[i];
            rend[f] = f;
        }
    }
    for i in 0..m {
        if placed[i] {
            continue;
        }
        let f = first[i];
        let mut l = last[i];
        for j in f..=l {
            w[j] = c[j * m + i];
        }
        let mut rhs = d[i];
        let mut k = f;
        // Invariant: w is zero outside k..=l.
        while k <= l {
            let wk = w[k];
            if wk == 0.0 {
                k += 1;
                continue;
            }
            if rend[k] == EMPTY {
                // An empty row of R takes the rest of this row as it is.
                rr[k * n + k..k * n + l + 1].copy_from_slice(&w[k..=l]);
                g[k] = rhs;
                rend[k] = l;
                rhs = 0.0;
                break;
            }
            let end = l.max(rend[k]);
            for v in &mut w[l + 1..=end] {
                *v = 0.0;
            }
            let (cs, sn, h) = givens(rr[k * n + k], wk);
            rr[k * n + k] = h;
            rotate(
                cs,
                sn,
                &mut rr[k * n + k + 1..k * n + end + 1],
                &mut w[k + 1..=end],
            );
            let gk = g[k];
            g[k] = cs * gk + sn * rhs;
            rhs = cs * rhs - sn * gk;
            rend[k] = end;
            l = end;
            k += 1;
        }
        rss += rhs * rhs;
    }
    rss
}

simd_dispatch! {
    /// [`givens_qr_body`], compiled for the baseline and for AVX2.
    #[allow(clippy::too_many_arguments)]
    pub fn givens_qr(c: &[f64], m: usize, n: usize, first: &[usize], last: &[usize], rr: &mut [f64], g: &mut [f64], w: &mut [f64], rend: &mut [usize], placed: &mut [bool]) -> f64 => givens_qr_body
}
