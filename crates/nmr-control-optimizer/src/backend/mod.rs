//! The seam between the tableau and a solver: every backend takes a validated [`ProblemRef`] and writes the
//! same [`Solution`]; the [`Solver`] in front of them checks the size, re-solves badly scaled problems on an
//! exactly equilibrated copy and checks every `Optimal` answer before it is returned.

pub mod active_set;
mod answer_check;
pub mod clarabel;
mod conditioning;

use crate::limits::{check_size, sum};
use crate::{BackendKind, Error, ProblemRef, Settings, Solution, Status};

use active_set::Vouched;
use answer_check::AnswerCheck;
use conditioning::Conditioned;

pub use active_set::ActiveSetSolver;
pub use clarabel::ClarabelSolver;

/// The check of an `Optimal` answer allows this many times the feasibility tolerance: the native solver
/// accepts, at an ill-conditioned vertex, a violation below its certificate's own rounding, and Clarabel's
/// polish accepts ten times the tolerance; the check is there to catch the answers that are wrong by the
/// row's own scale (an overflowed norm, a lost row), not to re-judge those.
const CHECK_MARGIN: f64 = 1e3;

/// A solver with its settings and the workspaces of its backends (reused from solve to solve; the active-set
/// backend keeps the previous active set for the warm start). `Send`, so optimizers run in parallel threads.
///
/// This is the reusable path: keep one `Solver` (or one [`ControlOptimizer`](crate::ControlOptimizer), which
/// owns one) and call [`solve`](Self::solve) every cycle; after the first solve at a size it allocates
/// nothing and starts from the previous active set. [`Problem::solve`](crate::Problem::solve) builds a new
/// `Solver` each call (cold, allocating): for one-off solves.
///
/// Every solve goes through three guards around the backend:
///
/// 1. the size limits ([`MAX_VARIABLES`](crate::MAX_VARIABLES), [`MAX_ROWS`](crate::MAX_ROWS),
///    [`MAX_ENTRIES`](crate::MAX_ENTRIES)), before the backend allocates anything;
/// 2. an `Optimal` answer is checked: x and the objective finite, every row and bound held to
///    `CHECK_MARGIN` (1000) times [`Settings::feasibility_tolerance`] (relative to the row's 1-norm and right-hand side, plus the
///    rounding of evaluating the row);
/// 3. an answer that fails the check, a contradiction or an iteration limit on a problem with rows whose
///    scale is outside about [1e-60, 1e60] (or with subnormal entries) is solved again on an exactly
///    equilibrated copy (rows, and C with d, multiplied by powers of two; the same solution set). If the
///    answer still fails the check, the status is [`Status::NumericalFailure`] and x is zero.
///
/// A problem whose rows are all in range and whose answer passes is solved once, as before, bit for bit.
#[derive(Debug)]
pub struct Solver {
    settings: Settings,
    active_set: ActiveSetSolver,
    clarabel: ClarabelSolver,
    check: AnswerCheck,
    conditioned: Conditioned,
}

impl Solver {
    /// A solver with the given settings (rejected when out of range).
    pub fn new(settings: Settings) -> Result<Self, Error> {
        settings.validate()?;
        Ok(Solver {
            settings,
            active_set: ActiveSetSolver::new(),
            clarabel: ClarabelSolver::new(),
            check: AnswerCheck::default(),
            conditioned: Conditioned::default(),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Replaces the settings (rejected when out of range).
    pub fn set_settings(&mut self, settings: Settings) -> Result<(), Error> {
        settings.validate()?;
        self.settings = settings;
        Ok(())
    }

    /// Forgets the warm start: the next solve starts cold.
    pub fn forget_warm_start(&mut self) {
        self.active_set.forget_warm_start();
    }

    /// Validates the problem, then solves it with the configured backend (the active-set backend validates as
    /// it goes, see [`ActiveSetSolver::solve`]), behind the guards of the type's documentation.
    pub fn solve(&mut self, problem: ProblemRef<'_>, solution: &mut Solution) -> Result<(), Error> {
        check_size(
            problem.num_columns(),
            sum(&[problem.c.nrows(), problem.a.nrows(), problem.e.nrows()]),
        )?;
        let backend = self.solve_with_backend(problem, solution)?;
        self.check.reserve(&problem);
        let tol = CHECK_MARGIN * self.settings.feasibility_tolerance;
        // The native solver's end has already evaluated every row at its x, in the rows' own scale: what it
        // shows held is not evaluated again. Otherwise (and for Clarabel) the full check runs.
        let trusted = solution.status == Status::Optimal && {
            let vouched = if backend == BackendKind::ActiveSet {
                self.active_set.verified(solution.x.as_ref())
            } else {
                Vouched::Nothing
            };
            self.check
                .holds_vouched(&problem, solution, tol, true, vouched)
        };
        if trusted {
            return Ok(());
        }
        let failed = solution.status == Status::Optimal;
        if conditioning::needed(&problem) {
            let mut copy = std::mem::take(&mut self.conditioned);
            copy.build(&problem);
            let outcome = self.solve_with_backend(copy.view(&problem), solution);
            copy.unscale(solution);
            self.conditioned = copy;
            outcome?;
            // The copy's objective can under- or overflow where the original's does not (C scaled by
            // 2^-1000 squares to 2^-2000): it is evaluated on the original data.
            solution.objective = problem.objective(solution.x.as_ref());
            let passes = solution.status != Status::Optimal
                || self.check.holds(&problem, solution, tol, false);
            if passes {
                return Ok(());
            }
        } else if !failed {
            return Ok(());
        }
        self.numerical_failure(&problem, solution);
        Ok(())
    }

    /// Runs the configured backend on the problem as given; returns the backend that ran.
    fn solve_with_backend(
        &mut self,
        problem: ProblemRef<'_>,
        solution: &mut Solution,
    ) -> Result<BackendKind, Error> {
        let backend = match self.settings.backend {
            BackendKind::Auto if problem.num_columns() > self.settings.auto_clarabel_above => {
                BackendKind::Clarabel
            }
            BackendKind::Auto => BackendKind::ActiveSet,
            other => other,
        };
        match backend {
            BackendKind::Clarabel => {
                problem.validate()?;
                self.clarabel.solve(problem, &self.settings, solution)?;
                Ok(BackendKind::Clarabel)
            }
            _ => {
                self.active_set.solve(problem, &self.settings, solution)?;
                Ok(BackendKind::ActiveSet)
            }
        }
    }

    /// Reports an answer that failed the check: x zero, no multipliers, the objective at zero, and no warm
    /// start from it.
    fn numerical_failure(&mut self, problem: &ProblemRef<'_>, solution: &mut Solution) {
        let iterations = solution.iterations;
        solution.reset(problem.num_columns(), problem.a.nrows(), problem.e.nrows());
        solution.status = Status::NumericalFailure;
        solution.iterations = iterations;
        solution.objective = (0..problem.d.nrows())
            .map(|i| problem.d[i] * problem.d[i])
            .sum();
        self.active_set.forget_warm_start();
    }
}
