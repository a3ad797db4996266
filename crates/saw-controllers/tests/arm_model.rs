//! The test arm's Jacobian agrees with finite differences of its forward kinematics.
mod support;

use support::arm::{Q_HOME, arm_kinematics};
use support::finite_differences::gradient;

#[test]
fn jacobian_matches_finite_differences() {
    let (_, jac) = arm_kinematics(&Q_HOME);
    for k in 0..3 {
        let g = gradient(|q| arm_kinematics(q).0.translation.vector[k], &Q_HOME, 1e-6);
        for j in 0..7 {
            assert!(
                (g[j] - jac[(k, j)]).abs() < 1e-8,
                "row {k} col {j}: {} vs {}",
                g[j],
                jac[(k, j)]
            );
        }
    }
    // Angular rows: d R / dq_j R^T = [w_j]x.
    let (f0, _) = arm_kinematics(&Q_HOME);
    for j in 0..7 {
        let mut q = Q_HOME;
        q[j] += 1e-6;
        let (f1, _) = arm_kinematics(&q);
        let w = (f1.rotation * f0.rotation.inverse()).scaled_axis() / 1e-6;
        for k in 0..3 {
            assert!(
                (w[k] - jac[(3 + k, j)]).abs() < 1e-6,
                "angular row {k} col {j}"
            );
        }
    }
}
