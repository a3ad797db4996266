//! Forward kinematics and the Jacobian into preallocated storage do not allocate.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{Isometry3, Matrix6xX};
use osa_vf_example::Robot;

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
fn forward_kinematics_does_not_allocate() {
    let robot = Robot::panda();
    let mut frame = Isometry3::identity();
    let mut jac = Matrix6xX::zeros(7);
    let mut q = [0.1, -0.5, 0.2, -2.0, 0.1, 1.5, 0.7];
    robot.forward_kinematics(&q, &mut frame, &mut jac).unwrap();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTING.with(|c| c.set(true));
    let mut acc = 0.0;
    for k in 0..1000 {
        q[0] = 0.001 * k as f64;
        robot.forward_kinematics(&q, &mut frame, &mut jac).unwrap();
        acc += frame.translation.vector.x + jac[(0, 0)];
        acc += robot.tip_frame(&q).unwrap().translation.vector.z;
    }
    COUNTING.with(|c| c.set(false));
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(acc.is_finite());
    assert_eq!(after - before, 0, "allocations in the FK loop");
}
