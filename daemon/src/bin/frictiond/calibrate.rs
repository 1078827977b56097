//! `frictiond calibrate`: identifies each motor's friction on a running robot (hal-sim or a real
//! bridge, with frictiond running on it under `trajectory.kind = "setpoint"`).
//!
//! It drives the excitation of [`frictiond::calibration::Plan`] through the setpoint service,
//! one joint at a time, the others held where they were; pairs every sensor sample (theta_m,
//! the robot's clock) with frictiond's telemetry of it (tau_f_hat, e_fric, eq. (19)); reduces
//! each sweep's plateau per motor; fits eq. (4) per motor; and prints a TOML fragment (stdout),
//! one progress line per sweep and a summary (stderr), and writes the report directory
//! (`report.json`, `motor-N.svg`). The motor velocity is measured (theta_m over the sample
//! stamps) after the two first-order lags tau_f_hat has (the velocity filter and eq. (7)), so a
//! plateau's mean friction and mean velocity describe the same interval
//! ([`FirstOrderLag`]).
//!
//! The plan runs on the robot's clock (the sample stamps), not the wall clock: in lockstep
//! simulation the robot is many times faster than real time, and a setpoint stream paced by
//! wall time would move it in steps. One setpoint goes out per batch of new samples (per sample
//! when this process keeps up), at least every [`KEEPALIVE_NS`]; each is valid for
//! [`VALID_FOR_NS`], after which frictiond holds its position. Between two setpoints frictiond
//! holds q_d, so a late setpoint is a small step of the reference: harmless to the plateau
//! means (friction is linear in v at one sign, and the mean velocity is measured, not assumed).
//! When this process falls behind by more than [`MAX_STEP_S`] of robot time, the plan advances
//! by that much only (the robot waited at the last setpoint long enough to slow down: a
//! disturbance), and the samples until it settled again are left out of the plateaus.
//!
//! Ctrl-C brings the moving joint to rest where it is (a cosine ramp down), holds it for the
//! settling time, then reports what it has and exits 130.
//!
//! Exit codes: 0 done; 1 frictiond or the robot failed (not ACTIVE, a FAULT, no samples,
//! setpoints refused, the report not written); 2 bad usage or configuration; 130 interrupted.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use frictiond::calibration::{
    self, ExcitationSpec, FirstOrderLag, Plan, PlateauAccumulator, PlateauMean, Stop,
};
use frictiond_contract::topic::Topic;
use frictiond_contract::{
    LoopStats, SensorSample, Setpoint, SetpointReject, Telemetry, MAX_JOINTS, STATE_ACTIVE,
    TELEMETRY_NO_STEP,
};
use frictiond_ipc::clock::now_ns;
use frictiond_ipc::services::{create_node, create_writer, open_event, open_publish_subscribe};
use frictiond_model::config::{self, TrajectoryKind, ValidConfig};
use frictiond_model::dynamics::V7;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use super::{EXIT_CONFIG, EXIT_FAILURE};

mod report;
mod svg;

/// Exit code after Ctrl-C (128 + SIGINT), once the motion is at rest and the report written.
const EXIT_INTERRUPTED: u8 = 130;
/// How long each setpoint is valid [ns]: frictiond holds the last position when the stream stops.
pub const VALID_FOR_NS: u64 = 50_000_000;
/// Longest wall time between two setpoints, also without new samples [ns].
pub const KEEPALIVE_NS: u64 = 10_000_000;
/// Largest step of the plan per setpoint [s of robot time]; more is a disturbance. A tenth of the
/// DLR arm's closed-loop time constants (about 0.1 s): the joint hardly slows meanwhile.
pub const MAX_STEP_S: f64 = 0.01;
/// How long to wait for frictiond to be ACTIVE [s].
const ACTIVE_WAIT: Duration = Duration::from_secs(10);
/// Without a new sample for this long the robot is gone [ns].
const STALE_NS: u64 = 2_000_000_000;
/// Chunk length of the plot's data points and of the steadiness check [s].
const CHUNK_S: f64 = 0.02;
/// Samples or telemetry kept while waiting for their partner.
const PENDING_MAX: usize = 8192;

/// Command-line arguments of `frictiond calibrate`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The TOML configuration frictiond runs with (trajectory.kind = "setpoint").
    #[arg(long)]
    pub config: PathBuf,
    /// Robot name (overrides robot.name, and so every service name).
    #[arg(long)]
    pub robot: Option<String>,
    /// Joints to sweep, 1-based, comma-separated, in this order [default: all].
    #[arg(long, value_delimiter = ',', value_name = "J,J,...")]
    pub joints: Vec<usize>,
    /// Slowest plateau speed, link side [rad/s].
    #[arg(long, default_value_t = 0.05, value_name = "RAD_S")]
    pub min_speed: f64,
    /// Fastest plateau speed, link side [rad/s].
    #[arg(long, default_value_t = 0.5, value_name = "RAD_S")]
    pub max_speed: f64,
    /// Number of plateau speeds, log-spaced from --min-speed to --max-speed, each swept both ways.
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub speeds: usize,
    /// Travel of each sweep, centred on the joint's start position [rad].
    #[arg(
        long,
        default_value_t = 0.3,
        value_name = "RAD",
        allow_negative_numbers = true
    )]
    pub range: f64,
    /// Settling after each ramp before a plateau's samples count [s].
    #[arg(
        long,
        default_value_t = 0.1,
        value_name = "S",
        allow_negative_numbers = true
    )]
    pub settle_s: f64,
    /// Report directory (created): report.json and motor-N.svg [default: calibration-<robot>].
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
}

/// Why the command line or the configuration cannot be used (exit 2).
#[derive(Debug, thiserror::Error)]
enum UsageError {
    #[error("invalid configuration {}:\n  {}", .0.display(), .1.join("\n  "))]
    Config(PathBuf, Vec<String>),
    #[error(
        "trajectory.kind is \"{0}\": frictiond takes setpoints only with trajectory.kind = \"setpoint\""
    )]
    NotSetpoint(&'static str),
    #[error("joint {0}: the robot has joints 1 to {1}")]
    Joint(usize, usize),
    #[error("joint {0} is named twice in --joints")]
    Repeated(usize),
    #[error(
        "joint {joint} at {speed} rad/s turns motor {motor} at {motor_speed:.3} rad/s, above its \
         robot.speed_max {limit} rad/s"
    )]
    Speed {
        joint: usize,
        speed: f64,
        motor: usize,
        motor_speed: f64,
        limit: f64,
    },
    #[error("joint {joint}: the range {lo:.4} .. {hi:.4} rad about its start leaves its limits {min} .. {max} rad")]
    Limits {
        joint: usize,
        lo: f64,
        hi: f64,
        min: f64,
        max: f64,
    },
    #[error("{0}")]
    Plan(#[from] calibration::PlanError),
}

/// Everything decided before touching the robot.
struct Setup {
    config_path: PathBuf,
    valid: ValidConfig,
    robot: String,
    n: usize,
    /// Swept joints, 0-based.
    joints: Vec<usize>,
    speeds: Vec<f64>,
    range: f64,
    plan: Plan,
    /// Per link joint (0-based): the motors its sweep turns, with the motor's velocity per
    /// unit of link velocity (column of T^-1, eq. (25)).
    motors_of: Vec<Vec<(usize, f64)>>,
    report_dir: PathBuf,
}

impl Setup {
    fn new(args: &Args) -> Result<Self, UsageError> {
        let bad_config =
            |e: config::ConfigError| UsageError::Config(args.config.clone(), e.messages());
        let mut c = config::read(&args.config).map_err(&bad_config)?;
        if let Some(r) = &args.robot {
            c.robot.name = r.clone();
        }
        let valid = config::validate(c).map_err(bad_config)?;
        let kind = valid.config.trajectory.kind;
        if kind != TrajectoryKind::Setpoint {
            return Err(UsageError::NotSetpoint(kind.name()));
        }
        let n = valid.config.robot.joints as usize;
        let joints: Vec<usize> = if args.joints.is_empty() {
            (0..n).collect()
        } else {
            let mut seen = Vec::new();
            for &j in &args.joints {
                if j == 0 || j > n {
                    return Err(UsageError::Joint(j, n));
                }
                if seen.contains(&(j - 1)) {
                    return Err(UsageError::Repeated(j));
                }
                seen.push(j - 1);
            }
            seen
        };
        let t_inv = valid.model.coupling.t_inv();
        let motors_of: Vec<Vec<(usize, f64)>> = (0..n)
            .map(|j| {
                (0..n)
                    .filter(|&m| t_inv[(m, j)].abs() > 1e-9)
                    .map(|m| (m, t_inv[(m, j)]))
                    .collect()
            })
            .collect();
        let top = args.max_speed.max(args.min_speed);
        for &j in &joints {
            for &(m, k) in &motors_of[j] {
                let limit = valid.model.speed_max[m];
                if (k * top).abs() > limit {
                    return Err(UsageError::Speed {
                        joint: j + 1,
                        speed: top,
                        motor: m + 1,
                        motor_speed: (k * top).abs(),
                        limit,
                    });
                }
            }
        }
        let speeds = calibration::log_speeds(args.min_speed, args.max_speed, args.speeds);
        let plan = Plan::new(&ExcitationSpec {
            joints: joints.clone(),
            speeds: speeds.clone(),
            range: args.range,
            settle_s: args.settle_s,
        })?;
        let robot = valid.config.robot.name.clone();
        let report_dir = args
            .report
            .clone()
            .unwrap_or_else(|| PathBuf::from(format!("calibration-{robot}")));
        Ok(Self {
            config_path: args.config.clone(),
            valid,
            robot,
            n,
            joints,
            speeds,
            range: args.range,
            plan,
            motors_of,
            report_dir,
        })
    }

    /// The range about the start pose `q0` within the joint limits the URDF gives.
    fn check_limits(&self, q0: &V7) -> Result<(), UsageError> {
        let half = self.range / 2.0;
        for &j in &self.joints {
            if let Some(Some((min, max))) = self.valid.robot.position_limits.get(j) {
                let (lo, hi) = (q0[j] - half, q0[j] + half);
                if lo < *min || hi > *max {
                    return Err(UsageError::Limits {
                        joint: j + 1,
                        lo,
                        hi,
                        min: *min,
                        max: *max,
                    });
                }
            }
        }
        Ok(())
    }
}

/// Runs `frictiond calibrate`.
pub fn run(args: &Args) -> ExitCode {
    let setup = match Setup::new(args) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("frictiond calibrate: {e}");
            return ExitCode::from(EXIT_CONFIG);
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)) {
        eprintln!("frictiond calibrate: cannot install the SIGINT handler: {e}");
        return ExitCode::from(EXIT_FAILURE);
    }
    let ports = match Ports::open(&setup.robot) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("frictiond calibrate: {e}");
            return ExitCode::from(EXIT_FAILURE);
        }
    };
    let start = match ports.wait_active(&stop) {
        Ok(Some(s)) => s,
        Ok(None) => return ExitCode::from(EXIT_INTERRUPTED),
        Err(e) => {
            eprintln!("frictiond calibrate: robot {}: {e}", setup.robot);
            return ExitCode::from(EXIT_FAILURE);
        }
    };
    if let Err(e) = setup.check_limits(&start.q0) {
        eprintln!("frictiond calibrate: {e}");
        return ExitCode::from(EXIT_CONFIG);
    }
    eprintln!(
        "frictiond calibrate: robot {}, joints {}, {} sweeps at {} rad/s over {} rad, {:.1} s of robot time",
        setup.robot,
        report::list(setup.joints.iter().map(|j| j + 1)),
        setup.plan.sweeps().count(),
        report::list(setup.speeds.iter().map(|v| format!("{v:.3}"))),
        setup.range,
        setup.plan.duration_s()
    );
    let mut driver = Driver::new(&setup, &ports, start);
    let outcome = driver.run(&stop);
    let collected = driver.finish(!matches!(outcome, Outcome::Failed(_)));
    let interrupted = matches!(outcome, Outcome::Interrupted);
    let failure = match &outcome {
        Outcome::Done | Outcome::Interrupted => None,
        Outcome::Failed(why) => Some(why.clone()),
    };
    if let Some(why) = &failure {
        eprintln!("frictiond calibrate: stopped: {why}");
    }
    let written = report::write(&setup, &collected, interrupted, failure.as_deref());
    let code = match (&outcome, written) {
        (_, Err(e)) => {
            eprintln!("frictiond calibrate: {e}");
            EXIT_FAILURE
        }
        (Outcome::Done, Ok(())) => return ExitCode::SUCCESS,
        (Outcome::Interrupted, Ok(())) => EXIT_INTERRUPTED,
        (Outcome::Failed(_), Ok(())) => EXIT_FAILURE,
    };
    ExitCode::from(code)
}

type Sub<T> = Subscriber<ipc::Service, T, ()>;

/// The ports: sensor samples and telemetry (the largest buffer the contract allows: a lockstep
/// robot publishes tens of thousands a second), stats, the setpoint writer, and the sensor
/// event to wake on each sample.
struct Ports {
    sensor: Sub<SensorSample>,
    telemetry: Sub<Telemetry>,
    stats: Sub<LoopStats>,
    setpoint: Publisher<ipc::Service, Setpoint, ()>,
    sensor_event: Listener<ipc::Service>,
    _node: Node<ipc::Service>,
}

/// Where the robot was when the calibration started.
struct Start {
    /// The held reference, link coordinates [rad].
    q0: V7,
    /// The newest sample's stamp [ns].
    stamp_ns: u64,
}

impl Ports {
    fn open(robot: &str) -> Result<Self, String> {
        set_log_level_from_env_or(LogLevel::Error);
        let node = create_node("frictiond-calibrate").map_err(|e| e.to_string())?;
        fn reader<M: frictiond_contract::topic::Message>(
            node: &Node<ipc::Service>,
            robot: &str,
        ) -> Result<Sub<M>, String> {
            let f = open_publish_subscribe::<M>(node, robot).map_err(|e| e.to_string())?;
            let buffer = f.static_config().subscriber_max_buffer_size();
            f.subscriber_builder()
                .buffer_size(buffer)
                .create()
                .map_err(|e| format!("{}: subscriber: {e}", f.name()))
        }
        let setpoints =
            open_publish_subscribe::<Setpoint>(&node, robot).map_err(|e| e.to_string())?;
        let setpoint = create_writer(&node, &setpoints).map_err(|e| e.to_string())?;
        let event = open_event(&node, robot, Topic::Sensor).map_err(|e| e.to_string())?;
        let sensor_event = event
            .listener_builder()
            .create()
            .map_err(|e| format!("{}: listener: {e}", event.name()))?;
        Ok(Self {
            sensor: reader(&node, robot)?,
            telemetry: reader(&node, robot)?,
            stats: reader(&node, robot)?,
            setpoint,
            sensor_event,
            _node: node,
        })
    }

    /// Waits for the robot to be ACTIVE (two telemetry messages of successive cycles, so not
    /// one left over from a stopped daemon) and a sensor sample; `None` after Ctrl-C.
    fn wait_active(&self, stop: &AtomicBool) -> Result<Option<Start>, String> {
        let started = now_ns();
        let mut last_cycle = None;
        let mut active = None;
        let mut stamp = None;
        while now_ns() - started < ACTIVE_WAIT.as_nanos() as u64 {
            if stop.load(Ordering::Relaxed) {
                return Ok(None);
            }
            while let Ok(Some(s)) = self.sensor.receive() {
                stamp = Some(s.payload().stamp_ns);
            }
            while let Ok(Some(t)) = self.telemetry.receive() {
                let t = t.payload();
                let live = last_cycle.is_some_and(|c| t.cycle > c);
                last_cycle = Some(t.cycle);
                if live && t.state == STATE_ACTIVE && t.flags & TELEMETRY_NO_STEP == 0 {
                    active = Some(V7::from_column_slice(&t.q_d));
                }
            }
            if let (Some(q0), Some(stamp_ns)) = (active, stamp) {
                return Ok(Some(Start { q0, stamp_ns }));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        Err(match (last_cycle, stamp) {
            (None, _) => format!("no telemetry within {ACTIVE_WAIT:?}: is frictiond running?"),
            (_, None) => {
                format!("no sensor samples within {ACTIVE_WAIT:?}: is the bridge running?")
            }
            _ => format!("frictiond not ACTIVE within {ACTIVE_WAIT:?}"),
        })
    }
}

/// How the run ended.
enum Outcome {
    Done,
    Interrupted,
    Failed(String),
}

/// A sensor sample waiting for its telemetry, tagged with the plan time of the setpoint in
/// force when it came.
#[derive(Clone, Copy)]
struct Tagged {
    seq: u64,
    stamp_ns: u64,
    /// theta_m through the lags tau_f_hat has (eq. (7) and the velocity filter) [rad].
    theta_lag: [f64; MAX_JOINTS],
    plan_t: f64,
    disturbed: bool,
}

/// The shell around the plan: the robot's clock, setpoints, pairing samples with telemetry.
struct Driver<'a> {
    setup: &'a Setup,
    ports: &'a Ports,
    q0: V7,
    /// Plan time of the setpoint in force [s].
    plan_t: f64,
    last_stamp_ns: u64,
    t0_stamp_ns: u64,
    last_seq: u64,
    disturbed_until: f64,
    /// A Ctrl-C's stop: the ramp, the joint, the plan time it started.
    stopping: Option<(Stop, usize, f64)>,
    setpoint_seq: u64,
    last_publish_ns: u64,
    last_sample_ns: u64,
    send_failures: u32,
    rejected_base: Option<[u64; frictiond_contract::SETPOINT_REJECT_REASONS]>,
    samples: VecDeque<Tagged>,
    telemetry: VecDeque<Telemetry>,
    /// Per motor the lags of tau_f_hat: the velocity filter (observer.velocity_cutoff_hz: the
    /// controller passes the observer's net torque through it) and eq. (7) (observer.l).
    lags: [[FirstOrderLag; 2]; MAX_JOINTS],
    collector: Collector<'a>,
    printed: usize,
}

impl<'a> Driver<'a> {
    fn new(setup: &'a Setup, ports: &'a Ports, start: Start) -> Self {
        Self {
            setup,
            ports,
            q0: start.q0,
            plan_t: 0.0,
            last_stamp_ns: start.stamp_ns,
            t0_stamp_ns: start.stamp_ns,
            last_seq: 0,
            disturbed_until: f64::MIN,
            stopping: None,
            setpoint_seq: 0,
            last_publish_ns: 0,
            last_sample_ns: now_ns(),
            send_failures: 0,
            rejected_base: None,
            samples: VecDeque::new(),
            telemetry: VecDeque::new(),
            lags: setup.valid.config.observer.l.0.map(|l| {
                let cutoff = setup.valid.config.observer.velocity_cutoff_hz;
                [
                    FirstOrderLag::new(2.0 * std::f64::consts::PI * cutoff),
                    FirstOrderLag::new(l),
                ]
            }),
            collector: Collector::new(setup),
            printed: 0,
        }
    }

    fn run(&mut self, stop: &AtomicBool) -> Outcome {
        let end = self.setup.plan.duration_s();
        loop {
            // Woken by each sample; the timeout keeps the setpoints alive while none come.
            let _ = self
                .ports
                .sensor_event
                .timed_wait(|_| {}, Duration::from_millis(2));
            let now = now_ns();
            if stop.load(Ordering::Relaxed) && self.stopping.is_none() {
                let (joint, offset, velocity) = self.target();
                self.stopping = Some((Stop::new(offset, velocity), joint, self.plan_t));
                eprintln!(
                    "frictiond calibrate: interrupted: bringing joint {} to rest",
                    joint + 1
                );
            }
            let fresh = self.take_samples();
            if fresh > 0 {
                self.last_sample_ns = now;
            }
            if fresh > 0 || now - self.last_publish_ns >= KEEPALIVE_NS {
                if let Err(why) = self.publish(now) {
                    return Outcome::Failed(why);
                }
            }
            if let Err(why) = self.take_telemetry() {
                return Outcome::Failed(why);
            }
            if let Err(why) = self.check_stats() {
                return Outcome::Failed(why);
            }
            self.print_progress();
            if let Some((stop, _, t0)) = self.stopping {
                if self.plan_t - t0 >= stop.duration_s() + self.setup.plan.settle_s {
                    return Outcome::Interrupted;
                }
            } else if self.plan_t >= end {
                return Outcome::Done;
            }
            if now - self.last_sample_ns > STALE_NS {
                return Outcome::Failed(format!(
                    "no sensor sample for {} s: is the bridge running?",
                    STALE_NS / 1_000_000_000
                ));
            }
        }
    }

    /// The moving joint, its offset and velocity now.
    fn target(&self) -> (usize, f64, f64) {
        match self.stopping {
            Some((stop, joint, t0)) => {
                let (p, v) = stop.at(self.plan_t - t0);
                (joint, p, v)
            }
            None => self.setup.plan.at(self.plan_t),
        }
    }

    /// Drains the sensor samples and advances the plan by the robot time they span; returns
    /// how many came.
    fn take_samples(&mut self) -> usize {
        let mut fresh = 0;
        let mut newest = None;
        // After a Ctrl-C the joint decelerates while the plan's time runs on: no plateau.
        let tagged_disturbed = self.plan_t < self.disturbed_until || self.stopping.is_some();
        while let Ok(Some(s)) = self.ports.sensor.receive() {
            let s = s.payload();
            if s.seq <= self.last_seq {
                continue;
            }
            self.last_seq = s.seq;
            newest = Some(s.stamp_ns);
            let time_s = s.stamp_ns.saturating_sub(self.t0_stamp_ns) as f64 * 1e-9;
            fresh += 1;
            push_bounded(
                &mut self.samples,
                Tagged {
                    seq: s.seq,
                    stamp_ns: s.stamp_ns,
                    theta_lag: lagged(&mut self.lags, time_s, &s.theta_m),
                    plan_t: self.plan_t,
                    disturbed: tagged_disturbed,
                },
            );
        }
        let Some(stamp) = newest else {
            return 0;
        };
        let gap = stamp.saturating_sub(self.last_stamp_ns) as f64 * 1e-9;
        self.last_stamp_ns = stamp;
        if gap > MAX_STEP_S {
            // The robot waited at the last setpoint for part of this gap: its samples, and the
            // settling after, say nothing about steady friction.
            let k = self.samples.len();
            for s in self.samples.range_mut(k.saturating_sub(fresh)..) {
                s.disturbed = true;
            }
            self.disturbed_until = self.plan_t + MAX_STEP_S + self.setup.plan.settle_s;
        }
        self.plan_t += gap.min(MAX_STEP_S);
        fresh
    }

    fn publish(&mut self, now: u64) -> Result<(), String> {
        let (joint, offset, velocity) = self.target();
        let mut sp = Setpoint::zeroed();
        sp.n_joints = self.setup.n as u32;
        // Above every earlier one, also those of an earlier calibration: frictiond refuses a
        // seq not above the one in use.
        self.setpoint_seq = (self.setpoint_seq + 1).max(now);
        sp.seq = self.setpoint_seq;
        sp.stamp_ns = now;
        sp.valid_for_ns = VALID_FOR_NS;
        sp.q_d[..self.setup.n].copy_from_slice(&self.q0.as_slice()[..self.setup.n]);
        sp.q_d[joint] += offset;
        sp.qd_dot[joint] = velocity;
        self.last_publish_ns = now;
        match self.ports.setpoint.send_copy(sp) {
            Ok(_) => self.send_failures = 0,
            Err(e) => {
                self.send_failures += 1;
                if self.send_failures >= 100 {
                    return Err(format!("100 setpoints in a row not sent: {e}"));
                }
            }
        }
        Ok(())
    }

    /// Drains the telemetry, pairs it with its samples (both come in seq order) and feeds the
    /// pairs to the collector.
    fn take_telemetry(&mut self) -> Result<(), String> {
        while let Ok(Some(t)) = self.ports.telemetry.receive() {
            let t = *t.payload();
            if t.state != STATE_ACTIVE {
                return Err(format!(
                    "frictiond left ACTIVE (state {}, fault bits {:#x})",
                    t.state, t.fault
                ));
            }
            push_bounded(&mut self.telemetry, t);
        }
        while let (Some(s), Some(t)) = (self.samples.front(), self.telemetry.front()) {
            if s.seq < t.seq {
                self.samples.pop_front();
            } else if s.seq > t.seq {
                self.telemetry.pop_front();
            } else {
                let (s, t) = (*s, *t);
                self.samples.pop_front();
                self.telemetry.pop_front();
                if t.flags & TELEMETRY_NO_STEP == 0 {
                    let time_s = s.stamp_ns.saturating_sub(self.t0_stamp_ns) as f64 * 1e-9;
                    self.collector.sample(&s, time_s, &t);
                }
            }
        }
        Ok(())
    }

    /// Setpoints frictiond refused for a reason that will not go away by itself.
    fn check_stats(&mut self) -> Result<(), String> {
        while let Ok(Some(s)) = self.ports.stats.receive() {
            let now = s.payload().rejected_setpoints;
            let base = *self.rejected_base.get_or_insert(now);
            for r in [
                SetpointReject::Mismatch,
                SetpointReject::NonFinite,
                SetpointReject::Unused,
            ] {
                let i = r.index();
                if now[i] > base[i] {
                    return Err(format!(
                        "frictiond refuses the setpoints: {} ({}; {} so far)",
                        r.name(),
                        r,
                        now[i] - base[i]
                    ));
                }
            }
        }
        Ok(())
    }

    fn print_progress(&mut self) {
        let total = self.collector.sweeps.len();
        for r in &self.collector.done[self.printed..] {
            eprintln!("frictiond calibrate: {}", report::progress_line(r, total));
        }
        self.printed = self.collector.done.len();
    }

    /// Hands over what was collected; with `rest`, first a last setpoint at rest where the
    /// joint is (not after a failure: frictiond then holds the measured pose itself).
    fn finish(mut self, rest: bool) -> Collected {
        if rest {
            let (joint, offset, _) = self.target();
            self.stopping = Some((Stop::new(offset, 0.0), joint, self.plan_t));
            let _ = self.publish(now_ns());
        }
        // A sweep cut short keeps the plateau it had.
        if self.collector.open.is_some() {
            self.collector.close_open();
        }
        self.print_progress();
        Collected {
            sweeps: self.collector.done,
            e_fric_max: self.collector.e_fric_max,
            e_fric_at: self.collector.e_fric_at,
            e_fric_max_all: self.collector.e_fric_max_all,
            rho_min: self.collector.rho_min,
            planned: self.collector.sweeps.len(),
        }
    }
}

fn lagged(
    lags: &mut [[FirstOrderLag; 2]; MAX_JOINTS],
    t: f64,
    x: &[f64; MAX_JOINTS],
) -> [f64; MAX_JOINTS] {
    std::array::from_fn(|m| {
        let [velocity, observer] = &mut lags[m];
        observer.filter(t, velocity.filter(t, x[m]))
    })
}

fn push_bounded<T>(q: &mut VecDeque<T>, x: T) {
    if q.len() >= PENDING_MAX {
        q.pop_front();
    }
    q.push_back(x);
}

/// One sweep's plateau, per motor it turned.
#[derive(Debug, Clone)]
pub struct SweepResult {
    /// Sweep number, 0-based.
    pub number: usize,
    /// The link joint, 0-based.
    pub joint: usize,
    /// Plateau speed, link side [rad/s].
    pub speed: f64,
    /// Per motor it turned.
    pub motors: Vec<MotorPlateau>,
    /// Disturbances (this process fell behind) left out of the plateau.
    pub disturbances: usize,
}

/// One motor's plateau in one sweep.
#[derive(Debug, Clone)]
pub struct MotorPlateau {
    /// The motor, 0-based.
    pub motor: usize,
    /// The plateau's means; none without samples.
    pub mean: Option<PlateauMean>,
    /// Chunk means (velocity, tau_f_hat) for the plot.
    pub chunks: Vec<(f64, f64)>,
}

/// A plateau being accumulated for one motor.
struct OpenPlateau {
    motor: usize,
    acc: PlateauAccumulator,
    chunks: Vec<(f64, f64)>,
}

/// What the run collected.
pub struct Collected {
    /// Sweeps reduced, in order.
    pub sweeps: Vec<SweepResult>,
    /// Largest E_fric per motor during the plan, outside energy.window_s after a disturbance
    /// (E_fric's window then still holds this process's lapse, not the robot's benign motion) [J].
    pub e_fric_max: [f64; MAX_JOINTS],
    /// Plan time of each [s].
    pub e_fric_at: [f64; MAX_JOINTS],
    /// Largest E_fric per motor during the plan, disturbances included [J].
    pub e_fric_max_all: [f64; MAX_JOINTS],
    /// Smallest compensation scale rho per motor during the plan: below 1, the energy monitor
    /// tripped on the configured threshold, and E_fric was that of less compensation [1].
    pub rho_min: [f64; MAX_JOINTS],
    /// Sweeps planned.
    pub planned: usize,
}

/// Sorts paired samples into the plateau of the sweep they belong to.
struct Collector<'a> {
    setup: &'a Setup,
    /// Segment indices of the sweeps, in order.
    sweeps: Vec<usize>,
    /// The next sweep not yet closed.
    next: usize,
    open: Option<Vec<OpenPlateau>>,
    /// Disturbances in the open sweep's plateau, and whether the last sample was one.
    disturbances: usize,
    in_disturbance: bool,
    done: Vec<SweepResult>,
    e_fric_max: [f64; MAX_JOINTS],
    e_fric_at: [f64; MAX_JOINTS],
    e_fric_max_all: [f64; MAX_JOINTS],
    rho_min: [f64; MAX_JOINTS],
    /// Plan time of the last disturbance [s].
    last_disturbance: f64,
}

impl<'a> Collector<'a> {
    fn new(setup: &'a Setup) -> Self {
        Self {
            setup,
            sweeps: setup.plan.sweeps().collect(),
            next: 0,
            open: None,
            disturbances: 0,
            in_disturbance: false,
            done: Vec::new(),
            e_fric_max: [0.0; MAX_JOINTS],
            e_fric_at: [0.0; MAX_JOINTS],
            e_fric_max_all: [0.0; MAX_JOINTS],
            rho_min: [1.0; MAX_JOINTS],
            last_disturbance: f64::MIN,
        }
    }

    fn sample(&mut self, s: &Tagged, time_s: f64, t: &Telemetry) {
        let plan = &self.setup.plan;
        if s.plan_t >= 0.0 && s.plan_t <= plan.duration_s() {
            if s.disturbed {
                self.last_disturbance = s.plan_t;
            }
            let clean = s.plan_t - self.last_disturbance > self.setup.valid.config.energy.window_s;
            for m in 0..self.setup.n {
                self.e_fric_max_all[m] = self.e_fric_max_all[m].max(t.e_fric[m]);
                if clean && t.e_fric[m] > self.e_fric_max[m] {
                    self.e_fric_max[m] = t.e_fric[m];
                    self.e_fric_at[m] = s.plan_t;
                }
                self.rho_min[m] = self.rho_min[m].min(t.rho[m]);
            }
        }
        // Sweeps whose plateau is over are closed, also those that got no sample at all.
        while self.next < self.sweeps.len()
            && plan.segments[self.sweeps[self.next]].end_s() <= s.plan_t
        {
            self.close_open();
        }
        let Some(&segment) = self.sweeps.get(self.next) else {
            return;
        };
        let seg = &plan.segments[segment];
        let Some((a, b)) = seg.plateau(plan.settle_s) else {
            return;
        };
        if s.plan_t < a || s.plan_t >= b {
            return;
        }
        let open = self.open.get_or_insert_with(|| {
            self.setup.motors_of[seg.joint]
                .iter()
                .map(|&(motor, _)| OpenPlateau {
                    motor,
                    acc: PlateauAccumulator::new(CHUNK_S),
                    chunks: Vec::new(),
                })
                .collect()
        });
        if s.disturbed && !self.in_disturbance {
            self.disturbances += 1;
        }
        self.in_disturbance = s.disturbed;
        for p in open.iter_mut() {
            if s.disturbed {
                p.acc.gap();
            } else if let Some(c) = p
                .acc
                .push(time_s, s.theta_lag[p.motor], t.tau_f_hat[p.motor])
            {
                p.chunks.push(c);
            }
        }
    }

    /// Closes the next sweep with what it has (possibly nothing).
    fn close_open(&mut self) {
        let Some(&segment) = self.sweeps.get(self.next) else {
            return;
        };
        let seg = &self.setup.plan.segments[segment];
        let motors = match self.open.take() {
            Some(open) => open
                .into_iter()
                .map(|p| MotorPlateau {
                    motor: p.motor,
                    mean: p.acc.mean(),
                    chunks: p.chunks,
                })
                .collect(),
            None => self.setup.motors_of[seg.joint]
                .iter()
                .map(|&(motor, _)| MotorPlateau {
                    motor,
                    mean: None,
                    chunks: Vec::new(),
                })
                .collect(),
        };
        self.done.push(SweepResult {
            number: self.next,
            joint: seg.joint,
            speed: seg.speed().unwrap_or(0.0),
            motors,
            disturbances: std::mem::take(&mut self.disturbances),
        });
        self.in_disturbance = false;
        self.next += 1;
    }
}
