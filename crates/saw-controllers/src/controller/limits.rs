//! [`SizeLimits`]: how large one cycle's tableau may grow before the controller refuses it.

use nmr_control_optimizer::BlockSize;

use crate::Error;

/// The largest tableau a cycle may ask for, summed over its active fixtures. The controller adds the
/// fixtures' sizes in checked arithmetic before anything is allocated, and a fixture whose block takes the
/// sum beyond a limit fails the cycle safely, named, with [`Error::BlockTooLarge`]: a fixture that asks for a
/// billion rows (a cylinder with 10^9 sides) or for `usize::MAX` costs nothing.
///
/// The tableau is dense: its storage is about `rows x (num_vars + slacks)` numbers (8 bytes each), with
/// `rows` the objective, inequality and equality rows plus one slack-cost row per slack. The defaults
/// (10 000 rows, 1 000 slacks) bound it at 80 MB for a 7-joint arm, far more than a real-time cycle can
/// solve, so that only a broken fixture or a broken input hits them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SizeLimits {
    /// Most rows in one cycle: objective + inequality + equality rows + slacks, over all active fixtures.
    pub rows: usize,
    /// Most slacks in one cycle (each is a column of the tableau as well as a row).
    pub slacks: usize,
}

impl SizeLimits {
    /// The defaults: 10 000 rows, 1 000 slacks.
    pub const DEFAULT: SizeLimits = SizeLimits {
        rows: 10_000,
        slacks: 1_000,
    };
}

impl Default for SizeLimits {
    fn default() -> Self {
        SizeLimits::DEFAULT
    }
}

/// The running sum of a cycle's block sizes, checked against the limits as each fixture's block is added.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct SizeSum {
    pub(super) total: BlockSize,
    rows: usize,
}

impl SizeSum {
    /// Adds one fixture's block, or the error naming what it asked for beyond the limits (the sum is then
    /// unchanged). Never overflows: every sum is checked against a limit first.
    pub(super) fn add(&mut self, size: BlockSize, limits: SizeLimits) -> Result<(), Error> {
        let too_large = |part, requested, before, limit| Error::BlockTooLarge {
            part,
            requested,
            before,
            limit,
        };
        let rows = size
            .objective_rows
            .checked_add(size.inequality_rows)
            .and_then(|r| r.checked_add(size.equality_rows))
            .and_then(|r| r.checked_add(size.slacks));
        let rows = match rows {
            Some(r) if r <= limits.rows.saturating_sub(self.rows) => r,
            _ => {
                let requested = rows.unwrap_or(usize::MAX);
                return Err(too_large("rows", requested, self.rows, limits.rows));
            }
        };
        if size.slacks > limits.slacks.saturating_sub(self.total.slacks) {
            return Err(too_large(
                "slacks",
                size.slacks,
                self.total.slacks,
                limits.slacks,
            ));
        }
        // Each part is at most `rows`, and the sum of rows stays within a limit that fits in a usize.
        self.rows += rows;
        self.total.objective_rows += size.objective_rows;
        self.total.inequality_rows += size.inequality_rows;
        self.total.equality_rows += size.equality_rows;
        self.total.slacks += size.slacks;
        Ok(())
    }
}
