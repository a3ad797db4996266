//! The constraints as the iterations see them: one id per row of A, lower bound, upper bound and equality
//! (0..ma rows of A, then lower bounds, upper bounds, equalities), with its normal, right-hand side and norm.

use super::ActiveSetSolver;
use crate::Constraint;
use crate::dense::simd::dot;

impl ActiveSetSolver {
    pub(super) fn constraint_of(&self, id: usize) -> Constraint {
        let (n, ma) = (self.n, self.ma);
        if id < ma {
            Constraint::Inequality(id)
        } else if id < ma + n {
            Constraint::Lower(id - ma)
        } else if id < ma + 2 * n {
            Constraint::Upper(id - ma - n)
        } else {
            Constraint::Equality(id - ma - 2 * n)
        }
    }

    /// n_id . v
    #[inline]
    pub(super) fn ndot(&self, id: usize, v: &[f64]) -> f64 {
        let (n, ma) = (self.n, self.ma);
        if id < ma {
            let mut acc = 0.0;
            for (j, vj) in v[..n].iter().enumerate() {
                acc += self.acol[j * ma + id] * vj;
            }
            acc
        } else if id < ma + n {
            v[id - ma]
        } else if id < ma + 2 * n {
            -v[id - ma - n]
        } else {
            let i = id - ma - 2 * n;
            dot(&self.erow[i * n..i * n + n], v)
        }
    }

    /// The right-hand side of constraint id (n_id . z >= rhs, or = for an equality).
    #[inline]
    pub(super) fn rhs(&self, id: usize) -> f64 {
        let (n, ma) = (self.n, self.ma);
        if id < ma {
            self.bvec[id]
        } else if id < ma + n {
            self.lo[id - ma]
        } else if id < ma + 2 * n {
            -self.hi[id - ma - n]
        } else {
            self.fvec[id - ma - 2 * n]
        }
    }

    /// Writes the normal of constraint id into w (n).
    pub(super) fn normal_into(&self, id: usize, w: &mut [f64]) {
        let (n, ma) = (self.n, self.ma);
        if id < ma {
            for (j, v) in w[..n].iter_mut().enumerate() {
                *v = self.acol[j * ma + id];
            }
        } else if id < ma + 2 * n {
            w[..n].fill(0.0);
            if id < ma + n {
                w[id - ma] = 1.0;
            } else {
                w[id - ma - n] = -1.0;
            }
        } else {
            let i = id - ma - 2 * n;
            w[..n].copy_from_slice(&self.erow[i * n..i * n + n]);
        }
    }

    /// ||n_id||.
    pub(super) fn normal_norm(&mut self, id: usize) -> f64 {
        let (n, ma) = (self.n, self.ma);
        if id < ma {
            self.a_row_norm(id)
        } else if id < ma + 2 * n {
            1.0
        } else {
            self.enorm[id - ma - 2 * n]
        }
    }
}
