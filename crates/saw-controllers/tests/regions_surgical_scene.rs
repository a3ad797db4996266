//! The four fixtures together in one closed loop (a shaft through a port, its axis within a cone, the tip
//! kept out of a box and away from a rod), solved every cycle by the project's optimizer and cross-checked
//! against an independent Clarabel solve of the same tableau.
mod support;

use support::arm::{Q_HOME, arm_with_tool};
use support::closed_loop::simulate_cross_checked;
use support::objectives::Track;

use nalgebra::{Isometry3, Vector3};
use saw_controllers::fixtures::Cone;
use saw_controllers::fixtures::Cylinder;
use saw_controllers::fixtures::MeshForbiddenRegion;
use saw_controllers::fixtures::Rcm;

#[test]
fn surgical_scene_holds_every_boundary_and_matches_the_reference() {
    let (mut arm, tool) = arm_with_tool(&Q_HOME, Isometry3::translation(0.0, 0.0, 0.2));
    let kin = arm.state.kinematics(tool);
    let (p0, s0) = (kin.position(), kin.frame.rotation * Vector3::z());
    let port = p0 - s0 * 0.1;
    let tol = 0.001;
    let mut rcm = Rcm::new("tool", Vector3::z(), port, 8, tol)
        .unwrap()
        .with_gain(0.5)
        .unwrap();
    let alpha = 0.35;
    let mut cone = Cone::new("tool", Vector3::z(), s0, alpha)
        .unwrap()
        .with_gain(0.5)
        .unwrap();
    // A box just beside the tip (in a direction perpendicular to the shaft) and a rod on the far side.
    let side = s0.cross(&Vector3::new(0.3, 0.5, 0.8)).normalize();
    let other = s0.cross(&side);
    let h = Vector3::new(0.015, 0.015, 0.015);
    let box_centre = p0 + side * 0.03;
    let mut mesh = MeshForbiddenRegion::cuboid("tool", box_centre, h, 0.02)
        .unwrap()
        .with_margin(0.002)
        .unwrap()
        .with_gain(0.4)
        .unwrap();
    let probe = mesh.clone();
    let rod_point = p0 - other * 0.03;
    let mut rod = Cylinder::outside("tool", rod_point, s0, 0.005)
        .unwrap()
        .with_margin(0.002)
        .unwrap()
        .with_gain(0.4)
        .unwrap();
    // The target lies behind the box and out of the cone: the tip must stop at the boundaries.
    let mut track = Track::new("tool", p0 + side * 0.06 - other * 0.04 + s0 * 0.01, 0.002);
    let mut min_box: f64 = f64::INFINITY;
    let mut max_angle: f64 = 0.0;
    let worst = simulate_cross_checked(
        &mut arm,
        &mut [&mut rcm, &mut cone, &mut mesh, &mut rod, &mut track],
        400,
        1e-5,
        |arm, step, _| {
            let kin = arm.state.kinematics(tool);
            let (p, s) = (kin.position(), kin.frame.rotation * Vector3::z());
            let d = p - port;
            let e = d - s * s.dot(&d);
            assert!(
                e.norm() <= tol + 5e-5,
                "step {step}: rcm offset {}",
                e.norm()
            );
            let angle = s.cross(&s0).norm().atan2(s.dot(&s0));
            max_angle = max_angle.max(angle);
            assert!(angle <= alpha + 2e-4, "step {step}: cone angle {angle}");
            let sd = probe.signed_distance(&p);
            min_box = min_box.min(sd);
            assert!(sd >= 0.002 - 1e-4, "step {step}: box distance {sd}");
            let r = p - rod_point;
            let rho = (r - s0 * s0.dot(&r)).norm();
            assert!(rho >= 0.007 - 1e-4, "step {step}: rod distance {rho}");
        },
    );
    eprintln!(
        "combined: worst optimizer-reference difference {worst:e}, min box distance {min_box}, max angle {max_angle}"
    );
    // Something was active: the box or the cone was reached.
    assert!(
        min_box < 0.002 + 2e-3 || max_angle > alpha - 1e-2,
        "min box {min_box}, max angle {max_angle}"
    );
}
