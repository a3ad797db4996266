//! [`Controller::contact`]: the clearance of a region or limit fixture and the force its rows exerted in
//! the last cycle, as a joint-space force and as a wrench on its point.

use nalgebra::{Matrix6, SymmetricEigen, Vector3, Vector6};
use nmr_control_optimizer::Solution;

use super::Controller;
use super::cycle::guarded;
use crate::{Error, KinematicsId};

/// Singular values of the point's Jacobian J below this fraction of the largest are taken as zero when
/// the wrench is solved for (the pseudo-inverse of J J^T drops its eigenvalues below the square of this
/// fraction of its largest): a wrench direction the arm can barely produce (a singular or nearly
/// singular pose) gets no share of the force rather than an arbitrarily large one.
pub const WRENCH_RANK_CUTOFF: f64 = 1e-6;

/// What a region or limit fixture did in the last cycle: how far it was from its boundary and the force
/// its rows exerted on the robot ([`Controller::contact`]).
///
/// **The force.** A fixture's constraint rows a_i z >= b_i (and equality rows) hold the solution against
/// the objective ||C z - d||^2. At the optimum the objective's gradient is balanced by the rows'
/// multipliers, 2 C^T (C z - d) = sum_i lambda_i a_i^T (+ the bound multipliers, which act on the slack
/// columns only in the controller's tableau), with lambda_i >= 0 the multipliers **of the objective
/// ||C z - d||^2**, twice those of the solver's [`Solution`] (whose convention is 1/2 ||C z - d||^2). The
/// fixture's **joint-space force** is its share of that sum on the motion variables x:
///
/// ```text
/// tau = sum over the fixture's rows of lambda_i a_i,x     (a_i,x: row i's coefficients on x, slack columns left out)
/// ```
///
/// It points where the rows push: into the allowed side (for a forbidden region, out of it), against the
/// objective's pull -2 C^T (C z - d). Zero when none of the fixture's rows is active. The sum over every
/// fixture of a cycle is the objective's gradient on x: tau_1 + tau_2 + ... = 2 C_x^T (C z - d).
///
/// **The wrench.** With J the 6 x m Jacobian of the fixture's point (linear rows first, the point the
/// origin of that kinematics, in the base frame; m <= n, its columns the first m of x), the wrench w =
/// [force; torque] is the least-squares solution of J^T w = tau (minimum norm when J is rank deficient,
/// see [`WRENCH_RANK_CUTOFF`]): the Cartesian force and torque at the point that the joints feel as tau,
/// paired with the point's motion J x (w . J x = tau . x). For a region fixture whose rows are a
/// direction u times the point's Jacobian (a plane: u = n, the normal) the wrench is exact: force =
/// s lambda u, torque zero, with s the mode's increment scale. For the rows of an offset point (the
/// remote centre of a tool shaft) it is the force at that point moved to the origin: the same force and
/// its moment about the origin.
///
/// **Units and meaning.** lambda is in objective units per unit of the row (m or rad). In
/// [`Mode::JointIncrement`](crate::Mode::JointIncrement) the rows are in terms of dq = x, so the force is
/// the objective's gradient per metre of the point's displacement this cycle. Against a
/// [`Follow`](crate::fixtures::Follow) of weight w (rows w (J dq - u)) pulling the point into the
/// boundary, the Follow's pull on the point is the spring 2 w^2 (u - J dq) (its tracking shortfall times
/// 2 w^2), and the fixture's force balances its component across the boundary: read w^2 as a stiffness
/// in N/m and the force is in newtons. In [`Mode::JointVelocity`](crate::Mode::JointVelocity) the rows
/// carry dt (dq = dt x), so the same contact gives a force dt times the multiplier, paired with the
/// point's velocity; compare forces across modes per unit of the objective's own scale.
///
/// **Which point.** The wrench is on the origin of the first kinematics the fixture
/// [`reads`](crate::Fixture::reads): the library's region fixtures list the kinematics whose point they
/// constrain first and any reference frame after it. `None` for a fixture that reads no kinematics
/// (joint limits: their force is the joint-space one).
///
/// After a cycle that was not solved (a safe stop), or when the fixture did not take part in the last
/// cycle, [`solved`](Self::solved) is false and every force is zero: the fixture exerted none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// The fixture's [`Region::clearance`](crate::Region::clearance): its signed distance to its boundary
    /// in the last cycle (m or rad, positive in the allowed set).
    pub clearance: Option<f64>,
    /// Whether the fixture took part in the last cycle and that cycle was solved (its status Ok): the
    /// forces are then that solution's; otherwise they are zero.
    pub solved: bool,
    /// How many of the fixture's inequality rows were active (a positive multiplier) in the last solve.
    pub active_rows: usize,
    /// The Euclidean norm of the joint-space force tau (see the type's docs).
    pub joint_force_norm: f64,
    /// The wrench on the fixture's point, or `None` when the fixture reads no kinematics.
    pub wrench: Option<Wrench>,
}

/// A wrench at the origin of a kinematics, in the base frame: the Cartesian form of a fixture's force
/// ([`Contact`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// The kinematics at whose origin the wrench acts.
    pub kinematics: KinematicsId,
    /// The force (the wrench's first three components).
    pub force: Vector3<f64>,
    /// The torque about the origin (the last three).
    pub torque: Vector3<f64>,
    /// ||J^T w - tau||, in the units of tau: zero when the joint-space force is the image of a wrench on
    /// the point (every row of the fixture is a combination of the point's Jacobian rows), positive when
    /// part of tau is not (rows on joints beyond the kinematics' columns, or a wrench direction cut off at
    /// a singular pose).
    pub residual: f64,
}

/// The multipliers of the cycle's solve, kept apart from the optimizer's solution (which a second solve
/// naming a blocked recovery's conflict overwrites). Storage reused from cycle to cycle.
#[derive(Debug, Default)]
pub(super) struct Multipliers {
    /// The cycle was solved and these are its multipliers.
    valid: bool,
    inequality: Vec<f64>,
    equality: Vec<f64>,
}

impl Multipliers {
    /// Forgets the last cycle's multipliers (a new cycle begins).
    pub(super) fn clear(&mut self) {
        self.valid = false;
    }

    /// Keeps the multipliers of an optimal solution (no allocation when the sizes were seen before).
    pub(super) fn record(&mut self, solution: &Solution) {
        fn copy(into: &mut Vec<f64>, from: faer::ColRef<'_, f64>) {
            into.clear();
            into.extend((0..from.nrows()).map(|i| from[i]));
        }
        copy(
            &mut self.inequality,
            solution.inequality_multipliers.as_ref(),
        );
        copy(&mut self.equality, solution.equality_multipliers.as_ref());
        self.valid = true;
    }
}

impl Controller {
    /// The clearance of the region or limit fixture named `name` and the force its rows exerted in the
    /// last cycle (see [`Contact`] for the meaning and the units). No allocation; it reads the last
    /// cycle's tableau, so do not run the tableau protocol on [`optimizer_mut`](Self::optimizer_mut)
    /// between the cycle and the query.
    ///
    /// Errors: [`Error::UnknownFixture`] for a name not in the controller, [`Error::NotARegion`] naming a
    /// fixture that is not a region or limit fixture ([`Fixture::region`](crate::Fixture::region) is
    /// `None`), [`Error::Fixture`] naming a fixture that panicked when asked.
    pub fn contact(&self, name: &str) -> Result<Contact, Error> {
        self.contact_query(name, None)
    }

    /// [`contact`](Self::contact), also writing the joint-space force tau into `joint_force`, of length
    /// [`num_vars`](Self::num_vars) (else [`Error::SizeMismatch`]).
    pub fn contact_into(&self, name: &str, joint_force: &mut [f64]) -> Result<Contact, Error> {
        let n = self.num_vars();
        if joint_force.len() != n {
            return Err(Error::SizeMismatch {
                what: "joint force (the controller's variables)",
                expected: n,
                found: joint_force.len(),
            });
        }
        self.contact_query(name, Some(joint_force))
    }

    fn contact_query(&self, name: &str, joint_force: Option<&mut [f64]>) -> Result<Contact, Error> {
        let e = &self.fixtures[self.find_or_err(name)?];
        let panicked = |callback| Error::Fixture {
            fixture: e.name.clone(),
            source: Box::new(Error::FixturePanicked(callback)),
        };
        let fixture = &e.fixture;
        let (clearance, point) = match guarded(|| {
            fixture
                .region()
                .map(|r| (r.clearance(), fixture.reads().kinematics.first().copied()))
        }) {
            Some(Some(answer)) => answer,
            Some(None) => return Err(Error::NotARegion(e.name.clone())),
            None => return Err(panicked("region")),
        };
        let solved = self.multipliers.valid && e.slot.in_cycle;
        let force = FixtureForce::new(self, solved.then(|| e.slot.placement()));
        let mut squared = 0.0;
        let mut out = joint_force;
        for j in 0..self.num_vars() {
            let t = force.tau(j);
            squared += t * t;
            if let Some(out) = out.as_deref_mut() {
                out[j] = t;
            }
        }
        let wrench = point.and_then(|id| force.wrench(self, id));
        Ok(Contact {
            clearance: clearance.filter(|c| c.is_finite()),
            solved,
            active_rows: force.active_rows(),
            joint_force_norm: squared.sqrt(),
            wrench,
        })
    }
}

/// One fixture's rows and multipliers in the last cycle's tableau (none when it exerted no force).
struct FixtureForce<'a> {
    a: faer::MatRef<'a, f64>,
    e: faer::MatRef<'a, f64>,
    lambda: &'a [f64],
    mu: &'a [f64],
}

impl<'a> FixtureForce<'a> {
    fn new(c: &'a Controller, placement: Option<super::Placement>) -> Self {
        let (a, e) = (
            c.optimizer.inequality_matrix(),
            c.optimizer.equality_matrix(),
        );
        let m = &c.multipliers;
        match placement {
            // In range: the placement was taken from this tableau and the multipliers from its solve.
            Some(p)
                if p.inequality.end <= m.inequality.len() && p.equality.end <= m.equality.len() =>
            {
                FixtureForce {
                    a: a.subrows(p.inequality.start, p.inequality.len()),
                    e: e.subrows(p.equality.start, p.equality.len()),
                    lambda: &m.inequality[p.inequality],
                    mu: &m.equality[p.equality],
                }
            }
            _ => FixtureForce {
                a: a.subrows(0, 0),
                e: e.subrows(0, 0),
                lambda: &[],
                mu: &[],
            },
        }
    }

    /// tau_j: the force on variable j, with the multipliers of ||C z - d||^2 (twice the solver's).
    fn tau(&self, j: usize) -> f64 {
        let mut t = 0.0;
        for (i, l) in self.lambda.iter().enumerate() {
            t += l * self.a[(i, j)];
        }
        for (i, m) in self.mu.iter().enumerate() {
            t += m * self.e[(i, j)];
        }
        2.0 * t
    }

    fn active_rows(&self) -> usize {
        self.lambda.iter().filter(|l| **l > 0.0).count()
    }

    /// The least-squares wrench w of J^T w = tau on the origin of kinematics `id` (see [`Contact`]);
    /// `None` for a stale id or a Jacobian wider than x.
    fn wrench(&self, c: &Controller, id: KinematicsId) -> Option<Wrench> {
        let jac = &c.state.get_kinematics(id)?.jacobian;
        let (m, n) = (jac.ncols(), c.num_vars());
        if m > n {
            return None;
        }
        // J J^T and J tau, without forming tau (no storage of length n).
        let mut jjt = Matrix6::zeros();
        let mut jtau = Vector6::zeros();
        for j in 0..m {
            let col = jac.column(j);
            jjt += col * col.transpose();
            jtau += col * self.tau(j);
        }
        let w = pseudo_solve(jjt, &jtau)?;
        let mut residual = 0.0;
        for j in 0..n {
            let jtw = if j < m { jac.column(j).dot(&w) } else { 0.0 };
            let r = jtw - self.tau(j);
            residual += r * r;
        }
        Some(Wrench {
            kinematics: id,
            force: w.fixed_rows::<3>(0).into_owned(),
            torque: w.fixed_rows::<3>(3).into_owned(),
            residual: residual.sqrt(),
        })
    }
}

/// The minimum-norm least-squares solution of (J J^T) w = J tau: the pseudo-inverse of the symmetric
/// 6 x 6 `jjt` applied to `rhs`, its eigenvalues below [`WRENCH_RANK_CUTOFF`]^2 times the largest
/// dropped. Zero for a zero Jacobian; `None` if the eigen-solver fails to converge.
fn pseudo_solve(jjt: Matrix6<f64>, rhs: &Vector6<f64>) -> Option<Vector6<f64>> {
    let eigen = SymmetricEigen::try_new(jjt, f64::EPSILON, 1000)?;
    let largest = eigen.eigenvalues.max();
    let mut w = Vector6::zeros();
    if !largest.is_finite() || largest <= 0.0 {
        return Some(w);
    }
    let cutoff = WRENCH_RANK_CUTOFF * WRENCH_RANK_CUTOFF * largest;
    for k in 0..6 {
        let value = eigen.eigenvalues[k];
        if value > cutoff {
            let v = eigen.eigenvectors.column(k);
            w += v * (v.dot(rhs) / value);
        }
    }
    Some(w)
}
