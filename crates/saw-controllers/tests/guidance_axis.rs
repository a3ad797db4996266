//! StayOnAxis and FixOrientation: rows against finite differences on the arm (with a tool-point offset),
//! closed loops onto the axis / to the orientation, the upstream bugs' absence, and validation.
//!
//! (The fixtures are built without the default speed cap, `with_max_speed(+inf)`: these tests check
//! the uncapped math, rows against finite differences and convergence at the gain's rate.)
mod support;

use support::arm::{ArmState, Q_HOME, arm_kinematics};
use support::finite_differences::{close, gradient};
use support::tableau::{ctx, fill_objective, objective_cycle};

use nalgebra::{DVector, Isometry3, Matrix3, Matrix3xX, Translation3, UnitQuaternion, Vector3};
use nmr_control_optimizer::ControlOptimizer;
use saw_controllers::fixtures::CartesianRows;
use saw_controllers::fixtures::CartesianVelocity;
use saw_controllers::fixtures::Damping;
use saw_controllers::fixtures::FixOrientation;
use saw_controllers::fixtures::StayOnAxis;
use saw_controllers::{Error, Fixture, Mode};

const CONFIGS: [[f64; 7]; 3] = [
    Q_HOME,
    [0.5, 0.2, -0.3, -1.5, 0.4, 1.2, -0.2],
    [-0.7, -0.8, 0.6, -2.3, -0.5, 2.0, 1.1],
];

fn tool_offset() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.03, -0.01, 0.12),
        UnitQuaternion::from_euler_angles(0.2, 0.0, 0.0),
    )
}

fn tool_point(q: &[f64]) -> Vector3<f64> {
    (arm_kinematics(q).0 * tool_offset()).translation.vector
}

fn arm_with_tool(q: &[f64]) -> ArmState {
    let mut arm = ArmState::new(q);
    arm.state
        .add_offset_kinematics("tool", "flange", tool_offset())
        .unwrap();
    arm
}

/// Finite-difference Jacobian of the tool point.
fn fd_tool_jacobian(q: &[f64]) -> Matrix3xX<f64> {
    let mut j = Matrix3xX::zeros(7);
    for k in 0..3 {
        let g = gradient(|q| tool_point(q)[k], q, 1e-6);
        for c in 0..7 {
            j[(k, c)] = g[c];
        }
    }
    j
}

/// Finite-difference angular Jacobian of the flange.
fn fd_angular_jacobian(q: &[f64]) -> Matrix3xX<f64> {
    let mut j = Matrix3xX::zeros(7);
    for c in 0..7 {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[c] += 1e-6;
        qm[c] -= 1e-6;
        let w = (arm_kinematics(&qp).0.rotation * arm_kinematics(&qm).0.rotation.inverse())
            .scaled_axis()
            / 2e-6;
        for k in 0..3 {
            j[(k, c)] = w[k];
        }
    }
    j
}

fn step(arm: &mut ArmState, x: &DVector<f64>, s: f64) {
    let q: Vec<f64> = arm
        .q()
        .iter()
        .zip(x.iter())
        .map(|(q, dq)| q + s * dq)
        .collect();
    arm.set_q(&q);
}

const P_A: Vector3<f64> = Vector3::new(0.4, 0.05, 0.3);

#[test]
fn stay_on_axis_rows_match_finite_differences() {
    let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
    let p_proj = Matrix3::identity() - axis * axis.transpose();
    let (w, k, dt) = (4.0, 0.6, 0.01);
    for q in CONFIGS {
        let arm = arm_with_tool(&q);
        let mut f = StayOnAxis::new("tool", P_A, axis * 3.0)
            .unwrap()
            .with_max_speed(f64::INFINITY)
            .unwrap()
            .with_weight(w)
            .unwrap()
            .with_gain(k)
            .unwrap();
        f.initialize(&arm.state).unwrap();
        let jp = fd_tool_jacobian(&q);
        // phi(q) = 1/2 |P (p(q) - p_a)|^2, the squared distance to the axis.
        let grad = gradient(
            |q| 0.5 * (p_proj * (tool_point(q) - P_A)).norm_squared(),
            &q,
            1e-6,
        );
        for (mode, s) in [(Mode::JointIncrement, 1.0), (Mode::JointVelocity, dt)] {
            let mut opt = ControlOptimizer::new(7);
            let t = fill_objective(&mut opt, &mut [&mut f], &ctx(&arm.state, mode, dt)).unwrap();
            assert_eq!((t.c.nrows(), t.inequality_rows, t.slacks), (2, 0, 0));
            let ctc = t.c.transpose() * &t.c;
            let expect = jp.transpose() * p_proj * &jp * (w * w * s * s);
            let ctd = t.c.transpose() * &t.d;
            for a in 0..7 {
                for b in 0..7 {
                    close(
                        ctc[(a, b)],
                        expect[(a, b)],
                        1e-7 * w * w,
                        "C^T C = w^2 s^2 J^T P J",
                    );
                }
                // C^T d = -w^2 s k grad(phi): the rows push down the distance's gradient.
                close(ctd[a], -w * w * s * k * grad[a], 1e-8 * w * w, "C^T d");
            }
            // The residual is w times the predicted distance vector after the step (sign check).
            let dq = DVector::from_fn(7, |i, _| 0.01 * ((i as f64) - 3.0));
            let r = (&t.c * &dq / s - &t.d).norm() / w;
            let p = tool_point(&q);
            let pred = p_proj * (p + &jp * &dq - P_A) - (1.0 - k) * p_proj * (p - P_A);
            close(r, pred.norm(), 1e-8, "residual = predicted distance");
        }
    }
}

#[test]
fn stay_on_axis_drives_the_tool_point_onto_the_axis_and_lets_it_slide() {
    let axis = Vector3::new(0.0, 1.0, 0.2).normalize();
    let mut arm = arm_with_tool(&Q_HOME);
    let mut f = StayOnAxis::new("tool", P_A, axis)
        .unwrap()
        .with_max_speed(f64::INFINITY)
        .unwrap()
        .with_weight(10.0)
        .unwrap();
    let mut damp = Damping::new(7, 1e-3).unwrap();
    f.initialize(&arm.state).unwrap();
    damp.initialize(&arm.state).unwrap();
    let d0 = f.distance(&arm.state).unwrap();
    assert!(d0 > 0.05, "starts off the axis: {d0}");
    let mut opt = ControlOptimizer::new(7);
    let c = |arm: &ArmState| arm.state.clone();
    let mut dist = vec![d0];
    for _ in 0..20 {
        let st = c(&arm);
        let x = objective_cycle(
            &mut opt,
            &mut [&mut f, &mut damp],
            &ctx(&st, Mode::JointIncrement, 0.01),
        )
        .unwrap();
        step(&mut arm, &x, 1.0);
        dist.push(f.distance(&arm.state).unwrap());
    }
    assert!(*dist.last().unwrap() < 1e-6, "{dist:?}");
    // Second order: once close, the next distance is far below the current one.
    let i = dist.iter().position(|d| *d < 1e-2).unwrap();
    assert!(dist[i + 1] < 1e-3 * 0.5, "{dist:?}");

    // A weak velocity command along and across the axis: the point slides along, stays on the axis.
    let mut push = CartesianVelocity::new("tool", CartesianRows::Linear)
        .with_weight(0.1)
        .unwrap();
    let across = axis.cross(&Vector3::x()).normalize();
    push.set_twist(axis * 0.05 + across * 0.05, Vector3::zeros())
        .unwrap();
    push.initialize(&arm.state).unwrap();
    let start = arm
        .state
        .kinematics(arm.state.kinematics_id("tool").unwrap())
        .position();
    for _ in 0..400 {
        let st = c(&arm);
        let x = objective_cycle(
            &mut opt,
            &mut [&mut f, &mut damp, &mut push],
            &ctx(&st, Mode::JointIncrement, 0.01),
        )
        .unwrap();
        step(&mut arm, &x, 1.0);
        assert!(f.distance(&arm.state).unwrap() < 1e-5);
    }
    let end = arm
        .state
        .kinematics(arm.state.kinematics_id("tool").unwrap())
        .position();
    let along = (end - start).dot(&axis);
    assert!(along > 0.15, "slid {along} m along the axis");
}

#[test]
fn stay_on_axis_velocity_mode_gives_the_same_motion() {
    let arm = arm_with_tool(&CONFIGS[1]);
    let mut f = StayOnAxis::new("tool", P_A, Vector3::z())
        .unwrap()
        .with_max_speed(f64::INFINITY)
        .unwrap();
    let mut damp = Damping::new(7, 0.05).unwrap();
    f.initialize(&arm.state).unwrap();
    let dt = 0.003;
    let mut opt = ControlOptimizer::new(7);
    let xi = objective_cycle(
        &mut opt,
        &mut [&mut f, &mut damp],
        &ctx(&arm.state, Mode::JointIncrement, dt),
    )
    .unwrap();
    let xv = objective_cycle(
        &mut opt,
        &mut [&mut f, &mut damp],
        &ctx(&arm.state, Mode::JointVelocity, dt),
    )
    .unwrap();
    assert!(xi.norm() > 1e-3);
    for j in 0..7 {
        close(xv[j] * dt, xi[j], 1e-12, "x_vel dt = x_inc");
    }
}

#[test]
fn fix_orientation_rows_are_angular_and_exact() {
    let goal = UnitQuaternion::from_euler_angles(0.5, 2.9, -1.0);
    let (w, k, dt) = (3.0, 0.8, 0.01);
    for q in CONFIGS {
        let arm = ArmState::new(&q);
        let mut f = FixOrientation::new("flange", goal)
            .unwrap()
            .with_weight(w)
            .unwrap()
            .with_gain(k)
            .unwrap();
        f.initialize(&arm.state).unwrap();
        let jw = fd_angular_jacobian(&q);
        let jp = arm
            .state
            .kinematics(arm.flange)
            .jacobian
            .fixed_rows::<3>(0)
            .into_owned();
        let mut opt = ControlOptimizer::new(7);
        let t = fill_objective(
            &mut opt,
            &mut [&mut f],
            &ctx(&arm.state, Mode::JointVelocity, dt),
        )
        .unwrap();
        assert_eq!((t.c.nrows(), t.inequality_rows, t.slacks), (3, 0, 0));
        let mut gap_to_linear = 0.0f64;
        for i in 0..3 {
            for j in 0..7 {
                close(t.c[(i, j)], w * dt * jw[(i, j)], 1e-8, "C = w s J_w");
                gap_to_linear = gap_to_linear.max((t.c[(i, j)] - w * dt * jp[(i, j)]).abs());
            }
        }
        // Upstream's CartesianOrientation multiplied the linear rows: these are not them.
        assert!(gap_to_linear > 1e-3);
        // The rhs is the exact base-frame rotation vector (here a large rotation).
        let r = arm.state.kinematics(arm.flange).frame.rotation;
        let e = Vector3::new(t.d[0], t.d[1], t.d[2]) / (w * k);
        assert!((UnitQuaternion::from_scaled_axis(e) * r).angle_to(&goal) < 1e-10);
        // The lite controller's invsk(R_g R^T - I) is not that vector at large angles.
        let m = (goal * r.inverse()).to_rotation_matrix().into_inner() - Matrix3::identity();
        let invsk = Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)]);
        if e.norm() > 0.5 {
            assert!((invsk - e).norm() > 0.05, "{invsk} vs {e}");
        }
    }
}

#[test]
fn fix_orientation_applies_the_weight_once() {
    let arm = ArmState::new(&CONFIGS[1]);
    let goal = UnitQuaternion::from_euler_angles(3.0, 0.1, 0.2);
    let mut opt = ControlOptimizer::new(7);
    let mut filled = Vec::new();
    for w in [1.0, 5.0] {
        let mut f = FixOrientation::new("flange", goal)
            .unwrap()
            .with_weight(w)
            .unwrap();
        f.initialize(&arm.state).unwrap();
        filled.push(
            fill_objective(
                &mut opt,
                &mut [&mut f],
                &ctx(&arm.state, Mode::JointIncrement, 0.01),
            )
            .unwrap(),
        );
    }
    // Both C and d scale by w (upstream: C by imp, d by imp^2), so the optimum alone does not move.
    assert!((&filled[1].c - &filled[0].c * 5.0).abs().max() < 1e-14);
    assert!((&filled[1].d - &filled[0].d * 5.0).abs().max() < 1e-14);
    assert!((filled[1].solve() - filled[0].solve()).abs().max() < 1e-12);
}

#[test]
fn fix_orientation_converges_from_a_large_rotation() {
    let mut arm = ArmState::new(&Q_HOME);
    let r0 = arm.state.kinematics(arm.flange).frame.rotation;
    let goal = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 1.2) * r0;
    let mut f = FixOrientation::new("flange", goal).unwrap();
    let mut damp = Damping::new(7, 1e-3).unwrap();
    f.initialize(&arm.state).unwrap();
    let mut opt = ControlOptimizer::new(7);
    for _ in 0..25 {
        let st = arm.state.clone();
        let x = objective_cycle(
            &mut opt,
            &mut [&mut f, &mut damp],
            &ctx(&st, Mode::JointIncrement, 0.01),
        )
        .unwrap();
        step(&mut arm, &x, 1.0);
    }
    let r = arm.state.kinematics(arm.flange).frame.rotation;
    assert!(r.angle_to(&goal) < 1e-6, "{}", r.angle_to(&goal));
}

#[test]
fn align_axis_rows_and_convergence() {
    let body = Vector3::z();
    let direction = Vector3::new(0.2, 0.3, -1.0).normalize();
    let (w, k, dt) = (2.0, 0.5, 0.01);
    let q = CONFIGS[2];
    let arm = ArmState::new(&q);
    let mut f = FixOrientation::align_axis("flange", body * 2.0, direction)
        .unwrap()
        .with_weight(w)
        .unwrap()
        .with_gain(k)
        .unwrap();
    f.initialize(&arm.state).unwrap();
    let mut opt = ControlOptimizer::new(7);
    let t = fill_objective(
        &mut opt,
        &mut [&mut f],
        &ctx(&arm.state, Mode::JointVelocity, dt),
    )
    .unwrap();
    assert_eq!(t.c.nrows(), 2);
    let jw = fd_angular_jacobian(&q);
    let m = arm.state.kinematics(arm.flange).frame.rotation * body;
    let across = Matrix3::identity() - m * m.transpose();
    let e = f.error(&arm.state).unwrap();
    // e rotates m onto the direction.
    assert!((UnitQuaternion::from_scaled_axis(e) * m - direction).norm() < 1e-12);
    let ctc = t.c.transpose() * &t.c;
    let expect = jw.transpose() * across * &jw * (w * w * dt * dt);
    let ctd = t.c.transpose() * &t.d;
    let expect_d = jw.transpose() * e * (w * w * dt * k);
    for a in 0..7 {
        for b in 0..7 {
            close(
                ctc[(a, b)],
                expect[(a, b)],
                1e-9,
                "C^T C = w^2 s^2 J_w^T (I - m m^T) J_w",
            );
        }
        close(ctd[a], expect_d[a], 1e-9, "C^T d = w^2 s k J_w^T e");
    }
    // Closed loop: the axis turns onto the direction.
    let mut arm = arm;
    let mut damp = Damping::new(7, 1e-3).unwrap();
    for _ in 0..60 {
        let st = arm.state.clone();
        let x = objective_cycle(
            &mut opt,
            &mut [&mut f, &mut damp],
            &ctx(&st, Mode::JointIncrement, dt),
        )
        .unwrap();
        step(&mut arm, &x, 1.0);
    }
    let m = arm.state.kinematics(arm.flange).frame.rotation * body;
    assert!(m.angle(&direction) < 1e-6, "{}", m.angle(&direction));
}

#[test]
fn axis_fixtures_validate_parameters() {
    let invalid = |e: Error| matches!(e, Error::InvalidParameter { .. });
    assert!(invalid(
        StayOnAxis::new("tool", P_A, Vector3::zeros()).unwrap_err()
    ));
    assert!(invalid(
        StayOnAxis::new("tool", P_A, Vector3::new(f64::NAN, 0.0, 1.0)).unwrap_err()
    ));
    assert!(invalid(
        StayOnAxis::new("tool", Vector3::new(0.0, f64::INFINITY, 0.0), Vector3::z()).unwrap_err()
    ));
    assert!(invalid(
        StayOnAxis::new("tool", P_A, Vector3::z())
            .unwrap()
            .with_max_speed(f64::INFINITY)
            .unwrap()
            .with_gain(0.0)
            .unwrap_err()
    ));
    assert!(invalid(
        StayOnAxis::new("tool", P_A, Vector3::z())
            .unwrap()
            .with_max_speed(f64::INFINITY)
            .unwrap()
            .with_weight(f64::NAN)
            .unwrap_err()
    ));
    let f = StayOnAxis::new("tool", P_A, Vector3::new(0.0, 0.0, -7.0))
        .unwrap()
        .with_max_speed(f64::INFINITY)
        .unwrap();
    assert_eq!(f.axis(), Vector3::new(0.0, 0.0, -1.0));
    assert!(invalid(
        FixOrientation::align_axis("flange", Vector3::zeros(), Vector3::z()).unwrap_err()
    ));
    assert!(invalid(
        FixOrientation::align_axis("flange", Vector3::z(), Vector3::zeros()).unwrap_err()
    ));
    let nan_q = UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(f64::NAN, 0.0, 0.0, 0.0));
    assert!(invalid(FixOrientation::new("flange", nan_q).unwrap_err()));
    assert!(invalid(
        FixOrientation::new("flange", UnitQuaternion::identity())
            .unwrap()
            .with_gain(-0.5)
            .unwrap_err()
    ));

    let mut arm = ArmState::new(&Q_HOME);
    let mut f = StayOnAxis::new("tool", P_A, Vector3::z())
        .unwrap()
        .with_max_speed(f64::INFINITY)
        .unwrap();
    assert!(matches!(f.initialize(&arm.state), Err(Error::UnknownKinematics(n)) if n == "tool"));
    let mut g = FixOrientation::new("flange", UnitQuaternion::identity()).unwrap();
    g.initialize(&arm.state).unwrap();
    arm.state
        .kinematics_mut(arm.flange)
        .frame
        .translation
        .vector
        .x = f64::NAN;
    let mut opt = ControlOptimizer::new(7);
    let c = ctx(&arm.state, Mode::JointIncrement, 0.01);
    assert!(matches!(
        fill_objective(&mut opt, &mut [&mut g], &c),
        Err(Error::NonFinite { .. })
    ));
}

#[test]
fn align_axis_leaves_an_opposite_axis() {
    // The axis starts exactly opposite to the goal direction: the error is pi about some axis across m.
    let mut arm = ArmState::new(&Q_HOME);
    let m0 = arm.state.kinematics(arm.flange).frame.rotation * Vector3::z();
    let mut f = FixOrientation::align_axis("flange", Vector3::z(), -m0)
        .unwrap()
        .with_gain(0.3)
        .unwrap();
    let mut damp = Damping::new(7, 1e-3).unwrap();
    f.initialize(&arm.state).unwrap();
    let e = f.error(&arm.state).unwrap();
    close(e.norm(), std::f64::consts::PI, 1e-12, "opposite: pi");
    assert!(e.dot(&m0).abs() < 1e-12, "about an axis across m");
    let mut opt = ControlOptimizer::new(7);
    for _ in 0..120 {
        let st = arm.state.clone();
        let x = objective_cycle(
            &mut opt,
            &mut [&mut f, &mut damp],
            &ctx(&st, Mode::JointIncrement, 0.01),
        )
        .unwrap();
        step(&mut arm, &x, 1.0);
    }
    let m = arm.state.kinematics(arm.flange).frame.rotation * Vector3::z();
    assert!(m.angle(&-m0) < 1e-6, "{}", m.angle(&-m0));
}
