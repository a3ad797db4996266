//! Cylinder and MeshForbiddenRegion in closed loop through the Controller with a point robot (exact linear
//! kinematics): the tube reaches its exact wall (issue 16 §1.7: an 8-sided inscribed tube never let the
//! tool closer than 2.28 mm to a 30 mm wall), a tube with 1e9 or usize::MAX sides is refused (s03, s04),
//! and every fixture started in its margin band or past its boundary, with joint velocity limits present,
//! recovers (the recovery rule): OK every cycle, never farther out than the start, out within the rate's
//! number of cycles, speed within the limits.
mod support;

use support::mesh_shapes::{L_POLYGON, extrude};
use support::point_robot::PointLoop;

use nalgebra::Vector3;
use saw_controllers::Error;
use saw_controllers::fixtures::MeshForbiddenRegion;
use saw_controllers::fixtures::{Cylinder, MAX_POLYGON_SIDES};

const PERIODS: [f64; 2] = [0.001, 0.02];
/// The default recovery rate, m/s.
const RATE: f64 = 0.02;
/// Joint (axis) velocity limit, m/s.
const V_MAX: f64 = 0.05;

fn rho(p: &Vector3<f64>) -> f64 {
    (p.x * p.x + p.y * p.y).sqrt()
}

#[test]
fn eight_sided_tube_reaches_its_exact_wall() {
    let r = 0.03;
    for dt in PERIODS {
        // The target is outside the tube: the point is pulled to the wall, sliding round it.
        let tube = Cylinder::inside("p", Vector3::zeros(), Vector3::z(), r, 8).unwrap();
        let mut l = PointLoop::new(
            Vector3::zeros(),
            Vector3::new(0.05, 0.02, 0.0),
            0.1 * dt,
            tube,
            None,
            dt,
        );
        let mut closest = f64::INFINITY;
        let mut worst = 0.0f64;
        for k in 0..((2.0 / dt) as usize).min(1000) {
            let w = k as f64 * dt;
            l.set_target(Vector3::new(0.05 * w.cos(), 0.05 * w.sin(), 0.0));
            l.step();
            closest = closest.min(r - rho(&l.p));
            worst = worst.max(rho(&l.p) - r);
        }
        // Main held the point at r cos(pi / 8): 2.28 mm from the wall.
        assert!(
            closest < 1e-6,
            "dt {dt}: never closer than {closest} m to the wall"
        );
        // Past the wall at most by the documented second-order term |D_t|^2 / (2 r): the tangential step is
        // at most 0.1 m/s dt.
        let bound = (0.1 * dt).powi(2) / (2.0 * r) + 1e-12;
        assert!(
            worst <= bound,
            "dt {dt}: {worst} m past the wall (bound {bound})"
        );
    }
}

#[test]
fn polygon_sides_are_bounded() {
    for sides in [MAX_POLYGON_SIDES + 1, 1_000_000_000, usize::MAX] {
        match Cylinder::inside("tool", Vector3::zeros(), Vector3::y(), 0.05, sides) {
            Err(Error::InvalidParameter {
                fixture: "Cylinder",
                parameter: "sides",
                ..
            }) => {}
            other => panic!("{sides} sides: {other:?}"),
        }
    }
    assert!(
        Cylinder::inside(
            "tool",
            Vector3::zeros(),
            Vector3::y(),
            0.05,
            MAX_POLYGON_SIDES
        )
        .is_ok()
    );
}

/// Runs a recovery from `start` with the target held at `start` (the tracking objective resists the push
/// out) and joint velocity limits: asserts OK every cycle and speeds within limits, `distance` (how far
/// out of the allowed set, <= 0 when back) never above its start, and back within the rate's cycles.
fn recover(
    what: &str,
    fixture: impl saw_controllers::Fixture + 'static,
    start: Vector3<f64>,
    dt: f64,
    distance: impl Fn(&Vector3<f64>) -> f64,
) {
    let d0 = distance(&start);
    assert!(d0 > 0.0, "{what}: starts out of the allowed set");
    let mut l = PointLoop::new(start, start, 0.1 * dt, fixture, Some(V_MAX), dt);
    // The push-out is min(gain d, rate dt) per cycle: at most d0 / (rate dt) cycles at the rate, plus the
    // gain's tail (gain 1: none), plus one.
    let expected = (d0 / (RATE * dt)).ceil() as usize + 1;
    let mut back = None;
    for k in 0..expected + 50 {
        let step = l.step();
        assert!(
            step.amax() <= V_MAX * dt * (1.0 + 1e-9),
            "{what} dt {dt}: cycle {k}: step {step:?}"
        );
        let d = distance(&l.p);
        assert!(
            d <= d0 + 1e-12,
            "{what} dt {dt}: cycle {k}: deeper, {d} > {d0}"
        );
        if d <= 1e-9 && back.is_none() {
            back = Some(k);
        }
    }
    let back = back.unwrap_or_else(|| panic!("{what} dt {dt}: never recovered"));
    assert!(
        back <= expected,
        "{what} dt {dt}: back after {back} cycles, expected {expected}"
    );
}

#[test]
fn tube_recovers_from_the_margin_band_and_from_outside() {
    let (r, m) = (0.03, 0.003);
    for dt in PERIODS {
        let tube = || {
            Cylinder::inside("p", Vector3::zeros(), Vector3::z(), r, 8)
                .unwrap()
                .with_margin(m)
                .unwrap()
        };
        let out = |p: &Vector3<f64>| rho(p) - (r - m);
        recover(
            "tube band",
            tube(),
            Vector3::new(r - 0.001, 0.0, 0.0),
            dt,
            out,
        );
        recover(
            "tube past",
            tube(),
            Vector3::new(0.0, r + 0.002, 0.01),
            dt,
            out,
        );
    }
}

#[test]
fn rod_recovers_from_the_margin_band_and_from_inside() {
    let (r, m) = (0.01, 0.002);
    for dt in PERIODS {
        let rod = || {
            Cylinder::outside("p", Vector3::zeros(), Vector3::z(), r)
                .unwrap()
                .with_margin(m)
                .unwrap()
        };
        let inn = |p: &Vector3<f64>| (r + m) - rho(p);
        recover(
            "rod band",
            rod(),
            Vector3::new(r + 0.001, 0.0, 0.0),
            dt,
            inn,
        );
        recover(
            "rod inside",
            rod(),
            Vector3::new(0.0, r - 0.003, 0.0),
            dt,
            inn,
        );
    }
}

#[test]
fn l_prism_recovers_from_inside_at_the_concave_edge() {
    // R1 of the issue: 0.1 mm inside under the long leg's top face, next to the concave edge; the target
    // in the corner (inside the solid). Main pushed it 5 mm deeper into the other leg.
    let mesh = extrude(&L_POLYGON, 0.05);
    for dt in PERIODS {
        let probe = MeshForbiddenRegion::new("p", &mesh.0, &mesh.1, 0.02).unwrap();
        for (start, m) in [
            (Vector3::new(0.0301, 0.0, 0.0299), 0.0),
            (Vector3::new(0.05, 0.0, 0.027), 0.001),
            (Vector3::new(0.0305, 0.0, 0.031), 0.001), // in the margin band of the vertical face
        ] {
            let region = MeshForbiddenRegion::new("p", &mesh.0, &mesh.1, 0.02)
                .unwrap()
                .with_margin(m)
                .unwrap();
            let out = |p: &Vector3<f64>| m - probe.signed_distance(p);
            recover("L-prism", region, start, dt, out);
        }
    }
}
