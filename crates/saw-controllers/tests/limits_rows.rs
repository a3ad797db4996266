//! Rows of the limit fixtures (Cartesian, joint position, velocity and acceleration limits) against finite
//! differences of their constraint functions on the test arm, their slack layout, and the viability of the
//! acceleration limit's bounds.
mod support;

use support::arm::{Q_HOME, arm_kinematics};
use support::damper_rows::{CART, FILL_DT, JOINT, arm, assert_row, configs, tip};
use support::finite_differences::gradient;
use support::tableau::initialized_rows;

use nalgebra::Vector3;
use saw_controllers::Mode;
use saw_controllers::fixtures::CartesianLimits;
use saw_controllers::fixtures::JointAccelerationLimits;
use saw_controllers::fixtures::JointLimits;
use saw_controllers::fixtures::JointVelocityLimits;

#[test]
fn cartesian_limit_rows_are_jacobian_rows_and_box_distances() {
    for q in configs() {
        let a = arm(&q);
        let p = tip(&q);
        let lo = Vector3::new(p.x - 0.1, f64::NEG_INFINITY, p.z - 0.2);
        let hi = Vector3::new(p.x + 0.3, p.y + 0.05, f64::INFINITY);
        let mut lim = CartesianLimits::new("tip")
            .with_motion_box(&[0, 2, 4], &[-0.01, -0.02, -0.05], &[0.01, 0.03, 0.05])
            .unwrap()
            .with_position_box(lo, hi)
            .unwrap()
            .with_gain(0.6)
            .unwrap();
        let f = initialized_rows(&mut lim, &a.state, Mode::JointIncrement, 0.01);
        assert_eq!(f.a.len(), 6 + 4);
        // Motion rows: the linear components against finite differences of the tip, the angular one against
        // the rotation's finite difference.
        for (r, k) in [(0usize, 0usize), (2, 2)] {
            let g = |q: &[f64]| tip(q)[k];
            let grad = gradient(g, &q, 1e-6);
            for j in 0..7 {
                assert!((grad[j] - f.a[r][j]).abs() < 1e-7);
                assert!((grad[j] + f.a[r + 1][j]).abs() < 1e-7);
            }
        }
        let (f0, _) = arm_kinematics(&q);
        for j in 0..7 {
            let mut q1 = q;
            q1[j] += 1e-6;
            let (f1, _) = arm_kinematics(&q1);
            let w = (f1.rotation * f0.rotation.inverse()).scaled_axis() / 1e-6;
            assert!((w.y - f.a[4][j]).abs() < 1e-5);
            assert!((w.y + f.a[5][j]).abs() < 1e-5);
        }
        assert_eq!(&f.b[..6], &[-0.01, -0.01, -0.02, -0.03, -0.05, -0.05]);
        // Position rows: x lower, x upper, y upper, z lower.
        let gx_lo = |q: &[f64]| tip(q).x - lo.x;
        let gx_hi = |q: &[f64]| hi.x - tip(q).x;
        let gy_hi = |q: &[f64]| hi.y - tip(q).y;
        let gz_lo = |q: &[f64]| tip(q).z - lo.z;
        assert_row(&f, 6, &gx_lo, &q, 0.6, 0.0, CART, 0.0);
        assert_row(&f, 7, &gx_hi, &q, 0.6, 0.0, CART, 0.0);
        assert_row(&f, 8, &gy_hi, &q, 0.6, 0.0, CART, 0.0);
        assert_row(&f, 9, &gz_lo, &q, 0.6, 0.0, CART, 0.0);
    }
}

#[test]
fn cartesian_motion_box_per_second_scales_with_dt() {
    let a = arm(&Q_HOME);
    let mut lim = CartesianLimits::new("tip")
        .with_motion_box(&[1], &[-0.2], &[0.1])
        .unwrap()
        .per_second();
    let f = initialized_rows(&mut lim, &a.state, Mode::JointIncrement, 0.004);
    assert!((f.b[0] + 0.2 * 0.004).abs() < 1e-15);
    assert!((f.b[1] + 0.1 * 0.004).abs() < 1e-15);
}

#[test]
fn joint_limit_rows_are_the_distance_gradients() {
    let lower = [-2.8, -1.7, -2.8, -3.0, -2.8, -0.01, -2.8];
    let upper = [2.8, 1.7, 2.8, -0.07, 2.8, 3.7, 2.8];
    for q in configs() {
        let a = arm(&q);
        let mut jl = JointLimits::new("arm", &lower, &upper)
            .unwrap()
            .with_margin(0.05)
            .unwrap();
        let f = initialized_rows(&mut jl, &a.state, Mode::JointIncrement, 0.01);
        assert_eq!(f.a.len(), 14);
        for j in 0..7 {
            let lo = |q: &[f64]| q[j] - lower[j];
            let hi = |q: &[f64]| upper[j] - q[j];
            assert_row(&f, 2 * j, &lo, &q, 1.0, 0.05, JOINT, 0.0);
            assert_row(&f, 2 * j + 1, &hi, &q, 1.0, 0.05, JOINT, 0.0);
        }
    }
}

#[test]
fn joint_limits_on_selected_joints() {
    let a = arm(&Q_HOME);
    let mut jl = JointLimits::new("arm", &[-1.0, -3.0], &[1.0, -1.0])
        .unwrap()
        .with_joints(&[5, 3])
        .unwrap();
    let f = initialized_rows(&mut jl, &a.state, Mode::JointIncrement, 0.01);
    assert_eq!(f.a.len(), 4);
    let mut want = vec![vec![0.0; 7]; 4];
    want[0][5] = 1.0;
    want[1][5] = -1.0;
    want[2][3] = 1.0;
    want[3][3] = -1.0;
    assert_eq!(f.a, want);
    let q = Q_HOME;
    // Damper rows on the gaps q_j - lower_j and upper_j - q_j (gain 1); an inside gap (negative) asks for
    // the recovery push-out min(-g, 0.1 rad/s * dt) instead.
    let rule = |g: f64| {
        if g >= 0.0 {
            -g
        } else {
            (-g).min(JOINT * FILL_DT)
        }
    };
    let want_b = [
        rule(q[5] + 1.0),
        rule(1.0 - q[5]),
        rule(q[3] + 3.0),
        rule(-1.0 - q[3]),
    ];
    for (b, w) in f.b.iter().zip(want_b) {
        assert!((b - w).abs() < 1e-15, "{:?} vs {want_b:?}", f.b);
    }
}

#[test]
fn joint_limit_slacks_each_soften_their_own_row() {
    // Upstream's lite absolute_joint_limits put the slacks of rows i and i + n both into slack column i (the
    // lower row's slack with limit "-l", the upper row's with neither cost nor limit). Here slack r softens row
    // r only and carries row r's own cost and limit.
    let a = arm(&Q_HOME);
    let costs: Vec<f64> = (0..6).map(|r| 1.0 + r as f64).collect();
    let limits: Vec<f64> = (0..6).map(|r| 0.01 * (1.0 + r as f64)).collect();
    let mut jl = JointLimits::new("arm", &[-1.0, -1.0, -1.0], &[1.0, 1.0, 1.0])
        .unwrap()
        .with_row_slacks(&costs, &limits)
        .unwrap();
    let f = initialized_rows(&mut jl, &a.state, Mode::JointIncrement, 0.01);
    for r in 0..6 {
        for c in 0..6 {
            assert_eq!(f.a_slack[r][c], if r == c { 1.0 } else { 0.0 }, "({r},{c})");
        }
    }
    assert_eq!(f.slack_costs, costs);
    assert_eq!(f.slack_limits, limits);
}

#[test]
fn joint_velocity_limit_rows_mean_the_same_speed_in_both_modes() {
    let a = arm(&Q_HOME);
    let dt = 0.005;
    let vmax = [1.0, 2.0, 1.5, 1.0, 2.5, 2.5, 2.5];
    let inc = initialized_rows(
        &mut JointVelocityLimits::new("arm", &vmax).unwrap(),
        &a.state,
        Mode::JointIncrement,
        dt,
    );
    let vel = initialized_rows(
        &mut JointVelocityLimits::new("arm", &vmax).unwrap(),
        &a.state,
        Mode::JointVelocity,
        dt,
    );
    for j in 0..7 {
        // Increment mode: -vmax dt <= x_j <= vmax dt.
        assert_eq!(inc.a[2 * j][j], 1.0);
        assert_eq!(inc.a[2 * j + 1][j], -1.0);
        assert!((inc.b[2 * j] + vmax[j] * dt).abs() < 1e-15);
        assert!((inc.b[2 * j + 1] + vmax[j] * dt).abs() < 1e-15);
        // Velocity mode: the same dq = dt x.
        assert_eq!(vel.a[2 * j][j], dt);
        assert_eq!(vel.b[2 * j], inc.b[2 * j]);
    }
}

#[test]
fn acceleration_limit_bounds_are_viable() {
    // B(D) solves v dt + v^2 / (2a) = D, and from a viable state the decelerating velocity stays feasible.
    let lim = JointAccelerationLimits::new("arm", &[3.0], &[-1.0], &[1.0]).unwrap();
    let dt = 0.01;
    for &(q, v) in &[
        (0.0, 0.0),
        (0.5, 1.2),
        (0.9, 1.0),
        (-0.7, -1.5),
        (0.999, 0.05),
    ] {
        let (lo, hi) = lim.velocity_bounds(0, q, v, dt);
        assert!(lo <= hi, "q {q} v {v}: [{lo}, {hi}]");
        assert!(hi <= v + 3.0 * dt + 1e-15 && lo >= v - 3.0 * dt - 1e-15);
        // The upper bound is the braking speed unless the acceleration limit binds.
        let d = 1.0 - q;
        let b = (9.0 * dt * dt + 6.0 * d).sqrt() - 3.0 * dt;
        assert!((hi - b.min(v + 3.0 * dt).max(v - 3.0 * dt)).abs() < 1e-12);
        if v * v / 6.0 <= d {
            // A viable start: after the step at v_hi, the stopping distance still fits.
            let q1 = q + hi * dt;
            assert!(
                hi <= 0.0 || q1 + hi * hi / 6.0 <= 1.0 + 1e-12,
                "q {q} v {v}"
            );
            // And braking at full deceleration is allowed.
            assert!(v - 3.0 * dt <= hi + 1e-15);
        } else {
            // Too fast to stop in time: the acceleration limit wins (brake as hard as allowed).
            assert!((hi - (v - 3.0 * dt)).abs() < 1e-15, "q {q} v {v}");
        }
    }
    // At the limit with zero velocity: it may not move further.
    let (_, hi) = lim.velocity_bounds(0, 1.0, 0.0, dt);
    assert_eq!(hi, 0.0);
}

#[test]
fn acceleration_limit_rows_read_positions_and_velocities() {
    let mut a = arm(&Q_HOME);
    let v = [0.3, -0.2, 0.0, 0.5, -0.6, 0.1, 0.2];
    a.state.set_commanded_velocities(&v);
    let amax = [5.0; 7];
    let lower = [-2.8; 7];
    let upper = [2.8; 7];
    let mut fx = JointAccelerationLimits::new("arm", &amax, &lower, &upper)
        .unwrap()
        .with_margin(0.1)
        .unwrap();
    let dt = 0.01;
    let f = initialized_rows(&mut fx, &a.state, Mode::JointVelocity, dt);
    for j in 0..7 {
        let (lo, hi) = fx.velocity_bounds(j, Q_HOME[j], v[j], dt);
        assert_eq!(f.a[2 * j][j], dt);
        assert_eq!(f.a[2 * j + 1][j], -dt);
        assert!((f.b[2 * j] - lo * dt).abs() < 1e-15);
        assert!((f.b[2 * j + 1] + hi * dt).abs() < 1e-15);
        // Far from the limits: the acceleration limit binds.
        assert!((lo - (v[j] - 5.0 * dt)).abs() < 1e-12);
        assert!((hi - (v[j] + 5.0 * dt)).abs() < 1e-12);
    }
}

proptest::proptest! {
    // A fixed seed, so that CI runs the same 256 cases every time.
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 256,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_1234_abcd_0002),
        ..proptest::prelude::ProptestConfig::default()
    })]

    /// From any viable state (the joint can stop within its limits), every velocity the acceleration-limit
    /// rows allow keeps the state viable and respects the acceleration limit.
    #[test]
    fn acceleration_rows_keep_viable_states_viable(
        q in -1.0..1.0f64,
        frac in 0.0..1.0f64,
        up in proptest::bool::ANY,
        a in 0.5..20.0f64,
        dt in 0.001..0.05f64,
        t in 0.0..=1.0f64,
    ) {
        let lim = JointAccelerationLimits::new("arm", &[a], &[-1.0], &[1.0]).unwrap();
        let v = if up { frac * (2.0 * a * (1.0 - q)).sqrt() } else { -frac * (2.0 * a * (q + 1.0)).sqrt() };
        let (lo, hi) = lim.velocity_bounds(0, q, v, dt);
        proptest::prop_assert!(lo <= hi);
        let v1 = lo + t * (hi - lo);
        proptest::prop_assert!((v1 - v).abs() <= a * dt * (1.0 + 1e-12) + 1e-15);
        let q1 = q + v1 * dt;
        let tol = 1e-12;
        proptest::prop_assert!((-1.0 - tol..=1.0 + tol).contains(&q1), "q1 {}", q1);
        if v1 >= 0.0 {
            proptest::prop_assert!(v1 * v1 / (2.0 * a) <= 1.0 - q1 + tol);
        } else {
            proptest::prop_assert!(v1 * v1 / (2.0 * a) <= q1 + 1.0 + tol);
        }
    }

    /// The rows are never contradictory, from any state (also too fast or outside the limits).
    #[test]
    fn acceleration_rows_are_never_contradictory(
        q in -3.0..3.0f64,
        v in -20.0..20.0f64,
        a in 0.5..20.0f64,
        dt in 0.001..0.05f64,
    ) {
        let lim = JointAccelerationLimits::new("arm", &[a], &[-1.0], &[1.0]).unwrap();
        let (lo, hi) = lim.velocity_bounds(0, q, v, dt);
        proptest::prop_assert!(lo <= hi, "[{}, {}]", lo, hi);
        proptest::prop_assert!(lo >= v - a * dt - 1e-12 && hi <= v + a * dt + 1e-12);
    }
}
