//! [`Report`]: which fixtures' rows conflict, mapped back from the optimizer's certificate.

use std::ops::Range;
use std::sync::Arc;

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

/// The constraints of the optimizer's certificate of a contradiction, each with its fixture, in the
/// certificate's order. Empty when the cycle did not end in a contradiction. Filled without allocating
/// (capacity is reserved when the tableau's size changes; names are shared, not copied).
#[derive(Debug, Default)]
pub struct Report {
    pub(super) conflicts: Vec<Conflict>,
}

impl Report {
    /// Every conflicting constraint with its fixture.
    pub fn conflicts(&self) -> &[Conflict] {
        &self.conflicts
    }

    /// True when no constraint is reported.
    pub fn is_empty(&self) -> bool {
        self.conflicts.is_empty()
    }

    /// The names of the conflicting fixtures, each once, in order of first appearance.
    pub fn fixtures(&self) -> impl Iterator<Item = &str> + '_ {
        self.conflicts
            .iter()
            .enumerate()
            .filter(|(i, c)| {
                !self.conflicts[..*i]
                    .iter()
                    .any(|p| p.position == c.position)
            })
            .map(|(_, c)| &*c.fixture)
    }

    /// True when the fixture named `name` is among the conflicting ones.
    pub fn names(&self, name: &str) -> bool {
        self.conflicts.iter().any(|c| &*c.fixture == name)
    }
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.is_empty() {
            return f.write_str("no conflict reported");
        }
        f.write_str("conflicting fixtures: ")?;
        for (i, name) in self.fixtures().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{name}")?;
        }
        Ok(())
    }
}
