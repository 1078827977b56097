//! Real-time setup of the loop thread: mlockall, CPU pinning, SCHED_FIFO, and
//! the environment report printed at start. Without the rights it still runs, flagged degraded.

use frictiond_shared::clock::{available_cpus, pin_to_cpu};
use frictiond_shared::config::TimingConfig;
use frictiond_shared::contract::{
    DEGRADED_NO_FIFO, DEGRADED_NO_MLOCK, DEGRADED_NO_PIN, POLICY_FIFO, POLICY_OTHER,
};
use thread_priority::{
    set_thread_priority_and_policy, thread_native_id, thread_schedule_policy_param,
    RealtimeThreadSchedulePolicy, ThreadPriority, ThreadSchedulePolicy,
};

/// What the real-time setup obtained.
#[derive(Debug, Clone)]
pub struct RtStatus {
    /// CPU the thread is pinned to.
    pub cpu: Option<usize>,
    /// `POLICY_*` in force.
    pub policy: u32,
    /// Priority in force.
    pub priority: i32,
    /// mlockall succeeded.
    pub memory_locked: bool,
    /// `DEGRADED_*` bits.
    pub degraded: u32,
    /// One line per failed step, naming the reason.
    pub failures: Vec<String>,
}

impl RtStatus {
    /// The reasons, one line, for logs and errors.
    pub fn failure_summary(&self) -> String {
        self.failures.join("; ")
    }
}

/// Locks memory, pins the calling thread and makes it SCHED_FIFO at `timing.priority`.
/// `timing.cpu` none pins to the last CPU.
pub fn setup(timing: &TimingConfig) -> RtStatus {
    let mut st = RtStatus {
        cpu: None,
        policy: POLICY_OTHER,
        priority: 0,
        memory_locked: false,
        degraded: 0,
        failures: Vec::new(),
    };
    use rustix::mm::{mlockall, MlockAllFlags};
    match mlockall(MlockAllFlags::CURRENT | MlockAllFlags::FUTURE) {
        Ok(()) => st.memory_locked = true,
        Err(e) => {
            st.degraded |= DEGRADED_NO_MLOCK;
            st.failures.push(format!("mlockall failed: {e}"));
        }
    }
    // Default: the last CPU (CPU 0 takes most interrupts and housekeeping).
    let want = timing.cpu.or(available_cpus().last().copied());
    match want.map(|id| (id, pin_to_cpu(id))) {
        Some((id, Ok(()))) => st.cpu = Some(id),
        Some((_, Err(e))) => {
            st.degraded |= DEGRADED_NO_PIN;
            st.failures.push(e.to_string());
        }
        None => {
            st.degraded |= DEGRADED_NO_PIN;
            st.failures
                .push("no CPU is available to this process".into());
        }
    }
    let fifo = ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo);
    let result = ThreadPriority::try_from(timing.priority)
        .map_err(|e| e.to_string())
        .and_then(|p| {
            set_thread_priority_and_policy(thread_native_id(), p, fifo).map_err(|e| e.to_string())
        });
    if let Err(e) = result {
        st.failures.push(format!(
            "SCHED_FIFO priority {} refused: {e}",
            timing.priority
        ));
    }
    if let Ok((policy, params)) = thread_schedule_policy_param(thread_native_id()) {
        if policy == fifo {
            st.policy = POLICY_FIFO;
            st.priority = params.sched_priority;
        }
    }
    if st.policy != POLICY_FIFO {
        st.degraded |= DEGRADED_NO_FIFO;
    }
    st
}

fn read_trimmed(path: &str) -> Option<String> {
    std::fs::read_to_string(path)
        .ok()
        .map(|s| s.trim().to_string())
}

/// Lines describing the machine's real-time environment and what was obtained.
pub fn report(st: &RtStatus) -> Vec<String> {
    let mut lines = vec![format!(
        "rt: policy {}, priority {}, memory {}, cpu {}{}",
        if st.policy == POLICY_FIFO {
            "SCHED_FIFO"
        } else {
            "SCHED_OTHER"
        },
        st.priority,
        if st.memory_locked {
            "locked"
        } else {
            "not locked"
        },
        st.cpu.map_or("not pinned".into(), |c| c.to_string()),
        if st.degraded == 0 {
            String::new()
        } else {
            format!(" -- DEGRADED: {}", st.failure_summary())
        }
    )];
    let memlock = rustix::process::getrlimit(rustix::process::Resource::Memlock);
    let fmt = |v: Option<u64>| v.map_or("unlimited".into(), |b| format!("{} KiB", b / 1024));
    lines.push(format!(
        "rt: memlock limit {} (hard {})",
        fmt(memlock.current),
        fmt(memlock.maximum)
    ));
    let runtime = read_trimmed("/proc/sys/kernel/sched_rt_runtime_us");
    let period = read_trimmed("/proc/sys/kernel/sched_rt_period_us");
    lines.push(match (runtime, period) {
        (Some(r), Some(p)) if r == "-1" => format!("rt: throttling off (period {p} us)"),
        (Some(r), Some(p)) => format!("rt: throttling {r} of {p} us per period"),
        _ => "rt: throttling unknown".into(),
    });
    if let Some(cpu) = st.cpu {
        let gov = read_trimmed(&format!(
            "/sys/devices/system/cpu/cpu{cpu}/cpufreq/scaling_governor"
        ));
        lines.push(format!(
            "rt: cpu {cpu} governor {}",
            gov.as_deref().unwrap_or("unknown")
        ));
    }
    lines
}
