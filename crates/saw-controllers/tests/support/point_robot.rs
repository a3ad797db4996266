//! Test support for closed loops of a Cartesian point robot through the [`Controller`]: three prismatic
//! joints, q = p, J_p = I (the kinematics is exactly linear, so a fixture's predicted step is the real one
//! and any crossing is the fixture's, not the arm's nonlinearity), a Follow target and optional joint
//! velocity limits.

use nalgebra::{Isometry3, Vector3};
use saw_controllers::fixtures::JointVelocityLimits;
use saw_controllers::fixtures::{CartesianRows, Follow};
use saw_controllers::{Controller, Fixture, JointState, Kinematics, Mode, State};

/// A 3-joint Cartesian point robot at p: joint state "xyz", kinematics "p".
pub fn point_state(p: Vector3<f64>) -> State {
    let mut s = State::new();
    let js = s.add_joint_state(JointState::new("xyz", 3)).unwrap();
    s.joint_state_mut(js).set_positions(p.as_slice());
    let mut k = Kinematics::new("p", "xyz", 3);
    k.frame = Isometry3::translation(p.x, p.y, p.z);
    for i in 0..3 {
        k.jacobian[(i, i)] = 1.0;
    }
    s.add_kinematics(k).unwrap();
    s
}

/// Moves the point robot of a controller's state to p: its joint positions and its frame "p".
pub fn move_point(c: &mut Controller, p: Vector3<f64>) {
    let js = c.state().joint_state_id("xyz").unwrap();
    c.state_mut()
        .joint_state_mut(js)
        .set_positions(p.as_slice());
    let k = c.state().kinematics_id("p").unwrap();
    c.state_mut().kinematics_mut(k).frame = Isometry3::translation(p.x, p.y, p.z);
}

/// A point robot under a controller: a Follow "target" capped at `max_step` metres per cycle (only), the fixture
/// "region", and (when `v_max` is given) joint velocity limits "speed" of v_max m/s per axis.
pub struct PointLoop {
    pub controller: Controller,
    pub p: Vector3<f64>,
    pub dt: f64,
}

impl PointLoop {
    pub fn new(
        p: Vector3<f64>,
        target: Vector3<f64>,
        max_step: f64,
        region: impl Fixture + 'static,
        v_max: Option<f64>,
        dt: f64,
    ) -> Self {
        let mut c = Controller::new(3, Mode::JointIncrement, point_state(p));
        let follow = Follow::to_pose(
            "p",
            Isometry3::translation(target.x, target.y, target.z),
            CartesianRows::Linear,
        )
        .unwrap()
        .with_max_step(max_step, f64::INFINITY)
        .unwrap()
        // The step cap is the test's: no default speed cap on top of it.
        .with_max_speed(f64::INFINITY, f64::INFINITY)
        .unwrap();
        c.add("target", follow).unwrap();
        c.add("region", region).unwrap();
        if let Some(v) = v_max {
            c.add("speed", JointVelocityLimits::new("xyz", &[v; 3]).unwrap())
                .unwrap();
        }
        PointLoop {
            controller: c,
            p,
            dt,
        }
    }

    /// Moves the Follow target.
    pub fn set_target(&mut self, t: Vector3<f64>) {
        self.controller
            .get_mut::<Follow>("target")
            .unwrap()
            .set_target(Isometry3::translation(t.x, t.y, t.z))
            .unwrap();
    }

    /// One cycle: solves, panics unless the cycle is OK and the command finite, applies the step, returns it.
    pub fn step(&mut self) -> Vector3<f64> {
        let cmd = self.controller.step(self.dt);
        assert!(cmd.outcome().is_ok(), "cycle failed: {}", cmd.outcome());
        let x = cmd.x();
        let d = Vector3::new(x[0], x[1], x[2]);
        assert!(d.iter().all(|v| v.is_finite()));
        self.p += d;
        move_point(&mut self.controller, self.p);
        d
    }

    /// The fixture's inequality rows in the last cycle.
    pub fn rows(&self) -> usize {
        self.controller
            .placement("region")
            .unwrap()
            .inequality
            .len()
    }
}

/// Counts the reversals of the step along each axis (a component whose sign flips between two steps, both
/// larger than `floor` in magnitude).
pub fn reversals(steps: &[Vector3<f64>], floor: f64) -> usize {
    steps
        .windows(2)
        .map(|w| {
            (0..3)
                .filter(|&i| {
                    w[0][i].abs() > floor && w[1][i].abs() > floor && w[0][i] * w[1][i] < 0.0
                })
                .count()
        })
        .sum()
}
