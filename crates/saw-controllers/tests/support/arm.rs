//! Test support shared by the fixture tests: a 7-joint arm (the Franka Panda's modified DH parameters) with
//! forward kinematics and the geometric Jacobian, a state built from it, and finite differences.
#![allow(dead_code)]

use nalgebra::{Isometry3, Matrix6xX, Translation3, UnitQuaternion, Vector3};
use saw_controllers::{JointState, JointStateId, Kinematics, KinematicsId, State};

/// The Panda's modified DH parameters (a, d, alpha) per joint, and the flange offset.
const DH: [(f64, f64, f64); 7] = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -std::f64::consts::FRAC_PI_2),
    (0.0, 0.316, std::f64::consts::FRAC_PI_2),
    (0.0825, 0.0, std::f64::consts::FRAC_PI_2),
    (-0.0825, 0.384, -std::f64::consts::FRAC_PI_2),
    (0.0, 0.0, std::f64::consts::FRAC_PI_2),
    (0.088, 0.0, std::f64::consts::FRAC_PI_2),
];
const FLANGE: f64 = 0.107;

/// A comfortable configuration away from singularities and limits.
pub const Q_HOME: [f64; 7] = [0.1, -0.4, 0.05, -2.0, 0.1, 1.6, 0.7];

/// Forward kinematics: the flange frame and the 6 x 7 geometric Jacobian (linear rows first, base frame, at
/// the flange origin).
pub fn arm_kinematics(q: &[f64]) -> (Isometry3<f64>, Matrix6xX<f64>) {
    let mut t = Isometry3::identity();
    let mut axes = [Vector3::zeros(); 7];
    let mut origins = [Vector3::zeros(); 7];
    for (i, &(a, d, alpha)) in DH.iter().enumerate() {
        let rx = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha);
        t = t
            * Isometry3::from_parts(Translation3::identity(), rx)
            * Isometry3::translation(a, 0.0, 0.0);
        let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q[i]);
        t *= Isometry3::from_parts(Translation3::new(0.0, 0.0, d), rz);
        axes[i] = t.rotation * Vector3::z();
        origins[i] = t.translation.vector;
    }
    t *= Isometry3::translation(0.0, 0.0, FLANGE);
    let p = t.translation.vector;
    let mut jac = Matrix6xX::zeros(7);
    for i in 0..7 {
        let v = axes[i].cross(&(p - origins[i]));
        for k in 0..3 {
            jac[(k, i)] = v[k];
            jac[(3 + k, i)] = axes[i][k];
        }
    }
    (t, jac)
}

/// A state with joint state "arm" and kinematics "flange" at q.
pub struct ArmState {
    pub state: State,
    pub joints: JointStateId,
    pub flange: KinematicsId,
}

impl ArmState {
    pub fn new(q: &[f64]) -> Self {
        let mut state = State::new();
        let joints = state.add_joint_state(JointState::new("arm", 7)).unwrap();
        let flange = state
            .add_kinematics(Kinematics::new("flange", "arm", 7))
            .unwrap();
        let mut s = ArmState {
            state,
            joints,
            flange,
        };
        s.set_q(q);
        s
    }

    /// Moves the arm to q: joint positions, flange frame and Jacobian, then offsets.
    pub fn set_q(&mut self, q: &[f64]) {
        let (frame, jac) = arm_kinematics(q);
        self.state.joint_state_mut(self.joints).set_positions(q);
        let k = self.state.kinematics_mut(self.flange);
        k.frame = frame;
        k.jacobian.copy_from(&jac);
        self.state.update_offsets();
    }

    pub fn q(&self) -> Vec<f64> {
        self.state
            .joint_state(self.joints)
            .positions
            .iter()
            .copied()
            .collect()
    }
}

/// Central finite difference of a scalar function of q along each joint: the 1 x 7 gradient.
pub fn gradient(f: impl Fn(&[f64]) -> f64, q: &[f64], h: f64) -> Vec<f64> {
    (0..q.len())
        .map(|j| {
            let mut qp = q.to_vec();
            let mut qm = q.to_vec();
            qp[j] += h;
            qm[j] -= h;
            (f(&qp) - f(&qm)) / (2.0 * h)
        })
        .collect()
}

/// One cycle of the tableau protocol over `fixtures`, without the controller: reset, reserve, allocate,
/// reset, fill each fixture's block in order, solve. Returns the solution (x = [dq or velocity; slacks]).
pub fn run_cycle(
    optimizer: &mut nmr_control_optimizer::ControlOptimizer,
    fixtures: &mut [&mut dyn saw_controllers::Fixture],
    ctx: &saw_controllers::Context<'_>,
) -> Result<nmr_control_optimizer::Solution, saw_controllers::Error> {
    optimizer.reset_indices();
    for f in fixtures.iter() {
        optimizer.reserve_space(f.size(ctx.state));
    }
    optimizer.allocate();
    optimizer.reset_indices();
    for f in fixtures.iter_mut() {
        let size = f.size(ctx.state);
        let mut block = optimizer.block(size)?;
        f.update_data(ctx, &mut block)?;
    }
    Ok(optimizer.solve()?.clone())
}

/// Solves a problem min ||C z - d||^2 s.t. A z >= b, E z = f, lower <= z <= upper with Clarabel directly
/// (tight tolerances). Returns z, or None unless Clarabel reports Solved.
pub fn reference_solve(p: &nmr_control_optimizer::Problem) -> Option<Vec<f64>> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
    };
    let n = p.c.ncols();
    let mut pm = vec![vec![0.0; n]; n];
    let mut q = vec![0.0; n];
    for i in 0..n {
        for j in i..n {
            let mut s = 0.0;
            for r in 0..p.c.nrows() {
                s += p.c[(r, i)] * p.c[(r, j)];
            }
            pm[i][j] = 2.0 * s;
        }
        let mut s = 0.0;
        for r in 0..p.c.nrows() {
            s += p.c[(r, i)] * p.d[r];
        }
        q[i] = -2.0 * s;
    }
    // Scale the objective to order one (the solution is unchanged): the interior-point gap tolerances are
    // absolute and relative to the objective, which is tiny for per-cycle increments.
    let scale = 1.0
        / pm.iter()
            .flatten()
            .chain(q.iter())
            .fold(1e-300, |m: f64, v| m.max(v.abs()));
    for v in pm.iter_mut().flatten().chain(q.iter_mut()) {
        *v *= scale;
    }
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut rhs = Vec::new();
    for r in 0..p.e.nrows() {
        rows.push((0..n).map(|j| p.e[(r, j)]).collect());
        rhs.push(p.f[r]);
    }
    let ne = rows.len();
    for r in 0..p.a.nrows() {
        rows.push((0..n).map(|j| -p.a[(r, j)]).collect());
        rhs.push(-p.b[r]);
    }
    for j in 0..n {
        if p.lower[j].is_finite() {
            let mut row = vec![0.0; n];
            row[j] = -1.0;
            rows.push(row);
            rhs.push(-p.lower[j]);
        }
        if p.upper[j].is_finite() {
            let mut row = vec![0.0; n];
            row[j] = 1.0;
            rows.push(row);
            rhs.push(p.upper[j]);
        }
    }
    let ni = rows.len() - ne;
    let pc = CscMatrix::from(&pm);
    let ac = if rows.is_empty() {
        CscMatrix::zeros((0, n))
    } else {
        CscMatrix::from(&rows)
    };
    let mut cones = Vec::new();
    if ne > 0 {
        cones.push(SupportedConeT::ZeroConeT(ne));
    }
    if ni > 0 {
        cones.push(SupportedConeT::NonnegativeConeT(ni));
    }
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-13)
        .tol_gap_rel(1e-13)
        .tol_feas(1e-12)
        .max_iter(400)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&pc, &q, &ac, &rhs, &cones, settings).ok()?;
    solver.solve();
    matches!(
        solver.solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    )
    .then(|| solver.solution.x.clone())
}
