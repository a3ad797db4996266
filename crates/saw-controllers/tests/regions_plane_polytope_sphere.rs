//! Rows of the limit and half-space fixtures against finite differences of their constraint functions on the
//! test arm, their slack layout (the upstream bugs fixed), the units of the two modes, and parameter checks.
mod common;

use common::{ArmState, Q_HOME, arm_kinematics, gradient};
use nalgebra::{Isometry3, Vector3};
use nmr_control_optimizer::ControlOptimizer;
use saw_controllers::fixtures::CartesianLimits;
use saw_controllers::fixtures::JointAccelerationLimits;
use saw_controllers::fixtures::JointLimits;
use saw_controllers::fixtures::JointVelocityLimits;
use saw_controllers::fixtures::Plane;
use saw_controllers::fixtures::Polytope;
use saw_controllers::fixtures::Sphere;
use saw_controllers::{Context, Error, Fixture, Mode, State};

const TIP: [f64; 3] = [0.02, -0.01, 0.1];

fn configs() -> Vec<[f64; 7]> {
    vec![
        Q_HOME,
        [0.5, 0.2, -0.3, -1.5, 0.4, 1.2, -0.2],
        [-0.7, -0.8, 0.6, -2.4, -0.5, 2.0, 1.1],
    ]
}

/// The arm with a tool tip "tip" offset from the flange.
fn arm(q: &[f64]) -> ArmState {
    let mut a = ArmState::new(q);
    a.state
        .add_offset_kinematics(
            "tip",
            "flange",
            Isometry3::translation(TIP[0], TIP[1], TIP[2]),
        )
        .unwrap();
    a.set_q(q);
    a
}

fn tip(q: &[f64]) -> Vector3<f64> {
    let (f, _) = arm_kinematics(q);
    (f * nalgebra::Point3::new(TIP[0], TIP[1], TIP[2])).coords
}

/// The inequality rows (A x-part, A slack-part, b, slack costs, limits) one fixture writes.
struct Filled {
    a: Vec<Vec<f64>>,
    a_slack: Vec<Vec<f64>>,
    b: Vec<f64>,
    costs: Vec<f64>,
    limits: Vec<f64>,
}

fn fill(fixture: &mut dyn Fixture, state: &State, mode: Mode, dt: f64) -> Filled {
    fixture.initialize(state).unwrap();
    let ctx = Context { state, mode, dt };
    let size = fixture.size(state);
    let mut opt = ControlOptimizer::new(7);
    opt.reset_indices();
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    {
        let mut block = opt.block(size).unwrap();
        fixture.update_data(&ctx, &mut block).unwrap();
    }
    let a = opt.inequality_matrix();
    let rows = a.nrows();
    Filled {
        a: (0..rows)
            .map(|i| (0..7).map(|j| a[(i, j)]).collect())
            .collect(),
        a_slack: (0..rows)
            .map(|i| (7..a.ncols()).map(|j| a[(i, j)]).collect())
            .collect(),
        b: (0..rows).map(|i| opt.inequality_vector()[i]).collect(),
        costs: (0..size.slacks).map(|j| opt.slack_costs()[j]).collect(),
        limits: (0..size.slacks).map(|j| opt.slack_limits()[j]).collect(),
    }
}

/// Asserts that row `row` is the gradient of g and that b = -gain (g(q) - margin).
/// The period every `fill` of these tests uses.
const FILL_DT: f64 = 0.01;
/// The default recovery rates (m/s for Cartesian distances, rad/s for joints).
const CART: f64 = 0.02;
const JOINT: f64 = 0.1;

fn assert_row(
    f: &Filled,
    row: usize,
    g: &dyn Fn(&[f64]) -> f64,
    q: &[f64],
    gain: f64,
    margin: f64,
    rate: f64,
    slack_limit: f64,
) {
    let grad = gradient(g, q, 1e-6);
    for j in 0..7 {
        assert!(
            (grad[j] - f.a[row][j]).abs() < 1e-7,
            "row {row} col {j}: fd {} vs {}",
            grad[j],
            f.a[row][j]
        );
    }
    // The recovery rule: the damper down to the depth l / gain the user's slack allows (l its limit, the
    // slack's coefficient 1), past it a push-out on the hard gap h = gap + l / gain of at most rate dt per
    // cycle (FILL_DT the period of `fill` in these tests).
    let gap = g(q) - margin;
    let hard = gap + slack_limit / gain;
    let want = if hard >= 0.0 {
        -gain * gap
    } else {
        (gain * -hard).min(rate * FILL_DT)
    };
    assert!(
        (f.b[row] - want).abs() < 1e-12,
        "rhs of row {row}: {} vs {want}",
        f.b[row]
    );
}

#[test]
fn plane_row_is_the_gradient_of_the_signed_distance() {
    let n = Vector3::new(0.3, -0.2, 1.0);
    let nu = n.normalize();
    let p0 = Vector3::new(0.1, 0.2, 0.3);
    for q in configs() {
        let a = arm(&q);
        let mut plane = Plane::new("tip", n, p0)
            .unwrap()
            .with_margin(0.01)
            .unwrap()
            .with_gain(0.3)
            .unwrap();
        let f = fill(&mut plane, &a.state, Mode::JointIncrement, 0.01);
        assert_eq!(f.a.len(), 1);
        let g = |q: &[f64]| nu.dot(&(tip(q) - p0));
        assert_row(&f, 0, &g, &q, 0.3, 0.01, CART, 0.0);
    }
}

#[test]
fn tip_helper_matches() {
    // The offset kinematics' origin is the finite-difference target (guards the tests' own geometry).
    for q in configs() {
        let a = arm(&q);
        let k = a.state.kinematics(a.state.kinematics_id("tip").unwrap());
        assert!((k.position() - tip(&q)).norm() < 1e-12);
        for r in 0..3 {
            let grad = gradient(|q: &[f64]| tip(q)[r], &q, 1e-6);
            for j in 0..7 {
                assert!((grad[j] - k.jacobian[(r, j)]).abs() < 1e-7);
            }
        }
    }
}

#[test]
fn plane_set_frame_uses_the_frame_normal_on_both_sides() {
    // Upstream's SetFrame bug: A used the frame's z axis but b the data normal. Here both use the frame's.
    let q = Q_HOME;
    let a = arm(&q);
    let frame = Isometry3::new(Vector3::new(0.2, -0.1, 0.4), Vector3::new(0.4, -0.3, 0.2));
    let z = frame.rotation * Vector3::z();
    let o = frame.translation.vector;
    let mut plane = Plane::new("tip", Vector3::new(0.0, 0.0, 1.0), Vector3::zeros()).unwrap();
    plane.set_frame(&frame).unwrap();
    assert!((plane.normal() - z).norm() < 1e-15);
    let f = fill(&mut plane, &a.state, Mode::JointIncrement, 0.01);
    let g = |q: &[f64]| z.dot(&(tip(q) - o));
    assert_row(&f, 0, &g, &q, 1.0, 0.0, CART, 0.0);
    // The data normal (0, 0, 1) would give a different right-hand side here.
    let wrong = -(tip(&q).z);
    assert!((f.b[0] - wrong).abs() > 1e-3);
}

#[test]
fn plane_slack_goes_into_its_slack_column_only() {
    // Upstream's legacy fixtures wrote the slack marker into the x part (A(i,i) = 1); here the x part is the
    // unsoftened row and the slack column carries the 1.
    let q = Q_HOME;
    let a = arm(&q);
    let n = Vector3::new(0.0, 1.0, 1.0);
    let hard = fill(
        &mut Plane::new("tip", n, Vector3::zeros()).unwrap(),
        &a.state,
        Mode::JointIncrement,
        0.01,
    );
    let mut soft_plane = Plane::new("tip", n, Vector3::zeros())
        .unwrap()
        .with_slack(5.0, 0.02)
        .unwrap();
    let soft = fill(&mut soft_plane, &a.state, Mode::JointIncrement, 0.01);
    assert_eq!(hard.a, soft.a);
    assert_eq!(hard.b, soft.b);
    assert_eq!(soft.a_slack, vec![vec![1.0]]);
    assert_eq!(soft.costs, vec![5.0]);
    assert_eq!(soft.limits, vec![0.02]);
}

#[test]
fn polytope_rows_are_the_face_distance_gradients() {
    let normals = [
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, -2.0, 0.0),
        Vector3::new(0.5, 0.5, 3.0),
    ];
    let offsets = [0.8, 0.6, 1.5];
    for q in configs() {
        let a = arm(&q);
        let mut poly = Polytope::new("tip", &normals, &offsets)
            .unwrap()
            .with_margin(0.02)
            .unwrap()
            .with_gain(0.5)
            .unwrap()
            .with_slacks(2.0, 0.01)
            .unwrap();
        let f = fill(&mut poly, &a.state, Mode::JointIncrement, 0.01);
        assert_eq!(f.a.len(), 3);
        for i in 0..3 {
            let nn = normals[i].norm();
            let g = |q: &[f64]| offsets[i] / nn - normals[i].dot(&tip(q)) / nn;
            assert_row(&f, i, &g, &q, 0.5, 0.02, CART, 0.01);
            // The row's own user slack, taken off when the face is past the depth l / gain it allows.
            let past = g(&q) - 0.02 + 0.01 / 0.5 < 0.0;
            for j in 0..3 {
                let own = if past { 0.0 } else { 1.0 };
                assert_eq!(f.a_slack[i][j], if i == j { own } else { 0.0 });
            }
            // The recovery slack (a fourth column, when some face is inside): coefficient p = the row's
            // push-out on inside rows, 0 elsewhere.
            if f.costs.len() == 4 {
                let inside = f.b[i] > 0.0;
                assert_eq!(f.a_slack[i][3], if inside { f.b[i] } else { 0.0 });
            }
        }
        let inside = (0..3).any(|i| f.b[i] > 0.0);
        let (mut costs, mut limits) = (vec![2.0; 3], vec![0.01; 3]);
        if inside {
            costs.push(saw_controllers::fixtures::kit::RECOVERY_SLACK_COST);
            limits.push(1.0);
        }
        assert_eq!(f.costs, costs);
        assert_eq!(f.limits, limits);
    }
}

#[test]
fn sphere_rows_are_the_radial_distance_gradients() {
    let c = Vector3::new(0.3, 0.1, 0.5);
    for q in configs() {
        let a = arm(&q);
        let mut out = Sphere::outside("tip", c, 0.05)
            .unwrap()
            .with_margin(0.01)
            .unwrap()
            .with_gain(0.4)
            .unwrap();
        let f = fill(&mut out, &a.state, Mode::JointIncrement, 0.01);
        let g = |q: &[f64]| (tip(q) - c).norm() - 0.05;
        assert_row(&f, 0, &g, &q, 0.4, 0.01, CART, 0.0);

        let mut inside = Sphere::inside("tip", c, 1.5)
            .unwrap()
            .with_margin(0.1)
            .unwrap()
            .with_gain(0.7)
            .unwrap();
        let f = fill(&mut inside, &a.state, Mode::JointIncrement, 0.01);
        let g = |q: &[f64]| 1.5 - (tip(q) - c).norm();
        assert_row(&f, 0, &g, &q, 0.7, 0.1, CART, 0.0);
    }
}

#[test]
fn sphere_at_its_centre_gives_finite_rows() {
    let q = Q_HOME;
    let a = arm(&q);
    let p = tip(&q);
    for mut s in [
        Sphere::outside("tip", p, 0.05).unwrap(),
        Sphere::inside("tip", p, 0.05).unwrap(),
    ] {
        let f = fill(&mut s, &a.state, Mode::JointIncrement, 0.01);
        assert!(f.a[0].iter().chain(&f.b).all(|v| v.is_finite()));
        // The fallback direction is +z: the row is +-J[2,:].
        let j = &a
            .state
            .kinematics(a.state.kinematics_id("tip").unwrap())
            .jacobian;
        let sign = if f.b[0] > 0.0 { 1.0 } else { -1.0 };
        for col in 0..7 {
            assert!((f.a[0][col] - sign * j[(2, col)]).abs() < 1e-12);
        }
    }
    // Outside, the centre is deep in the forbidden ball: the row asks to move out at the recovery rate
    // (0.02 m/s for 0.01 s), not by r in one cycle.
    let f = fill(
        &mut Sphere::outside("tip", p, 0.05).unwrap(),
        &a.state,
        Mode::JointIncrement,
        0.01,
    );
    assert!((f.b[0] - CART * FILL_DT).abs() < 1e-12);
}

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
        let f = fill(&mut lim, &a.state, Mode::JointIncrement, 0.01);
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
    let f = fill(&mut lim, &a.state, Mode::JointIncrement, 0.004);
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
        let f = fill(&mut jl, &a.state, Mode::JointIncrement, 0.01);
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
    let f = fill(&mut jl, &a.state, Mode::JointIncrement, 0.01);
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
        .with_slacks(&costs, &limits)
        .unwrap();
    let f = fill(&mut jl, &a.state, Mode::JointIncrement, 0.01);
    for r in 0..6 {
        for c in 0..6 {
            assert_eq!(f.a_slack[r][c], if r == c { 1.0 } else { 0.0 }, "({r},{c})");
        }
    }
    assert_eq!(f.costs, costs);
    assert_eq!(f.limits, limits);
}

#[test]
fn joint_velocity_limit_rows_mean_the_same_speed_in_both_modes() {
    let a = arm(&Q_HOME);
    let dt = 0.005;
    let vmax = [1.0, 2.0, 1.5, 1.0, 2.5, 2.5, 2.5];
    let inc = fill(
        &mut JointVelocityLimits::new("arm", &vmax).unwrap(),
        &a.state,
        Mode::JointIncrement,
        dt,
    );
    let vel = fill(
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
    let f = fill(&mut fx, &a.state, Mode::JointVelocity, dt);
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

#[test]
fn velocity_mode_rows_are_dt_times_the_increment_rows() {
    // Every Cartesian fixture states its rows in dq: in velocity mode the x part is dt times the increment
    // mode's and the right-hand side is the same, so both modes allow the same motions.
    let a = arm(&configs()[1]);
    let dt = 0.02;
    let p = tip(&configs()[1]);
    let make: Vec<Box<dyn Fn() -> Box<dyn Fixture>>> = vec![
        Box::new(|| {
            Box::new(
                Plane::new("tip", Vector3::new(1.0, 0.0, 1.0), Vector3::zeros())
                    .unwrap()
                    .with_slack(1.0, 0.1)
                    .unwrap(),
            )
        }),
        Box::new(|| {
            Box::new(
                Polytope::aabb("tip", Vector3::repeat(-1.0), Vector3::repeat(1.0))
                    .unwrap()
                    .with_margin(0.01)
                    .unwrap(),
            )
        }),
        Box::new(move || {
            Box::new(
                Sphere::outside("tip", p + Vector3::new(0.1, 0.0, 0.0), 0.05)
                    .unwrap()
                    .with_gain(0.5)
                    .unwrap(),
            )
        }),
        Box::new(move || {
            Box::new(
                CartesianLimits::new("tip")
                    .with_motion_box(&[0, 5], &[-0.01, -0.1], &[0.01, 0.1])
                    .unwrap()
                    .with_position_box(p - Vector3::repeat(0.1), p + Vector3::repeat(0.1))
                    .unwrap(),
            )
        }),
        Box::new(|| Box::new(JointLimits::new("arm", &[-2.0; 7], &[2.0; 7]).unwrap())),
    ];
    for m in &make {
        let inc = fill(m().as_mut(), &a.state, Mode::JointIncrement, dt);
        let vel = fill(m().as_mut(), &a.state, Mode::JointVelocity, dt);
        assert_eq!(inc.b, vel.b);
        assert_eq!(inc.a_slack, vel.a_slack);
        for (ri, rv) in inc.a.iter().zip(&vel.a) {
            for (x, y) in ri.iter().zip(rv) {
                assert!((x * dt - y).abs() <= 1e-15 * x.abs().max(1.0));
            }
        }
    }
}

fn is_invalid<T: std::fmt::Debug>(r: Result<T, Error>) -> bool {
    matches!(r, Err(Error::InvalidParameter { .. }))
}

#[test]
fn parameters_are_validated() {
    let z = Vector3::zeros();
    let ez = Vector3::z();
    // Plane.
    assert!(is_invalid(Plane::new("tip", z, z)));
    assert!(is_invalid(Plane::new(
        "tip",
        Vector3::new(f64::NAN, 0.0, 1.0),
        z
    )));
    assert!(is_invalid(Plane::new(
        "tip",
        ez,
        Vector3::new(0.0, f64::INFINITY, 0.0)
    )));
    assert!(is_invalid(
        Plane::new("tip", ez, z).unwrap().with_margin(-0.1)
    ));
    assert!(is_invalid(Plane::new("tip", ez, z).unwrap().with_gain(0.0)));
    assert!(is_invalid(Plane::new("tip", ez, z).unwrap().with_gain(1.5)));
    assert!(is_invalid(
        Plane::new("tip", ez, z).unwrap().with_gain(f64::NAN)
    ));
    assert!(is_invalid(
        Plane::new("tip", ez, z).unwrap().with_slack(-1.0, 1.0)
    ));
    assert!(is_invalid(
        Plane::new("tip", ez, z).unwrap().with_slack(1.0, f64::NAN)
    ));
    assert!(
        Plane::new("tip", ez, z)
            .unwrap()
            .with_slack(1.0, f64::INFINITY)
            .is_ok()
    );
    let mut p = Plane::new("tip", ez, z).unwrap();
    assert!(is_invalid(p.set_plane(z, z)));
    assert_eq!(p.normal(), ez);
    // Polytope.
    assert!(is_invalid(Polytope::new("tip", &[], &[])));
    assert!(is_invalid(Polytope::new("tip", &[ez], &[1.0, 2.0])));
    assert!(is_invalid(Polytope::new("tip", &[z], &[1.0])));
    assert!(is_invalid(Polytope::new("tip", &[ez], &[f64::NAN])));
    assert!(is_invalid(Polytope::aabb(
        "tip",
        Vector3::repeat(1.0),
        Vector3::repeat(1.0)
    )));
    // Sphere.
    assert!(is_invalid(Sphere::inside("tip", z, 0.0)));
    assert!(is_invalid(Sphere::outside("tip", z, -1.0)));
    assert!(is_invalid(Sphere::outside(
        "tip",
        Vector3::repeat(f64::NAN),
        1.0
    )));
    assert!(is_invalid(
        Sphere::inside("tip", z, 1.0).unwrap().with_margin(1.0)
    ));
    assert!(
        Sphere::outside("tip", z, 1.0)
            .unwrap()
            .with_margin(1.0)
            .is_ok()
    );
    // Cartesian limits.
    let cl = || CartesianLimits::new("tip");
    assert!(is_invalid(cl().with_motion_box(&[6], &[-1.0], &[1.0])));
    assert!(is_invalid(cl().with_motion_box(
        &[0, 0],
        &[-1.0, -1.0],
        &[1.0, 1.0]
    )));
    assert!(is_invalid(cl().with_motion_box(&[0], &[0.1], &[1.0])));
    assert!(is_invalid(cl().with_motion_box(
        &[0],
        &[-1.0],
        &[f64::INFINITY]
    )));
    assert!(is_invalid(
        cl().with_position_box(Vector3::repeat(1.0), Vector3::repeat(0.0))
    ));
    assert!(is_invalid(cl().with_position_box(
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::INFINITY)
    )));
    let a = arm(&Q_HOME);
    assert!(is_invalid(cl().initialize(&a.state)));
    // Joint limits.
    assert!(is_invalid(JointLimits::new("arm", &[1.0], &[0.0])));
    assert!(is_invalid(JointLimits::new("arm", &[0.0], &[1.0, 2.0])));
    assert!(is_invalid(JointLimits::new(
        "arm",
        &[f64::NEG_INFINITY],
        &[1.0]
    )));
    let jl = || JointLimits::new("arm", &[-1.0, -1.0], &[1.0, 1.0]).unwrap();
    assert!(is_invalid(jl().with_margin(1.5)));
    assert!(is_invalid(jl().with_joints(&[1])));
    assert!(is_invalid(jl().with_joints(&[2, 2])));
    assert!(is_invalid(jl().with_slacks(&[1.0; 2], &[1.0; 2])));
    assert!(is_invalid(
        jl().with_slacks(&[1.0; 4], &[1.0, 1.0, -1.0, 1.0])
    ));
    // Velocity and acceleration limits.
    assert!(is_invalid(JointVelocityLimits::new("arm", &[0.0])));
    assert!(is_invalid(JointVelocityLimits::with_bounds(
        "arm",
        &[0.1],
        &[1.0]
    )));
    assert!(is_invalid(JointAccelerationLimits::new(
        "arm",
        &[0.0],
        &[-1.0],
        &[1.0]
    )));
    assert!(is_invalid(JointAccelerationLimits::new(
        "arm",
        &[1.0],
        &[1.0],
        &[-1.0]
    )));
    assert!(is_invalid(
        JointAccelerationLimits::new("arm", &[1.0], &[-1.0], &[1.0])
            .unwrap()
            .with_margin(2.0)
    ));
}

#[test]
fn unknown_names_and_bad_state_are_errors() {
    let mut a = arm(&Q_HOME);
    let ez = Vector3::z();
    assert!(matches!(
        Plane::new("nope", ez, Vector3::zeros()).unwrap().initialize(&a.state),
        Err(Error::UnknownKinematics(n)) if n == "nope"
    ));
    assert!(matches!(
        JointLimits::new("legs", &[-1.0], &[1.0]).unwrap().initialize(&a.state),
        Err(Error::UnknownJointState(n)) if n == "legs"
    ));
    assert!(matches!(
        JointLimits::new("arm", &[-1.0], &[1.0])
            .unwrap()
            .with_joints(&[7])
            .unwrap()
            .initialize(&a.state),
        Err(Error::SizeMismatch { .. })
    ));
    // update_data before initialize.
    let mut opt = ControlOptimizer::new(7);
    let mut plane = Plane::new("tip", ez, Vector3::zeros()).unwrap();
    let size = plane.size(&a.state);
    opt.reset_indices();
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    let ctx = Context {
        state: &a.state,
        mode: Mode::JointIncrement,
        dt: 0.01,
    };
    assert!(matches!(
        plane.update_data(&ctx, &mut opt.block(size).unwrap()),
        Err(Error::NotInitialized)
    ));
    // A NaN in the state.
    let mut q = Q_HOME;
    q[2] = f64::NAN;
    a.set_q(&q);
    let ctx = Context {
        state: &a.state,
        mode: Mode::JointIncrement,
        dt: 0.01,
    };
    let mut fixtures: Vec<Box<dyn Fixture>> = vec![
        Box::new(Plane::new("tip", ez, Vector3::zeros()).unwrap()),
        Box::new(Sphere::outside("tip", Vector3::zeros(), 0.1).unwrap()),
        Box::new(Polytope::aabb("tip", Vector3::repeat(-1.0), Vector3::repeat(1.0)).unwrap()),
        Box::new(
            CartesianLimits::new("tip")
                .with_motion_box(&[0], &[-1.0], &[1.0])
                .unwrap(),
        ),
        Box::new(JointLimits::new("arm", &[-3.0; 7], &[3.0; 7]).unwrap()),
        Box::new(JointVelocityLimits::new("arm", &[1.0; 7]).unwrap()),
        Box::new(JointAccelerationLimits::new("arm", &[1.0; 7], &[-3.0; 7], &[3.0; 7]).unwrap()),
    ];
    for f in fixtures.iter_mut() {
        f.initialize(&a.state).unwrap();
        let size = f.size(&a.state);
        let mut opt = ControlOptimizer::new(7);
        opt.reset_indices();
        opt.reserve_space(size);
        opt.allocate();
        opt.reset_indices();
        let r = f.update_data(&ctx, &mut opt.block(size).unwrap());
        assert!(matches!(r, Err(Error::NonFinite { .. })), "{r:?}");
    }
    // A NaN velocity for the acceleration limits only.
    a.set_q(&Q_HOME);
    let mut v = [0.0; 7];
    v[4] = f64::INFINITY;
    a.state.set_commanded_velocities(&v);
    let ctx = Context {
        state: &a.state,
        mode: Mode::JointIncrement,
        dt: 0.01,
    };
    let mut acc = JointAccelerationLimits::new("arm", &[1.0; 7], &[-3.0; 7], &[3.0; 7]).unwrap();
    acc.initialize(&a.state).unwrap();
    let size = acc.size(&a.state);
    opt.reset_indices();
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    assert!(matches!(
        acc.update_data(&ctx, &mut opt.block(size).unwrap()),
        Err(Error::NonFinite {
            what: "commanded velocities"
        })
    ));
    // A Jacobian wider than the optimizer's variables.
    let mut small = ControlOptimizer::new(5);
    let mut plane = Plane::new("tip", ez, Vector3::zeros()).unwrap();
    plane.initialize(&a.state).unwrap();
    let size = plane.size(&a.state);
    small.reset_indices();
    small.reserve_space(size);
    small.allocate();
    small.reset_indices();
    assert!(matches!(
        plane.update_data(&ctx, &mut small.block(size).unwrap()),
        Err(Error::SizeMismatch { .. })
    ));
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

#[test]
fn attached_plane_follows_its_frame_consistently() {
    // A plane fixed in a moving frame ("table"): n = R_F n_local, p0 = F p_local, in the row and the rhs.
    let q = configs()[1];
    let mut a = arm(&q);
    a.state
        .add_kinematics(saw_controllers::Kinematics::new("table", "arm", 7))
        .unwrap();
    let table = a.state.kinematics_id("table").unwrap();
    let n_local = Vector3::new(0.1, 0.2, 1.0);
    let p_local = Vector3::new(0.05, 0.0, -0.02);
    let plane = Plane::attached("tip", "table", n_local, p_local)
        .unwrap()
        .with_margin(0.003)
        .unwrap();
    for (i, frame) in [
        Isometry3::new(Vector3::new(0.3, 0.1, 0.2), Vector3::new(0.0, 0.5, 0.1)),
        Isometry3::new(Vector3::new(-0.1, 0.2, 0.4), Vector3::new(0.7, -0.2, 0.3)),
    ]
    .iter()
    .enumerate()
    {
        a.state.kinematics_mut(table).frame = *frame;
        // A fresh plane for each frame: the same one would predict the jump between them as a motion.
        let mut plane = plane.clone();
        let f = fill(&mut plane, &a.state, Mode::JointIncrement, 0.01);
        let n = frame.rotation * n_local.normalize();
        let p0 = (frame * nalgebra::Point3::from(p_local)).coords;
        assert!((plane.normal() - n).norm() < 1e-15, "frame {i}");
        let g = |q: &[f64]| n.dot(&(tip(q) - p0));
        assert_row(&f, 0, &g, &q, 1.0, 0.003, CART, 0.0);
    }
    // An unknown reference is an error at initialisation.
    let mut bad = Plane::attached("tip", "nowhere", n_local, p_local).unwrap();
    assert!(matches!(bad.initialize(&a.state), Err(Error::UnknownKinematics(n)) if n == "nowhere"));
}

#[test]
fn fixtures_declare_what_they_read() {
    let mut a = arm(&Q_HOME);
    a.state
        .add_kinematics(saw_controllers::Kinematics::new("table", "arm", 7))
        .unwrap();
    let tip_id = a.state.kinematics_id("tip").unwrap();
    let table = a.state.kinematics_id("table").unwrap();
    let z = Vector3::z();
    let mut plane = Plane::attached("tip", "table", z, Vector3::zeros()).unwrap();
    plane.initialize(&a.state).unwrap();
    assert_eq!(plane.reads().kinematics, &[tip_id, table]);
    let mut cart: Vec<Box<dyn Fixture>> = vec![
        Box::new(Plane::new("tip", z, Vector3::zeros()).unwrap()),
        Box::new(Polytope::aabb("tip", Vector3::repeat(-1.0), Vector3::repeat(1.0)).unwrap()),
        Box::new(Sphere::inside("tip", Vector3::zeros(), 1.0).unwrap()),
        Box::new(
            CartesianLimits::new("tip")
                .with_motion_box(&[0], &[-1.0], &[1.0])
                .unwrap(),
        ),
    ];
    for f in cart.iter_mut() {
        f.initialize(&a.state).unwrap();
        assert_eq!(f.reads().kinematics, &[tip_id]);
        assert!(f.reads().joint_states.is_empty());
    }
    let mut joint: Vec<Box<dyn Fixture>> = vec![
        Box::new(JointLimits::new("arm", &[-1.0], &[1.0]).unwrap()),
        Box::new(JointVelocityLimits::new("arm", &[1.0]).unwrap()),
        Box::new(JointAccelerationLimits::new("arm", &[1.0], &[-1.0], &[1.0]).unwrap()),
    ];
    for f in joint.iter_mut() {
        f.initialize(&a.state).unwrap();
        assert_eq!(f.reads().joint_states, &[a.joints]);
        assert!(f.reads().kinematics.is_empty());
    }
}
