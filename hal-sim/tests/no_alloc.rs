//! The simulated cycle does not allocate: plant, sensors, delay line, fault injection (with a
//! delay spike holding and releasing samples) and the watchdog, after construction.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use frictiond_alloc_counter::{thread_allocations, CountingAllocator};
use frictiond_contract::{TorqueCommand, MODE_ACTIVE};
use frictiond_model::config;
use hal_sim::faults::parse_inject;
use hal_sim::sim::Simulator;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn a_simulated_cycle_allocates_nothing() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/dlr-medical.toml");
    let mut c = config::load(std::path::Path::new(path)).unwrap().config;
    c.plant.delay_samples = 5;
    let valid = config::validate(c).unwrap();
    let faults = [
        parse_inject("delay-spike@0.05+0.01", 7).unwrap(),
        parse_inject("drop@0.1+0.05,fraction=0.5", 7).unwrap(),
        parse_inject("non-finite@0.12,field=tau", 7).unwrap(),
        parse_inject("seq-jump@0.15,by=10", 7).unwrap(),
    ];
    let mut sim = Simulator::new(&valid, &faults).unwrap();
    let mut cmd = TorqueCommand {
        n_joints: 7,
        mode: MODE_ACTIVE,
        ..TorqueCommand::zeroed()
    };
    cmd.u_m[0] = 5.0;
    let before = thread_allocations();
    assert!(before > 0, "the counter sees the set-up allocations");
    let mut published = 0;
    for _ in 0..900 {
        let (samples, _truth) = sim.acquire(sim.sim_time_ns());
        published += samples.len();
        cmd.seq = samples.last().map_or(cmd.seq, |s| s.seq);
        sim.advance(Some(&cmd)).unwrap();
    }
    let after = thread_allocations();
    assert!(published > 700, "{published}");
    assert_eq!(after - before, 0, "allocations in 900 cycles");
}
