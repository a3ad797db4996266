//! The check behind every [`Status::Optimal`]: x and the objective finite, every row and bound held.
//!
//! A backend's answer is only as good as its arithmetic: a row whose norm overflows can be judged satisfied
//! when it is not, a factor that overflows leaves NaN in x. So before a solve returns `Optimal`, every row is
//! evaluated at z once more (O(rows n), without squares, so nothing overflows that the answer itself does not):
//!
//! ```text
//! inequality:  b_i - a_i z   <= tol (||a_i||_1 + |b_i|) + (n + 2) eps (sum_j |a_ij z_j| + |b_i|)
//! equality:    |a_i z - f_i| <= the same
//! bound:       lower_j - z_j <= tol (1 + |lower_j|),  z_j - upper_j <= tol (1 + |upper_j|)
//! ```
//!
//! with tol = [`Settings::feasibility_tolerance`](crate::Settings). The solver's own test is
//! b_i - a_i z <= tol (||a_i||_2 + |b_i|); the 1-norm is at least the 2-norm and the second term is the
//! rounding of evaluating a_i z in another order, so an answer the solver proved passes.

use faer::{ColRef, MatRef};

use crate::{ProblemRef, Solution};

/// Scratch of the check, one entry per row of the larger of A and E (grown, never shrunk).
#[derive(Debug, Default)]
pub(crate) struct AnswerCheck {
    residual: Vec<f64>,
    norm: Vec<f64>,
    magnitude: Vec<f64>,
}

impl AnswerCheck {
    /// Whether `sol` (x, objective) keeps the promise of `Optimal` on `p`.
    pub(crate) fn holds(&mut self, p: &ProblemRef<'_>, sol: &Solution, tol: f64) -> bool {
        let z = sol.x.as_ref();
        if !sol.objective.is_finite() || z.nrows() != p.num_vars() {
            return false;
        }
        if !(0..z.nrows()).all(|j| z[j].is_finite()) {
            return false;
        }
        for j in 0..z.nrows() {
            let (lo, hi, v) = (p.lower[j], p.upper[j], z[j]);
            if lo - v > tol * (1.0 + lo.abs()) || v - hi > tol * (1.0 + hi.abs()) {
                return false;
            }
        }
        self.rows_hold(p.a, p.b, z, tol, false) && self.rows_hold(p.e, p.f, z, tol, true)
    }

    /// Whether every row of m z >= rhs (`equality`: m z = rhs) holds to the tolerance above.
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
            self.norm.resize(rows, 0.0);
            self.magnitude.resize(rows, 0.0);
        }
        let (res, norm, mag) = (
            &mut self.residual[..rows],
            &mut self.norm[..rows],
            &mut self.magnitude[..rows],
        );
        res.fill(0.0);
        norm.fill(0.0);
        mag.fill(0.0);
        for j in 0..m.ncols() {
            let zj = z[j];
            let col = m.col(j);
            match col.try_as_col_major() {
                Some(c) => {
                    for (i, &a) in c.as_slice().iter().enumerate() {
                        let t = a * zj;
                        res[i] += t;
                        norm[i] += a.abs();
                        mag[i] += t.abs();
                    }
                }
                None => {
                    for i in 0..rows {
                        let a = col[i];
                        let t = a * zj;
                        res[i] += t;
                        norm[i] += a.abs();
                        mag[i] += t.abs();
                    }
                }
            }
        }
        let rounding = (m.ncols() as f64 + 2.0) * f64::EPSILON;
        for i in 0..rows {
            let b = rhs[i];
            let shortfall = b - res[i];
            let violation = if equality {
                shortfall.abs()
            } else {
                shortfall
            };
            let allowed = tol * (norm[i] + b.abs()) + rounding * (mag[i] + b.abs());
            // (Written so that a NaN fails.)
            if !(violation <= allowed) {
                return false;
            }
        }
        true
    }
}
