//! The header generator: the Rust side of the contract (every struct, field and constant, as
//! Rust lays it out) and the text of `shared/include/frictiond.h` (cbindgen's structs and
//! constants plus a trailer with iceoryx2 type names, sizes, alignments, service names and QoS).
#![allow(dead_code)] // each use of the generator takes a part

use std::fmt::Write as _;
use std::path::PathBuf;

use frictiond_shared::contract::*;
use frictiond_shared::services::{
    Message, Topic, EVENT_NEW_SAMPLE, EVENT_QOS, REALTIME_SUBSCRIBER_BUFFER, SERVICE_ROOT,
};
use frictiond_shared::validate::RejectReason;
use iceoryx2::prelude::ZeroCopySend;

/// Command that rewrites the checked-in header.
pub const REGENERATE: &str =
    "FRICTIOND_UPDATE_HEADER=1 cargo test -p frictiond-shared --test c_header";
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

/// A Rust field type with a known C counterpart. A field of any other type does not compile
/// here until its C type is added.
pub trait CField {
    fn c_field_type() -> CFieldType;
    /// A value, to build a struct literal that names every field.
    fn zero() -> Self;
}

macro_rules! c_scalars {
    ($($t:ty => $c:expr),* $(,)?) => {$(
        impl CField for $t {
            fn c_field_type() -> CFieldType {
                CFieldType { elem: $c.to_string(), len: None }
            }
            fn zero() -> Self {
                <$t>::default()
            }
        }
        impl<const N: usize> CField for [$t; N] {
            fn c_field_type() -> CFieldType {
                CFieldType { elem: $c.to_string(), len: Some(N) }
            }
            fn zero() -> Self {
                [<$t>::default(); N]
            }
        }
    )*};
}
c_scalars!(
    u32 => "uint32_t",
    i32 => "int32_t",
    u64 => "uint64_t",
    i64 => "int64_t",
    f64 => "double",
    Histogram => format!("{TYPE_PREFIX}Histogram"),
);

pub fn field_size<S, F>(_: fn(&S) -> &F) -> usize {
    size_of::<F>()
}

pub fn field_type<S, F: CField>(_: fn(&S) -> &F) -> CFieldType {
    F::c_field_type()
}

/// Lists every struct of the contract with every field. The struct literal names each field
/// without `..`, so a field added to a struct breaks compilation ("missing field") until it is
/// listed here; [`contract_structs_are_complete`] checks the list of structs against
/// `contract::LAYOUT`.
macro_rules! contract_structs {
    ($($t:ident { $($f:ident),* $(,)? })*) => {
        pub fn contract_structs() -> Vec<StructInfo> {
            $(let _every_field_is_listed = $t { $($f: CField::zero()),* };)*
            vec![$(StructInfo {
                name: stringify!($t),
                // SAFETY: type_name only returns the literal given to the derive.
                type_name: unsafe { <$t as ZeroCopySend>::type_name() },
                size: size_of::<$t>(),
                align: align_of::<$t>(),
                fields: vec![$(FieldInfo {
                    name: stringify!($f),
                    offset: core::mem::offset_of!($t, $f),
                    size: field_size(|v: &$t| &v.$f),
                    ty: field_type(|v: &$t| &v.$f),
                }),*],
            }),*]
        }
    };
}
contract_structs! {
    SensorSample {
        abi_version, n_joints, seq, stamp_ns, applied_seq, theta_m, tau, status, reserved,
    }
    TorqueCommand {
        abi_version, n_joints, seq, stamp_ns, u_m, mode, fault,
    }
    Telemetry {
        abi_version, n_joints, seq, stamp_ns, cycle, wake_latency_ns, compute_ns, sample_age_ns,
        state, compensation, fault, mode, pacing, phase_error_ns, flags, reserved, q_d, q_err, tau_f_hat, tau_f_model, e_fric, rho, u_m,
    }
    Histogram {
        count, min_ns, max_ns, sum_ns, buckets,
    }
    LoopStats {
        abi_version, n_joints, seq, stamp_ns, period_ns, start_ns, cycles, overruns,
        missed_samples, stale_episodes, faults, allocations, port_allocations, streams,
        receive_errors, send_errors, connect_errors, rejected, rt_cpu, rt_policy,
        rt_priority, rt_memory_locked, rt_degraded, state, compensation, timing,
        rt_dma_latency_us, pacing,
        e_fric_threshold, wake_latency, compute, sample_age,
    }
    Setpoint {
        abi_version, n_joints, seq, stamp_ns, q_d, qd_dot, valid_for_ns,
    }
    SimTruth {
        abi_version, n_joints, seq, stamp_ns, q, q_dot, theta_m, theta_m_dot, tau, tau_f,
        friction_state, stuck, status,
    }
}

/// Lists every scalar constant of the contract with its Rust value;
/// [`contract_constants_are_complete`] checks the list against `contract.rs`.
macro_rules! contract_constants {
    ($($c:ident),* $(,)?) => {
        #[allow(clippy::unnecessary_cast)] // a u64 constant needs no cast, the others do
        pub fn contract_constants() -> Vec<(&'static str, u64)> {
            vec![$((stringify!($c), $c as u64)),*]
        }
    };
}
contract_constants!(
    ABI_VERSION,
    MAX_JOINTS,
    REJECT_REASONS,
    HIST_BUCKETS,
    APPLIED_NONE,
    STATUS_BRAKES,
    STATUS_ESTOP,
    STATUS_DRIVE_FAULT,
    MODE_HOLD,
    MODE_ACTIVE,
    MODE_FAULT,
    FAULT_STALE,
    FAULT_REJECT_LIMIT,
    FAULT_NON_FINITE,
    FAULT_ESTOP,
    FAULT_DRIVE,
    FAULT_PUBLISH,
    STATE_INIT,
    STATE_ACTIVE,
    STATE_FAULT,
    COMPENSATION_NONE,
    COMPENSATION_MODEL,
    COMPENSATION_OBSERVER,
    TIMING_PERIOD,
    TIMING_SAMPLE,
    TIMING_LOCKSTEP,
    PACING_FREE,
    PACING_LOCKED,
    TELEMETRY_NO_STEP,
    DMA_LATENCY_NOT_HELD,
    POLICY_OTHER,
    POLICY_FIFO,
    DEGRADED_NO_MLOCK,
    DEGRADED_NO_PIN,
    DEGRADED_NO_FIFO,
    SIM_BRAKED,
    SIM_WATCHDOG,
    SIM_INJECTING,
);

/// `pub const` items of `contract.rs` that are not scalars and so have no C macro.
pub const NON_SCALAR_CONSTANTS: &[&str] = &["LAYOUT"];

/// Names of the top-level `pub const` items of `contract.rs`, from its text.
pub fn constants_in_contract_source() -> Vec<String> {
    let source = std::fs::read_to_string(shared_dir().join("src/contract.rs"))
        .expect("read shared/src/contract.rs");
    source
        .lines()
        .filter_map(|line| line.strip_prefix("pub const "))
        .filter(|rest| !rest.starts_with("fn "))
        .filter_map(|rest| rest.split(':').next())
        .map(|name| name.trim().to_string())
        .collect()
}

/// The payload type name of each topic, from [`Message::TOPIC`].
pub fn topic_payloads() -> Vec<(Topic, &'static str)> {
    pub fn entry<M: Message>() -> (Topic, &'static str) {
        let name = core::any::type_name::<M>();
        (M::TOPIC, name.rsplit("::").next().unwrap_or(name))
    }
    let messages = [
        entry::<SensorSample>(),
        entry::<TorqueCommand>(),
        entry::<Telemetry>(),
        entry::<LoopStats>(),
        entry::<Setpoint>(),
        entry::<SimTruth>(),
    ];
    Topic::ALL
        .iter()
        .map(|topic| {
            let matching: Vec<_> = messages.iter().filter(|(t, _)| t == topic).collect();
            assert_eq!(
                matching.len(),
                1,
                "topic {topic:?} must have exactly one payload type in topic_payloads()"
            );
            *matching[0]
        })
        .collect()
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
 * shared/src/contract.rs; shared/tests/c_header.rs appends the trailer from the Rust values of
 * shared/src/contract.rs and shared/src/services.rs. After changing the contract, regenerate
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
        .with_src(shared_dir().join("src/contract.rs"))
        .generate()
        .expect("cbindgen failed on shared/src/contract.rs");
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
        "/* ---- Generated by shared/tests/c_header.rs from the Rust values. ---- */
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
        EVENT_NEW_SAMPLE.as_value(),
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
