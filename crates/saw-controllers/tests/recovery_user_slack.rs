//! The kit's one recovery rule with a user's slack (issue 16 §1.2-1.3): a region softened by a slack of
//! limit l may yield by l / gain, no more; past that depth the slack comes off the row and the point is
//! pushed out at the recovery rate, never faster, whatever the slack's limit and cost. (The kit's first
//! version kept the slack on those rows and raised the push-out cap to `rate dt + l`: an expensive slack
//! of 10 mm then pushed the point out by millimetres per cycle, metres per second.)
mod support;

use support::point_robot::PointLoop;

use nalgebra::Vector3;
use saw_controllers::fixtures::Plane;
use saw_controllers::fixtures::Sphere;
use saw_controllers::fixtures::kit::CARTESIAN_RECOVERY_RATE;

const LIMIT: f64 = 0.01;

/// Runs a point started `depth` past the margin of `region` (its gap along z is p.z for the plane), the
/// target pulling it deeper, and checks: every cycle OK (PointLoop panics otherwise), never deeper, at
/// most `rate dt` out per cycle while past the slack's allowance, and back to the allowance within
/// ceil((depth - l) / (rate dt)) cycles plus one.
fn check(
    dt: f64,
    start: Vector3<f64>,
    gap: impl Fn(&Vector3<f64>) -> f64,
    region: impl saw_controllers::Fixture + 'static,
) {
    let target = start - Vector3::z() * 0.1;
    let mut run = PointLoop::new(start, target, 1.0, region, Some(0.5), dt);
    let depth = -gap(&start);
    let budget = ((depth - LIMIT) / (CARTESIAN_RECOVERY_RATE * dt)).ceil() as usize + 1;
    let mut g = gap(&run.p);
    let mut back = None;
    for k in 0..budget + 5 {
        let before = g;
        run.step();
        g = gap(&run.p);
        // (Back to within the recovery slack's yield under the pull: nanometres.)
        if before + LIMIT < -1e-8 {
            assert!(
                g >= before - 1e-12,
                "dt {dt} cycle {k}: deeper, {before} -> {g}"
            );
            assert!(
                g - before <= CARTESIAN_RECOVERY_RATE * dt * (1.0 + 1e-9) + 1e-15,
                "dt {dt} cycle {k}: pushed out by {} m in one cycle, more than rate dt = {}",
                g - before,
                CARTESIAN_RECOVERY_RATE * dt
            );
        } else if back.is_none() {
            back = Some(k);
        }
    }
    let back = back.unwrap_or_else(|| panic!("dt {dt}: never back within the allowance, gap {g}"));
    assert!(
        back <= budget,
        "dt {dt}: back within the allowance after {back} cycles, budget {budget}"
    );
    // Never deeper than the allowance again (the pull goes on).
    assert!(g + LIMIT >= -1e-9, "dt {dt}: gap {g}");
}

#[test]
fn expensive_slack_past_its_limit_recovers_at_the_rate() {
    for dt in [0.001, 0.02] {
        let plane = Plane::new("p", Vector3::z(), Vector3::zeros())
            .unwrap()
            .with_slack(1e3, LIMIT)
            .unwrap();
        check(dt, Vector3::new(0.0, 0.0, -0.03), |p| p.z, plane);
    }
}

#[test]
fn cheap_slack_past_its_limit_is_never_deeper_and_recovers() {
    for dt in [0.001, 0.02] {
        let sphere = Sphere::outside("p", Vector3::zeros(), 0.1)
            .unwrap()
            .with_slack(1e-3, LIMIT)
            .unwrap();
        // 30 mm inside a sphere of radius 0.1, on the z axis: the gap is |p| - 0.1.
        check(dt, Vector3::new(0.0, 0.0, 0.07), |p| p.norm() - 0.1, sphere);
    }
}
