//! The few geometric helpers fixtures share.

use nalgebra::{Matrix3, Matrix6xX, Rotation3, UnitQuaternion, Vector3};
use nmr_control_optimizer::Rows;

/// The cross-product matrix `[v]x`, with `[v]x w = v x w`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The rotation error from `current` to `target` as a rotation vector in the base frame: the axis-angle
/// vector r with `exp([r]x) current = target` (|r| <= pi).
pub fn rotation_error(current: &UnitQuaternion<f64>, target: &UnitQuaternion<f64>) -> Vector3<f64> {
    (target * current.inverse()).scaled_axis()
}

/// The rotation error of two rotation matrices (see [`rotation_error`]).
pub fn rotation_error_matrix(current: &Rotation3<f64>, target: &Rotation3<f64>) -> Vector3<f64> {
    (target * current.inverse()).scaled_axis()
}

/// The point of the line through `point` along the unit vector `axis` closest to `p`.
pub fn closest_point_on_line(
    point: &Vector3<f64>,
    axis: &Vector3<f64>,
    p: &Vector3<f64>,
) -> Vector3<f64> {
    point + axis * axis.dot(&(p - point))
}

/// Writes `scale * w^T J_lin` (a 1 x n row: the rate of w . p for the frame's origin p) into row `row` of
/// `rows.x`, in the first J.ncols() columns.
pub fn set_linear_row(
    rows: &mut Rows<'_>,
    row: usize,
    w: &Vector3<f64>,
    jacobian: &Matrix6xX<f64>,
    scale: f64,
) {
    set_projected_row(rows, row, w, jacobian, 0, scale);
}

/// Writes `scale * w^T J_ang` (the rate of the frame's rotation about w) into row `row` of `rows.x`, in the
/// first J.ncols() columns.
pub fn set_angular_row(
    rows: &mut Rows<'_>,
    row: usize,
    w: &Vector3<f64>,
    jacobian: &Matrix6xX<f64>,
    scale: f64,
) {
    set_projected_row(rows, row, w, jacobian, 3, scale);
}

/// Writes `scale * w^T J[first..first + 3, :]` into row `row` of `rows.x` (first = 0: linear rows, 3:
/// angular rows).
fn set_projected_row(
    rows: &mut Rows<'_>,
    row: usize,
    w: &Vector3<f64>,
    jacobian: &Matrix6xX<f64>,
    first: usize,
    scale: f64,
) {
    for j in 0..jacobian.ncols() {
        rows.x[(row, j)] = scale
            * (w.x * jacobian[(first, j)]
                + w.y * jacobian[(first + 1, j)]
                + w.z * jacobian[(first + 2, j)]);
    }
}

/// Writes `scale * J[k, :]` (row k of the Jacobian) into row `row` of `rows.x`.
pub fn set_jacobian_row(
    rows: &mut Rows<'_>,
    row: usize,
    k: usize,
    jacobian: &Matrix6xX<f64>,
    scale: f64,
) {
    for j in 0..jacobian.ncols() {
        rows.x[(row, j)] = scale * jacobian[(k, j)];
    }
}
