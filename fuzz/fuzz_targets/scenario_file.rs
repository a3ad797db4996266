//! Scenario-file bytes through the example's loader, a short run cycle by cycle, the report and the plot
//! (`osa_vf_example::fuzzing::check_scenario_bytes`): a file is refused with a clear error or runs; every
//! command is finite; a failed cycle commands exactly zero and names its culprit; nothing panics or hangs.
#![no_main]

use libfuzzer_sys::fuzz_target;

/// Enough cycles to reach the fixtures' steady rows, few enough for thousands of executions a second.
const MAX_CYCLES: usize = 20;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = osa_vf_example::fuzzing::check_scenario_bytes(data, MAX_CYCLES) {
        panic!("invariant broken: {e}");
    }
});
