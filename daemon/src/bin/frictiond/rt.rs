//! Real-time setup of the loop thread: mlockall, CPU pinning, SCHED_FIFO, the PM QoS CPU
//! latency target, timer slack, and the environment report printed at start. Without the
//! rights it still runs, flagged degraded.

use frictiond_ipc::clock::{available_cpus, pin_to_cpu};
use frictiond_model::config::TimingConfig;
use std::fs::File;
use std::io::Write;
use std::num::NonZeroU64;

use frictiond_contract::{
    DEGRADED_NO_FIFO, DEGRADED_NO_MLOCK, DEGRADED_NO_PIN, DMA_LATENCY_NOT_HELD, POLICY_FIFO,
    POLICY_OTHER,
};
use thread_priority::{
    set_thread_priority_and_policy, thread_native_id, thread_schedule_policy_param,
    RealtimeThreadSchedulePolicy, ThreadPriority, ThreadSchedulePolicy,
};

/// The PM QoS file: writing a latency in us and keeping it open holds that target for every
/// CPU; closing it (at exit, however the process ends) releases it.
const CPU_DMA_LATENCY: &str = "/dev/cpu_dma_latency";
/// The target held [us]: 0 keeps the CPUs out of idle states that take time to leave, the
/// largest part of a wake-up's latency on an idle CPU (cyclictest does the same).
const DMA_LATENCY_TARGET_US: i32 = 0;

/// What the real-time setup obtained.
#[derive(Debug)]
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
    /// The PM QoS latency target held [us], or `DMA_LATENCY_NOT_HELD`.
    pub dma_latency_us: i32,
    /// Why the PM QoS target is not held (not a degradation of the loop itself: the CPU may
    /// just wake more slowly).
    pub dma_latency_failure: Option<String>,
    /// The open PM QoS file; the target holds while it is open.
    _pm_qos: Option<File>,
    /// Timer slack of the loop thread [ns] (ignored by the kernel for SCHED_FIFO threads; set
    /// to 1 for a degraded run without it).
    pub timer_slack_ns: Option<u64>,
    /// One line per failed step, naming the reason.
    pub failures: Vec<String>,
}

/// Opens /dev/cpu_dma_latency and writes the target; the request lasts while the file is open.
fn hold_dma_latency(target_us: i32) -> Result<File, String> {
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(CPU_DMA_LATENCY)
        .map_err(|e| format!("cannot open {CPU_DMA_LATENCY}: {e}"))?;
    f.write_all(&target_us.to_ne_bytes())
        .map_err(|e| format!("cannot write {CPU_DMA_LATENCY}: {e}"))?;
    Ok(f)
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
        dma_latency_us: DMA_LATENCY_NOT_HELD,
        dma_latency_failure: None,
        _pm_qos: None,
        timer_slack_ns: None,
        failures: Vec::new(),
    };
    match hold_dma_latency(DMA_LATENCY_TARGET_US) {
        Ok(f) => {
            st._pm_qos = Some(f);
            st.dma_latency_us = DMA_LATENCY_TARGET_US;
        }
        Err(e) => st.dma_latency_failure = Some(e),
    }
    use rustix::thread::{current_timer_slack, set_current_timer_slack};
    // Best effort: a failure only leaves the default 50 us slack of a non-real-time thread.
    let _ = set_current_timer_slack(NonZeroU64::new(1));
    st.timer_slack_ns = current_timer_slack().ok();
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

/// Stack the loop may use, touched once before it starts [bytes].
const STACK_PREFAULT: usize = 256 * 1024;

/// Touches [`STACK_PREFAULT`] bytes of the calling thread's stack, so the loop never takes a
/// page fault growing it (with mlockall the pages then stay resident).
#[inline(never)]
pub fn prefault_stack() {
    let mut stack = [0u8; STACK_PREFAULT];
    // Through black_box, so the writes are not optimised away.
    std::hint::black_box(&mut stack);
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
    lines.push(match (&st.dma_latency_failure, st.dma_latency_us) {
        (None, us) => format!("rt: cpu_dma_latency {us} us held (PM QoS, while frictiond runs)"),
        (Some(why), _) => format!("rt: cpu_dma_latency not held, CPUs may wake slowly: {why}"),
    });
    lines.push(format!(
        "rt: timer slack {}",
        st.timer_slack_ns
            .map_or("unknown".into(), |ns| format!("{ns} ns"))
    ));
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
