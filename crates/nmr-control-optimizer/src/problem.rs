//! The problem in one piece: an owned [`Problem`] for one-shot use and a borrowed [`ProblemRef`] that every
//! backend solves.

use faer::{Col, ColRef, Mat, MatRef};

use crate::columns::first_non_finite;
use crate::{Error, Part, Settings, Solution, Solver};

/// A borrowed view of a problem
///
/// minimise ||C z - d||^2 subject to A z >= b, E z = f, lower <= z <= upper.
///
/// `lower` and `upper` have one entry per column of C; -inf and +inf mean unbounded.
#[derive(Debug, Clone, Copy)]
pub struct ProblemRef<'a> {
    /// Objective matrix, m_C x n (m_C may be 0).
    pub c: MatRef<'a, f64>,
    /// Objective vector, m_C.
    pub d: ColRef<'a, f64>,
    /// Inequality matrix, m_A x n.
    pub a: MatRef<'a, f64>,
    /// Inequality vector, m_A.
    pub b: ColRef<'a, f64>,
    /// Equality matrix, m_E x n.
    pub e: MatRef<'a, f64>,
    /// Equality vector, m_E.
    pub f: ColRef<'a, f64>,
    /// Lower bounds, n (may be -inf).
    pub lower: ColRef<'a, f64>,
    /// Upper bounds, n (may be +inf).
    pub upper: ColRef<'a, f64>,
}

impl<'a> ProblemRef<'a> {
    /// Number of columns n of z: every column of C. A problem does not tell motion variables from slacks
    /// (a tableau's slacks are ordinary columns in
    /// [`ControlOptimizer::to_problem`](crate::ControlOptimizer::to_problem)), so this is the tableau's
    /// [`num_columns`](crate::ControlOptimizer::num_columns), x plus slacks; `num_vars` is x alone, and only a
    /// tableau or a controller knows it.
    pub fn num_columns(&self) -> usize {
        self.c.ncols()
    }

    /// Checks shapes, finiteness (bounds may be infinite, never NaN) and lower <= upper. Allocation-free.
    pub fn validate(&self) -> Result<(), Error> {
        self.check_shapes()?;
        self.check_finite()?;
        self.check_bounds()
    }

    /// validate() without the finiteness scan of C, d, A, b, E and f: for a backend that detects non-finite
    /// data from its own factors and then calls [`validate`](Self::validate) for the exact error. Whenever it
    /// fails it reports the same error as `validate`.
    pub(crate) fn validate_structure(&self) -> Result<(), Error> {
        let shapes_and_bounds = self.check_shapes().and_then(|()| self.check_bounds());
        shapes_and_bounds.map_err(|e| self.validate().err().unwrap_or(e))
    }

    fn check_shapes(&self) -> Result<(), Error> {
        let n = self.c.ncols();
        let shape = |part, m: MatRef<'_, f64>, er: usize, ec: usize| {
            if m.nrows() != er || m.ncols() != ec {
                Err(Error::ShapeMismatch {
                    part,
                    expected_rows: er,
                    expected_cols: ec,
                    rows: m.nrows(),
                    cols: m.ncols(),
                })
            } else {
                Ok(())
            }
        };
        let vshape = |part, v: ColRef<'_, f64>, er: usize| {
            if v.nrows() != er {
                Err(Error::ShapeMismatch {
                    part,
                    expected_rows: er,
                    expected_cols: 1,
                    rows: v.nrows(),
                    cols: 1,
                })
            } else {
                Ok(())
            }
        };
        vshape(Part::ObjectiveVector, self.d, self.c.nrows())?;
        shape(Part::InequalityMatrix, self.a, self.a.nrows(), n)?;
        vshape(Part::InequalityVector, self.b, self.a.nrows())?;
        shape(Part::EqualityMatrix, self.e, self.e.nrows(), n)?;
        vshape(Part::EqualityVector, self.f, self.e.nrows())?;
        vshape(Part::LowerBounds, self.lower, n)?;
        vshape(Part::UpperBounds, self.upper, n)
    }

    fn check_finite(&self) -> Result<(), Error> {
        finite_mat(Part::ObjectiveMatrix, self.c)?;
        finite_col(Part::ObjectiveVector, self.d)?;
        finite_mat(Part::InequalityMatrix, self.a)?;
        finite_col(Part::InequalityVector, self.b)?;
        finite_mat(Part::EqualityMatrix, self.e)?;
        finite_col(Part::EqualityVector, self.f)
    }

    fn check_bounds(&self) -> Result<(), Error> {
        let n = self.c.ncols();
        for j in 0..n {
            let (lo, hi) = (self.lower[j], self.upper[j]);
            if lo.is_nan() || lo == f64::INFINITY {
                return Err(Error::NonFinite {
                    part: Part::LowerBounds,
                    row: j,
                    col: 0,
                    value: lo,
                });
            }
            if hi.is_nan() || hi == f64::NEG_INFINITY {
                return Err(Error::NonFinite {
                    part: Part::UpperBounds,
                    row: j,
                    col: 0,
                    value: hi,
                });
            }
            if lo > hi {
                return Err(Error::InvalidBounds {
                    index: j,
                    lower: lo,
                    upper: hi,
                });
            }
        }
        Ok(())
    }

    /// ||C z - d||^2.
    pub fn objective(&self, z: ColRef<'_, f64>) -> f64 {
        let mut s = 0.0;
        for i in 0..self.c.nrows() {
            let mut r = -self.d[i];
            for j in 0..self.c.ncols() {
                r += self.c[(i, j)] * z[j];
            }
            s += r * r;
        }
        s
    }

    /// The largest violation of any constraint at z, each row's violation divided by its norm (an all-zero
    /// row is judged absolutely), bounds absolutely.
    pub fn max_violation(&self, z: ColRef<'_, f64>) -> f64 {
        let mut worst: f64 = 0.0;
        let row_violation = |m: MatRef<'_, f64>, rhs: ColRef<'_, f64>, i: usize, eq: bool| {
            let mut r = -rhs[i];
            let mut nrm = 0.0;
            for j in 0..m.ncols() {
                r += m[(i, j)] * z[j];
                nrm += m[(i, j)] * m[(i, j)];
            }
            let v = if eq { r.abs() } else { (-r).max(0.0) };
            if nrm > 0.0 { v / nrm.sqrt() } else { v }
        };
        for i in 0..self.a.nrows() {
            worst = worst.max(row_violation(self.a, self.b, i, false));
        }
        for i in 0..self.e.nrows() {
            worst = worst.max(row_violation(self.e, self.f, i, true));
        }
        for j in 0..z.nrows() {
            worst = worst.max(self.lower[j] - z[j]).max(z[j] - self.upper[j]);
        }
        worst
    }
}

fn finite_mat(part: Part, m: MatRef<'_, f64>) -> Result<(), Error> {
    for j in 0..m.ncols() {
        if let Some(i) = first_non_finite(m.col(j)) {
            return Err(Error::NonFinite {
                part,
                row: i,
                col: j,
                value: m[(i, j)],
            });
        }
    }
    Ok(())
}

fn finite_col(part: Part, c: ColRef<'_, f64>) -> Result<(), Error> {
    match first_non_finite(c) {
        Some(i) => Err(Error::NonFinite {
            part,
            row: i,
            col: 0,
            value: c[i],
        }),
        None => Ok(()),
    }
}

/// An owned problem: minimise ||C z - d||^2 subject to A z >= b, E z = f, lower <= z <= upper.
///
/// Build it with [`Problem::new`] and the `with_*` methods, or read it from a JSON file
/// ([`Problem::from_json_file`]), then call [`Problem::solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// Optional name (from a problem file).
    pub name: Option<String>,
    /// Objective matrix C (m_C x n).
    pub c: Mat<f64>,
    /// Objective vector d.
    pub d: Col<f64>,
    /// Inequality matrix A (m_A x n).
    pub a: Mat<f64>,
    /// Inequality vector b.
    pub b: Col<f64>,
    /// Equality matrix E (m_E x n).
    pub e: Mat<f64>,
    /// Equality vector f.
    pub f: Col<f64>,
    /// Lower bounds (-inf: none).
    pub lower: Col<f64>,
    /// Upper bounds (+inf: none).
    pub upper: Col<f64>,
}

impl Problem {
    /// An unconstrained least-squares problem min ||C z - d||^2. The number of variables is C's column count.
    pub fn new(c: Mat<f64>, d: Col<f64>) -> Self {
        let n = c.ncols();
        Problem {
            name: None,
            c,
            d,
            a: Mat::zeros(0, n),
            b: Col::zeros(0),
            e: Mat::zeros(0, n),
            f: Col::zeros(0),
            lower: Col::full(n, f64::NEG_INFINITY),
            upper: Col::full(n, f64::INFINITY),
        }
    }

    /// A problem with no objective rows over n variables (its solution is the minimum-norm feasible point).
    pub fn feasibility(n: usize) -> Self {
        Problem::new(Mat::zeros(0, n), Col::zeros(0))
    }

    /// Adds the inequalities A z >= b (replacing any).
    pub fn with_inequalities(mut self, a: Mat<f64>, b: Col<f64>) -> Self {
        self.a = a;
        self.b = b;
        self
    }

    /// Adds the equalities E z = f (replacing any).
    pub fn with_equalities(mut self, e: Mat<f64>, f: Col<f64>) -> Self {
        self.e = e;
        self.f = f;
        self
    }

    /// Sets the bounds lower <= z <= upper (use infinities for none).
    pub fn with_bounds(mut self, lower: Col<f64>, upper: Col<f64>) -> Self {
        self.lower = lower;
        self.upper = upper;
        self
    }

    /// Number of columns n of z: every column of C (see [`ProblemRef::num_columns`]).
    pub fn num_columns(&self) -> usize {
        self.c.ncols()
    }

    /// The borrowed view the backends solve.
    pub fn as_ref(&self) -> ProblemRef<'_> {
        ProblemRef {
            c: self.c.as_ref(),
            d: self.d.as_ref(),
            a: self.a.as_ref(),
            b: self.b.as_ref(),
            e: self.e.as_ref(),
            f: self.f.as_ref(),
            lower: self.lower.as_ref(),
            upper: self.upper.as_ref(),
        }
    }

    /// Solves the problem once with default settings. Cold: a new [`Solver`] (and its workspaces) each call,
    /// no warm start. To solve again and again (a control loop, a benchmark), keep a [`Solver`] and call
    /// [`Solver::solve`] with [`Problem::as_ref`] and one reused [`Solution`]: it allocates nothing after the
    /// first solve at a size and warm-starts.
    pub fn solve(&self) -> Result<Solution, Error> {
        self.solve_with(&Settings::default())
    }

    /// Solves the problem once with the given settings (cold, as [`solve`](Self::solve)).
    pub fn solve_with(&self, settings: &Settings) -> Result<Solution, Error> {
        let mut solver = Solver::new(settings.clone())?;
        let mut solution = Solution::default();
        solver.solve(self.as_ref(), &mut solution)?;
        Ok(solution)
    }
}
