//! Closed loops of the limit and half-space fixtures on the simulated 7-joint arm: a tracking objective
//! drives the tool tip (or the joints) against each boundary for many cycles, q += dq every cycle; the
//! boundary is never crossed by more than the tolerance each fixture's docs state (computed here from the
//! run's actual second-order errors), slacks yield by at most their limits, and the two modes move alike.
mod common;
mod regions_a_support;

use common::{ArmState, Q_HOME, arm_kinematics};
use nalgebra::{Isometry3, Point3, Vector3};
use nmr_control_optimizer::ControlOptimizer;
use regions_a_support::{TrackJoints, TrackPoint, cycle, reference_solve, tolerance};
use saw_controllers::fixtures::CartesianLimits;
use saw_controllers::fixtures::JointAccelerationLimits;
use saw_controllers::fixtures::JointLimits;
use saw_controllers::fixtures::JointVelocityLimits;
use saw_controllers::fixtures::Plane;
use saw_controllers::fixtures::Polytope;
use saw_controllers::fixtures::Sphere;
use saw_controllers::{Context, Fixture, Mode};

const TIP: [f64; 3] = [0.02, -0.01, 0.1];
const DT: f64 = 0.01;

fn tip(q: &[f64]) -> Vector3<f64> {
    let (f, _) = arm_kinematics(q);
    (f * Point3::new(TIP[0], TIP[1], TIP[2])).coords
}

/// The simulated arm and its optimizer.
struct Sim {
    arm: ArmState,
    opt: ControlOptimizer,
    mode: Mode,
}

/// What one cycle did.
struct Step {
    /// z = [x; slacks].
    z: Vec<f64>,
    /// The joint increment dq = s x.
    dq: [f64; 7],
    /// The tip's predicted displacement J_p dq.
    predicted: Vector3<f64>,
    /// The second-order error e = p(q + dq) - p(q) - J_p dq.
    error: Vector3<f64>,
    /// The tip after the step.
    p: Vector3<f64>,
    /// The tip before the step.
    p_before: Vector3<f64>,
}

impl Sim {
    fn new(q: &[f64], mode: Mode) -> Self {
        let mut arm = ArmState::new(q);
        arm.state
            .add_offset_kinematics(
                "tip",
                "flange",
                Isometry3::translation(TIP[0], TIP[1], TIP[2]),
            )
            .unwrap();
        arm.set_q(q);
        arm.state.set_commanded_velocities(&[0.0; 7]);
        Sim {
            arm,
            opt: ControlOptimizer::new(7),
            mode,
        }
    }

    fn init(&self, fixtures: &mut [&mut dyn Fixture]) {
        for f in fixtures.iter_mut() {
            f.initialize(&self.arm.state).unwrap();
        }
    }

    /// One cycle: fill, solve, move (q += dq; joint velocities := dq / dt, the last command).
    fn step(&mut self, fixtures: &mut [&mut dyn Fixture]) -> Step {
        let ctx = Context {
            state: &self.arm.state,
            mode: self.mode,
            dt: DT,
        };
        let s = ctx.increment_scale();
        let z = cycle(&mut self.opt, fixtures, &ctx);
        let q = self.arm.q();
        let mut dq = [0.0; 7];
        let mut q1 = [0.0; 7];
        for j in 0..7 {
            dq[j] = s * z[j];
            q1[j] = q[j] + dq[j];
        }
        let tip_id = self.arm.state.kinematics_id("tip").unwrap();
        let jac = self.arm.state.kinematics(tip_id).jacobian.clone();
        let p_before = self.arm.state.kinematics(tip_id).position();
        let mut predicted = Vector3::zeros();
        for a in 0..3 {
            for j in 0..7 {
                predicted[a] += jac[(a, j)] * dq[j];
            }
        }
        self.arm.set_q(&q1);
        let v: Vec<f64> = dq.iter().map(|d| d / DT).collect();
        self.arm.state.set_commanded_velocities(&v);
        let p = self.arm.state.kinematics(tip_id).position();
        assert!((p - tip(&q1)).norm() < 1e-12);
        Step {
            z,
            dq,
            predicted,
            error: p - p_before - predicted,
            p,
            p_before,
        }
    }
}

fn speed_limits() -> JointVelocityLimits {
    JointVelocityLimits::new("arm", &[1.0; 7]).unwrap()
}

#[test]
fn plane_is_never_crossed() {
    let p_start = tip(&Q_HOME);
    let n = Vector3::new(0.2, 0.1, 1.0).normalize();
    let (margin, gain) = (0.01, 0.5);
    let mut plane = Plane::new("tip", Vector3::new(0.2, 0.1, 1.0), p_start - 0.05 * n)
        .unwrap()
        .with_margin(margin)
        .unwrap()
        .with_gain(gain)
        .unwrap();
    let mut track = TrackPoint::new(
        "tip",
        p_start - 0.25 * n + Vector3::new(0.05, 0.05, 0.0),
        0.2,
    );
    let mut vel = speed_limits();
    let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
    let mut fx: [&mut dyn Fixture; 3] = [&mut track, &mut plane, &mut vel];
    sim.init(&mut fx);
    let (mut min_d, mut e_max) = (f64::INFINITY, 0.0f64);
    let mut last = 0.0;
    for k in 0..1000 {
        let st = sim.step(&mut fx);
        if k % 100 == 0 {
            // Cross-check the backend on this cycle's tableau with the independent reference solve (the same
            // solver while the native backend is not built; a real cross-check once it is).
            let z_ref = reference_solve(&mut sim.opt);
            for (a, b) in st.z.iter().zip(&z_ref) {
                assert!((a - b).abs() < 1e-6, "cycle {k}: {a} vs reference {b}");
            }
        }
        // The row holds for the linearised motion: the damper outside the band, never deeper inside it
        // (where the tip only is after a second-order error; the recovery rule then pushes it out).
        let d_before = n.dot(&(st.p_before - (p_start - 0.05 * n)));
        let floor = if d_before >= margin {
            -gain * (d_before - margin)
        } else {
            0.0
        };
        assert!(n.dot(&st.predicted) >= floor - 1e-9);
        e_max = e_max.max(st.error.norm());
        let d = n.dot(&(st.p - (p_start - 0.05 * n)));
        min_d = min_d.min(d);
        last = d;
    }
    eprintln!(
        "plane: min distance {min_d:.6} (margin {margin}), max |e| {e_max:.2e}, final {last:.6}"
    );
    assert!(e_max < 1e-3, "second-order error {e_max}");
    assert!(
        min_d >= margin - e_max / gain - 1e-9,
        "min distance {min_d}, tolerance {}",
        e_max / gain
    );
    assert!(min_d > 0.0, "the plane itself was crossed: {min_d}");
    // The tracking objective pushes against the boundary: the tip ends on the margin.
    assert!((last - margin).abs() < 1e-3, "final distance {last}");
}

#[test]
fn plane_slack_yields_by_at_most_its_limit() {
    let p_start = tip(&Q_HOME);
    let n = Vector3::z();
    let p0 = p_start - 0.04 * n;
    let (margin, limit) = (0.02, 0.01);
    let run = |cost: f64| {
        let mut plane = Plane::new("tip", n, p0)
            .unwrap()
            .with_margin(margin)
            .unwrap()
            .with_slack(cost, limit)
            .unwrap();
        let mut track = TrackPoint::new("tip", p_start - 0.3 * n, 0.2);
        let mut vel = speed_limits();
        let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
        let mut fx: [&mut dyn Fixture; 3] = [&mut track, &mut plane, &mut vel];
        sim.init(&mut fx);
        let (mut min_d, mut e_max, mut s_max) = (f64::INFINITY, 0.0f64, 0.0f64);
        let mut last = 0.0;
        for _ in 0..600 {
            let st = sim.step(&mut fx);
            let slack = st.z[7];
            assert!(slack >= -1e-9 && slack <= limit + 1e-9, "slack {slack}");
            s_max = s_max.max(slack);
            e_max = e_max.max(st.error.norm());
            last = n.dot(&(st.p - p0));
            min_d = min_d.min(last);
        }
        // gain 1: distance >= margin - limit - e_max.
        assert!(
            min_d >= margin - limit - e_max - 1e-9,
            "min distance {min_d}"
        );
        (last, s_max)
    };
    // A cheap slack is used up to its limit: the boundary yields by the limit, no more.
    let (cheap, s_cheap) = run(1e-3);
    assert!((cheap - (margin - limit)).abs() < 1e-3, "cheap: {cheap}");
    assert!(s_cheap > 0.99 * limit);
    // An expensive slack barely yields.
    let (dear, s_dear) = run(1e3);
    eprintln!(
        "plane slack: cheap final {cheap:.6} (slack {s_cheap:.2e}), dear final {dear:.6} (slack {s_dear:.2e})"
    );
    assert!(dear > margin - 0.1 * limit, "expensive: {dear}");
    assert!(s_dear < 0.1 * limit);
}

#[test]
fn polytope_is_never_left() {
    let p = tip(&Q_HOME);
    let lo = p - Vector3::new(0.1, 0.1, 0.1);
    let hi = p + Vector3::new(0.1, 0.15, 0.05);
    let (margin, gain) = (0.005, 0.7);
    let mut poly = Polytope::aabb("tip", lo, hi)
        .unwrap()
        .with_margin(margin)
        .unwrap()
        .with_gain(gain)
        .unwrap();
    let mut track = TrackPoint::new("tip", p + Vector3::new(0.3, 0.3, 0.3), 0.2);
    let mut vel = speed_limits();
    let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
    let mut fx: [&mut dyn Fixture; 3] = [&mut track, &mut poly, &mut vel];
    sim.init(&mut fx);
    let probe = Polytope::aabb("tip", lo, hi).unwrap();
    let (mut min_depth, mut e_max, mut last) = (f64::INFINITY, 0.0f64, 0.0);
    for _ in 0..1000 {
        let st = sim.step(&mut fx);
        e_max = e_max.max(st.error.norm());
        last = probe.depth(&st.p);
        min_depth = min_depth.min(last);
    }
    eprintln!("polytope: min depth {min_depth:.6} (margin {margin}), max |e| {e_max:.2e}");
    assert!(e_max < 1e-3);
    assert!(
        min_depth >= margin - e_max / gain - 1e-9,
        "min depth {min_depth}"
    );
    assert!(min_depth > 0.0);
    // It ends in the corner nearest the target, on the margins.
    assert!((last - margin).abs() < 1e-3, "final depth {last}");
    let p_end = sim
        .arm
        .state
        .kinematics(sim.arm.state.kinematics_id("tip").unwrap())
        .position();
    assert!(
        (p_end - (hi - Vector3::repeat(margin))).norm() < 3e-3,
        "{p_end}"
    );
}

#[test]
fn forbidden_ball_is_never_entered() {
    let p = tip(&Q_HOME);
    let dir = Vector3::new(0.0, 1.0, -0.3).normalize();
    let side = dir.cross(&Vector3::z()).normalize();
    let c = p + 0.12 * dir + 0.015 * side;
    let (radius, margin, gain) = (0.04, 0.005, 0.5);
    let mut ball = Sphere::outside("tip", c, radius)
        .unwrap()
        .with_margin(margin)
        .unwrap()
        .with_gain(gain)
        .unwrap();
    let mut track = TrackPoint::new("tip", p + 0.3 * dir, 0.2);
    let mut vel = speed_limits();
    // Without the fixture the tracked path runs through the ball.
    {
        let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
        let mut fx: [&mut dyn Fixture; 2] = [&mut track, &mut vel];
        sim.init(&mut fx);
        let free_min = (0..300)
            .map(|_| (sim.step(&mut fx).p - c).norm() - radius)
            .fold(f64::INFINITY, f64::min);
        assert!(free_min < -0.01, "the path misses the ball: {free_min}");
    }
    let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
    let mut fx: [&mut dyn Fixture; 3] = [&mut track, &mut ball, &mut vel];
    sim.init(&mut fx);
    let (mut min_c, mut e_max, mut binding) = (f64::INFINITY, 0.0f64, 0);
    for _ in 0..1000 {
        let st = sim.step(&mut fx);
        e_max = e_max.max(st.error.norm());
        // The row: u . J_p dq >= -gain (rho - r - margin); count the cycles it binds.
        let rel = st.p_before - c;
        let rho = rel.norm();
        let lhs = (rel / rho).dot(&st.predicted);
        let rhs = -gain * (rho - radius - margin);
        assert!(lhs >= rhs - 1e-9);
        if lhs - rhs < 1e-7 {
            binding += 1;
        }
        min_c = min_c.min((st.p - c).norm() - radius);
    }
    eprintln!(
        "ball: min clearance {min_c:.6} (margin {margin}), max |e| {e_max:.2e}, binding {binding}"
    );
    assert!(e_max < 1e-3);
    assert!(
        min_c >= margin - e_max / gain - 1e-9,
        "min clearance {min_c}"
    );
    assert!(min_c > 0.0);
    // The tip did meet the ball and slid along it.
    assert!(binding >= 5, "the row bound in {binding} cycles only");
}

#[test]
fn spherical_workspace_is_never_left() {
    let p = tip(&Q_HOME);
    let c = p + Vector3::new(0.02, 0.0, 0.0);
    let (radius, margin, gain) = (0.1, 0.01, 0.8);
    let mut ws = Sphere::inside("tip", c, radius)
        .unwrap()
        .with_margin(margin)
        .unwrap()
        .with_gain(gain)
        .unwrap();
    let mut track = TrackPoint::new("tip", c + Vector3::new(0.1, 0.25, 0.2), 0.2);
    let mut vel = speed_limits();
    let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
    let mut fx: [&mut dyn Fixture; 3] = [&mut track, &mut ws, &mut vel];
    sim.init(&mut fx);
    let (mut min_c, mut tol, mut last) = (f64::INFINITY, 0.0f64, 0.0);
    for _ in 0..1000 {
        let st = sim.step(&mut fx);
        // The documented per-step error inside: |e| + |D_t|^2 / (2 rho).
        let rel = st.p_before - c;
        let rho = rel.norm();
        let u = rel / rho;
        let d_t = st.predicted - u * u.dot(&st.predicted);
        tol = tol.max(st.error.norm() + d_t.norm_squared() / (2.0 * rho));
        last = radius - (st.p - c).norm();
        min_c = min_c.min(last);
    }
    // The bound is the worst cycle's (fast tangential motion far from the wall counts too): a few mm here.
    eprintln!("inside sphere: min clearance {min_c:.6} (margin {margin}), bound {tol:.2e}");
    assert!(tol < 1e-2, "tolerance {tol}");
    assert!(
        min_c >= margin - tol / gain - 1e-9,
        "min clearance {min_c}, tol {tol}"
    );
    assert!(min_c > 0.0);
    assert!((last - margin).abs() < 1e-3, "final clearance {last}");
}

#[test]
fn cartesian_limits_bound_the_motion_and_the_position() {
    let p = tip(&Q_HOME);
    let step = 0.2; // m/s on each linear axis
    let lo = p - Vector3::new(0.05, 0.05, 0.05);
    let hi = p + Vector3::new(0.08, 0.05, f64::INFINITY);
    let gain = 0.6;
    let mut lim = CartesianLimits::new("tip")
        .with_motion_box(&[0, 1, 2], &[-step; 3], &[step; 3])
        .unwrap()
        .per_second()
        .with_position_box(lo, hi)
        .unwrap()
        .with_gain(gain)
        .unwrap();
    let mut track = TrackPoint::new("tip", p + Vector3::new(0.3, 0.2, 0.1), 0.5);
    let mut vel = speed_limits();
    let mut sim = Sim::new(&Q_HOME, Mode::JointVelocity);
    let mut fx: [&mut dyn Fixture; 3] = [&mut track, &mut lim, &mut vel];
    sim.init(&mut fx);
    let (mut e_max, mut fastest, mut worst) = (0.0f64, 0.0f64, f64::INFINITY);
    let mut last = p;
    for _ in 0..800 {
        let st = sim.step(&mut fx);
        e_max = e_max.max(st.error.norm());
        for a in 0..3 {
            assert!(
                st.predicted[a].abs() <= step * DT + 1e-9,
                "{}",
                st.predicted[a]
            );
            fastest = fastest.max(st.predicted[a].abs());
        }
        worst = worst.min((st.p.x - lo.x).min(hi.x - st.p.x));
        worst = worst.min((st.p.y - lo.y).min(hi.y - st.p.y));
        worst = worst.min(st.p.z - lo.z);
        last = st.p;
    }
    eprintln!(
        "cartesian: worst box distance {worst:.2e}, fastest {fastest:.6}, max |e| {e_max:.2e}"
    );
    assert!(e_max < 1e-3);
    assert!(
        fastest > 0.99 * step * DT,
        "the motion box never bound: {fastest}"
    );
    assert!(worst >= -e_max / gain - 1e-9, "left the box by {worst}");
    // It ends on the box's x and y faces nearest the target.
    assert!(
        (last.x - hi.x).abs() < 1e-3 && (last.y - hi.y).abs() < 1e-3,
        "{last}"
    );
}

#[test]
fn joints_driven_at_their_limits_stay_within() {
    let lower: Vec<f64> = Q_HOME.iter().map(|q| q - 0.3).collect();
    let upper: Vec<f64> = Q_HOME.iter().map(|q| q + 0.3).collect();
    let margin = 0.02;
    let mut target = Q_HOME;
    for j in 0..7 {
        target[j] += if j % 2 == 0 { 0.8 } else { -0.8 };
    }
    let mut jl = JointLimits::new("arm", &lower, &upper)
        .unwrap()
        .with_margin(margin)
        .unwrap();
    let mut track = TrackJoints::new(target, 0.2);
    let mut vel = speed_limits();
    let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
    let mut fx: [&mut dyn Fixture; 3] = [&mut track, &mut jl, &mut vel];
    sim.init(&mut fx);
    for _ in 0..300 {
        sim.step(&mut fx);
        let q = sim.arm.q();
        for j in 0..7 {
            assert!(q[j] >= lower[j] + margin - 1e-9 && q[j] <= upper[j] - margin + 1e-9);
        }
    }
    let q = sim.arm.q();
    for j in 0..7 {
        let limit = if j % 2 == 0 {
            upper[j] - margin
        } else {
            lower[j] + margin
        };
        assert!(
            (q[j] - limit).abs() < 1e-6,
            "joint {j}: {} vs {limit}",
            q[j]
        );
    }
}

#[test]
fn joint_limit_slacks_yield_by_at_most_their_limits_on_both_sides() {
    // With upstream's mis-indexed slacks the upper limits were unenforced; here each row's own slack lets
    // it yield by its own limit only.
    let lower: Vec<f64> = Q_HOME.iter().map(|q| q - 0.3).collect();
    let upper: Vec<f64> = Q_HOME.iter().map(|q| q + 0.3).collect();
    let margin = 0.02;
    let mut target = Q_HOME;
    for j in 0..7 {
        target[j] += if j % 2 == 0 { 0.8 } else { -0.8 };
    }
    let limits: Vec<f64> = (0..14).map(|r| 0.01 + 0.002 * r as f64).collect();
    let run = |cost: f64| {
        let mut jl = JointLimits::new("arm", &lower, &upper)
            .unwrap()
            .with_margin(margin)
            .unwrap()
            .with_slacks(&[cost; 14], &limits)
            .unwrap();
        let mut track = TrackJoints::new(target, 0.2);
        let mut vel = speed_limits();
        let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
        let mut fx: [&mut dyn Fixture; 3] = [&mut track, &mut jl, &mut vel];
        sim.init(&mut fx);
        // (1e-7: past its slack's limit a row's recovery slack yields by about G p^2 / c^2, G the
        // objective's pull, p the push-out and c its cost: here about 1e-8 rad, not accumulating.)
        for _ in 0..300 {
            let st = sim.step(&mut fx);
            let q = sim.arm.q();
            for j in 0..7 {
                assert!(
                    q[j] >= lower[j] + margin - limits[2 * j] - 1e-7,
                    "joint {j} low"
                );
                assert!(
                    q[j] <= upper[j] - margin + limits[2 * j + 1] + 1e-7,
                    "joint {j} high"
                );
            }
            for r in 0..14 {
                assert!(st.z[7 + r] >= -1e-9 && st.z[7 + r] <= limits[r] + 1e-9);
            }
        }
        sim.arm.q()
    };
    let q = run(1e-3);
    for j in 0..7 {
        // A cheap slack is used up: the joint sits its own slack's limit past the limit.
        let want = if j % 2 == 0 {
            upper[j] - margin + limits[2 * j + 1]
        } else {
            lower[j] + margin - limits[2 * j]
        };
        assert!((q[j] - want).abs() < 1e-4, "joint {j}: {} vs {want}", q[j]);
    }
    let q = run(1e3);
    for j in 0..7 {
        let edge = if j % 2 == 0 {
            upper[j] - margin
        } else {
            lower[j] + margin
        };
        assert!((q[j] - edge).abs() < 1e-4, "expensive slack, joint {j}");
    }
}

#[test]
fn joint_decelerates_and_stops_at_its_limit() {
    let (a_max, margin) = (5.0, 0.01);
    let lower = [-2.8; 7];
    let mut upper = [2.8; 7];
    upper[3] = -1.2;
    let mut acc = JointAccelerationLimits::new("arm", &[a_max; 7], &lower, &upper)
        .unwrap()
        .with_margin(margin)
        .unwrap();
    let mut target = Q_HOME;
    target[3] = 0.0; // beyond the upper limit
    let mut track = TrackJoints::new(target, 0.5);
    let mut vel = speed_limits();
    let mut sim = Sim::new(&Q_HOME, Mode::JointVelocity);
    let mut fx: [&mut dyn Fixture; 3] = [&mut track, &mut acc, &mut vel];
    sim.init(&mut fx);
    let limit = upper[3] - margin;
    let (mut v_prev, mut q_prev, mut v_peak) = ([0.0; 7], Q_HOME[3], 0.0f64);
    let mut stopped_at = None;
    for k in 0..400 {
        let st = sim.step(&mut fx);
        let q = sim.arm.q();
        for j in 0..7 {
            let v = st.dq[j] / DT;
            // The speed limit (1 rad/s, JointVelocityLimits) holds too.
            assert!(v.abs() <= 1.0 + 1e-8, "joint {j} speed {v}");
            assert!(
                (v - v_prev[j]).abs() <= a_max * DT + 1e-8,
                "joint {j} cycle {k}"
            );
            v_prev[j] = v;
        }
        assert!(q[3] <= limit + 1e-9, "crossed: {} > {limit}", q[3]);
        // Monotone approach: no oscillation at the limit.
        assert!(q[3] >= q_prev - 1e-9, "moved back at cycle {k}");
        q_prev = q[3];
        v_peak = v_peak.max(v_prev[3]);
        if stopped_at.is_none() && (q[3] - limit).abs() < 1e-6 && v_prev[3].abs() < 1e-6 {
            stopped_at = Some(k);
        }
    }
    assert!(v_peak > 0.9, "never got going: {v_peak}");
    let k = stopped_at.expect("never stopped on the limit");
    eprintln!("acceleration: peak {v_peak:.4} rad/s, on the limit with v = 0 at cycle {k}");
    assert!(k < 300, "took {k} cycles");
    assert!(v_prev[3].abs() < 1e-6);
    assert!((sim.arm.q()[3] - limit).abs() < 1e-6);
}

#[test]
fn velocity_mode_moves_like_increment_mode() {
    // Every cycle the same state is solved in both modes: x_vel dt must equal x_inc (and the slacks agree).
    let p_start = tip(&Q_HOME);
    let mut plane = Plane::new(
        "tip",
        Vector3::new(0.0, -0.3, 1.0),
        p_start - Vector3::new(0.0, 0.0, 0.03),
    )
    .unwrap()
    .with_gain(0.5)
    .unwrap()
    .with_slack(1.0, 0.005)
    .unwrap();
    let mut jl =
        JointLimits::new("arm", &[-2.8; 7], &[2.8, 2.8, 2.8, -1.9, 2.8, 2.8, 2.8]).unwrap();
    let mut box_lim = CartesianLimits::new("tip")
        .with_motion_box(&[0, 1, 2], &[-0.3; 3], &[0.3; 3])
        .unwrap()
        .per_second();
    let mut track = TrackPoint::new("tip", p_start - Vector3::new(0.1, -0.1, 0.2), 0.2);
    let mut vel = speed_limits();
    let mut sim = Sim::new(&Q_HOME, Mode::JointIncrement);
    let mut fx: [&mut dyn Fixture; 5] = [&mut track, &mut plane, &mut jl, &mut box_lim, &mut vel];
    sim.init(&mut fx);
    let mut opt_vel = ControlOptimizer::new(7);
    let (mut moved, mut slack_used) = (0.0f64, 0.0f64);
    for _ in 0..200 {
        let ctx = Context {
            state: &sim.arm.state,
            mode: Mode::JointVelocity,
            dt: DT,
        };
        let z_vel = cycle(&mut opt_vel, &mut fx, &ctx);
        let st = sim.step(&mut fx);
        for j in 0..7 {
            // Exact with the native solver; an interior-point solver is accurate to ~1e-7 here.
            assert!(
                (st.dq[j] - z_vel[j] * DT).abs() < tolerance(1e-10, 1e-6),
                "{} vs {}",
                st.dq[j],
                z_vel[j] * DT
            );
            moved = moved.max(st.dq[j].abs());
        }
        // With an interior-point solver an inactive slack is only determined to ~1e-6 (its cost term is
        // ~1e-12).
        assert!(
            (st.z[7] - z_vel[7]).abs() < tolerance(1e-10, 1e-5),
            "slack {} vs {}",
            st.z[7],
            z_vel[7]
        );
        slack_used = slack_used.max(st.z[7]);
    }
    assert!(moved > 1e-3);
    assert!(
        slack_used > 1e-3,
        "the plane's slack never acted: {slack_used}"
    );
}
