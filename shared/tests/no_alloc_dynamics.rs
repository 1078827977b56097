//! The dynamics routines run in the control loop: they must not touch the heap. A counting global
//! allocator (one per test binary, hence this file) counts allocations made by the current thread.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;

use frictiond_shared::dynamics::{ArmModel, V7};

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    // try_with: the thread-local may already be gone while a thread is torn down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

struct Counting;

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(|c| c.get())
}

#[test]
fn dynamics_routines_do_not_allocate() {
    let arm = ArmModel::lwr_default();
    let q = V7::from_column_slice(&[0.3, -0.7, 1.1, -1.4, 0.5, 0.9, -0.2]);
    let qd = V7::from_column_slice(&[0.5, -1.0, 0.8, 0.3, -0.6, 1.2, 2.0]);
    let qdd = V7::from_column_slice(&[-1.0, 0.4, 0.2, -0.9, 1.5, -0.3, 0.7]);

    // The counter itself works.
    let before = allocations();
    black_box(Box::new(black_box(1u8)));
    assert_eq!(allocations(), before + 1);

    let before = allocations();
    let mut sink = 0.0;
    for _ in 0..10 {
        let arm = black_box(&arm);
        sink += arm
            .rnea(black_box(&q), black_box(&qd), black_box(&qdd))
            .sum();
        sink += arm.gravity(black_box(&q)).sum();
        sink += arm.coriolis(black_box(&q), black_box(&qd)).sum();
        sink += arm.mass_matrix(black_box(&q)).sum();
        sink += arm.coriolis_matrix(black_box(&q), black_box(&qd)).sum();
        sink += arm.kinetic_energy(black_box(&q), black_box(&qd));
        sink += arm.potential_energy(black_box(&q));
        sink += arm.gravity_lipschitz_bound();
    }
    let after = allocations();
    black_box(sink);
    assert_eq!(after - before, 0, "dynamics routines allocated");
}
