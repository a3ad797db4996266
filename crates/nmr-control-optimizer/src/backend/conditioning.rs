//! Exact power-of-two equilibration of the rows whose scale the solvers cannot take.
//!
//! The solvers square entries (row norms, the Gram matrix, H = C^T C), so a row of A or E whose largest entry
//! is near 1e155 overflows and one near 1e-160 underflows; an entry below the smallest normal double
//! (subnormal) loses its precision in every product. A problem with such rows is re-solved on a copy in
//! which
//!
//! - each row of A and E whose largest |a_ij| is outside [`SAFE_MIN`, `SAFE_MAX`] is multiplied, with its
//!   right-hand side, by the power of two that brings that entry into [1, 2) (exact: the same half-spaces),
//!   but never so far that the right-hand side overflows;
//! - C and d together are multiplied by one power of two when the largest |c_ij| is outside that range
//!   (the objective is multiplied by its square: the same minimisers), chosen the same way;
//! - entries that are subnormal after the scaling are set to zero (each is below 2^-1022 times its row's
//!   largest entry, far below that row's rounding).
//!
//! The solution's x is the original problem's; its multipliers and objective are scaled back. Problems
//! whose rows are all in range are never copied: they are solved as given, bit for bit.

use faer::{Col, ColRef, Mat, MatRef};

use crate::{ProblemRef, Solution};

/// Rows whose largest entry is at least this are solved as given (2^-200, about 6e-61).
pub(crate) const SAFE_MIN: f64 = 6.223015277861142e-61;
/// Rows whose largest entry is at most this are solved as given (2^200, about 1.6e60).
pub(crate) const SAFE_MAX: f64 = 1.6069380442589903e60;
/// A scaled right-hand side stays below 2^RHS_MAX_EXP.
const RHS_MAX_EXP: i32 = 1000;

/// The equilibrated copy and its scale factors (buffers reused from solve to solve).
#[derive(Debug)]
pub(crate) struct Conditioned {
    c: Mat<f64>,
    d: Col<f64>,
    a: Mat<f64>,
    b: Col<f64>,
    e: Mat<f64>,
    f: Col<f64>,
    /// The power-of-two exponent of each row of A, then each row of E.
    row_exp: Vec<i32>,
    /// The exponent of C and d.
    objective_exp: i32,
}

impl Default for Conditioned {
    fn default() -> Self {
        Conditioned {
            c: Mat::zeros(0, 0),
            d: Col::zeros(0),
            a: Mat::zeros(0, 0),
            b: Col::zeros(0),
            e: Mat::zeros(0, 0),
            f: Col::zeros(0),
            row_exp: Vec::new(),
            objective_exp: 0,
        }
    }
}

/// The binary exponent of a positive finite v (v in [2^k, 2^(k+1))), subnormals included.
fn exponent(v: f64) -> i32 {
    v.log2().floor() as i32
}

/// v times 2^k, exactly whenever the result is a normal double (in steps of at most 2^1000, so that any k
/// works).
fn times_pow2(mut v: f64, mut k: i32) -> f64 {
    while k > 1000 {
        v *= 2f64.powi(1000);
        k -= 1000;
    }
    while k < -1000 {
        v *= 2f64.powi(-1000);
        k += 1000;
    }
    v * 2f64.powi(k)
}

/// The exponent that brings `max` (the largest |entry| of a row, > 0) into [1, 2), limited so that `rhs_max`
/// times 2^k stays below 2^RHS_MAX_EXP; 0 when `max` is in the safe range.
fn scale_exponent(max: f64, rhs_max: f64) -> i32 {
    if max == 0.0 || (SAFE_MIN..=SAFE_MAX).contains(&max) {
        return 0;
    }
    let mut k = -exponent(max);
    if rhs_max > 0.0 {
        k = k.min(RHS_MAX_EXP - exponent(rhs_max));
    }
    k
}

/// The largest |entry| of row i of m.
fn row_max(m: MatRef<'_, f64>, i: usize) -> f64 {
    (0..m.ncols()).fold(0.0, |a: f64, j| a.max(m[(i, j)].abs()))
}

fn mat_max(m: MatRef<'_, f64>) -> f64 {
    (0..m.nrows()).fold(0.0, |a: f64, i| a.max(row_max(m, i)))
}

fn col_max(v: ColRef<'_, f64>) -> f64 {
    (0..v.nrows()).fold(0.0, |a: f64, i| a.max(v[i].abs()))
}

fn is_subnormal(v: f64) -> bool {
    v != 0.0 && v.abs() < f64::MIN_POSITIVE
}

/// Whether any entry of m or v is subnormal.
fn has_subnormal(m: MatRef<'_, f64>, v: ColRef<'_, f64>) -> bool {
    (0..m.ncols()).any(|j| (0..m.nrows()).any(|i| is_subnormal(m[(i, j)])))
        || (0..v.nrows()).any(|i| is_subnormal(v[i]))
}

/// Whether the equilibrated copy would differ from p (an allocation-free scan).
pub(crate) fn needed(p: &ProblemRef<'_>) -> bool {
    let rows_out = |m: MatRef<'_, f64>, v: ColRef<'_, f64>| {
        (0..m.nrows()).any(|i| scale_exponent(row_max(m, i), v[i].abs()) != 0)
    };
    scale_exponent(mat_max(p.c), col_max(p.d)) != 0
        || rows_out(p.a, p.b)
        || rows_out(p.e, p.f)
        || has_subnormal(p.c, p.d)
        || has_subnormal(p.a, p.b)
        || has_subnormal(p.e, p.f)
}

/// Copies rows of (m, v) scaled by 2^exp(i) into (out, out_v), subnormal results set to zero.
fn scaled_rows(
    m: MatRef<'_, f64>,
    v: ColRef<'_, f64>,
    exp: impl Fn(usize) -> i32,
    out: &mut Mat<f64>,
    out_v: &mut Col<f64>,
) {
    let flush = |x: f64| if is_subnormal(x) { 0.0 } else { x };
    if out.nrows() != m.nrows() || out.ncols() != m.ncols() {
        out.resize_with(m.nrows(), m.ncols(), |_, _| 0.0);
    }
    if out_v.nrows() != v.nrows() {
        out_v.resize_with(v.nrows(), |_| 0.0);
    }
    for i in 0..m.nrows() {
        let k = exp(i);
        for j in 0..m.ncols() {
            out[(i, j)] = flush(times_pow2(m[(i, j)], k));
        }
        out_v[i] = flush(times_pow2(v[i], k));
    }
}

impl Conditioned {
    /// Builds the equilibrated copy of p.
    pub(crate) fn build(&mut self, p: &ProblemRef<'_>) {
        let (ma, me) = (p.a.nrows(), p.e.nrows());
        self.row_exp.clear();
        for i in 0..ma {
            self.row_exp
                .push(scale_exponent(row_max(p.a, i), p.b[i].abs()));
        }
        for i in 0..me {
            self.row_exp
                .push(scale_exponent(row_max(p.e, i), p.f[i].abs()));
        }
        self.objective_exp = scale_exponent(mat_max(p.c), col_max(p.d));
        let k = self.objective_exp;
        scaled_rows(p.c, p.d, |_| k, &mut self.c, &mut self.d);
        let exps = &self.row_exp;
        scaled_rows(p.a, p.b, |i| exps[i], &mut self.a, &mut self.b);
        scaled_rows(p.e, p.f, |i| exps[ma + i], &mut self.e, &mut self.f);
    }

    /// The copy as a problem (the bounds are p's: columns are not scaled).
    pub(crate) fn view<'a>(&'a self, p: &ProblemRef<'a>) -> ProblemRef<'a> {
        ProblemRef {
            c: self.c.as_ref(),
            d: self.d.as_ref(),
            a: self.a.as_ref(),
            b: self.b.as_ref(),
            e: self.e.as_ref(),
            f: self.f.as_ref(),
            lower: p.lower,
            upper: p.upper,
        }
    }

    /// Turns the copy's multipliers into the original's: with C scaled by s = 2^k and row i by r_i, the
    /// stationarity s^2 C^T (C z - d) = sum r_i a_i lambda'_i + ... gives lambda_i = r_i lambda'_i / s^2 (and
    /// the objective the copy's over s^2, which the caller replaces by the original's at x).
    pub(crate) fn unscale(&self, sol: &mut Solution) {
        let ma = sol.inequality_multipliers.nrows();
        let k2 = -2 * self.objective_exp;
        for i in 0..ma {
            let v = sol.inequality_multipliers[i];
            sol.inequality_multipliers[i] = times_pow2(v, self.row_exp[i] + k2);
        }
        for i in 0..sol.equality_multipliers.nrows() {
            let v = sol.equality_multipliers[i];
            sol.equality_multipliers[i] = times_pow2(v, self.row_exp[ma + i] + k2);
        }
        for j in 0..sol.bound_multipliers.nrows() {
            let v = sol.bound_multipliers[j];
            sol.bound_multipliers[j] = times_pow2(v, k2);
        }
        sol.objective = times_pow2(sol.objective, k2);
    }
}
