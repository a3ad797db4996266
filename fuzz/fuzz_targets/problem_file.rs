//! Problem-file text through the CLI's parser, then both backends; every answer audited
//! (`nmr_control_optimizer::audit`): Optimal means every row holds and the objective is finite, x is never
//! NaN, nothing panics.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data)
        && let Err(e) = nmr_control_optimizer::audit::check_problem_text(text)
    {
        panic!("invariant broken: {e}\n{text}");
    }
});
