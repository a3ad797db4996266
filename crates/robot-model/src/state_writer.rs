//! [`StateWriter`]: the model fills the state's kinematics (frames and Jacobians) for the links fixtures
//! use, by name, resolved once, so the [`State`] stays the single source the fixtures read.

use nalgebra::{Isometry3, Point3, Vector3};
use saw_controllers::{KinematicsId, KinematicsSource, State};

use crate::error::Error;
use crate::model::{LinkId, Model};

/// One state kinematics and what fills it: the pose and Jacobian of a link, or of a frame rigidly attached
/// to it at a tip offset (frame = link pose * tip, Jacobian at the tip's origin).
#[derive(Debug, Clone, PartialEq)]
pub struct LinkFrame {
    kinematics: String,
    link: String,
    tip: Isometry3<f64>,
}

impl LinkFrame {
    /// Kinematics `kinematics` of the state gets the pose and Jacobian of link `link`.
    pub fn new(kinematics: impl Into<String>, link: impl Into<String>) -> LinkFrame {
        LinkFrame {
            kinematics: kinematics.into(),
            link: link.into(),
            tip: Isometry3::identity(),
        }
    }

    /// At a tip offset from the link's frame instead (in the link frame).
    pub fn with_tip(mut self, tip: Isometry3<f64>) -> LinkFrame {
        self.tip = tip;
        self
    }
}

#[derive(Debug, Clone)]
struct Entry {
    kinematics: KinematicsId,
    name: String,
    link: LinkId,
    tip: Isometry3<f64>,
}

/// Writes link frames and Jacobians into a [`State`]'s kinematics every cycle, names resolved once.
///
/// Set-up checks every kinematics: it exists, it is measured (an offset kinematics is the state's to
/// compute, from its base), its Jacobian has one column per actuated joint of the model, and its joint
/// state has one joint per actuated joint. Each cycle, after [`Model::forward_kinematics`],
/// [`write`](Self::write) fills the frames and Jacobians (and [`write_with_velocities`](Self::write_with_velocities)
/// the twists too); then `State::update_offsets` updates the offsets built on them. No allocation.
#[derive(Debug, Clone)]
pub struct StateWriter {
    entries: Vec<Entry>,
    layout: u64,
    links: usize,
    dof: usize,
}

impl StateWriter {
    /// Resolves `frames` against `model` and `state`.
    pub fn new(model: &Model, state: &State, frames: &[LinkFrame]) -> Result<StateWriter, Error> {
        let mut entries = Vec::with_capacity(frames.len());
        for f in frames {
            let bad = |message: String| Error::Kinematics {
                kinematics: f.kinematics.clone(),
                message,
            };
            let id = state
                .kinematics_id(&f.kinematics)
                .map_err(|_| bad("is not in the state".into()))?;
            let k = state.kinematics(id);
            if let KinematicsSource::Offset { base, .. } = &k.source {
                return Err(bad(format!(
                    "is an offset of {base:?}: the state computes it (fill {base:?} instead)"
                )));
            }
            if k.jacobian.ncols() != model.dof() {
                return Err(bad(format!(
                    "its Jacobian has {} columns, the model {} actuated joints",
                    k.jacobian.ncols(),
                    model.dof()
                )));
            }
            match state.joint_state_of(id) {
                Some(js) if js.len() == model.dof() => {}
                Some(js) => {
                    return Err(bad(format!(
                        "its joint state {:?} has {} joints, the model {}",
                        k.joint_state,
                        js.len(),
                        model.dof()
                    )));
                }
                None => {
                    return Err(bad(format!(
                        "its joint state {:?} is not in the state",
                        k.joint_state
                    )));
                }
            }
            let finite = f.tip.translation.vector.iter().all(|v| v.is_finite())
                && f.tip.rotation.coords.iter().all(|v| v.is_finite());
            if !finite {
                return Err(bad("its tip offset is not finite".into()));
            }
            if entries.iter().any(|e: &Entry| e.kinematics == id) {
                return Err(bad("is filled twice".into()));
            }
            entries.push(Entry {
                kinematics: id,
                name: f.kinematics.clone(),
                link: model.link_id(&f.link)?,
                tip: f.tip,
            });
        }
        Ok(StateWriter {
            entries,
            layout: state.layout(),
            links: model.num_links(),
            dof: model.dof(),
        })
    }

    /// The kinematics filled, in order, with their links.
    pub fn kinematics(&self) -> impl Iterator<Item = (&str, LinkId)> {
        self.entries.iter().map(|e| (e.name.as_str(), e.link))
    }

    /// Writes every kinematics' frame and Jacobian from `poses` (the model's forward kinematics). The twists
    /// are left as they are. No allocation.
    pub fn write(
        &self,
        model: &Model,
        poses: &[Isometry3<f64>],
        state: &mut State,
    ) -> Result<(), Error> {
        self.check(model, state)?;
        for e in &self.entries {
            let k = state.kinematics_mut(e.kinematics);
            k.frame = poses
                .get(e.link.0)
                .ok_or(Error::Storage {
                    what: "link poses",
                    expected: self.links,
                    found: poses.len(),
                })?
                .to_owned()
                * e.tip;
            let p = Point3::from(k.frame.translation.vector);
            model.point_jacobian(poses, e.link, &p, &mut k.jacobian)?;
        }
        Ok(())
    }

    /// [`write`](Self::write), and each twist [v; w] = J qdot from the joint velocities `qdot`.
    pub fn write_with_velocities(
        &self,
        model: &Model,
        poses: &[Isometry3<f64>],
        qdot: &[f64],
        state: &mut State,
    ) -> Result<(), Error> {
        model.check_joint_vector("joint velocities", qdot)?;
        self.write(model, poses, state)?;
        for e in &self.entries {
            let k = state.kinematics_mut(e.kinematics);
            let mut twist = [0.0; 6];
            for (c, &v) in qdot.iter().enumerate() {
                for (r, t) in twist.iter_mut().enumerate() {
                    *t += k.jacobian[(r, c)] * v;
                }
            }
            k.linear_velocity = Vector3::new(twist[0], twist[1], twist[2]);
            k.angular_velocity = Vector3::new(twist[3], twist[4], twist[5]);
        }
        Ok(())
    }

    fn check(&self, model: &Model, state: &State) -> Result<(), Error> {
        if state.layout() != self.layout {
            return Err(Error::Kinematics {
                kinematics: self
                    .entries
                    .first()
                    .map(|e| e.name.clone())
                    .unwrap_or_default(),
                message: "the state's layout changed since the writer was made: make it again"
                    .into(),
            });
        }
        if model.num_links() != self.links || model.dof() != self.dof {
            return Err(Error::Storage {
                what: "a model of the writer's number of links",
                expected: self.links,
                found: model.num_links(),
            });
        }
        Ok(())
    }
}
