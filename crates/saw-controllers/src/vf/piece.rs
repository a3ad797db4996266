//! [`VfDataPiece`]: one piece of a fixture's data, its own small tableau (cisst's osaVFDataPiece).

use nalgebra::{DMatrix, DVector};

use crate::Error;

/// One piece of a fixture's data: objective, inequality and equality rows on the motion variables x, and
/// optionally the slack that softens its inequality rows (the 2014 osaVFDataPiece).
///
/// The piece stands for
///
/// ```text
/// minimise ||M_obj x - v_obj||^2,   M_in x (+ s_k) >= v_in,   M_eq x = v_eq
/// ```
///
/// where s_k is the fixture's slack number [`slack_index`](Self::slack_index) (among the fixture's own
/// slacks) when one is set. A matrix has at most as many columns as the controller has variables; its
/// column j multiplies x_j (missing columns are zero).
#[derive(Debug, Clone, PartialEq)]
pub struct VfDataPiece {
    objective_matrix: DMatrix<f64>,
    objective_vector: DVector<f64>,
    inequality_matrix: DMatrix<f64>,
    inequality_vector: DVector<f64>,
    equality_matrix: DMatrix<f64>,
    equality_vector: DVector<f64>,
    variable_name: String,
    slack_index: Option<usize>,
}

impl Default for VfDataPiece {
    fn default() -> Self {
        VfDataPiece::new()
    }
}

fn check_rows(what: &'static str, m: &DMatrix<f64>, v: &DVector<f64>) -> Result<(), Error> {
    if m.nrows() != v.len() {
        return Err(Error::SizeMismatch {
            what,
            expected: m.nrows(),
            found: v.len(),
        });
    }
    if m.iter().chain(v.iter()).any(|x| !x.is_finite()) {
        return Err(Error::NonFinite { what });
    }
    Ok(())
}

impl VfDataPiece {
    /// An empty piece (no rows, no slack).
    pub fn new() -> Self {
        VfDataPiece {
            objective_matrix: DMatrix::zeros(0, 0),
            objective_vector: DVector::zeros(0),
            inequality_matrix: DMatrix::zeros(0, 0),
            inequality_vector: DVector::zeros(0),
            equality_matrix: DMatrix::zeros(0, 0),
            equality_vector: DVector::zeros(0),
            variable_name: String::new(),
            slack_index: None,
        }
    }

    /// Sets the objective rows M_obj x ~ v_obj (upstream's SetObjective). Rows must agree, entries finite.
    pub fn set_objective(&mut self, m: DMatrix<f64>, v: DVector<f64>) -> Result<(), Error> {
        check_rows("objective of a data piece", &m, &v)?;
        self.objective_matrix = m;
        self.objective_vector = v;
        Ok(())
    }

    /// Sets the inequality rows M_in x >= v_in (upstream's SetIneqConstraint).
    pub fn set_inequality(&mut self, m: DMatrix<f64>, v: DVector<f64>) -> Result<(), Error> {
        check_rows("inequality of a data piece", &m, &v)?;
        self.inequality_matrix = m;
        self.inequality_vector = v;
        Ok(())
    }

    /// Sets the equality rows M_eq x = v_eq (upstream's SetEqConstraint).
    pub fn set_equality(&mut self, m: DMatrix<f64>, v: DVector<f64>) -> Result<(), Error> {
        check_rows("equality of a data piece", &m, &v)?;
        self.equality_matrix = m;
        self.equality_vector = v;
        Ok(())
    }

    /// Builder form of [`set_objective`](Self::set_objective).
    pub fn with_objective(mut self, m: DMatrix<f64>, v: DVector<f64>) -> Result<Self, Error> {
        self.set_objective(m, v)?;
        Ok(self)
    }

    /// Builder form of [`set_inequality`](Self::set_inequality).
    pub fn with_inequality(mut self, m: DMatrix<f64>, v: DVector<f64>) -> Result<Self, Error> {
        self.set_inequality(m, v)?;
        Ok(self)
    }

    /// Builder form of [`set_equality`](Self::set_equality).
    pub fn with_equality(mut self, m: DMatrix<f64>, v: DVector<f64>) -> Result<Self, Error> {
        self.set_equality(m, v)?;
        Ok(self)
    }

    /// Builder form of [`set_slack_index`](Self::set_slack_index).
    pub fn with_slack_index(mut self, slack: usize) -> Self {
        self.slack_index = Some(slack);
        self
    }

    /// True when the piece has objective rows (upstream's HasObjective).
    pub fn has_objective(&self) -> bool {
        !self.objective_vector.is_empty()
    }

    /// True when the piece has inequality rows (upstream's HasIneqConstraint).
    pub fn has_inequality(&self) -> bool {
        !self.inequality_vector.is_empty()
    }

    /// True when the piece has equality rows (upstream's HasEqConstraint).
    pub fn has_equality(&self) -> bool {
        !self.equality_vector.is_empty()
    }

    /// Number of objective rows (upstream's GetObjectiveRows).
    pub fn objective_rows(&self) -> usize {
        self.objective_vector.len()
    }

    /// Number of inequality rows (upstream's GetIneqConstraintRows).
    pub fn inequality_rows(&self) -> usize {
        self.inequality_vector.len()
    }

    /// Number of equality rows (upstream's GetEqConstraintRows).
    pub fn equality_rows(&self) -> usize {
        self.equality_vector.len()
    }

    /// The widest of the piece's matrices: the number of variables it needs.
    pub fn columns(&self) -> usize {
        let w = |m: &DMatrix<f64>, v: &DVector<f64>| if !v.is_empty() { m.ncols() } else { 0 };
        w(&self.objective_matrix, &self.objective_vector)
            .max(w(&self.inequality_matrix, &self.inequality_vector))
            .max(w(&self.equality_matrix, &self.equality_vector))
    }

    /// M_obj (upstream's GetObjectiveMatrix).
    pub fn objective_matrix(&self) -> &DMatrix<f64> {
        &self.objective_matrix
    }

    /// v_obj (upstream's GetObjectiveVector).
    pub fn objective_vector(&self) -> &DVector<f64> {
        &self.objective_vector
    }

    /// M_in (upstream's GetIneqConstraintMatrix).
    pub fn inequality_matrix(&self) -> &DMatrix<f64> {
        &self.inequality_matrix
    }

    /// v_in (upstream's GetIneqConstraintVector).
    pub fn inequality_vector(&self) -> &DVector<f64> {
        &self.inequality_vector
    }

    /// M_eq (upstream's GetEqConstraintMatrix).
    pub fn equality_matrix(&self) -> &DMatrix<f64> {
        &self.equality_matrix
    }

    /// v_eq (upstream's GetEqConstraintVector).
    pub fn equality_vector(&self) -> &DVector<f64> {
        &self.equality_vector
    }

    /// Names the variables the columns refer to, e.g. the joint state whose joints x moves (upstream's
    /// SetVarName). Informational.
    pub fn set_variable_name(&mut self, name: impl Into<String>) {
        self.variable_name = name.into();
    }

    /// The variables' name (upstream's GetVarName).
    pub fn variable_name(&self) -> &str {
        &self.variable_name
    }

    /// Lets the fixture's slack number `slack` soften every inequality row of this piece: a x + s >= b
    /// (upstream's SetSlackIndex). `None` removes it.
    pub fn set_slack_index(&mut self, slack: impl Into<Option<usize>>) {
        self.slack_index = slack.into();
    }

    /// The slack softening the inequality rows, among the fixture's slacks (upstream's GetSlackIndex).
    pub fn slack_index(&self) -> Option<usize> {
        self.slack_index
    }
}
