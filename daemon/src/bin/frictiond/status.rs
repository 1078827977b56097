//! `--status`: one plain status line per second, printed by a thread of its own from values the
//! loop publishes in relaxed atomics, so the loop itself never logs.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use std::sync::atomic::AtomicU64;

use frictiond::supervisor::DaemonState;

/// Values the status thread reads (relaxed atomics: the loop only stores).
#[derive(Default)]
pub struct Shared {
    /// `STATE_*`.
    pub state: AtomicU64,
    /// Cycles so far.
    pub cycles: AtomicU64,
    /// Overruns so far.
    pub overruns: AtomicU64,
    /// Rejected samples so far.
    pub rejected: AtomicU64,
    /// Entries into FAULT.
    pub faults: AtomicU64,
    /// Allocations on the loop thread.
    pub allocations: AtomicU64,
}

fn state_name(code: u64) -> &'static str {
    [DaemonState::Init, DaemonState::Active, DaemonState::Fault]
        .into_iter()
        .find(|s| u64::from(s.code()) == code)
        .map_or("?", DaemonState::name)
}

/// Starts the status thread; it ends with the process.
pub fn spawn(shared: Arc<Shared>, shutdown: Arc<AtomicBool>) {
    std::thread::spawn(move || {
        let mut last = 0;
        while !shutdown.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_secs(1));
            let cycles = shared.cycles.load(Ordering::Relaxed);
            eprintln!(
                "frictiond: {} cycles {} (+{}/s) overruns {} rejected {} faults {} allocations {}",
                state_name(shared.state.load(Ordering::Relaxed)),
                cycles,
                cycles - last,
                shared.overruns.load(Ordering::Relaxed),
                shared.rejected.load(Ordering::Relaxed),
                shared.faults.load(Ordering::Relaxed),
                shared.allocations.load(Ordering::Relaxed),
            );
            last = cycles;
        }
    });
}
