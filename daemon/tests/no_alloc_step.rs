//! `Controller::step` performs no heap allocation: a counting global allocator around many
//! cycles of closed-loop control, faults, setpoints and resets.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

mod common;

use common::{coulomb_viscous, decoupled_config, FlexPlant};
use frictiond::controller::{Controller, Step, StepInput};
use frictiond_alloc_counter::{thread_allocations, CountingAllocator};
use frictiond_contract::Setpoint;
use frictiond_model::config::{CompensationMode, TrajectoryKind};
use frictiond_model::dynamics::V7;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn step_does_not_allocate() {
    for (kind, mode) in [
        (TrajectoryKind::Periodic, CompensationMode::Observer),
        (TrajectoryKind::PointToPoint, CompensationMode::Observer),
        (TrajectoryKind::Setpoint, CompensationMode::Observer),
        (TrajectoryKind::Periodic, CompensationMode::Hybrid),
        (TrajectoryKind::PointToPoint, CompensationMode::Hybrid),
    ] {
        let valid = decoupled_config(|c| {
            c.trajectory.kind = kind;
            c.compensation.mode = mode;
        });
        let mut ctl = Controller::of(&valid);
        let mut plant = FlexPlant::new(&valid, coulomb_viscous(&valid));
        let dt = ctl.dt();
        let mut sp = Setpoint::zeroed();
        sp.n_joints = 7;
        sp.valid_for_ns = u64::MAX / 2;
        let first = plant.sample();

        let before = thread_allocations();
        ctl.reset(&first, 0.0);
        let mut u = V7::zeros();
        for k in 1..3000u64 {
            plant.step(&u, dt, 5);
            let mut s = plant.sample();
            if k % 500 == 0 {
                s.tau[3] = f64::NAN; // a fault, then a reset
            }
            sp.seq = k;
            sp.q_d = [1e-4 * k as f64; 7];
            let _ = ctl.offer_setpoint(&sp);
            let input = StepInput {
                now_ns: k,
                ..StepInput::nominal(dt, k as f64 * dt)
            };
            let Step { command: cmd, .. } = ctl.step(&s, &input);
            if ctl.is_poisoned() {
                ctl.reset(&plant.sample(), k as f64 * dt);
            }
            u = V7::from_column_slice(&cmd.u_m);
        }
        let allocations = thread_allocations() - before;
        assert_eq!(
            allocations, 0,
            "{kind:?}, {mode:?}: {allocations} allocations in the loop"
        );
    }
    // The counter does count.
    let before = thread_allocations();
    drop(std::hint::black_box(Vec::<u8>::with_capacity(16)));
    assert!(thread_allocations() > before);
}
