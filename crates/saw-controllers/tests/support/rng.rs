//! The deterministic pseudo-random sequences of the tests: fixed sequences, so that a failure names a seed
//! (or key) that reproduces it.

/// xorshift64*: a fixed sequence of 64-bit values from a non-zero seed.
pub struct Rng(pub u64);

impl Rng {
    /// The next value of the sequence.
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
}

/// SplitMix64's mix of an integer key: a well-spread 64-bit value per key, no state.
pub fn mix(key: u64) -> u64 {
    let mut z = key.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A deterministic value in [-1, 1) for an integer key.
pub fn noise(key: u64) -> f64 {
    (mix(key) >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}
