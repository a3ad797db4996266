//! The Franka Panda arm, shipped: its URDF (kinematics only) and its flange link.

use crate::model::Model;

/// The Franka Panda arm's kinematics (franka_description's joint origins, axes and limits, no meshes).
pub const URDF: &str = include_str!("../assets/panda_arm.urdf");

/// The Panda's flange link in [`URDF`].
pub const FLANGE: &str = "panda_link8";

/// The Panda of [`URDF`]: 7 revolute joints, 9 links.
pub fn model() -> Model {
    // The shipped text is fixed and a test loads it, so this cannot fail at run time.
    Model::from_urdf_str(URDF).expect("the shipped Panda URDF is valid")
}
