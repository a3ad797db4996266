//! The cylinder, cone, rcm and mesh fixtures do not allocate in `size` and `update_data` (the real-time
//! fill), counted with a global allocator. One test in this binary so that no other test's allocations are
//! counted.
mod common;

use common::{ArmState, Q_HOME};
use nalgebra::{Isometry3, Vector3};
use nmr_control_optimizer::ControlOptimizer;
use saw_controllers::fixtures::Cone;
use saw_controllers::fixtures::Cylinder;
use saw_controllers::fixtures::MeshForbiddenRegion;
use saw_controllers::fixtures::Rcm;
use saw_controllers::{Context, Fixture, Mode};

#[path = "support/counting.rs"]
mod counting;

use counting::counted;

#[global_allocator]
static GLOBAL: counting::Counting = counting::Counting;

#[test]
fn fill_does_not_allocate() {
    let mut arm = ArmState::new(&Q_HOME);
    arm.state
        .add_offset_kinematics("tool", "flange", Isometry3::translation(0.0, 0.0, 0.2))
        .unwrap();
    arm.set_q(&Q_HOME);
    let p = arm.state.all_kinematics()[1].position();
    let z = arm.state.all_kinematics()[1].frame.rotation * Vector3::z();
    let mut fixtures: Vec<Box<dyn Fixture>> = vec![
        Box::new(
            Cylinder::inside("tool", p, Vector3::z(), 0.05, 8)
                .unwrap()
                .with_slack(1.0, 0.01)
                .unwrap(),
        ),
        Box::new(
            Cylinder::outside("tool", p + Vector3::new(0.1, 0.0, 0.0), Vector3::z(), 0.02).unwrap(),
        ),
        Box::new(Cone::new("tool", Vector3::z(), z + Vector3::new(0.2, 0.0, 0.0), 0.5).unwrap()),
        Box::new(Rcm::new("tool", Vector3::z(), p - z * 0.1, 8, 0.001).unwrap()),
        Box::new(Rcm::exact("tool", Vector3::z(), p - z * 0.1).unwrap()),
        Box::new(
            MeshForbiddenRegion::cuboid(
                "tool",
                p + Vector3::new(0.0, 0.0, -0.06),
                Vector3::new(0.05, 0.05, 0.05),
                0.03,
            )
            .unwrap()
            .with_slack(1.0, 0.001)
            .unwrap(),
        ),
    ];
    for f in fixtures.iter_mut() {
        f.initialize(&arm.state).unwrap();
    }
    let mut opt = ControlOptimizer::new(7);
    let mut q = Q_HOME;
    let mut total_rows = 0;
    for cycle in 0..20 {
        q[0] += 0.002;
        q[3] += 0.003;
        arm.set_q(&q); // the test arm's FK allocates: outside the counted region
        let ctx = Context {
            state: &arm.state,
            mode: Mode::JointIncrement,
            dt: 0.01,
        };
        opt.reset_indices();
        for f in fixtures.iter() {
            let (size, n) = counted(|| f.size(ctx.state));
            assert_eq!(n, 0, "cycle {cycle}: size allocated");
            opt.reserve_space(size);
        }
        opt.allocate();
        opt.reset_indices();
        for (k, f) in fixtures.iter_mut().enumerate() {
            let size = f.size(ctx.state);
            total_rows += size.inequality_rows + size.equality_rows;
            let (res, n) = counted(|| {
                let mut block = opt.block(size)?;
                f.update_data(&ctx, &mut block)
            });
            res.unwrap();
            assert_eq!(n, 0, "cycle {cycle}: fixture {k} allocated in update_data");
        }
    }
    assert!(total_rows > 20 * 20, "rows were written: {total_rows}");
    // The counter works.
    let (_, n) = counted(|| std::hint::black_box(vec![1u8; 16]));
    assert!(n >= 1);
}
