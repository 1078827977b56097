//! Lockstep (simulation): wait without a clock for the next sample, one command per sample;
//! time comes from the sample stamps, wall time only bounds the wait
//! (`timing.lockstep_timeout_s`). With `timing.spin_us` the sample is polled for that long
//! before blocking: on two CPUs frictiond and hal-sim then never wait on a wake-up.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use frictiond_contract::TIMING_LOCKSTEP;

use super::{poll_sample, Arrival, LoopIo, MissingSample, Timing, TimingRules, Wake};

/// Longest single blocking wait, so a shutdown request is seen quickly.
const WAIT_SLICE: Duration = Duration::from_millis(10);

pub(super) const RULES: TimingRules = TimingRules {
    code: TIMING_LOCKSTEP,
    // The cycle waited the whole timeout for its sample.
    missing_sample: MissingSample::StreamLost,
    // The bridge expects exactly one command per sample.
    announce_state: false,
    // hal-sim stamps simulated time.
    host_stamps: false,
};

/// The wait's bounds.
#[derive(Debug, Clone)]
pub struct Lockstep {
    timeout: Duration,
    spin_ns: u64,
}

impl Lockstep {
    /// Waiting at most `timeout` for a sample, polling `spin_ns` first.
    pub fn new(timeout: Duration, spin_ns: u64) -> Self {
        Self { timeout, spin_ns }
    }
}

impl Timing for Lockstep {
    fn wait(&mut self, io: &dyn LoopIo, stop: &AtomicBool) -> Option<Arrival> {
        let started = io.now_ns();
        let timeout_ns = self.timeout.as_nanos() as u64;
        let mut got = poll_sample(io, started + self.spin_ns);
        while got.is_none() && io.now_ns() - started < timeout_ns && !stop.load(Ordering::Relaxed) {
            io.wait_sensor_event(WAIT_SLICE);
            io.update_connections();
            got = io.newest_sample();
        }
        if got.is_none() && stop.load(Ordering::Relaxed) {
            return None;
        }
        Some(Arrival {
            sample: got,
            wake: Wake {
                at_ns: io.now_ns(),
                ..Wake::default()
            },
        })
    }

    fn finish(&mut self, _io: &dyn LoopIo, _arrival: &Arrival) -> bool {
        false
    }
}
