//! [`ConstantFixture`]: a fixture made of constant [`VfDataPiece`]s, working out of the box.

use nmr_control_optimizer::{Block, BlockSize, Rows};

use super::{Context, Fixture, Reads, VfData};
use crate::{Error, State};

/// A fixture whose rows are the constant pieces of a [`VfData`]: each piece's objective, inequality and
/// equality rows are copied into the block in piece order, its slack (if any) softens its inequality rows,
/// and the data's slack costs and limits become the block's:
///
/// ```text
/// objective   rows of piece p:  M_obj,p (sigma x) ~ v_obj,p
/// inequality  rows of piece p:  M_in,p (sigma x) + s_k(p) >= v_in,p     (s_k(p) only if the piece has a slack)
/// equality    rows of piece p:  M_eq,p (sigma x) = v_eq,p
/// slack j:    cost (c_j s_j)^2,  0 <= s_j <= l_j
/// ```
///
/// with sigma = 1 by default (the rows are stated on x in the controller's units), or
/// sigma = [`Context::increment_scale`] after [`stated_in_increments`](Self::stated_in_increments) (the
/// rows are stated on the joint increment dq = sigma x, so the same geometry holds in both modes).
/// An inactive [`VfData`] writes no rows.
#[derive(Debug, Clone)]
pub struct ConstantFixture {
    data: VfData,
    in_increments: bool,
}

impl ConstantFixture {
    /// A fixture writing the pieces of `data` on x as they are.
    pub fn new(data: VfData) -> Self {
        ConstantFixture {
            data,
            in_increments: false,
        }
    }

    /// States the pieces' matrices on the joint increment: their x coefficients are multiplied by
    /// [`Context::increment_scale`] (dt in velocity mode).
    pub fn stated_in_increments(mut self) -> Self {
        self.in_increments = true;
        self
    }

    /// The data.
    pub fn data(&self) -> &VfData {
        &self.data
    }

    /// The data, to edit between cycles (e.g. move a bound). Re-add the fixture after changing its names.
    pub fn data_mut(&mut self) -> &mut VfData {
        &mut self.data
    }
}

/// Copies `m` (scaled) and `v` into rows `at ..` of `rows`, softening them with `slack` if given.
fn copy_rows(
    rows: &mut Rows<'_>,
    at: usize,
    m: &nalgebra::DMatrix<f64>,
    v: &nalgebra::DVector<f64>,
    scale: f64,
    slack: Option<usize>,
) {
    for i in 0..v.len() {
        for j in 0..m.ncols() {
            rows.x[(at + i, j)] = scale * m[(i, j)];
        }
        rows.rhs[at + i] = v[i];
        if let Some(k) = slack {
            rows.soften(at + i, k);
        }
    }
}

impl Fixture for ConstantFixture {
    fn initialize(&mut self, state: &State) -> Result<(), Error> {
        self.data.initialize(state)
    }

    fn size(&self, _state: &State) -> BlockSize {
        if self.data.is_active() {
            self.data.size()
        } else {
            BlockSize::default()
        }
    }

    fn update_data(&mut self, ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        if !self.data.is_active() {
            return Ok(());
        }
        let n = block.objective.x.ncols();
        let expected = self.data.size();
        let got = BlockSize {
            objective_rows: block.objective.len(),
            inequality_rows: block.inequality.len(),
            equality_rows: block.equality.len(),
            slacks: block.slacks(),
        };
        if got != expected {
            return Err(Error::SizeMismatch {
                what: "block rows of a constant fixture",
                expected: expected.objective_rows
                    + expected.inequality_rows
                    + expected.equality_rows,
                found: got.objective_rows + got.inequality_rows + got.equality_rows,
            });
        }
        let scale = if self.in_increments {
            ctx.increment_scale()
        } else {
            1.0
        };
        let (mut co, mut ci, mut ce) = (0, 0, 0);
        for p in self.data.pieces() {
            if p.columns() > n {
                return Err(Error::SizeMismatch {
                    what: "columns of a data piece (at most the controller's variables)",
                    expected: n,
                    found: p.columns(),
                });
            }
            copy_rows(
                &mut block.objective,
                co,
                p.objective_matrix(),
                p.objective_vector(),
                scale,
                None,
            );
            co += p.objective_rows();
            copy_rows(
                &mut block.inequality,
                ci,
                p.inequality_matrix(),
                p.inequality_vector(),
                scale,
                p.slack_index(),
            );
            ci += p.inequality_rows();
            copy_rows(
                &mut block.equality,
                ce,
                p.equality_matrix(),
                p.equality_vector(),
                scale,
                None,
            );
            ce += p.equality_rows();
        }
        for (j, (&c, &l)) in self
            .data
            .slack_costs()
            .iter()
            .zip(self.data.slack_limits())
            .enumerate()
        {
            block.set_slack(j, c, l);
        }
        Ok(())
    }

    fn reads(&self) -> Reads<'_> {
        Reads {
            kinematics: self.data.kinematics(),
            joint_states: &[],
            sensors: self.data.sensors(),
        }
    }
}
