//! What `LoopStats` messages carry beyond the contract's fields, for plotting: the names of its
//! codes, each named array by name, per histogram its mean and percentiles since start, and
//! `interval`, every counter and distribution since the previous `LoopStats` of the same run.
//! The encoder's keys and their schema are written here side by side.

use frictiond_contract::fields::{values, Described, Elem, Fields, Table, Value};
use frictiond_contract::histogram::{difference, dist, mean_ns, percentile_ns};
use frictiond_contract::names::{compensation_name, state_name, timing_name};
use frictiond_contract::{Histogram, LoopStats, SensorSample, Telemetry, TELEMETRY_NO_STEP};
use serde_json::{json, Value as Json};

use crate::json::Obj;

/// The key of a sensor sample's publisher id: 32 hexadecimal digits, or null.
pub(crate) const PUBLISHER_ID: &str = "publisher_id";

/// The publisher id of the hexadecimal text `s`.
pub(crate) fn parse_publisher_id(s: &str) -> Option<u128> {
    u128::from_str_radix(s, 16).ok()
}

/// The key of a telemetry's `stepped`: the controller ran this cycle (`TELEMETRY_NO_STEP`
/// clear), for a filter Foxglove can write (`{stepped==true}`) whatever the other flags.
pub(crate) const STEPPED: &str = "stepped";

/// Whether the controller ran in the cycle of `t`.
pub(crate) fn stepped(t: &Telemetry) -> bool {
    t.flags & TELEMETRY_NO_STEP == 0
}

/// Whether `s` belongs to another daemon run than `prev` (a restart).
pub fn is_new_run(prev: &LoopStats, s: &LoopStats) -> bool {
    s.start_ns != prev.start_ns || s.seq < prev.seq || s.cycles < prev.cycles
}

/// The key of a named array by name: `rejected` -> `rejected_by_reason`.
fn by_reason(field: &str) -> String {
    format!("{field}_by_reason")
}

/// Total of a counter's value (its sum, for an array).
fn total(v: &Value) -> u64 {
    match v {
        Value::U64(x) => x.iter().fold(0u64, |a, b| a.saturating_add(*b)),
        Value::U32(x) => x.iter().map(|v| u64::from(*v)).sum(),
        _ => 0,
    }
}

/// The derived keys of the object at `path` of `s` (`p` is that object).
pub(crate) fn stats(
    path: &str,
    p: &dyn Fields,
    s: &LoopStats,
    prev: Option<&LoopStats>,
    o: &mut Obj,
) {
    if let Some(h) = p.as_any().downcast_ref::<Histogram>() {
        o.opt_f64("mean_ns", mean_ns(h));
        o.opt_u64("p50_ns", percentile_ns(h, 0.5));
        o.opt_u64("p99_ns", percentile_ns(h, 0.99));
        o.opt_u64("p999_ns", percentile_ns(h, 0.999));
        return;
    }
    if !path.is_empty() {
        return;
    }
    for (f, v) in values(s) {
        if let (Some(_), Value::U64(x)) = (f.names, v) {
            o.obj(&by_reason(f.name), |o| {
                for (i, n) in x.iter().enumerate() {
                    o.u64(&f.entry_name(i), *n);
                }
            });
        }
    }
    o.str("state_name", &state_name(s.state));
    o.str("compensation_name", &compensation_name(s.compensation));
    o.str("timing_name", &timing_name(s.timing));
    match prev {
        Some(p) => o.obj("interval", |o| {
            o.u64("span_ns", s.stamp_ns.saturating_sub(p.stamp_ns));
            for ((f, now), (_, then)) in values(s).zip(values(p)) {
                if f.counter.is_some() {
                    o.u64(f.name, total(&now).saturating_sub(total(&then)));
                }
                if let (Value::Table(now), Value::Table(then)) = (now, then) {
                    let (Some(now), Some(then)) = (
                        now.as_any().downcast_ref::<Histogram>(),
                        then.as_any().downcast_ref::<Histogram>(),
                    ) else {
                        continue;
                    };
                    let d = dist(&difference(now, then), now);
                    o.obj(f.name, |o| {
                        o.u64("count", d.count);
                        o.opt_f64("mean_ns", d.mean_ns);
                        o.opt_u64("p50_ns", d.p50_ns);
                        o.opt_u64("p99_ns", d.p99_ns);
                        o.opt_u64("p999_ns", d.p999_ns);
                        o.opt_u64("max_ns", d.max_ns);
                    });
                }
            }
        }),
        None => o.null("interval"),
    }
}

fn int(desc: &str, nullable: bool) -> Json {
    let t = if nullable {
        json!(["integer", "null"])
    } else {
        json!("integer")
    };
    json!({"type": t, "minimum": 0, "description": desc})
}

fn number(desc: &str) -> Json {
    json!({"type": ["number", "null"], "description": desc})
}

fn object(props: Vec<(String, Json)>, desc: &str, nullable: bool) -> Json {
    let required: Vec<&String> = props.iter().map(|(k, _)| k).collect();
    let t = if nullable {
        json!(["object", "null"])
    } else {
        json!("object")
    };
    json!({
        "type": t,
        "properties": props.iter().cloned().collect::<serde_json::Map<_, _>>(),
        "required": required,
        "additionalProperties": false,
        "description": desc,
    })
}

/// The schemas of the derived keys of the object of `table` at `path` within `root`, in the
/// order [`stats`] writes them.
pub(crate) fn schema(path: &str, table: &Table, root: &Table) -> Vec<(String, Json)> {
    if path.is_empty() && table.name == SensorSample::TABLE.name {
        return vec![(
            PUBLISHER_ID.into(),
            json!({
                "type": ["string", "null"],
                "description": "Derived: the iceoryx2 id of the sample's publisher (32 hexadecimal \
                    digits, from the sample's header; null when not known): one publisher is one \
                    sensor stream."
            }),
        )];
    }
    if path.is_empty() && table.name == Telemetry::TABLE.name {
        return vec![(
            STEPPED.into(),
            json!({
                "type": "boolean",
                "description": "Derived: the controller ran on a new sample this cycle \
                    (TELEMETRY_NO_STEP clear in flags)."
            }),
        )];
    }
    if table.name == Histogram::TABLE.name {
        return vec![
            (
                "mean_ns".into(),
                number("Derived: mean since start [ns]; null when empty."),
            ),
            (
                "p50_ns".into(),
                int(
                    "Derived: median since start [ns] (bucket midpoint, within 3.2 %).",
                    true,
                ),
            ),
            (
                "p99_ns".into(),
                int("Derived: 99th percentile since start [ns].", true),
            ),
            (
                "p999_ns".into(),
                int("Derived: 99.9th percentile since start [ns].", true),
            ),
        ];
    }
    if !path.is_empty() || root.name != LoopStats::TABLE.name {
        return Vec::new();
    }
    let mut out = Vec::new();
    for f in root.fields.iter().filter(|f| f.names.is_some()) {
        let props = (0..f.count())
            .map(|i| (f.entry_name(i).into_owned(), int(f.doc, false)))
            .collect();
        out.push((
            by_reason(f.name),
            object(props, &format!("Derived: `{}` by name.", f.name), false),
        ));
    }
    let name = |desc: &str| json!({"type": "string", "description": desc});
    out.push(("state_name".into(), name("Derived: INIT, ACTIVE or FAULT.")));
    out.push((
        "compensation_name".into(),
        name("Derived: none, model, observer or hybrid."),
    ));
    out.push((
        "timing_name".into(),
        name("Derived: period, sample or lockstep."),
    ));
    let mut interval = vec![(
        "span_ns".to_string(),
        int("Time since the previous LoopStats [ns].", false),
    )];
    for f in root.fields {
        if f.counter.is_some() {
            interval.push((
                f.name.to_string(),
                int(
                    &format!("`{}` in the interval (summed over the array).", f.name),
                    false,
                ),
            ));
        }
        if let Elem::Table(t) = f.elem {
            if t.name == Histogram::TABLE.name {
                let dist = vec![
                    ("count".to_string(), int("Values in the interval.", false)),
                    ("mean_ns".to_string(), number("Mean [ns].")),
                    ("p50_ns".to_string(), int("Median [ns].", true)),
                    ("p99_ns".to_string(), int("99th percentile [ns].", true)),
                    ("p999_ns".to_string(), int("99.9th percentile [ns].", true)),
                    (
                        "max_ns".to_string(),
                        int("Largest value [ns], to bucket resolution.", true),
                    ),
                ];
                interval.push((
                    f.name.to_string(),
                    object(dist, &format!("`{}` in the interval.", f.name), false),
                ));
            }
        }
    }
    out.push((
        "interval".into(),
        object(
            interval,
            "Derived: since the previous LoopStats of the same run in this file; null for the first.",
            true,
        ),
    ));
    out
}
