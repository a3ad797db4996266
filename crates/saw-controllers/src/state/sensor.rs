//! [`SensorValue`]: a named vector of sensor readings (cisst's osaSensorValue / prmSensorState).

use nalgebra::DVector;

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
    pub fn set_values(&mut self, v: &[f64]) {
        self.values.as_mut_slice().copy_from_slice(v);
    }
}
