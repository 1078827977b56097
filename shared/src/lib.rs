//! frictiond's shared crate: the contract every process exchanges (ABI v5), the service names
//! and QoS, sample validation, the configuration and its validation, and the robot model
//! (coupling transforms and rigid-body dynamics) that the controller and the simulator share,
//! and the monotonic clock all of them stamp with.

pub mod alloc_counter;
pub mod bridge;
pub mod clock;
pub mod config;
pub mod config_rules;
pub mod contract;
pub mod coupling;
pub mod dynamics;
pub mod histogram;
pub mod leftovers;
pub mod robot;
pub mod rundir;
pub mod services;
pub mod trig;
pub mod validate;
