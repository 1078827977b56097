//! The shipped Foxglove layout, docs/foxglove/frictiond-sim.json, is `frictionmon layout`'s
//! output for robot `sim`, and every series of it names a number that the streams carry.
//! Regenerate with `FRICTIONMON_UPDATE_LAYOUT=1 cargo test -p frictionmon --test layout`.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::path::PathBuf;

use frictionmon::layout::{layout, paths, resolves};
use serde_json::Value;

fn shipped() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../docs/foxglove/frictiond-sim.json")
}

#[test]
fn the_shipped_layout_is_the_generated_one() {
    let generated = format!("{:#}\n", layout("sim"));
    if std::env::var_os("FRICTIONMON_UPDATE_LAYOUT").is_some_and(|v| v == "1") {
        std::fs::write(shipped(), &generated).unwrap();
        return;
    }
    let text = std::fs::read_to_string(shipped()).unwrap();
    assert!(
        text == generated,
        "{} is stale: FRICTIONMON_UPDATE_LAYOUT=1 cargo test -p frictionmon --test layout",
        shipped().display()
    );
}

#[test]
fn every_series_names_a_field_of_the_streams() {
    let l = layout("arm-2");
    let all = paths(&l);
    // Per joint: q_err; tau_f_hat, model, truth; E_fric, threshold; rho. And two wake series.
    assert_eq!(all.len(), 7 * 7 + 2);
    let stepped = all
        .iter()
        .filter(|p| p.contains("/telemetry{stepped==true}."))
        .count();
    assert_eq!(
        stepped,
        7 * 5,
        "the estimates of cycles that ran the controller"
    );
    for p in &all {
        assert!(resolves(p, "arm-2"), "{p} names no field");
        assert!(!resolves(p, "sim"), "{p} is of robot arm-2");
    }
    for bad in [
        "frictiond/arm-2/telemetry.q_err[7]",
        "frictiond/arm-2/telemetry.q_err",
        "frictiond/arm-2/telemetry.nothing",
        "frictiond/arm-2/stats.interval.wake_latency",
        "frictiond/arm-2/stats.interval.wake_latency.p98_ns",
        "frictiond/arm-2/unknown.q_err[0]",
        "frictiond/arm-2/telemetry{nothing==0}.q_err[0]",
        "frictiond/arm-2/telemetry{flags==x}.q_err[0]",
        "frictiond/arm-2/telemetry{stepped==true.q_err[0]",
        "frictiond/arm-2/telemetry{stepped==2}.q_err[0]",
        "frictiond/arm-2/telemetryq_err[0]",
    ] {
        assert!(!resolves(bad, "arm-2"), "{bad}");
    }
    // Every panel the mosaic names is configured, and every configured panel is shown.
    let configured: Vec<&String> = l["configById"].as_object().unwrap().keys().collect();
    let mut shown = Vec::new();
    fn leaves(v: &Value, out: &mut Vec<String>) {
        match v {
            Value::String(s) => out.push(s.clone()),
            Value::Object(o) => {
                for k in ["first", "second", "layout"] {
                    if let Some(c) = o.get(k) {
                        leaves(c, out);
                    }
                }
                if let Some(tabs) = o.get("tabs").and_then(Value::as_array) {
                    tabs.iter().for_each(|t| leaves(t, out));
                }
            }
            _ => {}
        }
    }
    leaves(&l["layout"], &mut shown);
    leaves(&l["configById"]["Tab!joints"], &mut shown);
    shown.sort();
    let mut configured: Vec<String> = configured.into_iter().cloned().collect();
    configured.sort();
    assert_eq!(shown, configured);
}
