//! Test harness: the real `hal-sim` binary in a guard that kills and reaps it, and a test
//! controller with its own iceoryx2 node that answers samples over shared memory.

#![allow(dead_code)] // each test binary uses a different part

use std::io::Read;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use frictiond_shared::contract::{SensorSample, SimTruth, TorqueCommand, MODE_ACTIVE};
use frictiond_shared::services::{open_event, open_publish_subscribe, Topic, EVENT_NEW_SAMPLE};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

pub const CONFIG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/dlr-medical.toml");
pub const RATE_HZ: f64 = 3000.0;

/// A robot name no other test (or test process) uses, so tests run in parallel.
pub fn unique_robot(tag: &str) -> String {
    static N: AtomicUsize = AtomicUsize::new(0);
    format!(
        "t{}-{}-{tag}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// A running hal-sim; killed and reaped when dropped, even when the test fails.
pub struct HalSim {
    child: Option<Child>,
    stderr: Arc<Mutex<String>>,
    reader: Option<JoinHandle<()>>,
}

impl HalSim {
    /// Starts hal-sim with `--config` (the shipped 3 kHz file), `--robot robot` and `args`.
    pub fn spawn(robot: &str, args: &[&str]) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_hal-sim"))
            .args(["--config", CONFIG, "--robot", robot])
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("hal-sim starts");
        let mut pipe = child.stderr.take().expect("stderr piped");
        let stderr = Arc::new(Mutex::new(String::new()));
        let sink = Arc::clone(&stderr);
        let reader = std::thread::spawn(move || {
            let mut text = String::new();
            let _ = pipe.read_to_string(&mut text);
            sink.lock().unwrap().push_str(&text);
        });
        Self {
            child: Some(child),
            stderr,
            reader: Some(reader),
        }
    }

    /// Its process id.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, Child::id)
    }

    /// Waits up to `timeout` for it to exit by itself; returns its status and stderr.
    pub fn wait(mut self, timeout: Duration) -> (ExitStatus, String) {
        let mut child = self.child.take().expect("running");
        let end = Instant::now() + timeout;
        let status = loop {
            if let Some(s) = child.try_wait().expect("try_wait") {
                break s;
            }
            if Instant::now() > end {
                let _ = child.kill();
                let _ = child.wait();
                panic!("hal-sim did not exit within {timeout:?}");
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        if let Some(r) = self.reader.take() {
            let _ = r.join();
        }
        let text = self.stderr.lock().unwrap().clone();
        (status, text)
    }
}

impl Drop for HalSim {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Runs hal-sim with `args` to completion (no controller needed), returning exit code and stderr.
pub fn run_to_exit(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hal-sim"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("hal-sim runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The number after `name ` in hal-sim's summary line.
pub fn counter(stderr: &str, name: &str) -> u64 {
    let line = stderr
        .lines()
        .find(|l| l.contains("summary:"))
        .unwrap_or_else(|| panic!("no summary in {stderr}"));
    let at = line
        .find(&format!("{name} "))
        .unwrap_or_else(|| panic!("no {name} in {line}"));
    line[at + name.len() + 1..]
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no number after {name} in {line}"))
}

/// What the controller saw.
#[derive(Default)]
pub struct Record {
    /// Every sample, in arrival order.
    pub samples: Vec<SensorSample>,
    /// Per sample: the newest SimTruth seq received by the end of the wake-up that received the
    /// sample. hal-sim publishes a cycle's samples before its SimTruth, so this is causal: a
    /// sample that arrives long after the simulation passed its cycle shows a large lead.
    pub truth_lead: Vec<u64>,
    /// Every SimTruth, in arrival order.
    pub truths: Vec<SimTruth>,
    /// Commands sent.
    pub commands: Vec<TorqueCommand>,
    /// Per command: the newest sample seq received when it was sent (the controller drains all
    /// waiting samples, then answers them in order), a lower bound of hal-sim's cycle then.
    pub newest_at_send: Vec<u64>,
}

/// A controller process stand-in: its own iceoryx2 node, the contract's ports.
pub struct Controller {
    _node: Node<ipc::Service>,
    sensor: Subscriber<ipc::Service, SensorSample, ()>,
    sensor_event: Listener<ipc::Service>,
    truth: Subscriber<ipc::Service, SimTruth, ()>,
    command: Publisher<ipc::Service, TorqueCommand, ()>,
    command_event: Notifier<ipc::Service>,
}

/// An ACTIVE command for `sample` with torques `u_m`.
pub fn active(sample: &SensorSample, u_m: [f64; 7]) -> TorqueCommand {
    TorqueCommand {
        n_joints: 7,
        seq: sample.seq,
        stamp_ns: sample.stamp_ns,
        u_m,
        mode: MODE_ACTIVE,
        ..TorqueCommand::zeroed()
    }
}

impl Controller {
    pub fn connect(robot: &str) -> Self {
        set_log_level_from_env_or(LogLevel::Error);
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .expect("node");
        let sensor = open_publish_subscribe::<SensorSample>(&node, robot).unwrap();
        let truth = open_publish_subscribe::<SimTruth>(&node, robot).unwrap();
        let command = open_publish_subscribe::<TorqueCommand>(&node, robot).unwrap();
        let sensor_event = open_event(&node, robot, Topic::Sensor).unwrap();
        let command_event = open_event(&node, robot, Topic::Command).unwrap();
        Self {
            sensor: sensor
                .subscriber_builder()
                .buffer_size(1024)
                .create()
                .unwrap(),
            sensor_event: sensor_event.listener_builder().create().unwrap(),
            truth: truth
                .subscriber_builder()
                .buffer_size(1024)
                .create()
                .unwrap(),
            command: command.publisher_builder().create().unwrap(),
            command_event: command_event.notifier_builder().create().unwrap(),
            _node: node,
        }
    }

    /// Answers every sample with `policy` (None: stay silent) until `done` says so or `timeout`
    /// passes; waits on the sensor event when no sample is waiting.
    pub fn run(
        &self,
        mut policy: impl FnMut(&SensorSample, &Record) -> Option<TorqueCommand>,
        done: impl Fn(&Record) -> bool,
        timeout: Duration,
    ) -> Record {
        let mut rec = Record::default();
        let end = Instant::now() + timeout;
        loop {
            let first = rec.samples.len();
            while let Some(s) = self.sensor.receive().unwrap() {
                rec.samples.push(*s.payload());
            }
            let newest = rec.samples.last().map_or(0, |s| s.seq);
            for i in first..rec.samples.len() {
                let s = rec.samples[i];
                if let Some(cmd) = policy(&s, &rec) {
                    self.command.send_copy(cmd).unwrap();
                    self.command_event
                        .notify_with_custom_event_id(EVENT_NEW_SAMPLE)
                        .unwrap();
                    rec.commands.push(cmd);
                    rec.newest_at_send.push(newest);
                }
            }
            while let Some(t) = self.truth.receive().unwrap() {
                rec.truths.push(*t.payload());
            }
            let newest_truth = rec.truths.last().map_or(0, |t| t.seq);
            for i in first..rec.samples.len() {
                let lead = newest_truth.saturating_sub(rec.samples[i].seq);
                rec.truth_lead.push(lead);
            }
            if done(&rec) || Instant::now() > end {
                return rec;
            }
            let _ = self
                .sensor_event
                .timed_wait(|_| {}, Duration::from_millis(20));
        }
    }
}

/// The bytes of a sample, field by field (the layout has no padding).
pub fn sample_bytes(s: &SensorSample) -> Vec<u8> {
    let mut b = Vec::with_capacity(144);
    b.extend(s.abi_version.to_le_bytes());
    b.extend(s.n_joints.to_le_bytes());
    b.extend(s.seq.to_le_bytes());
    b.extend(s.stamp_ns.to_le_bytes());
    for x in s.theta_m.iter().chain(s.tau.iter()) {
        b.extend(x.to_le_bytes());
    }
    b.extend(s.status.to_le_bytes());
    b.extend(s.reserved.to_le_bytes());
    b
}
