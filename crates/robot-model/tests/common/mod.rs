//! Shared by the integration tests: the test robots and a deterministic generator of configurations.

#![allow(dead_code)]

use robot_model::Model;

/// The second test robot's file: a torso with two arms (a tree, a prismatic lift, continuous and mimic
/// joints).
pub const TORSO_PATH: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/assets/torso_two_arms.urdf"
);
/// The shipped Panda's file.
pub const PANDA_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/panda_arm.urdf");

pub fn torso() -> Model {
    Model::from_urdf_file(TORSO_PATH).unwrap()
}

/// A small deterministic generator (xorshift).
pub struct Rng(pub u64);

impl Rng {
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }

    /// A configuration strictly inside the position limits (within [-3, 3] for a continuous joint).
    pub fn config(&mut self, m: &Model) -> Vec<f64> {
        m.joints()
            .iter()
            .map(|j| {
                let (lo, hi) = (j.lower.max(-3.0), j.upper.min(3.0));
                lo + (hi - lo) * (0.05 + 0.9 * self.next())
            })
            .collect()
    }
}
