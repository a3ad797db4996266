//! The fixtures' per-cycle path (size + update_data, the real-time fill) does not allocate once they are
//! initialised: the guidance, half-space and limit, and cylinder, cone, rcm and mesh fixtures, counted with a
//! global allocator wrapper (per thread, so the tests of this binary do not count each other) over many
//! cycles with the state moving between cycles.
mod support;

use support::arm::{ArmState, Q_HOME};
use support::counting::counted;
use support::tableau::fill;

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use nmr_control_optimizer::ControlOptimizer;
use saw_controllers::fixtures::CartesianLimits;
use saw_controllers::fixtures::CartesianVelocity;
use saw_controllers::fixtures::Cone;
use saw_controllers::fixtures::Cylinder;
use saw_controllers::fixtures::Damping;
use saw_controllers::fixtures::FixOrientation;
use saw_controllers::fixtures::JointAccelerationLimits;
use saw_controllers::fixtures::JointLimits;
use saw_controllers::fixtures::JointPosition;
use saw_controllers::fixtures::JointVelocity;
use saw_controllers::fixtures::JointVelocityLimits;
use saw_controllers::fixtures::MeshForbiddenRegion;
use saw_controllers::fixtures::Plane;
use saw_controllers::fixtures::Polytope;
use saw_controllers::fixtures::Rcm;
use saw_controllers::fixtures::SensorCompliance;
use saw_controllers::fixtures::Sphere;
use saw_controllers::fixtures::StayOnAxis;
use saw_controllers::fixtures::{CartesianRows, Follow};
use saw_controllers::{Context, Fixture, Mode, SensorValue};

#[global_allocator]
static GLOBAL: support::counting::Counting = support::counting::Counting;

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
    let mut boxed: Vec<Box<dyn Fixture>> = vec![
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
    for f in boxed.iter_mut() {
        f.initialize(&arm.state).unwrap();
    }
    let mut opt = ControlOptimizer::new(7);
    let mut fixtures: Vec<&mut dyn Fixture> = boxed
        .iter_mut()
        .map(|f| &mut **f as &mut dyn Fixture)
        .collect();
    // Set-up cycle (sizes the tableau).
    fill(
        &mut opt,
        &mut fixtures,
        &Context::new(&arm.state, Mode::JointVelocity, 0.01),
    )
    .unwrap();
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
        let ctx = Context::new(&arm.state, mode, 0.01);
        total += counted(|| fill(&mut opt, &mut fixtures, &ctx).unwrap()).1;
        assert!(opt.objective_vector().iter().all(|v| v.is_finite()));
    }
    assert_eq!(total, 0, "allocations while filling");
    // The counter works.
    let (v, n): (Vec<f64>, usize) = counted(|| (0..3).map(f64::from).collect());
    assert!(n > 0 && v.len() == 3);
}

#[test]
fn filling_the_limit_and_half_space_fixtures_does_not_allocate() {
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
        .with_slack(1.0, 0.01)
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
        .with_slack(1.0, 0.01)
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
    let mut cycle = |state: &saw_controllers::State, fixtures: &mut [&mut dyn Fixture]| {
        let ctx = Context::new(state, Mode::JointVelocity, 0.01);
        fill(&mut opt, fixtures, &ctx).unwrap();
    };
    // First cycle sizes the tableau.
    cycle(&arm.state, &mut fixtures);
    let mut q = Q_HOME;
    let mut total = 0;
    for k in 0..200 {
        q[k % 7] += 1e-3;
        arm.set_q(&q); // the test arm's forward kinematics allocates: not counted
        total += counted(|| cycle(&arm.state, &mut fixtures)).1;
    }
    assert_eq!(total, 0);
    // The counter works: an allocation while counting is seen.
    let (v, n) = counted(|| std::hint::black_box(vec![1.0f64; 3]));
    assert_eq!(v.len(), 3);
    assert!(n >= 1);
}

#[test]
fn filling_the_cylinder_cone_rcm_and_mesh_fixtures_does_not_allocate() {
    let mut arm = ArmState::new(&Q_HOME);
    arm.state
        .add_offset_kinematics("tool", "flange", Isometry3::translation(0.0, 0.0, 0.2))
        .unwrap();
    arm.set_q(&Q_HOME);
    let p = arm.state.all_kinematics()[1].position();
    let z = arm.state.all_kinematics()[1].frame.rotation * Vector3::z();
    let mut fixtures: Vec<Box<dyn Fixture>> = vec![
        Box::new(
            Cylinder::inside("tool", p, Vector3::z(), 0.05, 8)
                .unwrap()
                .with_slack(1.0, 0.01)
                .unwrap(),
        ),
        Box::new(
            Cylinder::outside("tool", p + Vector3::new(0.1, 0.0, 0.0), Vector3::z(), 0.02).unwrap(),
        ),
        Box::new(Cone::new("tool", Vector3::z(), z + Vector3::new(0.2, 0.0, 0.0), 0.5).unwrap()),
        Box::new(Rcm::new("tool", Vector3::z(), p - z * 0.1, 8, 0.001).unwrap()),
        Box::new(Rcm::exact("tool", Vector3::z(), p - z * 0.1).unwrap()),
        Box::new(
            MeshForbiddenRegion::cuboid(
                "tool",
                p + Vector3::new(0.0, 0.0, -0.06),
                Vector3::new(0.05, 0.05, 0.05),
                0.03,
            )
            .unwrap()
            .with_slack(1.0, 0.001)
            .unwrap(),
        ),
    ];
    for f in fixtures.iter_mut() {
        f.initialize(&arm.state).unwrap();
    }
    let mut opt = ControlOptimizer::new(7);
    let mut q = Q_HOME;
    let mut total_rows = 0;
    for cycle in 0..20 {
        q[0] += 0.002;
        q[3] += 0.003;
        arm.set_q(&q); // the test arm's FK allocates: outside the counted region
        let ctx = Context::new(&arm.state, Mode::JointIncrement, 0.01);
        opt.reset_indices();
        for f in fixtures.iter() {
            let (size, n) = counted(|| f.size(ctx.state));
            assert_eq!(n, 0, "cycle {cycle}: size allocated");
            opt.reserve_space(size);
        }
        opt.allocate();
        opt.reset_indices();
        for (k, f) in fixtures.iter_mut().enumerate() {
            let size = f.size(ctx.state);
            total_rows += size.inequality_rows + size.equality_rows;
            let (res, n) = counted(|| {
                let mut block = opt.block(size)?;
                f.update_data(&ctx, &mut block)
            });
            res.unwrap();
            assert_eq!(n, 0, "cycle {cycle}: fixture {k} allocated in update_data");
        }
    }
    assert!(total_rows > 20 * 20, "rows were written: {total_rows}");
    // The counter works.
    let (_, n) = counted(|| std::hint::black_box(vec![1u8; 16]));
    assert!(n >= 1);
}
