//! The solver's tuning constants, each with the reason for its value. Tolerances the user sets
//! (`feasibility_tolerance`, `rank_tolerance`) are in [`Settings`](crate::Settings); these are the solver's own.

// ----- The objective's factor and its regularisation (steps 1-2).

/// The Gram matrix's Cholesky factor stands in for the QR of C when its bound on kappa_inf(R) is at most this
/// (`gram_cholesky`): its errors grow as kappa^2 where the QR's grow as kappa, and at this bound they are still
/// at the QR's level.
pub(super) const GRAM_MAX_COND: f64 = 1e3;
/// Below this many variables the objective's R x is summed by plain column loops: the blocked sweeps' set-up
/// costs more than it saves on such short columns.
pub(super) const SHORT_COLUMNS: usize = 8;
/// Relative size of the Tikhonov term for a rank-deficient C (times max R_ii^2): small enough to leave the
/// directions the objective determines unbiased to rounding, large enough that R_e stays invertible in floating
/// point (its conditioning is about 1 / sqrt of this).
pub(super) const TIKHONOV: f64 = 1e-10;
/// Maximum number of proximal-point passes for a rank-deficient C: the passes contract linearly, and far fewer
/// suffice when the optimal set is affine; the cap only bounds a pathological case.
pub(super) const MAX_PASSES: usize = 100;
/// Proximal passes stop when ||R (z_{k+1} - z_k)|| is below this times the scale of R z and g: a few hundred
/// units of rounding, the level at which a pass no longer changes the objective.
pub(super) const PASS_TOL: f64 = 1e-13;
/// The passes' extrapolated stop (`passes_done`) trusts a contraction rate only below this: a slower rate is
/// not yet a reliable estimate of the distance left.
pub(super) const PASS_MAX_RATE: f64 = 0.5;
/// A move of x by at most this fraction of `feasibility_tolerance` is negligible: |a . dx| <= ||a|| ||dx|| then
/// changes no row's violation by more than that fraction of its tolerance. Used to skip a confirming scan after
/// a refresh of x, to stop the passes when x's null-space part is that small, and to skip the polish's
/// projection.
pub(super) const NEGLIGIBLE_MOVE: f64 = 0.01;

// ----- The minimum-norm polish.

/// A constraint the minimum-norm projection breaks joins its basis once its null-space coordinates exceed this
/// many times its norm (rounding level: the projection moved x along them, so they matter at that length).
pub(super) const BROKEN_COORDS: f64 = 1e3 * f64::EPSILON;
/// An inactive row is a candidate for binding at x when its slack is below this many times the violation
/// tolerance (1 + |b_i|), a test without its norm; only candidates pay for the exact test with ||a_i||.
pub(super) const BINDING_PREFILTER: f64 = 1e4;

// ----- The iterations (step 3).

/// A multiplier more negative than this times the largest |u| is dropped by the dual-feasible start; a smaller
/// negative value is the rounding of a zero multiplier and is set to zero.
pub(super) const NEGATIVE_MULTIPLIER: f64 = 1e-14;
/// So few incremental steps leave x and u at rounding level: no refresh from the factor after them. (More
/// would let the steps' drift reach the optimum's reported x; fewer would refresh on every small problem.)
pub(super) const STEPS_WITHOUT_REFRESH: usize = 4;
/// The refinement on the face prices A's rows by one column-major pass when the active set has at least one
/// row in this many: then the pass costs less than one strided dot product per active row.
pub(super) const ROWS_PER_PASS: usize = 4;
/// At most this many steps of iterative refinement on the face when the iterations end with an active
/// constraint out of tolerance (`verify`): each gains about 1 / (cond eps) on the residual, so one is the
/// rule and a second covers a face met only to a few digits.
pub(super) const FACE_REFINEMENTS: usize = 2;
/// The iterations move to the transformed coordinates y = R_e (x - x_unc) (`enter_y_space`) only from this
/// many variables: below it the two triangular solves an iteration saves cost less than the images of A.
pub(super) const Y_MIN_N: usize = 16;
/// ... and when at least this fraction (1 / Y_VIOLATED_DIV) of A's rows is violated at the first scan: the
/// images cost about ma n^2 / 2 multiply-adds in long vector updates, an iteration saves about n^2 in two
/// triangular solves at about twice the cost per multiply-add, and the count of violated rows is the
/// estimate of the iterations to come.
pub(super) const Y_VIOLATED_DIV: usize = 4;

/// A remainder ||zy|| of a new image within this many units of rounding (f64::EPSILON ||m||) is rounding
/// only: when the normals themselves are independent (`spans_normal`), the factor cannot hold the new one
/// apart from the active ones, and the solve stops with a numerical failure instead of a wrong factor.
pub(super) const IMAGE_ROUNDING: f64 = 64.0;

// ----- The certificate (step 4).

/// A proof of infeasibility must exceed this many units of rounding (f64::EPSILON) of its own terms.
pub(super) const CERTIFICATE_ROUNDING: f64 = 1e3;
/// An active constraint belongs to the reported certificate when its coefficient exceeds this times the
/// largest: smaller ones are the rounding of a zero coefficient.
pub(super) const CERTIFICATE_MEMBER: f64 = 1e-12;

// ----- The equality compromise.

/// Maximum number of proximal passes of the least-squares compromise for contradictory equalities: each
/// gains the digits that the Tikhonov term (`TIKHONOV`) costs, so a few reach rounding level.
pub(super) const COMPROMISE_PASSES: usize = 20;
/// The compromise's passes stop when a step is below this times ||z||: rounding level.
pub(super) const COMPROMISE_STEP_TOL: f64 = 1e-15;
