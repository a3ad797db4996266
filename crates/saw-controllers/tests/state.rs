//! The state store: offset kinematics against finite differences on the test arm, in-place updates, ids
//! and layout stamps, errors.
mod support;

use support::arm::{ArmState, Q_HOME, arm_kinematics};
use support::finite_differences::gradient;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use saw_controllers::{Error, JointState, Kinematics, KinematicsSource, SensorValue, State};

fn tool_offset() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.03, -0.02, 0.15),
        UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5),
    )
}

/// The offset point's position at q, from forward kinematics.
fn tool_point(q: &[f64]) -> Vector3<f64> {
    (arm_kinematics(q).0 * tool_offset()).translation.vector
}

#[test]
fn offset_jacobian_matches_finite_differences_of_the_offset_point() {
    let mut arm = ArmState::new(&Q_HOME);
    let tool = arm
        .state
        .add_offset_kinematics("tool", "flange", tool_offset())
        .unwrap();
    for q in [
        Q_HOME,
        [0.5, 0.2, -0.3, -1.5, 0.4, 1.2, -0.3],
        [-0.8, -0.1, 0.7, -2.4, -0.6, 2.0, 1.1],
    ] {
        arm.set_q(&q);
        let k = arm.state.kinematics(tool);
        // Frame = base frame * offset.
        let expected = arm_kinematics(&q).0 * tool_offset();
        assert!((k.frame.translation.vector - expected.translation.vector).norm() < 1e-12);
        assert!(k.frame.rotation.angle_to(&expected.rotation) < 1e-12);
        // Linear rows: d p_tool / dq by central differences.
        for axis in 0..3 {
            let g = gradient(|q| tool_point(q)[axis], &q, 1e-6);
            for j in 0..7 {
                assert!(
                    (k.jacobian[(axis, j)] - g[j]).abs() < 1e-7,
                    "row {axis} col {j}: {} vs {}",
                    k.jacobian[(axis, j)],
                    g[j]
                );
            }
        }
        // Angular rows: those of the base (a rigid offset turns with it), and against differences of the
        // orientation: R(q + h e_j) R(q)^T ~ exp(h [w_j]x).
        let base = arm.state.kinematics(arm.flange);
        for j in 0..7 {
            let h = 1e-6;
            let mut qp = q;
            let mut qm = q;
            qp[j] += h;
            qm[j] -= h;
            let rp = (arm_kinematics(&qp).0 * tool_offset()).rotation;
            let rm = (arm_kinematics(&qm).0 * tool_offset()).rotation;
            let w = (rp * rm.inverse()).scaled_axis() / (2.0 * h);
            for axis in 0..3 {
                assert_eq!(k.jacobian[(3 + axis, j)], base.jacobian[(3 + axis, j)]);
                assert!((k.jacobian[(3 + axis, j)] - w[axis]).abs() < 1e-7);
            }
        }
    }
}

#[test]
fn offset_twist_is_shifted_to_the_offset_point() {
    let mut arm = ArmState::new(&Q_HOME);
    let tool = arm
        .state
        .add_offset_kinematics("tool", "flange", tool_offset())
        .unwrap();
    // A joint velocity, the base twist from the Jacobian, then the offset's twist must be J_tool q'.
    let qd = [0.3, -0.2, 0.1, 0.4, -0.5, 0.2, 0.6];
    let jb = arm.state.kinematics(arm.flange).jacobian.clone();
    let twist = &jb * nalgebra::DVector::from_column_slice(&qd);
    {
        let b = arm.state.kinematics_mut(arm.flange);
        b.linear_velocity = Vector3::new(twist[0], twist[1], twist[2]);
        b.angular_velocity = Vector3::new(twist[3], twist[4], twist[5]);
    }
    arm.state.update_offsets();
    let k = arm.state.kinematics(tool);
    let expected = &k.jacobian * nalgebra::DVector::from_column_slice(&qd);
    for i in 0..3 {
        assert!((k.linear_velocity[i] - expected[i]).abs() < 1e-12);
        assert!((k.angular_velocity[i] - expected[3 + i]).abs() < 1e-12);
    }
    // And against differences of the tool point along q'.
    let h = 1e-6;
    let qp: Vec<f64> = Q_HOME.iter().zip(qd).map(|(q, v)| q + h * v).collect();
    let qm: Vec<f64> = Q_HOME.iter().zip(qd).map(|(q, v)| q - h * v).collect();
    let v = (tool_point(&qp) - tool_point(&qm)) / (2.0 * h);
    assert!((k.linear_velocity - v).norm() < 1e-7);
}

#[test]
fn offsets_of_offsets_chain() {
    let mut arm = ArmState::new(&Q_HOME);
    arm.state
        .add_offset_kinematics("tool", "flange", tool_offset())
        .unwrap();
    let tip_offset = Isometry3::translation(0.0, 0.0, 0.05);
    let tip = arm
        .state
        .add_offset_kinematics("tip", "tool", tip_offset)
        .unwrap();
    let q = [0.2, 0.1, -0.2, -1.8, 0.3, 1.4, 0.2];
    arm.set_q(&q);
    let point = |q: &[f64]| {
        (arm_kinematics(q).0 * tool_offset() * tip_offset)
            .translation
            .vector
    };
    let k = arm.state.kinematics(tip);
    assert!((k.position() - point(&q)).norm() < 1e-12);
    for axis in 0..3 {
        let g = gradient(|q| point(q)[axis], &q, 1e-6);
        for j in 0..7 {
            assert!((k.jacobian[(axis, j)] - g[j]).abs() < 1e-7);
        }
    }
}

#[test]
fn ids_resolve_names_and_errors_name_what_is_missing() {
    let mut s = State::new();
    let js = s.add_joint_state(JointState::new("arm", 2)).unwrap();
    let k = s.add_kinematics(Kinematics::new("ee", "arm", 2)).unwrap();
    let f = s.add_sensor(SensorValue::new("force", 6)).unwrap();
    assert_eq!(s.joint_state_id("arm").unwrap(), js);
    assert_eq!(s.kinematics_id("ee").unwrap(), k);
    assert_eq!(s.sensor_id("force").unwrap(), f);
    assert_eq!(s.joint_state_of(k).unwrap().name, "arm");
    assert!(matches!(s.kinematics_id("tip"), Err(Error::UnknownKinematics(n)) if n == "tip"));
    assert!(matches!(s.sensor_id("ft"), Err(Error::UnknownSensor(n)) if n == "ft"));
    assert!(matches!(s.joint_state_id("leg"), Err(Error::UnknownJointState(n)) if n == "leg"));
    // Kinematics on a missing joint state, an offset of a missing base, duplicates.
    assert!(matches!(
        s.add_kinematics(Kinematics::new("x", "leg", 2)),
        Err(Error::UnknownJointState(n)) if n == "leg"
    ));
    assert!(matches!(
        s.add_offset_kinematics("t", "nothing", Isometry3::identity()),
        Err(Error::UnknownKinematics(n)) if n == "nothing"
    ));
    assert!(matches!(
        s.add_kinematics(Kinematics::new("ee", "arm", 2)),
        Err(Error::DuplicateName {
            kind: "kinematics",
            ..
        })
    ));
    assert!(matches!(
        s.add_sensor(SensorValue::new("force", 3)),
        Err(Error::DuplicateName { kind: "sensor", .. })
    ));
    let mut offset = Kinematics::new("o", "arm", 2);
    offset.source = KinematicsSource::Offset {
        base: "missing".into(),
        offset: Isometry3::identity(),
    };
    assert!(matches!(s.add_kinematics(offset), Err(Error::UnknownKinematics(n)) if n == "missing"));
    // Ids of another store.
    let other = State::new();
    assert!(other.get_kinematics(k).is_none());
    assert!(other.get_sensor(f).is_none());
    assert!(other.get_joint_state(js).is_none());
}

#[test]
fn layout_stamp_changes_on_addition_and_differs_between_stores() {
    let mut s = State::new();
    let t0 = s.layout();
    assert_ne!(t0, State::new().layout());
    s.add_joint_state(JointState::new("arm", 2)).unwrap();
    let t1 = s.layout();
    assert_ne!(t0, t1);
    let c = s.clone();
    assert_eq!(c.layout(), t1);
    // A failed addition keeps the layout.
    assert!(s.add_joint_state(JointState::new("arm", 2)).is_err());
    assert_eq!(s.layout(), t1);
    s.add_sensor(SensorValue::new("f", 1)).unwrap();
    assert_ne!(s.layout(), t1);
}

#[test]
fn checked_setters_and_finiteness() {
    let mut js = JointState::new("arm", 3);
    js.try_set_positions(&[1.0, 2.0, 3.0]).unwrap();
    assert_eq!(js.positions.as_slice(), &[1.0, 2.0, 3.0]);
    assert!(matches!(
        js.try_set_positions(&[1.0]),
        Err(Error::SizeMismatch {
            expected: 3,
            found: 1,
            ..
        })
    ));
    assert!(js.try_set_velocities(&[0.0; 4]).is_err());
    assert!(js.is_finite());
    js.set_velocities(&[0.0, f64::NAN, 0.0]);
    assert!(!js.is_finite());
    let mut sv = SensorValue::new("f", 2);
    assert!(sv.try_set_values(&[1.0]).is_err());
    sv.try_set_values(&[1.0, f64::INFINITY]).unwrap();
    assert!(!sv.is_finite());
    let mut k = Kinematics::new("k", "arm", 3);
    assert!(k.is_finite());
    k.jacobian[(4, 2)] = f64::NAN;
    assert!(!k.is_finite());
    let mut k = Kinematics::new("k", "arm", 3);
    k.frame.translation.vector.x = f64::INFINITY;
    assert!(!k.is_finite());
}
