//! [`Report`]: which fixtures' rows conflict, mapped back from the optimizer's certificate, and which
//! fixtures' recoveries are blocked.

use std::ops::Range;
use std::sync::Arc;

use super::BadlyScaled;

/// One constraint of a fixture's block, numbered within the block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum LocalConstraint {
    /// Inequality row i of the fixture's block.
    Inequality(usize),
    /// Equality row i of the fixture's block.
    Equality(usize),
    /// The bound s_j >= 0 of the fixture's slack j.
    SlackLower(usize),
    /// The bound s_j <= l_j of the fixture's slack j.
    SlackUpper(usize),
}

/// One constraint of a certificate of contradiction, and the fixture that wrote it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Conflict {
    /// The fixture's name.
    pub fixture: Arc<str>,
    /// The fixture's position among the controller's fixtures (insertion order) in that cycle.
    pub position: usize,
    /// The constraint, within the fixture's block.
    pub constraint: LocalConstraint,
}

/// A fixture whose recovery is blocked: after an optimal solve its recovery slack σ (see
/// [`Fixture::recovery_slack`](crate::Fixture::recovery_slack)) stayed at its limit, i.e. some row of the
/// fixture is inside its margin band (or past its limit), it wants out, and the other hard rows grant none
/// of the push-out. The robot is held (never deeper) but does not recover: the cycle's status is OK all the
/// same, and this is how the report says why it does not move.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockedRecovery {
    /// The fixture's name.
    pub fixture: Arc<str>,
    /// The fixture's position among the controller's fixtures (insertion order) in that cycle.
    pub position: usize,
    /// The recovery slack, numbered among all the cycle's slacks (as in [`Placement::slacks`]).
    pub slack: usize,
    /// Its value σ at the solution.
    pub value: f64,
    /// Its limit (1 for the kit's recovery slack).
    pub limit: f64,
}

/// Where a fixture's rows and slacks sat in a cycle's tableau (rows of C, A and E; slack indices among all
/// slacks: the slack columns are num_vars + slacks, num_vars counting x only).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Placement {
    /// The fixture's objective rows in C (the rows it writes; the slack-cost rows the tableau adds after all
    /// fixtures' rows are never part of any placement).
    pub objective: Range<usize>,
    /// Rows of A.
    pub inequality: Range<usize>,
    /// Rows of E.
    pub equality: Range<usize>,
    /// The fixture's slacks.
    pub slacks: Range<usize>,
}

/// What the optimizer's verdict says about the fixtures: the constraints of a certificate of contradiction,
/// each with its fixture, and the fixtures whose recovery is blocked.
///
/// - On a contradiction (the cycle's [`CycleStatus::SolverFailed`](super::CycleStatus::SolverFailed)),
///   [`conflicts`](Self::conflicts) holds the certificate's constraints in its order.
/// - After an optimal solve, [`blocked_recoveries`](Self::blocked_recoveries) lists every fixture whose
///   recovery slack stayed at its limit (within [`BLOCKED_RECOVERY_TOLERANCE`]). When two or more are
///   blocked, the controller solves the same tableau once more with their recovery slacks fixed at 0 (their
///   push-outs made hard); if that is contradictory, [`conflicts`](Self::conflicts) holds its certificate: the
///   fixtures that hold each other (two planes the tool sits between, inside both margin bands) are named as
///   a conflict although the cycle's status is OK and its command stands.
///
/// - When the solver could not finish (its iteration limit, a numerical failure), there is no certificate:
///   [`badly_scaled`](Self::badly_scaled) names the fixtures whose rows' scale stands out from the others'
///   (see [`SCALE_SPREAD`](super::SCALE_SPREAD)), at least one when any fixture wrote a non-zero entry.
///
/// Empty when none of this happened. Filled without allocating (capacity is reserved when the tableau's
/// size or the number of fixtures grows; names are shared, not copied).
#[derive(Debug, Default)]
pub struct Report {
    pub(super) conflicts: Vec<Conflict>,
    pub(super) blocked: Vec<BlockedRecovery>,
    pub(super) badly_scaled: Vec<BadlyScaled>,
}

/// How close to its limit l a recovery slack σ must be to count as blocked: σ >= l (1 - tolerance). The
/// push-out granted is then at most this fraction of the one wanted.
pub const BLOCKED_RECOVERY_TOLERANCE: f64 = 1e-6;

impl Report {
    pub(super) fn clear(&mut self) {
        self.conflicts.clear();
        self.blocked.clear();
        self.badly_scaled.clear();
    }

    /// Every conflicting constraint with its fixture (a contradiction's certificate, or that of the blocked
    /// recoveries' push-outs made hard; see the type's docs).
    pub fn conflicts(&self) -> &[Conflict] {
        &self.conflicts
    }

    /// The fixtures whose recovery slack stayed at its limit after an optimal solve, in insertion order.
    pub fn blocked_recoveries(&self) -> &[BlockedRecovery] {
        &self.blocked
    }

    /// True when the fixture named `name` has a blocked recovery.
    pub fn is_blocked(&self, name: &str) -> bool {
        self.blocked.iter().any(|b| &*b.fixture == name)
    }

    /// The fixtures named for a cycle the solver could not finish (iteration limit, numerical failure),
    /// for the scale of their rows, in insertion order.
    pub fn badly_scaled(&self) -> &[BadlyScaled] {
        &self.badly_scaled
    }

    /// True when neither a conflict, a blocked recovery nor a badly scaled fixture is reported.
    pub fn is_empty(&self) -> bool {
        self.conflicts.is_empty() && self.blocked.is_empty() && self.badly_scaled.is_empty()
    }

    /// The names of the fixtures held responsible, each once: the conflicting fixtures in order of first
    /// appearance, then the badly scaled ones.
    pub fn fixtures(&self) -> impl Iterator<Item = &str> + '_ {
        let conflicting = self
            .conflicts
            .iter()
            .enumerate()
            .filter(|(i, c)| {
                !self.conflicts[..*i]
                    .iter()
                    .any(|p| p.position == c.position)
            })
            .map(|(_, c)| &*c.fixture);
        let scaled = self
            .badly_scaled
            .iter()
            .filter(|b| !self.conflicts.iter().any(|c| c.position == b.position))
            .map(|b| &*b.fixture);
        conflicting.chain(scaled)
    }

    /// True when the fixture named `name` is among the conflicting or badly scaled ones.
    pub fn names(&self, name: &str) -> bool {
        self.conflicts.iter().any(|c| &*c.fixture == name)
            || self.badly_scaled.iter().any(|b| &*b.fixture == name)
    }
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.is_empty() {
            return f.write_str("no conflict reported");
        }
        if !self.conflicts.is_empty() {
            f.write_str("conflicting fixtures: ")?;
            for (i, name) in self.fixtures().enumerate() {
                if i > 0 {
                    f.write_str(", ")?;
                }
                write!(f, "{name}")?;
            }
        }
        if !self.badly_scaled.is_empty() {
            if !self.conflicts.is_empty() {
                f.write_str("; ")?;
            }
            f.write_str("badly scaled fixtures: ")?;
            for (i, b) in self.badly_scaled.iter().enumerate() {
                if i > 0 {
                    f.write_str(", ")?;
                }
                write!(
                    f,
                    "{} (rows up to {:e}, median {:e})",
                    b.fixture, b.scale, b.median
                )?;
            }
        }
        if !self.blocked.is_empty() {
            if !self.conflicts.is_empty() || !self.badly_scaled.is_empty() {
                f.write_str("; ")?;
            }
            f.write_str("blocked recoveries: ")?;
            for (i, b) in self.blocked.iter().enumerate() {
                if i > 0 {
                    f.write_str(", ")?;
                }
                write!(f, "{}", b.fixture)?;
            }
        }
        Ok(())
    }
}
