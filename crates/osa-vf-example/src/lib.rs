//! # osa-vf-example
//!
//! A simulated 7-joint arm (the Franka Panda, from its URDF) under virtual fixtures: the place to start.
//! The library part runs a scenario headless ([`run_scenario`]); the binary adds the CLI, the live
//! progress line, the table, the CSV log and the SVG plots.

pub mod robot;
pub mod scenario;

mod error;

pub use error::Error;
pub use robot::Robot;
