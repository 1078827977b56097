//! The dynamics routines run in the control loop: they must not touch the heap. A counting global
//! allocator (one per test binary, hence this file) counts allocations made by the current thread.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::hint::black_box;

use frictiond_alloc_counter::{thread_allocations as allocations, CountingAllocator};
use frictiond_model::dynamics::{ArmModel, V7};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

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
