//! Throughput benchmark (`cargo bench -p hal-sim`): simulated seconds per wall second for the
//! 7-DOF robot at 3 kHz control (shipped configuration: 4 substeps, 12 kHz integration, Stribeck
//! friction, sensor noise).
//!
//! 1. plant only: `Simulator::acquire` + `advance` in a loop, no I/O;
//! 2. lockstep over iceoryx2: the real `hal-sim --lockstep` process against a trivial controller
//!    (gravity compensation of the start pose, answering every sample) with its own node in this
//!    process, event-driven on both sides.
//!
//! Both processes are pinned to the same CPU (the last one, where frictiond pins by default): in
//! lockstep they run strictly in turn, and on this VM a wake-up across CPUs costs ~45 us (a pipe
//! ping-pong: ~54 us round trip across CPUs, ~3 us on one), several times the plant step. The
//! unpinned lockstep figure is printed too.
//!
//! Prints the numbers; asserts nothing about time.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::{Duration, Instant};

use common::{active, counter, unique_robot, Controller, HalSim, CONFIG, RATE_HZ};
use frictiond_model::config;

use frictiond_model::dynamics::V7;

fn plant_only(valid: &config::ValidConfig, seconds: f64) -> f64 {
    let cycles = (seconds * RATE_HZ) as u64;
    let wall = hal_sim::plant_bench::run_periods(valid, cycles).as_secs_f64();
    println!(
        "plant only:           {:7.1} simulated s per wall s ({:.2} us per 3 kHz period, {} periods)",
        seconds / wall,
        wall / cycles as f64 * 1e6,
        cycles
    );
    seconds / wall
}

fn lockstep(valid: &config::ValidConfig, seconds: f64, cpu: Option<usize>) -> f64 {
    let robot = unique_robot("bench");
    let ctl = Controller::connect(&robot);
    let hold = valid.model.coupling.torque_to_motor(
        &valid
            .model
            .arm
            .gravity(&V7::from_column_slice(&valid.config.plant.initial_q.0)),
    );
    let mut u = [0.0; 7];
    u.copy_from_slice(hold.as_slice());
    let d = seconds.to_string();
    let c = cpu.map(|c| c.to_string());
    let mut args = vec!["--lockstep", "--duration", &d];
    if let Some(c) = &c {
        args.extend(["--cpu", c]);
    }
    let sim = HalSim::spawn(&robot, &args);
    let cycles = (seconds * RATE_HZ) as usize;
    let mut started: Option<Instant> = None;
    let rec = ctl.run(
        |s, _| {
            started.get_or_insert_with(Instant::now);
            Some(active(s, u))
        },
        |r| r.samples.len() >= cycles,
        Duration::from_secs(600),
    );
    let wall = started.map_or(f64::NAN, |t| t.elapsed().as_secs_f64());
    let (status, stderr) = sim.wait(Duration::from_secs(60));
    assert!(status.success(), "{stderr}");
    assert_eq!(counter(&stderr, "missing"), 0);
    println!(
        "lockstep (iceoryx2), {}: {:7.1} simulated s per wall s ({:.2} us per cycle, {} cycles, {} samples received)",
        cpu.map_or("unpinned".to_string(), |c| format!("both on CPU {c}")),
        seconds / wall,
        wall / cycles as f64 * 1e6,
        cycles,
        rec.samples.len()
    );
    if let Some(line) = stderr.lines().find(|l| l.contains("summary:")) {
        println!("  {line}");
    }
    seconds / wall
}

fn main() {
    // `cargo test --benches` passes no `--bench`: run a short smoke version then.
    let full = std::env::args().any(|a| a == "--bench");
    let seconds = if full { 10.0 } else { 0.2 };
    let valid = config::load(std::path::Path::new(CONFIG)).unwrap();
    println!(
        "hal-sim throughput, 7 DOF, {RATE_HZ} Hz control, {} substeps, {seconds} s simulated",
        valid.config.plant.substeps
    );
    // Unpinned first: a pinned thread cannot widen its mask again through core_affinity.
    lockstep(&valid, seconds, None);
    let cpu = std::thread::available_parallelism().map_or(0, |n| n.get() - 1);
    frictiond_ipc::clock::pin_to_cpu(cpu).unwrap();
    plant_only(&valid, seconds);
    lockstep(&valid, seconds, Some(cpu));
}
