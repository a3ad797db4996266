//! Closed loops of the limit fixtures on the simulated 7-joint arm: a tracking objective drives the tool tip
//! (or the joints) against the Cartesian and joint limits for many cycles, q += dq every cycle; the limits
//! hold to the tolerance their docs state, slacks yield by at most their limits, a joint decelerates and
//! stops at its limit, and the two modes move alike.
mod support;

use support::arm::Q_HOME;
use support::closed_loop::{DT, Sim, cycle, speed_limits, tolerance};
use support::damper_rows::tip;
use support::objectives::{TrackJoints, TrackPoint};

use nalgebra::Vector3;
use nmr_control_optimizer::ControlOptimizer;
use saw_controllers::fixtures::CartesianLimits;
use saw_controllers::fixtures::JointAccelerationLimits;
use saw_controllers::fixtures::JointLimits;
use saw_controllers::fixtures::Plane;
use saw_controllers::{Context, Fixture, Mode};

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
            .with_row_slacks(&[cost; 14], &limits)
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
        let ctx = Context::new(&sim.arm.state, Mode::JointVelocity, DT);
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
