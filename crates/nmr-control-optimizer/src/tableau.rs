//! [`ControlOptimizer`]: the tableau that fixtures fill, cycle after cycle, and its solve.

use faer::{Col, ColRef, Mat, MatRef};

use crate::limits::{check_size, sum};
use crate::{Block, BlockSize, Error, Part, Problem, ProblemRef, Rows, Settings, Solution, Solver};

/// The per-cycle tableau of cisst's `nmrConstraintOptimizer`, made safe.
///
/// z = [x; s]: `num_vars` motion variables, then every fixture's slacks, each fixture owning a contiguous
/// range in the order the blocks are handed out. The problem solved is
///
/// ```text
/// minimise   ||C z - d||^2 + sum_j (c_j s_j)^2
/// subject to A z >= b,  E z = f,  0 <= s_j <= l_j
/// ```
///
/// Layout (m_C, m_A, m_E: the reserved rows; S: the reserved slacks; n = num_vars):
///
/// ```text
///            x (n)        s (S)
/// C   [ fixture rows | their slack cols ]  d     rows 0 .. m_C
///     [      0       |    diag(c_j)     ]  0     rows m_C .. m_C + S   (written by solve from the costs)
/// A   [ fixture rows | their slack cols ]  b     rows 0 .. m_A
/// E   [ fixture rows | their slack cols ]  f     rows 0 .. m_E
/// ```
///
/// Slack limits are bounds on z, not rows. Counts follow [`BlockSize`]: [`num_vars`](Self::num_vars) is n
/// (x only; z has [`num_columns`](Self::num_columns) = n + S entries) and
/// [`objective_rows`](Self::objective_rows) is m_C (the fixtures' rows; C has m_C + S rows).
///
/// Sizes are counted in saturating arithmetic and checked against the limits
/// ([`MAX_VARIABLES`](crate::MAX_VARIABLES), ...) before anything is allocated: a fixture that asks for
/// `usize::MAX` rows gets [`Error::TooLarge`] from [`try_allocate`](Self::try_allocate), or from
/// [`block`](Self::block) and [`solve`](Self::solve) after [`allocate`](Self::allocate).
///
/// The protocol, each cycle:
/// [`reset_indices`](Self::reset_indices), [`reserve_space`](Self::reserve_space) per fixture,
/// [`allocate`](Self::allocate) (reuses storage when the sizes are unchanged, and clears every entry),
/// [`reset_indices`](Self::reset_indices), [`block`](Self::block) per fixture in the same order, then
/// [`solve`](Self::solve).
///
/// ```
/// use nmr_control_optimizer::{BlockSize, ControlOptimizer};
///
/// // Upstream's TestSolve: min (x1-1)^2 + (x2-2)^2 + (2s)^2,
/// // -x1 - x2 + s >= -0.5, x2 >= 0, s <= 1, x2 = 2.
/// let size = BlockSize::new(2, 2, 1).with_slacks(1);
/// let mut opt = ControlOptimizer::new(2);
/// opt.reset_indices();
/// opt.reserve_space(size);
/// opt.allocate();
/// opt.reset_indices();
/// let mut block = opt.block(size).unwrap();
/// block.objective.x[(0, 0)] = 1.0;
/// block.objective.x[(1, 1)] = 1.0;
/// block.objective.rhs[0] = 1.0;
/// block.objective.rhs[1] = 2.0;
/// block.inequality.x[(0, 0)] = -1.0;
/// block.inequality.x[(0, 1)] = -1.0;
/// block.inequality.soften(0, 0);
/// block.inequality.rhs[0] = -0.5;
/// block.inequality.x[(1, 1)] = 1.0;
/// block.equality.x[(0, 1)] = 1.0;
/// block.equality.rhs[0] = 2.0;
/// block.set_slack(0, 2.0, 1.0);
/// let solution = opt.solve().unwrap();
/// assert!(solution.status.is_optimal());
/// assert!((solution.x[0] + 1.0).abs() < 1e-9);
/// assert!((solution.x[1] - 2.0).abs() < 1e-9);
/// assert!((solution.x[2] - 0.5).abs() < 1e-9);
/// ```
#[derive(Debug)]
pub struct ControlOptimizer {
    num_vars: usize,
    // Running indices of the counting and filling passes.
    objective_index: usize,
    inequality_index: usize,
    equality_index: usize,
    slack_index: usize,
    // Allocated sizes.
    allocated: BlockSize,
    // The size the last allocation refused (beyond the limits), reported by block and solve.
    refused: Option<(&'static str, usize, usize)>,
    c: Mat<f64>,
    d: Col<f64>,
    a: Mat<f64>,
    b: Col<f64>,
    e: Mat<f64>,
    f: Col<f64>,
    slack_costs: Col<f64>,
    slack_limits: Col<f64>,
    lower: Col<f64>,
    upper: Col<f64>,
    solver: Solver,
    solution: Solution,
}

impl ControlOptimizer {
    /// A tableau over `num_vars` motion variables with default [`Settings`].
    pub fn new(num_vars: usize) -> Self {
        Self::with_settings(num_vars, Settings::default()).expect("the default settings are valid")
    }

    /// A tableau with the given settings (rejected when out of range).
    pub fn with_settings(num_vars: usize, settings: Settings) -> Result<Self, Error> {
        let mut s = ControlOptimizer {
            num_vars,
            objective_index: 0,
            inequality_index: 0,
            equality_index: 0,
            slack_index: 0,
            allocated: BlockSize::default(),
            refused: None,
            c: Mat::zeros(0, num_vars),
            d: Col::zeros(0),
            a: Mat::zeros(0, num_vars),
            b: Col::zeros(0),
            e: Mat::zeros(0, num_vars),
            f: Col::zeros(0),
            slack_costs: Col::zeros(0),
            slack_limits: Col::zeros(0),
            lower: Col::full(num_vars, f64::NEG_INFINITY),
            upper: Col::full(num_vars, f64::INFINITY),
            solver: Solver::new(settings)?,
            solution: Solution::default(),
        };
        s.solution.reset(num_vars, 0, 0);
        Ok(s)
    }

    /// Sets all four running indices to zero (start of the counting pass and of the filling pass).
    pub fn reset_indices(&mut self) {
        self.objective_index = 0;
        self.inequality_index = 0;
        self.equality_index = 0;
        self.slack_index = 0;
    }

    /// Counting pass: reserves one fixture's rows and slacks (saturating: an absurd size is refused by the
    /// allocation, never wrapped).
    pub fn reserve_space(&mut self, size: BlockSize) {
        self.objective_index = self.objective_index.saturating_add(size.objective_rows);
        self.inequality_index = self.inequality_index.saturating_add(size.inequality_rows);
        self.equality_index = self.equality_index.saturating_add(size.equality_rows);
        self.slack_index = self.slack_index.saturating_add(size.slacks);
    }

    /// The sizes counted since the last [`reset_indices`](Self::reset_indices).
    fn counted(&self) -> BlockSize {
        BlockSize {
            objective_rows: self.objective_index,
            inequality_rows: self.inequality_index,
            equality_rows: self.equality_index,
            slacks: self.slack_index,
        }
    }

    /// Sizes the tableau from the counting pass and clears every entry. Storage is reused when the sizes are
    /// unchanged (no heap allocation). A size beyond the limits allocates nothing: the tableau is left empty
    /// and [`block`](Self::block) and [`solve`](Self::solve) return the [`Error::TooLarge`] (use
    /// [`try_allocate`](Self::try_allocate) to get it here).
    pub fn allocate(&mut self) {
        let _ = self.try_allocate();
    }

    /// [`allocate`](Self::allocate), returning the error of a size beyond the limits.
    pub fn try_allocate(&mut self) -> Result<(), Error> {
        self.try_allocate_sizes(self.counted())
    }

    /// Sizes the tableau explicitly (upstream's `Allocate(CRows, CCols, ...)`) and clears every entry (a size
    /// beyond the limits: as [`allocate`](Self::allocate)).
    pub fn allocate_sizes(&mut self, size: BlockSize) {
        let _ = self.try_allocate_sizes(size);
    }

    /// [`allocate_sizes`](Self::allocate_sizes), returning the error of a size beyond the limits.
    pub fn try_allocate_sizes(&mut self, size: BlockSize) -> Result<(), Error> {
        let cols = self.num_vars.saturating_add(size.slacks);
        let rows = sum(&[
            size.objective_rows,
            size.slacks,
            size.inequality_rows,
            size.equality_rows,
        ]);
        if let Err(e) = check_size(cols, rows) {
            if let Error::TooLarge {
                what,
                requested,
                limit,
            } = e
            {
                self.refused = Some((what, requested, limit));
            }
            self.resize(BlockSize::default());
            return Err(e);
        }
        self.refused = None;
        self.resize(size);
        Ok(())
    }

    /// Reserves storage for every tableau up to `capacity` (each of its four sizes at most this), so that a
    /// later [`allocate`](Self::allocate) of any such size takes no heap allocation for the tableau. The
    /// matrices' storage has a capacity per dimension (rows and columns apart): a cycle with more slacks than
    /// any before would otherwise reallocate every matrix although it has fewer rows. Meant for set-up time
    /// (a controller calls it when fixtures are added); shrinks nothing. A capacity beyond the size limits is
    /// refused with the [`Error::TooLarge`] and reserves nothing.
    pub fn reserve(&mut self, capacity: BlockSize) -> Result<(), Error> {
        let cols = self.num_vars.saturating_add(capacity.slacks);
        let crows = capacity.objective_rows.saturating_add(capacity.slacks);
        let rows = sum(&[crows, capacity.inequality_rows, capacity.equality_rows]);
        check_size(cols, rows)?;
        // Within the size limits; should the system refuse the storage all the same, it stays as it was and
        // the cycle's own allocation meets (and reports) the failure.
        let _ = self.c.try_reserve(crows, cols);
        let _ = self.d.try_reserve(crows);
        let _ = self.a.try_reserve(capacity.inequality_rows, cols);
        let _ = self.b.try_reserve(capacity.inequality_rows);
        let _ = self.e.try_reserve(capacity.equality_rows, cols);
        let _ = self.f.try_reserve(capacity.equality_rows);
        let _ = self.slack_costs.try_reserve(capacity.slacks);
        let _ = self.slack_limits.try_reserve(capacity.slacks);
        let _ = self.lower.try_reserve(cols);
        let _ = self.upper.try_reserve(cols);
        self.prime_solver(capacity);
        Ok(())
    }

    /// Grows the solver's buffers (and the solution's) to the capacity's sizes: it sizes them from each
    /// problem it solves, growing when one is larger than every earlier one, in every dimension apart.
    /// Two solves of placeholder problems of exactly those sizes, one feasible and one contradictory (the
    /// certificate's buffers), do it with no knowledge of the solver's insides. The warm start is forgotten
    /// and the solution cleared afterwards: nothing of these solves reaches a cycle.
    fn prime_solver(&mut self, capacity: BlockSize) {
        let cols = self.num_vars + capacity.slacks;
        let crows = capacity.objective_rows + capacity.slacks;
        let (ma, me) = (capacity.inequality_rows, capacity.equality_rows);
        let c = Mat::from_fn(
            crows,
            cols,
            |i, j| if i % cols.max(1) == j { 1.0 } else { 0.0 },
        );
        let d = Col::zeros(crows);
        let mut a = Mat::zeros(ma, cols);
        let mut b = Col::zeros(ma);
        let e = Mat::zeros(me, cols);
        let f = Col::zeros(me);
        let lower = Col::from_fn(cols, |j| {
            if j < self.num_vars {
                f64::NEG_INFINITY
            } else {
                0.0
            }
        });
        let upper = Col::from_fn(cols, |j| {
            if j < self.num_vars {
                f64::INFINITY
            } else {
                1.0
            }
        });
        let solve = |a: &Mat<f64>, b: &Col<f64>, solver: &mut Solver, out: &mut Solution| {
            let p = ProblemRef {
                c: c.as_ref(),
                d: d.as_ref(),
                a: a.as_ref(),
                b: b.as_ref(),
                e: e.as_ref(),
                f: f.as_ref(),
                lower: lower.as_ref(),
                upper: upper.as_ref(),
            };
            let _ = solver.solve(p, out);
            solver.forget_warm_start();
        };
        solve(&a, &b, &mut self.solver, &mut self.solution);
        if ma >= 2 && cols >= 1 {
            // x_0 >= 1 and -x_0 >= 0.
            a[(0, 0)] = 1.0;
            b[0] = 1.0;
            a[(1, 0)] = -1.0;
            solve(&a, &b, &mut self.solver, &mut self.solution);
        }
        let (n, ma, me) = (
            self.num_vars,
            self.allocated.inequality_rows,
            self.allocated.equality_rows,
        );
        self.solution.reset(n + self.allocated.slacks, ma, me);
    }

    /// Resizes every part to a size within the limits and clears it.
    fn resize(&mut self, size: BlockSize) {
        let cols = self.num_vars + size.slacks;
        let crows = size.objective_rows + size.slacks;
        resize_mat(&mut self.c, crows, cols);
        resize_col(&mut self.d, crows, 0.0);
        resize_mat(&mut self.a, size.inequality_rows, cols);
        resize_col(&mut self.b, size.inequality_rows, 0.0);
        resize_mat(&mut self.e, size.equality_rows, cols);
        resize_col(&mut self.f, size.equality_rows, 0.0);
        resize_col(&mut self.slack_costs, size.slacks, 0.0);
        resize_col(&mut self.slack_limits, size.slacks, 0.0);
        resize_col(&mut self.lower, cols, f64::NEG_INFINITY);
        resize_col(&mut self.upper, cols, f64::INFINITY);
        self.allocated = size;
    }

    /// The error of the last allocation, if it was refused.
    fn refused_error(&self) -> Result<(), Error> {
        match self.refused {
            Some((what, requested, limit)) => Err(Error::TooLarge {
                what,
                requested,
                limit,
            }),
            None => Ok(()),
        }
    }

    /// Filling pass: hands out the next fixture's views (all entries zero) and advances the indices. `size`
    /// must be what the fixture reserved; asking beyond the allocated tableau is an error.
    pub fn block(&mut self, size: BlockSize) -> Result<Block<'_>, Error> {
        self.refused_error()?;
        let al = self.allocated;
        let beyond = |index: usize, len: usize, allocated: usize| {
            index.checked_add(len).is_none_or(|end| end > allocated)
        };
        if beyond(self.objective_index, size.objective_rows, al.objective_rows)
            || beyond(
                self.inequality_index,
                size.inequality_rows,
                al.inequality_rows,
            )
            || beyond(self.equality_index, size.equality_rows, al.equality_rows)
            || beyond(self.slack_index, size.slacks, al.slacks)
        {
            return Err(Error::Protocol(
                "block requested beyond the allocated tableau",
            ));
        }
        let n = self.num_vars;
        let (ci, ai, ei, si) = (
            self.objective_index,
            self.inequality_index,
            self.equality_index,
            self.slack_index,
        );
        self.reserve_space(size);
        let k = size.slacks;
        let objective = rows_of(&mut self.c, &mut self.d, ci, size.objective_rows, n, si, k);
        let inequality = rows_of(&mut self.a, &mut self.b, ai, size.inequality_rows, n, si, k);
        let equality = rows_of(&mut self.e, &mut self.f, ei, size.equality_rows, n, si, k);
        Ok(Block {
            objective,
            inequality,
            equality,
            slack_costs: self.slack_costs.as_mut().subrows_mut(si, k),
            slack_limits: self.slack_limits.as_mut().subrows_mut(si, k),
        })
    }

    /// Writes the slack-cost rows and the slack bounds into the tableau. Allocation-free.
    fn finish(&mut self) -> Result<(), Error> {
        self.refused_error()?;
        let n = self.num_vars;
        let m = self.allocated.objective_rows;
        for j in 0..self.allocated.slacks {
            let (cost, limit) = (self.slack_costs[j], self.slack_limits[j]);
            if !cost.is_finite() {
                return Err(Error::NonFinite {
                    part: Part::SlackCosts,
                    row: j,
                    col: 0,
                    value: cost,
                });
            }
            if limit.is_nan() {
                return Err(Error::NonFinite {
                    part: Part::SlackLimits,
                    row: j,
                    col: 0,
                    value: limit,
                });
            }
            if limit < 0.0 {
                return Err(Error::InvalidBounds {
                    index: n + j,
                    lower: 0.0,
                    upper: limit,
                });
            }
            self.c[(m + j, n + j)] = cost;
            self.d[m + j] = 0.0;
            self.lower[n + j] = 0.0;
            self.upper[n + j] = limit;
        }
        Ok(())
    }

    /// Solves the tableau. The returned [`Solution`] is reused from cycle to cycle; misuse (NaN or infinite
    /// entries, a negative slack limit) is an `Err`, every mathematical outcome is a
    /// [`Status`](crate::Status).
    pub fn solve(&mut self) -> Result<&Solution, Error> {
        self.finish()?;
        let p = ProblemRef {
            c: self.c.as_ref(),
            d: self.d.as_ref(),
            a: self.a.as_ref(),
            b: self.b.as_ref(),
            e: self.e.as_ref(),
            f: self.f.as_ref(),
            lower: self.lower.as_ref(),
            upper: self.upper.as_ref(),
        };
        self.solver.solve(p, &mut self.solution)?;
        Ok(&self.solution)
    }

    /// The last solution.
    pub fn solution(&self) -> &Solution {
        &self.solution
    }

    /// The solver (its settings, its warm start).
    pub fn solver_mut(&mut self) -> &mut Solver {
        &mut self.solver
    }

    /// The current tableau as a [`Problem`] (slack costs as rows of C, slack limits as bounds), to dump a bad
    /// cycle with [`Problem::to_json_file`] and solve it offline.
    pub fn to_problem(&mut self) -> Result<Problem, Error> {
        self.finish()?;
        Ok(Problem {
            name: None,
            c: self.c.clone(),
            d: self.d.clone(),
            a: self.a.clone(),
            b: self.b.clone(),
            e: self.e.clone(),
            f: self.f.clone(),
            lower: self.lower.clone(),
            upper: self.upper.clone(),
        })
    }

    /// Loads a problem as the whole tableau (no slacks: every column is a motion variable, bounds kept) so
    /// that a dumped cycle can be re-solved by the same optimizer. The next [`allocate`](Self::allocate)
    /// replaces it.
    pub fn load_problem(&mut self, problem: &Problem) -> Result<(), Error> {
        problem.as_ref().validate()?;
        let num_columns = problem.num_columns();
        check_size(
            num_columns,
            sum(&[problem.c.nrows(), problem.a.nrows(), problem.e.nrows()]),
        )?;
        // (A loaded problem has no slacks: every column is a motion variable.)
        self.num_vars = num_columns;
        self.try_allocate_sizes(BlockSize::new(
            problem.c.nrows(),
            problem.a.nrows(),
            problem.e.nrows(),
        ))?;
        self.c.copy_from(&problem.c);
        self.d.copy_from(&problem.d);
        self.a.copy_from(&problem.a);
        self.b.copy_from(&problem.b);
        self.e.copy_from(&problem.e);
        self.f.copy_from(&problem.f);
        self.lower.copy_from(&problem.lower);
        self.upper.copy_from(&problem.upper);
        self.reset_indices();
        self.reserve_space(self.allocated);
        Ok(())
    }

    /// Number of motion variables n (x only, as [`Rows::x`] has n columns).
    pub fn num_vars(&self) -> usize {
        self.num_vars
    }
    /// Number of columns of z = [x; s]: n plus the slacks allocated.
    pub fn num_columns(&self) -> usize {
        self.num_vars + self.allocated.slacks
    }
    /// Slacks allocated (upstream's `GetSlacks`, always initialised here).
    pub fn num_slacks(&self) -> usize {
        self.allocated.slacks
    }
    /// Running slack index.
    pub fn slack_index(&self) -> usize {
        self.slack_index
    }
    /// Objective rows allocated for the fixtures, as in [`BlockSize::objective_rows`] (upstream's
    /// `GetObjectiveRows`); C also has one slack-cost row per slack below them
    /// (`objective_matrix().nrows()` is `objective_rows() + num_slacks()`).
    pub fn objective_rows(&self) -> usize {
        self.allocated.objective_rows
    }
    /// Running objective-row index.
    pub fn objective_index(&self) -> usize {
        self.objective_index
    }
    /// Rows of A.
    pub fn inequality_rows(&self) -> usize {
        self.a.nrows()
    }
    /// Running inequality-row index.
    pub fn inequality_index(&self) -> usize {
        self.inequality_index
    }
    /// Rows of E.
    pub fn equality_rows(&self) -> usize {
        self.e.nrows()
    }
    /// Running equality-row index.
    pub fn equality_index(&self) -> usize {
        self.equality_index
    }
    /// C (slack-cost rows are written by [`solve`](Self::solve) and [`to_problem`](Self::to_problem)).
    pub fn objective_matrix(&self) -> MatRef<'_, f64> {
        self.c.as_ref()
    }
    /// d.
    pub fn objective_vector(&self) -> ColRef<'_, f64> {
        self.d.as_ref()
    }
    /// A.
    pub fn inequality_matrix(&self) -> MatRef<'_, f64> {
        self.a.as_ref()
    }
    /// b.
    pub fn inequality_vector(&self) -> ColRef<'_, f64> {
        self.b.as_ref()
    }
    /// E.
    pub fn equality_matrix(&self) -> MatRef<'_, f64> {
        self.e.as_ref()
    }
    /// f.
    pub fn equality_vector(&self) -> ColRef<'_, f64> {
        self.f.as_ref()
    }
    /// The slack costs c_j.
    pub fn slack_costs(&self) -> ColRef<'_, f64> {
        self.slack_costs.as_ref()
    }
    /// The slack limits l_j.
    pub fn slack_limits(&self) -> ColRef<'_, f64> {
        self.slack_limits.as_ref()
    }

    /// Changes slack j's limit l_j after the filling pass (it takes effect on the next
    /// [`solve`](Self::solve)), e.g. to solve the same tableau again with a slack fixed at 0. No allocation.
    pub fn set_slack_limit(&mut self, j: usize, limit: f64) -> Result<(), Error> {
        if j >= self.allocated.slacks {
            return Err(Error::Protocol("slack index beyond the allocated tableau"));
        }
        self.slack_limits[j] = limit;
        Ok(())
    }
}

/// The views of rows `start .. start + len` of one matrix: its x columns, slack columns `n + si .. n + si + k`
/// and its right-hand side.
fn rows_of<'a>(
    m: &'a mut Mat<f64>,
    v: &'a mut Col<f64>,
    start: usize,
    len: usize,
    n: usize,
    si: usize,
    k: usize,
) -> Rows<'a> {
    let (x, s) = m.as_mut().subrows_mut(start, len).split_at_col_mut(n);
    Rows {
        x,
        slack: s.subcols_mut(si, k),
        rhs: v.as_mut().subrows_mut(start, len),
    }
}

/// Resizes without allocating when the size is unchanged (or fits the capacity), then zeroes.
fn resize_mat(m: &mut Mat<f64>, rows: usize, cols: usize) {
    if m.nrows() != rows || m.ncols() != cols {
        m.resize_with(rows, cols, |_, _| 0.0);
    }
    m.fill(0.0);
}

fn resize_col(v: &mut Col<f64>, len: usize, value: f64) {
    if v.nrows() != len {
        v.resize_with(len, |_| value);
    }
    v.fill(value);
}
