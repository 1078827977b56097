//! The gateway keeps off the robots' real-time CPUs: every thread of the process (zenoh's
//! runtime included; threads created later inherit it) is allowed only the CPUs no frictiond
//! of the host is pinned to (`LoopStats.rt_cpu`), as long as one is left.

use std::collections::BTreeSet;

/// Allows every thread of this process only `allowed`; returns the threads it could not move.
fn set_process_affinity(allowed: &[usize]) -> usize {
    // SAFETY: cpu_set_t is plain data; CPU_ZERO and CPU_SET only write into it.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    for &cpu in allowed {
        unsafe { libc::CPU_SET(cpu, &mut set) };
    }
    let tasks = std::fs::read_dir("/proc/self/task").into_iter().flatten();
    tasks
        .filter_map(Result::ok)
        .filter_map(|t| t.file_name().to_str()?.parse::<libc::pid_t>().ok())
        .filter(|&tid| {
            let size = std::mem::size_of::<libc::cpu_set_t>();
            // SAFETY: sched_setaffinity reads `set`, of the size given, for thread `tid`.
            let rc = unsafe { libc::sched_setaffinity(tid, size, &set) };
            rc != 0
        })
        .count()
}

/// The CPUs the gateway may use, apart from the real-time ones.
#[derive(Debug, Clone)]
pub struct KeepOff {
    all: Vec<usize>,
    reserved: BTreeSet<usize>,
}

impl KeepOff {
    /// Starts from the CPUs this process may use now.
    pub fn new() -> Self {
        Self {
            all: frictiond_ipc::clock::available_cpus(),
            reserved: BTreeSet::new(),
        }
    }

    /// Notes that a frictiond runs on `cpu` (`LoopStats.rt_cpu`, negative: not pinned); when
    /// that changes the allowed set, moves the process and returns the CPUs it now runs on.
    pub fn reserve(&mut self, cpu: i32) -> Option<Vec<usize>> {
        let cpu = usize::try_from(cpu).ok()?;
        if !self.all.contains(&cpu) || !self.reserved.insert(cpu) {
            return None;
        }
        let allowed: Vec<usize> = self
            .all
            .iter()
            .copied()
            .filter(|c| !self.reserved.contains(c))
            .collect();
        if allowed.is_empty() {
            return None;
        }
        (set_process_affinity(&allowed) == 0).then_some(allowed)
    }
}

impl Default for KeepOff {
    fn default() -> Self {
        Self::new()
    }
}
