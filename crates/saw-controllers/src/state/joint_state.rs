//! [`JointState`]: the positions and velocities of a set of joints (cisst's osaJointState / prmStateJoint).

use nalgebra::DVector;

use crate::Error;

pub(crate) fn check_len(what: &'static str, expected: usize, found: usize) -> Result<(), Error> {
    if expected == found {
        Ok(())
    } else {
        Err(Error::SizeMismatch {
            what,
            expected,
            found,
        })
    }
}

/// Named joint positions and velocities. Units: radians (or metres for prismatic joints) and per second.
#[derive(Debug, Clone, PartialEq)]
pub struct JointState {
    /// Unique name.
    pub name: String,
    /// Joint positions q.
    pub positions: DVector<f64>,
    /// Measured joint velocities q' (from the robot). The last *commanded* velocities are kept apart, in
    /// [`State::commanded_velocities`](crate::State::commanded_velocities).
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

    /// Overwrites the positions in place (no allocation).
    ///
    /// # Panics
    /// If `q` does not have [`len`](Self::len) entries; see [`try_set_positions`](Self::try_set_positions).
    pub fn set_positions(&mut self, q: &[f64]) {
        self.positions.as_mut_slice().copy_from_slice(q);
    }

    /// Overwrites the measured velocities in place (no allocation).
    ///
    /// # Panics
    /// If `v` does not have [`len`](Self::len) entries; see [`try_set_velocities`](Self::try_set_velocities).
    pub fn set_velocities(&mut self, v: &[f64]) {
        self.velocities.as_mut_slice().copy_from_slice(v);
    }

    /// Overwrites the positions in place (no allocation), or an error when the length differs.
    pub fn try_set_positions(&mut self, q: &[f64]) -> Result<(), Error> {
        check_len("joint positions", self.positions.len(), q.len())?;
        self.set_positions(q);
        Ok(())
    }

    /// Overwrites the velocities in place (no allocation), or an error when the length differs.
    pub fn try_set_velocities(&mut self, v: &[f64]) -> Result<(), Error> {
        check_len("joint velocities", self.velocities.len(), v.len())?;
        self.set_velocities(v);
        Ok(())
    }

    /// True when positions and velocities hold only finite numbers.
    pub fn is_finite(&self) -> bool {
        self.positions.iter().all(|v| v.is_finite())
            && self.velocities.iter().all(|v| v.is_finite())
    }
}
