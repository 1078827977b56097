//! The header generator: the Rust side of the contract (every struct, field and constant, as
//! Rust lays it out) and the text of `shared/contract/include/frictiond.h` (cbindgen's structs and
//! constants plus a trailer with iceoryx2 type names, sizes, alignments, service names and QoS).
#![allow(dead_code)] // each use of the generator takes a part

use std::fmt::Write as _;
use std::path::PathBuf;

use frictiond_contract::fields::{Elem, Field};
use frictiond_contract::topic::{
    Topic, EVENT_NEW_SAMPLE, EVENT_QOS, REALTIME_SUBSCRIBER_BUFFER, SERVICE_ROOT,
};
use frictiond_contract::RejectReason;
use frictiond_contract::*;

/// Command that rewrites every checked-in file generated from the contract.
pub const REGENERATE: &str = "FRICTIOND_UPDATE_GENERATED=1 cargo test -p frictiond-contract";

/// Fails when the checked-in `path` differs from `generated`, naming the first different line;
/// with `FRICTIOND_UPDATE_GENERATED=1` rewrites it instead.
pub fn check_generated(path: &std::path::Path, generated: &str) {
    if std::env::var_os("FRICTIOND_UPDATE_GENERATED").is_some_and(|v| v == "1") {
        std::fs::create_dir_all(path.parent().expect("a file in a directory"))
            .expect("create the directory");
        // Write then rename, so a test reading the file in parallel never sees half of it.
        let tmp = path.with_extension(format!("tmp.{}", std::process::id()));
        std::fs::write(&tmp, generated).expect("write the generated file");
        std::fs::rename(&tmp, path).expect("replace the generated file");
        eprintln!("wrote {}", path.display());
        return;
    }
    let checked_in = std::fs::read_to_string(path).unwrap_or_else(|e| {
        panic!(
            "cannot read {} ({e}); generate it with\n    {REGENERATE}",
            path.display()
        )
    });
    if checked_in != generated {
        let first_difference = checked_in
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| checked_in.lines().count().min(generated.lines().count()));
        let line = |s: &str| {
            s.lines()
                .nth(first_difference)
                .unwrap_or("<end of file>")
                .to_string()
        };
        panic!(
            "{} is out of date with the Rust contract.\n\
             First difference at line {}:\n  checked in: {}\n  generated:  {}\n\
             Regenerate it with\n    {REGENERATE}\n\
             then review the diff and check it in.",
            path.display(),
            first_difference + 1,
            line(&checked_in),
            line(generated),
        );
    }
}
/// Prefix of every C struct name: `frictiond_SensorSample`.
pub const TYPE_PREFIX: &str = "frictiond_";
/// Prefix of every C macro: `FRICTIOND_MAX_JOINTS`.
pub const MACRO_PREFIX: &str = "FRICTIOND_";

// ---------------------------------------------------------------------------------------------
// The Rust side: every struct with every field, and every constant.

/// One field of a contract struct, as Rust lays it out.
pub struct FieldInfo {
    pub name: &'static str,
    pub offset: usize,
    pub size: usize,
    pub ty: CFieldType,
}

/// One contract struct, as Rust lays it out.
pub struct StructInfo {
    pub name: &'static str,
    pub type_name: &'static str,
    pub size: usize,
    pub align: usize,
    pub fields: Vec<FieldInfo>,
}

impl StructInfo {
    pub fn c_name(&self) -> String {
        format!("{TYPE_PREFIX}{}", self.name)
    }
}

/// The C type a field must have: `elem` or `elem[len]`.
pub struct CFieldType {
    pub elem: String,
    pub len: Option<usize>,
}

impl CFieldType {
    /// The type of a pointer to the field, for `_Generic`.
    pub fn c_pointer(&self) -> String {
        match self.len {
            None => format!("{} *", self.elem),
            Some(n) => format!("{} (*)[{n}]", self.elem),
        }
    }

    /// The declared type of the field, for `std::is_same`.
    pub fn cpp_type(&self) -> String {
        match self.len {
            None => self.elem.clone(),
            Some(n) => format!("{}[{n}]", self.elem),
        }
    }
}

/// The C type of a field of the table.
pub fn c_field_type(f: &Field) -> CFieldType {
    let elem = match f.elem {
        Elem::U8 => "uint8_t".to_string(),
        Elem::U32 => "uint32_t".to_string(),
        Elem::I32 => "int32_t".to_string(),
        Elem::U64 => "uint64_t".to_string(),
        Elem::I64 => "int64_t".to_string(),
        Elem::F64 => "double".to_string(),
        Elem::Table(t) => format!("{TYPE_PREFIX}{}", t.name),
    };
    CFieldType {
        elem,
        len: (f.len > 0).then_some(f.len),
    }
}

/// Every struct of the contract with every field, from the contract's tables (`LAYOUT`).
pub fn contract_structs() -> Vec<StructInfo> {
    LAYOUT
        .iter()
        .map(|(t, _, _)| StructInfo {
            name: t.name,
            type_name: t.type_name,
            size: t.size,
            align: t.align,
            fields: t
                .fields
                .iter()
                .map(|f| FieldInfo {
                    name: f.name,
                    offset: f.offset,
                    size: f.size(),
                    ty: c_field_type(f),
                })
                .collect(),
        })
        .collect()
}

/// Every scalar constant of the contract with its Rust value (`CONSTANTS`).
pub fn contract_constants() -> Vec<(&'static str, u64)> {
    CONSTANTS.iter().map(|(n, v)| (*n, *v as u64)).collect()
}

/// `pub const` items of `contract.rs` that are not scalars and so have no C macro.
pub const NON_SCALAR_CONSTANTS: &[&str] = &["LAYOUT"];

/// Names of the top-level `pub const` items of `contract.rs`, from its text.
pub fn constants_in_contract_source() -> Vec<String> {
    let source = std::fs::read_to_string(shared_dir().join("src/payloads.rs"))
        .expect("read shared/contract/src/payloads.rs");
    source
        .lines()
        .filter_map(|line| line.strip_prefix("pub const "))
        .filter(|rest| !rest.starts_with("fn "))
        .filter_map(|rest| rest.split(':').next())
        .map(|name| name.trim().to_string())
        .collect()
}

/// The payload struct name of each topic ([`Topic::table`]).
pub fn topic_payloads() -> Vec<(Topic, &'static str)> {
    Topic::ALL.iter().map(|t| (*t, t.table().name)).collect()
}

// ---------------------------------------------------------------------------------------------
// Header generation.

pub fn shared_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn header_path() -> PathBuf {
    shared_dir().join("include/frictiond.h")
}

/// `SensorSample` -> `SENSOR_SAMPLE`.
pub fn upper_snake(camel: &str) -> String {
    let mut out = String::new();
    for (i, c) in camel.chars().enumerate() {
        if c.is_ascii_uppercase() && i > 0 {
            out.push('_');
        }
        out.push(c.to_ascii_uppercase());
    }
    out
}

/// `sim-truth` -> `SIM_TRUTH`.
pub fn macro_case(s: &str) -> String {
    s.to_ascii_uppercase().replace(['-', ' '], "_")
}

pub fn header_comment() -> String {
    format!(
        "/*
 * frictiond contract, ABI v{ABI_VERSION}: payloads, constants, iceoryx2 type names, service names
 * and QoS, for bridges written in C or C++ (the static assertions need C11 or C++11).
 *
 * GENERATED FILE, DO NOT EDIT. cbindgen generates the structs and constants from
 * shared/contract/src/payloads.rs; shared/contract/tests/c_header.rs appends the trailer from
 * the Rust values of the frictiond-contract crate. After changing the contract, regenerate
 * with
 *
 *     {REGENERATE}
 *
 * and check the result in. Units are SI (rad, rad/s, Nm, J, s); times are CLOCK_MONOTONIC
 * nanoseconds. Field order is layout order; the static assertions at the end of this file let
 * the compiler check the layout.
 */"
    )
}

pub fn generate_header() -> String {
    let structs = contract_structs();
    let mut config = cbindgen::Config {
        language: cbindgen::Language::C,
        style: cbindgen::Style::Both,
        cpp_compat: true,
        header: Some(header_comment()),
        include_guard: Some("FRICTIOND_H".into()),
        no_includes: true,
        sys_includes: vec!["stdint.h".into()],
        trailer: Some(trailer(&structs)),
        documentation: true,
        documentation_style: cbindgen::DocumentationStyle::C99,
        ..Default::default()
    };
    config.parse.parse_deps = false;
    config.export.include = structs.iter().map(|s| s.name.to_string()).collect();
    config.export.item_types = vec![cbindgen::ItemType::Structs, cbindgen::ItemType::Constants];
    // Constants get the macro prefix, structs their own: FRICTIOND_MAX_JOINTS, frictiond_SensorSample.
    config.export.prefix = Some(MACRO_PREFIX.into());
    config.export.renaming_overrides_prefixing = true;
    for s in &structs {
        config.export.rename.insert(s.name.into(), s.c_name());
    }
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(shared_dir().join("src/payloads.rs"))
        .generate()
        .expect("cbindgen failed on shared/contract/src/payloads.rs");
    let mut out = Vec::new();
    bindings.write(&mut out);
    String::from_utf8(out).expect("cbindgen wrote UTF-8")
}

/// Everything cbindgen cannot know, from the Rust values.
pub fn trailer(structs: &[StructInfo]) -> String {
    let p = MACRO_PREFIX;
    let mut t = String::new();
    let w = &mut t;
    let _ = writeln!(
        w,
        "/* ---- Generated by shared/contract/tests/c_header.rs from the Rust values. ---- */
/* cbindgen closes its include guard before the trailer, so the trailer has its own. */
#ifndef {p}H_TRAILER
#define {p}H_TRAILER
"
    );

    let _ = writeln!(
        w,
        "/* Static assertions, active in C11 and C++11 and later. */
#if defined(__cplusplus)
#define {p}STATIC_ASSERT(cond, msg) static_assert(cond, msg)
#define {p}ALIGNOF(type) alignof(type)
#elif defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L
#define {p}STATIC_ASSERT(cond, msg) _Static_assert(cond, msg)
#define {p}ALIGNOF(type) _Alignof(type)
#else
#define {p}STATIC_ASSERT(cond, msg)
#endif
"
    );

    let _ = writeln!(
        w,
        "/* iceoryx2 payload type names: a bridge declares exactly these, with the size and
 * alignment below (C: iox2_service_builder_pub_sub_set_payload_type_details; C++: a static
 * IOX2_TYPE_NAME member), or iceoryx2 refuses to connect it to frictiond. */"
    );
    for s in structs {
        let _ = writeln!(
            w,
            "#define {p}{}_TYPE_NAME \"{}\"",
            upper_snake(s.name),
            s.type_name
        );
    }
    let _ = writeln!(w);

    let _ = writeln!(
        w,
        "/* Size and alignment of each struct [bytes], ABI v{ABI_VERSION}. */"
    );
    for s in structs {
        let n = upper_snake(s.name);
        let _ = writeln!(w, "#define {p}{n}_SIZE {}", s.size);
        let _ = writeln!(w, "#define {p}{n}_ALIGN {}", s.align);
    }
    let _ = writeln!(w);
    for s in structs {
        let (n, c) = (upper_snake(s.name), s.c_name());
        let _ = writeln!(
            w,
            "{p}STATIC_ASSERT(sizeof({c}) == {p}{n}_SIZE, \"size of {c} differs from ABI v{ABI_VERSION}\");"
        );
        let _ = writeln!(
            w,
            "{p}STATIC_ASSERT({p}ALIGNOF({c}) == {p}{n}_ALIGN, \"alignment of {c} differs from ABI v{ABI_VERSION}\");"
        );
    }
    let _ = writeln!(w);

    let example = format!("{SERVICE_ROOT}/sim/{}", Topic::Sensor.suffix());
    let _ = writeln!(
        w,
        "/* Service names: \"{SERVICE_ROOT}/<robot>/<suffix>\", e.g. \"{example}\".
 * {p}SERVICE_NAME(\"sim\", {p}SENSOR_SERVICE_SUFFIX) builds one from string literals. */
#define {p}SERVICE_ROOT \"{SERVICE_ROOT}\"
#define {p}SERVICE_NAME(robot, suffix) {p}SERVICE_ROOT \"/\" robot \"/\" suffix"
    );
    for topic in Topic::ALL {
        let _ = writeln!(
            w,
            "#define {p}{}_SERVICE_SUFFIX \"{}\"",
            macro_case(topic.suffix()),
            topic.suffix()
        );
    }
    let _ = writeln!(w);

    let _ = writeln!(
        w,
        "/* Publish-subscribe services: payload and QoS. A port opens the existing service without
 * requirements and creates it with exactly these values when it does not exist yet. */"
    );
    for (topic, payload) in topic_payloads() {
        let n = macro_case(topic.suffix());
        let q = topic.qos();
        let _ = writeln!(w, "/* {}: {TYPE_PREFIX}{payload} */", topic.suffix());
        let _ = writeln!(w, "#define {p}{n}_PAYLOAD {TYPE_PREFIX}{payload}");
        let _ = writeln!(
            w,
            "#define {p}{n}_PAYLOAD_TYPE_NAME {p}{}_TYPE_NAME",
            upper_snake(payload)
        );
        let _ = writeln!(w, "#define {p}{n}_HISTORY_SIZE {}", q.history_size);
        let _ = writeln!(
            w,
            "#define {p}{n}_SUBSCRIBER_MAX_BUFFER_SIZE {}",
            q.subscriber_max_buffer_size
        );
        let _ = writeln!(
            w,
            "#define {p}{n}_SUBSCRIBER_MAX_BORROWED_SAMPLES {}",
            q.subscriber_max_borrowed_samples
        );
        let _ = writeln!(w, "#define {p}{n}_MAX_PUBLISHERS {}", q.max_publishers);
        let _ = writeln!(w, "#define {p}{n}_MAX_SUBSCRIBERS {}", q.max_subscribers);
        let _ = writeln!(w, "#define {p}{n}_MAX_NODES {}", q.max_nodes);
        let _ = writeln!(
            w,
            "#define {p}{n}_ENABLE_SAFE_OVERFLOW {}",
            u8::from(q.enable_safe_overflow)
        );
        let _ = writeln!(
            w,
            "#define {p}{n}_HAS_EVENT {}",
            u8::from(topic.has_event())
        );
    }
    let _ = writeln!(w);

    let event_services: Vec<&str> = Topic::ALL
        .iter()
        .filter(|t| t.has_event())
        .map(|t| t.suffix())
        .collect();
    let _ = writeln!(
        w,
        "/* Event services, same names as their streams ({}), all with this QoS. */
#define {p}EVENT_MAX_NOTIFIERS {}
#define {p}EVENT_MAX_LISTENERS {}
#define {p}EVENT_MAX_NODES {}
#define {p}EVENT_ID_MAX_VALUE {}
/* Event id notified after each sensor sample and after each command. */
#define {p}EVENT_NEW_SAMPLE {}
",
        event_services.join(", "),
        EVENT_QOS.max_notifiers,
        EVENT_QOS.max_listeners,
        EVENT_QOS.max_nodes,
        EVENT_QOS.event_id_max_value,
        EVENT_NEW_SAMPLE,
    );

    let _ = writeln!(
        w,
        "/* Buffer size real-time subscribers request (frictiond on sensor and setpoint, bridges on
 * command): they only ever want the newest sample. */
#define {p}REALTIME_SUBSCRIBER_BUFFER {REALTIME_SUBSCRIBER_BUFFER}
"
    );

    let _ = writeln!(
        w,
        "/* Indices into {TYPE_PREFIX}LoopStats.rejected, by reject reason (room for {p}REJECT_REASONS). */"
    );
    for r in RejectReason::ALL {
        let _ = writeln!(
            w,
            "#define {p}REJECT_{} {}",
            macro_case(r.name()),
            r.index()
        );
    }
    let _ = writeln!(w, "\n#endif  /* {p}H_TRAILER */");
    t
}
