//! Rows of the plane, polytope and sphere fixtures against finite differences of their signed distances on
//! the test arm (the attached plane in a moving frame too), their slack layout (the upstream bugs fixed),
//! and the units of the two modes.
mod support;

use support::arm::Q_HOME;
use support::damper_rows::{CART, FILL_DT, arm, assert_row, configs, tip};
use support::finite_differences::gradient;
use support::tableau::initialized_rows;

use nalgebra::{Isometry3, Vector3};
use saw_controllers::fixtures::CartesianLimits;
use saw_controllers::fixtures::JointLimits;
use saw_controllers::fixtures::Plane;
use saw_controllers::fixtures::Polytope;
use saw_controllers::fixtures::Sphere;
use saw_controllers::{Error, Fixture, Mode};

#[test]
fn plane_row_is_the_gradient_of_the_signed_distance() {
    let n = Vector3::new(0.3, -0.2, 1.0);
    let nu = n.normalize();
    let p0 = Vector3::new(0.1, 0.2, 0.3);
    for q in configs() {
        let a = arm(&q);
        let mut plane = Plane::new("tip", n, p0)
            .unwrap()
            .with_margin(0.01)
            .unwrap()
            .with_gain(0.3)
            .unwrap();
        let f = initialized_rows(&mut plane, &a.state, Mode::JointIncrement, 0.01);
        assert_eq!(f.a.len(), 1);
        let g = |q: &[f64]| nu.dot(&(tip(q) - p0));
        assert_row(&f, 0, &g, &q, 0.3, 0.01, CART, 0.0);
    }
}

#[test]
fn tip_helper_matches() {
    // The offset kinematics' origin is the finite-difference target (guards the tests' own geometry).
    for q in configs() {
        let a = arm(&q);
        let k = a.state.kinematics(a.state.kinematics_id("tip").unwrap());
        assert!((k.position() - tip(&q)).norm() < 1e-12);
        for r in 0..3 {
            let grad = gradient(|q: &[f64]| tip(q)[r], &q, 1e-6);
            for j in 0..7 {
                assert!((grad[j] - k.jacobian[(r, j)]).abs() < 1e-7);
            }
        }
    }
}

#[test]
fn plane_set_frame_uses_the_frame_normal_on_both_sides() {
    // Upstream's SetFrame bug: A used the frame's z axis but b the data normal. Here both use the frame's.
    let q = Q_HOME;
    let a = arm(&q);
    let frame = Isometry3::new(Vector3::new(0.2, -0.1, 0.4), Vector3::new(0.4, -0.3, 0.2));
    let z = frame.rotation * Vector3::z();
    let o = frame.translation.vector;
    let mut plane = Plane::new("tip", Vector3::new(0.0, 0.0, 1.0), Vector3::zeros()).unwrap();
    plane.set_frame(&frame).unwrap();
    assert!((plane.normal() - z).norm() < 1e-15);
    let f = initialized_rows(&mut plane, &a.state, Mode::JointIncrement, 0.01);
    let g = |q: &[f64]| z.dot(&(tip(q) - o));
    assert_row(&f, 0, &g, &q, 1.0, 0.0, CART, 0.0);
    // The data normal (0, 0, 1) would give a different right-hand side here.
    let wrong = -(tip(&q).z);
    assert!((f.b[0] - wrong).abs() > 1e-3);
}

#[test]
fn plane_slack_goes_into_its_slack_column_only() {
    // Upstream's legacy fixtures wrote the slack marker into the x part (A(i,i) = 1); here the x part is the
    // unsoftened row and the slack column carries the 1.
    let q = Q_HOME;
    let a = arm(&q);
    let n = Vector3::new(0.0, 1.0, 1.0);
    let hard = initialized_rows(
        &mut Plane::new("tip", n, Vector3::zeros()).unwrap(),
        &a.state,
        Mode::JointIncrement,
        0.01,
    );
    let mut soft_plane = Plane::new("tip", n, Vector3::zeros())
        .unwrap()
        .with_slack(5.0, 0.02)
        .unwrap();
    let soft = initialized_rows(&mut soft_plane, &a.state, Mode::JointIncrement, 0.01);
    assert_eq!(hard.a, soft.a);
    assert_eq!(hard.b, soft.b);
    assert_eq!(soft.a_slack, vec![vec![1.0]]);
    assert_eq!(soft.slack_costs, vec![5.0]);
    assert_eq!(soft.slack_limits, vec![0.02]);
}

#[test]
fn polytope_rows_are_the_face_distance_gradients() {
    let normals = [
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, -2.0, 0.0),
        Vector3::new(0.5, 0.5, 3.0),
    ];
    let offsets = [0.8, 0.6, 1.5];
    for q in configs() {
        let a = arm(&q);
        let mut poly = Polytope::new("tip", &normals, &offsets)
            .unwrap()
            .with_margin(0.02)
            .unwrap()
            .with_gain(0.5)
            .unwrap()
            .with_slack(2.0, 0.01)
            .unwrap();
        let f = initialized_rows(&mut poly, &a.state, Mode::JointIncrement, 0.01);
        assert_eq!(f.a.len(), 3);
        for i in 0..3 {
            let nn = normals[i].norm();
            let g = |q: &[f64]| offsets[i] / nn - normals[i].dot(&tip(q)) / nn;
            assert_row(&f, i, &g, &q, 0.5, 0.02, CART, 0.01);
            // The row's own user slack, taken off when the face is past the depth l / gain it allows.
            let past = g(&q) - 0.02 + 0.01 / 0.5 < 0.0;
            for j in 0..3 {
                let own = if past { 0.0 } else { 1.0 };
                assert_eq!(f.a_slack[i][j], if i == j { own } else { 0.0 });
            }
            // The recovery slack (a fourth column, when some face is inside): coefficient p = the row's
            // push-out on inside rows, 0 elsewhere.
            if f.slack_costs.len() == 4 {
                let inside = f.b[i] > 0.0;
                assert_eq!(f.a_slack[i][3], if inside { f.b[i] } else { 0.0 });
            }
        }
        let inside = (0..3).any(|i| f.b[i] > 0.0);
        let (mut costs, mut limits) = (vec![2.0; 3], vec![0.01; 3]);
        if inside {
            costs.push(saw_controllers::fixtures::kit::RECOVERY_SLACK_COST);
            limits.push(1.0);
        }
        assert_eq!(f.slack_costs, costs);
        assert_eq!(f.slack_limits, limits);
    }
}

#[test]
fn sphere_rows_are_the_radial_distance_gradients() {
    let c = Vector3::new(0.3, 0.1, 0.5);
    for q in configs() {
        let a = arm(&q);
        let mut out = Sphere::outside("tip", c, 0.05)
            .unwrap()
            .with_margin(0.01)
            .unwrap()
            .with_gain(0.4)
            .unwrap();
        let f = initialized_rows(&mut out, &a.state, Mode::JointIncrement, 0.01);
        let g = |q: &[f64]| (tip(q) - c).norm() - 0.05;
        assert_row(&f, 0, &g, &q, 0.4, 0.01, CART, 0.0);

        let mut inside = Sphere::inside("tip", c, 1.5)
            .unwrap()
            .with_margin(0.1)
            .unwrap()
            .with_gain(0.7)
            .unwrap();
        let f = initialized_rows(&mut inside, &a.state, Mode::JointIncrement, 0.01);
        let g = |q: &[f64]| 1.5 - (tip(q) - c).norm();
        assert_row(&f, 0, &g, &q, 0.7, 0.1, CART, 0.0);
    }
}

#[test]
fn sphere_at_its_centre_gives_finite_rows() {
    let q = Q_HOME;
    let a = arm(&q);
    let p = tip(&q);
    for mut s in [
        Sphere::outside("tip", p, 0.05).unwrap(),
        Sphere::inside("tip", p, 0.05).unwrap(),
    ] {
        let f = initialized_rows(&mut s, &a.state, Mode::JointIncrement, 0.01);
        assert!(f.a[0].iter().chain(&f.b).all(|v| v.is_finite()));
        // The fallback direction is +z: the row is +-J[2,:].
        let j = &a
            .state
            .kinematics(a.state.kinematics_id("tip").unwrap())
            .jacobian;
        let sign = if f.b[0] > 0.0 { 1.0 } else { -1.0 };
        for col in 0..7 {
            assert!((f.a[0][col] - sign * j[(2, col)]).abs() < 1e-12);
        }
    }
    // Outside, the centre is deep in the forbidden ball: the row asks to move out at the recovery rate
    // (0.02 m/s for 0.01 s), not by r in one cycle.
    let f = initialized_rows(
        &mut Sphere::outside("tip", p, 0.05).unwrap(),
        &a.state,
        Mode::JointIncrement,
        0.01,
    );
    assert!((f.b[0] - CART * FILL_DT).abs() < 1e-12);
}

#[test]
fn attached_plane_follows_its_frame_consistently() {
    // A plane fixed in a moving frame ("table"): n = R_F n_local, p0 = F p_local, in the row and the rhs.
    let q = configs()[1];
    let mut a = arm(&q);
    a.state
        .add_kinematics(saw_controllers::Kinematics::new("table", "arm", 7))
        .unwrap();
    let table = a.state.kinematics_id("table").unwrap();
    let n_local = Vector3::new(0.1, 0.2, 1.0);
    let p_local = Vector3::new(0.05, 0.0, -0.02);
    let plane = Plane::attached("tip", "table", n_local, p_local)
        .unwrap()
        .with_margin(0.003)
        .unwrap();
    for (i, frame) in [
        Isometry3::new(Vector3::new(0.3, 0.1, 0.2), Vector3::new(0.0, 0.5, 0.1)),
        Isometry3::new(Vector3::new(-0.1, 0.2, 0.4), Vector3::new(0.7, -0.2, 0.3)),
    ]
    .iter()
    .enumerate()
    {
        a.state.kinematics_mut(table).frame = *frame;
        // A fresh plane for each frame: the same one would predict the jump between them as a motion.
        let mut plane = plane.clone();
        let f = initialized_rows(&mut plane, &a.state, Mode::JointIncrement, 0.01);
        let n = frame.rotation * n_local.normalize();
        let p0 = (frame * nalgebra::Point3::from(p_local)).coords;
        assert!((plane.normal() - n).norm() < 1e-15, "frame {i}");
        let g = |q: &[f64]| n.dot(&(tip(q) - p0));
        assert_row(&f, 0, &g, &q, 1.0, 0.003, CART, 0.0);
    }
    // An unknown reference is an error at initialisation.
    let mut bad = Plane::attached("tip", "nowhere", n_local, p_local).unwrap();
    assert!(matches!(bad.initialize(&a.state), Err(Error::UnknownKinematics(n)) if n == "nowhere"));
}

#[test]
fn velocity_mode_rows_are_dt_times_the_increment_rows() {
    // Every Cartesian fixture states its rows in dq: in velocity mode the x part is dt times the increment
    // mode's and the right-hand side is the same, so both modes allow the same motions.
    let a = arm(&configs()[1]);
    let dt = 0.02;
    let p = tip(&configs()[1]);
    let make: Vec<Box<dyn Fn() -> Box<dyn Fixture>>> = vec![
        Box::new(|| {
            Box::new(
                Plane::new("tip", Vector3::new(1.0, 0.0, 1.0), Vector3::zeros())
                    .unwrap()
                    .with_slack(1.0, 0.1)
                    .unwrap(),
            )
        }),
        Box::new(|| {
            Box::new(
                Polytope::aabb("tip", Vector3::repeat(-1.0), Vector3::repeat(1.0))
                    .unwrap()
                    .with_margin(0.01)
                    .unwrap(),
            )
        }),
        Box::new(move || {
            Box::new(
                Sphere::outside("tip", p + Vector3::new(0.1, 0.0, 0.0), 0.05)
                    .unwrap()
                    .with_gain(0.5)
                    .unwrap(),
            )
        }),
        Box::new(move || {
            Box::new(
                CartesianLimits::new("tip")
                    .with_motion_box(&[0, 5], &[-0.01, -0.1], &[0.01, 0.1])
                    .unwrap()
                    .with_position_box(p - Vector3::repeat(0.1), p + Vector3::repeat(0.1))
                    .unwrap(),
            )
        }),
        Box::new(|| Box::new(JointLimits::new("arm", &[-2.0; 7], &[2.0; 7]).unwrap())),
    ];
    for m in &make {
        let inc = initialized_rows(m().as_mut(), &a.state, Mode::JointIncrement, dt);
        let vel = initialized_rows(m().as_mut(), &a.state, Mode::JointVelocity, dt);
        assert_eq!(inc.b, vel.b);
        assert_eq!(inc.a_slack, vel.a_slack);
        for (ri, rv) in inc.a.iter().zip(&vel.a) {
            for (x, y) in ri.iter().zip(rv) {
                assert!((x * dt - y).abs() <= 1e-15 * x.abs().max(1.0));
            }
        }
    }
}
