//! [`Kinematics`]: a named frame with its velocity and Jacobian (cisst's osaKinematics / prmKinematicsState),
//! and offset kinematics rigidly attached to another (prmKinematicsOffsetState).

use nalgebra::{Isometry3, Matrix6xX, Vector3};

/// Where a kinematics' values come from.
#[derive(Debug, Clone, PartialEq)]
pub enum KinematicsSource {
    /// Written by the user every cycle (forward kinematics of the robot).
    Measured,
    /// Rigidly attached to another kinematics: frame = base.frame * offset; recomputed by
    /// [`State::update_offsets`](crate::State::update_offsets).
    Offset {
        /// The base kinematics' name.
        base: String,
        /// The fixed transform from the base frame to this one.
        offset: Isometry3<f64>,
    },
}

/// A frame of the robot with its twist and Jacobian, all in the base frame.
///
/// The Jacobian is 6 x n with the linear rows first, expressed in the base frame at the frame's origin:
/// [v; w] = J q'.
#[derive(Debug, Clone, PartialEq)]
pub struct Kinematics {
    /// Unique name.
    pub name: String,
    /// Pose of the frame in the base frame.
    pub frame: Isometry3<f64>,
    /// Linear velocity of the frame's origin.
    pub linear_velocity: Vector3<f64>,
    /// Angular velocity.
    pub angular_velocity: Vector3<f64>,
    /// 6 x n Jacobian, linear rows first, at the frame's origin, in the base frame.
    pub jacobian: Matrix6xX<f64>,
    /// Name of the joint state the Jacobian's columns belong to.
    pub joint_state: String,
    /// Measured, or an offset of another kinematics.
    pub source: KinematicsSource,
}

impl Kinematics {
    /// A measured kinematics at the identity with a zero 6 x n Jacobian.
    pub fn new(name: impl Into<String>, joint_state: impl Into<String>, n: usize) -> Self {
        Kinematics {
            name: name.into(),
            frame: Isometry3::identity(),
            linear_velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            jacobian: Matrix6xX::zeros(n),
            joint_state: joint_state.into(),
            source: KinematicsSource::Measured,
        }
    }

    /// Position of the frame's origin.
    pub fn position(&self) -> Vector3<f64> {
        self.frame.translation.vector
    }

    /// True when the frame, the twist and the Jacobian hold only finite numbers.
    pub fn is_finite(&self) -> bool {
        let t = &self.frame.translation.vector;
        let r = self.frame.rotation.coords;
        t.iter().all(|v| v.is_finite())
            && r.iter().all(|v| v.is_finite())
            && self.linear_velocity.iter().all(|v| v.is_finite())
            && self.angular_velocity.iter().all(|v| v.is_finite())
            && self.jacobian.iter().all(|v| v.is_finite())
    }

    /// Number of Jacobian columns.
    pub fn num_joints(&self) -> usize {
        self.jacobian.ncols()
    }

    /// Makes `self` the offset of `base`: frame = base.frame * offset, twist and Jacobian shifted to the new
    /// origin (v_p = v + w x r, `J_lin' = J_lin - [r]x J_ang` with r = R_base * offset.translation). In place.
    pub fn set_from_base(&mut self, base: &Kinematics, offset: &Isometry3<f64>) {
        self.frame = base.frame * offset;
        let r = base.frame.rotation * offset.translation.vector;
        self.angular_velocity = base.angular_velocity;
        self.linear_velocity = base.linear_velocity + base.angular_velocity.cross(&r);
        if self.jacobian.ncols() != base.jacobian.ncols() {
            self.jacobian = Matrix6xX::zeros(base.jacobian.ncols());
        }
        for j in 0..base.jacobian.ncols() {
            let v = Vector3::new(
                base.jacobian[(0, j)],
                base.jacobian[(1, j)],
                base.jacobian[(2, j)],
            );
            let w = Vector3::new(
                base.jacobian[(3, j)],
                base.jacobian[(4, j)],
                base.jacobian[(5, j)],
            );
            let vp = v + w.cross(&r);
            for k in 0..3 {
                self.jacobian[(k, j)] = vp[k];
                self.jacobian[(3 + k, j)] = w[k];
            }
        }
    }
}
