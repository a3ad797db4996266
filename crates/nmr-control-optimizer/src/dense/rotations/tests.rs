//! Rows added to a triangular factor: the Gram identity R_e^T R_e = R^T R + W W^T, the order of the rotations,
//! and the rotations themselves orthogonal.

use super::*;
use crate::dense::simd::tests::check_versions;
use crate::dense::test_support::{data, upper};

/// R with the rows rotated in one at a time, in order (the reference for `rotate_rows_in`'s order).
fn rotated_one_by_one(r: &[f64], n: usize, rows: impl Iterator<Item = Vec<f64>>) -> Vec<f64> {
    let mut r = r.to_vec();
    for mut row in rows {
        rotate_row_in_place(&mut r, n, &mut row);
    }
    r
}

/// R_e^T R_e = R^T R + eps I and + scale^2 W W^T: dispatched against the body bit for bit, in the order of
/// rotating the rows in one at a time, and R_e upper triangular with a non-negative diagonal.
#[test]
fn rows_added_by_rotations_match_their_body_and_the_gram_identity() {
    for n in [1usize, 3, 4, 7, 13, 19, 20, 26, 40] {
        // The Tikhonov rows: R_e^T R_e = R^T R + eps I, on both sides of BLOCKED_MIN.
        let rsq = upper(n, n, 3 * n as u64);
        let eps = 0.25;
        let (mut e1, mut e2) = (rsq.clone(), rsq.clone());
        let (mut rows, mut rt) = (vec![0.0; n * n], vec![0.0; n * n]);
        add_tikhonov(&mut e1, n, eps, &mut rows, &mut rt);
        add_tikhonov_body(&mut e2, n, eps, &mut rows, &mut rt);
        assert_eq!(e1, e2, "add_tikhonov n={n}");
        check_versions(
            &format!("add_tikhonov n={n}"),
            || {
                let mut e = rsq.clone();
                add_tikhonov(&mut e, n, eps, &mut vec![0.0; n * n], &mut vec![0.0; n * n]);
                e
            },
            |_| {
                let mut e = rsq.clone();
                add_tikhonov_body(&mut e, n, eps, &mut vec![0.0; n * n], &mut vec![0.0; n * n]);
                e
            },
        );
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
            check_versions(
                &format!("add_rows n={n}"),
                || {
                    let mut e = rsq.clone();
                    add_rows(
                        &mut e,
                        n,
                        &w,
                        k,
                        scale,
                        &mut vec![0.0; n * n],
                        &mut vec![0.0; n * n],
                        &mut vec![0.0; n],
                    );
                    e
                },
                |_| {
                    let mut e = rsq.clone();
                    add_rows_body(
                        &mut e,
                        n,
                        &w,
                        k,
                        scale,
                        &mut vec![0.0; n * n],
                        &mut vec![0.0; n * n],
                        &mut vec![0.0; n],
                    );
                    e
                },
            );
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
    }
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
