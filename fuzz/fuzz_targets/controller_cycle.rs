//! A controller with a set of library fixtures (plane, sphere, joint limits, joint velocity limits,
//! follow, cylinder, mesh) fed arbitrary state decoded from the bytes, for a few cycles. The invariant
//! (`crates/saw-controllers/tests/fuzz_support/controller_cycle.rs`, shared with the stable test
//! `tests/fuzz_controller_cycle.rs`): the command is finite and either OK with every row of the tableau
//! holding to a relative tolerance, or exactly zero with a named culprit; never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../../crates/saw-controllers/tests/fuzz_support/controller_cycle.rs"]
mod controller_cycle;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = controller_cycle::check_controller_bytes(data) {
        panic!("invariant broken: {e}");
    }
});
