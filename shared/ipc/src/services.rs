//! The contract's services on iceoryx2 (docs/CONTRACT.md): names and QoS come from
//! [`frictiond_contract::topic`], applied here.
//!
//! Ports are opened with [`open_publish_subscribe`] and [`open_event`]: they open an existing
//! service, refusing one whose QoS breaks what the contract relies on ([`Topic::check`]: safe
//! overflow everywhere, one publisher on the control streams), and create it with the contract's
//! QoS when it does not exist yet. Writers are created with [`create_writer`]: never blocked by a
//! reader, and one per stream. Nodes are created with [`create_node`], which first removes the
//! leftovers of killed processes that would hang iceoryx2 (see [`crate::leftovers`]).
//!
//! ```
//! use frictiond_contract::topic::Topic;
//! use frictiond_ipc::services::service_name;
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

use frictiond_contract::topic::{Message, Topic, EVENT_QOS};

/// Event id notified after each sensor sample and after each command
/// ([`frictiond_contract::topic::EVENT_NEW_SAMPLE`]).
pub const EVENT_NEW_SAMPLE: EventId = EventId::new(frictiond_contract::topic::EVENT_NEW_SAMPLE);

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

/// The iceoryx2 name of `frictiond/<robot>/<topic>`.
pub fn service_name(robot: &str, topic: Topic) -> Result<ServiceName, OpenServiceError> {
    ServiceName::new(&frictiond_contract::topic::service_name(robot, topic)).map_err(|_| {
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
