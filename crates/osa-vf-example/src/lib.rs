//! # osa-vf-example
//!
//! A simulated 7-joint arm (the Franka Panda, from its URDF) under virtual fixtures: the place to start.
//! The library part runs a scenario headless ([`run_scenario`]); the binary adds the CLI, the live
//! progress line, the table, the CSV log and the SVG plots.
//!
//! - [`robot`]: the tool's link on the `robot-model` crate's URDF model: its frame and Jacobian, into caller
//!   storage.
//! - [`scenario`]: the JSON scenario files (`examples/scenarios/*.json`).
//! - [`build`]: scenario constraints -> the fixture library's fixtures, added to a controller.
//! - [`sim`]: the loop ([`Simulation`]: one cycle at a time, for benchmarks); [`boundary`]: the boundaries measured independently of the fixtures' rows.
//! - [`report`]: the table, the CSV log, the JSON summary; [`plot`]: the SVG plots.
//! - [`fuzzing`]: a scenario file's bytes through load and a short run, with the invariants checked (for a
//!   fuzz target and the deterministic input test).

pub mod boundary;
pub mod build;
pub mod fuzzing;
pub mod plot;
pub mod report;
pub mod robot;
pub mod scenario;
pub mod sim;

mod error;

pub use error::Error;
pub use report::Summary;
pub use robot::Robot;
pub use scenario::Scenario;
pub use sim::{RunOptions, RunResult, Simulation, run_scenario};
