//! Small problems built from bytes (ordinary numbers and the doubles' extremes), solved by both backends;
//! every answer audited as in `problem_file`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = nmr_control_optimizer::audit::check_problem_bytes(data) {
        panic!("invariant broken: {e}");
    }
});
