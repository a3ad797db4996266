//! # robot-model
//!
//! A robot's kinematics from its URDF, for virtual fixtures: every link's pose, the geometric Jacobian of
//! any point on any link, the joint limits as the fixture library's limit fixtures, and the links' collision
//! shapes. (cisst keeps this in cisstRobot.)
//!
//! - [`Model`]: a tree of links (revolute, continuous, prismatic, fixed and mimic joints) loaded with
//!   [`Model::from_urdf_file`] or [`Model::from_urdf_str`]; [`Model::forward_kinematics`] fills every
//!   link's pose, [`Model::point_jacobian`] and [`Model::link_jacobian`] a 6 x n Jacobian, all into caller
//!   storage without allocating.
//! - [`World`]: several robots in one model at their base transforms, joint vectors concatenated.
//! - [`Model::joint_limits`], [`Model::joint_velocity_limits`]: the URDF's limits as fixtures.
//! - [`StateWriter`]: fills the `saw_controllers::State`'s kinematics for the links the fixtures use.
//! - [`CollisionBody`], [`Shape`]: the `<collision>` elements of each link, as plain data.
//! - [`panda`]: the Franka Panda, shipped.
//!
//! ```
//! use nalgebra::{Matrix6xX, Point3};
//! use robot_model::Model;
//!
//! let model = Model::from_urdf_str(robot_model::panda::URDF)?;
//! let flange = model.link_id("panda_link8")?;
//! let (mut poses, mut jacobian) = (model.link_poses(), Matrix6xX::zeros(model.dof()));
//! // Every cycle: no allocation.
//! let q = [0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8];
//! model.forward_kinematics(&q, &mut poses)?;
//! let tip = poses[flange.index()] * Point3::new(0.0, 0.0, 0.1);
//! model.point_jacobian(&poses, flange, &tip, &mut jacobian)?;
//! # Ok::<(), robot_model::Error>(())
//! ```

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

mod collision;
mod error;
mod joint;
mod kinematics;
mod limits;
mod load;
mod model;
pub mod panda;
mod state_writer;
mod world;

pub use collision::{CollisionBody, Shape};
pub use error::Error;
pub use joint::{Joint, JointKind, MimicJoint};
pub use model::{Link, LinkId, Model, Robot};
pub use state_writer::{LinkFrame, StateWriter};
pub use world::World;
