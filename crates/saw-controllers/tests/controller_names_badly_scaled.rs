//! A cycle the solver cannot finish (its iteration limit) names the fixtures responsible: there is no
//! certificate, so the report names the fixture whose rows' scale stands out from the others'
//! ([`SCALE_SPREAD`]), or the one farthest from the others when none stands out that far.

use nalgebra::{DMatrix, DVector};
use nmr_control_optimizer::{Settings, Status};
use saw_controllers::{
    ConstantFixture, Controller, CycleStatus, Mode, SCALE_SPREAD, State, VfData, VfDataPiece,
};

fn constant(name: &str, piece: VfDataPiece) -> ConstantFixture {
    ConstantFixture::new(VfData::new(name).with_piece(piece))
}

/// Track x = (1, 2) under x0 <= 0.5 (written scaled by `scale`) and x1 <= 0.5: two rows must be added to
/// the active set, and the solver may make `max_iterations` changes.
fn controller(scale: f64, max_iterations: usize) -> Controller {
    let settings = Settings {
        max_iterations,
        warm_start: false,
        ..Settings::default()
    };
    let mut c = Controller::with_settings(2, Mode::JointIncrement, State::new(), settings).unwrap();
    let track = VfDataPiece::new()
        .with_objective(DMatrix::identity(2, 2), DVector::from_vec(vec![1.0, 2.0]))
        .unwrap();
    c.add("track", constant("track", track)).unwrap();
    let wall = VfDataPiece::new()
        .with_inequality(
            DMatrix::from_row_slice(1, 2, &[-scale, 0.0]),
            DVector::from_element(1, -0.5 * scale),
        )
        .unwrap();
    c.add("wall", constant("wall", wall)).unwrap();
    let side = VfDataPiece::new()
        .with_inequality(
            DMatrix::from_row_slice(1, 2, &[0.0, -1.0]),
            DVector::from_element(1, -0.5),
        )
        .unwrap();
    c.add("side", constant("side", side)).unwrap();
    c
}

#[test]
fn an_iteration_limit_names_the_fixture_with_the_extreme_rows() {
    let mut c = controller(1e12, 1);
    let cmd = c.step(0.001);
    assert!(
        matches!(
            cmd.outcome(),
            CycleStatus::SolverFailed(Status::IterationLimit)
        ),
        "{}",
        cmd.outcome()
    );
    assert_eq!(cmd.x(), [0.0, 0.0]);
    let named: Vec<&str> = cmd.report().fixtures().collect();
    assert_eq!(named, ["wall"], "{}", cmd.report());
    let b = &cmd.report().badly_scaled()[0];
    assert_eq!(b.scale, 1e12);
    // The median of the three fixtures' scales (2, 1e12, 1).
    assert_eq!(b.median, 2.0);
    assert!(b.scale / b.median >= SCALE_SPREAD);
    assert!(
        cmd.report()
            .to_string()
            .contains("badly scaled fixtures: wall")
    );
}

#[test]
fn with_no_extreme_rows_the_farthest_fixture_is_named() {
    let mut c = controller(1e3, 1);
    let cmd = c.step(0.001);
    assert!(
        matches!(
            cmd.outcome(),
            CycleStatus::SolverFailed(Status::IterationLimit)
        ),
        "{}",
        cmd.outcome()
    );
    let named: Vec<&str> = cmd.report().fixtures().collect();
    assert_eq!(named, ["wall"], "{}", cmd.report());
}

#[test]
fn an_optimal_cycle_names_nobody() {
    let mut c = controller(1e12, 100);
    let cmd = c.step(0.001);
    assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
    assert!((cmd.x()[0] - 0.5).abs() < 1e-9 && (cmd.x()[1] - 0.5).abs() < 1e-9);
    assert!(cmd.report().is_empty(), "{}", cmd.report());
}
