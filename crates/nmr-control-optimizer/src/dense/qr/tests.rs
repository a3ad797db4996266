//! The three QRs: R^T R = C^T C, R^T g = C^T d and ||g||^2 + rss = ||d||^2 for each, the Gram path's refusals,
//! and every dispatched version against its body.

use super::gram::GRAM_MAX_N;
use super::gram::gram_cholesky_body;
use super::householder::householder_qr_sized;
use super::rows::{givens_qr_body, row_supports_body};
use super::*;
use crate::dense::simd::tests::{check_versions, fused_body};
use crate::dense::test_support::data;

/// Householder QR, the Gram path, the row supports and the row-by-row rotations: the dispatched version has the
/// bits of the body in the version that runs ([`fused`](crate::dense::simd::fused)).
#[test]
fn dispatched_qr_matches_its_body_bit_for_bit() {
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
            check_versions(
                &format!("householder m={m} n={n}"),
                || {
                    let mut h1 = c.clone();
                    householder_qr(&mut h1, m, n + 1, n);
                    h1
                },
                |fused| {
                    let mut h2 = c.clone();
                    fused_body!(fused, householder_qr_sized(&mut h2, m, n + 1, n));
                    h2
                },
            );
            check_versions(
                &format!("gram m={m} n={n}"),
                || {
                    let (mut r, mut q) = (vec![0.0; n * n], vec![0.0; n]);
                    (gram_cholesky(&c, m, n, 1e12, &mut r, &mut q), r, q)
                },
                |_| {
                    let (mut r, mut q) = (vec![0.0; n * n], vec![0.0; n]);
                    (gram_cholesky_body(&c, m, n, 1e12, &mut r, &mut q), r, q)
                },
            );
            let (mut f1, mut l1, mut f2, mut l2) = (vec![0; m], vec![0; m], vec![0; m], vec![0; m]);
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
    }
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
        let mut c = data(m * (n + 1), (m * 31 + n) as u64);
        for (i, v) in c.iter_mut().enumerate() {
            *v += if i % (m + 1) == 0 { 1.0 } else { 0.0 };
        }
        check_qr(&c, m, n);
    }
    // An arm: a 6 x 7 Jacobian over damping rows (reflectors of 7 entries).
    let mut c = data(13 * 8, 5);
    for j in 0..8 {
        for i in 6..13 {
            c[j * 13 + i] = if j < 7 && i == 6 + j { 0.1 } else { 0.0 };
        }
    }
    check_qr(&c, 13, 7);
}
