//! The mathematical outcome of a solve.

/// What the solver found. Upstream's codes (NMR_OK, NMR_EQ_CONTRADICTION, NMR_INEQ_CONTRADICTION,
/// NMR_BOTH_CONTRADICTION) keep their meaning; upstream's NMR_MALFORMED is an [`Error`](crate::Error) here and
/// NMR_EMPTY does not exist (a problem with no objective rows is solved for its minimum-norm feasible point).
///
/// A status of [`Status::Optimal`] is a promise checked before it is returned: x and the objective are
/// finite and every row and bound holds to [`Settings::feasibility_tolerance`](crate::Settings) (see
/// [`Solver`](crate::Solver)). An answer that fails the check is re-solved on the equilibrated problem and,
/// failing again, reported as [`Status::NumericalFailure`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Status {
    /// All constraints hold and x is optimal.
    Optimal,
    /// The equalities E z = f are contradictory. x is a least-squares compromise: it minimises ||E z - f|| first,
    /// then solves the rest of the problem on that set (as LSEI's MODE 1). Not a command to execute blindly.
    ContradictoryEqualities,
    /// The inequalities (with the bounds and the equalities) admit no point. x is not meaningful.
    ContradictoryInequalities,
    /// The equalities are contradictory and so are the inequalities.
    ContradictoryBoth,
    /// The iteration limit was reached before optimality was proven. x is the last iterate.
    IterationLimit,
    /// The answer could not be computed in double precision: the optimum or its objective is not a double
    /// (beyond about 1.8e308), or the data's scales defeat the solver even after equilibration, so the
    /// answer failed the final check (a row violated, x or the objective not finite). x is zero; not a
    /// command.
    NumericalFailure,
}

impl Status {
    /// True only for [`Status::Optimal`].
    pub fn is_optimal(self) -> bool {
        matches!(self, Status::Optimal)
    }

    /// True for any kind of contradiction.
    pub fn is_infeasible(self) -> bool {
        matches!(
            self,
            Status::ContradictoryEqualities
                | Status::ContradictoryInequalities
                | Status::ContradictoryBoth
        )
    }

    /// Upstream's status string ("OK", "EQ_CONTRADICTION", ...), plus "ITERATION_LIMIT" and "NUMERICAL_FAILURE".
    pub fn cisst_name(self) -> &'static str {
        match self {
            Status::Optimal => "OK",
            Status::ContradictoryEqualities => "EQ_CONTRADICTION",
            Status::ContradictoryInequalities => "INEQ_CONTRADICTION",
            Status::ContradictoryBoth => "BOTH_CONTRADICTION",
            Status::IterationLimit => "ITERATION_LIMIT",
            Status::NumericalFailure => "NUMERICAL_FAILURE",
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Status::Optimal => "optimal",
            Status::ContradictoryEqualities => "contradictory equalities",
            Status::ContradictoryInequalities => "contradictory inequalities",
            Status::ContradictoryBoth => "contradictory equalities and inequalities",
            Status::IterationLimit => "iteration limit",
            Status::NumericalFailure => "numerical failure",
        })
    }
}
