//! The URDF's joint limits as the fixture library's limit fixtures, built in one call.

use saw_controllers::fixtures::{JointLimits, JointVelocityLimits};

use crate::error::{Error, joint_error};
use crate::joint::JointKind;
use crate::model::Model;

impl Model {
    /// A [`JointLimits`] fixture on joint state `joint_state` (its joints in the model's order) with the
    /// URDF's position limits of every joint that has them (continuous joints have none and are left out
    /// through [`JointLimits::with_joints`]). Its margin, recovery rate and slacks are the fixture's
    /// defaults, to be set on the result.
    pub fn joint_limits(&self, joint_state: &str) -> Result<JointLimits, Error> {
        let mut lower = Vec::new();
        let mut upper = Vec::new();
        let mut selected = Vec::new();
        for (i, j) in self.joints.iter().enumerate() {
            if j.kind == JointKind::Continuous {
                continue;
            }
            if !(j.lower.is_finite() && j.upper.is_finite() && j.lower <= j.upper) {
                return Err(joint_error(
                    &j.name,
                    format!(
                        "position limits [{}, {}] must be finite with lower <= upper",
                        j.lower, j.upper
                    ),
                ));
            }
            lower.push(j.lower);
            upper.push(j.upper);
            selected.push(i);
        }
        if selected.is_empty() {
            return Err(Error::Robot {
                robot: self.name.clone(),
                message: "no joint has position limits".into(),
            });
        }
        let limits = JointLimits::new(joint_state, &lower, &upper)?;
        if selected.len() == self.joints.len() {
            Ok(limits)
        } else {
            Ok(limits.with_joints(&selected)?)
        }
    }

    /// A [`JointVelocityLimits`] fixture on joint state `joint_state` with the URDF's velocity limit of every
    /// actuated joint, |q'_j| <= velocity_j. Every joint needs a velocity limit that is finite and > 0
    /// (the error names the first that has none).
    pub fn joint_velocity_limits(&self, joint_state: &str) -> Result<JointVelocityLimits, Error> {
        if let Some(j) = self
            .joints
            .iter()
            .find(|j| !(j.velocity.is_finite() && j.velocity > 0.0))
        {
            return Err(joint_error(
                &j.name,
                format!(
                    "velocity limit {} must be finite and > 0 (a URDF without <limit velocity> reads 0)",
                    j.velocity
                ),
            ));
        }
        if self.joints.is_empty() {
            return Err(Error::Robot {
                robot: self.name.clone(),
                message: "no actuated joint".into(),
            });
        }
        let v_max: Vec<f64> = self.joints.iter().map(|j| j.velocity).collect();
        Ok(JointVelocityLimits::new(joint_state, &v_max)?)
    }
}
