//! [`State`]: the robot's joint states, kinematics and sensors, keyed by name, updated in place every cycle.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use nalgebra::Isometry3;

use super::{JointState, Kinematics, KinematicsSource, SensorValue};
use crate::Error;

/// Handle of a kinematics in a [`State`] (resolve names once, index every cycle).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct KinematicsId(pub(crate) usize);
/// Handle of a joint state in a [`State`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct JointStateId(pub(crate) usize);
/// Handle of a sensor in a [`State`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SensorId(pub(crate) usize);

/// Source of layout stamps: every new store and every addition gets a stamp no other layout has.
static NEXT_LAYOUT: AtomicU64 = AtomicU64::new(1);

fn next_layout() -> u64 {
    NEXT_LAYOUT.fetch_add(1, Ordering::Relaxed)
}

/// The store of named state. Adding is set-up (may allocate); reading and updating through ids is not.
///
/// Ids are indices into the store: an id resolved in one store is valid in that store and in its clones.
/// [`layout`](Self::layout) tells whether the set of objects changed since ids were resolved.
///
/// Every object is known by the name it was added under (errors name it, shared without allocating); rename
/// an object by building a new store, not by writing its `name` field.
///
/// Two velocities, never mixed: [`JointState::velocities`] are the **measured** joint velocities (written
/// by the caller from the robot), [`commanded_velocities`](Self::commanded_velocities) the joint velocities
/// of the **last command** (written by the [`Controller`](crate::Controller) after every cycle: zero after a
/// failed one, since its command is no motion).
#[derive(Debug, Clone)]
pub struct State {
    joint_states: Vec<JointState>,
    kinematics: Vec<Kinematics>,
    sensors: Vec<SensorValue>,
    joint_state_names: Vec<Arc<str>>,
    kinematics_names: Vec<Arc<str>>,
    sensor_names: Vec<Arc<str>>,
    commanded_velocities: Vec<f64>,
    layout: u64,
}

impl Default for State {
    fn default() -> Self {
        State {
            joint_states: Vec::new(),
            kinematics: Vec::new(),
            sensors: Vec::new(),
            joint_state_names: Vec::new(),
            kinematics_names: Vec::new(),
            sensor_names: Vec::new(),
            commanded_velocities: Vec::new(),
            layout: next_layout(),
        }
    }
}

impl State {
    /// An empty store.
    pub fn new() -> Self {
        State::default()
    }

    /// A stamp of the store's layout (which objects it holds, under which ids). It changes whenever an object
    /// is added, and two stores built separately never share one; a clone keeps it (same ids). The controller
    /// re-resolves its fixtures' names when it changes.
    pub fn layout(&self) -> u64 {
        self.layout
    }

    /// Adds a joint state (its name must be new).
    pub fn add_joint_state(&mut self, js: JointState) -> Result<JointStateId, Error> {
        if self.joint_states.iter().any(|j| j.name == js.name) {
            return Err(Error::DuplicateName {
                kind: "joint state",
                name: js.name,
            });
        }
        self.joint_state_names.push(Arc::from(js.name.as_str()));
        self.joint_states.push(js);
        self.layout = next_layout();
        Ok(JointStateId(self.joint_states.len() - 1))
    }

    /// Adds a kinematics (its name must be new; its joint state and, for an offset, its base must exist).
    pub fn add_kinematics(&mut self, kin: Kinematics) -> Result<KinematicsId, Error> {
        if self.kinematics.iter().any(|k| k.name == kin.name) {
            return Err(Error::DuplicateName {
                kind: "kinematics",
                name: kin.name,
            });
        }
        self.joint_state_id(&kin.joint_state)?;
        if let KinematicsSource::Offset { base, .. } = &kin.source {
            self.kinematics_id(base)?;
        }
        self.kinematics_names.push(Arc::from(kin.name.as_str()));
        self.kinematics.push(kin);
        self.layout = next_layout();
        let id = KinematicsId(self.kinematics.len() - 1);
        self.update_offsets();
        Ok(id)
    }

    /// Adds a kinematics rigidly attached to `base` (a tool tip on the flange): frame = base.frame * offset.
    pub fn add_offset_kinematics(
        &mut self,
        name: impl Into<String>,
        base: &str,
        offset: Isometry3<f64>,
    ) -> Result<KinematicsId, Error> {
        let b = self.kinematics_id(base)?;
        let base_kin = &self.kinematics[b.0];
        let mut k = Kinematics::new(name, base_kin.joint_state.clone(), base_kin.num_joints());
        k.source = KinematicsSource::Offset {
            base: base.to_string(),
            offset,
        };
        self.add_kinematics(k)
    }

    /// Adds a sensor (its name must be new).
    pub fn add_sensor(&mut self, s: SensorValue) -> Result<SensorId, Error> {
        if self.sensors.iter().any(|x| x.name == s.name) {
            return Err(Error::DuplicateName {
                kind: "sensor",
                name: s.name,
            });
        }
        self.sensor_names.push(Arc::from(s.name.as_str()));
        self.sensors.push(s);
        self.layout = next_layout();
        Ok(SensorId(self.sensors.len() - 1))
    }

    /// The id of a kinematics by name.
    pub fn kinematics_id(&self, name: &str) -> Result<KinematicsId, Error> {
        self.kinematics
            .iter()
            .position(|k| k.name == name)
            .map(KinematicsId)
            .ok_or_else(|| Error::UnknownKinematics(name.to_string()))
    }

    /// The id of a joint state by name.
    pub fn joint_state_id(&self, name: &str) -> Result<JointStateId, Error> {
        self.joint_states
            .iter()
            .position(|k| k.name == name)
            .map(JointStateId)
            .ok_or_else(|| Error::UnknownJointState(name.to_string()))
    }

    /// The id of a sensor by name.
    pub fn sensor_id(&self, name: &str) -> Result<SensorId, Error> {
        self.sensors
            .iter()
            .position(|k| k.name == name)
            .map(SensorId)
            .ok_or_else(|| Error::UnknownSensor(name.to_string()))
    }

    /// A kinematics by id.
    ///
    /// # Panics
    /// For an id resolved in another store (ids of this store and its clones are always valid).
    pub fn kinematics(&self, id: KinematicsId) -> &Kinematics {
        &self.kinematics[id.0]
    }

    /// A kinematics by id, to update in place.
    pub fn kinematics_mut(&mut self, id: KinematicsId) -> &mut Kinematics {
        &mut self.kinematics[id.0]
    }

    /// A joint state by id.
    ///
    /// # Panics
    /// For an id resolved in another store (ids of this store and its clones are always valid).
    pub fn joint_state(&self, id: JointStateId) -> &JointState {
        &self.joint_states[id.0]
    }

    /// A joint state by id, to update in place.
    pub fn joint_state_mut(&mut self, id: JointStateId) -> &mut JointState {
        &mut self.joint_states[id.0]
    }

    /// The id of the joint state a kinematics' Jacobian belongs to (`None` for an id of another store).
    pub fn joint_state_id_of(&self, id: KinematicsId) -> Option<JointStateId> {
        let name = &self.kinematics.get(id.0)?.joint_state;
        self.joint_states
            .iter()
            .position(|j| &j.name == name)
            .map(JointStateId)
    }

    /// The joint state a kinematics' Jacobian belongs to.
    pub fn joint_state_of(&self, id: KinematicsId) -> Option<&JointState> {
        let name = &self.kinematics[id.0].joint_state;
        self.joint_states.iter().find(|j| &j.name == name)
    }

    /// A sensor by id.
    ///
    /// # Panics
    /// For an id resolved in another store (ids of this store and its clones are always valid).
    pub fn sensor(&self, id: SensorId) -> &SensorValue {
        &self.sensors[id.0]
    }

    /// A sensor by id, to update in place.
    pub fn sensor_mut(&mut self, id: SensorId) -> &mut SensorValue {
        &mut self.sensors[id.0]
    }

    /// A kinematics by id, or `None` for an id of another store.
    pub fn get_kinematics(&self, id: KinematicsId) -> Option<&Kinematics> {
        self.kinematics.get(id.0)
    }

    /// A joint state by id, or `None` for an id of another store.
    pub fn get_joint_state(&self, id: JointStateId) -> Option<&JointState> {
        self.joint_states.get(id.0)
    }

    /// A sensor by id, or `None` for an id of another store.
    pub fn get_sensor(&self, id: SensorId) -> Option<&SensorValue> {
        self.sensors.get(id.0)
    }

    /// The name a kinematics was added under (shared: cloning it does not allocate), or `None` for an id of
    /// another store.
    pub fn kinematics_name(&self, id: KinematicsId) -> Option<&Arc<str>> {
        self.kinematics_names.get(id.0)
    }

    /// The name a joint state was added under, or `None` for an id of another store.
    pub fn joint_state_name(&self, id: JointStateId) -> Option<&Arc<str>> {
        self.joint_state_names.get(id.0)
    }

    /// The name a sensor was added under, or `None` for an id of another store.
    pub fn sensor_name(&self, id: SensorId) -> Option<&Arc<str>> {
        self.sensor_names.get(id.0)
    }

    /// The joint velocities of the last command (rad/s or m/s), one per motion variable: column j of the
    /// controller's x is joint j. Written by the [`Controller`](crate::Controller) after every cycle (the
    /// command's [`joint_velocities`](crate::Command::joint_velocities): zero after a failed cycle, and
    /// before the first one). Fixtures that limit the change of the command (acceleration limits) read this,
    /// never the measured [`JointState::velocities`]. Empty in a store no controller owns until
    /// [`set_commanded_velocities`](Self::set_commanded_velocities) is called.
    pub fn commanded_velocities(&self) -> &[f64] {
        &self.commanded_velocities
    }

    /// Sets the last command's joint velocities (to start a controller on a robot already moving under an
    /// earlier command, or to drive a fixture without a controller). Allocates only when the length changes.
    pub fn set_commanded_velocities(&mut self, v: &[f64]) {
        if self.commanded_velocities.len() == v.len() {
            self.commanded_velocities.copy_from_slice(v);
        } else {
            self.commanded_velocities.clear();
            self.commanded_velocities.extend_from_slice(v);
        }
    }

    /// The last command's joint velocities, to overwrite in place (the controller's write after a cycle).
    pub(crate) fn commanded_velocities_mut(&mut self) -> &mut Vec<f64> {
        &mut self.commanded_velocities
    }

    /// All joint states, in insertion order.
    pub fn all_joint_states(&self) -> &[JointState] {
        &self.joint_states
    }

    /// All sensors, in insertion order.
    pub fn all_sensors(&self) -> &[SensorValue] {
        &self.sensors
    }

    /// All kinematics, in insertion order.
    pub fn all_kinematics(&self) -> &[Kinematics] {
        &self.kinematics
    }

    /// Recomputes every offset kinematics from its base, in insertion order (a base is always added before
    /// its offsets). No allocation once the Jacobians have their size.
    pub fn update_offsets(&mut self) {
        for i in 0..self.kinematics.len() {
            let (done, rest) = self.kinematics.split_at_mut(i);
            let k = &mut rest[0];
            if let KinematicsSource::Offset { base, offset } = &k.source {
                let offset = *offset;
                if let Some(b) = done.iter().find(|b| &b.name == base) {
                    k.set_from_base(b, &offset);
                }
            }
        }
    }
}
