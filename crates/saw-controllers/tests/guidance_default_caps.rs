//! Safe defaults of the guidance fixtures (issue 16 §1.4): Follow with its defaults (gain 1) commanded a
//! 10 cm step in one cycle; now its step, and StayOnAxis's, is capped by default at 0.1 m/s (and Follow's
//! rotation at 0.5 rad/s) times dt, the caps can be raised or removed, and bad caps are refused.
mod support;

use support::free_body::free_body_state;

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use saw_controllers::fixtures::StayOnAxis;
use saw_controllers::fixtures::{
    CartesianRows, DEFAULT_MAX_ANGULAR_SPEED, DEFAULT_MAX_LINEAR_SPEED, Follow,
};
use saw_controllers::{Controller, Error, Fixture, Mode, State};

/// A free body at the origin: joints 0-2 translate the frame "tool", joints 3-5 rotate it (J = I).
fn body() -> State {
    free_body_state("q", "tool", Isometry3::identity(), &[0.0; 6])
}

/// The first cycle's (translation, rotation) step of `fixture` alone on the free body.
fn first_step(fixture: impl Fixture + 'static, dt: f64, mode: Mode) -> (f64, f64) {
    let mut c = Controller::new(6, mode, body());
    c.add("guide", fixture).unwrap();
    let cmd = c.step(dt);
    assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
    let dq: Vec<f64> = cmd.joint_increments().collect();
    (
        Vector3::new(dq[0], dq[1], dq[2]).norm(),
        Vector3::new(dq[3], dq[4], dq[5]).norm(),
    )
}

fn far_pose() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.06, 0.0, 0.08),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), FRAC_PI_2),
    )
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.max(1e-3)
}

#[test]
fn follow_default_step_is_capped() {
    for dt in [0.001, 0.02] {
        for mode in [Mode::JointIncrement, Mode::JointVelocity] {
            let f = Follow::to_pose("tool", far_pose(), CartesianRows::Full).unwrap();
            let (lin, ang) = first_step(f, dt, mode);
            // The target is 10 cm and 90 degrees away: each part is exactly at its cap.
            assert!(
                close(lin, DEFAULT_MAX_LINEAR_SPEED * dt),
                "dt {dt}: {lin} m"
            );
            assert!(
                close(ang, DEFAULT_MAX_ANGULAR_SPEED * dt),
                "dt {dt}: {ang} rad"
            );
            assert!(lin <= 0.1 * dt + 1e-12 && ang <= 0.5 * dt + 1e-12);
        }
    }
}

#[test]
fn follow_cap_can_be_raised_or_removed() {
    let dt = 0.02;
    let raised = Follow::to_pose("tool", far_pose(), CartesianRows::Full)
        .unwrap()
        .with_max_speed(1.0, 2.0)
        .unwrap();
    let (lin, ang) = first_step(raised, dt, Mode::JointIncrement);
    assert!(close(lin, 1.0 * dt) && close(ang, 2.0 * dt), "{lin} {ang}");
    let free = Follow::to_pose("tool", far_pose(), CartesianRows::Full)
        .unwrap()
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap();
    let (lin, ang) = first_step(free, dt, Mode::JointIncrement);
    // Uncapped, gain 1: the whole error in one cycle (the old default).
    assert!(close(lin, 0.1) && close(ang, FRAC_PI_2), "{lin} {ang}");
    // A step cap tighter than the speed cap wins.
    let stepped = Follow::to_pose("tool", far_pose(), CartesianRows::Linear)
        .unwrap()
        .with_max_step(1e-4, f64::INFINITY)
        .unwrap();
    let (lin, _) = first_step(stepped, dt, Mode::JointIncrement);
    assert!(close(lin, 1e-4), "{lin}");
}

#[test]
fn stay_on_axis_default_step_is_capped() {
    // The z axis through (0.1, 0, 0): the tool is 10 cm from it.
    let axis = || StayOnAxis::new("tool", Vector3::new(0.1, 0.0, 0.0), Vector3::z()).unwrap();
    for dt in [0.001, 0.02] {
        let (lin, _) = first_step(axis(), dt, Mode::JointIncrement);
        assert!(close(lin, DEFAULT_MAX_LINEAR_SPEED * dt), "dt {dt}: {lin}");
    }
    let (lin, _) = first_step(
        axis().with_max_speed(1.0).unwrap(),
        0.02,
        Mode::JointIncrement,
    );
    assert!(close(lin, 0.02), "{lin}");
    let (lin, _) = first_step(
        axis().with_max_speed(f64::INFINITY).unwrap(),
        0.02,
        Mode::JointIncrement,
    );
    assert!(close(lin, 0.1), "{lin}");
}

#[test]
fn bad_caps_are_refused() {
    let f = || Follow::to_pose("tool", far_pose(), CartesianRows::Full).unwrap();
    let bad = |r: Result<_, Error>| {
        matches!(
            r,
            Err(Error::InvalidParameter {
                fixture: "Follow",
                ..
            })
        )
    };
    assert!(bad(f().with_max_speed(0.0, 1.0)));
    assert!(bad(f().with_max_speed(1.0, f64::NAN)));
    assert!(bad(f().with_max_speed(-1.0, 1.0)));
    let axis = StayOnAxis::new("tool", Vector3::zeros(), Vector3::z()).unwrap();
    assert!(matches!(
        axis.with_max_speed(0.0),
        Err(Error::InvalidParameter {
            parameter: "max_speed",
            ..
        })
    ));
}
