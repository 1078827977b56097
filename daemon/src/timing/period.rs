//! Period mode: sleep to the next slot of a fixed grid (absolute CLOCK_MONOTONIC), serve the
//! newest sample; a cycle that ends past the next slot skips the passed slots (an overrun) and
//! keeps the grid. With `timing.phase_lock` the grid is steered onto the bridge's sample stamps
//! ([`PhaseLock`]), and while locked a sample not there at the wake is polled for up to T/8.

use std::sync::atomic::AtomicBool;

use frictiond_contract::TIMING_PERIOD;
use frictiond_model::config::TimingConfig;

use super::{poll_sample, Arrival, LoopIo, MissingSample, Pacer, PhaseLock, Timing, TimingRules};

/// Phase locked: a sample not there at the wake is polled for up to 1 / this of a period.
const LOCK_GRACE_DIV: u64 = 8;

pub(super) const RULES: TimingRules = TimingRules {
    code: TIMING_PERIOD,
    missing_sample: MissingSample::Silent,
    announce_state: true,
    host_stamps: true,
};

/// The fixed grid and its optional phase lock.
#[derive(Debug, Clone)]
pub struct Period {
    grid: Pacer,
    lock: Option<PhaseLock>,
    period_ns: u64,
}

impl Period {
    /// The grid of `t` starting at `start_ns` with period `period_ns`.
    pub fn new(t: &TimingConfig, period_ns: u64, start_ns: u64) -> Self {
        Self {
            grid: Pacer::new(start_ns, period_ns),
            lock: t.phase_lock.then(|| {
                PhaseLock::new(
                    period_ns,
                    (t.phase_lead_us * 1e3) as u64,
                    (t.phase_slew_us * 1e3) as u64,
                )
            }),
            period_ns,
        }
    }
}

impl Timing for Period {
    fn wait(&mut self, io: &dyn LoopIo, _stop: &AtomicBool) -> Option<Arrival> {
        io.sleep_until_ns(self.grid.target_ns());
        let mut wake = self.grid.wake(io.now_ns());
        let mut sample = io.newest_sample();
        if sample.is_none() && self.lock.as_ref().is_some_and(|l| l.locked()) {
            // Locked, so the sample is due: one that is a little late (the bridge's jitter) is
            // polled for up to an eighth of a period, not left to the next cycle.
            sample = poll_sample(io, wake.at_ns + self.period_ns / LOCK_GRACE_DIV);
        }
        if let Some(lock) = &mut self.lock {
            let steer = lock.observe(wake.at_ns, sample.as_ref().map(|(s, _)| s.stamp_ns));
            wake.pacing = steer.pacing;
            wake.phase_error_ns = steer.phase_error_ns;
            self.grid.shift(steer.correction_ns);
        }
        Some(Arrival { sample, wake })
    }

    fn finish(&mut self, io: &dyn LoopIo, _arrival: &Arrival) -> bool {
        self.grid.advance(io.now_ns())
    }
}
