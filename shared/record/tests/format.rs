//! The recording format: every encoded payload is valid JSON that its channel's JSON Schema
//! accepts (checked by a small validator of the schema text itself), every field has a
//! description with a unit where it has one, and an MCAP file written in memory reads back with
//! the mcap crate: channels, schemas, encodings, counts, sequences and times.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::collections::BTreeMap;
use std::io::Cursor;

use frictiond_contract::fields::{Elem, Fields, Table, ValueMut};
use frictiond_contract::histogram::record;
use frictiond_contract::topic::Topic;
use frictiond_contract::{
    Ack, DaemonConfig, Keyframe, Load, LoopStats, SensorSample, Setpoint, SimTruth, Telemetry,
    TorqueCommand, HIST_BUCKETS,
};
use frictiond_record::compare::first_difference;
use frictiond_record::decode::decode;
use frictiond_record::encode::{encode, encode_stats};
use frictiond_record::read::Recording;
use frictiond_record::schema::schema;
use frictiond_record::{log_time, Encoder, McapRecorder, Payload, Received, CLOCK_MATCH_NS};
use serde_json::Value;

/// Validates `v` against the subset of JSON Schema our schemas use.
fn validate(schema: &Value, v: &Value, path: &str) -> Result<(), String> {
    let types: Vec<&str> = match &schema["type"] {
        Value::String(t) => vec![t.as_str()],
        Value::Array(ts) => ts.iter().filter_map(Value::as_str).collect(),
        other => return Err(format!("{path}: schema without type: {other}")),
    };
    let ok = types.iter().any(|t| match *t {
        "null" => v.is_null(),
        "integer" => v.is_i64() || v.is_u64(),
        "number" => v.is_number(),
        "string" => v.is_string(),
        "array" => v.is_array(),
        "object" => v.is_object(),
        "boolean" => v.is_boolean(),
        _ => false,
    });
    if !ok {
        return Err(format!("{path}: {v} is not {types:?}"));
    }
    if v.is_null() {
        return Ok(());
    }
    if let Some(min) = schema.get("minimum") {
        let (x, m) = (v.as_f64().unwrap(), min.as_f64().unwrap());
        if x < m {
            return Err(format!("{path}: {v} below {min}"));
        }
        if let (Some(x), Some(m)) = (v.as_i64(), min.as_i64()) {
            if x < m {
                return Err(format!("{path}: {v} below {min}"));
            }
        }
    }
    if let Some(max) = schema.get("maximum") {
        if let (Some(x), Some(m)) = (v.as_u64(), max.as_u64()) {
            if x > m {
                return Err(format!("{path}: {v} above {max}"));
            }
        }
    }
    if let Some(items) = v.as_array() {
        let n = items.len() as u64;
        if schema
            .get("minItems")
            .and_then(Value::as_u64)
            .is_some_and(|m| n < m)
            || schema
                .get("maxItems")
                .and_then(Value::as_u64)
                .is_some_and(|m| n > m)
        {
            return Err(format!("{path}: {n} items"));
        }
        for (i, item) in items.iter().enumerate() {
            validate(&schema["items"], item, &format!("{path}[{i}]"))?;
        }
    }
    if let Some(obj) = v.as_object() {
        let props = schema["properties"]
            .as_object()
            .ok_or(format!("{path}: no properties"))?;
        for req in schema["required"].as_array().into_iter().flatten() {
            let k = req.as_str().unwrap();
            if !obj.contains_key(k) {
                return Err(format!("{path}: missing {k}"));
            }
        }
        for (k, val) in obj {
            match props.get(k) {
                Some(p) => validate(p, val, &format!("{path}.{k}"))?,
                None if schema["additionalProperties"] == Value::Bool(false) => {
                    return Err(format!("{path}: unexpected {k}"))
                }
                None => {}
            }
        }
    }
    Ok(())
}

fn sensor() -> SensorSample {
    let mut s = SensorSample::zeroed();
    s.n_joints = 7;
    s.seq = u64::MAX;
    s.stamp_ns = 123_456_789;
    s.theta_m = [0.1, -0.2, 1e-300, f64::NAN, f64::INFINITY, -3.5, 6.0];
    s.tau = [1.0; 7];
    s.status = u32::MAX;
    s
}

fn command() -> TorqueCommand {
    let mut c = TorqueCommand::zeroed();
    c.n_joints = 7;
    c.seq = 5;
    c.u_m = [1.5, -2.5, 0.0, f64::NEG_INFINITY, 1e300, 2.0, 3.0];
    c.mode = 1;
    c.fault = 0b11;
    c
}

fn telemetry() -> Telemetry {
    let mut t = Telemetry::zeroed();
    t.n_joints = 7;
    t.seq = 9;
    t.cycle = 8;
    t.wake_latency_ns = -12;
    t.compute_ns = i64::MAX;
    t.sample_age_ns = i64::MIN;
    t.e_fric = [0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007];
    t.rho[3] = f64::NAN;
    t
}

fn stats(seq: u64, cycles: u64) -> LoopStats {
    let mut s = LoopStats::zeroed();
    s.n_joints = 7;
    s.seq = seq;
    s.stamp_ns = 1_000_000_000 + seq * 50_000_000;
    s.start_ns = 1_000_000_000;
    s.cycles = cycles;
    s.rt_cpu = -1;
    s.rt_priority = i32::MIN;
    s.rejected = [1, 2, 3, 4, 5, 6, 7, 8];
    s.state = 77;
    for c in 0..cycles {
        record(&mut s.wake_latency, (c % 100) as i64 * 1000);
        record(&mut s.compute, 5000);
    }
    record(&mut s.sample_age, -5);
    s
}

fn truth() -> SimTruth {
    let mut t = SimTruth::zeroed();
    t.n_joints = 7;
    t.q[0] = 0.5;
    t.friction_state[6] = f64::NAN;
    t.stuck = 0b1010;
    t
}

fn setpoint() -> Setpoint {
    let mut s = Setpoint::zeroed();
    s.n_joints = 7;
    s.seq = 3;
    s.q_d[1] = -0.5;
    s.valid_for_ns = 1_000_000;
    s
}

fn load() -> Load {
    let mut l = Load::zeroed();
    l.n_joints = 7;
    l.seq = 2;
    l.mass = 2.0;
    l.com = [0.0, 0.01, 0.05];
    l.inertia[2] = 1e-3;
    l
}

fn encoded(stream: Topic) -> Vec<String> {
    let mut out = Vec::new();
    let mut one = |f: &dyn Fn(&mut String)| {
        let mut s = String::new();
        f(&mut s);
        out.push(s);
    };
    match stream {
        Topic::Sensor => {
            one(&|s| s.push_str(Encoder::default().encode(&Payload::Sensor(sensor()), Some(5))))
        }
        Topic::Command => one(&|s| encode(s, &command())),
        Topic::Telemetry => {
            one(&|s| s.push_str(Encoder::default().encode(&Payload::Telemetry(telemetry()), None)))
        }
        Topic::Stats => {
            one(&|s| encode_stats(s, &stats(1, 100), None));
            one(&|s| encode_stats(s, &stats(2, 300), Some(&stats(1, 100))));
        }
        Topic::Setpoint => one(&|s| encode(s, &setpoint())),
        Topic::SimTruth => one(&|s| encode(s, &truth())),
        Topic::Keyframe => one(&|s| encode(s, &keyframe())),
        Topic::Config => one(&|s| encode(s, &config("[robot]\nname = \"x\"\n"))),
        Topic::Load => one(&|s| encode(s, &load())),
        Topic::Ack => one(&|s| {
            encode(
                s,
                &Ack {
                    seq: 3,
                    stamp_ns: 9,
                    ..Ack::zeroed()
                },
            )
        }),
    }
    out
}

fn keyframe() -> Keyframe {
    let mut k = Keyframe::zeroed();
    k.run_id = 77;
    k.cycle = 1200;
    k.words = 3;
    k.state[..3].copy_from_slice(&[u64::MAX, 0, 1]);
    k
}

fn config(text: &str) -> DaemonConfig {
    let mut c = DaemonConfig::zeroed();
    c.run_id = 77;
    c.text[..text.len()].copy_from_slice(text.as_bytes());
    c
}

#[test]
fn every_message_is_valid_json_accepted_by_its_schema() {
    for stream in Topic::ALL {
        let sch = schema(stream);
        assert_eq!(sch["title"], stream.table().type_name);
        for text in encoded(stream) {
            let v: Value =
                serde_json::from_str(&text).unwrap_or_else(|e| panic!("{stream:?}: {e}: {text}"));
            validate(&sch, &v, stream.suffix()).unwrap_or_else(|e| panic!("{e}\n{text}"));
        }
    }
}

#[test]
fn the_validator_rejects_what_the_schemas_forbid() {
    let sch = schema(Topic::Command);
    let mut v: Value = serde_json::from_str(&encoded(Topic::Command)[0]).unwrap();
    assert!(validate(&sch, &v, "c").is_ok());
    v["extra"] = Value::from(1);
    assert!(validate(&sch, &v, "c").is_err());
    let mut v: Value = serde_json::from_str(&encoded(Topic::Command)[0]).unwrap();
    v["u_m"].as_array_mut().unwrap().pop();
    assert!(validate(&sch, &v, "c").is_err());
    let mut v: Value = serde_json::from_str(&encoded(Topic::Command)[0]).unwrap();
    v["mode"] = Value::from(-1);
    assert!(validate(&sch, &v, "c").is_err());
}

#[test]
fn values_survive_the_encoding() {
    let v: Value = serde_json::from_str(&encoded(Topic::Sensor)[0]).unwrap();
    assert_eq!(v["seq"].as_u64(), Some(u64::MAX));
    assert_eq!(v["theta_m"][0].as_f64(), Some(0.1));
    assert_eq!(v["theta_m"][2].as_f64(), Some(1e-300));
    assert!(
        v["theta_m"][3].is_null() && v["theta_m"][4].is_null(),
        "NaN, inf -> null"
    );
    assert_eq!(v["status"].as_u64(), Some(u64::from(u32::MAX)));
    let v: Value = serde_json::from_str(&encoded(Topic::Telemetry)[0]).unwrap();
    assert_eq!(v["wake_latency_ns"].as_i64(), Some(-12));
    assert_eq!(v["sample_age_ns"].as_i64(), Some(i64::MIN));
    assert_eq!(v["e_fric"][6].as_f64(), Some(0.007));
    let stats_msgs = encoded(Topic::Stats);
    let first: Value = serde_json::from_str(&stats_msgs[0]).unwrap();
    assert!(first["interval"].is_null());
    assert_eq!(first["state_name"], "?77");
    assert_eq!(first["rejected_by_reason"]["seq_not_increasing"], 5);
    assert_eq!(first["rejected"][7], 8);
    assert_eq!(
        first["wake_latency"]["buckets"].as_array().unwrap().len(),
        HIST_BUCKETS
    );
    assert_eq!(first["sample_age"]["min_ns"], -5);
    let second: Value = serde_json::from_str(&stats_msgs[1]).unwrap();
    assert_eq!(second["interval"]["cycles"], 200);
    assert_eq!(second["interval"]["span_ns"], 50_000_000);
    assert_eq!(second["interval"]["wake_latency"]["count"], 200);
}

#[test]
fn every_field_is_described_with_units_where_they_apply() {
    fn check(t: &Table, path: &str) {
        for f in t.fields {
            assert!(!f.doc.is_empty(), "{path}.{}", f.name);
            let needs_unit = f.name.ends_with("_ns")
                || (f.per_joint && matches!(f.elem, Elem::F64))
                || f.name.contains("threshold");
            if needs_unit {
                assert!(
                    !f.unit.is_empty(),
                    "{path}.{}: no [unit] in {:?}",
                    f.name,
                    f.doc
                );
            }
            if let Elem::Table(inner) = f.elem {
                check(inner, &format!("{path}.{}", f.name));
            }
        }
    }
    for stream in Topic::ALL {
        check(stream.table(), stream.suffix());
        let sch = schema(stream);
        let props = sch["properties"].as_object().unwrap();
        for f in stream.table().fields {
            assert_eq!(props[f.name]["description"], f.doc, "{stream:?}.{}", f.name);
        }
        assert!(props.values().all(|p| p["description"].is_string()));
    }
}

/// Sets field `i` of `p` (and everything in it) to a value derived from `seed`, the same for the
/// same seed.
fn set_field(p: &mut dyn Fields, i: usize, seed: u64) {
    let Some(v) = p.value_mut(i) else { return };
    match v {
        ValueMut::U8(x) => x
            .iter_mut()
            .take(5)
            .enumerate()
            .for_each(|(k, b)| *b = b'a' + ((seed as u8 + k as u8) % 26)),
        ValueMut::U32(x) => x
            .iter_mut()
            .enumerate()
            .for_each(|(k, v)| *v = (seed as u32).wrapping_mul(7) + k as u32 + 1),
        ValueMut::I32(x) => x
            .iter_mut()
            .enumerate()
            .for_each(|(k, v)| *v = -(seed as i32) - k as i32 - 1),
        ValueMut::U64(x) => x
            .iter_mut()
            .enumerate()
            .for_each(|(k, v)| *v = u64::MAX - seed - k as u64),
        ValueMut::I64(x) => x
            .iter_mut()
            .enumerate()
            .for_each(|(k, v)| *v = i64::MIN + seed as i64 + k as i64),
        ValueMut::F64(x) => x
            .iter_mut()
            .enumerate()
            .for_each(|(k, v)| *v = (seed as f64 + 1.0) * 0.1 + k as f64 * 1e-9),
        ValueMut::Table(t) => {
            for j in 0..t.table().fields.len() {
                set_field(t, j, seed + j as u64);
            }
        }
    }
}

/// Every field of every payload, by the table: set alone to a distinctive value, it appears in
/// the encoded JSON under its name, the schema has it, it decodes back to the same value, and
/// the comparer names it when one bit of it differs. A field the encoder, schema, decoder or
/// comparer skipped fails here.
#[test]
fn every_field_reaches_the_encoder_schema_decoder_and_comparer() {
    for topic in Topic::ALL {
        let table = topic.table();
        let sch = schema(topic);
        for (i, f) in table.fields.iter().enumerate() {
            let mut p = Payload::zeroed(topic);
            set_field(p.fields_mut(), i, 3 + i as u64);
            let text = Encoder::default().encode(&p, None).to_string();
            let v: Value = serde_json::from_str(&text).unwrap();
            let zero: Value =
                serde_json::from_str(Encoder::default().encode(&Payload::zeroed(topic), None))
                    .unwrap();
            assert_ne!(
                v[f.name], zero[f.name],
                "{}.{}: not in the encoding",
                table.name, f.name
            );
            assert!(
                sch["properties"].get(f.name).is_some(),
                "{}.{}: not in the schema",
                table.name,
                f.name
            );
            validate(&sch, &v, f.name).unwrap_or_else(|e| panic!("{e}"));
            let back = decode(topic, text.as_bytes()).unwrap();
            assert!(
                first_difference(p.fields(), back.fields(), &[]).is_none(),
                "{}.{}: does not decode back",
                table.name,
                f.name
            );
            let mut changed = back.clone();
            set_field(changed.fields_mut(), i, 4 + i as u64);
            let d = first_difference(p.fields(), changed.fields(), &[])
                .unwrap_or_else(|| panic!("{}.{}: the comparer misses it", table.name, f.name));
            assert!(
                d.field.starts_with(f.name),
                "{}.{}: named {}",
                table.name,
                f.name,
                d.field
            );
        }
    }
}

#[test]
fn the_decoder_names_what_is_wrong() {
    let text = encoded(Topic::Command).remove(0);
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["u_m"][3] = Value::from("x");
    let e = decode(Topic::Command, v.to_string().as_bytes()).unwrap_err();
    assert_eq!(e.to_string(), "u_m[3]: not a number");
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["mode"] = Value::from(u64::from(u32::MAX) + 1);
    let e = decode(Topic::Command, v.to_string().as_bytes()).unwrap_err();
    assert_eq!(e.to_string(), "mode: 4294967296 out of range");
    let e = decode(Topic::Stats, encoded(Topic::Command)[0].as_bytes()).unwrap_err();
    assert!(e.to_string().contains("missing"), "{e}");
    assert!(decode(Topic::Sensor, b"{").is_err());
}

#[test]
fn log_time_is_the_stamp_on_this_clock_else_the_receive_time() {
    assert_eq!(
        log_time(5_000_000_000_000, 5_000_000_100_000),
        5_000_000_000_000
    );
    assert_eq!(
        log_time(1_000, 5_000_000_000_000),
        5_000_000_000_000,
        "simulated time"
    );
    assert_eq!(
        log_time(1_000 + CLOCK_MATCH_NS, 1_000),
        1_000 + CLOCK_MATCH_NS
    );
}

#[test]
fn an_mcap_written_in_memory_reads_back_with_the_mcap_crate() {
    let recv = 7_000_000_000_000u64;
    let mut rec = McapRecorder::new(Cursor::new(Vec::new()), "arm-1", recv, "test").unwrap();
    let mut stamp_on_clock = sensor();
    stamp_on_clock.stamp_ns = recv - 1_000;
    let mut msgs = vec![
        Payload::Sensor(sensor()),
        Payload::Sensor(stamp_on_clock),
        Payload::Command(command()),
        Payload::Stats(Box::new(stats(1, 10))),
        Payload::Stats(Box::new(stats(2, 20))),
        Payload::SimTruth(truth()),
        Payload::Setpoint(setpoint()),
    ];
    for k in 0..3000 {
        let mut t = telemetry();
        t.cycle = k;
        t.stamp_ns = recv + k * 333_333;
        msgs.push(Payload::Telemetry(t));
    }
    for p in &msgs {
        rec.write(&Received {
            recv_ns: recv,
            payload: p.clone(),
            publisher: None,
        })
        .unwrap();
    }
    assert_eq!(rec.counts(), [2, 1, 3000, 2, 1, 1, 0, 0, 0, 0]);
    let bytes = rec.finish().unwrap().into_inner();

    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary section");
    let topics: BTreeMap<String, (String, String, String)> = summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().expect("schema");
            (
                c.topic.clone(),
                (
                    c.message_encoding.clone(),
                    s.name.clone(),
                    s.encoding.clone(),
                ),
            )
        })
        .collect();
    for stream in Topic::ALL {
        let topic = format!("frictiond/arm-1/{}", stream.suffix());
        let (enc, name, schema_enc) = topics.get(&topic).unwrap_or_else(|| panic!("{topic}"));
        assert_eq!(enc, "json");
        assert_eq!(name, stream.table().type_name);
        assert_eq!(schema_enc, "jsonschema");
    }
    let stats = summary.stats.as_ref().expect("statistics");
    assert_eq!(stats.message_count, msgs.len() as u64);
    assert_eq!(stats.channel_count, Topic::ALL.len() as u32);

    let mut per_topic: BTreeMap<String, Vec<(u32, u64, u64)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let v: Value = serde_json::from_slice(&m.data).unwrap();
        let schema_data = &m.channel.schema.as_ref().unwrap().data;
        let sch: Value = serde_json::from_slice(schema_data).unwrap();
        validate(&sch, &v, &m.channel.topic).unwrap();
        per_topic.entry(m.channel.topic.clone()).or_default().push((
            m.sequence,
            m.log_time,
            m.publish_time,
        ));
    }
    let tel = &per_topic["frictiond/arm-1/telemetry"];
    assert_eq!(tel.len(), 3000);
    assert!(tel
        .iter()
        .enumerate()
        .all(|(i, (seq, _, _))| *seq == i as u32));
    assert_eq!(
        tel[10].1,
        recv + 10 * 333_333,
        "log_time = stamp on this clock"
    );
    let sensor = &per_topic["frictiond/arm-1/sensor"];
    assert_eq!(sensor[0].1, recv, "simulated stamp: receive time");
    assert_eq!(sensor[0].2, 123_456_789, "publish_time = stamp");
    assert_eq!(sensor[1].1, recv - 1_000);
}

/// The reader gives back what the writer wrote, payload by payload, and a file cut short up to
/// where it ends.
#[test]
fn a_recording_reads_back_payload_by_payload_and_cut_short_up_to_its_end() {
    let mut rec = McapRecorder::new(Cursor::new(Vec::new()), "arm-2", 1, "test").unwrap();
    let mut written = Vec::new();
    for k in 0..20_000u64 {
        let mut t = telemetry();
        t.cycle = k;
        let (p, publisher) = match k % 1000 {
            0 => (Payload::Stats(Box::new(stats(k / 1000 + 1, k))), None),
            1 => (
                Payload::Config(Box::new(config("[robot]\nname = \"arm-2\"\n"))),
                None,
            ),
            2 => (Payload::Sensor(sensor()), Some(u128::MAX - k as u128)),
            3 => (Payload::Keyframe(Box::new(keyframe())), None),
            _ => (Payload::Telemetry(t), None),
        };
        rec.write(&Received {
            recv_ns: k,
            payload: p.clone(),
            publisher,
        })
        .unwrap();
        written.push((p, publisher));
    }
    let bytes = rec.finish().unwrap().into_inner();
    let r = Recording::from_mcap(&bytes, &Topic::ALL).unwrap();
    assert_eq!(r.robot, "arm-2");
    assert!(!r.truncated);
    assert_eq!(r.messages.len(), written.len());
    for (m, (w, publisher)) in r.messages.iter().zip(&written) {
        assert!(first_difference(m.payload.fields(), w.fields(), &[]).is_none());
        assert_eq!(m.publisher, *publisher);
    }
    let configs: Vec<&str> = r
        .messages
        .iter()
        .filter_map(|m| match &m.payload {
            Payload::Config(c) => frictiond_record::config_text(c),
            _ => None,
        })
        .collect();
    assert_eq!(configs.len(), 20);
    assert!(configs.iter().all(|c| *c == "[robot]\nname = \"arm-2\"\n"));
    let cut = Recording::from_mcap(&bytes[..bytes.len() * 2 / 3], &[Topic::Telemetry]).unwrap();
    assert!(cut.truncated);
    let cycles: Vec<u64> = cut
        .messages
        .iter()
        .filter_map(|m| match &m.payload {
            Payload::Telemetry(t) => Some(t.cycle),
            _ => None,
        })
        .collect();
    assert!(
        !cycles.is_empty() && cycles.len() < 19_980,
        "{}",
        cycles.len()
    );
    assert!(cycles.windows(2).all(|w| w[0] < w[1]));
    let e = Recording::from_mcap(b"hello, world\n", &Topic::ALL).unwrap_err();
    assert!(e.to_string().contains("not an MCAP file"), "{e}");
}
