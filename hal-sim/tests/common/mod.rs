//! What only hal-sim's tests need beside the shared harness (`frictiond-tests`): hal-sim on the
//! shipped configuration, its summary counters, and a test controller with its own iceoryx2
//! node that answers samples over shared memory.

#![allow(dead_code)] // each test binary uses a different part

use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use frictiond_contract::{SensorSample, SimTruth, TorqueCommand, MODE_ACTIVE};
use frictiond_ipc::controller::ControllerPorts;
use frictiond_ipc::services::open_publish_subscribe;
pub use frictiond_tests::unique_robot;
use frictiond_tests::{bin, node, Proc};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

pub const CONFIG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/dlr-medical.toml");
pub const RATE_HZ: f64 = 3000.0;

/// A running hal-sim on the shipped 3 kHz configuration; killed and reaped when dropped, even
/// when the test fails.
pub struct HalSim(Proc);

impl HalSim {
    /// Starts hal-sim with `--config` (the shipped 3 kHz file), `--robot robot` and `args`.
    pub fn spawn(robot: &str, args: &[&str]) -> Self {
        let mut all = vec!["--config", CONFIG, "--robot", robot];
        all.extend_from_slice(args);
        Self(Proc::spawn("hal-sim", &all))
    }

    /// Its process id.
    pub fn pid(&self) -> u32 {
        self.0.pid()
    }

    /// Waits up to `timeout` for it to exit by itself; returns its status and output.
    pub fn wait(mut self, timeout: Duration) -> (ExitStatus, String) {
        let status = self.0.expect_exit(timeout);
        (status, self.0.log())
    }
}

/// Runs hal-sim with `args` to completion (no controller needed), returning exit code and stderr.
pub fn run_to_exit(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(bin("hal-sim"))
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

/// A controller process stand-in: its own iceoryx2 node and the controller's ports (every
/// sample queued), plus a SimTruth reader.
pub struct Controller {
    ports: ControllerPorts,
    truth: Subscriber<ipc::Service, SimTruth, ()>,
    _node: Node<ipc::Service>,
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
        let node = node();
        let ports = ControllerPorts::builder()
            .sensor_buffer(1024)
            .open(&node, robot)
            .unwrap();
        let truth = open_publish_subscribe::<SimTruth>(&node, robot).unwrap();
        Self {
            ports,
            truth: truth
                .subscriber_builder()
                .buffer_size(1024)
                .create()
                .unwrap(),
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
            while let Some((s, _)) = self.ports.next_sample() {
                rec.samples.push(s);
            }
            let newest = rec.samples.last().map_or(0, |s| s.seq);
            for i in first..rec.samples.len() {
                let s = rec.samples[i];
                if let Some(cmd) = policy(&s, &rec) {
                    assert!(self.ports.publish_command(&cmd), "command sent");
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
            self.ports.wait_sensor_event(Duration::from_millis(20));
        }
    }
}
