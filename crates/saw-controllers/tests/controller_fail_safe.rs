//! The controller's fail-safe around what fixtures supply: block sizes beyond the tableau's limits (a billion
//! rows, usize::MAX), panics in every callback (initialize, reads, size, drop), and errors that name the
//! kinematics, joint states, sensors and fixtures they are about.
mod support;

use support::arm::{ArmState, Q_HOME};

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::{DMatrix, DVector};
use nmr_control_optimizer::{Block, BlockSize};
use saw_controllers::controller::SizeLimits;
use saw_controllers::{
    ConstantFixture, Context, Controller, CycleStatus, Error, Fixture, JointStateId, Mode, Reads,
    SensorId, SensorValue, State, VfData, VfDataPiece,
};

/// Track x ~ 1 on every variable.
fn track(n: usize) -> ConstantFixture {
    let p = VfDataPiece::new()
        .with_objective(DMatrix::identity(n, n), DVector::from_element(n, 1.0))
        .unwrap();
    ConstantFixture::new(VfData::new("track").with_piece(p))
}

/// A fixture asking for a block of the given size and writing nothing into it (rows 0 >= 0, 0 = 0).
struct Asks(BlockSize);

impl Fixture for Asks {
    fn initialize(&mut self, _state: &State) -> Result<(), Error> {
        Ok(())
    }
    fn reads(&self) -> Reads<'_> {
        Reads::NOTHING
    }
    fn size(&self, _state: &State) -> BlockSize {
        self.0
    }
    fn update_data(&mut self, _ctx: &Context<'_>, _block: &mut Block<'_>) -> Result<(), Error> {
        Ok(())
    }
}

/// Where a fixture panics.
#[derive(Clone, Copy, PartialEq)]
enum PanicIn {
    Initialize,
    Reads,
    Size,
    Drop,
}

/// A fixture that panics in one callback (in `initialize` only once `armed` is set, so that it can be
/// added first and then made to panic when the controller resolves names again).
struct Panics {
    at: PanicIn,
    armed: Arc<AtomicBool>,
}

impl Panics {
    fn new(at: PanicIn) -> Self {
        Panics {
            at,
            armed: Arc::new(AtomicBool::new(true)),
        }
    }
    fn check(&self, here: PanicIn) {
        if self.at == here && self.armed.load(Ordering::SeqCst) {
            panic!("a fixture bug");
        }
    }
}

impl Fixture for Panics {
    fn initialize(&mut self, _state: &State) -> Result<(), Error> {
        self.check(PanicIn::Initialize);
        Ok(())
    }
    fn size(&self, _state: &State) -> BlockSize {
        self.check(PanicIn::Size);
        BlockSize::objective(1)
    }
    fn update_data(&mut self, _ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        block.objective.x[(0, 0)] = 1.0;
        Ok(())
    }
    fn reads(&self) -> Reads<'_> {
        self.check(PanicIn::Reads);
        Reads::NOTHING
    }
}

impl Drop for Panics {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            self.check(PanicIn::Drop);
        }
    }
}

fn failed(c: &saw_controllers::Command) -> (&str, &Error) {
    assert!(c.x().iter().all(|&v| v == 0.0), "{:?}", c.x());
    match c.outcome() {
        CycleStatus::FixtureFailed { fixture, error } => (fixture, error),
        other => panic!("expected FixtureFailed, got {other}"),
    }
}

/// A fixture asking for a billion rows (the 56 GB a 10^9-sided cylinder asked for) or usize::MAX rows:
/// the cycle fails safely naming it, before any allocation; the next cycle without it is fine.
#[test]
fn a_block_beyond_the_size_limits_fails_the_cycle_naming_the_fixture() {
    let mut c = Controller::new(7, Mode::JointIncrement, State::new());
    c.add("track", track(7)).unwrap();
    assert!(c.step(0.01).outcome().is_ok());
    for (size, part, requested) in [
        (BlockSize::inequality(1_000_000_000), "rows", 1_000_000_000),
        (BlockSize::inequality(usize::MAX), "rows", usize::MAX),
        // Parts that overflow only when added up.
        (
            BlockSize::new(usize::MAX / 2 + 1, usize::MAX / 2 + 1, 0),
            "rows",
            usize::MAX,
        ),
        (
            BlockSize::equality(1).with_slacks(usize::MAX),
            "rows",
            usize::MAX,
        ),
        (
            BlockSize::inequality(10).with_slacks(1_001),
            "slacks",
            1_001,
        ),
    ] {
        c.add("huge", Asks(size)).unwrap();
        let cmd = c.step(0.01);
        let (fixture, error) = failed(cmd);
        assert_eq!(fixture, "huge");
        match error {
            Error::BlockTooLarge {
                part: p,
                requested: r,
                before,
                limit,
            } => {
                assert_eq!((*p, *r), (part, requested), "{size:?}");
                // "track" wrote 7 objective rows before it.
                assert_eq!(*before, if part == "rows" { 7 } else { 0 });
                let expected = if part == "rows" { 10_000 } else { 1_000 };
                assert_eq!(*limit, expected);
            }
            other => panic!("expected BlockTooLarge, got {other}"),
        }
        assert!(cmd.to_string_contains("huge"));
        c.remove("huge").unwrap();
        let cmd = c.step(0.01);
        assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
        assert!((cmd.x()[0] - 1.0).abs() < 1e-9);
    }
}

/// The limit is on the sum over the cycle's fixtures: the fixture that takes it beyond is named, and the
/// limits can be set.
#[test]
fn the_fixture_that_takes_the_sum_beyond_the_limit_is_named() {
    let mut c = Controller::new(2, Mode::JointIncrement, State::new());
    c.set_size_limits(SizeLimits {
        rows: 100,
        slacks: 4,
    });
    assert_eq!(c.size_limits().rows, 100);
    c.add("a", Asks(BlockSize::inequality(60))).unwrap();
    c.add("b", Asks(BlockSize::inequality(40))).unwrap();
    // Exactly at the limit: fine.
    assert!(c.step(0.01).outcome().is_ok());
    c.add("c", Asks(BlockSize::objective(1))).unwrap();
    let (fixture, error) = failed(c.step(0.01));
    assert_eq!(fixture, "c");
    assert!(matches!(
        error,
        Error::BlockTooLarge {
            part: "rows",
            requested: 1,
            before: 100,
            limit: 100
        }
    ));
    // An inactive fixture does not count.
    c.deactivate("a").unwrap();
    assert!(c.step(0.01).outcome().is_ok());
    c.add("d", Asks(BlockSize::inequality(1).with_slacks(5)))
        .unwrap();
    let (fixture, error) = failed(c.step(0.01));
    assert_eq!(fixture, "d");
    assert!(matches!(
        error,
        Error::BlockTooLarge {
            part: "slacks",
            requested: 5,
            before: 0,
            limit: 4
        }
    ));
}

/// A panic in initialize: add, replace and insert return an error naming the fixture and leave the
/// controller as it was.
#[test]
fn a_panic_in_initialize_is_an_error_naming_the_fixture() {
    let mut c = Controller::new(1, Mode::JointIncrement, State::new());
    let e = c.add("bad", Panics::new(PanicIn::Initialize)).unwrap_err();
    assert!(
        matches!(&e, Error::Fixture { fixture, source } if &**fixture == "bad"
            && matches!(**source, Error::FixturePanicked("initialize"))),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        "fixture \"bad\": the fixture panicked in initialize"
    );
    assert!(!c.contains("bad"));
    c.add("track", track(1)).unwrap();
    let e = c
        .replace("track", Panics::new(PanicIn::Initialize))
        .unwrap_err();
    assert!(matches!(
        e.innermost(),
        Error::FixturePanicked("initialize")
    ));
    assert!(c.get::<ConstantFixture>("track").is_some());
    let e = c
        .insert("track", Panics::new(PanicIn::Initialize))
        .unwrap_err();
    assert!(matches!(&e, Error::Fixture { fixture, .. } if &**fixture == "track"));
    assert!(c.step(0.01).outcome().is_ok());
}

/// A panic in initialize when the controller resolves names again (the store's layout changed), in reads
/// and in size: the cycle fails safely naming the fixture, and recovers once the fixture is fixed.
#[test]
fn panics_in_a_cycle_fail_it_naming_the_fixture() {
    for at in [PanicIn::Initialize, PanicIn::Reads, PanicIn::Size] {
        let mut c = Controller::new(1, Mode::JointIncrement, State::new());
        c.add("track", track(1)).unwrap();
        let f = Panics::new(at);
        let armed = Arc::clone(&f.armed);
        if at == PanicIn::Initialize {
            armed.store(false, Ordering::SeqCst);
        }
        c.add("bad", f).unwrap();
        armed.store(true, Ordering::SeqCst);
        if at == PanicIn::Initialize {
            c.state_mut()
                .add_sensor(SensorValue::new("new sensor", 1))
                .unwrap();
        }
        let cmd = c.step(0.01);
        let (fixture, error) = failed(cmd);
        assert_eq!(fixture, "bad");
        let during = match at {
            PanicIn::Initialize => "initialize",
            PanicIn::Reads => "reads",
            _ => "size",
        };
        assert!(
            matches!(error, Error::FixturePanicked(d) if *d == during),
            "{error}"
        );
        assert_eq!(cmd.outcome().failed_fixture(), Some("bad"));
        armed.store(false, Ordering::SeqCst);
        let cmd = c.step(0.01);
        assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
    }
}

/// A fixture that panics when dropped: remove and replace still let go of it, and say so.
#[test]
fn a_panic_when_dropped_is_reported_and_the_fixture_is_gone() {
    let mut c = Controller::new(1, Mode::JointIncrement, State::new());
    c.add("bad", Panics::new(PanicIn::Drop)).unwrap();
    let e = c.remove("bad").unwrap_err();
    assert!(matches!(e.innermost(), Error::FixturePanicked("drop")));
    assert!(!c.contains("bad"));
    c.add("bad", Panics::new(PanicIn::Drop)).unwrap();
    let e = c.replace("bad", track(1)).unwrap_err();
    assert!(matches!(&e, Error::Fixture { fixture, .. } if &**fixture == "bad"));
    assert!(c.get::<ConstantFixture>("bad").is_some());
    assert!(c.step(0.01).outcome().is_ok());
}

/// A fixture reading a joint state and a sensor directly.
struct ReadsDirectly {
    joints: [JointStateId; 1],
    sensors: [SensorId; 1],
}

impl Fixture for ReadsDirectly {
    fn initialize(&mut self, state: &State) -> Result<(), Error> {
        self.joints = [state.joint_state_id("arm")?];
        self.sensors = [state.sensor_id("wrist force")?];
        Ok(())
    }
    fn size(&self, _state: &State) -> BlockSize {
        BlockSize::objective(1)
    }
    fn update_data(&mut self, _ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        block.objective.x[(0, 0)] = 1.0;
        Ok(())
    }
    fn reads(&self) -> Reads<'_> {
        Reads {
            joint_states: &self.joints,
            sensors: &self.sensors,
            ..Reads::NOTHING
        }
    }
}

/// A NaN in a joint state or a sensor is reported by the object's name, not by its id.
#[test]
fn non_finite_state_is_named_by_name() {
    let mut arm = ArmState::new(&Q_HOME);
    let force = arm
        .state
        .add_sensor(SensorValue::new("wrist force", 6))
        .unwrap();
    let joints = arm.joints;
    let mut c = Controller::new(7, Mode::JointIncrement, arm.state);
    let placeholder = ReadsDirectly {
        joints: [joints],
        sensors: [force],
    };
    c.add("reader", placeholder).unwrap();
    assert!(c.step(0.01).outcome().is_ok());
    c.state_mut().joint_state_mut(joints).velocities[1] = f64::NAN;
    let cmd = c.step(0.01);
    let (fixture, error) = failed(cmd);
    assert_eq!(fixture, "reader");
    assert!(matches!(error, Error::NonFiniteJointState(n) if &**n == "arm"));
    let text = cmd.outcome().to_string();
    assert_eq!(
        text,
        "fixture \"reader\" failed: non-finite value in joint state \"arm\""
    );
    assert!(!text.contains("JointStateId"));
    c.state_mut().joint_state_mut(joints).velocities[1] = 0.0;
    c.state_mut().sensor_mut(force).values[4] = f64::INFINITY;
    let cmd = c.step(0.01);
    let (_, error) = failed(cmd);
    assert_eq!(
        error.to_string(),
        "non-finite value in sensor \"wrist force\""
    );
    // A kinematics whose joint state holds the NaN: the joint state is named.
    c.state_mut().sensor_mut(force).values[4] = 0.0;
    c.add(
        "follows flange",
        ConstantFixture::new(VfData::new("f").with_kinematics_names(["flange"])),
    )
    .unwrap();
    c.remove("reader").unwrap();
    c.state_mut().joint_state_mut(joints).positions[0] = f64::NAN;
    let cmd = c.step(0.01);
    let (fixture, error) = failed(cmd);
    assert_eq!(fixture, "follows flange");
    assert!(
        matches!(error, Error::NonFiniteJointState(n) if &**n == "arm"),
        "{error}"
    );
}

trait OutcomeText {
    fn to_string_contains(&self, s: &str) -> bool;
}

impl OutcomeText for saw_controllers::Command {
    fn to_string_contains(&self, s: &str) -> bool {
        self.outcome().to_string().contains(s)
    }
}
