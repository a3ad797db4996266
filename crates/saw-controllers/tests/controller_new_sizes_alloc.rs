//! A cycle whose sizes are new still allocates nothing: the fixtures' largest blocks
//! ([`Fixture::max_size`]) are reserved when they are added, so that a recovery slack appearing when the tool
//! enters a margin band (a tableau with more slack columns than any cycle before, though no more rows) does
//! not reallocate the tableau in the cycle.

mod support;

use nalgebra::Vector3;
use nmr_control_optimizer::BlockSize;
use saw_controllers::fixtures::{Damping, JointVelocityLimits, MeshForbiddenRegion, Plane};
use saw_controllers::{Controller, Fixture, Mode};
use support::arm::{ArmState, Q_HOME};

use support::counting;
use support::counting::counted;

#[global_allocator]
static GLOBAL: counting::Counting = counting::Counting;

/// The arm at home, the tool 0.1 m past the flange; two floors 4 and 6 mm under the tool with margins of
/// 10 mm (the tool starts inside both bands when the flange is lowered back), joint speed limits.
fn controller() -> (Controller, f64) {
    let mut arm = ArmState::new(&Q_HOME);
    arm.state
        .add_offset_kinematics(
            "tool",
            "flange",
            nalgebra::Isometry3::translation(0.0, 0.0, 0.1),
        )
        .unwrap();
    let tool = arm.state.kinematics_id("tool").unwrap();
    let z = arm.state.kinematics(tool).position().z;
    let mut c = Controller::new(7, Mode::JointVelocity, arm.state);
    c.add("damping", Damping::new(7, 0.01).unwrap()).unwrap();
    for (name, depth) in [("floor a", 0.004), ("floor b", 0.006)] {
        let plane = Plane::new("tool", Vector3::z(), Vector3::new(0.0, 0.0, z - depth))
            .unwrap()
            .with_margin(0.01)
            .unwrap();
        c.add(name, plane).unwrap();
    }
    c.add("speed", JointVelocityLimits::new("arm", &[1.0; 7]).unwrap())
        .unwrap();
    (c, z)
}

/// Moves the flange (and so the tool) up by `lift` metres from home, in place.
fn lift_flange(c: &mut Controller, home_z: f64, lift: f64) {
    let state = c.state_mut();
    let flange = state.kinematics_id("flange").unwrap();
    state.kinematics_mut(flange).frame.translation.vector.z = home_z + lift;
}

#[test]
fn entering_two_margin_bands_after_a_steady_run_allocates_nothing() {
    let (mut c, _) = controller();
    let flange = c.state().kinematics_id("flange").unwrap();
    let home_z = c.state().kinematics(flange).frame.translation.vector.z;
    // Steady outside every band (the tool 50 mm up): the tableau has no recovery slack.
    for _ in 0..20 {
        lift_flange(&mut c, home_z, 0.05);
        let cmd = c.step(0.001);
        assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
        assert!(cmd.slacks().is_empty(), "{:?}", cmd.slacks());
    }
    // Back down: inside both margin bands, two recovery slacks appear.
    let (slacks, n) = counted(|| {
        lift_flange(&mut c, home_z, 0.0);
        let cmd = c.step(0.001);
        assert!(cmd.outcome().is_ok(), "{}", cmd.outcome());
        cmd.slacks().len()
    });
    assert_eq!(slacks, 2, "both floors recover");
    assert_eq!(n, 0, "{n} allocations in the cycle that entered the bands");
    // And out again, and in again: still nothing.
    let (_, n) = counted(|| {
        for lift in [0.05, 0.0, 0.05, 0.0] {
            lift_flange(&mut c, home_z, lift);
            assert!(c.step(0.001).outcome().is_ok());
        }
    });
    assert_eq!(n, 0, "{n} allocations moving in and out of the bands");
}

/// The default bound adds the recovery slack to the size seen outside; a mesh bounds its rows by its
/// `max_rows`; a fixture without a recovery slack is bounded by its size.
#[test]
fn max_size_covers_the_recovery_slack_and_the_rows_within_reach() {
    let (c, z) = controller();
    let state = c.state();
    let plane = c.get::<Plane>("floor a").unwrap();
    assert_eq!(plane.size(state), BlockSize::inequality(1).with_slacks(1));
    assert_eq!(plane.max_size(state), plane.size(state));
    let far = Plane::new("tool", Vector3::z(), Vector3::new(0.0, 0.0, z - 1.0)).unwrap();
    assert_eq!(far.size(state), BlockSize::inequality(1));
    assert_eq!(far.max_size(state), BlockSize::inequality(1).with_slacks(1));
    let damping = c.get::<Damping>("damping").unwrap();
    assert_eq!(damping.max_size(state), damping.size(state));
    let mesh = MeshForbiddenRegion::cuboid(
        "tool",
        Vector3::new(1.0, 1.0, 1.0),
        Vector3::new(0.1, 0.1, 0.1),
        0.05,
    )
    .unwrap()
    .with_max_rows(10)
    .unwrap();
    let max = mesh.max_size(state);
    assert_eq!(max, BlockSize::inequality(10 + 6).with_slacks(1));
}
