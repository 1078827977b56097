//! CLOCK_MONOTONIC in nanoseconds and the absolute-time sleep of the fixed-period loop.

use rustix::thread::{clock_nanosleep_absolute, ClockId as SleepClock};
use rustix::time::{clock_gettime, ClockId, Timespec};

/// CLOCK_MONOTONIC now [ns], the clock of every stamp in the contract.
pub fn now_ns() -> u64 {
    let t = clock_gettime(ClockId::Monotonic);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// Sleeps until CLOCK_MONOTONIC reaches `t_ns` (clock_nanosleep TIMER_ABSTIME): a fixed grid
/// that does not drift; a signal only resumes the same sleep.
pub fn sleep_until_ns(t_ns: u64) {
    let ts = Timespec {
        tv_sec: (t_ns / 1_000_000_000) as _,
        tv_nsec: (t_ns % 1_000_000_000) as _,
    };
    while let Err(rustix::io::Errno::INTR) = clock_nanosleep_absolute(SleepClock::Monotonic, &ts) {}
}
