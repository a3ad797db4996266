//! Follow: rows against finite differences of the arm's forward kinematics, convergence to reachable targets,
//! the step cap, the modes, and parameter validation.
//!
//! (The fixtures are built without the default speed cap, `with_max_speed(+inf)`: these tests check
//! the uncapped math, rows against finite differences and convergence at the gain's rate.)
mod support;

use support::arm::{ArmState, Q_HOME, arm_kinematics};
use support::finite_differences::{close, gradient};
use support::tableau::{ctx, fill_objective, objective_cycle, reference_cycle};

use nalgebra::{Isometry3, Matrix6xX, Translation3, UnitQuaternion, Vector3};
use nmr_control_optimizer::ControlOptimizer;
use saw_controllers::fixtures::{CartesianRows, Follow};
use saw_controllers::{Error, Fixture, Kinematics, Mode};

const CONFIGS: [[f64; 7]; 3] = [
    Q_HOME,
    [0.5, 0.2, -0.3, -1.5, 0.4, 1.2, -0.2],
    [-0.7, -0.8, 0.6, -2.3, -0.5, 2.0, 1.1],
];

fn target_pose() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.45, -0.1, 0.5),
        UnitQuaternion::from_euler_angles(2.8, 0.3, -0.6),
    )
}

/// Central-difference Jacobian of FK: linear rows from positions, angular rows from R(q+h) R(q-h)^T.
fn fd_jacobian(q: &[f64]) -> Matrix6xX<f64> {
    let mut jac = Matrix6xX::zeros(7);
    for k in 0..3 {
        let g = gradient(|q| arm_kinematics(q).0.translation.vector[k], q, 1e-6);
        for j in 0..7 {
            jac[(k, j)] = g[j];
        }
    }
    for j in 0..7 {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[j] += 1e-6;
        qm[j] -= 1e-6;
        let w = (arm_kinematics(&qp).0.rotation * arm_kinematics(&qm).0.rotation.inverse())
            .scaled_axis()
            / 2e-6;
        for k in 0..3 {
            jac[(3 + k, j)] = w[k];
        }
    }
    jac
}

#[test]
fn rows_match_finite_differences_of_the_pose() {
    let (w, k, dt) = (2.0, 0.5, 0.01);
    for q in CONFIGS {
        let arm = ArmState::new(&q);
        let mut follow = Follow::to_pose("flange", target_pose(), CartesianRows::Full)
            .unwrap()
            .with_max_speed(f64::INFINITY, f64::INFINITY)
            .unwrap()
            .with_weight(w)
            .unwrap()
            .with_gain(k)
            .unwrap();
        follow.initialize(&arm.state).unwrap();
        let fd = fd_jacobian(&q);
        for (mode, s) in [(Mode::JointIncrement, 1.0), (Mode::JointVelocity, dt)] {
            let mut opt = ControlOptimizer::new(7);
            let t =
                fill_objective(&mut opt, &mut [&mut follow], &ctx(&arm.state, mode, dt)).unwrap();
            assert_eq!(
                (t.c.nrows(), t.inequality_rows, t.equality_rows, t.slacks),
                (6, 0, 0, 0)
            );
            for i in 0..6 {
                for j in 0..7 {
                    close(t.c[(i, j)], w * s * fd[(i, j)], 1e-7, "C vs w s dg/dq");
                }
            }
            // Translation: d = w k (p_t - p), p from the forward kinematics (no "+ p" on the rhs).
            let (frame, _) = arm_kinematics(&q);
            let e_p = target_pose().translation.vector - frame.translation.vector;
            for i in 0..3 {
                close(t.d[i], w * k * e_p[i], 1e-12, "d translation");
            }
            // Rotation: d / (w k) is the base-frame rotation vector taking R to R_t.
            let e_r = Vector3::new(t.d[3], t.d[4], t.d[5]) / (w * k);
            let moved = UnitQuaternion::from_scaled_axis(e_r) * frame.rotation;
            assert!(moved.angle_to(&target_pose().rotation) < 1e-10);
            assert!(e_r.norm() <= std::f64::consts::PI + 1e-12);
            // The body-frame vector (upstream's sign/frame bug before 2020) does not do it.
            let body = frame.rotation.inverse() * e_r;
            let wrong = UnitQuaternion::from_scaled_axis(body) * frame.rotation;
            assert!(wrong.angle_to(&target_pose().rotation) > 1e-3);
        }
    }
}

#[test]
fn linear_and_angular_rows_pick_the_jacobian_rows() {
    let arm = ArmState::new(&CONFIGS[1]);
    let jac = arm.state.kinematics(arm.flange).jacobian.clone();
    for (rows, first) in [(CartesianRows::Linear, 0), (CartesianRows::Angular, 3)] {
        let mut f = Follow::to_pose("flange", target_pose(), rows)
            .unwrap()
            .with_max_speed(f64::INFINITY, f64::INFINITY)
            .unwrap();
        f.initialize(&arm.state).unwrap();
        let mut opt = ControlOptimizer::new(7);
        let t = fill_objective(
            &mut opt,
            &mut [&mut f],
            &ctx(&arm.state, Mode::JointIncrement, 0.01),
        )
        .unwrap();
        assert_eq!(t.c.nrows(), 3);
        let (e_p, e_r) = f.error(&arm.state).unwrap();
        for i in 0..3 {
            for j in 0..7 {
                assert_eq!(t.c[(i, j)], jac[(first + i, j)]);
            }
            assert_eq!(t.d[i], if first == 0 { e_p[i] } else { e_r[i] });
        }
    }
}

/// Drives the arm with Follow for `cycles` cycles; returns the (position, rotation) error norms per cycle.
fn drive(follow: &mut Follow, arm: &mut ArmState, cycles: usize) -> Vec<(f64, f64)> {
    let mut opt = ControlOptimizer::new(7);
    let mut errors = Vec::new();
    for _ in 0..cycles {
        let (e_p, e_r) = follow.error(&arm.state).unwrap();
        errors.push((e_p.norm(), e_r.norm()));
        let x = objective_cycle(
            &mut opt,
            &mut [follow],
            &ctx(&arm.state, Mode::JointIncrement, 0.01),
        )
        .unwrap();
        assert!(x.iter().all(|v| v.is_finite()));
        let q: Vec<f64> = arm.q().iter().zip(x.iter()).map(|(q, dq)| q + dq).collect();
        arm.set_q(&q);
    }
    errors
}

#[test]
fn converges_to_a_reachable_pose() {
    let q_target = [0.4, -0.1, 0.3, -1.7, 0.3, 1.9, 0.2];
    let (goal, _) = arm_kinematics(&q_target);
    let mut arm = ArmState::new(&Q_HOME);
    let mut follow = Follow::to_pose("flange", goal, CartesianRows::Full)
        .unwrap()
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap();
    follow.initialize(&arm.state).unwrap();
    let errors = drive(&mut follow, &mut arm, 12);
    assert!(
        errors[0].0 > 0.1 && errors[0].1 > 0.3,
        "a real distance: {:?}",
        errors[0]
    );
    let (ep, er) = follow.error(&arm.state).unwrap();
    assert!(
        ep.norm() < 1e-6 && er.norm() < 1e-6,
        "after 12 cycles: {ep} {er}"
    );
    // Newton-like: once close, each cycle squares the error.
    let i = errors
        .iter()
        .position(|e| e.0 < 1e-2 && e.1 < 1e-2)
        .unwrap();
    assert!(errors[i + 1].0 < 1e-3 && errors[i + 1].1 < 1e-3);
}

#[test]
fn converges_with_a_gain_geometrically() {
    let q_target = [0.2, -0.5, 0.2, -1.8, 0.0, 1.7, 0.9];
    let (goal, _) = arm_kinematics(&q_target);
    let mut arm = ArmState::new(&Q_HOME);
    let mut follow = Follow::to_pose("flange", goal, CartesianRows::Full)
        .unwrap()
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap()
        .with_gain(0.3)
        .unwrap();
    follow.initialize(&arm.state).unwrap();
    let errors = drive(&mut follow, &mut arm, 60);
    // Near the target the error falls by (1 - k) per cycle.
    let ratio = errors[40].0 / errors[39].0;
    close(ratio, 0.7, 1e-3, "position error ratio per cycle");
    let (ep, er) = follow.error(&arm.state).unwrap();
    assert!(ep.norm() < 1e-6 && er.norm() < 1e-6);
}

#[test]
fn position_only_follow_reaches_the_point() {
    let goal = Isometry3::translation(0.3, 0.3, 0.6);
    let mut arm = ArmState::new(&Q_HOME);
    let mut follow = Follow::to_pose("flange", goal, CartesianRows::Linear)
        .unwrap()
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap();
    follow.initialize(&arm.state).unwrap();
    drive(&mut follow, &mut arm, 15);
    let p = arm.state.kinematics(arm.flange).position();
    assert!((p - goal.translation.vector).norm() < 1e-6, "{p}");
}

#[test]
fn follows_a_target_kinematics_with_an_offset() {
    let mut arm = ArmState::new(&Q_HOME);
    let mut goal = Kinematics::new("goal", "arm", 7);
    goal.frame = Isometry3::from_parts(
        Translation3::new(0.4, 0.1, 0.4),
        UnitQuaternion::from_euler_angles(3.0, 0.2, 0.1),
    );
    let goal_frame = goal.frame;
    arm.state.add_kinematics(goal).unwrap();
    let offset = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.1),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5),
    );
    let mut follow = Follow::to_kinematics("flange", "goal", CartesianRows::Full)
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap();
    follow.set_target(offset).unwrap();
    follow.initialize(&arm.state).unwrap();
    let target = follow.target_pose(&arm.state).unwrap();
    assert!((target.translation.vector - (goal_frame * offset).translation.vector).norm() < 1e-15);
    drive(&mut follow, &mut arm, 20);
    let frame = arm.state.kinematics(arm.flange).frame;
    assert!((frame.translation.vector - target.translation.vector).norm() < 1e-6);
    assert!(frame.rotation.angle_to(&target.rotation) < 1e-6);
}

#[test]
fn the_step_cap_bounds_each_cycle() {
    let q_target = [0.4, -0.1, 0.3, -1.7, 0.3, 1.9, 0.2];
    let (goal, _) = arm_kinematics(&q_target);
    let mut arm = ArmState::new(&Q_HOME);
    let (cap_p, cap_r) = (0.01, 0.02);
    let mut follow = Follow::to_pose("flange", goal, CartesianRows::Full)
        .unwrap()
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap()
        .with_max_step(cap_p, cap_r)
        .unwrap();
    follow.initialize(&arm.state).unwrap();
    let mut opt = ControlOptimizer::new(7);
    let mut prev = arm.state.kinematics(arm.flange).frame;
    let mut done = None;
    let (e0p, e0r) = follow.error(&arm.state).unwrap();
    let (ep0, er0) = (e0p.norm(), e0r.norm());
    for c in 0..400 {
        let x = objective_cycle(
            &mut opt,
            &mut [&mut follow],
            &ctx(&arm.state, Mode::JointIncrement, 0.01),
        )
        .unwrap();
        let q: Vec<f64> = arm.q().iter().zip(x.iter()).map(|(q, dq)| q + dq).collect();
        arm.set_q(&q);
        let now = arm.state.kinematics(arm.flange).frame;
        // The commanded step is capped; the real one differs by the linearisation error (second order).
        let step_p = (now.translation.vector - prev.translation.vector).norm();
        let step_r = now.rotation.angle_to(&prev.rotation);
        assert!(step_p <= cap_p * 1.02, "cycle {c}: step {step_p}");
        assert!(step_r <= cap_r * 1.02, "cycle {c}: rotation step {step_r}");
        prev = now;
        let (ep, er) = follow.error(&arm.state).unwrap();
        if ep.norm() < 1e-6 && er.norm() < 1e-6 {
            done = Some(c);
            break;
        }
    }
    // The capped approach takes at least distance / cap cycles and still arrives.
    let c = done.expect("converges");
    assert!(
        (c + 1) as f64 >= (ep0 / cap_p).max(er0 / cap_r) / 1.02 && ep0 > 10.0 * cap_p,
        "{c} cycles"
    );
}

#[test]
fn velocity_mode_gives_the_same_motion() {
    use saw_controllers::fixtures::Damping;
    let arm = ArmState::new(&CONFIGS[2]);
    let mut follow = Follow::to_pose("flange", target_pose(), CartesianRows::Full)
        .unwrap()
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap()
        .with_gain(0.2)
        .unwrap();
    let mut damp = Damping::new(7, 1e-2).unwrap();
    follow.initialize(&arm.state).unwrap();
    let dt = 0.004;
    let inc = ctx(&arm.state, Mode::JointIncrement, dt);
    let vel = ctx(&arm.state, Mode::JointVelocity, dt);
    let mut opt = ControlOptimizer::new(7);
    // The minimum-norm solution of Follow alone (6 rows, 7 joints: a null space).
    let x_inc = reference_cycle(&mut opt, &mut [&mut follow], &inc).unwrap();
    let x_vel = reference_cycle(&mut opt, &mut [&mut follow], &vel).unwrap();
    assert!(x_inc.norm() > 1e-3);
    for j in 0..7 {
        close(x_vel[j] * dt, x_inc[j], 1e-12, "x_vel dt vs x_inc");
    }
    // Damped (unique optimum), through the native solver.
    let x_inc = objective_cycle(&mut opt, &mut [&mut follow, &mut damp], &inc).unwrap();
    let x_vel = objective_cycle(&mut opt, &mut [&mut follow, &mut damp], &vel).unwrap();
    for j in 0..7 {
        close(x_vel[j] * dt, x_inc[j], 1e-10, "x_vel dt vs x_inc (solver)");
    }
}

#[test]
fn parameters_are_validated() {
    let t = target_pose();
    let bad = |r: Result<Follow, Error>| matches!(r, Err(Error::InvalidParameter { .. }));
    let f = || {
        Follow::to_pose("flange", t, CartesianRows::Full)
            .unwrap()
            .with_max_speed(f64::INFINITY, f64::INFINITY)
            .unwrap()
    };
    assert!(bad(f().with_gain(0.0)));
    assert!(bad(f().with_gain(1.5)));
    assert!(bad(f().with_gain(f64::NAN)));
    assert!(bad(f().with_weight(-1.0)));
    assert!(bad(f().with_weight(0.0)));
    assert!(bad(f().with_weight(f64::INFINITY)));
    assert!(bad(f().with_max_step(0.0, 1.0)));
    assert!(bad(f().with_max_step(0.1, f64::NAN)));
    assert!(f().with_max_step(f64::INFINITY, 0.1).is_ok());
    let nan_target = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert!(bad(Follow::to_pose(
        "flange",
        nan_target,
        CartesianRows::Full
    )));
    assert!(f().set_target(nan_target).is_err());
}

#[test]
fn names_state_and_sizes_are_checked() {
    let mut arm = ArmState::new(&Q_HOME);
    let mut f = Follow::to_pose("nowhere", target_pose(), CartesianRows::Full)
        .unwrap()
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap();
    assert!(matches!(f.initialize(&arm.state), Err(Error::UnknownKinematics(n)) if n == "nowhere"));
    let mut f = Follow::to_kinematics("flange", "missing", CartesianRows::Full)
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap();
    assert!(matches!(f.initialize(&arm.state), Err(Error::UnknownKinematics(n)) if n == "missing"));

    let mut f = Follow::to_pose("flange", target_pose(), CartesianRows::Full)
        .unwrap()
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap();
    let mut opt = ControlOptimizer::new(7);
    let c = ctx(&arm.state, Mode::JointIncrement, 0.01);
    assert!(matches!(
        fill_objective(&mut opt, &mut [&mut f], &c),
        Err(Error::NotInitialized)
    ));
    f.initialize(&arm.state).unwrap();
    // Fewer optimizer variables than Jacobian columns.
    let mut small = ControlOptimizer::new(6);
    assert!(matches!(
        fill_objective(&mut small, &mut [&mut f], &c),
        Err(Error::SizeMismatch { .. })
    ));
    // More variables is fine: the extra columns stay zero.
    let mut big = ControlOptimizer::new(9);
    let t = fill_objective(&mut big, &mut [&mut f], &c).unwrap();
    assert!((0..6).all(|i| t.c[(i, 7)] == 0.0 && t.c[(i, 8)] == 0.0));
    // A slightly non-unit quaternion in the state is renormalised (upstream's FromNormalized); a zero one
    // is an error.
    let t_unit = fill_objective(&mut opt, &mut [&mut f], &c).unwrap();
    let rot = arm.state.kinematics(arm.flange).frame.rotation;
    arm.state.kinematics_mut(arm.flange).frame.rotation =
        UnitQuaternion::new_unchecked(rot.into_inner() * 1.001);
    let c = ctx(&arm.state, Mode::JointIncrement, 0.01);
    let t_scaled = fill_objective(&mut opt, &mut [&mut f], &c).unwrap();
    assert!((&t_scaled.d - &t_unit.d).norm() < 1e-12);
    arm.state.kinematics_mut(arm.flange).frame.rotation =
        UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(0.0, 0.0, 0.0, 0.0));
    let c = ctx(&arm.state, Mode::JointIncrement, 0.01);
    assert!(matches!(
        fill_objective(&mut opt, &mut [&mut f], &c),
        Err(Error::NonFinite { .. })
    ));
    assert!(f.error(&arm.state).is_err());
    arm.state.kinematics_mut(arm.flange).frame.rotation = rot;
    // A NaN in the Jacobian is reported, not written.
    arm.state.kinematics_mut(arm.flange).jacobian[(2, 3)] = f64::NAN;
    let c = ctx(&arm.state, Mode::JointIncrement, 0.01);
    assert!(matches!(
        fill_objective(&mut opt, &mut [&mut f], &c),
        Err(Error::NonFinite { .. })
    ));
}

/// The closed loop through the optimizer's own solve (support::tableau::run_cycle), against the reference
/// least-squares solve of the same tableau, every cycle.
#[test]
fn closed_loop_through_the_optimizer_backends() {
    use nmr_control_optimizer::{BackendKind, Settings};
    use saw_controllers::fixtures::Damping;
    let q_target = [0.4, -0.1, 0.3, -1.7, 0.3, 1.9, 0.2];
    let (goal, _) = arm_kinematics(&q_target);
    for backend in [BackendKind::ActiveSet, BackendKind::Clarabel] {
        let mut arm = ArmState::new(&Q_HOME);
        let mut follow = Follow::to_pose("flange", goal, CartesianRows::Full)
            .unwrap()
            .with_max_speed(f64::INFINITY, f64::INFINITY)
            .unwrap();
        let mut damp = Damping::new(7, 1e-3).unwrap();
        follow.initialize(&arm.state).unwrap();
        damp.initialize(&arm.state).unwrap();
        let settings = Settings {
            backend,
            ..Settings::default()
        };
        let mut opt = ControlOptimizer::with_settings(7, settings).unwrap();
        let mut reference = ControlOptimizer::new(7);
        for _ in 0..15 {
            let c = ctx(&arm.state, Mode::JointIncrement, 0.01);
            let x_ref = objective_cycle(&mut reference, &mut [&mut follow, &mut damp], &c).unwrap();
            let sol =
                support::tableau::run_cycle(&mut opt, &mut [&mut follow, &mut damp], &c).unwrap();
            assert!(sol.status.is_optimal(), "{:?}", sol.status);
            for j in 0..7 {
                close(
                    sol.x[j],
                    x_ref[j],
                    1e-7 * (1.0 + x_ref.norm()),
                    "backend vs reference",
                );
            }
            let q: Vec<f64> = arm
                .q()
                .iter()
                .enumerate()
                .map(|(j, q)| q + sol.x[j])
                .collect();
            arm.set_q(&q);
        }
        let (ep, er) = follow.error(&arm.state).unwrap();
        assert!(
            ep.norm() < 1e-6 && er.norm() < 1e-6,
            "{backend:?}: {ep} {er}"
        );
    }
}
