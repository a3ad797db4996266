//! Test matrices shared by the dense modules' tests.

use super::qr::householder_qr;
use super::simd::norm2;
pub use super::simd::tests::data;

/// An upper triangular n x n matrix (leading dimension ld) with a well-scaled diagonal.
pub fn upper(n: usize, ld: usize, seed: u64) -> Vec<f64> {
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
pub fn r_of_qr(mut c: Vec<f64>, m: usize, n: usize) -> (Vec<f64>, f64) {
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
