//! One full 7-DOF control step (observer + energy monitor + link side + controller + gravity) on
//! the shipped DLR configuration (and with the collision reflex in force, and with hybrid
//! compensation identifying every motor), and the keyframe of the cycle's whole state the daemon writes every
//! `timing.keyframe_hz`: `cargo bench -p frictiond --bench step_7dof`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use frictiond::step_bench::{KeyframeBench, StepBench};

fn step_7dof(c: &mut Criterion) {
    let mut bench = StepBench::shipped();
    c.bench_function("step_7dof", |b| b.iter(|| black_box(bench.step())));
    let mut reacting = StepBench::reacting();
    c.bench_function("step_7dof_reflex", |b| {
        b.iter(|| black_box(reacting.step()))
    });
    let mut hybrid = StepBench::hybrid();
    c.bench_function("step_7dof_hybrid", |b| b.iter(|| black_box(hybrid.step())));
    let mut keyframe = KeyframeBench::shipped();
    c.bench_function("keyframe_save", |b| b.iter(|| black_box(keyframe.save())));
}

criterion_group!(benches, step_7dof);
criterion_main!(benches);
