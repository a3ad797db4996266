//! Householder QR of a column-major matrix, with a trailing right-hand side carried along.

use crate::dense::simd::{
    LONG_COLUMNS, axpy, dot, dot2, dot4_f, dot4_lanes, madd, norm2, simd_dispatch_fused,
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
/// that they do not overlap and tested it at run time on every call.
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
pub(super) fn householder_qr_sized<const FUSED: bool>(
    w: &mut [f64],
    m: usize,
    ncols: usize,
    nref: usize,
) {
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
