//! The force query ([`Controller::contact`]): each region fixture's share of the multipliers, as a
//! joint-space force and a wrench on its point. Checked against the KKT stationarity of the whole cycle,
//! against a plane's normal and the multiplier of its one row, against the spring of the Follow that
//! presses the point into it, in both modes; zero when nothing is active; joint limits on their joints
//! only; errors naming the fixture; no allocation.

mod support;

use nalgebra::{DMatrix, DVector, Isometry3, Vector3};
use saw_controllers::fixtures::{
    CartesianLimits, CartesianRows, Cone, Cylinder, Damping, Follow, JointLimits, JointPosition,
    JointVelocityLimits, MeshForbiddenRegion, Plane, Polytope, Rcm, Sphere,
};
use saw_controllers::{
    ConstantFixture, Contact, Controller, Error, Mode, State, VfData, VfDataPiece,
};
use support::arm::{ArmState, Q_HOME};
use support::counting;
use support::point_robot::point_state;

#[global_allocator]
static GLOBAL: counting::Counting = counting::Counting;

/// The solver's multiplier of row `row` (within its block) of the fixture named `name`.
fn solver_multiplier(c: &Controller, name: &str, row: usize) -> f64 {
    let p = c.placement(name).expect("in the cycle");
    c.optimizer().solution().inequality_multipliers[p.inequality.start + row]
}

/// The unit vector of v.
fn unit(v: Vector3<f64>) -> Vector3<f64> {
    v.normalize()
}

/// The flange's position in the arm state.
fn flange(state: &State) -> Vector3<f64> {
    state
        .kinematics(state.kinematics_id("flange").unwrap())
        .position()
}

/// A Panda at Q_HOME pulled by a Follow of weight `weight` toward `pull` (m, from the flange), against a
/// plane of normal `normal` `gap` metres ahead of the flange along the pull, with a light joint damping.
fn pressed_panda(
    mode: Mode,
    normal: Vector3<f64>,
    gap: f64,
    pull: Vector3<f64>,
    weight: f64,
) -> Controller {
    let arm = ArmState::new(&Q_HOME);
    let p = flange(&arm.state);
    let mut c = Controller::new(7, mode, arm.state);
    let target = p + pull;
    let follow = Follow::to_pose(
        "flange",
        Isometry3::translation(target.x, target.y, target.z),
        CartesianRows::Linear,
    )
    .unwrap()
    .with_weight(weight)
    .unwrap();
    c.add("follow", follow).unwrap();
    c.add("damping", Damping::new(7, 0.01).unwrap()).unwrap();
    let n = unit(normal);
    c.add("plane", Plane::new("flange", n, p - gap * n).unwrap())
        .unwrap();
    c
}

/// Over the region fixtures `regions`, which together own every constraint row of the last cycle:
/// max_j |2 C_x^T (C z - d) - sum tau - 2 nu_x|, and the size max_j |2 C_x^T (C z - d)|.
fn stationarity(c: &Controller, regions: &[&str]) -> (f64, f64) {
    let n = c.num_vars();
    let opt = c.optimizer();
    let (rows, eq_rows): (usize, usize) = regions.iter().fold((0, 0), |(a, e), name| {
        let p = c.placement(name).expect("in the cycle");
        (a + p.inequality.len(), e + p.equality.len())
    });
    assert_eq!(rows, opt.inequality_rows(), "the regions own every row");
    assert_eq!(eq_rows, opt.equality_rows(), "the regions own every row");
    let s = opt.solution();
    let (cm, d) = (opt.objective_matrix(), opt.objective_vector());
    let mut gradient = vec![0.0; n];
    for i in 0..cm.nrows() {
        let r: f64 = (0..cm.ncols()).map(|j| cm[(i, j)] * s.x[j]).sum::<f64>() - d[i];
        for (j, g) in gradient.iter_mut().enumerate() {
            *g += 2.0 * cm[(i, j)] * r;
        }
    }
    let mut sum = vec![0.0; n];
    let mut tau = vec![0.0; n];
    for name in regions {
        let contact = c.contact_into(name, &mut tau).unwrap();
        assert!(contact.solved);
        for j in 0..n {
            sum[j] += tau[j];
        }
    }
    let gap = (0..n)
        .map(|j| (gradient[j] - sum[j] - 2.0 * s.bound_multipliers[j]).abs())
        .fold(0.0, f64::max);
    let size = gradient.iter().fold(0.0f64, |m, g| m.max(g.abs()));
    (gap, size)
}

/// A Panda pressed down into a table plane, its joint 0 pushed into its upper limit by a joint target,
/// a cylinder and a sphere nearby: several region fixtures with active rows in one cycle.
fn crowded_cycle(mode: Mode, dt: f64) -> Controller {
    let mut c = pressed_panda(
        mode,
        Vector3::new(0.1, 0.0, 1.0),
        1e-5,
        Vector3::new(0.0, 0.02, -0.05),
        1.0,
    );
    let p = flange(c.state());
    let mut lower = [-2.9; 7];
    let mut upper = [2.9; 7];
    lower[3] = -3.0;
    upper[3] = -0.07;
    upper[0] = Q_HOME[0] + 1e-4;
    lower[0] = -2.9;
    c.add("limits", JointLimits::new("arm", &lower, &upper).unwrap())
        .unwrap();
    let mut push = Q_HOME;
    push[0] += 0.2;
    c.add(
        "joint push",
        JointPosition::new("arm", &push)
            .unwrap()
            .with_weight(0.5)
            .unwrap(),
    )
    .unwrap();
    // A tube along x, its wall 0.01 mm from the flange on the +y side (allowed: inside the tube).
    c.add(
        "tube",
        Cylinder::inside(
            "flange",
            p - Vector3::new(0.0, 0.04999, 0.0),
            Vector3::x(),
            0.05,
            16,
        )
        .unwrap(),
    )
    .unwrap();
    c.add(
        "ball",
        Sphere::outside("flange", p + Vector3::new(0.0, 0.2, 0.0), 0.1).unwrap(),
    )
    .unwrap();
    for _ in 0..3 {
        assert!(c.step(dt).outcome().is_ok());
    }
    c
}

#[test]
fn forces_of_every_region_fixture_sum_to_the_objective_gradient() {
    for (mode, dt) in [
        (Mode::JointIncrement, 0.01),
        (Mode::JointVelocity, 0.01),
        (Mode::JointIncrement, 0.001),
    ] {
        let c = crowded_cycle(mode, dt);
        let regions = ["plane", "limits", "tube", "ball"];
        let active: usize = regions
            .iter()
            .map(|r| c.contact(r).unwrap().active_rows)
            .sum();
        assert!(active >= 3, "{mode:?}: {active} active rows");
        let (gap, size) = stationarity(&c, &regions);
        assert!(size > 1e-6, "{mode:?}: the objective pulls ({size})");
        assert!(
            gap <= 1e-9 * size,
            "{mode:?} dt {dt}: KKT gap {gap:e} of {size:e}"
        );
    }
}

#[test]
fn a_plane_pressed_by_a_follow_pushes_along_its_normal_by_its_multiplier() {
    let normal = unit(Vector3::new(0.3, -0.2, 1.0));
    for (mode, dt) in [(Mode::JointIncrement, 0.01), (Mode::JointVelocity, 0.01)] {
        let mut c = pressed_panda(mode, normal, 4e-4, -0.05 * normal, 2.0);
        assert!(c.step(dt).outcome().is_ok());
        let contact = c.contact("plane").unwrap();
        assert!(contact.solved);
        assert_eq!(contact.active_rows, 1);
        assert!((contact.clearance.unwrap() - 4e-4).abs() < 1e-12);
        let lambda = solver_multiplier(&c, "plane", 0);
        assert!(lambda > 0.0);
        let s = match mode {
            Mode::JointIncrement => 1.0,
            Mode::JointVelocity => dt,
        };
        let w = contact.wrench.unwrap();
        assert_eq!(w.kinematics, c.state().kinematics_id("flange").unwrap());
        // force = s lambda n with the multiplier of ||C z - d||^2 (twice the solver's), torque zero.
        let expected = 2.0 * lambda * s;
        assert!(
            (w.force - expected * normal).norm() <= 1e-9 * expected,
            "{mode:?}: force {:?}, expected {expected} along {normal:?}",
            w.force
        );
        assert!(w.force.dot(&normal) > 0.0, "out of the forbidden side");
        assert!(w.torque.norm() <= 1e-9 * expected, "torque {:?}", w.torque);
        assert!(w.residual <= 1e-9 * contact.joint_force_norm);
    }
}

#[test]
fn the_force_balances_the_follow_spring_on_a_point_robot() {
    // A point robot (J = [I; 0]: rank 3, the angular rows cut off) pulled by a Follow of weight w toward a
    // target beyond a tilted plane: the plane's force is 2 w^2 times the normal part of the shortfall.
    let normal = unit(Vector3::new(0.0, 0.6, 0.8));
    let w = 3.0;
    let pull = Vector3::new(0.004, -0.003, -0.002);
    let gap = 1e-3;
    for (mode, dt) in [(Mode::JointIncrement, 0.01), (Mode::JointVelocity, 0.01)] {
        let mut c = Controller::new(3, mode, point_state(Vector3::zeros()));
        let follow = Follow::to_pose(
            "p",
            Isometry3::translation(pull.x, pull.y, pull.z),
            CartesianRows::Linear,
        )
        .unwrap()
        .with_weight(w)
        .unwrap()
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap();
        c.add("follow", follow).unwrap();
        c.add("plane", Plane::new("p", normal, -gap * normal).unwrap())
            .unwrap();
        let command = c.step(dt);
        assert!(command.outcome().is_ok());
        let dq: Vector3<f64> = Vector3::from_iterator(command.joint_increments());
        // On the plane: the step stops at the plane.
        assert!((normal.dot(&dq) + gap).abs() < 1e-12, "step {dq:?}");
        let shortfall = pull - dq;
        let contact = c.contact("plane").unwrap();
        let wrench = contact.wrench.unwrap();
        let s = if mode == Mode::JointIncrement {
            1.0
        } else {
            dt
        };
        // The Follow's objective is w^2 |s x - u|^2: its pull on x is 2 w^2 s (u - s x), into the plane;
        // the plane's force balances it.
        let spring = -2.0 * w * w * s * normal.dot(&shortfall);
        assert!(spring > 0.0);
        assert!(
            (wrench.force - spring * normal).norm() <= 1e-9 * spring,
            "{mode:?}: force {:?}, spring {spring}",
            wrench.force
        );
        assert_eq!(wrench.torque, Vector3::zeros());
        assert!(wrench.residual <= 1e-9 * spring);
    }
}

#[test]
fn no_active_row_no_force() {
    let mut c = pressed_panda(
        Mode::JointIncrement,
        Vector3::z(),
        0.5,
        Vector3::new(0.0, 0.0, -0.05),
        1.0,
    );
    let mut tau = [f64::NAN; 7];
    for _ in 0..3 {
        assert!(c.step(0.01).outcome().is_ok());
        let contact = c.contact_into("plane", &mut tau).unwrap();
        assert!(contact.solved);
        assert_eq!(contact.active_rows, 0);
        assert_eq!(contact.joint_force_norm, 0.0);
        assert_eq!(tau, [0.0; 7]);
        let w = contact.wrench.unwrap();
        assert_eq!((w.force, w.torque), (Vector3::zeros(), Vector3::zeros()));
        assert!(contact.clearance.unwrap() > 0.49);
    }
}

#[test]
fn joint_limits_push_on_their_own_joints_only() {
    let arm = ArmState::new(&Q_HOME);
    let mut c = Controller::new(7, Mode::JointIncrement, arm.state);
    // Joints 1, 2 and 4 limited; joint 2's upper limit 0.1 mrad ahead, a joint target pushing every
    // joint up by 0.05 rad.
    let joints = [1, 2, 4];
    let lower = [Q_HOME[1] - 1.0, Q_HOME[2] - 1.0, Q_HOME[4] - 1.0];
    let upper = [Q_HOME[1] + 1.0, Q_HOME[2] + 1e-4, Q_HOME[4] + 1.0];
    c.add(
        "limits",
        JointLimits::new("arm", &lower, &upper)
            .unwrap()
            .with_joints(&joints)
            .unwrap(),
    )
    .unwrap();
    let push: Vec<f64> = Q_HOME.iter().map(|q| q + 0.05).collect();
    c.add("push", JointPosition::new("arm", &push).unwrap())
        .unwrap();
    assert!(c.step(0.01).outcome().is_ok());
    let mut tau = [0.0; 7];
    let contact = c.contact_into("limits", &mut tau).unwrap();
    assert_eq!(contact.active_rows, 1);
    assert!(contact.wrench.is_none(), "joint limits read no kinematics");
    // Row 3 of the block: joint 2's upper row, -x_2 >= q_2 - upper_2.
    let lambda = solver_multiplier(&c, "limits", 3);
    assert!(lambda > 0.0);
    for (j, t) in tau.iter().enumerate() {
        if j == 2 {
            assert!((t + 2.0 * lambda).abs() <= 1e-12 * lambda, "tau {tau:?}");
        } else {
            assert_eq!(*t, 0.0, "joint {j}: {tau:?}");
        }
    }
    assert!((contact.joint_force_norm - 2.0 * lambda).abs() <= 1e-12 * lambda);
    assert!((contact.clearance.unwrap() - 1e-4).abs() < 1e-12);
}

#[test]
fn no_force_after_a_safe_stop_or_when_left_out() {
    let mut c = pressed_panda(
        Mode::JointIncrement,
        Vector3::z(),
        4e-4,
        Vector3::new(0.0, 0.0, -0.05),
        1.0,
    );
    assert!(c.step(0.01).outcome().is_ok());
    assert!(c.contact("plane").unwrap().joint_force_norm > 0.0);
    // x_0 >= 1 and -x_0 >= 0: contradictory.
    let a = DMatrix::from_row_slice(2, 7, &{
        let mut r = [0.0; 14];
        r[0] = 1.0;
        r[7] = -1.0;
        r
    });
    let piece = VfDataPiece::new()
        .with_inequality(a, DVector::from_vec(vec![1.0, 0.0]))
        .unwrap();
    c.add(
        "bad",
        ConstantFixture::new(VfData::new("bad").with_piece(piece)),
    )
    .unwrap();
    assert!(c.step(0.01).is_safe_stop());
    let stopped = c.contact("plane").unwrap();
    assert!(!stopped.solved);
    assert_eq!(stopped.joint_force_norm, 0.0);
    assert_eq!(stopped.wrench.unwrap().force, Vector3::zeros());
    c.remove("bad").unwrap();
    c.deactivate("plane").unwrap();
    assert!(c.step(0.01).outcome().is_ok());
    let left_out = c.contact("plane").unwrap();
    assert!(!left_out.solved);
    assert_eq!(left_out.active_rows, 0);
    assert_eq!(left_out.joint_force_norm, 0.0);
}

#[test]
fn errors_name_the_fixture() {
    let mut c = pressed_panda(
        Mode::JointIncrement,
        Vector3::z(),
        4e-4,
        Vector3::new(0.0, 0.0, -0.05),
        1.0,
    );
    assert!(c.step(0.01).outcome().is_ok());
    match c.contact("nowhere") {
        Err(Error::UnknownFixture(name)) => assert_eq!(name, "nowhere"),
        other => panic!("{other:?}"),
    }
    match c.contact("follow") {
        Err(Error::NotARegion(name)) => assert_eq!(&*name, "follow"),
        other => panic!("{other:?}"),
    }
    let mut short = [0.0; 6];
    assert!(matches!(
        c.contact_into("plane", &mut short),
        Err(Error::SizeMismatch {
            expected: 7,
            found: 6,
            ..
        })
    ));
    assert!(
        c.contact("follow")
            .unwrap_err()
            .to_string()
            .contains("\"follow\"")
    );
}

#[test]
fn steady_queries_allocate_nothing() {
    let mut c = crowded_cycle(Mode::JointIncrement, 0.01);
    let mut tau = [0.0; 7];
    let regions = ["plane", "limits", "tube", "ball"];
    for _ in 0..3 {
        c.step(0.01);
    }
    let (contacts, allocations) = counting::counted(|| {
        let mut out = [None::<Contact>; 8];
        for (k, r) in regions.iter().enumerate() {
            out[k] = c.contact(r).ok();
            out[4 + k] = c.contact_into(r, &mut tau).ok();
        }
        out
    });
    assert_eq!(allocations, 0);
    assert!(contacts.iter().all(|c| c.is_some_and(|c| c.solved)));
    // And the cycle itself still allocates nothing with the multipliers kept.
    let (_, allocations) = counting::counted(|| {
        c.step(0.01);
    });
    assert_eq!(allocations, 0);
}

#[test]
fn every_region_fixture_answers_and_the_rest_do_not() {
    let arm = ArmState::new(&Q_HOME);
    let p = flange(&arm.state);
    let axis = arm.state.kinematics(arm.flange).frame.rotation * Vector3::z();
    let mut c = Controller::new(7, Mode::JointIncrement, arm.state);
    let z = Vector3::z();
    let target = p + Vector3::new(0.01, 0.01, -0.02);
    c.add(
        "follow",
        Follow::to_pose(
            "flange",
            Isometry3::translation(target.x, target.y, target.z),
            CartesianRows::Linear,
        )
        .unwrap(),
    )
    .unwrap();
    c.add("damping", Damping::new(7, 0.01).unwrap()).unwrap();
    let regions: Vec<(&str, Box<dyn saw_controllers::Fixture>)> = vec![
        (
            "cartesian limits",
            Box::new(
                CartesianLimits::new("flange")
                    .with_position_box(p - Vector3::repeat(0.5), p + Vector3::new(2e-5, 0.5, 0.5))
                    .unwrap(),
            ),
        ),
        ("cone", Box::new(Cone::new("flange", z, axis, 1.0).unwrap())),
        (
            "cylinder",
            Box::new(Cylinder::inside("flange", p, z, 0.1, 8).unwrap()),
        ),
        (
            "joint limits",
            Box::new(JointLimits::new("arm", &[-2.9; 7], &[2.9; 7]).unwrap()),
        ),
        (
            "mesh",
            Box::new(
                MeshForbiddenRegion::cuboid(
                    "flange",
                    p + Vector3::new(0.0, 0.1 + 4e-5, 0.0),
                    Vector3::repeat(0.1),
                    0.2,
                )
                .unwrap(),
            ),
        ),
        (
            "plane",
            Box::new(Plane::new("flange", z, p - 3e-5 * z).unwrap()),
        ),
        (
            "polytope",
            Box::new(
                Polytope::aabb("flange", p - Vector3::repeat(0.5), p + Vector3::repeat(0.5))
                    .unwrap(),
            ),
        ),
        (
            "rcm",
            Box::new(Rcm::new("flange", z, p + 0.1 * axis, 8, 0.01).unwrap()),
        ),
        (
            "sphere",
            Box::new(Sphere::inside("flange", p, 0.5).unwrap()),
        ),
    ];
    let names: Vec<&str> = regions.iter().map(|(n, _)| *n).collect();
    for (name, fixture) in regions {
        assert!(
            saw_controllers::Fixture::region(&fixture).is_some(),
            "{name}"
        );
        c.add(name, fixture).unwrap();
    }
    assert!(c.step(0.01).outcome().is_ok());
    let mut active = 0;
    for name in &names {
        let contact = c.contact(name).unwrap();
        assert!(contact.solved, "{name}");
        assert!(contact.clearance.is_some(), "{name}");
        active += contact.active_rows;
    }
    assert!(active >= 3, "{active} active rows");
    let (gap, size) = stationarity(&c, &names);
    assert!(
        size > 1e-6 && gap <= 1e-9 * size,
        "KKT gap {gap:e} of {size:e}"
    );
    // The others are no regions.
    c.add("speed", JointVelocityLimits::new("arm", &[1.0; 7]).unwrap())
        .unwrap();
    for name in ["follow", "damping", "speed"] {
        assert!(matches!(c.contact(name), Err(Error::NotARegion(n)) if &*n == name));
    }
}

#[test]
fn a_trocar_pushes_across_the_shaft_with_the_moment_of_its_lever() {
    // The remote centre 0.1 m down the shaft, 10 um inside its tolerance; the Follow pulls the flange
    // away from it across the shaft. The rows are those of the shaft point c nearest the centre: the
    // wrench on the flange's origin is that force moved there (torque (c - p) x force).
    let arm = ArmState::new(&Q_HOME);
    let frame = arm.state.kinematics(arm.flange).frame;
    let (p, s) = (frame.translation.vector, frame.rotation * Vector3::z());
    let e1 = s.cross(&Vector3::x()).normalize();
    let tolerance = 0.002;
    let centre = p + 0.1 * s + (tolerance - 1e-5) * e1;
    let mut c = pressed_panda(Mode::JointIncrement, s, 1.0, -0.05 * e1, 1.0);
    c.remove("plane").unwrap();
    c.add(
        "trocar",
        Rcm::new("flange", Vector3::z(), centre, 8, tolerance).unwrap(),
    )
    .unwrap();
    assert!(c.step(0.01).outcome().is_ok());
    let contact = c.contact("trocar").unwrap();
    assert!(contact.active_rows >= 1, "{contact:?}");
    let w = contact.wrench.unwrap();
    let size = w.force.norm();
    assert!(size > 0.0);
    assert!(w.force.dot(&s).abs() <= 1e-9 * size, "across the shaft");
    assert!(w.force.dot(&e1) > 0.0, "toward the centre's side");
    let lever = (centre - p).dot(&s) * s;
    assert!(
        (w.torque - lever.cross(&w.force)).norm() <= 1e-9 * size,
        "torque {:?} vs {:?}",
        w.torque,
        lever.cross(&w.force)
    );
    assert!(w.residual <= 1e-9 * contact.joint_force_norm);
}
