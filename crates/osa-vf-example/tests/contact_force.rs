//! The force each region fixture exerted ([`Boundary::fixture_force`], through
//! `Controller::contact`): zero away from the boundary, positive when the target drives the tool into it,
//! the same number in increment and velocity mode for the same run, and the report's peak force is the
//! largest of the run.

use osa_vf_example::boundary::Boundary;
use osa_vf_example::scenario::ModeSpec;
use osa_vf_example::{RunOptions, Scenario, Summary, run_scenario};

/// The index of boundary `name` in a run.
fn boundary(r: &osa_vf_example::RunResult, name: &str) -> usize {
    r.boundaries.iter().position(|b| b == name).unwrap()
}

#[test]
fn the_table_pushes_only_when_the_tool_is_on_it() {
    let scenario = Scenario::load("teleoperation").unwrap();
    let r = run_scenario(&scenario, &RunOptions::default()).unwrap();
    let table = boundary(&r, "table");
    let mut pressed = 0;
    for k in 0..r.records.len() {
        let (d, f) = (r.distance(k, table), r.force(k, table));
        assert!(f >= 0.0, "cycle {k}: force {f}");
        // The tool moves at most 0.1 mm per cycle: the plane's row can be active only within reach.
        if d > 1e-3 {
            assert_eq!(f, 0.0, "cycle {k}: force {f} at {d} m");
        }
        if f > 0.0 {
            pressed += 1;
        }
    }
    assert!(pressed > 100, "{pressed} cycles pressed on the table");
    let summary = Summary::of(&r);
    let peak = summary
        .peak_forces
        .iter()
        .find(|p| p.boundary == "table")
        .unwrap();
    assert_eq!(Some(peak.force), r.peak_force(table));
    assert_eq!(peak.unit, "obj/m");
    assert!(
        !summary
            .peak_forces
            .iter()
            .any(|p| p.boundary == "joint velocity limits"),
        "joint velocity limits are no region fixture"
    );
}

#[test]
fn the_force_is_the_same_in_both_modes() {
    let increment = Scenario::load("teleoperation").unwrap();
    let mut velocity = increment.clone();
    velocity.mode = ModeSpec::Velocity;
    let options = RunOptions {
        cycles: Some(2500),
        backend: None,
    };
    let a = run_scenario(&increment, &options).unwrap();
    let b = run_scenario(&velocity, &options).unwrap();
    let shapes: Vec<&Boundary> = a.boundary_shapes.iter().collect();
    let mut compared = 0;
    for (i, shape) in shapes.iter().enumerate() {
        if shape.force_unit().is_none() {
            continue;
        }
        let peak = a.peak_force(i).unwrap();
        for k in 0..a.records.len() {
            let (fa, fb) = (a.force(k, i), b.force(k, i));
            assert!(
                (fa - fb).abs() <= 1e-6 * peak.max(1e-9),
                "{} cycle {k}: increment {fa}, velocity {fb}",
                shape.name
            );
            compared += usize::from(fa > 0.0);
        }
    }
    assert!(compared > 100, "{compared} cycles with a force");
}
