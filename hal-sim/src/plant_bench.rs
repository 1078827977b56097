//! The loop that the plant benchmarks time (`cargo bench -p hal-sim` and the `perf` report of
//! `scripts/perf.sh`): hal-sim's hardware cycle without I/O, sample k, command k, step, under a
//! command that holds the start pose against gravity. It is the ceiling of lockstep speed: the
//! controller and the transport only add to it.
//!
//! ```
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/dlr-medical.toml")).unwrap();
//! let valid = frictiond_model::config::parse(&text).unwrap();
//! let wall = hal_sim::plant_bench::run_periods(&valid, 30);
//! assert!(wall.as_nanos() > 0);
//! ```

use std::time::{Duration, Instant};

use frictiond_contract::{TorqueCommand, MODE_ACTIVE};
use frictiond_model::config::ValidConfig;
use frictiond_model::dynamics::V7;

use crate::sim::Simulator;

/// Runs `periods` hardware cycles of the plant of `valid` and returns the wall time they took.
pub fn run_periods(valid: &ValidConfig, periods: u64) -> Duration {
    let mut sim = Simulator::new(valid, &[]).expect("a valid configuration builds its plant");
    let q0 = V7::from_column_slice(&valid.config.plant.initial_q.0);
    let hold = valid
        .model
        .coupling
        .torque_to_motor(&valid.model.arm.gravity(&q0));
    let mut cmd = TorqueCommand {
        n_joints: 7,
        mode: MODE_ACTIVE,
        ..TorqueCommand::zeroed()
    };
    cmd.u_m.copy_from_slice(hold.as_slice());
    let start = Instant::now();
    for _ in 0..periods {
        let (samples, _truth) = sim.acquire(sim.sim_time_ns());
        cmd.seq = samples.first().map_or(cmd.seq, |s| s.seq);
        // The hold command keeps the plant finite; a failure would end the measurement early.
        if sim.advance(Some(&cmd)).is_err() {
            break;
        }
    }
    start.elapsed()
}
