//! Loading a [`Model`] from a URDF: the links sorted into a tree (parents first), every joint checked, the
//! actuated joints numbered in document order and mimic joints resolved to their masters.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::collision::collision_bodies;
use crate::error::{Error, joint_error, link_error};
use crate::joint::{Joint, JointKind, MimicJoint};
use crate::model::{Coordinate, Link, LinkId, Model, Motion, Node, Robot};

/// A URDF `<origin>` as an isometry (`None` when not finite). URDF's rpy is R = Rz(yaw) Ry(pitch) Rx(roll),
/// which is nalgebra's `from_euler_angles(roll, pitch, yaw)`.
pub(crate) fn pose(p: &urdf_rs::Pose) -> Option<Isometry3<f64>> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, yw] = p.rpy.0;
    if ![x, y, z, r, pi, yw].iter().all(|v| v.is_finite()) {
        return None;
    }
    Some(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, yw),
    ))
}

impl Model {
    /// Reads a URDF file ([`from_urdf_str`](Self::from_urdf_str)).
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Model, Error> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Model::from_urdf_str(&text)
    }

    /// Parses URDF text into a model: revolute, continuous, prismatic and fixed joints, mimic joints, any
    /// tree. Errors name the joint or link at fault (unknown links, cycles, non-finite origins or axes,
    /// limits with lower > upper, a mimic of an unknown or fixed joint, floating or planar joints).
    pub fn from_urdf_str(urdf: &str) -> Result<Model, Error> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| Error::Urdf(e.to_string()))?;
        Model::from_urdf_robot(&robot)
    }

    /// Builds the model from a URDF already parsed by urdf-rs.
    pub fn from_urdf_robot(robot: &urdf_rs::Robot) -> Result<Model, Error> {
        let mut link_index: HashMap<&str, usize> = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), i).is_some() {
                return Err(link_error(&l.name, "defined twice"));
            }
        }
        if robot.links.is_empty() {
            return Err(Error::Urdf(format!("robot {:?} has no link", robot.name)));
        }
        let mut joint_index: HashMap<&str, usize> = HashMap::new();
        // The joint whose child each link is (by URDF index), and each link's child joints in document order.
        let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
        let mut child_joints: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
        for (ji, j) in robot.joints.iter().enumerate() {
            if joint_index.insert(j.name.as_str(), ji).is_some() {
                return Err(joint_error(&j.name, "defined twice"));
            }
            let parent = *link_index.get(j.parent.link.as_str()).ok_or_else(|| {
                joint_error(
                    &j.name,
                    format!("parent link {:?} is not in the URDF", j.parent.link),
                )
            })?;
            let child = *link_index.get(j.child.link.as_str()).ok_or_else(|| {
                joint_error(
                    &j.name,
                    format!("child link {:?} is not in the URDF", j.child.link),
                )
            })?;
            if let Some(other) = parent_joint[child] {
                return Err(link_error(
                    &j.child.link,
                    format!(
                        "is the child of joints {:?} and {:?} (a link has one parent)",
                        robot.joints[other].name, j.name
                    ),
                ));
            }
            parent_joint[child] = Some(ji);
            child_joints[parent].push(ji);
        }
        let roots: Vec<usize> = (0..robot.links.len())
            .filter(|&l| parent_joint[l].is_none())
            .collect();
        let root = match roots.as_slice() {
            [] => {
                return Err(Error::Cycle {
                    link: robot.links[0].name.clone(),
                });
            }
            [r] => *r,
            [a, b, ..] => {
                return Err(link_error(
                    &robot.links[*b].name,
                    format!(
                        "has no parent joint, nor has {:?}: a URDF is one tree with one root link",
                        robot.links[*a].name
                    ),
                ));
            }
        };

        // Depth-first from the root: parents before children, siblings in document order.
        let mut order: Vec<usize> = Vec::with_capacity(robot.links.len());
        let mut stack = vec![root];
        while let Some(l) = stack.pop() {
            order.push(l);
            for &ji in child_joints[l].iter().rev() {
                stack.push(link_index[robot.joints[ji].child.link.as_str()]);
            }
        }
        if order.len() < robot.links.len() {
            let mut reached = vec![false; robot.links.len()];
            for &l in &order {
                reached[l] = true;
            }
            let stray = (0..robot.links.len()).find(|&l| !reached[l]).unwrap_or(0);
            return Err(Error::Cycle {
                link: robot.links[stray].name.clone(),
            });
        }

        let joints = actuated_joints(robot)?;
        let columns: HashMap<&str, usize> = joints
            .iter()
            .enumerate()
            .map(|(c, j)| (j.name.as_str(), c))
            .collect();
        let mut mimics = Vec::new();
        let mut new_index = vec![0; robot.links.len()];
        for (k, &l) in order.iter().enumerate() {
            new_index[l] = k;
        }
        let mut links = Vec::with_capacity(order.len());
        let mut nodes = Vec::with_capacity(order.len());
        for &l in &order {
            let urdf_link = &robot.links[l];
            let collision = collision_bodies(urdf_link)?;
            let Some(ji) = parent_joint[l] else {
                links.push(Link {
                    name: urdf_link.name.clone(),
                    parent: None,
                    joint: None,
                    collision,
                });
                nodes.push(Node {
                    origin: Isometry3::identity(),
                    motion: Motion::Fixed,
                    coordinate: None,
                });
                continue;
            };
            let j = &robot.joints[ji];
            let origin =
                pose(&j.origin).ok_or_else(|| joint_error(&j.name, "origin is not finite"))?;
            let (motion, coordinate) = match j.joint_type {
                urdf_rs::JointType::Fixed => (Motion::Fixed, None),
                _ => {
                    let axis = unit_axis(j)?;
                    let motion = if j.joint_type == urdf_rs::JointType::Prismatic {
                        Motion::Translation(axis)
                    } else {
                        Motion::Rotation(axis)
                    };
                    let coordinate = if j.mimic.is_some() {
                        let (master, multiplier, offset) = resolve_mimic(robot, &joint_index, ji)?;
                        let column = columns[robot.joints[master].name.as_str()];
                        mimics.push(MimicJoint {
                            name: j.name.clone(),
                            master: column,
                            multiplier,
                            offset,
                        });
                        Coordinate {
                            column,
                            scale: multiplier,
                            offset,
                        }
                    } else {
                        Coordinate {
                            column: columns[j.name.as_str()],
                            scale: 1.0,
                            offset: 0.0,
                        }
                    };
                    (motion, Some(coordinate))
                }
            };
            links.push(Link {
                name: urdf_link.name.clone(),
                parent: Some(LinkId(new_index[link_index[j.parent.link.as_str()]])),
                joint: Some(j.name.clone()),
                collision,
            });
            nodes.push(Node {
                origin,
                motion,
                coordinate,
            });
        }
        let dof = joints.len();
        Ok(Model {
            name: robot.name.clone(),
            robots: vec![Robot {
                name: robot.name.clone(),
                base: Isometry3::identity(),
                links: 0..links.len(),
                joints: 0..dof,
            }],
            links,
            nodes,
            joints,
            mimics,
        })
    }
}

/// The movable joint's kind, or an error for the types a tree of 1-dof joints cannot hold.
fn movable_kind(j: &urdf_rs::Joint) -> Result<Option<JointKind>, Error> {
    match j.joint_type {
        urdf_rs::JointType::Fixed => Ok(None),
        urdf_rs::JointType::Revolute => Ok(Some(JointKind::Revolute)),
        urdf_rs::JointType::Continuous => Ok(Some(JointKind::Continuous)),
        urdf_rs::JointType::Prismatic => Ok(Some(JointKind::Prismatic)),
        ref other => Err(joint_error(
            &j.name,
            format!(
                "is {other:?}: only revolute, continuous, prismatic and fixed joints are supported"
            ),
        )),
    }
}

/// The actuated joints (movable, no mimic) in document order, with their limits checked.
fn actuated_joints(robot: &urdf_rs::Robot) -> Result<Vec<Joint>, Error> {
    let mut joints = Vec::new();
    for j in &robot.joints {
        let Some(kind) = movable_kind(j)? else {
            continue;
        };
        if j.mimic.is_some() {
            continue;
        }
        let (lower, upper) = if kind == JointKind::Continuous {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (j.limit.lower, j.limit.upper)
        };
        if lower.is_nan() || upper.is_nan() || lower > upper {
            return Err(joint_error(
                &j.name,
                format!("position limits [{lower}, {upper}] need lower <= upper"),
            ));
        }
        for (what, v) in [("velocity", j.limit.velocity), ("effort", j.limit.effort)] {
            if v.is_nan() {
                return Err(joint_error(&j.name, format!("{what} limit is NaN")));
            }
        }
        joints.push(Joint {
            name: j.name.clone(),
            kind,
            lower,
            upper,
            velocity: j.limit.velocity.abs(),
            effort: j.limit.effort.abs(),
        });
    }
    Ok(joints)
}

/// The joint's axis, finite and non-zero, normalised.
fn unit_axis(j: &urdf_rs::Joint) -> Result<Unit<Vector3<f64>>, Error> {
    let a = Vector3::from(j.axis.xyz.0);
    if !a.iter().all(|v| v.is_finite()) || a.norm() <= 1e-12 {
        return Err(joint_error(
            &j.name,
            format!("axis {:?} must be finite and non-zero", j.axis.xyz.0),
        ));
    }
    Ok(Unit::new_normalize(a))
}

/// Follows mimic joint `ji` to the actuated joint at the end of its chain: (master's URDF index,
/// multiplier, offset) with q_ji = multiplier q_master + offset.
fn resolve_mimic(
    robot: &urdf_rs::Robot,
    joint_index: &HashMap<&str, usize>,
    ji: usize,
) -> Result<(usize, f64, f64), Error> {
    let name = &robot.joints[ji].name;
    let (mut multiplier, mut offset) = (1.0, 0.0);
    let mut at = ji;
    for _ in 0..=robot.joints.len() {
        let j = &robot.joints[at];
        let Some(m) = &j.mimic else {
            if movable_kind(j)?.is_none() {
                return Err(joint_error(
                    name,
                    format!("mimics {:?}, a fixed joint", j.name),
                ));
            }
            return Ok((at, multiplier, offset));
        };
        let (a, b) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
        if !(a.is_finite() && b.is_finite()) {
            return Err(joint_error(
                &j.name,
                format!("mimic multiplier {a} and offset {b} must be finite"),
            ));
        }
        // q_at = a q_next + b, and q_ji = multiplier q_at + offset.
        offset += multiplier * b;
        multiplier *= a;
        at = *joint_index.get(m.joint.as_str()).ok_or_else(|| {
            joint_error(
                &j.name,
                format!("mimics {:?}, which is not a joint of the URDF", m.joint),
            )
        })?;
    }
    Err(joint_error(name, "its mimic chain is a cycle"))
}
