//! Hand-written dense kernels on raw slices.
//!
//! At the sizes of a control tableau (n = 6..40) faer's generic kernels carry set-up overhead (views, strides,
//! dispatch) that costs more than the arithmetic, so the inner loops of the solver are plain slice loops. They use
//! `a * b + c` with several independent accumulators rather than `f64::mul_add`, which is a slow library call in a
//! default release build without FMA hardware enabled.

/// x . y over the common length, with four accumulators.
#[inline]
pub fn dot(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut s0 = 0.0;
    let mut s1 = 0.0;
    let mut s2 = 0.0;
    let mut s3 = 0.0;
    let mut xc = x.chunks_exact(4);
    let mut yc = y.chunks_exact(4);
    for (a, b) in (&mut xc).zip(&mut yc) {
        s0 += a[0] * b[0];
        s1 += a[1] * b[1];
        s2 += a[2] * b[2];
        s3 += a[3] * b[3];
    }
    for (a, b) in xc.remainder().iter().zip(yc.remainder()) {
        s0 += a * b;
    }
    (s0 + s1) + (s2 + s3)
}

/// y += alpha x over the common length.
#[inline]
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// Sums of squares in this range are safe to take the root of directly: no entry can have overflowed or
/// lost its digits to underflow.
const SAFE_SQ_MIN: f64 = 1e-280;
const SAFE_SQ_MAX: f64 = 1e280;

/// The Euclidean norm: one pass of squares when that is safe, else scaled against overflow and underflow.
#[inline]
pub fn norm2(x: &[f64]) -> f64 {
    let ss = dot(x, x);
    if (SAFE_SQ_MIN..=SAFE_SQ_MAX).contains(&ss) {
        return ss.sqrt();
    }
    if ss.is_nan() {
        // (The scaled pass's max would skip a NaN.)
        return ss;
    }
    norm2_scaled(x)
}

/// The Euclidean norm, scaled against overflow and underflow.
#[cold]
fn norm2_scaled(x: &[f64]) -> f64 {
    let mut scale: f64 = 0.0;
    for v in x {
        scale = scale.max(v.abs());
    }
    if scale == 0.0 || !scale.is_finite() {
        return scale;
    }
    let inv = 1.0 / scale;
    let mut s = 0.0;
    for v in x {
        let t = v * inv;
        s += t * t;
    }
    scale * s.sqrt()
}

/// Applies the plane rotation [c s; -s c] to the pair of slices (a, b): a <- c a + s b, b <- -s a + c b.
#[inline]
pub fn rotate(c: f64, s: f64, a: &mut [f64], b: &mut [f64]) {
    for (ai, bi) in a.iter_mut().zip(b.iter_mut()) {
        let (x, y) = (*ai, *bi);
        *ai = c * x + s * y;
        *bi = c * y - s * x;
    }
}

/// A rotation (c, s, h) with c a + s b = h = hypot(a, b) and -s a + c b = 0.
#[inline]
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

/// out[k] = col_k . v for the `ncols` columns of the column-major matrix `a` (leading dimension `ld`, rows
/// `v.len()`), four columns per sweep (then two, then one) so each entry of v is loaded once for four
/// independent sums.
#[inline]
pub fn gemv_t(a: &[f64], ld: usize, ncols: usize, v: &[f64], out: &mut [f64]) {
    let n = v.len();
    let mut k = 0;
    while k + 4 <= ncols {
        let c0 = &a[k * ld..k * ld + n];
        let c1 = &a[(k + 1) * ld..(k + 1) * ld + n];
        let c2 = &a[(k + 2) * ld..(k + 2) * ld + n];
        let c3 = &a[(k + 3) * ld..(k + 3) * ld + n];
        let (mut s0, mut s1, mut s2, mut s3) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let vi = v[i];
            s0 += c0[i] * vi;
            s1 += c1[i] * vi;
            s2 += c2[i] * vi;
            s3 += c3[i] * vi;
        }
        out[k] = s0;
        out[k + 1] = s1;
        out[k + 2] = s2;
        out[k + 3] = s3;
        k += 4;
    }
    if k + 2 <= ncols {
        let c0 = &a[k * ld..k * ld + n];
        let c1 = &a[(k + 1) * ld..(k + 1) * ld + n];
        let (mut s0, mut s1) = (0.0, 0.0);
        for i in 0..n {
            s0 += c0[i] * v[i];
            s1 += c1[i] * v[i];
        }
        out[k] = s0;
        out[k + 1] = s1;
        k += 2;
    }
    if k < ncols {
        out[k] = dot(&a[k * ld..k * ld + n], v);
    }
}

/// y += alpha sum_k coef[k] col_k over the `ncols` columns of the column-major matrix `a` (leading dimension `ld`,
/// rows `y.len()`), four columns per sweep (then two, then one) so each entry of y is loaded and stored once
/// for four updates.
#[inline]
pub fn gemv_acc(a: &[f64], ld: usize, ncols: usize, alpha: f64, coef: &[f64], y: &mut [f64]) {
    let n = y.len();
    let mut k = 0;
    while k + 4 <= ncols {
        let c0 = &a[k * ld..k * ld + n];
        let c1 = &a[(k + 1) * ld..(k + 1) * ld + n];
        let c2 = &a[(k + 2) * ld..(k + 2) * ld + n];
        let c3 = &a[(k + 3) * ld..(k + 3) * ld + n];
        let (f0, f1, f2, f3) = (
            alpha * coef[k],
            alpha * coef[k + 1],
            alpha * coef[k + 2],
            alpha * coef[k + 3],
        );
        for i in 0..n {
            y[i] += (f0 * c0[i] + f1 * c1[i]) + (f2 * c2[i] + f3 * c3[i]);
        }
        k += 4;
    }
    if k + 2 <= ncols {
        let c0 = &a[k * ld..k * ld + n];
        let c1 = &a[(k + 1) * ld..(k + 1) * ld + n];
        let (f0, f1) = (alpha * coef[k], alpha * coef[k + 1]);
        for i in 0..n {
            y[i] += f0 * c0[i] + f1 * c1[i];
        }
        k += 2;
    }
    if k < ncols {
        axpy(alpha * coef[k], &a[k * ld..k * ld + n], y);
    }
}
