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
            // v * 0 is 0 for every finite v and NaN otherwise: one branch-free pass, then a search only when
            // something is wrong.
            let mut acc = 0.0;
            for v in s {
                acc += v * 0.0;
            }
            if acc == 0.0 {
                None
            } else {
                s.iter().position(|v| !v.is_finite())
            }
        }
        None => (0..src.nrows()).find(|&i| !src[i].is_finite()),
    }
}
