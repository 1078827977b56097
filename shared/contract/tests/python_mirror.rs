//! The Python mirror of the contract, `examples/python/frictiond_contract.py` (ctypes, for
//! Python bridges and tools), generated from the contract's tables: every struct with every
//! field, the constants, the services' QoS. [`python_mirror_is_up_to_date`] fails when the
//! checked-in file is stale (regenerate with `FRICTIOND_UPDATE_GENERATED=1 cargo test -p
//! frictiond-contract`); [`python_layout_matches_the_tables`] imports it with python3 and
//! compares every struct's size and every field's name, offset and size with the table.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

mod header;

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::Command;

use frictiond_contract::fields::{Elem, Field};
use frictiond_contract::topic::{
    Topic, EVENT_NEW_SAMPLE, EVENT_QOS, REALTIME_SUBSCRIBER_BUFFER, SERVICE_ROOT,
};
use frictiond_contract::{ABI_VERSION, CONSTANTS, LAYOUT};
use header::{check_generated, REGENERATE};

fn mirror_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/python/frictiond_contract.py")
}

/// `text` as `#` comment lines of at most 96 columns, indented by `indent`.
fn comment(out: &mut String, indent: &str, text: &str) {
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && indent.len() + 2 + line.len() + 1 + word.len() > 96 {
            let _ = writeln!(out, "{indent}# {line}");
            line.clear();
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        let _ = writeln!(out, "{indent}# {line}");
    }
}

fn ctype(f: &Field) -> String {
    let elem = match f.elem {
        Elem::U8 => "ctypes.c_uint8".to_string(),
        Elem::U32 => "ctypes.c_uint32".to_string(),
        Elem::I32 => "ctypes.c_int32".to_string(),
        Elem::U64 => "ctypes.c_uint64".to_string(),
        Elem::I64 => "ctypes.c_int64".to_string(),
        Elem::F64 => "ctypes.c_double".to_string(),
        Elem::Table(t) => t.name.to_string(),
    };
    match (f.len, f.per_joint) {
        (0, _) => elem,
        (_, true) => format!("{elem} * MAX_JOINTS"),
        (n, false) => format!("{elem} * {n}"),
    }
}

fn qos_dict(t: Topic) -> String {
    let q = t.qos();
    format!(
        "dict(history_size={}, subscriber_max_buffer_size={}, subscriber_max_borrowed_samples={}, \
         max_publishers={}, max_subscribers={}, max_nodes={}, enable_safe_overflow={})",
        q.history_size,
        q.subscriber_max_buffer_size,
        q.subscriber_max_borrowed_samples,
        q.max_publishers,
        q.max_subscribers,
        q.max_nodes,
        if q.enable_safe_overflow {
            "True"
        } else {
            "False"
        }
    )
}

fn generate() -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#""""The frictiond contract, ABI v{ABI_VERSION}, for Python bridges and tools: payloads, codes, services, QoS.

GENERATED FILE, DO NOT EDIT. shared/contract/tests/python_mirror.rs writes it from the field
tables of the contract (shared/contract/src/payloads.rs, the source of truth, like
shared/contract/include/frictiond.h); after changing the contract, regenerate with

    {REGENERATE}

Only ctypes, no iceoryx2: importing this module checks the layout, so a wrong declaration fails
at once instead of on the wire. iceoryx2 connects a Python port to a Rust or C port only when the
payload's type name, size and alignment are identical; the type name is what `type_name()`
returns.
"""

import ctypes

# Codes (frictiond.h: FRICTIOND_<NAME>)."#
    );
    for (name, value) in CONSTANTS {
        let _ = writeln!(o, "{name} = {value}");
    }
    for (t, _, _) in LAYOUT {
        let _ = writeln!(o, "\n\nclass {}(ctypes.Structure):", t.name);
        let _ = writeln!(
            o,
            "    \"\"\"frictiond_{}: {}\"\"\"\n",
            t.name,
            t.doc.replace('"', "'")
        );
        let _ = writeln!(o, "    _fields_ = [");
        for f in t.fields {
            comment(&mut o, "        ", f.doc);
            let _ = writeln!(o, "        (\"{}\", {}),", f.name, ctype(f));
        }
        let _ = writeln!(o, "    ]\n");
        let _ = writeln!(
            o,
            "    @staticmethod\n    def type_name() -> str:\n        return \"{}\"",
            t.type_name
        );
    }
    let _ = writeln!(
        o,
        "\n\n# Layout check (frictiond.h has the same static assertions): size, alignment and every\n# field's offset.\n_LAYOUT = {{"
    );
    for (t, size, align) in LAYOUT {
        let offsets: Vec<String> = t
            .fields
            .iter()
            .map(|f| format!("\"{}\": {}", f.name, f.offset))
            .collect();
        let _ = writeln!(
            o,
            "    {}: ({size}, {align}, {{{}}}),",
            t.name,
            offsets.join(", ")
        );
    }
    let _ = writeln!(
        o,
        r#"}}
for _t, (_size, _align, _offsets) in _LAYOUT.items():
    assert ctypes.sizeof(_t) == _size, f"sizeof({{_t.__name__}}) = {{ctypes.sizeof(_t)}}, not {{_size}}"
    assert ctypes.alignment(_t) == _align, f"alignment of {{_t.__name__}} is not {{_align}}"
    assert [f[0] for f in _t._fields_] == list(_offsets), f"{{_t.__name__}} field order"
    for _field, _offset in _offsets.items():
        _actual = getattr(_t, _field).offset
        assert _actual == _offset, f"{{_t.__name__}}.{{_field}} at {{_actual}}, not {{_offset}}"

# Services (frictiond.h trailer; shared/contract/src/topic.rs).
SERVICE_ROOT = "{SERVICE_ROOT}"
EVENT_NEW_SAMPLE = {EVENT_NEW_SAMPLE}  # event id notified after each sample and after each command
REALTIME_SUBSCRIBER_BUFFER = {REALTIME_SUBSCRIBER_BUFFER}  # a real-time reader wants only the newest sample

# QoS each service is created with; frictiond refuses an existing sensor or command service
# without safe overflow or with more than one publisher (one writer per stream).
TOPIC_QOS = {{"#
    );
    for t in Topic::ALL {
        let _ = writeln!(o, "    \"{}\": {},", t.suffix(), qos_dict(t));
    }
    let _ = writeln!(
        o,
        r#"}}
STREAM_QOS = TOPIC_QOS["{}"]  # of the control streams, sensor and command
EVENT_QOS = dict(max_notifiers={}, max_listeners={}, max_nodes={}, event_id_max_value={})


def service_name(robot: str, topic: str) -> str:
    """`{SERVICE_ROOT}/<robot>/<topic>`, topic one of {}."""
    return f"{SERVICE_ROOT}/{{robot}}/{{topic}}""#,
        Topic::Sensor.suffix(),
        EVENT_QOS.max_notifiers,
        EVENT_QOS.max_listeners,
        EVENT_QOS.max_nodes,
        EVENT_QOS.event_id_max_value,
        Topic::ALL
            .iter()
            .map(|t| t.suffix())
            .collect::<Vec<_>>()
            .join(", "),
    );
    o
}

#[test]
fn python_mirror_is_up_to_date() {
    check_generated(&mirror_path(), &generate());
}

/// Imports the checked-in mirror with python3 (its own asserts run) and compares what ctypes
/// lays out with the tables, field by field.
#[test]
fn python_layout_matches_the_tables() {
    let dir = mirror_path().parent().unwrap().to_path_buf();
    let script = "import ctypes, frictiond_contract as c\n\
        for name in [n for n in dir(c) if isinstance(getattr(c, n), type) and issubclass(getattr(c, n), ctypes.Structure)]:\n\
        \x20   t = getattr(c, name)\n\
        \x20   print(name, ctypes.sizeof(t), ' '.join(f'{f}:{getattr(t, f).offset}:{getattr(t, f).size}' for f, _ in t._fields_))\n";
    let out = Command::new("python3")
        .arg("-c")
        .arg(script)
        .current_dir(&dir)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .expect("python3 runs (the tests need it: README)");
    assert!(
        out.status.success(),
        "importing {}: {}",
        mirror_path().display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let mut seen = 0;
    for (t, _, _) in LAYOUT {
        let line = text
            .lines()
            .find(|l| l.split_whitespace().next() == Some(t.name))
            .unwrap_or_else(|| panic!("{} is missing from the Python mirror", t.name));
        let mut parts = line.split_whitespace().skip(1);
        assert_eq!(
            parts.next(),
            Some(t.size.to_string().as_str()),
            "{} size",
            t.name
        );
        let fields: Vec<&str> = parts.collect();
        let expected: Vec<String> = t
            .fields
            .iter()
            .map(|f| format!("{}:{}:{}", f.name, f.offset, f.size()))
            .collect();
        assert_eq!(
            fields, expected,
            "{}: Python fields against the table",
            t.name
        );
        seen += 1;
    }
    assert_eq!(seen, LAYOUT.len());
}
