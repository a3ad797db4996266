//! Dense factorisations on column-major slices: Householder QR, triangular solves and inverses, and the plane
//! rotations that keep the active set's factors up to date.

use super::kernels::{
    LONG_COLUMNS, SAFE_SQ_MAX, SAFE_SQ_MIN, axpy, dot, dot2, dot4, dot4_f, dot4_lanes,
    gemv_acc_body, givens, gram_rows, madd, norm2, orthogonalize, rotate, simd_dispatch,
    simd_dispatch_fused,
};

/// In-place Householder QR of the m x ncols column-major matrix `w` (leading dimension m). Reflections are
/// generated from the first `nref` columns (k < min(m, nref)) and applied to every later column, so a trailing
/// right-hand-side column comes out as Q^T d. On return the upper triangle holds R (below-diagonal entries are
/// left as scratch).
#[inline(always)]
fn householder_qr_body<const LONG: bool, const FUSED: bool>(
    w: &mut [f64],
    m: usize,
    ncols: usize,
    nref: usize,
) {
    let kmax = m.min(nref);
    for k in 0..kmax {
        let (head, tail) = w.split_at_mut((k + 1) * m);
        let col = &mut head[k * m + k..k * m + m];
        // The reflector's support ends at its last non-zero entry: structured C (block-diagonal two-arm
        // problems, damping rows) has many exact zeros, and skipping them changes no result.
        let last = col.iter().rposition(|&v| v != 0.0).map_or(1, |i| i + 1);
        let col = &mut col[..last];
        let alpha = norm2(col);
        if alpha == 0.0 {
            continue;
        }
        // v = col + sign(col0) alpha e0, stored in col; R_kk = -sign(col0) alpha.
        let beta = if col[0] >= 0.0 { -alpha } else { alpha };
        // ||v||^2 = (x0 - beta)^2 + (alpha^2 - x0^2) = 2 alpha (alpha + |x0|): no second pass over v, and no
        // cancellation (beta has the sign opposite to x0).
        let vtv = 2.0 * alpha * (alpha + col[0].abs());
        col[0] -= beta;
        if vtv == 0.0 {
            col[0] = beta;
            continue;
        }
        let scale = 2.0 / vtv;
        // A reflector of at most 8 entries whose column has 8 rows left from k (an arm's C = [J; lambda I]
        // gives 7 for every k but the last) is applied through the column's own 8-entry window: the entries
        // past `last` are the trimmed zeros, so v needs no copy, each column's window stays inside that
        // column, and the fixed trip count unrolls into whole vector registers.
        if last <= 8 && k + 8 <= m {
            let v8 = <&[f64; 8]>::try_from(&head[k * m + k..k * m + k + 8]);
            if let Ok(v8) = v8 {
                reflect8(v8, tail, m, k, scale, ncols - k - 1);
                head[k * m + k] = beta;
                continue;
            }
        }
        let col = &mut head[k * m + k..k * m + k + last];
        let v = &col[..last];
        // Four columns per sweep (then two, then one): v is loaded once for all of them, and the loop overhead
        // of these short columns (m - k entries) is shared.
        let rest = ncols - k - 1;
        let mut j = 0;
        while j + 3 < rest {
            let block = &mut tail[j * m..(j + 4) * m];
            let (a, bcd) = block.split_at_mut(m);
            let (b, cd) = bcd.split_at_mut(m);
            let (c, d) = cd.split_at_mut(m);
            let (c0, c1, c2, c3) = (
                &mut a[k..k + last],
                &mut b[k..k + last],
                &mut c[k..k + last],
                &mut d[k..k + last],
            );
            let [s0, s1, s2, s3] = if LONG {
                dot4_f::<FUSED>(v, c0, c1, c2, c3)
            } else {
                dot4_lanes(v, c0, c1, c2, c3)
            };
            let t = [scale * s0, scale * s1, scale * s2, scale * s3];
            sub_scaled4::<FUSED>(v, t, c0, c1, c2, c3);
            j += 4;
        }
        while j + 1 < rest {
            let (a, b) = tail[j * m..(j + 2) * m].split_at_mut(m);
            let c0 = &mut a[k..k + last];
            let c1 = &mut b[k..k + last];
            let [s0, s1] = dot2(v, c0, c1);
            let (t0, t1) = (scale * s0, scale * s1);
            for ((vi, x0), x1) in v.iter().zip(c0.iter_mut()).zip(c1.iter_mut()) {
                *x0 -= t0 * vi;
                *x1 -= t1 * vi;
            }
            j += 2;
        }
        if j < rest {
            let cj = &mut tail[j * m + k..j * m + k + last];
            let t = scale * dot(v, cj);
            if t != 0.0 {
                axpy(-t, v, cj);
            }
        }
        // R_kk; the entries below it keep the reflector (scratch: R is read from the upper triangle only).
        col[0] = beta;
    }
}

/// c_k <- c_k - t_k v for four columns. A function of its own so that its slices arrive as distinct
/// arguments: written inline, where v and the c_k are all cut from one matrix, the compiler could not tell
/// that they do not overlap and tested it at run time (about 80 instructions per call at n = 40).
#[inline(always)]
fn sub_scaled4<const FUSED: bool>(
    v: &[f64],
    t: [f64; 4],
    c0: &mut [f64],
    c1: &mut [f64],
    c2: &mut [f64],
    c3: &mut [f64],
) {
    let n = v.len();
    let (c0, c1, c2, c3) = (&mut c0[..n], &mut c1[..n], &mut c2[..n], &mut c3[..n]);
    for i in 0..n {
        let vi = v[i];
        c0[i] = madd::<FUSED>(-t[0], vi, c0[i]);
        c1[i] = madd::<FUSED>(-t[1], vi, c1[i]);
        c2[i] = madd::<FUSED>(-t[2], vi, c2[i]);
        c3[i] = madd::<FUSED>(-t[3], vi, c3[i]);
    }
}

/// c <- c - (scale v . c) v for the 8-entry window at rows k.. of each of the `rest` columns of `tail`
/// (leading dimension m, k + 8 <= m).
#[inline(always)]
fn reflect8(v: &[f64; 8], tail: &mut [f64], m: usize, k: usize, scale: f64, rest: usize) {
    for j in 0..rest {
        let Some(Ok(c)) = tail
            .get_mut(j * m + k..j * m + k + 8)
            .map(<&mut [f64; 8]>::try_from)
        else {
            return;
        };
        let mut acc = [0.0; 4];
        for l in 0..4 {
            acc[l] = v[l] * c[l] + v[l + 4] * c[l + 4];
        }
        let t = scale * ((acc[0] + acc[1]) + (acc[2] + acc[3]));
        for i in 0..8 {
            c[i] -= t * v[i];
        }
    }
}

/// [`householder_qr_body`] instantiated for the column length m (fused multiply-adds for long columns only).
#[inline(always)]
fn householder_qr_sized<const FUSED: bool>(w: &mut [f64], m: usize, ncols: usize, nref: usize) {
    if m >= LONG_COLUMNS {
        householder_qr_body::<true, FUSED>(w, m, ncols, nref);
    } else {
        householder_qr_body::<false, false>(w, m, ncols, nref);
    }
}

simd_dispatch_fused! {
    /// [`householder_qr_body`], compiled for the baseline, for AVX2, and for AVX2 with FMA.
    pub fn householder_qr(w: &mut [f64], m: usize, ncols: usize, nref: usize) => householder_qr_sized
}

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
/// rows in registers ([`gram_rows`]) and its factor about 140 multiply-adds on a small array: 2 064
/// instructions against 3 415 for the Householder sweeps and the row supports they are chosen by, and a much
/// shorter chain of dependent operations (the QR waits on a norm, a root and a division per column before it
/// can touch the next). The price is accuracy: the Gram matrix is C^T C rounded, so R carries relative errors
/// near eps kappa(C)^2 where a QR has eps kappa(C). At kappa(C) = 1e3 that is 2.2e-10, the hard set's own
/// tolerance for that kappa (1000 eps kappa); the arms of the development set have kappa(C) = 9..131.
/// Anything worse conditioned, rank-deficient or larger goes to the QR.
///
/// The bound is the comparison matrix's: with M(R)_ii = |R_ii| and M(R)_ij = -|R_ij|, |R^{-1}| <= M(R)^{-1}
/// entry by entry, so kappa_inf(R) <= ||R||_inf ||M(R)^{-1} e||_inf, one back substitution. It is not a bound
/// on kappa_2 (that can be up to n times kappa_inf), but it lies above kappa_2 on every full-rank problem of the
/// development and hard sets with m >= n and n <= 16 (the arms: bounds 23..514 for kappa_2 9..131; kappa_2 =
/// 6e4 gives 1e5).
#[inline(always)]
fn gram_cholesky_body(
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

/// The zero pattern of the rows of a column-major m x n matrix: for each row its first and last non-zero column
/// (both n for an all-zero row). One pass down the columns with selects instead of branches, so it vectorises.
#[inline(always)]
fn row_supports_body(c: &[f64], m: usize, n: usize, first: &mut [usize], last: &mut [usize]) {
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
fn givens_qr_body(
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

/// Triangles smaller than this are solved column by column: the blocked loops' set-up costs more than the
/// passes they save.
const BLOCKED_MIN: usize = 20;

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
/// independent vector operations: timed inside a cold solve, 6.9 -> 3.4 us at n = 40 with 10 rows (random_max_1) and
/// 12.3 -> 6.3 us with 20 (random_max_2); 90 000 -> 57 000 instructions on the first.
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
/// operands in an order that respects those dependencies, hence the same bits. At n = 40 with 10 rows
/// (random_max_1) that took 7.9 -> 5.9 us, for about 22 000 more instructions of loop overhead.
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

/// An orthonormal basis of the null space of the upper triangular R (n x n, leading dimension n), into `v`
/// (n x k, column-major); returns k.
///
/// Householder QR of R^T, whose columns are R's rows, taken in order: a row whose remainder (its part
/// orthogonal to the rows kept before it, after the reflections so far) is at most `tol` is dependent and
/// gets no reflection; each other row gets one. With r rows kept, Q's columns r..n (Q e_j =
/// H_0 ... H_{r-1} e_j) are an orthonormal basis of the complement of R's row space. `m` (n x n) and `tau`
/// (n) are scratch.
#[inline(always)]
fn null_space_upper_body<const LONG: bool>(
    r: &[f64],
    n: usize,
    tol: f64,
    m: &mut [f64],
    tau: &mut [f64],
    v: &mut [f64],
) -> usize {
    // M = R^T: column i is row i of R. Rows of R from `live` on are zero (a C with fewer rows than columns
    // leaves the last n - mc): reflections leave such a column zero, so they are not applied to it.
    let mut live = 0;
    for i in 0..n {
        let mut nz = false;
        for j in 0..n {
            let v = if j >= i { r[j * n + i] } else { 0.0 };
            nz |= v != 0.0;
            m[i * n + j] = v;
        }
        if nz {
            live = i + 1;
        }
    }
    let mut rank = 0;
    for i in 0..live {
        if rank == n {
            break;
        }
        let (head, tail) = m.split_at_mut((i + 1) * n);
        let col = &mut head[i * n..i * n + n];
        // The remainder of row i: its entries from `rank` on, after the reflections so far.
        let alpha = norm2(&col[rank..]);
        if alpha.is_nan() || alpha <= tol {
            continue;
        }
        // Reflector `rank`: v = x - beta e_0 on rows rank.., stored in place in column i (zero above).
        let x0 = col[rank];
        let beta = if x0 >= 0.0 { -alpha } else { alpha };
        col[rank] = x0 - beta;
        let t0 = 1.0 / (alpha * (alpha + x0.abs()));
        let vk = &col[rank..];
        // Four columns per sweep when they are long: their dot products share the loads of vk (the same sums as
        // one at a time).
        let rest = live - i - 1;
        let mut j = 0;
        while LONG && j + 4 <= rest {
            let cs = |t: usize| &tail[(j + t) * n + rank..(j + t) * n + n];
            let d = dot4(vk, cs(0), cs(1), cs(2), cs(3));
            for (t, dt) in d.iter().enumerate() {
                axpy(-t0 * dt, vk, &mut tail[(j + t) * n + rank..(j + t) * n + n]);
            }
            j += 4;
        }
        for j in j..rest {
            let c = &mut tail[j * n + rank..j * n + n];
            let t = t0 * dot(vk, c);
            axpy(-t, vk, c);
        }
        // Keep the reflector where the basis step can find it: column `rank` of m is free (rank <= i).
        tau[rank] = t0;
        if rank != i {
            let (lo, hi) = m.split_at_mut(i * n);
            lo[rank * n..rank * n + n].copy_from_slice(&hi[..n]);
        }
        rank += 1;
    }
    // Q e_j = H_0 ... H_{rank-1} e_j for j = rank + l, the reflections applied last-first to every column (for
    // long columns four at a time, sharing the loads of the reflector; each column sees the same operations).
    let kn = n - rank;
    for l in 0..kn {
        let w = &mut v[l * n..l * n + n];
        w.fill(0.0);
        w[rank + l] = 1.0;
    }
    for k in (0..rank).rev() {
        let vk = &m[k * n + k..k * n + n];
        let mut l = 0;
        while LONG && l + 4 <= kn {
            let ws = |t: usize| &v[(l + t) * n + k..(l + t) * n + n];
            let d = dot4(vk, ws(0), ws(1), ws(2), ws(3));
            for (t, dt) in d.iter().enumerate() {
                axpy(-tau[k] * dt, vk, &mut v[(l + t) * n + k..(l + t) * n + n]);
            }
            l += 4;
        }
        for l in l..kn {
            let w = &mut v[l * n + k..l * n + n];
            let t = tau[k] * dot(vk, w);
            axpy(-t, vk, w);
        }
    }
    kn
}

/// An orthonormal basis of the null space of an upper triangular R (n x n, leading dimension n) whose rows
/// from `live` on are zero and whose leading live x live triangle R1 has every pivot above `tol`: the common
/// case of a C with fewer rows than columns. Then R = [R1 R2; 0 0] has the null space spanned by the columns
/// of [-R1^{-1} R2; I], k = n - live back substitutions with R1 and a Gram-Schmidt orthonormalisation,
/// instead of [`null_space_upper`]'s reflections of all of R's rows (at 30 x 40: 133 000 instructions against
/// 38 000, the orthonormalisation included). Each column's substitution is backward stable, so R v is at rounding level against
/// |R1| |v| as for the reflections, whatever R1's conditioning. Into `v` (n x k, column-major); `coef` and
/// `scratch` (k) are work. Returns k, or None when R is not of that shape, or when a column of
/// [-R1^{-1} R2; I] is so long (R1 ill-conditioned) that its orthonormalisation would lose digits: the
/// caller then takes [`null_space_upper`].
pub fn null_space_trapezoid(
    r: &[f64],
    n: usize,
    live: usize,
    tol: f64,
    v: &mut [f64],
    coef: &mut [f64],
    scratch: &mut [f64],
) -> Option<usize> {
    /// The longest column of [-R1^{-1} R2; I] (against its unit part) that the orthonormalisation takes.
    const MAX_GROWTH: f64 = 1e6;
    if live == 0 || live >= n {
        return None;
    }
    for i in 0..live {
        if r[i * n + i].abs().partial_cmp(&tol) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
    }
    for j in live..n {
        if r[j * n + live..j * n + j + 1].iter().any(|&x| x != 0.0) {
            return None;
        }
    }
    let k = n - live;
    // The k columns of -R1^{-1} R2 by one back substitution for all of them: at each pivot the k
    // substitutions take one step each, independent of one another, where k solves in turn would each be one
    // chain of dependent divisions.
    for l in 0..k {
        let w = &mut v[l * n..l * n + n];
        let c = (live + l) * n;
        for (o, x) in w[..live].iter_mut().zip(&r[c..c + live]) {
            *o = -x;
        }
        w[live..].fill(0.0);
        w[live + l] = 1.0;
    }
    for j in (0..live).rev() {
        let (rj, piv) = (&r[j * n..j * n + j], r[j * n + j]);
        for w in v[..k * n].chunks_exact_mut(n) {
            let xj = w[j] / piv;
            w[j] = xj;
            axpy(-xj, rj, &mut w[..j]);
        }
    }
    for l in 0..k {
        let (done, rest) = v.split_at_mut(l * n);
        let w = &mut rest[..n];
        let (before, after) = orthogonalize(done, l, w, coef, scratch);
        if !(before <= MAX_GROWTH && after >= 1.0 / MAX_GROWTH) {
            // (Also a NaN.)
            return None;
        }
        let inv = 1.0 / after;
        for x in w.iter_mut() {
            *x *= inv;
        }
    }
    Some(k)
}

/// [`null_space_upper_body`] instantiated for the order n.
#[inline(always)]
fn null_space_upper_sized(
    r: &[f64],
    n: usize,
    tol: f64,
    m: &mut [f64],
    tau: &mut [f64],
    v: &mut [f64],
) -> usize {
    if n >= LONG_COLUMNS {
        null_space_upper_body::<true>(r, n, tol, m, tau, v)
    } else {
        null_space_upper_body::<false>(r, n, tol, m, tau, v)
    }
}

simd_dispatch! {
    /// [`null_space_upper_body`], compiled for the baseline and for AVX2.
    pub fn null_space_upper(r: &[f64], n: usize, tol: f64, m: &mut [f64], tau: &mut [f64], v: &mut [f64]) -> usize => null_space_upper_sized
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
mod tests {
    use super::super::kernels::tests::data;
    use super::super::kernels::tests::running_version;
    use super::*;

    /// An upper triangular n x n matrix (leading dimension ld) with a well-scaled diagonal.
    fn upper(n: usize, ld: usize, seed: u64) -> Vec<f64> {
        let mut r = data(ld * n, seed);
        for j in 0..n {
            for i in j + 1..ld {
                r[j * ld + i] = 0.0;
            }
            r[j * ld + j] = 1.0 + r[j * ld + j].abs();
        }
        r
    }

    /// R (n x n, column-major, zero below the diagonal and from row m on) of the Householder QR of the m x n
    /// column-major c, and its largest column norm.
    fn r_of_qr(mut c: Vec<f64>, m: usize, n: usize) -> (Vec<f64>, f64) {
        householder_qr(&mut c, m, n, n);
        let mut rr = vec![0.0; n * n];
        for j in 0..n {
            for i in 0..=j.min(m - 1) {
                rr[j * n + i] = c[j * m + i];
            }
        }
        let rmax = (0..n)
            .map(|j| norm2(&rr[j * n..j * n + j + 1]))
            .fold(0.0, f64::max);
        (rr, rmax)
    }

    /// R with the rows rotated in one at a time, in order (the reference for `rotate_rows_in`'s order).
    fn rotated_one_by_one(r: &[f64], n: usize, rows: impl Iterator<Item = Vec<f64>>) -> Vec<f64> {
        let mut r = r.to_vec();
        for mut row in rows {
            rotate_row_in_place(&mut r, n, &mut row);
        }
        r
    }

    #[test]
    fn reflected_rows_survive_squares_that_overflow_or_underflow() {
        // Entries near 1e160 (squares overflow) and 1e-160 (squares underflow) take the scaled reflections:
        // R_e^T R_e = R^T R + W W^T to rounding, relative to the data's scale.
        let n = 24;
        let k = 5;
        for mag in [1e160, 1e-160] {
            let r: Vec<f64> = upper(n, n, 77).iter().map(|v| v * mag).collect();
            let w: Vec<f64> = data(n * k, 78).iter().map(|v| v * mag).collect();
            let mut re = r.clone();
            let (mut rows, mut rt, mut sv) = (vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n]);
            add_rows(&mut re, n, &w, k, 1.0, &mut rows, &mut rt, &mut sv);
            let unit = |v: &[f64]| v.iter().map(|x| x / mag).collect::<Vec<f64>>();
            let (r1, re1, w1) = (unit(&r), unit(&re), unit(&w));
            for a in 0..n {
                for b in 0..n {
                    let old: f64 = (0..n).map(|i| r1[a * n + i] * r1[b * n + i]).sum();
                    let new: f64 = (0..n).map(|i| re1[a * n + i] * re1[b * n + i]).sum();
                    let ww: f64 = (0..k).map(|l| w1[l * n + a] * w1[l * n + b]).sum();
                    assert!(
                        (new - old - ww).abs() <= 1e-11 * (1.0 + (old + ww).abs()),
                        "magnitude {mag:e}: ({a},{b}) {new} against {}",
                        old + ww
                    );
                }
            }
        }
    }

    #[test]
    fn upper_times_acc_sums_each_entry_in_row_order() {
        // out += R (alpha v) by columns gives, entry by entry, the bits of the row-by-row sum that starts
        // from out and adds r_ij (alpha v_j) for j = i, i + 1, ... (the order the passes' old loops used); the
        // baseline and AVX2 versions agree bit for bit.
        for n in [0, 1, 3, 4, 7, 13, 26, 40] {
            let r = upper(n, n, 31 + n as u64);
            let v = data(n, 5);
            let out0 = data(n, 9);
            for alpha in [1.0, -1.0, 0.5] {
                let (mut o1, mut o2) = (out0.clone(), out0.clone());
                upper_times_acc(&r, n, alpha, &v, &mut o1);
                upper_times_acc_body(&r, n, alpha, &v, &mut o2);
                assert_eq!(o1, o2, "upper_times_acc n={n}");
                for i in 0..n {
                    let mut s = out0[i];
                    for j in i..n {
                        s += r[j * n + i] * (alpha * v[j]);
                    }
                    assert_eq!(o1[i], s, "entry {i}, n={n}, alpha={alpha}");
                }
            }
        }
    }

    #[test]
    fn null_space_of_a_rank_deficient_factor() {
        for (n, r, m) in [
            (2, 1, 2),
            (7, 5, 6),
            (7, 3, 13),
            (13, 9, 13),
            (26, 20, 30),
            (40, 30, 30),
        ] {
            // C = A B (m x n, rank r: its first r columns independent, the rest dependent), then R from its QR.
            let a = data(m * r, (n * 7 + r) as u64);
            let b = data(r * n, (n * 11 + r) as u64);
            let mut c = vec![0.0; m * n];
            for j in 0..n {
                for i in 0..m {
                    c[j * m + i] = (0..r).map(|l| a[l * m + i] * b[j * r + l]).sum();
                }
            }
            let (rr, rmax) = r_of_qr(c, m, n);
            let (mut m1, mut m2) = (vec![0.0; n * n], vec![0.0; n * n]);
            let (mut t1, mut t2) = (vec![0.0; n], vec![0.0; n]);
            let (mut v1, mut v2) = (vec![0.0; n * n], vec![0.0; n * n]);
            let k = null_space_upper(&rr, n, 1e-9 * rmax, &mut m1, &mut t1, &mut v1);
            let k2 = null_space_upper_sized(&rr, n, 1e-9 * rmax, &mut m2, &mut t2, &mut v2);
            assert_eq!((k, &v1), (k2, &v2), "dispatched n={n}");
            assert_eq!(k, n - r, "nullity n={n} r={r}");
            for l in 0..k {
                let vl = &v1[l * n..l * n + n];
                // R v = 0 (to the rank tolerance), and V orthonormal.
                for i in 0..n {
                    let rv: f64 = (i..n).map(|j| rr[j * n + i] * vl[j]).sum();
                    assert!(rv.abs() <= 1e-9 * rmax, "R v = 0, n={n} l={l}: {rv}");
                }
                for l2 in 0..k {
                    let d = dot(vl, &v1[l2 * n..l2 * n + n]);
                    let want = if l == l2 { 1.0 } else { 0.0 };
                    assert!((d - want).abs() <= 1e-12, "orthonormal, n={n}");
                }
            }
        }
    }

    /// The null basis of a C with fewer rows than columns from R's leading triangle: the same space as the
    /// reflections' basis, orthonormal, R V at rounding level; and the refusals that send the caller to
    /// the reflections.
    #[test]
    fn null_space_of_a_trapezoid_matches_the_reflections() {
        for (n, mc) in [
            (2, 1),
            (7, 6),
            (13, 9),
            (26, 20),
            (40, 30),
            (40, 20),
            (40, 39),
        ] {
            let (rr, rmax) = r_of_qr(data(mc * n, (n * 13 + mc) as u64), mc, n);
            let tol = 1e-9 * rmax;
            let (mut v1, mut v2) = (vec![0.0; n * n], vec![0.0; n * n]);
            let (mut m, mut t) = (vec![0.0; n * n], vec![0.0; n]);
            let (mut coef, mut scratch) = (vec![0.0; n], vec![0.0; n]);
            let k1 = null_space_upper(&rr, n, tol, &mut m, &mut t, &mut v1);
            let k2 = null_space_trapezoid(&rr, n, mc, tol, &mut v2, &mut coef, &mut scratch);
            assert_eq!(Some(k1), k2, "nullity n={n} mc={mc}");
            let k = k1;
            assert_eq!(k, n - mc);
            for a in 0..n {
                for b in 0..n {
                    // The same projector V V^T.
                    let p1: f64 = (0..k).map(|l| v1[l * n + a] * v1[l * n + b]).sum();
                    let p2: f64 = (0..k).map(|l| v2[l * n + a] * v2[l * n + b]).sum();
                    assert!(
                        (p1 - p2).abs() < 1e-12,
                        "projector n={n} mc={mc}: {p1} vs {p2}"
                    );
                }
            }
            for l in 0..k {
                for l2 in 0..k {
                    let g: f64 = (0..n).map(|i| v2[l * n + i] * v2[l2 * n + i]).sum();
                    let want = if l == l2 { 1.0 } else { 0.0 };
                    assert!((g - want).abs() < 1e-14, "orthonormal n={n} mc={mc}");
                }
                for i in 0..mc {
                    let rv: f64 = (i..n).map(|j| rr[j * n + i] * v2[l * n + j]).sum();
                    let scale: f64 = (i..n).map(|j| (rr[j * n + i] * v2[l * n + j]).abs()).sum();
                    assert!(
                        rv.abs() <= 1e-14 * scale.max(rmax),
                        "R v = 0, n={n} mc={mc}"
                    );
                }
            }
        }
        // Refusals.
        let (n, mc) = (7, 4);
        let (rr, _) = r_of_qr(data(mc * n, 3), mc, n);
        let (mut v, mut coef, mut scratch) = (vec![0.0; n * n], vec![0.0; n], vec![0.0; n]);
        let mut try_r = |r: &[f64], live: usize| {
            null_space_trapezoid(r, n, live, 1e-9, &mut v, &mut coef, &mut scratch)
        };
        assert_eq!(try_r(&rr, mc), Some(n - mc));
        assert_eq!(try_r(&rr, n), None, "no zero rows");
        assert_eq!(try_r(&rr, 0), None, "no triangle");
        // A row past `live` that is not zero.
        assert_eq!(try_r(&rr, mc - 1), None, "row mc - 1 is not zero");
        // A pivot at the tolerance.
        let mut small = rr.clone();
        small[2 * n + 2] = 1e-9;
        assert_eq!(try_r(&small, mc), None, "small pivot");
        // An ill-conditioned triangle: [-R1^{-1} R2; I] too long.
        let mut ill = rr.clone();
        ill[3 * n + 3] = 1e-8;
        ill[6 * n + 3] = 1.0;
        assert_eq!(try_r(&ill, mc), None, "growth");
        let mut nan = rr.clone();
        nan[5 * n + 1] = f64::NAN;
        assert_eq!(try_r(&nan, mc), None, "NaN");
    }

    #[test]
    fn dispatched_factorisations_match_the_baseline_bit_for_bit() {
        for n in [1usize, 3, 4, 7, 13, 19, 20, 26, 40] {
            for m in [n.saturating_sub(2).max(1), n, n + 6] {
                let mut c = data(m * (n + 1), (m * 1000 + n) as u64);
                // Structured zeros, as in a Jacobian over damping rows.
                for i in 0..m {
                    for j in 0..n {
                        if (i + 2 * j) % 5 == 0 {
                            c[j * m + i] = 0.0;
                        }
                    }
                }
                let (mut h1, mut h2) = (c.clone(), c.clone());
                householder_qr(&mut h1, m, n + 1, n);
                // (The dispatched version has the bits of the body in the version that runs, `fused`.)
                running_version!(householder_qr_sized(&mut h2, m, n + 1, n));
                assert_eq!(h1, h2, "householder m={m} n={n}");
                let (mut r1, mut r2) = (vec![0.0; n * n], vec![0.0; n * n]);
                let (mut q1, mut q2) = (vec![0.0; n], vec![0.0; n]);
                let a1 = gram_cholesky(&c, m, n, 1e12, &mut r1, &mut q1);
                let a2 = gram_cholesky_body(&c, m, n, 1e12, &mut r2, &mut q2);
                assert_eq!((a1, &r1, &q1), (a2, &r2, &q2), "gram m={m} n={n}");
                let (mut f1, mut l1, mut f2, mut l2) =
                    (vec![0; m], vec![0; m], vec![0; m], vec![0; m]);
                row_supports(&c, m, n, &mut f1, &mut l1);
                row_supports_body(&c, m, n, &mut f2, &mut l2);
                assert_eq!((&f1, &l1), (&f2, &l2), "row supports m={m} n={n}");
                let mut rr = [vec![0.0; n * n], vec![0.0; n * n]];
                let mut g = [vec![0.0; n], vec![0.0; n]];
                let mut w = [vec![0.0; n], vec![0.0; n]];
                let mut rend = [vec![0; n], vec![0; n]];
                let mut placed = [vec![false; m], vec![false; m]];
                let [rr1, rr2] = &mut rr;
                let [g1, g2] = &mut g;
                let [w1, w2] = &mut w;
                let [e1, e2] = &mut rend;
                let [p1, p2] = &mut placed;
                let s1 = givens_qr(&c, m, n, &f1, &l1, rr1, g1, w1, e1, p1);
                let s2 = givens_qr_body(&c, m, n, &f1, &l1, rr2, g2, w2, e2, p2);
                assert_eq!((s1, &rr1, &g1), (s2, &rr2, &g2), "rotations m={m} n={n}");
            }
            let ld = n + 2;
            let r = upper(n, ld, n as u64);
            let b = data(n, 99);
            // Dividing, and multiplying by stored reciprocals of the diagonal.
            let mut recip = vec![0.0; n];
            reciprocals(&r, ld, n, &mut recip);
            let invs: [&[f64]; 2] = [&[], &recip];
            for inv in invs {
                let (mut x1, mut x2) = (b.clone(), b.clone());
                solve_upper(&r, ld, n, inv, &mut x1);
                running_version!(solve_upper_body(&r, ld, n, inv, &mut x2));
                assert_eq!(x1, x2, "solve_upper n={n}");
                // And it solves: R x = b.
                for i in 0..n {
                    // (A random triangle is badly conditioned: the residual is small against |R| |x|.)
                    let rx: f64 = (i..n).map(|j| r[j * ld + i] * x1[j]).sum();
                    let scale: f64 = (i..n).map(|j| (r[j * ld + i] * x1[j]).abs()).sum();
                    assert!(
                        (rx - b[i]).abs() <= 1e-13 * (scale + b[i].abs()),
                        "R x = b, n={n}"
                    );
                }
            }
            // The Tikhonov rows: R_e^T R_e = R^T R + eps I, on both sides of BLOCKED_MIN.
            let rsq = upper(n, n, 3 * n as u64);
            let eps = 0.25;
            let (mut e1, mut e2) = (rsq.clone(), rsq.clone());
            let (mut rows, mut rt) = (vec![0.0; n * n], vec![0.0; n * n]);
            add_tikhonov(&mut e1, n, eps, &mut rows, &mut rt);
            add_tikhonov_body(&mut e2, n, eps, &mut rows, &mut rt);
            assert_eq!(e1, e2, "add_tikhonov n={n}");
            // The anti-diagonal order of a large R does the row-by-row order's rotations on the same operands:
            // the same bits as rotating the rows in one at a time.
            let e3 = rotated_one_by_one(
                &rsq,
                n,
                (0..n).map(|j| {
                    let mut row = vec![0.0; n];
                    row[j] = eps.sqrt();
                    row
                }),
            );
            assert_eq!(e1, e3, "add_tikhonov in rotation order, n={n}");
            for a in 0..n {
                for b in 0..n {
                    let old: f64 = (0..n).map(|i| rsq[a * n + i] * rsq[b * n + i]).sum();
                    let new: f64 = (0..n).map(|i| e1[a * n + i] * e1[b * n + i]).sum();
                    let want = old + if a == b { eps } else { 0.0 };
                    assert!(
                        (new - want).abs() <= 1e-12 * (1.0 + want.abs()),
                        "R_e^T R_e n={n}"
                    );
                    if a > b {
                        assert_eq!(e1[b * n + a], 0.0, "R_e upper triangular n={n}");
                    }
                }
            }
            // Dense rows: R_e^T R_e = R^T R + scale^2 W W^T, dispatched and baseline alike, for a full
            // triangle and for one whose last third of rows is zero (a C with fewer rows than columns).
            let (k, scale) = (n.div_ceil(3), 0.5);
            let mut sv = vec![0.0; n];
            let w = data(n * k, 5 * n as u64);
            let mut trapezoid = rsq.clone();
            for j in 0..n {
                for i in n - n / 3..=j {
                    trapezoid[j * n + i] = 0.0;
                }
            }
            for rsq in [&rsq, &trapezoid] {
                let (mut a1, mut a2) = (rsq.clone(), rsq.clone());
                add_rows(&mut a1, n, &w, k, scale, &mut rows, &mut rt, &mut sv);
                add_rows_body(&mut a2, n, &w, k, scale, &mut rows, &mut rt, &mut sv);
                assert_eq!(a1, a2, "add_rows n={n}");
                if n < BLOCKED_MIN {
                    // (A large R takes the rows in by reflections: the identity below is their test.)
                    let a3 = rotated_one_by_one(
                        rsq,
                        n,
                        (0..k).map(|l| w[l * n..l * n + n].iter().map(|v| scale * v).collect()),
                    );
                    assert_eq!(a1, a3, "add_rows in rotation order, n={n}");
                }
                for a in 0..n {
                    for b in 0..n {
                        let old: f64 = (0..n).map(|i| rsq[a * n + i] * rsq[b * n + i]).sum();
                        let new: f64 = (0..n).map(|i| a1[a * n + i] * a1[b * n + i]).sum();
                        let ww: f64 = (0..k).map(|l| w[l * n + a] * w[l * n + b]).sum();
                        let want = old + scale * scale * ww;
                        assert!(
                            (new - want).abs() <= 1e-12 * (1.0 + want.abs()),
                            "R_e^T R_e with rows, n={n}"
                        );
                        if a > b {
                            assert_eq!(a1[b * n + a], 0.0, "upper triangular with rows, n={n}");
                        }
                        if a == b {
                            assert!(a1[a * n + a] >= 0.0, "non-negative diagonal, n={n}");
                        }
                    }
                }
            }
            for (start, inv) in [0, n / 3, n.saturating_sub(1)]
                .into_iter()
                .flat_map(|start| invs.map(|inv| (start, inv)))
            {
                let mut b = data(n, 7);
                b[..start].fill(0.0);
                let (mut y1, mut y2) = (b.clone(), b.clone());
                solve_upper_transpose_from(&r, ld, n, start, inv, &mut y1);
                solve_upper_transpose_from_body(&r, ld, n, start, inv, &mut y2);
                assert_eq!(y1, y2, "solve_upper_transpose_from n={n} start={start}");
                for j in 0..n {
                    let rty: f64 = (0..=j).map(|i| r[j * ld + i] * y1[i]).sum();
                    let scale: f64 = (0..=j).map(|i| (r[j * ld + i] * y1[i]).abs()).sum();
                    assert!(
                        (rty - b[j]).abs() <= 1e-13 * (scale + b[j].abs()),
                        "R^T y = b, n={n}"
                    );
                }
            }
            // All rows of B at once: M R = B, row i of M against the transposed solve of row i, for rows
            // with leading zeros (a bound's, one arm's of two) and dense ones.
            for (rows, inv) in [1usize, 5, 2 * n + 3]
                .into_iter()
                .flat_map(|rows| invs.map(|inv| (rows, inv)))
            {
                let mut bm = data(rows * n, 11 * rows as u64);
                for i in 0..rows {
                    for j in 0..(i % 3) * n / 3 {
                        bm[j * rows + i] = 0.0;
                    }
                }
                let (mut m1, mut m2) = (bm.clone(), bm.clone());
                solve_upper_right(&r, ld, n, inv, &mut m1, rows);
                running_version!(solve_upper_right_body(&r, ld, n, inv, &mut m2, rows));
                assert_eq!(m1, m2, "solve_upper_right n={n} rows={rows}");
                for i in 0..rows {
                    let mut y: Vec<f64> = (0..n).map(|j| bm[j * rows + i]).collect();
                    solve_upper_transpose(&r, ld, n, inv, &mut y);
                    for j in 0..n {
                        let mj = m1[j * rows + i];
                        if bm[..(j + 1) * rows]
                            .iter()
                            .skip(i)
                            .step_by(rows)
                            .all(|&v| v == 0.0)
                        {
                            assert_eq!(mj, 0.0, "leading zeros kept, n={n} row {i}");
                        }
                        // Both are backward stable: compare against R^T's row sums of |entries|.
                        let scale: f64 = (0..=j).map(|k| (r[j * ld + k] * y[k]).abs()).sum();
                        assert!(
                            (mj - y[j]).abs()
                                <= 1e-12 * (scale + bm[j * rows + i].abs()) / r[j * ld + j].abs(),
                            "M R = B against R^T y = b, n={n} row {i} col {j}: {mj} vs {}",
                            y[j]
                        );
                    }
                }
            }
        }
        // A zero pivot gives a zero column, never a NaN.
        let mut r = upper(4, 4, 1);
        r[2 * 4 + 2] = 0.0;
        let mut mm = data(3 * 4, 2);
        solve_upper_right(&r, 4, 4, &[], &mut mm, 3);
        assert!(mm.iter().all(|v| v.is_finite()));
        assert!(mm[2 * 3..3 * 3].iter().all(|&v| v == 0.0));
    }

    /// The Gram path's R and g against the Householder QR's (rows up to sign), its ||d||^2, and its refusals:
    /// a badly conditioned, a rank-deficient and a non-finite C go to the QR.
    #[test]
    fn gram_cholesky_matches_the_qr_and_refuses_what_it_cannot_do_well() {
        for (m, n, seed) in [
            (13, 7, 1),
            (10, 7, 2),
            (7, 7, 3),
            (9, 4, 4),
            (1, 1, 5),
            (30, 6, 6),
        ] {
            let cd = data(m * (n + 1), seed);
            let (mut r, mut g) = (vec![f64::NAN; n * n], vec![f64::NAN; n]);
            let dd = gram_cholesky(&cd, m, n, 1e6, &mut r, &mut g).expect("well conditioned");
            let d2: f64 = cd[n * m..].iter().map(|v| v * v).sum();
            assert!((dd - d2).abs() <= 1e-14 * d2, "||d||^2");
            let mut hq = cd.clone();
            householder_qr(&mut hq, m, n + 1, n);
            for i in 0..n {
                let sign = hq[i * m + i].signum() * r[i * n + i].signum();
                assert!(r[i * n + i] > 0.0, "positive pivot");
                for j in 0..n {
                    let want = if i <= j { sign * hq[j * m + i] } else { 0.0 };
                    let got = r[j * n + i];
                    assert!(
                        (got - want).abs() <= 1e-11 * (1.0 + want.abs()),
                        "R ({i},{j}) m={m} n={n}"
                    );
                }
                let gw = sign * hq[n * m + i];
                assert!((g[i] - gw).abs() <= 1e-11 * (1.0 + gw.abs()), "g {i}");
            }
        }
        // kappa(C) = 1e4: refused at a bound of 1e3, taken at 1e6.
        let (m, n) = (9, 3);
        let mut cd = data(m * (n + 1), 9);
        for i in 0..m {
            cd[2 * m + i] = cd[i] + 1e-4 * cd[2 * m + i];
        }
        let (mut r, mut g) = (vec![0.0; n * n], vec![0.0; n]);
        assert!(
            gram_cholesky(&cd, m, n, 1e3, &mut r, &mut g).is_none(),
            "ill-conditioned"
        );
        assert!(
            gram_cholesky(&cd, m, n, 1e9, &mut r, &mut g).is_some(),
            "within a loose bound"
        );
        // A repeated column (rank deficient), a NaN, too few rows, too many columns.
        let mut dup = data(m * (n + 1), 10);
        let (c0, rest) = dup.split_at_mut(m);
        rest[m..2 * m].copy_from_slice(c0);
        assert!(
            gram_cholesky(&dup, m, n, 1e3, &mut r, &mut g).is_none(),
            "rank deficient"
        );
        let mut nan = data(m * (n + 1), 11);
        nan[m + 2] = f64::NAN;
        assert!(
            gram_cholesky(&nan, m, n, 1e3, &mut r, &mut g).is_none(),
            "NaN"
        );
        // Entries whose Gram matrix overflows or underflows: refused (the QR scales its norms), never a NaN
        // or infinite factor handed on.
        for scale in [1e160, 1e-150, 1e-170] {
            let big: Vec<f64> = data(m * (n + 1), 14).iter().map(|v| v * scale).collect();
            assert!(
                gram_cholesky(&big, m, n, 1e3, &mut r, &mut g).is_none(),
                "scale {scale:e}"
            );
        }
        let wide = data(2 * 4, 12);
        let (mut r3, mut g3) = (vec![0.0; 9], vec![0.0; 3]);
        assert!(
            gram_cholesky(&wide, 2, 3, 1e3, &mut r3, &mut g3).is_none(),
            "m < n"
        );
        let big = GRAM_MAX_N + 1;
        let tall = data(2 * big * (big + 1), 13);
        let (mut rb, mut gb) = (vec![0.0; big * big], vec![0.0; big]);
        assert!(
            gram_cholesky(&tall, 2 * big, big, 1e3, &mut rb, &mut gb).is_none(),
            "n > GRAM_MAX_N"
        );
    }

    /// R^T R, R^T g and ||g||^2 + rss from either QR must equal C^T C, C^T d and ||d||^2.
    fn check_qr(c: &[f64], m: usize, n: usize) {
        let cd: Vec<f64> = c.to_vec();
        let (mut first, mut last) = (vec![0; m], vec![0; m]);
        row_supports(&cd, m, n, &mut first, &mut last);
        let mut rr = vec![0.0; n * n];
        let mut g = vec![0.0; n];
        let (mut w, mut rend, mut placed) = (vec![0.0; n], vec![0; n], vec![false; m]);
        let rss = givens_qr(
            &cd,
            m,
            n,
            &first,
            &last,
            &mut rr,
            &mut g,
            &mut w,
            &mut rend,
            &mut placed,
        );
        let mut hq = cd.clone();
        householder_qr(&mut hq, m, n + 1, n);
        let k = m.min(n);
        let rh = |i: usize, j: usize| if i <= j && i < k { hq[j * m + i] } else { 0.0 };
        let gh: Vec<f64> = (0..n)
            .map(|i| if i < k { hq[n * m + i] } else { 0.0 })
            .collect();
        let rss_h: f64 = hq[n * m + k..n * m + m].iter().map(|v| v * v).sum();
        let scale: f64 = cd.iter().map(|v| v * v).sum::<f64>().max(1.0);
        for a in 0..n {
            for b in 0..n {
                let ctc: f64 = (0..m).map(|i| cd[a * m + i] * cd[b * m + i]).sum();
                let rg: f64 = (0..n).map(|i| rr[i * n + a] * rr[i * n + b]).sum();
                let rh2: f64 = (0..n).map(|i| rh(i, a) * rh(i, b)).sum();
                assert!((ctc - rg).abs() <= 1e-12 * scale, "givens R^T R ({a},{b})");
                assert!(
                    (ctc - rh2).abs() <= 1e-12 * scale,
                    "householder R^T R ({a},{b})"
                );
            }
            let ctd: f64 = (0..m).map(|i| cd[a * m + i] * cd[n * m + i]).sum();
            let rtg: f64 = (0..n).map(|i| rr[i * n + a] * g[i]).sum();
            let rtg_h: f64 = (0..n).map(|i| rh(i, a) * gh[i]).sum();
            assert!((ctd - rtg).abs() <= 1e-12 * scale, "givens R^T g ({a})");
            assert!(
                (ctd - rtg_h).abs() <= 1e-12 * scale,
                "householder R^T g ({a})"
            );
        }
        let dd: f64 = cd[n * m..].iter().map(|v| v * v).sum();
        let gg: f64 = g.iter().map(|v| v * v).sum();
        let gg_h: f64 = gh.iter().map(|v| v * v).sum();
        assert!((dd - gg - rss).abs() <= 1e-12 * scale);
        assert!((dd - gg_h - rss_h).abs() <= 1e-12 * scale);
        for i in 0..n {
            for j in 0..i {
                assert_eq!(rr[i * n + j], 0.0, "givens R not upper triangular");
            }
        }
    }

    /// A column-major m x (n+1) matrix from rows.
    fn from_rows(rows: &[&[f64]]) -> (Vec<f64>, usize, usize) {
        let m = rows.len();
        let n = rows[0].len() - 1;
        let mut c = vec![0.0; m * (n + 1)];
        for (i, r) in rows.iter().enumerate() {
            for (j, v) in r.iter().enumerate() {
                c[j * m + i] = *v;
            }
        }
        (c, m, n)
    }

    #[test]
    fn rotations_and_reflections_agree_on_structured_matrices() {
        // A Jacobian over damping rows, a repeated singleton, an all-zero row, a block-diagonal pair and an
        // empty column (rank deficient).
        let (c, m, n) = from_rows(&[
            &[1.0, 2.0, 0.0, -1.0, 0.0, 0.5],
            &[0.0, 3.0, 1.0, 0.0, 0.0, -2.0],
            &[0.1, 0.0, 0.0, 0.0, 0.0, 1.0],
            &[0.0, 0.0, 0.0, 2.0, 0.0, 0.3],
            &[0.0, 0.0, 0.0, 2.0, 0.0, -0.7],
            &[0.0, 0.0, 0.0, 0.0, 0.0, 4.0],
            &[0.0, 0.0, 5.0, 0.0, 0.0, 0.0],
        ]);
        check_qr(&c, m, n);
        // Fewer rows than columns.
        let (c, m, n) = from_rows(&[&[1.0, 2.0, 3.0, 4.0], &[0.0, 0.0, 1.0, 1.0]]);
        check_qr(&c, m, n);
        // Two arms: block-diagonal Jacobians then a diagonal.
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for a in 0..2 {
            for r in 0..3 {
                let mut row = vec![0.0; 9];
                for j in 0..4 {
                    row[4 * a + j] = ((r * 7 + j * 3 + a) as f64).sin();
                }
                row[8] = r as f64 - 1.0;
                rows.push(row);
            }
        }
        for j in 0..8 {
            let mut row = vec![0.0; 9];
            row[j] = 0.1 * (j + 1) as f64;
            rows.push(row);
        }
        let refs: Vec<&[f64]> = rows.iter().map(|r| r.as_slice()).collect();
        let (c, m, n) = from_rows(&refs);
        check_qr(&c, m, n);
        // Dense, at sizes where reflectors of exactly 8 entries (and fewer) meet columns with 8 rows left.
        for (m, n) in [(8, 7), (9, 8), (12, 7), (13, 7), (16, 9), (20, 12)] {
            let mut c = super::super::kernels::tests::data(m * (n + 1), (m * 31 + n) as u64);
            for (i, v) in c.iter_mut().enumerate() {
                *v += if i % (m + 1) == 0 { 1.0 } else { 0.0 };
            }
            check_qr(&c, m, n);
        }
        // An arm: a 6 x 7 Jacobian over damping rows (reflectors of 7 entries).
        let mut c = super::super::kernels::tests::data(13 * 8, 5);
        for j in 0..8 {
            for i in 6..13 {
                c[j * 13 + i] = if j < 7 && i == 6 + j { 0.1 } else { 0.0 };
            }
        }
        check_qr(&c, 13, 7);
    }
}
