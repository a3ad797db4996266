//! Cylinder (tube / rod) fixture: rows against finite differences, parameter validation, modes, slack, and
//! closed loops on the test arm.
mod support;

use support::arm::{ArmState, CONFIGS, Q_HOME, arm_kinematics};
use support::closed_loop::simulate;
use support::finite_differences::{assert_close, gradient};
use support::objectives::Track;
use support::tableau::fixture_rows;

use std::f64::consts::PI;

use nalgebra::{Isometry3, Vector3};
use saw_controllers::fixtures::Cylinder;
use saw_controllers::{Error, Fixture, Mode};

fn flange_p(q: &[f64]) -> Vector3<f64> {
    arm_kinematics(q).0.translation.vector
}

fn radial(a: &Vector3<f64>, u: &Vector3<f64>, p: &Vector3<f64>) -> Vector3<f64> {
    let d = p - a;
    d - u * u.dot(&d)
}

#[test]
fn inside_rows_match_finite_differences() {
    let axis_in = Vector3::new(0.2, -0.1, 2.0); // not unit: the fixture normalises it
    let u = axis_in.normalize();
    let (r, m, sides, gain) = (0.05, 0.01, 8, 0.5);
    for q in CONFIGS {
        let p0 = flange_p(&q);
        // Axis through a point 3 cm off the flange origin.
        let a = p0 + Vector3::new(0.03, 0.01, 0.0);
        let mut cyl = Cylinder::inside("flange", a, axis_in, r, sides)
            .unwrap()
            .with_margin(m)
            .unwrap()
            .with_gain(gain)
            .unwrap();
        let arm = ArmState::new(&q);
        cyl.initialize(&arm.state).unwrap();
        let filled = fixture_rows(&mut cyl, &arm.state, Mode::JointIncrement, 0.01).unwrap();
        assert_eq!(filled.a.len(), sides);
        let delta = radial(&a, &u, &p0);
        let e1 = delta.normalize();
        let e2 = u.cross(&e1);
        // The circumscribed polygon, face 0 tangent at the nearest point of the circle r - m.
        let rho0 = r - m;
        for i in 0..sides {
            let th = 2.0 * PI * i as f64 / sides as f64;
            let n = e1 * th.cos() + e2 * th.sin();
            // h(q) = n . delta(q): the row is -grad h, the rhs -gain (rho0 - h).
            let g = gradient(|q| n.dot(&radial(&a, &u, &flange_p(q))), &q, 1e-6);
            let minus_g: Vec<f64> = g.iter().map(|x| -x).collect();
            assert_close(&filled.a[i], &minus_g, 1e-8, "inside row");
            let want = -gain * (rho0 - n.dot(&delta));
            assert!((filled.b[i] - want).abs() < 1e-12, "rhs {i}");
        }
    }
}

#[test]
fn outside_row_is_the_gradient_of_the_distance_with_a_unit_normal() {
    // Upstream wrote v^T J with v = p - c not normalised: the row was |v| times the distance gradient.
    let axis = Vector3::new(0.0, 0.0, 1.0);
    let (r, m) = (0.1, 0.02);
    for q in CONFIGS {
        let p0 = flange_p(&q);
        let a = p0 + Vector3::new(-0.3, 0.2, 0.5); // radial distance sqrt(0.13) = 0.36
        let mut cyl = Cylinder::outside("flange", a, axis, r)
            .unwrap()
            .with_margin(m)
            .unwrap();
        let arm = ArmState::new(&q);
        cyl.initialize(&arm.state).unwrap();
        let filled = fixture_rows(&mut cyl, &arm.state, Mode::JointIncrement, 0.01).unwrap();
        assert_eq!(filled.a.len(), 1);
        let dist = |q: &[f64]| radial(&a, &axis, &flange_p(q)).norm();
        let g = gradient(dist, &q, 1e-6);
        assert_close(&filled.a[0], &g, 1e-8, "outside row");
        assert!((filled.b[0] + (dist(&q) - r - m)).abs() < 1e-12);
        // The upstream row (unnormalised v) differs by the factor |v| = 0.36.
        let v = radial(&a, &axis, &p0);
        let (_, jac) = arm_kinematics(&q);
        let upstream: Vec<f64> = (0..7)
            .map(|j| v.x * jac[(0, j)] + v.y * jac[(1, j)] + v.z * jac[(2, j)])
            .collect();
        let diff: f64 = upstream
            .iter()
            .zip(&filled.a[0])
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(
            diff > 1e-3,
            "the row must not be the upstream unnormalised one"
        );
    }
}

#[test]
fn velocity_mode_scales_the_x_coefficients_by_dt() {
    let q = Q_HOME;
    let p0 = flange_p(&q);
    let dt = 0.004;
    for mut cyl in [
        Cylinder::inside(
            "flange",
            p0 + Vector3::new(0.01, 0.0, 0.0),
            Vector3::z(),
            0.05,
            6,
        )
        .unwrap(),
        Cylinder::outside(
            "flange",
            p0 + Vector3::new(0.1, 0.0, 0.0),
            Vector3::z(),
            0.05,
        )
        .unwrap(),
    ] {
        let arm = ArmState::new(&q);
        cyl.initialize(&arm.state).unwrap();
        let inc = fixture_rows(&mut cyl, &arm.state, Mode::JointIncrement, dt).unwrap();
        let vel = fixture_rows(&mut cyl, &arm.state, Mode::JointVelocity, dt).unwrap();
        for i in 0..inc.a.len() {
            let scaled: Vec<f64> = inc.a[i].iter().map(|x| x * dt).collect();
            assert_close(&vel.a[i], &scaled, 1e-15, "velocity row");
        }
        assert_close(&vel.b, &inc.b, 0.0, "rhs");
    }
}

#[test]
fn slack_softens_every_row() {
    let q = Q_HOME;
    let p0 = flange_p(&q);
    let mut cyl = Cylinder::inside("flange", p0, Vector3::z(), 0.05, 5)
        .unwrap()
        .with_slack(3.0, 0.01)
        .unwrap()
        .with_gain(0.5)
        .unwrap();
    let arm = ArmState::new(&q);
    cyl.initialize(&arm.state).unwrap();
    let f = fixture_rows(&mut cyl, &arm.state, Mode::JointIncrement, 0.01).unwrap();
    assert_eq!(f.a_slack.len(), 5);
    for row in &f.a_slack {
        // The slack moves the boundary (coefficient k), not the per-cycle rate.
        assert_eq!(row, &vec![0.5]);
    }
    assert_eq!(f.slack_costs, vec![3.0]);
    assert_eq!(f.slack_limits, vec![0.01]);
    // Degenerate: the point on the axis still gives unit rows (a fixed perpendicular basis).
    for row in &f.a {
        assert!(row.iter().all(|x| x.is_finite()));
    }
    assert!(f.b.iter().all(|b| (b + 0.5 * 0.05).abs() < 1e-12));
}

#[test]
fn parameters_are_validated() {
    let p = Vector3::zeros();
    let bad = |r: Result<Cylinder, Error>| matches!(r, Err(Error::InvalidParameter { .. }));
    assert!(bad(Cylinder::inside("k", p, Vector3::zeros(), 0.1, 8)));
    assert!(bad(Cylinder::outside(
        "k",
        p,
        Vector3::new(f64::NAN, 0.0, 1.0),
        0.1
    )));
    assert!(bad(Cylinder::inside("k", p, Vector3::z(), -0.1, 8)));
    assert!(bad(Cylinder::inside("k", p, Vector3::z(), 0.0, 8)));
    assert!(bad(Cylinder::outside("k", p, Vector3::z(), -1e-3)));
    assert!(bad(Cylinder::outside("k", p, Vector3::z(), f64::INFINITY)));
    assert!(bad(Cylinder::inside("k", p, Vector3::z(), 0.1, 2)));
    assert!(bad(Cylinder::inside(
        "k",
        Vector3::new(f64::INFINITY, 0.0, 0.0),
        Vector3::z(),
        0.1,
        8
    )));
    let ok = || Cylinder::inside("k", p, Vector3::z(), 0.1, 8).unwrap();
    assert!(bad(ok().with_margin(0.1)));
    assert!(bad(ok().with_margin(-0.01)));
    assert!(bad(ok().with_gain(0.0)));
    assert!(bad(ok().with_gain(1.5)));
    assert!(bad(ok().with_gain(f64::NAN)));
    assert!(bad(ok().with_slack(-1.0, 1.0)));
    assert!(bad(ok().with_slack(1.0, -1.0)));
    assert!(ok().with_slack(1.0, f64::INFINITY).is_ok());
    assert!(
        Cylinder::outside("k", p, Vector3::z(), 0.1)
            .unwrap()
            .with_margin(0.5)
            .is_ok()
    );
}

#[test]
fn state_errors() {
    let mut arm = ArmState::new(&Q_HOME);
    let mut cyl = Cylinder::outside("nope", Vector3::zeros(), Vector3::z(), 0.1).unwrap();
    assert!(matches!(cyl.initialize(&arm.state), Err(Error::UnknownKinematics(n)) if n == "nope"));
    let mut cyl = Cylinder::outside("flange", Vector3::zeros(), Vector3::z(), 0.1).unwrap();
    assert!(matches!(
        fixture_rows(&mut cyl, &arm.state, Mode::JointIncrement, 0.01),
        Err(Error::NotInitialized)
    ));
    cyl.initialize(&arm.state).unwrap();
    arm.state.kinematics_mut(arm.flange).jacobian[(2, 3)] = f64::NAN;
    assert!(matches!(
        fixture_rows(&mut cyl, &arm.state, Mode::JointIncrement, 0.01),
        Err(Error::NonFinite { .. })
    ));
}

fn tool_offset() -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, 0.1)
}

#[test]
fn closed_loop_inside_tube_never_leaves() {
    // Tool point inside a vertical tube of radius 3 cm; the target is 20 cm away radially and 10 cm up.
    let (mut arm, tool) = support::arm::arm_with_tool(&Q_HOME, tool_offset());
    let p0 = arm.state.kinematics(tool).position();
    let (r, m, sides) = (0.03, 0.005, 8);
    let u = Vector3::new(0.1, 0.0, 1.0).normalize();
    let a = p0 + Vector3::new(0.01, 0.0, 0.0);
    let mut cyl = Cylinder::inside("tool", a, u, r, sides)
        .unwrap()
        .with_margin(m)
        .unwrap()
        .with_gain(0.5)
        .unwrap();
    let target = p0 + Vector3::new(0.2, 0.1, 0.1);
    let mut track = Track::new("tool", target, 0.002);
    let mut max_rho: f64 = 0.0;
    let mut max_along: f64 = 0.0;
    let limit = r - m;
    simulate(
        &mut arm,
        &mut [&mut cyl, &mut track],
        1000,
        Mode::JointIncrement,
        0.01,
        |arm, step, _| {
            let p = arm.state.kinematics(tool).position();
            let rho = radial(&a, &u, &p).norm();
            max_rho = max_rho.max(rho);
            max_along = max_along.max(u.dot(&(p - a)));
            // Linearisation tolerance: the arm's second-order term for 2 mm steps (documented O(|dq|^2)).
            assert!(rho <= limit + 1e-4, "step {step}: rho {rho} > {limit}");
        },
    );
    // The boundary was reached (the test is not vacuous) and the point moved along the tube.
    assert!(max_rho > (r - m) - 1e-3, "max rho {max_rho}");
    assert!(max_along > 0.05, "moved along the axis {max_along}");
}

#[test]
fn closed_loop_outside_rod_is_never_entered() {
    // A vertical rod of radius 4 cm between the tool point and its target.
    let (mut arm, tool) = support::arm::arm_with_tool(&Q_HOME, tool_offset());
    let p0 = arm.state.kinematics(tool).position();
    let (r, m) = (0.04, 0.005);
    let a = p0 + Vector3::new(0.1, 0.005, 0.0);
    let mut cyl = Cylinder::outside("tool", a, Vector3::z(), r)
        .unwrap()
        .with_margin(m)
        .unwrap()
        .with_gain(0.3)
        .unwrap();
    let target = p0 + Vector3::new(0.2, 0.0, 0.0);
    let mut track = Track::new("tool", target, 0.002);
    let mut min_rho = f64::INFINITY;
    simulate(
        &mut arm,
        &mut [&mut cyl, &mut track],
        1000,
        Mode::JointIncrement,
        0.01,
        |arm, step, _| {
            let p = arm.state.kinematics(tool).position();
            let rho = radial(&a, &Vector3::z(), &p).norm();
            min_rho = min_rho.min(rho);
            assert!(rho >= r + m - 1e-4, "step {step}: rho {rho} < {}", r + m);
        },
    );
    assert!(
        min_rho < r + m + 2e-3,
        "the rod was reached: min rho {min_rho}"
    );
    // And the tool slid around the rod towards the target.
    let p = arm.state.kinematics(tool).position();
    assert!(
        (p - target).norm() < 0.05,
        "final distance to target {}",
        (p - target).norm()
    );
}

#[test]
fn closed_loop_slack_yields_by_at_most_its_limit() {
    let (mut arm, tool) = support::arm::arm_with_tool(&Q_HOME, tool_offset());
    let p0 = arm.state.kinematics(tool).position();
    let (r, limit) = (0.04, 0.01);
    let a = p0 + Vector3::new(0.1, 0.005, 0.0);
    // A cheap slack: the target pulls the point into the rod, which yields up to `limit`.
    let mut cyl = Cylinder::outside("tool", a, Vector3::z(), r)
        .unwrap()
        .with_gain(0.3)
        .unwrap()
        .with_slack(0.05, limit)
        .unwrap();
    let mut track = Track::new("tool", a, 0.002);
    let mut min_rho = f64::INFINITY;
    simulate(
        &mut arm,
        &mut [&mut cyl, &mut track],
        600,
        Mode::JointIncrement,
        0.01,
        |arm, step, z| {
            let p = arm.state.kinematics(tool).position();
            let rho = radial(&a, &Vector3::z(), &p).norm();
            min_rho = min_rho.min(rho);
            assert!(z[7] >= -1e-9 && z[7] <= limit + 1e-9, "slack {}", z[7]);
            assert!(rho >= r - limit - 1e-4, "step {step}: rho {rho}");
        },
    );
    // It yielded (cheap slack), but not more than its limit.
    assert!(min_rho < r - 0.5 * limit, "min rho {min_rho}");
}

#[test]
fn joint_velocity_mode_gives_the_same_motion() {
    let dt = 0.01;
    let run = |mode: Mode| {
        let (mut arm, tool) = support::arm::arm_with_tool(&Q_HOME, tool_offset());
        let p0 = arm.state.kinematics(tool).position();
        let a = p0 + Vector3::new(0.01, 0.0, 0.0);
        let mut cyl = Cylinder::inside("tool", a, Vector3::z(), 0.03, 8).unwrap();
        let mut track = Track::new("tool", p0 + Vector3::new(0.1, 0.05, 0.0), 0.002);
        let mut xs = Vec::new();
        simulate(
            &mut arm,
            &mut [&mut cyl, &mut track],
            60,
            mode,
            dt,
            |_, _, z| xs.push(z[..7].to_vec()),
        );
        (arm.q(), xs)
    };
    let (q_inc, x_inc) = run(Mode::JointIncrement);
    let (q_vel, x_vel) = run(Mode::JointVelocity);
    assert_close(&q_inc, &q_vel, support::closed_loop::agreement(), "final q");
    for (xi, xv) in x_inc.iter().zip(&x_vel) {
        let scaled: Vec<f64> = xv.iter().map(|v| v * dt).collect();
        assert_close(
            xi,
            &scaled,
            support::closed_loop::agreement(),
            "x_vel dt = x_inc",
        );
    }
}
