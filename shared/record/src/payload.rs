//! One received message of any topic, and the time a recording files it under.

use frictiond_contract::fields::Fields;
use frictiond_contract::topic::Topic;
use frictiond_contract::{
    Ack, DaemonConfig, Keyframe, Load, LoopStats, SensorSample, Setpoint, SimTruth, Telemetry,
    TorqueCommand,
};

/// A stamp within this of the receive time [ns] is taken as this host's CLOCK_MONOTONIC.
pub const CLOCK_MATCH_NS: u64 = 10_000_000_000;

/// A payload of any topic.
// Telemetry is the largest unboxed variant (768 bytes) and the most frequent message, every
// cycle: boxing it would allocate once per received message; the rare large ones are boxed.
#[allow(clippy::large_enum_variant)]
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
    /// From `setpoint`.
    Setpoint(Setpoint),
    /// From `sim-truth`.
    SimTruth(SimTruth),
    /// From `keyframe` (boxed: 8 KiB).
    Keyframe(Box<Keyframe>),
    /// From `config` (boxed: 16 KiB).
    Config(Box<DaemonConfig>),
    /// From `load`.
    Load(Load),
    /// From `ack`.
    Ack(Ack),
}

impl Payload {
    /// An all-zero payload of `topic` (abi_version set), to decode into.
    pub fn zeroed(topic: Topic) -> Self {
        match topic {
            Topic::Sensor => Payload::Sensor(SensorSample::zeroed()),
            Topic::Command => Payload::Command(TorqueCommand::zeroed()),
            Topic::Telemetry => Payload::Telemetry(Telemetry::zeroed()),
            Topic::Stats => Payload::Stats(Box::new(LoopStats::zeroed())),
            Topic::Setpoint => Payload::Setpoint(Setpoint::zeroed()),
            Topic::SimTruth => Payload::SimTruth(SimTruth::zeroed()),
            Topic::Keyframe => Payload::Keyframe(Box::new(Keyframe::zeroed())),
            Topic::Config => Payload::Config(Box::new(DaemonConfig::zeroed())),
            Topic::Load => Payload::Load(Load::zeroed()),
            Topic::Ack => Payload::Ack(Ack::zeroed()),
        }
    }

    /// Its topic.
    pub fn topic(&self) -> Topic {
        match self {
            Payload::Sensor(_) => Topic::Sensor,
            Payload::Command(_) => Topic::Command,
            Payload::Telemetry(_) => Topic::Telemetry,
            Payload::Stats(_) => Topic::Stats,
            Payload::Setpoint(_) => Topic::Setpoint,
            Payload::SimTruth(_) => Topic::SimTruth,
            Payload::Keyframe(_) => Topic::Keyframe,
            Payload::Config(_) => Topic::Config,
            Payload::Load(_) => Topic::Load,
            Payload::Ack(_) => Topic::Ack,
        }
    }

    /// Its fields.
    pub fn fields(&self) -> &dyn Fields {
        match self {
            Payload::Sensor(p) => p,
            Payload::Command(p) => p,
            Payload::Telemetry(p) => p,
            Payload::Stats(p) => p.as_ref(),
            Payload::Setpoint(p) => p,
            Payload::SimTruth(p) => p,
            Payload::Keyframe(p) => p.as_ref(),
            Payload::Config(p) => p.as_ref(),
            Payload::Load(p) => p,
            Payload::Ack(p) => p,
        }
    }

    /// Its fields, writable.
    pub fn fields_mut(&mut self) -> &mut dyn Fields {
        match self {
            Payload::Sensor(p) => p,
            Payload::Command(p) => p,
            Payload::Telemetry(p) => p,
            Payload::Stats(p) => p.as_mut(),
            Payload::Setpoint(p) => p,
            Payload::SimTruth(p) => p,
            Payload::Keyframe(p) => p.as_mut(),
            Payload::Config(p) => p.as_mut(),
            Payload::Load(p) => p,
            Payload::Ack(p) => p,
        }
    }

    /// The payload's `stamp_ns`.
    pub fn stamp_ns(&self) -> u64 {
        match self {
            Payload::Sensor(p) => p.stamp_ns,
            Payload::Command(p) => p.stamp_ns,
            Payload::Telemetry(p) => p.stamp_ns,
            Payload::Stats(p) => p.stamp_ns,
            Payload::Setpoint(p) => p.stamp_ns,
            Payload::SimTruth(p) => p.stamp_ns,
            Payload::Keyframe(p) => p.stamp_ns,
            Payload::Config(p) => p.stamp_ns,
            Payload::Load(p) => p.stamp_ns,
            Payload::Ack(p) => p.stamp_ns,
        }
    }
}

/// A payload, when it was received [ns, CLOCK_MONOTONIC], and the iceoryx2 id of the publisher
/// that sent it (from the sample's header, when the receiver has it): a sensor stream is one
/// publisher, so replay needs it to tell a restarted bridge from a running one.
#[derive(Debug, Clone, PartialEq)]
pub struct Received {
    /// Receive time [ns].
    pub recv_ns: u64,
    /// The payload.
    pub payload: Payload,
    /// The publisher's id.
    pub publisher: Option<u128>,
}

/// The MCAP `log_time` of a message stamped `stamp_ns` and received at `recv_ns`: the stamp when
/// it is on this host's CLOCK_MONOTONIC (within [`CLOCK_MATCH_NS`] of the receive time), else the
/// receive time (in lockstep hal-sim stamps simulated time, which would otherwise put its
/// channels decades away from the daemon's on the timeline).
pub fn log_time(stamp_ns: u64, recv_ns: u64) -> u64 {
    if stamp_ns.abs_diff(recv_ns) <= CLOCK_MATCH_NS {
        stamp_ns
    } else {
        recv_ns
    }
}

/// The configuration text of a `DaemonConfig`: its bytes up to the first NUL, if UTF-8.
pub fn config_text(c: &DaemonConfig) -> Option<&str> {
    let end = c.text.iter().position(|b| *b == 0).unwrap_or(c.text.len());
    std::str::from_utf8(&c.text[..end]).ok()
}
