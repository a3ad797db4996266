//! Forward kinematics of every link and the geometric Jacobian of any point on any link, into caller
//! storage.
//!
//! Links are stored parents first, so one pass evaluates the tree: for link i with parent p,
//!
//! ```text
//! T_i = T_p * origin_i * motion_i(v_i),    v_i = scale_i q[column_i] + offset_i
//! ```
//!
//! (a robot's root link has no parent and its origin is the robot's base transform; a mimic joint's value is
//! its multiplier times its master's q plus its offset). The Jacobian of a point p (base frame) rigidly
//! attached to link L is 6 x n, linear rows first, in the base frame at p, [v; w] = J q'. It is the sum over
//! the moving joints on the path from L to the root: with z the joint's axis in the base frame (the child
//! link's rotation times the axis, which the joint's own motion leaves fixed) and o the child link's origin
//! (on the axis of a rotation),
//!
//! ```text
//! J[:, column] += scale [z x (p - o); z]   (rotation)      J[:, column] += scale [z; 0]   (translation)
//! ```
//!
//! so a joint off the path leaves its column zero, and a mimic joint adds into its master's column.

use nalgebra::{Isometry3, Matrix6xX, Point3, Translation3, UnitQuaternion, Vector3};

use crate::error::Error;
use crate::model::{LinkId, Model, Motion, Node};

impl Model {
    /// Checks that `values` has one finite entry per actuated joint (`what` names the vector in the error).
    pub fn check_joint_vector(&self, what: &'static str, values: &[f64]) -> Result<(), Error> {
        if values.len() != self.dof() {
            return Err(Error::JointCount {
                what,
                expected: self.dof(),
                found: values.len(),
            });
        }
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what,
                joint: self.joints[index].name.clone(),
                index,
                value: values[index],
            });
        }
        Ok(())
    }

    /// Forward kinematics: every link's pose in the base frame at joint positions `q`, into `poses` (one per
    /// link, [`link_poses`](Self::link_poses)). No allocation.
    pub fn forward_kinematics(&self, q: &[f64], poses: &mut [Isometry3<f64>]) -> Result<(), Error> {
        self.check_joint_vector("joint positions", q)?;
        self.check_poses(poses)?;
        for (i, node) in self.nodes.iter().enumerate() {
            let parent = match self.links[i].parent {
                Some(p) => poses[p.0],
                None => Isometry3::identity(),
            };
            poses[i] = parent * node.origin * motion(node, q);
        }
        Ok(())
    }

    /// One link's pose at `q`, computed along its path only (no buffer; no allocation).
    pub fn link_pose(&self, q: &[f64], link: LinkId) -> Result<Isometry3<f64>, Error> {
        self.check_joint_vector("joint positions", q)?;
        self.check_link(link)?;
        // Compose from the link up to the root: T = ... * (origin_p motion_p) * (origin_l motion_l).
        let mut t = Isometry3::identity();
        let mut at = Some(link);
        while let Some(l) = at {
            let node = &self.nodes[l.0];
            t = node.origin * motion(node, q) * t;
            at = self.links[l.0].parent;
        }
        Ok(t)
    }

    /// The Jacobian of the origin of `link`, into `jacobian` (6 x n). Reads `poses` from
    /// [`forward_kinematics`](Self::forward_kinematics). No allocation.
    pub fn link_jacobian(
        &self,
        poses: &[Isometry3<f64>],
        link: LinkId,
        jacobian: &mut Matrix6xX<f64>,
    ) -> Result<(), Error> {
        self.check_poses(poses)?;
        self.check_link(link)?;
        let p = Point3::from(poses[link.0].translation.vector);
        self.point_jacobian(poses, link, &p, jacobian)
    }

    /// The Jacobian of the point `point` (in the base frame) rigidly attached to `link`, into `jacobian`
    /// (6 x n, linear rows first, at the point: its linear rows give the point's velocity). Reads `poses`
    /// from [`forward_kinematics`](Self::forward_kinematics). Columns of joints not on the link's path are
    /// zero. No allocation.
    pub fn point_jacobian(
        &self,
        poses: &[Isometry3<f64>],
        link: LinkId,
        point: &Point3<f64>,
        jacobian: &mut Matrix6xX<f64>,
    ) -> Result<(), Error> {
        self.check_poses(poses)?;
        self.check_link(link)?;
        self.check_columns(jacobian)?;
        if !point.coords.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFinitePoint([point.x, point.y, point.z]));
        }
        jacobian.fill(0.0);
        let mut at = Some(link);
        while let Some(l) = at {
            add_columns(&self.nodes[l.0], &poses[l.0], &point.coords, jacobian);
            at = self.links[l.0].parent;
        }
        Ok(())
    }

    /// The pose of the frame `tip` (in the link frame) on `link` at `q`, into `frame`, and its Jacobian at
    /// the frame's origin, into `jacobian` (6 x n), without a link-pose buffer: for a caller that needs one
    /// frame (a serial arm's tool). One walk up the link's path composes N, the link's pose in each
    /// ancestor's frame (N <- origin motion N), and writes each joint's column in the link's own frame (the
    /// ancestor's pose there is N^-1); at the root N is the link's pose in the base frame, which rotates the
    /// columns into it. No allocation.
    pub fn frame_jacobian(
        &self,
        q: &[f64],
        link: LinkId,
        tip: &Isometry3<f64>,
        frame: &mut Isometry3<f64>,
        jacobian: &mut Matrix6xX<f64>,
    ) -> Result<(), Error> {
        self.check_joint_vector("joint positions", q)?;
        self.check_link(link)?;
        self.check_columns(jacobian)?;
        let finite = tip.translation.vector.iter().all(|v| v.is_finite())
            && tip.rotation.coords.iter().all(|v| v.is_finite());
        if !finite {
            let t = tip.translation.vector;
            return Err(Error::NonFinitePoint([t.x, t.y, t.z]));
        }
        let p = tip.translation.vector;
        jacobian.fill(0.0);
        let mut n = Isometry3::identity();
        let mut at = Some(link);
        while let Some(l) = at {
            let node = &self.nodes[l.0];
            if node.coordinate.is_some() {
                add_columns(node, &n.inverse(), &p, jacobian);
            }
            n = node.origin * motion(node, q) * n;
            at = self.links[l.0].parent;
        }
        *frame = n * tip;
        for c in 0..jacobian.ncols() {
            for r in [0, 3] {
                let v = Vector3::new(jacobian[(r, c)], jacobian[(r + 1, c)], jacobian[(r + 2, c)]);
                let w = n.rotation * v;
                for k in 0..3 {
                    jacobian[(r + k, c)] = w[k];
                }
            }
        }
        Ok(())
    }

    fn check_columns(&self, jacobian: &Matrix6xX<f64>) -> Result<(), Error> {
        if jacobian.ncols() != self.dof() {
            return Err(Error::Storage {
                what: "Jacobian columns",
                expected: self.dof(),
                found: jacobian.ncols(),
            });
        }
        Ok(())
    }

    fn check_poses(&self, poses: &[Isometry3<f64>]) -> Result<(), Error> {
        if poses.len() != self.links.len() {
            return Err(Error::Storage {
                what: "link poses",
                expected: self.links.len(),
                found: poses.len(),
            });
        }
        Ok(())
    }

    fn check_link(&self, link: LinkId) -> Result<(), Error> {
        if link.0 >= self.links.len() {
            return Err(Error::Storage {
                what: "a link id below the number of links",
                expected: self.links.len(),
                found: link.0,
            });
        }
        Ok(())
    }
}

/// Adds the columns of the joint into `node` (its child link at `pose`) for the point `p`.
fn add_columns(
    node: &Node,
    pose: &Isometry3<f64>,
    p: &Vector3<f64>,
    jacobian: &mut Matrix6xX<f64>,
) {
    let Some(c) = node.coordinate else {
        return;
    };
    let (lin, ang) = match node.motion {
        Motion::Fixed => return,
        Motion::Rotation(a) => {
            let z = pose.rotation * a.into_inner();
            (z.cross(&(p - pose.translation.vector)), z)
        }
        Motion::Translation(a) => (pose.rotation * a.into_inner(), Vector3::zeros()),
    };
    for k in 0..3 {
        jacobian[(k, c.column)] += c.scale * lin[k];
        jacobian[(3 + k, c.column)] += c.scale * ang[k];
    }
}

/// The link's motion relative to its joint frame at q.
fn motion(node: &Node, q: &[f64]) -> Isometry3<f64> {
    let value = match node.coordinate {
        Some(c) => c.scale * q[c.column] + c.offset,
        None => 0.0,
    };
    match node.motion {
        Motion::Fixed => Isometry3::identity(),
        Motion::Rotation(a) => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&a, value),
        ),
        Motion::Translation(a) => {
            let d = a.into_inner() * value;
            Isometry3::translation(d.x, d.y, d.z)
        }
    }
}
