//! CPU use of the monitor at 3 kHz telemetry (goal: under 5 % of one core).
//!
//! A publisher thread plays frictiond and hal-sim: `Telemetry`, `SensorSample`,
//! `TorqueCommand` and `SimTruth` at 3 kHz on an absolute-time grid and cumulative `LoopStats`
//! at 20 Hz, with values that change every cycle. Against it:
//!
//! 1. the live screen in this process: `app::live_loop` (receive, fold, draw 120 x 40 at 10 fps
//!    through the crossterm backend into a sink), CPU of its thread (getrusage RUSAGE_THREAD);
//! 2. the `frictionmon live` binary with stdout in a pipe (plain status lines), CPU of the child
//!    process (wait4 rusage);
//! 3. the `frictionmon record` binary writing all five streams to an MCAP file, CPU of the child.
//!
//! Each prints CPU-seconds per wall-second. `cargo bench -p frictionmon --bench live_cpu`
//! runs 10 s per case (`FRICTIONMON_BENCH_SECONDS` overrides); without `--bench` (as
//! `cargo test --benches` runs it) each case runs 0.5 s as a smoke test.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::io;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use frictiond_contract::histogram::record;
use frictiond_contract::{
    LoopStats, SensorSample, SimTruth, Telemetry, TorqueCommand, STATE_ACTIVE,
};
use frictiond_ipc::services::open_publish_subscribe;
use frictionmon::app::{live_loop, LiveTiming};
use frictionmon::model::Model;
use frictionmon::now_ns;
use frictionmon::source::Source;
use iceoryx2::prelude::*;
use ratatui::backend::CrosstermBackend;
use ratatui::layout::Rect;
use ratatui::{Terminal, TerminalOptions, Viewport};

const RATE_HZ: u64 = 3000;
const PERIOD_NS: u64 = 1_000_000_000 / RATE_HZ;

fn rusage(who: i32) -> Duration {
    // SAFETY: getrusage writes into the zeroed struct we pass.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(who, &mut u) };
    tv(u.ru_utime) + tv(u.ru_stime)
}

fn tv(t: libc::timeval) -> Duration {
    Duration::from_secs(t.tv_sec as u64) + Duration::from_micros(t.tv_usec as u64)
}

fn sleep_until_ns(t: u64) {
    let ts = libc::timespec {
        tv_sec: (t / 1_000_000_000) as libc::time_t,
        tv_nsec: (t % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: a valid timespec; EINTR only shortens the sleep.
    unsafe {
        libc::clock_nanosleep(
            libc::CLOCK_MONOTONIC,
            libc::TIMER_ABSTIME,
            &ts,
            std::ptr::null_mut(),
        )
    };
}

/// The stand-in for frictiond and hal-sim; counts the cycles it published.
struct Publisher {
    stop: Arc<AtomicBool>,
    cycles: Arc<AtomicU64>,
    handle: Option<std::thread::JoinHandle<()>>,
}

impl Publisher {
    fn start(robot: &str) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let cycles = Arc::new(AtomicU64::new(0));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let (robot, flag, count) = (robot.to_string(), stop.clone(), cycles.clone());
        let handle = std::thread::spawn(move || {
            set_log_level_from_env_or(LogLevel::Error);
            let node = NodeBuilder::new()
                .signal_handling_mode(SignalHandlingMode::Disabled)
                .create::<ipc::Service>()
                .expect("node");
            macro_rules! publisher {
                ($t:ty) => {
                    open_publish_subscribe::<$t>(&node, &robot)
                        .expect("service")
                        .publisher_builder()
                        .create()
                        .expect("publisher")
                };
            }
            let tel_pub = publisher!(Telemetry);
            let stats_pub = publisher!(LoopStats);
            let sensor_pub = publisher!(SensorSample);
            let cmd_pub = publisher!(TorqueCommand);
            let truth_pub = publisher!(SimTruth);
            let mut stats = LoopStats::zeroed();
            stats.n_joints = 7;
            stats.period_ns = PERIOD_NS;
            stats.start_ns = now_ns();
            stats.state = STATE_ACTIVE;
            stats.compensation = 2;
            stats.e_fric_threshold = [0.01; 7];
            let _ = ready_tx.send(());
            let mut next = now_ns();
            let mut c = 0u64;
            while !flag.load(Ordering::Relaxed) {
                next += PERIOD_NS;
                sleep_until_ns(next);
                let now = now_ns();
                let wake = now as i64 - next as i64;
                let x = c as f64 * 1e-3;
                let mut t = Telemetry::zeroed();
                t.n_joints = 7;
                t.seq = c + 1;
                t.cycle = c;
                t.stamp_ns = now;
                t.wake_latency_ns = wake;
                t.compute_ns = 4_000 + (c % 13) as i64 * 100;
                t.sample_age_ns = 30_000;
                t.state = STATE_ACTIVE;
                t.compensation = 2;
                t.mode = 1;
                for i in 0..7 {
                    let k = i as f64 + x;
                    t.q_d[i] = k.sin();
                    t.q_err[i] = 1e-6 * k.cos();
                    t.tau_f_hat[i] = 2.0 * k.sin();
                    t.tau_f_model[i] = 2.1 * k.sin();
                    t.e_fric[i] = 0.005 * (1.0 + k.sin());
                    t.rho[i] = 1.0;
                    t.u_m[i] = 10.0 * k.cos();
                }
                let _ = tel_pub.send_copy(t);
                let mut s = SensorSample::zeroed();
                s.n_joints = 7;
                s.seq = c + 1;
                s.stamp_ns = now;
                s.theta_m = t.q_d;
                s.tau = t.u_m;
                let _ = sensor_pub.send_copy(s);
                let mut cmd = TorqueCommand::zeroed();
                cmd.n_joints = 7;
                cmd.seq = c + 1;
                cmd.stamp_ns = now;
                cmd.u_m = t.u_m;
                cmd.mode = 1;
                let _ = cmd_pub.send_copy(cmd);
                let mut truth = SimTruth::zeroed();
                truth.n_joints = 7;
                truth.seq = c + 1;
                truth.stamp_ns = now;
                truth.q = t.q_d;
                truth.tau_f = t.tau_f_hat;
                let _ = truth_pub.send_copy(truth);
                record(&mut stats.wake_latency, wake);
                record(&mut stats.compute, t.compute_ns);
                record(&mut stats.sample_age, t.sample_age_ns);
                stats.cycles += 1;
                if stats.cycles.is_multiple_of(RATE_HZ / 20) {
                    stats.seq += 1;
                    stats.stamp_ns = now_ns();
                    let _ = stats_pub.send_copy(stats);
                }
                c += 1;
                count.store(c, Ordering::Relaxed);
            }
        });
        ready_rx.recv().expect("publisher started");
        Self {
            stop,
            cycles,
            handle: Some(handle),
        }
    }

    fn cycles(&self) -> u64 {
        self.cycles.load(Ordering::Relaxed)
    }
}

impl Drop for Publisher {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn report(case: &str, cpu: Duration, wall: Duration, published: u64) {
    let share = cpu.as_secs_f64() / wall.as_secs_f64();
    println!(
        "{case:<58} {share:.4} CPU-s/s = {:5.2} % of one core   ({:.3} s CPU in {:.2} s; publisher {:.0} Hz)",
        share * 100.0,
        cpu.as_secs_f64(),
        wall.as_secs_f64(),
        published as f64 / wall.as_secs_f64(),
    );
}

fn unique(tag: &str) -> String {
    format!("bench{}-{tag}", std::process::id())
}

/// Case 1: the live screen's loop on this thread.
fn live_tui(seconds: f64) {
    let robot = unique("tui");
    let publisher = Publisher::start(&robot);
    let source = Source::open(&robot, &[frictiond_contract::topic::Topic::Telemetry])
        .expect("monitor ports");
    let mut model = Model::new(&robot);
    let backend = CrosstermBackend::new(io::sink());
    let mut terminal = Terminal::with_options(
        backend,
        TerminalOptions {
            viewport: Viewport::Fixed(Rect::new(0, 0, 120, 40)),
        },
    )
    .expect("terminal");
    let stop = AtomicBool::new(false);
    // Warm up: connect, first frames.
    let idle = |d: Duration| {
        std::thread::sleep(d);
        Ok(None)
    };
    live_loop(
        &mut terminal,
        &source,
        &mut model,
        &stop,
        LiveTiming::default(),
        Some(Duration::from_millis(500)),
        idle,
    )
    .expect("live loop");
    let (cpu0, c0, t0) = (
        rusage(libc::RUSAGE_THREAD),
        publisher.cycles(),
        Instant::now(),
    );
    live_loop(
        &mut terminal,
        &source,
        &mut model,
        &stop,
        LiveTiming::default(),
        Some(Duration::from_secs_f64(seconds)),
        idle,
    )
    .expect("live loop");
    let (cpu, wall) = (rusage(libc::RUSAGE_THREAD) - cpu0, t0.elapsed());
    report(
        "live, TUI 120x40 at 10 fps (in process, its thread)",
        cpu,
        wall,
        publisher.cycles() - c0,
    );
    assert!(
        model.telemetry_received() > 0,
        "the monitor received telemetry"
    );
}

/// CPU of a child process from wait4 (which also reaps it).
#[allow(clippy::zombie_processes)]
fn child_cpu(mut cmd: Command, stop_after: Option<Duration>) -> (Duration, Duration) {
    let t0 = Instant::now();
    let child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("frictionmon");
    let pid = child.id() as i32;
    // Read the pipe so the child never blocks on it.
    let mut out = child.stdout.expect("stdout");
    let reader = std::thread::spawn(move || {
        let _ = io::copy(&mut out, &mut io::sink());
    });
    if let Some(d) = stop_after {
        std::thread::sleep(d);
        // SAFETY: our own child, not yet reaped.
        unsafe { libc::kill(pid, libc::SIGINT) };
    }
    let mut status = 0;
    // SAFETY: rusage is written by wait4 for our own child.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::wait4(pid, &mut status, 0, &mut u) };
    let _ = reader.join();
    (tv(u.ru_utime) + tv(u.ru_stime), t0.elapsed())
}

/// Case 2: `frictionmon live` in a pipe.
fn live_plain(seconds: f64) {
    let robot = unique("plain");
    let publisher = Publisher::start(&robot);
    let c0 = publisher.cycles();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_frictionmon"));
    cmd.args(["live", "--robot", &robot]);
    let (cpu, wall) = child_cpu(cmd, Some(Duration::from_secs_f64(seconds)));
    report(
        "frictionmon live, stdout a pipe (child process)",
        cpu,
        wall,
        publisher.cycles() - c0,
    );
}

/// Case 3: `frictionmon record` of all five streams.
fn record_mcap(seconds: f64) {
    let robot = unique("rec");
    let publisher = Publisher::start(&robot);
    let file = std::env::temp_dir().join(format!("{robot}.mcap"));
    let c0 = publisher.cycles();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_frictionmon"));
    let secs = format!("{seconds}");
    cmd.args([
        "record",
        file.to_str().expect("utf-8"),
        "--robot",
        &robot,
        "--duration",
        &secs,
    ]);
    let (cpu, wall) = child_cpu(cmd, None);
    let size = std::fs::metadata(&file).map_or(0, |m| m.len());
    let _ = std::fs::remove_file(&file);
    report(
        "frictionmon record, 4 x 3 kHz + 20 Hz stats (child process)",
        cpu,
        wall,
        publisher.cycles() - c0,
    );
    println!(
        "{:<58} {:.1} MB written, {:.0} kB/s",
        "",
        size as f64 / 1e6,
        size as f64 / 1e3 / wall.as_secs_f64()
    );
}

fn main() {
    let bench = std::env::args().any(|a| a == "--bench");
    let seconds = if bench {
        std::env::var("FRICTIONMON_BENCH_SECONDS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(10.0)
    } else {
        0.5
    };
    println!(
        "frictionmon CPU use against a 3 kHz publisher, {seconds} s per case ({} CPUs online)",
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    live_tui(seconds);
    live_plain(seconds);
    record_mcap(seconds);
}
