//! CartesianVelocity and SensorCompliance: rows against finite differences, the tool moving with the
//! commanded twist / along the force, anisotropic guidance, modes and validation.
mod support;

use support::arm::{ArmState, Q_HOME, arm_kinematics};
use support::finite_differences::{close, gradient};
use support::tableau::{ctx, fill_objective, objective_cycle};

use nalgebra::{DVector, Isometry3, Vector3};
use nmr_control_optimizer::ControlOptimizer;
use saw_controllers::fixtures::CartesianRows;
use saw_controllers::fixtures::CartesianVelocity;
use saw_controllers::fixtures::Damping;
use saw_controllers::fixtures::SensorCompliance;
use saw_controllers::{Error, Fixture, Mode, SensorValue};

const CONFIGS: [[f64; 7]; 2] = [Q_HOME, [0.5, 0.2, -0.3, -1.5, 0.4, 1.2, -0.2]];

fn tool() -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.02, 0.1)
}

fn arm_with_sensor(q: &[f64], values: &[f64]) -> ArmState {
    let mut arm = ArmState::new(q);
    arm.state
        .add_offset_kinematics("tool", "flange", tool())
        .unwrap();
    let mut s = SensorValue::new("ft", values.len());
    s.set_values(values);
    arm.state.add_sensor(s).unwrap();
    arm
}

fn tool_position(arm: &ArmState) -> Vector3<f64> {
    arm.state
        .kinematics(arm.state.kinematics_id("tool").unwrap())
        .position()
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

#[test]
fn cartesian_velocity_rows_match_finite_differences() {
    let (v, om) = (Vector3::new(0.1, -0.05, 0.2), Vector3::new(0.3, 0.0, -0.4));
    let (w, dt) = (2.0, 0.01);
    for q in CONFIGS {
        let arm = arm_with_sensor(&q, &[0.0; 6]);
        let mut f = CartesianVelocity::new("tool", CartesianRows::Full)
            .with_weight(w)
            .unwrap();
        f.set_twist(v, om).unwrap();
        f.initialize(&arm.state).unwrap();
        for (mode, s) in [(Mode::JointIncrement, 1.0), (Mode::JointVelocity, dt)] {
            let mut opt = ControlOptimizer::new(7);
            let t = fill_objective(&mut opt, &mut [&mut f], &ctx(&arm.state, mode, dt)).unwrap();
            assert_eq!((t.c.nrows(), t.inequality_rows, t.slacks), (6, 0, 0));
            // Linear rows: gradients of the tool point's coordinates (offset kinematics).
            for k in 0..3 {
                let g = gradient(
                    |q| (arm_kinematics(q).0 * tool()).translation.vector[k],
                    &q,
                    1e-6,
                );
                for j in 0..7 {
                    close(t.c[(k, j)], w * s * g[j], 1e-7, "linear row");
                }
                close(t.d[k], w * v[k] * dt, 1e-15, "d linear");
                close(t.d[3 + k], w * om[k] * dt, 1e-15, "d angular");
            }
        }
    }
}

#[test]
fn cartesian_velocity_moves_the_tool_with_the_twist() {
    let v = Vector3::new(0.05, 0.02, -0.03);
    let dt = 0.01;
    for (mode, s) in [(Mode::JointIncrement, 1.0), (Mode::JointVelocity, dt)] {
        let mut arm = arm_with_sensor(&Q_HOME, &[0.0; 6]);
        let mut f = CartesianVelocity::new("tool", CartesianRows::Full);
        f.set_twist(v, Vector3::zeros()).unwrap();
        f.initialize(&arm.state).unwrap();
        let r0 = arm.state.kinematics(arm.flange).frame.rotation;
        let p0 = tool_position(&arm);
        let mut opt = ControlOptimizer::new(7);
        let n = 200;
        for _ in 0..n {
            let st = arm.state.clone();
            let x = objective_cycle(&mut opt, &mut [&mut f], &ctx(&st, mode, dt)).unwrap();
            step(&mut arm, &x, s);
        }
        // 2 s at v: the first-order integration drifts by O(|step|^2) per cycle only.
        let moved = tool_position(&arm) - p0;
        assert!((moved - v * (n as f64) * dt).norm() < 1e-4, "{moved}");
        assert!(
            arm.state
                .kinematics(arm.flange)
                .frame
                .rotation
                .angle_to(&r0)
                < 1e-3
        );
    }
}

#[test]
fn compliance_moves_the_tool_along_the_force() {
    let f = [2.0, -1.0, 3.0, 0.0, 0.0, 0.0];
    let force = Vector3::new(f[0], f[1], f[2]);
    let (k, dt) = (0.01, 0.01);
    let mut arm = arm_with_sensor(&Q_HOME, &f);
    let mut sc = SensorCompliance::new("tool", "ft", CartesianRows::Linear, &[k, k, k]).unwrap();
    let mut damp = Damping::new(7, 1e-4).unwrap();
    sc.initialize(&arm.state).unwrap();
    let mut opt = ControlOptimizer::new(7);
    // One cycle's rows: C = w s J_p, d = K f dt.
    let t = fill_objective(
        &mut opt,
        &mut [&mut sc],
        &ctx(&arm.state, Mode::JointIncrement, dt),
    )
    .unwrap();
    let jac = &arm
        .state
        .kinematics(arm.state.kinematics_id("tool").unwrap())
        .jacobian;
    for i in 0..3 {
        close(t.d[i], k * f[i] * dt, 1e-15, "d = K f dt");
        for j in 0..7 {
            assert_eq!(t.c[(i, j)], jac[(i, j)]);
        }
    }
    let p0 = tool_position(&arm);
    let n = 300;
    for _ in 0..n {
        let st = arm.state.clone();
        let x = objective_cycle(
            &mut opt,
            &mut [&mut sc, &mut damp],
            &ctx(&st, Mode::JointIncrement, dt),
        )
        .unwrap();
        step(&mut arm, &x, 1.0);
    }
    let moved = tool_position(&arm) - p0;
    let expect = force * k * dt * n as f64;
    assert!(moved.angle(&force) < 1e-3, "moves along the force: {moved}");
    close(
        moved.norm(),
        expect.norm(),
        1e-3 * expect.norm(),
        "admittance speed",
    );
}

#[test]
fn anisotropic_guidance_moves_along_the_direction_only() {
    let a = Vector3::new(1.0, 1.0, 0.0).normalize();
    // A force at 45 degrees to the guidance direction.
    let force = Vector3::new(1.0, 0.0, 0.0) * 4.0;
    let mut arm = arm_with_sensor(&Q_HOME, &[force.x, force.y, force.z]);
    let (k_along, k_across, dt) = (0.02, 0.0, 0.01);
    let mut sc = SensorCompliance::new("tool", "ft", CartesianRows::Linear, &[1.0; 3])
        .unwrap()
        .with_guidance(a * 5.0, k_along, k_across)
        .unwrap();
    let kp = sc.linear_gain();
    assert!((kp * a - a * k_along).norm() < 1e-15);
    assert!((kp * Vector3::z()).norm() < 1e-15);
    sc.initialize(&arm.state).unwrap();
    let mut damp = Damping::new(7, 1e-4).unwrap();
    let mut opt = ControlOptimizer::new(7);
    let p0 = tool_position(&arm);
    for _ in 0..200 {
        let st = arm.state.clone();
        let x = objective_cycle(
            &mut opt,
            &mut [&mut sc, &mut damp],
            &ctx(&st, Mode::JointVelocity, dt),
        )
        .unwrap();
        step(&mut arm, &x, dt);
    }
    let moved = tool_position(&arm) - p0;
    let along = moved.dot(&a);
    close(
        along,
        k_along * force.dot(&a) * dt * 200.0,
        1e-3 * along.abs(),
        "along",
    );
    // Isotropic gains would move as far across as along; here only the first-order integration drift
    // (second order in the step, accumulated over the cycles) remains.
    assert!(
        (moved - a * along).norm() < 2e-3 * along.abs(),
        "stiff across: {moved}"
    );
}

#[test]
fn six_row_compliance_uses_forces_and_torques() {
    let vals = [1.0, 2.0, 3.0, 0.4, -0.5, 0.6];
    let gains = [0.1, 0.2, 0.3, 1.0, 2.0, 3.0];
    let arm = arm_with_sensor(&CONFIGS[1], &vals);
    let dt = 0.004;
    let mut sc = SensorCompliance::new("flange", "ft", CartesianRows::Full, &gains)
        .unwrap()
        .with_weight(2.0)
        .unwrap()
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap();
    sc.initialize(&arm.state).unwrap();
    let mut opt = ControlOptimizer::new(7);
    let t = fill_objective(
        &mut opt,
        &mut [&mut sc],
        &ctx(&arm.state, Mode::JointVelocity, dt),
    )
    .unwrap();
    let jac = &arm.state.kinematics(arm.flange).jacobian;
    for i in 0..6 {
        close(t.d[i], 2.0 * gains[i] * vals[i] * dt, 1e-15, "d");
        for j in 0..7 {
            close(t.c[(i, j)], 2.0 * dt * jac[(i, j)], 1e-15, "C");
        }
    }
    // In velocity mode x realises the admittance twist: J x = K f.
    let x = t.solve();
    let twist = jac * &x;
    for i in 0..6 {
        close(twist[i], gains[i] * vals[i], 1e-9, "J x = K f");
    }
    // Angular rows from a 6-value sensor read the torques.
    let mut ang = SensorCompliance::new("flange", "ft", CartesianRows::Angular, &[1.0; 3])
        .unwrap()
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap();
    ang.initialize(&arm.state).unwrap();
    let t = fill_objective(
        &mut opt,
        &mut [&mut ang],
        &ctx(&arm.state, Mode::JointVelocity, dt),
    )
    .unwrap();
    for i in 0..3 {
        close(t.d[i], vals[3 + i] * dt, 1e-15, "torque");
        assert_eq!(t.c[(i, 0)], dt * jac[(3 + i, 0)]);
    }
}

#[test]
fn compliance_and_velocity_validate_parameters_and_state() {
    let invalid = |e: Error| matches!(e, Error::InvalidParameter { .. });
    let new = |g: &[f64]| SensorCompliance::new("tool", "ft", CartesianRows::Linear, g);
    assert!(matches!(new(&[1.0; 6]), Err(Error::SizeMismatch { .. })));
    assert!(invalid(new(&[1.0, -1.0, 1.0]).unwrap_err()));
    assert!(invalid(new(&[1.0, f64::NAN, 1.0]).unwrap_err()));
    assert!(invalid(
        new(&[1.0; 3])
            .unwrap()
            .with_guidance(Vector3::zeros(), 1.0, 0.0)
            .unwrap_err()
    ));
    assert!(invalid(
        new(&[1.0; 3])
            .unwrap()
            .with_guidance(Vector3::x(), -1.0, 0.0)
            .unwrap_err()
    ));
    let ang = SensorCompliance::new("tool", "ft", CartesianRows::Angular, &[1.0; 3]).unwrap();
    assert!(invalid(
        ang.with_guidance(Vector3::x(), 1.0, 0.0).unwrap_err()
    ));
    let mut cv = CartesianVelocity::new("tool", CartesianRows::Full);
    assert!(invalid(
        cv.set_twist(Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros())
            .unwrap_err()
    ));
    assert!(invalid(
        CartesianVelocity::new("tool", CartesianRows::Full)
            .with_weight(0.0)
            .unwrap_err()
    ));

    // Names and the sensor's length are checked at initialize.
    let arm = arm_with_sensor(&Q_HOME, &[0.0; 4]);
    let mut sc = new(&[1.0; 3]).unwrap();
    assert!(matches!(
        sc.initialize(&arm.state),
        Err(Error::SizeMismatch { found: 4, .. })
    ));
    let mut sc = SensorCompliance::new("tool", "other", CartesianRows::Linear, &[1.0; 3]).unwrap();
    assert!(matches!(sc.initialize(&arm.state), Err(Error::UnknownSensor(n)) if n == "other"));
    let mut sc = SensorCompliance::new("nope", "ft", CartesianRows::Linear, &[1.0; 3]).unwrap();
    assert!(matches!(
        sc.initialize(&arm.state),
        Err(Error::UnknownKinematics(_))
    ));
    let arm3 = arm_with_sensor(&Q_HOME, &[0.0; 3]);
    let mut full = SensorCompliance::new("tool", "ft", CartesianRows::Full, &[1.0; 6]).unwrap();
    assert!(matches!(
        full.initialize(&arm3.state),
        Err(Error::SizeMismatch { expected: 6, .. })
    ));

    // A NaN reading is an error, not a NaN row.
    let mut arm = arm_with_sensor(&Q_HOME, &[0.0; 3]);
    let mut sc = new(&[1.0; 3]).unwrap();
    sc.initialize(&arm.state).unwrap();
    let id = arm.state.sensor_id("ft").unwrap();
    arm.state.sensor_mut(id).set_values(&[0.0, f64::NAN, 0.0]);
    let mut opt = ControlOptimizer::new(7);
    let c = ctx(&arm.state, Mode::JointIncrement, 0.01);
    assert!(matches!(
        fill_objective(&mut opt, &mut [&mut sc], &c),
        Err(Error::NonFinite { .. })
    ));
    let mut cv = CartesianVelocity::new("tool", CartesianRows::Linear);
    assert!(matches!(
        fill_objective(&mut opt, &mut [&mut cv], &c),
        Err(Error::NotInitialized)
    ));
}

#[test]
fn the_deadband_ignores_small_readings() {
    let mut arm = arm_with_sensor(&Q_HOME, &[0.3, 0.4, 0.0, 0.0, 0.0, 0.1]);
    let mut sc = SensorCompliance::new("tool", "ft", CartesianRows::Full, &[1.0; 6])
        .unwrap()
        .with_deadband(1.0, 0.5)
        .unwrap()
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap();
    sc.initialize(&arm.state).unwrap();
    let dt = 0.01;
    let mut opt = ControlOptimizer::new(7);
    let t = fill_objective(
        &mut opt,
        &mut [&mut sc],
        &ctx(&arm.state, Mode::JointIncrement, dt),
    )
    .unwrap();
    assert!(t.d.iter().all(|v| *v == 0.0), "inside the band: no motion");
    // |f| = 5 N: the band takes 1 N off along f; |tau| = 0.2 < 0.5 stays ignored.
    let id = arm.state.sensor_id("ft").unwrap();
    arm.state
        .sensor_mut(id)
        .set_values(&[3.0, 4.0, 0.0, 0.0, 0.2, 0.0]);
    let t = fill_objective(
        &mut opt,
        &mut [&mut sc],
        &ctx(&arm.state, Mode::JointIncrement, dt),
    )
    .unwrap();
    close(t.d[0], 3.0 * 0.8 * dt, 1e-15, "fx");
    close(t.d[1], 4.0 * 0.8 * dt, 1e-15, "fy");
    assert!(t.d.iter().skip(2).all(|v| *v == 0.0));
    let invalid =
        |r: Result<SensorCompliance, Error>| matches!(r, Err(Error::InvalidParameter { .. }));
    let sc = || SensorCompliance::new("tool", "ft", CartesianRows::Linear, &[1.0; 3]).unwrap();
    assert!(invalid(sc().with_deadband(-1.0, 0.0)));
    assert!(invalid(sc().with_deadband(0.0, f64::NAN)));
}
