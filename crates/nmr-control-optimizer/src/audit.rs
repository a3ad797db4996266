//! An independent audit of a solution, for tests and fuzzing: the promises every answer keeps, checked
//! from the problem's data alone (2-norms computed without overflow, none of the solver's code).
//!
//! - x is always finite (whatever the status);
//! - an [`Status::Optimal`] answer has a finite objective equal to ||C x - d||^2 (to rounding) and every row
//!   holds: its violation is at most 1e-7 (||a_i||_2 + |b_i|) + 1e-9 ||a_i||_2 ||x||_inf (the first term is
//!   the solver's own test with room for its 1-norm and rounding; the second the rounding of a_i x at the
//!   size of x), every bound to 1e-7 (1 + |bound|).
//!
//! The fuzz targets and the fuzz regression test call [`audit`] on every problem they solve.

use faer::{ColRef, MatRef};

use crate::{ProblemRef, Solution, Status};

/// A broken promise, with what was found.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum AuditFailure {
    /// x has the wrong length.
    Length {
        /// Entries of x.
        found: usize,
        /// Columns of the problem.
        expected: usize,
    },
    /// An entry of x is NaN or infinite.
    NonFiniteX {
        /// The entry.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// `Optimal` with an objective that is not finite or not ||C x - d||^2.
    Objective {
        /// The solution's objective.
        reported: f64,
        /// ||C x - d||^2 recomputed.
        recomputed: f64,
    },
    /// `Optimal` with a row or bound violated.
    Violated {
        /// "inequality", "equality", "lower" or "upper".
        kind: &'static str,
        /// Its index.
        index: usize,
        /// The violation.
        violation: f64,
        /// What was allowed.
        allowed: f64,
    },
}

impl std::fmt::Display for AuditFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{self:?}")
    }
}

/// The 2-norm of row i of m, scaled by its largest entry so that it neither overflows nor underflows.
fn row_norm(m: MatRef<'_, f64>, i: usize) -> f64 {
    let big = (0..m.ncols()).fold(0.0f64, |a, j| a.max(m[(i, j)].abs()));
    if big == 0.0 || !big.is_finite() {
        return big;
    }
    let s: f64 = (0..m.ncols()).map(|j| (m[(i, j)] / big).powi(2)).sum();
    big * s.sqrt()
}

/// Row i of m times z.
fn row_dot(m: MatRef<'_, f64>, i: usize, z: ColRef<'_, f64>) -> f64 {
    (0..m.ncols()).map(|j| m[(i, j)] * z[j]).sum()
}

/// Checks the promises above for `solution` of `problem`.
pub fn audit(problem: ProblemRef<'_>, solution: &Solution) -> Result<(), AuditFailure> {
    let z = solution.x.as_ref();
    let n = problem.c.ncols();
    if z.nrows() != n {
        return Err(AuditFailure::Length {
            found: z.nrows(),
            expected: n,
        });
    }
    if let Some(index) = (0..n).find(|&j| !z[j].is_finite()) {
        return Err(AuditFailure::NonFiniteX {
            index,
            value: z[index],
        });
    }
    if solution.status != Status::Optimal {
        return Ok(());
    }
    let recomputed = problem.objective(z);
    let close = (solution.objective - recomputed).abs()
        <= 1e-9 * recomputed.abs().max(1e-300) + 1e-12 * objective_scale(problem, z);
    if !solution.objective.is_finite() || !close {
        return Err(AuditFailure::Objective {
            reported: solution.objective,
            recomputed,
        });
    }
    let zmax = (0..n).fold(0.0f64, |a, j| a.max(z[j].abs()));
    let rows = |m: MatRef<'_, f64>, rhs: ColRef<'_, f64>, kind, eq: bool| {
        for i in 0..m.nrows() {
            let r = row_dot(m, i, z) - rhs[i];
            let violation = if eq { r.abs() } else { -r };
            let na = row_norm(m, i);
            let allowed = 1e-7 * (na + rhs[i].abs()) + 1e-9 * na * zmax;
            if !(violation <= allowed) {
                return Err(AuditFailure::Violated {
                    kind,
                    index: i,
                    violation,
                    allowed,
                });
            }
        }
        Ok(())
    };
    rows(problem.a, problem.b, "inequality", false)?;
    rows(problem.e, problem.f, "equality", true)?;
    for j in 0..n {
        let (lo, hi) = (problem.lower[j], problem.upper[j]);
        if lo - z[j] > 1e-7 * (1.0 + lo.abs()) {
            return Err(AuditFailure::Violated {
                kind: "lower",
                index: j,
                violation: lo - z[j],
                allowed: 1e-7 * (1.0 + lo.abs()),
            });
        }
        if z[j] - hi > 1e-7 * (1.0 + hi.abs()) {
            return Err(AuditFailure::Violated {
                kind: "upper",
                index: j,
                violation: z[j] - hi,
                allowed: 1e-7 * (1.0 + hi.abs()),
            });
        }
    }
    Ok(())
}

/// sum_i (sum_j |c_ij z_j| + |d_i|)^2: the size of the objective's terms, whose rounding the objective's
/// recomputation in another order may differ by.
fn objective_scale(p: ProblemRef<'_>, z: ColRef<'_, f64>) -> f64 {
    (0..p.c.nrows())
        .map(|i| {
            let t: f64 = (0..p.c.ncols()).map(|j| (p.c[(i, j)] * z[j]).abs()).sum();
            (t + p.d[i].abs()).powi(2)
        })
        .sum()
}
