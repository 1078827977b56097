//! The iceoryx2 side of the shell: a node without signal handling and one subscriber per
//! wanted topic, each with the largest buffer its service allows (1024 for the streams, 64 for
//! stats), so nothing is lost while the monitor polls at 100 Hz or more.
//!
//! Services are opened with `frictiond_ipc::services::open_publish_subscribe`: an existing
//! service is opened as it is, a missing one is created with the contract's QoS, so the monitor
//! may start before or after the daemon and keeps its subscribers across daemon restarts.

use frictiond_contract::topic::{Message, Topic};
use frictiond_contract::{
    DaemonConfig, Keyframe, Load, LoopStats, SensorSample, Setpoint, SimTruth, Telemetry,
    TorqueCommand,
};
use frictiond_ipc::leftovers::{StartupGuard, STARTUP_LIMIT};
use frictiond_ipc::services::{create_node, open_publish_subscribe, OpenServiceError};
use frictiond_record::Payload;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

/// Where a command reads a robot's streams: this host's iceoryx2 services ([`Source`]), or
/// another host's gateway ([`crate::fleet::remote::RemoteFeed`]).
pub trait Feed {
    /// Hands every pending message to `f`, with its publisher's iceoryx2 id where known;
    /// returns how many.
    fn drain_payloads(&self, f: &mut dyn FnMut(Payload, Option<u128>)) -> usize;
}

impl Feed for Source {
    fn drain_payloads(&self, f: &mut dyn FnMut(Payload, Option<u128>)) -> usize {
        self.drain_all(f)
    }
}

/// A subscriber of payload `M`.
pub type Sub<M> = Subscriber<ipc::Service, M, ()>;

/// Why the ports could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// The node could not be created or a service could not be opened.
    #[error(transparent)]
    Service(#[from] OpenServiceError),
    /// A subscriber could not be created.
    #[error("cannot subscribe to {topic}: {source}")]
    Port {
        /// Topic suffix.
        topic: &'static str,
        /// What iceoryx2 said.
        #[source]
        source: iceoryx2::port::subscriber::SubscriberCreateError,
    },
}

/// The monitor's ports for one robot. Fields drop in order: subscribers before the node.
pub struct Source {
    /// `LoopStats`, always.
    pub stats: Sub<LoopStats>,
    /// `Telemetry`, if asked for.
    pub telemetry: Option<Sub<Telemetry>>,
    /// `SensorSample`, if asked for.
    pub sensor: Option<Sub<SensorSample>>,
    /// `TorqueCommand`, if asked for.
    pub command: Option<Sub<TorqueCommand>>,
    /// `SimTruth`, if asked for.
    pub truth: Option<Sub<SimTruth>>,
    /// `Setpoint`, if asked for.
    pub setpoint: Option<Sub<Setpoint>>,
    /// `Keyframe`, if asked for.
    pub keyframe: Option<Sub<Keyframe>>,
    /// `DaemonConfig`, if asked for.
    pub config: Option<Sub<DaemonConfig>>,
    /// `Load`, if asked for.
    pub load: Option<Sub<Load>>,
    _node: Node<ipc::Service>,
}

fn subscribe<M: Message>(node: &Node<ipc::Service>, robot: &str) -> Result<Sub<M>, SourceError> {
    let factory = open_publish_subscribe::<M>(node, robot)?;
    let buffer = factory.static_config().subscriber_max_buffer_size();
    factory
        .subscriber_builder()
        .buffer_size(buffer)
        .create()
        .map_err(|source| SourceError::Port {
            topic: M::TOPIC.suffix(),
            source,
        })
}

impl Source {
    /// Opens the stats subscriber and those of `extra` (other topics than `Stats`).
    pub fn open(robot: &str, extra: &[Topic]) -> Result<Self, SourceError> {
        set_log_level_from_env_or(LogLevel::Error);
        let _guard = StartupGuard::arm("frictionmon", STARTUP_LIMIT);
        let node = create_node("frictionmon")?;
        let want = |t: Topic| extra.contains(&t);
        Ok(Self {
            stats: subscribe(&node, robot)?,
            telemetry: want(Topic::Telemetry)
                .then(|| subscribe(&node, robot))
                .transpose()?,
            sensor: want(Topic::Sensor)
                .then(|| subscribe(&node, robot))
                .transpose()?,
            command: want(Topic::Command)
                .then(|| subscribe(&node, robot))
                .transpose()?,
            truth: want(Topic::SimTruth)
                .then(|| subscribe(&node, robot))
                .transpose()?,
            setpoint: want(Topic::Setpoint)
                .then(|| subscribe(&node, robot))
                .transpose()?,
            keyframe: want(Topic::Keyframe)
                .then(|| subscribe(&node, robot))
                .transpose()?,
            config: want(Topic::Config)
                .then(|| subscribe(&node, robot))
                .transpose()?,
            load: want(Topic::Load)
                .then(|| subscribe(&node, robot))
                .transpose()?,
            _node: node,
        })
    }
}

impl Source {
    /// Hands every pending sample of every opened topic to `f`, as a [`Payload`] with the id
    /// of its publisher for a sensor sample; returns how many.
    pub fn drain_all(&self, mut f: impl FnMut(Payload, Option<u128>)) -> usize {
        let mut n = drain(&self.stats, |s| f(Payload::Stats(Box::new(*s)), None));
        if let Some(sub) = &self.sensor {
            while let Ok(Some(s)) = sub.receive() {
                f(
                    Payload::Sensor(*s.payload()),
                    Some(s.header().publisher_id().value()),
                );
                n += 1;
            }
        }
        n += drain_opt(&self.command, |s| f(Payload::Command(*s), None));
        n += drain_opt(&self.telemetry, |s| f(Payload::Telemetry(*s), None));
        n += drain_opt(&self.setpoint, |s| f(Payload::Setpoint(*s), None));
        n += drain_opt(&self.truth, |s| f(Payload::SimTruth(*s), None));
        n += drain_opt(&self.keyframe, |s| f(Payload::Keyframe(Box::new(*s)), None));
        n += drain_opt(&self.config, |s| f(Payload::Config(Box::new(*s)), None));
        n += drain_opt(&self.load, |s| f(Payload::Load(*s), None));
        n
    }
}

/// Hands every pending sample of `sub` to `f` (a copy: every bit pattern of a contract payload
/// is a valid value); returns how many. A receive error ends the drain (retried next poll).
pub fn drain<M: Message>(sub: &Sub<M>, mut f: impl FnMut(&M)) -> usize {
    let mut n = 0;
    while let Ok(Some(s)) = sub.receive() {
        f(s.payload());
        n += 1;
    }
    n
}

/// As [`drain`] for an optional subscriber.
pub fn drain_opt<M: Message>(sub: &Option<Sub<M>>, f: impl FnMut(&M)) -> usize {
    sub.as_ref().map_or(0, |s| drain(s, f))
}
