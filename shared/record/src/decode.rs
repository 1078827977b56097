//! JSON back to payloads, walking their field tables: every field of the table must be there
//! with its type and length (keys the encoder derives are ignored), integers must fit, `null`
//! reads as NaN (the encoder's non-finite number), a text must fit its bytes. The one decoder
//! of `frictionmon plot` and `frictiond replay`.
//!
//! ```
//! use frictiond_contract::topic::Topic;
//! use frictiond_record::decode::decode;
//! let e = decode(Topic::Command, br#"{"abi_version": 5}"#).unwrap_err();
//! assert_eq!(e.to_string(), "n_joints: missing");
//! ```

use frictiond_contract::fields::{Fields, ValueMut};
use frictiond_contract::topic::Topic;
use serde_json::Value;

use crate::payload::Payload;

/// Why a message is not the JSON of its payload.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Not JSON at all.
    #[error("not JSON: {0}")]
    Json(String),
    /// A field is missing or has the wrong type, length or range.
    #[error("{field}: {reason}")]
    Field {
        /// The field's path, `q_err[3]` or `wake_latency.count`.
        field: String,
        /// What is wrong.
        reason: String,
    },
}

fn bad(field: String, reason: impl Into<String>) -> DecodeError {
    DecodeError::Field {
        field,
        reason: reason.into(),
    }
}

/// The payload of `topic` from the JSON text `bytes`.
pub fn decode(topic: Topic, bytes: &[u8]) -> Result<Payload, DecodeError> {
    let v: Value = serde_json::from_slice(bytes).map_err(|e| DecodeError::Json(e.to_string()))?;
    decode_value(topic, &v)
}

/// The payload of `topic` from the JSON value `v`.
pub fn decode_value(topic: Topic, v: &Value) -> Result<Payload, DecodeError> {
    let mut p = Payload::zeroed(topic);
    decode_into(p.fields_mut(), v, "")?;
    Ok(p)
}

/// Fills every field of `p` from the JSON object `v`; `path` prefixes the field names in errors.
pub fn decode_into(p: &mut dyn Fields, v: &Value, path: &str) -> Result<(), DecodeError> {
    let table = p.table();
    let obj = v
        .as_object()
        .ok_or_else(|| bad(path.trim_end_matches('.').to_string(), "not an object"))?;
    for (i, f) in table.fields.iter().enumerate() {
        let name = format!("{path}{}", f.name);
        let j = obj
            .get(f.name)
            .ok_or_else(|| bad(name.clone(), "missing"))?;
        let Some(value) = p.value_mut(i) else {
            continue;
        };
        if let ValueMut::Table(t) = value {
            decode_into(t, j, &format!("{name}."))?;
            continue;
        }
        if let ValueMut::U8(bytes) = value {
            let s = j
                .as_str()
                .ok_or_else(|| bad(name.clone(), "not a string"))?;
            if s.len() > bytes.len() {
                return Err(bad(name, format!("longer than its {} bytes", bytes.len())));
            }
            bytes.fill(0);
            bytes[..s.len()].copy_from_slice(s.as_bytes());
            continue;
        }
        let items: Vec<&Value> = if f.len > 0 {
            let a = j
                .as_array()
                .ok_or_else(|| bad(name.clone(), "not an array"))?;
            if a.len() != f.len {
                return Err(bad(name, format!("{} entries, not {}", a.len(), f.len)));
            }
            a.iter().collect()
        } else {
            vec![j]
        };
        let at = |k: usize| {
            if f.len > 0 {
                format!("{name}[{k}]")
            } else {
                name.clone()
            }
        };
        fn int<T: TryFrom<i128>>(j: &Value, at: String) -> Result<T, DecodeError> {
            let n = j
                .as_u64()
                .map(i128::from)
                .or_else(|| j.as_i64().map(i128::from))
                .ok_or_else(|| bad(at.clone(), "not an integer"))?;
            T::try_from(n).map_err(|_| bad(at, format!("{n} out of range")))
        }
        match value {
            ValueMut::U32(x) => fill(x, &items, |k, j| int(j, at(k)))?,
            ValueMut::I32(x) => fill(x, &items, |k, j| int(j, at(k)))?,
            ValueMut::U64(x) => fill(x, &items, |k, j| int(j, at(k)))?,
            ValueMut::I64(x) => fill(x, &items, |k, j| int(j, at(k)))?,
            ValueMut::F64(x) => fill(x, &items, |k, j| {
                if j.is_null() {
                    Ok(f64::NAN)
                } else {
                    j.as_f64().ok_or_else(|| bad(at(k), "not a number"))
                }
            })?,
            ValueMut::U8(_) | ValueMut::Table(_) => {}
        }
    }
    Ok(())
}

fn fill<T>(
    out: &mut [T],
    items: &[&Value],
    mut one: impl FnMut(usize, &Value) -> Result<T, DecodeError>,
) -> Result<(), DecodeError> {
    for (k, (o, j)) in out.iter_mut().zip(items).enumerate() {
        *o = one(k, j)?;
    }
    Ok(())
}
