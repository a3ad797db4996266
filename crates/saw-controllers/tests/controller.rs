//! The fail-safe controller: names, activation timing, slack ranges, non-finite state and rows, conflict
//! reports, modes.
mod support;

use support::arm::{ArmState, Q_HOME};

use nalgebra::{DMatrix, DVector};
use nmr_control_optimizer::{BackendKind, Block, BlockSize, Settings, Status};
use saw_controllers::{
    ConstantFixture, Context, Controller, CycleStatus, Error, Fixture, KinematicsId,
    LocalConstraint, Mode, Reads, State, VfData, VfDataPiece,
};

/// A controller on the default (native active-set) backend.
fn make(n: usize, mode: Mode, state: State) -> Controller {
    Controller::new(n, mode, state)
}

/// A controller on the Clarabel backend, for cross-checks.
fn make_clarabel(n: usize, mode: Mode, state: State) -> Controller {
    let settings = Settings {
        backend: BackendKind::Clarabel,
        ..Settings::default()
    };
    Controller::with_settings(n, mode, state, settings).unwrap()
}

fn row(c: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(1, c.len(), c)
}

fn v1(x: f64) -> DVector<f64> {
    DVector::from_element(1, x)
}

/// a . x >= b as a constant fixture.
fn at_least(name: &str, a: &[f64], b: f64) -> ConstantFixture {
    let p = VfDataPiece::new().with_inequality(row(a), v1(b)).unwrap();
    ConstantFixture::new(VfData::new(name).with_piece(p))
}

/// Track x ~ target.
fn track(name: &str, target: &[f64]) -> ConstantFixture {
    let n = target.len();
    let p = VfDataPiece::new()
        .with_objective(DMatrix::identity(n, n), DVector::from_column_slice(target))
        .unwrap();
    ConstantFixture::new(VfData::new(name).with_piece(p))
}

/// One softened inequality a . x + s >= b with 0 <= s <= limit, cost `cost`.
fn soft_at_least(name: &str, a: &[f64], b: f64, cost: f64, limit: f64) -> ConstantFixture {
    let p = VfDataPiece::new()
        .with_inequality(row(a), v1(b))
        .unwrap()
        .with_slack_index(0);
    ConstantFixture::new(
        VfData::new(name)
            .with_piece(p)
            .with_slacks(&[cost], &[limit])
            .unwrap(),
    )
}

/// A fixture reading the flange kinematics: keeps the flange's z from dropping below `floor`
/// (geometry on dq, scaled by increment_scale).
struct Floor {
    floor: f64,
    kin: Option<KinematicsId>,
}

impl Floor {
    fn new(floor: f64) -> Self {
        Floor { floor, kin: None }
    }
}

impl Fixture for Floor {
    fn initialize(&mut self, state: &State) -> Result<(), Error> {
        self.kin = Some(state.kinematics_id("flange")?);
        Ok(())
    }
    fn size(&self, _state: &State) -> BlockSize {
        BlockSize::inequality(1)
    }
    fn update_data(&mut self, ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        let k = ctx.state.kinematics(self.kin.ok_or(Error::NotInitialized)?);
        // z + J_z dq >= floor, dq = sigma x.
        let s = ctx.increment_scale();
        for j in 0..k.num_joints() {
            block.inequality.x[(0, j)] = s * k.jacobian[(2, j)];
        }
        block.inequality.rhs[0] = self.floor - k.position().z;
        Ok(())
    }
    fn reads(&self) -> Reads<'_> {
        Reads {
            kinematics: self.kin.as_slice(),
            ..Reads::NOTHING
        }
    }
}

/// A fixture writing a NaN into its objective rhs.
struct Broken;
impl Fixture for Broken {
    fn initialize(&mut self, _state: &State) -> Result<(), Error> {
        Ok(())
    }
    fn reads(&self) -> Reads<'_> {
        Reads::NOTHING
    }
    fn size(&self, _state: &State) -> BlockSize {
        BlockSize::objective(1)
    }
    fn update_data(&mut self, _ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        block.objective.x[(0, 0)] = 1.0;
        block.objective.rhs[0] = f64::NAN;
        Ok(())
    }
}

/// A fixture whose update fails.
struct Failing;
impl Fixture for Failing {
    fn initialize(&mut self, _state: &State) -> Result<(), Error> {
        Ok(())
    }
    fn reads(&self) -> Reads<'_> {
        Reads::NOTHING
    }
    fn size(&self, _state: &State) -> BlockSize {
        BlockSize::objective(1)
    }
    fn update_data(&mut self, _ctx: &Context<'_>, _block: &mut Block<'_>) -> Result<(), Error> {
        Err(Error::InvalidParameter {
            fixture: "Failing",
            parameter: "always",
            why: "fails on purpose".into(),
        })
    }
}

fn assert_no_motion(c: &saw_controllers::Command) {
    assert!(c.is_safe_stop());
    assert!(c.x().iter().all(|&v| v == 0.0), "{:?}", c.x());
    assert!(c.joint_velocities().all(|v| v == 0.0));
    assert!(c.joint_increments().all(|v| v == 0.0));
}

#[test]
fn adding_with_a_missing_kinematics_names_it() {
    let arm = ArmState::new(&Q_HOME);
    let mut c = make(7, Mode::JointIncrement, arm.state);
    let f = ConstantFixture::new(VfData::new("x").with_kinematics_names(["flange", "camera"]));
    match c.add("needs camera", f) {
        Err(Error::Fixture { fixture, source }) => {
            assert_eq!(&*fixture, "needs camera");
            assert!(matches!(*source, Error::UnknownKinematics(ref n) if n == "camera"));
        }
        other => panic!("expected UnknownKinematics(camera), got {other:?}"),
    }
    assert!(!c.contains("needs camera"));
    let f = ConstantFixture::new(VfData::new("x").with_sensor_names(["force"]));
    let e = c.add("needs force", f).unwrap_err();
    assert!(matches!(e.innermost(), Error::UnknownSensor(n) if n == "force"));
    assert_eq!(
        e.to_string(),
        "fixture \"needs force\": unknown sensor \"force\""
    );
    c.add("floor", Floor::new(0.0)).unwrap();
    assert!(c.contains("floor") && c.is_active("floor"));
}

#[test]
fn names_are_unique_and_unknown_names_are_errors() {
    let mut c = make(2, Mode::JointIncrement, State::new());
    c.add("a", track("a", &[1.0, 0.0])).unwrap();
    assert!(matches!(
        c.add("a", track("a", &[0.0, 0.0])),
        Err(Error::DuplicateName {
            kind: "fixture",
            ..
        })
    ));
    for r in [
        c.activate("b"),
        c.deactivate("b"),
        c.remove("b"),
        c.replace("b", track("b", &[0.0, 0.0])),
    ] {
        assert!(matches!(r, Err(Error::UnknownFixture(n)) if n == "b"));
    }
    assert!(!c.is_active("b"));
    c.insert("b", track("b", &[0.0, 0.0])).unwrap();
    c.insert("a", track("a", &[2.0, 0.0])).unwrap();
    assert_eq!(c.names().collect::<Vec<_>>(), ["a", "b"]);
    assert_eq!(
        c.get::<ConstantFixture>("a").unwrap().data().pieces()[0].objective_vector()[0],
        2.0
    );
    assert!(c.get::<Floor>("a").is_none());
    c.remove("a").unwrap();
    assert_eq!(c.names().collect::<Vec<_>>(), ["b"]);
}

#[test]
fn slack_ranges_follow_insertion_order_among_active_fixtures() {
    let mut c = make(2, Mode::JointIncrement, State::new());
    c.add("first", soft_at_least("first", &[1.0, 0.0], 0.0, 1.0, 1.0))
        .unwrap();
    c.add(
        "second",
        soft_at_least("second", &[0.0, 1.0], 0.0, 1.0, 1.0),
    )
    .unwrap();
    c.add("third", soft_at_least("third", &[1.0, 1.0], 0.0, 1.0, 1.0))
        .unwrap();
    c.step(0.01);
    let p = |c: &Controller, n| c.placement(n).map(|p| (p.inequality, p.slacks));
    assert_eq!(p(&c, "first"), Some((0..1, 0..1)));
    assert_eq!(p(&c, "second"), Some((1..2, 1..2)));
    assert_eq!(p(&c, "third"), Some((2..3, 2..3)));
    // The tableau's slack columns follow: fixture "third" softens row 2 with column n + 2.
    assert_eq!(c.optimizer().inequality_matrix()[(2, 4)], 1.0);
    c.deactivate("second").unwrap();
    c.step(0.01);
    assert_eq!(p(&c, "first"), Some((0..1, 0..1)));
    assert_eq!(p(&c, "second"), None);
    assert_eq!(p(&c, "third"), Some((1..2, 1..2)));
    assert_eq!(c.optimizer().num_slacks(), 2);
}

#[test]
fn changes_take_effect_on_the_next_cycle_not_the_current() {
    let mut c = make(1, Mode::JointIncrement, State::new());
    c.add("go", track("go", &[1.0])).unwrap();
    c.add("stop", at_least("stop", &[-1.0], -0.25)).unwrap(); // x <= 0.25
    c.step(0.01);
    assert_eq!(c.optimizer().inequality_rows(), 1);
    assert!(c.command().outcome().is_ok());
    assert!((c.command().x()[0] - 0.25).abs() < 1e-9);
    // Deactivating changes nothing in the last cycle's command or tableau...
    c.deactivate("stop").unwrap();
    assert!(!c.is_active("stop"));
    assert_eq!(c.optimizer().inequality_rows(), 1);
    assert!((c.command().x()[0] - 0.25).abs() < 1e-9);
    // ... until the next step.
    c.step(0.01);
    assert_eq!(c.optimizer().inequality_rows(), 0);
    assert!(c.placement("stop").is_none());
    assert!((c.command().x()[0] - 1.0).abs() < 1e-9);
    c.activate("stop").unwrap();
    c.replace("go", track("go", &[-1.0])).unwrap();
    assert!((c.command().x()[0] - 1.0).abs() < 1e-9);
    c.step(0.01);
    assert_eq!(c.optimizer().inequality_rows(), 1);
    assert!((c.command().x()[0] + 1.0).abs() < 1e-9);
}

#[test]
fn conflicting_fixtures_are_named_and_the_command_is_no_motion() {
    let mut c = make(2, Mode::JointIncrement, State::new());
    c.add("track", track("track", &[0.3, 0.4])).unwrap();
    c.add("at least one", at_least("at least one", &[1.0, 0.0], 1.0))
        .unwrap(); // x0 >= 1
    c.add("free", at_least("free", &[0.0, 1.0], -5.0)).unwrap(); // x1 >= -5, not involved
    c.add("at most zero", at_least("at most zero", &[-1.0, 0.0], 0.0))
        .unwrap(); // -x0 >= 0
    let cmd = c.step(0.01);
    assert_no_motion(cmd);
    assert!(matches!(
        cmd.outcome(),
        CycleStatus::SolverFailed(Status::ContradictoryInequalities)
    ));
    let names: Vec<&str> = cmd.report().fixtures().collect();
    assert!(names.contains(&"at least one"), "{names:?}");
    assert!(names.contains(&"at most zero"), "{names:?}");
    assert!(
        !names.contains(&"free") && !names.contains(&"track"),
        "{names:?}"
    );
    assert!(
        cmd.report()
            .conflicts()
            .iter()
            .all(|k| k.constraint == LocalConstraint::Inequality(0))
    );
    let text = cmd.report().to_string();
    assert!(
        text.contains("at least one") && text.contains("at most zero"),
        "{text}"
    );
    // The bad cycle's tableau can be dumped.
    let p = c.to_problem().unwrap();
    assert_eq!(p.a.nrows(), 3);
    // Removing one of the two makes the next cycle feasible again.
    c.deactivate("at most zero").unwrap();
    let cmd = c.step(0.01);
    assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
    assert!(cmd.report().is_empty());
    assert!((cmd.x()[0] - 1.0).abs() < 1e-9 && (cmd.x()[1] - 0.4).abs() < 1e-9);
}

#[test]
fn a_slack_limit_in_a_conflict_is_mapped_to_its_fixture() {
    let mut c = make(1, Mode::JointIncrement, State::new());
    // x + s >= 1 with s <= 0.5, and x <= 0: contradictory (the slack cannot cover the gap of 1).
    c.add("soft", soft_at_least("soft", &[1.0], 1.0, 1.0, 0.5))
        .unwrap();
    c.add("hard", at_least("hard", &[-1.0], 0.0)).unwrap();
    let cmd = c.step(0.01);
    assert_no_motion(cmd);
    assert!(cmd.status().is_some_and(|s| s.is_infeasible()));
    let names: Vec<&str> = cmd.report().fixtures().collect();
    assert!(
        names.contains(&"soft") && names.contains(&"hard"),
        "{names:?}"
    );
    assert!(
        cmd.report()
            .conflicts()
            .iter()
            .any(|k| &*k.fixture == "soft" && k.constraint == LocalConstraint::SlackUpper(0)),
        "{:?}",
        cmd.report().conflicts()
    );
    // With a wide enough limit the slack absorbs the conflict: x = 0, s = 1.
    c.replace("soft", soft_at_least("soft", &[1.0], 1.0, 1.0, 2.0))
        .unwrap();
    let cmd = c.step(0.01);
    assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
    assert!(cmd.x()[0].abs() < 1e-9 && (cmd.slacks()[0] - 1.0).abs() < 1e-9);
}

#[test]
fn nan_in_a_kinematics_fails_the_cycle_naming_the_fixture() {
    let mut arm = ArmState::new(&Q_HOME);
    let flange = arm.flange;
    arm.state.kinematics_mut(flange).jacobian[(1, 3)] = f64::NAN;
    let mut c = make(7, Mode::JointIncrement, arm.state);
    c.add("track", track("track", &[0.0; 7])).unwrap();
    c.add("floor", Floor::new(0.1)).unwrap();
    let cmd = c.step(0.01);
    assert_no_motion(cmd);
    match cmd.outcome() {
        CycleStatus::FixtureFailed { fixture, error } => {
            assert_eq!(&**fixture, "floor");
            assert!(matches!(error, Error::NonFiniteKinematics(k) if &**k == "flange"));
            assert_eq!(
                error.to_string(),
                "non-finite value in kinematics \"flange\""
            );
        }
        other => panic!("expected FixtureFailed, got {other}"),
    }
    assert_eq!(cmd.outcome().failed_fixture(), Some("floor"));
    // A NaN in the joint state the Jacobian belongs to is caught too.
    let js = c.state().joint_state_id("arm").unwrap();
    c.state_mut().kinematics_mut(flange).jacobian[(1, 3)] = 0.5;
    c.state_mut().joint_state_mut(js).positions[2] = f64::INFINITY;
    assert_eq!(c.step(0.01).outcome().failed_fixture(), Some("floor"));
    // Fixed state: the cycle goes on (to the solve).
    c.state_mut().joint_state_mut(js).positions[2] = 0.0;
    let cmd = c.step(0.01);
    assert!(!matches!(cmd.outcome(), CycleStatus::FixtureFailed { .. }));
}

#[test]
fn nan_rows_and_failing_updates_are_named() {
    let mut c = make(2, Mode::JointIncrement, State::new());
    c.add("track", track("track", &[0.0, 0.0])).unwrap();
    c.add("broken", Broken).unwrap();
    let cmd = c.step(0.01);
    assert_no_motion(cmd);
    match cmd.outcome() {
        CycleStatus::FixtureFailed { fixture, error } => {
            assert_eq!(&**fixture, "broken");
            assert!(matches!(
                error,
                Error::NonFiniteRow {
                    part: "objective",
                    row: 0,
                    col: 2
                }
            ));
        }
        other => panic!("expected FixtureFailed, got {other}"),
    }
    c.remove("broken").unwrap();
    c.add("failing", Failing).unwrap();
    assert_eq!(c.step(0.01).outcome().failed_fixture(), Some("failing"));
    c.deactivate("failing").unwrap();
    assert!(c.step(0.01).outcome().failed_fixture().is_none());
}

#[test]
fn nan_slack_limit_from_a_fixture_is_named() {
    struct BadSlack;
    impl Fixture for BadSlack {
        fn initialize(&mut self, _state: &State) -> Result<(), Error> {
            Ok(())
        }
        fn reads(&self) -> Reads<'_> {
            Reads::NOTHING
        }
        fn size(&self, _state: &State) -> BlockSize {
            BlockSize::inequality(1).with_slacks(1)
        }
        fn update_data(&mut self, _c: &Context<'_>, b: &mut Block<'_>) -> Result<(), Error> {
            b.inequality.x[(0, 0)] = 1.0;
            b.inequality.soften(0, 0);
            b.set_slack(0, 1.0, -1.0);
            Ok(())
        }
    }
    let mut c = make(1, Mode::JointIncrement, State::new());
    c.add("bad slack", BadSlack).unwrap();
    let cmd = c.step(0.01);
    assert_no_motion(cmd);
    match cmd.outcome() {
        CycleStatus::FixtureFailed { fixture, error } => {
            assert_eq!(&**fixture, "bad slack");
            assert!(matches!(
                error,
                Error::NonFiniteRow {
                    part: "slack limits",
                    ..
                }
            ));
        }
        other => panic!("expected FixtureFailed, got {other}"),
    }
}

#[test]
fn a_replaced_state_without_the_kinematics_fails_naming_the_fixture_without_panicking() {
    let arm = ArmState::new(&Q_HOME);
    let mut c = make(7, Mode::JointIncrement, arm.state);
    c.add("floor", Floor::new(0.0)).unwrap();
    c.step(0.01);
    // A new store, built differently: the old ids mean nothing in it.
    let mut s = State::new();
    s.add_joint_state(saw_controllers::JointState::new("arm", 7))
        .unwrap();
    *c.state_mut() = s;
    let cmd = c.step(0.01);
    assert_no_motion(cmd);
    match cmd.outcome() {
        CycleStatus::FixtureFailed { fixture, error } => {
            assert_eq!(&**fixture, "floor");
            assert!(matches!(error, Error::UnknownKinematics(n) if n == "flange"));
        }
        other => panic!("expected FixtureFailed, got {other}"),
    }
    // Once the kinematics is back, the fixture resolves again.
    c.state_mut()
        .add_kinematics(saw_controllers::Kinematics::new("flange", "arm", 7))
        .unwrap();
    assert!(c.step(0.01).outcome().failed_fixture().is_none());
}

#[test]
fn an_invalid_period_is_a_safe_stop() {
    let mut c = make(1, Mode::JointVelocity, State::new());
    c.add("go", track("go", &[1.0])).unwrap();
    assert!(matches!(c.command().outcome(), CycleStatus::NotStepped));
    assert!(c.command().is_safe_stop());
    for dt in [0.0, -0.01, f64::NAN, f64::INFINITY] {
        let cmd = c.step(dt);
        assert_no_motion(cmd);
        assert!(matches!(cmd.outcome(), CycleStatus::InvalidPeriod));
    }
}

/// Fill and solve are timed apart; a part the cycle did not reach costs zero.
#[test]
fn fill_and_solve_are_timed_apart() {
    use std::time::Duration;
    let mut c = make(2, Mode::JointIncrement, State::new());
    assert_eq!(c.command().fill_time(), Duration::ZERO);
    assert_eq!(c.command().solve_time(), Duration::ZERO);
    c.add("go", track("go", &[1.0, 2.0])).unwrap();
    c.add("limit", at_least("limit", &[-1.0, -1.0], -1.0))
        .unwrap();
    let cmd = c.step(0.01);
    assert!(cmd.outcome().is_ok());
    assert!(cmd.fill_time() > Duration::ZERO && cmd.solve_time() > Duration::ZERO);
    // A contradiction is still a solve.
    c.add("more", at_least("more", &[1.0, 0.0], 2.0)).unwrap();
    c.add("pos", at_least("pos", &[0.0, 1.0], 0.0)).unwrap();
    let cmd = c.step(0.01);
    assert!(matches!(cmd.outcome(), CycleStatus::SolverFailed(_)));
    assert!(cmd.fill_time() > Duration::ZERO && cmd.solve_time() > Duration::ZERO);
    // A fixture that fails while filling: fill timed, no solve.
    c.add("failing", Failing).unwrap();
    let cmd = c.step(0.01);
    assert_eq!(cmd.outcome().failed_fixture(), Some("failing"));
    assert!(cmd.fill_time() > Duration::ZERO);
    assert_eq!(cmd.solve_time(), Duration::ZERO);
    // An invalid period stops before either part.
    let cmd = c.step(f64::NAN);
    assert!(matches!(cmd.outcome(), CycleStatus::InvalidPeriod));
    assert_eq!(cmd.fill_time(), Duration::ZERO);
    assert_eq!(cmd.solve_time(), Duration::ZERO);
}

#[test]
fn optimizer_misuse_is_a_safe_stop() {
    let mut c = make(2, Mode::JointVelocity, State::new());
    c.add("go", track("go", &[1.0, 1.0])).unwrap();
    assert!(c.step(0.01).outcome().is_ok());
    // Loading a problem of another size into the controller's optimizer is misuse.
    let p = nmr_control_optimizer::Problem::new(faer::Mat::identity(3, 3), faer::Col::zeros(3));
    c.optimizer_mut().load_problem(&p).unwrap();
    let cmd = c.step(0.01);
    assert_no_motion(cmd);
    assert!(
        matches!(cmd.outcome(), CycleStatus::OptimizerMisuse(_)),
        "{}",
        cmd.outcome()
    );
    assert!(cmd.status().is_none());
}

/// Same geometry in both modes: the velocity is the increment over dt.
#[test]
fn joint_velocity_mode_gives_the_increment_over_dt() {
    let dt = 0.004;
    let run = |mode: Mode| {
        let arm = ArmState::new(&Q_HOME);
        let mut c = make(7, mode, arm.state);
        // Track a joint increment (stated on dq = sigma x), and keep the flange above a floor 1 mm under it.
        let target = [0.01, -0.02, 0.005, 0.03, -0.01, 0.02, 0.015];
        c.add("track", track("track", &target).stated_in_increments())
            .unwrap();
        let z = c
            .state()
            .kinematics(c.state().kinematics_id("flange").unwrap())
            .position()
            .z;
        c.add("floor", Floor::new(z - 0.001)).unwrap();
        let cmd = c.step(dt);
        assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
        (
            cmd.x().to_vec(),
            cmd.joint_increments().collect::<Vec<_>>(),
            cmd.joint_velocities().collect::<Vec<_>>(),
        )
    };
    let (x_inc, dq_inc, v_inc) = run(Mode::JointIncrement);
    let (x_vel, dq_vel, v_vel) = run(Mode::JointVelocity);
    for j in 0..7 {
        assert!((x_vel[j] - x_inc[j] / dt).abs() < 1e-6 * (1.0 + x_vel[j].abs()));
        assert!((dq_vel[j] - dq_inc[j]).abs() < 1e-9);
        assert!((v_vel[j] - v_inc[j]).abs() < 1e-6 * (1.0 + v_vel[j].abs()));
        assert_eq!(dq_inc[j], x_inc[j]);
    }
    // The floor is active (the target would lower the flange by more than 1 mm), so the answer is not
    // just the target.
    let arm = ArmState::new(&Q_HOME);
    let k = arm.state.kinematics(arm.flange);
    let dz: f64 = (0..7).map(|j| k.jacobian[(2, j)] * dq_inc[j]).sum();
    assert!(dz >= -0.001 - 1e-9, "dz = {dz}");
}

#[test]
fn get_mut_changes_a_fixture_between_cycles() {
    let mut c = make(1, Mode::JointIncrement, State::new());
    c.add("go", track("go", &[1.0])).unwrap();
    c.step(0.01);
    assert_eq!(c.optimizer().objective_vector()[0], 1.0);
    let f = c.get_mut::<ConstantFixture>("go").unwrap();
    f.data_mut().pieces_mut()[0]
        .set_objective(DMatrix::identity(1, 1), v1(-2.0))
        .unwrap();
    c.step(0.01);
    assert_eq!(c.optimizer().objective_vector()[0], -2.0);
    assert!((c.command().x()[0] + 2.0).abs() < 1e-9);
}

#[test]
fn boxed_fixtures_can_be_added() {
    let mut c = make(1, Mode::JointIncrement, State::new());
    let boxed: Box<dyn Fixture> = Box::new(track("go", &[1.0]));
    c.add("go", boxed).unwrap();
    c.step(0.01);
    assert_eq!(c.placement("go").unwrap().objective, 0..1);
    assert!(c.get::<Box<dyn Fixture>>("go").is_some());
}

#[test]
fn a_panicking_fixture_is_caught_and_named() {
    struct OutOfBlock;
    impl Fixture for OutOfBlock {
        fn initialize(&mut self, _state: &State) -> Result<(), Error> {
            Ok(())
        }
        fn reads(&self) -> Reads<'_> {
            Reads::NOTHING
        }
        fn size(&self, _state: &State) -> BlockSize {
            BlockSize::objective(1)
        }
        fn update_data(&mut self, _c: &Context<'_>, b: &mut Block<'_>) -> Result<(), Error> {
            // Row 3 of a one-row block: faer panics on the out-of-bounds index.
            b.objective.x[(3, 0)] = 1.0;
            Ok(())
        }
    }
    let mut c = make(1, Mode::JointIncrement, State::new());
    c.add("go", track("go", &[1.0])).unwrap();
    c.add("out of block", OutOfBlock).unwrap();
    let cmd = c.step(0.01);
    assert_no_motion(cmd);
    match cmd.outcome() {
        CycleStatus::FixtureFailed { fixture, error } => {
            assert_eq!(&**fixture, "out of block");
            assert!(matches!(error, Error::FixturePanicked("update_data")));
        }
        other => panic!("expected FixtureFailed, got {other}"),
    }
    c.remove("out of block").unwrap();
    assert!(c.step(0.01).outcome().failed_fixture().is_none());
}

#[test]
fn offsets_are_recomputed_by_the_step() {
    let mut arm = ArmState::new(&Q_HOME);
    arm.state
        .add_offset_kinematics(
            "tool",
            "flange",
            nalgebra::Isometry3::translation(0.0, 0.0, 0.2),
        )
        .unwrap();
    struct ToolHeight(Option<KinematicsId>);
    impl Fixture for ToolHeight {
        fn initialize(&mut self, state: &State) -> Result<(), Error> {
            self.0 = Some(state.kinematics_id("tool")?);
            Ok(())
        }
        fn reads(&self) -> Reads<'_> {
            Reads {
                kinematics: self.0.as_slice(),
                ..Reads::NOTHING
            }
        }
        fn size(&self, _state: &State) -> BlockSize {
            BlockSize::objective(1)
        }
        fn update_data(&mut self, ctx: &Context<'_>, b: &mut Block<'_>) -> Result<(), Error> {
            let k = ctx.state.kinematics(self.0.ok_or(Error::NotInitialized)?);
            b.objective.x[(0, 0)] = 1.0;
            b.objective.rhs[0] = k.position().z;
            Ok(())
        }
    }
    let flange = arm.flange;
    let mut c = make(7, Mode::JointIncrement, arm.state);
    c.add("height", ToolHeight(None)).unwrap();
    // Move the flange by hand, without update_offsets: the step must see the moved tool.
    let q = [0.3, -0.1, 0.2, -1.7, 0.0, 1.9, 0.4];
    let (frame, jac) = support::arm::arm_kinematics(&q);
    let k = c.state_mut().kinematics_mut(flange);
    k.frame = frame;
    k.jacobian.copy_from(&jac);
    c.step(0.01);
    let expected = (frame * nalgebra::Isometry3::translation(0.0, 0.0, 0.2))
        .translation
        .vector
        .z;
    assert!((c.optimizer().objective_vector()[0] - expected).abs() < 1e-12);
}

#[test]
fn contradictory_equalities_name_both_fixtures() {
    let eq = |name: &str, v: f64| {
        ConstantFixture::new(
            VfData::new(name).with_piece(
                VfDataPiece::new()
                    .with_equality(row(&[1.0, 0.0]), v1(v))
                    .unwrap(),
            ),
        )
    };
    let mut c = make(2, Mode::JointIncrement, State::new());
    c.add("track", track("track", &[0.5, 0.5])).unwrap();
    c.add("one", eq("one", 1.0)).unwrap();
    c.add("zero", eq("zero", 0.0)).unwrap();
    let cmd = c.step(0.01);
    assert_no_motion(cmd);
    assert!(
        matches!(
            cmd.outcome(),
            CycleStatus::SolverFailed(Status::ContradictoryEqualities | Status::ContradictoryBoth)
        ),
        "{}",
        cmd.outcome()
    );
    let names: Vec<&str> = cmd.report().fixtures().collect();
    assert!(
        names.contains(&"one") && names.contains(&"zero"),
        "{names:?}"
    );
    assert!(!names.contains(&"track"));
}

/// The conflict report and the mode relation do not depend on the backend: the same through Clarabel.
#[test]
fn clarabel_backend_gives_the_same_reports_and_commands() {
    let mut c = make_clarabel(2, Mode::JointIncrement, State::new());
    c.add("track", track("track", &[0.3, 0.4])).unwrap();
    c.add("at least one", at_least("at least one", &[1.0, 0.0], 1.0))
        .unwrap();
    c.add("at most zero", at_least("at most zero", &[-1.0, 0.0], 0.0))
        .unwrap();
    let cmd = c.step(0.01);
    assert_no_motion(cmd);
    let mut names: Vec<&str> = cmd.report().fixtures().collect();
    names.sort();
    assert_eq!(names, ["at least one", "at most zero"]);
    c.deactivate("at most zero").unwrap();
    let x_clarabel = c.step(0.01).x().to_vec();
    let mut n = make(2, Mode::JointIncrement, State::new());
    n.add("track", track("track", &[0.3, 0.4])).unwrap();
    n.add("at least one", at_least("at least one", &[1.0, 0.0], 1.0))
        .unwrap();
    let x_native = n.step(0.01).x().to_vec();
    for j in 0..2 {
        assert!(
            (x_clarabel[j] - x_native[j]).abs() < 1e-7,
            "{x_clarabel:?} vs {x_native:?}"
        );
    }
    assert!((x_native[0] - 1.0).abs() < 1e-9 && (x_native[1] - 0.4).abs() < 1e-9);
}
