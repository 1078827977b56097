//! The daemon's iceoryx2 ports: the sensor and setpoint subscribers, the command, telemetry
//! and stats publishers, the two events, and the failure counters of the loop. Every call here
//! is allocation-free after the ports are open, except connecting new peers (counted apart by
//! [`crate::loop_alloc::port_update`]).

use std::time::Duration;

use frictiond_shared::contract::{LoopStats, SensorSample, Setpoint, Telemetry, TorqueCommand};
use frictiond_shared::services::{
    create_node, create_writer, open_event, open_publish_subscribe, Topic, EVENT_NEW_SAMPLE,
    REALTIME_SUBSCRIBER_BUFFER,
};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use crate::loop_alloc;
use crate::run::RunError;

type Sub<T> = Subscriber<ipc::Service, T, ()>;
type Pub<T> = Publisher<ipc::Service, T, ()>;

/// iceoryx2 failures on the loop, counted into `LoopStats` (never logged on the loop).
#[derive(Debug, Default, Clone, Copy)]
pub struct IpcErrors {
    /// Failed receives.
    pub receive: u64,
    /// Failed loans, sends and notifications.
    pub send: u64,
    /// Failed connection updates.
    pub connect: u64,
}

/// The daemon's iceoryx2 ports of one robot.
pub struct Ports {
    sensor: Sub<SensorSample>,
    sensor_event: Listener<ipc::Service>,
    setpoint: Sub<Setpoint>,
    command: Pub<TorqueCommand>,
    command_event: Notifier<ipc::Service>,
    telemetry: Pub<Telemetry>,
    stats: Pub<LoopStats>,
    errors: core::cell::Cell<IpcErrors>,
    // Last: ports must drop before their node.
    _node: Node<ipc::Service>,
}

fn port<T, E>(name: &'static str, r: Result<T, E>) -> Result<T, RunError>
where
    E: std::error::Error + Send + Sync + 'static,
{
    r.map_err(|e| RunError::Port {
        port: name,
        source: Box::new(e),
    })
}

/// Creates the node (after the leftover sweep), cleans dead nodes and opens every port;
/// returns the ports and how many dead nodes were cleaned.
pub fn open_ports(robot: &str) -> Result<(Ports, u64), RunError> {
    let node = create_node("frictiond")?;
    // Resources of dead processes (a killed daemon or bridge) are removed before use.
    let cleaned = node.try_cleanup_dead_nodes().cleanups;
    let sensor = open_publish_subscribe::<SensorSample>(&node, robot)?;
    let setpoint = open_publish_subscribe::<Setpoint>(&node, robot)?;
    let command = open_publish_subscribe::<TorqueCommand>(&node, robot)?;
    let telemetry = open_publish_subscribe::<Telemetry>(&node, robot)?;
    let stats = open_publish_subscribe::<LoopStats>(&node, robot)?;
    let sensor_event = open_event(&node, robot, Topic::Sensor)?;
    let command_event = open_event(&node, robot, Topic::Command)?;
    let ports = Ports {
        sensor: port(
            "sensor subscriber",
            sensor
                .subscriber_builder()
                .buffer_size(REALTIME_SUBSCRIBER_BUFFER)
                .create(),
        )?,
        sensor_event: port("sensor listener", sensor_event.listener_builder().create())?,
        setpoint: port(
            "setpoint subscriber",
            setpoint
                .subscriber_builder()
                .buffer_size(REALTIME_SUBSCRIBER_BUFFER)
                .create(),
        )?,
        command: create_writer(&node, &command)?,
        command_event: port(
            "command notifier",
            command_event
                .notifier_builder()
                .default_event_id(EVENT_NEW_SAMPLE)
                .create(),
        )?,
        telemetry: create_writer(&node, &telemetry)?,
        stats: create_writer(&node, &stats)?,
        errors: Default::default(),
        _node: node,
    };
    Ok((ports, cleaned))
}

impl Ports {
    fn count(&self, f: impl FnOnce(&mut IpcErrors)) {
        let mut e = self.errors.get();
        f(&mut e);
        self.errors.set(e);
    }

    /// Connects ports that appeared since the last cycle; iceoryx2 allocates doing so, which is
    /// counted apart. A failure (a peer that is gone or half-registered) is counted; the next
    /// cycle retries.
    pub fn update_connections(&self) {
        let failed = loop_alloc::port_update(|| {
            [
                self.sensor.update_connections().is_err(),
                self.setpoint.update_connections().is_err(),
                self.command.update_connections().is_err(),
                self.command_event.update_connections().is_err(),
                self.telemetry.update_connections().is_err(),
                self.stats.update_connections().is_err(),
            ]
            .iter()
            .filter(|f| **f)
            .count() as u64
        });
        self.count(|e| e.connect += failed);
    }

    /// The newest sensor sample with the id of the publisher that sent it.
    pub fn newest_sample(&self) -> Option<(SensorSample, u128)> {
        let mut newest = None;
        loop {
            match self.sensor.receive() {
                Ok(Some(s)) => newest = Some((*s.payload(), s.header().publisher_id().value())),
                Ok(None) => return newest,
                Err(_) => {
                    self.count(|e| e.receive += 1);
                    return newest;
                }
            }
        }
    }

    /// The newest setpoint, if one came.
    pub fn newest_setpoint(&self) -> Option<Setpoint> {
        let mut newest = None;
        loop {
            match self.setpoint.receive() {
                Ok(Some(s)) => newest = Some(*s.payload()),
                Ok(None) => return newest,
                Err(_) => {
                    self.count(|e| e.receive += 1);
                    return newest;
                }
            }
        }
    }

    /// Publishes in place (loan, write, send); a refusal is counted and returns false.
    /// Connects `port` to peers that appeared since the last update, with the allocations counted
    /// apart. Sends and notifies connect new peers themselves: done first, they find nothing to do,
    /// so a peer that appears between the cycle's update and its sends is no loop allocation.
    fn connect(&self, port: &impl UpdateConnections) {
        if loop_alloc::port_update(|| port.update_connections()).is_err() {
            self.count(|e| e.connect += 1);
        }
    }

    fn publish<T: core::fmt::Debug + ZeroCopySend + Copy>(&self, p: &Pub<T>, value: &T) -> bool {
        self.connect(p);
        let ok = match p.loan_uninit() {
            Ok(s) => s.write_payload(*value).send().is_ok(),
            Err(_) => false,
        };
        if !ok {
            self.count(|e| e.send += 1);
        }
        ok
    }

    /// Publishes a command and raises its event; false if the command did not go out.
    pub fn publish_command(&self, cmd: &TorqueCommand) -> bool {
        let ok = self.publish(&self.command, cmd);
        self.connect(&self.command_event);
        if self.command_event.notify().is_err() {
            self.count(|e| e.send += 1);
        }
        ok
    }

    /// Publishes a cycle's telemetry (a refusal is counted).
    pub fn publish_telemetry(&self, tel: &Telemetry) {
        self.publish(&self.telemetry, tel);
    }

    /// Publishes the loop statistics (a refusal is counted).
    pub fn publish_stats(&self, stats: &LoopStats) {
        self.publish(&self.stats, stats);
    }

    /// The failures counted so far.
    pub fn errors(&self) -> IpcErrors {
        self.errors.get()
    }

    /// Waits up to `timeout` for the sensor event; true if one came.
    pub fn wait_sensor_event(&self, timeout: Duration) -> bool {
        let mut got = false;
        let _ = self.sensor_event.timed_wait(|_| got = true, timeout);
        got
    }

    /// Drops pending sensor events (after a sample was taken by polling).
    pub fn clear_sensor_events(&self) {
        let _ = self.sensor_event.try_wait(|_| {});
    }
}
