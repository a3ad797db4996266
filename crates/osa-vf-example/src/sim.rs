//! The simulation loop: a kinematic Panda (q += dq every cycle) under a [`Controller`] built from a
//! [`Scenario`], with the operator's target and hand driven along their paths.
//!
//! One cycle at time t = k dt:
//! 1. the target kinematics is set to the target path at t, the force sensor to the hand spring's force;
//! 2. the boundary distances and the tracking error are measured on the current state;
//! 3. `controller.step(dt)` fills and solves the tableau (the only part that is timed: the whole step, and
//!    the command's own fill and solve times);
//! 4. the command is applied: dq = x (increment mode) or x dt (velocity mode), q += dq, q' = dq / dt; a
//!    failed cycle's command is x = 0, so the arm holds still;
//! 5. forward kinematics and the Jacobian of the flange are recomputed in place, then the offsets (the tool).

use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use nmr_control_optimizer::{BackendKind, Settings};
use saw_controllers::{
    Controller, CycleStatus, JointState, JointStateId, Kinematics, KinematicsId, Mode, SensorId,
    SensorValue, State,
};

use crate::Error;
use crate::boundary::Boundary;
use crate::robot::Robot;
use crate::scenario::{MAX_CYCLES, ModeSpec, Scenario};

/// What to run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Cycles to run (default: the scenario's).
    pub cycles: Option<usize>,
    /// The solver backend (default: the optimizer's default, the native active-set solver).
    pub backend: Option<BackendKind>,
}

/// One cycle's record (the CSV log's row).
#[derive(Debug, Clone, Copy)]
pub struct CycleRecord {
    /// Time (s) at the start of the cycle.
    pub t: f64,
    /// The tool point.
    pub tool: [f64; 3],
    /// The target (or hand) point, if the scenario has one.
    pub target: Option<[f64; 3]>,
    /// |tool - target|.
    pub tracking_error: f64,
    /// Tracking is judged this cycle (the target has been admissible for the settle time).
    pub judged: bool,
    /// The force sensor's (fx, fy, fz).
    pub force: [f64; 3],
    /// How the cycle ended (a label: "OK", "INEQ_CONTRADICTION", "FIXTURE_FAILED", ...).
    pub status: &'static str,
    /// Solver iterations.
    pub iterations: usize,
    /// Time spent in `Controller::step` (fill + solve), in microseconds.
    pub step_us: f64,
    /// Of which the fill part (state checks, every fixture's rows and their checks; `Command::fill_time`).
    pub fill_us: f64,
    /// Of which the solve (`Command::solve_time`; 0 when the cycle failed before solving).
    pub solve_us: f64,
}

/// A failed cycle, for the failure report.
#[derive(Debug, Clone)]
pub struct Failure {
    /// The cycle.
    pub cycle: usize,
    /// Why (the controller's outcome).
    pub why: String,
    /// The fixtures named by the report (conflicting rows) or the failing fixture.
    pub fixtures: Vec<String>,
    /// The command of that cycle (x = 0 on a safe stop).
    pub command: Vec<f64>,
}

/// The result of a run: every cycle's record, the boundary distances, and the failures seen.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The scenario's name.
    pub name: String,
    /// Its description.
    pub description: String,
    /// Period (s).
    pub dt: f64,
    /// Which plane the path plot shows.
    pub plot_plane: String,
    /// The boundaries' names, in column order of [`distances`](Self::distances).
    pub boundaries: Vec<String>,
    /// The boundaries themselves (geometry and units), in the same order.
    pub boundary_shapes: Vec<Boundary>,
    /// What the records' `target` is: `"target"` (the operator's target path), `"hand"` (the hand that
    /// pushes the tool through the spring) or `None` (neither).
    pub goal: Option<&'static str>,
    /// Per cycle, per boundary: the signed distance (positive: allowed), row-major (cycles x boundaries).
    pub distances: Vec<f64>,
    /// Per cycle, per boundary: the size of the force its fixture exerted in that cycle
    /// ([`Boundary::fixture_force`], in [`Boundary::force_unit`]); NaN for a boundary without a region
    /// fixture. Row-major (cycles x boundaries), as `distances`.
    pub forces: Vec<f64>,
    /// Per cycle.
    pub records: Vec<CycleRecord>,
    /// The first failed cycles (at most 5 kept) and the number of failed cycles.
    pub failures: Vec<Failure>,
    /// Number of cycles that failed safe.
    pub failed_cycles: usize,
    /// Every fixture a failure report named, each once.
    pub named_fixtures: Vec<String>,
    /// Number of OK cycles in which some fixture's recovery was blocked (it is inside its margin band and
    /// the other hard rows grant none of its push-out: the tool holds still).
    pub blocked_cycles: usize,
    /// Every fixture whose recovery was blocked, each once.
    pub blocked_fixtures: Vec<String>,
    /// Every fixture named as holding a blocked recovery (the certificate of the push-outs made hard, in
    /// cycles with two or more blocked recoveries), each once.
    pub holding_fixtures: Vec<String>,
    /// The final joint positions.
    pub final_q: Vec<f64>,
}

impl RunResult {
    /// The distance of boundary `b` at cycle `k`.
    pub fn distance(&self, k: usize, b: usize) -> f64 {
        self.distances[k * self.boundaries.len() + b]
    }

    /// The worst violation (the most negative distance, as a positive number; 0 if never crossed) and the
    /// boundary's name.
    pub fn worst_violation(&self) -> (f64, Option<&str>) {
        let nb = self.boundaries.len();
        let mut worst = (0.0, None);
        for (i, d) in self.distances.iter().enumerate() {
            if -d > worst.0 {
                worst = (-d, Some(self.boundaries[i % nb].as_str()));
            }
        }
        worst
    }

    /// The force of boundary `b`'s fixture at cycle `k` (NaN without a region fixture).
    pub fn force(&self, k: usize, b: usize) -> f64 {
        self.forces[k * self.boundaries.len() + b]
    }

    /// The largest force of boundary `b`'s fixture over the run, or `None` without a region fixture.
    pub fn peak_force(&self, b: usize) -> Option<f64> {
        (0..self.records.len())
            .map(|k| self.force(k, b))
            .filter(|f| !f.is_nan())
            .reduce(f64::max)
    }

    /// The smallest distance to boundary `b` over the run.
    pub fn min_distance(&self, b: usize) -> f64 {
        (0..self.records.len())
            .map(|k| self.distance(k, b))
            .fold(f64::INFINITY, f64::min)
    }
}

/// The status label of a cycle.
pub fn status_label(outcome: &CycleStatus) -> &'static str {
    match outcome {
        CycleStatus::Ok => "OK",
        CycleStatus::SolverFailed(s) => s.cisst_name(),
        CycleStatus::FixtureFailed { .. } => "FIXTURE_FAILED",
        CycleStatus::OptimizerMisuse(_) => "OPTIMIZER_MISUSE",
        CycleStatus::InvalidPeriod => "INVALID_PERIOD",
        CycleStatus::NonFiniteSolution => "NON_FINITE",
        _ => "OTHER",
    }
}

/// The ids of the state objects the simulation updates.
struct Ids {
    joints: JointStateId,
    flange: KinematicsId,
    tool: KinematicsId,
    target: KinematicsId,
    force: SensorId,
}

fn build_state(scenario: &Scenario, robot: &Robot) -> Result<(State, Ids), Error> {
    let n = robot.dof();
    let mut state = State::new();
    let joints = state.add_joint_state(JointState::new("arm", n))?;
    let flange = state.add_kinematics(Kinematics::new("flange", "arm", n))?;
    let [x, y, z] = scenario.tool.offset;
    let [r, p, w] = scenario.tool.rpy;
    let offset = Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, w),
    );
    let tool = state.add_offset_kinematics("tool", "flange", offset)?;
    let target = state.add_kinematics(Kinematics::new("target", "arm", n))?;
    let force = state.add_sensor(SensorValue::new("force", 6))?;
    Ok((
        state,
        Ids {
            joints,
            flange,
            tool,
            target,
            force,
        },
    ))
}

fn set_q(
    state: &mut State,
    ids: &Ids,
    robot: &Robot,
    q: &[f64],
    qdot: &[f64],
) -> Result<(), Error> {
    let js = state.joint_state_mut(ids.joints);
    js.set_positions(q);
    js.set_velocities(qdot);
    let k = state.kinematics_mut(ids.flange);
    robot.forward_kinematics(q, &mut k.frame, &mut k.jacobian)?;
    state.update_offsets();
    Ok(())
}

/// How far past its URDF limits a joint may start (rad): a start past a limit is a legitimate test of the
/// fixtures' recovery, a start half a turn or more beyond it is a typing error.
pub const INITIAL_Q_BEYOND_LIMITS: f64 = std::f64::consts::PI;

fn check_initial_q(scenario: &Scenario, robot: &Robot) -> Result<(), Error> {
    for (j, (q, joint)) in scenario.initial_q.iter().zip(robot.joints()).enumerate() {
        let (lo, hi) = (
            joint.lower - INITIAL_Q_BEYOND_LIMITS,
            joint.upper + INITIAL_Q_BEYOND_LIMITS,
        );
        if !(lo..=hi).contains(q) {
            return Err(Error::Scenario {
                scenario: scenario.name.clone(),
                fixture: None,
                field: Some(format!("initial_q[{j}]")),
                message: format!(
                    "{} rad is more than pi past {}'s limits [{}, {}]",
                    crate::report::short(*q),
                    joint.name,
                    crate::report::short(joint.lower),
                    crate::report::short(joint.upper)
                ),
            });
        }
    }
    Ok(())
}

/// One simulated arm under its scenario's controller, a cycle at a time: the loop of [`run_scenario`]
/// without the records, for benchmarks and for callers that drive the cycles themselves.
///
/// A cycle is [`set_inputs`](Self::set_inputs) (the operator's target and hand at the current time),
/// [`step`](Self::step) (`Controller::step`, timed) and [`apply`](Self::apply) (q += dq, forward kinematics,
/// next cycle); [`advance`](Self::advance) runs whole cycles. After set-up a cycle does not allocate.
pub struct Simulation<'a> {
    scenario: &'a Scenario,
    robot: Robot,
    controller: Controller,
    ids: Ids,
    mode: Mode,
    tool_rotation: UnitQuaternion<f64>,
    q: Vec<f64>,
    qdot: Vec<f64>,
    dq: Vec<f64>,
    cycle: usize,
}

/// What the operator does in one cycle ([`Simulation::set_inputs`]).
#[derive(Debug, Clone, Copy)]
pub struct Inputs {
    /// The tool's frame at the start of the cycle.
    pub tool: Isometry3<f64>,
    /// The target point, if the scenario has a target path.
    pub target: Option<[f64; 3]>,
    /// The hand point, if the scenario has a hand.
    pub hand: Option<[f64; 3]>,
    /// The hand spring's force (fx, fy, fz) on the force sensor.
    pub force: [f64; 3],
}

/// The joints and the cycle of a [`Simulation`], to [`restore`](Simulation::restore) later.
#[derive(Debug, Clone)]
pub struct Snapshot {
    cycle: usize,
    q: Vec<f64>,
    qdot: Vec<f64>,
}

impl Snapshot {
    /// The cycle it was taken at.
    pub fn cycle(&self) -> usize {
        self.cycle
    }
}

impl<'a> Simulation<'a> {
    /// The Panda at the scenario's initial posture under the scenario's controller (its fixtures added as
    /// [`build::add_fixtures`](crate::build::add_fixtures) does), at cycle 0.
    pub fn new(scenario: &'a Scenario, options: &RunOptions) -> Result<Self, Error> {
        let robot = Robot::panda();
        let n = robot.dof();
        if scenario.initial_q.len() != n {
            return Err(Error::Scenario {
                scenario: scenario.name.clone(),
                fixture: None,
                field: Some("initial_q".into()),
                message: format!(
                    "expected {n} joint positions, found {}",
                    scenario.initial_q.len()
                ),
            });
        }
        check_initial_q(scenario, &robot)?;
        let mode = match scenario.mode {
            ModeSpec::Increment => Mode::JointIncrement,
            ModeSpec::Velocity => Mode::JointVelocity,
        };
        let (mut state, ids) = build_state(scenario, &robot)?;
        let q = scenario.initial_q.clone();
        let qdot = vec![0.0; n];
        set_q(&mut state, &ids, &robot, &q, &qdot)?;
        let tool_rotation = state.kinematics(ids.tool).frame.rotation;
        let mut settings = Settings::default();
        if let Some(b) = options.backend {
            settings.backend = b;
        }
        let mut controller = Controller::with_settings(n, mode, state, settings)?;
        crate::build::add_fixtures(&mut controller, scenario, &robot)?;
        Ok(Simulation {
            scenario,
            robot,
            controller,
            ids,
            mode,
            tool_rotation,
            q,
            qdot,
            dq: vec![0.0; n],
            cycle: 0,
        })
    }

    /// The scenario.
    pub fn scenario(&self) -> &'a Scenario {
        self.scenario
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The controller (its state, its fixtures, its last command).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The controller, mutably.
    pub fn controller_mut(&mut self) -> &mut Controller {
        &mut self.controller
    }

    /// The cycle about to run (k: the cycle's time is k dt).
    pub fn cycle(&self) -> usize {
        self.cycle
    }

    /// The joint positions.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// The joint velocities (the last increment over dt).
    pub fn qdot(&self) -> &[f64] {
        &self.qdot
    }

    /// Step 1 of a cycle: sets the target kinematics to the target path and the force sensor to the hand
    /// spring's force at the current cycle's time, and returns what was set.
    pub fn set_inputs(&mut self) -> Inputs {
        let t = self.cycle as f64 * self.scenario.dt;
        let state = self.controller.state_mut();
        let tool = state.kinematics(self.ids.tool).frame;
        let p = tool.translation.vector;
        let target = self.scenario.target.as_ref().map(|path| path.at(t));
        if let Some(pt) = target {
            let tk = state.kinematics_mut(self.ids.target);
            tk.frame =
                Isometry3::from_parts(Translation3::new(pt[0], pt[1], pt[2]), self.tool_rotation);
        }
        let mut force = [0.0; 3];
        let hand = self.scenario.hand.as_ref().map(|h| {
            let hp = h.path.at(t);
            let mut f = (Vector3::new(hp[0], hp[1], hp[2]) - p) * h.stiffness;
            if f.norm() > h.max_force {
                f *= h.max_force / f.norm();
            }
            force = [f.x, f.y, f.z];
            hp
        });
        state
            .sensor_mut(self.ids.force)
            .set_values(&[force[0], force[1], force[2], 0.0, 0.0, 0.0]);
        Inputs {
            tool,
            target,
            hand,
            force,
        }
    }

    /// Step 3 of a cycle: `Controller::step(dt)` (fill and solve), timed; returns its wall time. The command
    /// is [`controller().command()`](Controller::command) (with its own fill and solve times).
    pub fn step(&mut self) -> Duration {
        let dt = self.scenario.dt;
        let start = Instant::now();
        let command = self.controller.step(dt);
        let elapsed = start.elapsed();
        let scale = match self.mode {
            Mode::JointIncrement => 1.0,
            Mode::JointVelocity => dt,
        };
        for (d, x) in self.dq.iter_mut().zip(command.x()) {
            *d = x * scale;
        }
        elapsed
    }

    /// Steps 4 and 5 of a cycle: applies the last command (q += dq, q' = dq / dt; a safe stop's dq is 0),
    /// recomputes the flange's kinematics and the tool's, and moves on to the next cycle.
    pub fn apply(&mut self) -> Result<(), Error> {
        let dt = self.scenario.dt;
        for j in 0..self.q.len() {
            self.q[j] += self.dq[j];
            self.qdot[j] = self.dq[j] / dt;
        }
        set_q(
            self.controller.state_mut(),
            &self.ids,
            &self.robot,
            &self.q,
            &self.qdot,
        )?;
        self.cycle += 1;
        Ok(())
    }

    /// Runs `cycles` whole cycles (inputs, step, apply).
    pub fn advance(&mut self, cycles: usize) -> Result<(), Error> {
        for _ in 0..cycles {
            self.set_inputs();
            self.step();
            self.apply()?;
        }
        Ok(())
    }

    /// The current joints and cycle.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            cycle: self.cycle,
            q: self.q.clone(),
            qdot: self.qdot.clone(),
        }
    }

    /// Goes back to a snapshot's joints and cycle (the kinematics recomputed; the controller, its fixtures
    /// and the solver's warm start stay as they are).
    pub fn restore(&mut self, snapshot: &Snapshot) -> Result<(), Error> {
        self.q.copy_from_slice(&snapshot.q);
        self.qdot.copy_from_slice(&snapshot.qdot);
        self.cycle = snapshot.cycle;
        set_q(
            self.controller.state_mut(),
            &self.ids,
            &self.robot,
            &self.q,
            &self.qdot,
        )
    }

    /// The joint positions, consuming the simulation.
    pub fn into_q(self) -> Vec<f64> {
        self.q
    }
}

/// Runs a scenario headless and returns every cycle's record. Set-up errors (a fixture the library
/// rejects, a name that does not resolve) are `Err`; a cycle that fails is recorded, not an error.
pub fn run_scenario(scenario: &Scenario, options: &RunOptions) -> Result<RunResult, Error> {
    run_scenario_with_progress(scenario, options, |_, _| {})
}

fn us(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

/// [`run_scenario`], calling `progress(cycle, cycles)` every 100 cycles.
pub fn run_scenario_with_progress(
    scenario: &Scenario,
    options: &RunOptions,
    mut progress: impl FnMut(usize, usize),
) -> Result<RunResult, Error> {
    let cycles = options.cycles.unwrap_or(scenario.cycles);
    if cycles > MAX_CYCLES {
        return Err(Error::InvalidOption {
            option: "cycles",
            message: format!("{cycles}: at most {MAX_CYCLES} (a run keeps every cycle's record)"),
        });
    }
    let mut sim = Simulation::new(scenario, options)?;
    let dt = scenario.dt;
    let boundaries = Boundary::of(scenario, sim.robot());
    let nb = boundaries.len();
    let settle_cycles = (scenario.expect.settle / dt).round() as usize;
    let mut admissible_for = 0usize;
    let mut result = RunResult {
        name: scenario.name.clone(),
        description: scenario.description.clone(),
        dt,
        plot_plane: scenario.plot_plane.clone(),
        boundaries: boundaries.iter().map(|b| b.name.clone()).collect(),
        boundary_shapes: boundaries.clone(),
        goal: if scenario.target.is_some() {
            Some("target")
        } else if scenario.hand.is_some() {
            Some("hand")
        } else {
            None
        },
        distances: Vec::with_capacity(cycles * nb),
        forces: Vec::with_capacity(cycles * nb),
        records: Vec::with_capacity(cycles),
        failures: Vec::new(),
        failed_cycles: 0,
        named_fixtures: Vec::new(),
        blocked_cycles: 0,
        blocked_fixtures: Vec::new(),
        holding_fixtures: Vec::new(),
        final_q: Vec::new(),
    };
    for k in 0..cycles {
        let t = k as f64 * dt;
        // The operator: target and hand.
        let inputs = sim.set_inputs();
        let tool = inputs.tool;
        let p = tool.translation.vector;
        // Measure.
        for b in &boundaries {
            result
                .distances
                .push(b.distance(&tool, sim.q(), sim.qdot()));
        }
        let goal = inputs.target.or(inputs.hand);
        let (tracking_error, judged) = match goal {
            Some(g) => {
                let g = Vector3::new(g[0], g[1], g[2]);
                let ok = boundaries
                    .iter()
                    .filter(|b| b.cartesian)
                    .all(|b| b.point_distance(&g).is_none_or(|d| d >= 0.0));
                admissible_for = if ok { admissible_for + 1 } else { 0 };
                ((p - g).norm(), ok && admissible_for > settle_cycles)
            }
            None => (0.0, false),
        };
        // Fill and solve.
        let step_time = sim.step();
        for b in &boundaries {
            let force = b.fixture_force(sim.controller(), dt);
            result.forces.push(force.unwrap_or(f64::NAN));
        }
        let command = sim.controller().command();
        let status = status_label(command.outcome());
        if command.outcome().is_ok() && !command.report().blocked_recoveries().is_empty() {
            result.blocked_cycles += 1;
            // Allocates only for a name not seen before.
            let blocked = command.report().blocked_recoveries().iter();
            for name in blocked.map(|b| &*b.fixture) {
                if !result.blocked_fixtures.iter().any(|n| n == name) {
                    result.blocked_fixtures.push(name.to_string());
                }
            }
            for name in command.report().fixtures() {
                if !result.holding_fixtures.iter().any(|n| n == name) {
                    result.holding_fixtures.push(name.to_string());
                }
            }
        }
        if !command.outcome().is_ok() {
            result.failed_cycles += 1;
            // Allocates only for a name not seen before and for the first few failures.
            let failed = command.outcome().failed_fixture();
            for name in command.report().fixtures().chain(failed) {
                if !result.named_fixtures.iter().any(|n| n == name) {
                    result.named_fixtures.push(name.to_string());
                }
            }
            if result.failures.len() < 5 {
                result.failures.push(Failure {
                    cycle: k,
                    why: command.outcome().to_string(),
                    fixtures: command
                        .report()
                        .fixtures()
                        .chain(failed)
                        .map(str::to_string)
                        .collect(),
                    command: command.x().to_vec(),
                });
            }
        }
        result.records.push(CycleRecord {
            t,
            tool: [p.x, p.y, p.z],
            target: goal,
            tracking_error,
            judged,
            force: inputs.force,
            status,
            iterations: command.iterations(),
            step_us: us(step_time),
            fill_us: us(command.fill_time()),
            solve_us: us(command.solve_time()),
        });
        // Apply.
        sim.apply()?;
        if k % 100 == 0 {
            progress(k, cycles);
        }
    }
    progress(cycles, cycles);
    result.final_q = sim.into_q();
    Ok(result)
}
