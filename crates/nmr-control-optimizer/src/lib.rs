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
//! - [`Error`]: misuse (shapes, NaN, malformed files, sizes beyond the limits). A mathematical outcome is
//!   never an error.
//!
//! # Which solve to call
//!
//! - **Reusable (the control loop):** one [`Solver`] kept from solve to solve, called with a [`ProblemRef`]
//!   and one reused [`Solution`] ([`Solver::solve`]), or one [`ControlOptimizer`], which owns a `Solver`
//!   ([`ControlOptimizer::solve`]). After the first solve at a size nothing is allocated, and each solve
//!   warm-starts from the previous active set.
//! - **Cold (one-off):** [`Problem::solve`] and [`Problem::solve_with`] build a new `Solver` and `Solution`
//!   every call (allocating, never warm). Use them for tests, files and offline analysis, not in a loop.
//!
//! # What `Optimal` promises
//!
//! A [`Status::Optimal`] answer has been checked before it is returned: x and the objective are finite and
//! every row and bound holds to [`Settings::feasibility_tolerance`]. Rows whose scale the solvers cannot take
//! (entries beyond about 1e60 or below 1e-60, subnormals) are equilibrated exactly by powers of two when the
//! first answer fails; an answer that cannot be had in double precision is [`Status::NumericalFailure`].
//!
//! # Size limits
//!
//! A problem or tableau may have at most [`MAX_VARIABLES`] variables (slacks included), [`MAX_ROWS`] rows and
//! [`MAX_ENTRIES`] matrix entries; beyond them [`Error::TooLarge`] is returned before anything is allocated.
//!
//! # Counting
//!
//! `num_vars` is always the number of motion variables x ([`ControlOptimizer::num_vars`], the columns of
//! [`Rows::x`]); `num_columns` is the length of z = [x; s], x plus slacks
//! ([`ControlOptimizer::num_columns`]; [`Problem::num_columns`], every column of C, as a problem does not
//! tell motion variables from slacks). `objective_rows`
//! never counts the slack-cost rows the tableau adds ([`BlockSize::objective_rows`],
//! [`ControlOptimizer::objective_rows`]).

pub mod audit;
mod backend;
mod block;
mod columns;
mod dense;
mod error;
mod limits;
mod problem;
mod problem_file;
mod settings;
mod solution;
mod status;
mod tableau;

pub use backend::{ActiveSetSolver, ClarabelSolver, Solver};
pub use block::{Block, BlockSize, Rows};
pub use error::{Error, Part};
pub use limits::{MAX_ENTRIES, MAX_ROWS, MAX_VARIABLES};
pub use problem::{Problem, ProblemRef};
pub use settings::{BackendKind, Settings};
pub use solution::{Constraint, Solution};
pub use status::Status;
pub use tableau::ControlOptimizer;

/// The crate README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
