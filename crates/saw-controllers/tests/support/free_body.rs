//! A free-flying body: six joints, the first three translate a frame along the base axes, the last three
//! rotate it about them (J = I, so the frame's motion is the commanded one up to the rotation's
//! second-order term: R <- exp(dq_w) R).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use saw_controllers::{JointState, Kinematics, State};

/// A state with the 6-joint `joint_state` at `q` and its free-body kinematics `kinematics` at `frame`.
pub fn free_body_state(
    joint_state: &str,
    kinematics: &str,
    frame: Isometry3<f64>,
    q: &[f64; 6],
) -> State {
    let mut s = State::new();
    let js = s.add_joint_state(JointState::new(joint_state, 6)).unwrap();
    s.joint_state_mut(js).set_positions(q);
    let mut k = Kinematics::new(kinematics, joint_state, 6);
    k.frame = frame;
    for i in 0..6 {
        k.jacobian[(i, i)] = 1.0;
    }
    s.add_kinematics(k).unwrap();
    s
}

/// The frame moved by the increment dq: translated by dq[0..3], rotated by exp(dq[3..6]) in the base frame.
pub fn moved(frame: &Isometry3<f64>, dq: &[f64]) -> Isometry3<f64> {
    let rot = UnitQuaternion::from_scaled_axis(Vector3::new(dq[3], dq[4], dq[5]));
    Isometry3::from_parts(
        Translation3::from(frame.translation.vector + Vector3::new(dq[0], dq[1], dq[2])),
        rot * frame.rotation,
    )
}
