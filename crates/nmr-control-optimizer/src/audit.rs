//! An independent audit of a solution, for tests and fuzzing: the promises every answer keeps, checked
//! from the problem's data alone (each row scaled by its largest entry first, so that no norm or value
//! overflows; none of the solver's code).
//!
//! - x is always finite (whatever the status);
//! - an [`Status::Optimal`] answer has a finite objective and every row holds: its violation is at most 1e-7 (||a_i||_2 + |b_i|) + 1e-9 ||a_i||_2 ||x||_inf (the first term is
//!   the solver's own test with room for its 1-norm and rounding; the second the rounding of a_i x at the
//!   size of x), every bound to 1e-7 (1 + |bound|).
//!
//!
//! [`audit_objective`] checks, in addition, that the objective reported is ||C x - d||^2 to rounding.
//!
//! The fuzz targets (`fuzz/` at the workspace root, docs/fuzzing.md) and the fuzz regression test call
//! [`check_problem_text`] and [`check_problem_bytes`], which solve with both backends and [`audit`] every
//! answer.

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

/// Row i of m and its right-hand side, divided by the largest of |a_ij| and |rhs_i| (when that is a
/// positive, finite number) so that neither the row's 2-norm nor its value at z overflows or underflows:
/// (a_i z - rhs_i, ||a_i||_2, |rhs_i|), all divided by the returned scale. The violation and its tolerance
/// are both homogeneous of degree one in (a_i, rhs_i), so comparing them on the scaled row is the same
/// test, and one that is well defined for every finite row.
fn scaled_row(m: MatRef<'_, f64>, i: usize, rhs: f64, z: ColRef<'_, f64>) -> ScaledRow {
    let big = (0..m.ncols()).fold(rhs.abs(), |a, j| a.max(m[(i, j)].abs()));
    let scale = if big > 0.0 && big.is_finite() {
        big
    } else {
        1.0
    };
    let (mut value, mut norm2) = (0.0, 0.0);
    for j in 0..m.ncols() {
        let a = m[(i, j)] / scale;
        value += a * z[j];
        norm2 += a * a;
    }
    ScaledRow {
        residual: value - rhs / scale,
        norm: norm2.sqrt(),
        rhs: (rhs / scale).abs(),
        scale,
    }
}

/// A row of a constraint divided by `scale` ([`scaled_row`]).
struct ScaledRow {
    residual: f64,
    norm: f64,
    rhs: f64,
    scale: f64,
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
    if !solution.objective.is_finite() {
        return Err(AuditFailure::Objective {
            reported: solution.objective,
            recomputed: problem.objective(z),
        });
    }
    let zmax = (0..n).fold(0.0f64, |a, j| a.max(z[j].abs()));
    let rows = |m: MatRef<'_, f64>, rhs: ColRef<'_, f64>, kind, eq: bool| {
        for i in 0..m.nrows() {
            let row = scaled_row(m, i, rhs[i], z);
            let violation = if eq {
                row.residual.abs()
            } else {
                -row.residual
            };
            let allowed = 1e-7 * (row.norm + row.rhs) + 1e-9 * row.norm * zmax;
            if violation.is_nan() || allowed.is_nan() || violation > allowed {
                // Reported in the problem's own units.
                return Err(AuditFailure::Violated {
                    kind,
                    index: i,
                    violation: violation * row.scale,
                    allowed: allowed * row.scale,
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

/// Whether an `Optimal` solution's objective is ||C x - d||^2 to rounding.
pub fn audit_objective(problem: ProblemRef<'_>, solution: &Solution) -> Result<(), AuditFailure> {
    if solution.status != Status::Optimal || solution.x.nrows() != problem.c.ncols() {
        return Ok(());
    }
    let z = solution.x.as_ref();
    let recomputed = problem.objective(z);
    let close = (solution.objective - recomputed).abs()
        <= 1e-9 * recomputed.abs().max(1e-300) + 1e-12 * objective_scale(problem, z);
    if close {
        Ok(())
    } else {
        Err(AuditFailure::Objective {
            reported: solution.objective,
            recomputed,
        })
    }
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

/// The fuzz invariant on problem-file text: parsing never panics, and a parsed problem solved by each
/// backend either is an error (misuse, sizes) or passes [`audit`]. `Err` names the backend and the
/// failure.
pub fn check_problem_text(text: &str) -> Result<(), String> {
    match crate::Problem::from_json_str(text) {
        Ok(p) => check_problem(&p),
        Err(_) => Ok(()),
    }
}

/// The fuzz invariant on a problem built from bytes ([`problem_from_bytes`]), solved by both backends.
pub fn check_problem_bytes(data: &[u8]) -> Result<(), String> {
    match problem_from_bytes(data) {
        Some(p) => check_problem(&p),
        None => Ok(()),
    }
}

/// Solves `p` with each backend through a [`Solver`](crate::Solver) and audits every answer.
pub fn check_problem(p: &crate::Problem) -> Result<(), String> {
    for backend in [crate::BackendKind::ActiveSet, crate::BackendKind::Clarabel] {
        let settings = crate::Settings {
            backend,
            ..crate::Settings::default()
        };
        let mut solver = crate::Solver::new(settings).map_err(|e| e.to_string())?;
        let mut solution = Solution::default();
        if solver.solve(p.as_ref(), &mut solution).is_err() {
            continue;
        }
        audit(p.as_ref(), &solution)
            .map_err(|e| format!("{backend:?}: {:?}: {e}", solution.status))?;
    }
    Ok(())
}

/// The values a byte stands for: ordinary numbers most of the time, the extremes of the doubles sometimes.
const VALUES: [f64; 16] = [
    0.0, 1.0, -1.0, 0.5, -2.0, 3.0, 1e-3, -1e3, 1e6, -1e-6, 1e155, -1e-200, 1e-310, 1e300, -1e308,
    1e-160,
];

/// A small problem (1 to 4 variables, up to 4 rows of C, A and E each, bounds) from bytes: a header of
/// sizes, then each entry a byte, an ordinary value in [-4, 4] for bytes below 0xF0 and one of the extreme `VALUES`
/// above. None when the bytes run out.
pub fn problem_from_bytes(data: &[u8]) -> Option<crate::Problem> {
    use faer::{Col, Mat};
    let mut it = data.iter().copied();
    let head = it.next()?;
    let n = 1 + (head & 3) as usize;
    let mc = ((head >> 2) & 3) as usize + 1;
    let ma = ((head >> 4) & 3) as usize;
    let me = ((head >> 6) & 1) as usize;
    let bounded = head >> 7 == 1;
    let mut value = || -> Option<f64> {
        let b = it.next()?;
        Some(if b >= 0xF0 {
            VALUES[(b - 0xF0) as usize]
        } else {
            (b as f64 - 120.0) / 30.0
        })
    };
    let mut mat = |r: usize, c: usize| -> Option<Mat<f64>> {
        let mut m = Mat::zeros(r, c);
        for i in 0..r {
            for j in 0..c {
                m[(i, j)] = value()?;
            }
        }
        Some(m)
    };
    let c = mat(mc, n)?;
    let d = mat(mc, 1)?;
    let a = mat(ma, n)?;
    let b = mat(ma, 1)?;
    let e = mat(me, n)?;
    let f = mat(me, 1)?;
    let (lower, upper) = if bounded {
        let l = mat(n, 1)?;
        let u = mat(n, 1)?;
        (
            Col::from_fn(n, |j| l[(j, 0)].min(u[(j, 0)])),
            Col::from_fn(n, |j| l[(j, 0)].max(u[(j, 0)])),
        )
    } else {
        (Col::full(n, f64::NEG_INFINITY), Col::full(n, f64::INFINITY))
    };
    let col = |m: Mat<f64>| Col::from_fn(m.nrows(), |i| m[(i, 0)]);
    Some(
        crate::Problem::new(c, col(d))
            .with_inequalities(a, col(b))
            .with_equalities(e, col(f))
            .with_bounds(lower, upper),
    )
}
