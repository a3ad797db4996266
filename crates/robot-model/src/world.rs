//! [`World`]: several robots in one model, each at its base transform, their joint vectors concatenated.

use nalgebra::Isometry3;

use crate::error::Error;
use crate::model::{Coordinate, LinkId, Model, Robot};

/// Combines robots into one [`Model`]: robot after robot, each robot's root link at its base transform in
/// the world frame, its links and joints renamed `robot/name`, its joints after the previous robots' (two
/// 7-joint arms make a 14-joint model, left arm first). The combined model's Jacobians are 6 x (total n),
/// with zero columns for the other robots' joints.
///
/// ```
/// use nalgebra::Isometry3;
/// use robot_model::{World, panda};
///
/// let arm = panda::model();
/// let world = World::new()
///     .add("left", &arm, Isometry3::translation(0.0, 0.4, 0.0))?
///     .add("right", &arm, Isometry3::translation(0.0, -0.4, 0.0))?
///     .build();
/// assert_eq!(world.dof(), 14);
/// let flange = world.link_id("right/panda_link8")?;
/// let mut poses = world.link_poses();
/// world.forward_kinematics(&[0.0; 14], &mut poses)?;
/// assert!((poses[flange.index()].translation.y + 0.4).abs() < 1e-12);
/// # Ok::<(), robot_model::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct World {
    model: Model,
}

impl Default for World {
    fn default() -> Self {
        World::new()
    }
}

impl World {
    /// An empty world.
    pub fn new() -> World {
        World {
            model: Model {
                name: "world".to_string(),
                links: Vec::new(),
                nodes: Vec::new(),
                joints: Vec::new(),
                mimics: Vec::new(),
                robots: Vec::new(),
            },
        }
    }

    /// Adds `robot` (all of its robots, if it is itself a world) under `name`, its root at `base` in the world
    /// frame. The name must be new, non-empty and without `/`; `base` must be finite.
    pub fn add(mut self, name: &str, robot: &Model, base: Isometry3<f64>) -> Result<World, Error> {
        let bad = |message: &str| Error::Robot {
            robot: name.to_string(),
            message: message.to_string(),
        };
        if name.is_empty() || name.contains('/') {
            return Err(bad("a robot's name is non-empty and has no '/'"));
        }
        if self
            .model
            .robots
            .iter()
            .any(|r| r.name == name || r.name.starts_with(&format!("{name}/")))
        {
            return Err(bad("is already in the world"));
        }
        let finite = base.translation.vector.iter().all(|v| v.is_finite())
            && base.rotation.coords.iter().all(|v| v.is_finite());
        if !finite {
            return Err(bad("its base transform is not finite"));
        }
        let m = &mut self.model;
        let (link0, col0) = (m.links.len(), m.joints.len());
        let prefixed = |s: &str| format!("{name}/{s}");
        for (link, node) in robot.links.iter().zip(&robot.nodes) {
            let mut link = link.clone();
            link.name = prefixed(&link.name);
            link.joint = link.joint.as_deref().map(prefixed);
            let mut node = node.clone();
            match link.parent {
                Some(p) => link.parent = Some(LinkId(p.0 + link0)),
                None => node.origin = base * node.origin,
            }
            node.coordinate = node.coordinate.map(|c| Coordinate {
                column: c.column + col0,
                ..c
            });
            m.links.push(link);
            m.nodes.push(node);
        }
        m.joints.extend(robot.joints.iter().map(|j| {
            let mut j = j.clone();
            j.name = prefixed(&j.name);
            j
        }));
        m.mimics.extend(robot.mimics.iter().map(|mj| {
            let mut mj = mj.clone();
            mj.name = prefixed(&mj.name);
            mj.master += col0;
            mj
        }));
        m.robots.extend(robot.robots.iter().map(|r| Robot {
            name: if robot.robots.len() == 1 {
                name.to_string()
            } else {
                prefixed(&r.name)
            },
            base: base * r.base,
            links: r.links.start + link0..r.links.end + link0,
            joints: r.joints.start + col0..r.joints.end + col0,
        }));
        Ok(self)
    }

    /// The combined model.
    pub fn build(self) -> Model {
        self.model
    }
}
