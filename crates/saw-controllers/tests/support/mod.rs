//! The one test support module of the saw-controllers tests, by concern. Every test file declares
//! `mod support;` and uses what it needs:
//! - [`arm`]: the 7-joint test arm (the Panda's kinematics), its state, tool frames, test configurations;
//! - [`point_robot`]: a Cartesian point robot (q = p) closed through the controller;
//! - [`tableau`]: one cycle of the tableau protocol without the controller, and reading a fixture's rows back;
//! - [`reference`]: an independent reference solve of a tableau (Clarabel called directly);
//! - [`objectives`]: tracking objectives (test-local fixtures) that drive the arm against a boundary;
//! - [`closed_loop`]: closed loops of the test arm through the tableau protocol, cross-checked;
//! - [`free_body`]: a free-flying 6-joint body (J = I);
//! - [`finite_differences`]: central differences, the independent check of every row;
//! - [`rng`]: the deterministic pseudo-random sequences of the tests;
//! - [`mesh_shapes`]: triangle meshes for the mesh fixture;
//! - [`moving_frames`]: region fixtures on moving frames, closed through the controller;
//! - [`damper_rows`]: the tool tip and the check of a damper row against its distance's gradient;
//! - [`counting`]: the counting global allocator of the allocation tests;
//! - [`conformance`]: the macro every library fixture is run through (`tests/conformance.rs`).
#![allow(dead_code, unused_macros)]

pub mod arm;
pub mod closed_loop;
pub mod conformance;
pub mod counting;
pub mod damper_rows;
pub mod finite_differences;
pub mod free_body;
pub mod mesh_shapes;
pub mod moving_frames;
pub mod objectives;
pub mod point_robot;
pub mod reference;
pub mod rng;
pub mod tableau;
