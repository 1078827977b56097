//! The Foxglove layout of a robot (docs/foxglove/): the plots people want from `frictionmon
//! serve` (live) and `frictionmon record` (MCAP), on the topics and fields of [`crate::record`].
//!
//! Left: tracking error q_d - q per joint, and wake latency (every cycle, and the p99 of each
//! LoopStats interval). Right, one tab per joint: tau_f_hat vs the model vs the simulation's
//! truth, E_fric vs its threshold, and rho. The estimates are drawn from the cycles that ran the
//! controller only (message path filter `{stepped==true}`, the recording's derived key for
//! `TELEMETRY_NO_STEP` clear), as the monitor's joint table shows them.
//!
//! ```
//! let layout = frictionmon::layout::layout("sim");
//! let paths = frictionmon::layout::paths(&layout);
//! assert!(paths.contains(&"frictiond/sim/telemetry{stepped==true}.q_err[0]".to_string()));
//! assert!(paths.iter().all(|p| frictionmon::layout::resolves(p, "sim")));
//! ```

use frictiond_contract::MAX_JOINTS;
use serde_json::{json, Map, Value};

use frictiond_contract::topic::Topic;

use crate::record::schema::schema;

/// Foxglove's message path filter for the Telemetry of cycles that ran the controller.
const STEPPED: &str = "{stepped==true}";

const COLOURS: [&str; 7] = [
    "#4e98e2", "#f5774d", "#a0d468", "#ed5565", "#ac92ec", "#ffce54", "#48cfad",
];

/// One series: a message path, its legend label and colour.
fn series(path: String, label: &str, colour: &str) -> Value {
    json!({
        "value": path,
        "enabled": true,
        "timestampMethod": "receiveTime",
        "label": label,
        "color": colour,
    })
}

fn plot(title: &str, paths: Vec<Value>) -> Value {
    json!({
        "title": title,
        "paths": paths,
        "showXAxisLabels": true,
        "showYAxisLabels": true,
        "showLegend": true,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": false,
        "isSynced": true,
        "xAxisVal": "timestamp",
        "followingViewWidth": 10,
    })
}

fn split(direction: &str, first: Value, second: Value, percent: u32) -> Value {
    json!({ "direction": direction, "first": first, "second": second, "splitPercentage": percent })
}

/// The layout for robot `robot` (topics `frictiond/<robot>/*`), as Foxglove imports it
/// (Layouts, Import from file).
pub fn layout(robot: &str) -> Value {
    let topic = |t: Topic| frictiond_contract::topic::service_name(robot, t);
    let tel_all = topic(Topic::Telemetry);
    let (tel, stats, truth) = (
        format!("{tel_all}{STEPPED}"),
        topic(Topic::Stats),
        topic(Topic::SimTruth),
    );
    let mut panels = Map::new();
    let joints = |field: &str| -> Vec<Value> {
        (0..MAX_JOINTS)
            .map(|i| {
                series(
                    format!("{tel}.{field}[{i}]"),
                    &format!("joint {}", i + 1),
                    COLOURS[i],
                )
            })
            .collect()
    };
    panels.insert(
        "Plot!tracking".into(),
        plot("Tracking error q_d - q [rad]", joints("q_err")),
    );
    panels.insert(
        "Plot!wake".into(),
        plot(
            "Wake latency [ns]",
            vec![
                series(
                    format!("{tel_all}.wake_latency_ns"),
                    "every cycle",
                    COLOURS[0],
                ),
                series(
                    format!("{stats}.interval.wake_latency.p99_ns"),
                    "p99 per LoopStats",
                    COLOURS[3],
                ),
            ],
        ),
    );
    let mut tabs = Vec::new();
    for i in 0..MAX_JOINTS {
        let j = i + 1;
        let (friction, energy, rho) = (
            format!("Plot!friction{j}"),
            format!("Plot!energy{j}"),
            format!("Plot!rho{j}"),
        );
        panels.insert(
            friction.clone(),
            plot(
                &format!("Joint {j}: motor friction [Nm]"),
                vec![
                    series(
                        format!("{tel}.tau_f_hat[{i}]"),
                        "tau_f_hat (observer)",
                        COLOURS[0],
                    ),
                    series(format!("{tel}.tau_f_model[{i}]"), "model", COLOURS[1]),
                    series(format!("{truth}.tau_f[{i}]"), "truth (hal-sim)", COLOURS[2]),
                ],
            ),
        );
        panels.insert(
            energy.clone(),
            plot(
                &format!("Joint {j}: friction energy E_fric [J]"),
                vec![
                    series(format!("{tel}.e_fric[{i}]"), "E_fric", COLOURS[4]),
                    series(
                        format!("{stats}.e_fric_threshold[{i}]"),
                        "threshold",
                        COLOURS[3],
                    ),
                ],
            ),
        );
        panels.insert(
            rho.clone(),
            plot(
                &format!("Joint {j}: compensation scale rho [-]"),
                vec![series(format!("{tel}.rho[{i}]"), "rho", COLOURS[6])],
            ),
        );
        tabs.push(json!({
            "title": format!("J{j}"),
            "layout": split("column", json!(friction), split("column", json!(energy), json!(rho), 60), 45),
        }));
    }
    panels.insert(
        "Tab!joints".into(),
        json!({ "activeTabIdx": 0, "tabs": tabs }),
    );
    json!({
        "configById": panels,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": { "speed": 1 },
        "layout": split(
            "row",
            split("column", json!("Plot!tracking"), json!("Plot!wake"), 60),
            json!("Tab!joints"),
            50,
        ),
    })
}

/// Every message path of the plots of `layout`.
pub fn paths(layout: &Value) -> Vec<String> {
    let Some(panels) = layout["configById"].as_object() else {
        return Vec::new();
    };
    panels
        .values()
        .filter_map(|p| p["paths"].as_array())
        .flatten()
        .filter_map(|s| s["value"].as_str().map(str::to_string))
        .collect()
}

/// Whether message path `path` (`<topic>[{<field>==<integer or boolean>}].<field>[.<field>][[index]]`)
/// names a number that robot `robot`'s streams carry, by the topic's JSON Schema.
pub fn resolves(path: &str, robot: &str) -> bool {
    let Some((topic, rest)) = Topic::ALL.iter().find_map(|&t| {
        path.strip_prefix(&frictiond_contract::topic::service_name(robot, t))
            .map(|rest| (t, rest))
    }) else {
        return false;
    };
    let root = schema(topic);
    let has = |node: &Value, t: &str| {
        let ty = &node["type"];
        ty == t || ty.as_array().is_some_and(|a| a.iter().any(|x| x == t))
    };
    let rest = match rest.strip_prefix('{') {
        Some(filtered) => {
            let Some((filter, rest)) = filtered.split_once('}') else {
                return false;
            };
            let literal = filter.split_once("==").is_some_and(|(name, value)| {
                let prop = &root["properties"][name];
                (value.parse::<u64>().is_ok() && has(prop, "integer"))
                    || (matches!(value, "true" | "false") && has(prop, "boolean"))
            });
            if !literal {
                return false;
            }
            rest
        }
        None => rest,
    };
    let Some(rest) = rest.strip_prefix('.') else {
        return false;
    };
    let mut node = &root;
    let mut parts = rest.split('.').peekable();
    while let Some(part) = parts.next() {
        let (name, index) = match part.split_once('[') {
            Some((n, i)) => (
                n,
                Some(i.strip_suffix(']').and_then(|i| i.parse::<usize>().ok())),
            ),
            None => (part, None),
        };
        let Some(field) = node["properties"].get(name) else {
            return false;
        };
        let last = parts.peek().is_none();
        let numeric = |n: &Value| has(n, "number") || has(n, "integer");
        match (index, last) {
            (None, false) if has(field, "object") => node = field,
            (Some(Some(i)), true) if has(field, "array") => {
                return field["maxItems"].as_u64().is_some_and(|n| (i as u64) < n)
                    && numeric(&field["items"]);
            }
            (None, true) => return numeric(field),
            _ => return false,
        }
    }
    false
}
