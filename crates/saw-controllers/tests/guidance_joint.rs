//! JointPosition, JointVelocity and Damping: exact rows, closed loops, modes, selections and validation.
//!
//! (The Follow here is built without its default speed cap, `with_max_speed(+inf)`: the test checks
//! the uncapped math.)
mod support;

use support::arm::{ArmState, Q_HOME};
use support::finite_differences::close;
use support::tableau::{ctx, fill_objective, objective_cycle};

use nmr_control_optimizer::ControlOptimizer;
use saw_controllers::fixtures::Damping;
use saw_controllers::fixtures::JointPosition;
use saw_controllers::fixtures::JointVelocity;
use saw_controllers::fixtures::{CartesianRows, Follow};
use saw_controllers::{Error, Fixture, Mode};

const Q_TARGET: [f64; 7] = [0.3, -0.2, -0.1, -1.6, 0.4, 1.2, 0.1];

#[test]
fn joint_position_rows_are_the_weighted_error() {
    let arm = ArmState::new(&Q_HOME);
    let (w, k, dt) = (3.0, 0.25, 0.002);
    let mut f = JointPosition::new("arm", &Q_TARGET)
        .unwrap()
        .with_weight(w)
        .unwrap()
        .with_gain(k)
        .unwrap()
        .with_max_speed(f64::INFINITY)
        .unwrap();
    f.initialize(&arm.state).unwrap();
    for (mode, s) in [(Mode::JointIncrement, 1.0), (Mode::JointVelocity, dt)] {
        let mut opt = ControlOptimizer::new(7);
        let t = fill_objective(&mut opt, &mut [&mut f], &ctx(&arm.state, mode, dt)).unwrap();
        // Objective rows only: no inequality rows, no slacks (upstream wrote slack markers into A's x part).
        assert_eq!(
            (t.c.nrows(), t.inequality_rows, t.equality_rows, t.slacks),
            (7, 0, 0, 0)
        );
        for i in 0..7 {
            for j in 0..7 {
                assert_eq!(t.c[(i, j)], if i == j { w * s } else { 0.0 });
            }
            // The row is the gradient of the task function g_i(q) = w (q_i - q_t,i): rhs = -k g_i.
            close(t.d[i], -k * w * (Q_HOME[i] - Q_TARGET[i]), 1e-15, "d");
        }
        // Alone, one cycle removes the fraction k of the error, in joint-increment terms.
        let x = t.solve();
        for j in 0..7 {
            close(x[j] * s, k * (Q_TARGET[j] - Q_HOME[j]), 1e-12, "dq");
        }
    }
}

#[test]
fn joint_position_subset_reaches_its_joints_only() {
    let mut arm = ArmState::new(&Q_HOME);
    let joints = [1, 5];
    let mut f = JointPosition::for_joints("arm", &joints, &[0.2, 1.0])
        .unwrap()
        .with_gain(0.5)
        .unwrap()
        .with_max_speed(f64::INFINITY)
        .unwrap();
    let mut damp = Damping::new(7, 1e-3).unwrap();
    f.initialize(&arm.state).unwrap();
    damp.initialize(&arm.state).unwrap();
    let mut opt = ControlOptimizer::new(7);
    for _ in 0..60 {
        let x = objective_cycle(
            &mut opt,
            &mut [&mut f, &mut damp],
            &ctx(&arm.state, Mode::JointIncrement, 0.01),
        )
        .unwrap();
        let q: Vec<f64> = arm.q().iter().zip(x.iter()).map(|(q, dq)| q + dq).collect();
        arm.set_q(&q);
    }
    let q = arm.q();
    // Damping biases each step, but at the fixed point dq = 0 the error is zero.
    close(q[1], 0.2, 1e-6, "joint 1");
    close(q[5], 1.0, 1e-6, "joint 5");
    for j in [0, 2, 3, 4, 6] {
        close(q[j], Q_HOME[j], 1e-10, "untouched joint");
    }
}

#[test]
fn joint_velocity_rows_and_modes() {
    let arm = ArmState::new(&Q_HOME);
    let v = [0.1, -0.2, 0.3, 0.0, 0.5, -0.6, 0.7];
    let dt = 0.005;
    let mut f = JointVelocity::new("arm", &v)
        .unwrap()
        .with_weight(2.0)
        .unwrap();
    f.initialize(&arm.state).unwrap();
    let mut opt = ControlOptimizer::new(7);
    let x_vel = objective_cycle(
        &mut opt,
        &mut [&mut f],
        &ctx(&arm.state, Mode::JointVelocity, dt),
    )
    .unwrap();
    let x_inc = objective_cycle(
        &mut opt,
        &mut [&mut f],
        &ctx(&arm.state, Mode::JointIncrement, dt),
    )
    .unwrap();
    for j in 0..7 {
        close(x_vel[j], v[j], 1e-12, "velocity mode: x = v_t");
        close(x_inc[j], v[j] * dt, 1e-14, "increment mode: x = v_t dt");
    }
    let t = fill_objective(
        &mut opt,
        &mut [&mut f],
        &ctx(&arm.state, Mode::JointVelocity, dt),
    )
    .unwrap();
    assert_eq!((t.inequality_rows, t.slacks), (0, 0));
    for i in 0..7 {
        assert_eq!(t.c[(i, i)], 2.0 * dt);
        close(t.d[i], 2.0 * v[i] * dt, 1e-15, "d");
    }
    // A subset.
    let mut g = JointVelocity::for_joints("arm", &[6, 0], &[1.0, -1.0]).unwrap();
    g.initialize(&arm.state).unwrap();
    let t = fill_objective(
        &mut opt,
        &mut [&mut g],
        &ctx(&arm.state, Mode::JointVelocity, dt),
    )
    .unwrap();
    assert_eq!(t.c.nrows(), 2);
    assert_eq!((t.c[(0, 6)], t.c[(1, 0)]), (dt, dt));
    close(t.d[0], dt, 1e-15, "d0");
    close(t.d[1], -dt, 1e-15, "d1");
}

#[test]
fn damping_regularises_and_trades_off() {
    let arm = ArmState::new(&Q_HOME);
    let goal = nalgebra::Isometry3::translation(0.35, 0.15, 0.55);
    let mut follow = Follow::to_pose("flange", goal, CartesianRows::Linear)
        .unwrap()
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap();
    follow.initialize(&arm.state).unwrap();
    let jac = arm
        .state
        .kinematics(arm.flange)
        .jacobian
        .fixed_rows::<3>(0)
        .into_owned();
    let (e_p, _) = follow.error(&arm.state).unwrap();
    let mut opt = ControlOptimizer::new(7);
    for (lambda, mode, dt) in [
        (0.1, Mode::JointIncrement, 0.01),
        (0.5, Mode::JointIncrement, 0.01),
        (0.1, Mode::JointVelocity, 0.01),
    ] {
        let mut damp = Damping::for_joint_state("arm", lambda).unwrap();
        damp.initialize(&arm.state).unwrap();
        let c = ctx(&arm.state, mode, dt);
        let t = fill_objective(&mut opt, &mut [&mut follow, &mut damp], &c).unwrap();
        assert_eq!(t.c.nrows(), 3 + 7);
        let x = t.solve();
        let dq = &x * c.increment_scale();
        // The damped least-squares step: dq = J^T (J J^T + lambda^2 I)^-1 e.
        let jjt = &jac * jac.transpose() + nalgebra::Matrix3::identity() * lambda * lambda;
        let expect = jac.transpose() * jjt.try_inverse().unwrap() * e_p;
        for j in 0..7 {
            close(dq[j], expect[j], 1e-10, "damped least squares");
        }
    }
    // Only some columns: rows C[i, col_i] = w s.
    let mut damp = Damping::for_columns(&[2, 4], 0.7).unwrap();
    damp.initialize(&arm.state).unwrap();
    let t = fill_objective(
        &mut opt,
        &mut [&mut damp],
        &ctx(&arm.state, Mode::JointVelocity, 0.01),
    )
    .unwrap();
    assert_eq!(t.c.nrows(), 2);
    assert_eq!(t.c[(0, 2)], 0.7 * 0.01);
    assert_eq!(t.c[(1, 4)], 0.7 * 0.01);
    assert_eq!(t.c.iter().filter(|v| **v != 0.0).count(), 2);
    assert!(t.d.iter().all(|v| *v == 0.0));
}

#[test]
fn joint_fixtures_validate_parameters_and_state() {
    let mut arm = ArmState::new(&Q_HOME);
    let invalid = |e: Error| matches!(e, Error::InvalidParameter { .. });
    assert!(invalid(
        JointPosition::new("arm", &[f64::NAN; 7]).unwrap_err()
    ));
    assert!(invalid(
        JointPosition::new("arm", &Q_TARGET)
            .unwrap()
            .with_gain(2.0)
            .unwrap_err()
    ));
    assert!(invalid(
        JointPosition::new("arm", &Q_TARGET)
            .unwrap()
            .with_weight(-1.0)
            .unwrap_err()
    ));
    assert!(invalid(
        JointPosition::for_joints("arm", &[1, 1], &[0.0, 0.0]).unwrap_err()
    ));
    assert!(matches!(
        JointPosition::for_joints("arm", &[1, 2], &[0.0]),
        Err(Error::SizeMismatch { .. })
    ));
    assert!(invalid(
        JointVelocity::new("arm", &[f64::INFINITY]).unwrap_err()
    ));
    assert!(invalid(Damping::new(7, 0.0).unwrap_err()));
    assert!(invalid(Damping::for_columns(&[0, 0], 1.0).unwrap_err()));

    // Names and lengths are checked at initialize.
    let mut f = JointPosition::new("legs", &Q_TARGET).unwrap();
    assert!(matches!(f.initialize(&arm.state), Err(Error::UnknownJointState(n)) if n == "legs"));
    let mut f = JointPosition::new("arm", &Q_TARGET[..6]).unwrap();
    assert!(matches!(
        f.initialize(&arm.state),
        Err(Error::SizeMismatch { .. })
    ));
    let mut f = JointVelocity::for_joints("arm", &[7], &[0.0]).unwrap();
    assert!(matches!(
        f.initialize(&arm.state),
        Err(Error::SizeMismatch { .. })
    ));
    let mut f = Damping::for_joint_state("none", 1.0).unwrap();
    assert!(matches!(
        f.initialize(&arm.state),
        Err(Error::UnknownJointState(_))
    ));

    // set_target keeps the length.
    let mut f = JointPosition::new("arm", &Q_TARGET).unwrap();
    assert!(f.set_target(&[0.0; 3]).is_err());
    assert!(f.set_target(&[f64::NAN; 7]).is_err());
    f.set_target(&Q_HOME).unwrap();
    assert_eq!(f.target(), &Q_HOME);

    // Before initialize; too few variables; a NaN joint position.
    let mut opt = ControlOptimizer::new(7);
    let c = ctx(&arm.state, Mode::JointIncrement, 0.01);
    assert!(matches!(
        fill_objective(&mut opt, &mut [&mut f], &c),
        Err(Error::NotInitialized)
    ));
    f.initialize(&arm.state).unwrap();
    let mut small = ControlOptimizer::new(5);
    assert!(matches!(
        fill_objective(&mut small, &mut [&mut f], &c),
        Err(Error::SizeMismatch { .. })
    ));
    let mut damp = Damping::new(7, 1.0).unwrap();
    assert!(matches!(
        fill_objective(&mut small, &mut [&mut damp], &c),
        Err(Error::SizeMismatch { .. })
    ));
    let bad_dt = ctx(&arm.state, Mode::JointVelocity, f64::NAN);
    assert!(matches!(
        fill_objective(&mut opt, &mut [&mut f], &bad_dt),
        Err(Error::NonFinite { .. })
    ));
    let mut q = Q_HOME;
    q[3] = f64::NAN;
    arm.state.joint_state_mut(arm.joints).set_positions(&q);
    let c = ctx(&arm.state, Mode::JointIncrement, 0.01);
    assert!(matches!(
        fill_objective(&mut opt, &mut [&mut f], &c),
        Err(Error::NonFinite { .. })
    ));
}
