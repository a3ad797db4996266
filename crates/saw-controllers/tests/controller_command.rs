//! The last command the controller issued, kept apart from the measured joint velocities: the acceleration
//! limits hold between consecutive commands whatever the robot reports as measured, and a failed cycle's
//! command (no motion) is the next cycle's previous command.
mod support;

use support::arm::{ArmState, Q_HOME};

use nalgebra::{DMatrix, DVector};
use saw_controllers::fixtures::JointAccelerationLimits;
use saw_controllers::{ConstantFixture, Controller, Mode, VfData, VfDataPiece};

const A_MAX: f64 = 2.0;

/// Track a joint velocity far beyond what one cycle of acceleration allows.
fn fast_target() -> ConstantFixture {
    let target = [1.0, -1.0, 0.5, 1.0, -0.5, 1.0, 0.8];
    let p = VfDataPiece::new()
        .with_objective(DMatrix::identity(7, 7), DVector::from_column_slice(&target))
        .unwrap();
    ConstantFixture::new(VfData::new("fast").with_piece(p))
}

fn controller(mode: Mode) -> Controller {
    let arm = ArmState::new(&Q_HOME);
    let mut c = Controller::new(7, mode, arm.state);
    c.add("fast", fast_target()).unwrap();
    c.add(
        "acceleration",
        JointAccelerationLimits::new("arm", &[A_MAX; 7], &[-2.8; 7], &[2.8; 7]).unwrap(),
    )
    .unwrap();
    c
}

/// The measured velocities hold something else than the command (a stale or noisy velocity estimate): the
/// commands still change by at most a_max dt per cycle, starting from rest.
#[test]
fn acceleration_limits_hold_between_commands_whatever_the_measured_velocity() {
    for (mode, dt) in [(Mode::JointVelocity, 0.001), (Mode::JointIncrement, 0.02)] {
        let mut c = controller(mode);
        let js = c.state().joint_state_id("arm").unwrap();
        let mut previous = [0.0; 7];
        for k in 0..200 {
            // A velocity estimate that has nothing to do with the command: 0.8 rad/s, sign flipping.
            let measured = if k % 2 == 0 { 0.8 } else { -0.8 };
            c.state_mut()
                .joint_state_mut(js)
                .set_velocities(&[measured; 7]);
            let cmd = c.step(dt);
            assert!(cmd.outcome().is_ok(), "cycle {k}: {}", cmd.outcome());
            let v: Vec<f64> = cmd.joint_velocities().collect();
            for j in 0..7 {
                assert!(
                    (v[j] - previous[j]).abs() <= A_MAX * dt * (1.0 + 1e-9) + 1e-12,
                    "{mode:?} cycle {k} joint {j}: {} after {}",
                    v[j],
                    previous[j]
                );
            }
            previous.copy_from_slice(&v);
        }
        // After 200 cycles the command has accelerated (it is not stuck at rest either).
        assert!(previous[0] > 0.1, "{previous:?}");
    }
}

/// A failed cycle commands no motion: the next command starts again from rest, within a_max dt of zero.
#[test]
fn after_a_failed_cycle_the_command_restarts_from_rest() {
    let mut c = controller(Mode::JointVelocity);
    let dt = 0.001;
    for _ in 0..100 {
        assert!(c.step(dt).outcome().is_ok());
    }
    assert!(c.command().x()[0] > 0.15);
    // One cycle with a NaN in the joint state: a safe stop.
    let js = c.state().joint_state_id("arm").unwrap();
    c.state_mut().joint_state_mut(js).positions[2] = f64::NAN;
    assert!(c.step(dt).is_safe_stop());
    c.state_mut().joint_state_mut(js).positions[2] = Q_HOME[2];
    // The robot's velocity estimate still says it moves at the old command.
    c.state_mut().joint_state_mut(js).set_velocities(&[0.2; 7]);
    let cmd = c.step(dt);
    assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
    for v in cmd.joint_velocities() {
        assert!(v.abs() <= A_MAX * dt * (1.0 + 1e-9), "{v}");
    }
}

/// The controller writes the last command into the state, apart from the measured velocities: the command's
/// joint velocities after an OK cycle, zero after a failed one; the measured velocities are left alone.
#[test]
fn the_last_command_is_kept_in_the_state_apart_from_the_measured_velocities() {
    for (mode, dt) in [(Mode::JointVelocity, 0.01), (Mode::JointIncrement, 0.02)] {
        let mut c = controller(mode);
        assert_eq!(c.state().commanded_velocities(), &[0.0; 7]);
        let js = c.state().joint_state_id("arm").unwrap();
        c.state_mut().joint_state_mut(js).set_velocities(&[0.3; 7]);
        let cmd = c.step(dt);
        assert!(cmd.outcome().is_ok());
        let v: Vec<f64> = cmd.joint_velocities().collect();
        assert!(v[0] > 0.0);
        assert_eq!(c.state().commanded_velocities(), v.as_slice());
        assert_eq!(c.state().joint_state(js).velocities.as_slice(), &[0.3; 7]);
        assert!(c.step(f64::NAN).is_safe_stop());
        assert_eq!(c.state().commanded_velocities(), &[0.0; 7]);
    }
}
