//! Support for the closed-loop tests of the limit and half-space fixtures: tracking objectives (test-local
//! fixtures), a solve through the project's optimizer, and an independent reference solve of the same
//! tableau by the Clarabel crate directly (a cross-check of the backend used).
#![allow(dead_code)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::Vector3;
use nmr_control_optimizer::{BackendKind, ControlOptimizer, Error as OptError, Settings};
use saw_controllers::geometry::set_linear_row;
use saw_controllers::{
    Block, BlockSize, Context, Error, Fixture, JointStateId, KinematicsId, State,
};

/// Objective: move the origin of a kinematics toward `target`,
/// minimise |J_p dq - k (target - p)|^2 + lambda^2 |dq|^2 (dq = s x).
pub struct TrackPoint {
    pub kinematics: String,
    pub id: Option<KinematicsId>,
    pub target: Vector3<f64>,
    pub gain: f64,
    pub damping: f64,
}

impl TrackPoint {
    pub fn new(kinematics: &str, target: Vector3<f64>, gain: f64) -> Self {
        TrackPoint {
            kinematics: kinematics.into(),
            id: None,
            target,
            gain,
            damping: 0.02,
        }
    }
}

impl Fixture for TrackPoint {
    fn initialize(&mut self, state: &State) -> Result<(), Error> {
        self.id = Some(state.kinematics_id(&self.kinematics)?);
        Ok(())
    }
    fn size(&self, _state: &State) -> BlockSize {
        BlockSize::objective(3 + 7)
    }
    fn update_data(&mut self, ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        let k = ctx.state.kinematics(self.id.unwrap());
        let s = ctx.increment_scale();
        let p = k.position();
        for a in 0..3 {
            set_linear_row(
                &mut block.objective,
                a,
                &Vector3::ith(a, 1.0),
                &k.jacobian,
                s,
            );
            block.objective.rhs[a] = self.gain * (self.target[a] - p[a]);
        }
        for j in 0..7 {
            block.objective.x[(3 + j, j)] = self.damping * s;
        }
        Ok(())
    }
}

/// Objective: move the joints toward `target`, minimise |dq - k (target - q)|^2.
pub struct TrackJoints {
    pub id: Option<JointStateId>,
    pub target: [f64; 7],
    pub gain: f64,
}

impl TrackJoints {
    pub fn new(target: [f64; 7], gain: f64) -> Self {
        TrackJoints {
            id: None,
            target,
            gain,
        }
    }
}

impl Fixture for TrackJoints {
    fn initialize(&mut self, state: &State) -> Result<(), Error> {
        self.id = Some(state.joint_state_id("arm")?);
        Ok(())
    }
    fn size(&self, _state: &State) -> BlockSize {
        BlockSize::objective(7)
    }
    fn update_data(&mut self, ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        let q = &ctx.state.joint_state(self.id.unwrap()).positions;
        let s = ctx.increment_scale();
        for j in 0..7 {
            block.objective.x[(j, j)] = s;
            block.objective.rhs[j] = self.gain * (self.target[j] - q[j]);
        }
        Ok(())
    }
}

/// Fills the tableau from `fixtures` (one protocol cycle) and solves it. Returns z = [x; s].
///
/// The project's default (native active-set) backend is used. While it is still being written on its
/// branch (it answers `Error::Protocol("... not built yet")`), the tableau is solved by [`reference_solve`]
/// (the Clarabel crate called directly, with tight tolerances). The project's Clarabel backend is not used
/// by default (set `REGIONS_A_BACKEND=clarabel` to use it): with its default settings it reported `IterationLimit` on the joint-limit slack loop (slack costs
/// 1e-3 / 1e3) and agreed across the two modes only to ~1.5e-6 in dq.
pub fn cycle(
    opt: &mut ControlOptimizer,
    fixtures: &mut [&mut dyn Fixture],
    ctx: &Context<'_>,
) -> Vec<f64> {
    fill(opt, fixtures, ctx);
    if std::env::var("REGIONS_A_BACKEND").as_deref() == Ok("clarabel") {
        // Opt-in: run the loops through the project's Clarabel backend instead.
        let settings = Settings {
            backend: BackendKind::Clarabel,
            ..Settings::default()
        };
        opt.solver_mut().set_settings(settings).unwrap();
    }
    match opt.solve() {
        Ok(sol) => {
            assert!(
                sol.status.is_optimal(),
                "status {:?} after {} iterations, x = {:?}",
                sol.status,
                sol.iterations,
                sol.x
            );
            sol.x.iter().copied().collect()
        }
        Err(OptError::Protocol(msg)) if msg.contains("not built") => reference_solve(opt),
        Err(e) => panic!("solve failed: {e}"),
    }
}

/// One protocol cycle's filling pass.
pub fn fill(opt: &mut ControlOptimizer, fixtures: &mut [&mut dyn Fixture], ctx: &Context<'_>) {
    opt.reset_indices();
    for f in fixtures.iter() {
        opt.reserve_space(f.size(ctx.state));
    }
    opt.allocate();
    opt.reset_indices();
    for f in fixtures.iter_mut() {
        let size = f.size(ctx.state);
        let mut block = opt.block(size).unwrap();
        f.update_data(ctx, &mut block).unwrap();
    }
}

/// Solves the optimizer's current tableau with Clarabel: min ||C z - d||^2 s.t. A z >= b, E z = f, bounds.
pub fn reference_solve(opt: &mut ControlOptimizer) -> Vec<f64> {
    let p = opt.to_problem().unwrap();
    let n = p.c.ncols();
    // P = 2 C^T C (upper triangle), q = -2 C^T d.
    let mut hess = vec![vec![0.0; n]; n];
    let mut q = vec![0.0; n];
    for i in 0..n {
        for j in i..n {
            let mut v = 0.0;
            for r in 0..p.c.nrows() {
                v += p.c[(r, i)] * p.c[(r, j)];
            }
            hess[i][j] = 2.0 * v;
        }
        let mut v = 0.0;
        for r in 0..p.c.nrows() {
            v += p.c[(r, i)] * p.d[r];
        }
        q[i] = -2.0 * v;
    }
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut rhs = Vec::new();
    for r in 0..p.e.nrows() {
        rows.push((0..n).map(|j| p.e[(r, j)]).collect());
        rhs.push(p.f[r]);
    }
    let zeros = rows.len();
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
    let nonneg = rows.len() - zeros;
    let mut cones = Vec::new();
    if zeros > 0 {
        cones.push(SupportedConeT::ZeroConeT(zeros));
    }
    if nonneg > 0 {
        cones.push(SupportedConeT::NonnegativeConeT(nonneg));
    }
    let pm = CscMatrix::from(&hess);
    let am = if rows.is_empty() {
        CscMatrix::zeros((0, n))
    } else {
        CscMatrix::from(&rows)
    };
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-11)
        .tol_gap_rel(1e-11)
        .tol_feas(1e-11)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&pm, &q, &am, &rhs, &cones, settings).unwrap();
    solver.solve();
    assert!(
        matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ),
        "clarabel status {:?}",
        solver.solution.status
    );
    solver.solution.x.clone()
}
