//! The 7-joint test arm (the Franka Panda's modified DH parameters): forward kinematics and the geometric
//! Jacobian, a state built from it, tool frames, and the configurations of the finite-difference checks.

use nalgebra::{Isometry3, Matrix6xX, Translation3, UnitQuaternion, Vector3};
use saw_controllers::{JointState, JointStateId, Kinematics, KinematicsId, State};

/// The Panda's modified DH parameters (a, d, alpha) per joint, and the flange offset.
const DH: [(f64, f64, f64); 7] = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -std::f64::consts::FRAC_PI_2),
    (0.0, 0.316, std::f64::consts::FRAC_PI_2),
    (0.0825, 0.0, std::f64::consts::FRAC_PI_2),
    (-0.0825, 0.384, -std::f64::consts::FRAC_PI_2),
    (0.0, 0.0, std::f64::consts::FRAC_PI_2),
    (0.088, 0.0, std::f64::consts::FRAC_PI_2),
];
const FLANGE: f64 = 0.107;

/// A comfortable configuration away from singularities and limits.
pub const Q_HOME: [f64; 7] = [0.1, -0.4, 0.05, -2.0, 0.1, 1.6, 0.7];

/// Forward kinematics: the flange frame and the 6 x 7 geometric Jacobian (linear rows first, base frame, at
/// the flange origin).
pub fn arm_kinematics(q: &[f64]) -> (Isometry3<f64>, Matrix6xX<f64>) {
    let mut t = Isometry3::identity();
    let mut axes = [Vector3::zeros(); 7];
    let mut origins = [Vector3::zeros(); 7];
    for (i, &(a, d, alpha)) in DH.iter().enumerate() {
        let rx = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha);
        t = t
            * Isometry3::from_parts(Translation3::identity(), rx)
            * Isometry3::translation(a, 0.0, 0.0);
        let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q[i]);
        t *= Isometry3::from_parts(Translation3::new(0.0, 0.0, d), rz);
        axes[i] = t.rotation * Vector3::z();
        origins[i] = t.translation.vector;
    }
    t *= Isometry3::translation(0.0, 0.0, FLANGE);
    let p = t.translation.vector;
    let mut jac = Matrix6xX::zeros(7);
    for i in 0..7 {
        let v = axes[i].cross(&(p - origins[i]));
        for k in 0..3 {
            jac[(k, i)] = v[k];
            jac[(3 + k, i)] = axes[i][k];
        }
    }
    (t, jac)
}

/// A state with joint state "arm" and kinematics "flange" at q.
pub struct ArmState {
    pub state: State,
    pub joints: JointStateId,
    pub flange: KinematicsId,
}

impl ArmState {
    pub fn new(q: &[f64]) -> Self {
        let mut state = State::new();
        let joints = state.add_joint_state(JointState::new("arm", 7)).unwrap();
        let flange = state
            .add_kinematics(Kinematics::new("flange", "arm", 7))
            .unwrap();
        let mut s = ArmState {
            state,
            joints,
            flange,
        };
        s.set_q(q);
        s
    }

    /// Moves the arm to q: joint positions, flange frame and Jacobian, then offsets.
    pub fn set_q(&mut self, q: &[f64]) {
        let (frame, jac) = arm_kinematics(q);
        self.state.joint_state_mut(self.joints).set_positions(q);
        let k = self.state.kinematics_mut(self.flange);
        k.frame = frame;
        k.jacobian.copy_from(&jac);
        self.state.update_offsets();
    }

    pub fn q(&self) -> Vec<f64> {
        self.state
            .joint_state(self.joints)
            .positions
            .iter()
            .copied()
            .collect()
    }
}

/// Configurations for finite-difference checks.
pub const CONFIGS: [[f64; 7]; 3] = [
    Q_HOME,
    [0.5, -0.1, -0.3, -1.7, 0.4, 1.9, -0.2],
    [-0.4, 0.3, 0.2, -2.3, -0.3, 1.2, 1.1],
];

/// The arm with a tool frame "tool" at `offset` from the flange.
pub fn arm_with_tool(q: &[f64], offset: Isometry3<f64>) -> (ArmState, KinematicsId) {
    let mut arm = ArmState::new(q);
    let tool = arm
        .state
        .add_offset_kinematics("tool", "flange", offset)
        .unwrap();
    arm.set_q(q);
    (arm, tool)
}
