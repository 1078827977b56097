//! CLOCK_MONOTONIC, the clock of every stamp in the contract: now, absolute-time sleeps of the
//! fixed-period loops, and pinning a thread to a CPU.
//!
//! ```
//! use frictiond_ipc::clock::{now_ns, sleep_until_ns};
//! let t = now_ns();
//! sleep_until_ns(t + 1_000_000, None); // 1 ms after t, on the grid, not 1 ms from now
//! assert!(now_ns() >= t + 1_000_000);
//! ```

use std::sync::atomic::{AtomicBool, Ordering};

use rustix::thread::{clock_nanosleep_absolute, ClockId as SleepClock};
use rustix::time::{clock_gettime, ClockId, Timespec};

/// CLOCK_MONOTONIC now [ns].
pub fn now_ns() -> u64 {
    let t = clock_gettime(ClockId::Monotonic);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// Sleeps until CLOCK_MONOTONIC reaches `t_ns` (clock_nanosleep TIMER_ABSTIME: a fixed grid that
/// does not drift). A signal resumes the same sleep, unless `stop` is given and set by then.
/// False when the kernel refused the sleep (it then returned at once).
pub fn sleep_until_ns(t_ns: u64, stop: Option<&AtomicBool>) -> bool {
    let ts = Timespec {
        tv_sec: (t_ns / 1_000_000_000) as _,
        tv_nsec: (t_ns % 1_000_000_000) as _,
    };
    loop {
        match clock_nanosleep_absolute(SleepClock::Monotonic, &ts) {
            Ok(()) => return true,
            Err(rustix::io::Errno::INTR) if !stop.is_some_and(|s| s.load(Ordering::Relaxed)) => {}
            Err(rustix::io::Errno::INTR) => return true,
            Err(_) => return false,
        }
    }
}

/// Why the calling thread could not be pinned.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PinError {
    /// The CPU is not in this process's affinity mask (or does not exist).
    #[error("CPU {cpu} is not available to this process (available: {available:?})")]
    Unavailable {
        /// The CPU asked for.
        cpu: usize,
        /// The CPUs this process may use.
        available: Vec<usize>,
    },
    /// The kernel refused.
    #[error("pinning to CPU {0} failed")]
    Refused(usize),
}

/// The CPUs this process may run on.
pub fn available_cpus() -> Vec<usize> {
    core_affinity::get_core_ids()
        .unwrap_or_default()
        .into_iter()
        .map(|c| c.id)
        .collect()
}

/// Pins the calling thread to `cpu`.
pub fn pin_to_cpu(cpu: usize) -> Result<(), PinError> {
    let available = available_cpus();
    if !available.contains(&cpu) {
        return Err(PinError::Unavailable { cpu, available });
    }
    if core_affinity::set_for_current(core_affinity::CoreId { id: cpu }) {
        Ok(())
    } else {
        Err(PinError::Refused(cpu))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cpu_outside_the_mask_is_refused_by_name() {
        let err = pin_to_cpu(100_000).unwrap_err();
        assert!(
            err.to_string().contains("CPU 100000 is not available"),
            "{err}"
        );
    }

    #[test]
    fn a_stop_flag_does_not_end_a_sleep_without_a_signal() {
        let stop = AtomicBool::new(true);
        let t = now_ns() + 2_000_000;
        sleep_until_ns(t, Some(&stop));
        assert!(
            now_ns() >= t,
            "only a signal with stop set ends the sleep early"
        );
    }
}
