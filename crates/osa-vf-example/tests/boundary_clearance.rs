//! The example's independent boundary measurement agrees with each fixture's own distance query
//! ([`Region::clearance`](saw_controllers::Region::clearance)) on every shipped scenario, cycle by cycle.

use osa_vf_example::boundary::{Boundary, Shape};
use osa_vf_example::scenario::BUILTIN;
use osa_vf_example::{RunOptions, Scenario, Simulation};

/// Cycles per scenario: through the approach and the contact with the boundaries.
const CYCLES: usize = 300;

#[test]
fn fixture_clearance_matches_the_measured_distance() {
    let mut compared = 0;
    for name in BUILTIN {
        let scenario = Scenario::load(name).unwrap();
        let mut sim = Simulation::new(&scenario, &RunOptions::default()).unwrap();
        let boundaries = Boundary::of(&scenario, sim.robot());
        for k in 0..CYCLES.min(scenario.cycles) {
            let inputs = sim.set_inputs();
            let measured: Vec<f64> = boundaries
                .iter()
                .map(|b| b.distance(&inputs.tool, sim.q(), sim.qdot()))
                .collect();
            sim.step();
            for (b, d) in boundaries.iter().zip(&measured) {
                let clearance = b.fixture_clearance(sim.controller());
                if matches!(b.shape, Shape::JointVelocity { .. }) {
                    assert_eq!(clearance, None, "{name} {}", b.name);
                    continue;
                }
                let c = clearance.unwrap_or_else(|| panic!("{name} {}: no clearance", b.name));
                assert!(
                    (c - d).abs() < 1e-9,
                    "{name} cycle {k} {}: fixture {c} vs measured {d}",
                    b.name
                );
                compared += 1;
            }
            sim.apply().unwrap();
        }
    }
    assert!(compared > 0);
}
