//! Field tables: the one description of every encoded field, used for the JSON Schemas and, by
//! the tests, to check the encoders.

use frictiond_shared::contract::{HIST_BUCKETS, MAX_JOINTS, REJECT_REASONS};
use serde_json::{json, Map, Value};

use super::*;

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

pub(super) const SENSOR_FIELDS: &[Field] = &[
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
        "applied_seq",
        Kind::U64,
        "seq of the command that acted over the interval this sample closes, 0 for none.",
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

pub(super) const COMMAND_FIELDS: &[Field] = &[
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

pub(super) const TELEMETRY_FIELDS: &[Field] = &[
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
    f(
        "pacing",
        Kind::U32,
        "0 free (free-running period grid, or sample / lockstep mode), 1 phase locked to the sample stamps.",
    ),
    f(
        "phase_error_ns",
        Kind::I32,
        "Period mode: wake minus the phase lock's aim (newest sample stamp + timing.phase_lead_us), wrapped into +-T/2 [ns].",
    ),
    f(
        "flags",
        Kind::U32,
        "Bit 0: the controller did not run on a new sample this cycle; while ACTIVE the fields from q_d on repeat the last cycle that ran it.",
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
        "Friction energy per motor [J] (eq. (19)): generated over the worst interval ending now within the monitor window, >= 0.",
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

pub(super) const STATS_FIELDS: &[Field] = &[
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
    f("rt_dma_latency_us", Kind::I32, "PM QoS CPU latency target held on /dev/cpu_dma_latency [us]; -1 not held."),
    f("pacing", Kind::U32, "0 free, 1 period grid phase locked to the sample stamps."),
    f("state_name", Kind::Str, "Derived: INIT, ACTIVE or FAULT."),
    f("compensation_name", Kind::Str, "Derived: none, model or observer."),
    f("timing_name", Kind::Str, "Derived: period, sample or lockstep."),
    f("e_fric_threshold", Kind::F64s(J), "Energy threshold per motor [J]."),
    f("wake_latency", Kind::Obj(HIST_FIELDS), "Wake latency histogram, cumulative."),
    f("compute", Kind::Obj(HIST_FIELDS), "Compute time histogram, cumulative."),
    f("sample_age", Kind::Obj(HIST_FIELDS), "Sample age histogram, cumulative."),
    nf("interval", Kind::Obj(INTERVAL_FIELDS), "Derived: since the previous LoopStats of the same run in this file; null for the first."),
];

pub(super) const TRUTH_FIELDS: &[Field] = &[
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
        "True motor friction, motor coordinates, mean over the period that ended at this sample [Nm].",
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
