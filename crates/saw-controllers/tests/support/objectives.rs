//! Tracking objectives for the closed-loop tests (test-local fixtures): they drive the arm's tool point or
//! its joints against a boundary.

use nalgebra::Vector3;
use saw_controllers::geometry::set_linear_row;
use saw_controllers::{
    Block, BlockSize, Context, Error, Fixture, JointStateId, KinematicsId, Reads, State,
};

/// Objective: move the origin of a kinematics toward `target`,
/// minimise |J_p dq - k (target - p)|^2 + lambda^2 |dq|^2 (dq = s x).
pub struct TrackPoint {
    pub kinematics: String,
    pub id: Option<KinematicsId>,
    pub target: Vector3<f64>,
    pub gain: f64,
    pub damping: f64,
}

impl TrackPoint {
    pub fn new(kinematics: &str, target: Vector3<f64>, gain: f64) -> Self {
        TrackPoint {
            kinematics: kinematics.into(),
            id: None,
            target,
            gain,
            damping: 0.02,
        }
    }
}

impl Fixture for TrackPoint {
    fn initialize(&mut self, state: &State) -> Result<(), Error> {
        self.id = Some(state.kinematics_id(&self.kinematics)?);
        Ok(())
    }
    fn reads(&self) -> Reads<'_> {
        Reads {
            kinematics: self.id.as_slice(),
            ..Reads::NOTHING
        }
    }
    fn size(&self, _state: &State) -> BlockSize {
        BlockSize::objective(3 + 7)
    }
    fn update_data(&mut self, ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        let k = ctx.state.kinematics(self.id.unwrap());
        let s = ctx.increment_scale();
        let p = k.position();
        for a in 0..3 {
            set_linear_row(
                &mut block.objective,
                a,
                &Vector3::ith(a, 1.0),
                &k.jacobian,
                s,
            );
            block.objective.rhs[a] = self.gain * (self.target[a] - p[a]);
        }
        for j in 0..7 {
            block.objective.x[(3 + j, j)] = self.damping * s;
        }
        Ok(())
    }
}

/// Objective: move the joints toward `target`, minimise |dq - k (target - q)|^2.
pub struct TrackJoints {
    pub id: Option<JointStateId>,
    pub target: [f64; 7],
    pub gain: f64,
}

impl TrackJoints {
    pub fn new(target: [f64; 7], gain: f64) -> Self {
        TrackJoints {
            id: None,
            target,
            gain,
        }
    }
}

impl Fixture for TrackJoints {
    fn initialize(&mut self, state: &State) -> Result<(), Error> {
        self.id = Some(state.joint_state_id("arm")?);
        Ok(())
    }
    fn reads(&self) -> Reads<'_> {
        Reads {
            joint_states: self.id.as_slice(),
            ..Reads::NOTHING
        }
    }
    fn size(&self, _state: &State) -> BlockSize {
        BlockSize::objective(7)
    }
    fn update_data(&mut self, ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        let q = &ctx.state.joint_state(self.id.unwrap()).positions;
        let s = ctx.increment_scale();
        for j in 0..7 {
            block.objective.x[(j, j)] = s;
            block.objective.rhs[j] = self.gain * (self.target[j] - q[j]);
        }
        Ok(())
    }
}

/// A tracking objective for tests: the origin of `kinematics` moves towards `target` at most `step` metres
/// per cycle (rows k_s J_p x ~ clamp(target - p)), plus a small joint damping w k_s x ~ 0, and optionally an
/// orientation hold (k_s J_w x ~ 0 with weight `hold`).
pub struct Track {
    pub kinematics: String,
    pub id: Option<KinematicsId>,
    pub target: Vector3<f64>,
    pub step: f64,
    pub damping: f64,
    pub hold: f64,
    /// Optional: rotate the tool axis `.0` (tool frame) towards the base direction `.1` by at most `.2`
    /// radians per cycle (replaces the orientation hold).
    pub tilt: Option<(Vector3<f64>, Vector3<f64>, f64)>,
}

impl Track {
    pub fn new(kinematics: &str, target: Vector3<f64>, step: f64) -> Self {
        Track {
            kinematics: kinematics.into(),
            id: None,
            target,
            step,
            damping: 2e-2,
            hold: 0.0,
            tilt: None,
        }
    }
}

impl Fixture for Track {
    fn initialize(&mut self, state: &State) -> Result<(), Error> {
        self.id = Some(state.kinematics_id(&self.kinematics)?);
        Ok(())
    }

    fn reads(&self) -> Reads<'_> {
        Reads {
            kinematics: self.id.as_slice(),
            ..Reads::NOTHING
        }
    }
    fn size(&self, _state: &State) -> BlockSize {
        BlockSize::objective(3 + 3 + 7)
    }

    fn update_data(&mut self, ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        let kin = ctx.state.kinematics(self.id.unwrap());
        let ks = ctx.increment_scale();
        let mut err = self.target - kin.position();
        if err.norm() > self.step {
            err *= self.step / err.norm();
        }
        let (wa, rot) = match self.tilt {
            Some((t, g, step)) => {
                let z = kin.frame.rotation * t;
                let c = z.cross(&g);
                let angle = c.norm().atan2(z.dot(&g));
                let r = if c.norm() > 1e-12 {
                    c / c.norm() * angle.min(step)
                } else {
                    Vector3::zeros()
                };
                (1.0, r)
            }
            None => (self.hold, Vector3::zeros()),
        };
        let o = &mut block.objective;
        for k in 0..3 {
            for j in 0..7 {
                o.x[(k, j)] = ks * kin.jacobian[(k, j)];
                o.x[(3 + k, j)] = wa * ks * kin.jacobian[(3 + k, j)];
            }
            o.rhs[k] = err[k];
            o.rhs[3 + k] = wa * rot[k];
        }
        for j in 0..7 {
            o.x[(6 + j, j)] = self.damping * ks;
        }
        Ok(())
    }
}
