//! The damper rows of the plane, polytope, sphere and limit fixtures on the test arm with a tool tip: the
//! tip, the configurations of the finite-difference checks, and the check of one row against the gradient
//! of its distance and the recovery rule's right-hand side.

use nalgebra::{Isometry3, Vector3};

use super::arm::{ArmState, Q_HOME, arm_kinematics};
use super::finite_differences::gradient;
use super::tableau::Filled;

pub const TIP: [f64; 3] = [0.02, -0.01, 0.1];

pub fn configs() -> Vec<[f64; 7]> {
    vec![
        Q_HOME,
        [0.5, 0.2, -0.3, -1.5, 0.4, 1.2, -0.2],
        [-0.7, -0.8, 0.6, -2.4, -0.5, 2.0, 1.1],
    ]
}

/// The arm with a tool tip "tip" offset from the flange.
pub fn arm(q: &[f64]) -> ArmState {
    let mut a = ArmState::new(q);
    a.state
        .add_offset_kinematics(
            "tip",
            "flange",
            Isometry3::translation(TIP[0], TIP[1], TIP[2]),
        )
        .unwrap();
    a.set_q(q);
    a
}

pub fn tip(q: &[f64]) -> Vector3<f64> {
    let (f, _) = arm_kinematics(q);
    (f * nalgebra::Point3::new(TIP[0], TIP[1], TIP[2])).coords
}

/// The period every fill of these tests uses.
pub const FILL_DT: f64 = 0.01;
/// The default recovery rates (m/s for Cartesian distances, rad/s for joints).
pub const CART: f64 = 0.02;
pub const JOINT: f64 = 0.1;

/// Asserts that row `row` is the gradient of g and that b is the recovery rule's right-hand side.
pub fn assert_row(
    f: &Filled,
    row: usize,
    g: &dyn Fn(&[f64]) -> f64,
    q: &[f64],
    gain: f64,
    margin: f64,
    rate: f64,
    slack_limit: f64,
) {
    let grad = gradient(g, q, 1e-6);
    for j in 0..7 {
        assert!(
            (grad[j] - f.a[row][j]).abs() < 1e-7,
            "row {row} col {j}: fd {} vs {}",
            grad[j],
            f.a[row][j]
        );
    }
    // The recovery rule: the damper down to the depth l / gain the user's slack allows (l its limit, the
    // slack's coefficient 1), past it a push-out on the hard gap h = gap + l / gain of at most rate dt per
    // cycle (FILL_DT the period of every fill in these tests).
    let gap = g(q) - margin;
    let hard = gap + slack_limit / gain;
    let want = if hard >= 0.0 {
        -gain * gap
    } else {
        (gain * -hard).min(rate * FILL_DT)
    };
    assert!(
        (f.b[row] - want).abs() < 1e-12,
        "rhs of row {row}: {} vs {want}",
        f.b[row]
    );
}
