//! Parameter checks of the plane, polytope, sphere and limit fixtures, their errors on unknown names and a
//! bad state, and what each declares it reads.
mod support;

use support::arm::Q_HOME;
use support::damper_rows::arm;

use nalgebra::Vector3;
use nmr_control_optimizer::ControlOptimizer;
use saw_controllers::fixtures::CartesianLimits;
use saw_controllers::fixtures::JointAccelerationLimits;
use saw_controllers::fixtures::JointLimits;
use saw_controllers::fixtures::JointVelocityLimits;
use saw_controllers::fixtures::Plane;
use saw_controllers::fixtures::Polytope;
use saw_controllers::fixtures::Sphere;
use saw_controllers::{Context, Error, Fixture, Mode};

fn is_invalid<T: std::fmt::Debug>(r: Result<T, Error>) -> bool {
    matches!(r, Err(Error::InvalidParameter { .. }))
}

#[test]
fn parameters_are_validated() {
    let z = Vector3::zeros();
    let ez = Vector3::z();
    // Plane.
    assert!(is_invalid(Plane::new("tip", z, z)));
    assert!(is_invalid(Plane::new(
        "tip",
        Vector3::new(f64::NAN, 0.0, 1.0),
        z
    )));
    assert!(is_invalid(Plane::new(
        "tip",
        ez,
        Vector3::new(0.0, f64::INFINITY, 0.0)
    )));
    assert!(is_invalid(
        Plane::new("tip", ez, z).unwrap().with_margin(-0.1)
    ));
    assert!(is_invalid(Plane::new("tip", ez, z).unwrap().with_gain(0.0)));
    assert!(is_invalid(Plane::new("tip", ez, z).unwrap().with_gain(1.5)));
    assert!(is_invalid(
        Plane::new("tip", ez, z).unwrap().with_gain(f64::NAN)
    ));
    assert!(is_invalid(
        Plane::new("tip", ez, z).unwrap().with_slack(-1.0, 1.0)
    ));
    assert!(is_invalid(
        Plane::new("tip", ez, z).unwrap().with_slack(1.0, f64::NAN)
    ));
    assert!(
        Plane::new("tip", ez, z)
            .unwrap()
            .with_slack(1.0, f64::INFINITY)
            .is_ok()
    );
    let mut p = Plane::new("tip", ez, z).unwrap();
    assert!(is_invalid(p.set_plane(z, z)));
    assert_eq!(p.normal(), ez);
    // Polytope.
    assert!(is_invalid(Polytope::new("tip", &[], &[])));
    assert!(is_invalid(Polytope::new("tip", &[ez], &[1.0, 2.0])));
    assert!(is_invalid(Polytope::new("tip", &[z], &[1.0])));
    assert!(is_invalid(Polytope::new("tip", &[ez], &[f64::NAN])));
    assert!(is_invalid(Polytope::aabb(
        "tip",
        Vector3::repeat(1.0),
        Vector3::repeat(1.0)
    )));
    // Sphere.
    assert!(is_invalid(Sphere::inside("tip", z, 0.0)));
    assert!(is_invalid(Sphere::outside("tip", z, -1.0)));
    assert!(is_invalid(Sphere::outside(
        "tip",
        Vector3::repeat(f64::NAN),
        1.0
    )));
    assert!(is_invalid(
        Sphere::inside("tip", z, 1.0).unwrap().with_margin(1.0)
    ));
    assert!(
        Sphere::outside("tip", z, 1.0)
            .unwrap()
            .with_margin(1.0)
            .is_ok()
    );
    // Cartesian limits.
    let cl = || CartesianLimits::new("tip");
    assert!(is_invalid(cl().with_motion_box(&[6], &[-1.0], &[1.0])));
    assert!(is_invalid(cl().with_motion_box(
        &[0, 0],
        &[-1.0, -1.0],
        &[1.0, 1.0]
    )));
    assert!(is_invalid(cl().with_motion_box(&[0], &[0.1], &[1.0])));
    assert!(is_invalid(cl().with_motion_box(
        &[0],
        &[-1.0],
        &[f64::INFINITY]
    )));
    assert!(is_invalid(
        cl().with_position_box(Vector3::repeat(1.0), Vector3::repeat(0.0))
    ));
    assert!(is_invalid(cl().with_position_box(
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::INFINITY)
    )));
    let a = arm(&Q_HOME);
    assert!(is_invalid(cl().initialize(&a.state)));
    // Joint limits.
    assert!(is_invalid(JointLimits::new("arm", &[1.0], &[0.0])));
    assert!(is_invalid(JointLimits::new("arm", &[0.0], &[1.0, 2.0])));
    assert!(is_invalid(JointLimits::new(
        "arm",
        &[f64::NEG_INFINITY],
        &[1.0]
    )));
    let jl = || JointLimits::new("arm", &[-1.0, -1.0], &[1.0, 1.0]).unwrap();
    assert!(is_invalid(jl().with_margin(1.5)));
    assert!(is_invalid(jl().with_joints(&[1])));
    assert!(is_invalid(jl().with_joints(&[2, 2])));
    assert!(is_invalid(jl().with_row_slacks(&[1.0; 2], &[1.0; 2])));
    assert!(is_invalid(
        jl().with_row_slacks(&[1.0; 4], &[1.0, 1.0, -1.0, 1.0])
    ));
    // Velocity and acceleration limits.
    assert!(is_invalid(JointVelocityLimits::new("arm", &[0.0])));
    assert!(is_invalid(JointVelocityLimits::with_bounds(
        "arm",
        &[0.1],
        &[1.0]
    )));
    assert!(is_invalid(JointAccelerationLimits::new(
        "arm",
        &[0.0],
        &[-1.0],
        &[1.0]
    )));
    assert!(is_invalid(JointAccelerationLimits::new(
        "arm",
        &[1.0],
        &[1.0],
        &[-1.0]
    )));
    assert!(is_invalid(
        JointAccelerationLimits::new("arm", &[1.0], &[-1.0], &[1.0])
            .unwrap()
            .with_margin(2.0)
    ));
}

#[test]
fn unknown_names_and_bad_state_are_errors() {
    let mut a = arm(&Q_HOME);
    let ez = Vector3::z();
    assert!(matches!(
        Plane::new("nope", ez, Vector3::zeros()).unwrap().initialize(&a.state),
        Err(Error::UnknownKinematics(n)) if n == "nope"
    ));
    assert!(matches!(
        JointLimits::new("legs", &[-1.0], &[1.0]).unwrap().initialize(&a.state),
        Err(Error::UnknownJointState(n)) if n == "legs"
    ));
    assert!(matches!(
        JointLimits::new("arm", &[-1.0], &[1.0])
            .unwrap()
            .with_joints(&[7])
            .unwrap()
            .initialize(&a.state),
        Err(Error::SizeMismatch { .. })
    ));
    // update_data before initialize.
    let mut opt = ControlOptimizer::new(7);
    let mut plane = Plane::new("tip", ez, Vector3::zeros()).unwrap();
    let size = plane.size(&a.state);
    opt.reset_indices();
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    let ctx = Context::new(&a.state, Mode::JointIncrement, 0.01);
    assert!(matches!(
        plane.update_data(&ctx, &mut opt.block(size).unwrap()),
        Err(Error::NotInitialized)
    ));
    // A NaN in the state.
    let mut q = Q_HOME;
    q[2] = f64::NAN;
    a.set_q(&q);
    let ctx = Context::new(&a.state, Mode::JointIncrement, 0.01);
    let mut fixtures: Vec<Box<dyn Fixture>> = vec![
        Box::new(Plane::new("tip", ez, Vector3::zeros()).unwrap()),
        Box::new(Sphere::outside("tip", Vector3::zeros(), 0.1).unwrap()),
        Box::new(Polytope::aabb("tip", Vector3::repeat(-1.0), Vector3::repeat(1.0)).unwrap()),
        Box::new(
            CartesianLimits::new("tip")
                .with_motion_box(&[0], &[-1.0], &[1.0])
                .unwrap(),
        ),
        Box::new(JointLimits::new("arm", &[-3.0; 7], &[3.0; 7]).unwrap()),
        Box::new(JointVelocityLimits::new("arm", &[1.0; 7]).unwrap()),
        Box::new(JointAccelerationLimits::new("arm", &[1.0; 7], &[-3.0; 7], &[3.0; 7]).unwrap()),
    ];
    for f in fixtures.iter_mut() {
        f.initialize(&a.state).unwrap();
        let size = f.size(&a.state);
        let mut opt = ControlOptimizer::new(7);
        opt.reset_indices();
        opt.reserve_space(size);
        opt.allocate();
        opt.reset_indices();
        let r = f.update_data(&ctx, &mut opt.block(size).unwrap());
        assert!(matches!(r, Err(Error::NonFinite { .. })), "{r:?}");
    }
    // A NaN velocity for the acceleration limits only.
    a.set_q(&Q_HOME);
    let mut v = [0.0; 7];
    v[4] = f64::INFINITY;
    a.state.set_commanded_velocities(&v);
    let ctx = Context::new(&a.state, Mode::JointIncrement, 0.01);
    let mut acc = JointAccelerationLimits::new("arm", &[1.0; 7], &[-3.0; 7], &[3.0; 7]).unwrap();
    acc.initialize(&a.state).unwrap();
    let size = acc.size(&a.state);
    opt.reset_indices();
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    assert!(matches!(
        acc.update_data(&ctx, &mut opt.block(size).unwrap()),
        Err(Error::NonFinite {
            what: "commanded velocities"
        })
    ));
    // A Jacobian wider than the optimizer's variables.
    let mut small = ControlOptimizer::new(5);
    let mut plane = Plane::new("tip", ez, Vector3::zeros()).unwrap();
    plane.initialize(&a.state).unwrap();
    let size = plane.size(&a.state);
    small.reset_indices();
    small.reserve_space(size);
    small.allocate();
    small.reset_indices();
    assert!(matches!(
        plane.update_data(&ctx, &mut small.block(size).unwrap()),
        Err(Error::SizeMismatch { .. })
    ));
}

#[test]
fn fixtures_declare_what_they_read() {
    let mut a = arm(&Q_HOME);
    a.state
        .add_kinematics(saw_controllers::Kinematics::new("table", "arm", 7))
        .unwrap();
    let tip_id = a.state.kinematics_id("tip").unwrap();
    let table = a.state.kinematics_id("table").unwrap();
    let z = Vector3::z();
    let mut plane = Plane::attached("tip", "table", z, Vector3::zeros()).unwrap();
    plane.initialize(&a.state).unwrap();
    assert_eq!(plane.reads().kinematics, &[tip_id, table]);
    let mut cart: Vec<Box<dyn Fixture>> = vec![
        Box::new(Plane::new("tip", z, Vector3::zeros()).unwrap()),
        Box::new(Polytope::aabb("tip", Vector3::repeat(-1.0), Vector3::repeat(1.0)).unwrap()),
        Box::new(Sphere::inside("tip", Vector3::zeros(), 1.0).unwrap()),
        Box::new(
            CartesianLimits::new("tip")
                .with_motion_box(&[0], &[-1.0], &[1.0])
                .unwrap(),
        ),
    ];
    for f in cart.iter_mut() {
        f.initialize(&a.state).unwrap();
        assert_eq!(f.reads().kinematics, &[tip_id]);
        assert!(f.reads().joint_states.is_empty());
    }
    let mut joint: Vec<Box<dyn Fixture>> = vec![
        Box::new(JointLimits::new("arm", &[-1.0], &[1.0]).unwrap()),
        Box::new(JointVelocityLimits::new("arm", &[1.0]).unwrap()),
        Box::new(JointAccelerationLimits::new("arm", &[1.0], &[-1.0], &[1.0]).unwrap()),
    ];
    for f in joint.iter_mut() {
        f.initialize(&a.state).unwrap();
        assert_eq!(f.reads().joint_states, &[a.joints]);
        assert!(f.reads().kinematics.is_empty());
    }
}
