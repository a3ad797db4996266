//! Rcm on the test arm (7 joints, the Panda's kinematics) at 20 ms with a moving target (issue 16 §1.6:
//! "Rcm reverses 197 times in 400 cycles by up to 0.1 mm"): the tip follows a circle while the shaft
//! pivots about a centre 10 cm up the shaft from the tip.
mod support;

use support::arm::{Q_HOME, arm_kinematics};
use nalgebra::{Isometry3, Vector3};
use saw_controllers::fixtures::{CartesianRows, Damping, Follow, Rcm};
use saw_controllers::{Controller, JointState, Kinematics, Mode, State};

const DT: f64 = 0.02;
const TOL: f64 = 0.002;
const SHAFT: f64 = 0.2;
const DEPTH: f64 = 0.1;

struct Arm {
    c: Controller,
    q: [f64; 7],
}

fn set_arm(state: &mut State, q: &[f64; 7]) {
    let (frame, jac) = arm_kinematics(q);
    let js = state.joint_state_id("arm").unwrap();
    state.joint_state_mut(js).set_positions(q);
    let k = state.kinematics_id("flange").unwrap();
    let kin = state.kinematics_mut(k);
    kin.frame = frame;
    kin.jacobian.copy_from(&jac);
    state.update_offsets();
}

fn tool(state: &State) -> Isometry3<f64> {
    state.kinematics(state.kinematics_id("tool").unwrap()).frame
}

impl Arm {
    fn new(rcm: bool, gain: f64) -> (Self, Vector3<f64>, Vector3<f64>) {
        let mut s = State::new();
        s.add_joint_state(JointState::new("arm", 7)).unwrap();
        s.add_kinematics(Kinematics::new("flange", "arm", 7))
            .unwrap();
        s.add_offset_kinematics("tool", "flange", Isometry3::translation(0.0, 0.0, SHAFT))
            .unwrap();
        set_arm(&mut s, &Q_HOME);
        let f = tool(&s);
        let tip = f.translation.vector;
        let centre = tip - f.rotation * Vector3::z() * DEPTH;
        let mut c = Controller::new(7, Mode::JointIncrement, s);
        let follow = Follow::to_pose(
            "tool",
            Isometry3::translation(tip.x, tip.y, tip.z),
            CartesianRows::Linear,
        )
        .unwrap()
        .with_max_step(0.1 * DT, f64::INFINITY)
        .unwrap();
        c.add("target", follow).unwrap();
        c.add("damping", Damping::new(7, 0.01).unwrap()).unwrap();
        if rcm {
            c.add(
                "rcm",
                Rcm::new("tool", Vector3::z(), centre, 8, TOL)
                    .unwrap()
                    .with_gain(gain)
                    .unwrap(),
            )
            .unwrap();
        }
        (Arm { c, q: Q_HOME }, tip, centre)
    }

    fn step(&mut self, target: Vector3<f64>) -> Vector3<f64> {
        self.c
            .get_mut::<Follow>("target")
            .unwrap()
            .set_target(Isometry3::translation(target.x, target.y, target.z))
            .unwrap();
        let before = tool(self.c.state()).translation.vector;
        let cmd = self.c.step(DT);
        assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
        for (q, dq) in self.q.iter_mut().zip(cmd.x()) {
            *q += dq;
        }
        let q = self.q;
        set_arm(self.c.state_mut(), &q);
        tool(self.c.state()).translation.vector - before
    }
}

fn circle(tip: &Vector3<f64>, k: usize) -> Vector3<f64> {
    let w = std::f64::consts::PI * k as f64 * DT;
    tip + Vector3::new(0.03 * w.cos() - 0.03, 0.03 * w.sin(), 0.0)
}

fn offset(state: &State, centre: &Vector3<f64>) -> f64 {
    let f = tool(state);
    let s = f.rotation * Vector3::z();
    let d = f.translation.vector - centre;
    (d - s * s.dot(&d)).norm()
}

/// Reversals of the tip's step along each base axis (a component whose sign flips between two steps,
/// both larger than `floor`), how many of them along base z (the shaft's direction, which the circle
/// does not move), and the largest back-and-forth along z (the smaller of the two opposite components).
fn reversals(steps: &[Vector3<f64>], floor: f64) -> (usize, usize, f64) {
    let (mut n, mut nz, mut size) = (0, 0, 0.0f64);
    for w in steps.windows(2) {
        for i in 0..3 {
            if w[0][i].abs() > floor && w[1][i].abs() > floor && w[0][i] * w[1][i] < 0.0 {
                n += 1;
                if i == 2 {
                    nz += 1;
                    size = size.max(w[1][i].abs().min(w[0][i].abs()));
                }
            }
        }
    }
    (n, nz, size)
}

/// 400 cycles of the circle: the tip's steps and the largest offset of the shaft from the centre.
fn run(rcm: bool, gain: f64) -> (Vec<Vector3<f64>>, f64) {
    let (mut arm, tip, centre) = Arm::new(rcm, gain);
    let mut steps = Vec::new();
    let mut max_e = 0.0f64;
    for k in 0..400 {
        steps.push(arm.step(circle(&tip, k)));
        max_e = max_e.max(offset(arm.c.state(), &centre));
    }
    (steps, max_e)
}

/// Issue 16 §1.6 on the arm. Without the RCM the tip's steps reverse only where the circle's own x and y
/// components cross zero; the RCM may shift such a crossing by a cycle, so it may add at most 8 (one per
/// crossing of a 2 s turn's x and y, twice over the run) reversals larger than 1 µm. Open: the offset's overshoot past the tolerance (the arm's
/// second-order error against the re-linearised rows, the face-0 row active every cycle) swings from
/// cycle to cycle and the tip zigzags along the shaft.
#[test]
#[ignore = "open: issue 16 §1.6, the RCM chatters on the arm at 20 ms (not fixed in this session)"]
fn rcm_adds_no_reversals_on_the_arm_at_20_ms() {
    let floor = 1e-6;
    let (free, _) = run(false, 1.0);
    let (n_free, _, _) = reversals(&free, floor);
    let (held, max_e) = run(true, 1.0);
    let (n, nz, size) = reversals(&held, floor);
    assert!(
        n <= n_free + 8,
        "{n} reversals ({nz} along z) with the RCM, {n_free} without; largest back-and-forth along z {size:e} m; \
         largest offset {max_e:e} m"
    );
}
