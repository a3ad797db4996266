//! A steady control cycle allocates nothing: six fixtures (one reading an offset kinematics of the test
//! arm, two with slacks), the state updated in place, and fixtures toggled on and off (the toggled-back
//! sizes were seen before, so the tableau's storage is reused).
mod support;

use support::arm::{ArmState, Q_HOME, arm_kinematics};
use support::counting::counted;

use nalgebra::{DMatrix, DVector, Isometry3, Vector3};
use nmr_control_optimizer::{Block, BlockSize};
use saw_controllers::fixtures::{
    CartesianRows, Damping, Follow, JointLimits, JointVelocityLimits, Plane, Sphere,
};
use saw_controllers::{
    ConstantFixture, Context, Controller, Error, Fixture, KinematicsId, Mode, Reads, State, VfData,
    VfDataPiece,
};

#[global_allocator]
static GLOBAL: support::counting::Counting = support::counting::Counting;

/// Allocations made by `f` on this thread.
fn allocations_in(f: impl FnOnce()) -> usize {
    counted(f).1
}

/// Keeps the tool tip above a floor: z + J_z dq >= floor.
struct Floor {
    floor: f64,
    kin: Option<KinematicsId>,
}

impl Fixture for Floor {
    fn initialize(&mut self, state: &State) -> Result<(), Error> {
        self.kin = Some(state.kinematics_id("tool")?);
        Ok(())
    }
    fn size(&self, _state: &State) -> BlockSize {
        BlockSize::inequality(1)
    }
    fn update_data(&mut self, ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        let k = ctx.state.kinematics(self.kin.ok_or(Error::NotInitialized)?);
        let s = ctx.increment_scale();
        for j in 0..k.num_joints() {
            block.inequality.x[(0, j)] = s * k.jacobian[(2, j)];
        }
        block.inequality.rhs[0] = self.floor - k.position().z;
        Ok(())
    }
    fn reads(&self) -> Reads<'_> {
        Reads {
            kinematics: self.kin.as_slice(),
            ..Reads::NOTHING
        }
    }
}

fn constant(name: &str, piece: VfDataPiece, slacks: &[f64]) -> ConstantFixture {
    let mut data = VfData::new(name).with_piece(piece);
    if !slacks.is_empty() {
        let limits = vec![1.0; slacks.len()];
        data.set_slacks(slacks, &limits).unwrap();
    }
    ConstantFixture::new(data).stated_in_increments()
}

fn controller() -> (Controller, KinematicsId) {
    let mut arm = ArmState::new(&Q_HOME);
    arm.state
        .add_offset_kinematics("tool", "flange", Isometry3::translation(0.0, 0.0, 0.1))
        .unwrap();
    let flange = arm.flange;
    let z = arm
        .state
        .kinematics(arm.state.kinematics_id("tool").unwrap())
        .position()
        .z;
    let mut c = Controller::new(7, Mode::JointVelocity, arm.state);
    let damping = VfDataPiece::new()
        .with_objective(DMatrix::identity(7, 7) * 0.1, DVector::zeros(7))
        .unwrap();
    c.add("damping", constant("damping", damping, &[])).unwrap();
    let goal = VfDataPiece::new()
        .with_objective(
            DMatrix::identity(7, 7),
            DVector::from_column_slice(&[0.01, -0.02, 0.0, 0.01, 0.0, 0.02, 0.0]),
        )
        .unwrap();
    c.add("goal", constant("goal", goal, &[])).unwrap();
    let mut limits = DMatrix::zeros(14, 7);
    for j in 0..7 {
        limits[(j, j)] = 1.0;
        limits[(7 + j, j)] = -1.0;
    }
    let box_ = VfDataPiece::new()
        .with_inequality(limits, DVector::from_element(14, -0.05))
        .unwrap();
    c.add("box", constant("box", box_, &[])).unwrap();
    let soft = VfDataPiece::new()
        .with_inequality(
            DMatrix::from_row_slice(1, 7, &[1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
            DVector::from_element(1, 0.02),
        )
        .unwrap()
        .with_slack_index(0);
    c.add("soft", constant("soft", soft, &[10.0])).unwrap();
    let plane = VfDataPiece::new()
        .with_inequality(
            DMatrix::from_row_slice(
                2,
                7,
                &[
                    0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0,
                ],
            ),
            DVector::from_column_slice(&[-0.01, -0.01]),
        )
        .unwrap()
        .with_equality(
            DMatrix::from_row_slice(1, 7, &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
            DVector::from_element(1, 0.0),
        )
        .unwrap()
        .with_slack_index(1);
    c.add("plane", constant("plane", plane, &[1.0, 2.0]))
        .unwrap();
    c.add(
        "floor",
        Floor {
            floor: z - 0.01,
            kin: None,
        },
    )
    .unwrap();
    (c, flange)
}

#[test]
fn a_steady_cycle_with_six_fixtures_allocates_nothing_even_when_toggling() {
    let (mut c, flange) = controller();
    let joints = c.state().joint_state_id("arm").unwrap();
    // Precomputed arm poses to move through in place (the test arm's FK allocates).
    let qs: Vec<[f64; 7]> = (0..8)
        .map(|i| {
            let mut q = Q_HOME;
            q[0] += 0.01 * i as f64;
            q[3] -= 0.005 * i as f64;
            q
        })
        .collect();
    let poses: Vec<_> = qs.iter().map(|q| arm_kinematics(q)).collect();
    let toggled = ["soft", "box", "plane"];
    let cycle = |c: &mut Controller, i: usize| {
        let k = i % poses.len();
        c.state_mut().joint_state_mut(joints).set_positions(&qs[k]);
        let kin = c.state_mut().kinematics_mut(flange);
        kin.frame = poses[k].0;
        kin.jacobian.copy_from(&poses[k].1);
        // Every 10 cycles one fixture goes off, and 5 cycles later it comes back.
        let f = toggled[(i / 10) % toggled.len()];
        match i % 10 {
            0 => c.deactivate(f).unwrap(),
            5 => c.activate(f).unwrap(),
            _ => {}
        }
        let cmd = c.step(0.002);
        assert!(cmd.x().iter().all(|v| v.is_finite()));
        cmd.is_safe_stop()
    };
    // Warm up: a few cycles and one round of every toggle.
    for i in 0..40 {
        cycle(&mut c, i);
    }
    let mut stops = 0;
    let n = allocations_in(|| {
        for i in 40..1040 {
            stops += usize::from(cycle(&mut c, i));
        }
    });
    assert_eq!(n, 0, "{n} allocations in 1000 cycles");
    // The cycles did run to an optimum.
    assert_eq!(stops, 0, "{stops} safe stops");
}

#[test]
fn a_conflict_report_allocates_nothing() {
    let mut c = Controller::new(2, Mode::JointIncrement, State::new());
    let ge = |name: &str, a: [f64; 2], b: f64| {
        ConstantFixture::new(
            VfData::new(name).with_piece(
                VfDataPiece::new()
                    .with_inequality(
                        DMatrix::from_row_slice(1, 2, &a),
                        DVector::from_element(1, b),
                    )
                    .unwrap(),
            ),
        )
    };
    c.add("up", ge("up", [1.0, 0.0], 1.0)).unwrap();
    c.add("down", ge("down", [-1.0, 0.0], 0.0)).unwrap();
    for _ in 0..5 {
        c.step(0.01);
    }
    let mut names: Vec<&str> = c.command().report().fixtures().collect();
    names.sort();
    assert_eq!(names, ["down", "up"]);
    let n = allocations_in(|| {
        for _ in 0..100 {
            let cmd = c.step(0.01);
            assert!(cmd.is_safe_stop());
            // Reading the report's names does not allocate either.
            assert_eq!(cmd.report().fixtures().count(), 2);
        }
    });
    assert_eq!(n, 0, "{n} allocations in 100 failing cycles");
}

#[test]
fn updating_the_state_in_place_allocates_nothing() {
    let mut arm = ArmState::new(&Q_HOME);
    arm.state
        .add_offset_kinematics("tool", "flange", Isometry3::translation(0.0, 0.05, 0.1))
        .unwrap();
    let (frame, jac) = arm_kinematics(&Q_HOME);
    let joints = arm.joints;
    let flange = arm.flange;
    let n = allocations_in(|| {
        for i in 0..100 {
            let s = &mut arm.state;
            s.joint_state_mut(joints).set_positions(&Q_HOME);
            s.joint_state_mut(joints)
                .try_set_velocities(&[0.001 * i as f64; 7])
                .unwrap();
            let k = s.kinematics_mut(flange);
            k.frame = frame;
            k.jacobian.copy_from(&jac);
            s.update_offsets();
        }
    });
    assert_eq!(n, 0);
}

/// The same with six library fixtures: Follow, Damping, JointLimits (with slacks), JointVelocityLimits,
/// Plane (with a slack) and Sphere, in velocity mode on the test arm, toggling three of them.
#[test]
fn a_steady_cycle_with_six_library_fixtures_allocates_nothing_even_when_toggling() {
    let mut arm = ArmState::new(&Q_HOME);
    arm.state
        .add_offset_kinematics("tool", "flange", Isometry3::translation(0.0, 0.0, 0.1))
        .unwrap();
    let flange = arm.flange;
    let joints = arm.joints;
    let tool = arm.state.kinematics_id("tool").unwrap();
    let p = arm.state.kinematics(tool).position();
    let mut c = Controller::new(7, Mode::JointVelocity, arm.state);
    let target = Isometry3::translation(p.x + 0.05, p.y, p.z - 0.05);
    c.add(
        "follow",
        Follow::to_pose("tool", target, CartesianRows::Linear).unwrap(),
    )
    .unwrap();
    c.add("damping", Damping::new(7, 0.01).unwrap()).unwrap();
    let lower = [-2.8, -1.7, -2.8, -3.0, -2.8, -0.01, -2.8];
    let upper = [2.8, 1.7, 2.8, -0.07, 2.8, 3.7, 2.8];
    c.add(
        "joint limits",
        JointLimits::new("arm", &lower, &upper)
            .unwrap()
            .with_slack(100.0, 0.01)
            .unwrap(),
    )
    .unwrap();
    c.add(
        "velocity limits",
        JointVelocityLimits::new("arm", &[2.0; 7]).unwrap(),
    )
    .unwrap();
    c.add(
        "floor",
        Plane::new("tool", Vector3::z(), Vector3::new(0.0, 0.0, p.z - 0.2))
            .unwrap()
            .with_slack(10.0, 0.001)
            .unwrap(),
    )
    .unwrap();
    c.add(
        "workspace",
        Sphere::inside("tool", Vector3::new(p.x, p.y, p.z), 0.3).unwrap(),
    )
    .unwrap();
    let qs: Vec<[f64; 7]> = (0..8)
        .map(|i| {
            let mut q = Q_HOME;
            q[1] += 0.01 * i as f64;
            q[5] -= 0.005 * i as f64;
            q
        })
        .collect();
    let poses: Vec<_> = qs.iter().map(|q| arm_kinematics(q)).collect();
    let toggled = ["floor", "joint limits", "workspace"];
    let cycle = |c: &mut Controller, i: usize| {
        let k = i % poses.len();
        c.state_mut().joint_state_mut(joints).set_positions(&qs[k]);
        let kin = c.state_mut().kinematics_mut(flange);
        kin.frame = poses[k].0;
        kin.jacobian.copy_from(&poses[k].1);
        let f = toggled[(i / 10) % toggled.len()];
        match i % 10 {
            0 => c.deactivate(f).unwrap(),
            5 => c.activate(f).unwrap(),
            _ => {}
        }
        let cmd = c.step(0.002);
        assert!(cmd.x().iter().all(|v| v.is_finite()));
        assert!(
            !matches!(
                cmd.outcome(),
                saw_controllers::CycleStatus::FixtureFailed { .. }
            ),
            "{}",
            cmd.outcome()
        );
        cmd.is_safe_stop()
    };
    for i in 0..40 {
        cycle(&mut c, i);
    }
    let mut stops = 0;
    let n = allocations_in(|| {
        for i in 40..1040 {
            stops += usize::from(cycle(&mut c, i));
        }
    });
    assert_eq!(n, 0, "{n} allocations in 1000 cycles");
    assert_eq!(stops, 0, "{stops} safe stops");
}
