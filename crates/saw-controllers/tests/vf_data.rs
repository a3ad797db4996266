//! The original's data model: VfDataPiece, VfData, and ConstantFixture's rows in the tableau.

use nalgebra::{DMatrix, DVector, Isometry3};
use nmr_control_optimizer::{BlockSize, ControlOptimizer};
use saw_controllers::{
    ConstantFixture, Context, Error, Fixture, JointState, Kinematics, Mode, SensorValue, State,
    VfData, VfDataPiece,
};

fn mat(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(r, c, v)
}

fn vec(v: &[f64]) -> DVector<f64> {
    DVector::from_column_slice(v)
}

fn state_with(kin: &[&str], sensors: &[&str]) -> State {
    let mut s = State::new();
    s.add_joint_state(JointState::new("arm", 3)).unwrap();
    for k in kin {
        s.add_kinematics(Kinematics::new(*k, "arm", 3)).unwrap();
    }
    for n in sensors {
        s.add_sensor(SensorValue::new(*n, 6)).unwrap();
    }
    s
}

#[test]
fn piece_setters_getters_and_flags() {
    let mut p = VfDataPiece::new();
    assert!(!p.has_objective() && !p.has_inequality() && !p.has_equality());
    assert_eq!(p.columns(), 0);
    p.set_objective(mat(2, 3, &[1., 0., 0., 0., 1., 0.]), vec(&[1., 2.]))
        .unwrap();
    p.set_inequality(mat(1, 2, &[1., 1.]), vec(&[0.5])).unwrap();
    p.set_variable_name("arm");
    p.set_slack_index(1);
    assert!(p.has_objective() && p.has_inequality() && !p.has_equality());
    assert_eq!(
        (p.objective_rows(), p.inequality_rows(), p.equality_rows()),
        (2, 1, 0)
    );
    assert_eq!(p.columns(), 3);
    assert_eq!(p.objective_vector()[1], 2.0);
    assert_eq!(p.inequality_matrix()[(0, 1)], 1.0);
    assert_eq!(p.variable_name(), "arm");
    assert_eq!(p.slack_index(), Some(1));
    p.set_slack_index(None);
    assert_eq!(p.slack_index(), None);
}

#[test]
fn piece_rejects_mismatched_rows_and_non_finite_data() {
    let mut p = VfDataPiece::new();
    let e = p
        .set_equality(mat(2, 2, &[1., 0., 0., 1.]), vec(&[1.]))
        .unwrap_err();
    assert!(matches!(
        e,
        Error::SizeMismatch {
            expected: 2,
            found: 1,
            ..
        }
    ));
    let e = p
        .set_inequality(mat(1, 2, &[f64::NAN, 0.]), vec(&[1.]))
        .unwrap_err();
    assert!(matches!(e, Error::NonFinite { .. }));
    let e = p
        .set_objective(mat(1, 1, &[1.]), vec(&[f64::INFINITY]))
        .unwrap_err();
    assert!(matches!(e, Error::NonFinite { .. }));
    // Nothing was stored.
    assert!(!p.has_equality() && !p.has_inequality() && !p.has_objective());
}

#[test]
fn data_sums_rows_and_slacks_and_toggles() {
    let a = VfDataPiece::new()
        .with_objective(mat(2, 2, &[1., 0., 0., 1.]), vec(&[0., 0.]))
        .unwrap()
        .with_inequality(mat(1, 2, &[1., 0.]), vec(&[1.]))
        .unwrap();
    let b = VfDataPiece::new()
        .with_inequality(mat(2, 2, &[0., 1., 0., -1.]), vec(&[-1., -1.]))
        .unwrap()
        .with_equality(mat(1, 2, &[1., 1.]), vec(&[0.]))
        .unwrap()
        .with_slack_index(0);
    let mut d = VfData::new("box")
        .with_piece(a)
        .with_piece(b)
        .with_slacks(&[2.0], &[0.5])
        .unwrap();
    assert_eq!(d.name(), "box");
    assert_eq!(d.objective_rows(), 2);
    assert_eq!(d.inequality_rows(), 3);
    assert_eq!(d.equality_rows(), 1);
    assert_eq!(d.num_slacks(), 1);
    assert_eq!(d.size(), BlockSize::new(2, 3, 1).with_slacks(1));
    assert!(d.is_active());
    d.deactivate();
    assert!(!d.is_active());
    d.activate();
    assert!(d.is_active());
    assert!(!d.should_delete());
    d.delete();
    assert!(d.should_delete());
    assert_eq!(d.slack_costs(), &[2.0]);
    assert_eq!(d.slack_limits(), &[0.5]);
}

#[test]
fn set_slacks_checks_lengths_costs_and_limits() {
    let mut d = VfData::new("x");
    assert!(matches!(
        d.set_slacks(&[1.0, 2.0], &[1.0]),
        Err(Error::SizeMismatch { .. })
    ));
    assert!(matches!(
        d.set_slacks(&[f64::NAN], &[1.0]),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        d.set_slacks(&[1.0], &[-1.0]),
        Err(Error::InvalidParameter { .. })
    ));
    assert!(matches!(
        d.set_slacks(&[1.0], &[f64::NAN]),
        Err(Error::InvalidParameter { .. })
    ));
    d.set_slacks(&[1.0], &[f64::INFINITY]).unwrap();
    assert_eq!(d.num_slacks(), 1);
}

#[test]
fn initialize_resolves_names_in_order_and_names_the_missing_one() {
    let state = state_with(&["flange", "tool", "goal"], &["force"]);
    let mut d = VfData::new("follow")
        .with_kinematics_names(["goal", "flange"])
        .with_sensor_names(["force"]);
    assert!(!d.is_initialized_for(&state));
    d.initialize(&state).unwrap();
    assert!(d.is_initialized_for(&state));
    assert_eq!(d.kinematics().len(), 2);
    assert_eq!(state.kinematics(d.kinematics()[0]).name, "goal");
    assert_eq!(state.kinematics(d.kinematics()[1]).name, "flange");
    assert_eq!(state.sensor(d.sensors()[0]).name, "force");

    let mut missing = VfData::new("m").with_kinematics_names(["flange", "camera"]);
    match missing.initialize(&state) {
        Err(Error::UnknownKinematics(n)) => assert_eq!(n, "camera"),
        other => panic!("expected UnknownKinematics, got {other:?}"),
    }
    assert!(!missing.is_initialized_for(&state));
    let mut missing = VfData::new("m").with_sensor_names(["torque"]);
    match missing.initialize(&state) {
        Err(Error::UnknownSensor(n)) => assert_eq!(n, "torque"),
        other => panic!("expected UnknownSensor, got {other:?}"),
    }
    // The error message names it too.
    let msg = VfData::new("m")
        .with_kinematics_names(["camera"])
        .initialize(&state)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("camera"), "{msg}");
}

#[test]
fn initialize_rejects_a_slack_index_beyond_the_slacks() {
    let state = State::new();
    let p = VfDataPiece::new()
        .with_inequality(mat(1, 1, &[1.]), vec(&[1.]))
        .unwrap()
        .with_slack_index(1);
    let mut d = VfData::new("x")
        .with_piece(p)
        .with_slacks(&[1.0], &[1.0])
        .unwrap();
    assert!(matches!(
        d.initialize(&state),
        Err(Error::InvalidParameter {
            parameter: "slack_index",
            ..
        })
    ));
}

/// Runs one fill of `fixture` through the tableau protocol (no solve) and returns the optimizer.
fn fill(fixture: &mut dyn Fixture, n: usize, mode: Mode, dt: f64) -> ControlOptimizer {
    let state = State::new();
    fixture.initialize(&state).unwrap();
    let mut opt = ControlOptimizer::new(n);
    // Another fixture's block before it, so that offsets are exercised.
    let before = BlockSize::new(1, 1, 0).with_slacks(1);
    opt.reset_indices();
    opt.reserve_space(before);
    opt.reserve_space(fixture.size(&state));
    opt.allocate();
    opt.reset_indices();
    opt.block(before).unwrap();
    let ctx = Context::new(&state, mode, dt);
    let mut block = opt.block(fixture.size(&state)).unwrap();
    fixture.update_data(&ctx, &mut block).unwrap();
    opt
}

#[test]
fn constant_fixture_copies_pieces_into_its_block() {
    let a = VfDataPiece::new()
        .with_objective(mat(1, 2, &[1., 2.]), vec(&[3.]))
        .unwrap()
        .with_inequality(mat(1, 3, &[1., 0., -1.]), vec(&[0.25]))
        .unwrap()
        .with_slack_index(1);
    let b = VfDataPiece::new()
        .with_inequality(mat(2, 3, &[0., 1., 0., 0., 0., 1.]), vec(&[-1., -2.]))
        .unwrap()
        .with_equality(mat(1, 3, &[1., 1., 1.]), vec(&[0.5]))
        .unwrap();
    let data = VfData::new("c")
        .with_piece(a)
        .with_piece(b)
        .with_slacks(&[4.0, 5.0], &[0.1, f64::INFINITY])
        .unwrap();
    let mut f = ConstantFixture::new(data);
    assert_eq!(
        f.size(&State::new()),
        BlockSize::new(1, 3, 1).with_slacks(2)
    );
    let opt = fill(&mut f, 3, Mode::JointVelocity, 0.01);
    let (c, d) = (opt.objective_matrix(), opt.objective_vector());
    let (a, b) = (opt.inequality_matrix(), opt.inequality_vector());
    let (e, f_) = (opt.equality_matrix(), opt.equality_vector());
    // Columns: x0 x1 x2 | s0 (first block) s1 s2 (this fixture).
    assert_eq!(c.ncols(), 6);
    // Objective row 1 (after the other block's row 0): [1 2 0 | 0 0 0] = 3.
    assert_eq!(
        (0..6).map(|j| c[(1, j)]).collect::<Vec<_>>(),
        [1., 2., 0., 0., 0., 0.]
    );
    assert_eq!(d[1], 3.0);
    // Inequality rows 1..4: piece a's row softened by this fixture's slack 1 = column 3 + 1 + 1 = 5.
    assert_eq!(
        (0..6).map(|j| a[(1, j)]).collect::<Vec<_>>(),
        [1., 0., -1., 0., 0., 1.]
    );
    assert_eq!(
        (0..6).map(|j| a[(2, j)]).collect::<Vec<_>>(),
        [0., 1., 0., 0., 0., 0.]
    );
    assert_eq!(
        (0..6).map(|j| a[(3, j)]).collect::<Vec<_>>(),
        [0., 0., 1., 0., 0., 0.]
    );
    assert_eq!([b[1], b[2], b[3]], [0.25, -1., -2.]);
    // Equality row 0.
    assert_eq!(
        (0..6).map(|j| e[(0, j)]).collect::<Vec<_>>(),
        [1., 1., 1., 0., 0., 0.]
    );
    assert_eq!(f_[0], 0.5);
    // Slack costs and limits at this fixture's slacks 1 and 2 (slack 0 is the other block's, left 0).
    assert_eq!(
        (0..3).map(|j| opt.slack_costs()[j]).collect::<Vec<_>>(),
        [0., 4., 5.]
    );
    assert_eq!(opt.slack_limits()[1], 0.1);
    assert_eq!(opt.slack_limits()[2], f64::INFINITY);
}

#[test]
fn constant_fixture_in_increments_scales_x_coefficients_by_dt_in_velocity_mode() {
    let p = VfDataPiece::new()
        .with_objective(mat(1, 2, &[1., 2.]), vec(&[3.]))
        .unwrap()
        .with_inequality(mat(1, 2, &[-1., 0.]), vec(&[-0.5]))
        .unwrap();
    let data = VfData::new("c").with_piece(p);
    let mut inc = ConstantFixture::new(data.clone()).stated_in_increments();
    let opt = fill(&mut inc, 2, Mode::JointVelocity, 0.01);
    assert!((opt.objective_matrix()[(1, 0)] - 0.01).abs() < 1e-15);
    assert!((opt.objective_matrix()[(1, 1)] - 0.02).abs() < 1e-15);
    assert_eq!(opt.objective_vector()[1], 3.0);
    assert!((opt.inequality_matrix()[(1, 0)] + 0.01).abs() < 1e-15);
    assert_eq!(opt.inequality_vector()[1], -0.5);
    // In increment mode, and for a plain constant fixture, the rows are as given.
    let opt = fill(&mut inc, 2, Mode::JointIncrement, 0.01);
    assert_eq!(opt.objective_matrix()[(1, 1)], 2.0);
    let mut plain = ConstantFixture::new(data);
    let opt = fill(&mut plain, 2, Mode::JointVelocity, 0.01);
    assert_eq!(opt.objective_matrix()[(1, 1)], 2.0);
}

#[test]
fn constant_fixture_inactive_data_writes_nothing_and_too_wide_pieces_are_errors() {
    let p = VfDataPiece::new()
        .with_objective(mat(1, 3, &[1., 2., 3.]), vec(&[3.]))
        .unwrap();
    let mut f = ConstantFixture::new(VfData::new("c").with_piece(p));
    f.data_mut().deactivate();
    assert_eq!(f.size(&State::new()), BlockSize::default());
    f.data_mut().activate();
    // Three columns for a two-variable controller.
    let state = State::new();
    let mut opt = ControlOptimizer::new(2);
    opt.reset_indices();
    opt.reserve_space(f.size(&state));
    opt.allocate();
    opt.reset_indices();
    let ctx = Context::new(&state, Mode::JointIncrement, 0.01);
    let mut block = opt.block(f.size(&state)).unwrap();
    assert!(matches!(
        f.update_data(&ctx, &mut block),
        Err(Error::SizeMismatch {
            expected: 2,
            found: 3,
            ..
        })
    ));
}

#[test]
fn constant_fixture_reads_its_resolved_state() {
    let mut state = state_with(&["flange"], &["force"]);
    state
        .add_offset_kinematics("tool", "flange", Isometry3::translation(0., 0., 0.1))
        .unwrap();
    let mut f = ConstantFixture::new(
        VfData::new("c")
            .with_kinematics_names(["tool"])
            .with_sensor_names(["force"]),
    );
    assert!(f.reads().kinematics.is_empty());
    f.initialize(&state).unwrap();
    let r = f.reads();
    assert_eq!(r.kinematics, &[state.kinematics_id("tool").unwrap()]);
    assert_eq!(r.sensors, &[state.sensor_id("force").unwrap()]);
}
