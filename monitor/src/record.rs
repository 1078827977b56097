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

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use frictiond_shared::contract::{
    Histogram, LoopStats, SensorSample, SimTruth, Telemetry, TorqueCommand, ABI_VERSION,
    HIST_BUCKETS, MAX_JOINTS, REJECT_REASONS,
};
use frictiond_shared::histogram::{difference, mean_ns, percentile_ns};
use frictiond_shared::services::{service_name, Topic};
use frictiond_shared::validate::RejectReason;
use serde_json::{json, Map, Value};

use crate::model::{dist, is_new_run};
use crate::names::{compensation_name, state_name, timing_name};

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

// ---------------------------------------------------------------------------------------------
// Field tables: the one description of every encoded field, used for the JSON Schemas and, by
// the tests, to check the encoders.

/// JSON type of a field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// Unsigned integer of 32 bits.
    U32,
    /// Unsigned integer of 64 bits.
    U64,
    /// Signed integer of 32 bits.
    I32,
    /// Signed integer of 64 bits.
    I64,
    /// Number.
    F64,
    /// String.
    Str,
    /// Array of `n` numbers (null for a non-finite value).
    F64s(usize),
    /// Array of `n` unsigned integers.
    U64s(usize),
    /// Object with these fields.
    Obj(&'static [Field]),
}

/// One field of an encoded message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Field {
    /// JSON key.
    pub name: &'static str,
    /// JSON type.
    pub kind: Kind,
    /// May be null.
    pub nullable: bool,
    /// Meaning and unit.
    pub desc: &'static str,
}

const fn f(name: &'static str, kind: Kind, desc: &'static str) -> Field {
    Field {
        name,
        kind,
        nullable: false,
        desc,
    }
}

const fn nf(name: &'static str, kind: Kind, desc: &'static str) -> Field {
    Field {
        name,
        kind,
        nullable: true,
        desc,
    }
}

const J: usize = MAX_JOINTS;
const ABI: Field = f("abi_version", Kind::U32, "Contract version, 1.");
const NJ: Field = f(
    "n_joints",
    Kind::U32,
    "Active joints; unused array entries are 0.",
);

const SENSOR_FIELDS: &[Field] = &[
    ABI,
    NJ,
    f(
        "seq",
        Kind::U64,
        "+1 per hardware cycle; a gap means lost samples.",
    ),
    f(
        "stamp_ns",
        Kind::U64,
        "Acquisition time [ns, CLOCK_MONOTONIC; simulated time in lockstep].",
    ),
    f(
        "theta_m",
        Kind::F64s(J),
        "Motor positions theta_m, motor coordinates (after the gear, before the coupling) [rad].",
    ),
    f(
        "tau",
        Kind::F64s(J),
        "Elastic joint torques from the strain gauges, link coordinates [Nm].",
    ),
    f(
        "status",
        Kind::U32,
        "Bits: 0 brakes engaged, 1 e-stop pressed, 2 drive fault.",
    ),
    f("reserved", Kind::U32, "0."),
];

const COMMAND_FIELDS: &[Field] = &[
    ABI,
    NJ,
    f(
        "seq",
        Kind::U64,
        "seq of the SensorSample it was computed from.",
    ),
    f("stamp_ns", Kind::U64, "Publish time [ns, CLOCK_MONOTONIC]."),
    f(
        "u_m",
        Kind::F64s(J),
        "Motor torques u_m, motor coordinates [Nm].",
    ),
    f("mode", Kind::U32, "0 HOLD, 1 ACTIVE, 2 FAULT."),
    f(
        "fault",
        Kind::U32,
        "Fault bits: 0 stale, 1 reject limit, 2 non-finite, 3 e-stop, 4 drive fault.",
    ),
];

const TELEMETRY_FIELDS: &[Field] = &[
    ABI,
    NJ,
    f("seq", Kind::U64, "seq of the sample used this cycle."),
    f("stamp_ns", Kind::U64, "Publish time [ns, CLOCK_MONOTONIC]."),
    f("cycle", Kind::U64, "Cycle index since the loop started."),
    f(
        "wake_latency_ns",
        Kind::I64,
        "Actual minus scheduled wake time [ns].",
    ),
    f("compute_ns", Kind::I64, "Wake to publish [ns]."),
    f(
        "sample_age_ns",
        Kind::I64,
        "Command publish time minus sample stamp [ns] (0 in lockstep).",
    ),
    f(
        "state",
        Kind::U32,
        "Daemon state: 0 INIT, 1 ACTIVE, 2 FAULT.",
    ),
    f(
        "compensation",
        Kind::U32,
        "Compensation mode: 0 none, 1 model, 2 observer.",
    ),
    f("fault", Kind::U32, "Fault bits of the command."),
    f(
        "mode",
        Kind::U32,
        "Mode of the command: 0 HOLD, 1 ACTIVE, 2 FAULT.",
    ),
    f("q_d", Kind::F64s(J), "Desired link position q_d [rad]."),
    f(
        "q_err",
        Kind::F64s(J),
        "Position error q_d - q, link coordinates [rad].",
    ),
    f(
        "tau_f_hat",
        Kind::F64s(J),
        "Observer friction estimate tau_f_hat, motor coordinates [Nm] (eq. (6)).",
    ),
    f(
        "tau_f_model",
        Kind::F64s(J),
        "Model friction f_c sgn(theta_m') + f_v theta_m', motor coordinates [Nm] (eq. (4)).",
    ),
    f(
        "e_fric",
        Kind::F64s(J),
        "Friction energy over the monitor window, per motor [J] (eq. (19)).",
    ),
    f(
        "rho",
        Kind::F64s(J),
        "Compensation scale rho, 0..1, per motor [1].",
    ),
    f("u_m", Kind::F64s(J), "Commanded motor torques [Nm]."),
];

const HIST_FIELDS: &[Field] = &[
    f("count", Kind::U64, "Values recorded since the loop started."),
    f("min_ns", Kind::I64, "Smallest value [ns] (0 when empty)."),
    f("max_ns", Kind::I64, "Largest value [ns] (0 when empty)."),
    f("sum_ns", Kind::I64, "Sum of all values [ns]."),
    nf("mean_ns", Kind::F64, "Derived: mean since start [ns]; null when empty."),
    nf("p50_ns", Kind::U64, "Derived: median since start [ns] (bucket midpoint, within 3.2 %)."),
    nf("p99_ns", Kind::U64, "Derived: 99th percentile since start [ns]."),
    nf("p999_ns", Kind::U64, "Derived: 99.9th percentile since start [ns]."),
    f("buckets", Kind::U64s(HIST_BUCKETS), "Counts per bucket; edges in docs/CONTRACT.md (16 linear of 16 ns, then 16 per power of two up to 2^28 ns)."),
];

const INTERVAL_DIST_FIELDS: &[Field] = &[
    f("count", Kind::U64, "Values in the interval."),
    nf("mean_ns", Kind::F64, "Mean [ns]."),
    nf("p50_ns", Kind::U64, "Median [ns]."),
    nf("p99_ns", Kind::U64, "99th percentile [ns]."),
    nf("p999_ns", Kind::U64, "99.9th percentile [ns]."),
    nf(
        "max_ns",
        Kind::U64,
        "Largest value [ns], to bucket resolution.",
    ),
];

const INTERVAL_FIELDS: &[Field] = &[
    f(
        "span_ns",
        Kind::U64,
        "Time since the previous LoopStats [ns].",
    ),
    f("cycles", Kind::U64, "Cycles in the interval."),
    f("overruns", Kind::U64, "Overruns in the interval."),
    f(
        "missed_samples",
        Kind::U64,
        "Missed samples in the interval.",
    ),
    f("rejected", Kind::U64, "Rejected samples in the interval."),
    f(
        "wake_latency",
        Kind::Obj(INTERVAL_DIST_FIELDS),
        "Wake latency in the interval.",
    ),
    f(
        "compute",
        Kind::Obj(INTERVAL_DIST_FIELDS),
        "Compute time in the interval.",
    ),
    f(
        "sample_age",
        Kind::Obj(INTERVAL_DIST_FIELDS),
        "Sample age in the interval.",
    ),
];

const REJECTED_FIELDS: &[Field] = &[
    f(
        "abi_version",
        Kind::U64,
        "abi_version differs from the contract's.",
    ),
    f(
        "joint_count",
        Kind::U64,
        "n_joints differs from the configuration.",
    ),
    f("non_finite", Kind::U64, "A NaN or infinite theta_m or tau."),
    f(
        "out_of_range",
        Kind::U64,
        "theta_m or tau beyond the configured range.",
    ),
    f(
        "seq_not_increasing",
        Kind::U64,
        "seq not greater than the last accepted one of the stream.",
    ),
    f(
        "stamp_inconsistent",
        Kind::U64,
        "stamp_ns not after the last accepted one, or its gap disagrees with the seq gap.",
    ),
    f(
        "theta_jump",
        Kind::U64,
        "A motor moved farther than robot.speed_max allows.",
    ),
    f(
        "unknown_status",
        Kind::U64,
        "A status bit the contract does not define.",
    ),
];

const STATS_FIELDS: &[Field] = &[
    ABI,
    NJ,
    f("seq", Kind::U64, "+1 per LoopStats."),
    f("stamp_ns", Kind::U64, "Publish time [ns, CLOCK_MONOTONIC]."),
    f("period_ns", Kind::U64, "Control period [ns]."),
    f("start_ns", Kind::U64, "Loop start [ns]."),
    f("cycles", Kind::U64, "Cycles since start."),
    f("overruns", Kind::U64, "Cycles that ended after the next deadline."),
    f("missed_samples", Kind::U64, "Samples lost, from gaps in seq."),
    f("stale_episodes", Kind::U64, "Times the stream went stale."),
    f("faults", Kind::U64, "Entries into FAULT."),
    f("allocations", Kind::U64, "Heap allocations on the loop thread outside iceoryx2's connection updates (0 by design)."),
    f("port_allocations", Kind::U64, "Heap allocations iceoryx2 made on the loop thread to connect ports that appeared after the start."),
    f("streams", Kind::U64, "Sensor streams started: the first, each new publisher, each after a stale episode."),
    f("receive_errors", Kind::U64, "iceoryx2 receive failures (sensor, setpoint)."),
    f("send_errors", Kind::U64, "iceoryx2 loan, send or notify failures (command, telemetry, stats)."),
    f("connect_errors", Kind::U64, "iceoryx2 failures to connect a port that appeared."),
    f("rejected", Kind::U64s(REJECT_REASONS), "Rejected samples by reason index (0 abi_version, 1 joint_count, 2 non_finite, 3 out_of_range, 4 seq_not_increasing, 5 stamp_inconsistent, 6 theta_jump, 7 unknown_status)."),
    f("rejected_by_reason", Kind::Obj(REJECTED_FIELDS), "Derived: rejected samples by reason name."),
    f("rt_cpu", Kind::I32, "Pinned CPU, -1 if not pinned."),
    f("rt_policy", Kind::U32, "0 SCHED_OTHER, 1 SCHED_FIFO."),
    f("rt_priority", Kind::I32, "Real-time priority obtained."),
    f("rt_memory_locked", Kind::U32, "1 if mlockall succeeded."),
    f("rt_degraded", Kind::U32, "Bits: 0 no mlock, 1 not pinned, 2 no SCHED_FIFO; 0 = fully real-time."),
    f("state", Kind::U32, "Daemon state: 0 INIT, 1 ACTIVE, 2 FAULT."),
    f("compensation", Kind::U32, "0 none, 1 model, 2 observer."),
    f("timing", Kind::U32, "0 period, 1 sample, 2 lockstep."),
    f("state_name", Kind::Str, "Derived: INIT, ACTIVE or FAULT."),
    f("compensation_name", Kind::Str, "Derived: none, model or observer."),
    f("timing_name", Kind::Str, "Derived: period, sample or lockstep."),
    f("e_fric_threshold", Kind::F64s(J), "Energy threshold per motor [J]."),
    f("wake_latency", Kind::Obj(HIST_FIELDS), "Wake latency histogram, cumulative."),
    f("compute", Kind::Obj(HIST_FIELDS), "Compute time histogram, cumulative."),
    f("sample_age", Kind::Obj(HIST_FIELDS), "Sample age histogram, cumulative."),
    nf("interval", Kind::Obj(INTERVAL_FIELDS), "Derived: since the previous LoopStats of the same run in this file; null for the first."),
];

const TRUTH_FIELDS: &[Field] = &[
    ABI,
    NJ,
    f(
        "seq",
        Kind::U64,
        "seq of the sensor sample taken at this state.",
    ),
    f(
        "stamp_ns",
        Kind::U64,
        "Simulated time [ns] in lockstep, CLOCK_MONOTONIC in real time.",
    ),
    f("q", Kind::F64s(J), "Link positions q [rad]."),
    f("q_dot", Kind::F64s(J), "Link velocities [rad/s]."),
    f(
        "theta_m",
        Kind::F64s(J),
        "True motor positions, motor coordinates [rad].",
    ),
    f(
        "theta_m_dot",
        Kind::F64s(J),
        "True motor velocities [rad/s].",
    ),
    f(
        "tau",
        Kind::F64s(J),
        "True elastic joint torque, link coordinates [Nm].",
    ),
    f(
        "tau_f",
        Kind::F64s(J),
        "True motor friction, motor coordinates [Nm].",
    ),
    f(
        "friction_state",
        Kind::F64s(J),
        "LuGre bristle deflection z [rad]; 0 for static models.",
    ),
    f("stuck", Kind::U32, "Bit i: motor i sticking."),
    f(
        "status",
        Kind::U32,
        "Bits: 0 braked, 1 watchdog fired, 2 fault injection active.",
    ),
];

fn field_schema(fd: &Field) -> Value {
    let int = |min: i64, max: u64| json!({"type": "integer", "minimum": min, "maximum": max});
    let mut v = match fd.kind {
        Kind::U32 => int(0, u64::from(u32::MAX)),
        Kind::U64 => int(0, u64::MAX),
        Kind::I32 => json!({"type": "integer", "minimum": i32::MIN, "maximum": i32::MAX}),
        Kind::I64 => json!({"type": "integer", "minimum": i64::MIN, "maximum": i64::MAX}),
        Kind::F64 => json!({"type": "number"}),
        Kind::Str => json!({"type": "string"}),
        Kind::F64s(n) => json!({
            "type": "array", "minItems": n, "maxItems": n,
            "items": {"type": ["number", "null"]}
        }),
        Kind::U64s(n) => json!({
            "type": "array", "minItems": n, "maxItems": n,
            "items": {"type": "integer", "minimum": 0}
        }),
        Kind::Obj(fields) => object_schema(fields),
    };
    if fd.nullable {
        if let Some(t) = v.get("type").cloned() {
            v["type"] = json!([t, "null"]);
        }
    }
    v["description"] = json!(fd.desc);
    v
}

fn object_schema(fields: &[Field]) -> Value {
    let props: Map<String, Value> = fields
        .iter()
        .map(|fd| (fd.name.to_string(), field_schema(fd)))
        .collect();
    let required: Vec<&str> = fields.iter().map(|fd| fd.name).collect();
    json!({
        "type": "object",
        "properties": props,
        "required": required,
        "additionalProperties": false
    })
}

/// The JSON Schema (draft 2020-12) of a stream's messages.
pub fn schema(stream: Stream) -> Value {
    let mut v = object_schema(stream.fields());
    v["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
    v["title"] = json!(stream.type_name());
    v["description"] = json!(stream.description());
    v
}

/// The field table of a stream (for checks of the encoders against the schema).
pub fn fields(stream: Stream) -> &'static [Field] {
    stream.fields()
}

// ---------------------------------------------------------------------------------------------
// Encoders: hand-written for speed (3 kHz x 4 streams), into a reused String.

struct Obj<'a> {
    out: &'a mut String,
    first: bool,
}

impl<'a> Obj<'a> {
    fn new(out: &'a mut String) -> Self {
        out.push('{');
        Self { out, first: true }
    }

    fn key(&mut self, k: &str) {
        if !self.first {
            self.out.push(',');
        }
        self.first = false;
        self.out.push('"');
        self.out.push_str(k);
        self.out.push_str("\":");
    }

    fn u64(&mut self, k: &str, v: u64) {
        self.key(k);
        push_u64(self.out, v);
    }

    fn i64(&mut self, k: &str, v: i64) {
        self.key(k);
        self.out.push_str(itoa::Buffer::new().format(v));
    }

    fn opt_u64(&mut self, k: &str, v: Option<u64>) {
        self.key(k);
        match v {
            Some(v) => push_u64(self.out, v),
            None => self.out.push_str("null"),
        }
    }

    fn opt_f64(&mut self, k: &str, v: Option<f64>) {
        self.key(k);
        push_f64(self.out, v.unwrap_or(f64::NAN));
    }

    fn str(&mut self, k: &str, v: &str) {
        self.key(k);
        // Our strings are names and codes: no quote, backslash or control character.
        self.out.push('"');
        self.out.extend(
            v.chars()
                .filter(|c| *c != '"' && *c != '\\' && !c.is_control()),
        );
        self.out.push('"');
    }

    fn f64s(&mut self, k: &str, v: &[f64]) {
        self.key(k);
        self.out.push('[');
        for (i, x) in v.iter().enumerate() {
            if i > 0 {
                self.out.push(',');
            }
            push_f64(self.out, *x);
        }
        self.out.push(']');
    }

    fn u64s(&mut self, k: &str, v: &[u64]) {
        self.key(k);
        self.out.push('[');
        for (i, x) in v.iter().enumerate() {
            if i > 0 {
                self.out.push(',');
            }
            push_u64(self.out, *x);
        }
        self.out.push(']');
    }

    fn obj(&mut self, k: &str, body: impl FnOnce(&mut Obj)) {
        self.key(k);
        let mut o = Obj::new(self.out);
        body(&mut o);
        o.end();
    }

    fn null(&mut self, k: &str) {
        self.key(k);
        self.out.push_str("null");
    }

    fn end(self) {
        self.out.push('}');
    }
}

fn push_u64(out: &mut String, v: u64) {
    out.push_str(itoa::Buffer::new().format(v));
}

fn push_f64(out: &mut String, v: f64) {
    if v.is_finite() {
        out.push_str(ryu::Buffer::new().format_finite(v));
    } else {
        out.push_str("null");
    }
}

/// Appends the JSON of a `SensorSample`.
pub fn encode_sensor(out: &mut String, s: &SensorSample) {
    let mut o = Obj::new(out);
    o.u64("abi_version", s.abi_version.into());
    o.u64("n_joints", s.n_joints.into());
    o.u64("seq", s.seq);
    o.u64("stamp_ns", s.stamp_ns);
    o.f64s("theta_m", &s.theta_m);
    o.f64s("tau", &s.tau);
    o.u64("status", s.status.into());
    o.u64("reserved", s.reserved.into());
    o.end();
}

/// Appends the JSON of a `TorqueCommand`.
pub fn encode_command(out: &mut String, c: &TorqueCommand) {
    let mut o = Obj::new(out);
    o.u64("abi_version", c.abi_version.into());
    o.u64("n_joints", c.n_joints.into());
    o.u64("seq", c.seq);
    o.u64("stamp_ns", c.stamp_ns);
    o.f64s("u_m", &c.u_m);
    o.u64("mode", c.mode.into());
    o.u64("fault", c.fault.into());
    o.end();
}

/// Appends the JSON of a `Telemetry`.
pub fn encode_telemetry(out: &mut String, t: &Telemetry) {
    let mut o = Obj::new(out);
    o.u64("abi_version", t.abi_version.into());
    o.u64("n_joints", t.n_joints.into());
    o.u64("seq", t.seq);
    o.u64("stamp_ns", t.stamp_ns);
    o.u64("cycle", t.cycle);
    o.i64("wake_latency_ns", t.wake_latency_ns);
    o.i64("compute_ns", t.compute_ns);
    o.i64("sample_age_ns", t.sample_age_ns);
    o.u64("state", t.state.into());
    o.u64("compensation", t.compensation.into());
    o.u64("fault", t.fault.into());
    o.u64("mode", t.mode.into());
    o.f64s("q_d", &t.q_d);
    o.f64s("q_err", &t.q_err);
    o.f64s("tau_f_hat", &t.tau_f_hat);
    o.f64s("tau_f_model", &t.tau_f_model);
    o.f64s("e_fric", &t.e_fric);
    o.f64s("rho", &t.rho);
    o.f64s("u_m", &t.u_m);
    o.end();
}

fn encode_hist(o: &mut Obj, k: &str, h: &Histogram) {
    o.obj(k, |o| {
        o.u64("count", h.count);
        o.i64("min_ns", h.min_ns);
        o.i64("max_ns", h.max_ns);
        o.i64("sum_ns", h.sum_ns);
        o.opt_f64("mean_ns", mean_ns(h));
        o.opt_u64("p50_ns", percentile_ns(h, 0.5));
        o.opt_u64("p99_ns", percentile_ns(h, 0.99));
        o.opt_u64("p999_ns", percentile_ns(h, 0.999));
        o.u64s("buckets", &h.buckets);
    });
}

fn encode_interval_dist(o: &mut Obj, k: &str, newer: &Histogram, older: &Histogram) {
    let d = dist(&difference(newer, older), newer);
    o.obj(k, |o| {
        o.u64("count", d.count);
        o.opt_f64("mean_ns", d.mean_ns);
        o.opt_u64("p50_ns", d.p50_ns);
        o.opt_u64("p99_ns", d.p99_ns);
        o.opt_u64("p999_ns", d.p999_ns);
        o.opt_u64("max_ns", d.max_ns);
    });
}

/// Appends the JSON of a `LoopStats`; `prev` is the previous one of the same run, if any.
pub fn encode_stats(out: &mut String, s: &LoopStats, prev: Option<&LoopStats>) {
    let mut o = Obj::new(out);
    o.u64("abi_version", s.abi_version.into());
    o.u64("n_joints", s.n_joints.into());
    o.u64("seq", s.seq);
    o.u64("stamp_ns", s.stamp_ns);
    o.u64("period_ns", s.period_ns);
    o.u64("start_ns", s.start_ns);
    o.u64("cycles", s.cycles);
    o.u64("overruns", s.overruns);
    o.u64("missed_samples", s.missed_samples);
    o.u64("stale_episodes", s.stale_episodes);
    o.u64("faults", s.faults);
    o.u64("allocations", s.allocations);
    o.u64("port_allocations", s.port_allocations);
    o.u64("streams", s.streams);
    o.u64("receive_errors", s.receive_errors);
    o.u64("send_errors", s.send_errors);
    o.u64("connect_errors", s.connect_errors);
    o.u64s("rejected", &s.rejected);
    o.obj("rejected_by_reason", |o| {
        for r in RejectReason::ALL {
            o.u64(r.name(), s.rejected[r.index()]);
        }
    });
    o.i64("rt_cpu", s.rt_cpu.into());
    o.u64("rt_policy", s.rt_policy.into());
    o.i64("rt_priority", s.rt_priority.into());
    o.u64("rt_memory_locked", s.rt_memory_locked.into());
    o.u64("rt_degraded", s.rt_degraded.into());
    o.u64("state", s.state.into());
    o.u64("compensation", s.compensation.into());
    o.u64("timing", s.timing.into());
    o.str("state_name", &state_name(s.state));
    o.str("compensation_name", &compensation_name(s.compensation));
    o.str("timing_name", &timing_name(s.timing));
    o.f64s("e_fric_threshold", &s.e_fric_threshold);
    encode_hist(&mut o, "wake_latency", &s.wake_latency);
    encode_hist(&mut o, "compute", &s.compute);
    encode_hist(&mut o, "sample_age", &s.sample_age);
    match prev {
        Some(p) => o.obj("interval", |o| {
            o.u64("span_ns", s.stamp_ns.saturating_sub(p.stamp_ns));
            o.u64("cycles", s.cycles.saturating_sub(p.cycles));
            o.u64("overruns", s.overruns.saturating_sub(p.overruns));
            o.u64(
                "missed_samples",
                s.missed_samples.saturating_sub(p.missed_samples),
            );
            let rej = |x: &LoopStats| x.rejected.iter().fold(0u64, |a, b| a.saturating_add(*b));
            o.u64("rejected", rej(s).saturating_sub(rej(p)));
            encode_interval_dist(o, "wake_latency", &s.wake_latency, &p.wake_latency);
            encode_interval_dist(o, "compute", &s.compute, &p.compute);
            encode_interval_dist(o, "sample_age", &s.sample_age, &p.sample_age);
        }),
        None => o.null("interval"),
    }
    o.end();
}

/// Appends the JSON of a `SimTruth`.
pub fn encode_truth(out: &mut String, t: &SimTruth) {
    let mut o = Obj::new(out);
    o.u64("abi_version", t.abi_version.into());
    o.u64("n_joints", t.n_joints.into());
    o.u64("seq", t.seq);
    o.u64("stamp_ns", t.stamp_ns);
    o.f64s("q", &t.q);
    o.f64s("q_dot", &t.q_dot);
    o.f64s("theta_m", &t.theta_m);
    o.f64s("theta_m_dot", &t.theta_m_dot);
    o.f64s("tau", &t.tau);
    o.f64s("tau_f", &t.tau_f);
    o.f64s("friction_state", &t.friction_state);
    o.u64("stuck", t.stuck.into());
    o.u64("status", t.status.into());
    o.end();
}

// ---------------------------------------------------------------------------------------------
// The MCAP file.

/// Why the file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The MCAP writer failed (I/O or format).
    #[error("{0}")]
    Mcap(#[from] mcap::McapError),
    /// The robot name makes no service name.
    #[error("robot name {0:?} does not make a valid service name")]
    Robot(String),
}

/// Messages written per stream, in [`Stream::ALL`] order.
pub type Counts = [u64; 5];

/// An MCAP file being written: the header, one schema and one channel per stream, a metadata
/// record, then messages as they come; [`McapRecorder::finish`] writes the summary and footer.
pub struct McapRecorder<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    channels: [u16; 5],
    counts: Counts,
    buf: String,
    prev_stats: Option<Box<LoopStats>>,
}

impl<W: Write + Seek> McapRecorder<W> {
    /// Starts the file for `robot`; `started_ns` is the recording's start [ns].
    pub fn new(w: W, robot: &str, started_ns: u64) -> Result<Self, RecordError> {
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(1)
            .compression_threads(0)
            .profile("")
            .library(concat!("frictionmon ", env!("CARGO_PKG_VERSION")));
        let mut mcap = opts.create(w)?;
        let mut channels = [0u16; 5];
        for s in Stream::ALL {
            let data = schema(s).to_string();
            let schema_id = mcap.add_schema(s.type_name(), "jsonschema", data.as_bytes())?;
            let topic = service_name(robot, s.topic())
                .map_err(|_| RecordError::Robot(robot.to_string()))?
                .to_string();
            let metadata = BTreeMap::from([
                ("publish_time".to_string(), "payload stamp_ns".to_string()),
                (
                    "log_time".to_string(),
                    "payload stamp_ns when on this host's CLOCK_MONOTONIC, else the receive time"
                        .to_string(),
                ),
            ]);
            channels[s as usize] = mcap.add_channel(schema_id, &topic, "json", &metadata)?;
        }
        // The daemon's effective configuration, for `frictiond replay` (absent when no daemon
        // runs, or it runs as another user).
        if let Ok(config) =
            std::fs::read_to_string(frictiond_shared::rundir::effective_config_path(robot))
        {
            mcap.write_metadata(&mcap::records::Metadata {
                name: "frictiond".into(),
                metadata: BTreeMap::from([("config".to_string(), config)]),
            })?;
        }
        mcap.write_metadata(&mcap::records::Metadata {
            name: "frictionmon".into(),
            metadata: BTreeMap::from([
                ("robot".to_string(), robot.to_string()),
                ("abi_version".to_string(), ABI_VERSION.to_string()),
                ("started_monotonic_ns".to_string(), started_ns.to_string()),
                (
                    "frictionmon_version".to_string(),
                    env!("CARGO_PKG_VERSION").to_string(),
                ),
            ]),
        })?;
        Ok(Self {
            mcap,
            channels,
            counts: [0; 5],
            buf: String::with_capacity(16 * 1024),
            prev_stats: None,
        })
    }

    /// Writes one received message.
    pub fn write(&mut self, r: &Received) -> Result<(), RecordError> {
        self.buf.clear();
        match &r.payload {
            Payload::Sensor(p) => encode_sensor(&mut self.buf, p),
            Payload::Command(p) => encode_command(&mut self.buf, p),
            Payload::Telemetry(p) => encode_telemetry(&mut self.buf, p),
            Payload::SimTruth(p) => encode_truth(&mut self.buf, p),
            Payload::Stats(p) => {
                let prev = self
                    .prev_stats
                    .as_deref()
                    .filter(|prev| !is_new_run(prev, p));
                encode_stats(&mut self.buf, p, prev);
                match &mut self.prev_stats {
                    Some(b) => **b = **p,
                    None => self.prev_stats = Some(p.clone()),
                }
            }
        }
        let stream = r.payload.stream() as usize;
        let stamp = r.payload.stamp_ns();
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[stream],
            sequence: self.counts[stream] as u32,
            log_time: log_time(stamp, r.recv_ns),
            publish_time: stamp,
        };
        self.mcap
            .write_to_known_channel(&header, self.buf.as_bytes())?;
        self.counts[stream] += 1;
        Ok(())
    }

    /// Messages written so far per stream.
    pub fn counts(&self) -> Counts {
        self.counts
    }

    /// Writes the summary and footer and returns the sink.
    pub fn finish(mut self) -> Result<W, RecordError> {
        self.mcap.finish()?;
        Ok(self.mcap.into_inner())
    }
}

/// The names of a stream's counts for messages: `sensor 3000, command 3000, ...`.
pub fn counts_line(c: &Counts) -> String {
    Stream::ALL
        .iter()
        .map(|s| format!("{} {}", s.name(), c[*s as usize]))
        .collect::<Vec<_>>()
        .join(", ")
}
