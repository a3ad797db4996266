//! Support shared by the guidance-fixture tests: fill one cycle's tableau and read it back, and a reference
//! least-squares solve of an objective-only tableau (the guidance fixtures write objective rows only).
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector};
use nmr_control_optimizer::ControlOptimizer;
use saw_controllers::{Context, Error, Fixture, Mode, State};

/// Runs the counting and filling passes of one cycle over `fixtures` (no solve) and returns (C, d) of the
/// fixture rows (the slack-cost rows excluded), with the sizes of A and E.
pub fn fill(
    optimizer: &mut ControlOptimizer,
    fixtures: &mut [&mut dyn Fixture],
    ctx: &Context<'_>,
) -> Result<Tableau, Error> {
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
pub fn cycle(
    optimizer: &mut ControlOptimizer,
    fixtures: &mut [&mut dyn Fixture],
    ctx: &Context<'_>,
) -> Result<DVector<f64>, Error> {
    let t = fill(optimizer, fixtures, ctx)?;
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
    Ok(fill(optimizer, fixtures, ctx)?.solve())
}

/// A context of the given mode and period.
pub fn ctx(state: &State, mode: Mode, dt: f64) -> Context<'_> {
    Context { state, mode, dt }
}

/// Asserts |a - b| <= tol.
pub fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tol {tol})");
}
