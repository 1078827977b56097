//! Service names and QoS of every service of the contract, in one place (docs/CONTRACT.md).
//!
//! Ports are opened with [`open_publish_subscribe`] and [`open_event`]: they open an existing
//! service, refusing one whose QoS breaks what the contract relies on ([`Topic::check`]: safe
//! overflow everywhere, one publisher on the control streams), and create it with the contract's
//! QoS when it does not exist yet. Writers are created with [`create_writer`]: never blocked by a
//! reader, and one per stream. Nodes are created with [`create_node`], which first removes the
//! leftovers of killed processes that would hang iceoryx2 (see [`crate::leftovers`]).
//!
//! ```
//! use frictiond_shared::services::{service_name, Topic};
//! assert_eq!(service_name("sim", Topic::Sensor).unwrap().as_str(), "frictiond/sim/sensor");
//! ```

use core::fmt::Debug;
use core::time::Duration;

use iceoryx2::port::event_id::EventId;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::{EventCreateError, EventOpenError};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError, PublishSubscribeOpenError,
};
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::contract::{LoopStats, SensorSample, Setpoint, SimTruth, Telemetry, TorqueCommand};

/// Every service name starts with this.
pub const SERVICE_ROOT: &str = "frictiond";

/// The publish-subscribe services of the contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topic {
    /// `SensorSample`, bridge -> frictiond, monitor (paired with an event).
    Sensor,
    /// `TorqueCommand`, frictiond -> bridge, monitor (paired with an event).
    Command,
    /// `Telemetry`, every cycle, frictiond -> monitor.
    Telemetry,
    /// `LoopStats`, >= 10 Hz, frictiond -> monitor.
    Stats,
    /// `Setpoint`, external planner -> frictiond.
    Setpoint,
    /// `SimTruth`, hal-sim -> monitor, tests.
    SimTruth,
}

/// QoS of a publish-subscribe service, applied when the service is created.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PubSubQos {
    /// Samples a late-joining subscriber receives.
    pub history_size: usize,
    /// Largest buffer a subscriber may request.
    pub subscriber_max_buffer_size: usize,
    /// Samples a subscriber may hold at once.
    pub subscriber_max_borrowed_samples: usize,
    /// Publishers at once.
    pub max_publishers: usize,
    /// Subscribers at once.
    pub max_subscribers: usize,
    /// Nodes at once.
    pub max_nodes: usize,
    /// A full subscriber buffer drops its oldest sample instead of blocking the publisher.
    pub enable_safe_overflow: bool,
}

/// QoS of an event service, applied when the service is created.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EventQos {
    /// Notifiers at once.
    pub max_notifiers: usize,
    /// Listeners at once.
    pub max_listeners: usize,
    /// Nodes at once.
    pub max_nodes: usize,
    /// Largest event id.
    pub event_id_max_value: usize,
}

/// Newest-value streams: history 1 for late joiners, safe overflow so a slow reader never blocks
/// the real-time writer, one writer per stream. The buffer bound lets a recorder take every
/// sample at 3 kHz while it polls at 10 Hz; real-time readers request a buffer of 1
/// ([`REALTIME_SUBSCRIBER_BUFFER`]).
const STREAM_QOS: PubSubQos = PubSubQos {
    history_size: 1,
    subscriber_max_buffer_size: 1024,
    subscriber_max_borrowed_samples: 2,
    max_publishers: 1,
    max_subscribers: 8,
    max_nodes: 20,
    enable_safe_overflow: true,
};

/// Buffer size of real-time subscribers (frictiond on sensor and setpoint, bridges on command):
/// they only ever want the newest sample.
pub const REALTIME_SUBSCRIBER_BUFFER: usize = 1;

/// QoS of both event services.
pub const EVENT_QOS: EventQos = EventQos {
    max_notifiers: 4,
    max_listeners: 8,
    max_nodes: 20,
    event_id_max_value: 1,
};

/// Event id notified after each sensor sample and after each command.
pub const EVENT_NEW_SAMPLE: EventId = EventId::new(1);

impl Topic {
    /// All topics, in contract order.
    pub const ALL: [Topic; 6] = [
        Topic::Sensor,
        Topic::Command,
        Topic::Telemetry,
        Topic::Stats,
        Topic::Setpoint,
        Topic::SimTruth,
    ];

    /// Last element of the service name.
    pub const fn suffix(self) -> &'static str {
        match self {
            Topic::Sensor => "sensor",
            Topic::Command => "command",
            Topic::Telemetry => "telemetry",
            Topic::Stats => "stats",
            Topic::Setpoint => "setpoint",
            Topic::SimTruth => "sim-truth",
        }
    }

    /// QoS of this service.
    pub const fn qos(self) -> PubSubQos {
        match self {
            // Large: LoopStats is ~8 KiB and arrives at 10 Hz; 64 covers seconds of reader stall.
            Topic::Stats => PubSubQos {
                subscriber_max_buffer_size: 64,
                ..STREAM_QOS
            },
            _ => STREAM_QOS,
        }
    }

    /// Whether an event service of the same name accompanies the stream.
    pub const fn has_event(self) -> bool {
        matches!(self, Topic::Sensor | Topic::Command)
    }

    /// Whether the stream moves the robot, so that exactly one writer may exist: a second
    /// bridge or a foreign command publisher is refused by iceoryx2 itself.
    pub const fn single_writer(self) -> bool {
        matches!(self, Topic::Sensor | Topic::Command)
    }

    /// What an existing service of this topic must satisfy: safe overflow (otherwise a reader
    /// that stops reading blocks the writer) and, on the control streams, one publisher at most.
    pub fn check(self, safe_overflow: bool, max_publishers: usize) -> Result<(), String> {
        if !safe_overflow {
            return Err(
                "exists with enable_safe_overflow = false; the contract requires true \
                 (a reader that stops reading would block the real-time writer)"
                    .into(),
            );
        }
        if self.single_writer() && max_publishers != 1 {
            return Err(format!(
                "exists with max_publishers = {max_publishers}; the contract requires 1 \
                 (one writer per control stream)"
            ));
        }
        Ok(())
    }
}

/// A payload type of the contract and the service it travels on.
pub trait Message: ZeroCopySend + Debug + Copy + 'static {
    /// The service of this payload.
    const TOPIC: Topic;
}

macro_rules! message {
    ($($t:ty => $topic:expr),*) => {$(impl Message for $t { const TOPIC: Topic = $topic; })*};
}
message!(
    SensorSample => Topic::Sensor,
    TorqueCommand => Topic::Command,
    Telemetry => Topic::Telemetry,
    LoopStats => Topic::Stats,
    Setpoint => Topic::Setpoint,
    SimTruth => Topic::SimTruth
);

/// Why a service could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenServiceError {
    /// The robot name does not make a valid service name.
    #[error("robot name {robot:?} does not make a valid iceoryx2 service name")]
    InvalidName {
        /// The robot name.
        robot: String,
    },
    /// The service exists with a payload, pattern or settings this process cannot use.
    #[error("service {service}: {source}")]
    Incompatible {
        /// Service name.
        service: String,
        /// What iceoryx2 reported, or which contract QoS the service breaks.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The stream's writer could not be created for another reason than a taken slot.
    #[error("service {service}: cannot create its writer: {source}")]
    Writer {
        /// Service name.
        service: String,
        /// What iceoryx2 reported.
        #[source]
        source: PublisherCreateError,
    },
    /// The stream already has its one writer (another bridge or daemon for the same robot).
    #[error(
        "service {service} already has its one writer{}; is another process running for this robot?",
        .pid.map(|p| format!(" (pid {p})")).unwrap_or_default()
    )]
    WriterTaken {
        /// Service name.
        service: String,
        /// Process of the writer, when iceoryx2 knows it.
        pid: Option<i32>,
    },
    /// The iceoryx2 node could not be created.
    #[error("cannot create the iceoryx2 node {name:?}: {source}")]
    Node {
        /// The node's name.
        name: String,
        /// What iceoryx2 reported.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// Neither opening nor creating succeeded within the retry time.
    #[error("service {service}: could not be opened or created within {timeout:?} ({last})")]
    Timeout {
        /// Service name.
        service: String,
        /// Time spent retrying.
        timeout: Duration,
        /// Last error seen.
        last: String,
    },
}

/// Builds `frictiond/<robot>/<topic>`.
pub fn service_name(robot: &str, topic: Topic) -> Result<ServiceName, OpenServiceError> {
    ServiceName::new(&format!("{SERVICE_ROOT}/{robot}/{}", topic.suffix())).map_err(|_| {
        OpenServiceError::InvalidName {
            robot: robot.to_string(),
        }
    })
}

/// Creates a node named `name` for this process's ports, without iceoryx2's signal handling
/// (the binaries own their signals). Removes the leftovers of killed processes first and starts
/// the janitor ([`crate::leftovers`]), so neither this call nor any later iceoryx2 call of the
/// process can hang on them; dead nodes are cleaned up on creation.
pub fn create_node(name: &str) -> Result<Node<ipc::Service>, OpenServiceError> {
    crate::leftovers::sweep(crate::leftovers::STALE_AGE);
    crate::leftovers::start_janitor();
    let node_error = |source: Box<dyn std::error::Error + Send + Sync>| OpenServiceError::Node {
        name: name.to_string(),
        source,
    };
    let node_name: NodeName = name.try_into().map_err(|e| node_error(Box::new(e)))?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| node_error(Box::new(e)))
}

/// How long [`create_writer`] waits for the writer slot of a dead process to be cleaned up.
const WRITER_WAIT: Duration = Duration::from_secs(3);

/// Creates the one publisher of the stream of `M`: samples are discarded rather than waiting on
/// a full reader ([`BackpressureStrategy::DiscardData`]), and iceoryx2's connection failures
/// are reported to the caller (not logged). When the slot is taken it cleans up dead nodes and
/// retries for [`WRITER_WAIT`] (a writer killed a moment ago), then names the live writer.
pub fn create_writer<M: Message>(
    node: &Node<ipc::Service>,
    factory: &publish_subscribe::PortFactory<ipc::Service, M, ()>,
) -> Result<Publisher<ipc::Service, M, ()>, OpenServiceError> {
    let start = std::time::Instant::now();
    loop {
        let created = factory
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .create();
        match created {
            Ok(p) => return Ok(p),
            Err(PublisherCreateError::ExceedsMaxSupportedPublishers)
                if start.elapsed() < WRITER_WAIT =>
            {
                node.try_cleanup_dead_nodes();
                std::thread::sleep(OPEN_RETRY * 10);
            }
            Err(PublisherCreateError::ExceedsMaxSupportedPublishers) => {
                let mut pid = None;
                factory.dynamic_config().list_publishers(|p| {
                    pid = p.node_id.pid::<ipc::Service>().ok().map(|p| p.value());
                    CallbackProgression::Stop
                });
                return Err(OpenServiceError::WriterTaken {
                    service: factory.name().to_string(),
                    pid,
                });
            }
            Err(source) => {
                return Err(OpenServiceError::Writer {
                    service: factory.name().to_string(),
                    source,
                })
            }
        }
    }
}

const OPEN_TIMEOUT: Duration = Duration::from_secs(2);
const OPEN_RETRY: Duration = Duration::from_millis(5);

/// Whether to retry opening after a failure, as opposed to giving up.
enum Attempt<T> {
    Done(T),
    /// Worth another try; the error as text, for the timeout's message.
    Retry(String),
    Fail(Box<dyn std::error::Error + Send + Sync>),
}

fn retry_open<T>(
    service: &ServiceName,
    mut attempt: impl FnMut() -> Attempt<T>,
) -> Result<T, OpenServiceError> {
    let start = std::time::Instant::now();
    loop {
        match attempt() {
            Attempt::Done(v) => return Ok(v),
            Attempt::Fail(source) => {
                return Err(OpenServiceError::Incompatible {
                    service: service.to_string(),
                    source,
                })
            }
            Attempt::Retry(last) if start.elapsed() >= OPEN_TIMEOUT => {
                return Err(OpenServiceError::Timeout {
                    service: service.to_string(),
                    timeout: OPEN_TIMEOUT,
                    last,
                })
            }
            Attempt::Retry(_) => std::thread::sleep(OPEN_RETRY),
        }
    }
}

/// Opens the publish-subscribe service of `M`, or creates it with the contract's QoS.
pub fn open_publish_subscribe<M: Message>(
    node: &Node<ipc::Service>,
    robot: &str,
) -> Result<publish_subscribe::PortFactory<ipc::Service, M, ()>, OpenServiceError> {
    let name = service_name(robot, M::TOPIC)?;
    let qos = M::TOPIC.qos();
    retry_open(&name, || {
        match node.service_builder(&name).publish_subscribe::<M>().open() {
            Ok(f) => {
                let sc = f.static_config();
                return match M::TOPIC.check(sc.has_safe_overflow(), sc.max_publishers()) {
                    Ok(()) => Attempt::Done(f),
                    Err(reason) => Attempt::Fail(reason.into()),
                };
            }
            Err(PublishSubscribeOpenError::DoesNotExist)
            | Err(PublishSubscribeOpenError::IsMarkedForDestruction)
            | Err(PublishSubscribeOpenError::HangsInCreation) => {}
            Err(e) => return Attempt::Fail(Box::new(e)),
        }
        let created = node
            .service_builder(&name)
            .publish_subscribe::<M>()
            .history_size(qos.history_size)
            .subscriber_max_buffer_size(qos.subscriber_max_buffer_size)
            .subscriber_max_borrowed_samples(qos.subscriber_max_borrowed_samples)
            .max_publishers(qos.max_publishers)
            .max_subscribers(qos.max_subscribers)
            .max_nodes(qos.max_nodes)
            .enable_safe_overflow(qos.enable_safe_overflow)
            .create();
        match created {
            Ok(f) => Attempt::Done(f),
            Err(
                e @ (PublishSubscribeCreateError::AlreadyExists
                | PublishSubscribeCreateError::IsBeingCreatedByAnotherInstance),
            ) => Attempt::Retry(e.to_string()),
            Err(e) => Attempt::Fail(Box::new(e)),
        }
    })
}

/// Opens the event service paired with `topic`, or creates it with [`EVENT_QOS`].
pub fn open_event(
    node: &Node<ipc::Service>,
    robot: &str,
    topic: Topic,
) -> Result<event::PortFactory<ipc::Service>, OpenServiceError> {
    let name = service_name(robot, topic)?;
    if !topic.has_event() {
        return Err(OpenServiceError::Incompatible {
            service: name.to_string(),
            source: "the contract has no event service of this name".into(),
        });
    }
    retry_open(&name, || {
        match node.service_builder(&name).event().open() {
            Ok(f) => return Attempt::Done(f),
            Err(EventOpenError::DoesNotExist)
            | Err(EventOpenError::IsMarkedForDestruction)
            | Err(EventOpenError::HangsInCreation) => {}
            Err(e) => return Attempt::Fail(Box::new(e)),
        }
        let created = node
            .service_builder(&name)
            .event()
            .max_notifiers(EVENT_QOS.max_notifiers)
            .max_listeners(EVENT_QOS.max_listeners)
            .max_nodes(EVENT_QOS.max_nodes)
            .event_id_max_value(EVENT_QOS.event_id_max_value)
            .create();
        match created {
            Ok(f) => Attempt::Done(f),
            Err(
                e @ (EventCreateError::AlreadyExists
                | EventCreateError::IsBeingCreatedByAnotherInstance),
            ) => Attempt::Retry(e.to_string()),
            Err(e) => Attempt::Fail(Box::new(e)),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_the_contract() {
        let names: Vec<String> = Topic::ALL
            .iter()
            .map(|t| service_name("arm-1", *t).unwrap().to_string())
            .collect();
        assert_eq!(
            names,
            [
                "frictiond/arm-1/sensor",
                "frictiond/arm-1/command",
                "frictiond/arm-1/telemetry",
                "frictiond/arm-1/stats",
                "frictiond/arm-1/setpoint",
                "frictiond/arm-1/sim-truth"
            ]
        );
    }

    #[test]
    fn existing_services_must_not_block_and_control_streams_take_one_writer() {
        for t in Topic::ALL {
            assert!(t
                .check(false, 1)
                .unwrap_err()
                .contains("enable_safe_overflow"));
            assert_eq!(t.check(true, 1), Ok(()));
            let q = t.qos();
            assert_eq!(
                t.check(q.enable_safe_overflow, q.max_publishers),
                Ok(()),
                "{t:?}"
            );
        }
        assert!(Topic::Sensor
            .check(true, 2)
            .unwrap_err()
            .contains("max_publishers = 2"));
        assert!(Topic::Command.check(true, 2).is_err());
        assert_eq!(Topic::Telemetry.check(true, 2), Ok(()));
    }

    #[test]
    fn newest_value_streams_keep_one_sample_for_late_joiners_and_never_block() {
        for t in Topic::ALL {
            let q = t.qos();
            assert_eq!(q.history_size, 1, "{t:?}");
            assert!(q.enable_safe_overflow, "{t:?}");
            assert!(q.subscriber_max_buffer_size >= REALTIME_SUBSCRIBER_BUFFER);
        }
    }
}
