//! Hand-written dense kernels on raw slices.
//!
//! At the sizes of a control tableau (n = 6..40) faer's generic kernels carry set-up overhead (views, strides,
//! dispatch) that costs more than the arithmetic, so the inner loops of the solver are plain slice loops. They use
//! `a * b + c` with several independent accumulators rather than `f64::mul_add`, which is a slow library call in a
//! default release build without FMA hardware enabled.
//!
//! **Reductions in explicit lanes.** A compiler may not reorder a floating-point sum, so a plain `s += a[i] * b[i]`
//! loop runs one scalar multiply-add per entry. Every reduction here keeps four partial sums, one per lane
//! (entry i goes to lane i mod 4), which the compiler maps onto vector registers of any width. The summation
//! order is fixed by the source, not by the instruction set.
//!
//! **Wider vectors when the CPU has them.** [`simd_dispatch!`] compiles a kernel twice, for the baseline x86-64
//! (SSE2, what a default release build targets) and with AVX2, and picks one at run time ([`version`], a cached
//! flag). Both versions do the same multiplications and additions in the same order, so they return
//! bit-identical results.
//!
//! **Fused multiply-adds in the hottest kernels.** The long vector kernels that dominate a large solve (the column
//! updates of [`gemv_acc`], the dot products of [`gemv_t`], the triangular solves built on them, the Householder
//! QR's long columns) have a third version, with AVX2 and FMA, that computes each `a * b + c` with one rounding
//! ([`madd`]), which shortens a large solve noticeably. It runs when the CPU has FMA (every x86-64 with AVX2
//! since 2013 does), so a solve's last bits then differ from the same solve on a CPU without it (they agree to
//! rounding; FMA is the more accurate). Runs on one machine are always reproducible. The cargo feature
//! `reproducible` turns the FMA version off, for bit-identical results on every x86-64 machine.
//!
//! **Every version tested in one build.** [`version`] says which version runs; in the crate's unit tests
//! `with_version` forces one on the calling thread, so that each version is checked against the baseline (bit
//! for bit) or against the portable fused reference (`f64::mul_add`) without a second build.

/// Defines `pub fn $name` as a run-time choice between `$body` compiled for the baseline target and compiled
/// with AVX2 (x86-64 only; elsewhere the baseline alone), by [`version`]. `$body` must be `#[inline(always)]` so
/// that it and the kernels it calls are generated inside each version.
macro_rules! simd_dispatch {
    ($(#[$meta:meta])* pub fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? => $body:path) => {
        $(#[$meta])*
        #[inline]
        pub fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                fn wide($($arg: $ty),*) $(-> $ret)? {
                    $body($($arg),*)
                }
                if $crate::dense::simd::version() != $crate::dense::simd::Version::Baseline {
                    // SAFETY: `version` names AVX2 or more only on a CPU that supports it.
                    return unsafe { wide($($arg),*) };
                }
            }
            $body($($arg),*)
        }
    };
}
pub(crate) use simd_dispatch;

/// [`simd_dispatch!`] for a kernel with a fused multiply-add version: `$body` is generic over `const FUSED:
/// bool` ([`madd`]), and runs with `FUSED = true`, compiled with AVX2 and FMA, when [`version`] is
/// [`Version::Fused`].
macro_rules! simd_dispatch_fused {
    ($(#[$meta:meta])* pub fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? => $body:ident) => {
        $(#[$meta])*
        #[inline]
        pub fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                fn fused_tier($($arg: $ty),*) $(-> $ret)? {
                    $body::<true>($($arg),*)
                }
                #[target_feature(enable = "avx2")]
                fn wide($($arg: $ty),*) $(-> $ret)? {
                    $body::<false>($($arg),*)
                }
                match $crate::dense::simd::version() {
                    // SAFETY: `version` names a version only on a CPU that supports its features.
                    $crate::dense::simd::Version::Fused => return unsafe { fused_tier($($arg),*) },
                    $crate::dense::simd::Version::Avx2 => return unsafe { wide($($arg),*) },
                    $crate::dense::simd::Version::Baseline => {}
                }
            }
            $body::<false>($($arg),*)
        }
    };
}
pub(crate) use simd_dispatch_fused;

/// The versions of the dispatched kernels ([`simd_dispatch!`], [`simd_dispatch_fused!`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Version {
    /// Compiled for the baseline target (SSE2 on x86-64): a multiplication and an addition for each a * b + c.
    Baseline,
    /// The baseline's operations in the same order on AVX2's wider vectors: bit-identical to [`Version::Baseline`].
    Avx2,
    /// AVX2 with FMA: the kernels with a fused version round each a * b + c once ([`madd`]); the others run their
    /// AVX2 version.
    Fused,
}

impl Version {
    /// Every version, in order of preference from the last.
    #[cfg(test)]
    pub const ALL: [Version; 3] = [Version::Baseline, Version::Avx2, Version::Fused];

    /// Whether this CPU can run the version.
    pub fn supported(self) -> bool {
        match self {
            Version::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Version::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Version::Fused => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }
}

/// The version the dispatched kernels run: the best this CPU supports, except that the cargo feature
/// `reproducible` excludes [`Version::Fused`]. Detected once, then one load (it is asked on every call of a
/// dispatched kernel). In the crate's unit tests, `with_version` overrides it for the calling thread.
#[inline]
pub fn version() -> Version {
    use std::sync::atomic::{AtomicU8, Ordering};
    /// 0: not yet detected, else 1 + the index in [`Version::ALL`].
    static DETECTED: AtomicU8 = AtomicU8::new(0);
    #[cfg(test)]
    if let Some(v) = FORCED.with(std::cell::Cell::get) {
        return v;
    }
    match DETECTED.load(Ordering::Relaxed) {
        3 => Version::Fused,
        2 => Version::Avx2,
        1 => Version::Baseline,
        _ => {
            let v = detect();
            DETECTED.store(v as u8 + 1, Ordering::Relaxed);
            v
        }
    }
}

/// Whether the kernels with a fused version run it ([`version`] is [`Version::Fused`]).
#[inline]
pub fn fused() -> bool {
    version() == Version::Fused
}

/// [`version`]'s detection.
#[cold]
fn detect() -> Version {
    if cfg!(not(feature = "reproducible")) && Version::Fused.supported() {
        Version::Fused
    } else if Version::Avx2.supported() {
        Version::Avx2
    } else {
        Version::Baseline
    }
}

#[cfg(test)]
thread_local! {
    /// The version [`with_version`] has forced on this thread.
    static FORCED: std::cell::Cell<Option<Version>> = const { std::cell::Cell::new(None) };
}

/// Runs `f` with every dispatched kernel called on this thread in version `v`; None (and `f` not run) when the
/// CPU does not support `v`. For the tests, which check each version against the baseline or the portable fused
/// reference in one build.
#[cfg(test)]
pub fn with_version<R>(v: Version, f: impl FnOnce() -> R) -> Option<R> {
    if !v.supported() {
        return None;
    }
    let before = FORCED.with(|c| c.replace(Some(v)));
    let out = f();
    FORCED.with(|c| c.set(before));
    Some(out)
}

/// a * b + c, with one rounding when FUSED (`f64::mul_add`: one instruction in a version compiled with FMA),
/// else two.
#[inline(always)]
pub fn madd<const FUSED: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FUSED { a.mul_add(b, c) } else { a * b + c }
}

/// Lanes of a reduction.
const L: usize = 4;

/// acc[l] += a[l] * b[l].
#[inline(always)]
fn lane_mul_add(acc: &mut [f64; L], a: &[f64; L], b: &[f64; L]) {
    for l in 0..L {
        acc[l] += a[l] * b[l];
    }
}

/// The lanes' total, in a fixed order.
#[inline(always)]
fn lane_sum(acc: &[f64; L]) -> f64 {
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// x . y over the common length, in four lanes: lane l takes the entries i = l mod 4, the lanes are added as
/// [`lane_sum`] does, then the remainder in order. (Mostly short here: the long dot products of the dense kernels
/// go four at a time through [`dot4`].)
#[inline(always)]
pub fn dot(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (xc, xr) = x[..n].as_chunks::<L>();
    let (yc, yr) = y[..n].as_chunks::<L>();
    let mut acc = [0.0; L];
    for (a, b) in xc.iter().zip(yc) {
        lane_mul_add(&mut acc, a, b);
    }
    let mut s = lane_sum(&acc);
    for (a, b) in xr.iter().zip(yr) {
        s += a * b;
    }
    s
}

/// [v . c0, v . c1, v . c2, v . c3] over v's length (each c_k at least as long), in four lanes each: v is loaded
/// once for four independent sums.
///
/// From 8 entries on, on a CPU with AVX2, this runs [`dot4_avx2`], written with explicit vector instructions:
/// left to itself the compiler vectorises [`dot4_lanes`] across the four sums instead of along the lanes, with a
/// transpose of every loaded block, about three times the instructions of `dot4_avx2`.
#[inline(always)]
pub fn dot4(v: &[f64], c0: &[f64], c1: &[f64], c2: &[f64], c3: &[f64]) -> [f64; 4] {
    dot4_f::<false>(v, c0, c1, c2, c3)
}

/// [`dot4`], with fused multiply-adds ([`dot4_fma`]) when FUSED and the CPU has FMA.
#[inline(always)]
pub fn dot4_f<const FUSED: bool>(
    v: &[f64],
    c0: &[f64],
    c1: &[f64],
    c2: &[f64],
    c3: &[f64],
) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if FUSED && v.len() >= 2 * L && fused() {
        // SAFETY: `fused` names the fused version only on a CPU that supports AVX2 and FMA.
        return unsafe { dot4_fma(v, c0, c1, c2, c3) };
    }
    #[cfg(target_arch = "x86_64")]
    if v.len() >= 2 * L && version() != Version::Baseline {
        // SAFETY: `version` names AVX2 or more only on a CPU that supports it, the only feature `dot4_avx2`
        // enables.
        return unsafe { dot4_avx2(v, c0, c1, c2, c3) };
    }
    dot4_lanes(v, c0, c1, c2, c3)
}

/// The column length from which a kernel takes its path for long vectors ([`dot4`]'s vector instructions).
pub const LONG_COLUMNS: usize = 16;

/// [`dot4`] in portable code: lane l of each sum takes the entries i = l mod 4, the lanes are added as
/// [`lane_sum`] does, then the remainder in order.
#[inline(always)]
pub fn dot4_lanes(v: &[f64], c0: &[f64], c1: &[f64], c2: &[f64], c3: &[f64]) -> [f64; 4] {
    let n = v.len();
    let (vc, vr) = v.as_chunks::<L>();
    let (c0c, c0r) = c0[..n].as_chunks::<L>();
    let (c1c, c1r) = c1[..n].as_chunks::<L>();
    let (c2c, c2r) = c2[..n].as_chunks::<L>();
    let (c3c, c3r) = c3[..n].as_chunks::<L>();
    let mut acc = [[0.0; L]; 4];
    for i in 0..vc.len() {
        let vi = &vc[i];
        lane_mul_add(&mut acc[0], vi, &c0c[i]);
        lane_mul_add(&mut acc[1], vi, &c1c[i]);
        lane_mul_add(&mut acc[2], vi, &c2c[i]);
        lane_mul_add(&mut acc[3], vi, &c3c[i]);
    }
    let mut s = [
        lane_sum(&acc[0]),
        lane_sum(&acc[1]),
        lane_sum(&acc[2]),
        lane_sum(&acc[3]),
    ];
    for i in 0..vr.len() {
        let vi = vr[i];
        s[0] += vi * c0r[i];
        s[1] += vi * c1r[i];
        s[2] += vi * c2r[i];
        s[3] += vi * c3r[i];
    }
    s
}

/// [`dot4_lanes`] in AVX2 instructions, the same operations in the same order, so the same bits: one 256-bit
/// accumulator per sum, lane l on entries i = l mod 4; the horizontal adds pair lanes 0 + 1 and 2 + 3 of every
/// sum, and the two 128-bit halves are added last, which is `lane_sum`'s order. FUSED: each product is added
/// with one rounding (FMA), the same sums otherwise.
///
/// # Safety
/// The CPU must support AVX2, and FMA when FUSED; the caller is compiled with them ([`dot4_avx2`],
/// [`dot4_fma`]), so that the intrinsics inline.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn dot4_x86<const FUSED: bool>(
    v: &[f64],
    c0: &[f64],
    c1: &[f64],
    c2: &[f64],
    c3: &[f64],
) -> [f64; 4] {
    use std::arch::x86_64::{
        __m256d, _mm256_add_pd, _mm256_fmadd_pd, _mm256_hadd_pd, _mm256_loadu_pd, _mm256_mul_pd,
        _mm256_permute2f128_pd, _mm256_set_pd, _mm256_set1_pd, _mm256_setzero_pd, _mm256_storeu_pd,
    };
    // acc + a b, rounded once when FUSED.
    // SAFETY (for the intrinsics here and below): the caller's target features, as documented.
    let madd = |a: __m256d, b: __m256d, acc: __m256d| unsafe {
        if FUSED {
            _mm256_fmadd_pd(a, b, acc)
        } else {
            _mm256_add_pd(acc, _mm256_mul_pd(a, b))
        }
    };
    let n = v.len();
    let (c0, c1, c2, c3) = (&c0[..n], &c1[..n], &c2[..n], &c3[..n]);
    let full = n - n % L;
    // SAFETY: as above; every load is at i + 4 <= full <= n, the length of v and of each (re-sliced) c_k.
    unsafe {
        let (mut a0, mut a1, mut a2, mut a3) = (
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
        );
        let mut i = 0;
        while i < full {
            let vv = _mm256_loadu_pd(v.as_ptr().add(i));
            a0 = madd(vv, _mm256_loadu_pd(c0.as_ptr().add(i)), a0);
            a1 = madd(vv, _mm256_loadu_pd(c1.as_ptr().add(i)), a1);
            a2 = madd(vv, _mm256_loadu_pd(c2.as_ptr().add(i)), a2);
            a3 = madd(vv, _mm256_loadu_pd(c3.as_ptr().add(i)), a3);
            i += L;
        }
        // h01 = [a0 l0+l1, a1 l0+l1, a0 l2+l3, a1 l2+l3], h23 likewise; lo + hi = [s0, s1, s2, s3].
        let h01 = _mm256_hadd_pd(a0, a1);
        let h23 = _mm256_hadd_pd(a2, a3);
        let lo = _mm256_permute2f128_pd::<0x20>(h01, h23);
        let hi = _mm256_permute2f128_pd::<0x31>(h01, h23);
        // The remainder, still one vector of the four sums (entry i of each column gathered into one
        // register): storing the sums and adding to them one by one would stall on reloading parts of the
        // vector store.
        let mut sums = _mm256_add_pd(lo, hi);
        for i in full..n {
            let ci = _mm256_set_pd(c3[i], c2[i], c1[i], c0[i]);
            sums = madd(_mm256_set1_pd(v[i]), ci, sums);
        }
        let mut s = [0.0; 4];
        _mm256_storeu_pd(s.as_mut_ptr(), sums);
        s
    }
}

/// [`dot4_x86`] compiled with AVX2.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn dot4_avx2(v: &[f64], c0: &[f64], c1: &[f64], c2: &[f64], c3: &[f64]) -> [f64; 4] {
    // SAFETY: this function's features are dot4_x86's requirement.
    unsafe { dot4_x86::<false>(v, c0, c1, c2, c3) }
}

/// [`dot4_x86`] with fused multiply-adds, compiled with AVX2 and FMA.
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn dot4_fma(v: &[f64], c0: &[f64], c1: &[f64], c2: &[f64], c3: &[f64]) -> [f64; 4] {
    // SAFETY: this function's features are dot4_x86's requirement.
    unsafe { dot4_x86::<true>(v, c0, c1, c2, c3) }
}

/// The Gram matrix of the NC (<= 8) columns of the column-major m-row `c`: `a[j][k] = c_k . c_j` for k < 4, and
/// for every k < NC when j >= 4 (so the upper triangle and some of the lower). Each sum runs over the rows in
/// order, `c_j[i] c_k[i]` added to it row by row; on a CPU with AVX2 by [`gram_rows_avx2`] (the same bits).
#[inline(always)]
pub fn gram_rows<const NC: usize>(c: &[f64], m: usize, a: &mut [[f64; 8]; 8]) {
    #[cfg(target_arch = "x86_64")]
    if version() != Version::Baseline {
        // SAFETY: `version` names AVX2 or more only on a CPU that supports it, the only feature
        // `gram_rows_avx2` enables.
        unsafe { gram_rows_avx2::<NC>(c, m, a) };
        return;
    }
    gram_rows_plain::<NC>(c, m, a);
}

/// [`gram_rows`] in portable code.
#[inline(always)]
pub fn gram_rows_plain<const NC: usize>(c: &[f64], m: usize, a: &mut [[f64; 8]; 8]) {
    let nc = NC.min(8);
    let col = |j: usize| &c[j * m..j * m + m];
    for j in 0..nc {
        let top = if j >= 4 { nc } else { nc.min(4) };
        for k in 0..top {
            let mut s = 0.0;
            for (x, y) in col(j).iter().zip(col(k)) {
                s += x * y;
            }
            a[j][k] = s;
        }
    }
}

/// [`gram_rows_plain`] in AVX2 instructions, by outer products of the rows: the Gram matrix's columns 0..NC in
/// rows 0..3 and its columns 4..NC in rows 4..7 are twelve 256-bit accumulators at most, and each row of C adds
/// its entry j (broadcast) times its entries 0..3 and 4..7 to column j. No horizontal sums, and no reduction
/// left at the end: the C of a control tableau has few rows (m = 7..20), so a reduction per dot product would
/// cost as much as the products.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn gram_rows_avx2<const NC: usize>(c: &[f64], m: usize, a: &mut [[f64; 8]; 8]) {
    use std::arch::x86_64::{
        __m256d, _mm256_add_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_setr_pd, _mm256_setzero_pd,
        _mm256_storeu_pd,
    };
    let nc = NC.min(8);
    let c = &c[..m * nc];
    let p = c.as_ptr();
    // SAFETY (for x): k < nc and i < m, so k m + i < m nc = c.len().
    let x = |k: usize, i: usize| {
        if k < nc {
            unsafe { *p.add(k * m + i) }
        } else {
            0.0
        }
    };
    let mut lo: [__m256d; 8] = [_mm256_setzero_pd(); 8];
    let mut hi: [__m256d; 4] = [_mm256_setzero_pd(); 4];
    for i in 0..m {
        let xlo = _mm256_setr_pd(x(0, i), x(1, i), x(2, i), x(3, i));
        let xhi = _mm256_setr_pd(x(4, i), x(5, i), x(6, i), x(7, i));
        for j in 0..nc {
            let b = _mm256_set1_pd(x(j, i));
            lo[j] = _mm256_add_pd(lo[j], _mm256_mul_pd(b, xlo));
            if j >= 4 {
                hi[j - 4] = _mm256_add_pd(hi[j - 4], _mm256_mul_pd(b, xhi));
            }
        }
    }
    for j in 0..nc {
        let mut v = [0.0; 4];
        // SAFETY: v has four entries.
        unsafe { _mm256_storeu_pd(v.as_mut_ptr(), lo[j]) };
        let top = nc.min(4);
        a[j][..top].copy_from_slice(&v[..top]);
        if j >= 4 {
            // SAFETY: as above.
            unsafe { _mm256_storeu_pd(v.as_mut_ptr(), hi[j - 4]) };
            a[j][4..nc].copy_from_slice(&v[..nc - 4]);
        }
    }
}

/// [v . c0, v . c1] over v's length, in four lanes each.
#[inline(always)]
pub fn dot2(v: &[f64], c0: &[f64], c1: &[f64]) -> [f64; 2] {
    let n = v.len();
    let (vc, vr) = v.as_chunks::<L>();
    let (c0c, c0r) = c0[..n].as_chunks::<L>();
    let (c1c, c1r) = c1[..n].as_chunks::<L>();
    let mut acc = [[0.0; L]; 2];
    for i in 0..vc.len() {
        lane_mul_add(&mut acc[0], &vc[i], &c0c[i]);
        lane_mul_add(&mut acc[1], &vc[i], &c1c[i]);
    }
    let mut s = [lane_sum(&acc[0]), lane_sum(&acc[1])];
    for i in 0..vr.len() {
        s[0] += vr[i] * c0r[i];
        s[1] += vr[i] * c1r[i];
    }
    s
}

/// y += alpha x over the common length.
#[inline(always)]
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}
/// Sums of squares in this range are safe to take the root of directly: no entry can have overflowed or
/// lost its digits to underflow.
pub const SAFE_SQ_MIN: f64 = 1e-280;
pub const SAFE_SQ_MAX: f64 = 1e280;

/// The Euclidean norm: one pass of squares when that is safe, else scaled against overflow and underflow.
#[inline(always)]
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

/// out[k] = col_k . v for the `ncols` columns of the column-major matrix `a` (leading dimension `ld`, rows
/// `v.len()`), four columns per sweep (then two, then one) so each entry of v is loaded once for four
/// independent sums.
#[inline(always)]
fn gemv_t_body<const FUSED: bool>(a: &[f64], ld: usize, ncols: usize, v: &[f64], out: &mut [f64]) {
    let n = v.len();
    let col = |k: usize| &a[k * ld..k * ld + n];
    let mut k = 0;
    while k + 4 <= ncols {
        out[k..k + 4].copy_from_slice(&dot4_f::<FUSED>(
            v,
            col(k),
            col(k + 1),
            col(k + 2),
            col(k + 3),
        ));
        k += 4;
    }
    if k + 2 <= ncols {
        out[k..k + 2].copy_from_slice(&dot2(v, col(k), col(k + 1)));
        k += 2;
    }
    if k < ncols {
        out[k] = dot(col(k), v);
    }
}

simd_dispatch_fused! {
    /// out[k] = col_k . v for the `ncols` columns of the column-major matrix `a` (leading dimension `ld`, rows
    /// `v.len()`).
    pub fn gemv_t(a: &[f64], ld: usize, ncols: usize, v: &[f64], out: &mut [f64]) => gemv_t_body
}

/// y += alpha sum_k coef[k] col_k over the `ncols` columns of the column-major matrix `a` (leading dimension
/// `ld`, rows `y.len()`), four columns per sweep (then two, then one) so each entry of y is loaded and stored
/// once for four updates.
///
/// FUSED: each entry takes the four products in turn, each with one rounding (a chain of fused multiply-adds
/// per entry, the entries independent), instead of their sum in a tree.
#[inline(always)]
pub fn gemv_acc_body<const FUSED: bool>(
    a: &[f64],
    ld: usize,
    ncols: usize,
    alpha: f64,
    coef: &[f64],
    y: &mut [f64],
) {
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
        if FUSED {
            for i in 0..n {
                let t = madd::<true>(f1, c1[i], madd::<true>(f0, c0[i], y[i]));
                y[i] = madd::<true>(f3, c3[i], madd::<true>(f2, c2[i], t));
            }
        } else {
            for i in 0..n {
                y[i] += (f0 * c0[i] + f1 * c1[i]) + (f2 * c2[i] + f3 * c3[i]);
            }
        }
        k += 4;
    }
    if k + 2 <= ncols {
        let c0 = &a[k * ld..k * ld + n];
        let c1 = &a[(k + 1) * ld..(k + 1) * ld + n];
        let (f0, f1) = (alpha * coef[k], alpha * coef[k + 1]);
        if FUSED {
            for i in 0..n {
                y[i] = madd::<true>(f1, c1[i], madd::<true>(f0, c0[i], y[i]));
            }
        } else {
            for i in 0..n {
                y[i] += f0 * c0[i] + f1 * c1[i];
            }
        }
        k += 2;
    }
    if k < ncols {
        let f = alpha * coef[k];
        for (yi, ci) in y.iter_mut().zip(&a[k * ld..k * ld + n]) {
            *yi = madd::<FUSED>(f, *ci, *yi);
        }
    }
}

simd_dispatch_fused! {
    /// y += alpha sum_k coef[k] col_k over the `ncols` columns of the column-major matrix `a` (leading dimension
    /// `ld`, rows `y.len()`).
    pub fn gemv_acc(a: &[f64], ld: usize, ncols: usize, alpha: f64, coef: &[f64], y: &mut [f64]) => gemv_acc_body
}

/// One Gram-Schmidt step: w <- w - Q Q^T w for the k orthonormal columns of `q` (column-major, leading
/// dimension w.len()). Classical and blocked (independent dot products, then one update pass), repeated once
/// when the first pass cancelled most of w ("twice is enough", with Rutishauser's factor-of-ten test).
/// `coef[..k]` receives Q^T w (both passes summed); `scratch[..k]` is work. Returns ||w|| before and after.
#[inline]
pub fn orthogonalize(
    q: &[f64],
    k: usize,
    w: &mut [f64],
    coef: &mut [f64],
    scratch: &mut [f64],
) -> (f64, f64) {
    let n = w.len();
    let before = norm2(w);
    if k == 0 {
        return (before, before);
    }
    gemv_t(q, n, k, w, &mut coef[..k]);
    gemv_acc(q, n, k, -1.0, &coef[..k], w);
    let mut after = norm2(w);
    if after < 0.1 * before {
        gemv_t(q, n, k, w, &mut scratch[..k]);
        gemv_acc(q, n, k, -1.0, &scratch[..k], w);
        for (c, s) in coef[..k].iter_mut().zip(&scratch[..k]) {
            *c += s;
        }
        after = norm2(w);
    }
    (before, after)
}

#[cfg(test)]
pub(crate) mod tests;
