//! Blocked recoveries: a fixture inside its margin band whose push-out the other hard rows refuse is held
//! (status OK, never deeper), and the report says so, naming the fixtures that hold each other.
mod support;

use support::point_robot::point_state;

use nalgebra::{DMatrix, DVector, Vector3};
use nmr_control_optimizer::{Block, BlockSize};
use saw_controllers::fixtures::JointVelocityLimits;
use saw_controllers::fixtures::{Damping, Plane};
use saw_controllers::{
    BLOCKED_RECOVERY_TOLERANCE, ConstantFixture, Context, Controller, CycleStatus, Error, Fixture,
    Mode, Reads, State, VfData, VfDataPiece,
};

#[global_allocator]
static GLOBAL: support::counting::Counting = support::counting::Counting;

/// A point robot at z between a floor z >= 0.52 and a ceiling z <= 0.46, with damping and speed limits.
fn between_planes(z: f64, mode: Mode) -> Controller {
    let p = Vector3::new(0.3, 0.0, z);
    let mut c = Controller::new(3, mode, point_state(p));
    c.add("damping", Damping::new(3, 0.01).unwrap()).unwrap();
    c.add(
        "floor",
        Plane::new("p", Vector3::z(), Vector3::new(0.0, 0.0, 0.52)).unwrap(),
    )
    .unwrap();
    c.add(
        "ceiling",
        Plane::new("p", -Vector3::z(), Vector3::new(0.0, 0.0, 0.46)).unwrap(),
    )
    .unwrap();
    c.add("speed", JointVelocityLimits::new("xyz", &[0.5; 3]).unwrap())
        .unwrap();
    c
}

/// Moves the point robot by the command's increments.
fn apply(c: &mut Controller, p: &mut Vector3<f64>) {
    let dq: Vec<f64> = c.command().joint_increments().collect();
    *p += Vector3::new(dq[0], dq[1], dq[2]);
    *c.state_mut() = point_state(*p);
}

#[test]
fn two_planes_holding_each_other_are_named_with_status_ok() {
    for (mode, dt) in [(Mode::JointIncrement, 0.001), (Mode::JointVelocity, 0.02)] {
        let mut p = Vector3::new(0.3, 0.0, 0.49);
        let mut c = between_planes(p.z, mode);
        for k in 0..50 {
            c.step(dt);
            let cmd = c.command();
            assert!(
                cmd.outcome().is_ok(),
                "{mode:?} cycle {k}: {}",
                cmd.outcome()
            );
            assert!(cmd.x().iter().all(|v| v.abs() < 1e-9), "{:?}", cmd.x());
            let r = cmd.report();
            let blocked: Vec<&str> = r.blocked_recoveries().iter().map(|b| &*b.fixture).collect();
            assert_eq!(blocked, ["floor", "ceiling"], "{mode:?} cycle {k}");
            for b in r.blocked_recoveries() {
                assert_eq!(b.limit, 1.0);
                assert!(b.value >= 1.0 - BLOCKED_RECOVERY_TOLERANCE, "{b:?}");
                assert_eq!(c.placement(&b.fixture).unwrap().slacks.end - 1, b.slack);
            }
            // The push-outs made hard contradict: the certificate names both planes and nothing else.
            let named: Vec<&str> = r.fixtures().collect();
            assert!(r.names("floor") && r.names("ceiling"), "{named:?}");
            assert!(!r.names("damping") && !r.names("speed"), "{named:?}");
            assert_eq!(
                r.to_string(),
                format!(
                    "conflicting fixtures: {}; blocked recoveries: floor, ceiling",
                    named.join(", ")
                )
            );
            apply(&mut c, &mut p);
            assert!((p.z - 0.49).abs() < 1e-9, "{mode:?} cycle {k}: z {}", p.z);
        }
    }
}

#[test]
fn a_recovery_the_other_rows_allow_is_not_reported() {
    let dt = 0.001;
    let mut p = Vector3::new(0.3, 0.0, 0.51);
    let mut c = Controller::new(3, Mode::JointIncrement, point_state(p));
    c.add("damping", Damping::new(3, 0.01).unwrap()).unwrap();
    c.add(
        "floor",
        Plane::new("p", Vector3::z(), Vector3::new(0.0, 0.0, 0.52)).unwrap(),
    )
    .unwrap();
    c.add("speed", JointVelocityLimits::new("xyz", &[0.5; 3]).unwrap())
        .unwrap();
    for k in 0..10 {
        let cmd = c.step(dt);
        assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
        assert!(cmd.report().is_empty(), "cycle {k}: {}", cmd.report());
        // The push-out is granted: 0.02 m/s.
        let dz = cmd.joint_increments().nth(2).unwrap();
        assert!((dz - 0.02 * dt).abs() < 1e-9, "cycle {k}: dz {dz}");
        apply(&mut c, &mut p);
    }
}

/// A hard row that pins the robot: x = 0.
fn clamp() -> ConstantFixture {
    let piece = VfDataPiece::new()
        .with_equality(DMatrix::identity(3, 3), DVector::zeros(3))
        .unwrap();
    ConstantFixture::new(VfData::new("clamp").with_piece(piece))
}

#[test]
fn one_blocked_recovery_is_listed_without_a_second_solve() {
    let p = Vector3::new(0.3, 0.0, 0.51);
    let mut c = Controller::new(3, Mode::JointIncrement, point_state(p));
    c.add(
        "floor",
        Plane::new("p", Vector3::z(), Vector3::new(0.0, 0.0, 0.52)).unwrap(),
    )
    .unwrap();
    c.add("clamp", clamp()).unwrap();
    c.step(0.001);
    let cmd = c.command();
    assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
    let r = cmd.report();
    assert!(r.is_blocked("floor") && !r.is_blocked("clamp"));
    assert_eq!(r.blocked_recoveries().len(), 1);
    // One blocked recovery is not a conflict between fixtures: no certificate, and the optimizer still
    // holds the cycle's own (optimal) solution.
    assert!(r.conflicts().is_empty());
    assert!(c.optimizer().solution().status.is_optimal());
    assert_eq!(r.to_string(), "blocked recoveries: floor");
}

#[test]
fn a_partly_granted_push_out_is_not_blocked() {
    // The floor wants 20 µm this cycle; a cap of 5 µm on the step grants a quarter of it.
    let p = Vector3::new(0.3, 0.0, 0.51);
    let mut c = Controller::new(3, Mode::JointIncrement, point_state(p));
    c.add(
        "floor",
        Plane::new("p", Vector3::z(), Vector3::new(0.0, 0.0, 0.52)).unwrap(),
    )
    .unwrap();
    let cap = VfDataPiece::new()
        .with_inequality(
            DMatrix::from_row_slice(1, 3, &[0.0, 0.0, -1.0]),
            DVector::from_vec(vec![-5e-6]),
        )
        .unwrap();
    c.add(
        "cap",
        ConstantFixture::new(VfData::new("cap").with_piece(cap)).stated_in_increments(),
    )
    .unwrap();
    let cmd = c.step(0.001);
    assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
    assert!((cmd.x()[2] - 5e-6).abs() < 1e-12, "{:?}", cmd.x());
    assert!(cmd.report().is_empty(), "{}", cmd.report());
}

/// A fixture whose `recovery_slack` names a slack beyond its block.
struct BadRecovery;

impl Fixture for BadRecovery {
    fn initialize(&mut self, _state: &State) -> Result<(), Error> {
        Ok(())
    }
    fn size(&self, _state: &State) -> BlockSize {
        BlockSize::inequality(1).with_slacks(1)
    }
    fn update_data(&mut self, _ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        block.set_slack(0, 1.0, 1.0);
        Ok(())
    }
    fn reads(&self) -> Reads<'_> {
        Reads::NOTHING
    }
    fn recovery_slack(&self, _size: BlockSize) -> Option<usize> {
        Some(3)
    }
}

#[test]
fn a_recovery_slack_beyond_the_block_fails_the_cycle_naming_the_fixture() {
    let mut c = Controller::new(3, Mode::JointIncrement, point_state(Vector3::zeros()));
    c.add("bad", BadRecovery).unwrap();
    let cmd = c.step(0.001);
    assert!(cmd.is_safe_stop() && cmd.x() == [0.0; 3]);
    assert_eq!(cmd.outcome().failed_fixture(), Some("bad"));
    assert!(matches!(
        cmd.outcome(),
        CycleStatus::FixtureFailed {
            error: Error::SizeMismatch { found: 3, .. },
            ..
        }
    ));
}

#[test]
fn blocked_cycles_do_not_allocate_after_warm_up() {
    let mut c = between_planes(0.49, Mode::JointIncrement);
    for _ in 0..5 {
        c.step(0.001);
    }
    let (named, n) = support::counting::counted(|| {
        let mut named = true;
        for _ in 0..200 {
            let cmd = c.step(0.001);
            named &= cmd.outcome().is_ok()
                && cmd.report().blocked_recoveries().len() == 2
                && cmd.report().names("floor")
                && cmd.report().names("ceiling");
        }
        named
    });
    assert!(named);
    assert_eq!(n, 0, "{n} allocations in 200 blocked cycles");
}
