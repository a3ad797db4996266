//! The checks of a cycle: the state a fixture reads, and the rows it wrote.

use std::sync::Arc;

use nmr_control_optimizer::Block;

use crate::{Error, Reads, State};

/// Checks the state a fixture reads, naming the object that holds a non-finite value. A kinematics whose
/// joint state holds one is reported as that joint state.
pub(super) fn check_reads(state: &State, reads: Reads<'_>) -> Result<(), Error> {
    for &k in reads.kinematics {
        let kin = state.get_kinematics(k).ok_or(Error::NotInitialized)?;
        if !kin.is_finite() {
            return Err(Error::NonFiniteKinematics(named(state.kinematics_name(k))));
        }
        if let Some(j) = state.joint_state_id_of(k)
            && !state.joint_state(j).is_finite()
        {
            return Err(Error::NonFiniteJointState(named(state.joint_state_name(j))));
        }
    }
    for &j in reads.joint_states {
        let js = state.get_joint_state(j).ok_or(Error::NotInitialized)?;
        if !js.is_finite() {
            return Err(Error::NonFiniteJointState(named(state.joint_state_name(j))));
        }
    }
    for &s in reads.sensors {
        let sv = state.get_sensor(s).ok_or(Error::NotInitialized)?;
        if !sv.is_finite() {
            return Err(Error::NonFiniteSensor(named(state.sensor_name(s))));
        }
    }
    Ok(())
}

/// A stored name, shared (no allocation). Every object of a store has one; the fallback is never used.
fn named(name: Option<&Arc<str>>) -> Arc<str> {
    name.map_or_else(|| Arc::from("?"), Arc::clone)
}

/// Whether every entry of the view is finite, by contiguous columns: v * 0 is 0 for a finite v and NaN
/// otherwise, so one branch-free pass decides (element indexing through the view costs more than the check).
fn view_is_finite(m: faer::MatRef<'_, f64>) -> bool {
    let mut acc = 0.0;
    for j in 0..m.ncols() {
        let col = m.col(j);
        match col.try_as_col_major() {
            Some(c) => {
                for v in c.as_slice() {
                    acc += v * 0.0;
                }
            }
            None => {
                for i in 0..col.nrows() {
                    acc += col[i] * 0.0;
                }
            }
        }
    }
    acc == 0.0
}

/// Checks the rows of one part of a block.
fn check_rows(part: &'static str, rows: &nmr_control_optimizer::Rows<'_>) -> Result<(), Error> {
    let x = rows.x.as_ref();
    let s = rows.slack.as_ref();
    let rhs = rows.rhs.as_ref();
    let (n, k) = (x.ncols(), s.ncols());
    if view_is_finite(x) && view_is_finite(s) && view_is_finite(rhs.as_mat()) {
        return Ok(());
    }
    // Something is not finite: find the first entry in row order.
    for i in 0..rhs.nrows() {
        for j in 0..n {
            if !x[(i, j)].is_finite() {
                return Err(Error::NonFiniteRow {
                    part,
                    row: i,
                    col: j,
                });
            }
        }
        for j in 0..k {
            if !s[(i, j)].is_finite() {
                return Err(Error::NonFiniteRow {
                    part,
                    row: i,
                    col: n + j,
                });
            }
        }
        if !rhs[i].is_finite() {
            return Err(Error::NonFiniteRow {
                part,
                row: i,
                col: n + k,
            });
        }
    }
    Ok(())
}

/// Checks everything a fixture wrote.
pub(super) fn check_block(block: &Block<'_>) -> Result<(), Error> {
    check_rows("objective", &block.objective)?;
    check_rows("inequality", &block.inequality)?;
    check_rows("equality", &block.equality)?;
    let costs = block.slack_costs.as_ref();
    for j in 0..costs.nrows() {
        if !costs[j].is_finite() {
            return Err(Error::NonFiniteRow {
                part: "slack costs",
                row: j,
                col: 0,
            });
        }
    }
    let limits = block.slack_limits.as_ref();
    for j in 0..limits.nrows() {
        let l = limits[j];
        if l.is_nan() || l < 0.0 {
            return Err(Error::NonFiniteRow {
                part: "slack limits",
                row: j,
                col: 0,
            });
        }
    }
    Ok(())
}
