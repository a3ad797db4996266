//! The model fills the state's kinematics by name: frames and Jacobians equal the model's, a tip offset
//! equals the state's own offset kinematics, and kinematics that do not fit are refused by name.

mod common;

use common::{Rng, torso};
use nalgebra::{Isometry3, Matrix6xX, Translation3, UnitQuaternion};
use robot_model::{Error, LinkFrame, StateWriter, panda};
use saw_controllers::{JointState, Kinematics, State};

fn tip() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.01, -0.02, 0.12),
        UnitQuaternion::from_euler_angles(0.3, 0.0, -0.2),
    )
}

#[test]
fn frames_jacobians_and_twists_are_the_models() {
    let m = torso();
    let n = m.dof();
    let mut state = State::new();
    state.add_joint_state(JointState::new("body", n)).unwrap();
    state
        .add_kinematics(Kinematics::new("jaw", "body", n))
        .unwrap();
    state
        .add_kinematics(Kinematics::new("jaw_tip", "body", n))
        .unwrap();
    // The state's own offset, as the independent reference for the writer's tip.
    state
        .add_offset_kinematics("jaw_offset", "jaw", tip())
        .unwrap();
    let writer = StateWriter::new(
        &m,
        &state,
        &[
            LinkFrame::new("jaw", "r_jaw2"),
            LinkFrame::new("jaw_tip", "r_jaw2").with_tip(tip()),
        ],
    )
    .unwrap();
    let names: Vec<&str> = writer.kinematics().map(|(k, _)| k).collect();
    assert_eq!(names, ["jaw", "jaw_tip"]);
    let mut poses = m.link_poses();
    let mut jac = Matrix6xX::zeros(n);
    let mut rng = Rng(8);
    let link = m.link_id("r_jaw2").unwrap();
    for _ in 0..10 {
        let q = rng.config(&m);
        let qdot: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
        m.forward_kinematics(&q, &mut poses).unwrap();
        writer
            .write_with_velocities(&m, &poses, &qdot, &mut state)
            .unwrap();
        state.update_offsets();
        let k = state.kinematics(state.kinematics_id("jaw").unwrap());
        assert_eq!(k.frame, poses[link.index()]);
        m.link_jacobian(&poses, link, &mut jac).unwrap();
        assert_eq!(k.jacobian, jac);
        let twist = &jac * nalgebra::DVector::from_column_slice(&qdot);
        assert!((k.linear_velocity - twist.fixed_rows::<3>(0)).norm() < 1e-12);
        assert!((k.angular_velocity - twist.fixed_rows::<3>(3)).norm() < 1e-12);
        let t = state.kinematics(state.kinematics_id("jaw_tip").unwrap());
        let o = state.kinematics(state.kinematics_id("jaw_offset").unwrap());
        assert!((t.frame.translation.vector - o.frame.translation.vector).norm() < 1e-12);
        assert!(t.frame.rotation.angle_to(&o.frame.rotation) < 1e-12);
        assert!((&t.jacobian - &o.jacobian).amax() < 1e-12);
        assert!((t.linear_velocity - o.linear_velocity).norm() < 1e-12);
    }
}

#[test]
fn kinematics_that_do_not_fit_are_named() {
    let m = panda::model();
    let mut state = State::new();
    state.add_joint_state(JointState::new("arm", 7)).unwrap();
    state.add_joint_state(JointState::new("short", 6)).unwrap();
    state
        .add_kinematics(Kinematics::new("flange", "arm", 7))
        .unwrap();
    state
        .add_kinematics(Kinematics::new("six", "short", 6))
        .unwrap();
    state
        .add_kinematics(Kinematics::new("narrow", "arm", 5))
        .unwrap();
    state
        .add_offset_kinematics("tool", "flange", tip())
        .unwrap();
    let named = |frames: &[LinkFrame], name: &str| {
        let e = StateWriter::new(&m, &state, frames).unwrap_err();
        assert!(
            matches!(&e, Error::Kinematics { kinematics, .. } if kinematics == name),
            "{e}"
        );
    };
    named(&[LinkFrame::new("missing", "panda_link8")], "missing");
    named(&[LinkFrame::new("tool", "panda_link8")], "tool");
    named(&[LinkFrame::new("six", "panda_link8")], "six");
    named(&[LinkFrame::new("narrow", "panda_link8")], "narrow");
    named(
        &[
            LinkFrame::new("flange", "panda_link8"),
            LinkFrame::new("flange", "panda_link7"),
        ],
        "flange",
    );
    let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
    named(
        &[LinkFrame::new("flange", "panda_link8").with_tip(nan)],
        "flange",
    );
    assert!(matches!(
        StateWriter::new(&m, &state, &[LinkFrame::new("flange", "nope")]),
        Err(Error::UnknownLink(l)) if l == "nope"
    ));

    // A writer made before the state's layout changed refuses to write.
    let writer = StateWriter::new(&m, &state, &[LinkFrame::new("flange", "panda_link8")]).unwrap();
    let mut poses = m.link_poses();
    m.forward_kinematics(&[0.0; 7], &mut poses).unwrap();
    writer.write(&m, &poses, &mut state).unwrap();
    state
        .add_kinematics(Kinematics::new("late", "arm", 7))
        .unwrap();
    assert!(matches!(
        writer.write(&m, &poses, &mut state),
        Err(Error::Kinematics { kinematics, .. }) if kinematics == "flange"
    ));
    // Another model, or too few poses.
    let writer = StateWriter::new(&m, &state, &[LinkFrame::new("flange", "panda_link8")]).unwrap();
    assert!(
        writer
            .write(&torso(), &torso().link_poses(), &mut state)
            .is_err()
    );
    assert!(writer.write(&m, &poses[..3], &mut state).is_err());
    assert!(
        writer
            .write_with_velocities(&m, &poses, &[0.0; 3], &mut state)
            .is_err()
    );
}
