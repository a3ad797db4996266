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
