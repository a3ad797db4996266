//! The robot's state: joint states, kinematics (measured and offset) and sensor values, kept by name.

mod joint_state;
mod kinematics;
mod sensor;
mod store;

pub use joint_state::JointState;
pub use kinematics::{Kinematics, KinematicsSource};
pub use sensor::SensorValue;
pub use store::{JointStateId, KinematicsId, SensorId, State};
