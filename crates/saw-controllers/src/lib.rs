//! # saw-controllers
//!
//! Virtual fixtures for robot control by constrained optimization, on top of
//! [`nmr_control_optimizer`]: the robot's [`State`] (joint states, kinematics, sensors), the [`Fixture`]
//! trait and the original's data model, the fail-safe per-cycle controller, and a library of ready fixtures.
//! A re-creation of JHU's sawControllers / sawConstraintController.

pub mod controller;
pub mod fixtures;
pub mod geometry;
pub mod state;
pub mod vf;

/// Guides: the documents of `docs/`, compiled with the crate so their examples are tested.
pub mod guide {
    #[doc = include_str!("../docs/writing-a-fixture.md")]
    pub mod writing_a_fixture {}
    #[doc = include_str!("../docs/tableau.md")]
    pub mod tableau {}
    #[doc = include_str!("../docs/cisst-names.md")]
    pub mod cisst_names {}
}

mod error;

pub use controller::{
    BLOCKED_RECOVERY_TOLERANCE, BadlyScaled, BlockedRecovery, Command, Conflict, Contact,
    Controller, CycleStatus, LocalConstraint, Placement, Report, SCALE_SPREAD, Wrench,
};
pub use error::Error;
pub use state::{
    JointState, JointStateId, Kinematics, KinematicsId, KinematicsSource, SensorId, SensorValue,
    State,
};
pub use vf::{ConstantFixture, Context, Fixture, Mode, Reads, Region, VfData, VfDataPiece};

pub use nmr_control_optimizer::{Block, BlockSize, Rows};
