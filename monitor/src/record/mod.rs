//! `frictionmon record`: every payload as JSON in an MCAP file, one channel per stream, each
//! with a JSON Schema that describes every field with its unit, so Foxglove lists and plots the
//! fields (`frictiond/<robot>/telemetry.e_fric[2]`).
//!
//! Channels: topic = the iceoryx2 service name (`frictiond/<robot>/sensor`, `.../command`,
//! `.../telemetry`, `.../stats`, `.../sim-truth`), message encoding `json`, schema encoding
//! `jsonschema`, schema name = the contract type name (`frictiond::Telemetry`, ...).
//!
//! Encoding: the contract's fields in layout order with their contract names; `f64[7]` arrays
//! are JSON arrays of 7 numbers, a non-finite value (a NaN from a faulty bridge) is `null`.
//! `LoopStats` adds, for plotting: the names of its codes, `rejected_by_reason`, per histogram
//! the mean and p50 / p99 / p99.9 since start, and `interval`: counters and percentiles since
//! the previous `LoopStats` in the file (null for the first of a daemon run).
//!
//! Times: `publish_time` is the payload's `stamp_ns`. `log_time` is `stamp_ns` when that is on
//! this host's CLOCK_MONOTONIC (within [`CLOCK_MATCH_NS`] of the receive time), else the
//! receive time: in lockstep simulation hal-sim stamps simulated time, which would otherwise put
//! its channels decades away from the daemon's on the timeline. The MCAP `sequence` counts the
//! messages of each channel from 0.
//!
//! ```
//! use frictiond_shared::contract::TorqueCommand;
//! use frictionmon::record::encode_command;
//! let mut c = TorqueCommand::zeroed();
//! c.u_m[1] = f64::NAN;
//! let mut out = String::new();
//! encode_command(&mut out, &c);
//! let v: serde_json::Value = serde_json::from_str(&out).unwrap();
//! assert!(v["u_m"][1].is_null());
//! assert_eq!(v["u_m"].as_array().unwrap().len(), 7);
//! ```

use frictiond_shared::contract::{LoopStats, SensorSample, SimTruth, Telemetry, TorqueCommand};
use frictiond_shared::services::Topic;

mod encode;
mod schema;
mod writer;

pub use encode::{
    encode_command, encode_sensor, encode_stats, encode_telemetry, encode_truth, Encoder,
};
pub use schema::{fields, schema, Field, Kind};
use schema::{COMMAND_FIELDS, SENSOR_FIELDS, STATS_FIELDS, TELEMETRY_FIELDS, TRUTH_FIELDS};
pub use writer::{counts_line, Counts, McapRecorder, RecordError};

/// A stamp within this of the receive time [ns] is taken as this host's CLOCK_MONOTONIC.
pub const CLOCK_MATCH_NS: u64 = 10_000_000_000;

/// The recorded streams, in channel order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// `SensorSample`.
    Sensor = 0,
    /// `TorqueCommand`.
    Command = 1,
    /// `Telemetry`.
    Telemetry = 2,
    /// `LoopStats`.
    Stats = 3,
    /// `SimTruth`.
    SimTruth = 4,
}

impl Stream {
    /// All streams, in channel order.
    pub const ALL: [Stream; 5] = [
        Stream::Sensor,
        Stream::Command,
        Stream::Telemetry,
        Stream::Stats,
        Stream::SimTruth,
    ];

    /// The contract topic.
    pub const fn topic(self) -> Topic {
        match self {
            Stream::Sensor => Topic::Sensor,
            Stream::Command => Topic::Command,
            Stream::Telemetry => Topic::Telemetry,
            Stream::Stats => Topic::Stats,
            Stream::SimTruth => Topic::SimTruth,
        }
    }

    /// Short name (the service name's last element).
    pub const fn name(self) -> &'static str {
        self.topic().suffix()
    }

    /// The contract type name, also the MCAP schema name.
    pub const fn type_name(self) -> &'static str {
        match self {
            Stream::Sensor => "frictiond::SensorSample",
            Stream::Command => "frictiond::TorqueCommand",
            Stream::Telemetry => "frictiond::Telemetry",
            Stream::Stats => "frictiond::LoopStats",
            Stream::SimTruth => "frictiond::SimTruth",
        }
    }

    fn description(self) -> &'static str {
        match self {
            Stream::Sensor => "One hardware cycle of measurements, written by the bridge (hal-sim).",
            Stream::Command => "Motor torques computed from one SensorSample, written by frictiond.",
            Stream::Telemetry => "Per-cycle telemetry of frictiond.",
            Stream::Stats => "Loop statistics of frictiond (cumulative since the loop started), at 10 Hz or more.",
            Stream::SimTruth => "Ground truth of the simulation, written by hal-sim only.",
        }
    }

    fn fields(self) -> &'static [Field] {
        match self {
            Stream::Sensor => SENSOR_FIELDS,
            Stream::Command => COMMAND_FIELDS,
            Stream::Telemetry => TELEMETRY_FIELDS,
            Stream::Stats => STATS_FIELDS,
            Stream::SimTruth => TRUTH_FIELDS,
        }
    }
}

/// A received payload.
#[derive(Debug, Clone, PartialEq)]
pub enum Payload {
    /// From `sensor`.
    Sensor(SensorSample),
    /// From `command`.
    Command(TorqueCommand),
    /// From `telemetry`.
    Telemetry(Telemetry),
    /// From `stats` (boxed: 8 KiB).
    Stats(Box<LoopStats>),
    /// From `sim-truth`.
    SimTruth(SimTruth),
}

impl Payload {
    /// Its stream.
    pub fn stream(&self) -> Stream {
        match self {
            Payload::Sensor(_) => Stream::Sensor,
            Payload::Command(_) => Stream::Command,
            Payload::Telemetry(_) => Stream::Telemetry,
            Payload::Stats(_) => Stream::Stats,
            Payload::SimTruth(_) => Stream::SimTruth,
        }
    }

    /// The payload's `stamp_ns`.
    pub fn stamp_ns(&self) -> u64 {
        match self {
            Payload::Sensor(p) => p.stamp_ns,
            Payload::Command(p) => p.stamp_ns,
            Payload::Telemetry(p) => p.stamp_ns,
            Payload::Stats(p) => p.stamp_ns,
            Payload::SimTruth(p) => p.stamp_ns,
        }
    }
}

/// A payload and when it was received [ns, CLOCK_MONOTONIC].
#[derive(Debug, Clone, PartialEq)]
pub struct Received {
    /// Receive time [ns].
    pub recv_ns: u64,
    /// The payload.
    pub payload: Payload,
}

/// The MCAP `log_time` of a message stamped `stamp_ns` and received at `recv_ns` (see the
/// module docs).
pub fn log_time(stamp_ns: u64, recv_ns: u64) -> u64 {
    if stamp_ns.abs_diff(recv_ns) <= CLOCK_MATCH_NS {
        stamp_ns
    } else {
        recv_ns
    }
}
