//! The Clarabel backend: the same problem as a conic program. (Being written.)

use crate::{Error, ProblemRef, Settings, Solution};

/// Clarabel's workspace.
#[derive(Debug, Default)]
pub struct ClarabelSolver {}

impl ClarabelSolver {
    /// An empty workspace.
    pub fn new() -> Self {
        ClarabelSolver {}
    }

    /// Solves a validated problem.
    pub fn solve(
        &mut self,
        _p: ProblemRef<'_>,
        _s: &Settings,
        _out: &mut Solution,
    ) -> Result<(), Error> {
        Err(Error::Clarabel(
            "the clarabel backend is not built yet".into(),
        ))
    }
}
