//! Which fixtures to name when the solver could not finish a cycle (its iteration limit, a numerical
//! failure): the ones whose rows' scale stands out from the other fixtures'.
//!
//! A contradiction has a certificate that names its rows; an iteration limit or a numerical failure has
//! none. What drives the native solver there is the data's scale: a row whose entries are 10^15 times the
//! others' (an admittance gain of 9e15 (m/s)/N) loses the others' digits in every sum, and the active set
//! never settles. So the controller measures each fixture's rows after the solve, by the largest magnitude
//! among its coefficients and right-hand sides (objective, inequality and equality rows), and names:
//! - every fixture whose scale is [`SCALE_SPREAD`] or more times the median scale of the cycle's fixtures,
//!   or that many times smaller;
//! - when none is that far out, the one fixture farthest from the median (by the ratio of scales), so
//!   that a failed cycle always names a fixture when any fixture wrote a non-zero entry.
//!
//! Set-up reserves the room (one entry per fixture): naming allocates nothing.

use std::sync::Arc;

use faer::{ColRef, MatRef};
use nmr_control_optimizer::ControlOptimizer;

use super::{Entry, Report};

/// How many times the median scale (or how many times smaller) a fixture's rows must be to be named
/// among the cause of an iteration limit or a numerical failure: six orders of magnitude, far more than
/// the ratio of a joint limit's rows (about 1) to an objective weight (0.001) in a usual tableau, far less
/// than the span that defeats double precision (about 16 orders).
pub const SCALE_SPREAD: f64 = 1e6;

/// A fixture named for a cycle the solver could not finish, for the scale of its rows.
#[derive(Debug, Clone, PartialEq)]
pub struct BadlyScaled {
    /// The fixture's name.
    pub fixture: Arc<str>,
    /// The fixture's position among the controller's fixtures (insertion order) in that cycle.
    pub position: usize,
    /// The largest magnitude among the fixture's coefficients and right-hand sides.
    pub scale: f64,
    /// The median of that scale over the cycle's fixtures (those with a non-zero entry).
    pub median: f64,
}

/// The largest magnitude in rows `rows` of m (every column) and of v.
fn rows_scale(m: MatRef<'_, f64>, v: ColRef<'_, f64>, rows: std::ops::Range<usize>) -> f64 {
    let mut s: f64 = 0.0;
    for i in rows.start..rows.end.min(m.nrows()).min(v.nrows()) {
        s = s.max(v[i].abs());
        for j in 0..m.ncols() {
            s = s.max(m[(i, j)].abs());
        }
    }
    s
}

/// The scale of fixture e's rows in the tableau (0 when it wrote none or only zeros).
fn fixture_scale(optimizer: &ControlOptimizer, e: &Entry) -> f64 {
    let p = e.slot.placement();
    let c = rows_scale(
        optimizer.objective_matrix(),
        optimizer.objective_vector(),
        p.objective,
    );
    let a = rows_scale(
        optimizer.inequality_matrix(),
        optimizer.inequality_vector(),
        p.inequality,
    );
    let eq = rows_scale(
        optimizer.equality_matrix(),
        optimizer.equality_vector(),
        p.equality,
    );
    c.max(a).max(eq)
}

/// Fills the report's badly scaled fixtures for a cycle the solver could not finish (see the module's
/// docs). No allocation when the room was reserved (one entry per fixture).
pub(super) fn name_badly_scaled(
    optimizer: &ControlOptimizer,
    fixtures: &[Entry],
    report: &mut Report,
) {
    let scale_of = |e: &Entry| {
        if e.slot.in_cycle {
            let s = fixture_scale(optimizer, e);
            (s.is_finite() && s > 0.0).then_some(s)
        } else {
            None
        }
    };
    // The median of the positive scales, without sorting into a buffer: the lower median, the scale s
    // with at most half of the others below it and at least half at or below it.
    let count = fixtures.iter().filter_map(scale_of).count();
    if count == 0 {
        return;
    }
    let median = fixtures
        .iter()
        .filter_map(scale_of)
        .find(|&s| {
            let below = fixtures
                .iter()
                .filter_map(scale_of)
                .filter(|&t| t < s)
                .count();
            let at_or_below = fixtures
                .iter()
                .filter_map(scale_of)
                .filter(|&t| t <= s)
                .count();
            let m = (count - 1) / 2;
            below <= m && at_or_below > m
        })
        .unwrap_or(1.0);
    let spread = |s: f64| (s / median).max(median / s);
    let mut farthest: Option<(usize, f64, f64)> = None;
    for (position, e) in fixtures.iter().enumerate() {
        let Some(scale) = scale_of(e) else { continue };
        let ratio = spread(scale);
        if ratio >= SCALE_SPREAD {
            report.badly_scaled.push(BadlyScaled {
                fixture: Arc::clone(&e.name),
                position,
                scale,
                median,
            });
        }
        if farthest.is_none_or(|(_, r, _)| ratio > r) {
            farthest = Some((position, ratio, scale));
        }
    }
    if report.badly_scaled.is_empty()
        && let Some((position, _, scale)) = farthest
    {
        report.badly_scaled.push(BadlyScaled {
            fixture: Arc::clone(&fixtures[position].name),
            position,
            scale,
            median,
        });
    }
}
