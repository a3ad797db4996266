//! Every library fixture declares what it reads: a NaN in each state object it uses (its kinematics'
//! frame or Jacobian, the joint state behind them, its joint state, its sensor, its reference frame) fails
//! the cycle safely, naming that fixture and that object, before the fixture fills its rows; a NaN in an
//! object it does not use leaves its cycle OK. (On a 3-joint point state; `conformance.rs` checks the reads
//! of every fixture on the 7-joint arm.)
mod support;

use support::conformance::{Object, names, poison};

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use saw_controllers::fixtures::{
    CartesianLimits, CartesianRows, CartesianVelocity, Cone, Cylinder, Damping, FixOrientation,
    Follow, JointAccelerationLimits, JointLimits, JointPosition, JointVelocity,
    JointVelocityLimits, MeshForbiddenRegion, Plane, Polytope, Rcm, SensorCompliance, Sphere,
    StayOnAxis,
};
use saw_controllers::{
    Controller, CycleStatus, Fixture, JointState, Kinematics, Mode, SensorValue, State,
};

/// Joints of the arm (= optimizer variables).
const N: usize = 3;

/// The tool point.
fn p0() -> Vector3<f64> {
    Vector3::new(0.3, 0.0, 0.4)
}

/// Every object of the test state.
const ALL: [Object; 11] = [
    Object::Frame("tool"),
    Object::Jacobian("tool"),
    Object::Frame("target"),
    Object::Jacobian("target"),
    Object::Joints("arm"),
    Object::Joints("table"),
    Object::Sensor("ft"),
    Object::Frame("other_tool"),
    Object::Jacobian("other_tool"),
    Object::Joints("other_arm"),
    Object::Sensor("other_sensor"),
];

/// The state: arm (3 joints) with the tool, a table (1 joint) carrying the target frame, a force sensor,
/// and objects no fixture under test uses (another arm with its tool, another sensor).
fn state() -> State {
    let mut s = State::new();
    s.add_joint_state(JointState::new("arm", N)).unwrap();
    s.add_joint_state(JointState::new("table", 1)).unwrap();
    s.add_joint_state(JointState::new("other_arm", N)).unwrap();
    let mut tool = Kinematics::new("tool", "arm", N);
    tool.frame = Isometry3::translation(p0().x, p0().y, p0().z);
    // A full-rank Jacobian: linear rows the identity, angular rows a permutation.
    for j in 0..N {
        tool.jacobian[(j, j)] = 1.0;
        tool.jacobian[(3 + (j + 1) % 3, j)] = 1.0;
    }
    let mut other = tool.clone();
    other.name = "other_tool".into();
    other.joint_state = "other_arm".into();
    let target = Kinematics::new("target", "table", 1);
    s.add_kinematics(tool).unwrap();
    s.add_kinematics(target).unwrap();
    s.add_kinematics(other).unwrap();
    s.add_sensor(SensorValue::new("ft", 6)).unwrap();
    s.add_sensor(SensorValue::new("other_sensor", 6)).unwrap();
    s
}

/// A fixture under test and the objects it uses. A kinematics' joint state is used with it.
struct Case {
    name: &'static str,
    fixture: Box<dyn Fixture>,
    uses: &'static [Object],
}

fn case(name: &'static str, fixture: impl Fixture + 'static, uses: &'static [Object]) -> Case {
    Case {
        name,
        fixture: Box::new(fixture),
        uses,
    }
}

const TOOL: &[Object] = &[
    Object::Frame("tool"),
    Object::Jacobian("tool"),
    Object::Joints("arm"),
];
const TOOL_AND_TARGET: &[Object] = &[
    Object::Frame("tool"),
    Object::Jacobian("tool"),
    Object::Joints("arm"),
    Object::Frame("target"),
    Object::Jacobian("target"),
    Object::Joints("table"),
];
const TOOL_AND_SENSOR: &[Object] = &[
    Object::Frame("tool"),
    Object::Jacobian("tool"),
    Object::Joints("arm"),
    Object::Sensor("ft"),
];
const ARM: &[Object] = &[Object::Joints("arm")];

/// The 19 library fixtures, each placed so that its cycle is OK in the unpoisoned state.
fn cases() -> Vec<Case> {
    let p = p0();
    let z = Vector3::z();
    let limits = [-2.0; N];
    let upper = [2.0; N];
    vec![
        // Guidance.
        case(
            "CartesianVelocity",
            CartesianVelocity::new("tool", CartesianRows::Full),
            TOOL,
        ),
        case(
            "Damping",
            Damping::for_joint_state("arm", 0.1).unwrap(),
            ARM,
        ),
        case(
            "FixOrientation",
            FixOrientation::new("tool", UnitQuaternion::identity()).unwrap(),
            TOOL,
        ),
        case(
            "Follow",
            Follow::to_kinematics("tool", "target", CartesianRows::Linear),
            TOOL_AND_TARGET,
        ),
        case(
            "JointPosition",
            JointPosition::new("arm", &[0.1; N]).unwrap(),
            ARM,
        ),
        case(
            "JointVelocity",
            JointVelocity::new("arm", &[0.1; N]).unwrap(),
            ARM,
        ),
        case(
            "SensorCompliance",
            SensorCompliance::new("tool", "ft", CartesianRows::Full, &[0.01; 6]).unwrap(),
            TOOL_AND_SENSOR,
        ),
        case("StayOnAxis", StayOnAxis::new("tool", p, z).unwrap(), TOOL),
        // Regions and limits.
        case(
            "CartesianLimits",
            CartesianLimits::new("tool")
                .with_position_box(p - Vector3::repeat(0.5), p + Vector3::repeat(0.5))
                .unwrap(),
            TOOL,
        ),
        case("Cone", Cone::new("tool", z, z, 0.5).unwrap(), TOOL),
        case(
            "Cylinder",
            Cylinder::inside("tool", p, z, 0.1, 8).unwrap(),
            TOOL,
        ),
        case(
            "JointAccelerationLimits",
            JointAccelerationLimits::new("arm", &[10.0; N], &limits, &upper).unwrap(),
            ARM,
        ),
        case(
            "JointLimits",
            JointLimits::new("arm", &limits, &upper).unwrap(),
            ARM,
        ),
        case(
            "JointVelocityLimits",
            JointVelocityLimits::new("arm", &[1.0; N]).unwrap(),
            ARM,
        ),
        case(
            "MeshForbiddenRegion",
            MeshForbiddenRegion::cuboid("tool", p + Vector3::x(), Vector3::repeat(0.1), 0.2)
                .unwrap(),
            TOOL,
        ),
        case(
            "Plane",
            Plane::attached("tool", "target", z, Vector3::zeros()).unwrap(),
            TOOL_AND_TARGET,
        ),
        case(
            "Polytope",
            Polytope::aabb("tool", p - Vector3::repeat(0.5), p + Vector3::repeat(0.5)).unwrap(),
            TOOL,
        ),
        case(
            "Rcm",
            Rcm::new("tool", z, p + 0.1 * z, 8, 0.01).unwrap(),
            TOOL,
        ),
        case("Sphere", Sphere::inside("tool", p, 0.5).unwrap(), TOOL),
    ]
}

/// How a cycle ended: OK, or the failing fixture, whether the error names the poisoned object, and the
/// outcome's text.
enum Outcome {
    Ok,
    Failed {
        fixture: String,
        names_object: bool,
        text: String,
    },
}

/// A controller with the fixture under test (named after it) and a damping that reads nothing, so that
/// the problem is well posed whatever the fixture writes; the state poisoned at `object` (if any).
fn run(c: Case, object: Option<Object>) -> Outcome {
    let mut s = state();
    let mut ctl = Controller::new(N, Mode::JointVelocity, s.clone());
    ctl.add("damping", Damping::new(N, 0.1).unwrap()).unwrap();
    ctl.add(c.name, c.fixture).unwrap();
    if let Some(o) = object {
        poison(&mut s, o);
    }
    *ctl.state_mut() = s;
    let outcome = ctl.step(1e-3).outcome();
    match outcome {
        CycleStatus::Ok => Outcome::Ok,
        CycleStatus::FixtureFailed { fixture, error } => Outcome::Failed {
            fixture: fixture.to_string(),
            names_object: object.is_some_and(|o| names(error, o)),
            text: outcome.to_string(),
        },
        other => Outcome::Failed {
            fixture: String::new(),
            names_object: false,
            text: other.to_string(),
        },
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Outcome::Ok => f.write_str("ok"),
            Outcome::Failed { text, .. } => f.write_str(text),
        }
    }
}

#[test]
fn there_are_nineteen_library_fixtures() {
    assert_eq!(cases().len(), 19);
}

#[test]
fn every_fixture_cycles_ok_in_a_finite_state() {
    for c in cases() {
        let name = c.name;
        let outcome = run(c, None);
        assert!(matches!(outcome, Outcome::Ok), "{name}: {outcome}");
    }
}

#[test]
fn a_nan_in_an_object_a_fixture_uses_fails_it_naming_the_object() {
    let mut failures = Vec::new();
    for object in ALL {
        for c in cases() {
            let name = c.name;
            if !c.uses.contains(&object) {
                continue;
            }
            let outcome = run(c, Some(object));
            let ok = match &outcome {
                Outcome::Failed {
                    fixture,
                    names_object,
                    ..
                } => fixture == name && *names_object,
                Outcome::Ok => false,
            };
            if !ok {
                failures.push(format!("{name}, NaN in {object:?}: {outcome}"));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_nan_in_an_object_a_fixture_does_not_use_leaves_it_ok() {
    let mut failures = Vec::new();
    for object in ALL {
        for c in cases() {
            let name = c.name;
            if c.uses.contains(&object) {
                continue;
            }
            let outcome = run(c, Some(object));
            if !matches!(outcome, Outcome::Ok) {
                failures.push(format!("{name}, NaN in {object:?}: {outcome}"));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_state_is_finite_to_begin_with() {
    let s = state();
    assert!(s.all_kinematics().iter().all(Kinematics::is_finite));
    assert!(s.all_joint_states().iter().all(JointState::is_finite));
    assert!(s.all_sensors().iter().all(SensorValue::is_finite));
}
