//! The crate's error: misuse or a bad robot description, always naming the joint, link, robot or kinematics.

use std::path::PathBuf;

/// What can go wrong loading a URDF, combining robots, or evaluating the model with bad inputs.
///
/// Loading never panics on a bad URDF: every structural or numerical defect is one of these, naming where.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The text is not a URDF (XML or schema error, from urdf-rs).
    #[error("URDF: {0}")]
    Urdf(String),
    /// A URDF file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A joint of the URDF is unusable (unknown links, non-finite origin or axis, bad limits, bad mimic, an
    /// unsupported type).
    #[error("joint {joint:?}: {message}")]
    Joint {
        /// The joint's name.
        joint: String,
        /// What is wrong.
        message: String,
    },
    /// A link of the URDF is unusable (a duplicate, a second parent, a second root, bad collision geometry).
    #[error("link {link:?}: {message}")]
    Link {
        /// The link's name.
        link: String,
        /// What is wrong.
        message: String,
    },
    /// The joints form a cycle (this link is on it), so the links are not a tree.
    #[error("link {link:?}: the joints form a cycle through it (a URDF is a tree)")]
    Cycle {
        /// A link on the cycle.
        link: String,
    },
    /// No link of this name in the model.
    #[error("no link named {0:?}")]
    UnknownLink(String),
    /// No actuated joint of this name in the model.
    #[error("no actuated joint named {0:?}")]
    UnknownJoint(String),
    /// Two robots of one world share a name, or a robot name is unusable.
    #[error("robot {robot:?}: {message}")]
    Robot {
        /// The robot's name.
        robot: String,
        /// What is wrong.
        message: String,
    },
    /// A joint-position (or velocity) vector of the wrong length.
    #[error("{what}: expected {expected} values (one per actuated joint), found {found}")]
    JointCount {
        /// Which vector.
        what: &'static str,
        /// The model's number of actuated joints.
        expected: usize,
        /// The vector's length.
        found: usize,
    },
    /// A joint position (or velocity) that is not finite.
    #[error("{what}: joint {joint:?} (index {index}) is {value}")]
    NonFinite {
        /// Which vector.
        what: &'static str,
        /// The joint's name.
        joint: String,
        /// Its index in the vector.
        index: usize,
        /// The value.
        value: f64,
    },
    /// Caller storage of the wrong size (link poses, Jacobian columns).
    #[error("{what}: expected {expected}, found {found}")]
    Storage {
        /// Which storage.
        what: &'static str,
        /// The size the model needs.
        expected: usize,
        /// The size given.
        found: usize,
    },
    /// A point (or tip offset) given for a Jacobian that is not finite.
    #[error("point {0:?} is not finite")]
    NonFinitePoint([f64; 3]),
    /// A state kinematics the model is asked to fill is missing or does not fit the model.
    #[error("kinematics {kinematics:?}: {message}")]
    Kinematics {
        /// The kinematics' name.
        kinematics: String,
        /// What is wrong.
        message: String,
    },
    /// The fixture library refused the limits or the state.
    #[error(transparent)]
    Controller(#[from] saw_controllers::Error),
}

pub(crate) fn joint_error(joint: &str, message: impl Into<String>) -> Error {
    Error::Joint {
        joint: joint.to_string(),
        message: message.into(),
    }
}

pub(crate) fn link_error(link: &str, message: impl Into<String>) -> Error {
    Error::Link {
        link: link.to_string(),
        message: message.into(),
    }
}
