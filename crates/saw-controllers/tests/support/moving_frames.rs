//! The closed loop of tests/moving_boundaries.rs: a free-flying body (six joints: the tool's translation
//! and rotation vector in the base frame, J = I) under a Controller with a Follow target, Damping, a region
//! fixture on the moving frame "anatomy" and joint velocity limits; the frame's motions; and one scenario
//! per region fixture with an independent clearance of the tool against the geometry written out here.
#![allow(dead_code)]

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use saw_controllers::fixtures::kit::{Attached, CARTESIAN_RECOVERY_RATE, FrameVelocity};
use saw_controllers::fixtures::{
    CartesianLimits, CartesianRows, Cone, Cylinder, Damping, Follow, JointVelocityLimits,
    MeshForbiddenRegion, Plane, Polytope, Rcm, Sphere,
};
use saw_controllers::{Controller, Fixture, JointState, Kinematics, Mode, State};

use super::mesh_shapes;

/// The recovery rate of every inner fixture: the default (m/s; the cone's is the angular default), below
/// the boundary's approach speed (the frame's motion does not count against it).
pub const RATE: f64 = CARTESIAN_RECOVERY_RATE;
/// The joint velocity limits (m/s, rad/s per joint).
pub const V_MAX: f64 = 2.0;
/// Duration of each run (s).
pub const DURATION: f64 = 0.4;

/// How the frame moves.
#[derive(Debug, Clone, Copy)]
pub enum Motion {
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
    pub fn frame_at(&self, t: f64) -> Isometry3<f64> {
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
pub type Clearance = Box<dyn Fn(&Isometry3<f64>) -> f64>;

/// One fixture's scenario: the inner fixture (geometry in frame coordinates, which equal the base's at
/// t = 0), the tool's start, the target the tool is pushed to, the two motions, the clearance of a tool
/// pose in frame coordinates (positive allowed, metres or radians) and the fixed boundary's tolerance.
pub struct Case {
    pub name: &'static str,
    pub make: fn() -> Box<dyn Fixture>,
    pub tool: Isometry3<f64>,
    pub target: Isometry3<f64>,
    pub rows: CartesianRows,
    pub motions: [Motion; 2],
    pub clearance: Clearance,
    pub tolerance: fn(f64) -> f64,
}

/// The free body under a controller: the tool "tool" (J = I), the frame "anatomy", Follow "target",
/// Damping, the attached fixture "region" and joint velocity limits.
pub struct Rig {
    pub c: Controller,
    pub tool: Isometry3<f64>,
    pub dt: f64,
}

impl Rig {
    pub fn new(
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
    pub fn with_region(case: &Case, dt: f64, mode: Mode, region: Box<dyn Fixture>) -> Self {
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
    pub fn set_twist(&mut self, motion: &Motion, t: f64) {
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

    pub fn set_frame(&mut self, frame: Isometry3<f64>) {
        let id = self.c.state().kinematics_id("anatomy").unwrap();
        self.c.state_mut().kinematics_mut(id).frame = frame;
    }

    /// One cycle: panics unless OK; applies the increment; returns the tool's linear and angular speeds.
    pub fn step(&mut self, what: &str) -> (f64, f64) {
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
pub fn run(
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
pub fn run_with(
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

pub fn cases() -> Vec<Case> {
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
            make: || Box::new(Plane::new("tool", -Vector3::x(), Vector3::zeros()).unwrap()),
            tool,
            target,
            rows: CartesianRows::Linear,
            motions: push,
            clearance: Box::new(|t| -t.translation.vector.x),
            tolerance: |_| 1e-9,
        },
        Case {
            name: "sphere outside",
            make: || Box::new(Sphere::outside("tool", Vector3::new(0.05, 0.0, 0.0), 0.05).unwrap()),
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
            make: || Box::new(Sphere::inside("tool", Vector3::new(-0.05, 0.0, 0.0), 0.05).unwrap()),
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
        MeshForbiddenRegion::new("tool", &v, &t, 0.02).unwrap()
    };
    let reference = l_prism();
    cases.push(Case {
        name: "mesh L-prism",
        make: || {
            let (v, t) = mesh_shapes::extrude(&mesh_shapes::L_POLYGON, 0.05);
            Box::new(MeshForbiddenRegion::new("tool", &v, &t, 0.02).unwrap())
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
            Box::new(Cone::new("tool", Vector3::z(), direction, 0.3).unwrap())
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
                Rcm::new("tool", Vector3::z(), Vector3::new(0.0, 0.0, 0.1), 16, 0.002).unwrap(),
            )
        },
        // The tip starts on the far side of the disc (offset -2 mm), so that the first cycle, which has
        // no prediction, does not cross it (the recovery at the default rate would take a few cycles).
        tool: Isometry3::translation(-0.002, 0.0, 0.0),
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
