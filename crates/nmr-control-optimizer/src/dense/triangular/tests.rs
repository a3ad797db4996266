//! The triangular solves and the product R v: residuals at rounding level, and each dispatched version against
//! its body.

use super::*;
use crate::dense::simd::tests::{check_versions, fused_body};
use crate::dense::test_support::{data, upper};

/// R x = b, R^T y = b and M R = B: dispatched against the body bit for bit, with divisions and with stored
/// reciprocals, and each a solve (its residual at rounding level against |R| |x|).
#[test]
fn triangular_solves_match_their_body_and_solve() {
    for n in [1usize, 3, 4, 7, 13, 19, 20, 26, 40] {
        let ld = n + 2;
        let r = upper(n, ld, n as u64);
        let b = data(n, 99);
        // Dividing, and multiplying by stored reciprocals of the diagonal.
        let mut recip = vec![0.0; n];
        reciprocals(&r, ld, n, &mut recip);
        let invs: [&[f64]; 2] = [&[], &recip];
        for inv in invs {
            let x1 = check_versions(
                &format!("solve_upper n={n}"),
                || {
                    let mut x1 = b.clone();
                    solve_upper(&r, ld, n, inv, &mut x1);
                    x1
                },
                |fused| {
                    let mut x2 = b.clone();
                    fused_body!(fused, solve_upper_body(&r, ld, n, inv, &mut x2));
                    x2
                },
            );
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
            let m1 = check_versions(
                &format!("solve_upper_right n={n} rows={rows}"),
                || {
                    let mut m1 = bm.clone();
                    solve_upper_right(&r, ld, n, inv, &mut m1, rows);
                    m1
                },
                |fused| {
                    let mut m2 = bm.clone();
                    fused_body!(fused, solve_upper_right_body(&r, ld, n, inv, &mut m2, rows));
                    m2
                },
            );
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
