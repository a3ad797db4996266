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

mod factor;
mod kernels;

use crate::columns::{copy_col, copy_mat};
use crate::{Constraint, Error, ProblemRef, Settings, Solution, Status};

use factor::{
    add_rows, add_tikhonov, givens_qr, gram_cholesky, householder_qr, null_space_trapezoid,
    null_space_upper, qr_costs, reciprocals, rotate_columns, row_supports, solve_upper,
    solve_upper_right, solve_upper_transpose, solve_upper_transpose_from, upper_times_acc,
};
use kernels::{LONG_COLUMNS, axpy, dot, gemv_acc, gemv_t, givens, norm2, orthogonalize};

/// Relative size of the Tikhonov term for a rank-deficient C (times max R_ii^2).
const TIKHONOV: f64 = 1e-10;
/// Maximum number of proximal-point passes for a rank-deficient C.
const MAX_PASSES: usize = 100;
/// A proof of infeasibility must exceed this many units of rounding (f64::EPSILON) of its own terms.
const CERTIFICATE_ROUNDING: f64 = 1e3;
/// So few incremental steps leave x and u at rounding level: no refresh from the factor after them (with 4,
/// the hard set's x errors move at the rounding level only).
const STEPS_WITHOUT_REFRESH: usize = 4;
/// A constraint the minimum-norm projection breaks joins its basis once its null-space coordinates exceed this
/// many times its norm (rounding level: the projection moved x along them, so they matter at that length).
const BROKEN_COORDS: f64 = 1e3 * f64::EPSILON;
/// The Gram matrix's Cholesky factor stands in for the QR of C when its bound on kappa_inf(R) is at most this
/// (`gram_cholesky`).
const GRAM_MAX_COND: f64 = 1e3;
/// The iterations move to the transformed coordinates y = R_e (x - x_unc) (`enter_y_space`) only from this
/// many variables: below it the two triangular solves an iteration saves cost less than the images of A.
const Y_MIN_N: usize = 16;
/// ... and when at least this fraction (1 / Y_VIOLATED_DIV) of A's rows is violated at the first scan: the
/// images cost about ma n^2 / 2 multiply-adds in long vector updates, an iteration saves about n^2 in two
/// triangular solves at about twice the cost per multiply-add, and the count of violated rows is the
/// estimate of the iterations to come (dev set: 35-38 of 80 on the dense random family, 1-4 of 80 on the
/// two-arm one).
const Y_VIOLATED_DIV: usize = 4;
/// Proximal passes stop when ||R (z_{k+1} - z_k)|| is below this times the scale of R z and g.
const PASS_TOL: f64 = 1e-13;

/// Whether the proximal passes are done, from the change chg of the last pass, prev_chg of the one before
/// (0 for none) and the scale of R z and g: when chg is negligible, or, on a fixed active face (`same_face`),
/// when the passes contract linearly at the rate rho = chg / prev_chg and the distance left to the limit, at
/// most rho / (1 - rho) chg, is already negligible (the confirming pass is then skipped).
fn passes_done(chg: f64, prev_chg: f64, scale: f64, same_face: bool) -> bool {
    if chg <= PASS_TOL * scale || chg == 0.0 {
        return true;
    }
    if !same_face || prev_chg.is_nan() || prev_chg <= 0.0 {
        return false;
    }
    let rho = chg / prev_chg;
    rho < 0.5 && chg * rho / (1.0 - rho) <= PASS_TOL * scale
}

/// The weight eps of the Tikhonov term for R's largest column norm rmax (1 with no objective).
fn tikhonov_eps(rmax: f64) -> f64 {
    if rmax == 0.0 {
        1.0
    } else {
        TIKHONOV * rmax * rmax
    }
}

/// Outcome of one run of the active-set iterations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    Optimal,
    Infeasible,
    IterationLimit,
}

/// The active-set solver's workspace and warm start.
#[derive(Debug, Default)]
pub struct ActiveSetSolver {
    n: usize,
    ma: usize,
    me: usize,
    mc: usize,
    /// [C | d] then its QR (still [C | d] after the Gram path), mc x (n+1) column-major.
    qr: Vec<f64>,
    /// R of C (n x n, column-major), and its largest diagonal entry.
    r: Vec<f64>,
    r_max: f64,
    /// Scratch (n x n, column-major): R^T and its reflections in `null_basis`, the Gram-Schmidt basis of the
    /// active normals in `spans_normal`.
    nb: Vec<f64>,
    /// For a rank-deficient R: an orthonormal basis V of its null space (n x k_null, column-major), and one of
    /// the span of the binding normals' coordinates V^T n on it (k_null x kb, `binding_null_coords`).
    vnull: Vec<f64>,
    k_null: usize,
    wb: Vec<f64>,
    /// Whether R and g came from the Cholesky factor of [C | d]'s Gram matrix (`gram_cholesky`; qr then still
    /// holds [C | d]) rather than from a QR, and the objective's residual C x - d (mc) on that path.
    gram: bool,
    cres: Vec<f64>,
    /// The squared residual of the objective that no z reduces (||d||^2 - ||g||^2).
    rss: f64,
    /// Whether this solve's first pricing scan has checked A x - b for non-finite entries, and found one.
    a_checked: bool,
    a_nonfinite: bool,
    /// Row supports of C, and the scratch of the row-by-row QR (R row-major, one row, R's row spans, rows
    /// already placed).
    row_first: Vec<usize>,
    row_last: Vec<usize>,
    rr: Vec<f64>,
    qr_row: Vec<f64>,
    rend: Vec<usize>,
    placed: Vec<bool>,
    /// g = (Q^T d)_{1..n}.
    g: Vec<f64>,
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
    mv_id: Option<usize>,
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
    /// The iterations in transformed coordinates (`enter_y_space`): the images M = A R_e^{-1} of A's rows
    /// (ma x n, column-major; `m_ready` once computed in a solve), b' = b - A x_unc, and the point
    /// y = R_e (x - x_unc), so that A x - b = M y - b' and a step moves y along the remainder zy itself.
    /// `ymode` while the iterations run on y, `x_stale` while x lags behind it; `y_eligible`: the problem
    /// qualifies (at least Y_MIN_N variables, no finite bounds, whose scan needs x).
    ym: Vec<f64>,
    bp: Vec<f64>,
    yv: Vec<f64>,
    m_ready: bool,
    ymode: bool,
    x_stale: bool,
    y_eligible: bool,
    /// Whether any variable has a finite bound (else the scan skips them).
    has_bounds: bool,
    /// E row-major (me x n), f (possibly replaced by a least-squares compromise), row norms.
    erow: Vec<f64>,
    fvec: Vec<f64>,
    enorm: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// The active set (constraint ids), its multipliers, and membership flags (per id).
    active: Vec<usize>,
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
    /// The previous solve's active set and its sizes.
    warm: Vec<usize>,
    warm_dims: Option<(usize, usize, usize)>,
    iterations: usize,
    max_iterations: usize,
    feas_tol: f64,
    dep_tol: f64,
    /// Violated constraints accepted as met on the current active set, because their proof of infeasibility
    /// was within its own rounding error (`certificate_significant`); valid while `iterations == accepted_at`.
    accepted: Vec<usize>,
    accepted_at: usize,
}

/// out = A z - b for the column-major A (b.len() rows, z.len() columns), by columns four per sweep: contiguous,
/// vectorisable updates instead of one short dot per row.
fn residuals(acol: &[f64], b: &[f64], z: &[f64], out: &mut [f64]) {
    for (r, bi) in out.iter_mut().zip(b) {
        *r = -bi;
    }
    gemv_acc(acol, b.len(), z.len(), 1.0, z, out);
}

/// Column `col` of the column-major `m` (leading dimension w.len()) <- w / norm: a new orthonormal basis column
/// from a Gram-Schmidt remainder and its norm.
fn set_unit_column(m: &mut [f64], col: usize, w: &[f64], norm: f64) {
    let n = w.len();
    let inv = 1.0 / norm;
    for (o, v) in m[col * n..col * n + n].iter_mut().zip(w) {
        *o = v * inv;
    }
}

fn grow(v: &mut Vec<f64>, len: usize) {
    if v.len() != len {
        v.resize(len, 0.0);
    }
}

impl ActiveSetSolver {
    /// An empty workspace (sized on the first solve).
    pub fn new() -> Self {
        ActiveSetSolver::default()
    }

    /// Forgets the warm start.
    pub fn forget_warm_start(&mut self) {
        self.warm.clear();
        self.warm_dims = None;
    }

    // ----- constraint ids: 0..ma rows of A, ma..ma+n lower bounds, ma+n..ma+2n upper bounds,
    // ma+2n..ma+2n+me equalities.

    fn constraint_of(&self, id: usize) -> Constraint {
        let (n, ma) = (self.n, self.ma);
        if id < ma {
            Constraint::Inequality(id)
        } else if id < ma + n {
            Constraint::Lower(id - ma)
        } else if id < ma + 2 * n {
            Constraint::Upper(id - ma - n)
        } else {
            Constraint::Equality(id - ma - 2 * n)
        }
    }

    /// n_id . v
    #[inline]
    fn ndot(&self, id: usize, v: &[f64]) -> f64 {
        let (n, ma) = (self.n, self.ma);
        if id < ma {
            let mut acc = 0.0;
            for (j, vj) in v[..n].iter().enumerate() {
                acc += self.acol[j * ma + id] * vj;
            }
            acc
        } else if id < ma + n {
            v[id - ma]
        } else if id < ma + 2 * n {
            -v[id - ma - n]
        } else {
            let i = id - ma - 2 * n;
            dot(&self.erow[i * n..i * n + n], v)
        }
    }

    /// The right-hand side of constraint id (n_id . z >= rhs, or = for an equality).
    #[inline]
    fn rhs(&self, id: usize) -> f64 {
        let (n, ma) = (self.n, self.ma);
        if id < ma {
            self.bvec[id]
        } else if id < ma + n {
            self.lo[id - ma]
        } else if id < ma + 2 * n {
            -self.hi[id - ma - n]
        } else {
            self.fvec[id - ma - 2 * n]
        }
    }

    /// The thin factor's view of constraint id: m = R_e^{-T} n_id, its coefficients dv[..q] = Q^T m on the
    /// active basis, the remainder zy = m - Q Q^T m orthogonal to it, and the norms d2 = ||zy||, dm = ||m||.
    ///
    /// In Goldfarb-Idnani terms J = R_e^{-1} [Q Q2] and dv = J^T n; only the q active columns Q are kept, so an
    /// add costs two triangular solves and O(n q) instead of forming R_e^{-1} and updating all n columns of
    /// J. A row's leading zeros (one arm of two, a bound) are skipped by the forward substitution.
    fn fill_dv(&mut self, id: usize) {
        let n = self.n;
        if self.mv_id != Some(id) {
            self.fill_mv(id);
            self.mv_id = Some(id);
        }
        let q = self.active.len();
        self.zy[..n].copy_from_slice(&self.mv[..n]);
        let (dm, d2) = orthogonalize(&self.qm, q, &mut self.zy[..n], &mut self.dv, &mut self.tmp2);
        self.d2 = d2;
        self.dm = dm;
    }

    /// mv <- m = R_e^{-T} n_id. It depends on the constraint alone (R_e is fixed for a solve), so a constraint
    /// re-examined after drops reuses it.
    fn fill_mv(&mut self, id: usize) {
        let (n, ma) = (self.n, self.ma);
        if self.m_ready && id < ma {
            // Row id of M = A R_e^{-1}.
            for (j, v) in self.mv[..n].iter_mut().enumerate() {
                *v = self.ym[j * ma + id];
            }
            return;
        }
        let mut mv = std::mem::take(&mut self.mv);
        self.normal_into(id, &mut mv);
        let start = mv[..n].iter().position(|&v| v != 0.0).unwrap_or(n);
        solve_upper_transpose_from(&self.re, n, n, start, &self.re_inv[..n], &mut mv[..n]);
        self.mv = mv;
    }

    /// With fill_dv done: whether n is (numerically) in the span of the active normals, and ||zy||.
    fn dv_dependent(&self) -> (bool, f64) {
        let q = self.active.len();
        let d2 = self.d2;
        (q >= self.n || d2 <= self.dep_tol * self.dm || d2 == 0.0, d2)
    }

    /// Appends constraint id to the factor (fill_dv must have been called for it, and it must be
    /// independent): the new basis column is zy / ||zy||, and R_act gains the column [dv[..q]; ||zy||].
    fn add_to_factor(&mut self, id: usize) {
        let n = self.n;
        let q = self.active.len();
        set_unit_column(&mut self.qm, q, &self.zy[..n], self.d2);
        self.ra[q * n..q * n + q].copy_from_slice(&self.dv[..q]);
        self.ra[q * n + q] = self.d2;
        self.ra_inv[q] = 1.0 / self.d2;
        self.active.push(id);
        self.is_active[id] = true;
    }

    /// Removes the active constraint at position l (its multiplier too), and with `keep_dv` carries fill_dv's
    /// view of the constraint being added over to the smaller basis instead of computing it again.
    ///
    /// The drop rotates Q's columns l..q (Q G) and lets the last one go. The coefficients dv = Q^T m rotate
    /// with them (G^T dv, the same rotations on a vector of q), and the remainder regains the component on the
    /// column let go: zy' = zy + (G^T dv)_(q-1) (Q G) e_(q-1). That is O(q + n) where Gram-Schmidt against
    /// the new basis is 4 n q; its rounding is of the same order, eps ||m||, since dv carries that already.
    fn drop_from_factor_keeping(&mut self, l: usize, keep_dv: bool) {
        let n = self.n;
        let q = self.active.len();
        let id = self.active.remove(l);
        self.u.remove(l);
        self.is_active[id] = false;
        // Shift columns l+1..q of R_act left.
        for j in l..q - 1 {
            let (a, b) = self.ra.split_at_mut((j + 1) * n);
            a[j * n..j * n + j + 2].copy_from_slice(&b[..j + 2]);
        }
        // Restore the triangle: column j has a sub-diagonal entry at row j+1.
        for j in l..q - 1 {
            let a = self.ra[j * n + j];
            let b = self.ra[j * n + j + 1];
            if b == 0.0 {
                continue;
            }
            let (c, s, h) = givens(a, b);
            self.ra[j * n + j] = h;
            self.ra[j * n + j + 1] = 0.0;
            for k in j + 1..q - 1 {
                let (x, y) = (self.ra[k * n + j], self.ra[k * n + j + 1]);
                self.ra[k * n + j] = c * x + s * y;
                self.ra[k * n + j + 1] = c * y - s * x;
            }
            rotate_columns(&mut self.qm, n, j, j + 1, c, s);
            if keep_dv {
                let (x, y) = (self.dv[j], self.dv[j + 1]);
                self.dv[j] = c * x + s * y;
                self.dv[j + 1] = c * y - s * x;
            }
        }
        reciprocals(&self.ra, n, q - 1, &mut self.ra_inv);
        if keep_dv {
            let last = self.dv[q - 1];
            axpy(last, &self.qm[(q - 1) * n..q * n], &mut self.zy[..n]);
            self.d2 = norm2(&self.zy[..n]);
        }
    }

    /// Removes the active constraint at position l (its multiplier too).
    fn drop_from_factor(&mut self, l: usize) {
        self.drop_from_factor_keeping(l, false);
    }

    /// x and u from the current factor: the optimum subject to the active constraints held as equalities.
    fn solve_eqp(&mut self) {
        let n = self.n;
        let q = self.active.len();
        self.x_stale = false;
        if q == 0 {
            self.x[..n].copy_from_slice(&self.xunc[..n]);
            if self.y_eligible {
                self.yv[..n].fill(0.0);
            }
            return;
        }
        for j in 0..q {
            let id = self.active[j];
            let b = self.rhs(id);
            self.rv[j] = b - self.ndot(id, &self.xunc);
        }
        // x = xunc + R_e^{-1} Q R_act^{-T} rv; y (for `enter_y_space`) is Q R_act^{-T} rv.
        self.face_step(self.y_eligible);
        for ((x, xu), wi) in self.x[..n]
            .iter_mut()
            .zip(&self.xunc[..n])
            .zip(&self.zv[..n])
        {
            *x = xu + wi;
        }
        self.u[..q].copy_from_slice(&self.rv[..q]);
    }

    /// The step on the active face for the active constraints' residuals r in rv[..q]: zv <- R_e^{-1} Q
    /// R_act^{-T} r (the step of smallest H_e-norm with N_A^T zv = r) and rv <- R_act^{-1} R_act^{-T} r (the
    /// multipliers' change, H_e zv = N_A rv); with `keep_y`, yv <- Q R_act^{-T} r (the step in y).
    fn face_step(&mut self, keep_y: bool) {
        let (n, q) = (self.n, self.active.len());
        solve_upper_transpose(&self.ra, n, q, &self.ra_inv[..q], &mut self.rv);
        let w = &mut self.zv[..n];
        w.fill(0.0);
        gemv_acc(&self.qm, n, q, 1.0, &self.rv[..q], w);
        if keep_y {
            self.yv[..n].copy_from_slice(w);
        }
        solve_upper(&self.re, n, n, &self.re_inv[..n], w);
        solve_upper(&self.ra, n, q, &self.ra_inv[..q], &mut self.rv);
    }

    /// solve_eqp, then drop negative inequality multipliers one at a time.
    fn solve_eqp_dual_feasible(&mut self) {
        loop {
            self.solve_eqp();
            let q = self.active.len();
            let mut worst = 0.0;
            let mut l = usize::MAX;
            let umax = self.u[..q].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for j in self.q_eq..q {
                if self.u[j] < -1e-14 * umax && self.u[j] < worst {
                    worst = self.u[j];
                    l = j;
                }
            }
            if l == usize::MAX {
                for j in self.q_eq..q {
                    if self.u[j] < 0.0 {
                        self.u[j] = 0.0;
                    }
                }
                return;
            }
            self.drop_from_factor(l);
            self.iterations += 1;
        }
    }

    /// ||a_i||, computed on first use in a solve (most rows are never violated, so most norms are never
    /// needed) and cached.
    fn a_row_norm(&mut self, i: usize) -> f64 {
        let mut nrm = self.anorm[i];
        if nrm < 0.0 {
            let ma = self.ma;
            let mut ss = 0.0;
            for j in 0..self.n {
                let v = self.acol[j * ma + i];
                ss += v * v;
            }
            nrm = ss.sqrt();
            self.anorm[i] = nrm;
        }
        nrm
    }

    /// The most violated inactive inequality or bound at x that has not been accepted as met, or None.
    fn most_violated(&mut self) -> Option<(usize, f64)> {
        let best = self.scan_violations::<false>();
        match best {
            // (Rare: only after an insignificant certificate. The check stays out of the common scan,
            // where it costs more than the scan.)
            Some((id, _)) if self.is_accepted(id) => self.scan_violations::<true>(),
            _ => best,
        }
    }

    /// most_violated's scan, skipping the accepted constraints if SKIP_ACCEPTED.
    fn scan_violations<const SKIP_ACCEPTED: bool>(&mut self) -> Option<(usize, f64)> {
        let (n, ma) = (self.n, self.ma);
        let mut best = None;
        let mut worst = 0.0;
        if self.ymode {
            residuals(
                &self.ym[..ma * n],
                &self.bp[..ma],
                &self.yv[..n],
                &mut self.ares[..ma],
            );
        } else {
            residuals(
                &self.acol,
                &self.bvec[..ma],
                &self.x[..n],
                &mut self.ares[..ma],
            );
        }
        let ares = &self.ares[..ma];
        if !self.a_checked {
            // A non-finite entry of A or b (or an x spoiled by one through a warm-started row) makes its
            // residual non-finite: inf * 0 is NaN, and NaN and inf propagate. The exact entry is found
            // afterwards by validate().
            self.a_checked = true;
            self.a_nonfinite = !ares.iter().fold(0.0, |acc, r| acc + r * 0.0).eq(&0.0);
        }
        for i in 0..ma {
            let s = self.ares[i];
            if s < 0.0 && !self.is_active[i] {
                let nrm = self.a_row_norm(i);
                if -s > self.feas_tol * (nrm + self.bvec[i].abs()) {
                    // -s / nrm > worst, tested as -s > worst nrm: a division only for a new worst row,
                    // not for every violated one (a dense scan finds dozens).
                    let nrm1 = if nrm > 0.0 { nrm } else { 1.0 };
                    if -s > worst * nrm1 && (!SKIP_ACCEPTED || !self.is_accepted(i)) {
                        worst = -s / nrm1;
                        best = Some((i, s));
                    }
                }
            }
        }
        if !self.has_bounds {
            return best;
        }
        for j in 0..n {
            let xj = self.x[j];
            let lo = self.lo[j];
            if lo > f64::NEG_INFINITY && !self.is_active[ma + j] {
                let s = xj - lo;
                if -s > self.feas_tol * (1.0 + lo.abs())
                    && -s > worst
                    && (!SKIP_ACCEPTED || !self.is_accepted(ma + j))
                {
                    worst = -s;
                    best = Some((ma + j, s));
                }
            }
            let hi = self.hi[j];
            if hi < f64::INFINITY && !self.is_active[ma + n + j] {
                let s = hi - xj;
                if -s > self.feas_tol * (1.0 + hi.abs())
                    && -s > worst
                    && (!SKIP_ACCEPTED || !self.is_accepted(ma + n + j))
                {
                    worst = -s;
                    best = Some((ma + n + j, s));
                }
            }
        }
        best
    }

    /// The inactive rows of A that the last scan found violated (its residuals are in ares).
    fn count_violated(&mut self) -> usize {
        let mut count = 0;
        for i in 0..self.ma {
            if !self.is_active[i] && self.row_broken(i) {
                count += 1;
            }
        }
        count
    }

    /// The dual active-set iterations from a dual-feasible start (x optimal on the active set, u >= 0, just
    /// computed by solve_eqp_dual_feasible). On return x is current, whichever coordinates the iterations ran
    /// in.
    fn iterate(&mut self, out: &mut Solution) -> Outcome {
        let n = self.n;
        // The caller has just computed x from the factor (solve_eqp_dual_feasible); x and u are refreshed
        // from it again only after more than STEPS_WITHOUT_REFRESH incremental steps.
        let mut refreshed_at = self.iterations;
        let mut first_scan = true;
        let outcome = 'run: loop {
            let found = self.most_violated();
            if first_scan {
                first_scan = false;
                if self.y_eligible
                    && found.is_some()
                    && !self.a_nonfinite
                    && self.count_violated() * Y_VIOLATED_DIV >= self.ma
                {
                    self.enter_y_space();
                }
            }
            let Some((p, mut sp)) = found else {
                if self.ymode {
                    // The scan in y priced M y - b', whose rounding R_e's conditioning amplifies (1e5 and more
                    // with a Tikhonov term): the verdict is taken on A x - b, in x, where the iterations go on
                    // if a row is still violated there.
                    self.sync_x();
                    self.ymode = false;
                    continue;
                }
                if self.iterations - refreshed_at <= STEPS_WITHOUT_REFRESH {
                    break 'run Outcome::Optimal;
                }
                // Recompute x from the factor to shed the drift of the incremental steps, then re-check,
                // unless the refresh dropped nothing and moved x by at most a hundredth of the violation
                // tolerance: |a . dx| <= ||a|| ||dx||, so no row or bound can then be violated by more than
                // 1.01 times the tolerance the scan just accepted.
                let before = self.iterations;
                self.sync_x();
                self.tmp2[..n].copy_from_slice(&self.x[..n]);
                self.solve_eqp_dual_feasible();
                if self.iterations == before {
                    let mut d2 = 0.0;
                    for (a, b) in self.x[..n].iter().zip(&self.tmp2[..n]) {
                        d2 += (a - b) * (a - b);
                    }
                    if d2.sqrt() <= 0.01 * self.feas_tol {
                        break 'run Outcome::Optimal;
                    }
                }
                refreshed_at = self.iterations;
                continue;
            };
            let mut up = 0.0;
            // Whether dv and zy still describe p against the current basis (carried over a drop).
            let mut dv_current = false;
            loop {
                if self.iterations >= self.max_iterations {
                    break 'run Outcome::IterationLimit;
                }
                let q = self.active.len();
                if !dv_current {
                    self.fill_dv(p);
                }
                let (mut dependent, d2) = self.dv_dependent();
                // r = R_act^{-1} d1
                self.rv[..q].copy_from_slice(&self.dv[..q]);
                solve_upper(&self.ra, n, q, &self.ra_inv[..q], &mut self.rv);
                let mut t1 = f64::INFINITY;
                let mut l = usize::MAX;
                for j in self.q_eq..q {
                    let rj = self.rv[j];
                    if rj > 0.0 {
                        let t = self.u[j] / rj;
                        if t < t1 {
                            t1 = t;
                            l = j;
                        }
                    }
                }
                // A dependent normal with no droppable multiplier proves infeasibility, but the test above
                // works on the images m = R_e^{-T} n, where R_e's conditioning (1e5 with a Tikhonov term) can
                // shrink an angle between independent normals below the tolerance. Such a claim is checked
                // on the normals themselves before it becomes a certificate.
                if dependent && t1 == f64::INFINITY && q < n && d2 > 0.0 && !self.spans_normal(p) {
                    dependent = false;
                }
                let t2 = if dependent {
                    f64::INFINITY
                } else {
                    -sp / (d2 * d2)
                };
                let t = t1.min(t2);
                if t == f64::INFINITY {
                    self.sync_x();
                    if !self.certificate_significant(p, sp) {
                        // p's violation is rounding at an ill-conditioned vertex: p is accepted as met
                        // until the active set changes, and the scan goes on.
                        if self.accepted_at != self.iterations {
                            self.accepted.clear();
                            self.accepted_at = self.iterations;
                        }
                        self.accepted.push(p);
                        break;
                    }
                    self.certificate(p, out);
                    break 'run Outcome::Infeasible;
                }
                for j in 0..q {
                    self.u[j] -= t * self.rv[j];
                }
                up += t;
                if dependent {
                    self.u[l] = 0.0;
                    self.drop_from_factor_keeping(l, true);
                    dv_current = true;
                    self.iterations += 1;
                    continue;
                }
                if self.ymode {
                    axpy(t, &self.zy[..n], &mut self.yv[..n]);
                    self.x_stale = true;
                } else {
                    // The primal step direction z = R_e^{-1} zy.
                    self.zv[..n].copy_from_slice(&self.zy[..n]);
                    solve_upper(&self.re, n, n, &self.re_inv[..n], &mut self.zv);
                    axpy(t, &self.zv[..n], &mut self.x[..n]);
                }
                if t2 <= t1 {
                    self.add_to_factor(p);
                    self.u.push(up);
                    self.iterations += 1;
                    break;
                }
                self.u[l] = 0.0;
                self.drop_from_factor_keeping(l, true);
                dv_current = true;
                self.iterations += 1;
                sp = if self.ymode && p < self.ma {
                    // (mv holds m_p: fill_dv(p) above.)
                    dot(&self.mv[..n], &self.yv[..n]) - self.bp[p]
                } else {
                    self.sync_x();
                    let b = self.rhs(p);
                    self.ndot(p, &self.x) - b
                };
                if sp >= 0.0 {
                    break;
                }
            }
        };
        self.sync_x();
        self.ymode = false;
        outcome
    }

    /// The images M = A R_e^{-1} (once per solve) and b' = b - A x_unc (once per x_unc), then the iterations
    /// go on in y = R_e (x - x_unc), which solve_eqp has just left in yv. There a scan is M y - b' (the same
    /// cost as A x - b), an image m_i = R_e^{-T} a_i is row i of M, and a step is y += t zy: the two
    /// triangular solves of an iteration in x (m_i and the step direction R_e^{-1} zy) are gone.
    /// (Not inlined: it runs once per solve at most, and inside `iterate` its code moved the small problems'
    /// loop: with it inlined, robot_arm7_iiwa_3 and infeasible_planes_0 took 1.03-1.04x the time.)
    #[inline(never)]
    fn enter_y_space(&mut self) {
        let (n, ma) = (self.n, self.ma);
        if !self.m_ready {
            self.ym[..ma * n].copy_from_slice(&self.acol[..ma * n]);
            solve_upper_right(
                &self.re,
                n,
                n,
                &self.re_inv[..n],
                &mut self.ym[..ma * n],
                ma,
            );
            self.m_ready = true;
        }
        residuals(
            &self.acol,
            &self.bvec[..ma],
            &self.xunc[..n],
            &mut self.bp[..ma],
        );
        for v in &mut self.bp[..ma] {
            *v = -*v;
        }
        self.ymode = true;
    }

    /// x = x_unc + R_e^{-1} y after steps in y.
    fn sync_x(&mut self) {
        if !self.x_stale {
            return;
        }
        let n = self.n;
        self.zv[..n].copy_from_slice(&self.yv[..n]);
        solve_upper(&self.re, n, n, &self.re_inv[..n], &mut self.zv);
        for ((x, xu), w) in self.x[..n]
            .iter_mut()
            .zip(&self.xunc[..n])
            .zip(&self.zv[..n])
        {
            *x = xu + w;
        }
        self.x_stale = false;
    }

    /// ||n_id||.
    fn normal_norm(&mut self, id: usize) -> f64 {
        let (n, ma) = (self.n, self.ma);
        if id < ma {
            self.a_row_norm(id)
        } else if id < ma + 2 * n {
            1.0
        } else {
            self.enorm[id - ma - 2 * n]
        }
    }

    /// Whether the certificate for the violated constraint p (violation sp < 0 at x, rv holding
    /// n_p = sum_j r_j n_j over the active set) proves more than its own rounding error.
    ///
    /// The active constraints hold on the face, so the combination fixes n_p . x there at sum_j r_j rhs_j, and
    /// the certificate's own measure of the violation is sc = sum_j r_j rhs_j - rhs_p, which needs no x. Both
    /// it and sp must exceed their rounding:
    /// - sc carries an error of about EPSILON (|rhs_p| + sum_j |r_j rhs_j|). At a degenerate vertex (three
    ///   constraints through one point in the plane) it is zero up to that, while sp can be 2e-10: x is the
    ///   vertex recomputed from an unconstrained optimum 4.5e5 away (C with condition 1.3e6), and the
    ///   cancellation leaves x that far off.
    /// - sp carries an error of about EPSILON (||n_p|| ||x|| + |b_p| + sum_j |r_j| (||n_j|| ||x|| + |rhs_j|))
    ///   from the combination's large coefficients at an ill-conditioned vertex.
    fn certificate_significant(&mut self, p: usize, sp: f64) -> bool {
        let xn = norm2(&self.x[..self.n]);
        let mut scale = self.normal_norm(p) * xn + self.rhs(p).abs();
        let mut sc = -self.rhs(p);
        let mut sc_scale = self.rhs(p).abs();
        for j in 0..self.active.len() {
            let id = self.active[j];
            let rj = self.rv[j];
            scale += rj.abs() * (self.normal_norm(id) * xn + self.rhs(id).abs());
            let t = rj * self.rhs(id);
            sc += t;
            sc_scale += t.abs();
        }
        let rounding = CERTIFICATE_ROUNDING * f64::EPSILON;
        -sp > rounding * scale && -sc > rounding * sc_scale
    }

    /// Whether constraint id has been accepted as met on the current active set.
    fn is_accepted(&self, id: usize) -> bool {
        self.accepted_at == self.iterations && self.accepted.contains(&id)
    }

    /// Fills out.conflicting for the violated constraint p whose normal is sum_j r_j n_j over the active set
    /// with r_j <= 0 for every active inequality (rv holds r).
    fn certificate(&self, p: usize, out: &mut Solution) {
        out.conflicting.clear();
        out.conflicting.push(self.constraint_of(p));
        let q = self.active.len();
        let rmax = self.rv[..q].iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for j in 0..q {
            if self.rv[j].abs() > 1e-12 * rmax {
                out.conflicting.push(self.constraint_of(self.active[j]));
            }
        }
    }

    /// Copies the data and factors C. Returns (rank_deficient, eps).
    fn setup(&mut self, p: &ProblemRef<'_>, s: &Settings) -> (bool, f64) {
        self.mv_id = None;
        let n = p.num_vars();
        let (mc, ma, me) = (p.c.nrows(), p.a.nrows(), p.e.nrows());
        self.n = n;
        self.mc = mc;
        self.ma = ma;
        self.me = me;
        self.max_iterations = s.max_iterations;
        self.feas_tol = s.feasibility_tolerance;
        self.dep_tol = s.rank_tolerance;
        grow(&mut self.qr, mc * (n + 1));
        copy_mat(&mut self.qr[..mc * n], p.c);
        copy_col(&mut self.qr[mc * n..mc * (n + 1)], p.d);
        grow(&mut self.r, n * n);
        grow(&mut self.g, n);
        grow(&mut self.cres, mc);
        // The scratch of every way of factoring C (the rotations' and the regularisation's included), grown
        // whichever one this solve takes: a later solve of the same sizes may take another, and must not
        // allocate.
        grow(&mut self.rr, n * n);
        grow(&mut self.qr_row, n);
        if self.rend.len() < n {
            self.rend.resize(n, 0);
        }
        if self.row_first.len() < mc {
            self.row_first.resize(mc, 0);
            self.row_last.resize(mc, 0);
            self.placed.resize(mc, false);
        }
        self.factor_objective();
        // The scale of R is its largest column norm (= C's largest column norm), not its largest diagonal
        // entry: without pivoting a diagonal can be tiny while its row is not (C = [1e-4, 0.6] gives
        // R_11 = 1e-4), and a Tikhonov term scaled by such a diagonal leaves R_e so close to singular that
        // independent constraints look dependent (a feasible problem was reported contradictory).
        let mut rmax: f64 = 0.0;
        let mut rmin = f64::INFINITY;
        for j in 0..n {
            rmax = rmax.max(norm2(&self.r[j * n..j * n + j + 1]));
            rmin = rmin.min(self.r[j * n + j].abs());
        }
        let rank_def = n > 0 && (rmax == 0.0 || rmin <= s.rank_tolerance * rmax);
        self.r_max = rmax;
        let eps = tikhonov_eps(rmax);
        grow(&mut self.re, n * n);
        self.re.copy_from_slice(&self.r);
        grow(&mut self.tmp, n.max(me) + n + 1);
        grow(&mut self.tmp2, n + 1);
        for v in [
            &mut self.mv,
            &mut self.zy,
            &mut self.x,
            &mut self.xunc,
            &mut self.zk,
            &mut self.dv,
            &mut self.zv,
            &mut self.rv,
        ] {
            grow(v, n.max(1));
        }
        grow(&mut self.nb, n * n);
        grow(&mut self.vnull, n * n);
        grow(&mut self.wb, n * n);
        self.k_null = 0;
        if rank_def {
            // The regularisation goes on R's null space only, R_e^T R_e = R^T R + eps V V^T: directions that the
            // objective determines are left unbiased, so a solve whose active normals do not reach into the null
            // space is exact after one pass. If R's rows span everything after all (a small pivot on an
            // independent column), eps I instead.
            self.k_null = self.null_basis();
            if self.k_null > 0 {
                let k = self.k_null;
                // (nb, n x n, is free after null_basis: the rows' scratch.)
                add_rows(
                    &mut self.re,
                    n,
                    &self.vnull,
                    k,
                    eps.sqrt(),
                    &mut self.nb,
                    &mut self.rr,
                    &mut self.tmp2,
                );
            } else {
                add_tikhonov(&mut self.re, n, eps, &mut self.nb, &mut self.rr);
            }
        }
        grow(&mut self.re_inv, n);
        reciprocals(&self.re, n, n, &mut self.re_inv);
        grow(&mut self.qm, n * n);
        grow(&mut self.ra, n * n);
        grow(&mut self.ra_inv, n);

        grow(&mut self.acol, ma * n);
        grow(&mut self.bvec, ma);
        grow(&mut self.anorm, ma);
        grow(&mut self.ares, ma);
        grow(&mut self.ym, ma * n);
        grow(&mut self.bp, ma);
        grow(&mut self.yv, n.max(1));
        self.m_ready = false;
        self.ymode = false;
        self.x_stale = false;
        copy_mat(&mut self.acol, p.a);
        copy_col(&mut self.bvec, p.b);
        self.anorm.fill(-1.0);
        grow(&mut self.erow, me * n);
        grow(&mut self.fvec, me);
        grow(&mut self.enorm, me);
        for j in 0..n {
            let col = p.e.col(j);
            for i in 0..me {
                self.erow[i * n + j] = col[i];
            }
        }
        for i in 0..me {
            self.fvec[i] = p.f[i];
            self.enorm[i] = norm2(&self.erow[i * n..i * n + n]);
        }
        grow(&mut self.lo, n);
        grow(&mut self.hi, n);
        copy_col(&mut self.lo, p.lower);
        copy_col(&mut self.hi, p.upper);
        self.has_bounds = self.lo[..n].iter().any(|&v| v > f64::NEG_INFINITY)
            || self.hi[..n].iter().any(|&v| v < f64::INFINITY);
        self.y_eligible = n >= Y_MIN_N && !self.has_bounds;
        let nid = ma + 2 * n + me;
        if self.is_active.len() != nid {
            self.is_active.resize(nid, false);
        }
        if self.eq_dep.len() != me {
            self.eq_dep.resize(me, false);
        }
        if self.active.capacity() < n + 1 {
            self.active.reserve(n + 1 - self.active.len());
        }
        if self.u.capacity() < n + 1 {
            self.u.reserve(n + 1 - self.u.len());
        }
        if self.accepted.capacity() < nid {
            self.accepted.reserve(nid - self.accepted.len());
        }
        if self.warm.capacity() < n + 1 {
            self.warm.reserve(n + 1 - self.warm.len());
        }
        (rank_def, eps)
    }

    /// R, g and the irreducible residual rss of [C | d] (in qr): from the Cholesky factor of its Gram matrix for
    /// a small, well-conditioned C (`gram_cholesky`); else by rotations row by row when the zeros of C make that
    /// cheaper, by Householder reflections otherwise.
    fn factor_objective(&mut self) {
        let (n, mc) = (self.n, self.mc);
        self.gram = false;
        if let Some(dd) = gram_cholesky(&self.qr, mc, n, GRAM_MAX_COND, &mut self.r, &mut self.g) {
            self.gram = true;
            // (Cancels when the fit is close; objective_at_x does not use it on this path.)
            self.rss = (dd - dot(&self.g[..n], &self.g[..n])).max(0.0);
            return;
        }
        row_supports(&self.qr, mc, n, &mut self.row_first, &mut self.row_last);
        let (hh, rot) = qr_costs(mc, n, &self.row_first[..mc], &self.row_last[..mc]);
        if rot < hh {
            self.rss = givens_qr(
                &self.qr,
                mc,
                n,
                &self.row_first,
                &self.row_last,
                &mut self.rr,
                &mut self.g,
                &mut self.qr_row,
                &mut self.rend,
                &mut self.placed,
            );
            for j in 0..n {
                for i in 0..=j {
                    self.r[j * n + i] = self.rr[i * n + j];
                }
                for i in j + 1..n {
                    self.r[j * n + i] = 0.0;
                }
            }
            return;
        }
        householder_qr(&mut self.qr, mc, n + 1, n);
        self.r.fill(0.0);
        self.g.fill(0.0);
        let k = mc.min(n);
        for j in 0..n {
            let top = (j + 1).min(k);
            self.r[j * n..j * n + top].copy_from_slice(&self.qr[j * mc..j * mc + top]);
        }
        self.g[..k].copy_from_slice(&self.qr[n * mc..n * mc + k]);
        self.rss = self.qr[n * mc + k..n * mc + mc].iter().map(|v| v * v).sum();
    }

    /// Resets the factor to an empty active set.
    fn reset_factor(&mut self) {
        self.is_active.fill(false);
        self.active.clear();
        self.u.clear();
        self.q_eq = 0;
    }

    /// Adds the equalities and the warm constraints to an empty factor. Returns whether a dependent equality
    /// is inconsistent with the earlier ones (then out.conflicting holds the certificate: that row and the
    /// equalities it combines).
    fn build_active(&mut self, use_warm: bool, out: &mut Solution) -> bool {
        let (n, ma, me) = (self.n, self.ma, self.me);
        let mut bad = false;
        for i in 0..me {
            let id = ma + 2 * n + i;
            self.fill_dv(id);
            let (mut dep, d2) = self.dv_dependent();
            // As in `iterate`: a dependence seen through R_e^{-T} is confirmed on the normals themselves.
            if dep && self.active.len() < n && d2 > 0.0 && !self.spans_normal(id) {
                dep = false;
            }
            self.eq_dep[i] = dep;
            if dep {
                let q = self.active.len();
                self.rv[..q].copy_from_slice(&self.dv[..q]);
                solve_upper(&self.ra, n, q, &self.ra_inv[..q], &mut self.rv);
                let mut comb = 0.0;
                let mut scale = self.fvec[i].abs() + self.enorm[i];
                for j in 0..q {
                    let fj = self.fvec[self.active[j] - ma - 2 * n];
                    comb += self.rv[j] * fj;
                    scale += (self.rv[j] * fj).abs();
                }
                if (self.fvec[i] - comb).abs() > self.feas_tol * scale && !bad {
                    bad = true;
                    if out.conflicting.is_empty() {
                        self.certificate(id, out);
                    }
                }
            } else {
                self.add_to_factor(id);
                self.u.push(0.0);
            }
        }
        self.q_eq = self.active.len();
        if use_warm {
            for w in 0..self.warm.len() {
                let id = self.warm[w];
                if id >= ma + 2 * n || self.is_active[id] {
                    continue;
                }
                if id >= ma && id < ma + n && self.lo[id - ma] == f64::NEG_INFINITY {
                    continue;
                }
                if id >= ma + n && self.hi[id - ma - n] == f64::INFINITY {
                    continue;
                }
                if self.active.len() >= n {
                    break;
                }
                self.fill_dv(id);
                let (dep, _) = self.dv_dependent();
                if !dep {
                    self.add_to_factor(id);
                    self.u.push(0.0);
                }
            }
        }
        bad
    }

    /// x_unc for the proximal centre zk: zk + H_e^{-1} R^T (g - R zk) (full rank: R^{-1} g).
    fn unconstrained(&mut self, rank_def: bool) {
        let n = self.n;
        if !rank_def {
            self.xunc[..n].copy_from_slice(&self.g[..n]);
            // (Full rank: R_e is R.)
            solve_upper(&self.re, n, n, &self.re_inv[..n], &mut self.xunc);
            return;
        }
        // t = g - R zk
        self.tmp[..n].copy_from_slice(&self.g[..n]);
        upper_times_acc(&self.r, n, -1.0, &self.zk[..n], &mut self.tmp[..n]);
        // v = R^T t
        for j in 0..n {
            self.tmp2[j] = dot(&self.r[j * n..j * n + j + 1], &self.tmp[..j + 1]);
        }
        solve_upper_transpose(&self.re, n, n, &self.re_inv[..n], &mut self.tmp2);
        solve_upper(&self.re, n, n, &self.re_inv[..n], &mut self.tmp2);
        for j in 0..n {
            self.xunc[j] = self.zk[j] + self.tmp2[j];
        }
    }

    /// ||R v|| for v = x - zk, and max(||R x||, ||g||).
    fn pass_change(&mut self) -> (f64, f64) {
        let n = self.n;
        if n < LONG_COLUMNS {
            // Short rows: both products in one walk of R's rows costs less than two column passes and their
            // set-up (n = 7: 672 instructions against 1 037).
            let (mut num, mut rx) = (0.0, 0.0);
            for i in 0..n {
                let (mut a, mut b) = (0.0, 0.0);
                for j in i..n {
                    let rij = self.r[j * n + i];
                    a += rij * (self.x[j] - self.zk[j]);
                    b += rij * self.x[j];
                }
                num += a * a;
                rx += b * b;
            }
            return (num.sqrt(), rx.sqrt().max(norm2(&self.g[..n])));
        }
        // Long rows: by contiguous column updates (n = 40: 2 000 instructions against 15 000 for the walk
        // with stride n). (zv and tmp2 are free here: after the iterations, and in the polish's
        // project_once, which holds tmp.)
        for ((d, x), z) in self.zv[..n].iter_mut().zip(&self.x[..n]).zip(&self.zk[..n]) {
            *d = x - z;
        }
        self.tmp2[..n].fill(0.0);
        upper_times_acc(&self.r, n, 1.0, &self.zv[..n], &mut self.tmp2[..n]);
        let num = norm2(&self.tmp2[..n]);
        self.tmp2[..n].fill(0.0);
        upper_times_acc(&self.r, n, 1.0, &self.x[..n], &mut self.tmp2[..n]);
        let rx = norm2(&self.tmp2[..n]);
        (num, rx.max(norm2(&self.g[..n])))
    }

    /// Pass 1 as one step on the active face, when that step is the whole pass and the last: taken (x and u
    /// moved, true) when the multipliers stay valid, the pricing scan finds nothing violated, and the passes'
    /// test then ends them; else x is left as it was (false) and the pass runs in full. zk holds the centre
    /// x0 = x (pass 0's optimum); `prev_chg` is pass 0's change.
    ///
    /// Pass 1 differs from pass 0 only by its centre, so on an unchanged active set its optimum is x0 + dx with
    /// H_e dx = eps V V^T x0 + N du and N^T dx = 0: with h = R_e^{-T} eps V V^T x0, dx = R_e^{-1} (I - Q Q^T) h
    /// and du = -R_act^{-1} Q^T h. That is two triangular solves with R_e and two passes over Q in place of the
    /// full pass's new unconstrained optimum and face solve (its scan stays). Uses zv, rv and tmp2.
    /// (Kept out of `run`, which every solve runs: with it inlined there the full-rank n = 7 problems took
    /// 1.04-1.06x the time. This alone left them at 1.035-1.058x; with eps recomputed rather than kept in a
    /// field of its own as well, a noisy 5-round run put them at 0.97-1.02x.)
    #[inline(never)]
    fn next_pass_on_the_face(&mut self, prev_chg: f64) -> bool {
        let (n, k, q) = (self.n, self.k_null, self.active.len());
        if k == 0 {
            return false;
        }
        // h = R_e^{-T} eps V (V^T x).
        gemv_t(&self.vnull, n, k, &self.x[..n], &mut self.tmp2[..k]);
        self.zv[..n].fill(0.0);
        let eps = tikhonov_eps(self.r_max);
        gemv_acc(&self.vnull, n, k, eps, &self.tmp2[..k], &mut self.zv[..n]);
        solve_upper_transpose(&self.re, n, n, &self.re_inv[..n], &mut self.zv);
        // c = Q^T h, h - Q c, then dx = R_e^{-1} (h - Q c) and -du = R_act^{-1} c.
        gemv_t(&self.qm, n, q, &self.zv[..n], &mut self.rv[..q]);
        gemv_acc(&self.qm, n, q, -1.0, &self.rv[..q], &mut self.zv[..n]);
        solve_upper(&self.re, n, n, &self.re_inv[..n], &mut self.zv);
        solve_upper(&self.ra, n, q, &self.ra_inv[..q], &mut self.rv);
        if (self.q_eq..q).any(|j| {
            let u = self.u[j] - self.rv[j];
            u.is_nan() || u < 0.0
        }) {
            return false;
        }
        axpy(1.0, &self.zv[..n], &mut self.x[..n]);
        // (The scan leaves rv alone; pass_change uses zv and tmp2, and measures x - zk = dx.)
        let done = self.most_violated().is_none() && {
            let (chg, scale) = self.pass_change();
            passes_done(chg, prev_chg, scale, true)
        };
        if !done {
            self.x[..n].copy_from_slice(&self.zk[..n]);
            return false;
        }
        for j in 0..q {
            self.u[j] -= self.rv[j];
        }
        true
    }

    /// One step of iterative refinement on the active face: with r = rhs_A - N_A^T x, the residual of the active
    /// constraints at x, x += R_e^{-1} Q R_act^{-T} r and u += R_act^{-1} R_act^{-T} r, the correction of
    /// smallest H_e-norm that makes N_A^T x = rhs_A and keeps H_e x - N_A u as it was. With a Tikhonov term
    /// R_e is conditioned 1e5 and worse, and the face's x computed from the unconstrained optimum carries
    /// errors of that size: on a 32-variable problem with 17 objective rows the active rows were met only
    /// to 1.8e-8 of their norm, 1e-15 after one step.
    fn refine_on_the_face(&mut self) {
        let n = self.n;
        let q = self.active.len();
        if q == 0 {
            return;
        }
        let ma = self.ma;
        // Many active rows: A's rows by one column-major pass, not one strided dot product each.
        let by_pass = 4 * q >= ma;
        if by_pass {
            residuals(
                &self.acol,
                &self.bvec[..ma],
                &self.x[..n],
                &mut self.ares[..ma],
            );
        }
        let mut rmax: f64 = 0.0;
        for j in 0..q {
            let id = self.active[j];
            let r = if by_pass && id < ma {
                -self.ares[id]
            } else {
                self.rhs(id) - self.ndot(id, &self.x)
            };
            self.rv[j] = r;
            rmax = rmax.max(r.abs());
        }
        if rmax == 0.0 || !rmax.is_finite() {
            return;
        }
        self.face_step(false);
        axpy(1.0, &self.zv[..n], &mut self.x[..n]);
        for j in 0..q {
            let v = self.u[j] + self.rv[j];
            // (An inequality's multiplier stays non-negative.)
            self.u[j] = if j >= self.q_eq { v.max(0.0) } else { v };
        }
    }

    /// One complete solve of the problem held in the workspace (with fvec possibly replaced). Returns the
    /// outcome and whether a dependent equality was inconsistent.
    fn run(&mut self, rank_def: bool, use_warm: bool, out: &mut Solution) -> (Outcome, bool) {
        let n = self.n;
        self.reset_factor();
        let eq_bad = self.build_active(use_warm, out);
        if eq_bad {
            return (Outcome::Optimal, true);
        }
        self.zk[..n].fill(0.0);
        let mut outcome;
        let mut pass = 0;
        let mut prev_chg = 0.0;
        loop {
            let iterations_before = self.iterations;
            self.unconstrained(rank_def);
            self.solve_eqp_dual_feasible();
            outcome = self.iterate(out);
            if outcome != Outcome::Optimal || !rank_def {
                break;
            }
            // With the regularisation on null(R) only, the pass's optimum is the problem's own (its KKT
            // residual is eps V V^T x) once x has no null-space component that the active normals reach: the
            // rest of V^T x is rounding in directions the objective and the active constraints ignore, which
            // the polish projects away.
            if self.k_null > 0 && !self.null_coupled_exceeds(0.01 * self.feas_tol) {
                break;
            }
            let (chg, scale) = self.pass_change();
            pass += 1;
            let same_face = self.iterations == iterations_before;
            if pass >= MAX_PASSES || passes_done(chg, prev_chg, scale, same_face) {
                break;
            }
            prev_chg = chg;
            self.zk[..n].copy_from_slice(&self.x[..n]);
            if pass == 1 && self.next_pass_on_the_face(prev_chg) {
                break;
            }
        }
        if outcome == Outcome::Optimal && rank_def {
            self.refine_on_the_face();
            self.min_norm_polish();
        }
        (outcome, false)
    }

    /// Writes the normal of constraint id into w (n).
    fn normal_into(&self, id: usize, w: &mut [f64]) {
        let (n, ma) = (self.n, self.ma);
        if id < ma {
            for (j, v) in w[..n].iter_mut().enumerate() {
                *v = self.acol[j * ma + id];
            }
        } else if id < ma + 2 * n {
            w[..n].fill(0.0);
            if id < ma + n {
                w[id - ma] = 1.0;
            } else {
                w[id - ma - n] = -1.0;
            }
        } else {
            let i = id - ma - 2 * n;
            w[..n].copy_from_slice(&self.erow[i * n..i * n + n]);
        }
    }

    /// Whether the normal of constraint id lies in the span of the active normals, judged in the original
    /// space: ||n - P n|| <= rank_tolerance ||n||, P the orthogonal projection on the active normals (two-pass
    /// Gram-Schmidt into nb). This is the dependence test without R_e's distortion; it costs O(n q^2) and runs
    /// only when the test on the images has claimed a dependence that would decide the outcome. Uses tmp, tmp2,
    /// zv and nb; leaves dv, rv, zy and the factor alone.
    fn spans_normal(&mut self, id: usize) -> bool {
        let n = self.n;
        let q = self.active.len();
        let mut w = std::mem::take(&mut self.tmp);
        let mut rank = 0;
        for k in 0..q {
            self.normal_into(self.active[k], &mut w);
            let (_, nw) = orthogonalize(&self.nb, rank, &mut w[..n], &mut self.zv, &mut self.tmp2);
            // The active normals are independent (the factor holds them); a zero remainder is skipped all
            // the same.
            if nw > 0.0 {
                set_unit_column(&mut self.nb, rank, &w[..n], nw);
                rank += 1;
            }
        }
        self.normal_into(id, &mut w);
        let (n0, nw) = orthogonalize(&self.nb, rank, &mut w[..n], &mut self.zv, &mut self.tmp2);
        self.tmp = w;
        nw <= self.dep_tol * n0
    }

    /// An orthonormal basis of the null space of R into vnull (n x k); returns k. A row of R within
    /// rank_tolerance max ||R e_j|| of the span of the rows before it is dependent ([`null_space_upper`]). R's
    /// pivots are no shortcut: the QR has no pivoting, and after a dependent column the next pivot can be
    /// small although its column is independent (all three singular-arm problems of the development set have
    /// 3-4 small pivots for a null space of 2).
    #[inline(never)]
    fn null_basis(&mut self) -> usize {
        let (n, mc) = (self.n, self.mc);
        let tol_r = self.dep_tol * self.r_max;
        if mc < n {
            // (R's rows from mc on are zero.)
            let (coef, scratch) = self.tmp.split_at_mut(n);
            if let Some(k) =
                null_space_trapezoid(&self.r, n, mc, tol_r, &mut self.vnull, coef, scratch)
            {
                return k;
            }
        }
        null_space_upper(
            &self.r,
            self.n,
            tol_r,
            &mut self.nb,
            &mut self.rv,
            &mut self.vnull,
        )
    }

    /// The coordinates on the null basis V of every normal that binds at x: an orthonormal basis B of their span
    /// in R^k (into wb, k x kb, leading dimension k; returns kb).
    ///
    /// Binding are, besides the active constraints, the inactive rows and bounds that hold with equality at x
    /// (slack within the violation tolerance, from the last pricing scan, which priced this x). A constraint
    /// with a zero multiplier at a degenerate optimum is dropped or kept by rounding (cold and warm solves
    /// differed so), and the minimum-norm point keeps it all the same.
    fn binding_null_coords(&mut self) -> usize {
        let (n, ma, tol) = (self.n, self.ma, self.feas_tol);
        let mut w = std::mem::take(&mut self.tmp);
        let mut kb = 0;
        for a in 0..self.active.len() {
            self.add_null_coords(self.active[a], self.dep_tol, &mut kb, &mut w);
        }
        for i in 0..ma {
            // (A slack below 1e4 tol (1 + |b_i|) first, so that only candidates need their norm: a row with a
            // larger norm that binds is left to the polish's own check.)
            let s = self.ares[i];
            if !self.is_active[i]
                && s <= 1e4 * tol * (1.0 + self.bvec[i].abs())
                && s <= tol * (self.a_row_norm(i) + self.bvec[i].abs())
            {
                self.add_null_coords(i, self.dep_tol, &mut kb, &mut w);
            }
        }
        for j in 0..n {
            let (xj, lo, hi) = (self.x[j], self.lo[j], self.hi[j]);
            // (An infinite bound never binds: inf <= inf would say it does.)
            if lo > f64::NEG_INFINITY
                && !self.is_active[ma + j]
                && xj - lo <= tol * (1.0 + lo.abs())
            {
                self.add_null_coords(ma + j, self.dep_tol, &mut kb, &mut w);
            }
            if hi < f64::INFINITY
                && !self.is_active[ma + n + j]
                && hi - xj <= tol * (1.0 + hi.abs())
            {
                self.add_null_coords(ma + n + j, self.dep_tol, &mut kb, &mut w);
            }
        }
        self.tmp = w;
        kb
    }

    /// Whether the part of x's null-space coordinates c = V^T x that the active normals reach, ||B^T c|| with B
    /// an orthonormal basis of their coordinates (as `binding_null_coords` builds it, active normals only),
    /// exceeds tol; B is built one normal at a time and the sum stops as soon as it does. Uses dv for c.
    #[inline(never)]
    fn null_coupled_exceeds(&mut self, tol: f64) -> bool {
        let (n, k) = (self.n, self.k_null);
        gemv_t(&self.vnull, n, k, &self.x[..n], &mut self.dv[..k]);
        let mut w = std::mem::take(&mut self.tmp);
        let (mut kb, mut sum) = (0, 0.0);
        let mut exceeds = false;
        for a in 0..self.active.len() {
            if self.add_null_coords(self.active[a], self.dep_tol, &mut kb, &mut w) {
                let t = dot(&self.wb[(kb - 1) * k..kb * k], &self.dv[..k]);
                sum += t * t;
                if sum.sqrt() > tol {
                    exceeds = true;
                    break;
                }
            }
        }
        self.tmp = w;
        exceeds
    }

    /// Adds constraint id's normal to the basis B of `binding_null_coords` (kb columns so far), unless B
    /// already spans R^k or the normal's coordinates are within tol ||n|| of its span (with tol =
    /// rank_tolerance, a normal whose coordinates V^T n are that small lies in R's row space and adds
    /// nothing). Returns whether B grew. `w` (n) is scratch.
    fn add_null_coords(&mut self, id: usize, tol: f64, kb: &mut usize, w: &mut [f64]) -> bool {
        let (n, k) = (self.n, self.k_null);
        if *kb == k {
            return false;
        }
        self.normal_into(id, w);
        let n0 = norm2(&w[..n]);
        let c = &mut self.zy[..k];
        gemv_t(&self.vnull, n, k, &w[..n], c);
        let (_, cw) = orthogonalize(&self.wb, *kb, c, &mut self.rv, &mut self.tmp2);
        if cw > tol * n0 {
            set_unit_column(&mut self.wb, *kb, c, cw);
            *kb += 1;
            return true;
        }
        false
    }

    /// The part of x's null-space coordinates c = V^T x that B's kb columns (`binding_null_coords`) do not
    /// reach, which lies in K = null(R) ∩ null(binding normals): left in zy[..k], and its norm returned.
    fn null_free_part(&mut self, kb: usize) -> f64 {
        let (n, k) = (self.n, self.k_null);
        let c = &mut self.zy[..k];
        gemv_t(&self.vnull, n, k, &self.x[..n], c);
        orthogonalize(&self.wb, kb, c, &mut self.rv, &mut self.tmp2).1
    }

    /// The last step of a rank-deficient solve: x <- its component in the row space of [R; N_act^T], that is
    /// x minus its projection on K = null(R) ∩ null(N_act^T) = V null(B^T) (`null_free_part`).
    ///
    /// Points that differ from x by a vector of K have the same objective and the same active constraints, so
    /// the component of x in K is pure excess norm. The proximal passes keep it at zero in exact arithmetic,
    /// but a direction of curvature eps keeps the first pass's rounding error amplified by 1/eps (seen: 2e-3
    /// on duplicated columns with one objective row, 2e-7 on a singular arm). The projection removes it
    /// outright. It is kept only if it leaves the objective and every constraint as they were (within the
    /// tolerances). With V known this costs O(n k q) instead of a basis of the whole row space.
    #[inline(never)]
    fn min_norm_polish(&mut self) {
        let (n, k) = (self.n, self.k_null);
        if k == 0 {
            // R's rows span everything: the optimum is unique and x is it.
            return;
        }
        let mut kb = self.binding_null_coords();
        let mut w = std::mem::take(&mut self.tmp);
        // A broken constraint joins B however small its coordinates (down to BROKEN_COORDS): the move broke
        // it, so at this move's length they matter (a row within 1e-9 of R's row space, moved 0.8 along K,
        // changes by 1e-9).
        let tol = BROKEN_COORDS;
        // At most k rounds: each adds a direction to B or ends.
        while kb < k && self.project_once(kb) {
            // The projection broke an inactive constraint that binds at x (a zero multiplier at a degenerate
            // optimum, dropped or kept by rounding): its normal joins B, and the projection is tried again.
            let (ma, mut grew) = (self.ma, false);
            for i in 0..ma {
                if self.row_broken(i) {
                    grew |= self.add_null_coords(i, tol, &mut kb, &mut w);
                }
            }
            for j in 0..n {
                let (below, above) = self.bound_broken(j);
                if below {
                    grew |= self.add_null_coords(ma + j, tol, &mut kb, &mut w);
                }
                if above {
                    grew |= self.add_null_coords(ma + n + j, tol, &mut kb, &mut w);
                }
            }
            if !grew {
                break;
            }
        }
        self.tmp = w;
    }

    /// One try of the polish with B's kb columns: x_mn = x - V c_K into zk. Applies it (x <- x_mn) and returns
    /// false when it is negligible or keeps the objective and every constraint; returns true, x unchanged,
    /// when it breaks an inequality or bound (then ares holds A x_mn - b); false, x unchanged, when it breaks
    /// the objective or an equality.
    fn project_once(&mut self, kb: usize) -> bool {
        let (n, k) = (self.n, self.k_null);
        let moved = self.null_free_part(kb);
        // x_mn = x - V c_K, into zk (free after the passes); ||x - x_mn|| = ||c_K||.
        self.zk[..n].copy_from_slice(&self.x[..n]);
        gemv_acc(&self.vnull, n, k, -1.0, &self.zy[..k], &mut self.zk[..n]);
        // Nothing to remove (the passes already converged to the minimum-norm point): keep x without the
        // checks below. (Not "the projection is no shorter": a null-space error of 2e-7 on an x of norm 7.8
        // shortens it by 3e-15, within the rounding of the norms, and was kept.)
        if moved <= 0.01 * self.feas_tol {
            return false;
        }
        // Same objective: ||R (x - x_mn)|| negligible against ||R x|| and ||g|| (the passes' own test, with
        // x_mn in zk as the centre).
        let (chg, scale) = self.pass_change();
        if chg > PASS_TOL * scale {
            return false;
        }
        // Every constraint still holds: rows and bounds within the violation test, equalities as well.
        let (ma, me) = (self.ma, self.me);
        for i in 0..me {
            let r = dot(&self.erow[i * n..i * n + n], &self.zk[..n]) - self.fvec[i];
            if r.abs() > self.feas_tol * (self.enorm[i] + self.fvec[i].abs()) {
                return false;
            }
        }
        residuals(
            &self.acol,
            &self.bvec[..ma],
            &self.zk[..n],
            &mut self.ares[..ma],
        );
        for i in 0..ma {
            if self.row_broken(i) {
                return true;
            }
        }
        for j in 0..n {
            if self.bound_broken(j) != (false, false) {
                return true;
            }
        }
        self.x[..n].copy_from_slice(&self.zk[..n]);
        false
    }

    /// Whether row i is violated by the residual in ares (the last scan's, or the polish's candidate's
    /// A x_mn - b), by the violation test.
    fn row_broken(&mut self, i: usize) -> bool {
        let s = self.ares[i];
        s < 0.0 && -s > self.feas_tol * (self.a_row_norm(i) + self.bvec[i].abs())
    }

    /// Whether the polish's candidate x_mn (in zk) breaks variable j's lower and upper bound.
    fn bound_broken(&self, j: usize) -> (bool, bool) {
        let (z, lo, hi) = (self.zk[j], self.lo[j], self.hi[j]);
        (
            lo - z > self.feas_tol * (1.0 + lo.abs()),
            z - hi > self.feas_tol * (1.0 + hi.abs()),
        )
    }

    /// Replaces fvec by E z*, z* a least-squares solution of E z = f (proximal passes on
    /// ||E z - f||^2 + eps ||z - z_k||^2).
    fn equality_compromise(&mut self) {
        let (n, me) = (self.n, self.me);
        let m = me + n;
        grow(&mut self.lsq, m * (n + 1));
        let mut emax: f64 = 0.0;
        for i in 0..me {
            emax = emax.max(self.enorm[i]);
        }
        let se = (TIKHONOV.sqrt()) * emax.max(f64::MIN_POSITIVE);
        self.zk[..n].fill(0.0);
        for _ in 0..20 {
            // [E | f - E zk; se I | 0]
            self.lsq.fill(0.0);
            for i in 0..me {
                let row = &self.erow[i * n..i * n + n];
                for j in 0..n {
                    self.lsq[j * m + i] = row[j];
                }
                self.lsq[n * m + i] = self.fvec[i] - dot(row, &self.zk[..n]);
            }
            for j in 0..n {
                self.lsq[j * m + me + j] = se;
            }
            householder_qr(&mut self.lsq, m, n + 1, n);
            for j in 0..n {
                self.tmp[j] = self.lsq[n * m + j];
            }
            // Solve the n x n triangle (leading dimension m).
            for j in (0..n).rev() {
                let piv = self.lsq[j * m + j];
                let xj = if piv != 0.0 { self.tmp[j] / piv } else { 0.0 };
                self.tmp[j] = xj;
                for i in 0..j {
                    self.tmp[i] -= xj * self.lsq[j * m + i];
                }
            }
            let step = norm2(&self.tmp[..n]);
            for j in 0..n {
                self.zk[j] += self.tmp[j];
            }
            if step <= 1e-15 * norm2(&self.zk[..n]) {
                break;
            }
        }
        for i in 0..me {
            self.fvec[i] = dot(&self.erow[i * n..i * n + n], &self.zk[..n]);
        }
    }

    /// ||C x - d||^2: on the Gram path from C itself, else from the QR of [C | d]: ||R x - g||^2 plus the
    /// residual of Q^T d below row n (a sum of squares, so no cancellation, and n^2/2 operations instead of
    /// mc n).
    fn objective_at_x(&mut self) -> f64 {
        let n = self.n;
        if self.gram {
            // ||C x - d||^2 from C itself (kept in qr): ||R x - g||^2 + rss would cancel in rss.
            let mc = self.mc;
            let res = &mut self.cres[..mc];
            res.copy_from_slice(&self.qr[n * mc..n * mc + mc]);
            for v in res.iter_mut() {
                *v = -*v;
            }
            gemv_acc(&self.qr, mc, n, 1.0, &self.x[..n], res);
            return dot(res, res);
        }
        let k = self.mc.min(n);
        let res = &mut self.zv[..k];
        for (r, g) in res.iter_mut().zip(&self.g[..k]) {
            *r = -g;
        }
        if n < 8 {
            // Short columns: plain loops beat the blocked sweeps' set-up.
            for j in 0..n {
                let xj = self.x[j];
                let col = &self.r[j * n..j * n + (j + 1).min(k)];
                for (r, c) in res.iter_mut().zip(col) {
                    *r += c * xj;
                }
            }
            return dot(res, res) + self.rss;
        }
        // R x by blocks of four columns, each over the rows down to the block's last diagonal entry.
        let mut j0 = 0;
        while j0 < n {
            let j1 = (j0 + 4).min(n);
            let rows = j1.min(k);
            gemv_acc(
                &self.r[j0 * n..],
                n,
                j1 - j0,
                1.0,
                &self.x[j0..j1],
                &mut res[..rows],
            );
            j0 = j1;
        }
        dot(res, res) + self.rss
    }

    /// Whether the factors of C and d, and E and f, are finite: a non-finite entry of C or d reaches R, g or
    /// the residual through the QR (NaN and inf propagate through its sums and products), one of E a row norm.
    fn factors_finite(&self) -> bool {
        let (n, me) = (self.n, self.me);
        let mut acc = self.rss * 0.0;
        for j in 0..n {
            acc += self.r[j * n..j * n + j + 1]
                .iter()
                .fold(0.0, |a, v| a + v * 0.0);
        }
        acc += self.g[..n].iter().fold(0.0, |a, v| a + v * 0.0);
        acc += self.enorm[..me].iter().fold(0.0, |a, v| a + v * 0.0);
        acc += self.fvec[..me].iter().fold(0.0, |a, v| a + v * 0.0);
        acc == 0.0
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
        self.a_checked = false;
        self.a_nonfinite = false;
        let (n, ma, me) = (self.n, self.ma, self.me);
        out.reset(n, ma, me);
        self.iterations = 0;
        self.accepted.clear();
        let dims = (n, ma, me);
        let use_warm = s.warm_start && self.warm_dims == Some(dims) && !self.warm.is_empty();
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
        if self.a_nonfinite || (!self.a_checked && self.ma > 0) {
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
                self.warm.clear();
                self.warm_dims = None;
                return Ok(());
            }
            Outcome::IterationLimit => out.status = Status::IterationLimit,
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
        for (k, &id) in self.active.iter().enumerate() {
            let uk = self.u[k];
            match self.constraint_of(id) {
                Constraint::Inequality(i) => out.inequality_multipliers[i] = uk,
                Constraint::Equality(i) => out.equality_multipliers[i] = uk,
                Constraint::Lower(j) => out.bound_multipliers[j] = uk,
                Constraint::Upper(j) => out.bound_multipliers[j] = -uk,
            }
            out.active_set.push(self.constraint_of(id));
        }
        out.objective = self.objective_at_x();
        self.warm.clear();
        for &id in &self.active {
            if id < ma + 2 * n {
                self.warm.push(id);
            }
        }
        self.warm_dims = Some(dims);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::kernels::tests::data;
    use super::*;
    use crate::Problem;
    use faer::{Col, Mat};

    /// A dense n-variable problem with 2n rows, c_rows rows of C, the objective's unconstrained optimum
    /// violating about half of them.
    fn dense(n: usize, c_rows: usize, seed: u64) -> Problem {
        let c = data(c_rows * n, seed);
        let a = data(2 * n * n, seed + 1);
        let w = data(n, seed + 2);
        let c = Mat::from_fn(c_rows, n, |i, j| c[j * c_rows + i]);
        let a = Mat::from_fn(2 * n, n, |i, j| a[j * 2 * n + i]);
        // d = C w: the unconstrained optimum is w (full rank); b = A w + |row| puts each row with a . w
        // near zero or positive on the wrong side of it.
        let d = Col::from_fn(c_rows, |i| (0..n).map(|j| c[(i, j)] * 30.0 * w[j]).sum());
        let b = Col::from_fn(2 * n, |i| {
            let aw: f64 = (0..n).map(|j| a[(i, j)] * 30.0 * w[j]).sum();
            if i % 2 == 0 { aw + 1.0 } else { aw - 1.0 }
        });
        Problem::new(c, d).with_inequalities(a, b)
    }

    fn solve(p: &Problem) -> (ActiveSetSolver, Solution) {
        let mut s = ActiveSetSolver::new();
        let mut out = Solution::default();
        s.solve(p.as_ref(), &Settings::default(), &mut out).unwrap();
        (s, out)
    }

    /// The iterations move to y = R_e (x - x_unc) on a large dense problem with many violated rows, and not
    /// on a small one, one with bounds, or one started close to its optimum (few violated rows); both
    /// coordinates give the same answer.
    #[test]
    fn transformed_coordinates_are_taken_when_they_pay() {
        for (n, c_rows) in [(24, 30), (40, 40), (40, 25)] {
            let p = dense(n, c_rows, n as u64);
            let (s, y) = solve(&p);
            assert!(s.m_ready, "n={n}: the images M were not formed");
            assert!(!s.ymode && !s.x_stale, "n={n}: left in y");
            assert_eq!(y.status, Status::Optimal);
            assert!(y.iterations > n / 2, "n={n}: {} iterations", y.iterations);
            let lower = Col::from_fn(n, |j| if j == 1 { -1e300 } else { f64::NEG_INFINITY });
            let bounded = p.clone().with_bounds(lower, Col::full(n, f64::INFINITY));
            let (s, x) = solve(&bounded);
            assert!(!s.m_ready, "n={n}: bounds keep the iterations in x");
            assert_eq!(x.status, Status::Optimal);
            let dx = (0..n).map(|j| (x.x[j] - y.x[j]).abs()).fold(0.0, f64::max);
            let tol = if c_rows >= n { 1e-11 } else { 1e-7 };
            assert!(dx < tol * (1.0 + y.x.norm_l2()), "n={n}: x differs by {dx}");
            assert_eq!(x.active_set, y.active_set, "n={n}");
            // Re-solving from the previous active set leaves few rows violated: the images would not pay.
            let mut s = ActiveSetSolver::new();
            let mut out = Solution::default();
            s.solve(p.as_ref(), &Settings::default(), &mut out).unwrap();
            s.solve(p.as_ref(), &Settings::default(), &mut out).unwrap();
            assert!(!s.m_ready, "n={n}: a warm re-solve formed M");
        }
        let p = dense(12, 12, 3);
        let (s, out) = solve(&p);
        assert!(!s.m_ready && out.iterations > 3, "n=12 is below Y_MIN_N");
    }
}
