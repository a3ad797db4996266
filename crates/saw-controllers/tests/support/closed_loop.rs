//! Test support for the regions_b fixture tests (cylinder, cone, rcm, mesh): reading back one fixture's
//! rows, a tracking objective, and a closed-loop simulation of the test arm.
#![allow(dead_code)]

use nalgebra::{Isometry3, Vector3};
use nmr_control_optimizer::{Block, BlockSize, ControlOptimizer};
use saw_controllers::{Context, Error, Fixture, KinematicsId, Mode, Reads, State};

pub use crate::common::reference_solve;
use crate::common::{ArmState, run_cycle};

/// One fixture's inequality rows as filled for one cycle: x coefficients (rows x 7), slack coefficients,
/// right-hand side, and the slack costs and limits.
#[derive(Debug, Clone)]
pub struct Filled {
    pub a: Vec<Vec<f64>>,
    pub a_slack: Vec<Vec<f64>>,
    pub b: Vec<f64>,
    pub e: Vec<Vec<f64>>,
    pub f: Vec<f64>,
    pub slack_costs: Vec<f64>,
    pub slack_limits: Vec<f64>,
}

/// Fills one fixture's block (one counting and one filling pass) and reads it back.
pub fn fill(
    fixture: &mut dyn Fixture,
    state: &State,
    mode: Mode,
    dt: f64,
) -> Result<Filled, Error> {
    let n = 7;
    let mut opt = ControlOptimizer::new(n);
    let size = fixture.size(state);
    opt.reset_indices();
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    {
        let mut block = opt.block(size)?;
        let ctx = Context { state, mode, dt };
        fixture.update_data(&ctx, &mut block)?;
    }
    let a = opt.inequality_matrix();
    let b = opt.inequality_vector();
    let e = opt.equality_matrix();
    let f = opt.equality_vector();
    let k = size.slacks;
    Ok(Filled {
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

/// Asserts |a - b| <= tol elementwise.
pub fn assert_close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= tol, "{what}[{i}]: {x} vs {y} (tol {tol})");
    }
}

/// Configurations for finite-difference checks.
pub const CONFIGS: [[f64; 7]; 3] = [
    crate::common::Q_HOME,
    [0.5, -0.1, -0.3, -1.7, 0.4, 1.9, -0.2],
    [-0.4, 0.3, 0.2, -2.3, -0.3, 1.2, 1.1],
];

/// The arm with a tool frame "tool" at `offset` from the flange.
pub fn arm_with_tool(q: &[f64], offset: Isometry3<f64>) -> (ArmState, KinematicsId) {
    let mut arm = ArmState::new(q);
    let tool = arm
        .state
        .add_offset_kinematics("tool", "flange", offset)
        .unwrap();
    arm.set_q(q);
    (arm, tool)
}

/// A tracking objective for tests: the origin of `kinematics` moves towards `target` at most `step` metres
/// per cycle (rows k_s J_p x ~ clamp(target - p)), plus a small joint damping w k_s x ~ 0, and optionally an
/// orientation hold (k_s J_w x ~ 0 with weight `hold`).
pub struct Track {
    pub kinematics: String,
    pub id: Option<KinematicsId>,
    pub target: Vector3<f64>,
    pub step: f64,
    pub damping: f64,
    pub hold: f64,
    /// Optional: rotate the tool axis `.0` (tool frame) towards the base direction `.1` by at most `.2`
    /// radians per cycle (replaces the orientation hold).
    pub tilt: Option<(Vector3<f64>, Vector3<f64>, f64)>,
}

impl Track {
    pub fn new(kinematics: &str, target: Vector3<f64>, step: f64) -> Self {
        Track {
            kinematics: kinematics.into(),
            id: None,
            target,
            step,
            damping: 2e-2,
            hold: 0.0,
            tilt: None,
        }
    }
}

impl Fixture for Track {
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
        BlockSize::objective(3 + 3 + 7)
    }

    fn update_data(&mut self, ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        let kin = ctx.state.kinematics(self.id.unwrap());
        let ks = ctx.increment_scale();
        let mut err = self.target - kin.position();
        if err.norm() > self.step {
            err *= self.step / err.norm();
        }
        let (wa, rot) = match self.tilt {
            Some((t, g, step)) => {
                let z = kin.frame.rotation * t;
                let c = z.cross(&g);
                let angle = c.norm().atan2(z.dot(&g));
                let r = if c.norm() > 1e-12 {
                    c / c.norm() * angle.min(step)
                } else {
                    Vector3::zeros()
                };
                (1.0, r)
            }
            None => (self.hold, Vector3::zeros()),
        };
        let o = &mut block.objective;
        for k in 0..3 {
            for j in 0..7 {
                o.x[(k, j)] = ks * kin.jacobian[(k, j)];
                o.x[(3 + k, j)] = wa * ks * kin.jacobian[(3 + k, j)];
            }
            o.rhs[k] = err[k];
            o.rhs[3 + k] = wa * rot[k];
        }
        for j in 0..7 {
            o.x[(6 + j, j)] = self.damping * ks;
        }
        Ok(())
    }
}

/// Which solver closes the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// The project's optimizer (`ControlOptimizer::solve`, via `common::run_cycle`).
    Optimizer,
    /// The same tableau (filled by the same protocol), exported with `to_problem` and solved by Clarabel
    /// directly: an independent reference QP solver for the fixture tests.
    Reference,
}

/// The backend the closed-loop tests use.
pub const BACKEND: Backend = Backend::Optimizer;

/// The agreement to expect between two closed loops that should be identical (the interior-point reference
/// solver is accurate to about 1e-6 relative on degenerate cycles, where several polygon rows are active;
/// the active-set optimizer to rounding). A missing or doubled dt would show as a factor of 1/dt.
pub fn agreement() -> f64 {
    match BACKEND {
        Backend::Optimizer => 1e-9,
        Backend::Reference => 2e-5,
    }
}

/// Runs `steps` cycles of the tableau protocol over `fixtures` on `arm` (q += k_s x each cycle), calling
/// `check(arm, step, z)` after each move (z = [x; slacks]). Panics unless every solve succeeds.
pub fn simulate(
    arm: &mut ArmState,
    fixtures: &mut [&mut dyn Fixture],
    steps: usize,
    mode: Mode,
    dt: f64,
    mut check: impl FnMut(&ArmState, usize, &[f64]),
) {
    for f in fixtures.iter_mut() {
        f.initialize(&arm.state).unwrap();
    }
    let mut opt = ControlOptimizer::new(7);
    let ks = match mode {
        Mode::JointIncrement => 1.0,
        Mode::JointVelocity => dt,
    };
    for step in 0..steps {
        let ctx = Context {
            state: &arm.state,
            mode,
            dt,
        };
        let z: Vec<f64> = match BACKEND {
            Backend::Optimizer => {
                let sol = run_cycle(&mut opt, fixtures, &ctx).unwrap();
                assert!(
                    sol.status.is_optimal(),
                    "step {step}: status {:?}",
                    sol.status
                );
                (0..sol.x.nrows()).map(|i| sol.x[i]).collect()
            }
            Backend::Reference => {
                opt.reset_indices();
                for f in fixtures.iter() {
                    opt.reserve_space(f.size(ctx.state));
                }
                opt.allocate();
                opt.reset_indices();
                for f in fixtures.iter_mut() {
                    let size = f.size(ctx.state);
                    let mut block = opt.block(size).unwrap();
                    f.update_data(&ctx, &mut block).unwrap();
                }
                let problem = opt.to_problem().unwrap();
                reference_solve(&problem).unwrap_or_else(|| panic!("step {step}: not solved"))
            }
        };
        let mut q = arm.q();
        for j in 0..7 {
            assert!(z[j].is_finite());
            q[j] += ks * z[j];
        }
        arm.set_q(&q);
        check(arm, step, &z);
    }
}

/// As [`simulate`], through the project's optimizer, and every cycle the same tableau is also solved by the
/// Clarabel reference: the two z must agree to `tol` (max norm), or else the optimizer's z must be feasible
/// with an objective no worse than the reference's. Returns the largest difference among agreeing cycles.
pub fn simulate_cross_checked(
    arm: &mut ArmState,
    fixtures: &mut [&mut dyn Fixture],
    steps: usize,
    tol: f64,
    mut check: impl FnMut(&ArmState, usize, &[f64]),
) -> f64 {
    for f in fixtures.iter_mut() {
        f.initialize(&arm.state).unwrap();
    }
    let mut opt = ControlOptimizer::new(7);
    let mut worst: f64 = 0.0;
    for step in 0..steps {
        let ctx = Context {
            state: &arm.state,
            mode: Mode::JointIncrement,
            dt: 0.01,
        };
        opt.reset_indices();
        for f in fixtures.iter() {
            opt.reserve_space(f.size(ctx.state));
        }
        opt.allocate();
        opt.reset_indices();
        for f in fixtures.iter_mut() {
            let size = f.size(ctx.state);
            let mut block = opt.block(size).unwrap();
            f.update_data(&ctx, &mut block).unwrap();
        }
        let problem = opt.to_problem().unwrap();
        let reference =
            reference_solve(&problem).unwrap_or_else(|| panic!("step {step}: reference failed"));
        let sol = opt.solve().unwrap();
        assert!(sol.status.is_optimal(), "step {step}: {:?}", sol.status);
        let z: Vec<f64> = (0..sol.x.nrows()).map(|i| sol.x[i]).collect();
        let diff = z
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let judge = |z: &[f64]| {
            let obj: f64 = (0..problem.c.nrows())
                .map(|r| {
                    let v: f64 =
                        (0..z.len()).map(|j| problem.c[(r, j)] * z[j]).sum::<f64>() - problem.d[r];
                    v * v
                })
                .sum();
            let viol = (0..problem.a.nrows())
                .map(|r| problem.b[r] - (0..z.len()).map(|j| problem.a[(r, j)] * z[j]).sum::<f64>())
                .fold(0.0, f64::max);
            (obj, viol)
        };
        // The objective is strictly convex (joint damping), so its minimiser is unique: when the two
        // differ, the optimizer's answer stands only if it is feasible and no worse than the reference's
        // (the interior-point reference loses accuracy in x when a recovery slack's large cost sets the
        // objective's scale).
        if diff > tol {
            let ((obj, viol), (ref_obj, _)) = (judge(&z), judge(&reference));
            assert!(
                viol <= 1e-12 && obj <= ref_obj * (1.0 + 1e-12),
                "step {step}: optimizer and reference differ by {diff}: objective {obj} (violation \
                 {viol}) vs the reference's {ref_obj}"
            );
        } else {
            worst = worst.max(diff);
        }
        let mut q = arm.q();
        for j in 0..7 {
            q[j] += z[j];
        }
        arm.set_q(&q);
        check(arm, step, &z);
    }
    worst
}
