//! Helpers of the integration tests: the workspace's binaries as child processes that are always
//! killed and reaped (also when the test runner dies), unique robot names, and a subscriber
//! thread that records every sample of a stream.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use frictiond_shared::contract::{LoopStats, STATE_ACTIVE};
use frictiond_shared::services::{open_publish_subscribe, Message};
use frictionmon::now_ns;
use iceoryx2::prelude::*;

/// frictionmon itself, as cargo built it for these tests.
pub fn frictionmon() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_frictionmon"))
}

/// Another binary of the workspace, next to this test's `deps/` directory (target/<profile>/).
/// It is not a dependency of frictionmon: build it first with
/// `cargo build --release -p frictiond -p hal-sim` (CI builds it with `cargo test --workspace`).
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>");
    let path = dir.join(name);
    assert!(
        path.exists(),
        "{} is missing: run `cargo build --release -p frictiond -p hal-sim` first",
        path.display()
    );
    path
}

/// A shipped configuration file.
pub fn config(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../config")
        .join(name)
        .to_str()
        .expect("utf-8 path")
        .to_string()
}

/// A robot name no other test, and no earlier run, uses.
pub fn unique_robot(tag: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    format!(
        "m{}-{tag}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// A temporary file path, removed when dropped.
pub struct TempPath(pub PathBuf);

impl TempPath {
    /// A fresh path in the temp dir ending in `suffix`.
    pub fn new(suffix: &str) -> Self {
        Self(std::env::temp_dir().join(format!("{}{suffix}", unique_robot("file"))))
    }
}

impl Drop for TempPath {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// A child process, SIGKILLed and reaped when dropped unless it already ended; its stdout and
/// stderr go to a log file (removed on drop).
pub struct Proc {
    child: Option<Child>,
    name: String,
    log: PathBuf,
}

impl Proc {
    /// Starts `program` with `args`.
    pub fn spawn(program: &Path, args: &[&str]) -> Proc {
        let name = program
            .file_name()
            .map_or("child".into(), |n| n.to_string_lossy().into_owned());
        let log = std::env::temp_dir().join(format!("{name}-{}.log", unique_robot("log")));
        let file = std::fs::File::create(&log).expect("log file");
        let mut cmd = Command::new(program);
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(file.try_clone().expect("log file"))
            .stderr(file);
        // The child dies with the thread that started it, even if the test runner is killed.
        // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
        unsafe {
            use std::os::unix::process::CommandExt;
            cmd.pre_exec(|| {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL, 0, 0, 0) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", program.display()));
        Proc {
            child: Some(child),
            name,
            log,
        }
    }

    /// Starts `program` with `args` in a session of its own whose controlling terminal is the
    /// pty slave `slave` (stdin, stdout and stderr).
    pub fn spawn_tty(program: &Path, args: &[&str], slave: &std::fs::File) -> Proc {
        use std::os::unix::process::CommandExt;
        let mut cmd = Command::new(program);
        cmd.args(args)
            .stdin(slave.try_clone().expect("pty"))
            .stdout(slave.try_clone().expect("pty"))
            .stderr(slave.try_clone().expect("pty"));
        // SAFETY: setsid, ioctl and prctl are async-signal-safe.
        unsafe {
            cmd.pre_exec(|| {
                if libc::setsid() < 0
                    || libc::ioctl(0, libc::TIOCSCTTY, 0) < 0
                    || libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL, 0, 0, 0) != 0
                {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", program.display()));
        let log = std::env::temp_dir().join(format!("tty-{}.log", unique_robot("log")));
        Proc {
            child: Some(child),
            name: "tty child".into(),
            log,
        }
    }

    /// Everything the process printed so far.
    pub fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// Sends `sig` (libc::SIGINT, ...).
    pub fn signal(&self, sig: i32) {
        if let Some(c) = &self.child {
            // SAFETY: kill with the pid of our own, not yet reaped, child.
            unsafe { libc::kill(c.id() as i32, sig) };
        }
    }

    /// Waits up to `timeout` for the exit.
    pub fn wait_timeout(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let start = Instant::now();
        let child = self.child.as_mut()?;
        loop {
            if let Ok(Some(st)) = child.try_wait() {
                return Some(st);
            }
            if start.elapsed() > timeout {
                return None;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Waits for the exit, panicking with the log after `timeout`.
    pub fn expect_exit(&mut self, timeout: Duration) -> ExitStatus {
        match self.wait_timeout(timeout) {
            Some(st) => st,
            None => panic!(
                "{} did not exit within {timeout:?}; log:\n{}",
                self.name,
                self.log()
            ),
        }
    }

    /// SIGINT, then the exit status within `timeout`.
    pub fn interrupt(&mut self, timeout: Duration) -> ExitStatus {
        self.signal(libc::SIGINT);
        self.expect_exit(timeout)
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
        let _ = std::fs::remove_file(&self.log);
    }
}

/// Polls `f` every 5 ms until it returns `Some` or `timeout` passes.
pub fn poll_until<T>(timeout: Duration, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return Some(v);
        }
        if start.elapsed() > timeout {
            return None;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// An iceoryx2 node for the test's own ports.
pub fn node() -> Node<ipc::Service> {
    set_log_level_from_env_or(LogLevel::Error);
    NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .expect("iceoryx2 node")
}

/// Records every sample of `M` of a robot from a thread of its own.
pub struct Collector<M: Message + Send> {
    stop: Arc<AtomicBool>,
    handle: Option<std::thread::JoinHandle<Vec<M>>>,
    seen: Arc<AtomicU32>,
}

impl<M: Message + Send> Collector<M> {
    /// Subscribes (before returning) with the largest buffer and starts draining.
    pub fn start(robot: &str) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let seen = Arc::new(AtomicU32::new(0));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let robot = robot.to_string();
        let (flag, count) = (stop.clone(), seen.clone());
        let handle = std::thread::spawn(move || {
            let n = node();
            let f = open_publish_subscribe::<M>(&n, &robot).expect("service");
            let buffer = f.static_config().subscriber_max_buffer_size();
            let sub = f
                .subscriber_builder()
                .buffer_size(buffer)
                .create()
                .expect("subscriber");
            let _ = ready_tx.send(());
            let mut out = Vec::new();
            let drain = |out: &mut Vec<M>| {
                while let Ok(Some(s)) = sub.receive() {
                    out.push(*s.payload());
                    count.fetch_add(1, Ordering::Relaxed);
                }
            };
            while !flag.load(Ordering::Relaxed) {
                drain(&mut out);
                std::thread::sleep(Duration::from_micros(200));
            }
            drain(&mut out);
            out
        });
        ready_rx.recv().expect("collector subscribed");
        Self {
            stop,
            handle: Some(handle),
            seen,
        }
    }

    /// Samples received so far.
    pub fn seen(&self) -> u32 {
        self.seen.load(Ordering::Relaxed)
    }

    /// Stops and returns everything received.
    pub fn finish(mut self) -> Vec<M> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default()
    }
}

impl<M: Message + Send> Drop for Collector<M> {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Publishes LoopStats for `robot` from a thread: `fresh` ones at 20 Hz (stamped now, seq + 1),
/// or one stale sample (stamped 10 s ago) that stays in the history like a dead daemon's.
pub struct FakeDaemon {
    stop: Arc<AtomicBool>,
    subscribers: Arc<AtomicUsize>,
    handle: Option<std::thread::JoinHandle<()>>,
}

impl FakeDaemon {
    pub fn start(robot: &str, fresh: bool) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let subscribers = Arc::new(AtomicUsize::new(0));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let (robot, flag, subs) = (robot.to_string(), stop.clone(), subscribers.clone());
        let handle = std::thread::spawn(move || {
            let n = node();
            let service = open_publish_subscribe::<LoopStats>(&n, &robot).expect("service");
            let publisher = service.publisher_builder().create().expect("publisher");
            let mut s = LoopStats::zeroed();
            s.n_joints = 7;
            s.period_ns = 333_333;
            s.start_ns = now_ns() - 60_000_000_000;
            s.state = STATE_ACTIVE;
            s.overruns = 4;
            s.rejected[3] = 2;
            let publish = |s: &mut LoopStats, stamp: u64| {
                s.seq += 1;
                s.stamp_ns = stamp;
                s.cycles = (stamp - s.start_ns) / s.period_ns;
                publisher.send_copy(*s).expect("send");
            };
            if !fresh {
                publish(&mut s, now_ns() - 10_000_000_000);
            }
            let _ = ready_tx.send(());
            while !flag.load(Ordering::Relaxed) {
                subs.store(
                    service.dynamic_config().number_of_subscribers(),
                    Ordering::Relaxed,
                );
                if fresh {
                    publish(&mut s, now_ns());
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        });
        ready_rx.recv().expect("fake daemon started");
        Self {
            stop,
            subscribers,
            handle: Some(handle),
        }
    }

    /// Subscribers of its LoopStats service right now.
    pub fn subscribers(&self) -> usize {
        self.subscribers.load(Ordering::Relaxed)
    }
}

impl Drop for FakeDaemon {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}
