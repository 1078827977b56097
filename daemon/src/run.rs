//! `frictiond run`: ports, real-time setup, and the loop in its three timing modes. Everything is
//! created before the loop starts; inside it nothing allocates, logs or locks, and the only
//! blocking calls are the cycle's sleep or wait. Startup is bounded
//! ([`frictiond_shared::leftovers::StartupGuard`]); every way the loop ends (a stop request or a
//! panic) publishes HOLD as the last command.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use frictiond::controller::{Controller, StepInput};
use frictiond::stream::Stream;
use frictiond::supervisor::{DaemonState, Observation, Supervisor, SupervisorConfig, Transition};
use frictiond_shared::config::{TimingMode, ValidConfig};
use frictiond_shared::contract::{
    LoopStats, SensorSample, Setpoint, Telemetry, TorqueCommand, FAULT_PUBLISH, MAX_JOINTS,
    MODE_ACTIVE, MODE_HOLD, TIMING_LOCKSTEP, TIMING_PERIOD, TIMING_SAMPLE,
};
use frictiond_shared::histogram::record;
use frictiond_shared::leftovers::{self, StartupGuard, STARTUP_LIMIT};
use frictiond_shared::services::{
    create_node, create_writer, open_event, open_publish_subscribe, OpenServiceError, Topic,
    EVENT_NEW_SAMPLE, REALTIME_SUBSCRIBER_BUFFER,
};
use frictiond_shared::validate::SampleLimits;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use crate::clock::{now_ns, sleep_until_ns};
use crate::loop_alloc;
use crate::rt::{self, RtStatus};

/// Why the daemon could not run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A service, node or writer could not be set up.
    #[error(transparent)]
    Service(#[from] OpenServiceError),
    /// A port could not be created.
    #[error("cannot create the {port} port: {reason}")]
    Port {
        /// Which port.
        port: &'static str,
        /// What iceoryx2 said.
        reason: String,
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

type Sub<T> = Subscriber<ipc::Service, T, ()>;
type Pub<T> = Publisher<ipc::Service, T, ()>;

/// iceoryx2 failures on the loop, counted into `LoopStats` (never logged on the loop).
#[derive(Debug, Default, Clone, Copy)]
struct IpcErrors {
    receive: u64,
    send: u64,
    connect: u64,
}

struct Ports {
    sensor: Sub<SensorSample>,
    sensor_event: Listener<ipc::Service>,
    setpoint: Sub<Setpoint>,
    command: Pub<TorqueCommand>,
    command_event: Notifier<ipc::Service>,
    telemetry: Pub<Telemetry>,
    stats: Pub<LoopStats>,
    errors: core::cell::Cell<IpcErrors>,
    // Last: ports must drop before their node.
    _node: Node<ipc::Service>,
}

fn port<T, E: core::fmt::Debug>(name: &'static str, r: Result<T, E>) -> Result<T, RunError> {
    r.map_err(|e| RunError::Port {
        port: name,
        reason: format!("{e:?}"),
    })
}

fn open_ports(robot: &str) -> Result<(Ports, u64), RunError> {
    let node = create_node("frictiond")?;
    // Resources of dead processes (a killed daemon or bridge) are removed before use.
    let cleaned = node.try_cleanup_dead_nodes().cleanups;
    let sensor = open_publish_subscribe::<SensorSample>(&node, robot)?;
    let setpoint = open_publish_subscribe::<Setpoint>(&node, robot)?;
    let command = open_publish_subscribe::<TorqueCommand>(&node, robot)?;
    let telemetry = open_publish_subscribe::<Telemetry>(&node, robot)?;
    let stats = open_publish_subscribe::<LoopStats>(&node, robot)?;
    let sensor_event = open_event(&node, robot, Topic::Sensor)?;
    let command_event = open_event(&node, robot, Topic::Command)?;
    let ports = Ports {
        sensor: port(
            "sensor subscriber",
            sensor
                .subscriber_builder()
                .buffer_size(REALTIME_SUBSCRIBER_BUFFER)
                .create(),
        )?,
        sensor_event: port("sensor listener", sensor_event.listener_builder().create())?,
        setpoint: port(
            "setpoint subscriber",
            setpoint
                .subscriber_builder()
                .buffer_size(REALTIME_SUBSCRIBER_BUFFER)
                .create(),
        )?,
        command: create_writer(&node, &command)?,
        command_event: port(
            "command notifier",
            command_event
                .notifier_builder()
                .default_event_id(EVENT_NEW_SAMPLE)
                .create(),
        )?,
        telemetry: create_writer(&node, &telemetry)?,
        stats: create_writer(&node, &stats)?,
        errors: Default::default(),
        _node: node,
    };
    Ok((ports, cleaned))
}

impl Ports {
    fn count(&self, f: impl FnOnce(&mut IpcErrors)) {
        let mut e = self.errors.get();
        f(&mut e);
        self.errors.set(e);
    }

    /// Connects ports that appeared since the last cycle; iceoryx2 allocates doing so, which is
    /// counted apart. A failure (a peer that is gone or half-registered) is counted; the next
    /// cycle retries.
    fn update_connections(&self) {
        let failed = loop_alloc::port_update(|| {
            [
                self.sensor.update_connections().is_err(),
                self.setpoint.update_connections().is_err(),
                self.command.update_connections().is_err(),
                self.command_event.update_connections().is_err(),
                self.telemetry.update_connections().is_err(),
                self.stats.update_connections().is_err(),
            ]
            .iter()
            .filter(|f| **f)
            .count() as u64
        });
        self.count(|e| e.connect += failed);
    }

    /// The newest sensor sample with the id of the publisher that sent it.
    fn newest_sample(&self) -> Option<(SensorSample, u128)> {
        let mut newest = None;
        loop {
            match self.sensor.receive() {
                Ok(Some(s)) => newest = Some((*s.payload(), s.header().publisher_id().value())),
                Ok(None) => return newest,
                Err(_) => {
                    self.count(|e| e.receive += 1);
                    return newest;
                }
            }
        }
    }

    fn newest_setpoint(&self) -> Option<Setpoint> {
        let mut newest = None;
        loop {
            match self.setpoint.receive() {
                Ok(Some(s)) => newest = Some(*s.payload()),
                Ok(None) => return newest,
                Err(_) => {
                    self.count(|e| e.receive += 1);
                    return newest;
                }
            }
        }
    }

    /// Publishes in place (loan, write, send); a refusal is counted and returns false.
    fn publish<T: core::fmt::Debug + ZeroCopySend + Copy>(&self, p: &Pub<T>, value: &T) -> bool {
        let ok = match p.loan_uninit() {
            Ok(s) => s.write_payload(*value).send().is_ok(),
            Err(_) => false,
        };
        if !ok {
            self.count(|e| e.send += 1);
        }
        ok
    }

    /// Publishes a command and raises its event; false if the command did not go out.
    fn publish_command(&self, cmd: &TorqueCommand) -> bool {
        let ok = self.publish(&self.command, cmd);
        if self.command_event.notify().is_err() {
            self.count(|e| e.send += 1);
        }
        ok
    }

    /// Waits up to `timeout` for the sensor event; true if one came.
    fn wait_sensor_event(&self, timeout: Duration) -> bool {
        let mut got = false;
        let _ = self.sensor_event.timed_wait(|_| got = true, timeout);
        got
    }

    /// Drops pending sensor events (after a sample was taken by polling).
    fn clear_sensor_events(&self) {
        let _ = self.sensor_event.try_wait(|_| {});
    }
}

/// The loop's state: all of it allocated before the first cycle.
struct Daemon {
    ports: Ports,
    controller: Controller,
    supervisor: Supervisor,
    limits: SampleLimits,
    mode: TimingMode,
    period_ns: u64,
    stats_every: u64,
    stats: LoopStats,
    stream: Stream,
    last_published_seq: u64,
    shared: Arc<Shared>,
    publish_fail_limit: u32,
    publish_fail_run: u32,
    alloc_base: (u64, u64),
}

/// Timing of one cycle as measured by the mode's clock.
#[derive(Clone, Copy)]
struct Wake {
    /// Actual wake time [ns].
    at_ns: u64,
    /// Wake latency [ns].
    latency_ns: i64,
}

impl Daemon {
    fn new(valid: &ValidConfig, ports: Ports, rt: &RtStatus, shared: Arc<Shared>) -> Self {
        let c = &valid.config;
        let period_ns = (1e9 / c.timing.rate_hz).round() as u64;
        let mut stats = LoopStats::zeroed();
        stats.n_joints = MAX_JOINTS as u32;
        stats.period_ns = period_ns;
        stats.rt_cpu = rt.cpu.map_or(-1, |c| c as i32);
        stats.rt_policy = rt.policy;
        stats.rt_priority = rt.priority;
        stats.rt_memory_locked = rt.memory_locked as u32;
        stats.rt_degraded = rt.degraded;
        stats.compensation = c.compensation.mode.code();
        stats.timing = match c.timing.mode {
            TimingMode::Period => TIMING_PERIOD,
            TimingMode::Sample => TIMING_SAMPLE,
            TimingMode::Lockstep => TIMING_LOCKSTEP,
        };
        stats.e_fric_threshold = c.energy.threshold_j.0;
        Self {
            ports,
            controller: Controller::new(valid),
            supervisor: Supervisor::new(SupervisorConfig {
                stale_cycles: c.safety.stale_cycles,
                reject_limit: c.safety.reject_limit,
                init_cycles: c.safety.init_cycles,
                auto_recovery: c.safety.auto_recovery,
            }),
            limits: SampleLimits::of(c),
            mode: c.timing.mode,
            period_ns,
            stats_every: (c.timing.rate_hz / c.timing.stats_hz).floor().max(1.0) as u64,
            stats,
            stream: Stream::new(c.safety.reject_limit),
            last_published_seq: 0,
            shared,
            publish_fail_limit: c.safety.publish_fail_limit,
            publish_fail_run: 0,
            alloc_base: (0, 0),
        }
    }

    fn count_transition(&mut self, t: Transition) {
        if t.entered_fault {
            self.stats.faults += 1;
        }
        if t.stale_episode {
            self.stats.stale_episodes += 1;
            // After a silence the next sample starts a new stream.
            self.stream.end();
        }
    }

    /// One cycle on what arrived (`None`: nothing new), with the id of the sample's publisher.
    fn cycle(
        &mut self,
        sample: Option<&(SensorSample, u128)>,
        wake: Wake,
        compensation_scale: f64,
    ) {
        let publisher = sample.map(|(_, p)| *p);
        let sample = sample.map(|(s, _)| s);
        let state_before = self.supervisor.state();
        let mut cmd = TorqueCommand::zeroed();
        cmd.n_joints = MAX_JOINTS as u32;
        cmd.seq = self.last_published_seq;
        let mut tel = Telemetry::zeroed();
        let setpoint = self.ports.newest_setpoint();
        let mut stepped = false;
        if let (Some(s), Some(publisher)) = (sample, publisher) {
            cmd.seq = s.seq;
            match self.stream.admit(publisher, s, &self.limits) {
                Ok(accepted) => {
                    if accepted.new_stream {
                        self.stats.streams += 1;
                        self.supervisor.new_stream();
                    }
                    let steps = accepted.steps;
                    self.stats.missed_samples += steps - 1;
                    let t = s.stamp_ns as f64 * 1e-9;
                    let tr = self.supervisor.observe(Observation::Sample {
                        valid: true,
                        status: s.status,
                    });
                    self.count_transition(tr);
                    if tr.entered_active {
                        // Bumpless: start at this sample, and answer it already (at rest).
                        self.controller.reset(s, t);
                    }
                    if self.supervisor.state() == DaemonState::Active {
                        let input = StepInput {
                            dt: steps as f64 * self.period_ns as f64 * 1e-9,
                            t,
                            now_ns: wake.at_ns,
                            setpoint: setpoint.as_ref(),
                            compensation_scale,
                        };
                        (cmd, tel) = self.controller.step(s, &input);
                        stepped = cmd.mode == MODE_ACTIVE;
                        if !stepped {
                            let tr = self.supervisor.controller_fault();
                            self.count_transition(tr);
                        }
                    }
                }
                Err(reason) => {
                    self.stats.rejected[reason.index()] += 1;
                    let tr = self.supervisor.observe(Observation::Sample {
                        valid: false,
                        status: s.status,
                    });
                    self.count_transition(tr);
                }
            }
        } else {
            let tr = if self.mode == TimingMode::Lockstep {
                self.supervisor.stream_lost()
            } else {
                self.supervisor.observe(Observation::NoSample)
            };
            self.count_transition(tr);
        }
        let state = self.supervisor.state();
        if !stepped {
            cmd.mode = state.idle_mode();
            cmd.fault = self.supervisor.fault_bits();
            cmd.u_m = [0.0; MAX_JOINTS];
            tel.n_joints = MAX_JOINTS as u32;
            tel.seq = cmd.seq;
            tel.compensation = self.controller.mode().code();
            tel.mode = cmd.mode;
            tel.fault = cmd.fault;
        }
        tel.state = state.code();

        // Every sample is answered; without one, only a change of state is announced (not in
        // lockstep, where the bridge expects exactly one command per sample).
        let announce = state != state_before && self.mode != TimingMode::Lockstep;
        if sample.is_some() || announce {
            let publish_ns = now_ns();
            cmd.stamp_ns = publish_ns;
            if self.ports.publish_command(&cmd) {
                self.publish_fail_run = 0;
            } else {
                self.publish_fail_run = self.publish_fail_run.saturating_add(1);
                let faulted = self.supervisor.fault_bits() & FAULT_PUBLISH != 0;
                if self.publish_fail_run >= self.publish_fail_limit && !faulted {
                    let tr = self.supervisor.publish_fault();
                    self.count_transition(tr);
                }
            }
            self.last_published_seq = cmd.seq;
            let age = match sample {
                Some(s) if self.mode != TimingMode::Lockstep => signed_gap(publish_ns, s.stamp_ns),
                _ => 0,
            };
            tel.compute_ns = signed_gap(publish_ns, wake.at_ns);
            tel.sample_age_ns = age;
            record(&mut self.stats.compute, tel.compute_ns);
            record(&mut self.stats.sample_age, age);
        }
        // Wake latency and telemetry every cycle, sample or not.
        record(&mut self.stats.wake_latency, wake.latency_ns);
        tel.stamp_ns = now_ns();
        tel.cycle = self.stats.cycles;
        tel.wake_latency_ns = wake.latency_ns;
        self.ports.publish(&self.ports.telemetry, &tel);
        self.stats.cycles += 1;
        if self.stats.cycles.is_multiple_of(self.stats_every) {
            self.publish_stats();
        }
    }

    fn publish_stats(&mut self) {
        let (a, p) = loop_alloc::counts();
        self.stats.allocations = a - self.alloc_base.0;
        self.stats.port_allocations = p - self.alloc_base.1;
        self.stats.state = self.supervisor.state().code();
        let errors = self.ports.errors.get();
        self.stats.receive_errors = errors.receive;
        self.stats.send_errors = errors.send;
        self.stats.connect_errors = errors.connect;
        self.stats.stamp_ns = now_ns();
        self.stats.seq += 1;
        self.ports.publish(&self.ports.stats, &self.stats);
        let sh = &self.shared;
        sh.state.store(self.stats.state as u64, Ordering::Relaxed);
        sh.cycles.store(self.stats.cycles, Ordering::Relaxed);
        sh.overruns.store(self.stats.overruns, Ordering::Relaxed);
        sh.rejected
            .store(self.stats.rejected.iter().sum(), Ordering::Relaxed);
        sh.faults.store(self.stats.faults, Ordering::Relaxed);
        sh.allocations
            .store(self.stats.allocations, Ordering::Relaxed);
    }

    /// The last word: HOLD, zero torque (seq of the last answered sample; a bridge applies HOLD
    /// whatever its seq), then the final statistics. Allocation-free, so it also serves after
    /// a panic.
    fn publish_hold(&mut self) {
        let mut cmd = TorqueCommand::zeroed();
        cmd.n_joints = MAX_JOINTS as u32;
        cmd.seq = self.last_published_seq;
        cmd.mode = MODE_HOLD;
        cmd.stamp_ns = now_ns();
        self.ports.publish_command(&cmd);
        self.publish_stats();
    }
}

/// `a - b` [ns] as i64, saturating instead of overflowing on any stamps.
fn signed_gap(a: u64, b: u64) -> i64 {
    (i128::from(a) - i128::from(b)).clamp(i128::from(i64::MIN), i128::from(i64::MAX)) as i64
}

/// Compensation scale during shutdown: 1 until asked, then a linear ramp to 0 over `ramp_ns`.
struct Shutdown<'a> {
    flag: &'a AtomicBool,
    ramp_ns: u64,
    since_ns: Option<u64>,
}

impl Shutdown<'_> {
    /// (scale, done).
    fn scale(&mut self, now: u64) -> (f64, bool) {
        if !self.flag.load(Ordering::Relaxed) {
            return (1.0, false);
        }
        let since = *self.since_ns.get_or_insert(now);
        let elapsed = now.saturating_sub(since);
        if self.ramp_ns == 0 || elapsed >= self.ramp_ns {
            return (0.0, true);
        }
        (1.0 - elapsed as f64 / self.ramp_ns as f64, false)
    }
}

/// Longest single blocking wait in lockstep, so a shutdown request is seen quickly.
const LOCKSTEP_WAIT_SLICE: Duration = Duration::from_millis(10);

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
            "{leftovers} leftover file(s) of killed processes removed"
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
    let mut d = Daemon::new(valid, ports, &rt, shared);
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
    let st = &d.stats;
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
    let mut stop = Shutdown {
        flag: shutdown,
        ramp_ns: (c.safety.shutdown_ramp_s * 1e9) as u64,
        since_ns: None,
    };
    loop_alloc::start_loop_thread();
    d.alloc_base = loop_alloc::counts();
    let start = now_ns();
    d.stats.start_ns = start;
    let period = d.period_ns;
    let mut next = start + period;
    let spin_ns = u64::from(c.timing.spin_us) * 1000;
    let lockstep_timeout = Duration::from_secs_f64(c.timing.lockstep_timeout_s);
    let mut expected: Option<u64> = None;
    loop {
        if options.panic_after_cycles == Some(d.stats.cycles) {
            panic!("test fault hook: panic after {} cycles", d.stats.cycles);
        }
        let (scale, done) = stop.scale(now_ns());
        if done {
            break;
        }
        d.ports.update_connections();
        match d.mode {
            TimingMode::Period => {
                sleep_until_ns(next);
                let at = now_ns();
                let wake = Wake {
                    at_ns: at,
                    latency_ns: signed_gap(at, next),
                };
                let s = d.ports.newest_sample();
                d.cycle(s.as_ref(), wake, scale);
                next += period;
                let now = now_ns();
                if now > next {
                    d.stats.overruns += 1;
                    next += (now - next).div_ceil(period) * period;
                }
            }
            TimingMode::Sample => {
                // With spin_us, sleep until just before the expected sample and poll; fall
                // back to the event when nothing came in time or the stream is irregular.
                let mut got = None;
                if let (Some(exp), true) = (expected, spin_ns > 0) {
                    sleep_until_ns(exp.saturating_sub(spin_ns));
                    let deadline = exp + period / 2;
                    while now_ns() < deadline {
                        if let Some(s) = d.ports.newest_sample() {
                            got = Some(s);
                            break;
                        }
                        core::hint::spin_loop();
                    }
                    d.ports.clear_sensor_events();
                }
                if got.is_none() {
                    d.ports
                        .wait_sensor_event(Duration::from_nanos(period * 3 / 2));
                    got = d.ports.newest_sample();
                }
                let at = now_ns();
                let latency = got.map_or(0, |(s, _)| signed_gap(at, s.stamp_ns));
                expected = got.map(|_| at + period);
                d.cycle(
                    got.as_ref(),
                    Wake {
                        at_ns: at,
                        latency_ns: latency,
                    },
                    scale,
                );
                let now = now_ns();
                if now > at + period {
                    d.stats.overruns += 1;
                }
            }
            TimingMode::Lockstep => {
                // Time comes from the sample stamps; wall time only bounds the wait.
                let started = now_ns();
                let mut got = d.ports.newest_sample();
                while got.is_none()
                    && now_ns() - started < lockstep_timeout.as_nanos() as u64
                    && !shutdown.load(Ordering::Relaxed)
                {
                    d.ports.wait_sensor_event(LOCKSTEP_WAIT_SLICE);
                    d.ports.update_connections();
                    got = d.ports.newest_sample();
                }
                if got.is_none() && shutdown.load(Ordering::Relaxed) {
                    continue;
                }
                let at = now_ns();
                d.cycle(
                    got.as_ref(),
                    Wake {
                        at_ns: at,
                        latency_ns: 0,
                    },
                    scale,
                );
            }
        }
    }
}
