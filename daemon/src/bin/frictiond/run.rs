//! `frictiond run`: ports, real-time setup, and the loop in the configured timing mode.
//! Everything is created before the loop starts; inside it nothing allocates, logs or locks, and
//! the only blocking calls are the cycle's sleep or wait. Startup is bounded
//! ([`frictiond_ipc::leftovers::StartupGuard`]); every way the loop ends (a stop request or a
//! panic) publishes HOLD as the last command.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use frictiond::cycle::{Cycle, CycleParams};
use frictiond::shutdown::ShutdownRamp;
use frictiond::timing;
use frictiond_contract::{DaemonConfig, RejectReason};
use frictiond_ipc::clock::now_ns;
use frictiond_ipc::controller::ControllerPorts;
use frictiond_ipc::file_size::{bound_file_size, SHM_OBJECT_LIMIT};
use frictiond_ipc::leftovers::{self, StartupGuard, STARTUP_LIMIT};
use frictiond_ipc::port::PortError;
use frictiond_ipc::services::{create_node, OpenServiceError};
use frictiond_model::config::ValidConfig;
use iceoryx2::prelude::*;

use crate::daemon::Daemon;
use crate::io::Io;
use crate::loop_alloc;
use crate::rt;
use crate::status::Shared;

/// Why the daemon could not run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The node could not be created.
    #[error(transparent)]
    Node(#[from] OpenServiceError),
    /// A service, port or writer could not be set up.
    #[error(transparent)]
    Ports(#[from] PortError),
    /// The effective configuration could not be published.
    #[error("cannot publish the effective configuration: {0}")]
    Config(String),
    /// `timing.require_rt` is set and the real-time setup failed.
    #[error("timing.require_rt is set but the real-time setup failed: {0}")]
    RealTime(String),
    /// The loop panicked; HOLD was published before returning.
    #[error("the control loop panicked ({0}); HOLD was published")]
    Panicked(String),
}

/// The `DaemonConfig` of run `run_id`: the configuration as TOML, with a header line.
fn effective_config(valid: &ValidConfig, run_id: u64) -> Result<Box<DaemonConfig>, RunError> {
    let toml = toml::to_string(&valid.config)
        .map_err(|e| RunError::Config(format!("cannot write it as TOML: {e}")))?;
    let text = format!(
        "# Effective configuration of frictiond {} (pid {}, run {run_id}), for recordings and replay.\n{toml}",
        env!("CARGO_PKG_VERSION"),
        std::process::id(),
    );
    let mut config = Box::new(DaemonConfig::zeroed());
    if text.len() >= config.text.len() {
        return Err(RunError::Config(format!(
            "it is {} bytes as TOML, more than the {} a DaemonConfig holds",
            text.len(),
            config.text.len() - 1
        )));
    }
    config.text[..text.len()].copy_from_slice(text.as_bytes());
    config.n_joints = valid.config.robot.joints;
    config.seq = 1;
    config.run_id = run_id;
    config.stamp_ns = now_ns();
    Ok(config)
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
    if let Err(e) = bound_file_size(SHM_OBJECT_LIMIT) {
        eprintln!("frictiond: warning: {e}; a connection of garbage size could hang the startup");
    }
    let leftovers = leftovers::sweep(leftovers::STALE_AGE).len();
    let guard = StartupGuard::arm("frictiond", STARTUP_LIMIT);
    let node = create_node("frictiond")?;
    // Resources of dead processes (a killed daemon or bridge) are removed before use.
    let cleaned = node.try_cleanup_dead_nodes().cleanups;
    let ports = ControllerPorts::builder()
        .connect_scope(loop_alloc::connect_scope)
        .open(&node, &c.robot.name)?;
    drop(guard);
    // The run's id: its start time. The effective configuration goes out first and stays for
    // recorders that come later (history 1), so every recording can be replayed.
    let run_id = now_ns();
    let config = effective_config(valid, run_id)?;
    if !ports.publish_config(&config) {
        return Err(RunError::Config(
            "iceoryx2 refused the config message".into(),
        ));
    }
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
    let params = CycleParams {
        run_id,
        ..CycleParams::of(valid)
    };
    let mut d = Daemon::new(ports, Cycle::new(&params), rt, shared);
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
    let st = d.last_stats();
    let reasons: Vec<String> = RejectReason::ALL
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
    let start_ns = now_ns();
    let mut timing = timing::for_config(&c.timing, d.cycle.period_ns(), start_ns);
    loop_alloc::start_loop_thread();
    d.start(start_ns);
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
        let Some(arrival) = timing.wait(&Io(&d.ports), shutdown) else {
            continue;
        };
        d.serve(arrival.sample.as_ref(), arrival.wake, scale);
        if timing.finish(&Io(&d.ports), &arrival) {
            d.cycle.count_overrun();
        }
    }
}
