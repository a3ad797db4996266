//! The limit and half-space fixtures' per-cycle path (size + update_data) does not allocate once they are
//! initialised: counted with a global allocator wrapper over many cycles.
mod common;

use common::{ArmState, Q_HOME};
use nalgebra::{Isometry3, Vector3};
use nmr_control_optimizer::ControlOptimizer;
use saw_controllers::fixtures::CartesianLimits;
use saw_controllers::fixtures::JointAccelerationLimits;
use saw_controllers::fixtures::JointLimits;
use saw_controllers::fixtures::JointVelocityLimits;
use saw_controllers::fixtures::Plane;
use saw_controllers::fixtures::Polytope;
use saw_controllers::fixtures::Sphere;
use saw_controllers::{Context, Fixture, Mode};

#[path = "support/counting.rs"]
mod counting;

use counting::counted;

#[global_allocator]
static GLOBAL: counting::Counting = counting::Counting;

#[test]
fn filling_does_not_allocate() {
    let mut arm = ArmState::new(&Q_HOME);
    arm.state
        .add_offset_kinematics("tip", "flange", Isometry3::translation(0.0, 0.0, 0.1))
        .unwrap();
    arm.state
        .add_kinematics(saw_controllers::Kinematics::new("table", "arm", 7))
        .unwrap();
    arm.set_q(&Q_HOME);
    let p = arm
        .state
        .kinematics(arm.state.kinematics_id("tip").unwrap())
        .position();
    let mut plane = Plane::new("tip", Vector3::z(), p - Vector3::z() * 0.1)
        .unwrap()
        .with_slack(1.0, 0.01)
        .unwrap();
    let mut table_plane =
        Plane::attached("tip", "table", Vector3::z(), p - Vector3::z() * 0.1).unwrap();
    let mut poly = Polytope::aabb("tip", p - Vector3::repeat(0.2), p + Vector3::repeat(0.2))
        .unwrap()
        .with_slacks(1.0, 0.01)
        .unwrap();
    let mut ball = Sphere::outside("tip", p + Vector3::x() * 0.2, 0.05).unwrap();
    let mut ws = Sphere::inside("tip", p, 0.5).unwrap();
    let mut cart = CartesianLimits::new("tip")
        .with_motion_box(&[0, 1, 2, 3, 4, 5], &[-0.01; 6], &[0.01; 6])
        .unwrap()
        .with_position_box(p - Vector3::repeat(0.3), p + Vector3::repeat(0.3))
        .unwrap();
    let mut jl = JointLimits::new("arm", &[-2.8; 7], &[2.8; 7])
        .unwrap()
        .with_uniform_slacks(1.0, 0.01)
        .unwrap();
    let mut jv = JointVelocityLimits::new("arm", &[1.0; 7]).unwrap();
    let mut ja = JointAccelerationLimits::new("arm", &[5.0; 7], &[-2.8; 7], &[2.8; 7]).unwrap();
    let mut fixtures: [&mut dyn Fixture; 9] = [
        &mut plane,
        &mut table_plane,
        &mut poly,
        &mut ball,
        &mut ws,
        &mut cart,
        &mut jl,
        &mut jv,
        &mut ja,
    ];
    for f in fixtures.iter_mut() {
        f.initialize(&arm.state).unwrap();
    }
    arm.state.set_commanded_velocities(&[0.0; 7]);
    let mut opt = ControlOptimizer::new(7);
    let mut fill = |state: &saw_controllers::State, fixtures: &mut [&mut dyn Fixture]| {
        let ctx = Context {
            state,
            mode: Mode::JointVelocity,
            dt: 0.01,
        };
        opt.reset_indices();
        for f in fixtures.iter() {
            opt.reserve_space(f.size(state));
        }
        opt.allocate();
        opt.reset_indices();
        for f in fixtures.iter_mut() {
            let size = f.size(state);
            let mut block = opt.block(size).unwrap();
            f.update_data(&ctx, &mut block).unwrap();
        }
    };
    // First cycle sizes the tableau.
    fill(&arm.state, &mut fixtures);
    let mut q = Q_HOME;
    let mut total = 0;
    for k in 0..200 {
        q[k % 7] += 1e-3;
        arm.set_q(&q); // the test arm's forward kinematics allocates: not counted
        total += counted(|| fill(&arm.state, &mut fixtures)).1;
    }
    assert_eq!(total, 0);
    // The counter works: an allocation while counting is seen.
    let (v, n) = counted(|| std::hint::black_box(vec![1.0f64; 3]));
    assert_eq!(v.len(), 3);
    assert!(n >= 1);
}
