//! An orthonormal basis of the null space of an upper triangular (or trapezoidal) R.

use crate::dense::simd::{LONG_COLUMNS, axpy, dot, dot4, norm2, orthogonalize, simd_dispatch};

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
/// instead of [`null_space_upper`]'s reflections of all of R's rows, several times cheaper. Each column's substitution is backward stable, so R v is at rounding level against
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

#[cfg(test)]
mod tests;
