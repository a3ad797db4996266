//! The guidance fixtures do not allocate in `size` / `update_data` after set-up: a counting global
//! allocator (per thread) around the filling passes of many cycles, with the state moving between cycles.
mod common;

use common::{ArmState, Q_HOME};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use nmr_control_optimizer::ControlOptimizer;
use saw_controllers::fixtures::CartesianVelocity;
use saw_controllers::fixtures::Damping;
use saw_controllers::fixtures::FixOrientation;
use saw_controllers::fixtures::JointPosition;
use saw_controllers::fixtures::JointVelocity;
use saw_controllers::fixtures::SensorCompliance;
use saw_controllers::fixtures::StayOnAxis;
use saw_controllers::fixtures::{CartesianRows, Follow};
use saw_controllers::{Context, Fixture, Mode, SensorValue};

#[path = "support/counting.rs"]
mod counting;

use counting::counted;

#[global_allocator]
static GLOBAL: counting::Counting = counting::Counting;

/// The filling passes of one cycle (no solve: the solver's allocation is the optimizer's business).
fn fill(opt: &mut ControlOptimizer, fixtures: &mut [Box<dyn Fixture>], ctx: &Context<'_>) {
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

#[test]
fn filling_the_guidance_fixtures_does_not_allocate() {
    let mut arm = ArmState::new(&Q_HOME);
    arm.state
        .add_offset_kinematics("tool", "flange", Isometry3::translation(0.0, 0.0, 0.1))
        .unwrap();
    let ft = arm.state.add_sensor(SensorValue::new("ft", 6)).unwrap();
    let goal = Isometry3::translation(0.4, 0.1, 0.5);
    let mut twist = CartesianVelocity::new("tool", CartesianRows::Full);
    twist
        .set_twist(Vector3::x() * 0.1, Vector3::zeros())
        .unwrap();
    let mut fixtures: Vec<Box<dyn Fixture>> = vec![
        Box::new(
            Follow::to_pose("flange", goal, CartesianRows::Full)
                .unwrap()
                .with_max_step(0.01, 0.1)
                .unwrap(),
        ),
        Box::new(twist),
        Box::new(JointPosition::for_joints("arm", &[0, 3], &[0.1, -1.5]).unwrap()),
        Box::new(JointVelocity::new("arm", &[0.1; 7]).unwrap()),
        Box::new(Damping::for_joint_state("arm", 0.01).unwrap()),
        Box::new(StayOnAxis::new("tool", Vector3::new(0.4, 0.0, 0.3), Vector3::z()).unwrap()),
        Box::new(FixOrientation::new("flange", UnitQuaternion::identity()).unwrap()),
        Box::new(FixOrientation::align_axis("tool", Vector3::z(), -Vector3::z()).unwrap()),
        Box::new(
            SensorCompliance::new(
                "tool",
                "ft",
                CartesianRows::Full,
                &[0.01, 0.01, 0.01, 0.1, 0.1, 0.1],
            )
            .unwrap()
            .with_guidance(Vector3::y(), 0.02, 0.001)
            .unwrap(),
        ),
    ];
    for f in fixtures.iter_mut() {
        f.initialize(&arm.state).unwrap();
    }
    let mut opt = ControlOptimizer::new(7);
    // Set-up cycle (sizes the tableau).
    fill(
        &mut opt,
        &mut fixtures,
        &Context {
            state: &arm.state,
            mode: Mode::JointVelocity,
            dt: 0.01,
        },
    );
    let mut total = 0;
    for c in 0..20 {
        let mut q = Q_HOME;
        q[c % 7] += 0.01 * c as f64;
        arm.set_q(&q);
        arm.state
            .sensor_mut(ft)
            .set_values(&[c as f64, 1.0, -2.0, 0.1, 0.0, 0.2]);
        let mode = if c % 2 == 0 {
            Mode::JointIncrement
        } else {
            Mode::JointVelocity
        };
        let ctx = Context {
            state: &arm.state,
            mode,
            dt: 0.01,
        };
        total += counted(|| fill(&mut opt, &mut fixtures, &ctx)).1;
        assert!(opt.objective_vector().iter().all(|v| v.is_finite()));
    }
    assert_eq!(total, 0, "allocations while filling");
    // The counter works.
    let (v, n): (Vec<f64>, usize) = counted(|| (0..3).map(f64::from).collect());
    assert!(n > 0 && v.len() == 3);
}
