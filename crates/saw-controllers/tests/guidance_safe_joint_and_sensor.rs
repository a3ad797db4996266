//! Safe defaults of JointPosition and SensorCompliance (issue 16 §1.4): both were uncapped, so a far
//! joint target (1 rad away) or a force spike (a 200 N knock on a 0.5 (m/s)/N admittance) was commanded
//! in one cycle. Now each joint's step toward its target is capped at 0.5 rad/s times dt and the sensor's
//! Cartesian step at 0.1 m/s (0.5 rad/s for rotation) times dt by default, through the controller, in
//! both modes; the caps can be raised or removed, and bad caps are refused.

use saw_controllers::fixtures::{
    CartesianRows, DEFAULT_MAX_ANGULAR_SPEED, DEFAULT_MAX_JOINT_SPEED, DEFAULT_MAX_LINEAR_SPEED,
    JointPosition, SensorCompliance,
};
use saw_controllers::{
    Controller, Error, Fixture, JointState, Kinematics, Mode, SensorValue, State,
};

/// A free body: joints 0-2 translate the frame "tool", joints 3-5 rotate it (J = I); a force/torque
/// sensor "ft" reading (200, 0, 0) N and (0, 0, 50) N m.
fn body() -> State {
    let mut s = State::new();
    s.add_joint_state(JointState::new("q", 6)).unwrap();
    let mut k = Kinematics::new("tool", "q", 6);
    for i in 0..6 {
        k.jacobian[(i, i)] = 1.0;
    }
    s.add_kinematics(k).unwrap();
    let mut ft = SensorValue::new("ft", 6);
    ft.values[0] = 200.0;
    ft.values[5] = 50.0;
    s.add_sensor(ft).unwrap();
    s
}

/// The joint increments of the first cycle of `fixture` alone on the free body.
fn first_step(fixture: impl Fixture + 'static, dt: f64, mode: Mode) -> Vec<f64> {
    let mut c = Controller::new(6, mode, body());
    c.add("guide", fixture).unwrap();
    let cmd = c.step(dt);
    assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
    cmd.joint_increments().collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs().max(1e-3)
}

/// Target: joint 0 one radian ahead, joint 1 half a radian behind, joint 2 a millirad ahead (below the cap).
const TARGET: [f64; 6] = [1.0, -0.5, 0.001, 0.0, 0.0, 0.0];

#[test]
fn joint_position_default_step_is_capped_per_joint() {
    for dt in [0.001, 0.02] {
        for mode in [Mode::JointIncrement, Mode::JointVelocity] {
            let dq = first_step(JointPosition::new("q", &TARGET).unwrap(), dt, mode);
            let cap = DEFAULT_MAX_JOINT_SPEED * dt;
            assert!(close(dq[0], cap), "dt {dt} {mode:?}: {dq:?}");
            assert!(close(dq[1], -cap), "dt {dt} {mode:?}: {dq:?}");
            // A joint within its cap still reaches its target (gain 1), when the cap allows it.
            let expected = TARGET[2].min(cap);
            assert!(close(dq[2], expected), "dt {dt} {mode:?}: {dq:?}");
            assert!(dq.iter().all(|d| d.abs() <= cap * (1.0 + 1e-12)));
        }
    }
}

#[test]
fn joint_position_cap_can_be_raised_or_removed() {
    let dt = 0.02;
    let raised = JointPosition::new("q", &TARGET)
        .unwrap()
        .with_max_speed(2.0)
        .unwrap();
    let dq = first_step(raised, dt, Mode::JointIncrement);
    assert!(close(dq[0], 2.0 * dt) && close(dq[1], -2.0 * dt), "{dq:?}");
    let free = JointPosition::new("q", &TARGET)
        .unwrap()
        .with_max_speed(f64::INFINITY)
        .unwrap();
    let dq = first_step(free, dt, Mode::JointIncrement);
    assert!(close(dq[0], 1.0) && close(dq[1], -0.5), "{dq:?}");
    for bad in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            JointPosition::new("q", &TARGET)
                .unwrap()
                .with_max_speed(bad),
            Err(Error::InvalidParameter {
                fixture: "JointPosition",
                parameter: "max_speed",
                ..
            })
        ));
    }
}

#[test]
fn sensor_compliance_default_speed_is_capped() {
    for dt in [0.001, 0.02] {
        for mode in [Mode::JointIncrement, Mode::JointVelocity] {
            let f = SensorCompliance::new("tool", "ft", CartesianRows::Full, &[0.5; 6]).unwrap();
            let dq = first_step(f, dt, mode);
            // Uncapped: 0.5 * 200 * dt = 100 dt m and 25 dt rad in one cycle.
            assert!(
                close(dq[0], DEFAULT_MAX_LINEAR_SPEED * dt),
                "dt {dt}: {dq:?}"
            );
            assert!(
                close(dq[5], DEFAULT_MAX_ANGULAR_SPEED * dt),
                "dt {dt}: {dq:?}"
            );
            assert!(dq[1].abs() < 1e-12 && dq[2].abs() < 1e-12, "{dq:?}");
        }
    }
}

#[test]
fn sensor_compliance_cap_can_be_raised_or_removed() {
    let dt = 0.01;
    let free = SensorCompliance::new("tool", "ft", CartesianRows::Linear, &[0.5; 3])
        .unwrap()
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap();
    let dq = first_step(free, dt, Mode::JointIncrement);
    assert!(close(dq[0], 0.5 * 200.0 * dt), "{dq:?}");
    // A small force stays below the cap: the admittance is unchanged.
    let mut s = body();
    let id = s.sensor_id("ft").unwrap();
    s.sensor_mut(id).values[0] = 0.1;
    let mut c = Controller::new(6, Mode::JointIncrement, s);
    c.add(
        "guide",
        SensorCompliance::new("tool", "ft", CartesianRows::Linear, &[0.5; 3]).unwrap(),
    )
    .unwrap();
    let cmd = c.step(dt);
    let dq: Vec<f64> = cmd.joint_increments().collect();
    assert!(close(dq[0], 0.5 * 0.1 * dt), "{dq:?}");
    assert!(matches!(
        SensorCompliance::new("tool", "ft", CartesianRows::Linear, &[0.5; 3])
            .unwrap()
            .with_max_speed(0.0, 1.0),
        Err(Error::InvalidParameter {
            fixture: "SensorCompliance",
            parameter: "max_linear_speed",
            ..
        })
    ));
}
