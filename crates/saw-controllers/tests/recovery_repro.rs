//! Reproductions of the reliability issue's recovery defects (16 §1.2, 1.3, 1.5; `fixture_repro.rs` R2,
//! R3), through the Controller. Each failed on the code before the recovery rule: a contradiction every
//! cycle (x = 0 forever), a push-out of metres per second, or a moving plane crossed by v dt per cycle.
mod support;

use support::point_robot::{move_point, point_state};

use nalgebra::{Isometry3, Vector3};
use saw_controllers::fixtures::Damping;
use saw_controllers::fixtures::JointAccelerationLimits;
use saw_controllers::fixtures::JointLimits;
use saw_controllers::fixtures::JointPosition;
use saw_controllers::fixtures::JointVelocityLimits;
use saw_controllers::fixtures::Plane;
use saw_controllers::fixtures::Sphere;
use saw_controllers::{Controller, JointState, Kinematics, Mode, State};

/// The point robot (q = position, J_p = I) and a fixed frame "table".
fn point_robot(p: Vector3<f64>) -> State {
    let mut s = point_state(p);
    s.add_kinematics(Kinematics::new("table", "xyz", 3))
        .unwrap();
    s
}

/// Moves the point robot by the command; returns (ok, dq).
fn step_point(c: &mut Controller, p: &mut Vector3<f64>, dt: f64) -> (bool, Vector3<f64>) {
    let cmd = c.step(dt);
    let ok = cmd.outcome().is_ok();
    let dq: Vec<f64> = cmd.joint_increments().collect();
    let dq = Vector3::new(dq[0], dq[1], dq[2]);
    *p += dq;
    move_point(c, *p);
    (ok, dq)
}

/// One joint with its position, velocity (= last increment / dt) and a controller.
fn one_joint(q: f64, v: f64) -> State {
    let mut s = State::new();
    let js = s.add_joint_state(JointState::new("j", 1)).unwrap();
    s.joint_state_mut(js).set_positions(&[q]);
    s.joint_state_mut(js).set_velocities(&[v]);
    s
}

fn step_joint(c: &mut Controller, q: &mut f64, dt: f64) -> (bool, f64) {
    let cmd = c.step(dt);
    let ok = cmd.outcome().is_ok();
    let dq = cmd.joint_increments().next().unwrap();
    *q += dq;
    let js = c.state().joint_state_id("j").unwrap();
    c.state_mut().joint_state_mut(js).set_positions(&[*q]);
    c.state_mut().joint_state_mut(js).set_velocities(&[dq / dt]);
    (ok, dq)
}

/// R2: limits [-1, 1], margin 0.05, speed limit 1 rad/s, q = 0.97 (20 mrad inside the band). Was: a
/// contradiction every cycle. Now: OK every cycle, out of the band at the recovery rate 0.1 rad/s
/// (ceil(0.02 / (0.1 dt)) cycles), never faster than the limit.
#[test]
fn r2_joint_in_its_margin_band_with_a_speed_limit_recovers() {
    for dt in [0.001f64, 0.02] {
        for mode in [Mode::JointIncrement, Mode::JointVelocity] {
            let mut q = 0.97;
            let mut c = Controller::new(1, mode, one_joint(q, 0.0));
            c.add("damping", Damping::new(1, 0.01).unwrap()).unwrap();
            let limits = JointLimits::new("j", &[-1.0], &[1.0]).unwrap();
            c.add("limits", limits.with_margin(0.05).unwrap()).unwrap();
            c.add("speed", JointVelocityLimits::new("j", &[1.0]).unwrap())
                .unwrap();
            let bound = (0.02 / (0.1 * dt)).ceil() as usize;
            let mut out = None;
            for k in 0..bound + 10 {
                let before = q;
                let (ok, dq) = step_joint(&mut c, &mut q, dt);
                assert!(ok, "dt {dt} {mode:?} cycle {k}: {}", c.command().outcome());
                assert!(q <= before + 1e-12, "dt {dt} cycle {k}: deeper");
                assert!(
                    -dq <= 0.1 * dt + 1e-12,
                    "dt {dt} cycle {k}: {} rad/s",
                    dq / dt
                );
                if out.is_none() && q <= 0.95 + 1e-9 {
                    out = Some(k + 1);
                }
            }
            let n = out.expect("recovered");
            assert!(
                n <= bound + 1,
                "dt {dt} {mode:?}: {n} cycles, bound {bound}"
            );
        }
    }
}

/// R3: a point 2 mm under a plane z >= 0 (gain 1) with axis speeds <= 1 m/s. Was: a contradiction every
/// cycle. Now: OK, out at 0.02 m/s.
#[test]
fn r3_point_under_a_plane_with_speed_limits_recovers() {
    for dt in [0.001f64, 0.02] {
        let mut p = Vector3::new(0.0, 0.0, -0.002);
        let mut c = Controller::new(3, Mode::JointIncrement, point_robot(p));
        c.add("damping", Damping::new(3, 0.01).unwrap()).unwrap();
        c.add(
            "floor",
            Plane::new("p", Vector3::z(), Vector3::zeros()).unwrap(),
        )
        .unwrap();
        c.add("speed", JointVelocityLimits::new("xyz", &[1.0; 3]).unwrap())
            .unwrap();
        let bound = (0.002 / (0.02 * dt)).ceil() as usize;
        for k in 0..bound + 5 {
            let (ok, dq) = step_point(&mut c, &mut p, dt);
            assert!(ok, "dt {dt} cycle {k}: {}", c.command().outcome());
            assert!(
                dq.z >= -1e-12 && dq.z <= 0.02 * dt * (1.0 + 1e-9),
                "dt {dt} cycle {k}: {dq:?}"
            );
        }
        assert!(p.z >= -1e-9, "dt {dt}: still under the plane at {}", p.z);
    }
}

/// 16 §1.3: without any speed limit the push-out is still bounded by the recovery rate (was 2 m/s for a
/// plane 2 mm away, 50 m/s for a sphere started at its centre).
#[test]
fn push_out_speed_is_bounded_without_speed_limits() {
    let dt = 0.001;
    let mut p = Vector3::new(0.0, 0.0, -0.002);
    let mut c = Controller::new(3, Mode::JointIncrement, point_robot(p));
    c.add("damping", Damping::new(3, 0.01).unwrap()).unwrap();
    c.add(
        "floor",
        Plane::new("p", Vector3::z(), Vector3::zeros()).unwrap(),
    )
    .unwrap();
    let (ok, dq) = step_point(&mut c, &mut p, dt);
    assert!(ok);
    assert!((dq.z / dt - 0.02).abs() < 1e-9, "{} m/s", dq.z / dt);

    let mut p = Vector3::zeros();
    let mut c = Controller::new(3, Mode::JointIncrement, point_robot(p));
    c.add("damping", Damping::new(3, 0.01).unwrap()).unwrap();
    c.add(
        "ball",
        Sphere::outside("p", Vector3::zeros(), 0.05).unwrap(),
    )
    .unwrap();
    for _ in 0..10 {
        let (ok, dq) = step_point(&mut c, &mut p, dt);
        assert!(ok);
        assert!(
            dq.norm() / dt <= 0.02 * (1.0 + 1e-9),
            "{} m/s",
            dq.norm() / dt
        );
    }
    assert!((p.norm() - 10.0 * 0.02 * dt).abs() < 1e-9);
}

/// 16 §1.2: JointLimits with JointAccelerationLimits past the limit at rest. Was: a contradiction every
/// cycle (the limit asked for the whole way back, the acceleration limit allows a dt^2). Now: OK every
/// cycle, never deeper, back within the limit; the acceleration limit holds every cycle.
#[test]
fn joint_past_its_limit_at_rest_with_an_acceleration_limit_recovers() {
    for dt in [0.001f64, 0.02] {
        for mode in [Mode::JointIncrement, Mode::JointVelocity] {
            let a_max = 2.0;
            let mut q = 1.01;
            let mut c = Controller::new(1, mode, one_joint(q, 0.0));
            c.add("damping", Damping::new(1, 0.01).unwrap()).unwrap();
            c.add("target", JointPosition::new("j", &[1.2]).unwrap())
                .unwrap();
            c.add("limits", JointLimits::new("j", &[-1.0], &[1.0]).unwrap())
                .unwrap();
            let acc = JointAccelerationLimits::new("j", &[a_max], &[-1.0], &[1.0]).unwrap();
            c.add("acceleration", acc).unwrap();
            c.add("speed", JointVelocityLimits::new("j", &[1.0]).unwrap())
                .unwrap();
            let mut v_prev = 0.0;
            let mut out = None;
            // 10 mrad at 0.1 rad/s after reaching that speed at 2 rad/s^2: about 0.125 s.
            let cycles = (0.2 / dt) as usize;
            for k in 0..cycles {
                let before = q;
                let (ok, dq) = step_joint(&mut c, &mut q, dt);
                assert!(ok, "dt {dt} {mode:?} cycle {k}: {}", c.command().outcome());
                assert!(
                    q <= before.max(1.0) + 1e-12,
                    "dt {dt} cycle {k}: deeper ({q})"
                );
                let v = dq / dt;
                assert!(
                    (v - v_prev).abs() <= a_max * dt * (1.0 + 1e-9) + 1e-12,
                    "dt {dt} cycle {k}: acceleration"
                );
                v_prev = v;
                if out.is_none() && q <= 1.0 + 1e-12 {
                    out = Some(k);
                }
            }
            assert!(
                out.is_some(),
                "dt {dt} {mode:?}: still past the limit at {q}"
            );
            assert!(q <= 1.0 + 1e-12);
        }
    }
}

/// A joint already faster (2 rad/s) than its velocity limit (1 rad/s) with an acceleration limit of
/// 10 rad/s^2: was a contradiction (the acceleration limit forbids reaching 1 rad/s in one cycle). Now: OK
/// every cycle, slowed at exactly the acceleration limit until within the speed limit, never faster than
/// before.
#[test]
fn joint_faster_than_its_velocity_limit_slows_at_the_acceleration_limit() {
    for dt in [0.001f64, 0.02] {
        for mode in [Mode::JointIncrement, Mode::JointVelocity] {
            let a_max = 10.0;
            let mut q = 0.0;
            let mut c = Controller::new(1, mode, one_joint(q, 2.0));
            // The last command was 2 rad/s (what both the acceleration and the speed limits read).
            c.state_mut().set_commanded_velocities(&[2.0]);
            // A target far ahead pulls the joint on (gain 0.1 of a 10 rad error: 1 rad per cycle asked).
            let target = JointPosition::new("j", &[10.0])
                .unwrap()
                .with_gain(0.1)
                .unwrap()
                .with_max_speed(f64::INFINITY)
                .unwrap();
            c.add("target", target).unwrap();
            let acc = JointAccelerationLimits::new("j", &[a_max], &[-100.0], &[100.0]).unwrap();
            c.add("acceleration", acc).unwrap();
            c.add("speed", JointVelocityLimits::new("j", &[1.0]).unwrap())
                .unwrap();
            let mut v_prev = 2.0;
            let cycles = (1.0 / (a_max * dt)).ceil() as usize;
            for k in 0..cycles + 5 {
                let (ok, dq) = step_joint(&mut c, &mut q, dt);
                assert!(ok, "dt {dt} {mode:?} cycle {k}: {}", c.command().outcome());
                let v = dq / dt;
                let expected = (v_prev - a_max * dt).max(1.0);
                // (To the recovery slack's yield under the target's pull: a few ppm of the limit.)
                assert!(
                    (v - expected).abs() < 1e-5,
                    "dt {dt} {mode:?} cycle {k}: {v} rad/s, expected {expected}"
                );
                v_prev = v;
            }
            assert!((v_prev - 1.0).abs() < 1e-9);
        }
    }
}

/// 16 §1.5: a table plane attached to a frame rising at 50 mm/s, the point pulled down onto it. Was:
/// crossed by v dt every cycle (1 mm at 20 ms). Now: the point is never under the plane by more than
/// rounding.
#[test]
fn rising_attached_plane_is_not_crossed() {
    for dt in [0.001f64, 0.02] {
        for mode in [Mode::JointIncrement, Mode::JointVelocity] {
            // Starts 50 mm above the plane, is pulled down onto it (the plane's motion is predicted from
            // its second cycle on), then rides it.
            let mut p = Vector3::new(0.0, 0.0, 0.05);
            let mut c = Controller::new(3, mode, point_robot(p));
            c.add("damping", Damping::new(3, 0.01).unwrap()).unwrap();
            let plane = Plane::attached("p", "table", Vector3::z(), Vector3::zeros()).unwrap();
            c.add("table", plane).unwrap();
            c.add(
                "pull",
                JointPosition::new("xyz", &[0.0, 0.0, -1.0])
                    .unwrap()
                    .with_gain(0.01)
                    .unwrap(),
            )
            .unwrap();
            let v = 0.05;
            let mut worst: f64 = 0.0;
            for k in 0..(1.0 / dt) as usize {
                let (ok, _) = step_point(&mut c, &mut p, dt);
                assert!(ok, "dt {dt} cycle {k}: {}", c.command().outcome());
                // The table moves for the next cycle.
                let h = v * dt * (k + 1) as f64;
                let t = c.state().kinematics_id("table").unwrap();
                c.state_mut().kinematics_mut(t).frame = Isometry3::translation(0.0, 0.0, h);
                worst = worst.min(p.z - h);
            }
            assert!(
                worst >= -1e-9,
                "dt {dt} {mode:?}: {} mm under the moving plane",
                -worst * 1e3
            );
            let h = v * dt * ((1.0 / dt) as usize) as f64;
            assert!(
                p.z - h < 1e-4,
                "dt {dt} {mode:?}: does not ride the plane ({})",
                p.z - h
            );
        }
    }
}

/// A frame that jumps is not extrapolated into a jump of the robot: the attached plane's predicted advance
/// is clamped to 0.25 m/s (the default max frame speed) and the push-out to the recovery rate.
#[test]
fn a_jumping_plane_frame_does_not_make_the_robot_jump() {
    let dt = 0.001;
    let mut p = Vector3::new(0.0, 0.0, 0.01);
    let mut c = Controller::new(3, Mode::JointIncrement, point_robot(p));
    c.add("damping", Damping::new(3, 0.01).unwrap()).unwrap();
    let plane = Plane::attached("p", "table", Vector3::z(), Vector3::zeros()).unwrap();
    c.add("table", plane).unwrap();
    let t = c.state().kinematics_id("table").unwrap();
    for (k, h) in [0.0, 0.0, 0.5, 0.5, 0.5].into_iter().enumerate() {
        c.state_mut().kinematics_mut(t).frame = Isometry3::translation(0.0, 0.0, h);
        let (ok, dq) = step_point(&mut c, &mut p, dt);
        assert!(ok, "cycle {k}: {}", c.command().outcome());
        assert!(
            dq.norm() <= (0.25 + 0.02) * dt * (1.0 + 1e-9),
            "cycle {k}: a step of {} m/s",
            dq.norm() / dt
        );
    }
}
