//! Misuse of the fixture layer: unknown names, invalid parameters, non-finite state.

/// Errors of set-up (unknown names, invalid parameters) and of a cycle (non-finite state, optimizer misuse).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// No kinematics of that name in the state.
    #[error("unknown kinematics {0:?}")]
    UnknownKinematics(String),
    /// No joint state of that name in the state.
    #[error("unknown joint state {0:?}")]
    UnknownJointState(String),
    /// No sensor of that name in the state.
    #[error("unknown sensor {0:?}")]
    UnknownSensor(String),
    /// A name added twice.
    #[error("a {kind} named {name:?} exists already")]
    DuplicateName {
        /// What kind of object.
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// No fixture of that name in the controller.
    #[error("unknown fixture {0:?}")]
    UnknownFixture(String),
    /// A fixture's parameter is out of range (a zero axis, a negative radius, ...).
    #[error("invalid parameter {parameter} of {fixture}: {why}")]
    InvalidParameter {
        /// The fixture type.
        fixture: &'static str,
        /// The parameter.
        parameter: &'static str,
        /// Why it is rejected.
        why: &'static str,
    },
    /// A fixture read state holding a NaN or an infinity, or produced such a row.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Where.
        what: &'static str,
    },
    /// A kinematics a fixture reads holds a NaN or an infinity (frame, twist or Jacobian).
    #[error("non-finite value in kinematics {0:?}")]
    NonFiniteKinematics(crate::KinematicsId),
    /// A joint state a fixture reads holds a NaN or an infinity.
    #[error("non-finite value in joint state {0:?}")]
    NonFiniteJointState(crate::JointStateId),
    /// A sensor a fixture reads holds a NaN or an infinity.
    #[error("non-finite value in sensor {0:?}")]
    NonFiniteSensor(crate::SensorId),
    /// A fixture wrote a NaN or an infinity into its block (or a negative or NaN slack limit).
    #[error("non-finite value in the {part} at row {row}, column {col} of the fixture's block")]
    NonFiniteRow {
        /// "objective", "inequality", "equality", "slack costs" or "slack limits".
        part: &'static str,
        /// Row within the fixture's block.
        row: usize,
        /// Column (x columns first, then the fixture's slack columns; the right-hand side is column
        /// num_vars + slacks).
        col: usize,
    },
    /// A fixture panicked while sizing or filling its block (a bug in the fixture, e.g. an index beyond its
    /// block). The controller caught it and stopped the cycle safely.
    #[error("the fixture panicked in {0}")]
    FixturePanicked(&'static str),
    /// A fixture was used before `initialize` resolved its names.
    #[error("fixture not initialised: call initialize first")]
    NotInitialized,
    /// Sizes disagree (a Jacobian's columns against the optimizer's variables, a sensor's length, ...).
    #[error("size mismatch in {what}: expected {expected}, found {found}")]
    SizeMismatch {
        /// Where.
        what: &'static str,
        /// Expected size.
        expected: usize,
        /// Found size.
        found: usize,
    },
    /// Misuse of the optimizer.
    #[error(transparent)]
    Optimizer(#[from] nmr_control_optimizer::Error),
}
