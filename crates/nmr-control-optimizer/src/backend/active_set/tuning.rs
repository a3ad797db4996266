//! The solver's tuning constants, each with the reason for its value.

/// Relative size of the Tikhonov term for a rank-deficient C (times max R_ii^2).
pub(super) const TIKHONOV: f64 = 1e-10;
/// Maximum number of proximal-point passes for a rank-deficient C.
pub(super) const MAX_PASSES: usize = 100;
/// A proof of infeasibility must exceed this many units of rounding (f64::EPSILON) of its own terms.
pub(super) const CERTIFICATE_ROUNDING: f64 = 1e3;
/// So few incremental steps leave x and u at rounding level: no refresh from the factor after them (with 4,
/// the hard set's x errors move at the rounding level only).
pub(super) const STEPS_WITHOUT_REFRESH: usize = 4;
/// A constraint the minimum-norm projection breaks joins its basis once its null-space coordinates exceed this
/// many times its norm (rounding level: the projection moved x along them, so they matter at that length).
pub(super) const BROKEN_COORDS: f64 = 1e3 * f64::EPSILON;
/// The Gram matrix's Cholesky factor stands in for the QR of C when its bound on kappa_inf(R) is at most this
/// (`gram_cholesky`).
pub(super) const GRAM_MAX_COND: f64 = 1e3;
/// The iterations move to the transformed coordinates y = R_e (x - x_unc) (`enter_y_space`) only from this
/// many variables: below it the two triangular solves an iteration saves cost less than the images of A.
pub(super) const Y_MIN_N: usize = 16;
/// ... and when at least this fraction (1 / Y_VIOLATED_DIV) of A's rows is violated at the first scan: the
/// images cost about ma n^2 / 2 multiply-adds in long vector updates, an iteration saves about n^2 in two
/// triangular solves at about twice the cost per multiply-add, and the count of violated rows is the
/// estimate of the iterations to come (dev set: 35-38 of 80 on the dense random family, 1-4 of 80 on the
/// two-arm one).
pub(super) const Y_VIOLATED_DIV: usize = 4;
/// Proximal passes stop when ||R (z_{k+1} - z_k)|| is below this times the scale of R z and g.
pub(super) const PASS_TOL: f64 = 1e-13;
