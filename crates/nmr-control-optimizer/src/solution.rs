//! The solution of one solve: x, status, multipliers, active set and the certificate of a contradiction.

use faer::Col;

use crate::Status;

/// One constraint of the problem, by kind and index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Constraint {
    /// Row i of A z >= b.
    Inequality(usize),
    /// Row i of E z = f.
    Equality(usize),
    /// z_j >= lower_j.
    Lower(usize),
    /// z_j <= upper_j.
    Upper(usize),
}

/// The result of a solve. Storage is reused from one solve to the next (no allocation in a steady loop).
///
/// Multipliers follow the convention of the Lagrangian of 1/2 ||C z - d||^2:
///
/// C^T (C z - d) = A^T lambda + E^T mu + nu,  lambda >= 0,
///
/// where nu_j >= 0 when the lower bound of z_j is active and nu_j <= 0 when its upper bound is.
#[derive(Debug, Clone)]
pub struct Solution {
    /// The outcome.
    pub status: Status,
    /// z = [x; s], of length num_columns (a tableau's num_vars + num_slacks). Always finite. Zero when the
    /// status is a contradiction of the inequalities or a numerical failure.
    pub x: Col<f64>,
    /// ||C z - d||^2 at x.
    pub objective: f64,
    /// Active-set changes (adds and drops) used.
    pub iterations: usize,
    /// lambda, one per inequality row (>= 0, zero for inactive rows).
    pub inequality_multipliers: Col<f64>,
    /// mu, one per equality row.
    pub equality_multipliers: Col<f64>,
    /// nu, one per column of z (positive: lower bound active; negative: upper bound active).
    pub bound_multipliers: Col<f64>,
    /// The constraints active at x (equalities included), in the order the solver added them.
    pub active_set: Vec<Constraint>,
    /// On a contradiction: the constraints of a Farkas certificate (rows with positive multipliers in a
    /// combination that proves the contradiction). Empty when optimal.
    pub conflicting: Vec<Constraint>,
}

impl Default for Solution {
    fn default() -> Self {
        Solution {
            status: Status::Optimal,
            x: Col::zeros(0),
            objective: 0.0,
            iterations: 0,
            inequality_multipliers: Col::zeros(0),
            equality_multipliers: Col::zeros(0),
            bound_multipliers: Col::zeros(0),
            active_set: Vec::new(),
            conflicting: Vec::new(),
        }
    }
}

impl Solution {
    /// Resizes every part for a problem of the given size (no allocation when the size is unchanged or smaller
    /// than before) and clears them.
    pub fn reset(&mut self, num_columns: usize, inequality_rows: usize, equality_rows: usize) {
        /// Zeroes v at length len, resizing only when the length changes (the steady cycle's case costs a
        /// comparison, not a call into faer's resize).
        fn zeroed(v: &mut Col<f64>, len: usize) {
            if v.nrows() != len {
                v.resize_with(len, |_| 0.0);
            }
            v.fill(0.0);
        }
        self.status = Status::Optimal;
        zeroed(&mut self.x, num_columns);
        self.objective = 0.0;
        self.iterations = 0;
        zeroed(&mut self.inequality_multipliers, inequality_rows);
        zeroed(&mut self.equality_multipliers, equality_rows);
        zeroed(&mut self.bound_multipliers, num_columns);
        self.active_set.clear();
        self.conflicting.clear();
        let cap = inequality_rows + equality_rows + 2 * num_columns;
        if self.active_set.capacity() < cap {
            self.active_set.reserve(cap);
        }
        if self.conflicting.capacity() < cap {
            self.conflicting.reserve(cap);
        }
    }
}
