//! `frictionmon serve` with a real Foxglove WebSocket client (tungstenite, the protocol of
//! foxglove.sdk.v1): against frictiond and hal-sim at 3 kHz in real time, the client connects,
//! finds every topic's channel with the recording's schemas, subscribes to telemetry and decodes at
//! least 1000 messages, each equal field by field (every field of the contract's table) to the
//! Telemetry the daemon published (taken by a recorder of the test on the same shared memory).
//!
//! Build the other binaries first: `cargo build --release -p frictiond -p hal-sim`.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::collections::HashMap;
use std::net::TcpStream;
use std::time::{Duration, Instant};

use frictiond_contract::fields::{self, Field};
use frictiond_contract::topic::Topic;
use frictiond_contract::Telemetry;
use frictiond_tests::{config, unique_robot, Proc, Recorder};
use frictionmon::record::schema::schema;
use serde_json::{json, Value};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

const WANTED: usize = 1000;

/// The port `frictionmon serve --port 0` picked, from its first line.
fn port(serve: &Proc) -> u16 {
    assert!(
        serve.wait_for_log("on ws://127.0.0.1:", Duration::from_secs(20)),
        "{}",
        serve.log()
    );
    let log = serve.log();
    let at = log.find("on ws://127.0.0.1:").unwrap() + "on ws://127.0.0.1:".len();
    log[at..]
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("no port in {log}"))
}

fn connect(port: u16) -> WebSocket<MaybeTlsStream<TcpStream>> {
    let mut request = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (ws, response) = tungstenite::connect(request).unwrap();
    assert_eq!(
        response.headers()["sec-websocket-protocol"],
        "foxglove.sdk.v1"
    );
    if let MaybeTlsStream::Plain(s) = ws.get_ref() {
        s.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    }
    ws
}

/// The JSON the recording format gives `value`, a field of the contract's table: a scalar
/// field as a number, an array field as an array, a non-finite number as null.
fn json_of(field: &Field, value: &fields::Value) -> Value {
    let numbers: Vec<Value> = match value {
        fields::Value::U8(v) => v.iter().map(|x| json!(x)).collect(),
        fields::Value::U32(v) => v.iter().map(|x| json!(x)).collect(),
        fields::Value::I32(v) => v.iter().map(|x| json!(x)).collect(),
        fields::Value::U64(v) => v.iter().map(|x| json!(x)).collect(),
        fields::Value::I64(v) => v.iter().map(|x| json!(x)).collect(),
        fields::Value::F64(v) => v
            .iter()
            .map(|x| if x.is_finite() { json!(x) } else { Value::Null })
            .collect(),
        fields::Value::Table(_) => unreachable!("Telemetry has no nested struct"),
    };
    if field.len == 0 {
        numbers.into_iter().next().unwrap_or(Value::Null)
    } else {
        Value::Array(numbers)
    }
}

#[test]
fn a_foxglove_client_gets_the_telemetry_the_daemon_published() {
    let robot = unique_robot("serve");
    let cfg = config("dlr-medical.toml").display().to_string();
    let published = Recorder::<Telemetry>::start(&robot);
    let mut serve = Proc::spawn("frictionmon", &["serve", "--robot", &robot, "--port", "0"]);
    let port = port(&serve);
    let mut daemon = Proc::spawn(
        "frictiond",
        &[
            "run", "--config", &cfg, "--robot", &robot, "--timing", "sample",
        ],
    );
    let mut sim = Proc::spawn_fifo(
        "hal-sim",
        60,
        &["--config", &cfg, "--robot", &robot, "--duration", "20"],
    );

    let mut ws = connect(port);
    let mut channels: HashMap<String, Value> = HashMap::new();
    let mut subscribed = false;
    let mut received: Vec<Value> = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(60);
    while received.len() < WANTED {
        assert!(
            Instant::now() < deadline,
            "only {} telemetry messages in 60 s",
            received.len()
        );
        let msg = match ws.read() {
            Ok(m) => m,
            Err(tungstenite::Error::Io(e)) if e.kind() == std::io::ErrorKind::WouldBlock => {
                continue
            }
            Err(e) => panic!("websocket: {e}\nserve: {}", serve.log()),
        };
        match msg {
            Message::Text(t) => {
                let v: Value = serde_json::from_str(&t).unwrap();
                if v["op"] == "advertise" {
                    for c in v["channels"].as_array().unwrap() {
                        channels.insert(c["topic"].as_str().unwrap().to_string(), c.clone());
                    }
                }
            }
            Message::Binary(b) => {
                assert_eq!(b[0], 1, "opcode Message Data");
                assert_eq!(
                    u32::from_le_bytes(b[1..5].try_into().unwrap()),
                    7,
                    "our subscription"
                );
                received.push(serde_json::from_slice(&b[13..]).unwrap());
            }
            _ => {}
        }
        let telemetry = format!("frictiond/{robot}/telemetry");
        if !subscribed && channels.contains_key(&telemetry) {
            let id = channels[&telemetry]["id"].as_u64().unwrap();
            let sub = json!({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": id}]});
            ws.send(Message::text(sub.to_string())).unwrap();
            subscribed = true;
        }
    }
    let _ = ws.close(None);

    // Every stream is a channel with the recording's schema.
    for s in Topic::ALL {
        let c = &channels[&format!("frictiond/{robot}/{}", s.suffix())];
        assert_eq!(c["encoding"], "json");
        assert_eq!(c["schemaName"], s.table().type_name);
        assert_eq!(c["schemaEncoding"], "jsonschema");
        let served: Value = serde_json::from_str(c["schema"].as_str().unwrap()).unwrap();
        assert_eq!(served, schema(s), "{}", s.suffix());
    }

    // Each message is the Telemetry of its cycle, as the daemon published it.
    assert!(
        serve.interrupt(Duration::from_secs(10)).success(),
        "{}",
        serve.log()
    );
    sim.interrupt(Duration::from_secs(10));
    daemon.interrupt(Duration::from_secs(10));
    let published: HashMap<u64, Telemetry> = published
        .finish()
        .into_iter()
        .map(|t| (t.stamp_ns, t))
        .collect();
    let mut matched = 0;
    for m in &received {
        let stamp = m["stamp_ns"].as_u64().unwrap();
        let t = published
            .get(&stamp)
            .unwrap_or_else(|| panic!("served telemetry stamped {stamp} was never published"));
        // Every field of the contract's table, the ABI 9 ones (tau_f_ff, e_rest, the
        // energy_tripped, friction_drift and at_rest masks) included.
        for (field, value) in fields::values(t) {
            assert_eq!(
                m[field.name],
                json_of(field, &value),
                "{} of cycle {}",
                field.name,
                t.cycle
            );
        }
        matched += 1;
    }
    assert!(matched >= WANTED);
    let cycles: Vec<u64> = received
        .iter()
        .map(|m| m["cycle"].as_u64().unwrap())
        .collect();
    assert!(cycles.windows(2).all(|w| w[0] < w[1]), "in cycle order");
    println!(
        "foxglove client: {matched} telemetry messages (cycles {}..{}) equal to the daemon's",
        cycles[0],
        cycles[cycles.len() - 1]
    );
}
