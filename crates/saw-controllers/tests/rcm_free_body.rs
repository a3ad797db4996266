//! Rcm in closed loop through the Controller with a free-flying body (six joints: the tip's translation and
//! rotation vector in the base frame, J = I, so the shaft's motion is the commanded one up to the rotation's
//! second-order term): the offset reaches the exact tolerance (issue 16 §1.7: an 8-gon held 1.85 mm instead
//! of 2), recovery from beyond the tolerance with joint velocity limits, and no reversal added to the tip's
//! motion at 20 ms with a moving target.
mod support;

use support::free_body::{free_body_state, moved};
use support::point_robot::reversals;

use nalgebra::{Isometry3, Vector3};
use saw_controllers::fixtures::Damping;
use saw_controllers::fixtures::JointVelocityLimits;
use saw_controllers::fixtures::Rcm;
use saw_controllers::fixtures::{CartesianRows, Follow};
use saw_controllers::{Controller, Mode};

const TOL: f64 = 0.002;
/// The centre is this far up the shaft (tool z) from the tip.
const DEPTH: f64 = 0.1;

struct Body {
    c: Controller,
    frame: Isometry3<f64>,
    dt: f64,
}

impl Body {
    fn new(frame: Isometry3<f64>, rcm: Rcm, v_max: Option<f64>, dt: f64) -> Self {
        let s = free_body_state("body", "tip", frame, &[0.0; 6]);
        let mut c = Controller::new(6, Mode::JointIncrement, s);
        let t = frame.translation.vector;
        let follow = Follow::to_pose(
            "tip",
            Isometry3::translation(t.x, t.y, t.z),
            CartesianRows::Linear,
        )
        .unwrap()
        .with_max_step(0.1 * dt, f64::INFINITY)
        .unwrap();
        c.add("target", follow).unwrap();
        c.add("damping", Damping::new(6, 0.01).unwrap()).unwrap();
        c.add("rcm", rcm).unwrap();
        if let Some(v) = v_max {
            c.add("speed", JointVelocityLimits::new("body", &[v; 6]).unwrap())
                .unwrap();
        }
        Body { c, frame, dt }
    }

    fn set_target(&mut self, t: Vector3<f64>) {
        self.c
            .get_mut::<Follow>("target")
            .unwrap()
            .set_target(Isometry3::translation(t.x, t.y, t.z))
            .unwrap();
    }

    /// One OK cycle; returns the tip's step.
    fn step(&mut self) -> Vector3<f64> {
        let cmd = self.c.step(self.dt);
        assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
        let x = cmd.x().to_vec();
        let dp = Vector3::new(x[0], x[1], x[2]);
        self.frame = moved(&self.frame, &x);
        let k = self.c.state().kinematics_id("tip").unwrap();
        self.c.state_mut().kinematics_mut(k).frame = self.frame;
        dp
    }

    fn offset(&self, centre: &Vector3<f64>) -> f64 {
        let s = self.frame.rotation * Vector3::z();
        let d = self.frame.translation.vector - centre;
        (d - s * s.dot(&d)).norm()
    }
}

fn start() -> (Isometry3<f64>, Vector3<f64>) {
    let frame = Isometry3::translation(0.3, 0.0, 0.2);
    let centre = frame.translation.vector + frame.rotation * Vector3::z() * DEPTH;
    (frame, centre)
}

fn circle(k: usize, dt: f64) -> Vector3<f64> {
    let w = 2.0 * std::f64::consts::PI * k as f64 * dt / 2.0;
    Vector3::new(0.3 + 0.03 * w.cos() - 0.03, 0.03 * w.sin(), 0.2)
}

#[test]
fn eight_gon_reaches_the_exact_tolerance() {
    for dt in [0.001, 0.02] {
        let (frame, centre) = start();
        let rcm = Rcm::new("tip", Vector3::z(), centre, 8, TOL).unwrap();
        let mut b = Body::new(frame, rcm, None, dt);
        let mut max_e = 0.0f64;
        for k in 0..((4.0 / dt) as usize).min(1000) {
            b.set_target(circle(k, dt));
            b.step();
            max_e = max_e.max(b.offset(&centre));
        }
        // Main: at most tol cos(pi / 8) = 1.848 mm. Past tol at most by the documented second-order term.
        assert!(
            max_e > TOL - 1e-6,
            "dt {dt}: the offset reached only {max_e}"
        );
        assert!(max_e < TOL + 1e-4, "dt {dt}: the offset reached {max_e}");
    }
}

#[test]
fn recovers_from_beyond_the_tolerance_with_velocity_limits() {
    for dt in [0.001, 0.02] {
        let (frame, centre) = start();
        let off = centre + Vector3::new(0.0, TOL + 0.003, 0.0);
        let rcm = Rcm::new("tip", Vector3::z(), off, 8, TOL).unwrap();
        let mut b = Body::new(frame, rcm, Some(0.05), dt);
        let e0 = b.offset(&off);
        let expected = ((e0 - TOL) / (0.02 * dt)).ceil() as usize + 1;
        let mut back = None;
        for k in 0..expected + 20 {
            let step = b.step();
            assert!(step.amax() <= 0.05 * dt * (1.0 + 1e-9));
            let e = b.offset(&off);
            assert!(e <= e0 + 1e-9, "dt {dt}: cycle {k}: farther, {e}");
            if e <= TOL + 1e-6 && back.is_none() {
                back = Some(k);
            }
        }
        let back = back.expect("recovered");
        assert!(
            back <= expected,
            "dt {dt}: back after {back}, expected {expected}"
        );
    }
}

#[test]
fn motion_at_20_ms_with_a_moving_target() {
    let dt = 0.02;
    let (frame, centre) = start();
    let rcm = Rcm::new("tip", Vector3::z(), centre, 8, TOL).unwrap();
    let mut b = Body::new(frame, rcm, None, dt);
    let mut steps = Vec::new();
    for k in 0..400 {
        b.set_target(circle(k, dt));
        steps.push(b.step());
    }
    // A smooth circle reverses x and y twice per 2 s period: 16 in 400 cycles of 20 ms. With exact
    // translations the RCM adds none (the chatter of issue 16 §1.6 is seen on the arm, not here).
    let n = reversals(&steps, 1e-6);
    assert!(n <= 16, "{n} reversals of the tip in 400 cycles");
}
