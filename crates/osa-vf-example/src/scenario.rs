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

mod constraints;

pub use constraints::{
    ConstraintKind, ConstraintSpec, CylinderParams, DampingParams, FollowParams, JointLimitsParams,
    JointPositionParams, JointVelocityLimitsParams, MeshParams, PlaneParams, RcmParams,
    SensorComplianceParams, SlackSpec, StayOnAxisParams, TYPES,
};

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

/// The most cycles a run may have (file or `--cycles`): a run keeps one record per cycle for its report,
/// plot and log, so the limit bounds its memory (a few hundred bytes a cycle); 10^6 cycles are 1000 s at
/// 1 ms.
pub const MAX_CYCLES: usize = 1_000_000;

/// The shortest control period a scenario may have (s): a microsecond, far below any real cycle, and far
/// above periods whose inverse is no number.
pub const MIN_DT: f64 = 1e-6;
/// The longest control period a scenario may have (s).
pub const MAX_DT: f64 = 1.0;

/// How far from the base (m, in each coordinate) a target or hand waypoint may lie: the Panda reaches
/// under a metre, so a waypoint farther than this is a typing error, refused before it reaches the solver.
pub const MAX_WAYPOINT_DISTANCE: f64 = 10.0;

/// The longest scenario name.
pub const MAX_NAME_LEN: usize = 64;

/// A scenario's name names its output files (`NAME.csv`, `NAME.svg` in the output folder), so it must be a
/// plain file name: 1 to [`MAX_NAME_LEN`] characters among letters, digits, `-`, `_` and `.`, not starting
/// with `.` (no path, no hidden file).
pub fn check_name(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("must not be empty (it names the output files)".into());
    }
    if name.chars().count() > MAX_NAME_LEN {
        return Err(format!("at most {MAX_NAME_LEN} characters"));
    }
    if name.starts_with('.') {
        return Err(format!(
            "{name:?} starts with '.' (a hidden file or a path)"
        ));
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.')))
    {
        return Err(format!(
            "{name:?} holds {c:?}: a name is a file name, of letters, digits, '-', '_' and '.'"
        ));
    }
    Ok(())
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
    /// Parses a scenario from JSON text; `origin` names it in errors. A leading byte-order mark is
    /// skipped.
    pub fn from_json(text: &str, origin: &str) -> Result<Scenario, Error> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut de = serde_json::Deserializer::from_str(text);
        let raw: RawScenario = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner().to_string();
            let field = field_of(&inner).or(if path == "." { None } else { Some(path) });
            scenario_err(origin, None, field, inner)
        })?;
        check_name(&raw.name).map_err(|m| scenario_err(origin, None, Some("name".into()), m))?;
        let constraints = constraints::parse_constraints(&raw.name, raw.constraints)?;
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

    /// Checks the ranges the types cannot express (the fixtures' own parameters are checked when the
    /// library builds them; see [`crate::build`]).
    fn validate(&self) -> Result<(), Error> {
        let err = |field: &str, m: &str| {
            Err(scenario_err(
                &self.name,
                None,
                Some(field.into()),
                m.to_string(),
            ))
        };
        if !(MIN_DT..=MAX_DT).contains(&self.dt) {
            return err(
                "dt",
                &format!(
                    "{} s: must be in [{MIN_DT}, {MAX_DT}] s",
                    crate::report::short(self.dt)
                ),
            );
        }
        if self.cycles == 0 {
            return err("cycles", "must be at least 1");
        }
        if self.cycles > MAX_CYCLES {
            return err(
                "cycles",
                &format!("at most {MAX_CYCLES} (a run keeps every cycle's record)"),
            );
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
            if let Some(w) = p
                .waypoints
                .iter()
                .find(|w| w[1..].iter().any(|c| c.abs() > MAX_WAYPOINT_DISTANCE))
            {
                return err(
                    field,
                    &format!(
                        "the waypoint at t = {} lies more than {MAX_WAYPOINT_DISTANCE} m from the base",
                        crate::report::short(w[0])
                    ),
                );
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
            if !(h.max_force.is_finite() && h.max_force >= 0.0) {
                return err("hand.max_force", "must be finite and >= 0");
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
    fn type_errors_name_the_key_and_give_the_position_once() {
        let bad = OK.replace("[0,0,0,-1,0,1,0]", "\"abc\"");
        let e = Scenario::from_json(&bad, "bad").unwrap_err().to_string();
        assert!(e.contains("field `initial_q`"), "{e}");
        assert_eq!(e.matches("line").count(), 1, "{e}");
        assert!(crate::fuzzing::check_message(&e).is_ok(), "{e}");
    }

    #[test]
    fn a_byte_order_mark_is_accepted() {
        let s = Scenario::from_json(&format!("\u{feff}{OK}"), "bom").unwrap();
        assert_eq!(s.name, "t");
    }

    #[test]
    fn a_zero_velocity_scale_is_reported_as_scale() {
        let text = OK.replace(
            "\"constraints\": [",
            "\"constraints\": [{\"type\": \"joint_velocity_limits\", \"name\": \"speed\", \"scale\": 0},",
        );
        let (fx, field, m) = scenario_error(&text);
        assert_eq!(fx.as_deref(), Some("speed"));
        assert_eq!(field.as_deref(), Some("scale"), "{m}");
    }

    #[test]
    fn numbers_in_messages_are_short() {
        let text = OK.replace(
            "\"constraints\": [",
            "\"constraints\": [{\"type\": \"joint_velocity_limits\", \"name\": \"speed\", \"scale\": -1e308},",
        );
        let e = Scenario::from_json(&text, "bad").unwrap_err().to_string();
        assert!(e.contains("-1e308"), "{e}");
        assert_eq!(crate::report::short(1e308), "1e308");
        assert_eq!(crate::report::short(0.05), "0.05");
        assert_eq!(crate::report::short(-0.0), "0");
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
