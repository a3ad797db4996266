//! The conic program of one Clarabel solve: how the problem is stacked into Clarabel's form and run.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use faer::MatRef;

use crate::{Error, ProblemRef, Settings};

/// Largest number of Clarabel iterations per solve (Settings::max_iterations counts active-set changes; an
/// interior-point method converges in tens of iterations or not at all).
pub(super) const MAX_CLARABEL_ITERATIONS: usize = 200;

/// How one attempt configures Clarabel; see the module docs (Retry).
#[derive(Clone, Copy, Debug)]
pub(super) struct Tuning {
    /// Clarabel's Ruiz equilibration of the KKT system.
    pub(super) equilibrate: bool,
}

impl Tuning {
    /// The first attempt: Clarabel's defaults.
    pub(super) const DEFAULT: Tuning = Tuning { equilibrate: true };
    /// The retry after an unproven first attempt.
    pub(super) const RETRY: Tuning = Tuning { equilibrate: false };
}

/// The objective of one Clarabel solve.
pub(super) enum Objective<'a> {
    /// 1/2 ||C z - d||^2 + reg/2 ||z||^2.
    LeastSquares(MatRef<'a, f64>, &'a [f64], f64),
    /// 1/2 ||z||^2.
    MinNorm,
    /// None (P = 0, q = 0): the feasibility problem as a linear program.
    Zero,
}

/// What one Clarabel solve returned.
pub(super) struct Outcome {
    pub(super) status: SolverStatus,
    pub(super) x: Vec<f64>,
    /// Duals, in the order E rows, extra equality rows, A rows, lower-bound rows, upper-bound rows.
    pub(super) z: Vec<f64>,
    pub(super) iterations: usize,
}

/// The stacked constraint rows of one solve: the problem's plus optional extra equality rows.
pub(super) struct Rows<'a> {
    pub(super) p: ProblemRef<'a>,
    pub(super) f: &'a [f64],
    pub(super) extra: Option<(MatRef<'a, f64>, &'a [f64])>,
}

impl Rows<'_> {
    pub(super) fn extra_rows(&self) -> usize {
        self.extra.map_or(0, |(m, _)| m.nrows())
    }
}

pub(super) fn col_to_vec(c: faer::ColRef<'_, f64>) -> Vec<f64> {
    (0..c.nrows()).map(|i| c[i]).collect()
}

/// Builds the conic program and runs Clarabel.
pub(super) fn run(
    obj: Objective<'_>,
    rows: &Rows<'_>,
    s: &Settings,
    t: Tuning,
) -> Result<Outcome, Error> {
    let p = rows.p;
    let n = p.num_columns();
    let me = p.e.nrows();
    let mx = rows.extra_rows();
    let ma = p.a.nrows();
    let lower_idx: Vec<usize> = (0..n).filter(|&j| p.lower[j].is_finite()).collect();
    let upper_idx: Vec<usize> = (0..n).filter(|&j| p.upper[j].is_finite()).collect();
    let (nl, nu) = (lower_idx.len(), upper_idx.len());
    let m = me + mx + ma + nl + nu;

    // P (upper triangle, dense pattern) and q.
    let mut pcol = Vec::with_capacity(n + 1);
    let mut prow = Vec::with_capacity(n * (n + 1) / 2);
    let mut pval = Vec::with_capacity(n * (n + 1) / 2);
    let mut q = vec![0.0; n];
    pcol.push(0);
    match obj {
        Objective::LeastSquares(c, d, reg) => {
            for j in 0..n {
                for i in 0..=j {
                    let mut v = if i == j { reg } else { 0.0 };
                    for k in 0..c.nrows() {
                        v += c[(k, i)] * c[(k, j)];
                    }
                    prow.push(i);
                    pval.push(v);
                }
                pcol.push(prow.len());
                let mut v = 0.0;
                for k in 0..c.nrows() {
                    v += c[(k, j)] * d[k];
                }
                q[j] = -v;
            }
        }
        Objective::MinNorm => {
            for j in 0..n {
                for i in 0..=j {
                    prow.push(i);
                    pval.push(if i == j { 1.0 } else { 0.0 });
                }
                pcol.push(prow.len());
            }
        }
        Objective::Zero => pcol.extend(std::iter::repeat_n(0, n)),
    }
    let pm = CscMatrix::new(n, n, pcol, prow, pval);

    // The constraint matrix, column by column (rows sorted within each column).
    let mut acol = Vec::with_capacity(n + 1);
    let mut arow = Vec::with_capacity(n * (me + mx + ma) + nl + nu);
    let mut aval = Vec::with_capacity(n * (me + mx + ma) + nl + nu);
    acol.push(0);
    let mut lower_row = vec![usize::MAX; n];
    let mut upper_row = vec![usize::MAX; n];
    for (k, &j) in lower_idx.iter().enumerate() {
        lower_row[j] = me + mx + ma + k;
    }
    for (k, &j) in upper_idx.iter().enumerate() {
        upper_row[j] = me + mx + ma + nl + k;
    }
    for j in 0..n {
        for i in 0..me {
            arow.push(i);
            aval.push(p.e[(i, j)]);
        }
        if let Some((x, _)) = rows.extra {
            for i in 0..mx {
                arow.push(me + i);
                aval.push(x[(i, j)]);
            }
        }
        for i in 0..ma {
            arow.push(me + mx + i);
            aval.push(-p.a[(i, j)]);
        }
        if lower_row[j] != usize::MAX {
            arow.push(lower_row[j]);
            aval.push(-1.0);
        }
        if upper_row[j] != usize::MAX {
            arow.push(upper_row[j]);
            aval.push(1.0);
        }
        acol.push(arow.len());
    }
    let am = CscMatrix::new(m, n, acol, arow, aval);

    let mut b = Vec::with_capacity(m);
    b.extend_from_slice(rows.f);
    if let Some((_, rhs)) = rows.extra {
        b.extend_from_slice(rhs);
    }
    b.extend((0..ma).map(|i| -p.b[i]));
    b.extend(lower_idx.iter().map(|&j| -p.lower[j]));
    b.extend(upper_idx.iter().map(|&j| p.upper[j]));

    let mut cones = Vec::with_capacity(2);
    if me + mx > 0 {
        cones.push(ZeroConeT(me + mx));
    }
    if ma + nl + nu > 0 {
        cones.push(NonnegativeConeT(ma + nl + nu));
    }
    let cones: Vec<SupportedConeT<f64>> = cones;

    let tol = s.clarabel_tolerance;
    let settings = DefaultSettings::<f64> {
        verbose: false,
        presolve_enable: false,
        max_iter: s.max_iterations.clamp(1, MAX_CLARABEL_ITERATIONS) as u32,
        tol_gap_abs: tol,
        tol_gap_rel: tol,
        tol_feas: tol,
        equilibrate_enable: t.equilibrate,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&pm, &q, &am, &b, &cones, settings)
        .map_err(|e| Error::Clarabel(e.to_string()))?;
    solver.solve();
    let sol = &solver.solution;
    Ok(Outcome {
        status: sol.status,
        x: sol.x.clone(),
        z: sol.z.clone(),
        iterations: sol.iterations as usize,
    })
}
