//! Dense linear algebra on column-major slices, for the sizes of a control tableau (n = 6..40), where the
//! generic kernels' set-up (views, strides, dispatch) costs more than the arithmetic.
//!
//! - [`simd`]: the vector kernels (dot products, column updates, norms), compiled for the baseline x86-64, for
//!   AVX2 and for AVX2 with FMA, and chosen at run time.
//! - [`qr`]: R and Q^T d of [C | d] by Householder reflections, by rotations row by row, or from the Gram
//!   matrix's Cholesky factor.
//! - [`triangular`]: solves with an upper triangular factor and its transpose.
//! - [`rotations`]: plane rotations, and rows added to a triangular factor.
//! - [`null_space`]: an orthonormal basis of the null space of a triangular factor.
//!
//! Nothing here knows about constraints or active sets.

pub(crate) mod null_space;
pub(crate) mod qr;
pub(crate) mod rotations;
pub(crate) mod simd;
#[cfg(test)]
pub(crate) mod test_support;
pub(crate) mod triangular;
