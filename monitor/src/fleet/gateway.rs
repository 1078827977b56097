//! `frictionmon gateway`: every robot on this host onto zenoh, read-only.
//!
//! Each poll it drains every robot's `LoopStats` and `Telemetry` (iceoryx2 subscribers, the same
//! as any monitor's: the daemon's loop never waits for them) and publishes, per robot:
//! every `LoopStats`, the newest `Telemetry` and the window's extremes at the decimation rate,
//! and the events derived from the stats. Robots are found by listing the host's iceoryx2
//! services every second; a robot appears when its stats are fresh and is lost when they stop
//! ([`crate::model::FRESH_NS`]), which also drops its liveliness token; after
//! [`LET_GO_AFTER`] without fresh stats the gateway closes its subscribers, so the robot's
//! services can go, and finds it again when they come back.
//!
//! Read-only by construction: the gateway declares no zenoh subscriber, queryable or querier,
//! so nothing from the network reaches it, and it opens no iceoryx2 publisher.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use frictiond_contract::topic::Topic;
use frictiond_contract::{LoopStats, Telemetry};
use frictiond_record::encode::encode;
use iceoryx2::prelude::*;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Publisher;
use zenoh::qos::CongestionControl;
use zenoh::{Session, Wait};

use super::affinity::KeepOff;
use super::event::{changes, Event};
use super::keys::{chunk, robot_key, topic_key, FleetTopic};
use super::session::{open, Endpoints};
use super::window::Window;
use super::FleetError;
use crate::model::{is_new_run, Liveness};
use crate::now_ns;
use crate::source::{drain, drain_opt, Source};

/// How often the gateway polls its subscribers.
pub const POLL: Duration = Duration::from_millis(5);
/// How often it lists the host's services for new robots.
pub const DISCOVER_EVERY: Duration = Duration::from_secs(1);
/// A robot lost this long is let go (its subscribers closed, so its services can go); it is
/// found again when its services come back.
pub const LET_GO_AFTER: Duration = Duration::from_secs(5);
/// Default telemetry rate [Hz].
pub const DEFAULT_RATE_HZ: f64 = 100.0;

/// The gateway's options.
#[derive(Debug, Clone)]
pub struct GatewayOptions {
    /// This host's name in the keys.
    pub host: String,
    /// Telemetry forwarding rate [Hz], (0, 1000].
    pub rate_hz: f64,
    /// Where to listen and connect.
    pub endpoints: Endpoints,
}

/// What the gateway counted, for its exit line.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct GatewayCounts {
    /// Robots found (a robot let go and found again counts again).
    pub robots: usize,
    /// Messages published.
    pub published: u64,
    /// Puts zenoh refused (the message is dropped, never waited for).
    pub dropped: u64,
}

struct Robot {
    source: Source,
    liveness: Liveness,
    alive: bool,
    prev: Option<Box<LoopStats>>,
    window: Window,
    newest: Option<Telemetry>,
    /// When the next window ends (on a grid of the rate's period).
    next_forward: Instant,
    publishers: Vec<Publisher<'static>>,
    token: Option<LivelinessToken>,
    /// Since when it is not alive (found, or lost).
    dead_since: Option<Instant>,
}

/// The names of the robots whose stats service exists on this host.
pub fn robots_on_host() -> Vec<String> {
    let mut found = Vec::new();
    let suffix = format!("/{}", Topic::Stats.suffix());
    let _ = ipc::Service::list(iceoryx2::config::Config::global_config(), |s| {
        let name = s.static_details.name().as_str();
        if let Some(robot) = name
            .strip_prefix(&format!("{}/", frictiond_contract::topic::SERVICE_ROOT))
            .and_then(|r| r.strip_suffix(suffix.as_str()))
        {
            if chunk("robot", robot).is_ok() {
                found.push(robot.to_string());
            }
        }
        CallbackProgression::Continue
    });
    found.sort();
    found.dedup();
    found
}

fn publish(p: &Publisher<'static>, bytes: &[u8], counts: &mut GatewayCounts) {
    match p.put(bytes).wait() {
        Ok(()) => counts.published += 1,
        Err(_) => counts.dropped += 1,
    }
}

impl Robot {
    fn open(session: &Session, host: &str, name: &str) -> Result<Self, FleetError> {
        let source = Source::open(name, &[Topic::Telemetry])?;
        let mut publishers = Vec::new();
        for t in FleetTopic::ALL {
            publishers.push(
                session
                    .declare_publisher(topic_key(host, name, t))
                    .congestion_control(CongestionControl::Drop)
                    .wait()
                    .map_err(FleetError::zenoh)?,
            );
        }
        Ok(Self {
            source,
            liveness: Liveness::default(),
            alive: false,
            prev: None,
            window: Window::default(),
            newest: None,
            next_forward: Instant::now(),
            publishers,
            token: None,
            dead_since: Some(Instant::now()),
        })
    }

    fn publisher(&self, t: FleetTopic) -> &Publisher<'static> {
        &self.publishers[FleetTopic::ALL.iter().position(|x| *x == t).unwrap_or(0)]
    }

    fn event(&self, e: &Event, counts: &mut GatewayCounts) {
        if let Ok(json) = serde_json::to_vec(e) {
            publish(self.publisher(FleetTopic::Events), &json, counts);
        }
    }

    /// One poll: drain, publish, and the appeared / lost transitions.
    fn poll(
        &mut self,
        session: &Session,
        key: &str,
        period: Duration,
        counts: &mut GatewayCounts,
        cpus: &mut KeepOff,
    ) {
        let mut text = String::new();
        let mut stats: Vec<LoopStats> = Vec::new();
        drain(&self.source.stats, |s| stats.push(*s));
        let now = now_ns();
        for s in &stats {
            if let Some(on) = cpus.reserve(s.rt_cpu) {
                eprintln!(
                    "frictionmon gateway: off frictiond's CPU {}, on {on:?}",
                    s.rt_cpu
                );
            }
            self.liveness.observe(s, now);
            text.clear();
            encode(&mut text, s);
            publish(self.publisher(FleetTopic::Stats), text.as_bytes(), counts);
            if let Some(prev) = self.prev.as_deref().filter(|p| !is_new_run(p, s)) {
                for e in changes(prev, s) {
                    self.event(&e, counts);
                }
            }
            self.prev = Some(Box::new(*s));
        }
        let mut window = std::mem::take(&mut self.window);
        let mut newest = self.newest.take();
        drain_opt(&self.source.telemetry, |t| {
            window.push(t);
            newest = Some(*t);
        });
        self.window = window;
        self.newest = newest;
        let now_i = Instant::now();
        if now_i >= self.next_forward {
            // On the grid: the rate holds whatever the poll's jitter; after a stall, from now.
            self.next_forward += period;
            if self.next_forward <= now_i {
                self.next_forward = now_i + period;
            }
            if let Some(t) = self.newest.take() {
                text.clear();
                encode(&mut text, &t);
                publish(
                    self.publisher(FleetTopic::Telemetry),
                    text.as_bytes(),
                    counts,
                );
            }
            if let Some(w) = self.window.take() {
                if let Ok(json) = serde_json::to_vec(&w) {
                    publish(self.publisher(FleetTopic::Window), &json, counts);
                }
            }
        }
        let alive = self.liveness.alive(now_ns());
        if alive != self.alive {
            self.alive = alive;
            if alive {
                self.token = session
                    .liveliness()
                    .declare_token(key.to_string())
                    .wait()
                    .ok();
                self.dead_since = None;
                self.event(&Event::Appeared, counts);
            } else {
                self.token = None;
                self.dead_since = Some(Instant::now());
                self.event(&Event::Lost, counts);
            }
        }
    }
}

/// Runs until `stop`; returns what it counted.
pub fn run(options: &GatewayOptions, stop: &AtomicBool) -> Result<GatewayCounts, FleetError> {
    chunk("host", &options.host)?;
    if !(options.rate_hz > 0.0 && options.rate_hz <= 1000.0) {
        return Err(FleetError::Usage(format!(
            "--rate {} Hz: the telemetry rate must be in (0, 1000]",
            options.rate_hz
        )));
    }
    let period = Duration::from_secs_f64(1.0 / options.rate_hz);
    set_log_level_from_env_or(LogLevel::Error);
    let session = open(&options.endpoints)?;
    let mut robots: BTreeMap<String, Robot> = BTreeMap::new();
    let mut counts = GatewayCounts::default();
    let mut last_discovery: Option<Instant> = None;
    let mut cpus = KeepOff::new();
    while !stop.load(Ordering::Relaxed) {
        if last_discovery.is_none_or(|t| t.elapsed() >= DISCOVER_EVERY) {
            last_discovery = Some(Instant::now());
            for name in robots_on_host() {
                if robots.contains_key(&name) {
                    continue;
                }
                match Robot::open(&session, &options.host, &name) {
                    Ok(r) => {
                        eprintln!("frictionmon gateway: robot {name} found");
                        counts.robots += 1;
                        robots.insert(name, r);
                    }
                    Err(e) => eprintln!("frictionmon gateway: robot {name}: {e}"),
                }
            }
        }
        for (name, r) in &mut robots {
            let key = robot_key(&options.host, name);
            r.poll(&session, &key, period, &mut counts, &mut cpus);
        }
        robots.retain(|name, r| {
            let keep = r.dead_since.is_none_or(|t| t.elapsed() < LET_GO_AFTER);
            if !keep {
                eprintln!("frictionmon gateway: robot {name} let go ({LET_GO_AFTER:?} without fresh stats)");
            }
            keep
        });
        std::thread::sleep(POLL);
    }
    Ok(counts)
}
