//! # nmr-control-optimizer
//!
//! The tableau and the solvers of virtual-fixture robot control: a re-creation, in Rust, of JHU cisst's
//! `nmrConstraintOptimizer` (formerly `nmrControlOptimizer`).
//!
//! Every control cycle each active virtual fixture writes rows into a tableau, and the optimizer solves
//!
//! ```text
//! minimise   ||C x - d||^2 + ||C_s s||^2
//! subject to A [x; s] >= b,   E [x; s] = f,   0 <= s <= s_max
//! ```
//!
//! for the motion command x; the slacks s soften chosen constraints at a cost.
//!
//! - [`ControlOptimizer`]: the per-cycle tableau protocol (reserve, allocate, block, solve).
//! - [`Problem`]: the one-shot API, and JSON problem files.
//! - [`Solution`], [`Status`], [`Constraint`]: the outcome, multipliers, active set and the Farkas certificate
//!   of a contradiction.
//! - [`Settings`], [`BackendKind`]: tolerances, iteration limit, warm start, backend.
//! - [`Error`]: misuse (shapes, NaN, malformed files). A mathematical outcome is never an error.

mod backend;
mod block;
mod columns;
mod dense;
mod error;
mod problem;
mod problem_file;
mod settings;
mod solution;
mod status;
mod tableau;

pub use backend::{ActiveSetSolver, ClarabelSolver, Solver};
pub use block::{Block, BlockSize, Rows};
pub use error::{Error, Part};
pub use problem::{Problem, ProblemRef};
pub use settings::{BackendKind, Settings};
pub use solution::{Constraint, Solution};
pub use status::Status;
pub use tableau::ControlOptimizer;

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;
