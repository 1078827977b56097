//! The C header for bridge authors, `shared/include/frictiond.h`.
//!
//! cbindgen generates the structs and constants from `src/contract.rs`; a trailer generated here
//! from the Rust values adds the iceoryx2 type names, the expected sizes and alignments (with
//! static assertions), the service names and every QoS value. The header is checked in;
//! [`header_is_up_to_date`] fails when it is stale. Regenerate with
//!
//! ```text
//! FRICTIOND_UPDATE_HEADER=1 cargo test -p frictiond-shared --test c_header
//! ```
//!
//! [`c_layout_matches_rust`] and [`cpp_header_is_valid_cpp`] compile the checked-in header with
//! the system C and C++ compilers and compare every offset, size, alignment, field type and
//! constant with Rust.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};
use std::process::Command;

use frictiond_shared::contract::*;
use frictiond_shared::services::{
    Message, Topic, EVENT_NEW_SAMPLE, EVENT_QOS, REALTIME_SUBSCRIBER_BUFFER, SERVICE_ROOT,
};
use frictiond_shared::validate::RejectReason;
use iceoryx2::prelude::ZeroCopySend;

/// Command that rewrites the checked-in header.
const REGENERATE: &str = "FRICTIOND_UPDATE_HEADER=1 cargo test -p frictiond-shared --test c_header";
/// Prefix of every C struct name: `frictiond_SensorSample`.
const TYPE_PREFIX: &str = "frictiond_";
/// Prefix of every C macro: `FRICTIOND_MAX_JOINTS`.
const MACRO_PREFIX: &str = "FRICTIOND_";

// ---------------------------------------------------------------------------------------------
// The Rust side: every struct with every field, and every constant.

/// One field of a contract struct, as Rust lays it out.
struct FieldInfo {
    name: &'static str,
    offset: usize,
    size: usize,
    ty: CFieldType,
}

/// One contract struct, as Rust lays it out.
struct StructInfo {
    name: &'static str,
    type_name: &'static str,
    size: usize,
    align: usize,
    fields: Vec<FieldInfo>,
}

impl StructInfo {
    fn c_name(&self) -> String {
        format!("{TYPE_PREFIX}{}", self.name)
    }
}

/// The C type a field must have: `elem` or `elem[len]`.
struct CFieldType {
    elem: String,
    len: Option<usize>,
}

impl CFieldType {
    /// The type of a pointer to the field, for `_Generic`.
    fn c_pointer(&self) -> String {
        match self.len {
            None => format!("{} *", self.elem),
            Some(n) => format!("{} (*)[{n}]", self.elem),
        }
    }

    /// The declared type of the field, for `std::is_same`.
    fn cpp_type(&self) -> String {
        match self.len {
            None => self.elem.clone(),
            Some(n) => format!("{}[{n}]", self.elem),
        }
    }
}

/// A Rust field type with a known C counterpart. A field of any other type does not compile
/// here until its C type is added.
trait CField {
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

fn field_size<S, F>(_: fn(&S) -> &F) -> usize {
    size_of::<F>()
}

fn field_type<S, F: CField>(_: fn(&S) -> &F) -> CFieldType {
    F::c_field_type()
}

/// Lists every struct of the contract with every field. The struct literal names each field
/// without `..`, so a field added to a struct breaks compilation ("missing field") until it is
/// listed here; [`contract_structs_are_complete`] checks the list of structs against
/// `contract::LAYOUT`.
macro_rules! contract_structs {
    ($($t:ident { $($f:ident),* $(,)? })*) => {
        fn contract_structs() -> Vec<StructInfo> {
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
        abi_version, n_joints, seq, stamp_ns, theta_m, tau, status, reserved,
    }
    TorqueCommand {
        abi_version, n_joints, seq, stamp_ns, u_m, mode, fault,
    }
    Telemetry {
        abi_version, n_joints, seq, stamp_ns, cycle, wake_latency_ns, compute_ns, sample_age_ns,
        state, compensation, fault, mode, q_d, q_err, tau_f_hat, tau_f_model, e_fric, rho, u_m,
    }
    Histogram {
        count, min_ns, max_ns, sum_ns, buckets,
    }
    LoopStats {
        abi_version, n_joints, seq, stamp_ns, period_ns, start_ns, cycles, overruns,
        missed_samples, stale_episodes, faults, allocations, port_allocations, streams,
        receive_errors, send_errors, connect_errors, rejected, rt_cpu, rt_policy,
        rt_priority, rt_memory_locked, rt_degraded, state, compensation, timing,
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
        fn contract_constants() -> Vec<(&'static str, u64)> {
            vec![$((stringify!($c), $c as u64)),*]
        }
    };
}
contract_constants!(
    ABI_VERSION,
    MAX_JOINTS,
    REJECT_REASONS,
    HIST_BUCKETS,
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
const NON_SCALAR_CONSTANTS: &[&str] = &["LAYOUT"];

/// Names of the top-level `pub const` items of `contract.rs`, from its text.
fn constants_in_contract_source() -> Vec<String> {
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
fn topic_payloads() -> Vec<(Topic, &'static str)> {
    fn entry<M: Message>() -> (Topic, &'static str) {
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

fn shared_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn header_path() -> PathBuf {
    shared_dir().join("include/frictiond.h")
}

/// `SensorSample` -> `SENSOR_SAMPLE`.
fn upper_snake(camel: &str) -> String {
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
fn macro_case(s: &str) -> String {
    s.to_ascii_uppercase().replace(['-', ' '], "_")
}

fn header_comment() -> String {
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

fn generate_header() -> String {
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
fn trailer(structs: &[StructInfo]) -> String {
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

// ---------------------------------------------------------------------------------------------
// Tests.

#[test]
fn header_is_up_to_date() {
    let generated = generate_header();
    let path = header_path();
    if std::env::var_os("FRICTIOND_UPDATE_HEADER").is_some_and(|v| v == "1") {
        std::fs::create_dir_all(path.parent().unwrap()).expect("create shared/include");
        // Write then rename, so a test reading the header in parallel never sees half of it.
        let tmp = path.with_extension(format!("h.tmp.{}", std::process::id()));
        std::fs::write(&tmp, &generated).expect("write the header");
        std::fs::rename(&tmp, &path).expect("replace the header");
        eprintln!("wrote {}", path.display());
        return;
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_else(|e| {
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
             then review `git diff shared/include/frictiond.h` and check it in.",
            path.display(),
            first_difference + 1,
            line(&checked_in),
            line(&generated),
        );
    }
}

#[test]
fn contract_structs_are_complete() {
    let structs = contract_structs();
    let listed: Vec<&str> = structs.iter().map(|s| s.name).collect();
    let layout: Vec<&str> = LAYOUT.iter().map(|(name, _, _)| *name).collect();
    assert_eq!(
        listed, layout,
        "contract_structs! in tests/c_header.rs must list exactly the structs of contract::LAYOUT"
    );
    for (s, (_, size, align)) in structs.iter().zip(LAYOUT) {
        assert_eq!((s.size, s.align), (size, align), "{}", s.name);
        for pair in s.fields.windows(2) {
            assert!(
                pair[0].offset < pair[1].offset,
                "{}: list `{}` before `{}`, in declaration order",
                s.name,
                pair[1].name,
                pair[0].name
            );
        }
    }
}

#[test]
fn contract_constants_are_complete() {
    let mut in_source = constants_in_contract_source();
    in_source.retain(|name| !NON_SCALAR_CONSTANTS.contains(&name.as_str()));
    let listed: Vec<String> = contract_constants()
        .iter()
        .map(|(name, _)| name.to_string())
        .collect();
    assert_eq!(
        listed, in_source,
        "contract_constants! in tests/c_header.rs must list every scalar `pub const` of \
         contract.rs, in source order"
    );
}

/// A directory under the system temp dir, removed on drop (also when a test fails).
struct TempDir(PathBuf);

impl TempDir {
    fn new(test: &str) -> Self {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let dir =
            std::env::temp_dir().join(format!("frictiond-{test}-{}-{nanos}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("create a temp dir");
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs `program args`, failing clearly when the program is missing or the command fails.
fn run(program: &str, args: &[&str], cwd: &Path, missing: &str) -> String {
    let output = match Command::new(program).args(args).current_dir(cwd).output() {
        Ok(o) => o,
        Err(e) if e.kind() == ErrorKind::NotFound => panic!("`{program}` not found: {missing}"),
        Err(e) => panic!("cannot run `{program}`: {e}"),
    };
    assert!(
        output.status.success(),
        "`{program} {}` failed ({}):\n{}{}",
        args.join(" "),
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).expect("UTF-8 output")
}

fn include_dir() -> String {
    header_path()
        .parent()
        .unwrap()
        .to_str()
        .expect("UTF-8 path")
        .to_string()
}

/// A C program that prints, one per line, `struct <name> size=<n> align=<n>`,
/// `field <struct> <field> offset=<n> size=<n> type=<C type, or other>` and
/// `const <name> <value>`.
fn c_program(structs: &[StructInfo], constants: &[(&str, u64)]) -> String {
    let mut c = String::from(
        "#include <stddef.h>\n#include <stdint.h>\n#include <stdio.h>\n#include \"frictiond.h\"\n\n\
         int main(void) {\n",
    );
    for s in structs {
        let cn = s.c_name();
        let _ = writeln!(
            c,
            "    printf(\"struct {} size=%zu align=%zu\\n\", sizeof({cn}), (size_t)_Alignof({cn}));",
            s.name
        );
        for f in &s.fields {
            let _ = writeln!(
                c,
                "    printf(\"field {} {} offset=%zu size=%zu type=%s\\n\", offsetof({cn}, {f}), \
                 sizeof((({cn} *)0)->{f}), \
                 _Generic(&(({cn} *)0)->{f}, {ptr}: \"{ty}\", default: \"other\"));",
                s.name,
                f.name,
                f = f.name,
                ptr = f.ty.c_pointer(),
                ty = f.ty.cpp_type(),
            );
        }
    }
    for (name, _) in constants {
        let _ = writeln!(
            c,
            "    printf(\"const {name} %llu\\n\", (unsigned long long)({MACRO_PREFIX}{name}));"
        );
    }
    c.push_str("    return 0;\n}\n");
    c
}

#[test]
fn c_layout_matches_rust() {
    let structs = contract_structs();
    let constants = contract_constants();
    let dir = TempDir::new("c-layout");
    std::fs::write(dir.0.join("layout.c"), c_program(&structs, &constants)).unwrap();
    let include = include_dir();
    run(
        "cc",
        &[
            "-std=c11",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Werror",
            "-I",
            &include,
            "layout.c",
            "-o",
            "layout",
        ],
        &dir.0,
        "a C compiler is needed to check shared/include/frictiond.h (install gcc)",
    );
    let printed = run(
        dir.0.join("layout").to_str().unwrap(),
        &[],
        &dir.0,
        "the compiled layout program vanished",
    );

    let mut expected = BTreeMap::new();
    for s in &structs {
        expected.insert(
            format!("struct {}", s.name),
            format!("size={} align={}", s.size, s.align),
        );
        for f in &s.fields {
            expected.insert(
                format!("field {} {}", s.name, f.name),
                format!(
                    "offset={} size={} type={}",
                    f.offset,
                    f.size,
                    f.ty.cpp_type()
                ),
            );
        }
    }
    for (name, value) in &constants {
        expected.insert(format!("const {name}"), value.to_string());
    }
    let mut actual = BTreeMap::new();
    for line in printed.lines() {
        let mut words = line.splitn(3, ' ');
        let (kind, name, rest) = (words.next(), words.next(), words.next());
        let (key, value) = match (kind, name, rest) {
            (Some("field"), Some(s), Some(rest)) => {
                let (f, v) = rest.split_once(' ').expect("field line");
                (format!("field {s} {f}"), v.to_string())
            }
            (Some(k), Some(n), Some(v)) => (format!("{k} {n}"), v.to_string()),
            _ => panic!("unexpected output line {line:?}"),
        };
        actual.insert(key, value);
    }

    let mut mismatches = Vec::new();
    for (key, want) in &expected {
        match actual.get(key) {
            Some(got) if got == want => {}
            Some(got) => mismatches.push(format!("{key}: Rust {want}, C {got}")),
            None => mismatches.push(format!("{key}: missing from the C output")),
        }
    }
    assert_eq!(actual.len(), expected.len(), "C printed extra lines");
    assert!(
        mismatches.is_empty(),
        "shared/include/frictiond.h does not match the Rust layout (type=other: the C \
         field has a different type):\n  {}\n\
         If the Rust side is right, regenerate the header with\n    {REGENERATE}",
        mismatches.join("\n  ")
    );
}

#[test]
fn cpp_header_is_valid_cpp() {
    let structs = contract_structs();
    let mut cpp = String::from(
        "#include <cstddef>\n#include <cstdint>\n#include <type_traits>\n#include \"frictiond.h\"\n\n",
    );
    for s in &structs {
        let cn = s.c_name();
        let _ = writeln!(
            cpp,
            "static_assert(sizeof({cn}) == {} && alignof({cn}) == {}, \"{} size/align\");",
            s.size, s.align, s.name
        );
        let _ = writeln!(
            cpp,
            "static_assert(std::is_standard_layout<{cn}>::value && std::is_trivial<{cn}>::value, \"{} is plain data\");",
            s.name
        );
        for f in &s.fields {
            let _ = writeln!(
                cpp,
                "static_assert(offsetof({cn}, {fname}) == {} && sizeof({cn}::{fname}) == {} && \
                 std::is_same<decltype({cn}::{fname}), {}>::value, \"{}.{fname}\");",
                f.offset,
                f.size,
                f.ty.cpp_type(),
                s.name,
                fname = f.name,
            );
        }
    }
    let dir = TempDir::new("cpp-header");
    std::fs::write(dir.0.join("header.cpp"), cpp).unwrap();
    let include = include_dir();
    let args = [
        "-std=c++17",
        "-Wall",
        "-Wextra",
        "-Wpedantic",
        "-Werror",
        "-fsyntax-only",
        "-I",
        &include,
        "header.cpp",
    ];
    // No silent skip: a machine without c++ fails here (CI installs the compilers).
    run(
        "c++",
        &args,
        &dir.0,
        "install a C++ compiler (g++); CI installs it",
    );
}

/// docs/CONTRACT.md states every payload's size and every field's offset; they must match Rust.
#[test]
fn contract_md_matches_the_layout() {
    let doc = std::fs::read_to_string(shared_dir().join("../docs/CONTRACT.md")).unwrap();
    let structs = contract_structs();
    let mut problems = Vec::new();
    for s in &structs {
        let heading = format!("### `{}` (", s.type_name);
        let Some(start) = doc.find(&heading) else {
            problems.push(format!("{}: no section {heading:?}", s.name));
            continue;
        };
        let section = &doc[start..];
        let end = section[4..].find("\n### ").map_or(section.len(), |e| e + 4);
        let section = &section[..end];
        let size: usize = section[heading.len()..]
            .split_whitespace()
            .next()
            .and_then(|n| n.parse().ok())
            .unwrap_or(0);
        if size != s.size {
            problems.push(format!(
                "{}: documented size {size}, Rust {}",
                s.name, s.size
            ));
        }
        // Rows: | offset | `field`[, `field`] | ...
        let mut documented = Vec::new();
        let mut in_layout_table = false;
        for row in section.lines() {
            in_layout_table = match row {
                r if r.starts_with("| offset |") => true,
                r if r.starts_with('|') => in_layout_table,
                _ => false,
            };
            if !in_layout_table {
                continue;
            }
            let cols: Vec<&str> = row.split('|').map(str::trim).collect();
            let Ok(offset) = cols[1].parse::<usize>() else {
                continue;
            };
            let names: Vec<&str> = cols[2]
                .split(',')
                .map(|n| n.trim().trim_matches('`'))
                .collect();
            let mut expected = offset;
            for name in names {
                match s.fields.iter().find(|f| f.name == name) {
                    Some(f) if f.offset == expected => expected += f.size,
                    Some(f) => problems.push(format!(
                        "{}.{name}: documented offset {expected}, Rust {}",
                        s.name, f.offset
                    )),
                    None => problems.push(format!("{}: documents unknown field {name}", s.name)),
                }
                documented.push(name.to_string());
            }
        }
        // Histogram's fields are described in prose; every other payload has a full table.
        if s.name != "Histogram" {
            for f in &s.fields {
                if !documented.iter().any(|d| d == f.name) {
                    problems.push(format!("{}.{}: not documented", s.name, f.name));
                }
            }
        }
    }
    assert!(
        problems.is_empty(),
        "docs/CONTRACT.md disagrees with shared/src/contract.rs:\n{}",
        problems.join("\n")
    );
}
