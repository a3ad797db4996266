//! JointVelocityLimits judges "a joint already faster than its limit" on the last command
//! (`State::commanded_velocities`), the velocity JointAccelerationLimits bounds the change from, not on
//! the measured `JointState::velocities` (issue 16 §1.8): the two fixtures must see the same v_p, or the
//! over-speed recovery slack is missing exactly when the braking interval excludes the speed limit.

use saw_controllers::fixtures::JointAccelerationLimits;
use saw_controllers::fixtures::JointPosition;
use saw_controllers::fixtures::JointVelocityLimits;
use saw_controllers::{Controller, JointState, Mode, State};

const A_MAX: f64 = 10.0;
const V_MAX: f64 = 1.0;

/// One joint at 0 measured at `measured` rad/s, last commanded at `commanded` rad/s, pulled forward, with
/// an acceleration limit and a speed limit.
fn controller(measured: f64, commanded: f64, mode: Mode) -> Controller {
    let mut s = State::new();
    let js = s.add_joint_state(JointState::new("j", 1)).unwrap();
    s.joint_state_mut(js).set_velocities(&[measured]);
    let mut c = Controller::new(1, mode, s);
    c.state_mut().set_commanded_velocities(&[commanded]);
    let target = JointPosition::new("j", &[10.0])
        .unwrap()
        .with_gain(0.1)
        .unwrap();
    c.add("target", target).unwrap();
    let acc = JointAccelerationLimits::new("j", &[A_MAX], &[-100.0], &[100.0]).unwrap();
    c.add("acceleration", acc).unwrap();
    c.add("speed", JointVelocityLimits::new("j", &[V_MAX]).unwrap())
        .unwrap();
    c
}

/// Commanded 2 rad/s (past the limit), measured 0: the acceleration limit asks v >= 2 - a dt > 1, so the
/// speed row needs its recovery slack. Reading the measured 0, it had none: every cycle a contradiction.
/// Now OK, slowed at exactly the acceleration limit.
#[test]
fn over_speed_in_the_last_command_gets_the_recovery_slack() {
    for dt in [0.001f64, 0.02] {
        for mode in [Mode::JointIncrement, Mode::JointVelocity] {
            let mut c = controller(0.0, 2.0, mode);
            let cmd = c.step(dt);
            assert!(cmd.outcome().is_ok(), "dt {dt} {mode:?}: {}", cmd.outcome());
            let v = cmd.joint_increments().next().unwrap() / dt;
            let expected = (2.0 - A_MAX * dt).max(V_MAX);
            assert!(
                (v - expected).abs() < 1e-5,
                "dt {dt} {mode:?}: {v}, expected {expected}"
            );
            assert_eq!(
                c.placement("speed").unwrap().slacks.len(),
                1,
                "dt {dt} {mode:?}"
            );
        }
    }
}

/// Measured 2 rad/s (a spike, or a robot lagging its command), commanded 0.5: the last command is within
/// the limit, so the speed rows are the plain hard rows, no recovery slack, and the command stays within
/// the limit (reading the measured value gave a slack that let the speed exceed the limit at a cost).
#[test]
fn measured_over_speed_alone_keeps_the_rows_hard() {
    for dt in [0.001f64, 0.02] {
        for mode in [Mode::JointIncrement, Mode::JointVelocity] {
            let mut c = controller(2.0, 0.5, mode);
            let cmd = c.step(dt);
            assert!(cmd.outcome().is_ok(), "dt {dt} {mode:?}: {}", cmd.outcome());
            let v = cmd.joint_increments().next().unwrap() / dt;
            assert!(v <= V_MAX + 1e-9, "dt {dt} {mode:?}: {v}");
            assert_eq!(
                c.placement("speed").unwrap().slacks.len(),
                0,
                "dt {dt} {mode:?}"
            );
        }
    }
}
