//! Helpers for the integration tests in `tests/tests/`: the real binaries of the workspace,
//! started as child processes that are always killed and reaped, under robot names unique to a
//! test, so tests run in parallel and leave nothing behind.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use frictiond_contract::topic::Message;
use frictiond_contract::{SensorSample, Telemetry, TorqueCommand, MAX_JOINTS, TELEMETRY_NO_STEP};
use frictiond_ipc::bridge::{BridgePorts, LOCKSTEP_COMMAND_BUFFER};
use frictiond_ipc::services::open_publish_subscribe;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

pub mod contact;
pub mod example_bridge;
pub mod experiment;
pub mod machine;
pub mod perf;
pub mod perf_fleet;
pub mod report;
pub mod venv;

/// A binary of the workspace (built by `cargo test --workspace`, next to the test's own deps, or
/// next to a binary of this crate).
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let parent = exe.parent().expect("target/<profile>");
    let dir = if parent.ends_with("deps") || parent.ends_with("examples") {
        parent.parent().expect("target/<profile>")
    } else {
        parent
    };
    let path = dir.join(name);
    assert!(
        path.exists(),
        "{} is missing: run the tests with `cargo test --workspace` so the binaries are built",
        path.display()
    );
    path
}

/// A shipped configuration file.
pub fn config(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../config")
        .join(name)
}

/// A robot name no other test (or earlier run) uses.
pub fn unique_robot(tag: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    format!(
        "t{}-{}-{}",
        std::process::id(),
        tag,
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// A child process killed (SIGKILL) and reaped when dropped, unless it already ended.
pub struct Proc {
    child: Option<Child>,
    name: String,
    log: PathBuf,
}

impl Proc {
    /// Starts `program args` under SCHED_FIFO `priority` (via chrt), as a real bridge would run,
    /// so a loaded test machine does not starve it.
    pub fn spawn_fifo(program: &str, priority: u8, args: &[&str]) -> Proc {
        let path = bin(program);
        let prio = priority.to_string();
        let mut all = vec!["-f", prio.as_str(), path.to_str().expect("utf-8 path")];
        all.extend_from_slice(args);
        Self::start(program, Command::new("chrt"), &all)
    }

    /// [`Proc::spawn_fifo`] when the rights allow it (root), else [`Proc::spawn`]: a real-time
    /// run that still runs, degraded, without them.
    pub fn spawn_real_time(program: &str, priority: u8, args: &[&str]) -> Proc {
        if rustix::process::geteuid().is_root() {
            Self::spawn_fifo(program, priority, args)
        } else {
            Self::spawn(program, args)
        }
    }

    /// Starts `program args`, stdout and stderr to a log file read by [`Proc::log`].
    pub fn spawn(program: &str, args: &[&str]) -> Proc {
        Self::start(program, Command::new(bin(program)), args)
    }

    /// Starts `program args` in a session of its own whose controlling terminal is the pty
    /// slave `slave` (stdin, stdout and stderr; [`Proc::log`] stays empty).
    pub fn spawn_tty(program: &str, args: &[&str], slave: &std::fs::File) -> Proc {
        use std::os::unix::process::CommandExt;
        let mut cmd = Command::new(bin(program));
        cmd.args(args)
            .stdin(slave.try_clone().expect("pty"))
            .stdout(slave.try_clone().expect("pty"))
            .stderr(slave.try_clone().expect("pty"));
        // SAFETY: setsid, the ioctl and prctl are async-signal-safe.
        unsafe {
            cmd.pre_exec(|| {
                rustix::process::setsid()?;
                rustix::process::ioctl_tiocsctty(rustix::stdio::stdin())?;
                rustix::process::set_parent_process_death_signal(Some(
                    rustix::process::Signal::KILL,
                ))?;
                Ok(())
            });
        }
        let log = std::env::temp_dir().join(format!("{program}-{}.log", unique_robot("tty")));
        Self::launch(program, cmd, log)
    }

    /// Starts `cmd args` (any program, e.g. an interpreter), named `program` in messages.
    pub fn start(program: &str, mut cmd: Command, args: &[&str]) -> Proc {
        let log = std::env::temp_dir().join(format!("{}-{}.log", program, unique_robot("log")));
        let file = std::fs::File::create(&log).unwrap();
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(file.try_clone().unwrap())
            .stderr(file);
        // Even if the test runner itself is killed, its children go with it.
        // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
        unsafe {
            use std::os::unix::process::CommandExt;
            cmd.pre_exec(|| {
                rustix::process::set_parent_process_death_signal(Some(
                    rustix::process::Signal::KILL,
                ))
                .map_err(std::io::Error::from)
            });
        }
        Self::launch(program, cmd, log)
    }

    fn launch(program: &str, mut cmd: Command, log: PathBuf) -> Proc {
        let child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {program}: {e}"));
        Proc {
            child: Some(child),
            name: program.into(),
            log,
        }
    }

    /// Process id.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, Child::id)
    }

    /// Everything the process printed so far.
    pub fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// Waits up to `timeout` until the process printed `needle`; false if it did not.
    pub fn wait_for_log(&self, needle: &str, timeout: Duration) -> bool {
        poll_until(timeout, || {
            std::thread::sleep(Duration::from_millis(10));
            self.log().contains(needle).then_some(())
        })
        .is_some()
    }

    /// Sends a signal by name ("INT", "TERM", "HUP", "QUIT", "KILL", "STOP", "CONT").
    pub fn signal(&self, sig: &str) {
        use rustix::process::Signal;
        let sig = match sig {
            "INT" => Signal::INT,
            "TERM" => Signal::TERM,
            "HUP" => Signal::HUP,
            "QUIT" => Signal::QUIT,
            "KILL" => Signal::KILL,
            "STOP" => Signal::STOP,
            "CONT" => Signal::CONT,
            other => panic!("no signal {other} in the test harness"),
        };
        // Only a child not yet reaped: its pid cannot have been reused.
        if let Some(pid) = self
            .child
            .as_ref()
            .and_then(|c| rustix::process::Pid::from_raw(c.id() as i32))
        {
            let _ = rustix::process::kill_process(pid, sig);
        }
    }

    /// SIGINT, then the exit status within `timeout` (panics with the log otherwise).
    pub fn interrupt(&mut self, timeout: Duration) -> ExitStatus {
        self.signal("INT");
        self.expect_exit(timeout)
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
            std::thread::sleep(timeout.min(Duration::from_millis(2)));
        }
    }

    /// Waits for the exit (at most `timeout`), panicking with the log otherwise.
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

/// A node for the test's own ports (no signal handling: the test harness owns signals), made
/// like the binaries make theirs: leftovers of killed processes removed, janitor running.
pub fn node() -> Node<ipc::Service> {
    set_log_level_from_env_or(LogLevel::Error);
    frictiond_ipc::services::create_node("frictiond-test").expect("iceoryx2 node")
}

/// A subscriber of `M` for robot `robot` with the largest buffer the contract allows.
pub fn subscribe<M: Message>(
    node: &Node<ipc::Service>,
    robot: &str,
) -> Subscriber<ipc::Service, M, ()> {
    let f = open_publish_subscribe::<M>(node, robot).expect("service");
    let buffer = f.static_config().subscriber_max_buffer_size();
    f.subscriber_builder()
        .buffer_size(buffer)
        .create()
        .expect("subscriber")
}

/// Every sample waiting in `sub`.
pub fn drain<M: Message>(sub: &Subscriber<ipc::Service, M, ()>, out: &mut Vec<M>) {
    while let Ok(Some(s)) = sub.receive() {
        out.push(*s.payload());
    }
}

/// Polls `f` every millisecond until it returns `Some` or `timeout` passes.
pub fn poll_until<T>(timeout: Duration, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return Some(v);
        }
        if start.elapsed() > timeout {
            return None;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// SCHED_FIFO priority of the [`Recorder`] threads: the lowest.
pub const RECORDER_PRIORITY: u8 = 1;

/// Makes the calling thread SCHED_FIFO `priority`; best effort (without the rights it stays as
/// it was).
pub fn fifo_current_thread(priority: u8) {
    use thread_priority::{
        set_thread_priority_and_policy, thread_native_id, RealtimeThreadSchedulePolicy,
        ThreadPriority, ThreadSchedulePolicy,
    };
    if let Ok(p) = ThreadPriority::try_from(priority) {
        let fifo = ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo);
        let _ = set_thread_priority_and_policy(thread_native_id(), p, fifo);
    }
}

/// Records every sample of `M` of a robot from a thread of its own, so that a fast lockstep run
/// never overflows the subscriber buffer while the test waits on processes.
pub struct Recorder<M: Message + Send> {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    seen: std::sync::Arc<std::sync::atomic::AtomicUsize>,
    handle: Option<std::thread::JoinHandle<Vec<M>>>,
}

impl<M: Message + Send> Recorder<M> {
    /// Subscribes (before returning) and starts draining.
    pub fn start(robot: &str) -> Self {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let robot = robot.to_string();
        let flag = stop.clone();
        let seen = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let count = seen.clone();
        let handle = std::thread::spawn(move || {
            // Above every SCHED_OTHER process (where the rights allow it), below every real-time
            // loop under test: a lockstep pair runs at tens of kHz and would otherwise overflow
            // the subscriber's 1024 samples while a build or a parallel test holds the CPU.
            fifo_current_thread(RECORDER_PRIORITY);
            let n = node();
            let sub = subscribe::<M>(&n, &robot);
            let _ = ready_tx.send(());
            let mut out = Vec::new();
            while !flag.load(Ordering::Relaxed) {
                let before = out.len();
                drain(&sub, &mut out);
                count.store(out.len(), Ordering::Relaxed);
                // 1 ms: 30 samples of a 30 kHz lockstep run, of the buffer's 1024.
                if out.len() == before {
                    std::thread::sleep(Duration::from_millis(1));
                }
            }
            drain(&sub, &mut out);
            out
        });
        ready_rx.recv().expect("recorder thread subscribed");
        Self {
            stop,
            seen,
            handle: Some(handle),
        }
    }

    /// How many samples were recorded so far.
    pub fn seen(&self) -> usize {
        self.seen.load(Ordering::Relaxed)
    }

    /// Stops and returns everything recorded.
    pub fn finish(mut self) -> Vec<M> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default()
    }
}

impl<M: Message + Send> Drop for Recorder<M> {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Removes the instance lock file a frictiond of `robot` left (the kernel released the lock
/// itself), so tests under unique robot names leave nothing in the runtime directory. Call it
/// once no daemon of `robot` runs any more.
pub fn forget_killed_daemon(robot: &str) {
    let dir = frictiond_ipc::rundir::run_dir();
    let _ = std::fs::remove_file(dir.join(format!("{robot}.lock")));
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

/// A configuration file made from a shipped one after `edit`, removed when dropped.
pub struct TempConfig {
    path: PathBuf,
}

impl TempConfig {
    /// `base` (a shipped configuration's file name) with `edit` applied.
    pub fn new(base: &str, edit: impl FnOnce(&mut frictiond_model::config::Config)) -> Self {
        let mut c = frictiond_model::config::read(&config(base)).expect("shipped configuration");
        edit(&mut c);
        let path = std::env::temp_dir().join(format!("{}.toml", unique_robot("config")));
        std::fs::write(&path, toml::to_string(&c).expect("serialisable")).unwrap();
        Self { path }
    }

    /// The file, for `--config`.
    pub fn path(&self) -> &str {
        self.path.to_str().expect("utf-8 temp path")
    }
}

impl Drop for TempConfig {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// A bridge inside the test process, foreign to frictiond like a vendor's: the robot's bridge
/// ports, with a command buffer of 16, so none is lost.
pub struct Bridge {
    ports: BridgePorts,
    _node: Node<ipc::Service>,
}

impl Bridge {
    /// Opens the bridge side of robot `robot`.
    pub fn open(robot: &str) -> Self {
        let node = node();
        Self {
            ports: BridgePorts::open(&node, robot, LOCKSTEP_COMMAND_BUFFER).expect("bridge ports"),
            _node: node,
        }
    }

    /// Publishes `s` and raises the sensor event.
    pub fn send(&self, s: &SensorSample) {
        self.ports.publish(s).expect("publish");
    }

    /// The next command within `timeout`.
    pub fn next_command(&self, timeout: Duration) -> Option<TorqueCommand> {
        self.first_command(timeout, |_| true)
    }

    /// The first command with seq `seq` within `timeout` (others are skipped).
    pub fn await_command(&self, seq: u64, timeout: Duration) -> Option<TorqueCommand> {
        self.first_command(timeout, |c| c.seq == seq)
    }

    fn first_command(
        &self,
        timeout: Duration,
        wanted: impl Fn(&TorqueCommand) -> bool,
    ) -> Option<TorqueCommand> {
        let deadline = Instant::now() + timeout;
        loop {
            while let Ok(Some(c)) = self.ports.next_command() {
                if wanted(&c) {
                    return Some(c);
                }
            }
            let left = deadline.checked_duration_since(Instant::now())?;
            let _ = self.ports.wait_command(left.min(Duration::from_millis(10)));
        }
    }
}

/// A wake of frictiond's loop (SCHED_FIFO 80, pinned) this late [ns], or a gap this long between
/// the bridge's samples (SCHED_FIFO, a fixed grid), means the machine did not run them: the
/// hypervisor took the vCPU, or RT throttling. 15 periods at 3 kHz: far beyond what either
/// causes itself (tens of microseconds), and long enough to go stale and FAULT.
pub const MACHINE_STALL_NS: i64 = 5_000_000;

/// From frictiond's telemetry of a real-time run: its latest wake [ns], and the longest time
/// between the acquisitions of two samples it stepped on one after the other [ns] (acquired =
/// published minus the sample's age). Either above [`MACHINE_STALL_NS`] is a machine stall.
pub fn machine_stall_ns(telemetry: &[Telemetry]) -> (i64, i64) {
    let wake = telemetry
        .iter()
        .map(|t| t.wake_latency_ns)
        .max()
        .unwrap_or(0);
    let acquired: Vec<i64> = telemetry
        .iter()
        .filter(|t| t.flags & TELEMETRY_NO_STEP == 0)
        .map(|t| t.stamp_ns as i64 - t.sample_age_ns)
        .collect();
    let gap = acquired.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
    (wake, gap)
}

/// The samples (seq) of a real-time run at which the machine stalled, with how long [ns]: a wake
/// or a gap between the acquisitions of two stepped samples above [`MACHINE_STALL_NS`].
pub fn machine_stalls(telemetry: &[Telemetry]) -> Vec<(u64, i64)> {
    let mut stalls = Vec::new();
    let mut previous: Option<i64> = None;
    for t in telemetry {
        let mut worst = t.wake_latency_ns;
        if t.flags & TELEMETRY_NO_STEP == 0 {
            let acquired = t.stamp_ns as i64 - t.sample_age_ns;
            if let Some(p) = previous {
                worst = worst.max(acquired - p);
            }
            previous = Some(acquired);
        }
        if worst > MACHINE_STALL_NS {
            stalls.push((t.seq, worst));
        }
    }
    stalls
}

/// A valid sample of a robot at rest (7 joints), with `seq` and `stamp_ns`.
pub fn rest_sample(seq: u64, stamp_ns: u64) -> SensorSample {
    let mut s = SensorSample::zeroed();
    s.n_joints = MAX_JOINTS as u32;
    s.seq = seq;
    s.stamp_ns = stamp_ns;
    s
}

/// The iceoryx2 files in /dev/shm (to compare before and after a test).
pub fn shm_files() -> std::collections::BTreeSet<String> {
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with("iox2_"))
                .collect()
        })
        .unwrap_or_default()
}

/// Every file iceoryx2 keeps: /dev/shm/iox2_*, and the node and service entries under its
/// root path (what a dead node that was never cleaned up leaves behind); not the node counter
/// (`*.global_mgmt`), which iceoryx2 keeps on purpose.
pub fn iceoryx2_files() -> std::collections::BTreeSet<String> {
    let global = &iceoryx2::config::Config::global_config().global;
    let mut all: std::collections::BTreeSet<String> = shm_files()
        .into_iter()
        .filter(|f| !f.ends_with(".global_mgmt"))
        .map(|f| format!("/dev/shm/{f}"))
        .collect();
    for dir in [global.node_dir(), global.service_dir()] {
        let dir = dir.to_string();
        for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            all.insert(e.path().display().to_string());
        }
    }
    all
}

/// What `cargo tree --offline ARGS` prints for the workspace (the cargo that runs the tests);
/// panics with cargo's words when it fails.
pub fn cargo_tree(args: &[&str]) -> String {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["tree", "--offline"])
        .args(args)
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "cargo tree: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}
