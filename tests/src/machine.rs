//! The machine as the tests of one binary share it: lockstep runs share it (read), a real-time
//! run has it to itself (write). Two lockstep pairs load both CPUs of a 2-core machine, and
//! beside them a real-time run's cycles come late (up to 23 ms seen in CI), which the link side
//! sees as contacts and the supervisor as stale streams.
//!
//! ```
//! let _machine = frictiond_tests::machine::shared();
//! ```

use std::sync::{RwLock, RwLockReadGuard, RwLockWriteGuard};

static MACHINE: RwLock<()> = RwLock::new(());

/// Held by a lockstep run: others may run beside it, a real-time run not.
pub fn shared() -> RwLockReadGuard<'static, ()> {
    MACHINE.read().unwrap_or_else(|e| e.into_inner())
}

/// Held by a real-time run: nothing of this binary runs beside it.
pub fn exclusive() -> RwLockWriteGuard<'static, ()> {
    MACHINE.write().unwrap_or_else(|e| e.into_inner())
}
