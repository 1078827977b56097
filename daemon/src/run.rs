//! `frictiond run`: ports, real-time setup, and the loop in its three timing modes. Everything is
//! created before the loop starts; inside it nothing allocates, logs or locks, and the only
//! blocking calls are the cycle's sleep or wait. Startup is bounded
//! ([`frictiond_shared::leftovers::StartupGuard`]); every way the loop ends (a stop request or a
//! panic) publishes HOLD as the last command.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use frictiond::cycle::{Cycle, CycleInput, Published, Wake};
use frictiond::pacer::{Pacer, PhaseLock, SpinWindow};
use frictiond::shutdown::ShutdownRamp;
use frictiond_shared::config::{TimingMode, ValidConfig};
use frictiond_shared::contract::{LoopStats, SensorSample};
use frictiond_shared::leftovers::{self, StartupGuard, STARTUP_LIMIT};
use frictiond_shared::services::OpenServiceError;
use iceoryx2::prelude::*;

use crate::loop_alloc;
use crate::pacing;
use crate::ports::{open_ports, Ports};
use crate::rt::{self, RtStatus};
use frictiond_shared::clock::now_ns;

/// Why the daemon could not run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A service, node or writer could not be set up.
    #[error(transparent)]
    Service(#[from] OpenServiceError),
    /// A port could not be created.
    #[error("cannot create the {port} port: {source}")]
    Port {
        /// Which port.
        port: &'static str,
        /// What iceoryx2 said.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// `timing.require_rt` is set and the real-time setup failed.
    #[error("timing.require_rt is set but the real-time setup failed: {0}")]
    RealTime(String),
    /// The loop panicked; HOLD was published before returning.
    #[error("the control loop panicked ({0}); HOLD was published")]
    Panicked(String),
}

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

/// The loop's state: all of it allocated before the first cycle.
pub struct Daemon {
    /// The robot's ports.
    pub ports: Ports,
    /// The pure cycle: stream, supervisor, controller, counters.
    pub cycle: Cycle,
    /// The real-time setup, reported in every `LoopStats`.
    rt: RtStatus,
    shared: Arc<Shared>,
    alloc_base: (u64, u64),
    /// When the loop started, CLOCK_MONOTONIC [ns].
    start_ns: u64,
    /// The statistics as last published (their seq counts publishes).
    last_stats: LoopStats,
}

impl Daemon {
    /// Serves one cycle on what arrived: decide, publish the command, finish, publish the
    /// telemetry (every cycle) and the statistics when due.
    pub fn serve(&mut self, sample: Option<&(SensorSample, u128)>, wake: Wake, scale: f64) {
        let setpoint = self.ports.newest_setpoint();
        let input = CycleInput {
            sample: sample.map(|(s, p)| (s, *p)),
            setpoint: setpoint.as_ref(),
            wake,
            compensation_scale: scale,
        };
        let mut decision = self.cycle.decide(&input);
        let published = decision.command.as_mut().map(|cmd| {
            cmd.stamp_ns = now_ns();
            Published {
                at_ns: cmd.stamp_ns,
                ok: self.ports.publish_command(cmd),
            }
        });
        let tel = self.cycle.finish(decision, published, now_ns());
        self.ports.publish_telemetry(&tel);
        if self.cycle.stats_due() {
            self.publish_stats();
        }
    }

    fn publish_stats(&mut self) {
        let mut stats: LoopStats = *self.cycle.stats();
        let (a, p) = loop_alloc::counts();
        stats.allocations = a - self.alloc_base.0;
        stats.port_allocations = p - self.alloc_base.1;
        let errors = self.ports.errors();
        stats.receive_errors = errors.receive;
        stats.send_errors = errors.send;
        stats.connect_errors = errors.connect;
        stats.rt_cpu = self.rt.cpu.map_or(-1, |c| c as i32);
        stats.rt_policy = self.rt.policy;
        stats.rt_priority = self.rt.priority;
        stats.rt_memory_locked = self.rt.memory_locked as u32;
        stats.rt_degraded = self.rt.degraded;
        stats.rt_dma_latency_us = self.rt.dma_latency_us;
        stats.start_ns = self.start_ns;
        stats.stamp_ns = now_ns();
        stats.seq = self.last_stats.seq + 1;
        self.ports.publish_stats(&stats);
        let sh = &self.shared;
        sh.state.store(stats.state as u64, Ordering::Relaxed);
        sh.cycles.store(stats.cycles, Ordering::Relaxed);
        sh.overruns.store(stats.overruns, Ordering::Relaxed);
        sh.rejected
            .store(stats.rejected.iter().sum(), Ordering::Relaxed);
        sh.faults.store(stats.faults, Ordering::Relaxed);
        sh.allocations.store(stats.allocations, Ordering::Relaxed);
        self.last_stats = stats;
    }

    /// The last word: HOLD, then the final statistics. Allocation-free, so it also serves
    /// after a panic.
    fn publish_hold(&mut self) {
        let mut cmd = self.cycle.hold();
        cmd.stamp_ns = now_ns();
        self.ports.publish_command(&cmd);
        self.publish_stats();
    }
}

/// Options of a run that are not configuration.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunOptions {
    /// Test-only fault hook: panic on the loop thread after this many cycles.
    pub panic_after_cycles: Option<u64>,
}

/// Sets up and runs until `shutdown` is set; returns the exit summary lines.
pub fn run(
    valid: &ValidConfig,
    shutdown: &AtomicBool,
    shared: Arc<Shared>,
    options: RunOptions,
) -> Result<Vec<String>, RunError> {
    let c = &valid.config;
    // iceoryx2's own messages (IOX2_LOG_LEVEL overrides): errors only.
    set_log_level_from_env_or(LogLevel::Error);
    let leftovers = leftovers::sweep(leftovers::STALE_AGE).len();
    let guard = StartupGuard::arm("frictiond", STARTUP_LIMIT);
    let (ports, cleaned) = open_ports(&c.robot.name)?;
    drop(guard);
    let mut removed = Vec::new();
    if cleaned > 0 {
        removed.push(format!("{cleaned} dead node(s) cleaned up"));
    }
    if leftovers > 0 {
        removed.push(format!(
            "{leftovers} leftover file(s) of killed processes removed or repaired"
        ));
    }
    eprintln!(
        "frictiond: robot {} at {} Hz, timing {}, compensation {}; services frictiond/{}/*{}",
        c.robot.name,
        c.timing.rate_hz,
        c.timing.mode.name(),
        c.compensation.mode.name(),
        c.robot.name,
        if removed.is_empty() {
            String::new()
        } else {
            format!(" ({})", removed.join(", "))
        }
    );
    let rt = rt::setup(&c.timing);
    for line in rt::report(&rt) {
        eprintln!("frictiond: {line}");
    }
    if rt.degraded != 0 && c.timing.require_rt {
        return Err(RunError::RealTime(rt.failure_summary()));
    }
    let mut d = Daemon {
        ports,
        cycle: Cycle::new(valid),
        rt,
        shared,
        alloc_base: (0, 0),
        start_ns: 0,
        last_stats: LoopStats::zeroed(),
    };
    d.ports.update_connections();
    let looped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run_loop(&mut d, valid, shutdown, options)
    }));
    // Whatever ended the loop, the bridge's last message is HOLD.
    d.publish_hold();
    if let Err(panic) = looped {
        let what = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown payload".into());
        return Err(RunError::Panicked(what));
    }
    let st = &d.last_stats;
    let reasons: Vec<String> = frictiond_shared::validate::RejectReason::ALL
        .iter()
        .map(|r| format!("{} {}", r.name(), st.rejected[r.index()]))
        .collect();
    Ok(vec![
        format!(
            "cycles {}, overruns {}, missed samples {}, stale episodes {}, streams {}, faults {}",
            st.cycles, st.overruns, st.missed_samples, st.stale_episodes, st.streams, st.faults
        ),
        format!("rejected: {}", reasons.join(", ")),
        format!(
            "allocations in the loop {}, by iceoryx2 port connections {}; iceoryx2 errors: \
             receive {}, send {}, connect {}",
            st.allocations,
            st.port_allocations,
            st.receive_errors,
            st.send_errors,
            st.connect_errors
        ),
    ])
}

/// The loop, until the shutdown ramp is done.
fn run_loop(d: &mut Daemon, valid: &ValidConfig, shutdown: &AtomicBool, options: RunOptions) {
    let c = &valid.config;
    let mut ramp = ShutdownRamp::new((c.safety.shutdown_ramp_s * 1e9) as u64);
    rt::prefault_stack();
    loop_alloc::start_loop_thread();
    d.alloc_base = loop_alloc::counts();
    let period = d.cycle.period_ns();
    d.start_ns = now_ns();
    let mut grid = Pacer::new(d.start_ns, period);
    let mut lock = c.timing.phase_lock.then(|| {
        PhaseLock::new(
            period,
            (c.timing.phase_lead_us * 1e3) as u64,
            (c.timing.phase_slew_us * 1e3) as u64,
        )
    });
    let mut spin = SpinWindow::new(period, u64::from(c.timing.spin_us) * 1000);
    let lockstep_timeout = Duration::from_secs_f64(c.timing.lockstep_timeout_s);
    loop {
        if options.panic_after_cycles == Some(d.cycle.stats().cycles) {
            panic!(
                "test fault hook: panic after {} cycles",
                d.cycle.stats().cycles
            );
        }
        let (scale, done) = ramp.scale(shutdown.load(Ordering::Relaxed), now_ns());
        if done {
            break;
        }
        d.ports.update_connections();
        match c.timing.mode {
            TimingMode::Period => pacing::period_cycle(d, &mut grid, lock.as_mut(), scale),
            TimingMode::Sample => pacing::sample_cycle(d, &mut spin, scale),
            TimingMode::Lockstep => {
                pacing::lockstep_cycle(d, lockstep_timeout, spin.spin_ns(), shutdown, scale)
            }
        }
    }
}
