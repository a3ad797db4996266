//! The check behind every [`Status::Optimal`]: x and the objective finite, every row and bound held.
//!
//! A backend's answer is only as good as its arithmetic: a row whose norm overflows can be judged satisfied
//! when it is not, a factor that overflows leaves NaN in x. The rows are evaluated at z once more
//! (O(rows n), without squares, so nothing overflows that the answer itself does not):
//!
//! ```text
//! inequality:  b_i - a_i z   <= tol (||a_i||_1 + |b_i|) + (n + 2) eps (sum_j |a_ij z_j| + |b_i|)
//! equality:    |a_i z - f_i| <= the same
//! bound:       lower_j - z_j <= tol (1 + |lower_j|),  z_j - upper_j <= tol (1 + |upper_j|)
//! ```
//!
//! with tol = 1000 [`Settings::feasibility_tolerance`](crate::Settings) (`CHECK_MARGIN`, see `Solver`).
//! The solver's own test is
//! b_i - a_i z <= tol (||a_i||_2 + |b_i|); the 1-norm is at least the 2-norm and the second term is the
//! rounding of evaluating a_i z in another order, so an answer the solver proved passes. A row that is not
//! met exactly is weighed divided by its largest entry (of a_i and b_i): both sides of the test scale with
//! the row, and on the scaled row no norm overflows to an infinite allowance that would pass any residual.

use faer::{ColRef, MatRef};

use super::active_set::Vouched;
use super::conditioning::SAFE_MAX;
use crate::{ProblemRef, Solution};

/// Scratch of the check: one residual per row of the larger of A and E (grown, never shrunk).
#[derive(Debug, Default)]
pub(crate) struct AnswerCheck {
    residual: Vec<f64>,
}

impl AnswerCheck {
    /// Grows the scratch for p's rows, so that a later full check of a problem of this size allocates
    /// nothing even when the solves before it took the backend's own check (a steady cycle must not
    /// allocate).
    pub(crate) fn reserve(&mut self, p: &ProblemRef<'_>) {
        let rows = p.a.nrows().max(p.e.nrows());
        if self.residual.len() < rows {
            self.residual.resize(rows, 0.0);
        }
    }

    /// Whether `sol` (x, objective) keeps the promise of `Optimal` on `p`. `first`: the answer of the solve
    /// on p as given, which is not trusted when C or d has an entry beyond the safe range (the factor of C
    /// then loses the small columns' information and the objective, even where the rows hold), so that the
    /// problem is re-solved equilibrated.
    pub(crate) fn holds(
        &mut self,
        p: &ProblemRef<'_>,
        sol: &Solution,
        tol: f64,
        first: bool,
    ) -> bool {
        self.holds_vouched(p, sol, tol, first, Vouched::Nothing)
    }

    /// [`holds`](Self::holds) without the parts that a backend has shown itself (the native solver's end,
    /// [`ActiveSetSolver::verified`](super::ActiveSetSolver)): with [`Vouched::RowsOfA`] the rows of A and
    /// (`first`) C's range are not read again, with [`Vouched::Everything`] nor are E and the bounds.
    pub(crate) fn holds_vouched(
        &mut self,
        p: &ProblemRef<'_>,
        sol: &Solution,
        tol: f64,
        first: bool,
        vouched: Vouched,
    ) -> bool {
        let z = sol.x.as_ref();
        if !sol.objective.is_finite() || z.nrows() != p.num_columns() {
            return false;
        }
        if crate::columns::first_non_finite(z).is_some() {
            return false;
        }
        // With every entry in the safe range no row norm of the backend's tests overflows, so its proof of
        // feasibility stands; the rows are evaluated again only when some entry is beyond it.
        if first && max_abs(col_as_mat(p.d)) > SAFE_MAX {
            return false;
        }
        if vouched == Vouched::Everything {
            return true;
        }
        let bound_ok = |lo: f64, hi: f64, v: f64| {
            // (Written so that a NaN fails.)
            v.is_finite() && v - lo >= -tol * (1.0 + lo.abs()) && hi - v >= -tol * (1.0 + hi.abs())
        };
        let slices = (
            z.try_as_col_major(),
            p.lower.try_as_col_major(),
            p.upper.try_as_col_major(),
        );
        let bounds_hold = match slices {
            (Some(zs), Some(lo), Some(hi)) => zs
                .as_slice()
                .iter()
                .zip(lo.as_slice().iter().zip(hi.as_slice()))
                .all(|(&v, (&l, &h))| bound_ok(l, h, v)),
            _ => (0..z.nrows()).all(|j| bound_ok(p.lower[j], p.upper[j], z[j])),
        };
        if !bounds_hold || !self.rows_hold(p.e, p.f, z, tol, true) {
            return false;
        }
        vouched == Vouched::RowsOfA
            || ((!first || max_abs(p.c) <= SAFE_MAX) && self.rows_hold(p.a, p.b, z, tol, false))
    }

    /// Whether every row of m z >= rhs (`equality`: m z = rhs) holds to the tolerance above. The residuals
    /// come from one pass of column updates; only a row that is not met exactly (an active row's rounding,
    /// a violation) is weighed against its tolerance, and only a row that fails the cheap part of it,
    /// tol |b_i|, against its entries.
    fn rows_hold(
        &mut self,
        m: MatRef<'_, f64>,
        rhs: ColRef<'_, f64>,
        z: ColRef<'_, f64>,
        tol: f64,
        equality: bool,
    ) -> bool {
        let rows = m.nrows();
        if rows == 0 {
            return true;
        }
        if self.residual.len() < rows {
            self.residual.resize(rows, 0.0);
        }
        let res = &mut self.residual[..rows];
        match rhs.try_as_col_major() {
            Some(b) => {
                for (r, &bi) in res.iter_mut().zip(b.as_slice()) {
                    *r = -bi;
                }
            }
            None => {
                for (i, r) in res.iter_mut().enumerate() {
                    *r = -rhs[i];
                }
            }
        }
        residuals(m, z, res);
        let rounding = (m.ncols() as f64 + 2.0) * f64::EPSILON;
        for (i, &r) in res.iter().enumerate() {
            let met = if equality { r == 0.0 } else { r >= 0.0 };
            if met {
                continue;
            }
            let b = rhs[i].abs();
            if !r.is_finite() {
                return false;
            }
            if r.abs() <= (tol + rounding) * b {
                continue;
            }
            // The row divided by its largest entry (of a_i and b_i): the test is homogeneous of degree one
            // in (a_i, b_i), and on the scaled row neither the norm nor the magnitude can overflow, where
            // on the caller's an entry near f64::MAX gave an infinite allowance that passed any residual.
            let big = (0..m.ncols()).fold(b, |acc, j| acc.max(m[(i, j)].abs()));
            let scale = if big > 0.0 && big.is_finite() {
                big
            } else {
                1.0
            };
            let (bs, rhs_s) = (b / scale, rhs[i] / scale);
            let (mut value, mut norm, mut mag) = (0.0, 0.0, 0.0);
            for j in 0..m.ncols() {
                let a = m[(i, j)] / scale;
                value += a * z[j];
                norm += a.abs();
                mag += (a * z[j]).abs();
            }
            let rs = value - rhs_s;
            let excess = if equality { rs.abs() } else { -rs };
            let allowed = tol * (norm + bs) + rounding * (mag + bs);
            // (Written so that a NaN fails.)
            if excess.is_nan() || allowed.is_nan() || excess > allowed {
                return false;
            }
        }
        true
    }
}

/// res += m z: the check's one pass over every entry, so it is written for speed (columns as raw
/// contiguous runs; on AVX2 with FMA, blocks of rows held in registers across the columns, which changes only
/// the check's own rounding).
fn residuals(m: MatRef<'_, f64>, z: ColRef<'_, f64>, res: &mut [f64]) {
    let (rows, cols) = (m.nrows(), m.ncols());
    match z.try_as_col_major() {
        Some(zs) if m.row_stride() == 1 && rows > 0 => {
            let zs = zs.as_slice();
            let (ptr, cs) = (m.as_ptr(), m.col_stride());
            #[cfg(target_arch = "x86_64")]
            {
                if rows >= 4
                    && std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                {
                    // Safety: the features were just detected; column j is `rows` contiguous entries from
                    // ptr + j col_stride (unit row stride), alive as long as m; res has `rows` entries.
                    unsafe { residuals_fma(ptr, cs, rows, zs, res.as_mut_ptr()) };
                    return;
                }
            }
            for (j, &zj) in zs.iter().enumerate().take(cols) {
                // Safety: as above.
                let col = unsafe { std::slice::from_raw_parts(ptr.offset(j as isize * cs), rows) };
                for (r, &a) in res.iter_mut().zip(col) {
                    *r += a * zj;
                }
            }
        }
        _ => {
            for j in 0..cols {
                let zj = z[j];
                for (i, r) in res.iter_mut().enumerate() {
                    *r += m[(i, j)] * zj;
                }
            }
        }
    }
}

/// [`residuals`] on AVX2 + FMA: rows in blocks of 16 and then 4 held in registers over all columns; the last
/// rows (fewer than 4) by scalar fused multiply-adds.
///
/// # Safety
/// AVX2 and FMA available; `rows >= 4`; column j is `rows` readable entries from `ptr + j cs` for
/// j < zs.len(); `res` points to `rows` writable entries.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn residuals_fma(ptr: *const f64, cs: isize, rows: usize, zs: &[f64], res: *mut f64) {
    use std::arch::x86_64::*;
    let n = zs.len();
    let zp = zs.as_ptr();
    let mut i = 0;
    // Safety (every access below): rows i .. i + 16 (or + 4, or the last ones) of columns j < n, and the
    // same entries of res, all within the caller's bounds.
    unsafe {
        while i + 16 <= rows {
            let r = res.add(i);
            let (mut a0, mut a1, mut a2, mut a3) = (
                _mm256_loadu_pd(r),
                _mm256_loadu_pd(r.add(4)),
                _mm256_loadu_pd(r.add(8)),
                _mm256_loadu_pd(r.add(12)),
            );
            let mut c = ptr.add(i);
            for j in 0..n {
                let zj = _mm256_set1_pd(*zp.add(j));
                a0 = _mm256_fmadd_pd(_mm256_loadu_pd(c), zj, a0);
                a1 = _mm256_fmadd_pd(_mm256_loadu_pd(c.add(4)), zj, a1);
                a2 = _mm256_fmadd_pd(_mm256_loadu_pd(c.add(8)), zj, a2);
                a3 = _mm256_fmadd_pd(_mm256_loadu_pd(c.add(12)), zj, a3);
                c = c.offset(cs);
            }
            _mm256_storeu_pd(r, a0);
            _mm256_storeu_pd(r.add(4), a1);
            _mm256_storeu_pd(r.add(8), a2);
            _mm256_storeu_pd(r.add(12), a3);
            i += 16;
        }
        while i + 4 <= rows {
            let r = res.add(i);
            let mut a0 = _mm256_loadu_pd(r);
            let mut c = ptr.add(i);
            for j in 0..n {
                a0 = _mm256_fmadd_pd(_mm256_loadu_pd(c), _mm256_set1_pd(*zp.add(j)), a0);
                c = c.offset(cs);
            }
            _mm256_storeu_pd(r, a0);
            i += 4;
        }
        while i < rows {
            let mut acc = *res.add(i);
            let mut c = ptr.add(i);
            for j in 0..n {
                acc = (*c).mul_add(*zp.add(j), acc);
                c = c.offset(cs);
            }
            *res.add(i) = acc;
            i += 1;
        }
    }
}

/// The largest |entry| of m (NaN entries are ignored: the backends reject non-finite data).
fn max_abs(m: MatRef<'_, f64>) -> f64 {
    let (rows, cols) = (m.nrows(), m.ncols());
    if rows == 0 || cols == 0 {
        return 0.0;
    }
    if m.row_stride() == 1 {
        let (ptr, cs) = (m.as_ptr(), m.col_stride());
        #[cfg(target_arch = "x86_64")]
        {
            if rows >= 4 && std::arch::is_x86_feature_detected!("avx") {
                // Safety: AVX was just detected; each column is `rows` contiguous entries from
                // ptr + j col_stride (unit row stride), alive as long as m.
                return unsafe { max_abs_avx(ptr, cs, rows, cols) };
            }
        }
        let mut big = 0.0f64;
        for j in 0..cols {
            // Safety: as above.
            let col = unsafe { std::slice::from_raw_parts(ptr.offset(j as isize * cs), rows) };
            for &v in col {
                let v = v.abs();
                big = if v > big { v } else { big };
            }
        }
        return big;
    }
    let mut big = 0.0f64;
    for j in 0..cols {
        for i in 0..rows {
            let v = m[(i, j)].abs();
            big = if v > big { v } else { big };
        }
    }
    big
}

/// [`max_abs`] on AVX: every column in steps of four, its last four entries once more (max is idempotent,
/// so the overlap costs nothing in correctness and saves a scalar tail).
///
/// # Safety
/// AVX must be available; `rows >= 4`; column j is `rows` readable entries from `ptr + j cs`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn max_abs_avx(ptr: *const f64, cs: isize, rows: usize, cols: usize) -> f64 {
    use std::arch::x86_64::*;
    let mask = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7FFF_FFFF_FFFF_FFFF));
    let mut m0 = _mm256_setzero_pd();
    let mut m1 = _mm256_setzero_pd();
    for j in 0..cols {
        // Safety (all loads): within column j, by the caller's contract.
        let c = unsafe { ptr.offset(j as isize * cs) };
        let mut i = 0;
        while i + 8 <= rows {
            m0 = _mm256_max_pd(
                m0,
                _mm256_and_pd(unsafe { _mm256_loadu_pd(c.add(i)) }, mask),
            );
            m1 = _mm256_max_pd(
                m1,
                _mm256_and_pd(unsafe { _mm256_loadu_pd(c.add(i + 4)) }, mask),
            );
            i += 8;
        }
        if i + 4 <= rows {
            m0 = _mm256_max_pd(
                m0,
                _mm256_and_pd(unsafe { _mm256_loadu_pd(c.add(i)) }, mask),
            );
        }
        m1 = _mm256_max_pd(
            m1,
            _mm256_and_pd(unsafe { _mm256_loadu_pd(c.add(rows - 4)) }, mask),
        );
    }
    let mut out = [0.0f64; 4];
    unsafe { _mm256_storeu_pd(out.as_mut_ptr(), _mm256_max_pd(m0, m1)) };
    out[0].max(out[1]).max(out[2].max(out[3]))
}

fn col_as_mat(c: ColRef<'_, f64>) -> MatRef<'_, f64> {
    c.as_mat()
}
