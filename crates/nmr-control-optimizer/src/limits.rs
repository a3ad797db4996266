//! The documented size limits, checked before anything is allocated.
//!
//! The native solver is dense: it keeps a few n x n factors and a copy of every row, so memory grows as
//! n^2 + rows n. A problem beyond these limits (a file that claims 50 000 variables in one line, a fixture
//! that asks for `usize::MAX` rows) is rejected with [`Error::TooLarge`] instead of asking the allocator for
//! gigabytes and aborting.

use crate::Error;

/// The most variables (columns of C, slacks included) of a problem or tableau: a 4096 x 4096 factor is
/// 128 MiB.
pub const MAX_VARIABLES: usize = 4096;

/// The most rows of a problem or tableau, objective, inequality and equality rows together (slack-cost rows
/// included).
pub const MAX_ROWS: usize = 1 << 20;

/// The most matrix entries, rows times variables over C, A and E together (2^25 entries: 256 MiB per copy).
pub const MAX_ENTRIES: usize = 1 << 25;

/// Checks a problem of `vars` variables and `rows` rows in all against the limits.
pub(crate) fn check_size(vars: usize, rows: usize) -> Result<(), Error> {
    let too_large = |what, requested, limit| {
        if requested > limit {
            Err(Error::TooLarge {
                what,
                requested,
                limit,
            })
        } else {
            Ok(())
        }
    };
    too_large("variables", vars, MAX_VARIABLES)?;
    too_large("rows", rows, MAX_ROWS)?;
    too_large("matrix entries", rows.saturating_mul(vars), MAX_ENTRIES)
}

/// Sums of sizes that saturate at `usize::MAX` instead of wrapping (a saturated sum is always beyond the
/// limits, so it is rejected by [`check_size`]).
pub(crate) fn sum(parts: &[usize]) -> usize {
    parts.iter().fold(0usize, |a, &b| a.saturating_add(b))
}
