//! [`Model`]: a kinematic tree of links joined by joints (one URDF, or several robots combined by a
//! [`World`](crate::World)), and what it knows about its links and joints.

use nalgebra::{Isometry3, Unit, Vector3};

use crate::collision::CollisionBody;
use crate::error::Error;
use crate::joint::{Joint, MimicJoint};

/// A link's index in its [`Model`] (resolve names once with [`Model::link_id`], index every cycle).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct LinkId(pub(crate) usize);

impl LinkId {
    /// The index into the model's links and into a link-pose buffer.
    pub fn index(self) -> usize {
        self.0
    }

    /// The id of the link at `index` in [`Model::links`] (checked when used).
    pub fn from_index(index: usize) -> LinkId {
        LinkId(index)
    }
}

/// A link: its name, where it hangs in the tree and its collision bodies.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// The URDF link name (in a [`World`](crate::World), prefixed with the robot's name and `/`).
    pub name: String,
    /// The parent link, `None` for a robot's root link.
    pub parent: Option<LinkId>,
    /// The name of the joint from the parent to this link, `None` for a root link.
    pub joint: Option<String>,
    /// The link's `<collision>` elements.
    pub collision: Vec<CollisionBody>,
}

/// A robot of the model: one URDF, its base transform, and its ranges of links and joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// The robot's name (the URDF's, or the one given to [`World::add`](crate::World::add)).
    pub name: String,
    /// Its root link's pose in the model's base frame.
    pub base: Isometry3<f64>,
    /// Its links: `links.start..links.end` of the model's links.
    pub links: std::ops::Range<usize>,
    /// Its actuated joints: `joints.start..joints.end` of the model's joint vector.
    pub joints: std::ops::Range<usize>,
}

/// How a link moves relative to the joint frame (the parent's frame times the joint's origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Motion {
    /// Rigidly attached (a fixed joint, or a robot's root link).
    Fixed,
    /// A rotation about the unit axis (in the joint frame) by the joint's value.
    Rotation(Unit<Vector3<f64>>),
    /// A translation along the unit axis (in the joint frame) by the joint's value.
    Translation(Unit<Vector3<f64>>),
}

/// Where a moving link's joint value comes from: value = scale q[column] + offset (scale 1 and offset 0 for
/// an actuated joint, the mimic's multiplier and offset for a mimic joint).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Coordinate {
    pub(crate) column: usize,
    pub(crate) scale: f64,
    pub(crate) offset: f64,
}

/// One link's place in the kinematic evaluation: pose = pose(parent) * origin * motion(value).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Node {
    pub(crate) origin: Isometry3<f64>,
    pub(crate) motion: Motion,
    /// `None` for a fixed link.
    pub(crate) coordinate: Option<Coordinate>,
}

/// A kinematic tree: links (every parent before its children), the joints between them, the actuated joints
/// (the joint vector q, the Jacobians' columns), mimic joints folded into their masters, and the robots it
/// is made of.
///
/// The model is evaluated into caller storage: [`forward_kinematics`](Self::forward_kinematics) writes every
/// link's pose into a buffer of [`num_links`](Self::num_links) poses ([`link_poses`](Self::link_poses) makes
/// one), and the Jacobians read that buffer. Neither allocates.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub(crate) name: String,
    pub(crate) links: Vec<Link>,
    pub(crate) nodes: Vec<Node>,
    pub(crate) joints: Vec<Joint>,
    pub(crate) mimics: Vec<MimicJoint>,
    pub(crate) robots: Vec<Robot>,
}

impl Model {
    /// The model's name (the URDF robot name; `world` for a [`World`](crate::World)).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of actuated joints n: the length of q and the Jacobians' column count.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Number of links (the length of a link-pose buffer).
    pub fn num_links(&self) -> usize {
        self.links.len()
    }

    /// The actuated joints, in joint-vector order (the URDF's document order of its actuated joints; robot
    /// after robot in a world).
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The mimic joints.
    pub fn mimic_joints(&self) -> &[MimicJoint] {
        &self.mimics
    }

    /// The links, every parent before its children.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// A link by id.
    ///
    /// # Panics
    /// For an id of another model with more links (ids of this model and its clones are always valid).
    pub fn link(&self, id: LinkId) -> &Link {
        &self.links[id.0]
    }

    /// The robots the model is made of (one for a URDF).
    pub fn robots(&self) -> &[Robot] {
        &self.robots
    }

    /// The id of the link named `name` (set-up: a linear search).
    pub fn link_id(&self, name: &str) -> Result<LinkId, Error> {
        self.links
            .iter()
            .position(|l| l.name == name)
            .map(LinkId)
            .ok_or_else(|| Error::UnknownLink(name.to_string()))
    }

    /// The index in q of the actuated joint named `name`.
    pub fn joint_index(&self, name: &str) -> Result<usize, Error> {
        self.joints
            .iter()
            .position(|j| j.name == name)
            .ok_or_else(|| Error::UnknownJoint(name.to_string()))
    }

    /// A link-pose buffer for [`forward_kinematics`](Self::forward_kinematics) (set-up: allocates).
    pub fn link_poses(&self) -> Vec<Isometry3<f64>> {
        vec![Isometry3::identity(); self.links.len()]
    }

    /// Clamps `q` into the joint position limits, in place (a continuous joint is left as it is).
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        for (qi, j) in q.iter_mut().zip(&self.joints) {
            *qi = qi.clamp(j.lower, j.upper);
        }
    }
}
