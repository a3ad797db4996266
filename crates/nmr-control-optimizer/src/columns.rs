//! Contiguous access to faer columns.
//!
//! faer's element indexing checks bounds and strides on every access; at tableau sizes (a few hundred entries)
//! that costs more than the arithmetic of a solve. A column of a column-major view is one contiguous slice, so
//! copies and scans go through slices, with an element-wise fallback for strided views.

use faer::{ColRef, MatRef};

/// Copies `src` into `dst` (same length).
#[inline]
pub(crate) fn copy_col(dst: &mut [f64], src: ColRef<'_, f64>) {
    match src.try_as_col_major() {
        Some(s) => dst.copy_from_slice(s.as_slice()),
        None => {
            for (i, v) in dst.iter_mut().enumerate() {
                *v = src[i];
            }
        }
    }
}

/// Copies the m x n matrix `src` into `dst` column-major with leading dimension m.
#[inline]
pub(crate) fn copy_mat(dst: &mut [f64], src: MatRef<'_, f64>) {
    let m = src.nrows();
    for j in 0..src.ncols() {
        copy_col(&mut dst[j * m..j * m + m], src.col(j));
    }
}

/// The index of the first non-finite entry of `src`, if any.
#[inline]
pub(crate) fn first_non_finite(src: ColRef<'_, f64>) -> Option<usize> {
    match src.try_as_col_major() {
        Some(s) => {
            let s = s.as_slice();
            if all_finite(s) {
                None
            } else {
                s.iter().position(|v| !v.is_finite())
            }
        }
        None => (0..src.nrows()).find(|&i| !src[i].is_finite()),
    }
}

/// Whether every entry is finite: v * 0 is 0 for a finite v and NaN otherwise, summed in four independent
/// lanes so the pass vectorises (a fold of `is_finite` does not).
#[inline]
fn all_finite(s: &[f64]) -> bool {
    let mut acc = [0.0f64; 4];
    let mut chunks = s.chunks_exact(4);
    for c in &mut chunks {
        for l in 0..4 {
            acc[l] += c[l] * 0.0;
        }
    }
    let mut tail = 0.0;
    for v in chunks.remainder() {
        tail += v * 0.0;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail == 0.0
}
