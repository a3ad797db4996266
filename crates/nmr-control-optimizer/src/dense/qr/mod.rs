//! The QR of [C | d]: R (upper triangular) and g = (Q^T d)_{1..n}, three ways, and the counts that choose one.

mod gram;
mod householder;
mod rows;
#[cfg(test)]
mod tests;

pub(crate) use gram::gram_cholesky;
pub(crate) use householder::householder_qr;
pub(crate) use rows::{givens_qr, qr_costs, row_supports};
