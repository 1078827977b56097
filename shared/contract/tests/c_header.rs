//! The C header for bridge authors, `shared/contract/include/frictiond.h`.
//!
//! cbindgen generates the structs and constants from `src/payloads.rs`; a trailer generated here
//! from the Rust values adds the iceoryx2 type names, the expected sizes and alignments (with
//! static assertions), the service names and every QoS value. The header is checked in;
//! [`header_is_up_to_date`] fails when it is stale. Regenerate with
//!
//! ```text
//! FRICTIOND_UPDATE_GENERATED=1 cargo test -p frictiond-contract
//! ```
//!
//! [`c_layout_matches_rust`] and [`cpp_header_is_valid_cpp`] compile the checked-in header with
//! the system C and C++ compilers and compare every offset, size, alignment, field type and
//! constant with Rust.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

mod header;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};
use std::process::Command;

use header::*;

#[test]
fn header_is_up_to_date() {
    check_generated(&header_path(), &generate_header());
}

/// The tables cover every byte of every struct: fields in declaration order, each starting
/// where the one before ends, the last ending at the size (the contract has no padding), so a
/// field can be neither missing from a table nor misplaced in one.
#[test]
fn tables_cover_every_byte() {
    for s in contract_structs() {
        let mut at = 0;
        for f in &s.fields {
            assert_eq!(
                f.offset, at,
                "{}.{} starts at {}, not {at}",
                s.name, f.name, f.offset
            );
            at += f.size;
        }
        assert_eq!(
            at, s.size,
            "{}: fields end at {at}, the size is {}",
            s.name, s.size
        );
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
        "constant_list! in src/payloads.rs must list every scalar `pub const` of the file, in \
         source order"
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
        "a C compiler is needed to check shared/contract/include/frictiond.h (install gcc)",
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
        "shared/contract/include/frictiond.h does not match the Rust layout (type=other: the C \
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

/// What the tables say of each field's place is where the value sits in memory: the bytes
/// written field by field at the tables' offsets equal the struct's own bytes.
#[test]
fn table_bytes_are_the_memory_bytes() {
    use frictiond_contract::fields::{to_le_bytes, Fields};
    use frictiond_contract::{LoopStats, SensorSample, Telemetry};
    fn raw<T>(v: &T) -> &[u8] {
        // SAFETY: the contract's structs are plain integers and floats without padding
        // (tables_cover_every_byte); any byte of them may be read.
        unsafe { std::slice::from_raw_parts((v as *const T).cast::<u8>(), size_of::<T>()) }
    }
    let mut s = SensorSample::zeroed();
    s.seq = 0x0102_0304_0506_0708;
    s.theta_m = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7];
    s.status = 0xdead_beef;
    let mut t = Telemetry::zeroed();
    t.phase_error_ns = -5;
    t.rho[6] = 0.25;
    let mut l = LoopStats::zeroed();
    l.rejected[7] = 9;
    l.sample_age.buckets[335] = 3;
    l.rt_cpu = -1;
    let all: [(&dyn Fields, &[u8]); 3] = [(&s, raw(&s)), (&t, raw(&t)), (&l, raw(&l))];
    for (fields, memory) in all {
        assert_eq!(to_le_bytes(fields), memory, "{}", fields.table().name);
    }
}
