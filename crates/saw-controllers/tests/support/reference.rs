//! An independent reference solve of a tableau: the problem exported by `to_problem`, solved by the Clarabel
//! crate called directly with tight tolerances (not through the project's Clarabel backend).

use nmr_control_optimizer::ControlOptimizer;

/// Solves a problem min ||C z - d||^2 s.t. A z >= b, E z = f, lower <= z <= upper with Clarabel directly
/// (tight tolerances). Returns z, or None unless Clarabel reports Solved.
pub fn reference_solve(p: &nmr_control_optimizer::Problem) -> Option<Vec<f64>> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
    };
    let n = p.c.ncols();
    let mut pm = vec![vec![0.0; n]; n];
    let mut q = vec![0.0; n];
    for i in 0..n {
        for j in i..n {
            let mut s = 0.0;
            for r in 0..p.c.nrows() {
                s += p.c[(r, i)] * p.c[(r, j)];
            }
            pm[i][j] = 2.0 * s;
        }
        let mut s = 0.0;
        for r in 0..p.c.nrows() {
            s += p.c[(r, i)] * p.d[r];
        }
        q[i] = -2.0 * s;
    }
    // Scale the objective to order one (the solution is unchanged): the interior-point gap tolerances are
    // absolute and relative to the objective, which is tiny for per-cycle increments.
    let scale = 1.0
        / pm.iter()
            .flatten()
            .chain(q.iter())
            .fold(1e-300, |m: f64, v| m.max(v.abs()));
    for v in pm.iter_mut().flatten().chain(q.iter_mut()) {
        *v *= scale;
    }
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut rhs = Vec::new();
    for r in 0..p.e.nrows() {
        rows.push((0..n).map(|j| p.e[(r, j)]).collect());
        rhs.push(p.f[r]);
    }
    let ne = rows.len();
    for r in 0..p.a.nrows() {
        rows.push((0..n).map(|j| -p.a[(r, j)]).collect());
        rhs.push(-p.b[r]);
    }
    for j in 0..n {
        if p.lower[j].is_finite() {
            let mut row = vec![0.0; n];
            row[j] = -1.0;
            rows.push(row);
            rhs.push(-p.lower[j]);
        }
        if p.upper[j].is_finite() {
            let mut row = vec![0.0; n];
            row[j] = 1.0;
            rows.push(row);
            rhs.push(p.upper[j]);
        }
    }
    let ni = rows.len() - ne;
    let pc = CscMatrix::from(&pm);
    let ac = if rows.is_empty() {
        CscMatrix::zeros((0, n))
    } else {
        CscMatrix::from(&rows)
    };
    let mut cones = Vec::new();
    if ne > 0 {
        cones.push(SupportedConeT::ZeroConeT(ne));
    }
    if ni > 0 {
        cones.push(SupportedConeT::NonnegativeConeT(ni));
    }
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-13)
        .tol_gap_rel(1e-13)
        .tol_feas(1e-12)
        .max_iter(400)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&pc, &q, &ac, &rhs, &cones, settings).ok()?;
    solver.solve();
    matches!(
        solver.solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    )
    .then(|| solver.solution.x.clone())
}

/// Solves the optimizer's current tableau with [`reference_solve`]; panics unless Clarabel solves it.
pub fn reference_solve_tableau(opt: &mut ControlOptimizer) -> Vec<f64> {
    let p = opt.to_problem().unwrap();
    reference_solve(&p).expect("the Clarabel reference solves every closed-loop cycle")
}
