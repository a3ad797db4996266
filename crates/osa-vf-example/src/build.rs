//! Scenario constraints -> the fixture library's fixtures, added to a [`Controller`] in file order.
//!
//! Each JSON type maps to one library fixture (its constructor validates the parameters; a rejection is an
//! [`Error::Scenario`] naming the fixture and the parameter):
//!
//! | JSON type | fixture |
//! |---|---|
//! | `plane` | [`fixtures::plane::Plane`] |
//! | `cylinder` | [`fixtures::cylinder::Cylinder`] (inside: inscribed polygon of `sides` faces) |
//! | `joint_limits` | [`fixtures::joint_limits::JointLimits`] (URDF limits by default) |
//! | `joint_velocity_limits` | [`fixtures::joint_velocity_limits::JointVelocityLimits`] (URDF limits by default) |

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
            let mut f = fixtures::plane::Plane::new(&p.kinematics, v(p.normal), v(p.point))?
                .with_margin(p.margin)?
                .with_gain(p.gain)?;
            if let Some(s) = p.slack {
                f = f.with_slack(s.cost, s.limit)?;
            }
            controller.add(name, f)?;
        }
        ConstraintKind::Cylinder(p) => {
            let mut f = if p.outside {
                fixtures::cylinder::Cylinder::outside(
                    &p.kinematics,
                    v(p.point),
                    v(p.axis),
                    p.radius,
                )?
            } else {
                fixtures::cylinder::Cylinder::inside(
                    &p.kinematics,
                    v(p.point),
                    v(p.axis),
                    p.radius,
                    p.sides,
                )?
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
            let f = fixtures::joint_limits::JointLimits::new(&p.joint_state, &lower, &upper)?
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
            let f =
                fixtures::joint_velocity_limits::JointVelocityLimits::new(&p.joint_state, &v_max)?;
            controller.add(name, f)?;
        }
        other => {
            return Err(Error::Scenario {
                scenario: scenario.name.clone(),
                fixture: Some(c.name.clone()),
                field: Some("type".into()),
                message: format!(
                    "the fixture library has no {:?} fixture yet in this build",
                    other.type_name()
                ),
            });
        }
    }
    Ok(())
}
