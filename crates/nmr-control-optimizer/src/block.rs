//! The disjoint views of the tableau that one fixture fills.

use faer::{ColMut, MatMut};

/// The sizes one fixture reserves: its objective, inequality and equality rows and its slack count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct BlockSize {
    /// Objective rows (rows of C x ~ d), not counting the slack-cost rows the tableau adds.
    pub objective_rows: usize,
    /// Inequality rows (A z >= b).
    pub inequality_rows: usize,
    /// Equality rows (E z = f).
    pub equality_rows: usize,
    /// Slack variables owned by the fixture.
    pub slacks: usize,
}

impl BlockSize {
    /// A size with the given row counts and no slacks.
    pub const fn new(objective_rows: usize, inequality_rows: usize, equality_rows: usize) -> Self {
        BlockSize {
            objective_rows,
            inequality_rows,
            equality_rows,
            slacks: 0,
        }
    }

    /// The same size with `slacks` slack variables.
    pub const fn with_slacks(mut self, slacks: usize) -> Self {
        self.slacks = slacks;
        self
    }

    /// Objective rows only.
    pub const fn objective(rows: usize) -> Self {
        BlockSize::new(rows, 0, 0)
    }

    /// Inequality rows only.
    pub const fn inequality(rows: usize) -> Self {
        BlockSize::new(0, rows, 0)
    }

    /// Equality rows only.
    pub const fn equality(rows: usize) -> Self {
        BlockSize::new(0, 0, rows)
    }

    /// Component-wise sum, saturating at `usize::MAX` (which the tableau then refuses as too large).
    pub const fn plus(self, o: BlockSize) -> Self {
        BlockSize {
            objective_rows: self.objective_rows.saturating_add(o.objective_rows),
            inequality_rows: self.inequality_rows.saturating_add(o.inequality_rows),
            equality_rows: self.equality_rows.saturating_add(o.equality_rows),
            slacks: self.slacks.saturating_add(o.slacks),
        }
    }
}

/// A window of rows of one matrix of the tableau: the x columns, the fixture's own slack columns and the
/// right-hand side. Every entry is zero when the block is handed out.
#[derive(Debug)]
pub struct Rows<'a> {
    /// The rows' coefficients on x (rows x num_vars).
    pub x: MatMut<'a, f64>,
    /// The rows' coefficients on the fixture's slacks (rows x slacks).
    pub slack: MatMut<'a, f64>,
    /// The right-hand side (d, b or f).
    pub rhs: ColMut<'a, f64>,
}

impl Rows<'_> {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rhs.nrows()
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.rhs.nrows() == 0
    }

    /// Lets slack `slack` relax row `row`: for an inequality, a x + s >= b; for an equality, a x + s = f.
    pub fn soften(&mut self, row: usize, slack: usize) {
        self.slack[(row, slack)] = 1.0;
    }
}

/// One fixture's views of the tableau, handed out by
/// [`ControlOptimizer::block`](crate::ControlOptimizer::block). The views are disjoint, so a fixture may fill
/// them in any order.
#[derive(Debug)]
pub struct Block<'a> {
    /// Objective rows: minimise ||objective.x x + objective.slack s - objective.rhs||^2.
    pub objective: Rows<'a>,
    /// Inequality rows: inequality.x x + inequality.slack s >= inequality.rhs.
    pub inequality: Rows<'a>,
    /// Equality rows: equality.x x + equality.slack s = equality.rhs.
    pub equality: Rows<'a>,
    /// Slack costs c_j: the objective gains (c_j s_j)^2. Zero when handed out.
    pub slack_costs: ColMut<'a, f64>,
    /// Slack limits l_j: 0 <= s_j <= l_j (may be +inf). Zero when handed out, so a slack the fixture does
    /// not set up cannot relax anything.
    pub slack_limits: ColMut<'a, f64>,
}

impl Block<'_> {
    /// The fixture's number of slacks.
    pub fn slacks(&self) -> usize {
        self.slack_costs.nrows()
    }

    /// Sets slack j's cost and limit in one call.
    pub fn set_slack(&mut self, j: usize, cost: f64, limit: f64) {
        self.slack_costs[j] = cost;
        self.slack_limits[j] = limit;
    }
}
