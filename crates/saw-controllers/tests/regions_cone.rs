//! Cone fixture (tool axis within a cone of directions): rows against finite differences, degenerate cases,
//! parameter validation, modes, and closed loops on the test arm.
mod support;

use support::arm::{ArmState, CONFIGS, Q_HOME, arm_kinematics};
use support::closed_loop::simulate;
use support::finite_differences::{assert_close, gradient};
use support::objectives::Track;
use support::tableau::fixture_rows;

use std::f64::consts::PI;

use nalgebra::{UnitQuaternion, Vector3};
use saw_controllers::fixtures::Cone;
use saw_controllers::{Error, Fixture, Mode};

fn tool_z(q: &[f64]) -> Vector3<f64> {
    arm_kinematics(q).0.rotation * Vector3::z()
}

fn angle(z: &Vector3<f64>, a: &Vector3<f64>) -> f64 {
    z.cross(a).norm().atan2(z.dot(a))
}

/// A direction at `theta` from z (rotated about a perpendicular of z).
fn tilted(z: &Vector3<f64>, theta: f64) -> Vector3<f64> {
    let p = z.cross(&Vector3::new(0.3, -0.5, 0.8)).normalize();
    UnitQuaternion::from_scaled_axis(p * theta) * z
}

#[test]
fn row_is_minus_the_gradient_of_the_angle() {
    let (alpha, m, gain) = (0.4, 0.05, 0.7);
    for (i, q) in CONFIGS.iter().enumerate() {
        let z0 = tool_z(q);
        let a = tilted(&z0, 0.2 + 0.2 * i as f64); // inside, near the boundary, outside
        let mut cone = Cone::new("flange", Vector3::new(0.0, 0.0, 3.0), a * 2.0, alpha)
            .unwrap()
            .with_margin(m)
            .unwrap()
            .with_gain(gain)
            .unwrap();
        let arm = ArmState::new(q);
        cone.initialize(&arm.state).unwrap();
        let f = fixture_rows(&mut cone, &arm.state, Mode::JointIncrement, 0.01).unwrap();
        let g = gradient(|q| angle(&tool_z(q), &a), q, 1e-6);
        let minus_g: Vec<f64> = g.iter().map(|x| -x).collect();
        assert_close(&f.a[0], &minus_g, 1e-8, "cone row");
        let theta = angle(&z0, &a);
        // The damper outside the band; inside it (theta > alpha - m) the recovery push-out, at most
        // 0.1 rad/s (the default recovery rate) times dt.
        let gap = alpha - m - theta;
        let want = if gap >= 0.0 {
            -gain * gap
        } else {
            (gain * -gap).min(0.1 * 0.01)
        };
        assert!((f.b[0] - want).abs() < 1e-12, "{} vs {want}", f.b[0]);
        assert!((cone.angle(&arm_kinematics(q).0.rotation) - theta).abs() < 1e-12);
        // It is the cosine form (z x a)^T J_w >= -k (a.z - cos alpha) divided by sin(theta).
        let (_, jac) = arm_kinematics(q);
        let w = z0.cross(&a);
        for j in 0..7 {
            let cos_form = w.x * jac[(3, j)] + w.y * jac[(4, j)] + w.z * jac[(5, j)];
            assert!((f.a[0][j] * theta.sin() - cos_form).abs() < 1e-12);
        }
    }
}

#[test]
fn degenerate_directions() {
    let q = Q_HOME;
    let z0 = tool_z(&q);
    let arm = ArmState::new(&q);
    // z = a: no constraint this cycle (0 x >= negative).
    let mut cone = Cone::new("flange", Vector3::z(), z0, 0.3).unwrap();
    cone.initialize(&arm.state).unwrap();
    let f = fixture_rows(&mut cone, &arm.state, Mode::JointIncrement, 0.01).unwrap();
    assert!(f.a[0].iter().all(|x| x.abs() < 1e-6));
    assert!((f.b[0] + 0.3).abs() < 1e-9);
    // z = -a: a perpendicular rotation is required, at the recovery rate (0.1 rad/s for 0.01 s), not
    // the whole way in one cycle (which was 1830 rad/s at a joint).
    let mut cone = Cone::new("flange", Vector3::z(), -z0, 0.3)
        .unwrap()
        .with_gain(0.5)
        .unwrap();
    cone.initialize(&arm.state).unwrap();
    let f = fixture_rows(&mut cone, &arm.state, Mode::JointIncrement, 0.01).unwrap();
    assert!(f.a[0].iter().all(|x| x.is_finite()));
    assert!(f.a[0].iter().map(|x| x * x).sum::<f64>() > 0.1);
    assert!((f.b[0] - 0.1 * 0.01).abs() < 1e-12);
}

#[test]
fn velocity_mode_scales_the_x_coefficients_by_dt() {
    let q = Q_HOME;
    let arm = ArmState::new(&q);
    let a = tilted(&tool_z(&q), 0.5);
    let mut cone = Cone::new("flange", Vector3::z(), a, 0.3)
        .unwrap()
        .with_slack(2.0, 0.1)
        .unwrap();
    cone.initialize(&arm.state).unwrap();
    let dt = 0.002;
    let inc = fixture_rows(&mut cone, &arm.state, Mode::JointIncrement, dt).unwrap();
    let vel = fixture_rows(&mut cone, &arm.state, Mode::JointVelocity, dt).unwrap();
    let scaled: Vec<f64> = inc.a[0].iter().map(|x| x * dt).collect();
    assert_close(&vel.a[0], &scaled, 1e-15, "velocity row");
    assert_eq!(vel.b, inc.b);
    // The axis is 0.2 rad outside the cone, past the 0.1 rad its slack allows: the user's slack comes off
    // the row and the recovery slack's coefficient is the push-out on the hard gap h = g + l,
    // min(gain (-h), rate dt).
    assert_eq!(inc.a_slack[0][0], 0.0);
    assert_eq!(inc.a_slack[0][1], inc.b[0]);
    assert!((inc.b[0] - 0.1 * dt).abs() < 1e-15);
    assert_eq!((inc.slack_costs[0], inc.slack_limits[0]), (2.0, 0.1));
    assert_eq!(inc.slack_limits[1], 1.0);
}

#[test]
fn parameters_are_validated() {
    let bad = |r: Result<Cone, Error>| matches!(r, Err(Error::InvalidParameter { .. }));
    let z = Vector3::z();
    assert!(bad(Cone::new("k", Vector3::zeros(), z, 0.3)));
    assert!(bad(Cone::new("k", z, Vector3::zeros(), 0.3)));
    assert!(bad(Cone::new(
        "k",
        z,
        Vector3::new(f64::NAN, 0.0, 1.0),
        0.3
    )));
    assert!(bad(Cone::new("k", z, z, 0.0)));
    assert!(bad(Cone::new("k", z, z, -0.1)));
    assert!(bad(Cone::new("k", z, z, PI)));
    assert!(bad(Cone::new("k", z, z, f64::NAN)));
    let ok = || Cone::new("k", z, z, 0.3).unwrap();
    assert!(bad(ok().with_margin(0.3)));
    assert!(bad(ok().with_margin(-0.1)));
    assert!(bad(ok().with_gain(0.0)));
    assert!(bad(ok().with_slack(f64::INFINITY, 1.0)));
    assert!(ok().with_margin(0.1).is_ok());
    assert!(Cone::new("k", z, z, 2.5).is_ok());
    let mut arm = ArmState::new(&Q_HOME);
    let mut cone = Cone::new("nope", z, z, 0.3).unwrap();
    assert!(matches!(
        cone.initialize(&arm.state),
        Err(Error::UnknownKinematics(_))
    ));
    let mut cone = Cone::new("flange", z, z, 0.3).unwrap();
    cone.initialize(&arm.state).unwrap();
    arm.state.kinematics_mut(arm.flange).jacobian[(4, 1)] = f64::INFINITY;
    assert!(matches!(
        fixture_rows(&mut cone, &arm.state, Mode::JointIncrement, 0.01),
        Err(Error::NonFinite { .. })
    ));
}

fn tilt_loop(mode: Mode, steps: usize) -> (f64, f64, Vec<f64>, Vec<Vec<f64>>) {
    let mut arm = ArmState::new(&Q_HOME);
    let z0 = tool_z(&Q_HOME);
    let p0 = arm.state.kinematics(arm.flange).position();
    let (alpha, m) = (0.3, 0.02);
    let a = tilted(&z0, 0.1);
    let mut cone = Cone::new("flange", Vector3::z(), a, alpha)
        .unwrap()
        .with_margin(m)
        .unwrap()
        .with_gain(0.5)
        .unwrap();
    // Pull the tool axis towards a direction 0.9 rad from the cone axis, 5 mrad per cycle.
    let goal = tilted(&a, 0.9);
    let mut track = Track::new("flange", p0, 0.002);
    track.tilt = Some((Vector3::z(), goal, 0.005));
    let mut max_theta: f64 = 0.0;
    let mut xs = Vec::new();
    let dt = 0.01;
    simulate(
        &mut arm,
        &mut [&mut cone, &mut track],
        steps,
        mode,
        dt,
        |arm, step, z| {
            let zt = arm.state.kinematics(arm.flange).frame.rotation * Vector3::z();
            let theta = angle(&zt, &a);
            max_theta = max_theta.max(theta);
            // Documented tolerance: phi^2 (1/sin alpha + |cot alpha|/2) for phi = 5 mrad, plus the arm.
            assert!(theta <= alpha - m + 2e-4, "step {step}: theta {theta}");
            xs.push(z[..7].to_vec());
        },
    );
    eprintln!(
        "cone: max theta - (alpha - m) = {:e}",
        max_theta - (alpha - m)
    );
    (max_theta, alpha - m, arm.q(), xs)
}

#[test]
fn closed_loop_tool_axis_stays_in_the_cone() {
    let (max_theta, limit, _, _) = tilt_loop(Mode::JointIncrement, 1000);
    assert!(
        max_theta > limit - 1e-3,
        "the boundary was reached: {max_theta}"
    );
}

#[test]
fn joint_velocity_mode_gives_the_same_motion() {
    let (_, _, q_inc, x_inc) = tilt_loop(Mode::JointIncrement, 60);
    let (_, _, q_vel, x_vel) = tilt_loop(Mode::JointVelocity, 60);
    let tol = support::closed_loop::agreement();
    assert_close(&q_inc, &q_vel, tol, "final q");
    for (xi, xv) in x_inc.iter().zip(&x_vel) {
        let scaled: Vec<f64> = xv.iter().map(|v| v * 0.01).collect();
        assert_close(xi, &scaled, tol, "x_vel dt = x_inc");
    }
}
