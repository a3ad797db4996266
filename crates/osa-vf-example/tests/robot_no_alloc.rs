//! Forward kinematics and the Jacobian into preallocated storage do not allocate.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{Isometry3, Matrix6xX};
use osa_vf_example::Robot;

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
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
    let mut acc = 0.0;
    for k in 0..1000 {
        q[0] = 0.001 * k as f64;
        robot.forward_kinematics(&q, &mut frame, &mut jac).unwrap();
        acc += frame.translation.vector.x + jac[(0, 0)];
        acc += robot.tip_frame(&q).unwrap().translation.vector.z;
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(acc.is_finite());
    assert_eq!(after - before, 0, "allocations in the FK loop");
}
