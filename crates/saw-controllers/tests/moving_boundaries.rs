//! Moving boundaries (issue 16 §1.5): every region fixture on a moving frame through the kit's
//! [`Attached`] wrapper, in closed loop through the Controller with a free-flying body (six joints: the
//! tool's translation and rotation vector in the base frame, J = I), a Follow target pushing the tool into
//! the boundary and joint velocity limits, at 1 ms and 20 ms, in both modes. The frame translates at
//! 50 mm/s into the tool, or rotates about an off-centre axis (its boundary near the tool then moves at
//! about 50 mm/s). With the prediction the tool is never past the moving boundary by more than the fixed
//! boundary's tolerance; without it (max frame speed zero) it is crossed by about v dt.
//!
//! The clearance is measured independently of the fixtures: the tool's pose seen from the frame where it
//! is after the cycle, against the geometry written out here.

mod support;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use saw_controllers::fixtures::kit::{ANGULAR_RECOVERY_RATE, Attached};
use saw_controllers::fixtures::{Plane, Sphere};
use saw_controllers::{Fixture, Mode};
use support::counting;
use support::moving_frames::{Case, DURATION, Motion, RATE, Rig, V_MAX, cases, run, run_with};

#[global_allocator]
static GLOBAL: counting::Counting = counting::Counting;

const DTS: [f64; 2] = [0.001, 0.02];
const MODES: [Mode; 2] = [Mode::JointIncrement, Mode::JointVelocity];

/// With the prediction: status OK every cycle, never past the moving boundary by more than the fixed
/// boundary's tolerance, joint speeds within the limits.
#[test]
fn every_region_fixture_holds_a_moving_boundary() {
    for case in cases() {
        for motion in case.motions {
            for dt in DTS {
                for mode in MODES {
                    if is_mesh_rotation(&case, &motion) {
                        continue; // See mesh_on_a_rotating_frame_is_held_in_part.
                    }
                    let (worst, fastest) = run(&case, motion, dt, mode, None);
                    println!(
                        "{} {motion:?} dt {dt} {mode:?}: worst clearance {worst:.3e}",
                        case.name
                    );
                    assert!(
                        worst >= -(case.tolerance)(dt),
                        "{} {motion:?} dt {dt} {mode:?}: {worst:.3e} past the moving boundary",
                        case.name
                    );
                    assert!(fastest <= V_MAX * (1.0 + 1e-9), "{}: {fastest}", case.name);
                }
            }
        }
    }
}

/// Without the prediction (max frame speed zero) the same runs cross the moving boundary by about the
/// frame's motion over a cycle: the test above fails without the wrapper's prediction.
#[test]
fn without_prediction_the_moving_boundary_is_crossed() {
    for case in cases() {
        for motion in case.motions {
            if case.name == "cone" && matches!(motion, Motion::Translate(_)) {
                continue; // Nothing moves.
            }
            for dt in DTS {
                for mode in MODES {
                    let (worst, _) = run(&case, motion, dt, mode, Some((0.0, 0.0)));
                    println!(
                        "{} {motion:?} dt {dt} {mode:?}: without prediction {worst:.3e}",
                        case.name
                    );
                    // About v dt for the walls (0.05 m/s), w dt for the cone (0.25 rad/s).
                    let crossing = 0.2 * 0.05 * dt;
                    assert!(
                        worst < -crossing,
                        "{} {motion:?} dt {dt} {mode:?}: only {worst:.3e} without prediction",
                        case.name
                    );
                }
            }
        }
    }
}

/// The L-prism's concave edge on a rotating frame: seen from the predicted frame the point starts each
/// cycle slightly inside the solid (the boundary's own motion), where the mesh fixture writes the exit
/// row and the side rows of the nearest triangle only, not both faces of the edge: the other face is
/// crossed by part of the motion. The prediction halves the crossing; the exact hold waits for the
/// kit's moving-boundary rows (the report of this branch).
fn is_mesh_rotation(case: &Case, motion: &Motion) -> bool {
    case.name == "mesh L-prism" && matches!(motion, Motion::Rotate { .. })
}

#[test]
fn mesh_on_a_rotating_frame_is_held_in_part() {
    let case = cases()
        .into_iter()
        .find(|c| c.name == "mesh L-prism")
        .unwrap();
    let motion = case.motions[1];
    for dt in DTS {
        for mode in MODES {
            let (predicted, _) = run(&case, motion, dt, mode, None);
            let (unpredicted, _) = run(&case, motion, dt, mode, Some((0.0, 0.0)));
            println!("mesh rotating dt {dt} {mode:?}: {predicted:.3e} vs {unpredicted:.3e}");
            assert!(
                predicted > 0.6 * unpredicted && predicted > -0.04 * dt,
                "dt {dt} {mode:?}: {predicted:.3e} with prediction, {unpredicted:.3e} without"
            );
        }
    }
}

/// The frame's own twist (FrameVelocity::Twist) predicts from the first cycle on: counted from cycle 0.
#[test]
fn the_frames_twist_predicts_from_the_first_cycle() {
    for case in cases() {
        if case.name == "mesh L-prism" {
            continue;
        }
        for motion in case.motions {
            for dt in DTS {
                let (worst, _) = run_with(&case, motion, dt, Mode::JointIncrement, None, true);
                assert!(
                    worst >= -(case.tolerance)(dt),
                    "{} {motion:?} dt {dt}: {worst:.3e} past the moving boundary",
                    case.name
                );
            }
        }
    }
}

/// A frame faster than the cap (0.5 m/s for 40 ms, twice the default 0.25 m/s, then at rest) and faster
/// than the inner fixture's recovery rate (the default 0.02 m/s): the tool follows at least at the
/// recovery rate, so it gets inside by at most (0.5 - 0.02) m/s times the 40 ms; the recovery rule then pushes it out at that rate
/// (never deeper, status OK every cycle, joint speeds within the limits) once the frame has stopped.
#[test]
fn a_frame_faster_than_the_cap_is_followed_with_a_bounded_lag() {
    for case in cases() {
        if !matches!(case.name, "plane" | "sphere outside" | "polytope") {
            continue;
        }
        let fast = Motion::Translate(Vector3::new(-0.5, 0.0, 0.0));
        let moving = 0.04;
        for dt in DTS {
            let mut rig = Rig::new(&case, dt, Mode::JointIncrement, None, false);
            // The tool first rests on the boundary.
            for k in 0..(0.1 / dt) as usize {
                rig.step(&format!("{} settle {k}", case.name));
            }
            let mut worst = f64::INFINITY;
            let mut out_again = None;
            let cycles = (1.0 / dt) as usize;
            for k in 0..cycles {
                let what = format!("{} fast dt {dt} cycle {k}", case.name);
                let (v, w) = rig.step(&what);
                assert!(v.max(w) <= V_MAX * (1.0 + 1e-9), "{what}: {v} {w}");
                let t = ((k + 1) as f64 * dt).min(moving);
                let frame = fast.frame_at(t);
                rig.set_frame(frame);
                let clearance = (case.clearance)(&(frame.inverse() * rig.tool));
                worst = worst.min(clearance);
                if (k + 1) as f64 * dt > moving && clearance >= -1e-9 && out_again.is_none() {
                    out_again = Some((k + 1) as f64 * dt);
                }
            }
            // Inside by at most what the push-out (the inner's recovery rate) does not follow of the
            // frame's motion ((0.5 - 0.1) m/s over 40 ms, plus a cycle).
            let bound = (0.5 - RATE) * moving + 0.5 * dt;
            println!(
                "{} dt {dt}: deepest {worst:.3e} (bound {bound:.3e}), out again at {out_again:?} s",
                case.name
            );
            assert!(worst < -1e-4, "{}: the fast frame should get in", case.name);
            assert!(worst >= -bound, "{} dt {dt}: {worst:.3e}", case.name);
            // Out again within depth / rate after the frame stopped (plus two cycles).
            let back = out_again.expect("back out");
            assert!(
                back <= moving + -worst / RATE + 2.0 * dt + 1e-9,
                "{} dt {dt}: out again only at {back} s",
                case.name
            );
        }
    }
}

/// The default recovery rates (0.02 m/s, 0.1 rad/s) are below the boundaries' approach speeds (50 mm/s,
/// 0.25 rad/s for the cone): the frame's own motion does not count against the rate, so the plane, the
/// spheres, the cylinders, the polytope, the cone and the Cartesian box are never past the moving
/// boundary by more than the fixed boundary's tolerance at 1 ms and 20 ms. (With the push-out capped at
/// `rate dt`, the walls gained (speed - rate) dt per cycle on the tool.)
#[test]
fn default_recovery_rates_hold_a_boundary_faster_than_the_rate() {
    const { assert!(RATE < 0.05 && ANGULAR_RECOVERY_RATE < 0.25) };
    let names = [
        "plane",
        "sphere outside",
        "sphere inside",
        "cylinder outside",
        "cylinder inside",
        "polytope",
        "cone",
        "cartesian position box",
    ];
    let mut tested = 0;
    for case in cases().into_iter().filter(|c| names.contains(&c.name)) {
        tested += 1;
        // The frame translating at 50 mm/s into the tool (the cone, which a translation does not move:
        // the frame turning at 0.25 rad/s away from the tool's axis).
        let motion = if case.name == "cone" {
            case.motions[1]
        } else {
            let Motion::Translate(v) = case.motions[0] else {
                panic!("{}: the first motion is the translation", case.name)
            };
            assert!((v.norm() - 0.05).abs() < 1e-12);
            case.motions[0]
        };
        for dt in DTS {
            for mode in MODES {
                let (worst, fastest) = run(&case, motion, dt, mode, None);
                println!(
                    "{} dt {dt} {mode:?} default rates: worst clearance {worst:.3e}",
                    case.name
                );
                assert!(
                    worst >= -(case.tolerance)(dt),
                    "{} dt {dt} {mode:?}: {worst:.3e} past the moving boundary",
                    case.name
                );
                assert!(fastest <= V_MAX * (1.0 + 1e-9), "{}: {fastest}", case.name);
            }
        }
    }
    assert_eq!(tested, names.len());
}

/// A steady cycle with an attached fixture allocates nothing (the private state is updated in place).
#[test]
fn an_attached_fixture_does_not_allocate_in_a_steady_cycle() {
    let case = cases()
        .into_iter()
        .find(|c| c.name == "sphere outside")
        .unwrap();
    let motion = case.motions[1];
    for mode in MODES {
        let dt = 0.001;
        let mut rig = Rig::new(&case, dt, mode, None, false);
        let tool = rig.c.state().kinematics_id("tool").unwrap();
        let anatomy = rig.c.state().kinematics_id("anatomy").unwrap();
        let cycle = |rig: &mut Rig, k: usize| {
            let cmd = rig.c.step(dt);
            assert!(cmd.outcome().is_ok());
            let x = cmd.x();
            let (dp, dw) = (
                Vector3::new(x[0], x[1], x[2]),
                Vector3::new(x[3], x[4], x[5]) * if mode == Mode::JointVelocity { dt } else { 1.0 },
            );
            let dp = if mode == Mode::JointVelocity {
                dp * dt
            } else {
                dp
            };
            rig.tool = Isometry3::from_parts(
                Translation3::from(rig.tool.translation.vector + dp),
                UnitQuaternion::from_scaled_axis(dw) * rig.tool.rotation,
            );
            let frame = motion.frame_at((k + 1) as f64 * dt);
            let state = rig.c.state_mut();
            state.kinematics_mut(tool).frame = rig.tool;
            state.kinematics_mut(anatomy).frame = frame;
        };
        // Warm up (contact reached, recovery slack allocated once), then count.
        for k in 0..200 {
            cycle(&mut rig, k);
        }
        let ((), allocations) = counting::counted(|| {
            for k in 200..400 {
                cycle(&mut rig, k);
            }
        });
        assert_eq!(allocations, 0, "{mode:?}");
    }
}

/// `reads()` is the inner fixture's plus the frame; an unknown name fails `initialize` with an error
/// naming the inner fixture's type and the frame.
#[test]
fn reads_and_errors_name_the_frame_and_the_inner_fixture() {
    let case = cases()
        .into_iter()
        .find(|c| c.name == "sphere outside")
        .unwrap();
    let rig = Rig::new(&case, 0.001, Mode::JointIncrement, None, false);
    let tool = rig.c.state().kinematics_id("tool").unwrap();
    let anatomy = rig.c.state().kinematics_id("anatomy").unwrap();
    // The rig adds the wrapper boxed: its reads through the box are the wrapper's.
    let attached = rig.c.get::<Box<dyn Fixture>>("region").unwrap();
    let reads = attached.reads().kinematics;
    assert!(
        reads.contains(&tool) && reads.contains(&anatomy),
        "{reads:?}"
    );

    let mut c = Rig::new(&case, 0.001, Mode::JointIncrement, None, false).c;
    let sphere = Sphere::outside("tool", Vector3::zeros(), 0.05).unwrap();
    let e = c
        .add("nowhere", Attached::new(sphere, "nowhere"))
        .unwrap_err();
    let message = e.to_string();
    assert!(
        message.contains("Sphere attached to frame \"nowhere\"")
            && matches!(e.innermost(), saw_controllers::Error::UnknownKinematics(n) if n == "nowhere"),
        "{message}"
    );
    let sphere = Sphere::outside("no tool", Vector3::zeros(), 0.05).unwrap();
    let e = c
        .add("no tool", Attached::new(sphere, "anatomy"))
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("Sphere attached to frame \"anatomy\"")
            && matches!(e.innermost(), saw_controllers::Error::UnknownKinematics(n) if n == "no tool"),
        "{e}"
    );
    assert!(
        Attached::new(
            Sphere::outside("tool", Vector3::zeros(), 0.05).unwrap(),
            "anatomy"
        )
        .with_max_frame_speed(-1.0, 0.0)
        .is_err()
    );
}

/// Plane::attached predicts its frame with the kit's FramePrediction (a constant twist) and keeps its own
/// rule on top (the predicted advance added to the damper, clamped to its max frame speed): a plane on a
/// frame rotating about an off-centre axis, its point 0.3 m from the tool, is held to rounding at 1 ms and
/// 20 ms in both modes. (Its earlier extrapolation, n' = 2 n - n_prev, p0' = 2 p0 - p0_prev, held this
/// case as well: this is the regression test of the move, not of a defect.)
#[test]
fn an_attached_plane_on_a_rotating_frame_is_not_crossed() {
    let case = cases().into_iter().find(|c| c.name == "plane").unwrap();
    let motion = case.motions[1];
    for dt in DTS {
        for mode in MODES {
            let plane = Plane::attached(
                "tool",
                "anatomy",
                -Vector3::x(),
                Vector3::new(0.0, 0.3, 0.0),
            )
            .unwrap();
            let mut rig = Rig::with_region(&case, dt, mode, Box::new(plane));
            let mut worst = f64::INFINITY;
            for k in 0..(DURATION / dt).round() as usize {
                rig.step(&format!("attached plane dt {dt} {mode:?} cycle {k}"));
                let frame = motion.frame_at((k + 1) as f64 * dt);
                rig.set_frame(frame);
                if k > 0 {
                    worst = worst.min((case.clearance)(&(frame.inverse() * rig.tool)));
                }
            }
            assert!(
                worst >= -1e-9,
                "dt {dt} {mode:?}: {worst:.3e} under the plane"
            );
        }
    }
}

/// The rows' math: a recovering row's push-out is min(gain (-g), rate dt + U) with U the context's
/// boundary motion in the row's units (linear for the plane's distance, angular for the cone's angle),
/// min(gain (-g), rate dt) without it; the recovery slack's coefficient is the push-out.
#[test]
fn the_boundary_advance_raises_the_push_out_cap_in_the_rows_units() {
    use nmr_control_optimizer::ControlOptimizer;
    use saw_controllers::fixtures::Cone;
    use saw_controllers::fixtures::kit::{BoundaryMotion, CARTESIAN_RECOVERY_RATE};
    use saw_controllers::{Context, JointState, Kinematics, State};

    let dt = 0.02;
    let push_out = |fixture: &mut dyn Fixture, tool: Isometry3<f64>, motion: BoundaryMotion| {
        let mut s = State::new();
        s.add_joint_state(JointState::new("body", 6)).unwrap();
        let mut k = Kinematics::new("tool", "body", 6);
        k.frame = tool;
        for i in 0..6 {
            k.jacobian[(i, i)] = 1.0;
        }
        s.add_kinematics(k).unwrap();
        fixture.initialize(&s).unwrap();
        let mut opt = ControlOptimizer::new(6);
        let ctx = Context::new(&s, Mode::JointIncrement, dt).with_boundary_motion(motion);
        support::tableau::fill(&mut opt, &mut [fixture], &ctx).unwrap();
        let (a, b) = (opt.inequality_matrix(), opt.inequality_vector());
        assert_eq!(
            a[(0, 6)],
            b[0],
            "the recovery slack's coefficient is the push-out"
        );
        b[0]
    };
    let motion = |linear, angular| BoundaryMotion { linear, angular };
    // The plane x <= 0 with the tool 3 mm past it.
    let past = Isometry3::translation(0.003, 0.0, 0.0);
    let plane = || Plane::new("tool", -Vector3::x(), Vector3::zeros()).unwrap();
    let rate_dt = CARTESIAN_RECOVERY_RATE * dt;
    for (m, expected) in [
        (BoundaryMotion::NONE, rate_dt),
        (motion(0.001, 0.0), rate_dt + 0.001),
        (motion(0.005, 0.0), 0.003),
        (motion(0.0, 0.01), rate_dt),
        (motion(f64::NAN, 0.0), rate_dt),
    ] {
        let p = push_out(&mut plane(), past, m);
        assert!(
            (p - expected).abs() < 1e-15,
            "plane {m:?}: {p} vs {expected}"
        );
    }
    // The cone of half-angle 0.3 rad about a direction 0.31 rad from the tool's axis: 0.01 rad past.
    let direction = UnitQuaternion::from_scaled_axis(Vector3::y() * 0.31) * Vector3::z();
    let cone = || Cone::new("tool", Vector3::z(), direction, 0.3).unwrap();
    let rate_dt = ANGULAR_RECOVERY_RATE * dt;
    for (m, expected) in [
        (BoundaryMotion::NONE, rate_dt),
        (motion(0.0, 0.003), rate_dt + 0.003),
        (motion(0.0, 0.05), 0.01),
        (motion(0.01, 0.0), rate_dt),
    ] {
        let p = push_out(&mut cone(), Isometry3::identity(), m);
        assert!(
            (p - expected).abs() < 1e-12,
            "cone {m:?}: {p} vs {expected}"
        );
    }
}
