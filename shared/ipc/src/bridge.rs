//! The bridge side of the contract: the four ports every hardware bridge opens (docs/CONTRACT.md).
//!
//! A bridge is the one writer of `SensorSample` and raises the sensor event after each sample;
//! it reads `TorqueCommand` and waits on the command event. [`BridgePorts`] opens them with the
//! contract's QoS through [`crate::services`], in any start order with frictiond. hal-sim uses it
//! (adding its `SimTruth` writer), and so does the C bridge SDK (`sdk/`). The other side of the
//! same services is [`crate::controller::ControllerPorts`].
//!
//! ```no_run
//! use frictiond_ipc::bridge::{BridgePorts, WaitEnd, LOCKSTEP_COMMAND_BUFFER};
//! use frictiond_contract::SensorSample;
//! use frictiond_ipc::services::create_node;
//! let node = create_node("my-bridge")?;
//! let ports = BridgePorts::open(&node, "sim", LOCKSTEP_COMMAND_BUFFER)?;
//! let sample = SensorSample { seq: 1, ..SensorSample::default() };
//! ports.publish(&sample)?;
//! if ports.wait_command(std::time::Duration::from_secs(1))? == WaitEnd::Event {
//!     while let Some(command) = ports.next_command()? {
//!         println!("command for seq {}", command.seq);
//!     }
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use core::time::Duration;

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use frictiond_contract::topic::Topic;
use frictiond_contract::{SensorSample, TorqueCommand};

use crate::port::{port, PortError};
use crate::services::{create_writer, open_event, open_publish_subscribe, EVENT_NEW_SAMPLE};

/// Command buffer of a lockstep bridge: the controller answers every sample, so a short queue
/// never overflows, and none is lost while the bridge steps.
pub const LOCKSTEP_COMMAND_BUFFER: usize = 16;

/// A bridge's ports for one robot: sensor writer and notifier, command reader and listener.
///
/// Like every iceoryx2 `ipc` port they belong to the thread that opened them.
pub struct BridgePorts {
    sensor: Publisher<ipc::Service, SensorSample, ()>,
    sensor_event: Notifier<ipc::Service>,
    command: Subscriber<ipc::Service, TorqueCommand, ()>,
    command_event: Listener<ipc::Service>,
}

impl BridgePorts {
    /// Opens robot `robot`'s bridge ports on `node`; the command reader queues
    /// `command_buffer` commands (1 for a real-time bridge that wants the newest,
    /// [`LOCKSTEP_COMMAND_BUFFER`] for one that answers every sample).
    pub fn open(
        node: &Node<ipc::Service>,
        robot: &str,
        command_buffer: usize,
    ) -> Result<Self, PortError> {
        let sensor = open_publish_subscribe::<SensorSample>(node, robot)?;
        let command = open_publish_subscribe::<TorqueCommand>(node, robot)?;
        let sensor_event = open_event(node, robot, Topic::Sensor)?;
        let command_event = open_event(node, robot, Topic::Command)?;
        Ok(Self {
            sensor: create_writer(node, &sensor)?,
            sensor_event: port(
                "sensor notifier",
                sensor_event
                    .notifier_builder()
                    .default_event_id(EVENT_NEW_SAMPLE)
                    .create(),
            )?,
            command: port(
                "command subscriber",
                command
                    .subscriber_builder()
                    .buffer_size(command_buffer)
                    .create(),
            )?,
            command_event: port(
                "command listener",
                command_event.listener_builder().create(),
            )?,
        })
    }

    /// Publishes `sample` and raises the sensor event.
    pub fn publish(&self, sample: &SensorSample) -> Result<(), PortError> {
        port("sensor send", self.sensor.send_copy(*sample))?;
        self.notify()
    }

    /// Raises the sensor event (again).
    pub fn notify(&self) -> Result<(), PortError> {
        port(
            "sensor notify",
            self.sensor_event
                .notify_with_custom_event_id(EVENT_NEW_SAMPLE),
        )?;
        Ok(())
    }

    /// The next queued command, copied out (every bit pattern is a valid `TorqueCommand`).
    pub fn next_command(&self) -> Result<Option<TorqueCommand>, PortError> {
        Ok(port("command receive", self.command.receive())?.map(|s| *s.payload()))
    }

    /// Delivers the history (the pending sample) to readers that joined since the last send.
    pub fn update_connections(&self) -> Result<(), PortError> {
        port("sensor connections", self.sensor.update_connections())
    }

    /// Blocks on the command event for at most `timeout`.
    pub fn wait_command(&self, timeout: Duration) -> Result<WaitEnd, PortError> {
        match self.command_event.timed_wait(|_| {}, timeout) {
            Ok(0) => Ok(WaitEnd::Timeout),
            Ok(_) => Ok(WaitEnd::Event),
            Err(ListenerWaitError::InterruptSignal) => Ok(WaitEnd::Signal),
            Err(e) => port("command wait", Err(e)),
        }
    }
}

/// How [`BridgePorts::wait_command`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitEnd {
    /// The command event was raised.
    Event,
    /// The timeout passed.
    Timeout,
    /// A signal interrupted the wait.
    Signal,
}
