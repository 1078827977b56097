//! The performance benchmark: frictiond's timing beside its anchors, measured in one run on the
//! same CPUs and priorities, written to docs/results/performance.md by `scripts/perf.sh`.
//!
//! Layout of every real-time phase: the bridge side (hal-sim, a UDP or iceoryx2 client) on the
//! first CPU at SCHED_FIFO 70, the controller side (frictiond, cyclictest, the echo servers) on
//! the last CPU at SCHED_FIFO 80, as a deployment runs them. Phases run one after another, so
//! none shares a CPU with another's measurement. Without root the priorities are not set and
//! the report says so. Nothing here asserts anything about time: the numbers are reported.

use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use frictiond_contract::histogram::{difference, percentile_ns};
use frictiond_contract::{Histogram, LoopStats, SensorSample, PACING_LOCKED};
use frictiond_ipc::clock::{available_cpus, now_ns, pin_to_cpu, sleep_until_ns};
use frictiond_model::config::{Config, TimingMode};
use iceoryx2::prelude::*;

use crate::perf_fleet::GatewayWindow;
use crate::{unique_robot, Proc, Recorder, TempConfig};

/// FIFO priority of the bridge side.
const BRIDGE_PRIORITY: u8 = 70;
/// FIFO priority of the controller side (frictiond's `timing.priority` in the shipped config).
const CONTROLLER_PRIORITY: u8 = 80;
/// The rate of the timing phases [Hz] (the shipped configuration).
const RATE_HZ: f64 = 3000.0;
/// The rate of the scaling phase [Hz].
const SCALING_RATE_HZ: f64 = 1000.0;
/// Rounds of one robot without and with the gateway: the machine's drift between windows is
/// larger than the gateway's effect, so the comparison is of medians over alternating windows.
const GATEWAY_EFFECT_ROUNDS: usize = 3;
/// Time a phase runs before its window starts (INIT, phase lock acquisition) [s].
const WARM_UP_S: f64 = 1.0;
/// Size of the UDP echo datagram [bytes] (a sample of the contract is 152).
const UDP_PAYLOAD: usize = 144;

/// What to run.
#[derive(Debug, Clone)]
pub struct Options {
    /// Length of every measured window [s].
    pub seconds: f64,
    /// Robot counts of the scaling phase.
    pub robots: Vec<usize>,
}

/// p50, p99 and max of a distribution [ns], and how many values it has.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Dist {
    /// Median [ns].
    pub p50: f64,
    /// 99th percentile [ns].
    pub p99: f64,
    /// Largest value [ns].
    pub max: f64,
    /// Number of values.
    pub count: u64,
}

impl Dist {
    /// From a LoopStats histogram (percentiles at bucket midpoints, within 3.2 %).
    pub fn of_histogram(h: &Histogram) -> Self {
        let p = |q| percentile_ns(h, q).unwrap_or(0) as f64;
        Self {
            p50: p(0.5),
            p99: p(0.99),
            max: h.max_ns.max(0) as f64,
            count: h.count,
        }
    }

    /// From raw values [ns].
    pub fn of_values(mut v: Vec<u64>) -> Self {
        if v.is_empty() {
            return Self::default();
        }
        v.sort_unstable();
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize] as f64;
        Self {
            p50: at(0.5),
            p99: at(0.99),
            max: at(1.0),
            count: v.len() as u64,
        }
    }
}

/// The window of one frictiond run, from two LoopStats.
#[derive(Debug, Clone, Default)]
pub struct LoopWindow {
    /// Wake latency.
    pub wake: Dist,
    /// Compute time (wake to publish).
    pub compute: Dist,
    /// Sample age (command publish minus sample stamp).
    pub age: Dist,
    /// Cycles in the window.
    pub cycles: u64,
    /// Samples missed in the window.
    pub missed: u64,
    /// Overruns in the window.
    pub overruns: u64,
    /// Allocations on the loop thread since start (0 by design).
    pub allocations: u64,
    /// Whether the last LoopStats said phase locked.
    pub locked: bool,
    /// `rt_dma_latency_us` of the last LoopStats.
    pub dma_latency_us: i32,
    /// CPU time of frictiond over the window, per second of wall time (1.0 = one CPU).
    pub daemon_cpu: f64,
    /// The same for its hal-sim.
    pub sim_cpu: f64,
}

fn window_of(stats: &[LoopStats], from_ns: u64) -> Option<LoopWindow> {
    let first = stats.iter().find(|s| s.stamp_ns >= from_ns)?;
    let last = stats.last()?;
    (last.seq > first.seq).then(|| LoopWindow {
        wake: Dist::of_histogram(&difference(&last.wake_latency, &first.wake_latency)),
        compute: Dist::of_histogram(&difference(&last.compute, &first.compute)),
        age: Dist::of_histogram(&difference(&last.sample_age, &first.sample_age)),
        cycles: last.cycles - first.cycles,
        missed: last.missed_samples - first.missed_samples,
        overruns: last.overruns - first.overruns,
        allocations: last.allocations,
        locked: last.pacing == PACING_LOCKED,
        dma_latency_us: last.rt_dma_latency_us,
        ..LoopWindow::default()
    })
}

/// CPU time of a process so far [s]: the nanosecond run time of its threads
/// (/proc/PID/task/*/schedstat), else utime + stime of /proc/PID/stat. The latter counts in clock
/// ticks (10 ms), too coarse for a daemon that computes a few ms per second.
pub(crate) fn cpu_seconds(pid: u32) -> f64 {
    let run_ns = std::fs::read_dir(format!("/proc/{pid}/task"))
        .ok()
        .map(|tasks| {
            tasks
                .flatten()
                .filter_map(|t| std::fs::read_to_string(t.path().join("schedstat")).ok())
                .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
                .sum::<f64>()
        });
    if let Some(ns) = run_ns.filter(|ns| *ns > 0.0) {
        return ns * 1e-9;
    }
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return 0.0;
    };
    // The fields after the command name, which is in parentheses and may hold spaces.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime are fields 14 and 15 of the line, 12 and 13 after the name and state.
    let hz = rustix::param::clock_ticks_per_second() as f64;
    (ticks(11) + ticks(12)) / hz
}

/// The CPUs of the bridge and the controller side.
fn cpus() -> (usize, usize) {
    let all = available_cpus();
    (
        all.first().copied().unwrap_or(0),
        all.last().copied().unwrap_or(0),
    )
}

/// Runs `n` robots (hal-sim real time + frictiond each) on `base` with `edit` for the warm-up
/// and `seconds`; one window per robot (none if a daemon published no statistics).
fn run_robots(
    n: usize,
    base: &str,
    edit: impl Fn(&mut Config),
    seconds: f64,
) -> Vec<Option<LoopWindow>> {
    run_robots_observed(n, base, edit, seconds, false).0
}

/// [`run_robots`], with `frictionmon gateway` attached when `gateway` is set: then also its CPU
/// and the latency from each telemetry stamp to its arrival through zenoh in this process.
pub(crate) fn run_robots_observed(
    n: usize,
    base: &str,
    edit: impl Fn(&mut Config),
    seconds: f64,
    gateway: bool,
) -> (
    Vec<Option<LoopWindow>>,
    Option<crate::perf_fleet::GatewayWindow>,
) {
    let (bridge_cpu, _) = cpus();
    let cfg = TempConfig::new(base, edit);
    let cpu = bridge_cpu.to_string();
    let mut runs = Vec::new();
    for _ in 0..n {
        let robot = unique_robot("perf");
        let stats = Recorder::<LoopStats>::start(&robot);
        let sim = Proc::spawn_real_time(
            "hal-sim",
            BRIDGE_PRIORITY,
            &["--config", cfg.path(), "--robot", &robot, "--cpu", &cpu],
        );
        let daemon = Proc::spawn(
            "frictiond",
            &["run", "--config", cfg.path(), "--robot", &robot],
        );
        runs.push((stats, sim, daemon));
    }
    let mut observer = gateway.then(crate::perf_fleet::Observer::start);
    std::thread::sleep(Duration::from_secs_f64(WARM_UP_S));
    let from = now_ns();
    if let Some(o) = &mut observer {
        o.begin(from);
    }
    let cpu0: Vec<(f64, f64)> = runs
        .iter()
        .map(|(_, s, d)| (cpu_seconds(d.pid()), cpu_seconds(s.pid())))
        .collect();
    let t0 = Instant::now();
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let wall = t0.elapsed().as_secs_f64();
    let cpu1: Vec<(f64, f64)> = runs
        .iter()
        .map(|(_, s, d)| (cpu_seconds(d.pid()), cpu_seconds(s.pid())))
        .collect();
    let gateway = observer.map(|o| o.finish(wall));
    let windows = runs
        .into_iter()
        .zip(cpu0.into_iter().zip(cpu1))
        .map(|((stats, mut sim, mut daemon), (c0, c1))| {
            daemon.interrupt(Duration::from_secs(5));
            sim.interrupt(Duration::from_secs(5));
            let mut w = window_of(&stats.finish(), from)?;
            w.daemon_cpu = (c1.0 - c0.0) / wall;
            w.sim_cpu = (c1.1 - c0.1) / wall;
            Some(w)
        })
        .collect();
    (windows, gateway)
}

fn one_robot(edit: impl Fn(&mut Config), seconds: f64) -> Option<LoopWindow> {
    run_robots(1, "dlr-medical.toml", edit, seconds)
        .pop()
        .flatten()
}

/// cyclictest on the controller CPU at the controller's priority and the control rate, while
/// hal-sim runs on the bridge CPU as in the frictiond phases. `Err`: why it could not run.
fn cyclictest(seconds: f64) -> Result<Dist, String> {
    if Command::new("cyclictest").arg("--help").output().is_err() {
        return Err("cyclictest is not installed (apt-get install rt-tests)".into());
    }
    let (bridge_cpu, cpu) = cpus();
    let robot = unique_robot("perf-ct");
    let cfg = TempConfig::new("dlr-medical.toml", |_| {});
    let cpu_arg = bridge_cpu.to_string();
    let mut sim = Proc::spawn_real_time(
        "hal-sim",
        BRIDGE_PRIORITY,
        &["--config", cfg.path(), "--robot", &robot, "--cpu", &cpu_arg],
    );
    std::thread::sleep(Duration::from_secs_f64(WARM_UP_S));
    let hist = std::env::temp_dir().join(format!("{robot}.hist"));
    let out = Command::new("cyclictest")
        .args([
            "-m",
            "-q",
            "-t",
            "1",
            "-p",
            &CONTROLLER_PRIORITY.to_string(),
            "-a",
            &cpu.to_string(),
            "-i",
            &((1e6 / RATE_HZ).round() as u64).to_string(),
            "-D",
            &format!("{}", seconds.ceil() as u64),
            "-h",
            "4000",
            &format!("--histfile={}", hist.display()),
        ])
        .output();
    sim.interrupt(Duration::from_secs(5));
    let text = std::fs::read_to_string(&hist).unwrap_or_default();
    let _ = std::fs::remove_file(&hist);
    let out = out.map_err(|e| format!("cyclictest: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "cyclictest failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    // "<latency us> <count>" per line; "#" lines are the summary.
    let mut values = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let mut f = line.split_whitespace().map(|v| v.parse::<u64>());
        if let (Some(Ok(us)), Some(Ok(n))) = (f.next(), f.next()) {
            values.extend(std::iter::repeat_n(us * 1000, n as usize));
        }
    }
    if values.is_empty() {
        return Err(format!(
            "cyclictest wrote no histogram ({})",
            hist.display()
        ));
    }
    Ok(Dist::of_values(values))
}

/// Pins the calling thread and makes it SCHED_FIFO `priority` (best effort, as the binaries do).
fn real_time_thread(cpu: usize, priority: u8) {
    let _ = pin_to_cpu(cpu);
    crate::fifo_current_thread(priority);
}

/// A round trip: the client side sends and waits for the echo; the server side echoes. Both
/// return false to stop.
trait PingPong: 'static {
    /// Client: send ping `k` and wait for its echo; false if it did not come.
    fn ping(&mut self, k: u64) -> bool;
    /// Server: echo one ping; false once the client is done.
    fn pong(&mut self, done: &AtomicBool) -> bool;
}

/// Round trips at the control rate, client on the bridge CPU, server on the controller CPU.
fn round_trips<C: PingPong, S: PingPong>(
    client: impl FnOnce() -> C + Send + 'static,
    server: impl FnOnce() -> S + Send + 'static,
    seconds: f64,
) -> Dist {
    let (bridge_cpu, cpu) = cpus();
    let done = Arc::new(AtomicBool::new(false));
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let flag = done.clone();
    let srv = std::thread::spawn(move || {
        real_time_thread(cpu, CONTROLLER_PRIORITY);
        let mut s = server();
        let _ = ready_tx.send(());
        while s.pong(&flag) {}
    });
    let _ = ready_rx.recv_timeout(Duration::from_secs(5));
    let flag = done.clone();
    let cli = std::thread::spawn(move || {
        real_time_thread(bridge_cpu, BRIDGE_PRIORITY);
        let mut c = client();
        let period = (1e9 / RATE_HZ) as u64;
        let warm = (WARM_UP_S * RATE_HZ) as u64;
        let n = warm + (seconds * RATE_HZ) as u64;
        let start = now_ns() + period;
        let mut rtt = Vec::with_capacity(n as usize);
        for k in 0..n {
            sleep_until_ns(start + k * period, None);
            let t = now_ns();
            if c.ping(k) && k >= warm {
                rtt.push(now_ns() - t);
            }
        }
        flag.store(true, Ordering::Relaxed);
        rtt
    });
    let rtt = cli.join().unwrap_or_default();
    let _ = srv.join();
    Dist::of_values(rtt)
}

/// How long a ping waits for its echo.
const ECHO_TIMEOUT: Duration = Duration::from_millis(100);

struct Udp {
    socket: std::net::UdpSocket,
    peer: Option<std::net::SocketAddr>,
    buf: [u8; UDP_PAYLOAD],
}

impl Udp {
    fn bind() -> std::io::Result<Self> {
        let socket = std::net::UdpSocket::bind("127.0.0.1:0")?;
        socket.set_read_timeout(Some(ECHO_TIMEOUT))?;
        Ok(Self {
            socket,
            peer: None,
            buf: [0; UDP_PAYLOAD],
        })
    }
}

impl PingPong for Udp {
    fn ping(&mut self, k: u64) -> bool {
        self.buf[..8].copy_from_slice(&k.to_le_bytes());
        let Some(peer) = self.peer else { return false };
        if self.socket.send_to(&self.buf, peer).is_err() {
            return false;
        }
        // An echo of an earlier, late ping is skipped.
        while let Ok(n) = self.socket.recv(&mut self.buf) {
            if n >= 8 && self.buf[..8] == k.to_le_bytes() {
                return true;
            }
        }
        false
    }

    fn pong(&mut self, done: &AtomicBool) -> bool {
        if let Ok((n, from)) = self.socket.recv_from(&mut self.buf) {
            let _ = self.socket.send_to(&self.buf[..n], from);
        }
        !done.load(Ordering::Relaxed)
    }
}

fn udp_round_trips(seconds: f64) -> Result<Dist, String> {
    let server = Udp::bind().map_err(|e| format!("UDP: {e}"))?;
    let addr = server
        .socket
        .local_addr()
        .map_err(|e| format!("UDP: {e}"))?;
    let mut client = Udp::bind().map_err(|e| format!("UDP: {e}"))?;
    client.peer = Some(addr);
    Ok(round_trips(move || client, move || server, seconds))
}

/// One side of the raw iceoryx2 ping-pong: a publisher and notifier for its direction, a
/// subscriber and listener for the other, payloads of the contract's sample type.
struct Iox {
    tx: iceoryx2::port::publisher::Publisher<ipc::Service, SensorSample, ()>,
    tx_event: iceoryx2::port::notifier::Notifier<ipc::Service>,
    rx: iceoryx2::port::subscriber::Subscriber<ipc::Service, SensorSample, ()>,
    rx_event: iceoryx2::port::listener::Listener<ipc::Service>,
    poll: bool,
    _node: Node<ipc::Service>,
}

impl Iox {
    fn open(tag: &str, send: &str, receive: &str, poll: bool) -> Self {
        let node = NodeBuilder::new()
            .create::<ipc::Service>()
            .expect("iceoryx2 node");
        let topic = |dir: &str| {
            ServiceName::new(&format!("frictiond-bench/{tag}/{dir}")).expect("service name")
        };
        let data = |dir: &str| {
            node.service_builder(&topic(dir))
                .publish_subscribe::<SensorSample>()
                .open_or_create()
                .expect("pub-sub service")
        };
        let event = |dir: &str| {
            node.service_builder(&topic(&format!("{dir}-event")))
                .event()
                .open_or_create()
                .expect("event service")
        };
        Self {
            tx: data(send).publisher_builder().create().expect("publisher"),
            tx_event: event(send).notifier_builder().create().expect("notifier"),
            rx: data(receive)
                .subscriber_builder()
                .create()
                .expect("subscriber"),
            rx_event: event(receive)
                .listener_builder()
                .create()
                .expect("listener"),
            poll,
            _node: node,
        }
    }

    /// The next message within [`ECHO_TIMEOUT`]: busy-polled, or on the event.
    fn next(&self) -> Option<SensorSample> {
        let deadline = Instant::now() + ECHO_TIMEOUT;
        loop {
            if let Ok(Some(s)) = self.rx.receive() {
                return Some(*s);
            }
            if Instant::now() >= deadline {
                return None;
            }
            if self.poll {
                core::hint::spin_loop();
            } else {
                let _ = self.rx_event.timed_wait(|_| {}, Duration::from_millis(10));
            }
        }
    }

    fn send(&self, s: SensorSample) -> bool {
        self.tx.send_copy(s).is_ok() && (self.poll || self.tx_event.notify().is_ok())
    }
}

impl PingPong for Iox {
    fn ping(&mut self, k: u64) -> bool {
        let mut s = SensorSample::zeroed();
        s.seq = k;
        if !self.send(s) {
            return false;
        }
        while let Some(r) = self.next() {
            if r.seq == k {
                return true;
            }
        }
        false
    }

    fn pong(&mut self, done: &AtomicBool) -> bool {
        if let Some(s) = self.next() {
            self.send(s);
        }
        !done.load(Ordering::Relaxed)
    }
}

fn iceoryx2_round_trips(poll: bool, seconds: f64) -> Dist {
    let tag = unique_robot(if poll { "poll" } else { "event" });
    let server_tag = tag.clone();
    // Each side opens its ports on its own thread (iceoryx2's ipc ports stay on one thread);
    // the server first, and the ports connect on their first send and receive.
    round_trips(
        move || Iox::open(&tag, "ping", "pong", poll),
        move || Iox::open(&server_tag, "pong", "ping", poll),
        seconds,
    )
}

/// `timing.spin_us` of the two-CPU lockstep run: each side polls this long for the other.
const LOCKSTEP_SPIN_US: u32 = 50;

/// Lockstep speed: simulated seconds per wall second of hal-sim's run (its own summary), with
/// hal-sim and frictiond on two CPUs, polling for each other, or on one, on events.
fn lockstep_speed(sim_seconds: f64, one_cpu: bool) -> Result<f64, String> {
    let (bridge_cpu, cpu) = cpus();
    let robot = unique_robot("perf-ls");
    let cfg = TempConfig::new("dlr-medical.toml", |c| {
        c.timing.mode = TimingMode::Lockstep;
        c.timing.spin_us = if one_cpu { 0 } else { LOCKSTEP_SPIN_US };
    });
    let mut daemon = Proc::spawn(
        "frictiond",
        &["run", "--config", cfg.path(), "--robot", &robot],
    );
    // hal-sim's clock starts at its first sample: let frictiond be up by then.
    if !daemon.wait_for_log("rt:", Duration::from_secs(10)) {
        return Err(format!("frictiond did not start: {}", daemon.log()));
    }
    let sim_cpu = if one_cpu { cpu } else { bridge_cpu }.to_string();
    let duration = sim_seconds.to_string();
    let mut sim = Proc::spawn_real_time(
        "hal-sim",
        BRIDGE_PRIORITY,
        &[
            "--config",
            cfg.path(),
            "--robot",
            &robot,
            "--lockstep",
            "--duration",
            &duration,
            "--cpu",
            &sim_cpu,
        ],
    );
    let status = sim.wait_timeout(Duration::from_secs_f64(30.0 + sim_seconds * 2.0));
    daemon.interrupt(Duration::from_secs(5));
    let log = sim.log();
    if status.is_none() {
        return Err(format!("hal-sim did not finish: {log}"));
    }
    // "... simulated X s in Y s (Zx real time) ..."
    log.split("s in ")
        .nth(1)
        .and_then(|r| r.split_once(" s "))
        .and_then(|(wall, _)| wall.trim().parse::<f64>().ok())
        .map(|wall| sim_seconds / wall.max(1e-9))
        .ok_or_else(|| format!("no summary in hal-sim's log: {log}"))
}

/// hal-sim's cycle without I/O (acquire + 4 substeps): the lockstep ceiling [x real time].
fn plant_speed(seconds: f64) -> f64 {
    let text = std::fs::read_to_string(crate::config("dlr-medical.toml")).unwrap_or_default();
    let Ok(valid) = frictiond_model::config::parse(&text) else {
        return 0.0;
    };
    let periods = (seconds * RATE_HZ * 20.0) as u64;
    let wall = hal_sim::plant_bench::run_periods(&valid, periods).as_secs_f64();
    periods as f64 / RATE_HZ / wall.max(1e-9)
}

/// Median time of one 7-DOF step [ns] over batches of 1000 steps for `seconds`.
fn step_median(seconds: f64) -> f64 {
    let mut bench = frictiond::step_bench::StepBench::shipped();
    let mut per_step = Vec::new();
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < seconds || per_step.len() < 10 {
        let t = Instant::now();
        for _ in 0..1000 {
            std::hint::black_box(bench.step());
        }
        per_step.push((t.elapsed().as_nanos() / 1000) as u64);
    }
    Dist::of_values(per_step).p50
}

/// The machine, for the report's header.
fn machine() -> String {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpuinfo
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map_or("unknown CPU".into(), |(_, m)| m.trim().to_string());
    let vm = cpuinfo.contains(" hypervisor");
    let kernel = rustix::system::uname();
    let build = if cfg!(all(target_feature = "avx2", target_feature = "fma")) {
        "built with AVX2 and FMA (x86-64-v3 or later)"
    } else {
        "built for the baseline of its target (x86-64: SSE2)"
    };
    format!(
        "{model}, {} CPUs available{}, Linux {} {}, {}, {build}",
        available_cpus().len(),
        if vm { " (virtual machine)" } else { "" },
        kernel.release().to_string_lossy(),
        kernel.version().to_string_lossy(),
        if rustix::process::geteuid().is_root() {
            "root (SCHED_FIFO, mlockall, PM QoS)"
        } else {
            "not root: no SCHED_FIFO, no PM QoS, the timing is degraded"
        }
    )
}

fn us(ns: f64) -> String {
    format!("{:.1}", ns * 1e-3)
}

fn ratio(a: f64, b: f64) -> String {
    if b > 0.0 {
        format!("{:.2}x", a / b)
    } else {
        "-".into()
    }
}

/// A phase's outcome: its numbers, or why it has none.
type Phase<T> = Result<T, String>;

fn loop_phase(w: Option<LoopWindow>) -> Phase<LoopWindow> {
    w.ok_or_else(|| "frictiond published no statistics in the window".into())
}

/// Everything measured in one run.
#[derive(Debug)]
pub struct Measured {
    /// Period mode, phase locked.
    pub period_locked: Phase<LoopWindow>,
    /// Period mode, free-running grid.
    pub period_free: Phase<LoopWindow>,
    /// cyclictest's wake latency.
    pub cyclictest: Phase<Dist>,
    /// Sample mode with `spin_us` 200.
    pub sample_spin: Phase<LoopWindow>,
    /// Sample mode on the event only.
    pub sample_event: Phase<LoopWindow>,
    /// UDP loopback echo round trips.
    pub udp: Phase<Dist>,
    /// Raw iceoryx2 ping-pong, event-driven.
    pub iox_event: Dist,
    /// Raw iceoryx2 ping-pong, busy-polled.
    pub iox_poll: Dist,
    /// Lockstep speed, two CPUs and one [x real time].
    pub lockstep: [Phase<f64>; 2],
    /// hal-sim's cycle alone, no I/O [x real time].
    pub plant_speed: f64,
    /// Median 7-DOF step [ns].
    pub step_ns: f64,
    /// Scaling at 1 kHz: robot count and one window per robot.
    pub scaling: Vec<(usize, Vec<Option<LoopWindow>>)>,
    /// One robot at 1 kHz without and with the gateway attached, alternating
    /// ([`GATEWAY_EFFECT_ROUNDS`] rounds of each): (attached, window).
    pub gateway_effect: Vec<(bool, Option<LoopWindow>)>,
    /// The fleet at 1 kHz: robot count, one window per robot, and the gateway's.
    pub fleet: Vec<(usize, Vec<Option<LoopWindow>>, Option<GatewayWindow>)>,
}

/// Runs every phase; progress on stderr.
pub fn measure(o: &Options) -> Measured {
    let s = o.seconds;
    let phase = |name: &str| eprintln!("perf: {name} ({s} s)");
    phase("frictiond period mode, phase locked");
    let period_locked = loop_phase(one_robot(|c| c.timing.phase_lock = true, s));
    phase("frictiond period mode, free-running grid");
    let period_free = loop_phase(one_robot(|c| c.timing.phase_lock = false, s));
    phase("cyclictest");
    let cyclictest = cyclictest(s);
    phase("frictiond sample mode, spin_us 200");
    let sample_spin = loop_phase(one_robot(
        |c| {
            c.timing.mode = TimingMode::Sample;
            c.timing.spin_us = 200;
        },
        s,
    ));
    phase("frictiond sample mode, event only");
    let sample_event = loop_phase(one_robot(
        |c| {
            c.timing.mode = TimingMode::Sample;
            c.timing.spin_us = 0;
        },
        s,
    ));
    phase("UDP loopback echo");
    let udp = udp_round_trips(s);
    phase("iceoryx2 ping-pong, event");
    let iox_event = iceoryx2_round_trips(false, s);
    phase("iceoryx2 ping-pong, busy-polled");
    let iox_poll = iceoryx2_round_trips(true, s);
    let sim_s = (s * 20.0).max(10.0);
    phase("lockstep, two CPUs");
    let two = lockstep_speed(sim_s, false);
    phase("lockstep, one CPU");
    let one = lockstep_speed(sim_s, true);
    phase("plant alone");
    let plant_speed = plant_speed(s.min(3.0));
    phase("7-DOF step");
    let step_ns = step_median(s.min(3.0));
    let mut scaling = Vec::new();
    for &n in &o.robots {
        phase(&format!("{n} robot(s) at 1 kHz"));
        let edit = |c: &mut Config| c.timing.rate_hz = SCALING_RATE_HZ;
        scaling.push((n, run_robots(n, "dlr-medical-1khz.toml", edit, s)));
    }
    let edit = |c: &mut Config| c.timing.rate_hz = SCALING_RATE_HZ;
    let mut gateway_effect = Vec::new();
    for round in 0..GATEWAY_EFFECT_ROUNDS {
        for g in [false, true] {
            phase(&format!(
                "1 robot at 1 kHz {} the gateway, round {}",
                if g { "with" } else { "without" },
                round + 1
            ));
            let w = run_robots_observed(1, "dlr-medical-1khz.toml", edit, s, g)
                .0
                .pop()
                .flatten();
            gateway_effect.push((g, w));
        }
    }
    let mut fleet = Vec::new();
    for &n in &o.robots {
        phase(&format!("{n} robot(s) at 1 kHz through one gateway"));
        let (windows, gateway) = run_robots_observed(n, "dlr-medical-1khz.toml", edit, s, true);
        fleet.push((n, windows, gateway));
    }
    Measured {
        period_locked,
        period_free,
        cyclictest,
        sample_spin,
        sample_event,
        udp,
        iox_event,
        iox_poll,
        lockstep: [two, one],
        plant_speed,
        step_ns,
        scaling,
        gateway_effect,
        fleet,
    }
}

fn cell<T>(p: &Phase<T>, f: impl Fn(&T) -> String) -> String {
    match p {
        Ok(v) => f(v),
        Err(e) => format!("n/a ({e})"),
    }
}

/// The report as markdown: machine, the table of figures with their anchors and ratios, the
/// targets, scaling, and how to rerun.
pub fn report(o: &Options, m: &Measured, commit: &str) -> String {
    let mut r = String::new();
    let _ = writeln!(r, "# Performance against the anchors\n");
    let _ = writeln!(
        r,
        "Written by `scripts/perf.sh` (the `perf` binary of `tests/`) at commit `{commit}`, \
         {} s per window after {WARM_UP_S} s of warm-up. Machine: {}.\n",
        o.seconds,
        machine()
    );
    let _ = writeln!(
        r,
        "Every real-time phase runs the bridge side (hal-sim, the UDP and iceoryx2 clients) on \
         the first CPU at SCHED_FIFO {BRIDGE_PRIORITY} and the controller side (frictiond, \
         cyclictest, the echo servers) on the last CPU at SCHED_FIFO {CONTROLLER_PRIORITY}, at \
         {RATE_HZ} Hz, one phase after another. frictiond's numbers are the LoopStats \
         histograms over the window (percentiles within 3.2 %); the anchors' are exact. These are \
         one run's numbers on a shared machine: compare the ratios, rerun for the spread.\n"
    );
    let _ = writeln!(r, "| figure | frictiond | anchor in the same run | ratio |");
    let _ = writeln!(r, "|---|---|---|---|");
    let wake = |w: &LoopWindow| format!("{} / {} us", us(w.wake.p50), us(w.wake.p99));
    let _ = writeln!(
        r,
        "| wake latency p50 / p99 (period, phase locked) | {} | cyclictest, same CPU, priority \
         and rate: {} | p99 {} |",
        cell(&m.period_locked, wake),
        cell(&m.cyclictest, |d| format!(
            "{} / {} us",
            us(d.p50),
            us(d.p99)
        )),
        match (&m.period_locked, &m.cyclictest) {
            (Ok(w), Ok(c)) => format!(
                "{}, p50 {:+.1} us",
                ratio(w.wake.p99, c.p99),
                (w.wake.p50 - c.p50) * 1e-3
            ),
            _ => "-".into(),
        }
    );
    let _ = writeln!(
        r,
        "| wake latency p50 / p99 (period, free-running grid) | {} | the same cyclictest | p99 {} |",
        cell(&m.period_free, wake),
        match (&m.period_free, &m.cyclictest) {
            (Ok(w), Ok(c)) => ratio(w.wake.p99, c.p99),
            _ => "-".into(),
        }
    );
    let rtt = |d: &Dist| format!("{} / {} us", us(d.p50), us(d.p99));
    for (name, w, iox, iox_name) in [
        (
            "turnaround sample -> command p50 / p99 (sample mode, spin_us 200)",
            &m.sample_spin,
            &m.iox_poll,
            "busy-polled",
        ),
        (
            "turnaround p50 / p99 (sample mode, event only)",
            &m.sample_event,
            &m.iox_event,
            "event-driven",
        ),
    ] {
        let _ = writeln!(
            r,
            "| {name} | {} | UDP loopback echo, {UDP_PAYLOAD} B, RTT: {}; raw iceoryx2 \
             {iox_name} ping-pong, RTT: {} | {} of UDP RTT; {} of iceoryx2 RTT |",
            cell(w, |w| format!("{} / {} us", us(w.age.p50), us(w.age.p99))),
            cell(&m.udp, rtt),
            rtt(iox),
            match (w, &m.udp) {
                (Ok(w), Ok(u)) => ratio(w.age.p50, u.p50),
                _ => "-".into(),
            },
            cell(w, |w| ratio(w.age.p50, iox.p50)),
        );
    }
    let age = |w: &LoopWindow| {
        format!(
            "{} / {} us, missed {} of {} cycles",
            us(w.age.p50),
            us(w.age.p99),
            w.missed,
            w.cycles
        )
    };
    let _ = writeln!(
        r,
        "| sample age p50 / p99 (period mode) | phase locked: {} | free-running grid: {} | \
         p50 {} |",
        cell(&m.period_locked, age),
        cell(&m.period_free, age),
        match (&m.period_locked, &m.period_free) {
            (Ok(a), Ok(b)) => ratio(a.age.p50, b.age.p50),
            _ => "-".into(),
        }
    );
    let _ = writeln!(
        r,
        "| lockstep simulation speed (7 DOF, 3 kHz, hal-sim + frictiond) | two CPUs, \
         spin_us {LOCKSTEP_SPIN_US}: {}; one CPU, events: {} | goal 50x; hal-sim's cycle alone \
         (4 substeps, no I/O, no controller): {:.1}x | {} of the plant alone |",
        cell(&m.lockstep[0], |x| format!("{x:.1}x real time")),
        cell(&m.lockstep[1], |x| format!("{x:.1}x real time")),
        m.plant_speed,
        cell(&m.lockstep[0], |x| ratio(*x, m.plant_speed)),
    );
    let _ = writeln!(
        r,
        "| one 7-DOF step (median of 1000-step batches) | {} us | goal 0.5 us | {} |",
        format_args!("{:.3}", m.step_ns * 1e-3),
        ratio(m.step_ns, 500.0)
    );
    let allocations: u64 = [
        &m.period_locked,
        &m.period_free,
        &m.sample_spin,
        &m.sample_event,
    ]
    .iter()
    .filter_map(|p| p.as_ref().ok())
    .map(|w| w.allocations)
    .sum();
    let dma = cell(&m.period_locked, |w| {
        if w.dma_latency_us >= 0 {
            format!("{} us held", w.dma_latency_us)
        } else {
            "not held".into()
        }
    });
    let _ = writeln!(
        r,
        "\nAllocations on the loop thread over all frictiond phases: {allocations}. PM QoS \
         (`rt_dma_latency_us`): {dma}. Phase lock at the end of the locked run: {}.\n",
        cell(&m.period_locked, |w| if w.locked {
            "locked".into()
        } else {
            "free".into()
        })
    );
    let _ = writeln!(r, "## Targets\n");
    let _ = writeln!(r, "| target | measured | met |");
    let _ = writeln!(r, "|---|---|---|");
    let mut target = |name: &str, measured: String, met: Option<bool>| {
        let _ = writeln!(
            r,
            "| {name} | {measured} | {} |",
            match met {
                Some(true) => "yes",
                Some(false) => "no",
                None => "-",
            }
        );
    };
    match (&m.period_locked, &m.cyclictest) {
        (Ok(w), Ok(c)) => {
            target(
                "wake latency p99 <= 1.1x cyclictest's",
                ratio(w.wake.p99, c.p99),
                Some(w.wake.p99 <= 1.1 * c.p99),
            );
            target(
                "wake latency p50 at most 2 us above cyclictest's",
                format!("{:+.1} us", (w.wake.p50 - c.p50) * 1e-3),
                Some(w.wake.p50 - c.p50 <= 2_000.0),
            );
        }
        _ => target("wake latency against cyclictest", "n/a".into(), None),
    }
    match (&m.sample_spin, &m.udp) {
        (Ok(w), Ok(u)) => target(
            "turnaround p50 <= 3 us with spin (<= 0.05x UDP RTT)",
            format!("{} us, {} of UDP", us(w.age.p50), ratio(w.age.p50, u.p50)),
            Some(w.age.p50 <= 3_000.0 && w.age.p50 <= 0.05 * u.p50),
        ),
        _ => target("turnaround with spin", "n/a".into(), None),
    }
    match (&m.sample_event, &m.udp) {
        (Ok(w), Ok(u)) => target(
            "turnaround p50 event-only <= 0.5x UDP RTT",
            ratio(w.age.p50, u.p50),
            Some(w.age.p50 <= 0.5 * u.p50),
        ),
        _ => target("turnaround event-only", "n/a".into(), None),
    }
    match &m.period_locked {
        Ok(w) => target(
            "period mode, phase locked: sample age p50 <= 20 us, p99 <= 60 us",
            format!("{} / {} us", us(w.age.p50), us(w.age.p99)),
            Some(w.age.p50 <= 20_000.0 && w.age.p99 <= 60_000.0),
        ),
        Err(e) => target("sample age, phase locked", e.clone(), None),
    }
    let best = m
        .lockstep
        .iter()
        .filter_map(|p| p.as_ref().ok())
        .fold(0.0f64, |a, b| a.max(*b));
    target(
        "lockstep >= 50x real time (the faster of one and two CPUs)",
        format!("{best:.1}x"),
        Some(best >= 50.0),
    );
    target(
        "step median <= 0.5 us",
        format!("{:.3} us", m.step_ns * 1e-3),
        Some(m.step_ns <= 500.0),
    );
    target(
        "0 allocations per cycle",
        allocations.to_string(),
        Some(allocations == 0),
    );
    let _ = writeln!(r, "\n## Scaling at 1 kHz\n");
    let _ = writeln!(
        r,
        "Each robot is a hal-sim (first CPU, FIFO {BRIDGE_PRIORITY}) and a frictiond (last CPU, \
         FIFO {CONTROLLER_PRIORITY}, period mode, phase locked) under its own robot name; all \
         frictionds share one CPU. CPU is process time per wall second (1.0 = one CPU).\n"
    );
    let _ = writeln!(
        r,
        "| robots | frictiond CPU per robot | hal-sim CPU per robot | wake p99 per robot [us] | \
         sample age p99 per robot [us] | overruns | missed samples per 1000 cycles | cycles per \
         robot |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|");
    // The largest robot count: total CPU of each side, and how robots fare there.
    let mut busiest: Option<(usize, f64, f64, f64)> = None;
    for (n, runs) in &m.scaling {
        let ok: Vec<&LoopWindow> = runs.iter().flatten().collect();
        let missed_per_1000 = 1000.0 * ok.iter().map(|w| w.missed).sum::<u64>() as f64
            / ok.iter().map(|w| w.cycles).sum::<u64>().max(1) as f64;
        let list = |f: &dyn Fn(&LoopWindow) -> String| {
            ok.iter().map(|w| f(w)).collect::<Vec<_>>().join(", ")
        };
        let _ = writeln!(
            r,
            "| {n}{} | {} | {} | {} | {} | {} | {:.1} | {} |",
            if ok.len() < *n {
                format!(" ({} without statistics)", n - ok.len())
            } else {
                String::new()
            },
            list(&|w| format!("{:.3}", w.daemon_cpu)),
            list(&|w| format!("{:.3}", w.sim_cpu)),
            list(&|w| us(w.wake.p99)),
            list(&|w| us(w.age.p99)),
            ok.iter().map(|w| w.overruns).sum::<u64>(),
            missed_per_1000,
            list(&|w| w.cycles.to_string()),
        );
        if !ok.is_empty() {
            let wake_p99 = ok.iter().map(|w| w.wake.p99).fold(0.0, f64::max);
            busiest = Some((
                ok.len(),
                ok.iter().map(|w| w.daemon_cpu).sum(),
                ok.iter().map(|w| w.sim_cpu).sum(),
                wake_p99,
            ));
        }
    }
    if let Some((n, daemons, sims, wake_p99)) = busiest {
        let fits = |total: f64| {
            if total > 0.0 {
                format!("{:.0}", (n as f64 / total).floor())
            } else {
                "-".into()
            }
        };
        let _ = writeln!(
            r,
            "\nWhere the machine runs out: with {n} robots the frictionds take {daemons:.2} of \
             their CPU and the hal-sims {sims:.2} of theirs, and the worst wake latency p99 is \
             {} us. At that cost per robot the hal-sims' CPU is full at about {} robots and the \
             frictionds' at about {} (CPU time alone). The cost per robot grows with the count \
             (cache and context switches, see the table), and the wake latency p99 grows as \
             the robots' cycles queue on the shared CPU, so the usable limit is below that: \
             past the largest count measured here, measure it.",
            us(wake_p99),
            fits(sims),
            fits(daemons)
        );
    }
    fleet_report(&mut r, m);
    let _ = writeln!(
        r,
        "\nRerun: `./scripts/perf.sh` (about {:.0} minutes; `--seconds S` per window, \
         `--robots 1,2,4,8`). CI runs it for 1 s per window to prove it works \
         (`tests/tests/perf.rs`).",
        (o.seconds + WARM_UP_S)
            * (9.0 + 2.0 * GATEWAY_EFFECT_ROUNDS as f64 + 2.0 * o.robots.len() as f64)
            / 60.0
            + 0.5
    );
    r
}

/// The fleet section: the gateway's cost per robot, the latency to a fleet view, and its effect
/// on a robot's wake latency.
fn fleet_report(r: &mut String, m: &Measured) {
    let _ = writeln!(r, "\n## The fleet: robots through one gateway at 1 kHz\n");
    let _ = writeln!(
        r,
        "The robots as in the scaling phase, with `frictionmon gateway` (SCHED_OTHER, any CPU) \
         publishing them over zenoh on loopback and a zenoh subscriber in the benchmark \
         decoding their telemetry (100 Hz per robot) as a fleet view does. Latency: from a \
         telemetry sample's stamp (frictiond's cycle) to its arrival in the subscriber (one \
         host, one clock).\n"
    );
    let _ = writeln!(
        r,
        "| robots | gateway CPU, total / per robot | latency p50 / p99 / max [ms] | telemetry \
         messages | wake p99 per robot [us] | loop allocations |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|");
    for (n, runs, gateway) in &m.fleet {
        let ok: Vec<&LoopWindow> = runs.iter().flatten().collect();
        let (cpu, latency, messages) = gateway.as_ref().map_or(
            ("n/a".to_string(), "n/a".to_string(), "0".to_string()),
            |g| {
                (
                    format!("{:.3} / {:.4}", g.cpu, g.cpu / *n as f64),
                    format!(
                        "{:.2} / {:.2} / {:.2}",
                        g.latency.p50 * 1e-6,
                        g.latency.p99 * 1e-6,
                        g.latency.max * 1e-6
                    ),
                    g.messages.to_string(),
                )
            },
        );
        let _ = writeln!(
            r,
            "| {n} | {cpu} | {latency} | {messages} | {} | {} |",
            ok.iter()
                .map(|w| us(w.wake.p99))
                .collect::<Vec<_>>()
                .join(", "),
            ok.iter().map(|w| w.allocations).sum::<u64>()
        );
    }
    let p99s = |attached: bool| -> Vec<f64> {
        m.gateway_effect
            .iter()
            .filter(|(g, _)| *g == attached)
            .filter_map(|(_, w)| w.as_ref().map(|w| w.wake.p99))
            .collect()
    };
    let median = |mut v: Vec<f64>| -> Option<f64> {
        v.sort_by(f64::total_cmp);
        (!v.is_empty()).then(|| v[v.len() / 2])
    };
    let allocations: u64 = m
        .gateway_effect
        .iter()
        .filter_map(|(_, w)| w.as_ref().map(|w| w.allocations))
        .sum();
    let list = |v: &[f64]| v.iter().map(|x| us(*x)).collect::<Vec<_>>().join(", ");
    let (without, with) = (p99s(false), p99s(true));
    if let (Some(a), Some(b)) = (median(without.clone()), median(with.clone())) {
        let ratio = b / a.max(1.0);
        let _ =
            writeln!(
            r,
            "\nOne robot, one run, {GATEWAY_EFFECT_ROUNDS} alternating windows without and with \
             the gateway attached: wake latency p99 without {} us, with {} us; medians {} and \
             {} us, ratio {ratio:.3} (target within 5 %: {}); loop allocations {allocations}.",
            list(&without),
            list(&with),
            us(a),
            us(b),
            if (ratio - 1.0).abs() <= 0.05 { "met" } else { "not met" },
        );
    }
}

/// Measures and writes `performance.md` into `out`; returns the report.
pub fn run(o: &Options, out: &Path) -> std::io::Result<String> {
    let m = measure(o);
    let commit = Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map_or("unknown".into(), |o| {
            String::from_utf8_lossy(&o.stdout).trim().to_string()
        });
    let text = report(o, &m, &commit);
    std::fs::create_dir_all(out)?;
    std::fs::write(out.join("performance.md"), &text)?;
    Ok(text)
}
