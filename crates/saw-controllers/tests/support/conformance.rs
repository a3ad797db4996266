//! What every library fixture must satisfy, and the macro [`fixture_conformance!`] that runs a fixture
//! through it (`tests/conformance.rs` runs all of them):
//! - **parameters validated**: each invalid parameter gives `Error::InvalidParameter` naming the fixture
//!   and that parameter;
//! - **velocity mode equals position mode**: the rows of the two modes are equal, the x coefficients of
//!   velocity mode being dt times those of increment mode (x = dq / dt), so both modes allow and prefer the
//!   same motions;
//! - **rows match finite differences** of the fixture's quantity: a damper row `a dq >= -k g(q)` has
//!   a = dg/dq = -(1/k) db/dq, a guidance row `C dq ~ k e(q)` has C = -(1/k) de/dq (the gap g of a region
//!   or limit, the error e of a guidance fixture, with gain k), checked column by column against central
//!   differences of the right-hand sides the fixture writes at neighbouring configurations;
//! - **reads declared**: a NaN in each state object the fixture reads fails its cycle in the controller,
//!   naming the fixture and the object.
//!
//! The scene: the 7-joint test arm at [`Q_HOME`] and [`Q_NEAR`], every Cartesian fixture on its flange, a
//! "target" frame on a one-joint "table" (for the fixtures that follow or are attached to another frame)
//! and a 6-axis sensor "ft". Every fixture is placed relative to the flange at the configuration checked
//! ([`Placement`]), well inside its damper regime (no recovery slack).

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use saw_controllers::fixtures::Damping;
use saw_controllers::{
    Controller, CycleStatus, Error, Fixture, JointState, Kinematics, Mode, SensorValue, State,
};

use super::arm::{ArmState, Q_HOME, arm_kinematics};
use super::tableau::{Filled, initialized_rows};

/// One object of the state, by kind and name.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Object {
    /// A NaN in the kinematics' frame (translation).
    Frame(&'static str),
    /// A NaN in the kinematics' Jacobian.
    Jacobian(&'static str),
    /// A NaN in the joint state's positions.
    Joints(&'static str),
    /// A NaN in the sensor's values.
    Sensor(&'static str),
}

/// Writes a NaN into `object`.
pub fn poison(s: &mut State, object: Object) {
    match object {
        Object::Frame(k) => {
            let id = s.kinematics_id(k).unwrap();
            s.kinematics_mut(id).frame.translation.vector.x = f64::NAN;
        }
        Object::Jacobian(k) => {
            let id = s.kinematics_id(k).unwrap();
            s.kinematics_mut(id).jacobian[(0, 0)] = f64::NAN;
        }
        Object::Joints(j) => {
            let id = s.joint_state_id(j).unwrap();
            s.joint_state_mut(id).positions[0] = f64::NAN;
        }
        Object::Sensor(name) => {
            let id = s.sensor_id(name).unwrap();
            s.sensor_mut(id).values[0] = f64::NAN;
        }
    }
}

/// True when `error` names `object` as the cycle's cause.
pub fn names(error: &Error, object: Object) -> bool {
    match (error, object) {
        (Error::NonFiniteKinematics(n), Object::Frame(k) | Object::Jacobian(k)) => &**n == k,
        (Error::NonFiniteJointState(n), Object::Joints(j)) => &**n == j,
        (Error::NonFiniteSensor(n), Object::Sensor(s)) => &**n == s,
        _ => false,
    }
}

/// The objects a flange fixture reads: the flange's frame and Jacobian, and the arm's joints behind them.
pub const FLANGE: &[Object] = &[
    Object::Frame("flange"),
    Object::Jacobian("flange"),
    Object::Joints("arm"),
];
/// The flange, and the target frame on the table.
pub const FLANGE_AND_TARGET: &[Object] = &[
    Object::Frame("flange"),
    Object::Jacobian("flange"),
    Object::Joints("arm"),
    Object::Frame("target"),
    Object::Jacobian("target"),
    Object::Joints("table"),
];
/// The flange and the sensor.
pub const FLANGE_AND_SENSOR: &[Object] = &[
    Object::Frame("flange"),
    Object::Jacobian("flange"),
    Object::Joints("arm"),
    Object::Sensor("ft"),
];
/// The arm's joints only.
pub const ARM: &[Object] = &[Object::Joints("arm")];

/// The geometry the fixtures are placed by: the flange at the configuration of the check (so that every
/// fixture keeps the same place relative to the flange at each configuration checked).
pub struct Placement {
    /// The flange's position.
    pub p: Vector3<f64>,
    /// The flange's orientation.
    pub rotation: UnitQuaternion<f64>,
    /// The flange's z axis in the base frame (the tool axis).
    pub axis: Vector3<f64>,
    /// A unit vector perpendicular to `axis`.
    pub across: Vector3<f64>,
    /// The target frame's pose (on the table), near the flange.
    pub target: Isometry3<f64>,
}

/// The placement with the arm at `q`.
pub fn placement(q: &[f64]) -> Placement {
    let (frame, _) = arm_kinematics(q);
    let axis = frame.rotation * Vector3::z();
    let across = frame.rotation * Vector3::x();
    let p = frame.translation.vector;
    Placement {
        p,
        rotation: frame.rotation,
        axis,
        across,
        target: Isometry3::from_parts(
            (p + Vector3::new(0.03, -0.02, -0.05)).into(),
            UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
        ),
    }
}

/// The scene's state with the arm at `q`: joint state "arm" with kinematics "flange", joint state "table"
/// with kinematics "target" (where the [`Placement`] at `placed` puts it), sensor "ft"; commanded velocities
/// zero.
pub fn state(placed: &[f64], q: &[f64]) -> State {
    let mut arm = ArmState::new(q);
    let s = &mut arm.state;
    s.add_joint_state(JointState::new("table", 1)).unwrap();
    let mut target = Kinematics::new("target", "table", 1);
    target.frame = placement(placed).target;
    target.jacobian[(0, 0)] = 1.0;
    s.add_kinematics(target).unwrap();
    let ft = s.add_sensor(SensorValue::new("ft", 6)).unwrap();
    s.sensor_mut(ft)
        .set_values(&[1.0, -0.5, 2.0, 0.1, 0.0, -0.1]);
    s.set_commanded_velocities(&[0.0; 7]);
    arm.state
}

/// A second configuration near [`Q_HOME`] for the finite-difference checks.
pub const Q_NEAR: [f64; 7] = [0.13, -0.37, 0.02, -1.96, 0.14, 1.62, 0.66];

/// Which rows of a fixture's block are checked: `(row, rows)` -> checked.
pub type RowSet = fn(usize, usize) -> bool;

/// What a fixture's rows are the derivative of.
#[derive(Debug, Clone, Copy)]
pub enum Quantity {
    /// Damper rows of a gap (region or limit) with gain k: a = -(1/k) db/dq, for the rows of A and E in
    /// the row set (`summed`: for the sum of those rows, the faces of a polygon turned with the point
    /// whose turn cancels only in their sum).
    Gap {
        gain: f64,
        tol: f64,
        rows: RowSet,
        summed: bool,
    },
    /// Guidance rows of an error with gain k: C = -(1/k) dd/dq.
    Error { gain: f64, tol: f64 },
    /// Rows whose right-hand side is no function of the configuration (a commanded velocity, a damping, a
    /// sensed force, a bound on the command): nothing to differentiate, and the reason.
    None(&'static str),
}

/// Damper rows of gain k, to rounding of the central differences.
pub fn gap(gain: f64) -> Quantity {
    Quantity::Gap {
        gain,
        tol: 1e-6,
        rows: |_, _| true,
        summed: false,
    }
}

/// Damper rows of gain k, of the rows in `rows` only (the others are not the derivative of their
/// right-hand side: the faces of a polygon turned with the point every cycle, a bound on the step).
pub fn gap_of_rows(gain: f64, rows: RowSet) -> Quantity {
    Quantity::Gap {
        gain,
        tol: 1e-6,
        rows,
        summed: false,
    }
}

/// Damper rows of gain k whose sum over `rows` (not each row) is the derivative of their right-hand sides'
/// sum: the faces at the vertex of a polygon turned with the point every cycle.
pub fn gap_of_row_sum(gain: f64, rows: RowSet) -> Quantity {
    Quantity::Gap {
        gain,
        tol: 1e-6,
        rows,
        summed: true,
    }
}

/// Guidance rows of gain k, to rounding of the central differences.
pub fn error(gain: f64) -> Quantity {
    Quantity::Error { gain, tol: 1e-6 }
}

/// Guidance rows of gain k whose rows are the error's derivative to first order in the error only (an
/// orientation error through the log map), to `tol`.
pub fn error_within(gain: f64, tol: f64) -> Quantity {
    Quantity::Error { gain, tol }
}

/// Asserts that `result` is `Error::InvalidParameter` naming `fixture` and `parameter`.
pub fn assert_invalid<T>(fixture: &str, parameter: &str, result: Result<T, Error>) {
    match result {
        Err(Error::InvalidParameter {
            fixture: f,
            parameter: p,
            ..
        }) if f == fixture && p == parameter => {}
        Err(e) => panic!("{fixture}, invalid {parameter}: the wrong error: {e:?}"),
        Ok(_) => panic!("{fixture}: an invalid {parameter} was accepted"),
    }
}

/// The rows of a freshly built fixture at `q`.
/// The rows at `q` of a fixture freshly built with the geometry at `placed`.
fn rows(
    build: &dyn Fn(&Placement) -> Box<dyn Fixture>,
    placed: &[f64],
    q: &[f64],
    mode: Mode,
    dt: f64,
) -> Filled {
    let mut f = build(&placement(placed));
    initialized_rows(f.as_mut(), &state(placed, q), mode, dt)
}

/// Asserts |a - b| <= tol (1 + |a|) elementwise, row by row.
fn assert_rows(a: &[Vec<f64>], b: &[Vec<f64>], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: row counts");
    for (i, (ra, rb)) in a.iter().zip(b).enumerate() {
        for (j, (x, y)) in ra.iter().zip(rb).enumerate() {
            assert!(
                (x - y).abs() <= tol * (1.0 + x.abs()),
                "{what}[{i}][{j}]: {x} vs {y}"
            );
        }
    }
}

/// Asserts that the rows of velocity mode are those of increment mode with the x coefficients times dt.
pub fn assert_modes_agree(name: &str, build: &dyn Fn(&Placement) -> Box<dyn Fixture>) {
    for dt in [0.01, 0.001] {
        for q in [Q_HOME, Q_NEAR] {
            let inc = rows(build, &q, &q, Mode::JointIncrement, dt);
            let vel = rows(build, &q, &q, Mode::JointVelocity, dt);
            let scaled = |m: &[Vec<f64>]| -> Vec<Vec<f64>> {
                m.iter()
                    .map(|r| r.iter().map(|v| v * dt).collect())
                    .collect()
            };
            let col = |v: &[f64]| -> Vec<Vec<f64>> { vec![v.to_vec()] };
            let tol = 1e-12;
            let what = |part: &str| format!("{name}, dt {dt}, {part}");
            assert_rows(&scaled(&inc.a), &vel.a, tol, &what("A x part"));
            assert_rows(&inc.a_slack, &vel.a_slack, tol, &what("A slack part"));
            assert_rows(&col(&inc.b), &col(&vel.b), tol, &what("b"));
            assert_rows(&scaled(&inc.e), &vel.e, tol, &what("E x part"));
            assert_rows(&col(&inc.f), &col(&vel.f), tol, &what("f"));
            assert_rows(&scaled(&inc.c), &vel.c, tol, &what("C x part"));
            assert_rows(&col(&inc.d), &col(&vel.d), tol, &what("d"));
            assert_eq!(inc.slack_costs, vel.slack_costs, "{name}: slack costs");
            assert_eq!(inc.slack_limits, vel.slack_limits, "{name}: slack limits");
        }
    }
}

/// Asserts that the fixture's rows are -(1/gain) times the central differences of its right-hand sides
/// (b and f for a gap, d for an error), at [`Q_HOME`] and [`Q_NEAR`], in increment mode. The derivative
/// must not vanish (the check would be empty) and no recovery slack may be in play (the scene keeps every
/// fixture in its damper regime, where the rows are the gap's gradient).
pub fn assert_rows_match_finite_differences(
    name: &str,
    build: &dyn Fn(&Placement) -> Box<dyn Fixture>,
    quantity: Quantity,
) {
    let (gain, tol, objective, selected, summed): (f64, f64, bool, RowSet, bool) = match quantity {
        Quantity::Gap {
            gain,
            tol,
            rows,
            summed,
        } => (gain, tol, false, rows, summed),
        Quantity::Error { gain, tol } => (gain, tol, true, |_, _| true, false),
        Quantity::None(why) => {
            // Nothing to differentiate: the right-hand side must indeed not depend on q.
            let a = rows(build, &Q_HOME, &Q_HOME, Mode::JointIncrement, 0.01);
            let b = rows(build, &Q_HOME, &Q_NEAR, Mode::JointIncrement, 0.01);
            for (x, y) in [(&a.b, &b.b), (&a.f, &b.f), (&a.d, &b.d)] {
                assert_eq!(x, y, "{name}: its right-hand side moves with q, yet: {why}");
            }
            return;
        }
    };
    let (dt, h) = (0.01, 1e-6);
    let mut largest: f64 = 0.0;
    for q in [Q_HOME, Q_NEAR] {
        let at = rows(build, &q, &q, Mode::JointIncrement, dt);
        assert!(
            at.slack_costs.is_empty(),
            "{name}: a slack in the conformance scene (inside the margin band?)"
        );
        let rhs = |f: &Filled| -> Vec<f64> {
            if objective {
                f.d.clone()
            } else {
                f.b.iter().chain(&f.f).copied().collect()
            }
        };
        let coefficients: Vec<Vec<f64>> = if objective {
            at.c.clone()
        } else {
            at.a.iter().chain(&at.e).cloned().collect()
        };
        assert!(!coefficients.is_empty(), "{name}: no rows");
        let mut fd = vec![vec![0.0; 7]; coefficients.len()];
        for j in 0..7 {
            let (mut qp, mut qm) = (q, q);
            qp[j] += h;
            qm[j] -= h;
            let (rp, rm) = (
                rhs(&rows(build, &q, &qp, Mode::JointIncrement, dt)),
                rhs(&rows(build, &q, &qm, Mode::JointIncrement, dt)),
            );
            assert_eq!(
                rp.len(),
                fd.len(),
                "{name}: the row count changes along q[{j}]"
            );
            assert_eq!(
                rm.len(),
                fd.len(),
                "{name}: the row count changes along q[{j}]"
            );
            for i in 0..fd.len() {
                fd[i][j] = -(rp[i] - rm[i]) / (2.0 * h) / gain;
            }
        }
        let n = coefficients.len();
        let keep = |m: Vec<Vec<f64>>| -> Vec<Vec<f64>> {
            m.into_iter()
                .enumerate()
                .filter(|&(i, _)| selected(i, n))
                .map(|(_, r)| r)
                .collect()
        };
        let sum = |m: Vec<Vec<f64>>| -> Vec<Vec<f64>> {
            if summed {
                vec![m.iter().fold(vec![0.0; 7], |acc, r| {
                    acc.iter().zip(r).map(|(a, b)| a + b).collect()
                })]
            } else {
                m
            }
        };
        let (coefficients, fd) = (keep(coefficients), keep(fd));
        assert!(!coefficients.is_empty(), "{name}: no row selected");
        let (coefficients, fd) = (sum(coefficients), sum(fd));
        largest = fd.iter().flatten().fold(largest, |m, v| m.max(v.abs()));
        let what = format!("{name} at {q:?}: rows vs -(1/k) d(rhs)/dq");
        assert_rows(&coefficients, &fd, tol, &what);
    }
    assert!(largest > 1e-3, "{name}: the quantity does not vary with q");
}

/// How one controller cycle ended.
fn outcome(name: &str, fixture: Box<dyn Fixture>, object: Option<Object>) -> Result<(), String> {
    let mut s = state(&Q_HOME, &Q_HOME);
    let mut ctl = Controller::new(7, Mode::JointVelocity, s.clone());
    ctl.add("damping", Damping::new(7, 0.1).unwrap()).unwrap();
    ctl.add(name, fixture).unwrap();
    if let Some(o) = object {
        poison(&mut s, o);
    }
    *ctl.state_mut() = s;
    match ctl.step(1e-3).outcome() {
        CycleStatus::Ok => Ok(()),
        CycleStatus::FixtureFailed { fixture, error }
            if fixture.to_string() == name && object.is_some_and(|o| names(error, o)) =>
        {
            Err(String::from("named"))
        }
        other => Err(other.to_string()),
    }
}

/// Asserts that the fixture's cycle is OK in the scene, and that a NaN in each object it reads fails the
/// cycle naming the fixture and the object.
pub fn assert_reads_declared(
    name: &str,
    build: &dyn Fn(&Placement) -> Box<dyn Fixture>,
    reads: &[Object],
) {
    let h = placement(&Q_HOME);
    assert_eq!(
        outcome(name, build(&h), None),
        Ok(()),
        "{name}: the clean cycle"
    );
    for &object in reads {
        assert_eq!(
            outcome(name, build(&h), Some(object)),
            Err(String::from("named")),
            "{name}: NaN in {object:?}"
        );
    }
}

/// The fixture types `fixtures/mod.rs` re-exports from its guidance, regions and limits folders: the
/// CamelCase names of its `pub use` lines, less the types that are not fixtures (each of which must be
/// re-exported, so that this list stays current).
pub fn reexported_fixtures(mod_rs: &str) -> Vec<String> {
    const NOT_FIXTURES: [&str; 4] = ["CartesianRows", "CylinderSide", "RcmMode", "SphereSide"];
    let mut names = Vec::new();
    for statement in mod_rs.split(';') {
        let s = statement.trim();
        let Some(path) = [
            "pub use guidance::",
            "pub use regions::",
            "pub use limits::",
        ]
        .iter()
        .find_map(|p| s.strip_prefix(p)) else {
            continue;
        };
        let items = path.rsplit("::").next().unwrap();
        for item in items.trim_matches(|c| c == '{' || c == '}').split(',') {
            let item = item.trim();
            let camel = item.starts_with(|c: char| c.is_ascii_uppercase())
                && item.chars().any(|c| c.is_ascii_lowercase());
            if camel {
                names.push(item.to_string());
            }
        }
    }
    for t in NOT_FIXTURES {
        assert!(names.iter().any(|n| n == t), "{t} is no longer re-exported");
    }
    names.retain(|n| !NOT_FIXTURES.contains(&n.as_str()));
    names.sort();
    names
}

/// Runs each listed fixture through the conformance checks: one test module per fixture with the tests
/// `parameters_are_validated`, `velocity_mode_equals_position_mode`, `rows_match_finite_differences` and
/// `reads_are_declared`, and the constant `CONFORMING` listing the fixtures' type names.
///
/// ```ignore
/// fixture_conformance! {
///     plane: Plane {
///         build: |h| Plane::new("flange", h.axis, h.p - 0.1 * h.axis).unwrap(),
///         invalid: { "normal" => Plane::new("flange", Vector3::zeros(), Vector3::zeros()) },
///         rows: gap(1.0),
///         reads: FLANGE,
///     }
/// }
/// ```
macro_rules! fixture_conformance {
    ($(
        $module:ident : $ty:ident {
            build: |$placement:pat_param| $build:expr,
            invalid: { $( $parameter:literal => $bad:expr ),* $(,)? },
            rows: $rows:expr,
            reads: $reads:expr $(,)?
        }
    )*) => {
        /// The fixtures run through the conformance checks, by type name.
        pub const CONFORMING: &[&str] = &[$(stringify!($ty)),*];
        $(
            mod $module {
                use super::*;
                use $crate::support::conformance as conformance;

                fn build($placement: &conformance::Placement) -> Box<dyn saw_controllers::Fixture> {
                    let fixture: $ty = $build;
                    Box::new(fixture)
                }

                #[test]
                fn parameters_are_validated() {
                    $( conformance::assert_invalid(stringify!($ty), $parameter, $bad); )*
                }

                #[test]
                fn velocity_mode_equals_position_mode() {
                    conformance::assert_modes_agree(stringify!($ty), &build);
                }

                #[test]
                fn rows_match_finite_differences() {
                    conformance::assert_rows_match_finite_differences(stringify!($ty), &build, $rows);
                }

                #[test]
                fn reads_are_declared() {
                    conformance::assert_reads_declared(stringify!($ty), &build, $reads);
                }
            }
        )*
    };
}
#[allow(unused_imports)]
pub(crate) use fixture_conformance;
