//! The Clarabel backend: the same problem as a conic program, solved by Clarabel's interior-point method.
//!
//! It is the cross-check of the native solver and the fallback for large problems; it allocates on every
//! solve (it is not the real-time path).
//!
//! # The conic program
//!
//! ```text
//! minimise   1/2 z^T P z + q^T z,   P = C^T C (upper triangle, every entry stored),  q = -C^T d
//! subject to E z + s = f,           s in the zero cone
//!            -A z + s = -b,         s >= 0            (A z >= b)
//!            -z_j + s = -lower_j,   s >= 0            (finite lower bounds only)
//!             z_j + s = upper_j,    s >= 0            (finite upper bounds only)
//! ```
//!
//! Clarabel's stationarity P z + q + K^T y = 0 (K the stacked constraint matrix, y its duals) becomes the
//! crate's convention C^T (C z - d) = A^T lambda + E^T mu + nu with lambda = y_A, mu = -y_E,
//! nu = y_lower - y_upper.
//!
//! # Minimum norm
//!
//! When C is rank deficient the optimal z is not unique; the crate's contract is the minimum-norm one. A
//! second Clarabel solve minimises 1/2 ||z||^2 over the optimal set {z feasible : V_r^T z = V_r^T z*}
//! (C = U_r S_r V_r^T, a thin SVD truncated at `Settings::rank_tolerance`), which is exactly the optimal set
//! since C z is unique at the optimum. Its answer replaces z* only when it is feasible and its objective is
//! within 1e-6 relative (C z is held by construction); the multipliers of the first solve stay (for a convex QP
//! any dual optimum is complementary to any primal optimum). A problem with no objective rows is solved by the
//! second stage alone.
//!
//! When there are inequality or bound rows, the first solve carries a proximal term
//! 1e-9 max_j ||c_j||^2 ||z||^2/2 so that the iterates do not drift along null(C). Without them it does not:
//! Clarabel's answer is then its first KKT solve, and a curvature along null(C) of the size of Clarabel's static
//! regularisation (1e-8) defeats that solve's iterative refinement; with nothing but the zero cone the
//! iterations that follow diverge (seen: NaN after 152 iterations on a duplicated column).
//!
//! # Polish
//!
//! An interior point approaches a weakly active constraint only as the square root of the duality gap (1e-5
//! at a gap of 1e-10). So the answer is polished: with the rows Clarabel finds active (small slack or clearly
//! positive multiplier) held as equalities W z = w, the equality-constrained least-squares problem is solved
//! exactly by a null-space method (z = W^+ w + N u, u = (C N)^+ (d - C W^+ w), both pseudo-inverses by thin
//! SVD, so z is the minimum-norm point of that face), and its multipliers by least squares from
//! C^T (C z - d) = W^T y. The polished point replaces Clarabel's only when every row holds to 10 times
//! `Settings::feasibility_tolerance`, the multipliers have their signs and stationarity holds to 1e-9 (a
//! verified KKT point, hence optimal). When the first face fails, the polish starts from the rows with clearly
//! positive multipliers and, a bounded number of times, releases a held row of the wrong sign or holds the most
//! violated row. A held row that is violated means the held rows are inconsistent (more of them than the rank
//! of W, as a duplicated column makes likely), so the face's point is a least-squares compromise: the held
//! inequality or bound with the largest slack at Clarabel's point is released instead. Skipped when the
//! equalities are contradictory.
//!
//! # Retry
//!
//! A solve that ends in [`Status::IterationLimit`] is run once more with Clarabel's equilibration off, and the
//! retry's answer is taken when it is proven (any other status); the iterations of both count. Equilibration
//! has been seen to trap Clarabel in a cycle of four iterates (a duplicated column's problem and the same
//! problem without the copy: relative gap between 1.4e-2 and 4.1e-2 for 200 iterations; solved in 14 without
//! equilibration) and, with a singular C, to end in `DualInfeasible` on an objective bounded below.
//!
//! # Feasibility LP
//!
//! A solve that is still [`Status::IterationLimit`] after the retry, with inequality or bound rows, is followed
//! by the feasibility problem as a linear program (P = 0, q = 0, the same rows; with and, unless Clarabel
//! finds it feasible, without equilibration). Only its `PrimalInfeasible` or `AlmostPrimalInfeasible`
//! is taken: the status becomes a contradiction with that certificate's rows (x zero; the iterations of
//! every solve count); anything else leaves the iteration limit. Clarabel tests for infeasibility only once
//! the kappa/tau of its homogeneous embedding exceeds 1e9, and with a quadratic objective that can fail to
//! happen. Seen: no objective (so min ||z||^2/2, P = I), a x >= 0, -a x >= 1 and one equality row 3.8e-5 rad
//! from a. There kappa/tau peaked at 3e10 in iteration 6 (without the test passing) and then fell to 1e-226,
//! while x ran off along null(a) (x ~ 3e54 after 200 iterations; `NumericalError` after 187 without
//! equilibration). The same problem with P = 0 (or any P = p I with p <= 0.1) is `PrimalInfeasible` in 5 to 10
//! iterations. The same behaviour (kappa/tau falling, x growing) was seen without equality rows (inequalities
//! and bounds, no objective); in a sweep of random infeasible problems the LP also proved the ones with an
//! objective that had ended in the iteration limit.
//!
//! # Certificates are verified
//!
//! Every infeasibility certificate Clarabel returns (first solve, the min ||z||^2 check, the feasibility LP)
//! is checked on the original data before it is believed: with y its duals (those of the nonnegative cone
//! clipped at zero) and K z + s = h Clarabel's form of the rows, every point satisfying the rows has
//! ||z||_1 >= rho = -h^T y / ||K^T y||_inf. The claim is taken only when rho is at least 1e4 times the
//! largest distance of a row's hyperplane from the origin (|h_i| / ||k_i||); otherwise it is unproven
//! (`IterationLimit`), and the retries below run. Clarabel has been seen to claim infeasibility after a
//! single iteration on a feasible problem whose right-hand sides differ by orders of magnitude (and again
//! without equilibration); that certificate ruled out only the points within about the rows' own distance
//! from the origin, while genuine certificates rule out points far beyond it.
//!
//! # Rescaled retry
//!
//! A solve still unproven after the attempts above, whose right-hand sides' scale sigma (that largest
//! distance, as a power of two) is not 1, is solved once more in the units x = sigma x': every right-hand
//! side, bound and d divided by sigma, the matrices unchanged (the same solution set, exactly scaled); x and
//! the multipliers are scaled back. Its answer is taken when proven.
//!
//! # Contradictions
//!
//! The equalities are checked first: rows that, normalised, have full row rank are consistent; otherwise a
//! least-squares solve (thin SVD of E) decides. When E z = f is inconsistent,
//! f is replaced by its projection onto range(E), so that z minimises ||E z - f|| first (as LSEI's MODE 1),
//! and the status becomes [`Status::ContradictoryEqualities`] or, when the rest is still infeasible,
//! [`Status::ContradictoryBoth`]. The equality rows with a nonzero residual form their certificate
//! (E^T r = 0, f^T r > 0).
//!
//! # Status mapping
//!
//! - `Solved` -> [`Status::Optimal`].
//! - `AlmostSolved`, `MaxIterations`, `MaxTime`, `InsufficientProgress`, `NumericalError` with a finite
//!   iterate: [`Status::Optimal`] when the polish (below) turns the iterate into a verified KKT point; an
//!   unpolished `AlmostSolved` point is still [`Status::Optimal`] when its normalised constraint violation is
//!   below 1e-7 and its stationarity residual ||C^T (C z - d) - A^T lambda - E^T mu - nu||_inf is below 1e-7
//!   times the scale of the data; otherwise [`Status::IterationLimit`] with the last iterate.
//! - `PrimalInfeasible`, `AlmostPrimalInfeasible` -> [`Status::ContradictoryInequalities`] (x zero);
//!   `conflicting` holds the rows whose certificate dual is clearly positive (see `certificate`). Only with
//!   inequality or bound rows: without them the (consistent or projected) equalities are feasible, and the
//!   claim, seen with a singular C, is a numerical failure (as below).
//!   When such a point (or even a `Solved` one) violates the constraints by more than 1e-7, the strongly
//!   convex feasibility problem min ||z||^2 is solved as well, and its infeasibility certificate, if it finds one, makes the status a contradiction
//!   (Clarabel can miss an infeasibility when C is singular).
//! - a [`Status::IterationLimit`] left after the retry, with inequality or bound rows, becomes a contradiction
//!   when the feasibility LP is proven infeasible (see Feasibility LP).
//! - everything else (`DualInfeasible` cannot hold since the objective is bounded below, but has been seen
//!   with a singular C) -> [`Status::IterationLimit`] with x zero.
//!
//! x is never NaN: a non-finite iterate is replaced by zero with [`Status::IterationLimit`].

mod certificate;
mod conic;
mod duals;
mod polish;
mod residuals;
mod subspaces;

use clarabel::solver::SolverStatus;
use faer::Col;

use crate::{Constraint, Error, ProblemRef, Settings, Solution, Status};

use certificate::CERTIFICATE_TOLERANCE;
use conic::{Objective, Rows, Tuning, col_to_vec, run};
use polish::polish;
use residuals::{all_finite, cone_rows, rhs_scale, stationarity};
use subspaces::{deficient_row_space, equality_projection};

/// A row counts as active when its normalised slack is below this.
const ACTIVE_TOLERANCE: f64 = 1e-7;

/// Acceptance threshold of an `AlmostSolved` answer (violation and relative stationarity).
const ALMOST_TOLERANCE: f64 = 1e-7;

/// Clarabel's workspace. Clarabel's solver object is rebuilt on every solve (it is the cross-check, not the
/// real-time path), so the workspace holds nothing between solves.
#[derive(Debug, Default)]
pub struct ClarabelSolver {}

impl ClarabelSolver {
    /// An empty workspace.
    pub fn new() -> Self {
        ClarabelSolver {}
    }

    /// Solves a validated problem. See the module docs for the formulation and the status mapping.
    pub fn solve(
        &mut self,
        p: ProblemRef<'_>,
        s: &Settings,
        out: &mut Solution,
    ) -> Result<(), Error> {
        let n = p.num_columns();
        let (me, ma) = (p.e.nrows(), p.a.nrows());
        out.reset(n, ma, me);

        let eq = equality_projection(p, s);
        let f_used: Vec<f64> = match &eq {
            Some((proj, _)) => proj.clone(),
            None => col_to_vec(p.f),
        };
        let eq_conflict = eq.is_some();

        if n == 0 {
            // Nothing to solve for: only the right-hand sides decide.
            let ineq_bad: Vec<usize> = (0..ma).filter(|&i| p.b[i] > 0.0).collect();
            out.status = match (eq_conflict, ineq_bad.is_empty()) {
                (false, true) => Status::Optimal,
                (true, true) => Status::ContradictoryEqualities,
                (false, false) => Status::ContradictoryInequalities,
                (true, false) => Status::ContradictoryBoth,
            };
            if let Some((_, r)) = &eq {
                out.conflicting
                    .extend((0..me).filter(|&i| r[i] != 0.0).map(Constraint::Equality));
            }
            out.conflicting
                .extend(ineq_bad.into_iter().map(Constraint::Inequality));
            out.active_set.extend((0..me).map(Constraint::Equality));
            out.objective = p.objective(out.x.as_ref());
            return Ok(());
        }

        self.solve_as_given(p, s, &f_used, eq.as_ref(), out)?;
        // Still unproven, with right-hand sides far from 1: once more in units of their scale (see the
        // module docs, Rescaled retry).
        let sigma = rhs_scale(p);
        if out.status == Status::IterationLimit && sigma != 1.0 {
            let mut retry = Solution::default();
            self.solve_rescaled(p, s, sigma, &mut retry)?;
            let iterations = out.iterations + retry.iterations;
            if retry.status != Status::IterationLimit {
                std::mem::swap(out, &mut retry);
            }
            out.iterations = iterations;
        }
        Ok(())
    }

    /// The attempts on the problem as given: the default tuning, the retry without equilibration and the
    /// feasibility LP, each only while the answer is unproven.
    fn solve_as_given(
        &mut self,
        p: ProblemRef<'_>,
        s: &Settings,
        f_used: &[f64],
        eq: Option<&(Vec<f64>, Vec<f64>)>,
        out: &mut Solution,
    ) -> Result<(), Error> {
        self.attempt(p, s, f_used, eq, Tuning::DEFAULT, out)?;
        // Unproven: once more without equilibration (see the module docs, Retry).
        if out.status == Status::IterationLimit {
            let mut retry = Solution::default();
            self.attempt(p, s, f_used, eq, Tuning::RETRY, &mut retry)?;
            let iterations = out.iterations + retry.iterations;
            if retry.status != Status::IterationLimit {
                std::mem::swap(out, &mut retry);
            }
            out.iterations = iterations;
        }
        // Still unproven: the feasibility problem as a linear program (see the module docs, Feasibility LP).
        if out.status == Status::IterationLimit && cone_rows(p) > 0 {
            self.feasibility_lp(p, s, f_used, eq, out)?;
        }
        Ok(())
    }

    /// Solves `p` in the units x = sigma x' (sigma a power of two): every right-hand side, bound and d
    /// divided by sigma, the matrices unchanged, so the solution set scales exactly and the objective by
    /// 1/sigma^2. x and the multipliers are scaled back (the objective is evaluated on `p`).
    fn solve_rescaled(
        &mut self,
        p: ProblemRef<'_>,
        s: &Settings,
        sigma: f64,
        out: &mut Solution,
    ) -> Result<(), Error> {
        let scaled = |c: faer::ColRef<'_, f64>| Col::from_fn(c.nrows(), |i| c[i] / sigma);
        let (d, b, f) = (scaled(p.d), scaled(p.b), scaled(p.f));
        let (lower, upper) = (scaled(p.lower), scaled(p.upper));
        let q = ProblemRef {
            d: d.as_ref(),
            b: b.as_ref(),
            f: f.as_ref(),
            lower: lower.as_ref(),
            upper: upper.as_ref(),
            ..p
        };
        let eq = equality_projection(q, s);
        let f_used: Vec<f64> = match &eq {
            Some((proj, _)) => proj.clone(),
            None => col_to_vec(q.f),
        };
        self.solve_as_given(q, s, &f_used, eq.as_ref(), out)?;
        for v in [
            &mut out.x,
            &mut out.inequality_multipliers,
            &mut out.equality_multipliers,
            &mut out.bound_multipliers,
        ] {
            for j in 0..v.nrows() {
                v[j] *= sigma;
            }
        }
        out.objective = p.objective(out.x.as_ref());
        Ok(())
    }

    /// Solves the feasibility problem of `p` (equalities' right-hand side `f_used`) as a linear program, with
    /// and then without equilibration, and turns `out` into a contradiction when Clarabel proves it
    /// infeasible; otherwise only adds the iterations. See the module docs (Feasibility LP).
    fn feasibility_lp(
        &self,
        p: ProblemRef<'_>,
        s: &Settings,
        f_used: &[f64],
        eq: Option<&(Vec<f64>, Vec<f64>)>,
        out: &mut Solution,
    ) -> Result<(), Error> {
        let rows = Rows {
            p,
            f: f_used,
            extra: None,
        };
        for t in [Tuning::DEFAULT, Tuning::RETRY] {
            let lp = run(Objective::Zero, &rows, s, t)?;
            out.iterations += lp.iterations;
            match lp.status {
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
                    if all_finite(&lp.z) =>
                {
                    let iterations = out.iterations;
                    if self.report_contradiction(p, &lp.z, eq, iterations, out) {
                        return Ok(());
                    }
                }
                // Feasible, as far as Clarabel can tell: nothing to prove.
                SolverStatus::Solved => return Ok(()),
                _ => {}
            }
        }
        Ok(())
    }

    /// One attempt at a problem with at least one variable, with the equalities' right-hand side `f_used`
    /// (f, or its projection onto range(E) when `eq`, the projection and its residual, says they are
    /// contradictory) and Clarabel tuned by `t`.
    fn attempt(
        &mut self,
        p: ProblemRef<'_>,
        s: &Settings,
        f_used: &[f64],
        eq: Option<&(Vec<f64>, Vec<f64>)>,
        t: Tuning,
        out: &mut Solution,
    ) -> Result<(), Error> {
        let n = p.num_columns();
        let (me, ma) = (p.e.nrows(), p.a.nrows());
        out.reset(n, ma, me);
        let eq_conflict = eq.is_some();
        let rows = Rows {
            p,
            f: f_used,
            extra: None,
        };
        let null_space = deficient_row_space(p.c, s);
        let no_objective = null_space.as_ref().is_some_and(|v| v.nrows() == 0);

        // Rows in the nonnegative cone; with none the problem is feasible (E z = f is consistent or projected).
        let cone_rows = cone_rows(p);

        // Stage 1: the least-squares problem (skipped when the objective is identically zero).
        let d = col_to_vec(p.d);
        let first = if no_objective {
            run(Objective::MinNorm, &rows, s, t)?
        } else {
            // With a rank-deficient C the interior point drifts along null(C) (seen: 1e13 on a duplicated
            // column); a proximal term of 1e-9 times the largest diagonal entry of C^T C holds it. Its bias
            // is below Clarabel's tolerance, and the second stage and the polish remove it. Not without cone
            // rows: there is no interior point to drift, and the term, below Clarabel's static regularisation,
            // spoils its KKT solve (seen: NaN after 152 iterations on a duplicated column).
            let reg = if null_space.is_some() && cone_rows > 0 {
                let dmax = (0..n)
                    .map(|j| (0..p.c.nrows()).map(|i| p.c[(i, j)].powi(2)).sum::<f64>())
                    .fold(1.0, f64::max);
                1e-9 * dmax
            } else {
                0.0
            };
            run(Objective::LeastSquares(p.c, &d, reg), &rows, s, t)?
        };
        out.iterations = first.iterations;

        if !all_finite(&first.x) || !all_finite(&first.z) {
            out.status = Status::IterationLimit;
            out.x.fill(0.0);
            out.objective = p.objective(out.x.as_ref());
            return Ok(());
        }

        match first.status {
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
                if cone_rows > 0 =>
            {
                if !self.report_contradiction(p, &first.z, eq, first.iterations, out) {
                    // A certificate that does not hold on the original data proves nothing.
                    out.status = Status::IterationLimit;
                    out.objective = p.objective(out.x.as_ref());
                }
                return Ok(());
            }
            SolverStatus::Solved
            | SolverStatus::AlmostSolved
            | SolverStatus::MaxIterations
            | SolverStatus::MaxTime
            | SolverStatus::InsufficientProgress
            | SolverStatus::NumericalError => {}
            _ => {
                out.status = Status::IterationLimit;
                out.objective = p.objective(out.x.as_ref());
                return Ok(());
            }
        }

        for j in 0..n {
            out.x[j] = first.x[j];
        }
        if !no_objective {
            self.multipliers(p, &first.z, 0, out);
        }

        // Stage 2: the minimum-norm point of the optimal set.
        if let (Some(v), false) = (&null_space, no_objective) {
            let target: Vec<f64> = (0..v.nrows())
                .map(|r| (0..n).map(|j| v[(r, j)] * out.x[j]).sum())
                .collect();
            let rows2 = Rows {
                p,
                f: f_used,
                extra: Some((v.as_ref(), &target)),
            };
            let second = run(Objective::MinNorm, &rows2, s, t)?;
            out.iterations += second.iterations;
            if second.status == SolverStatus::Solved && all_finite(&second.x) {
                let z2 = Col::from_fn(n, |j| second.x[j]);
                let (o1, o2) = (p.objective(out.x.as_ref()), p.objective(z2.as_ref()));
                let (v1, v2) = (
                    p.max_violation(out.x.as_ref()),
                    p.max_violation(z2.as_ref()),
                );
                if o2 <= o1 + 1e-6 * (1.0 + o1) && v2 <= v1.max(1e-9) {
                    out.x.copy_from(&z2);
                }
            }
        }

        let polished = !eq_conflict && polish(p, s, out);
        out.objective = p.objective(out.x.as_ref());
        self.active_set(p, s, out);

        out.status = if eq_conflict {
            Status::ContradictoryEqualities
        } else {
            Status::Optimal
        };
        if let Some((_, r)) = eq {
            let rmax = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            out.conflicting.extend(
                (0..me)
                    .filter(|&i| r[i].abs() > CERTIFICATE_TOLERANCE * rmax)
                    .map(Constraint::Equality),
            );
        }
        // Clarabel's tolerances are relative to the size of its iterate: with a singular C on an infeasible
        // problem it has been seen to report Solved at x ~ 1e9 with violations of 0.3. So a point that
        // violates the constraints is never taken as optimal, whatever the status.
        let pf = ProblemRef {
            f: faer::ColRef::from_slice(f_used),
            ..p
        };
        let viol = pf.max_violation(out.x.as_ref());
        if !polished && (first.status != SolverStatus::Solved || viol > ALMOST_TOLERANCE) {
            let (stat, scale) = stationarity(p, out);
            if first.status != SolverStatus::AlmostSolved
                || eq_conflict
                || viol > ALMOST_TOLERANCE
                || stat > ALMOST_TOLERANCE * scale
            {
                out.status = Status::IterationLimit;
                // Clarabel can miss an infeasibility when C is singular (seen: AlmostSolved at x ~ 1e9);
                // the strongly convex feasibility problem min ||z||^2 tells.
                if viol > ALMOST_TOLERANCE && !no_objective {
                    let check = run(Objective::MinNorm, &rows, s, t)?;
                    out.iterations += check.iterations;
                    if matches!(
                        check.status,
                        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
                    ) && all_finite(&check.z)
                    {
                        let iterations = first.iterations + check.iterations;
                        if self.report_contradiction(p, &check.z, eq, iterations, out) {
                            return Ok(());
                        }
                    }
                }
            }
        }
        Ok(())
    }
}
