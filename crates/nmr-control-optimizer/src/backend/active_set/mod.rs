//! The native solver: an exact, dense, warm-startable dual active-set method (Goldfarb-Idnani) on the
//! least-squares form.
//!
//! # Method
//!
//! The problem min ||C z - d||^2 s.t. A z >= b, E z = f, lower <= z <= upper is solved as the quadratic program
//! min 1/2 z^T H z - (C^T d)^T z with H = C^T C, through a triangular factor H = R^T R:
//!
//! 1. QR of [C | d] gives R (n x n upper triangular, zero-padded when C has fewer rows than columns) and
//!    g = (Q^T d)_{1..n}, so that ||C z - d||^2 = ||R z - g||^2 + const and H = R^T R. Householder reflections
//!    for dense C; plane rotations row by row when the zeros of C make that cheaper (a Jacobian over a
//!    diagonal of damping rows, block-diagonal two-arm problems), chosen by an operation count. For n <= 7
//!    and a well-conditioned C (a bound on kappa(R) of at most 1e3) R and g come instead from the Cholesky
//!    factor of the Gram matrix [C d]^T [C d], formed explicitly: the same factor up to row signs, faster at
//!    these sizes, with errors near eps kappa(C)^2 that the bound keeps at the level of the QR's at
//!    kappa(C) = 1e3 (`factor::gram_cholesky`).
//! 2. If R is rank deficient (a diagonal entry below `rank_tolerance` times the largest, or no objective rows),
//!    an orthonormal basis V of its null space is found (Householder reflections of R's rows in order),
//!    and the term eps ||V^T z||^2, eps = 1e-10 max ||R e_j||^2 (eps = 1 with no objective), is added by
//!    rotations: R_e^T R_e = R^T R + eps V V^T. Proximal-point passes solve min ||C z - d||^2 +
//!    eps ||V^T (z - z_k)||^2 from z_0 = 0 until ||R (z_{k+1} - z_k)|| is negligible; started at 0 this converges
//!    to the minimum-norm optimal point when the optimal set is affine. The term leaves the directions the
//!    objective determines unbiased, so when the active normals do not reach into null(R) the first pass is
//!    already exact and the passes stop there. A last projection removes x's component in
//!    null(R) ∩ null(binding normals), where rounding is amplified by 1/eps. (If R's rows span everything
//!    after all, eps I instead and no projection.) R is kept apart from R_e for the centre solves.
//! 3. The dual active-set iterations work on the images m = R_e^{-T} n of the active normals: a thin
//!    orthonormal basis Q (n x q) and the triangle R_act with R_e^{-T} N = Q R_act, grown by Gram-Schmidt
//!    with re-orthogonalisation on every add and kept triangular by plane rotations on every drop. This is
//!    Goldfarb-Idnani's J = R_e^{-1} [Q Q2] without ever forming R_e^{-1} or the complement Q2: an add costs
//!    two triangular solves and O(n q). Equalities are added first and never dropped; bounds are constraints
//!    on single variables (normal e_j, whose forward substitution starts at j). A constraint is violated when
//!    (b_i - a_i z) > feasibility_tolerance (||a_i|| + |b_i|), which makes the test invariant to the scaling of
//!    rows and separates degenerate vertices from infeasibility.
//!
//!    On a large dense problem (n >= 16, no finite bounds) whose first scan finds at least a quarter of A's
//!    rows violated, the iterations move to y = R_e (x - x_unc) (`enter_y_space`): the images M = A R_e^{-1}
//!    of all rows are formed once, in long column updates; then an image is a row of M, a scan is
//!    M y - b', and a step is y += t zy, so an iteration does no triangular solve with R_e. The last scan is
//!    repeated on A x - b in x, where the iterations go on if R_e's conditioning hid a violation.
//! 4. A violated constraint whose normal lies in the span of the active normals, with no active inequality
//!    whose multiplier can shrink, proves infeasibility: its normal and the active ones combine to a Farkas
//!    certificate (reported in `Solution::conflicting`). Two checks guard that verdict, because the images
//!    m distort angles by R_e's conditioning: the dependence is confirmed on the normals themselves
//!    (`spans_normal`), and the violation must exceed the certificate's own rounding error
//!    (`certificate_significant`); a violation below it, at an ill-conditioned vertex, is accepted as met
//!    until the active set changes.
//! 5. Warm start: the previous active set is re-added (dependent or now invalid constraints are skipped), the
//!    equality-constrained optimum is computed, and negative multipliers are dropped one at a time before the
//!    iterations continue. It is only a hint: cold and warm solves reach the same optimum.
//!
//! Contradictory equalities (a dependent equality row with a different right-hand side) are replaced by the
//! least-squares compromise f' = E z*, z* minimising ||E z - f|| (as LSEI's MODE 1), and the rest of the problem is
//! solved on E z = f'.
//!
//! Tolerances: `feasibility_tolerance` is the violation test above; `rank_tolerance` is both the rank test of R
//! and the dependence test of a new normal (||m - Q Q^T m|| <= rank_tolerance ||m||).
//!
//! The solver allocates only when a problem's size grows beyond every previous one.
//!
//! # Files, by phase
//!
//! - [`objective`]: step 1, the factor R and g of [C | d].
//! - [`passes`]: step 2, the regularisation of a rank-deficient R and the proximal-point passes;
//!   [`min_norm`]: their last projection onto the minimum-norm point.
//! - [`active_factor`]: the thin factor Q, R_act of the active normals' images, with add and drop, and the
//!   optimum on the active face.
//! - [`iterations`] and [`pricing`]: step 3, the dual iterations and the scan for the most violated constraint;
//!   [`transformed`]: the same iterations in y = R_e (x - x_unc).
//! - [`certificate`]: step 4, the proof of infeasibility and its guards.
//! - [`warm_start`]: step 5, the equalities and the previous active set re-added.
//! - [`equalities`]: the least-squares compromise for contradictory equalities.
//! - [`verify`]: the last scan's residuals as the check of an `Optimal` answer.
//! - [`constraints`]: the constraint ids shared by all of them; [`workspace`]: the set-up of the buffers;
//!   [`tuning`]: every tuning constant, with the reason for its value.

mod active_factor;
mod certificate;
mod constraints;
mod equalities;
#[cfg(debug_assertions)]
mod invariants;
mod iterations;
mod min_norm;
mod objective;
mod passes;
mod pricing;
#[cfg(test)]
mod tests;
mod transformed;
mod tuning;
mod verify;
mod warm_start;
mod workspace;

pub(crate) use verify::Vouched;

use crate::{Constraint, Error, ProblemRef, Settings, Solution, Status};
use constraints::ConstraintId;
use objective::ObjectiveFactor;
use pricing::AScan;
use transformed::Transformed;
use warm_start::WarmStart;

/// Outcome of one run of the active-set iterations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    Optimal,
    Infeasible,
    IterationLimit,
    /// The factor cannot be continued in double precision (see `iterate`).
    NumericalFailure,
}

/// The coordinates the iterations run in (`transformed`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum Coords {
    /// In x (the usual case).
    #[default]
    X,
    /// In y = R_e (x - x_unc), with x still current (no step in y since x was computed).
    Y,
    /// In y, with x behind y after steps in y: `sync_x` brings it up to date.
    YAhead,
}

/// The active-set solver's workspace and warm start.
#[derive(Debug, Default)]
pub struct ActiveSetSolver {
    n: usize,
    ma: usize,
    me: usize,
    mc: usize,
    /// The objective's factor R, g (step 1) and its scratch.
    objective: ObjectiveFactor,
    /// The iterations in transformed coordinates (end of step 3).
    transformed: Transformed,
    /// The previous solve's active set (step 5).
    warm: WarmStart,
    /// Scratch (n x n, column-major): R^T and its reflections in `null_basis`, the Gram-Schmidt basis of the
    /// active normals in `spans_normal`.
    nb: Vec<f64>,
    /// For a rank-deficient R: an orthonormal basis V of its null space (n x k_null, column-major), and one of
    /// the span of the binding normals' coordinates V^T n on it (k_null x kb, `binding_null_coords`).
    vnull: Vec<f64>,
    k_null: usize,
    wb: Vec<f64>,
    /// What this solve's first pricing scan found in A x - b.
    a_scan: AScan,
    /// The factor of H: R, or R_e with the Tikhonov term; and the reciprocals of its diagonal, so that its
    /// triangular solves (several per iteration) multiply instead of dividing.
    re: Vec<f64>,
    re_inv: Vec<f64>,
    /// Q (n x q used, column-major): an orthonormal basis of the active normals' images R_e^{-T} N, so that
    /// R_e^{-T} N = Q R_act.
    qm: Vec<f64>,
    /// fill_dv's m = R_e^{-T} n and remainder zy, with their norms.
    mv: Vec<f64>,
    /// The constraint mv belongs to (None after set-up).
    mv_id: Option<ConstraintId>,
    zy: Vec<f64>,
    d2: f64,
    dm: f64,
    /// R_act (n x n, column-major, the leading q x q used), and the reciprocals of its diagonal: the
    /// triangular solves with R_act (one per iteration) then multiply instead of dividing, which shortens
    /// their chain of dependent operations (a division's latency is several multiplications').
    ra: Vec<f64>,
    ra_inv: Vec<f64>,
    /// A column-major (ma x n, as the caller stores it, so the copy is a memcpy) and b.
    acol: Vec<f64>,
    bvec: Vec<f64>,
    /// Row norms of A, computed on first use in a solve (negative: not yet).
    anorm: Vec<f64>,
    /// A x - b, the residuals of the pricing scan.
    ares: Vec<f64>,
    /// The x at which ares was last computed as A x - b (`scan_x_valid`: ares has not been overwritten
    /// since, by a scan in y or the polish's candidate), for the answer's check (`verify`).
    scan_x: Vec<f64>,
    scan_x_valid: bool,
    /// Whether the active constraints passed the exit's test at scan_x (`verify`; reset by every scan).
    face_verified: bool,
    /// Whether any variable has a finite bound (else the scan skips them).
    has_bounds: bool,
    /// E row-major (me x n), f (possibly replaced by a least-squares compromise), row norms.
    erow: Vec<f64>,
    fvec: Vec<f64>,
    enorm: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// The active set (constraint ids), its multipliers, and membership flags (per id).
    active: Vec<ConstraintId>,
    u: Vec<f64>,
    is_active: Vec<bool>,
    /// Number of equalities at the head of the active set.
    q_eq: usize,
    eq_dep: Vec<bool>,
    x: Vec<f64>,
    xunc: Vec<f64>,
    zk: Vec<f64>,
    dv: Vec<f64>,
    zv: Vec<f64>,
    rv: Vec<f64>,
    tmp: Vec<f64>,
    tmp2: Vec<f64>,
    /// Least-squares compromise work: (me + n) x (n + 1).
    lsq: Vec<f64>,
    iterations: usize,
    max_iterations: usize,
    feas_tol: f64,
    dep_tol: f64,
    /// Violated constraints accepted as met on the current active set, because their proof of infeasibility
    /// was within its own rounding error (`certificate_significant`); valid while `iterations == accepted_at`.
    accepted: Vec<ConstraintId>,
    accepted_at: usize,
    /// Whether x is the optimum on the active face, or was moved from it by steps that keep the active
    /// constraints tight (the invariant check tests them then).
    x_on_face: bool,
    /// The invariant check's scratch (2n; `invariants`).
    #[cfg(debug_assertions)]
    check: Vec<f64>,
}

impl ActiveSetSolver {
    /// An empty workspace (sized on the first solve).
    pub fn new() -> Self {
        ActiveSetSolver::default()
    }

    /// Forgets the warm start.
    pub fn forget_warm_start(&mut self) {
        self.warm.ids.clear();
        self.warm.dims = None;
    }

    /// Solves a problem. Checks its shapes and bounds first; non-finite data in C, d, A, b, E or f is detected
    /// from the solver's own factors and residuals (instead of a separate scan of every entry) and reported as
    /// [`ProblemRef::validate`] reports it.
    pub fn solve(
        &mut self,
        p: ProblemRef<'_>,
        s: &Settings,
        out: &mut Solution,
    ) -> Result<(), Error> {
        p.validate_structure()?;
        let (rank_def, _eps) = self.setup(&p, s);
        if !self.factors_finite() {
            p.validate()?;
        }
        self.a_scan = AScan::NotYet;
        self.scan_x_valid = false;
        self.face_verified = false;
        let (n, ma, me) = (self.n, self.ma, self.me);
        out.reset(n, ma, me);
        self.iterations = 0;
        self.accepted.clear();
        let dims = (n, ma, me);
        let use_warm = s.warm_start && self.warm.dims == Some(dims) && !self.warm.ids.is_empty();
        let (mut outcome, eq_bad) = self.run(rank_def, use_warm, out);
        let mut eq_contradiction = false;
        if eq_bad {
            eq_contradiction = true;
            self.equality_compromise();
            let (o, still_bad) = self.run(rank_def, use_warm, out);
            outcome = o;
            if still_bad {
                // Should not happen after the compromise; treat the remaining rows as consistent.
                outcome = Outcome::Optimal;
            }
        }
        // (A run that never priced, after an equality contradiction, has not looked at A.)
        if self.a_scan == AScan::NonFinite || (self.a_scan == AScan::NotYet && self.ma > 0) {
            p.validate()?;
        }
        out.iterations = self.iterations;
        match outcome {
            Outcome::Infeasible => {
                out.status = if eq_contradiction {
                    Status::ContradictoryBoth
                } else {
                    Status::ContradictoryInequalities
                };
                out.x.fill(0.0);
                self.x[..n].fill(0.0);
                out.objective = self.objective_at_x();
                self.warm.ids.clear();
                self.warm.dims = None;
                return Ok(());
            }
            Outcome::IterationLimit => out.status = Status::IterationLimit,
            Outcome::NumericalFailure => {
                out.status = Status::NumericalFailure;
                out.x.fill(0.0);
                self.x[..n].fill(0.0);
                out.objective = self.objective_at_x();
                self.warm.ids.clear();
                self.warm.dims = None;
                return Ok(());
            }
            Outcome::Optimal => {
                out.status = if eq_contradiction {
                    Status::ContradictoryEqualities
                } else {
                    Status::Optimal
                };
            }
        }
        for j in 0..n {
            let v = self.x[j];
            out.x[j] = if v.is_finite() { v } else { 0.0 };
        }
        let ids = self.ids();
        for (k, &id) in self.active.iter().enumerate() {
            let uk = self.u[k];
            match ids.kind(id) {
                Constraint::Inequality(i) => out.inequality_multipliers[i] = uk,
                Constraint::Equality(i) => out.equality_multipliers[i] = uk,
                Constraint::Lower(j) => out.bound_multipliers[j] = uk,
                Constraint::Upper(j) => out.bound_multipliers[j] = -uk,
            }
            out.active_set.push(ids.kind(id));
        }
        out.objective = self.objective_at_x();
        self.warm.ids.clear();
        for &id in &self.active {
            if !matches!(ids.kind(id), Constraint::Equality(_)) {
                self.warm.ids.push(id);
            }
        }
        self.warm.dims = Some(dims);
        Ok(())
    }
}
