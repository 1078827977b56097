//! hal-sim: the simulated hardware bridge of frictiond.
//!
//! A physics-true stand-in for the vendor bridge: the 7-DOF flexible-joint robot of the paper
//! (Le Tien et al., IROS 2008, Sec. III, eqs. (20)-(26)) with per-motor friction and true sticking,
//! real sensors and fault injection, speaking the iceoryx2 contract.
//!
//! Functional core (pure, allocation-free per cycle, fixed-size nalgebra types):
//!
//! | module | concept |
//! |---|---|
//! | [`plant`] | eqs. (20)-(23) and the fixed-step integrator with substeps |
//! | [`friction`] | `coulomb-viscous` (eq. (4)), `stribeck`, `lugre`; drift and load dependence |
//! | [`sensors`] | encoder quantisation, seeded torque noise and offset, transport delay line |
//! | [`watchdog`] | command checks, saturation, HOLD / FAULT / timeout brakes |
//! | [`faults`] | scenario and `--inject` parsing, injection as a transform of the stream |
//! | [`forces`] | external forces on the links (scenario `[[force]]`): push, wall, clamp |
//! | [`sim`] | one hardware cycle: all of the above and the exit counters |
//! | [`plant_bench`] | the cycle the throughput benchmarks time |
//!
//! Imperative shell: [`bridge`] (iceoryx2 ports, lockstep and real-time loops), [`cli`]
//! (arguments, overrides, validation), [`report`] (startup line, exit summary), `main.rs`.
//!
//! ```
//! use frictiond_model::config::parse;
//! use frictiond_contract::{TorqueCommand, MODE_ACTIVE};
//! use hal_sim::sim::Simulator;
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/dlr-medical.toml")).unwrap();
//! let valid = parse(&text).unwrap();
//! let mut sim = Simulator::new(&valid, &[]).unwrap();
//! // A lockstep loop without I/O: sample k, command k, step. Zero torque: the arm sags under
//! // gravity once the brakes are released.
//! for _ in 0..300 {
//!     let (samples, _truth) = sim.acquire(sim.sim_time_ns());
//!     let cmd = TorqueCommand { n_joints: 7, seq: samples[0].seq, mode: MODE_ACTIVE, ..TorqueCommand::zeroed() };
//!     sim.advance(Some(&cmd)).unwrap();
//! }
//! let q0 = valid.config.plant.initial_q.0;
//! let (_, truth) = sim.acquire(sim.sim_time_ns());
//! assert!((truth.q[1] - q0[1]).abs() > 1e-3);
//! assert_eq!(sim.counters().commands_applied, 300);
//! ```

pub mod bridge;
pub mod cli;
pub mod faults;
pub mod forces;
pub mod friction;
pub mod plant;
pub mod plant_bench;
pub mod report;
pub mod sensors;
pub mod sim;
pub mod watchdog;
