//! The null-space bases: R V = 0 to rounding, V^T V = I, and the two constructions agreeing.

use super::*;
use crate::dense::test_support::{data, r_of_qr};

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
