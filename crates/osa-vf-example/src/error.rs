//! The example's errors: a bad robot description, a bad scenario file, I/O, and the layers below.

use std::path::PathBuf;

/// Everything that can go wrong before or while running a scenario. A mathematical outcome of a cycle (an
/// infeasible tableau) is not an error: it is a status in the run's report.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The URDF could not be parsed.
    #[error("URDF: {0}")]
    Urdf(String),
    /// The URDF parsed but does not describe a usable serial chain.
    #[error("robot model: {0}")]
    Robot(String),
    /// A joint-position vector of the wrong length or holding a non-finite value.
    #[error("joint positions: {0}")]
    JointPositions(String),
    /// A scenario file is malformed. `fixture` and `field` name where, when known.
    #[error("scenario {scenario}: {}{}{message}",
        fixture.as_deref().map(|f| format!("fixture {f:?}: ")).unwrap_or_default(),
        field.as_deref().map(|f| format!("field `{f}`: ")).unwrap_or_default())]
    Scenario {
        /// The scenario's name or file.
        scenario: String,
        /// The fixture (its name, or its index and type) the problem is in.
        fixture: Option<String>,
        /// The field.
        field: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// A run option (the command line's or [`RunOptions`](crate::RunOptions)') is out of range.
    #[error("option `{option}`: {message}")]
    InvalidOption {
        /// The option.
        option: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The plot could not be drawn.
    #[error("plot: {0}")]
    Plot(String),
    /// The fixture layer refused a fixture or a state.
    #[error(transparent)]
    Controller(#[from] saw_controllers::Error),
    /// The optimizer was misused.
    #[error(transparent)]
    Optimizer(#[from] nmr_control_optimizer::Error),
}
