//! Each kernel against its baseline version bit for bit, and against plain sums to rounding.

use super::*;

/// `$body::<true>(..)` when `$fused`, else `$body::<false>(..)`: a fused-generic body in portable code.
macro_rules! fused_body {
    ($fused:expr, $body:ident($($arg:expr),* $(,)?)) => {
        if $fused {
            $body::<true>($($arg),*)
        } else {
            $body::<false>($($arg),*)
        }
    };
}
pub(crate) use fused_body;

/// Checks a dispatched kernel in every version this CPU supports, in this one build: `dispatched()` (the
/// kernel, called in the version under test) must have the bits of `body(fused)`, the kernel's body called from
/// portable code: with separate roundings and every inner dispatch on the baseline (what a CPU without AVX2
/// computes) for [`Version::Baseline`] and [`Version::Avx2`], and with `f64::mul_add`'s single rounding (the
/// portable fused reference) for [`Version::Fused`]. Returns the result of the version that runs by default.
pub fn check_versions<T: PartialEq + std::fmt::Debug>(
    what: &str,
    mut dispatched: impl FnMut() -> T,
    mut body: impl FnMut(bool) -> T,
) -> T {
    for v in Version::ALL {
        let Some(got) = with_version(v, &mut dispatched) else {
            continue;
        };
        let want = if v == Version::Fused {
            with_version(Version::Fused, || body(true))
        } else {
            with_version(Version::Baseline, || body(false))
        };
        assert_eq!(Some(got), want, "{what} in version {v:?}");
    }
    dispatched()
}

/// Deterministic pseudo-random entries of mixed signs and magnitudes.
pub fn data(len: usize, seed: u64) -> Vec<f64> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..len)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (s >> 11) as f64 / (1u64 << 53) as f64;
            (u - 0.5) * 10f64.powi(((s >> 3) % 5) as i32 - 2)
        })
        .collect()
}

#[test]
fn dot4_in_avx2_matches_the_lanes_bit_for_bit() {
    for n in [0, 1, 3, 4, 5, 7, 8, 13, 26, 40, 41] {
        let v = data(n, n as u64 + 1);
        let c: Vec<Vec<f64>> = (0..4).map(|k| data(n + 2, 50 + k)).collect();
        let lanes = dot4_lanes(&v, &c[0], &c[1], &c[2], &c[3]);
        for (k, s) in lanes.iter().enumerate() {
            assert_eq!(*s, dot(&v, &c[k][..n]), "dot4 lane order n={n}");
        }
        assert_eq!(dot4(&v, &c[0], &c[1], &c[2], &c[3]), lanes, "dot4 n={n}");
    }
}

#[test]
fn gram_rows_in_avx2_matches_the_plain_sums_bit_for_bit() {
    fn check<const NC: usize>(m: usize) {
        let c = data(m * NC, (m * 10 + NC) as u64);
        let (mut a1, mut a2) = ([[f64::NAN; 8]; 8], [[f64::NAN; 8]; 8]);
        gram_rows::<NC>(&c, m, &mut a1);
        gram_rows_plain::<NC>(&c, m, &mut a2);
        for j in 0..NC {
            for k in 0..=j {
                assert_eq!(
                    a1[j][k].to_bits(),
                    a2[j][k].to_bits(),
                    "m={m} NC={NC} ({k},{j})"
                );
                let plain: f64 = (0..m).map(|i| c[k * m + i] * c[j * m + i]).sum();
                assert!(
                    (a1[j][k] - plain).abs() <= 1e-13 * (1.0 + plain.abs()),
                    "value"
                );
            }
        }
    }
    for m in [1, 3, 4, 5, 7, 8, 13, 16, 19] {
        check::<1>(m);
        check::<2>(m);
        check::<4>(m);
        check::<5>(m);
        check::<8>(m);
    }
}

#[test]
fn dispatched_kernels_match_their_body_bit_for_bit() {
    // The dispatched version has the bits of the body in the version that runs: fused multiply-adds on a
    // CPU with FMA (`fused`; the body's `f64::mul_add` is then the correctly rounded library call, the
    // same bits), else the baseline's. Both agree with the plain sums to rounding.
    for n in [1, 3, 4, 7, 13, 26, 40] {
        for ncols in [1, 2, 3, 5, 8, 11] {
            let ld = n + 3;
            let a = data(ld * ncols, (n * 100 + ncols) as u64);
            let v = data(n, n as u64);
            let o1 = check_versions(
                &format!("gemv_t n={n} ncols={ncols}"),
                || {
                    let mut o1 = vec![0.0; ncols];
                    gemv_t(&a, ld, ncols, &v, &mut o1);
                    o1
                },
                |fused| {
                    let mut o2 = vec![0.0; ncols];
                    fused_body!(fused, gemv_t_body(&a, ld, ncols, &v, &mut o2));
                    o2
                },
            );
            for (k, o) in o1.iter().enumerate() {
                let plain: f64 = (0..n).map(|i| a[k * ld + i] * v[i]).sum();
                assert!(
                    (o - plain).abs() <= 1e-13 * (1.0 + plain.abs()),
                    "gemv_t value"
                );
            }
            let coef = data(ncols, 7);
            let y1 = check_versions(
                &format!("gemv_acc n={n} ncols={ncols}"),
                || {
                    let mut y1 = v.clone();
                    gemv_acc(&a, ld, ncols, -0.5, &coef, &mut y1);
                    y1
                },
                |fused| {
                    let mut y2 = v.clone();
                    fused_body!(fused, gemv_acc_body(&a, ld, ncols, -0.5, &coef, &mut y2));
                    y2
                },
            );
            for (i, y) in y1.iter().enumerate() {
                let plain: f64 =
                    v[i] - 0.5 * (0..ncols).map(|k| coef[k] * a[k * ld + i]).sum::<f64>();
                let scale: f64 = v[i].abs()
                    + (0..ncols)
                        .map(|k| (coef[k] * a[k * ld + i]).abs())
                        .sum::<f64>();
                assert!((y - plain).abs() <= 1e-14 * scale, "gemv_acc value");
            }
        }
    }
}

/// The switch reaches the kernels: on a CPU with FMA the fused version of a long column update rounds
/// differently from the baseline on some input, and the AVX2 version never does.
#[test]
fn with_version_selects_the_kernels_version() {
    assert!(Version::Baseline.supported());
    let run = |v| {
        with_version(v, || {
            let (n, ncols) = (40, 8);
            let a = data(n * ncols, 3);
            let coef = data(ncols, 4);
            let mut y = data(n, 5);
            gemv_acc(&a, n, ncols, 0.75, &coef, &mut y);
            y
        })
    };
    let base = run(Version::Baseline).unwrap();
    if let Some(wide) = run(Version::Avx2) {
        assert_eq!(wide, base, "AVX2 has the baseline's bits");
    }
    if let Some(fused) = run(Version::Fused) {
        assert_ne!(fused, base, "the fused version did not run");
        for (f, b) in fused.iter().zip(&base) {
            assert!(
                (f - b).abs() <= 1e-12 * (1.0 + b.abs()),
                "fused {f} against {b}"
            );
        }
    }
}
