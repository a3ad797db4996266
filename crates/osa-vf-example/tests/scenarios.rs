//! Every shipped scenario runs headless and shows what its file promises: the boundaries hold, the target
//! is tracked where it may be, the conflict holds still and reports both planes' blocked recoveries, the
//! softened conflict yields as documented.

use nalgebra::Vector3;
use osa_vf_example::boundary::Boundary;
use osa_vf_example::{Error, Robot, RunOptions, RunResult, Scenario, Summary, run_scenario};

fn run(name: &str) -> (Scenario, RunResult, Summary) {
    let s = Scenario::load(name).unwrap();
    let r = run_scenario(&s, &RunOptions::default()).unwrap();
    let m = Summary::of(&r);
    (s, r, m)
}

fn assert_safe(s: &Scenario, r: &RunResult, m: &Summary) {
    assert_eq!(m.failed_cycles, 0, "{:?}", r.failures);
    assert_eq!(m.cycles, s.cycles);
    assert!(
        m.worst_violation <= s.expect.max_violation,
        "{}: {} crossed by {}",
        s.name,
        m.worst_boundary.as_deref().unwrap_or("?"),
        m.worst_violation
    );
    assert!(
        r.records
            .iter()
            .all(|c| c.tool.iter().all(|v| v.is_finite()))
    );
}

/// The smallest distance of the target itself to a named Cartesian boundary over the run.
fn target_min_distance(s: &Scenario, r: &RunResult, boundary: &str) -> f64 {
    let b = Boundary::of(s, &Robot::panda())
        .into_iter()
        .find(|b| b.name == boundary)
        .unwrap();
    r.records
        .iter()
        .filter_map(|c| c.target)
        .map(|g| b.point_distance(&Vector3::from(g)).unwrap())
        .fold(f64::INFINITY, f64::min)
}

fn boundary_index(r: &RunResult, name: &str) -> usize {
    r.boundaries.iter().position(|b| b == name).unwrap()
}

#[test]
fn teleoperation_tracks_what_it_may_and_never_crosses() {
    let (s, r, m) = run("teleoperation");
    assert_safe(&s, &r, &m);
    // The operator's target does leave the allowed region: through the table and out of the tube.
    assert!(target_min_distance(&s, &r, "table") < -0.03);
    assert!(target_min_distance(&s, &r, "tube") < -0.02);
    // The tool goes to the table and stops there (contact), and stays in the tube.
    let table = boundary_index(&r, "table");
    assert!(r.min_distance(table) < 1e-3 && r.min_distance(table) > -s.expect.max_violation);
    let tube = boundary_index(&r, "tube");
    assert!(r.min_distance(tube) > -s.expect.max_violation);
    // Where the target is admissible, it is tracked.
    let tol = s.expect.tracking_tolerance.unwrap();
    assert!(m.judged_cycles > 1000, "{}", m.judged_cycles);
    assert!(m.tracking_max.unwrap() <= tol, "{:?}", m.tracking_max);
}

#[test]
fn surgical_shaft_stays_in_the_trocar_while_the_tip_tracks() {
    let (s, r, m) = run("surgical");
    assert_safe(&s, &r, &m);
    let trocar = boundary_index(&r, "trocar");
    assert!(r.min_distance(trocar) > -s.expect.max_violation);
    // The tip moved several centimetres about the loop (the shaft did pivot).
    let xs: Vec<f64> = r.records.iter().map(|c| c.tool[0]).collect();
    let span = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - xs.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(span > 0.05, "{span}");
    assert!(m.tracking_max.unwrap() <= s.expect.tracking_tolerance.unwrap());
}

#[test]
fn cooperative_slides_along_the_axis_and_stops_at_the_box() {
    let (s, r, m) = run("cooperative");
    assert_safe(&s, &r, &m);
    let last = r.records.last().unwrap();
    // The hand pushed past the box; the tool stopped at its face (y = 0.14) and is still pushed.
    assert!(
        last.tool[1] > 0.135 && last.tool[1] <= 0.14 + s.expect.max_violation,
        "{:?}",
        last.tool
    );
    assert!(last.force[1] > 10.0, "{:?}", last.force);
    // It stayed near the guidance axis (x = 0.307, z = 0.49) although the hand strayed 13 mm off it.
    for c in &r.records {
        let off = ((c.tool[0] - 0.307).powi(2) + (c.tool[2] - 0.49).powi(2)).sqrt();
        assert!(off < 3e-3, "{off} at t = {}", c.t);
    }
}

#[test]
fn conflict_holds_still_inside_both_planes() {
    // The tool starts inside both planes' forbidden sides: each plane's recovery row forbids going deeper,
    // and x = 0 satisfies both, so the arm holds its height every cycle with status OK.
    let (s, r, m) = run("conflict");
    assert!(!s.expect.infeasible);
    assert_eq!(m.failed_cycles, 0, "{:?}", r.failures);
    assert!(r.records.iter().all(|c| c.status == "OK"));
    let z0 = r.records[0].tool[2];
    for c in &r.records {
        assert!(
            (c.tool[2] - z0).abs() < 1e-6,
            "z {} at t = {}",
            c.tool[2],
            c.t
        );
    }
    // A frozen arm reporting OK says why: both planes' recoveries are blocked every cycle, and the
    // certificate of their push-outs made hard names the two planes, holding each other, and nothing else.
    assert_eq!(r.blocked_cycles, s.cycles);
    assert_eq!(r.blocked_fixtures, ["floor", "ceiling"]);
    let mut held = r.holding_fixtures.clone();
    held.sort();
    assert_eq!(held, ["ceiling", "floor"]);
    assert_eq!(m.blocked_cycles, s.cycles);
    let table = osa_vf_example::report::table(std::slice::from_ref(&m));
    let line = table
        .lines()
        .find(|l| l.starts_with("  conflict: blocked recovery: "))
        .unwrap_or_else(|| panic!("{table}"));
    assert!(
        line.starts_with("  conflict: blocked recovery: floor, ceiling in 500 of 500 cycles"),
        "{line}"
    );
}

#[test]
fn softened_conflict_settles_at_the_weighted_compromise() {
    let (s, r, m) = run("conflict-softened");
    assert_safe(&s, &r, &m);
    // Slack costs 2 (floor, z >= 0.52) and 1 (ceiling, z <= 0.46): z* = (4 * 0.52 + 0.46) / 5.
    let z_star = (4.0 * 0.52 + 0.46) / 5.0;
    let z = r.records.last().unwrap().tool[2];
    assert!((z - z_star).abs() < 5e-4, "z = {z}, z* = {z_star}");
    let floor = boundary_index(&r, "floor");
    let ceiling = boundary_index(&r, "ceiling");
    let k = r.records.len() - 1;
    // The costlier plane yields a quarter as much.
    let ratio = r.distance(k, floor) / r.distance(k, ceiling);
    assert!((ratio - 0.25).abs() < 0.02, "{ratio}");
}

#[test]
fn a_parameter_the_library_rejects_names_the_fixture() {
    let text = osa_vf_example::scenario::builtin_text("teleoperation")
        .unwrap()
        .replace("\"radius\": 0.05", "\"radius\": -0.05");
    let s = Scenario::from_json(&text, "bad").unwrap();
    match run_scenario(&s, &RunOptions::default()) {
        Err(Error::Scenario { fixture, field, .. }) => {
            assert_eq!(fixture.as_deref(), Some("tube"));
            assert_eq!(field.as_deref(), Some("radius"));
        }
        other => panic!("expected a scenario error, got {other:?}"),
    }
}

/// The cycle-at-a-time `Simulation` is the loop `run_scenario` runs, and every record's fill and solve
/// times lie within its step time (the controller times them inside `step`).
#[test]
fn the_simulation_is_the_loop_of_run_scenario_and_times_nest() {
    use osa_vf_example::Simulation;
    let s = Scenario::load("teleoperation").unwrap();
    let options = RunOptions {
        cycles: Some(600),
        ..RunOptions::default()
    };
    let r = run_scenario(&s, &options).unwrap();
    let mut sim = Simulation::new(&s, &options).unwrap();
    sim.advance(300).unwrap();
    let snapshot = sim.snapshot();
    sim.advance(300).unwrap();
    assert_eq!(sim.cycle(), 600);
    assert_eq!(sim.q(), &r.final_q[..]);
    sim.restore(&snapshot).unwrap();
    assert_eq!(sim.cycle(), 300);
    sim.advance(300).unwrap();
    // The solver's warm start is not restored: the same optimum, up to rounding.
    assert!(
        sim.q()
            .iter()
            .zip(&r.final_q)
            .all(|(a, b)| (a - b).abs() < 1e-12)
    );
    for c in &r.records {
        assert!(c.status == "OK", "{}", c.status);
        assert!(c.fill_us > 0.0 && c.solve_us > 0.0, "{c:?}");
        // The parts are measured inside the step's interval.
        assert!(c.fill_us + c.solve_us <= c.step_us, "{c:?}");
    }
}
