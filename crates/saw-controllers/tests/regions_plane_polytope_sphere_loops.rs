//! Closed loops of the plane, polytope and sphere fixtures on the simulated 7-joint arm: a tracking
//! objective drives the tool tip against each boundary for many cycles, q += dq every cycle; the boundary
//! is never crossed by more than the tolerance each fixture's docs state (computed here from the run's
//! actual second-order errors), and slacks yield by at most their limits.
mod support;

use support::arm::Q_HOME;
use support::closed_loop::{Sim, speed_limits};
use support::damper_rows::tip;
use support::objectives::TrackPoint;
use support::reference::reference_solve_tableau;

use nalgebra::Vector3;
use saw_controllers::fixtures::Plane;
use saw_controllers::fixtures::Polytope;
use saw_controllers::fixtures::Sphere;
use saw_controllers::{Fixture, Mode};

#[test]
fn plane_is_never_crossed() {
    let p_start = tip(&Q_HOME);
    let n = Vector3::new(0.2, 0.1, 1.0).normalize();
    let (margin, gain) = (0.01, 0.5);
    let mut plane = Plane::new("tip", Vector3::new(0.2, 0.1, 1.0), p_start - 0.05 * n)
        .unwrap()
        .with_margin(margin)
        .unwrap()
        .with_gain(gain)
        .unwrap();
    let mut track = TrackPoint::new(
        "tip",
        p_start - 0.25 * n + Vector3::new(0.05, 0.05, 0.0),
        0.2,
    );
    let mut vel = speed_limits();
    let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
    let mut fx: [&mut dyn Fixture; 3] = [&mut track, &mut plane, &mut vel];
    sim.init(&mut fx);
    let (mut min_d, mut e_max) = (f64::INFINITY, 0.0f64);
    let mut last = 0.0;
    for k in 0..1000 {
        let st = sim.step(&mut fx);
        if k % 100 == 0 {
            // Cross-check the backend on this cycle's tableau with the independent reference solve (the same
            // solver while the native backend is not built; a real cross-check once it is).
            let z_ref = reference_solve_tableau(&mut sim.opt);
            for (a, b) in st.z.iter().zip(&z_ref) {
                assert!((a - b).abs() < 1e-6, "cycle {k}: {a} vs reference {b}");
            }
        }
        // The row holds for the linearised motion: the damper outside the band, never deeper inside it
        // (where the tip only is after a second-order error; the recovery rule then pushes it out).
        let d_before = n.dot(&(st.p_before - (p_start - 0.05 * n)));
        let floor = if d_before >= margin {
            -gain * (d_before - margin)
        } else {
            0.0
        };
        assert!(n.dot(&st.predicted) >= floor - 1e-9);
        e_max = e_max.max(st.error.norm());
        let d = n.dot(&(st.p - (p_start - 0.05 * n)));
        min_d = min_d.min(d);
        last = d;
    }
    eprintln!(
        "plane: min distance {min_d:.6} (margin {margin}), max |e| {e_max:.2e}, final {last:.6}"
    );
    assert!(e_max < 1e-3, "second-order error {e_max}");
    assert!(
        min_d >= margin - e_max / gain - 1e-9,
        "min distance {min_d}, tolerance {}",
        e_max / gain
    );
    assert!(min_d > 0.0, "the plane itself was crossed: {min_d}");
    // The tracking objective pushes against the boundary: the tip ends on the margin.
    assert!((last - margin).abs() < 1e-3, "final distance {last}");
}

#[test]
fn plane_slack_yields_by_at_most_its_limit() {
    let p_start = tip(&Q_HOME);
    let n = Vector3::z();
    let p0 = p_start - 0.04 * n;
    let (margin, limit) = (0.02, 0.01);
    let run = |cost: f64| {
        let mut plane = Plane::new("tip", n, p0)
            .unwrap()
            .with_margin(margin)
            .unwrap()
            .with_slack(cost, limit)
            .unwrap();
        let mut track = TrackPoint::new("tip", p_start - 0.3 * n, 0.2);
        let mut vel = speed_limits();
        let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
        let mut fx: [&mut dyn Fixture; 3] = [&mut track, &mut plane, &mut vel];
        sim.init(&mut fx);
        let (mut min_d, mut e_max, mut s_max) = (f64::INFINITY, 0.0f64, 0.0f64);
        let mut last = 0.0;
        for _ in 0..600 {
            let st = sim.step(&mut fx);
            let slack = st.z[7];
            assert!(slack >= -1e-9 && slack <= limit + 1e-9, "slack {slack}");
            s_max = s_max.max(slack);
            e_max = e_max.max(st.error.norm());
            last = n.dot(&(st.p - p0));
            min_d = min_d.min(last);
        }
        // gain 1: distance >= margin - limit - e_max.
        assert!(
            min_d >= margin - limit - e_max - 1e-9,
            "min distance {min_d}"
        );
        (last, s_max)
    };
    // A cheap slack is used up to its limit: the boundary yields by the limit, no more.
    let (cheap, s_cheap) = run(1e-3);
    assert!((cheap - (margin - limit)).abs() < 1e-3, "cheap: {cheap}");
    assert!(s_cheap > 0.99 * limit);
    // An expensive slack barely yields.
    let (dear, s_dear) = run(1e3);
    eprintln!(
        "plane slack: cheap final {cheap:.6} (slack {s_cheap:.2e}), dear final {dear:.6} (slack {s_dear:.2e})"
    );
    assert!(dear > margin - 0.1 * limit, "expensive: {dear}");
    assert!(s_dear < 0.1 * limit);
}

#[test]
fn polytope_is_never_left() {
    let p = tip(&Q_HOME);
    let lo = p - Vector3::new(0.1, 0.1, 0.1);
    let hi = p + Vector3::new(0.1, 0.15, 0.05);
    let (margin, gain) = (0.005, 0.7);
    let mut poly = Polytope::aabb("tip", lo, hi)
        .unwrap()
        .with_margin(margin)
        .unwrap()
        .with_gain(gain)
        .unwrap();
    let mut track = TrackPoint::new("tip", p + Vector3::new(0.3, 0.3, 0.3), 0.2);
    let mut vel = speed_limits();
    let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
    let mut fx: [&mut dyn Fixture; 3] = [&mut track, &mut poly, &mut vel];
    sim.init(&mut fx);
    let probe = Polytope::aabb("tip", lo, hi).unwrap();
    let (mut min_depth, mut e_max, mut last) = (f64::INFINITY, 0.0f64, 0.0);
    for _ in 0..1000 {
        let st = sim.step(&mut fx);
        e_max = e_max.max(st.error.norm());
        last = probe.depth(&st.p);
        min_depth = min_depth.min(last);
    }
    eprintln!("polytope: min depth {min_depth:.6} (margin {margin}), max |e| {e_max:.2e}");
    assert!(e_max < 1e-3);
    assert!(
        min_depth >= margin - e_max / gain - 1e-9,
        "min depth {min_depth}"
    );
    assert!(min_depth > 0.0);
    // It ends in the corner nearest the target, on the margins.
    assert!((last - margin).abs() < 1e-3, "final depth {last}");
    let p_end = sim
        .arm
        .state
        .kinematics(sim.arm.state.kinematics_id("tip").unwrap())
        .position();
    assert!(
        (p_end - (hi - Vector3::repeat(margin))).norm() < 3e-3,
        "{p_end}"
    );
}

#[test]
fn forbidden_ball_is_never_entered() {
    let p = tip(&Q_HOME);
    let dir = Vector3::new(0.0, 1.0, -0.3).normalize();
    let side = dir.cross(&Vector3::z()).normalize();
    let c = p + 0.12 * dir + 0.015 * side;
    let (radius, margin, gain) = (0.04, 0.005, 0.5);
    let mut ball = Sphere::outside("tip", c, radius)
        .unwrap()
        .with_margin(margin)
        .unwrap()
        .with_gain(gain)
        .unwrap();
    let mut track = TrackPoint::new("tip", p + 0.3 * dir, 0.2);
    let mut vel = speed_limits();
    // Without the fixture the tracked path runs through the ball.
    {
        let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
        let mut fx: [&mut dyn Fixture; 2] = [&mut track, &mut vel];
        sim.init(&mut fx);
        let free_min = (0..300)
            .map(|_| (sim.step(&mut fx).p - c).norm() - radius)
            .fold(f64::INFINITY, f64::min);
        assert!(free_min < -0.01, "the path misses the ball: {free_min}");
    }
    let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
    let mut fx: [&mut dyn Fixture; 3] = [&mut track, &mut ball, &mut vel];
    sim.init(&mut fx);
    let (mut min_c, mut e_max, mut binding) = (f64::INFINITY, 0.0f64, 0);
    for _ in 0..1000 {
        let st = sim.step(&mut fx);
        e_max = e_max.max(st.error.norm());
        // The row: u . J_p dq >= -gain (rho - r - margin); count the cycles it binds.
        let rel = st.p_before - c;
        let rho = rel.norm();
        let lhs = (rel / rho).dot(&st.predicted);
        let rhs = -gain * (rho - radius - margin);
        assert!(lhs >= rhs - 1e-9);
        if lhs - rhs < 1e-7 {
            binding += 1;
        }
        min_c = min_c.min((st.p - c).norm() - radius);
    }
    eprintln!(
        "ball: min clearance {min_c:.6} (margin {margin}), max |e| {e_max:.2e}, binding {binding}"
    );
    assert!(e_max < 1e-3);
    assert!(
        min_c >= margin - e_max / gain - 1e-9,
        "min clearance {min_c}"
    );
    assert!(min_c > 0.0);
    // The tip did meet the ball and slid along it.
    assert!(binding >= 5, "the row bound in {binding} cycles only");
}

#[test]
fn spherical_workspace_is_never_left() {
    let p = tip(&Q_HOME);
    let c = p + Vector3::new(0.02, 0.0, 0.0);
    let (radius, margin, gain) = (0.1, 0.01, 0.8);
    let mut ws = Sphere::inside("tip", c, radius)
        .unwrap()
        .with_margin(margin)
        .unwrap()
        .with_gain(gain)
        .unwrap();
    let mut track = TrackPoint::new("tip", c + Vector3::new(0.1, 0.25, 0.2), 0.2);
    let mut vel = speed_limits();
    let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
    let mut fx: [&mut dyn Fixture; 3] = [&mut track, &mut ws, &mut vel];
    sim.init(&mut fx);
    let (mut min_c, mut tol, mut last) = (f64::INFINITY, 0.0f64, 0.0);
    for _ in 0..1000 {
        let st = sim.step(&mut fx);
        // The documented per-step error inside: |e| + |D_t|^2 / (2 rho).
        let rel = st.p_before - c;
        let rho = rel.norm();
        let u = rel / rho;
        let d_t = st.predicted - u * u.dot(&st.predicted);
        tol = tol.max(st.error.norm() + d_t.norm_squared() / (2.0 * rho));
        last = radius - (st.p - c).norm();
        min_c = min_c.min(last);
    }
    // The bound is the worst cycle's (fast tangential motion far from the wall counts too): a few mm here.
    eprintln!("inside sphere: min clearance {min_c:.6} (margin {margin}), bound {tol:.2e}");
    assert!(tol < 1e-2, "tolerance {tol}");
    assert!(
        min_c >= margin - tol / gain - 1e-9,
        "min clearance {min_c}, tol {tol}"
    );
    assert!(min_c > 0.0);
    assert!((last - margin).abs() < 1e-3, "final clearance {last}");
}
