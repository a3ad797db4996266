//! [`JointState`]: the positions and velocities of a set of joints (cisst's osaJointState / prmStateJoint).

use nalgebra::DVector;

/// Named joint positions and velocities. Units: radians (or metres for prismatic joints) and per second.
#[derive(Debug, Clone, PartialEq)]
pub struct JointState {
    /// Unique name.
    pub name: String,
    /// Joint positions q.
    pub positions: DVector<f64>,
    /// Joint velocities q'.
    pub velocities: DVector<f64>,
}

impl JointState {
    /// A joint state of `n` joints at zero.
    pub fn new(name: impl Into<String>, n: usize) -> Self {
        JointState {
            name: name.into(),
            positions: DVector::zeros(n),
            velocities: DVector::zeros(n),
        }
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when there are no joints.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Overwrites the positions in place (no allocation). The slice must have [`len`](Self::len) entries.
    pub fn set_positions(&mut self, q: &[f64]) {
        self.positions.as_mut_slice().copy_from_slice(q);
    }

    /// Overwrites the velocities in place (no allocation).
    pub fn set_velocities(&mut self, v: &[f64]) {
        self.velocities.as_mut_slice().copy_from_slice(v);
    }
}
