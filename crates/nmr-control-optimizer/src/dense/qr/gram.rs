//! R and g from the Cholesky factor of the Gram matrix [C d]^T [C d], for small well-conditioned C.

use crate::dense::simd::{gram_rows, simd_dispatch};

/// Largest n for which [`gram_cholesky`] stands in for the QR.
pub const GRAM_MAX_N: usize = 7;

/// Smallest pivot of the Gram matrix's factor: below it the squares of C's entries approach the subnormal
/// range (f64::MIN_POSITIVE / eps, about 1e-292).
const GRAM_MIN_PIVOT: f64 = f64::MIN_POSITIVE / f64::EPSILON;

/// R, g and ||d||^2 of the m x (n + 1) column-major [C | d] (leading dimension m; n <= [`GRAM_MAX_N`] and n <= m) from
/// the Cholesky factor of its Gram matrix: [C d]^T [C d] = [R g; 0 rho]^T [R g; 0 rho] gives R^T R = C^T C and R^T g =
/// C^T d, the R (up to the signs of its rows) and g of a QR of [C | d]. Returns ||d||^2; None when a pivot is not
/// positive or when the bound below on kappa(R) exceeds `max_cond` (r, n x n with leading dimension n and zeros below
/// the diagonal, and g are then scratch).
///
/// Why by hand, and why not always: for an arm's 13 x 7 C the Gram matrix is thirteen outer products of C's
/// rows in registers ([`gram_rows`]) and its factor about 140 multiply-adds on a small array: fewer
/// instructions than the Householder sweeps and the row supports they are chosen by, and a much shorter chain of dependent operations (the QR waits on a norm, a root and a division per column before it
/// can touch the next). The price is accuracy: the Gram matrix is C^T C rounded, so R carries relative errors
/// near eps kappa(C)^2 where a QR has eps kappa(C). At kappa(C) = 1e3 that is about 2e-10, within the
/// tolerance of 1000 eps kappa that a QR's answer meets at that conditioning; a 7-joint arm's C is far better
/// conditioned.
/// Anything worse conditioned, rank-deficient or larger goes to the QR.
///
/// The bound is the comparison matrix's: with M(R)_ii = |R_ii| and M(R)_ij = -|R_ij|, |R^{-1}| <= M(R)^{-1}
/// entry by entry, so kappa_inf(R) <= ||R||_inf ||M(R)^{-1} e||_inf, one back substitution. It is not a bound
/// on kappa_2 (that can be up to n times kappa_inf), but in practice it lies above kappa_2 for the small
/// full-rank C this path takes, by a factor of a few.
#[inline(always)]
pub(super) fn gram_cholesky_body(
    c: &[f64],
    m: usize,
    n: usize,
    max_cond: f64,
    r: &mut [f64],
    g: &mut [f64],
) -> Option<f64> {
    // One instance per order: with n a constant the short loops of the factor unroll into straight code.
    match n {
        1 => gram_cholesky_n::<2>(c, m, max_cond, r, g),
        2 => gram_cholesky_n::<3>(c, m, max_cond, r, g),
        3 => gram_cholesky_n::<4>(c, m, max_cond, r, g),
        4 => gram_cholesky_n::<5>(c, m, max_cond, r, g),
        5 => gram_cholesky_n::<6>(c, m, max_cond, r, g),
        6 => gram_cholesky_n::<7>(c, m, max_cond, r, g),
        7 => gram_cholesky_n::<8>(c, m, max_cond, r, g),
        _ => None,
    }
}

/// [`gram_cholesky_body`] for NC = n + 1 columns of [C | d].
#[inline(always)]
fn gram_cholesky_n<const NC: usize>(
    c: &[f64],
    m: usize,
    max_cond: f64,
    r: &mut [f64],
    g: &mut [f64],
) -> Option<f64> {
    const S: usize = GRAM_MAX_N + 1;
    let n = NC - 1;
    // (n >= 1, so this also refuses m = 0.)
    if m < n {
        return None;
    }
    let (r, g) = (&mut r[..n * n], &mut g[..n]);
    // a[j] = column j of the Gram matrix of [C | d] (column n is d's), whole: the upper part by `gram_rows`, the
    // rest mirrored. Rows past n stay zero.
    let mut a = [[0.0f64; S]; S];
    gram_rows::<NC>(&c[..m * (n + 1)], m, &mut a);
    for j in 0..=n {
        for i in j + 1..=n {
            a[j][i] = a[i][j];
        }
    }
    let dd = a[n][n];
    // Cholesky, right-looking: step k takes pivot D = G_kk (as updated so far), row k of R is G_kj / sqrt(D), and
    // every later column loses G_kj / D times column k, a whole-column update of S entries (its rows up to k
    // are spoiled, but R's row k has been written out by then). The chain from one pivot to the next is a
    // division and three operations; the root and the row's scaling run beside it. Column n gives g.
    r.fill(0.0);
    let mut inv = [0.0f64; S];
    for k in 0..n {
        let d = a[k][k];
        // (A NaN is refused too: non-finite data goes to the QR, whose factors carry it to the check. So is a
        // pivot near the subnormal range, where the Gram matrix's entries have lost their precision: C's
        // entries below about 1e-146, which the QR's scaled norms handle.)
        if d.is_nan() || d <= GRAM_MIN_PIVOT {
            return None;
        }
        let t = 1.0 / d;
        let ck = a[k];
        for j in k + 1..=n {
            let f = ck[j] * t;
            for (x, y) in a[j].iter_mut().zip(&ck) {
                *x -= f * y;
            }
        }
        let rk = d.sqrt();
        let ik = 1.0 / rk;
        inv[k] = ik;
        r[k * n + k] = rk;
        for j in k + 1..n {
            r[j * n + k] = ck[j] * ik;
        }
        g[k] = ck[n] * ik;
    }
    // M(R) y = e by back substitution (all terms positive), and ||R||_inf.
    let mut y = [0.0f64; S];
    let (mut ymax, mut rmax) = (0.0f64, 0.0f64);
    for i in (0..n).rev() {
        let (mut s, mut row) = (1.0, r[i * n + i]);
        for j in i + 1..n {
            let rij = r[j * n + i].abs();
            s += rij * y[j];
            row += rij;
        }
        y[i] = s * inv[i];
        // (Plain comparisons: both are positive and finite here, f64::max's NaN rules are not needed.)
        if y[i] > ymax {
            ymax = y[i];
        }
        if row > rmax {
            rmax = row;
        }
    }
    let bound = rmax * ymax;
    if bound.is_nan() || bound > max_cond {
        return None;
    }
    Some(dd)
}

simd_dispatch! {
    /// [`gram_cholesky_body`], compiled for the baseline and for AVX2.
    pub fn gram_cholesky(c: &[f64], m: usize, n: usize, max_cond: f64, r: &mut [f64], g: &mut [f64]) -> Option<f64> => gram_cholesky_body
}
