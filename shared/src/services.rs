//! Service names and QoS of every service of the contract, in one place (SPEC section 3).
//!
//! Ports are opened with [`open_publish_subscribe`] and [`open_event`]: they open an existing
//! service without imposing requirements, and create it with the contract's QoS only when it does
//! not exist yet. So a bridge that uses exactly these QoS values, or none at all, connects in any
//! start order.
//!
//! ```
//! use frictiond_shared::services::{service_name, Topic};
//! assert_eq!(service_name("sim", Topic::Sensor).unwrap().as_str(), "frictiond/sim/sensor");
//! ```

use core::fmt::Debug;
use core::time::Duration;

use iceoryx2::port::event_id::EventId;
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
/// the real-time writer. The buffer bound lets a recorder take every sample at 3 kHz while it
/// polls at 10 Hz; real-time readers request a buffer of 1 ([`REALTIME_SUBSCRIBER_BUFFER`]).
const STREAM_QOS: PubSubQos = PubSubQos {
    history_size: 1,
    subscriber_max_buffer_size: 1024,
    subscriber_max_borrowed_samples: 2,
    max_publishers: 2,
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
    #[error("service {service}: {reason}")]
    Incompatible {
        /// Service name.
        service: String,
        /// What iceoryx2 reported.
        reason: String,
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

const OPEN_TIMEOUT: Duration = Duration::from_secs(2);
const OPEN_RETRY: Duration = Duration::from_millis(5);

/// Whether to retry opening after a failure, as opposed to giving up.
enum Attempt<T> {
    Done(T),
    Retry(String),
    Fail(String),
}

fn retry_open<T>(
    service: &ServiceName,
    mut attempt: impl FnMut() -> Attempt<T>,
) -> Result<T, OpenServiceError> {
    let start = std::time::Instant::now();
    loop {
        match attempt() {
            Attempt::Done(v) => return Ok(v),
            Attempt::Fail(reason) => {
                return Err(OpenServiceError::Incompatible {
                    service: service.to_string(),
                    reason,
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
            Ok(f) => return Attempt::Done(f),
            Err(PublishSubscribeOpenError::DoesNotExist)
            | Err(PublishSubscribeOpenError::IsMarkedForDestruction)
            | Err(PublishSubscribeOpenError::HangsInCreation) => {}
            Err(e) => return Attempt::Fail(format!("{e:?}")),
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
            ) => Attempt::Retry(format!("{e:?}")),
            Err(e) => Attempt::Fail(format!("{e:?}")),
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
            reason: "the contract has no event service of this name".into(),
        });
    }
    retry_open(&name, || {
        match node.service_builder(&name).event().open() {
            Ok(f) => return Attempt::Done(f),
            Err(EventOpenError::DoesNotExist)
            | Err(EventOpenError::IsMarkedForDestruction)
            | Err(EventOpenError::HangsInCreation) => {}
            Err(e) => return Attempt::Fail(format!("{e:?}")),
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
            ) => Attempt::Retry(format!("{e:?}")),
            Err(e) => Attempt::Fail(format!("{e:?}")),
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
    fn newest_value_streams_keep_one_sample_for_late_joiners_and_never_block() {
        for t in Topic::ALL {
            let q = t.qos();
            assert_eq!(q.history_size, 1, "{t:?}");
            assert!(q.enable_safe_overflow, "{t:?}");
            assert!(q.subscriber_max_buffer_size >= REALTIME_SUBSCRIBER_BUFFER);
        }
    }
}
