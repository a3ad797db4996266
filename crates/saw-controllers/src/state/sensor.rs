//! [`SensorValue`]: a named vector of sensor readings (cisst's osaSensorValue / prmSensorState).

use nalgebra::DVector;

use crate::Error;

/// A named vector of readings, e.g. a force/torque sensor's (fx, fy, fz, tx, ty, tz) in the base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorValue {
    /// Unique name.
    pub name: String,
    /// The readings.
    pub values: DVector<f64>,
}

impl SensorValue {
    /// A sensor of `n` values at zero.
    pub fn new(name: impl Into<String>, n: usize) -> Self {
        SensorValue {
            name: name.into(),
            values: DVector::zeros(n),
        }
    }

    /// Overwrites the values in place (no allocation).
    ///
    /// # Panics
    /// If `v` does not have as many entries as the sensor; see [`try_set_values`](Self::try_set_values).
    pub fn set_values(&mut self, v: &[f64]) {
        self.values.as_mut_slice().copy_from_slice(v);
    }

    /// Overwrites the values in place (no allocation), or an error when the length differs.
    pub fn try_set_values(&mut self, v: &[f64]) -> Result<(), Error> {
        super::joint_state::check_len("sensor values", self.values.len(), v.len())?;
        self.set_values(v);
        Ok(())
    }

    /// True when every value is finite.
    pub fn is_finite(&self) -> bool {
        self.values.iter().all(|v| v.is_finite())
    }
}
