//! [`Region::clearance`] of every region and limit fixture against an independent computation of the
//! signed distance (parry's shapes for boxes and balls, cross products for lines, the angle for cones),
//! the margin not subtracted, updated every cycle.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::math::Vector as PVector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{Ball, Cuboid};
use saw_controllers::fixtures::{
    CartesianLimits, Cone, Cylinder, Damping, JointLimits, MeshForbiddenRegion, Plane, Polytope,
    Rcm, Sphere,
};
use saw_controllers::{Controller, Fixture, JointState, Kinematics, Mode, Region, State};

const N: usize = 3;

/// Agreement of two computations of one distance (rounding of a few operations on metre-sized values).
const TOL: f64 = 1e-12;

/// A state with the tool at the identity and a full-rank Jacobian (linear rows the identity, angular rows
/// a permutation).
fn state() -> State {
    let mut s = State::new();
    s.add_joint_state(JointState::new("arm", N)).unwrap();
    let mut tool = Kinematics::new("tool", "arm", N);
    for j in 0..N {
        tool.jacobian[(j, j)] = 1.0;
        tool.jacobian[(3 + (j + 1) % 3, j)] = 1.0;
    }
    s.add_kinematics(tool).unwrap();
    s
}

/// A controller holding `fixture` (as "f") and a damping.
fn controller(fixture: impl Fixture + 'static) -> Controller {
    let mut ctl = Controller::new(N, Mode::JointVelocity, state());
    ctl.add("damping", Damping::new(N, 0.1).unwrap()).unwrap();
    ctl.add("f", fixture).unwrap();
    ctl
}

/// Puts the tool at `pose` and the joints at `q`, runs one cycle and returns the fixture's clearance.
fn clearance_at<F: Fixture + Region + 'static>(
    ctl: &mut Controller,
    pose: Isometry3<f64>,
    q: [f64; N],
) -> f64 {
    let s = ctl.state_mut();
    let k = s.kinematics_id("tool").unwrap();
    s.kinematics_mut(k).frame = pose;
    let j = s.joint_state_id("arm").unwrap();
    s.joint_state_mut(j).set_positions(&q);
    ctl.step(1e-3);
    ctl.get::<F>("f")
        .unwrap()
        .clearance()
        .expect("a clearance after a cycle")
}

/// The tool at `p`, identity rotation.
fn at(p: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(p), UnitQuaternion::identity())
}

fn pv(v: &Vector3<f64>) -> PVector {
    PVector::new(v.x, v.y, v.z)
}

/// parry's signed distance of `p` to a shape (positive outside), from its boundary projection.
fn parry_signed(shape: &impl PointQuery, p: &Vector3<f64>) -> f64 {
    let proj = shape.project_local_point(pv(p), false);
    let c = Vector3::new(proj.point.x, proj.point.y, proj.point.z);
    let d = (c - p).norm();
    if proj.is_inside { -d } else { d }
}

/// Points around the origin on a few scales, inside and outside the shapes below.
fn points() -> Vec<Vector3<f64>> {
    let mut out = Vec::new();
    for (i, s) in [0.02, 0.07, 0.13, 0.21, 0.34].into_iter().enumerate() {
        let a = 0.9 * i as f64 + 0.3;
        out.push(Vector3::new(
            s * a.cos(),
            s * a.sin(),
            s * (0.5 - 0.2 * i as f64),
        ));
        out.push(Vector3::new(-s, 0.3 * s, 0.1 * s));
        out.push(Vector3::new(0.05 * s, -0.2 * s, s));
    }
    out
}

#[test]
fn no_clearance_before_the_first_cycle() {
    let s = Sphere::inside("tool", Vector3::zeros(), 0.1).unwrap();
    assert_eq!(s.clearance(), None);
    let ctl = controller(Plane::new("tool", Vector3::z(), Vector3::zeros()).unwrap());
    assert_eq!(ctl.get::<Plane>("f").unwrap().clearance(), None);
}

#[test]
fn plane_clearance_is_the_signed_distance_without_the_margin() {
    let n = Vector3::new(1.0, 2.0, 2.0); // |n| = 3
    let p0 = Vector3::new(0.01, 0.0, -0.02);
    let mut ctl = controller(
        Plane::new("tool", n, p0)
            .unwrap()
            .with_margin(0.01)
            .unwrap(),
    );
    for p in points() {
        let expected = (p - p0).dot(&n) / 3.0;
        let c = clearance_at::<Plane>(&mut ctl, at(p), [0.0; N]);
        assert!((c - expected).abs() < TOL, "{p:?}: {c} vs {expected}");
    }
}

#[test]
fn polytope_clearance_is_the_distance_inside_and_the_face_violation_outside() {
    let half = Vector3::new(0.1, 0.15, 0.2);
    let cuboid = Cuboid::new(pv(&half));
    let mut ctl = controller(
        Polytope::aabb("tool", -half, half)
            .unwrap()
            .with_margin(0.02)
            .unwrap(),
    );
    let mut outside_one_face = 0;
    for p in points() {
        let violated = (0..3).filter(|&a| p[a].abs() > half[a]).count();
        if violated > 1 {
            continue; // past an edge or a corner: a lower bound by the convention, checked below
        }
        outside_one_face += usize::from(violated == 1);
        let expected = -parry_signed(&cuboid, &p);
        let c = clearance_at::<Polytope>(&mut ctl, at(p), [0.0; N]);
        assert!((c - expected).abs() < TOL, "{p:?}: {c} vs {expected}");
    }
    assert!(outside_one_face > 0);
    // Past a corner: the largest face violation, at most the Euclidean distance.
    let p = Vector3::new(0.13, 0.19, 0.0);
    let c = clearance_at::<Polytope>(&mut ctl, at(p), [0.0; N]);
    assert!((c - (-0.04)).abs() < TOL, "{c}");
    assert!(-c <= parry_signed(&cuboid, &p));
}

#[test]
fn sphere_clearance_on_both_sides() {
    let centre = Vector3::new(0.01, -0.02, 0.03);
    let ball = Ball::new(0.15);
    for inside in [true, false] {
        let f = if inside {
            Sphere::inside("tool", centre, 0.15).unwrap()
        } else {
            Sphere::outside("tool", centre, 0.15).unwrap()
        };
        let mut ctl = controller(f.with_margin(0.01).unwrap());
        for p in points() {
            let d = parry_signed(&ball, &(p - centre));
            let expected = if inside { -d } else { d };
            let c = clearance_at::<Sphere>(&mut ctl, at(p), [0.0; N]);
            assert!(
                (c - expected).abs() < TOL,
                "{inside} {p:?}: {c} vs {expected}"
            );
        }
    }
}

#[test]
fn cone_clearance_is_the_half_angle_minus_the_tilt() {
    let alpha = 0.6;
    let mut ctl = controller(
        Cone::new("tool", Vector3::z(), Vector3::z(), alpha)
            .unwrap()
            .with_margin(0.05)
            .unwrap(),
    );
    for phi in [0.0, 0.1, 0.45, 0.6, 0.8, 1.7, 3.0] {
        for axis in [Vector3::x_axis(), Vector3::y_axis()] {
            let pose = Isometry3::from_parts(
                Translation3::new(0.1, 0.2, 0.3),
                UnitQuaternion::from_axis_angle(&axis, phi),
            );
            let c = clearance_at::<Cone>(&mut ctl, pose, [0.0; N]);
            assert!((c - (alpha - phi)).abs() < 1e-12, "{phi}: {c}");
        }
    }
}

#[test]
fn cylinder_clearance_is_the_radial_distance_to_the_surface() {
    let a = Vector3::new(0.02, 0.01, 0.0);
    let u = Vector3::new(1.0, 1.0, 1.0);
    let r = 0.12;
    for inside in [true, false] {
        let f = if inside {
            Cylinder::inside("tool", a, u, r, 8).unwrap()
        } else {
            Cylinder::outside("tool", a, u, r).unwrap()
        };
        let mut ctl = controller(f.with_margin(0.01).unwrap());
        for p in points() {
            // Distance from the line: |(p - a) x u| / |u|.
            let rho = (p - a).cross(&u).norm() / u.norm();
            let expected = if inside { r - rho } else { rho - r };
            let c = clearance_at::<Cylinder>(&mut ctl, at(p), [0.0; N]);
            assert!(
                (c - expected).abs() < TOL,
                "{inside} {p:?}: {c} vs {expected}"
            );
        }
    }
}

#[test]
fn rcm_clearance_is_the_tolerance_minus_the_shaft_offset() {
    let centre = Vector3::new(0.0, 0.0, 0.1);
    let tol = 0.004;
    for exact in [false, true] {
        let f = if exact {
            Rcm::exact("tool", Vector3::z(), centre).unwrap()
        } else {
            Rcm::new("tool", Vector3::z(), centre, 8, tol).unwrap()
        };
        let mut ctl = controller(f);
        for (i, p) in points().into_iter().enumerate() {
            let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.05 * i as f64);
            let pose = Isometry3::from_parts(Translation3::from(0.1 * p), rot);
            // Distance from the centre to the shaft line through the tip along R z.
            let shaft = rot * Vector3::z();
            let offset = (centre - 0.1 * p).cross(&shaft).norm();
            let expected = if exact { -offset } else { tol - offset };
            let c = clearance_at::<Rcm>(&mut ctl, pose, [0.0; N]);
            assert!(
                (c - expected).abs() < TOL,
                "{exact} {p:?}: {c} vs {expected}"
            );
        }
    }
}

#[test]
fn mesh_clearance_matches_parry_inside_within_reach_and_beyond() {
    let half = Vector3::new(0.1, 0.15, 0.2);
    let cuboid = Cuboid::new(pv(&half));
    let mut ctl = controller(
        MeshForbiddenRegion::cuboid("tool", Vector3::zeros(), half, 0.05)
            .unwrap()
            .with_margin(0.01)
            .unwrap(),
    );
    let (mut inside, mut near, mut far) = (0, 0, 0);
    for p in points() {
        let expected = parry_signed(&cuboid, &p);
        match expected {
            d if d < 0.0 => inside += 1,
            d if d <= 0.05 => near += 1,
            _ => far += 1,
        }
        let c = clearance_at::<MeshForbiddenRegion>(&mut ctl, at(p), [0.0; N]);
        assert!((c - expected).abs() < TOL, "{p:?}: {c} vs {expected}");
    }
    assert!(inside > 0 && near > 0 && far > 0, "{inside} {near} {far}");
}

#[test]
fn joint_limits_clearance_is_the_nearest_limit_of_any_joint() {
    let lower = [-1.0, -0.5, -2.0];
    let upper = [1.0, 0.7, 0.1];
    let mut ctl = controller(
        JointLimits::new("arm", &lower, &upper)
            .unwrap()
            .with_margin(0.05)
            .unwrap(),
    );
    for q in [
        [0.0, 0.0, 0.0],
        [0.9, 0.1, -1.0],
        [0.2, -0.45, -1.0],
        [0.0, 0.0, 0.3],
        [-1.2, 0.0, -1.0],
    ] {
        let mut expected = f64::INFINITY;
        for j in 0..N {
            expected = expected.min(q[j] - lower[j]).min(upper[j] - q[j]);
        }
        let c = clearance_at::<JointLimits>(&mut ctl, at(Vector3::zeros()), q);
        assert!((c - expected).abs() < TOL, "{q:?}: {c} vs {expected}");
    }
}

#[test]
fn cartesian_limits_clearance_is_the_position_box_distance() {
    let half = Vector3::new(0.1, 0.15, 0.2);
    let cuboid = Cuboid::new(pv(&half));
    let mut ctl = controller(
        CartesianLimits::new("tool")
            .with_position_box(-half, half)
            .unwrap(),
    );
    for p in points() {
        if (0..3).filter(|&a| p[a].abs() > half[a]).count() > 1 {
            continue;
        }
        let expected = -parry_signed(&cuboid, &p);
        let c = clearance_at::<CartesianLimits>(&mut ctl, at(p), [0.0; N]);
        assert!((c - expected).abs() < TOL, "{p:?}: {c} vs {expected}");
    }
    // A motion box alone bounds no region.
    let mut ctl = controller(
        CartesianLimits::new("tool")
            .with_motion_box(&[0], &[-0.1], &[0.1])
            .unwrap(),
    );
    ctl.step(1e-3);
    assert_eq!(ctl.get::<CartesianLimits>("f").unwrap().clearance(), None);
}
