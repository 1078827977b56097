//! The timing modes (`timing.mode`, docs/DESIGN.md "Timing modes"), one file each behind one
//! trait: how a cycle waits and what it takes ([`Timing`]), and the facts the pure cycle needs
//! about the mode ([`TimingRules`]). The waiting goes through [`LoopIo`], so the modes hold no
//! port and no clock of their own; the grid arithmetic is pure ([`pacer`]).
//!
//! - [`Period`]: sleep to the next slot of a fixed grid, take the newest sample if any; with
//!   `timing.phase_lock` the grid is steered onto the sample stamps ([`PhaseLock`]);
//! - [`SampleMode`]: wait for the sensor event (or, with `timing.spin_us`, poll around the
//!   expected sample), then serve it at once;
//! - [`Lockstep`]: wait for the next sample without a clock (with `timing.spin_us`, poll for it
//!   first); time comes from the sample stamps and wall time only bounds the wait.
//!
//! A new mode is a file with its [`Timing`] implementation and its [`TimingRules`], an arm in
//! [`for_config`] and [`rules_of`], and its name in the configuration.
//!
//! ```
//! use frictiond::timing::{rules_of, MissingSample};
//! use frictiond_model::config::TimingMode;
//! let lockstep = rules_of(TimingMode::Lockstep);
//! assert_eq!(lockstep.missing_sample, MissingSample::StreamLost);
//! assert!(!lockstep.announce_state && !lockstep.host_stamps);
//! assert!(rules_of(TimingMode::Period).announce_state);
//! ```

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use frictiond_contract::SensorSample;
use frictiond_model::config::{TimingConfig, TimingMode};

mod lockstep;
pub mod pacer;
mod period;
mod sample;

pub use lockstep::Lockstep;
pub use pacer::{Pacer, PhaseLock, SpinWindow, Steer};
pub use period::Period;
pub use sample::SampleMode;

/// When a cycle woke, by the timing mode's clock.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Wake {
    /// Wake time, CLOCK_MONOTONIC [ns].
    pub at_ns: u64,
    /// How late the wake was against its target [ns] (0 in lockstep).
    pub latency_ns: i64,
    /// `PACING_*` of the cycle ([`PhaseLock`]).
    pub pacing: u32,
    /// Wake minus the phase lock's aim, wrapped into +-T/2 [ns] (period mode; 0 otherwise).
    pub phase_error_ns: i32,
}

/// `a - b` [ns] as i64, saturating instead of overflowing on any stamps.
pub fn signed_gap(a: u64, b: u64) -> i64 {
    (i128::from(a) - i128::from(b)).clamp(i128::from(i64::MIN), i128::from(i64::MAX)) as i64
}

/// What a cycle without a sample means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissingSample {
    /// The stream is lost at once: the cycle waited for its sample as long as it may.
    StreamLost,
    /// One more silent cycle towards `safety.stale_cycles`.
    Silent,
}

/// What the pure cycle ([`crate::cycle::Cycle`]) must know of the timing mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimingRules {
    /// `TIMING_*` code of the mode, for `LoopStats::timing`.
    pub code: u32,
    /// What a cycle without a sample means.
    pub missing_sample: MissingSample,
    /// A change of state in a cycle without a sample is announced with a command. Not where the
    /// bridge expects exactly one command per sample.
    pub announce_state: bool,
    /// Sample stamps are on this host's CLOCK_MONOTONIC, so the sample age is measured; not on
    /// a simulated clock.
    pub host_stamps: bool,
}

/// What one wait brought.
#[derive(Debug, Clone, Copy, Default)]
pub struct Arrival {
    /// The newest sensor sample with the id of its iceoryx2 publisher (none: nothing new).
    pub sample: Option<(SensorSample, u128)>,
    /// When the cycle woke.
    pub wake: Wake,
}

/// The loop's ports and clock as the timing modes use them.
pub trait LoopIo {
    /// CLOCK_MONOTONIC now [ns].
    fn now_ns(&self) -> u64;
    /// Sleeps until CLOCK_MONOTONIC reaches `t_ns`.
    fn sleep_until_ns(&self, t_ns: u64);
    /// The newest sensor sample with its publisher id, if a new one came.
    fn newest_sample(&self) -> Option<(SensorSample, u128)>;
    /// Waits up to `timeout` for the sensor event; true if one came.
    fn wait_sensor_event(&self, timeout: Duration) -> bool;
    /// Drops pending sensor events.
    fn clear_sensor_events(&self);
    /// Connects ports that appeared since the last call.
    fn update_connections(&self);
}

/// A timing mode: how each cycle waits and what it takes.
pub trait Timing {
    /// Waits for the next cycle and takes its sample. None: no cycle (a stop was asked while
    /// waiting and no sample came).
    fn wait(&mut self, io: &dyn LoopIo, stop: &AtomicBool) -> Option<Arrival>;
    /// After the cycle of `arrival` was served: settles what the wait left pending; true when
    /// the cycle overran its period.
    fn finish(&mut self, io: &dyn LoopIo, arrival: &Arrival) -> bool;
}

/// Polls `io` for a new sample until `deadline` [ns].
fn poll_sample(io: &dyn LoopIo, deadline: u64) -> Option<(SensorSample, u128)> {
    loop {
        let got = io.newest_sample();
        if got.is_some() || io.now_ns() >= deadline {
            return got;
        }
        core::hint::spin_loop();
    }
}

/// The rules of `mode`.
pub const fn rules_of(mode: TimingMode) -> TimingRules {
    match mode {
        TimingMode::Period => period::RULES,
        TimingMode::Sample => sample::RULES,
        TimingMode::Lockstep => lockstep::RULES,
    }
}

/// The timing mode of `t`, its grid (if any) starting at `start_ns`; `period_ns` is the
/// control period. Allocates; build it before the loop.
pub fn for_config(t: &TimingConfig, period_ns: u64, start_ns: u64) -> Box<dyn Timing> {
    let spin_ns = u64::from(t.spin_us) * 1000;
    match t.mode {
        TimingMode::Period => Box::new(Period::new(t, period_ns, start_ns)),
        TimingMode::Sample => Box::new(SampleMode::new(period_ns, spin_ns)),
        TimingMode::Lockstep => Box::new(Lockstep::new(
            Duration::from_secs_f64(t.lockstep_timeout_s),
            spin_ns,
        )),
    }
}
