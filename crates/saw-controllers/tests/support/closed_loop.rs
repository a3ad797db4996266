//! Closed loops of the test arm through the tableau protocol (no controller): one cycle solved by the
//! project's optimizer, and loops of many cycles (q += k_s x), optionally cross-checked every cycle against
//! an independent Clarabel solve of the same tableau.

use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::Vector3;
use nmr_control_optimizer::{BackendKind, ControlOptimizer, Settings};
use saw_controllers::fixtures::JointVelocityLimits;
use saw_controllers::{Context, Fixture, Mode};

use super::arm::ArmState;
use super::damper_rows::{arm as tip_arm, tip};
use super::reference::reference_solve;
use super::tableau::{fill, run_cycle};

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
/// The project's default (native active-set) backend is used. The project's Clarabel backend is not used by
/// default (set `CLOSED_LOOP_BACKEND=clarabel` to use it): with its default settings it stops at its iteration
/// limit on the joint-limit slack loop (slack costs far apart) and agrees across the two modes less closely.
pub fn cycle(
    opt: &mut ControlOptimizer,
    fixtures: &mut [&mut dyn Fixture],
    ctx: &Context<'_>,
) -> Vec<f64> {
    fill(opt, fixtures, ctx).unwrap();
    if std::env::var("CLOSED_LOOP_BACKEND").as_deref() == Ok("clarabel") {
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
        Err(e) => panic!("solve failed: {e}"),
    }
}

/// Which solver closes the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// The project's optimizer (`ControlOptimizer::solve`, via `tableau::run_cycle`).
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
        let ctx = Context::new(&arm.state, mode, dt);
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
                fill(&mut opt, fixtures, &ctx).unwrap();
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
        let ctx = Context::new(&arm.state, Mode::JointIncrement, 0.01);
        fill(&mut opt, fixtures, &ctx).unwrap();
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

/// The period of the [`Sim`] loops.
pub const DT: f64 = 0.01;

/// The simulated arm with a tool tip "tip" (see [`super::damper_rows`]) and its optimizer, closed through
/// [`cycle`].
pub struct Sim {
    pub arm: ArmState,
    pub opt: ControlOptimizer,
    pub mode: Mode,
}

/// What one cycle did.
pub struct Step {
    /// z = [x; slacks].
    pub z: Vec<f64>,
    /// The joint increment dq = s x.
    pub dq: [f64; 7],
    /// The tip's predicted displacement J_p dq.
    pub predicted: Vector3<f64>,
    /// The second-order error e = p(q + dq) - p(q) - J_p dq.
    pub error: Vector3<f64>,
    /// The tip after the step.
    pub p: Vector3<f64>,
    /// The tip before the step.
    pub p_before: Vector3<f64>,
}

impl Sim {
    pub fn new(q: &[f64], mode: Mode) -> Self {
        let mut arm = tip_arm(q);
        arm.state.set_commanded_velocities(&[0.0; 7]);
        Sim {
            arm,
            opt: ControlOptimizer::new(7),
            mode,
        }
    }

    pub fn init(&self, fixtures: &mut [&mut dyn Fixture]) {
        for f in fixtures.iter_mut() {
            f.initialize(&self.arm.state).unwrap();
        }
    }

    /// One cycle: fill, solve, move (q += dq; joint velocities := dq / dt, the last command).
    pub fn step(&mut self, fixtures: &mut [&mut dyn Fixture]) -> Step {
        let ctx = Context::new(&self.arm.state, self.mode, DT);
        let s = ctx.increment_scale();
        let z = cycle(&mut self.opt, fixtures, &ctx);
        let q = self.arm.q();
        let mut dq = [0.0; 7];
        let mut q1 = [0.0; 7];
        for j in 0..7 {
            dq[j] = s * z[j];
            q1[j] = q[j] + dq[j];
        }
        let tip_id = self.arm.state.kinematics_id("tip").unwrap();
        let jac = self.arm.state.kinematics(tip_id).jacobian.clone();
        let p_before = self.arm.state.kinematics(tip_id).position();
        let mut predicted = Vector3::zeros();
        for a in 0..3 {
            for j in 0..7 {
                predicted[a] += jac[(a, j)] * dq[j];
            }
        }
        self.arm.set_q(&q1);
        let v: Vec<f64> = dq.iter().map(|d| d / DT).collect();
        self.arm.state.set_commanded_velocities(&v);
        let p = self.arm.state.kinematics(tip_id).position();
        assert!((p - tip(&q1)).norm() < 1e-12);
        Step {
            z,
            dq,
            predicted,
            error: p - p_before - predicted,
            p,
            p_before,
        }
    }
}

/// Joint velocity limits of 1 rad/s on every joint of the arm.
pub fn speed_limits() -> JointVelocityLimits {
    JointVelocityLimits::new("arm", &[1.0; 7]).unwrap()
}
