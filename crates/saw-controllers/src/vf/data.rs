//! [`VfData`]: a fixture's data, the named pieces, slacks and state names (cisst's osaVFData).

use nmr_control_optimizer::BlockSize;

use super::VfDataPiece;
use crate::{Error, KinematicsId, SensorId, State};

/// A fixture's data: its name, activity, pieces, slack costs and limits, and the names of the kinematics and
/// sensors it reads (the 2014 osaVFData). [`initialize`](Self::initialize) resolves the names against a
/// [`State`] once; a fixture then reads through the ids every cycle.
///
/// Its row counts are the sums over its pieces; its slacks are its own, numbered 0 .. num_slacks, and a
/// piece's [`slack_index`](VfDataPiece::slack_index) refers to one of them. Slack j costs
/// (slack_costs_j s_j)^2 in the objective and is bounded by 0 <= s_j <= slack_limits_j.
#[derive(Debug, Clone, PartialEq)]
pub struct VfData {
    name: String,
    active: bool,
    to_delete: bool,
    pieces: Vec<VfDataPiece>,
    slack_costs: Vec<f64>,
    slack_limits: Vec<f64>,
    kinematics_names: Vec<String>,
    sensor_names: Vec<String>,
    kinematics: Vec<KinematicsId>,
    sensors: Vec<SensorId>,
    resolved_layout: Option<u64>,
}

impl VfData {
    /// Empty data named `name`, active, with no pieces, slacks or state names.
    pub fn new(name: impl Into<String>) -> Self {
        VfData {
            name: name.into(),
            active: true,
            to_delete: false,
            pieces: Vec::new(),
            slack_costs: Vec::new(),
            slack_limits: Vec::new(),
            kinematics_names: Vec::new(),
            sensor_names: Vec::new(),
            kinematics: Vec::new(),
            sensors: Vec::new(),
            resolved_layout: None,
        }
    }

    /// The name (upstream's GetName).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Marks the data active (upstream's Activate).
    pub fn activate(&mut self) {
        self.active = true;
    }

    /// Marks the data inactive: a fixture built on it writes no rows (upstream's Deactivate).
    pub fn deactivate(&mut self) {
        self.active = false;
    }

    /// Whether active (upstream's IsActive).
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// Marks the data for deletion (upstream's Delete); the owner removes it (for a controller's fixture:
    /// [`Controller::remove`](crate::Controller::remove)).
    pub fn delete(&mut self) {
        self.to_delete = true;
    }

    /// Whether marked for deletion (upstream's ShouldDelete).
    pub fn should_delete(&self) -> bool {
        self.to_delete
    }

    /// Appends a piece (upstream's AddData).
    pub fn add_piece(&mut self, piece: VfDataPiece) {
        self.pieces.push(piece);
    }

    /// Builder form of [`add_piece`](Self::add_piece).
    pub fn with_piece(mut self, piece: VfDataPiece) -> Self {
        self.add_piece(piece);
        self
    }

    /// The pieces, in order.
    pub fn pieces(&self) -> &[VfDataPiece] {
        &self.pieces
    }

    /// The pieces, to edit between cycles (keep their row counts to avoid reallocating the tableau).
    pub fn pieces_mut(&mut self) -> &mut [VfDataPiece] {
        &mut self.pieces
    }

    /// Sets the slacks: one cost and one limit each (upstream's SetSlacks(num, costs, limits)). Costs must be
    /// finite, limits non-negative (+inf allowed).
    pub fn set_slacks(&mut self, costs: &[f64], limits: &[f64]) -> Result<(), Error> {
        if costs.len() != limits.len() {
            return Err(Error::SizeMismatch {
                what: "slack limits (one per slack cost)",
                expected: costs.len(),
                found: limits.len(),
            });
        }
        if costs.iter().any(|c| !c.is_finite()) {
            return Err(Error::NonFinite {
                what: "slack costs",
            });
        }
        if limits.iter().any(|l| l.is_nan() || *l < 0.0) {
            return Err(Error::InvalidParameter {
                fixture: "VfData",
                parameter: "slack_limits",
                why: "must be non-negative (+inf allowed)".into(),
            });
        }
        self.slack_costs.clear();
        self.slack_costs.extend_from_slice(costs);
        self.slack_limits.clear();
        self.slack_limits.extend_from_slice(limits);
        Ok(())
    }

    /// Builder form of [`set_slacks`](Self::set_slacks).
    pub fn with_slacks(mut self, costs: &[f64], limits: &[f64]) -> Result<Self, Error> {
        self.set_slacks(costs, limits)?;
        Ok(self)
    }

    /// Number of slacks (upstream's GetSlacks).
    pub fn num_slacks(&self) -> usize {
        self.slack_costs.len()
    }

    /// The slack costs.
    pub fn slack_costs(&self) -> &[f64] {
        &self.slack_costs
    }

    /// The slack limits.
    pub fn slack_limits(&self) -> &[f64] {
        &self.slack_limits
    }

    /// Objective rows summed over the pieces (upstream's GetObjectiveRows).
    pub fn objective_rows(&self) -> usize {
        self.pieces.iter().map(VfDataPiece::objective_rows).sum()
    }

    /// Inequality rows summed over the pieces (upstream's GetIneqConstraintRows).
    pub fn inequality_rows(&self) -> usize {
        self.pieces.iter().map(VfDataPiece::inequality_rows).sum()
    }

    /// Equality rows summed over the pieces (upstream's GetEqConstraintRows).
    pub fn equality_rows(&self) -> usize {
        self.pieces.iter().map(VfDataPiece::equality_rows).sum()
    }

    /// The block size of all pieces and slacks (what upstream's reserve_space reserves).
    pub fn size(&self) -> BlockSize {
        BlockSize::new(
            self.objective_rows(),
            self.inequality_rows(),
            self.equality_rows(),
        )
        .with_slacks(self.num_slacks())
    }

    /// Sets the names of the kinematics read, in the order a fixture expects them (upstream's SetKinNames).
    pub fn set_kinematics_names<S: Into<String>>(&mut self, names: impl IntoIterator<Item = S>) {
        self.kinematics_names = names.into_iter().map(Into::into).collect();
        self.resolved_layout = None;
    }

    /// Builder form of [`set_kinematics_names`](Self::set_kinematics_names).
    pub fn with_kinematics_names<S: Into<String>>(
        mut self,
        names: impl IntoIterator<Item = S>,
    ) -> Self {
        self.set_kinematics_names(names);
        self
    }

    /// The kinematics names (upstream's GetKinNames).
    pub fn kinematics_names(&self) -> &[String] {
        &self.kinematics_names
    }

    /// Sets the names of the sensors read (upstream's SetSensorNames).
    pub fn set_sensor_names<S: Into<String>>(&mut self, names: impl IntoIterator<Item = S>) {
        self.sensor_names = names.into_iter().map(Into::into).collect();
        self.resolved_layout = None;
    }

    /// Builder form of [`set_sensor_names`](Self::set_sensor_names).
    pub fn with_sensor_names<S: Into<String>>(
        mut self,
        names: impl IntoIterator<Item = S>,
    ) -> Self {
        self.set_sensor_names(names);
        self
    }

    /// The sensor names (upstream's GetSensorNames).
    pub fn sensor_names(&self) -> &[String] {
        &self.sensor_names
    }

    /// Resolves the kinematics and sensor names against `state` (upstream's initialize / LookupStateData),
    /// and checks that every piece's slack index is one of the data's slacks. The error names the first
    /// missing kinematics or sensor; on error the data is left unresolved.
    pub fn initialize(&mut self, state: &State) -> Result<(), Error> {
        self.resolved_layout = None;
        self.kinematics.clear();
        self.sensors.clear();
        for p in &self.pieces {
            if let Some(k) = p.slack_index()
                && k >= self.num_slacks()
            {
                return Err(Error::InvalidParameter {
                    fixture: "VfData",
                    parameter: "slack_index",
                    why: "a piece's slack index is not one of the data's slacks".into(),
                });
            }
        }
        for name in &self.kinematics_names {
            let id = state.kinematics_id(name)?;
            self.kinematics.push(id);
        }
        for name in &self.sensor_names {
            let id = state.sensor_id(name)?;
            self.sensors.push(id);
        }
        self.resolved_layout = Some(state.layout());
        Ok(())
    }

    /// Whether [`initialize`](Self::initialize) succeeded against a store of `state`'s layout.
    pub fn is_initialized_for(&self, state: &State) -> bool {
        self.resolved_layout == Some(state.layout())
    }

    /// The resolved kinematics, in the order of [`kinematics_names`](Self::kinematics_names) (empty before
    /// [`initialize`](Self::initialize)).
    pub fn kinematics(&self) -> &[KinematicsId] {
        &self.kinematics
    }

    /// The resolved sensors, in the order of [`sensor_names`](Self::sensor_names).
    pub fn sensors(&self) -> &[SensorId] {
        &self.sensors
    }
}
