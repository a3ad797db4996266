//! The native solver: an exact, dense, warm-startable active-set method on the least-squares form.
//! (Being written; see the crate docs for the contract.)

use crate::{Error, ProblemRef, Settings, Solution};

/// The active-set solver's workspace and warm start.
#[derive(Debug, Default)]
pub struct ActiveSetSolver {}

impl ActiveSetSolver {
    /// An empty workspace (sized on the first solve).
    pub fn new() -> Self {
        ActiveSetSolver {}
    }

    /// Forgets the warm start.
    pub fn forget_warm_start(&mut self) {}

    /// Solves a validated problem.
    pub fn solve(
        &mut self,
        _p: ProblemRef<'_>,
        _s: &Settings,
        _out: &mut Solution,
    ) -> Result<(), Error> {
        Err(Error::Protocol("the active-set backend is not built yet"))
    }
}
