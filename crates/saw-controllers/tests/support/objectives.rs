//! Support for the closed-loop tests of the limit and half-space fixtures: tracking objectives (test-local
//! fixtures), a solve through the project's optimizer, and an independent reference solve of the same
//! tableau by the Clarabel crate directly (a cross-check of the backend used).
#![allow(dead_code)]

use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::Vector3;
use nmr_control_optimizer::{BackendKind, ControlOptimizer, Error as OptError, Settings};
use saw_controllers::geometry::set_linear_row;
use saw_controllers::{
    Block, BlockSize, Context, Error, Fixture, JointStateId, KinematicsId, Reads, State,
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
    fn reads(&self) -> Reads<'_> {
        Reads {
            kinematics: self.id.as_slice(),
            ..Reads::NOTHING
        }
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
    fn reads(&self) -> Reads<'_> {
        Reads {
            joint_states: self.id.as_slice(),
            ..Reads::NOTHING
        }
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

/// Set when a cycle was solved by an interior-point method (the reference solve or the Clarabel backend),
/// whose answers are accurate to ~1e-7 only; the native active-set solver is exact to rounding.
static INTERIOR_POINT_USED: AtomicBool = AtomicBool::new(false);

/// `exact` when every solve so far was the native solver's, `interior` otherwise.
pub fn tolerance(exact: f64, interior: f64) -> f64 {
    if INTERIOR_POINT_USED.load(Ordering::Relaxed) {
        interior
    } else {
        exact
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
        INTERIOR_POINT_USED.store(true, Ordering::Relaxed);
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
        Err(OptError::Protocol(msg)) if msg.contains("not built") => {
            INTERIOR_POINT_USED.store(true, Ordering::Relaxed);
            reference_solve(opt)
        }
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

/// Solves the optimizer's current tableau with Clarabel directly (the shared reference of tests/common).
pub fn reference_solve(opt: &mut ControlOptimizer) -> Vec<f64> {
    let p = opt.to_problem().unwrap();
    crate::common::reference_solve(&p)
        .expect("the Clarabel reference solves every closed-loop cycle")
}
