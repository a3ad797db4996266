//! Scenario constraints -> the fixture library's fixtures, added to a [`Controller`] in file order.
//!
//! Each JSON type maps to one library fixture (its constructor validates the parameters; a rejection is an
//! [`Error::Scenario`] naming the fixture and the parameter):
//!
//! | JSON type | fixture |
//! |---|---|
//! | `plane` | [`fixtures::Plane`] |
//! | `cylinder` | [`fixtures::Cylinder`] (inside: circumscribed polygon of `sides` faces, one tangent at the nearest point) |
//! | `joint_limits` | [`fixtures::JointLimits`] (URDF limits by default) |
//! | `joint_velocity_limits` | [`fixtures::JointVelocityLimits`] (URDF limits by default) |
//! | `follow` | [`fixtures::Follow`] (position rows, to the kinematics `target`) |
//! | `damping` | [`fixtures::Damping`] |
//! | `joint_position` | [`fixtures::JointPosition`] (the initial posture by default) |
//! | `stay_on_axis` | [`fixtures::StayOnAxis`] |
//! | `sensor_compliance` | [`fixtures::SensorCompliance`] (linear rows) |
//! | `mesh` | [`fixtures::MeshForbiddenRegion::cuboid`] (faces within `bounding_distance`) |
//! | `rcm` | [`fixtures::Rcm`] (circumscribed polygon of `sides` faces, one tangent at the nearest point) |

use nalgebra::Vector3;
use saw_controllers::Controller;
use saw_controllers::fixtures;

use crate::scenario::{ConstraintKind, ConstraintSpec};
use crate::{Error, Robot, Scenario};

fn v(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn rejected(scenario: &Scenario, c: &ConstraintSpec, e: saw_controllers::Error) -> Error {
    let field = match &e {
        saw_controllers::Error::InvalidParameter { parameter, .. } => Some(parameter.to_string()),
        _ => None,
    };
    Error::Scenario {
        scenario: scenario.name.clone(),
        fixture: Some(c.name.clone()),
        field,
        message: e.to_string(),
    }
}

/// Adds the scenario's fixtures to the controller, in file order, deactivating those with
/// `"active": false`.
pub fn add_fixtures(
    controller: &mut Controller,
    scenario: &Scenario,
    robot: &Robot,
) -> Result<(), Error> {
    for c in &scenario.constraints {
        add_one(controller, scenario, robot, c).map_err(|e| match e {
            Error::Controller(e) => rejected(scenario, c, e),
            other => other,
        })?;
        if !c.active {
            controller.deactivate(&c.name)?;
        }
    }
    Ok(())
}

fn urdf_lower(robot: &Robot) -> Vec<f64> {
    robot.joints().iter().map(|j| j.lower).collect()
}
fn urdf_upper(robot: &Robot) -> Vec<f64> {
    robot.joints().iter().map(|j| j.upper).collect()
}

fn add_one(
    controller: &mut Controller,
    scenario: &Scenario,
    robot: &Robot,
    c: &ConstraintSpec,
) -> Result<(), Error> {
    let name = c.name.as_str();
    match &c.kind {
        ConstraintKind::Plane(p) => {
            let mut f = fixtures::Plane::new(&p.kinematics, v(p.normal), v(p.point))?
                .with_margin(p.margin)?
                .with_gain(p.gain)?;
            if let Some(s) = p.slack {
                f = f.with_slack(s.cost, s.limit)?;
            }
            controller.add(name, f)?;
        }
        ConstraintKind::Cylinder(p) => {
            let mut f = if p.outside {
                fixtures::Cylinder::outside(&p.kinematics, v(p.point), v(p.axis), p.radius)?
            } else {
                fixtures::Cylinder::inside(&p.kinematics, v(p.point), v(p.axis), p.radius, p.sides)?
            }
            .with_margin(p.margin)?
            .with_gain(p.gain)?;
            if let Some(s) = p.slack {
                f = f.with_slack(s.cost, s.limit)?;
            }
            controller.add(name, f)?;
        }
        ConstraintKind::JointLimits(p) => {
            let lower = p.lower.clone().unwrap_or_else(|| urdf_lower(robot));
            let upper = p.upper.clone().unwrap_or_else(|| urdf_upper(robot));
            let f = fixtures::JointLimits::new(&p.joint_state, &lower, &upper)?
                .with_margin(p.margin)?;
            controller.add(name, f)?;
        }
        ConstraintKind::JointVelocityLimits(p) => {
            let v_max: Vec<f64> = p
                .v_max
                .clone()
                .unwrap_or_else(|| robot.joints().iter().map(|j| j.velocity).collect())
                .iter()
                .map(|x| x * p.scale)
                .collect();
            let f = fixtures::JointVelocityLimits::new(&p.joint_state, &v_max)?;
            controller.add(name, f)?;
        }
        ConstraintKind::Follow(p) => {
            let mut f = fixtures::Follow::to_kinematics(
                &p.kinematics,
                &p.target,
                fixtures::CartesianRows::Linear,
            )
            .with_gain(p.gain)?
            .with_weight(p.weight)?;
            if let Some(m) = p.max_step {
                f = f.with_max_step(m, f64::INFINITY)?;
            }
            if let Some(v) = p.max_speed {
                f = f.with_max_speed(v, f64::INFINITY)?;
            }
            controller.add(name, f)?;
        }
        ConstraintKind::Damping(p) => {
            controller.add(name, fixtures::Damping::new(robot.dof(), p.weight)?)?;
        }
        ConstraintKind::JointPosition(p) => {
            let target = p
                .target
                .clone()
                .unwrap_or_else(|| scenario.initial_q.clone());
            let mut f = fixtures::JointPosition::new(&p.joint_state, &target)?
                .with_weight(p.weight)?
                .with_gain(p.gain)?;
            if let Some(s) = p.max_speed {
                f = f.with_max_speed(s)?;
            }
            controller.add(name, f)?;
        }
        ConstraintKind::StayOnAxis(p) => {
            let mut f = fixtures::StayOnAxis::new(&p.kinematics, v(p.point), v(p.axis))?
                .with_weight(p.weight)?;
            if let Some(s) = p.max_speed {
                f = f.with_max_speed(s)?;
            }
            controller.add(name, f)?;
        }
        ConstraintKind::SensorCompliance(p) => {
            let rows = fixtures::CartesianRows::Linear;
            let mut f = match (p.direction, p.gain) {
                (Some(a), _) => {
                    fixtures::SensorCompliance::new(&p.kinematics, &p.sensor, rows, &[0.0; 3])?
                        .with_guidance(
                            v(a),
                            p.gain_along.unwrap_or(0.0),
                            p.gain_across.unwrap_or(0.0),
                        )?
                }
                (None, Some(g)) => {
                    fixtures::SensorCompliance::new(&p.kinematics, &p.sensor, rows, &[g; 3])?
                }
                (None, None) => {
                    return Err(Error::Scenario {
                        scenario: scenario.name.clone(),
                        fixture: Some(c.name.clone()),
                        field: Some("gain".into()),
                        message: "give `gain`, or `direction` with `gain_along` and `gain_across`"
                            .into(),
                    });
                }
            };
            f = f.with_weight(p.weight)?;
            if let Some(s) = p.max_speed {
                f = f.with_max_speed(s, f64::INFINITY)?;
            }
            controller.add(name, f)?;
        }
        ConstraintKind::Rcm(p) => {
            let f = fixtures::Rcm::new(
                &p.kinematics,
                v(p.shaft_axis),
                v(p.point),
                p.sides,
                p.tolerance,
            )?
            .with_gain(p.gain)?;
            controller.add(name, f)?;
        }
        ConstraintKind::Mesh(p) => {
            let f = fixtures::MeshForbiddenRegion::cuboid(
                &p.kinematics,
                v(p.center),
                v(p.half_extents),
                p.bounding_distance,
            )?
            .with_margin(p.margin)?
            .with_gain(p.gain)?;
            controller.add(name, f)?;
        }
    }
    Ok(())
}
