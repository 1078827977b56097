//! The controller side of the contract: the ports frictiond opens for one robot
//! (docs/CONTRACT.md), beside [`crate::bridge::BridgePorts`] of the other side.
//!
//! It reads `SensorSample` (newest only, by default) and `Setpoint`, waits on the sensor event,
//! and is the one writer of `TorqueCommand` (raising the command event after each) and of the
//! daemon's own streams (`Telemetry`, `LoopStats`, `Keyframe`, `DaemonConfig`). After the ports are open every call is allocation-free, except
//! connecting peers that appeared since the last call: iceoryx2 allocates doing so, and the
//! owner can count those allocations apart by handing in a connect scope
//! ([`ControllerPortsBuilder::connect_scope`]; frictiond's allocator counts them as
//! `port_allocations`). Failures on the loop are counted ([`IpcErrors`]), never logged.
//!
//! ```no_run
//! use frictiond_contract::TorqueCommand;
//! use frictiond_ipc::controller::ControllerPorts;
//! use frictiond_ipc::services::create_node;
//! let node = create_node("my-controller")?;
//! let ports = ControllerPorts::builder().open(&node, "sim")?;
//! if let Some((sample, _publisher)) = ports.newest_sample() {
//!     let command = TorqueCommand { seq: sample.seq, ..TorqueCommand::zeroed() };
//!     assert!(ports.publish_command(&command));
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use core::cell::Cell;
use core::time::Duration;

use frictiond_contract::topic::{Topic, REALTIME_SUBSCRIBER_BUFFER};
use frictiond_contract::{
    DaemonConfig, Keyframe, Load, LoopStats, SensorSample, Setpoint, Telemetry, TorqueCommand,
};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use crate::port::{port, PortError};
use crate::services::{create_writer, open_event, open_publish_subscribe, EVENT_NEW_SAMPLE};

type Sub<T> = Subscriber<ipc::Service, T, ()>;
type Pub<T> = Publisher<ipc::Service, T, ()>;

/// Runs iceoryx2's connection updates (which allocate) inside a scope of the owner's choosing.
pub type ConnectScope = fn(&mut dyn FnMut());

fn unscoped(f: &mut dyn FnMut()) {
    f()
}

/// iceoryx2 failures of the ports, counted (never logged).
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct IpcErrors {
    /// Failed receives (sensor, setpoint, load).
    pub receive: u64,
    /// Failed loans, sends and notifications (command, telemetry, stats).
    pub send: u64,
    /// Failed connection updates.
    pub connect: u64,
    /// Failed waits on, or takes of, the sensor event, and sleeps the kernel refused.
    pub wait: u64,
}

/// Options of [`ControllerPorts`].
#[derive(Debug, Clone, Copy)]
pub struct ControllerPortsBuilder {
    sensor_buffer: usize,
    connect_scope: ConnectScope,
}

impl Default for ControllerPortsBuilder {
    fn default() -> Self {
        Self {
            sensor_buffer: REALTIME_SUBSCRIBER_BUFFER,
            connect_scope: unscoped,
        }
    }
}

impl ControllerPortsBuilder {
    /// Samples the sensor reader queues: 1 (the default) keeps only the newest, as a real-time
    /// controller wants; a test that checks every sample asks for more.
    pub fn sensor_buffer(mut self, samples: usize) -> Self {
        self.sensor_buffer = samples;
        self
    }

    /// Every connection update runs inside `scope`.
    pub fn connect_scope(mut self, scope: ConnectScope) -> Self {
        self.connect_scope = scope;
        self
    }

    /// Opens robot `robot`'s controller ports on `node`, in any start order with the bridge.
    pub fn open(
        self,
        node: &Node<ipc::Service>,
        robot: &str,
    ) -> Result<ControllerPorts, PortError> {
        let sensor = open_publish_subscribe::<SensorSample>(node, robot)?;
        let setpoint = open_publish_subscribe::<Setpoint>(node, robot)?;
        let load = open_publish_subscribe::<Load>(node, robot)?;
        let command = open_publish_subscribe::<TorqueCommand>(node, robot)?;
        let telemetry = open_publish_subscribe::<Telemetry>(node, robot)?;
        let stats = open_publish_subscribe::<LoopStats>(node, robot)?;
        let keyframe = open_publish_subscribe::<Keyframe>(node, robot)?;
        let config = open_publish_subscribe::<DaemonConfig>(node, robot)?;
        let sensor_event = open_event(node, robot, Topic::Sensor)?;
        let command_event = open_event(node, robot, Topic::Command)?;
        Ok(ControllerPorts {
            sensor: port(
                "sensor subscriber",
                sensor
                    .subscriber_builder()
                    .buffer_size(self.sensor_buffer)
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
            load: port(
                "load subscriber",
                load.subscriber_builder()
                    .buffer_size(REALTIME_SUBSCRIBER_BUFFER)
                    .create(),
            )?,
            command: create_writer(node, &command)?,
            command_event: port(
                "command notifier",
                command_event
                    .notifier_builder()
                    .default_event_id(EVENT_NEW_SAMPLE)
                    .create(),
            )?,
            telemetry: create_writer(node, &telemetry)?,
            stats: create_writer(node, &stats)?,
            keyframe: create_writer(node, &keyframe)?,
            config: create_writer(node, &config)?,
            errors: Cell::default(),
            connect_scope: self.connect_scope,
        })
    }
}

/// A controller's ports for one robot. Like every iceoryx2 `ipc` port they belong to the thread
/// that opened them.
pub struct ControllerPorts {
    sensor: Sub<SensorSample>,
    sensor_event: Listener<ipc::Service>,
    setpoint: Sub<Setpoint>,
    load: Sub<Load>,
    command: Pub<TorqueCommand>,
    command_event: Notifier<ipc::Service>,
    telemetry: Pub<Telemetry>,
    stats: Pub<LoopStats>,
    keyframe: Pub<Keyframe>,
    config: Pub<DaemonConfig>,
    errors: Cell<IpcErrors>,
    connect_scope: ConnectScope,
}

impl ControllerPorts {
    /// The options, to [`ControllerPortsBuilder::open`] the ports.
    pub fn builder() -> ControllerPortsBuilder {
        ControllerPortsBuilder::default()
    }

    fn count(&self, f: impl FnOnce(&mut IpcErrors)) {
        let mut e = self.errors.get();
        f(&mut e);
        self.errors.set(e);
    }

    /// `update` inside the connect scope; a failure is counted.
    fn connect_with(&self, update: &mut dyn FnMut() -> u64) {
        let mut failed = 0;
        (self.connect_scope)(&mut || failed = update());
        self.count(|e| e.connect += failed);
    }

    /// Connects ports that appeared since the last call. A failure (a peer that is gone or
    /// half-registered) is counted; the next call retries.
    pub fn update_connections(&self) {
        self.connect_with(&mut || {
            [
                self.sensor.update_connections().is_err(),
                self.setpoint.update_connections().is_err(),
                self.load.update_connections().is_err(),
                self.command.update_connections().is_err(),
                self.command_event.update_connections().is_err(),
                self.telemetry.update_connections().is_err(),
                self.stats.update_connections().is_err(),
                self.keyframe.update_connections().is_err(),
                self.config.update_connections().is_err(),
            ]
            .iter()
            .filter(|f| **f)
            .count() as u64
        });
    }

    /// Connects `port` to peers that appeared since the last update. Sends and notifies connect
    /// new peers themselves: done first, they find nothing to do, so a peer that appears between
    /// the cycle's update and its sends costs no allocation outside the scope.
    fn connect(&self, port: &impl UpdateConnections) {
        self.connect_with(&mut || u64::from(port.update_connections().is_err()));
    }

    /// The oldest queued sensor sample with the id of the publisher that sent it (a failed
    /// receive is counted and reads as none).
    pub fn next_sample(&self) -> Option<(SensorSample, u128)> {
        match self.sensor.receive() {
            Ok(s) => s.map(|s| (*s.payload(), s.header().publisher_id().value())),
            Err(_) => {
                self.count(|e| e.receive += 1);
                None
            }
        }
    }

    /// The newest sensor sample with the id of the publisher that sent it.
    pub fn newest_sample(&self) -> Option<(SensorSample, u128)> {
        let mut newest = None;
        while let Some(s) = self.next_sample() {
            newest = Some(s);
        }
        newest
    }

    /// The newest setpoint, if one came.
    pub fn newest_setpoint(&self) -> Option<Setpoint> {
        self.newest(&self.setpoint)
    }

    /// The newest load, if one came.
    pub fn newest_load(&self) -> Option<Load> {
        self.newest(&self.load)
    }

    /// The newest sample of `sub`, if one came; a failed receive is counted.
    fn newest<T: core::fmt::Debug + ZeroCopySend + Copy>(&self, sub: &Sub<T>) -> Option<T> {
        let mut newest = None;
        loop {
            match sub.receive() {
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
    pub fn publish_telemetry(&self, tel: &Telemetry) -> bool {
        self.publish(&self.telemetry, tel)
    }

    /// Publishes the loop statistics (a refusal is counted).
    pub fn publish_stats(&self, stats: &LoopStats) -> bool {
        self.publish(&self.stats, stats)
    }

    /// Publishes a keyframe of the loop's state (a refusal is counted).
    pub fn publish_keyframe(&self, kf: &Keyframe) -> bool {
        self.publish(&self.keyframe, kf)
    }

    /// Publishes the effective configuration; it stays for readers that come later (history 1).
    pub fn publish_config(&self, config: &DaemonConfig) -> bool {
        self.publish(&self.config, config)
    }

    /// The failures counted so far.
    pub fn errors(&self) -> IpcErrors {
        self.errors.get()
    }

    /// Waits up to `timeout` for the sensor event; true if one came. A failed wait is counted.
    pub fn wait_sensor_event(&self, timeout: Duration) -> bool {
        let mut got = false;
        if self
            .sensor_event
            .timed_wait(|_| got = true, timeout)
            .is_err()
        {
            self.count(|e| e.wait += 1);
        }
        got
    }

    /// Counts a failed wait of the owner's own (a refused sleep of the loop).
    pub fn count_wait_error(&self) {
        self.count(|e| e.wait += 1);
    }

    /// Drops pending sensor events (after a sample was taken by polling). A failure is counted.
    pub fn clear_sensor_events(&self) {
        if self.sensor_event.try_wait(|_| {}).is_err() {
            self.count(|e| e.wait += 1);
        }
    }
}
