//! The three timing modes, one cycle each: how the cycle waits and what it takes, over the
//! pure pacers of [`frictiond::pacer`]; [`Daemon::serve`] does the rest.
//!
//! - period: sleep to the next slot of a fixed grid, take the newest sample if any; with
//!   `timing.phase_lock` the grid is steered onto the sample stamps ([`PhaseLock`]);
//! - sample: wait for the sensor event (or, with `timing.spin_us`, poll around the expected
//!   sample), then serve it at once;
//! - lockstep: wait for the next sample without a clock (with `timing.spin_us`, poll for it
//!   first); time comes from the sample stamps and wall time only bounds the wait
//!   (`timing.lockstep_timeout_s`).
//!
//! A poll leaves the sensor event pending: iceoryx2 raises an event only when its listener has
//! taken the last one, so while frictiond polls, the bridge's notify costs no system call.
//! Sample mode takes the pending event after serving, outside the turnaround.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use frictiond::cycle::{signed_gap, Wake};
use frictiond::pacer::{Pacer, PhaseLock, SpinWindow};

use crate::run::Daemon;
use frictiond_shared::clock::{now_ns, sleep_until_ns};
use frictiond_shared::contract::SensorSample;

/// Period mode, phase locked: a sample not there at the wake is polled for up to
/// 1 / this of a period.
const LOCK_GRACE_DIV: u64 = 8;

/// Longest single blocking wait in lockstep, so a shutdown request is seen quickly.
const LOCKSTEP_WAIT_SLICE: Duration = Duration::from_millis(10);

/// Period mode: one slot of the grid.
pub fn period_cycle(d: &mut Daemon, grid: &mut Pacer, lock: Option<&mut PhaseLock>, scale: f64) {
    sleep_until_ns(grid.target_ns(), None);
    let mut wake = grid.wake(now_ns());
    let mut sample = d.ports.newest_sample();
    if sample.is_none() && lock.as_ref().is_some_and(|l| l.locked()) {
        // Locked, so the sample is due: one that is a little late (the bridge's jitter) is
        // polled for up to an eighth of a period, not left to the next cycle.
        sample = poll_sample(d, wake.at_ns + d.cycle.period_ns() / LOCK_GRACE_DIV);
    }
    if let Some(lock) = lock {
        let steer = lock.observe(wake.at_ns, sample.as_ref().map(|(s, _)| s.stamp_ns));
        wake.pacing = steer.pacing;
        wake.phase_error_ns = steer.phase_error_ns;
        grid.shift(steer.correction_ns);
    }
    d.serve(sample.as_ref(), wake, scale);
    if grid.advance(now_ns()) {
        d.cycle.count_overrun();
    }
}

/// Sample mode: the next sample, polled in its spin window or waited for by event.
pub fn sample_cycle(d: &mut Daemon, spin: &mut SpinWindow, scale: f64) {
    let mut got = None;
    let polled = spin.window();
    if let Some((start, deadline)) = polled {
        sleep_until_ns(start, None);
        got = poll_sample(d, deadline);
    }
    if got.is_none() {
        d.ports
            .wait_sensor_event(Duration::from_nanos(d.cycle.period_ns() * 3 / 2));
        got = d.ports.newest_sample();
    }
    let at = now_ns();
    let wake = Wake {
        at_ns: at,
        latency_ns: got.map_or(0, |(s, _)| signed_gap(at, s.stamp_ns)),
        ..Wake::default()
    };
    spin.taken(got.map(|_| at));
    d.serve(got.as_ref(), wake, scale);
    if polled.is_some() {
        d.ports.clear_sensor_events();
    }
    if spin.overran(at, now_ns()) {
        d.cycle.count_overrun();
    }
}

/// Polls for a new sample until `deadline` [ns].
fn poll_sample(d: &Daemon, deadline: u64) -> Option<(SensorSample, u128)> {
    loop {
        let got = d.ports.newest_sample();
        if got.is_some() || now_ns() >= deadline {
            return got;
        }
        core::hint::spin_loop();
    }
}

/// Lockstep: the next sample (polled for `spin_ns` first), or none after `timeout` (the stream
/// is lost); nothing while a shutdown is pending and no sample came.
pub fn lockstep_cycle(
    d: &mut Daemon,
    timeout: Duration,
    spin_ns: u64,
    shutdown: &AtomicBool,
    scale: f64,
) {
    let started = now_ns();
    let mut got = poll_sample(d, started + spin_ns);
    while got.is_none()
        && now_ns() - started < timeout.as_nanos() as u64
        && !shutdown.load(Ordering::Relaxed)
    {
        d.ports.wait_sensor_event(LOCKSTEP_WAIT_SLICE);
        d.ports.update_connections();
        got = d.ports.newest_sample();
    }
    if got.is_none() && shutdown.load(Ordering::Relaxed) {
        return;
    }
    let wake = Wake {
        at_ns: now_ns(),
        ..Wake::default()
    };
    d.serve(got.as_ref(), wake, scale);
}
