//! The guide's complete program (`examples/custom_fixture.rs`): a fixture written with the kit (a handle,
//! the damper parameters and builders, the damper rows) next to library fixtures on the simulated Panda.
//! Its loop, run here at two periods, is OK every cycle, never crosses the ceiling (the tool rests on the
//! 2 mm margin while the target circles 2 cm above it) and tracks at the guidance's default speed cap.

#[allow(dead_code)] // its `main` is the example's
#[path = "../examples/custom_fixture.rs"]
mod custom_fixture;

use custom_fixture::{Ceiling, run};
use saw_controllers::Error;

#[test]
fn the_custom_ceiling_holds_on_the_panda() {
    for dt in [0.001, 0.005] {
        let s = run(2000, dt).unwrap();
        assert_eq!(s.failed_cycles, 0, "dt {dt}");
        assert_eq!(s.samples.len(), 20);
        // Never crosses: not even into the margin band, beyond the arm's second-order term.
        assert!(
            s.min_clearance > 0.002 - 1e-5,
            "dt {dt}: {} m",
            s.min_clearance
        );
        // The target pulls through the ceiling: the tool rests on the margin (the row is active).
        assert!(
            s.min_clearance < 0.002 + 1e-5,
            "dt {dt}: {} m",
            s.min_clearance
        );
        let (_, last) = *s.samples.last().unwrap();
        assert!((last - 0.002).abs() < 1e-4, "dt {dt}: {last} m");
        // Follow's default cap (0.1 m/s), to the arm's nonlinearity.
        assert!(s.max_speed < 0.1 * 1.01, "dt {dt}: {} m/s", s.max_speed);
    }
}

#[test]
fn the_custom_builders_check_as_the_library_does() {
    let c = || Ceiling::new("tool", nalgebra::Vector3::zeros(), 1.0).unwrap();
    for r in [
        c().with_gain(0.0),
        c().with_margin(-1.0),
        c().with_recovery_rate(f64::NAN),
    ] {
        assert!(matches!(
            r,
            Err(Error::InvalidParameter {
                fixture: "Ceiling",
                ..
            })
        ));
    }
    assert!(Ceiling::new("tool", nalgebra::Vector3::zeros(), -1.0).is_err());
}
