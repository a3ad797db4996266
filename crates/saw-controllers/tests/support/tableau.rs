//! One cycle of the tableau protocol without the controller (reset, reserve, allocate, reset, fill each
//! fixture's block in order), and reading the filled tableau back: one fixture's constraint rows, or the
//! objective rows with a reference least-squares solve (the guidance fixtures write objective rows only).

use nalgebra::{DMatrix, DVector};
use nmr_control_optimizer::ControlOptimizer;
use saw_controllers::{Context, Error, Fixture, Mode, State};

/// The counting and filling passes of one cycle over `fixtures`, in order (no solve).
pub fn fill(
    optimizer: &mut ControlOptimizer,
    fixtures: &mut [&mut dyn Fixture],
    ctx: &Context<'_>,
) -> Result<(), Error> {
    optimizer.reset_indices();
    for f in fixtures.iter() {
        optimizer.reserve_space(f.size(ctx.state));
    }
    optimizer.allocate();
    optimizer.reset_indices();
    for f in fixtures.iter_mut() {
        let size = f.size(ctx.state);
        let mut block = optimizer.block(size)?;
        f.update_data(ctx, &mut block)?;
    }
    Ok(())
}

/// One cycle: [`fill`], then solve. Returns the solution (x = [dq or velocity; slacks]).
pub fn run_cycle(
    optimizer: &mut ControlOptimizer,
    fixtures: &mut [&mut dyn Fixture],
    ctx: &Context<'_>,
) -> Result<nmr_control_optimizer::Solution, Error> {
    fill(optimizer, fixtures, ctx)?;
    Ok(optimizer.solve()?.clone())
}

/// One fixture's rows as filled for one cycle: inequality x coefficients (rows x 7), slack coefficients and
/// right-hand side, equality rows, objective rows (the slack-cost rows excluded), and the slack costs and
/// limits.
#[derive(Debug, Clone)]
pub struct Filled {
    pub c: Vec<Vec<f64>>,
    pub d: Vec<f64>,
    pub a: Vec<Vec<f64>>,
    pub a_slack: Vec<Vec<f64>>,
    pub b: Vec<f64>,
    pub e: Vec<Vec<f64>>,
    pub f: Vec<f64>,
    pub slack_costs: Vec<f64>,
    pub slack_limits: Vec<f64>,
}

/// Fills one (initialised) fixture's block for a 7-joint arm (one counting and one filling pass) and reads
/// it back.
pub fn fixture_rows(
    fixture: &mut dyn Fixture,
    state: &State,
    mode: Mode,
    dt: f64,
) -> Result<Filled, Error> {
    let n = 7;
    let mut opt = ControlOptimizer::new(n);
    let ctx = Context::new(state, mode, dt);
    fill(&mut opt, &mut [fixture], &ctx)?;
    let a = opt.inequality_matrix();
    let b = opt.inequality_vector();
    let e = opt.equality_matrix();
    let f = opt.equality_vector();
    let k = opt.num_slacks();
    let c = opt.objective_matrix();
    let d = opt.objective_vector();
    let objective_rows = c.nrows() - k;
    Ok(Filled {
        c: (0..objective_rows)
            .map(|i| (0..n).map(|j| c[(i, j)]).collect())
            .collect(),
        d: (0..objective_rows).map(|i| d[i]).collect(),
        a: (0..a.nrows())
            .map(|i| (0..n).map(|j| a[(i, j)]).collect())
            .collect(),
        a_slack: (0..a.nrows())
            .map(|i| (0..k).map(|j| a[(i, n + j)]).collect())
            .collect(),
        b: (0..b.nrows()).map(|i| b[i]).collect(),
        e: (0..e.nrows())
            .map(|i| (0..n).map(|j| e[(i, j)]).collect())
            .collect(),
        f: (0..f.nrows()).map(|i| f[i]).collect(),
        slack_costs: (0..k).map(|j| opt.slack_costs()[j]).collect(),
        slack_limits: (0..k).map(|j| opt.slack_limits()[j]).collect(),
    })
}

/// [`fixture_rows`] of a fixture initialised on `state` first; panics on any error.
pub fn initialized_rows(fixture: &mut dyn Fixture, state: &State, mode: Mode, dt: f64) -> Filled {
    fixture.initialize(state).unwrap();
    fixture_rows(fixture, state, mode, dt).unwrap()
}

/// Runs the counting and filling passes of one cycle over `fixtures` (no solve) and returns (C, d) of the
/// fixture rows (the slack-cost rows excluded), with the sizes of A and E.
pub fn fill_objective(
    optimizer: &mut ControlOptimizer,
    fixtures: &mut [&mut dyn Fixture],
    ctx: &Context<'_>,
) -> Result<Tableau, Error> {
    fill(optimizer, fixtures, ctx)?;
    let c = optimizer.objective_matrix();
    let d = optimizer.objective_vector();
    let rows = c.nrows() - optimizer.num_slacks();
    Ok(Tableau {
        c: DMatrix::from_fn(rows, c.ncols(), |i, j| c[(i, j)]),
        d: DVector::from_fn(rows, |i, _| d[i]),
        inequality_rows: optimizer.inequality_rows(),
        equality_rows: optimizer.equality_rows(),
        slacks: optimizer.num_slacks(),
    })
}

/// The objective part of a filled tableau.
pub struct Tableau {
    pub c: DMatrix<f64>,
    pub d: DVector<f64>,
    pub inequality_rows: usize,
    pub equality_rows: usize,
    pub slacks: usize,
}

impl Tableau {
    /// The minimum-norm least-squares solution of C x ~ d (SVD), valid for an objective-only tableau.
    pub fn solve(&self) -> DVector<f64> {
        assert_eq!(self.inequality_rows + self.equality_rows + self.slacks, 0);
        let svd = self.c.clone().svd(true, true);
        svd.solve(&self.d, 1e-12).expect("SVD solve")
    }
}

/// One cycle: fill, then solve with the optimizer's own backend (the native active-set solver by default),
/// checked against the reference least-squares solve of the same tableau: the backend's status is optimal
/// and its objective value is the reference optimum (x itself may differ along a null space of C).
/// Returns the backend's x.
pub fn objective_cycle(
    optimizer: &mut ControlOptimizer,
    fixtures: &mut [&mut dyn Fixture],
    ctx: &Context<'_>,
) -> Result<DVector<f64>, Error> {
    let t = fill_objective(optimizer, fixtures, ctx)?;
    let x_ref = t.solve();
    let sol = optimizer.solve()?;
    assert!(sol.status.is_optimal(), "{:?}", sol.status);
    let x = DVector::from_fn(t.c.ncols(), |i, _| sol.x[i]);
    assert!(x.iter().all(|v| v.is_finite()));
    let (r, r_ref) = (
        (&t.c * &x - &t.d).norm_squared(),
        (&t.c * &x_ref - &t.d).norm_squared(),
    );
    assert!(
        (r - r_ref).abs() <= 1e-9 * (1.0 + t.d.norm_squared()),
        "backend objective {r} vs reference {r_ref}"
    );
    Ok(x)
}

/// One cycle solved by the reference least squares only (the minimum-norm solution).
pub fn reference_cycle(
    optimizer: &mut ControlOptimizer,
    fixtures: &mut [&mut dyn Fixture],
    ctx: &Context<'_>,
) -> Result<DVector<f64>, Error> {
    Ok(fill_objective(optimizer, fixtures, ctx)?.solve())
}

/// A context of the given mode and period.
pub fn ctx(state: &State, mode: Mode, dt: f64) -> Context<'_> {
    Context::new(state, mode, dt)
}
