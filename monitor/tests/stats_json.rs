//! `stats --json` is stable and documented: the keys and types emitted are exactly those of the
//! table in monitor/README.md, and the values are those of the two snapshots.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::collections::BTreeMap;

use frictiond_contract::fields::Described;
use frictiond_contract::histogram::record;
use frictiond_contract::{LoopStats, DEGRADED_NO_PIN, POLICY_FIFO, STATE_FAULT};
use frictionmon::stats::{summarize, to_json, to_text, SCHEMA};
use serde_json::Value;

/// The documented keys and their types, from the README table.
fn documented() -> BTreeMap<String, String> {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"))
        .expect("monitor/README.md");
    let section = readme
        .split("### `stats --json`")
        .nth(1)
        .expect("stats --json section");
    let section = section.split("\n## ").next().unwrap();
    section
        .lines()
        .filter_map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let key = cells.get(1)?.strip_prefix('`')?.strip_suffix('`')?;
            Some((key.to_string(), cells.get(2)?.to_string()))
        })
        .collect()
}

/// Every leaf of `v` as a documented-style key (placeholders for the repeated parts) and the
/// JSON type(s) seen.
fn flatten(v: &Value, path: &str, out: &mut BTreeMap<String, Vec<&'static str>>) {
    let generic = |p: &str| {
        let mut p = p.to_string();
        for (from, to) in [
            ("totals.", "<counters>."),
            ("window_counts.", "<counters>."),
            ("wake_latency.", "<metric>."),
            ("compute.", "<metric>."),
            ("sample_age.", "<metric>."),
        ] {
            if let Some(rest) = p.strip_prefix(from) {
                p = format!("{to}{rest}");
            }
        }
        // Counters are the contract's LoopStats counters, by field name: a new one needs no
        // line of its own in the README.
        if let Some(rest) = p.strip_prefix("<counters>.") {
            let mut parts = rest.splitn(2, '.');
            let name = parts.next().unwrap_or_default();
            let field = |n: &str| LoopStats::TABLE.field(n).map(|(_, f)| f);
            p = match (field(name), parts.next()) {
                (Some(f), None) if f.counter.is_some() && f.len == 0 => {
                    "<counters>.<counter>".into()
                }
                (Some(f), Some(_)) if f.counter.is_some() => "<counters>.<array>.<reason>".into(),
                (None, None) if name.strip_suffix("_total").and_then(field).is_some() => {
                    "<counters>.<array>_total".into()
                }
                _ => p,
            };
        }
        p
    };
    match v {
        Value::Object(m) => {
            for (k, val) in m {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                flatten(val, &p, out);
            }
        }
        other => {
            let t = match other {
                Value::Null => "null",
                Value::Bool(_) => "boolean",
                Value::Number(n) if n.is_f64() => "number",
                Value::Number(_) => "integer",
                Value::String(_) => "string",
                Value::Array(a) if a.iter().all(Value::is_string) && !a.is_empty() => {
                    "array of string"
                }
                Value::Array(a) if a.iter().all(|v| v.is_u64() || v.is_i64()) && !a.is_empty() => {
                    "array of integer"
                }
                Value::Array(a) if a.iter().all(Value::is_number) && !a.is_empty() => {
                    "array of number"
                }
                Value::Array(_) => "array",
                Value::Object(_) => unreachable!(),
            };
            out.entry(generic(path)).or_default().push(t);
        }
    }
}

fn snapshot(seq: u64, stamp_s: u64, cycles: u64, latencies: &[i64]) -> LoopStats {
    let mut s = LoopStats::zeroed();
    s.n_joints = 7;
    s.seq = seq;
    s.stamp_ns = stamp_s * 1_000_000_000;
    s.start_ns = 10_000_000_000;
    s.period_ns = 333_333;
    s.cycles = cycles;
    s.overruns = seq;
    s.missed_samples = 2 * seq;
    s.stale_episodes = 1;
    s.faults = seq / 10;
    s.port_allocations = 19;
    s.rejected[2] = seq;
    s.rejected[4] = 1;
    s.rt_cpu = 1;
    s.rt_policy = POLICY_FIFO;
    s.rt_priority = 80;
    s.rt_memory_locked = 1;
    s.state = STATE_FAULT;
    s.compensation = 2;
    s.timing = 0;
    s.e_fric_threshold = [0.01, 0.02, 0.01, 0.01, 0.01, 0.01, 0.01];
    (s.load_seq, s.load_blend, s.load_mass) = (3, 0.25, 2.0);
    s.load_com = [0.0, 0.0, 0.05];
    s.energy_trips = seq / 100;
    // Identified friction: motor 2's f_c 30 % up, motor 5's f_v 25 % down (both beyond a 20 %
    // alert); motor 7 not calibrated.
    s.f_c_calibrated = [2.0, 2.0, 1.0, 1.0, 0.5, 0.5, 0.0];
    s.f_v_calibrated = [4.0, 4.0, 2.0, 2.0, 1.0, 1.0, 0.0];
    s.f_c_hat = s.f_c_calibrated;
    s.f_v_hat = s.f_v_calibrated;
    s.f_c_hat[1] = 2.6;
    s.f_v_hat[4] = 0.75;
    s.f_c_hat[6] = 0.25;
    s.f_c_sd = [0.01; 7];
    s.f_v_sd = [0.125; 7];
    s.friction_drift = 1 << 1 | 1 << 4;
    s.friction_drift_fraction = 0.2;
    s.friction_drift_alerts = seq / 50;
    for &l in latencies {
        record(&mut s.wake_latency, l);
        record(&mut s.compute, l / 4);
    }
    s
}

fn pair() -> (LoopStats, LoopStats) {
    let early: Vec<i64> = vec![5_000; 1000];
    let mut all = early.clone();
    all.extend(std::iter::repeat_n(20_000, 15_000));
    all.push(900_000);
    (
        snapshot(11, 20, 30_000, &early),
        snapshot(111, 25, 45_000, &all),
    )
}

#[test]
fn json_keys_and_types_are_exactly_the_documented_ones() {
    let doc = documented();
    assert!(doc.len() > 40, "README table parsed: {doc:?}");
    let (a, mut b) = pair();
    let mut seen = BTreeMap::new();
    let full: Value = serde_json::from_str(&to_json(&summarize("arm", &a, &b, 0, true))).unwrap();
    flatten(&full, "", &mut seen);
    // The nullable ones: an empty window (no sample age recorded) and an unpinned CPU.
    b.rt_cpu = -1;
    b.rt_degraded = DEGRADED_NO_PIN;
    // No motor beyond the drift alert: an empty list.
    b.friction_drift = 0;
    let nulls: Value = serde_json::from_str(&to_json(&summarize("arm", &a, &b, 0, true))).unwrap();
    flatten(&nulls, "", &mut seen);
    let keys: Vec<&String> = seen.keys().collect();
    let doc_keys: Vec<&String> = doc.keys().collect();
    assert_eq!(keys, doc_keys, "emitted keys differ from the README table");
    for (k, types) in &seen {
        let documented = &doc[k];
        for t in types {
            let ok = match *t {
                "null" => documented.ends_with("or null"),
                "array" => documented.starts_with("array"),
                t => documented.starts_with(t),
            };
            assert!(ok, "{k}: emitted {t}, documented {documented:?}");
        }
    }
}

#[test]
fn values_are_the_difference_of_the_two_snapshots() {
    let (a, b) = pair();
    let s = summarize("arm", &a, &b, 1, true);
    let v: Value = serde_json::from_str(&to_json(&s)).unwrap();
    assert_eq!(v["schema"], SCHEMA);
    assert_eq!(v["robot"], "arm");
    assert_eq!(v["complete"], true);
    assert_eq!(v["window"]["duration_s"], 5.0);
    assert_eq!(v["window"]["first_seq"], 11);
    assert_eq!(v["window"]["last_seq"], 111);
    assert_eq!(v["window"]["restarts"], 1);
    assert_eq!(v["daemon"]["state"], "FAULT");
    assert_eq!(v["daemon"]["compensation"], "observer");
    assert_eq!(v["daemon"]["timing"], "period");
    assert_eq!(v["daemon"]["rate_hz_measured"], 3000.0);
    assert_eq!(v["daemon"]["uptime_s"], 15.0);
    assert_eq!(v["rt"]["cpu"], 1);
    assert_eq!(v["rt"]["degraded"], false);
    assert_eq!(v["totals"]["cycles"], 45_000);
    assert_eq!(v["totals"]["overruns"], 111);
    assert_eq!(v["totals"]["missed_samples"], 222);
    assert_eq!(v["totals"]["faults"], 11);
    assert_eq!(v["totals"]["rejected"]["non_finite"], 111);
    assert_eq!(v["totals"]["rejected_total"], 112);
    assert_eq!(v["window_counts"]["cycles"], 15_000);
    assert_eq!(v["window_counts"]["overruns"], 100);
    assert_eq!(v["window_counts"]["faults"], 10);
    assert_eq!(v["window_counts"]["rejected"]["non_finite"], 100);
    assert_eq!(v["window_counts"]["rejected"]["seq_not_increasing"], 0);
    assert_eq!(v["window_counts"]["port_allocations"], 0);
    let w = &v["wake_latency"];
    assert_eq!(w["count"], 15_001);
    let p50 = w["p50_ns"].as_f64().unwrap();
    assert!((p50 - 20_000.0).abs() <= 0.032 * 20_000.0, "{p50}");
    let max = w["max_ns"].as_f64().unwrap();
    assert!((900_000.0..=900_000.0 * 1.0625).contains(&max), "{max}");
    assert_eq!(w["since_start"]["count"], 16_001);
    assert_eq!(w["since_start"]["min_ns"], 5_000);
    assert_eq!(w["since_start"]["max_ns"], 900_000);
    assert!(v["sample_age"]["p50_ns"].is_null(), "empty window");
    assert_eq!(v["e_fric_threshold_j"][1], 0.02);
    assert_eq!(
        (
            &v["load"]["seq"],
            &v["load"]["blend"],
            &v["load"]["mass_kg"],
            &v["load"]["com_m"][2]
        ),
        (&3.into(), &0.25.into(), &2.0.into(), &0.05.into())
    );
    assert_eq!(v["energy"]["trips"], 1, "since the loop started");
    assert_eq!(v["window_counts"]["energy_trips"], 1);
    let f = &v["friction"];
    assert_eq!(f["f_c_hat_nm"][1], 2.6);
    assert_eq!(f["f_c_sd_nm"][1], 0.01);
    assert_eq!(f["f_c_calibrated_nm"][1], 2.0);
    assert_eq!(f["f_c_ratio"][1], 1.3);
    assert_eq!(f["f_c_ratio"][0], 1.0);
    assert!(f["f_c_ratio"][6].is_null(), "not calibrated: {f}");
    assert_eq!(f["f_v_hat_nm_s_per_rad"][4], 0.75);
    assert_eq!(f["f_v_sd_nm_s_per_rad"][4], 0.125);
    assert_eq!(f["f_v_calibrated_nm_s_per_rad"][4], 1.0);
    assert_eq!(f["f_v_ratio"][4], 0.75);
    assert!(f["f_v_ratio"][6].is_null(), "not calibrated: {f}");
    assert_eq!(
        f["f_c_ratio"].as_array().unwrap().len(),
        7,
        "per active motor"
    );
    assert_eq!(f["drift_motors"], serde_json::json!([2, 5]));
    assert_eq!(f["drift_alert_fraction"], 0.2);
    assert_eq!(f["drift_alerts"], 2, "the counter since the loop started");
    assert_eq!(v["window_counts"]["friction_drift_alerts"], 2);
    let text = to_text(&s);
    for line in [
        "friction f_c identified/calibrated  1.00x 1.30x 1.00x 1.00x 1.00x 1.00x -\n",
        "friction f_v identified/calibrated  1.00x 1.00x 1.00x 1.00x 0.75x 1.00x -\n",
        "friction drift beyond 20 %: motors 2, 5 (2 alerts since start)\n",
    ] {
        assert!(text.contains(line), "{line:?} missing:\n{text}");
    }
    assert!(
        text.contains("FAULT compensation observer timing period"),
        "{text}"
    );
    assert!(text.contains("15000"), "{text}");
}

#[test]
fn an_interrupted_window_says_so() {
    let (a, b) = pair();
    let s = summarize("arm", &a, &b, 0, false);
    assert!(!s.complete);
    assert!(to_text(&s).contains("INCOMPLETE"));
}
