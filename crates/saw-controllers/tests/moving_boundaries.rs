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

mod mesh_shapes;

#[path = "support/counting.rs"]
mod counting;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use saw_controllers::fixtures::kit::{Attached, FrameVelocity};
use saw_controllers::fixtures::{
    CartesianLimits, CartesianRows, Cone, Cylinder, Damping, Follow, JointVelocityLimits,
    MeshForbiddenRegion, Plane, Polytope, Rcm, Sphere,
};
use saw_controllers::{Controller, Fixture, JointState, Kinematics, Mode, State};

#[global_allocator]
static GLOBAL: counting::Counting = counting::Counting;

/// The recovery rate given to every inner fixture (m/s, rad/s for the cone): above the boundary's
/// approach speed, as the wrapper's doc requires.
const RATE: f64 = 0.1;
/// The joint velocity limits (m/s, rad/s per joint).
const V_MAX: f64 = 2.0;
/// Duration of each run (s).
const DURATION: f64 = 0.4;

/// How the frame moves.
#[derive(Debug, Clone, Copy)]
enum Motion {
    /// Translation at this velocity (m/s).
    Translate(Vector3<f64>),
    /// Rotation at `rate` rad/s about `axis` through `point`.
    Rotate {
        point: Vector3<f64>,
        axis: Vector3<f64>,
        rate: f64,
    },
}

impl Motion {
    /// The frame at time t (it starts at the identity).
    fn frame_at(&self, t: f64) -> Isometry3<f64> {
        match *self {
            Motion::Translate(v) => Isometry3::translation(v.x * t, v.y * t, v.z * t),
            Motion::Rotate { point, axis, rate } => {
                let c = Translation3::from(point);
                c * UnitQuaternion::from_scaled_axis(axis.normalize() * rate * t) * c.inverse()
            }
        }
    }
}

/// The clearance of a tool pose in frame coordinates (positive allowed).
type Clearance = Box<dyn Fn(&Isometry3<f64>) -> f64>;

/// One fixture's scenario: the inner fixture (geometry in frame coordinates, which equal the base's at
/// t = 0), the tool's start, the target the tool is pushed to, the two motions, the clearance of a tool
/// pose in frame coordinates (positive allowed, metres or radians) and the fixed boundary's tolerance.
struct Case {
    name: &'static str,
    make: fn() -> Box<dyn Fixture>,
    tool: Isometry3<f64>,
    target: Isometry3<f64>,
    rows: CartesianRows,
    motions: [Motion; 2],
    clearance: Clearance,
    tolerance: fn(f64) -> f64,
}

/// The free body under a controller: the tool "tool" (J = I), the frame "anatomy", Follow "target",
/// Damping, the attached fixture "region" and joint velocity limits.
struct Rig {
    c: Controller,
    tool: Isometry3<f64>,
    dt: f64,
}

impl Rig {
    fn new(
        case: &Case,
        dt: f64,
        mode: Mode,
        max_frame_speed: Option<(f64, f64)>,
        twist: bool,
    ) -> Self {
        let mut attached = Attached::new((case.make)(), "anatomy");
        if twist {
            attached = attached.with_frame_velocity(FrameVelocity::Twist);
        }
        if let Some((v, w)) = max_frame_speed {
            attached = attached.with_max_frame_speed(v, w).unwrap();
        }
        Self::with_region(case, dt, mode, Box::new(attached))
    }

    /// The rig with `region` as the fixture "region" (not wrapped).
    fn with_region(case: &Case, dt: f64, mode: Mode, region: Box<dyn Fixture>) -> Self {
        let mut s = State::new();
        s.add_joint_state(JointState::new("body", 6)).unwrap();
        let mut k = Kinematics::new("tool", "body", 6);
        k.frame = case.tool;
        for i in 0..6 {
            k.jacobian[(i, i)] = 1.0;
        }
        s.add_kinematics(k).unwrap();
        s.add_kinematics(Kinematics::new("anatomy", "body", 6))
            .unwrap();
        let mut c = Controller::new(6, mode, s);
        let follow = Follow::to_pose("tool", case.target, case.rows)
            .unwrap()
            .with_max_step(0.1 * dt, 0.5 * dt)
            .unwrap();
        c.add("target", follow).unwrap();
        c.add("damping", Damping::new(6, 0.01).unwrap()).unwrap();
        c.add("region", region).unwrap();
        c.add(
            "speed",
            JointVelocityLimits::new("body", &[V_MAX; 6]).unwrap(),
        )
        .unwrap();
        Rig {
            c,
            tool: case.tool,
            dt,
        }
    }

    /// Writes the frame's twist at time t (velocity of its origin, angular velocity) into the state.
    fn set_twist(&mut self, motion: &Motion, t: f64) {
        let origin = motion.frame_at(t).translation.vector;
        let (v, w) = match *motion {
            Motion::Translate(v) => (v, Vector3::zeros()),
            Motion::Rotate { point, axis, rate } => {
                let w = axis.normalize() * rate;
                (w.cross(&(origin - point)), w)
            }
        };
        let id = self.c.state().kinematics_id("anatomy").unwrap();
        let k = self.c.state_mut().kinematics_mut(id);
        k.linear_velocity = v;
        k.angular_velocity = w;
    }

    fn set_frame(&mut self, frame: Isometry3<f64>) {
        let id = self.c.state().kinematics_id("anatomy").unwrap();
        self.c.state_mut().kinematics_mut(id).frame = frame;
    }

    /// One cycle: panics unless OK; applies the increment; returns the tool's linear and angular speeds.
    fn step(&mut self, what: &str) -> (f64, f64) {
        let cmd = self.c.step(self.dt);
        assert!(cmd.outcome().is_ok(), "{what}: {}", cmd.outcome());
        let dq: Vec<f64> = cmd.joint_increments().collect();
        assert!(dq.iter().all(|v| v.is_finite()), "{what}: {dq:?}");
        let dp = Vector3::new(dq[0], dq[1], dq[2]);
        let dw = Vector3::new(dq[3], dq[4], dq[5]);
        self.tool = Isometry3::from_parts(
            Translation3::from(self.tool.translation.vector + dp),
            UnitQuaternion::from_scaled_axis(dw) * self.tool.rotation,
        );
        let id = self.c.state().kinematics_id("tool").unwrap();
        self.c.state_mut().kinematics_mut(id).frame = self.tool;
        (dp.amax() / self.dt, dw.amax() / self.dt)
    }
}

/// Runs a case with `motion` for `DURATION` (the frame's motion `speed_factor` times the case's for the
/// first `fast_until` seconds, then the case's speed); returns the smallest clearance after a cycle
/// against the frame where it then is, and the largest joint speed.
fn run(
    case: &Case,
    motion: Motion,
    dt: f64,
    mode: Mode,
    max_frame_speed: Option<(f64, f64)>,
) -> (f64, f64) {
    run_with(case, motion, dt, mode, max_frame_speed, false)
}

/// [`run`], with the frame's twist written into the state every cycle and the wrapper told to use it
/// (`twist`), the first cycle then counted too.
fn run_with(
    case: &Case,
    motion: Motion,
    dt: f64,
    mode: Mode,
    max_frame_speed: Option<(f64, f64)>,
    twist: bool,
) -> (f64, f64) {
    let from_first_cycle = twist;
    let mut rig = Rig::new(case, dt, mode, max_frame_speed, twist);
    if twist {
        rig.set_twist(&motion, 0.0);
    }
    let cycles = (DURATION / dt).round() as usize;
    let mut worst = f64::INFINITY;
    let mut fastest: f64 = 0.0;
    for k in 0..cycles {
        let what = format!("{} {motion:?} dt {dt} {mode:?} cycle {k}", case.name);
        let (v, w) = rig.step(&what);
        fastest = fastest.max(v).max(w);
        // The frame where it is at the end of the cycle (the next cycle's sample).
        let frame = motion.frame_at((k + 1) as f64 * dt);
        rig.set_frame(frame);
        if twist {
            rig.set_twist(&motion, (k + 1) as f64 * dt);
        }
        let local = frame.inverse() * rig.tool;
        let clearance = (case.clearance)(&local);
        if std::env::var("MOVING_TRACE").is_ok() && clearance < -1e-8 {
            println!("{what}: {clearance:.3e}");
        }
        // The first cycle has one sample of the frame, nothing to predict from (the frame's own twist,
        // FrameVelocity::Twist, predicts from the first cycle: tested below).
        if k > 0 || from_first_cycle {
            worst = worst.min(clearance);
        }
    }
    (worst, fastest)
}

fn cases() -> Vec<Case> {
    let z = Vector3::z();
    // The wall nearest the tool is at x = 0 (frame coordinates), the tool 5 mm on its allowed side at
    // x = -5 mm, the target 50 mm past the wall; the frame moves the wall toward the tool (-x), by
    // translation or by a rotation of 0.25 rad/s about the z axis through (0, -0.2, 0).
    let tool = Isometry3::translation(-0.005, 0.0, 0.0);
    let target = Isometry3::translation(0.05, 0.0, 0.0);
    let push = [
        Motion::Translate(Vector3::new(-0.05, 0.0, 0.0)),
        Motion::Rotate {
            point: Vector3::new(0.0, -0.2, 0.0),
            axis: z,
            rate: 0.25,
        },
    ];
    let mut cases = vec![
        Case {
            name: "plane",
            make: || {
                Box::new(
                    Plane::new("tool", -Vector3::x(), Vector3::zeros())
                        .unwrap()
                        .with_recovery_rate(RATE)
                        .unwrap(),
                )
            },
            tool,
            target,
            rows: CartesianRows::Linear,
            motions: push,
            clearance: Box::new(|t| -t.translation.vector.x),
            tolerance: |_| 1e-9,
        },
        Case {
            name: "sphere outside",
            make: || {
                Box::new(
                    Sphere::outside("tool", Vector3::new(0.05, 0.0, 0.0), 0.05)
                        .unwrap()
                        .with_recovery_rate(RATE)
                        .unwrap(),
                )
            },
            tool,
            target,
            rows: CartesianRows::Linear,
            motions: push,
            clearance: Box::new(|t| {
                (t.translation.vector - Vector3::new(0.05, 0.0, 0.0)).norm() - 0.05
            }),
            tolerance: |_| 1e-9,
        },
        Case {
            name: "sphere inside",
            make: || {
                Box::new(
                    Sphere::inside("tool", Vector3::new(-0.05, 0.0, 0.0), 0.05)
                        .unwrap()
                        .with_recovery_rate(RATE)
                        .unwrap(),
                )
            },
            tool,
            target,
            rows: CartesianRows::Linear,
            motions: push,
            clearance: Box::new(|t| {
                0.05 - (t.translation.vector - Vector3::new(-0.05, 0.0, 0.0)).norm()
            }),
            // The doc's tangential term |D_t|^2 / (2 rho) (the rotating wall slides along the tool; the
            // tool's step relative to the frame is at most 0.15 m/s dt).
            tolerance: |dt| (0.15 * dt).powi(2) / (2.0 * 0.05),
        },
        Case {
            name: "cylinder outside",
            make: || {
                Box::new(
                    Cylinder::outside("tool", Vector3::new(0.03, 0.0, 0.0), Vector3::z(), 0.03)
                        .unwrap()
                        .with_recovery_rate(RATE)
                        .unwrap(),
                )
            },
            tool,
            target,
            rows: CartesianRows::Linear,
            motions: push,
            clearance: Box::new(|t| {
                let d = t.translation.vector - Vector3::new(0.03, 0.0, 0.0);
                Vector3::new(d.x, d.y, 0.0).norm() - 0.03
            }),
            tolerance: |_| 1e-9,
        },
        Case {
            name: "cylinder inside",
            make: || {
                Box::new(
                    Cylinder::inside("tool", Vector3::new(-0.03, 0.0, 0.0), Vector3::z(), 0.03, 8)
                        .unwrap()
                        .with_recovery_rate(RATE)
                        .unwrap(),
                )
            },
            tool,
            target,
            rows: CartesianRows::Linear,
            motions: push,
            clearance: Box::new(|t| {
                let d = t.translation.vector - Vector3::new(-0.03, 0.0, 0.0);
                0.03 - Vector3::new(d.x, d.y, 0.0).norm()
            }),
            // The doc's tangential term, as for the sphere.
            tolerance: |dt| (0.15 * dt).powi(2) / (2.0 * 0.03),
        },
        Case {
            name: "polytope",
            make: || {
                Box::new(
                    Polytope::aabb(
                        "tool",
                        Vector3::new(-0.1, -0.1, -0.1),
                        Vector3::new(0.0, 0.1, 0.1),
                    )
                    .unwrap()
                    .with_recovery_rate(RATE)
                    .unwrap(),
                )
            },
            tool,
            target,
            rows: CartesianRows::Linear,
            motions: push,
            clearance: Box::new(|t| -t.translation.vector.x),
            tolerance: |_| 1e-9,
        },
        Case {
            name: "cartesian position box",
            make: || {
                Box::new(
                    CartesianLimits::new("tool")
                        .with_position_box(
                            Vector3::new(-0.1, -0.1, -0.1),
                            Vector3::new(0.0, 0.1, 0.1),
                        )
                        .unwrap()
                        .with_recovery_rate(RATE)
                        .unwrap(),
                )
            },
            tool,
            target,
            rows: CartesianRows::Linear,
            motions: push,
            clearance: Box::new(|t| -t.translation.vector.x),
            tolerance: |_| 1e-9,
        },
    ];
    // The L-prism (from tests/mesh_shapes: the L in x-z over y in [-0.05, 0.05]): the tool is pushed into
    // its concave edge (x = z = 0.03), which the frame carries toward the tool (+x +z).
    let l_prism = || {
        let (v, t) = mesh_shapes::extrude(&mesh_shapes::L_POLYGON, 0.05);
        MeshForbiddenRegion::new("tool", &v, &t, 0.02)
            .unwrap()
            .with_recovery_rate(RATE)
            .unwrap()
    };
    let reference = l_prism();
    cases.push(Case {
        name: "mesh L-prism",
        make: || {
            let (v, t) = mesh_shapes::extrude(&mesh_shapes::L_POLYGON, 0.05);
            Box::new(
                MeshForbiddenRegion::new("tool", &v, &t, 0.02)
                    .unwrap()
                    .with_recovery_rate(RATE)
                    .unwrap(),
            )
        },
        tool: Isometry3::translation(0.045, 0.0, 0.045),
        target: Isometry3::translation(0.0, 0.0, 0.0),
        rows: CartesianRows::Linear,
        motions: [
            Motion::Translate(Vector3::new(1.0, 0.0, 1.0) * (0.05 / 2f64.sqrt())),
            Motion::Rotate {
                point: Vector3::new(0.03 + 0.2 / 2f64.sqrt(), 0.0, 0.03 - 0.2 / 2f64.sqrt()),
                axis: Vector3::y(),
                rate: 0.25,
            },
        ],
        clearance: Box::new(move |t| reference.signed_distance(&t.translation.vector)),
        tolerance: |_| 1e-9,
    });
    // The cone: the tool's z axis within 0.3 rad of the frame's direction, tilted 0.25 rad toward +x
    // about y: the tool (axis z) starts 0.05 rad inside; the frame rotates about y (through an
    // off-centre point) so that the cone leaves the tool's axis behind, and the target turns the tool
    // away from the direction.
    let direction = UnitQuaternion::from_scaled_axis(Vector3::y() * 0.25) * z;
    cases.push(Case {
        name: "cone",
        make: || {
            let direction = UnitQuaternion::from_scaled_axis(Vector3::y() * 0.25) * Vector3::z();
            Box::new(
                Cone::new("tool", Vector3::z(), direction, 0.3)
                    .unwrap()
                    .with_recovery_rate(1.0)
                    .unwrap(),
            )
        },
        tool: Isometry3::identity(),
        target: Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_scaled_axis(Vector3::y() * -0.3),
        ),
        rows: CartesianRows::Angular,
        motions: [
            // A translation does not move a cone of directions: the tool stays still, inside.
            Motion::Translate(Vector3::new(-0.05, 0.0, 0.0)),
            Motion::Rotate {
                point: Vector3::new(0.0, 0.0, -0.2),
                axis: Vector3::y(),
                rate: 0.25,
            },
        ],
        clearance: Box::new(move |t| 0.3 - (t.rotation * Vector3::z()).angle(&direction)),
        // The rotation's second-order term (the body turns by exp(w), not by w).
        tolerance: |_| 1e-7,
    });
    // The RCM: the shaft (tool z) through the tip must pass within 2 mm of the centre 0.1 m up it; the
    // target pushes the tip +x, the frame carries the centre -x.
    let centre = Vector3::new(0.0, 0.0, 0.1);
    cases.push(Case {
        name: "rcm",
        make: || {
            Box::new(
                Rcm::new("tool", Vector3::z(), Vector3::new(0.0, 0.0, 0.1), 16, 0.002)
                    .unwrap()
                    .with_recovery_rate(RATE)
                    .unwrap(),
            )
        },
        tool: Isometry3::identity(),
        target: Isometry3::translation(0.05, 0.0, 0.0),
        rows: CartesianRows::Linear,
        motions: [
            Motion::Translate(Vector3::new(-0.05, 0.0, 0.0)),
            Motion::Rotate {
                point: Vector3::new(0.0, -0.2, 0.1),
                axis: z,
                rate: 0.25,
            },
        ],
        clearance: Box::new(move |t| {
            let tip = t.translation.vector;
            let shaft = t.rotation * Vector3::z();
            let d = centre - tip;
            0.002 - (d - shaft * shaft.dot(&d)).norm()
        }),
        // The shaft's rotation moves the offset by |c - p_t| phi^2 / 2 (the fixture's doc).
        tolerance: |_| 2e-5,
    });
    cases
}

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
                    if std::env::var("MOVING_REPORT").is_ok() {
                        continue;
                    }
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
                    if std::env::var("MOVING_REPORT").is_ok() {
                        continue;
                    }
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
/// than the inner fixture's recovery rate (0.1 m/s): the tool follows at the recovery rate, so it gets
/// inside by at most (0.5 - 0.1) m/s times the 40 ms; the recovery rule then pushes it out at that rate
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
            let cycles = (0.5 / dt) as usize;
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
            .unwrap()
            .with_recovery_rate(RATE)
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
