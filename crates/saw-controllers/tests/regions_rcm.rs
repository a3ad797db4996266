//! Remote-centre-of-motion fixture: rows against finite differences (polygon and equality forms), the exact
//! pi of the tessellation, parameter validation, modes, and closed loops (the shaft pivoting about the
//! centre) on the test arm.
mod support;

use support::arm::{CONFIGS, Q_HOME, arm_kinematics, arm_with_tool};
use support::closed_loop::simulate;
use support::finite_differences::{assert_close, gradient};
use support::objectives::Track;
use support::tableau::fixture_rows;

use std::f64::consts::PI;

use nalgebra::{Isometry3, Vector3};
use saw_controllers::fixtures::Rcm;
use saw_controllers::{Error, Fixture, Mode};

const SHAFT: f64 = 0.2;

fn offset() -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, SHAFT)
}

/// Tip position and shaft direction (tool z) at q.
fn tip(q: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
    let f = arm_kinematics(q).0 * offset();
    (f.translation.vector, f.rotation * Vector3::z())
}

fn shaft_offset(q: &[f64], r: &Vector3<f64>) -> Vector3<f64> {
    let (p, s) = tip(q);
    let d = p - r;
    d - s * s.dot(&d)
}

/// A centre 10 cm up the shaft from the tip, moved `off` perpendicular to it.
fn centre(q: &[f64], off: f64) -> Vector3<f64> {
    let (p, s) = tip(q);
    let perp = s.cross(&Vector3::new(0.2, 0.9, -0.1)).normalize();
    p - s * 0.1 + perp * off
}

#[test]
fn polygon_rows_match_finite_differences() {
    let (sides, tol, gain) = (8, 0.002, 0.6);
    for q in CONFIGS {
        let r = centre(&q, 0.003);
        let mut rcm = Rcm::new("tool", Vector3::z() * 5.0, r, sides, tol)
            .unwrap()
            .with_gain(gain)
            .unwrap();
        let (arm, _) = arm_with_tool(&q, offset());
        rcm.initialize(&arm.state).unwrap();
        let f = fixture_rows(&mut rcm, &arm.state, Mode::JointIncrement, 0.01).unwrap();
        assert_eq!(f.a.len(), sides);
        let e = shaft_offset(&q, &r);
        assert!((e.norm() - 0.003).abs() < 1e-12);
        let s = tip(&q).1;
        let e1 = e.normalize();
        let e2 = s.cross(&e1);
        // Inscribed, a vertex at the nearest point: faces at (2 i + 1) pi / m from it, apothem tol cos(pi / m).
        let half = PI / sides as f64;
        let rho0 = tol * half.cos();
        for i in 0..sides {
            let th = (2 * i + 1) as f64 * half;
            let u = e1 * th.cos() + e2 * th.sin();
            let g = gradient(|q| u.dot(&shaft_offset(q, &r)), &q, 1e-6);
            let minus_g: Vec<f64> = g.iter().map(|x| -x).collect();
            assert_close(&f.a[i], &minus_g, 1e-8, "rcm row");
            // Beyond the tolerance (3 mm > 2 mm) a row whose gap is negative recovers: rhs
            // min(k (-g), rate dt) with the default rate 0.02 m/s over 0.01 s, on the recovery slack.
            let gap = rho0 - u.dot(&e);
            let want = if gap < 0.0 {
                (gain * -gap).min(0.02 * 0.01)
            } else {
                -gain * gap
            };
            assert!(
                (f.b[i] - want).abs() < 1e-12,
                "row {i}: {} vs {want}",
                f.b[i]
            );
        }
        // The two faces at the vertex sum to 2 cos(pi / m) times the offset's radial row: together they
        // are the gradient of their gaps' sum, 2 (rho0 - cos(pi / m) |e|), turning polygon included.
        let radial = gradient(|q| shaft_offset(q, &r).norm(), &q, 1e-6);
        for j in 0..7 {
            let sum = f.a[0][j] + f.a[sides - 1][j];
            let want = -2.0 * half.cos() * radial[j];
            assert!(
                (sum - want).abs() < 1e-8 * (1.0 + want.abs()),
                "vertex faces, column {j}: {sum} vs {want}"
            );
        }
    }
}

#[test]
fn tessellation_uses_the_exact_pi() {
    // Upstream took pi = 3.14159: its directions do not close (sum != 0) and drift from 2 pi i / m.
    for sides in [3, 7, 8, 16] {
        let q = Q_HOME;
        let r = centre(&q, 0.001);
        let mut rcm = Rcm::new("tool", Vector3::z(), r, sides, 0.002).unwrap();
        let (arm, _) = arm_with_tool(&q, offset());
        rcm.initialize(&arm.state).unwrap();
        let f = fixture_rows(&mut rcm, &arm.state, Mode::JointIncrement, 0.01).unwrap();
        // sum_i u_i = 0 exactly, so the rows sum to zero.
        for j in 0..7 {
            let sum: f64 = f.a.iter().map(|row| row[j]).sum();
            assert!(sum.abs() < 1e-13, "{sides} sides: column {j} sums to {sum}");
        }
        // rhs_i = -(rho0 - |e| cos((2 i + 1) pi / m)), rho0 = tol cos(pi / m): the cosines are exact.
        let half = PI / sides as f64;
        let rho0 = 0.002 * half.cos();
        for i in 0..sides {
            let c = (f.b[i] + rho0) / 0.001;
            let want = ((2 * i + 1) as f64 * half).cos();
            assert!(
                (c - want).abs() < 1e-9,
                "{sides} sides, row {i}: {c} vs {want}"
            );
        }
    }
}

#[test]
fn equality_rows_match_finite_differences() {
    for q in CONFIGS {
        let r = centre(&q, 0.002);
        let mut rcm = Rcm::exact("tool", Vector3::z(), r)
            .unwrap()
            .with_gain(0.5)
            .unwrap();
        let (arm, _) = arm_with_tool(&q, offset());
        rcm.initialize(&arm.state).unwrap();
        let f = fixture_rows(&mut rcm, &arm.state, Mode::JointIncrement, 0.01).unwrap();
        assert!(f.a.is_empty());
        assert_eq!(f.e.len(), 2);
        // The two rows span the perpendicular plane of the shaft: recover the basis from the rhs and check
        // each row against the gradient of e_j . e(q), for the unit e_j the rows must use.
        let s = tip(&q).1;
        let e = shaft_offset(&q, &r);
        // rhs_j = -k e_j . e; the e_j are orthonormal and perpendicular to s, so sum rhs_j^2 = k^2 |e|^2.
        let sum2: f64 = f.f.iter().map(|x| x * x).sum();
        assert!((sum2.sqrt() - 0.5 * e.norm()).abs() < 1e-12);
        // Each row equals u^T de/dq for u = e_j: check with the basis the docs define (fixed perpendicular
        // of s built from the base x axis, or y when s is nearly x).
        let a = if s.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let e1 = (a - s * s.dot(&a)).normalize();
        let e2 = s.cross(&e1);
        for (j, u) in [e1, e2].iter().enumerate() {
            let g = gradient(|q| u.dot(&shaft_offset(q, &r)), &q, 1e-6);
            assert_close(&f.e[j], &g, 1e-8, "equality row");
            assert!((f.f[j] + 0.5 * u.dot(&e)).abs() < 1e-12);
        }
    }
}

#[test]
fn velocity_mode_and_slack() {
    let q = Q_HOME;
    let r = centre(&q, 0.0005);
    let (arm, _) = arm_with_tool(&q, offset());
    let mut rcm = Rcm::new("tool", Vector3::z(), r, 6, 0.001)
        .unwrap()
        .with_slack(10.0, 0.002)
        .unwrap();
    rcm.initialize(&arm.state).unwrap();
    let dt = 0.005;
    let inc = fixture_rows(&mut rcm, &arm.state, Mode::JointIncrement, dt).unwrap();
    let vel = fixture_rows(&mut rcm, &arm.state, Mode::JointVelocity, dt).unwrap();
    for i in 0..6 {
        let scaled: Vec<f64> = inc.a[i].iter().map(|x| x * dt).collect();
        assert_close(&vel.a[i], &scaled, 1e-15, "velocity row");
        assert_eq!(inc.a_slack[i], vec![1.0]);
    }
    assert_eq!(vel.b, inc.b);
    assert_eq!((inc.slack_costs[0], inc.slack_limits[0]), (10.0, 0.002));
    // Shaft exactly through the centre: a fixed basis, finite rows, rhs = -rho0 = -tol cos(pi / 6).
    let r0 = centre(&q, 0.0);
    let mut rcm = Rcm::new("tool", Vector3::z(), r0, 6, 0.001).unwrap();
    rcm.initialize(&arm.state).unwrap();
    let f = fixture_rows(&mut rcm, &arm.state, Mode::JointIncrement, dt).unwrap();
    assert!(f.a.iter().flatten().all(|x| x.is_finite()));
    for b in f.b {
        assert!((b + 0.001 * (PI / 6.0).cos()).abs() < 1e-12);
    }
}

#[test]
fn parameters_are_validated() {
    let bad = |r: Result<Rcm, Error>| matches!(r, Err(Error::InvalidParameter { .. }));
    let z = Vector3::z();
    let c = Vector3::zeros();
    assert!(bad(Rcm::new("k", Vector3::zeros(), c, 8, 0.001)));
    assert!(bad(Rcm::new(
        "k",
        z,
        Vector3::new(f64::NAN, 0.0, 0.0),
        8,
        0.001
    )));
    assert!(bad(Rcm::new("k", z, c, 2, 0.001)));
    assert!(bad(Rcm::new("k", z, c, 8, 0.0)));
    assert!(bad(Rcm::new("k", z, c, 8, -0.001)));
    assert!(bad(Rcm::exact(
        "k",
        Vector3::new(0.0, f64::INFINITY, 0.0),
        c
    )));
    assert!(bad(Rcm::exact("k", z, c).unwrap().with_slack(1.0, 1.0)));
    assert!(bad(Rcm::new("k", z, c, 8, 0.001).unwrap().with_gain(2.0)));
    assert!(bad(Rcm::new("k", z, c, 8, 0.001)
        .unwrap()
        .with_slack(1.0, f64::NAN)));
    let mut rcm = Rcm::new("k", z, c, 8, 0.001).unwrap();
    assert!(matches!(
        rcm.set_centre(Vector3::new(f64::NAN, 0.0, 0.0)),
        Err(Error::InvalidParameter { .. })
    ));
    let (mut arm, tool) = arm_with_tool(&Q_HOME, offset());
    assert!(matches!(
        rcm.initialize(&arm.state),
        Err(Error::UnknownKinematics(_))
    ));
    let mut rcm = Rcm::exact("tool", z, c).unwrap();
    rcm.initialize(&arm.state).unwrap();
    arm.state.kinematics_mut(tool).frame.translation.vector.x = f64::NAN;
    assert!(matches!(
        fixture_rows(&mut rcm, &arm.state, Mode::JointIncrement, 0.01),
        Err(Error::NonFinite { .. })
    ));
}

/// The tip tracks targets around a square while the shaft pivots about the centre.
fn pivot_loop(
    mut rcm: Rcm,
    mode: Mode,
    steps: usize,
    bound: f64,
) -> (f64, Vec<f64>, Vec<Vec<f64>>) {
    let (mut arm, tool) = arm_with_tool(&Q_HOME, offset());
    let r = centre(&Q_HOME, 0.0);
    rcm.set_centre(r).unwrap();
    let p0 = arm.state.kinematics(tool).position();
    let corners = [
        Vector3::new(0.04, 0.0, -0.01),
        Vector3::new(0.04, 0.04, 0.0),
        Vector3::new(-0.03, 0.04, 0.01),
        Vector3::new(-0.03, -0.03, 0.0),
    ];
    let mut travelled: f64 = 0.0;
    let mut max_e: f64 = 0.0;
    let mut xs = Vec::new();
    let chunk = steps.div_ceil(corners.len());
    for (k, c) in corners.iter().enumerate() {
        let mut track = Track::new("tool", p0 + c, 0.002);
        let n = chunk.min(steps - k * chunk);
        simulate(
            &mut arm,
            &mut [&mut rcm, &mut track],
            n,
            mode,
            0.01,
            |arm, step, z| {
                let kin = arm.state.kinematics(tool);
                let s = kin.frame.rotation * Vector3::z();
                let d = kin.position() - r;
                let e = d - s * s.dot(&d);
                max_e = max_e.max(e.norm());
                assert!(
                    e.norm() <= bound,
                    "corner {k} step {step}: |e| = {}",
                    e.norm()
                );
                travelled = travelled.max((kin.position() - p0).norm());
                xs.push(z[..7].to_vec());
            },
        );
    }
    eprintln!("rcm: max |e| = {max_e:e}");
    (travelled, arm.q(), xs)
}

#[test]
fn closed_loop_shaft_pivots_about_the_centre() {
    let tol = 0.001;
    let rcm = Rcm::new("tool", Vector3::z(), Vector3::zeros(), 8, tol)
        .unwrap()
        .with_gain(0.5)
        .unwrap();
    // Documented tolerance: |c - p_t| phi^2 / 2 with phi ~ 0.02 rad per cycle (2 mm at 10 cm): 2e-5,
    // settling at that divided by the gain (4e-5), and a margin for the arm's own nonlinearity; the
    // inscribed polygon adds nothing (its predicted offset stays within tol).
    let (travelled, _, _) = pivot_loop(rcm, Mode::JointIncrement, 1000, tol + 6e-5);
    assert!(travelled > 0.04, "the tip moved {travelled}");
}

#[test]
fn closed_loop_exact_rcm() {
    let rcm = Rcm::exact("tool", Vector3::z(), Vector3::zeros())
        .unwrap()
        .with_gain(0.5)
        .unwrap();
    let (travelled, _, _) = pivot_loop(rcm, Mode::JointIncrement, 600, 1e-4);
    assert!(travelled > 0.04, "the tip moved {travelled}");
}

#[test]
fn joint_velocity_mode_gives_the_same_motion() {
    let make = || Rcm::new("tool", Vector3::z(), Vector3::zeros(), 8, 0.001).unwrap();
    let (_, q_inc, x_inc) = pivot_loop(make(), Mode::JointIncrement, 80, 0.00115);
    let (_, q_vel, x_vel) = pivot_loop(make(), Mode::JointVelocity, 80, 0.00115);
    let tol = support::closed_loop::agreement();
    assert_close(&q_inc, &q_vel, tol, "final q");
    for (xi, xv) in x_inc.iter().zip(&x_vel) {
        let scaled: Vec<f64> = xv.iter().map(|v| v * 0.01).collect();
        assert_close(xi, &scaled, tol, "x_vel dt = x_inc");
    }
}
