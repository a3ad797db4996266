//! MeshForbiddenRegion on non-convex solids, in closed loop through the Controller with a point robot
//! (exactly linear kinematics, so the only admissible penetration is rounding, [`TOL`]): an L-prism and a
//! U-channel (concave edges), a torus (a hole whose wall wraps around the point) and a noisy sphere of
//! 5120 faces (dents), at 1 ms and 20 ms, still and moving targets. Issue 16 §1.1: a point reaching the
//! concave edge of the L got one row instead of its two faces' rows and went 0.37 mm in at 1 ms, 5 mm at
//! 20 ms, and oscillated 0.5 mm deep with a moving target.
mod support;

use support::mesh_shapes::{L_POLYGON, Mesh, U_POLYGON, extrude, noisy_sphere, torus};
use support::point_robot::PointLoop;

use nalgebra::Vector3;
use saw_controllers::fixtures::MeshForbiddenRegion;

/// The deepest admissible penetration with exact kinematics (rounding only), metres.
const TOL: f64 = 1e-9;

/// The tool speed the Follow target is capped at, m/s.
const SPEED: f64 = 0.25;

const PERIODS: [f64; 2] = [0.001, 0.02];

fn region(mesh: &Mesh) -> MeshForbiddenRegion {
    MeshForbiddenRegion::new("p", &mesh.0, &mesh.1, 0.02).unwrap()
}

/// Runs `cycles` cycles with the target given per cycle; returns the positions after each cycle and
/// asserts the signed distance never drops below -TOL.
fn run(
    mesh: &Mesh,
    start: Vector3<f64>,
    dt: f64,
    cycles: usize,
    target: impl Fn(usize) -> Vector3<f64>,
) -> Vec<Vector3<f64>> {
    let check = region(mesh);
    assert!(check.signed_distance(&start) > 0.0, "the start is outside");
    let mut l = PointLoop::new(start, target(0), SPEED * dt, region(mesh), None, dt);
    let mut path = Vec::with_capacity(cycles);
    for k in 0..cycles {
        l.set_target(target(k));
        l.step();
        let sd = check.signed_distance(&l.p);
        assert!(
            sd >= -TOL,
            "dt {dt}: cycle {k}: the point is {sd} m inside at {:?}",
            l.p
        );
        path.push(l.p);
    }
    path
}

/// The largest distance between consecutive positions over the last `n` cycles of `path`.
fn last_motion(path: &[Vector3<f64>], n: usize) -> f64 {
    path[path.len() - n..]
        .windows(2)
        .map(|w| (w[1] - w[0]).norm())
        .fold(0.0, f64::max)
}

#[test]
fn l_prism_still_target_in_the_concave_corner() {
    let mesh = extrude(&L_POLYGON, 0.05);
    for dt in PERIODS {
        let path = run(&mesh, Vector3::new(0.06, 0.0, 0.06), dt, 600, |_| {
            Vector3::new(0.025, 0.0, 0.025)
        });
        // It settles on the concave edge, still (main: alternated between the two faces 5 mm deep).
        let end = path[path.len() - 1];
        assert!(
            (end - Vector3::new(0.03, 0.0, 0.03)).norm() < 1e-6,
            "dt {dt}: end {end:?}"
        );
        assert!(last_motion(&path, 100) < 1e-9, "dt {dt}: still moving");
    }
}

#[test]
fn l_prism_moving_target_slides_along_the_concave_edge() {
    let mesh = extrude(&L_POLYGON, 0.05);
    for dt in PERIODS {
        let cycles = (8.0 / dt) as usize;
        let period = 2.0; // seconds per sweep
        let path = run(
            &mesh,
            Vector3::new(0.06, 0.0, 0.06),
            dt,
            cycles.min(2000),
            |k| {
                let t = k as f64 * dt;
                let w = 2.0 * std::f64::consts::PI * t / period;
                Vector3::new(0.025, 0.03 * w.sin(), 0.025 + 0.002 * (3.0 * w).cos())
            },
        );
        // Once on the edge it stays on it, x and z fixed (main: oscillated 0.5 mm deep).
        for p in &path[path.len() / 2..] {
            assert!(
                (p.x - 0.03).abs() < 1e-7 && (p.z - 0.03).abs() < 1e-7,
                "dt {dt}: off the edge at {p:?}"
            );
        }
    }
}

#[test]
fn l_prism_target_circling_through_both_legs() {
    let mesh = extrude(&L_POLYGON, 0.05);
    for dt in PERIODS {
        let cycles = ((6.0 / dt) as usize).min(3000);
        run(&mesh, Vector3::new(0.06, 0.0, 0.06), dt, cycles, |k| {
            let w = 2.0 * std::f64::consts::PI * k as f64 * dt / 3.0;
            Vector3::new(0.03 + 0.04 * w.cos(), 0.01 * w.sin(), 0.03 + 0.04 * w.sin())
        });
    }
}

#[test]
fn u_channel_into_both_concave_corners() {
    let mesh = extrude(&U_POLYGON, 0.05);
    for dt in PERIODS {
        // Still: into the left bottom corner of the slot.
        let path = run(&mesh, Vector3::new(0.05, 0.0, 0.09), dt, 600, |_| {
            Vector3::new(0.02, 0.0, 0.02)
        });
        let end = path[path.len() - 1];
        assert!(
            (end - Vector3::new(0.03, 0.0, 0.03)).norm() < 1e-6,
            "dt {dt}: end {end:?}"
        );
        assert!(last_motion(&path, 100) < 1e-9, "dt {dt}: still moving");
        // Moving: the target sweeps under the slot's floor from wall to wall and beyond.
        let cycles = ((6.0 / dt) as usize).min(3000);
        let path = run(&mesh, Vector3::new(0.05, 0.0, 0.09), dt, cycles, |k| {
            let w = 2.0 * std::f64::consts::PI * k as f64 * dt / 2.0;
            Vector3::new(0.05 + 0.04 * w.sin(), 0.0, 0.02)
        });
        for p in &path[path.len() / 2..] {
            assert!((p.z - 0.03).abs() < 1e-7, "dt {dt}: off the floor at {p:?}");
            assert!(p.x >= 0.03 - TOL && p.x <= 0.07 + TOL, "dt {dt}: {p:?}");
        }
    }
}

#[test]
fn torus_hole_wall_wraps_around_the_point() {
    // Major radius 5 cm, tube 1.5 cm: the hole's wall (radius 3.5 cm) is concave seen from the hole.
    let mesh = torus(Vector3::zeros(), 0.05, 0.015, 48, 24);
    assert_eq!(mesh.1.len(), 2304);
    for dt in PERIODS {
        let cycles = ((6.0 / dt) as usize).min(3000);
        // The target runs round the tube's core circle; the point starts in the hole and presses outward.
        run(&mesh, Vector3::new(0.0, 0.0, 0.005), dt, cycles, |k| {
            let w = 2.0 * std::f64::consts::PI * k as f64 * dt / 3.0;
            Vector3::new(0.05 * w.cos(), 0.05 * w.sin(), 0.004 * (5.0 * w).sin())
        });
        // And from above, into the tube's top, still.
        let cycles = if dt < 0.01 { 2000 } else { 400 };
        let path = run(&mesh, Vector3::new(0.05, 0.0, 0.05), dt, cycles, |_| {
            Vector3::new(0.04, 0.0, 0.0)
        });
        assert!(last_motion(&path, 50) < 1e-9, "dt {dt}: still moving");
    }
}

#[test]
fn noisy_sphere_of_5120_faces() {
    let mesh = noisy_sphere(Vector3::zeros(), 0.05, 4, 0.06);
    assert_eq!(mesh.1.len(), 5120);
    for dt in PERIODS {
        for start in [
            Vector3::new(0.1, 0.0, 0.0),
            Vector3::new(-0.03, 0.07, 0.05),
            Vector3::new(0.0, -0.02, -0.09),
        ] {
            // Still target at the centre: the point comes to rest on the bumpy surface.
            let path = run(&mesh, start, dt, 500, |_| Vector3::zeros());
            assert!(last_motion(&path, 50) < 1e-9, "dt {dt}: still moving");
            // Moving target inside: the point slides over bumps and dents.
            let cycles = ((4.0 / dt) as usize).min(2000);
            run(&mesh, start, dt, cycles, |k| {
                let w = 2.0 * std::f64::consts::PI * k as f64 * dt / 2.0;
                Vector3::new(0.03 * w.cos(), 0.03 * w.sin(), 0.01 * (2.0 * w).cos())
            });
        }
    }
}
