//! Misuse of the fixture layer: unknown names, invalid parameters, non-finite state.

use std::borrow::Cow;
use std::sync::Arc;

/// Errors of set-up (unknown names, invalid parameters) and of a cycle (non-finite state, optimizer misuse).
///
/// Every error names what it is about: kinematics, joint states and sensors by the name they were added
/// under, fixtures by the name they were added to the controller under (in [`Error::Fixture`] and in the
/// cycle's [`CycleStatus::FixtureFailed`](crate::CycleStatus::FixtureFailed)). The names are shared
/// (`Arc<str>`), so a cycle that fails does not allocate to say why.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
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
    /// The fixture asked for its clearance and force ([`Controller::contact`](crate::Controller::contact))
    /// is not a region or limit fixture (its [`Fixture::region`](crate::Fixture::region) is `None`); its
    /// name.
    #[error("fixture {0:?} is not a region or limit fixture: it has no clearance or contact force")]
    NotARegion(Arc<str>),
    /// A fixture's parameter is out of range (a zero axis, a negative radius, ...).
    #[error("invalid parameter {parameter} of {fixture}: {why}")]
    InvalidParameter {
        /// The fixture type.
        fixture: &'static str,
        /// The parameter.
        parameter: &'static str,
        /// Why it is rejected: a fixed text, or one made at run time (`format!(..).into()`), e.g. a fixture
        /// of your own that names the value it refused.
        why: Cow<'static, str>,
    },
    /// A fixture read state holding a NaN or an infinity, or produced such a row.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Where.
        what: &'static str,
    },
    /// A kinematics a fixture reads holds a NaN or an infinity (frame, twist or Jacobian); its name.
    #[error("non-finite value in kinematics {0:?}")]
    NonFiniteKinematics(Arc<str>),
    /// A joint state a fixture reads (directly, or as the joint state of a kinematics it reads) holds a NaN
    /// or an infinity; its name.
    #[error("non-finite value in joint state {0:?}")]
    NonFiniteJointState(Arc<str>),
    /// A sensor a fixture reads holds a NaN or an infinity; its name.
    #[error("non-finite value in sensor {0:?}")]
    NonFiniteSensor(Arc<str>),
    /// A fixture wrote a NaN or an infinity into its block (or a negative or NaN slack limit).
    #[error("non-finite value in the {part} at row {row}, column {col} of the fixture's block")]
    NonFiniteRow {
        /// "objective", "inequality", "equality", "slack costs" or "slack limits".
        part: &'static str,
        /// Row within the fixture's block.
        row: usize,
        /// Column (the num_vars x columns first, then the fixture's slack columns; the right-hand side is
        /// column num_vars + slacks).
        col: usize,
    },
    /// A fixture panicked in one of its callbacks (`initialize`, `reads`, `size`, `update_data`, or when
    /// dropped): a bug in the fixture, e.g. an index beyond its block. The controller caught it: in a cycle
    /// it stopped safely, in `add` / `replace` / `insert` / `remove` it returns this error.
    #[error("the fixture panicked in {0}")]
    FixturePanicked(&'static str),
    /// A fixture's block would take the cycle's tableau beyond its size limit (see
    /// [`SizeLimits`](crate::controller::SizeLimits)); nothing was allocated.
    #[error(
        "the fixture's block of {requested} {part} takes the cycle beyond its limit of {limit} {part} \
         (the fixtures before it have {before})"
    )]
    BlockTooLarge {
        /// "rows" (objective, inequality and equality rows and slacks together) or "slacks".
        part: &'static str,
        /// What the fixture asked for.
        requested: usize,
        /// What the active fixtures before it in the cycle asked for together.
        before: usize,
        /// The limit.
        limit: usize,
    },
    /// A fixture could not be added, replaced or inserted: its `initialize` failed or panicked (the source
    /// says how). The controller is unchanged.
    #[error("fixture {fixture:?}: {source}")]
    Fixture {
        /// The fixture's name in the controller.
        fixture: Arc<str>,
        /// What went wrong.
        #[source]
        source: Box<Error>,
    },
    /// A fixture wrapped in [`Attached`](crate::fixtures::kit::Attached) (geometry on a moving frame)
    /// failed to initialise: the inner fixture's type, the frame's name and what went wrong.
    #[error("{inner} attached to frame {frame:?}: {source}")]
    Attached {
        /// The inner fixture's type ("Sphere", "Cylinder", ...).
        inner: &'static str,
        /// The frame's kinematics name.
        frame: String,
        /// What went wrong.
        #[source]
        source: Box<Error>,
    },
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

impl Error {
    /// The error itself, or for an [`Error::Fixture`] the error it wraps (what went wrong, without the
    /// fixture's name): `matches!(e.innermost(), Error::UnknownKinematics(_))`.
    pub fn innermost(&self) -> &Error {
        match self {
            Error::Fixture { source, .. } | Error::Attached { source, .. } => source.innermost(),
            other => other,
        }
    }
}
