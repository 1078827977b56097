//! One full 7-DOF control step (observer + energy monitor + controller + gravity) on the shipped
//! DLR configuration: `cargo bench -p frictiond --bench step_7dof`.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use frictiond::controller::{Controller, StepInput};
use frictiond_shared::config::load;
use frictiond_shared::contract::SensorSample;

fn step_7dof(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/dlr-medical.toml");
    let valid = load(std::path::Path::new(path)).expect("shipped configuration");
    let mut ctl = Controller::new(&valid);
    let dt = ctl.dt();
    let mut s = SensorSample::zeroed();
    s.n_joints = 7;
    s.theta_m = [0.1, 0.5, 0.4, -0.9, -1.1, 0.4, 0.6];
    s.tau = [0.5, -30.0, 2.0, 10.0, 1.0, -0.2, 0.1];
    ctl.reset(&s, 0.0);
    let mut k = 0u64;
    c.bench_function("step_7dof", |b| {
        b.iter(|| {
            k += 1;
            s.seq = k;
            // A moving sample so no branch is trivially predictable.
            s.theta_m[0] = 0.1 + 1e-4 * (k % 1000) as f64;
            let out = ctl.step(black_box(&s), &StepInput::nominal(dt, k as f64 * dt));
            black_box(out)
        })
    });
}

criterion_group!(benches, step_7dof);
criterion_main!(benches);
