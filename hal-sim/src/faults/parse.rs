//! Scenario files (`[[fault]]` tables) and `--inject KIND@AT[+DURATION][,KEY=VALUE...]`.

use serde::Deserialize;

use super::*;

/// Why a scenario or an `--inject` event could not be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct FaultError {
    /// Where: `fault[i]` (scenario) or the `--inject` text, with the key when known.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

fn from_value(value: toml::Value, key: &str, n_joints: usize) -> Result<Fault, FaultError> {
    let fault = Fault::deserialize(value).map_err(|e| FaultError {
        key: key.into(),
        message: e.message().trim().to_string(),
    })?;
    fault.validate(n_joints).map_err(|e| FaultError {
        key: format!("{key}.{}", e.key),
        message: e.message,
    })?;
    Ok(fault)
}

/// Parses a scenario file's `[[fault]]` tables (its `[[force]]` tables are
/// [`crate::forces::parse_forces`]'), nothing else.
pub fn parse_scenario(text: &str, n_joints: usize) -> Result<Vec<Fault>, FaultError> {
    let mut table: toml::Table = toml::from_str(text).map_err(|e| FaultError {
        key: "(file)".into(),
        message: e.message().trim().to_string(),
    })?;
    let faults = table.remove("fault");
    table.remove("force");
    if let Some(key) = table.keys().next() {
        return Err(FaultError {
            key: key.clone(),
            message: "unknown key; a scenario holds only [[fault]] and [[force]] tables".into(),
        });
    }
    let Some(faults) = faults else {
        return Ok(Vec::new());
    };
    let toml::Value::Array(items) = faults else {
        return Err(FaultError {
            key: "fault".into(),
            message: "must be an array of tables ([[fault]])".into(),
        });
    };
    items
        .into_iter()
        .enumerate()
        .map(|(i, v)| from_value(v, &format!("fault[{i}]"), n_joints))
        .collect()
}

/// Parses `KIND@AT[+DURATION][,KEY=VALUE...]`, e.g. `drop@1+2,fraction=0.1` or
/// `non-finite@0.5,field=tau,joint=3,value=inf`. Values that read as TOML numbers are numbers.
pub fn parse_inject(spec: &str, n_joints: usize) -> Result<Fault, FaultError> {
    let err = |message: String| FaultError {
        key: format!("--inject {spec}"),
        message,
    };
    let mut parts = spec.split(',');
    let head = parts.next().unwrap_or_default();
    let (kind, when) = head
        .split_once('@')
        .ok_or_else(|| err("expected KIND@AT[+DURATION][,KEY=VALUE...]".into()))?;
    let (at, duration) = match when.split_once('+') {
        Some((a, d)) => (a, Some(d)),
        None => (when, None),
    };
    let number = |s: &str, what: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| err(format!("{what} must be a number of seconds, got {s:?}")))
    };
    let mut table = toml::Table::new();
    table.insert("kind".into(), toml::Value::String(kind.trim().into()));
    table.insert("at".into(), toml::Value::Float(number(at, "AT")?));
    if let Some(d) = duration {
        table.insert(
            "duration".into(),
            toml::Value::Float(number(d, "DURATION")?),
        );
    }
    for part in parts {
        let (k, v) = part
            .split_once('=')
            .ok_or_else(|| err(format!("expected KEY=VALUE, got {part:?}")))?;
        let v = v.trim();
        let value = match (v.parse::<i64>(), v.parse::<f64>()) {
            (Ok(i), _) => toml::Value::Integer(i),
            (_, Ok(f)) if !v.contains("inf") && !v.contains("nan") => toml::Value::Float(f),
            _ => toml::Value::String(v.into()),
        };
        table.insert(k.trim().into(), value);
    }
    from_value(
        toml::Value::Table(table),
        &format!("--inject {spec}"),
        n_joints,
    )
}
