//! The JSON Schema (draft 2020-12) of a topic's messages, from the payload's field table: every
//! field with its type, length and description (the contract's doc comment, unit included),
//! and the keys the encoder derives.
//!
//! ```
//! use frictiond_contract::topic::Topic;
//! let s = frictiond_record::schema::schema(Topic::Telemetry);
//! assert_eq!(s["title"], "frictiond::Telemetry");
//! assert_eq!(s["properties"]["q_err"]["maxItems"], 7);
//! ```

use frictiond_contract::fields::{Elem, Field, Table};
use frictiond_contract::topic::Topic;
use serde_json::{json, Map, Value};

use crate::extras;

fn scalar(elem: Elem, path: &str, root: &Table) -> Value {
    let int = |min: i64, max: u64| json!({"type": "integer", "minimum": min, "maximum": max});
    match elem {
        Elem::U8 => json!({"type": "string"}),
        Elem::U32 => int(0, u64::from(u32::MAX)),
        Elem::U64 => int(0, u64::MAX),
        Elem::I32 => int(i32::MIN.into(), i32::MAX as u64),
        Elem::I64 => int(i64::MIN, i64::MAX as u64),
        Elem::F64 => json!({"type": ["number", "null"]}),
        Elem::Table(t) => object(t, path, root),
    }
}

fn field(f: &Field, root: &Table) -> Value {
    let mut v = if f.len > 0 && !f.is_text() {
        json!({
            "type": "array", "minItems": f.len, "maxItems": f.len,
            "items": scalar(f.elem, f.name, root),
        })
    } else {
        scalar(f.elem, f.name, root)
    };
    if f.is_text() {
        v["maxLength"] = json!(f.len);
    }
    v["description"] = json!(f.doc);
    v
}

fn object(t: &Table, path: &str, root: &Table) -> Value {
    let mut props: Vec<(String, Value)> = t
        .fields
        .iter()
        .map(|f| (f.name.to_string(), field(f, root)))
        .collect();
    props.extend(extras::schema(path, t, root));
    let required: Vec<&String> = props.iter().map(|(k, _)| k).collect();
    json!({
        "type": "object",
        "properties": props.iter().cloned().collect::<Map<_, _>>(),
        "required": required,
        "additionalProperties": false
    })
}

/// The JSON Schema of `topic`'s messages.
pub fn schema(topic: Topic) -> Value {
    let t = topic.table();
    let mut v = object(t, "", t);
    v["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
    v["title"] = json!(t.type_name);
    v["description"] = json!(t.doc);
    v
}
