//! The constraint entries of a scenario file: each fixture type's parameter struct, and the parsing of the
//! `constraints` list (an entry's `type`, `name` and `active`, then its parameters, unknown fields refused).

use serde::Deserialize;

use super::{parse_params, scenario_err};
use crate::Error;

/// A slack that softens a constraint: its cost c (objective gains (c s)^2) and limit l (0 <= s <= l).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlackSpec {
    /// Cost c.
    pub cost: f64,
    /// Limit l (may be large; JSON has no infinity).
    pub limit: f64,
}

/// One fixture: its type (with its parameters), name and whether it starts active.
#[derive(Debug, Clone)]
pub struct ConstraintSpec {
    /// Unique name (the failure report uses it).
    pub name: String,
    /// Active from the first cycle (default true).
    pub active: bool,
    /// The type and its parameters.
    pub kind: ConstraintKind,
}

/// The fixture types a scenario may use, each with its parameter struct.
#[derive(Debug, Clone)]
pub enum ConstraintKind {
    /// `follow`: the tool point tracks a kinematics (objective rows).
    Follow(FollowParams),
    /// `damping`: w ||x|| regularisation (objective rows).
    Damping(DampingParams),
    /// `joint_position`: track joint positions with a small weight (objective rows; redundancy).
    JointPosition(JointPositionParams),
    /// `stay_on_axis`: the tool point guided onto a line (objective rows).
    StayOnAxis(StayOnAxisParams),
    /// `sensor_compliance`: admittance to the force sensor (objective rows).
    SensorCompliance(SensorComplianceParams),
    /// `joint_limits`: joint position limits (inequality rows).
    JointLimits(JointLimitsParams),
    /// `joint_velocity_limits`: joint velocity limits (inequality rows).
    JointVelocityLimits(JointVelocityLimitsParams),
    /// `plane`: stay on one side of a plane (inequality row).
    Plane(PlaneParams),
    /// `cylinder`: stay inside (or outside) a tube (inequality rows).
    Cylinder(CylinderParams),
    /// `mesh`: stay outside a box given as a triangle mesh (inequality rows).
    Mesh(MeshParams),
    /// `rcm`: the tool shaft passes through a remote centre of motion (inequality rows).
    Rcm(RcmParams),
}

impl ConstraintKind {
    /// The JSON type name.
    pub fn type_name(&self) -> &'static str {
        match self {
            ConstraintKind::Follow(_) => "follow",
            ConstraintKind::Damping(_) => "damping",
            ConstraintKind::JointPosition(_) => "joint_position",
            ConstraintKind::StayOnAxis(_) => "stay_on_axis",
            ConstraintKind::SensorCompliance(_) => "sensor_compliance",
            ConstraintKind::JointLimits(_) => "joint_limits",
            ConstraintKind::JointVelocityLimits(_) => "joint_velocity_limits",
            ConstraintKind::Plane(_) => "plane",
            ConstraintKind::Cylinder(_) => "cylinder",
            ConstraintKind::Mesh(_) => "mesh",
            ConstraintKind::Rcm(_) => "rcm",
        }
    }
}

/// The known type names.
pub const TYPES: [&str; 11] = [
    "follow",
    "damping",
    "joint_position",
    "stay_on_axis",
    "sensor_compliance",
    "joint_limits",
    "joint_velocity_limits",
    "plane",
    "cylinder",
    "mesh",
    "rcm",
];

/// The most faces a polygon (`cylinder`, `rcm`) may have: the fixtures' own limit, checked here too so the
/// error names the scenario's fixture.
pub use saw_controllers::fixtures::MAX_POLYGON_SIDES as MAX_SIDES;

/// The ranges the example checks itself, before the library sees the parameters: those it derives
/// values from (`scale`) or that size the tableau (`sides`).
fn check_ranges(kind: &ConstraintKind) -> Result<(), (&'static str, String)> {
    let sides = |n: usize| {
        if (3..=MAX_SIDES).contains(&n) {
            Ok(())
        } else {
            Err(("sides", format!("{n}: must be in 3..={MAX_SIDES}")))
        }
    };
    match kind {
        ConstraintKind::Cylinder(p) if !p.outside => sides(p.sides),
        ConstraintKind::Rcm(p) => sides(p.sides),
        ConstraintKind::JointVelocityLimits(p) if !(p.scale.is_finite() && p.scale > 0.0) => Err((
            "scale",
            format!("{}: must be finite and > 0", crate::report::short(p.scale)),
        )),
        _ => Ok(()),
    }
}

fn tool() -> String {
    "tool".into()
}
fn arm() -> String {
    "arm".into()
}
fn one() -> f64 {
    1.0
}
fn z_axis() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}
fn five_cm() -> f64 {
    0.05
}
fn eight() -> usize {
    8
}

/// `follow`: minimise w |J_p dq - gain (p_target - p)| (3 rows), optionally capped per cycle.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FollowParams {
    /// The kinematics that moves (default "tool").
    #[serde(default = "tool")]
    pub kinematics: String,
    /// The kinematics to reach (default "target").
    #[serde(default = "target")]
    pub target: String,
    /// Fraction of the error removed per cycle, in (0, 1].
    #[serde(default = "one")]
    pub gain: f64,
    /// Weight w.
    #[serde(default = "one")]
    pub weight: f64,
    /// Largest step per cycle (m), if any.
    #[serde(default)]
    pub max_step: Option<f64>,
    /// Largest speed toward the target (m/s); the fixture's default (0.1 m/s) when absent.
    #[serde(default)]
    pub max_speed: Option<f64>,
}
fn target() -> String {
    "target".into()
}

/// `damping`: minimise w ||x||.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DampingParams {
    /// Weight w.
    pub weight: f64,
}

/// `joint_position`: minimise w |dq - gain (q_target - q)|.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointPositionParams {
    /// The joint state (default "arm").
    #[serde(default = "arm")]
    pub joint_state: String,
    /// Target joint positions (default: the initial ones).
    #[serde(default)]
    pub target: Option<Vec<f64>>,
    /// Fraction of the error removed per cycle.
    #[serde(default = "one")]
    pub gain: f64,
    /// Weight w.
    pub weight: f64,
    /// Largest joint speed toward the target (rad/s); the fixture's default (0.5 rad/s) when absent.
    #[serde(default)]
    pub max_speed: Option<f64>,
}

/// `stay_on_axis`: minimise w |a x (p + J_p dq - p_a)|.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StayOnAxisParams {
    /// The guided point (default "tool").
    #[serde(default = "tool")]
    pub kinematics: String,
    /// A point of the axis (m).
    pub point: [f64; 3],
    /// The axis direction (normalised by the fixture).
    pub axis: [f64; 3],
    /// Weight w.
    #[serde(default = "one")]
    pub weight: f64,
    /// Largest speed toward the axis (m/s); the fixture's default (0.1 m/s) when absent.
    #[serde(default)]
    pub max_speed: Option<f64>,
}

/// `sensor_compliance`: minimise w |J_p dq - K f dt| with the admittance K = k_along a a^T +
/// k_across (I - a a^T) ((m/s)/N), or K = gain I without `direction`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorComplianceParams {
    /// The point that moves (default "tool").
    #[serde(default = "tool")]
    pub kinematics: String,
    /// The force sensor (default "force").
    #[serde(default = "force")]
    pub sensor: String,
    /// Isotropic admittance ((m/s)/N), when no direction is given.
    #[serde(default)]
    pub gain: Option<f64>,
    /// Guidance direction of the anisotropic gain.
    #[serde(default)]
    pub direction: Option<[f64; 3]>,
    /// Gain along the direction.
    #[serde(default)]
    pub gain_along: Option<f64>,
    /// Gain across the direction.
    #[serde(default)]
    pub gain_across: Option<f64>,
    /// Weight w.
    #[serde(default = "one")]
    pub weight: f64,
    /// Largest commanded speed (m/s); the fixture's default (0.1 m/s) when absent.
    #[serde(default)]
    pub max_speed: Option<f64>,
}
fn force() -> String {
    "force".into()
}

/// `joint_limits`: q_min + margin <= q + dq <= q_max - margin (limits default to the URDF's).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLimitsParams {
    /// The joint state (default "arm").
    #[serde(default = "arm")]
    pub joint_state: String,
    /// Lower limits (default: the URDF's).
    #[serde(default)]
    pub lower: Option<Vec<f64>>,
    /// Upper limits (default: the URDF's).
    #[serde(default)]
    pub upper: Option<Vec<f64>>,
    /// Margin inside the limits (rad).
    #[serde(default)]
    pub margin: f64,
}

/// `joint_velocity_limits`: |q'| <= scale v_max (v_max defaults to the URDF's).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointVelocityLimitsParams {
    /// The joint state (default "arm").
    #[serde(default = "arm")]
    pub joint_state: String,
    /// Velocity limits (rad/s; default: the URDF's).
    #[serde(default)]
    pub v_max: Option<Vec<f64>>,
    /// Fraction of v_max allowed (default 1).
    #[serde(default = "one")]
    pub scale: f64,
}

/// `plane`: n . (p + J_p dq - p0) >= margin, in velocity-damper form with `gain`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneParams {
    /// The point kept on the allowed side (default "tool").
    #[serde(default = "tool")]
    pub kinematics: String,
    /// The normal, pointing to the allowed side.
    pub normal: [f64; 3],
    /// A point of the plane.
    pub point: [f64; 3],
    /// Margin (m).
    #[serde(default)]
    pub margin: f64,
    /// Damper gain in (0, 1].
    #[serde(default = "one")]
    pub gain: f64,
    /// Optional softening.
    #[serde(default)]
    pub slack: Option<SlackSpec>,
}

/// `cylinder`: stay inside (or outside) a tube of `radius` around the line (point, axis).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderParams {
    /// The point kept in the tube (default "tool").
    #[serde(default = "tool")]
    pub kinematics: String,
    /// A point of the axis.
    pub point: [f64; 3],
    /// The axis direction.
    pub axis: [f64; 3],
    /// Radius (m).
    pub radius: f64,
    /// Inside (default) or outside.
    #[serde(default)]
    pub outside: bool,
    /// Faces of the circumscribed polygon that bounds the tube from inside, one tangent at the nearest
    /// point (3 ..= 1024, default 8).
    #[serde(default = "eight")]
    pub sides: usize,
    /// Margin (m).
    #[serde(default)]
    pub margin: f64,
    /// Damper gain in (0, 1].
    #[serde(default = "one")]
    pub gain: f64,
    /// Optional softening.
    #[serde(default)]
    pub slack: Option<SlackSpec>,
}

/// `mesh`: stay outside an axis-aligned box (a 12-triangle mesh).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshParams {
    /// The point kept outside (default "tool").
    #[serde(default = "tool")]
    pub kinematics: String,
    /// The box's centre.
    pub center: [f64; 3],
    /// The box's half extents.
    pub half_extents: [f64; 3],
    /// Faces nearer than this (m) write rows (default 0.05).
    #[serde(default = "five_cm")]
    pub bounding_distance: f64,
    /// Margin (m).
    #[serde(default)]
    pub margin: f64,
    /// Damper gain in (0, 1].
    #[serde(default = "one")]
    pub gain: f64,
}

/// `rcm`: the shaft (the line through the tool point along the tool's z axis) passes within `tolerance` of
/// `point`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RcmParams {
    /// The tool tip (default "tool").
    #[serde(default = "tool")]
    pub kinematics: String,
    /// The remote centre of motion.
    pub point: [f64; 3],
    /// Tolerance (m).
    pub tolerance: f64,
    /// Faces of the circumscribed polygon, one tangent at the nearest point (3 ..= 1024, default 8).
    #[serde(default = "eight")]
    pub sides: usize,
    /// The shaft axis in the tool frame (default z).
    #[serde(default = "z_axis")]
    pub shaft_axis: [f64; 3],
    /// Damper gain in (0, 1].
    #[serde(default = "one")]
    pub gain: f64,
}

/// Parses the `constraints` list: every entry an object with a unique non-empty `name`, a known `type` and
/// that type's parameters.
pub(super) fn parse_constraints(
    origin: &str,
    entries: Vec<serde_json::Value>,
) -> Result<Vec<ConstraintSpec>, Error> {
    let mut constraints = Vec::with_capacity(entries.len());
    for (i, v) in entries.into_iter().enumerate() {
        let serde_json::Value::Object(mut map) = v else {
            return Err(scenario_err(
                origin,
                Some(format!("constraints[{i}]")),
                None,
                "a constraint must be a JSON object".into(),
            ));
        };
        let name = match map.remove("name") {
            Some(serde_json::Value::String(s)) if !s.is_empty() => s,
            _ => {
                return Err(scenario_err(
                    origin,
                    Some(format!("constraints[{i}]")),
                    Some("name".into()),
                    "every constraint needs a non-empty string name".into(),
                ));
            }
        };
        let ty = match map.remove("type") {
            Some(serde_json::Value::String(s)) => s,
            _ => {
                return Err(scenario_err(
                    origin,
                    Some(name),
                    Some("type".into()),
                    format!("missing or not a string; one of {}", TYPES.join(", ")),
                ));
            }
        };
        let active = match map.remove("active") {
            None => true,
            Some(serde_json::Value::Bool(b)) => b,
            Some(_) => {
                return Err(scenario_err(
                    origin,
                    Some(name),
                    Some("active".into()),
                    "must be true or false".into(),
                ));
            }
        };
        if constraints.iter().any(|c: &ConstraintSpec| c.name == name) {
            return Err(scenario_err(
                origin,
                Some(name),
                Some("name".into()),
                "two constraints have this name".into(),
            ));
        }
        let v = serde_json::Value::Object(map);
        let kind = match ty.as_str() {
            "follow" => ConstraintKind::Follow(parse_params(origin, &name, v)?),
            "damping" => ConstraintKind::Damping(parse_params(origin, &name, v)?),
            "joint_position" => ConstraintKind::JointPosition(parse_params(origin, &name, v)?),
            "stay_on_axis" => ConstraintKind::StayOnAxis(parse_params(origin, &name, v)?),
            "sensor_compliance" => {
                ConstraintKind::SensorCompliance(parse_params(origin, &name, v)?)
            }
            "joint_limits" => ConstraintKind::JointLimits(parse_params(origin, &name, v)?),
            "joint_velocity_limits" => {
                ConstraintKind::JointVelocityLimits(parse_params(origin, &name, v)?)
            }
            "plane" => ConstraintKind::Plane(parse_params(origin, &name, v)?),
            "cylinder" => ConstraintKind::Cylinder(parse_params(origin, &name, v)?),
            "mesh" => ConstraintKind::Mesh(parse_params(origin, &name, v)?),
            "rcm" => ConstraintKind::Rcm(parse_params(origin, &name, v)?),
            other => {
                return Err(scenario_err(
                    origin,
                    Some(name),
                    Some("type".into()),
                    format!("unknown type {other:?}; one of {}", TYPES.join(", ")),
                ));
            }
        };
        if let Err((field, message)) = check_ranges(&kind) {
            return Err(scenario_err(
                origin,
                Some(name),
                Some(field.into()),
                message,
            ));
        }
        constraints.push(ConstraintSpec { name, active, kind });
    }
    Ok(constraints)
}
