//! The robot: a chain from a URDF's root link to a chosen tip link, on [`robot_model`]'s model (any tree;
//! this wrapper keeps the example's one-tool-frame API).
//!
//! [`Robot::forward_kinematics`] gives the tip link's frame and its geometric Jacobian, 6 x n over the
//! model's actuated joints, linear rows first, in the base frame at the tip's origin ([v; w] = J q'):
//! column i is [z_i x (p - o_i); z_i] for a revolute joint on the path and [z_i; 0] for a prismatic one, zero
//! for a joint off the path. See [`robot_model::Model::frame_jacobian`].

use std::path::Path;

use nalgebra::{Isometry3, Matrix6xX};
use robot_model::{LinkId, Model};

use crate::Error;

pub use robot_model::{Joint as JointInfo, JointKind};

/// The Franka Panda arm's kinematics (franka_description's joint origins, axes and limits, no meshes).
pub const PANDA_URDF: &str = robot_model::panda::URDF;

/// The Panda's flange link in [`PANDA_URDF`].
pub const PANDA_FLANGE: &str = robot_model::panda::FLANGE;

/// A URDF's model and the tip link the example's tool hangs from.
#[derive(Debug, Clone)]
pub struct Robot {
    model: Model,
    tip: LinkId,
    tip_link: String,
}

/// The example's error for the model's: parse errors as `Urdf`, bad joint vectors as `JointPositions`, the
/// rest (a joint or link at fault, named) as `Robot`.
fn convert(e: robot_model::Error) -> Error {
    match e {
        robot_model::Error::Urdf(m) => Error::Urdf(m),
        robot_model::Error::Io { path, source } => Error::Io { path, source },
        e @ (robot_model::Error::JointCount { .. } | robot_model::Error::NonFinite { .. }) => {
            Error::JointPositions(e.to_string())
        }
        e => Error::Robot(e.to_string()),
    }
}

impl Robot {
    /// The Franka Panda of [`PANDA_URDF`], its chain ending at the flange [`PANDA_FLANGE`].
    pub fn panda() -> Robot {
        Robot::from_urdf_str(PANDA_URDF, PANDA_FLANGE)
            .expect("the shipped Panda URDF is a valid 7-joint chain")
    }

    /// Reads a URDF file, its tool at `tip_link`.
    pub fn from_urdf_file(path: impl AsRef<Path>, tip_link: &str) -> Result<Robot, Error> {
        Robot::from_model(Model::from_urdf_file(path).map_err(convert)?, tip_link)
    }

    /// Parses URDF text, its tool at `tip_link`.
    pub fn from_urdf_str(urdf: &str, tip_link: &str) -> Result<Robot, Error> {
        Robot::from_model(Model::from_urdf_str(urdf).map_err(convert)?, tip_link)
    }

    /// A loaded model, its tool at `tip_link` (a movable joint must lie between the root and it).
    pub fn from_model(model: Model, tip_link: &str) -> Result<Robot, Error> {
        let tip = model
            .link_id(tip_link)
            .map_err(|_| Error::Robot(format!("no link named {tip_link:?}")))?;
        let mut at = Some(tip);
        let mut moves = false;
        while let Some(l) = at {
            let link = model.link(l);
            moves |= link.joint.as_deref().is_some_and(|j| {
                model.joint_index(j).is_ok() || model.mimic_joints().iter().any(|m| m.name == j)
            });
            at = link.parent;
        }
        if !moves {
            return Err(Error::Robot(format!(
                "no movable joint between the root and {tip_link:?}"
            )));
        }
        Ok(Robot {
            model,
            tip,
            tip_link: tip_link.to_string(),
        })
    }

    /// The robot model (every link, limits, collision shapes).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The URDF robot name.
    pub fn name(&self) -> &str {
        self.model.name()
    }

    /// The tip link the chain ends at.
    pub fn tip_link(&self) -> &str {
        &self.tip_link
    }

    /// Number of actuated joints n (the model's: for a serial chain, the joints up to the tip).
    pub fn dof(&self) -> usize {
        self.model.dof()
    }

    /// The actuated joints, in the model's order (root first for a chain).
    pub fn joints(&self) -> &[JointInfo] {
        self.model.joints()
    }

    /// Forward kinematics: the tip frame in the base frame. No allocation.
    pub fn tip_frame(&self, q: &[f64]) -> Result<Isometry3<f64>, Error> {
        self.model.link_pose(q, self.tip).map_err(convert)
    }

    /// Forward kinematics and the geometric Jacobian at `q`, written into `frame` and `jacobian` (6 x n, linear
    /// rows first, base frame, at the tip's origin). No allocation when `jacobian` already has n columns.
    pub fn forward_kinematics(
        &self,
        q: &[f64],
        frame: &mut Isometry3<f64>,
        jacobian: &mut Matrix6xX<f64>,
    ) -> Result<(), Error> {
        if jacobian.ncols() != self.dof() {
            *jacobian = Matrix6xX::zeros(self.dof());
        }
        self.model
            .frame_jacobian(q, self.tip, &Isometry3::identity(), frame, jacobian)
            .map_err(convert)
    }

    /// Clamps `q` into the joint position limits, in place.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        self.model.clamp_to_limits(q);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn panda_has_seven_joints_with_published_limits() {
        let r = Robot::panda();
        assert_eq!(r.dof(), 7);
        assert_eq!(r.joints()[3].lower, -3.0718);
        assert_eq!(r.joints()[3].upper, -0.0698);
        assert_eq!(r.joints()[5].upper, 3.7525);
        assert_eq!(r.joints()[6].velocity, 2.61);
        assert!(r.joints().iter().all(|j| j.kind == JointKind::Revolute));
    }

    #[test]
    fn panda_zero_pose_is_the_published_one() {
        // At q = 0 the Panda's flange is at (0.088, 0, 0.333 + 0.316 + 0.384 - 0.107) pointing down.
        let r = Robot::panda();
        let t = r.tip_frame(&[0.0; 7]).unwrap();
        let p = t.translation.vector;
        assert!((p - Vector3::new(0.088, 0.0, 0.926)).norm() < 1e-12, "{p}");
        let z = t.rotation * Vector3::z();
        assert!((z + Vector3::z()).norm() < 1e-12, "{z}");
    }

    #[test]
    fn bad_inputs_are_errors() {
        let r = Robot::panda();
        assert!(matches!(
            r.tip_frame(&[0.0; 6]),
            Err(Error::JointPositions(_))
        ));
        let mut q = [0.0; 7];
        q[2] = f64::NAN;
        assert!(r.tip_frame(&q).is_err());
        assert!(matches!(
            Robot::from_urdf_str(PANDA_URDF, "nope"),
            Err(Error::Robot(_))
        ));
        assert!(matches!(
            Robot::from_urdf_str("<robot", "x"),
            Err(Error::Urdf(_))
        ));
    }

    #[test]
    fn prismatic_and_fixed_joints() {
        let urdf = r#"<robot name="rp">
          <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
          <joint name="j1" type="revolute"><origin xyz="0 0 1"/><parent link="a"/><child link="b"/>
            <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
          <joint name="j2" type="fixed"><origin xyz="1 0 0"/><parent link="b"/><child link="c"/></joint>
          <joint name="j3" type="prismatic"><origin xyz="0 0 0"/><parent link="c"/><child link="d"/>
            <axis xyz="1 0 0"/><limit lower="0" upper="1" velocity="1" effort="1"/></joint>
        </robot>"#;
        let r = Robot::from_urdf_str(urdf, "d").unwrap();
        assert_eq!(r.dof(), 2);
        let mut f = Isometry3::identity();
        let mut j = Matrix6xX::zeros(2);
        r.forward_kinematics(&[std::f64::consts::FRAC_PI_2, 0.5], &mut f, &mut j)
            .unwrap();
        let p = f.translation.vector;
        assert!((p - Vector3::new(0.0, 1.5, 1.0)).norm() < 1e-12, "{p}");
        // Joint 1 about z at the origin: v = z x p = (-1.5, 0, 0); joint 2 slides along the rotated x = y.
        let expect = [
            [-1.5, 0.0, 0.0, 0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        ];
        for c in 0..2 {
            for k in 0..6 {
                assert!((j[(k, c)] - expect[c][k]).abs() < 1e-12, "{j}");
            }
        }
    }
}
