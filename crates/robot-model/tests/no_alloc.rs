//! A steady cycle (forward kinematics of every link, point Jacobians, the state's kinematics written)
//! allocates nothing.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{Isometry3, Matrix6xX, Point3};
use robot_model::{LinkFrame, StateWriter, World, panda};
use saw_controllers::{JointState, Kinematics, State};

/// Counts the allocations of the thread that turned counting on (not the test harness's).
struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.try_with(|c| c.get()).unwrap_or(false) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        // SAFETY: forwarded to the system allocator with the caller's layout.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: ptr was allocated by System with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_two_arm_cycle_does_not_allocate() {
    let arm = panda::model();
    let world = World::new()
        .add("left", &arm, Isometry3::translation(0.0, 0.4, 0.0))
        .unwrap()
        .add("right", &arm, Isometry3::translation(0.0, -0.4, 0.0))
        .unwrap()
        .build();
    let n = world.dof();
    let mut state = State::new();
    state.add_joint_state(JointState::new("arms", n)).unwrap();
    state
        .add_kinematics(Kinematics::new("left_tool", "arms", n))
        .unwrap();
    state
        .add_kinematics(Kinematics::new("right_elbow", "arms", n))
        .unwrap();
    let writer = StateWriter::new(
        &world,
        &state,
        &[
            LinkFrame::new("left_tool", "left/panda_link8")
                .with_tip(Isometry3::translation(0.0, 0.0, 0.1)),
            LinkFrame::new("right_elbow", "right/panda_link4"),
        ],
    )
    .unwrap();
    let mut poses = world.link_poses();
    let mut jac = Matrix6xX::zeros(n);
    let mut q = vec![0.1; n];
    let qdot = vec![0.05; n];
    let link = world.link_id("right/panda_link6").unwrap();
    world.forward_kinematics(&q, &mut poses).unwrap();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTING.with(|c| c.set(true));
    let mut acc = 0.0;
    for k in 0..1000 {
        q[0] = 0.001 * k as f64;
        world.forward_kinematics(&q, &mut poses).unwrap();
        let p = poses[link.index()] * Point3::new(0.0, 0.05, 0.0);
        world.point_jacobian(&poses, link, &p, &mut jac).unwrap();
        writer
            .write_with_velocities(&world, &poses, &qdot, &mut state)
            .unwrap();
        let mut frame = Isometry3::identity();
        world
            .frame_jacobian(
                &q,
                link,
                &Isometry3::translation(0.0, 0.0, 0.1),
                &mut frame,
                &mut jac,
            )
            .unwrap();
        acc += frame.translation.vector.x;
        acc += jac[(0, 8)] + world.link_pose(&q, link).unwrap().translation.vector.z;
    }
    COUNTING.with(|c| c.set(false));
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(acc.is_finite());
    assert_eq!(after - before, 0, "allocations in the kinematics cycle");
}
