//! Scenario files: the robot's start, the tool, the operator's target or hand, and the fixtures, as JSON.
//!
//! The fixtures are listed the way sawConstraintController's JSON configuration lists them,
//! `{"constraints": [{"type": ..., "name": ..., "active": ..., ...params}]}`, each type with its own parameter
//! struct (unknown fields are errors). A malformed file is an [`Error::Scenario`] naming the fixture and the
//! field. The state every scenario gets:
//!
//! - joint state `"arm"`: the 7 Panda joints;
//! - kinematics `"flange"`: measured (forward kinematics every cycle); `"tool"`: the flange offset by
//!   `tool.offset` (translation, metres) and `tool.rpy` (radians);
//! - kinematics `"target"`: the operator's target, measured (the target path at time t, in the tool's
//!   initial orientation), when the scenario has a `target`;
//! - sensor `"force"`: 6 values (fx, fy, fz, 0, 0, 0) in the base frame: a spring of `hand.stiffness` between
//!   the operator's hand (a path) and the tool point, when the scenario has a `hand`.

use std::path::Path;

use serde::Deserialize;

use crate::Error;

/// The four shipped scenarios' names (the conflict one has a softened twin, run after it), in the order the
/// default run plays them.
pub const BUILTIN: [&str; 5] = [
    "teleoperation",
    "cooperative",
    "surgical",
    "conflict",
    "conflict-softened",
];

/// The JSON text of a shipped scenario.
pub fn builtin_text(name: &str) -> Option<&'static str> {
    Some(match name {
        "teleoperation" => include_str!("../../../examples/scenarios/teleoperation.json"),
        "cooperative" => include_str!("../../../examples/scenarios/cooperative.json"),
        "surgical" => include_str!("../../../examples/scenarios/surgical.json"),
        "conflict" => include_str!("../../../examples/scenarios/conflict.json"),
        "conflict-softened" => include_str!("../../../examples/scenarios/conflict-softened.json"),
        _ => return None,
    })
}

/// A scenario: the run's set-up and its fixtures.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Short name (used for output file names).
    pub name: String,
    /// One or two sentences: what it shows.
    pub description: String,
    /// Cycles of the default run.
    pub cycles: usize,
    /// Control period in seconds.
    pub dt: f64,
    /// What the optimizer's x means.
    pub mode: ModeSpec,
    /// Initial joint positions (radians).
    pub initial_q: Vec<f64>,
    /// The tool attached to the flange.
    pub tool: ToolSpec,
    /// The operator's target path for the tool point (kinematics "target").
    pub target: Option<PathSpec>,
    /// The operator's hand pushing the tool through a spring (sensor "force").
    pub hand: Option<HandSpec>,
    /// What the run must show (used by the tests and printed in the table).
    pub expect: Expect,
    /// Which plane of the base frame the path plot shows: "xy", "xz" or "yz".
    pub plot_plane: String,
    /// The fixtures, in the order they fill the tableau.
    pub constraints: Vec<ConstraintSpec>,
}

fn default_cycles() -> usize {
    3000
}
fn default_dt() -> f64 {
    0.001
}
fn default_plot_plane() -> String {
    "xz".into()
}

/// The units of x.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeSpec {
    /// x is the joint increment of the cycle.
    #[default]
    Increment,
    /// x is a joint velocity held for dt.
    Velocity,
}

/// The tool: a rigid offset of the flange.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToolSpec {
    /// Translation from the flange, in the flange frame (m).
    #[serde(default)]
    pub offset: [f64; 3],
    /// Roll, pitch, yaw from the flange (rad).
    #[serde(default)]
    pub rpy: [f64; 3],
}

/// A path through time: waypoints `[t, x, y, z]`, linear between them, held before the first and after the
/// last. Times must increase.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec {
    /// The waypoints `[t (s), x, y, z (m)]`.
    pub waypoints: Vec<[f64; 4]>,
}

impl PathSpec {
    /// The point at time t (no allocation).
    pub fn at(&self, t: f64) -> [f64; 3] {
        let w = &self.waypoints;
        if t <= w[0][0] {
            return [w[0][1], w[0][2], w[0][3]];
        }
        for k in 1..w.len() {
            if t <= w[k][0] {
                let s = (t - w[k - 1][0]) / (w[k][0] - w[k - 1][0]);
                return [0, 1, 2].map(|i| w[k - 1][i + 1] + s * (w[k][i + 1] - w[k - 1][i + 1]));
            }
        }
        let l = w[w.len() - 1];
        [l[1], l[2], l[3]]
    }
}

/// The operator's hand: a path, coupled to the tool point by a spring; the force sensor reads
/// f = stiffness (hand - p_tool), clipped to `max_force` in norm.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandSpec {
    /// The hand's path.
    pub path: PathSpec,
    /// Spring stiffness (N/m).
    pub stiffness: f64,
    /// Largest force the hand applies (N).
    #[serde(default = "default_max_force")]
    pub max_force: f64,
}

fn default_max_force() -> f64 {
    30.0
}

/// What a run must show.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expect {
    /// Largest tolerated boundary violation (m or rad): every boundary distance stays >= -this.
    #[serde(default = "default_violation")]
    pub max_violation: f64,
    /// Largest tracking error (m) while the target (or hand) has been admissible for `settle` seconds.
    #[serde(default)]
    pub tracking_tolerance: Option<f64>,
    /// Seconds the target must have been admissible before tracking is judged.
    #[serde(default = "default_settle")]
    pub settle: f64,
    /// The run must fail safe every cycle (an infeasible set of fixtures).
    #[serde(default)]
    pub infeasible: bool,
}

impl Default for Expect {
    fn default() -> Self {
        Expect {
            max_violation: default_violation(),
            tracking_tolerance: None,
            settle: default_settle(),
            infeasible: false,
        }
    }
}

fn default_violation() -> f64 {
    1e-3
}
fn default_settle() -> f64 {
    0.3
}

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

/// The raw file: constraints kept as JSON values until their type is known.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default = "default_cycles")]
    cycles: usize,
    #[serde(default = "default_dt")]
    dt: f64,
    #[serde(default)]
    mode: ModeSpec,
    initial_q: Vec<f64>,
    #[serde(default)]
    tool: ToolSpec,
    #[serde(default)]
    target: Option<PathSpec>,
    #[serde(default)]
    hand: Option<HandSpec>,
    #[serde(default)]
    expect: Expect,
    #[serde(default = "default_plot_plane")]
    plot_plane: String,
    constraints: Vec<serde_json::Value>,
}

fn scenario_err(
    scenario: &str,
    fixture: Option<String>,
    field: Option<String>,
    m: String,
) -> Error {
    Error::Scenario {
        scenario: scenario.to_string(),
        fixture,
        field,
        message: m,
    }
}

fn parse_params<T: serde::de::DeserializeOwned>(
    scenario: &str,
    fixture: &str,
    value: serde_json::Value,
) -> Result<T, Error> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner().to_string();
        // serde names the field itself for unknown and missing fields; the path names it otherwise.
        let field = field_of(&inner).or(if path == "." { None } else { Some(path) });
        scenario_err(scenario, Some(fixture.to_string()), field, inner)
    })
}

fn field_of(message: &str) -> Option<String> {
    for key in ["unknown field `", "missing field `"] {
        if let Some(i) = message.find(key) {
            let rest = &message[i + key.len()..];
            return rest.find('`').map(|j| rest[..j].to_string());
        }
    }
    None
}

impl Scenario {
    /// Parses a scenario from JSON text; `origin` names it in errors.
    pub fn from_json(text: &str, origin: &str) -> Result<Scenario, Error> {
        let mut de = serde_json::Deserializer::from_str(text);
        let raw: RawScenario = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner().to_string();
            let field = field_of(&inner).or(if path == "." { None } else { Some(path) });
            scenario_err(origin, None, field, inner)
        })?;
        let origin = raw.name.clone();
        let mut constraints = Vec::with_capacity(raw.constraints.len());
        for (i, v) in raw.constraints.into_iter().enumerate() {
            let serde_json::Value::Object(mut map) = v else {
                return Err(scenario_err(
                    &origin,
                    Some(format!("constraints[{i}]")),
                    None,
                    "a constraint must be a JSON object".into(),
                ));
            };
            let name = match map.remove("name") {
                Some(serde_json::Value::String(s)) if !s.is_empty() => s,
                _ => {
                    return Err(scenario_err(
                        &origin,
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
                        &origin,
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
                        &origin,
                        Some(name),
                        Some("active".into()),
                        "must be true or false".into(),
                    ));
                }
            };
            if constraints.iter().any(|c: &ConstraintSpec| c.name == name) {
                return Err(scenario_err(
                    &origin,
                    Some(name),
                    Some("name".into()),
                    "two constraints have this name".into(),
                ));
            }
            let v = serde_json::Value::Object(map);
            let kind = match ty.as_str() {
                "follow" => ConstraintKind::Follow(parse_params(&origin, &name, v)?),
                "damping" => ConstraintKind::Damping(parse_params(&origin, &name, v)?),
                "joint_position" => ConstraintKind::JointPosition(parse_params(&origin, &name, v)?),
                "stay_on_axis" => ConstraintKind::StayOnAxis(parse_params(&origin, &name, v)?),
                "sensor_compliance" => {
                    ConstraintKind::SensorCompliance(parse_params(&origin, &name, v)?)
                }
                "joint_limits" => ConstraintKind::JointLimits(parse_params(&origin, &name, v)?),
                "joint_velocity_limits" => {
                    ConstraintKind::JointVelocityLimits(parse_params(&origin, &name, v)?)
                }
                "plane" => ConstraintKind::Plane(parse_params(&origin, &name, v)?),
                "cylinder" => ConstraintKind::Cylinder(parse_params(&origin, &name, v)?),
                "mesh" => ConstraintKind::Mesh(parse_params(&origin, &name, v)?),
                "rcm" => ConstraintKind::Rcm(parse_params(&origin, &name, v)?),
                other => {
                    return Err(scenario_err(
                        &origin,
                        Some(name),
                        Some("type".into()),
                        format!("unknown type {other:?}; one of {}", TYPES.join(", ")),
                    ));
                }
            };
            constraints.push(ConstraintSpec { name, active, kind });
        }
        let s = Scenario {
            name: raw.name,
            description: raw.description,
            cycles: raw.cycles,
            dt: raw.dt,
            mode: raw.mode,
            initial_q: raw.initial_q,
            tool: raw.tool,
            target: raw.target,
            hand: raw.hand,
            expect: raw.expect,
            plot_plane: raw.plot_plane,
            constraints,
        };
        s.validate()?;
        Ok(s)
    }

    /// Loads a shipped scenario by name, or a file by path.
    pub fn load(name_or_file: &str) -> Result<Scenario, Error> {
        if let Some(text) = builtin_text(name_or_file) {
            return Scenario::from_json(text, name_or_file);
        }
        let path = Path::new(name_or_file);
        if !path.exists() {
            return Err(scenario_err(
                name_or_file,
                None,
                None,
                format!(
                    "no such file, and not a shipped scenario ({})",
                    BUILTIN.join(", ")
                ),
            ));
        }
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Scenario::from_json(&text, name_or_file)
    }

    /// Checks the ranges the types cannot express.
    fn validate(&self) -> Result<(), Error> {
        let err = |field: &str, m: &str| {
            Err(scenario_err(
                &self.name,
                None,
                Some(field.into()),
                m.to_string(),
            ))
        };
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return err("dt", "must be positive and finite");
        }
        if self.cycles == 0 {
            return err("cycles", "must be at least 1");
        }
        if !self.initial_q.iter().all(|v| v.is_finite()) {
            return err("initial_q", "must be finite");
        }
        let check_path = |p: &PathSpec, field: &str| {
            if p.waypoints.is_empty() {
                return err(field, "needs at least one waypoint");
            }
            if !p.waypoints.iter().flatten().all(|v| v.is_finite()) {
                return err(field, "waypoints must be finite");
            }
            if p.waypoints.windows(2).any(|w| w[1][0] <= w[0][0]) {
                return err(field, "waypoint times must increase");
            }
            Ok(())
        };
        if let Some(t) = &self.target {
            check_path(t, "target.waypoints")?;
        }
        if let Some(h) = &self.hand {
            check_path(&h.path, "hand.path.waypoints")?;
            if !(h.stiffness.is_finite() && h.stiffness > 0.0) {
                return err("hand.stiffness", "must be positive and finite");
            }
        }
        if !["xy", "xz", "yz"].contains(&self.plot_plane.as_str()) {
            return err("plot_plane", "one of xy, xz, yz");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = r#"{"name": "t", "initial_q": [0,0,0,-1,0,1,0],
        "target": {"waypoints": [[0, 0.5, 0, 0.5], [1, 0.5, 0.1, 0.5]]},
        "constraints": [
            {"type": "follow", "name": "track", "gain": 0.1},
            {"type": "plane", "name": "table", "active": false, "normal": [0,0,1], "point": [0,0,0.2]}
        ]}"#;

    #[test]
    fn parses_and_interpolates() {
        let s = Scenario::from_json(OK, "ok").unwrap();
        assert_eq!(s.constraints.len(), 2);
        assert!(!s.constraints[1].active);
        assert_eq!(s.constraints[1].kind.type_name(), "plane");
        let p = s.target.as_ref().unwrap().at(0.25);
        assert!((p[1] - 0.025).abs() < 1e-15);
        assert_eq!(s.target.as_ref().unwrap().at(5.0), [0.5, 0.1, 0.5]);
    }

    fn scenario_error(text: &str) -> (Option<String>, Option<String>, String) {
        match Scenario::from_json(text, "bad") {
            Err(Error::Scenario {
                fixture,
                field,
                message,
                ..
            }) => (fixture, field, message),
            other => panic!("expected a scenario error, got {other:?}"),
        }
    }

    #[test]
    fn errors_name_the_fixture_and_the_field() {
        let unknown = OK.replace("\"gain\": 0.1", "\"gian\": 0.1");
        let (fx, field, _) = scenario_error(&unknown);
        assert_eq!(fx.as_deref(), Some("track"));
        assert_eq!(field.as_deref(), Some("gian"));

        let missing = OK.replace("\"normal\": [0,0,1], ", "");
        let (fx, field, _) = scenario_error(&missing);
        assert_eq!(fx.as_deref(), Some("table"));
        assert_eq!(field.as_deref(), Some("normal"));

        let wrong_type = OK.replace("[0,0,0.2]", "[0,\"z\",0.2]");
        let (fx, field, m) = scenario_error(&wrong_type);
        assert_eq!(fx.as_deref(), Some("table"));
        assert_eq!(field.as_deref(), Some("point[1]"), "{m}");

        let bad_type = OK.replace("\"plane\"", "\"plank\"");
        let (fx, field, m) = scenario_error(&bad_type);
        assert_eq!(fx.as_deref(), Some("table"));
        assert_eq!(field.as_deref(), Some("type"));
        assert!(m.contains("plank"));

        let top = OK.replace("\"initial_q\"", "\"initial_qq\"");
        let (fx, field, _) = scenario_error(&top);
        assert_eq!(fx, None);
        assert_eq!(field.as_deref(), Some("initial_qq"));

        let dup = OK.replace("\"table\"", "\"track\"");
        let (fx, field, _) = scenario_error(&dup);
        assert_eq!(fx.as_deref(), Some("track"));
        assert_eq!(field.as_deref(), Some("name"));

        let times = OK.replace("[1, 0.5, 0.1, 0.5]", "[0, 0.5, 0.1, 0.5]");
        let (_, field, _) = scenario_error(&times);
        assert_eq!(field.as_deref(), Some("target.waypoints"));
    }

    #[test]
    fn error_message_reads_well() {
        let unknown = OK.replace("\"gain\": 0.1", "\"gian\": 0.1");
        let e = Scenario::from_json(&unknown, "bad")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("scenario t: fixture \"track\": field `gian`: unknown field"),
            "{e}"
        );
    }

    #[test]
    fn builtins_parse() {
        for name in BUILTIN {
            let s = Scenario::load(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(s.name, name);
            assert_eq!(s.initial_q.len(), 7);
        }
    }
}
