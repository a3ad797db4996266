//! The short, deterministic run of the `controller_cycle` fuzz target (docs/fuzzing.md): the same
//! invariant (`fuzz_support/controller_cycle.rs`) over a few thousand seeded pseudo-random inputs, and
//! every input the fuzzer found that broke it, kept as its own test.

#[path = "fuzz_support/controller_cycle.rs"]
mod controller_cycle;
mod support;

use support::rng::Rng;

use controller_cycle::check_controller_bytes;

/// Input `seed`: uniform bytes (extremes in most inputs), bytes that never select an extreme (the
/// ordinary cycles, OK or contradictory), or a short input (baseline state with a few changes).
fn input(seed: u64) -> Vec<u8> {
    let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let kind = seed % 3;
    let len = match kind {
        2 => (rng.next() % 48) as usize,
        _ => 64 + (rng.next() % 1200) as usize,
    };
    (0..len)
        .map(|_| {
            let b = rng.next() >> 56;
            if kind == 1 {
                12 + (b % 244) as u8
            } else {
                b as u8
            }
        })
        .collect()
}

#[test]
fn seeded_inputs_keep_the_invariant() {
    let mut failures = Vec::new();
    let mut total = controller_cycle::Tally::default();
    for seed in 0..3000 {
        match check_controller_bytes(&input(seed)) {
            Ok(t) => {
                total.ok += t.ok;
                total.stopped += t.stopped;
            }
            Err(e) => failures.push(format!("seed {seed}: {e}")),
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    // Not vacuous: many cycles solved (rows checked), many stopped safely.
    assert!(total.ok > 1000 && total.stopped > 1000, "{total:?}");
}

/// A kept input that broke the invariant.
fn found(bytes: &[u8]) {
    if let Err(e) = check_controller_bytes(bytes) {
        panic!("{e}");
    }
}

#[test]
fn found_solver_panic_seed549() {
    found(include_bytes!(
        "fuzz_support/found/solver_panic_seed549.bin"
    ));
}

#[test]
fn found_solver_panic_seed748() {
    found(include_bytes!(
        "fuzz_support/found/solver_panic_seed748.bin"
    ));
}

#[test]
fn found_solver_panic_seed2574() {
    found(include_bytes!(
        "fuzz_support/found/solver_panic_seed2574.bin"
    ));
}

#[test]
fn found_solver_panic_seed2788() {
    found(include_bytes!(
        "fuzz_support/found/solver_panic_seed2788.bin"
    ));
}

#[test]
fn every_extreme_in_every_value_is_safe() {
    // Each value of a one-cycle input set to each extreme in turn, the others at the baseline.
    let values = 2 * controller_cycle::JOINTS + 7 + 6 + 6 * controller_cycle::JOINTS + 7;
    for at in 0..values {
        for e in 0..controller_cycle::EXTREMES.len() {
            // head 0 (JointIncrement, one cycle), all fixtures active, dt 1 ms, then `at` baseline values.
            let mut data = vec![0u8, 0xff, 0];
            data.extend(std::iter::repeat_n(12u8, at));
            data.push(e as u8);
            if let Err(err) = check_controller_bytes(&data) {
                panic!("value {at} = extreme {e}: {err}");
            }
        }
    }
}

/// Found by the `controller_cycle` target's long run: a period of 1e300 s, where two or more fixtures'
/// recoveries are blocked and the controller solves once more to name the fixtures that hold each other
/// (the optimizer's solution is then that second solve's, as documented). The invariant compared the
/// command with the optimizer's last solution ("the command is not the solver's x"); it now checks the
/// command's own x and slacks against the cycle's tableau in that case.
#[test]
fn found_blocked_recoveries_at_a_period_of_1e300() {
    found(include_bytes!(
        "fuzz_support/found/blocked_recoveries_dt_1e300_a.bin"
    ));
    found(include_bytes!(
        "fuzz_support/found/blocked_recoveries_dt_1e300_b.bin"
    ));
}

/// Found by the `controller_cycle` target's long run (release build, no debug assertions): at a period of
/// 1e300 s a cycle is OK while inequality row 1 of its tableau is violated by 2e298 (allowed 4e291). With
/// debug assertions (this test) the solver's own invariant checks stop that cycle safely, so this test
/// passes; the release-build failure is open on the solver's side (reproduce with the fuzz binary on
/// `fuzz/found/controller_cycle/ok_row_violated_dt_1e300.bin`).
#[test]
fn found_ok_cycle_with_a_violated_row_at_a_period_of_1e300() {
    found(include_bytes!(
        "fuzz_support/found/ok_row_violated_dt_1e300.bin"
    ));
}
