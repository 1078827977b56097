//! The contract's services connect in any start order, over real shared memory: a bridge that
//! opens with exactly the contract's QoS meets our ports whether it starts first or last, one
//! with iceoryx2's defaults when it starts last; a service pre-created with QoS that breaks the
//! contract (two writers on a control stream, no safe overflow) is refused, naming the field.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::sync::atomic::{AtomicU32, Ordering};

use frictiond_contract::topic::{Message, Topic, EVENT_QOS};
use frictiond_contract::{SensorSample, TorqueCommand};
use frictiond_ipc::services::{open_event, open_publish_subscribe, service_name, EVENT_NEW_SAMPLE};
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

/// An iceoryx2 namespace of its own, so tests run in parallel; on drop it removes what
/// iceoryx2 keeps on purpose (the persistent node-counter segment), leaving nothing behind.
struct Isolated {
    config: Config,
    prefix: String,
}

impl Isolated {
    fn new() -> Self {
        static N: AtomicU32 = AtomicU32::new(0);
        let prefix = format!(
            "fdso{}_{}_",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        );
        let mut config = Config::default();
        config.global.prefix = FileName::new(prefix.as_bytes()).unwrap();
        Self { config, prefix }
    }
}

impl Drop for Isolated {
    fn drop(&mut self) {
        for e in std::fs::read_dir("/dev/shm")
            .into_iter()
            .flatten()
            .flatten()
        {
            if e.file_name().to_string_lossy().starts_with(&self.prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

fn node(config: &Config) -> Node<ipc::Service> {
    NodeBuilder::new()
        .config(config)
        .create::<ipc::Service>()
        .unwrap()
}

/// How the "vendor bridge" opens its side.
#[derive(Clone, Copy, Debug)]
enum BridgeQos {
    Defaults,
    Contract,
}

fn bridge_open<M: Message>(
    n: &Node<ipc::Service>,
    robot: &str,
    qos: BridgeQos,
) -> iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, M, ()> {
    let name = service_name(robot, M::TOPIC).unwrap();
    let b = n.service_builder(&name).publish_subscribe::<M>();
    let b = match qos {
        BridgeQos::Defaults => b,
        BridgeQos::Contract => {
            let q = M::TOPIC.qos();
            b.history_size(q.history_size)
                .subscriber_max_buffer_size(q.subscriber_max_buffer_size)
                .subscriber_max_borrowed_samples(q.subscriber_max_borrowed_samples)
                .max_publishers(q.max_publishers)
                .max_subscribers(q.max_subscribers)
                .max_nodes(q.max_nodes)
                .enable_safe_overflow(q.enable_safe_overflow)
        }
    };
    b.open_or_create().expect("bridge opens the service")
}

fn exchange(bridge_first: bool, qos: BridgeQos) {
    let iso = Isolated::new();
    let robot = "order";
    let (ours, theirs) = (node(&iso.config), node(&iso.config));
    let (sensor_ours, sensor_theirs) = if bridge_first {
        let t = bridge_open::<SensorSample>(&theirs, robot, qos);
        (
            open_publish_subscribe::<SensorSample>(&ours, robot).unwrap(),
            t,
        )
    } else {
        let o = open_publish_subscribe::<SensorSample>(&ours, robot).unwrap();
        (o, bridge_open::<SensorSample>(&theirs, robot, qos))
    };
    let command_ours = open_publish_subscribe::<TorqueCommand>(&ours, robot).unwrap();
    let command_theirs = bridge_open::<TorqueCommand>(&theirs, robot, qos);

    // Bridge -> daemon, with the event the daemon waits on.
    let event_ours = open_event(&ours, robot, Topic::Sensor).unwrap();
    let listener = event_ours.listener_builder().create().unwrap();
    let notifier = theirs
        .service_builder(&service_name(robot, Topic::Sensor).unwrap())
        .event()
        .open_or_create()
        .unwrap()
        .notifier_builder()
        .create()
        .unwrap();
    let sub = sensor_ours
        .subscriber_builder()
        .buffer_size(1)
        .create()
        .unwrap();
    let publisher = sensor_theirs.publisher_builder().create().unwrap();
    for seq in 1..=3u64 {
        let mut s = SensorSample::zeroed();
        s.seq = seq;
        s.n_joints = 7;
        publisher.send_copy(s).unwrap();
    }
    notifier
        .notify_with_custom_event_id(EVENT_NEW_SAMPLE)
        .unwrap();
    let mut ids = Vec::new();
    listener
        .timed_wait(|a| ids.push(a.id), core::time::Duration::from_secs(1))
        .unwrap();
    assert_eq!(ids, [EVENT_NEW_SAMPLE]);
    let got = sub.receive().unwrap().expect("a sample arrived");
    assert_eq!(
        got.seq, 3,
        "newest sample with buffer 1 ({bridge_first}, {qos:?})"
    );
    assert!(sub.receive().unwrap().is_none());

    // Daemon -> bridge.
    let cmd_pub = command_ours.publisher_builder().create().unwrap();
    let cmd_sub = command_theirs.subscriber_builder().create().unwrap();
    let mut c = TorqueCommand::zeroed();
    c.seq = 3;
    c.u_m[6] = 1.5;
    cmd_pub.send_copy(c).unwrap();
    let got = cmd_sub.receive().unwrap().expect("a command arrived");
    assert_eq!(*got, c);
}

#[test]
fn a_service_that_breaks_the_contract_is_refused_naming_the_field() {
    let iso = Isolated::new();
    let (ours, theirs) = (node(&iso.config), node(&iso.config));
    // iceoryx2's defaults allow two publishers: a second bridge could write the stream.
    let _sensor = bridge_open::<SensorSample>(&theirs, "defaults", BridgeQos::Defaults);
    let e = open_publish_subscribe::<SensorSample>(&ours, "defaults").unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("frictiond/defaults/sensor") && msg.contains("max_publishers = 2"),
        "{msg}"
    );
    // Without safe overflow a reader that stops reading blocks the writer.
    let name = service_name("blocking", Topic::Command).unwrap();
    let _command = theirs
        .service_builder(&name)
        .publish_subscribe::<TorqueCommand>()
        .max_publishers(1)
        .enable_safe_overflow(false)
        .create()
        .unwrap();
    let msg = open_publish_subscribe::<TorqueCommand>(&ours, "blocking")
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("frictiond/blocking/command") && msg.contains("enable_safe_overflow = false"),
        "{msg}"
    );
}

#[test]
fn bridge_with_defaults_last() {
    exchange(false, BridgeQos::Defaults);
}

#[test]
fn bridge_with_contract_qos_first() {
    exchange(true, BridgeQos::Contract);
}

#[test]
fn bridge_with_contract_qos_last() {
    exchange(false, BridgeQos::Contract);
}

#[test]
fn created_services_carry_the_contract_qos_and_serve_late_joiners() {
    let iso = Isolated::new();
    let n = node(&iso.config);
    let f = open_publish_subscribe::<SensorSample>(&n, "qos").unwrap();
    let sc = f.static_config();
    let q = Topic::Sensor.qos();
    assert_eq!(sc.history_size(), q.history_size);
    assert_eq!(
        sc.subscriber_max_buffer_size(),
        q.subscriber_max_buffer_size
    );
    assert_eq!(sc.max_publishers(), q.max_publishers);
    assert_eq!(sc.max_subscribers(), q.max_subscribers);
    assert_eq!(sc.has_safe_overflow(), q.enable_safe_overflow);
    let ev = open_event(&n, "qos", Topic::Sensor).unwrap();
    assert_eq!(ev.static_config().max_listeners(), EVENT_QOS.max_listeners);
    assert_eq!(ev.static_config().max_notifiers(), EVENT_QOS.max_notifiers);
    assert!(
        open_event(&n, "qos", Topic::Telemetry).is_err(),
        "telemetry has no event"
    );

    let publisher = f.publisher_builder().create().unwrap();
    let mut s = SensorSample::zeroed();
    s.seq = 42;
    publisher.send_copy(s).unwrap();
    let late = f.subscriber_builder().buffer_size(1).create().unwrap();
    publisher.update_connections().unwrap();
    assert_eq!(
        late.receive().unwrap().map(|s| s.seq),
        Some(42),
        "history 1"
    );
}
