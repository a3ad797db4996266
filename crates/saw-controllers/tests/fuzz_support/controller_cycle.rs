//! The controller-cycle fuzz invariant, shared by the `controller_cycle` cargo-fuzz target
//! (`fuzz/fuzz_targets/controller_cycle.rs`, which includes this file) and the stable test
//! `tests/fuzz_controller_cycle.rs`.
//!
//! A 7-joint controller carries a set of library fixtures (plane, sphere, joint limits, joint velocity
//! limits, follow, cylinder, mesh). The bytes choose the mode, which fixtures are active, and for a few
//! cycles the period and the whole state: joint positions and velocities, the tool's frame, twist and
//! Jacobian, the target's frame. Each value is either a baseline (a sensible arm pose), a perturbation of
//! it, or one of the doubles' extremes (NaN, infinities, 1e300, 1e-310, ...).
//!
//! The invariant of every cycle ([`check_controller_bytes`]): nothing panics; the command is finite; and
//! either the cycle is OK, its x is the solver's, and every row of the tableau holds
//! (A z >= b, E z = f, the slack bounds, to the relative tolerance of
//! [`nmr_control_optimizer::audit::audit`]), or the command is exactly zero and the outcome names its
//! culprit (the fixture that failed, the fixtures whose rows conflict, the period, or the solver's own
//! status when it stopped without a verdict).
#![allow(dead_code)]

use std::panic::{AssertUnwindSafe, catch_unwind};

use faer::{ColRef, MatRef};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use nmr_control_optimizer::ProblemRef;
use saw_controllers::fixtures::Cylinder;
use saw_controllers::fixtures::JointLimits;
use saw_controllers::fixtures::JointVelocityLimits;
use saw_controllers::fixtures::MeshForbiddenRegion;
use saw_controllers::fixtures::Plane;
use saw_controllers::fixtures::Sphere;
use saw_controllers::fixtures::{CartesianRows, Follow};
use saw_controllers::{Controller, CycleStatus, JointState, Kinematics, Mode, State};

/// Joints of the arm.
pub const JOINTS: usize = 7;
/// Cycles run per input at most.
pub const MAX_CYCLES: usize = 4;

/// The fixtures, in the order of the activity bits.
pub const FIXTURES: [&str; 7] = [
    "plane",
    "sphere",
    "joint_limits",
    "joint_velocity_limits",
    "follow",
    "cylinder",
    "mesh",
];

/// Values a user's state can take that break arithmetic: non-finite, overflowing when squared or
/// multiplied, subnormal, signed zero.
pub const EXTREMES: [f64; 12] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e300,
    -1e300,
    1e155,
    -1e155,
    1e-200,
    1e-310,
    -0.0,
    f64::MAX,
    f64::MIN_POSITIVE,
];

/// Periods: the usual ones and the invalid.
const PERIODS: [f64; 8] = [
    0.001,
    0.02,
    0.0,
    -0.001,
    f64::NAN,
    1e-300,
    1e300,
    f64::INFINITY,
];

/// The baseline pose: joints away from their limits, the tool above the plane, inside the sphere,
/// outside the cylinder and the box.
const Q_BASE: [f64; JOINTS] = [0.1, -0.4, 0.05, -2.0, 0.1, 1.6, 0.7];
const TOOL_BASE: [f64; 3] = [0.4, 0.0, 0.3];

/// Reads the bytes as a stream of choices; when they run out, every value is its baseline.
pub struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Bytes<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Bytes { data, pos: 0 }
    }

    fn byte(&mut self) -> Option<u8> {
        let b = self.data.get(self.pos).copied();
        self.pos += 1;
        b
    }

    /// One value around `base`: an extreme (selector byte below 12), the baseline (below 64), or the
    /// baseline plus up to `scale` (two more bytes).
    fn value(&mut self, base: f64, scale: f64) -> f64 {
        let Some(sel) = self.byte() else {
            return base;
        };
        match sel {
            0..12 => EXTREMES[sel as usize],
            12..64 => base,
            _ => {
                let hi = self.byte().unwrap_or(128) as f64;
                let lo = self.byte().unwrap_or(0) as f64;
                let u = (hi * 256.0 + lo) / 65535.0 * 2.0 - 1.0;
                // Large perturbations now and then: a jump of the sensors, a bad Jacobian.
                let scale = if sel >= 250 { scale * 1e6 } else { scale };
                base + u * scale
            }
        }
    }

    fn vector(&mut self, base: [f64; 3], scale: f64) -> Vector3<f64> {
        Vector3::new(
            self.value(base[0], scale),
            self.value(base[1], scale),
            self.value(base[2], scale),
        )
    }

    /// A pose: translation around `base`, rotation from a quaternion around the identity, normalised
    /// (a zero or non-finite quaternion gives NaN entries, as a user's bad normalisation would).
    fn pose(&mut self, base: [f64; 3], scale: f64) -> Isometry3<f64> {
        let t = self.vector(base, scale);
        let q = Quaternion::new(
            self.value(1.0, 1.0),
            self.value(0.0, 1.0),
            self.value(0.0, 1.0),
            self.value(0.0, 1.0),
        );
        let n = q.norm();
        let r = UnitQuaternion::new_unchecked(q / n);
        Isometry3::from_parts(Translation3::from(t), r)
    }
}

/// The baseline Jacobian: full rank, entries of an arm's size.
fn base_jacobian(row: usize, col: usize) -> f64 {
    let diagonal = if row == col % 6 { 0.5 } else { 0.0 };
    diagonal + 0.05 * (((row * 7 + col * 3) % 9) as f64 - 4.0)
}

/// The controller with every fixture added (all active).
pub fn controller(mode: Mode) -> Controller {
    let mut state = State::new();
    state
        .add_joint_state(JointState::new("arm", JOINTS))
        .expect("joint state");
    state
        .add_kinematics(Kinematics::new("tool", "arm", JOINTS))
        .expect("tool");
    state
        .add_kinematics(Kinematics::new("target", "arm", JOINTS))
        .expect("target");
    let mut c = Controller::new(JOINTS, mode, state);
    let lower = [-2.8, -1.7, -2.8, -3.0, -2.8, -0.01, -2.8];
    let upper = [2.8, 1.7, 2.8, -0.07, 2.8, 3.7, 2.8];
    c.add(
        "plane",
        Plane::new("tool", Vector3::z(), Vector3::new(0.0, 0.0, 0.1))
            .and_then(|p| p.with_margin(0.005))
            .expect("plane"),
    )
    .expect("add plane");
    c.add(
        "sphere",
        Sphere::inside("tool", Vector3::new(0.3, 0.0, 0.3), 0.4)
            .and_then(|s| s.with_margin(0.01))
            .expect("sphere"),
    )
    .expect("add sphere");
    c.add(
        "joint_limits",
        JointLimits::new("arm", &lower, &upper)
            .and_then(|j| j.with_margin(0.05))
            .expect("joint limits"),
    )
    .expect("add joint limits");
    c.add(
        "joint_velocity_limits",
        JointVelocityLimits::new("arm", &[2.0, 2.0, 2.0, 2.0, 2.5, 2.5, 2.5])
            .expect("velocity limits"),
    )
    .expect("add velocity limits");
    c.add(
        "follow",
        Follow::to_kinematics("tool", "target", CartesianRows::Full)
            .with_max_step(0.002, 0.01)
            .expect("follow"),
    )
    .expect("add follow");
    c.add(
        "cylinder",
        Cylinder::outside("tool", Vector3::new(0.6, 0.0, 0.0), Vector3::z(), 0.05)
            .and_then(|c| c.with_margin(0.005))
            .expect("cylinder"),
    )
    .expect("add cylinder");
    c.add(
        "mesh",
        MeshForbiddenRegion::cuboid(
            "tool",
            Vector3::new(0.4, 0.25, 0.3),
            Vector3::new(0.05, 0.05, 0.1),
            0.1,
        )
        .and_then(|m| m.with_margin(0.002))
        .expect("mesh"),
    )
    .expect("add mesh");
    c
}

/// Writes one cycle's state, decoded from the bytes, into the controller.
fn write_state(c: &mut Controller, b: &mut Bytes<'_>) {
    let state = c.state_mut();
    let arm = state.joint_state_id("arm").expect("arm");
    let tool = state.kinematics_id("tool").expect("tool");
    let target = state.kinematics_id("target").expect("target");
    let js = state.joint_state_mut(arm);
    for j in 0..JOINTS {
        js.positions[j] = b.value(Q_BASE[j], 0.5);
    }
    for j in 0..JOINTS {
        js.velocities[j] = b.value(0.0, 1.0);
    }
    let frame = b.pose(TOOL_BASE, 0.1);
    let linear = b.vector([0.0; 3], 0.1);
    let angular = b.vector([0.0; 3], 0.5);
    let k = state.kinematics_mut(tool);
    k.frame = frame;
    k.linear_velocity = linear;
    k.angular_velocity = angular;
    for col in 0..JOINTS {
        for row in 0..6 {
            k.jacobian[(row, col)] = b.value(base_jacobian(row, col), 0.3);
        }
    }
    let goal = b.pose([TOOL_BASE[0] + 0.01, TOOL_BASE[1], TOOL_BASE[2]], 0.05);
    state.kinematics_mut(target).frame = goal;
}

/// Runs the controller on the input and checks the invariant of every cycle. `Err` says which cycle
/// broke which promise.
/// Cycles of one input: how many were OK and how many stopped safely.
#[derive(Debug, Default, Clone, Copy)]
pub struct Tally {
    /// OK cycles (rows checked).
    pub ok: usize,
    /// Safe stops (zero command, culprit named).
    pub stopped: usize,
}

pub fn check_controller_bytes(data: &[u8]) -> Result<Tally, String> {
    match catch_unwind(AssertUnwindSafe(|| run(data))) {
        Ok(r) => r,
        Err(p) => {
            let m = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            Err(format!("panicked: {m}"))
        }
    }
}

fn run(data: &[u8]) -> Result<Tally, String> {
    let mut tally = Tally::default();
    let mut b = Bytes::new(data);
    let head = b.byte().unwrap_or(0);
    let mode = if head & 1 == 0 {
        Mode::JointIncrement
    } else {
        Mode::JointVelocity
    };
    let cycles = 1 + (head as usize >> 1) % MAX_CYCLES;
    let mut c = controller(mode);
    let active = b.byte().unwrap_or(0xff);
    for (i, name) in FIXTURES.iter().enumerate() {
        if active & (1 << i) == 0 {
            c.deactivate(name).map_err(|e| e.to_string())?;
        }
    }
    for k in 0..cycles {
        let p = b.byte().unwrap_or(0);
        let dt = if p < 200 {
            PERIODS[(p & 1) as usize]
        } else {
            PERIODS[p as usize % PERIODS.len()]
        };
        write_state(&mut c, &mut b);
        c.step(dt);
        check_cycle(&mut c).map_err(|e| format!("cycle {k} (dt {dt:e}): {e}"))?;
        if c.command().outcome().is_ok() {
            tally.ok += 1;
        } else {
            tally.stopped += 1;
        }
    }
    Ok(tally)
}

/// The invariant of the cycle just run.
pub fn check_cycle(c: &mut Controller) -> Result<(), String> {
    let command = c.command();
    if let Some(v) = command.x().iter().find(|v| !v.is_finite()) {
        return Err(format!("a non-finite command entry {v}"));
    }
    let outcome = command.outcome();
    if !outcome.is_ok() {
        if command.x().iter().any(|&v| v != 0.0) {
            return Err(format!(
                "{outcome} but the command is not zero: {:?}",
                command.x()
            ));
        }
        let named = match outcome {
            CycleStatus::FixtureFailed { fixture, .. } => FIXTURES.contains(&&**fixture),
            CycleStatus::InvalidPeriod => true,
            CycleStatus::SolverFailed(s) => {
                let conflicting = command.report().fixtures().next().is_some();
                conflicting || !s.is_infeasible()
            }
            _ => false,
        };
        if !named {
            return Err(format!(
                "{outcome} names no culprit (report: {:?})",
                command.report()
            ));
        }
        return Ok(());
    }
    let x: Vec<f64> = command.x().to_vec();
    let slacks: Vec<f64> = command.slacks().to_vec();
    let objective = command.objective();
    let second_solve = command.report().blocked_recoveries().len() >= 2;
    let problem = c.to_problem().map_err(|e| format!("to_problem: {e}"))?;
    if second_solve {
        // The controller solved once more to name the fixtures that block each other: the optimizer's
        // solution is that solve's, the command the cycle's first solve's (its x and slacks), which must
        // hold the cycle's tableau (the slack limits are restored after the second solve).
        let z = faer::Col::from_fn(x.len() + slacks.len(), |i| {
            if i < x.len() {
                x[i]
            } else {
                slacks[i - x.len()]
            }
        });
        if !objective.is_finite() {
            return Err(format!("ok with the objective {objective}"));
        }
        return rows_hold(problem.as_ref(), z.as_ref())
            .map_err(|e| format!("ok (blocked recoveries) but the tableau does not hold: {e}"));
    }
    let solution = c.optimizer().solution();
    let z = solution.x.as_ref();
    if z.nrows() < x.len() || (0..x.len()).any(|i| z[i] != x[i]) {
        return Err(format!("the command {x:?} is not the solver's x"));
    }
    if !solution.objective.is_finite() {
        return Err(format!("ok with the objective {}", solution.objective));
    }
    rows_hold(problem.as_ref(), z).map_err(|e| format!("ok but the tableau does not hold: {e}"))
}

/// Every row and bound of the tableau at z, to the tolerance of
/// [`nmr_control_optimizer::audit::audit`]: violation at most 1e-7 (||a_i|| + |b_i|) + 1e-9 ||a_i|| ||z||_inf,
/// bounds to 1e-7 (1 + |bound|). Unlike the audit, a row whose norm overflows is still checked (its
/// tolerance is then infinite only where the row's product is too).
pub fn rows_hold(p: ProblemRef<'_>, z: ColRef<'_, f64>) -> Result<(), String> {
    let zmax = (0..z.nrows()).fold(0.0f64, |a, j| a.max(z[j].abs()));
    let check = |m: MatRef<'_, f64>, rhs: ColRef<'_, f64>, kind: &str, eq: bool| {
        for i in 0..m.nrows() {
            let r = (0..m.ncols()).map(|j| m[(i, j)] * z[j]).sum::<f64>() - rhs[i];
            let violation = if eq { r.abs() } else { -r };
            let big = (0..m.ncols()).fold(0.0f64, |a, j| a.max(m[(i, j)].abs()));
            let na = if big > 0.0 {
                big * (0..m.ncols())
                    .map(|j| (m[(i, j)] / big).powi(2))
                    .sum::<f64>()
                    .sqrt()
            } else {
                0.0
            };
            let size = if zmax == 0.0 { 0.0 } else { 1e-9 * na * zmax };
            let allowed = 1e-7 * (na + rhs[i].abs()) + size;
            if violation.is_nan() || violation > allowed {
                return Err(format!(
                    "{kind} row {i}: violation {violation:e} > allowed {allowed:e}"
                ));
            }
        }
        Ok(())
    };
    check(p.a, p.b, "inequality", false)?;
    check(p.e, p.f, "equality", true)?;
    for j in 0..z.nrows() {
        let (lo, up) = (p.lower[j], p.upper[j]);
        if z[j] < lo - 1e-7 * (1.0 + lo.abs()) || z[j] > up + 1e-7 * (1.0 + up.abs()) {
            return Err(format!("bound of z[{j}] = {:e}: [{lo:e}, {up:e}]", z[j]));
        }
    }
    Ok(())
}
