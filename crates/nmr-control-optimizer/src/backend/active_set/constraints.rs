//! The constraints as the iterations see them: one id per row of A, lower bound, upper bound and equality,
//! with its normal, right-hand side and norm.

use super::ActiveSetSolver;
use crate::Constraint;
use crate::dense::simd::dot;

/// A constraint's place in the id space of one solve: the rows of A (0..ma), then the lower bounds, the
/// upper bounds (n each) and the equalities, so that one flag array (`is_active`) and one list (the active
/// set, the warm start) hold every kind. Built by [`Ids`]'s named constructors, read by [`Ids::kind`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct ConstraintId(usize);

impl ConstraintId {
    /// The position in the id space (the index of the membership flags).
    #[inline]
    pub(super) fn index(self) -> usize {
        self.0
    }
}

/// The id space of one solve: ma rows of A and n variables (then the equalities).
#[derive(Debug, Clone, Copy)]
pub(super) struct Ids {
    ma: usize,
    n: usize,
}

impl Ids {
    /// Row i of A z >= b.
    #[inline]
    pub(super) fn row(self, i: usize) -> ConstraintId {
        ConstraintId(i)
    }

    /// z_j >= lower_j.
    #[inline]
    pub(super) fn lower(self, j: usize) -> ConstraintId {
        ConstraintId(self.ma + j)
    }

    /// z_j <= upper_j.
    #[inline]
    pub(super) fn upper(self, j: usize) -> ConstraintId {
        ConstraintId(self.ma + self.n + j)
    }

    /// Row i of E z = f.
    #[inline]
    pub(super) fn equality(self, i: usize) -> ConstraintId {
        ConstraintId(self.ma + 2 * self.n + i)
    }

    /// The number of ids with me equalities.
    pub(super) fn count(self, me: usize) -> usize {
        self.ma + 2 * self.n + me
    }

    /// What the id names.
    #[inline]
    pub(super) fn kind(self, id: ConstraintId) -> Constraint {
        let (ma, n, k) = (self.ma, self.n, id.0);
        if k < ma {
            Constraint::Inequality(k)
        } else if k < ma + n {
            Constraint::Lower(k - ma)
        } else if k < ma + 2 * n {
            Constraint::Upper(k - ma - n)
        } else {
            Constraint::Equality(k - ma - 2 * n)
        }
    }

    /// The row of A the id names, if it names one.
    #[inline]
    pub(super) fn as_row(self, id: ConstraintId) -> Option<usize> {
        (id.0 < self.ma).then_some(id.0)
    }
}

impl ActiveSetSolver {
    /// The id space of the current solve.
    #[inline]
    pub(super) fn ids(&self) -> Ids {
        Ids {
            ma: self.ma,
            n: self.n,
        }
    }

    /// n_id . v
    #[inline]
    pub(super) fn ndot(&self, id: ConstraintId, v: &[f64]) -> f64 {
        let (n, ma) = (self.n, self.ma);
        match self.ids().kind(id) {
            Constraint::Inequality(i) => {
                let mut acc = 0.0;
                for (j, vj) in v[..n].iter().enumerate() {
                    acc += self.acol[j * ma + i] * vj;
                }
                acc
            }
            Constraint::Lower(j) => v[j],
            Constraint::Upper(j) => -v[j],
            Constraint::Equality(i) => dot(&self.erow[i * n..i * n + n], v),
        }
    }

    /// The right-hand side of constraint id (n_id . z >= rhs, or = for an equality).
    #[inline]
    pub(super) fn rhs(&self, id: ConstraintId) -> f64 {
        match self.ids().kind(id) {
            Constraint::Inequality(i) => self.bvec[i],
            Constraint::Lower(j) => self.lo[j],
            Constraint::Upper(j) => -self.hi[j],
            Constraint::Equality(i) => self.fvec[i],
        }
    }

    /// Writes the normal of constraint id into w (n).
    pub(super) fn normal_into(&self, id: ConstraintId, w: &mut [f64]) {
        let (n, ma) = (self.n, self.ma);
        match self.ids().kind(id) {
            Constraint::Inequality(i) => {
                for (j, v) in w[..n].iter_mut().enumerate() {
                    *v = self.acol[j * ma + i];
                }
            }
            Constraint::Lower(j) => {
                w[..n].fill(0.0);
                w[j] = 1.0;
            }
            Constraint::Upper(j) => {
                w[..n].fill(0.0);
                w[j] = -1.0;
            }
            Constraint::Equality(i) => w[..n].copy_from_slice(&self.erow[i * n..i * n + n]),
        }
    }

    /// ||n_id||.
    pub(super) fn normal_norm(&mut self, id: ConstraintId) -> f64 {
        match self.ids().kind(id) {
            Constraint::Inequality(i) => self.a_row_norm(i),
            Constraint::Lower(_) | Constraint::Upper(_) => 1.0,
            Constraint::Equality(i) => self.enorm[i],
        }
    }
}
