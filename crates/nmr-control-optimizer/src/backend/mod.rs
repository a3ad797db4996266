//! The seam between the tableau and a solver: every backend takes a validated [`ProblemRef`] and writes the
//! same [`Solution`].

pub mod active_set;
pub mod clarabel;

use crate::{BackendKind, Error, ProblemRef, Settings, Solution};

pub use active_set::ActiveSetSolver;
pub use clarabel::ClarabelSolver;

/// A solver with its settings and the workspaces of its backends (reused from solve to solve; the active-set
/// backend keeps the previous active set for the warm start). `Send`, so optimizers run in parallel threads.
#[derive(Debug)]
pub struct Solver {
    settings: Settings,
    active_set: ActiveSetSolver,
    clarabel: ClarabelSolver,
}

impl Solver {
    /// A solver with the given settings (rejected when out of range).
    pub fn new(settings: Settings) -> Result<Self, Error> {
        settings.validate()?;
        Ok(Solver {
            settings,
            active_set: ActiveSetSolver::new(),
            clarabel: ClarabelSolver::new(),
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
    /// it goes, see [`ActiveSetSolver::solve`]).
    pub fn solve(&mut self, problem: ProblemRef<'_>, solution: &mut Solution) -> Result<(), Error> {
        let backend = match self.settings.backend {
            BackendKind::Auto if problem.num_vars() > self.settings.auto_clarabel_above => {
                BackendKind::Clarabel
            }
            BackendKind::Auto => BackendKind::ActiveSet,
            other => other,
        };
        match backend {
            BackendKind::Clarabel => {
                problem.validate()?;
                self.clarabel.solve(problem, &self.settings, solution)
            }
            _ => self.active_set.solve(problem, &self.settings, solution),
        }
    }
}
