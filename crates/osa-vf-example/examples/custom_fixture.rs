//! A fixture of your own, written with the kit, on the simulated Panda in a loop:
//! `cargo run -p osa-vf-example --example custom_fixture`.
//!
//! `Ceiling` keeps the tool under a bowl-shaped ceiling z = z0 + c |p_xy - centre|^2 (a curved cover over a
//! work area): one damper row, built from the kit's pieces (a kinematics handle, the damper parameters and
//! their builders, the damper rows and the recovery rule). Library fixtures do the rest: `Follow` pulls the
//! tool toward a target that circles *above* the ceiling, `Damping` resolves the redundancy, `JointLimits`
//! and `JointVelocityLimits` keep the arm within its range and speeds. Every 100 cycles the program prints
//! the ceiling's clearance; the tool slides along the ceiling and never crosses it.
//!
//! `tests/custom_fixture.rs` runs the same loop ([`run`]) and asserts on it.

use nalgebra::{Isometry3, Matrix6xX, Vector3};
use osa_vf_example::Robot;
use saw_controllers::fixtures::kit::{
    CARTESIAN_RECOVERY_RATE, DamperParameters, DamperRows, KinematicsHandle, any_inside,
    check_inequality_rows,
};
use saw_controllers::fixtures::{CartesianRows, Damping, Follow, JointLimits, JointVelocityLimits};
use saw_controllers::geometry::set_linear_row;
use saw_controllers::{
    Block, BlockSize, Context, Controller, Error, Fixture, JointState, Kinematics, Mode, Reads,
    Region, State,
};

/// Keeps the origin p of a kinematics under the ceiling z = z0 + c ((p_x - a_x)^2 + (p_y - a_y)^2).
///
/// Gap (vertical clearance minus the margin m): g = z0 + c r^2 - p_z - m with r^2 = (p_x - a_x)^2 +
/// (p_y - a_y)^2; its gradient n = (2 c (p_x - a_x), 2 c (p_y - a_y), -1). g is convex in p (c >= 0), so
/// g(p + D) >= g + n . D: the damper row `s n^T J_p x >= -gain g` is conservative, and the kit's recovery
/// rule takes over when the tool starts inside the margin band.
pub struct Ceiling {
    kinematics: KinematicsHandle,
    apex: Vector3<f64>,
    curvature: f64,
    damper: DamperParameters,
    clearance: Option<f64>,
}

impl Ceiling {
    /// The ceiling through `apex` (its lowest point), rising by `curvature` (1/m, >= 0) times the squared
    /// horizontal distance, over the origin of kinematics `kinematics`.
    pub fn new(kinematics: &str, apex: Vector3<f64>, curvature: f64) -> Result<Self, Error> {
        if !(curvature.is_finite() && curvature >= 0.0) {
            return Err(saw_controllers::fixtures::kit::invalid(
                "Ceiling",
                "curvature",
                "must be finite and >= 0",
            ));
        }
        Ok(Ceiling {
            kinematics: KinematicsHandle::new(kinematics),
            apex: saw_controllers::fixtures::kit::check_vector("Ceiling", "apex", &apex)?,
            curvature,
            damper: DamperParameters::new("Ceiling", CARTESIAN_RECOVERY_RATE)?,
            clearance: None,
        })
    }

    /// The vertical clearance under the ceiling (positive below it) and its gradient in p.
    fn clearance_at(&self, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        let (dx, dy) = (p.x - self.apex.x, p.y - self.apex.y);
        let height = self.apex.z + self.curvature * (dx * dx + dy * dy);
        let gradient = Vector3::new(2.0 * self.curvature * dx, 2.0 * self.curvature * dy, -1.0);
        (height - p.z, gradient)
    }
}

// with_gain, with_margin, with_slack and with_recovery_rate, checked as every library fixture's.
saw_controllers::damper_builders!(Ceiling, damper, "m": gain, margin, recovery_rate);

impl Fixture for Ceiling {
    fn initialize(&mut self, state: &State) -> Result<(), Error> {
        self.kinematics.initialize(state)
    }

    fn reads(&self) -> Reads<'_> {
        self.kinematics.reads()
    }

    fn size(&self, state: &State) -> BlockSize {
        // The recovery slack only in a cycle that starts inside the margin band.
        let inside = self
            .kinematics
            .peek_point(state)
            .is_some_and(|p| any_inside([self.clearance_at(&p).0 - self.damper.margin()]));
        BlockSize::inequality(1).with_slacks(DamperRows::slacks(0, inside))
    }

    fn update_data(&mut self, ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        let (kin, p) = self
            .kinematics
            .point(ctx.state, block.inequality.x.ncols())?;
        check_inequality_rows(block, 1)?;
        let (clearance, gradient) = self.clearance_at(&p);
        self.clearance = Some(clearance);
        // The coefficients s n^T J_p on x; the kit writes the right-hand side (and the recovery slack).
        set_linear_row(
            &mut block.inequality,
            0,
            &gradient,
            &kin.jacobian,
            ctx.increment_scale(),
        );
        self.damper.rows(block, ctx.dt, 0, 0.0).set(
            &mut block.inequality,
            0,
            clearance - self.damper.margin(),
        );
        Ok(())
    }

    fn recovery_slack(&self, size: BlockSize) -> Option<usize> {
        DamperRows::recovery_slack(size, 0)
    }
}

impl Region for Ceiling {
    fn clearance(&self) -> Option<f64> {
        self.clearance
    }
}

/// What one run saw.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Cycles run.
    pub cycles: usize,
    /// Cycles whose status was not OK (their command is no motion).
    pub failed_cycles: usize,
    /// The smallest clearance under the ceiling (m), from the tool's forward kinematics after each cycle.
    pub min_clearance: f64,
    /// The clearance every 100 cycles: (cycle, clearance in m).
    pub samples: Vec<(usize, f64)>,
    /// The tool's largest Cartesian speed (m/s).
    pub max_speed: f64,
}

/// The joint positions the loop starts from (the example scenarios' home posture).
pub const HOME: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

/// Runs `cycles` cycles of `dt` seconds: the ceiling 2 cm above the tool, the target circling 4 cm above
/// the tool's start (through the ceiling), the library fixtures as in the module's doc.
pub fn run(cycles: usize, dt: f64) -> Result<Summary, Box<dyn std::error::Error>> {
    let robot = Robot::panda();
    let n = robot.dof();
    let mut q = HOME.to_vec();
    let mut frame = Isometry3::identity();
    let mut jacobian = Matrix6xX::zeros(n);
    robot.forward_kinematics(&q, &mut frame, &mut jacobian)?;
    let (start, rotation) = (frame.translation.vector, frame.rotation);

    let mut state = State::new();
    state.add_joint_state(JointState::new("arm", n))?;
    let tool = state.add_kinematics(Kinematics::new("tool", "arm", n))?;
    let arm = state.joint_state_id("arm")?;
    let write_state = |state: &mut State, q: &[f64], frame: &Isometry3<f64>, j: &Matrix6xX<f64>| {
        state.joint_state_mut(arm).positions.copy_from_slice(q);
        let k = state.kinematics_mut(tool);
        k.frame = *frame;
        k.jacobian.copy_from(j);
    };
    write_state(&mut state, &q, &frame, &jacobian);

    let mut controller = Controller::new(n, Mode::JointIncrement, state);
    let apex = start + Vector3::new(0.0, 0.0, 0.02);
    let ceiling = Ceiling::new("tool", apex, 2.0)?
        .with_margin(0.002)?
        .with_gain(0.5)?;
    controller.add("ceiling", ceiling)?;
    let target = |t: f64| {
        let w = 2.0 * std::f64::consts::PI / 4.0; // one turn in 4 s
        let p = start + Vector3::new(0.05 * (w * t).sin(), 0.05 * (1.0 - (w * t).cos()), 0.04);
        Isometry3::from_parts(p.into(), rotation)
    };
    controller.add(
        "follow",
        Follow::to_pose("tool", target(0.0), CartesianRows::Linear)?,
    )?;
    controller.add("damping", Damping::new(n, 0.01)?)?;
    let lower: Vec<f64> = robot.joints().iter().map(|j| j.lower).collect();
    let upper: Vec<f64> = robot.joints().iter().map(|j| j.upper).collect();
    controller.add(
        "joint limits",
        JointLimits::new("arm", &lower, &upper)?.with_margin(0.05)?,
    )?;
    let v_max: Vec<f64> = robot.joints().iter().map(|j| j.velocity).collect();
    controller.add("joint speeds", JointVelocityLimits::new("arm", &v_max)?)?;

    let clearance_of = |controller: &Controller, p: &Vector3<f64>| {
        let ceiling: &Ceiling = controller.get("ceiling").expect("the ceiling was added");
        ceiling.clearance_at(p).0
    };
    let mut summary = Summary {
        cycles,
        failed_cycles: 0,
        min_clearance: clearance_of(&controller, &start),
        samples: Vec::new(),
        max_speed: 0.0,
    };
    for k in 0..cycles {
        let t = k as f64 * dt;
        if let Some(follow) = controller.get_mut::<Follow>("follow") {
            follow.set_target(target(t))?;
        }
        let command = controller.step(dt);
        if !command.outcome().is_ok() {
            summary.failed_cycles += 1;
        }
        let before = frame.translation.vector;
        for (qj, dq) in q.iter_mut().zip(command.joint_increments()) {
            *qj += dq;
        }
        robot.forward_kinematics(&q, &mut frame, &mut jacobian)?;
        write_state(controller.state_mut(), &q, &frame, &jacobian);
        let p = frame.translation.vector;
        summary.max_speed = summary.max_speed.max((p - before).norm() / dt);
        let clearance = clearance_of(&controller, &p);
        summary.min_clearance = summary.min_clearance.min(clearance);
        if (k + 1) % 100 == 0 {
            summary.samples.push((k + 1, clearance));
        }
    }
    Ok(summary)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dt = 0.005;
    let summary = run(2000, dt)?;
    println!("cycle   ceiling clearance (mm)");
    for (cycle, clearance) in &summary.samples {
        println!("{cycle:5}   {:8.3}", clearance * 1e3);
    }
    println!(
        "{} cycles of {} ms: {} not OK, closest {:.3} mm under the ceiling, fastest {:.3} m/s",
        summary.cycles,
        dt * 1e3,
        summary.failed_cycles,
        summary.min_clearance * 1e3,
        summary.max_speed
    );
    Ok(())
}
