//! The boundaries a scenario's constraint fixtures stand for, measured independently of the fixtures' rows:
//! the signed distance of the robot to each (positive inside the allowed set), so a run can show how close
//! it came and prove it never crossed.

use nalgebra::{Isometry3, Vector3};
use saw_controllers::{Controller, Mode};

use crate::robot::Robot;
use crate::scenario::{ConstraintKind, Scenario};

/// One boundary's geometry.
#[derive(Debug, Clone)]
pub enum Shape {
    /// n . (p - p0) >= 0 (n unit).
    Plane {
        /// Unit normal (towards the allowed side).
        normal: Vector3<f64>,
        /// A point of the plane.
        point: Vector3<f64>,
    },
    /// Inside (or outside) a tube: r - |radial| >= 0 (or |radial| - r >= 0).
    Cylinder {
        /// A point of the axis.
        point: Vector3<f64>,
        /// Unit axis.
        axis: Vector3<f64>,
        /// Radius.
        radius: f64,
        /// Outside rather than inside.
        outside: bool,
    },
    /// Outside an axis-aligned box: the signed distance to it (negative: penetration depth).
    Box {
        /// Centre.
        center: Vector3<f64>,
        /// Half extents.
        half: Vector3<f64>,
    },
    /// The shaft (line through the tool point along the tool z axis) within `tolerance` of `point`:
    /// tolerance - distance(line, point) >= 0.
    Rcm {
        /// The remote centre.
        point: Vector3<f64>,
        /// Tolerance.
        tolerance: f64,
    },
    /// Joint positions within [lower, upper]: min over joints of the distance to the nearer limit (rad).
    JointLimits {
        /// Lower limits.
        lower: Vec<f64>,
        /// Upper limits.
        upper: Vec<f64>,
    },
    /// Joint speeds within v_max: min over joints of v_max - |q'| (rad/s).
    JointVelocity {
        /// Limits.
        v_max: Vec<f64>,
    },
}

/// A named boundary of a scenario.
#[derive(Debug, Clone)]
pub struct Boundary {
    /// The fixture's name.
    pub name: String,
    /// Its geometry.
    pub shape: Shape,
    /// Whether it is a Cartesian region for the tool point (so the target can be judged admissible).
    pub cartesian: bool,
}

fn v(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn unit(a: [f64; 3]) -> Vector3<f64> {
    let n = v(a);
    let l = n.norm();
    if l > 0.0 { n / l } else { n }
}

impl Boundary {
    /// The boundaries of a scenario's active constraint fixtures, in file order.
    pub fn of(scenario: &Scenario, robot: &Robot) -> Vec<Boundary> {
        let mut out = Vec::new();
        for c in scenario.constraints.iter().filter(|c| c.active) {
            let (shape, cartesian) = match &c.kind {
                ConstraintKind::Plane(p) => (
                    Shape::Plane {
                        normal: unit(p.normal),
                        point: v(p.point),
                    },
                    true,
                ),
                ConstraintKind::Cylinder(p) => (
                    Shape::Cylinder {
                        point: v(p.point),
                        axis: unit(p.axis),
                        radius: p.radius,
                        outside: p.outside,
                    },
                    true,
                ),
                ConstraintKind::Mesh(p) => (
                    Shape::Box {
                        center: v(p.center),
                        half: v(p.half_extents),
                    },
                    true,
                ),
                ConstraintKind::Rcm(p) => (
                    Shape::Rcm {
                        point: v(p.point),
                        tolerance: p.tolerance,
                    },
                    false,
                ),
                ConstraintKind::JointLimits(p) => {
                    (
                        Shape::JointLimits {
                            lower: p.lower.clone().unwrap_or_else(|| {
                                robot.joints().iter().map(|j| j.lower).collect()
                            }),
                            upper: p.upper.clone().unwrap_or_else(|| {
                                robot.joints().iter().map(|j| j.upper).collect()
                            }),
                        },
                        false,
                    )
                }
                ConstraintKind::JointVelocityLimits(p) => (
                    Shape::JointVelocity {
                        v_max: p
                            .v_max
                            .clone()
                            .unwrap_or_else(|| robot.joints().iter().map(|j| j.velocity).collect())
                            .iter()
                            .map(|x| x * p.scale)
                            .collect(),
                    },
                    false,
                ),
                _ => continue,
            };
            out.push(Boundary {
                name: c.name.clone(),
                shape,
                cartesian,
            });
        }
        out
    }

    /// The unit of [`distance`](Self::distance): "m" for the Cartesian ones and the trocar, "rad" for joint
    /// limits, "rad/s" for joint velocity limits.
    pub fn unit(&self) -> &'static str {
        match self.shape {
            Shape::JointLimits { .. } => "rad",
            Shape::JointVelocity { .. } => "rad/s",
            _ => "m",
        }
    }

    /// The signed distance of a point to a Cartesian boundary (positive: allowed); `None` for the others.
    pub fn point_distance(&self, p: &Vector3<f64>) -> Option<f64> {
        Some(match &self.shape {
            Shape::Plane { normal, point } => normal.dot(&(p - point)),
            Shape::Cylinder {
                point,
                axis,
                radius,
                outside,
            } => {
                let d = p - point;
                let radial = (d - axis * axis.dot(&d)).norm();
                if *outside {
                    radial - radius
                } else {
                    radius - radial
                }
            }
            Shape::Box { center, half } => {
                let d = (p - center).abs() - half;
                let outside = d.map(|x| x.max(0.0)).norm();
                if outside > 0.0 { outside } else { d.max() }
            }
            _ => return None,
        })
    }

    /// The clearance the boundary's fixture in `controller` reported for its last cycle (its
    /// [`Region`](saw_controllers::Region) clearance through [`Controller::contact`]: the same signed
    /// distance, computed by the fixture from the state it read), or `None` for a fixture without it
    /// (joint velocity limits) or before the first cycle. [`distance`](Self::distance) stays the run's
    /// independent measurement.
    pub fn fixture_clearance(&self, controller: &Controller) -> Option<f64> {
        controller.contact(&self.name).ok()?.clearance
    }

    /// The size of the force the boundary's fixture exerted in the last cycle ([`Controller::contact`]),
    /// in [`force_unit`](Self::force_unit): for a Cartesian region or the trocar the norm of its force on
    /// the tool point, for joint limits the norm of its joint-space force; divided by the mode's
    /// increment scale (1, or dt in velocity mode, where the rows carry dt) so that the same contact gives
    /// the same number in both modes: the multiplier per metre (or radian) of the motion it holds back,
    /// e.g. against a Follow of weight w, 2 w^2 times the tracking shortfall across the boundary. Zero
    /// when nothing presses or after a safe stop; `None` for a boundary without a region fixture (joint
    /// velocity limits).
    pub fn fixture_force(&self, controller: &Controller, dt: f64) -> Option<f64> {
        let contact = controller.contact(&self.name).ok()?;
        let scale = match controller.mode() {
            Mode::JointIncrement => 1.0,
            Mode::JointVelocity => dt,
        };
        let size = contact
            .wrench
            .map_or(contact.joint_force_norm, |w| w.force.norm());
        Some(size / scale)
    }

    /// The unit of [`fixture_force`](Self::fixture_force): objective units per metre of the tool point's
    /// motion ("obj/m"), per radian for joint limits ("obj/rad"); `None` without a region fixture.
    pub fn force_unit(&self) -> Option<&'static str> {
        match self.shape {
            Shape::JointLimits { .. } => Some("obj/rad"),
            Shape::JointVelocity { .. } => None,
            _ => Some("obj/m"),
        }
    }

    /// The signed distance of the robot to this boundary: `tool` is the tool frame, q and qdot the joints'.
    pub fn distance(&self, tool: &Isometry3<f64>, q: &[f64], qdot: &[f64]) -> f64 {
        let p = tool.translation.vector;
        if let Some(d) = self.point_distance(&p) {
            return d;
        }
        match &self.shape {
            Shape::Rcm { point, tolerance } => {
                let a = tool.rotation * Vector3::z();
                let d = point - p;
                tolerance - (d - a * a.dot(&d)).norm()
            }
            Shape::JointLimits { lower, upper } => q
                .iter()
                .zip(lower.iter().zip(upper))
                .map(|(q, (l, u))| (q - l).min(u - q))
                .fold(f64::INFINITY, f64::min),
            Shape::JointVelocity { v_max } => qdot
                .iter()
                .zip(v_max)
                .map(|(w, m)| m - w.abs())
                .fold(f64::INFINITY, f64::min),
            _ => unreachable!("Cartesian shapes are measured above"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances() {
        let b = Boundary {
            name: "box".into(),
            shape: Shape::Box {
                center: Vector3::zeros(),
                half: Vector3::new(1.0, 1.0, 1.0),
            },
            cartesian: true,
        };
        assert_eq!(b.point_distance(&Vector3::new(2.0, 0.0, 0.0)), Some(1.0));
        assert_eq!(b.point_distance(&Vector3::new(0.5, 0.0, 0.0)), Some(-0.5));
        let c = Boundary {
            name: "tube".into(),
            shape: Shape::Cylinder {
                point: Vector3::zeros(),
                axis: Vector3::y(),
                radius: 0.1,
                outside: false,
            },
            cartesian: true,
        };
        let d = c.point_distance(&Vector3::new(0.0, 5.0, 0.25)).unwrap();
        assert!((d + 0.15).abs() < 1e-15);
        let r = Boundary {
            name: "rcm".into(),
            shape: Shape::Rcm {
                point: Vector3::new(0.01, 0.0, 1.0),
                tolerance: 0.002,
            },
            cartesian: false,
        };
        let d = r.distance(&Isometry3::identity(), &[], &[]);
        assert!((d - (0.002 - 0.01)).abs() < 1e-15);
    }
}
