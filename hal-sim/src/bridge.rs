//! The imperative shell: iceoryx2 ports and the two clocking modes around [`Simulator`].
//!
//! Ports (docs/CONTRACT.md, a bridge's [`BridgePorts`] plus the truth writer, so the QoS is the
//! contract's): publisher of `SensorSample` plus a notifier of `EVENT_NEW_SAMPLE` on the sensor
//! event after each sample, publisher of `SimTruth` (every cycle), subscriber of `TorqueCommand`
//! plus a listener on the command event.
//!
//! - Lockstep ([`run_lockstep`]): each cycle publishes its sample(s), then blocks on the command
//!   event (no busy-wait) until the command whose seq is that of the newest published sample
//!   arrives, or a HOLD or FAULT of any seq (they only take torque away: a daemon's last HOLD),
//!   then steps (with `timing.spin_us`, it polls for the command that long first: with the
//!   controller on another CPU, no wake-up). ACTIVE commands for other seqs are counted late and
//!   skipped. Simulated time
//!   stamps the samples, so a run is deterministic and as fast as the controller. Until the first
//!   command arrives hal-sim waits without limit (a controller may start later); after that a
//!   command that does not arrive within `timing.lockstep_timeout_s` is counted missing and the
//!   period runs without it (the watchdog decides), so a dead controller slows the simulation to
//!   one period per timeout but never hangs it. While it waits, subscribers that join late get the
//!   pending sample (history 1), and before the first command the sensor event is raised again
//!   every 50 ms for a controller that missed it. A cycle that publishes nothing (delay line
//!   filling, frozen or dropped samples) runs without waiting.
//! - Real time ([`run_realtime`]): a fixed period on CLOCK_MONOTONIC with absolute-time sleeps.
//!   Each tick takes the newest command that came since the last tick and applies it if it is
//!   fresh ([`Simulator::is_fresh`]: an ACTIVE command answers the newest or the previous
//!   sample); a stale one is counted late and ignored, and feeds no watchdog. Without a fresh
//!   command the watchdog holds the last torque for its periods, then brakes. Each tick then
//!   publishes the sample of the current state stamped with CLOCK_MONOTONIC, and steps.
//!   A tick that starts after its deadline is an overrun; the grid is kept (no ticks skipped).
//!
//! Both stop after `cycles` periods or when `stop` is set (Ctrl-C). hal-sim is the one writer of
//! the robot's sensor stream: a second hal-sim (or bridge) for the same robot is refused at start.
//!
//! ```no_run
//! // What `hal-sim --config config/dlr-medical.toml --lockstep --duration 1` does.
//! use clap::Parser;
//! use std::sync::atomic::AtomicBool;
//! let args = hal_sim::cli::Args::parse_from(["hal-sim", "--config", "config/dlr-medical.toml", "--lockstep", "--duration", "1"]);
//! let setup = hal_sim::cli::setup(&args).unwrap();
//! hal_sim::bridge::run(&setup, &AtomicBool::new(false)).unwrap();
//! ```

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use frictiond_contract::topic::REALTIME_SUBSCRIBER_BUFFER;
use frictiond_contract::{SensorSample, SimTruth, TorqueCommand};
use frictiond_ipc::bridge::{BridgePorts, WaitEnd, LOCKSTEP_COMMAND_BUFFER};
use frictiond_ipc::clock::{now_ns, pin_to_cpu, sleep_until_ns, PinError};
use frictiond_ipc::file_size::{bound_file_size, SHM_OBJECT_LIMIT};
use frictiond_ipc::leftovers::{self, StartupGuard, STARTUP_LIMIT};
use frictiond_ipc::port::{port, PortError};
use frictiond_ipc::services::{
    create_node, create_writer, open_publish_subscribe, OpenServiceError,
};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use crate::cli::Setup;
use crate::plant::PlantError;
use crate::report;
use crate::sim::Simulator;

/// Longest single wait, so that Ctrl-C is seen promptly.
const WAIT_SLICE: Duration = Duration::from_millis(50);

/// Why the bridge stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// A port of the contract could not be opened or used.
    #[error(transparent)]
    Ports(#[from] PortError),
    /// The plant could not be stepped.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// `--cpu` could not be applied.
    #[error("--cpu: {0}")]
    Pin(#[from] PinError),
}

impl From<OpenServiceError> for BridgeError {
    fn from(e: OpenServiceError) -> Self {
        Self::Ports(e.into())
    }
}

/// hal-sim's iceoryx2 node and ports: a bridge's, plus the `SimTruth` writer.
pub struct Ports {
    bridge: BridgePorts,
    truth: Publisher<ipc::Service, SimTruth, ()>,
    // Dropped last.
    _node: Node<ipc::Service>,
}

impl Ports {
    /// Opens every port of robot `robot`; lockstep queues commands, real time keeps the newest.
    pub fn open(robot: &str, lockstep: bool) -> Result<Self, BridgeError> {
        // iceoryx2 warns on stdout that no config file exists; keep its errors (IOX2_LOG_LEVEL
        // still overrides).
        set_log_level_from_env_or(LogLevel::Error);
        if let Err(e) = bound_file_size(SHM_OBJECT_LIMIT) {
            eprintln!("hal-sim: warning: {e}; a connection of garbage size could hang the startup");
        }
        let leftovers = leftovers::sweep(leftovers::STALE_AGE).len();
        if leftovers > 0 {
            eprintln!("hal-sim: {leftovers} leftover file(s) of killed iceoryx2 processes removed or repaired");
        }
        let _guard = StartupGuard::arm("hal-sim", STARTUP_LIMIT);
        let node = create_node("hal-sim")?;
        let buffer = if lockstep {
            LOCKSTEP_COMMAND_BUFFER
        } else {
            REALTIME_SUBSCRIBER_BUFFER
        };
        let bridge = BridgePorts::open(&node, robot, buffer)?;
        let truth = open_publish_subscribe::<SimTruth>(&node, robot)?;
        Ok(Self {
            bridge,
            truth: create_writer(&node, &truth)?,
            _node: node,
        })
    }

    fn publish(&self, samples: &[SensorSample], truth: SimTruth) -> Result<(), BridgeError> {
        for s in samples {
            self.bridge.publish(s)?;
        }
        port("sim-truth send", self.truth.send_copy(truth))?;
        Ok(())
    }

    fn next_command(&self) -> Result<Option<TorqueCommand>, BridgeError> {
        Ok(self.bridge.next_command()?)
    }

    /// Delivers the history (the pending sample) to subscribers that joined while hal-sim waits,
    /// and with `renotify` raises the sensor event again for a controller that missed it.
    fn refresh(&self, renotify: bool) -> Result<(), BridgeError> {
        self.bridge.update_connections()?;
        port("sim-truth connections", self.truth.update_connections())?;
        if renotify {
            self.bridge.notify()?;
        }
        Ok(())
    }

    /// Blocks on the command event for at most `timeout`; true when woken by an event.
    fn wait_command(&self, timeout: Duration) -> Result<bool, BridgeError> {
        Ok(self.bridge.wait_command(timeout)? == WaitEnd::Event)
    }
}

/// Lockstep: publish sample k, wait for command k (event-driven), step; see the module docs.
pub fn run_lockstep(
    sim: &mut Simulator,
    ports: &Ports,
    cycles: Option<u64>,
    wait: LockstepWait,
    stop: &AtomicBool,
) -> Result<(), BridgeError> {
    let mut controller_seen = false;
    while !stop.load(Ordering::Relaxed) && cycles.is_none_or(|n| sim.cycle() < n) {
        let (samples, truth) = sim.acquire(sim.sim_time_ns());
        let published = !samples.is_empty();
        ports.publish(samples, truth)?;
        // While the controller computes.
        sim.prepare()?;
        let cmd = match sim.newest_seq() {
            Some(target) if published => {
                let limit = controller_seen.then(|| Instant::now() + wait.timeout);
                let spin_until = Instant::now() + wait.spin;
                let cmd =
                    await_command(sim, ports, target, limit, spin_until, controller_seen, stop)?;
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                controller_seen |= cmd.is_some();
                cmd
            }
            _ => None,
        };
        sim.advance(cmd.as_ref())?;
    }
    Ok(())
}

/// How lockstep waits for a command.
#[derive(Debug, Clone, Copy)]
pub struct LockstepWait {
    /// A command later than this is missing (`timing.lockstep_timeout_s`).
    pub timeout: Duration,
    /// Poll this long before blocking on the command event (`timing.spin_us`).
    pub spin: Duration,
}

/// Waits for the command with seq `target` until `limit` (none: until `stop`), polling until
/// `spin_until` before it blocks on the event. A HOLD or FAULT of another seq counts once the
/// controller has answered this run (before that, it is the last word of an earlier controller,
/// delivered as history).
fn await_command(
    sim: &mut Simulator,
    ports: &Ports,
    target: u64,
    limit: Option<Instant>,
    spin_until: Instant,
    controller_seen: bool,
    stop: &AtomicBool,
) -> Result<Option<TorqueCommand>, BridgeError> {
    let started = Instant::now();
    let mut announced = false;
    loop {
        while let Some(c) = ports.next_command()? {
            if c.seq == target || (controller_seen && sim.is_fresh(&c, false)) {
                return Ok(Some(c));
            }
            sim.count_late();
        }
        if stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        if Instant::now() < spin_until {
            core::hint::spin_loop();
            continue;
        }
        let slice = match limit {
            Some(l) => match l.checked_duration_since(Instant::now()) {
                Some(left) if !left.is_zero() => left.min(WAIT_SLICE),
                _ => {
                    sim.count_missing();
                    return Ok(None);
                }
            },
            None => {
                if !announced && started.elapsed() >= Duration::from_secs(1) {
                    eprintln!("hal-sim: lockstep: waiting for the first command (seq {target})");
                    announced = true;
                }
                WAIT_SLICE
            }
        };
        if !ports.wait_command(slice)? {
            ports.refresh(limit.is_none())?;
        }
    }
}

/// Real time: fixed period with absolute-time sleeps, newest command, zero-order hold.
pub fn run_realtime(
    sim: &mut Simulator,
    ports: &Ports,
    cycles: Option<u64>,
    rate_hz: f64,
    stop: &AtomicBool,
) -> Result<(), BridgeError> {
    let start = now_ns();
    let deadline = |k: u64| start + (k as f64 * 1e9 / rate_hz).round() as u64;
    let mut published_last = false;
    while !stop.load(Ordering::Relaxed) && cycles.is_none_or(|n| sim.cycle() < n) {
        let mut newest = None;
        while let Some(c) = ports.next_command()? {
            newest = Some(c);
        }
        let cmd = match newest {
            Some(c) if sim.is_fresh(&c, true) => Some(c),
            Some(_) => {
                sim.count_late();
                None
            }
            None => {
                if published_last {
                    sim.count_missing();
                }
                None
            }
        };
        if now_ns() > deadline(sim.cycle() + 1) {
            sim.count_overrun();
        }
        let (samples, truth) = sim.acquire(now_ns());
        published_last = !samples.is_empty();
        ports.publish(samples, truth)?;
        sim.advance(cmd.as_ref())?;
        sleep_until_ns(deadline(sim.cycle()), Some(stop));
    }
    Ok(())
}

/// Runs hal-sim as set up: startup line, the chosen mode until done or `stop`, exit summary.
pub fn run(setup: &Setup, stop: &AtomicBool) -> Result<(), BridgeError> {
    eprintln!("hal-sim: {}", report::banner(setup));
    for w in &setup.config.warnings {
        eprintln!("hal-sim: warning: {w}");
    }
    if let Some(cpu) = setup.cpu {
        pin_to_cpu(cpu)?;
    }
    let mut sim = Simulator::new(&setup.config, &setup.faults)?.with_forces(setup.forces.clone());
    let ports = Ports::open(&setup.config.config.robot.name, setup.lockstep)?;
    let rate = setup.config.config.timing.rate_hz;
    let started = Instant::now();
    let result = if setup.lockstep {
        let wait = LockstepWait {
            timeout: setup.lockstep_timeout,
            spin: Duration::from_micros(setup.config.config.timing.spin_us.into()),
        };
        run_lockstep(&mut sim, &ports, setup.cycles, wait, stop)
    } else {
        run_realtime(&mut sim, &ports, setup.cycles, rate, stop)
    };
    let wall = started.elapsed().as_secs_f64();
    eprintln!("hal-sim: {}", report::summary(&sim.counters(), rate, wall));
    result
}
