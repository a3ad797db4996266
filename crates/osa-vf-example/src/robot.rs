//! The robot: a serial chain read from a URDF (urdf-rs), with forward kinematics and the geometric Jacobian
//! computed into caller-owned storage.
//!
//! The chain runs from the URDF's root link to a chosen tip link. Fixed joints are folded into the next
//! movable joint's origin (and the ones after the last movable joint into the tip transform), so one
//! evaluation is, for each movable joint i in order,
//!
//! ```text
//! T <- T * origin_i            (the joint frame; axis z_i = R(T) a_i, origin o_i = p(T))
//! T <- T * motion_i(q_i)       (rotation about a_i by q_i, or translation a_i q_i)
//! ```
//!
//! then T <- T * tip. The Jacobian is 6 x n, linear rows first, in the base frame at the tip's origin p:
//! column i is [z_i x (p - o_i); z_i] for a revolute joint and [z_i; 0] for a prismatic one, so that
//! [v; w] = J q'.

use std::path::Path;

use nalgebra::{Isometry3, Matrix6xX, Translation3, Unit, UnitQuaternion, Vector3};

use crate::Error;

/// The Franka Panda arm's kinematics (franka_description's joint origins, axes and limits, no meshes).
pub const PANDA_URDF: &str = include_str!("../assets/panda_arm.urdf");

/// The Panda's flange link in [`PANDA_URDF`].
pub const PANDA_FLANGE: &str = "panda_link8";

/// How a movable joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// A rotation about the axis (revolute or continuous), in radians.
    Revolute,
    /// A translation along the axis, in metres.
    Prismatic,
}

/// A movable joint's name, kind and limits (from the URDF's `<limit>`; a continuous joint has infinite
/// position limits).
#[derive(Debug, Clone, PartialEq)]
pub struct JointInfo {
    /// The URDF joint name.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Lower position limit.
    pub lower: f64,
    /// Upper position limit.
    pub upper: f64,
    /// Velocity limit (absolute value), per second.
    pub velocity: f64,
}

#[derive(Debug, Clone)]
struct ChainJoint {
    origin: Isometry3<f64>,
    axis: Unit<Vector3<f64>>,
    kind: JointKind,
}

/// A serial chain from a URDF: the movable joints from the root to the tip link.
#[derive(Debug, Clone)]
pub struct Robot {
    name: String,
    tip_link: String,
    joints: Vec<JointInfo>,
    chain: Vec<ChainJoint>,
    tip: Isometry3<f64>,
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, yw] = p.rpy.0;
    // URDF's rpy: R = Rz(yaw) Ry(pitch) Rx(roll), which is nalgebra's from_euler_angles(roll, pitch, yaw).
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, yw),
    )
}

impl Robot {
    /// The Franka Panda of [`PANDA_URDF`], its chain ending at the flange [`PANDA_FLANGE`].
    pub fn panda() -> Robot {
        Robot::from_urdf_str(PANDA_URDF, PANDA_FLANGE)
            .expect("the shipped Panda URDF is a valid 7-joint chain")
    }

    /// Reads a URDF file and builds the chain from its root link to `tip_link`.
    pub fn from_urdf_file(path: impl AsRef<Path>, tip_link: &str) -> Result<Robot, Error> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Robot::from_urdf_str(&text, tip_link)
    }

    /// Parses URDF text and builds the chain from its root link to `tip_link`.
    pub fn from_urdf_str(urdf: &str, tip_link: &str) -> Result<Robot, Error> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| Error::Urdf(e.to_string()))?;
        if !robot.links.iter().any(|l| l.name == tip_link) {
            return Err(Error::Robot(format!("no link named {tip_link:?}")));
        }
        // Walk from the tip to the root through each link's parent joint.
        let mut path: Vec<&urdf_rs::Joint> = Vec::new();
        let mut link = tip_link.to_string();
        while let Some(j) = robot.joints.iter().find(|j| j.child.link == link) {
            if path.len() > robot.joints.len() {
                return Err(Error::Robot("the joints form a cycle".into()));
            }
            path.push(j);
            link = j.parent.link.clone();
        }
        path.reverse();
        let mut chain = Vec::new();
        let mut joints = Vec::new();
        let mut pending = Isometry3::identity();
        for j in path {
            let origin = pending * pose(&j.origin);
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => {
                    pending = origin;
                    continue;
                }
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    JointKind::Revolute
                }
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                ref other => {
                    return Err(Error::Robot(format!(
                        "joint {:?} is {other:?}: only revolute, continuous, prismatic and fixed joints \
                         form a serial chain",
                        j.name
                    )));
                }
            };
            let a = Vector3::from(j.axis.xyz.0);
            if !a.iter().all(|v| v.is_finite()) || a.norm() <= 1e-12 {
                return Err(Error::Robot(format!("joint {:?} has a zero axis", j.name)));
            }
            let (lower, upper) = if j.joint_type == urdf_rs::JointType::Continuous {
                (f64::NEG_INFINITY, f64::INFINITY)
            } else {
                (j.limit.lower, j.limit.upper)
            };
            if lower.is_nan() || upper.is_nan() || lower > upper {
                return Err(Error::Robot(format!(
                    "joint {:?} has limits [{lower}, {upper}]",
                    j.name
                )));
            }
            joints.push(JointInfo {
                name: j.name.clone(),
                kind,
                lower,
                upper,
                velocity: j.limit.velocity.abs(),
            });
            chain.push(ChainJoint {
                origin,
                axis: Unit::new_normalize(a),
                kind,
            });
            pending = Isometry3::identity();
        }
        if chain.is_empty() {
            return Err(Error::Robot(format!(
                "no movable joint between the root and {tip_link:?}"
            )));
        }
        Ok(Robot {
            name: robot.name,
            tip_link: tip_link.to_string(),
            joints,
            chain,
            tip: pending,
        })
    }

    /// The URDF robot name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The tip link the chain ends at.
    pub fn tip_link(&self) -> &str {
        &self.tip_link
    }

    /// Number of movable joints n.
    pub fn dof(&self) -> usize {
        self.chain.len()
    }

    /// The movable joints, root first.
    pub fn joints(&self) -> &[JointInfo] {
        &self.joints
    }

    fn check(&self, q: &[f64]) -> Result<(), Error> {
        if q.len() != self.dof() {
            return Err(Error::JointPositions(format!(
                "expected {} values, found {}",
                self.dof(),
                q.len()
            )));
        }
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(Error::JointPositions(format!(
                "joint {} ({}) is {}",
                i, self.joints[i].name, q[i]
            )));
        }
        Ok(())
    }

    /// Forward kinematics: the tip frame in the base frame. No allocation.
    pub fn tip_frame(&self, q: &[f64]) -> Result<Isometry3<f64>, Error> {
        self.check(q)?;
        let mut t = Isometry3::identity();
        for (c, &qi) in self.chain.iter().zip(q) {
            t = t * c.origin * motion(c, qi);
        }
        Ok(t * self.tip)
    }

    /// Forward kinematics and the geometric Jacobian at `q`, written into `frame` and `jacobian` (6 x n, linear
    /// rows first, base frame, at the tip's origin). No allocation when `jacobian` already has n columns.
    pub fn forward_kinematics(
        &self,
        q: &[f64],
        frame: &mut Isometry3<f64>,
        jacobian: &mut Matrix6xX<f64>,
    ) -> Result<(), Error> {
        self.check(q)?;
        if jacobian.ncols() != self.dof() {
            *jacobian = Matrix6xX::zeros(self.dof());
        }
        let mut t = Isometry3::identity();
        // First pass: axes into the angular rows and z_i x o_i into the linear rows (p is not known yet).
        for (i, (c, &qi)) in self.chain.iter().zip(q).enumerate() {
            t *= c.origin;
            let z = t.rotation * c.axis.into_inner();
            let zo = z.cross(&t.translation.vector);
            for k in 0..3 {
                jacobian[(k, i)] = zo[k];
                jacobian[(3 + k, i)] = z[k];
            }
            t *= motion(c, qi);
        }
        t *= self.tip;
        let p = t.translation.vector;
        // Second pass: z_i x (p - o_i) = z_i x p - z_i x o_i, or [z_i; 0] for a prismatic joint.
        for (i, c) in self.chain.iter().enumerate() {
            let z = Vector3::new(jacobian[(3, i)], jacobian[(4, i)], jacobian[(5, i)]);
            let lin = match c.kind {
                JointKind::Revolute => {
                    z.cross(&p) - Vector3::new(jacobian[(0, i)], jacobian[(1, i)], jacobian[(2, i)])
                }
                JointKind::Prismatic => {
                    for k in 3..6 {
                        jacobian[(k, i)] = 0.0;
                    }
                    z
                }
            };
            for k in 0..3 {
                jacobian[(k, i)] = lin[k];
            }
        }
        *frame = t;
        Ok(())
    }

    /// Clamps `q` into the joint position limits, in place.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        for (qi, j) in q.iter_mut().zip(&self.joints) {
            *qi = qi.clamp(j.lower, j.upper);
        }
    }
}

fn motion(c: &ChainJoint, qi: f64) -> Isometry3<f64> {
    match c.kind {
        JointKind::Revolute => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&c.axis, qi),
        ),
        JointKind::Prismatic => Isometry3::translation(c.axis.x * qi, c.axis.y * qi, c.axis.z * qi),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
