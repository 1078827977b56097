//! The SDK's C header, `sdk/include/frictiond_bridge.h`: cbindgen generates it from
//! `src/ffi.rs` and `src/status.rs`; it includes the contract's `frictiond.h` for the payloads.
//! The header is checked in; [`header_is_up_to_date`] fails when it is stale. Regenerate with
//!
//! ```text
//! FRICTIOND_UPDATE_GENERATED=1 cargo test -p frictiond-bridge --test header
//! ```
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::path::{Path, PathBuf};
use std::process::Command;

const REGENERATE: &str =
    "FRICTIOND_UPDATE_GENERATED=1 cargo test -p frictiond-bridge --test header";

fn sdk_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn header_path() -> PathBuf {
    sdk_dir().join("include/frictiond_bridge.h")
}

fn generate() -> String {
    let mut config = cbindgen::Config {
        language: cbindgen::Language::C,
        style: cbindgen::Style::Type,
        cpp_compat: true,
        header: Some(
            "/*
 * frictiond bridge SDK: open a robot's bridge ports, publish samples, wait for commands
 * (libfrictiond_bridge.so / libfrictiond_bridge.a). sdk/README.md is the guide.
 *
 * GENERATED FILE, DO NOT EDIT. cbindgen generates it from sdk/src/ffi.rs and sdk/src/status.rs;
 * regenerate with
 *
 *     FRICTIOND_UPDATE_GENERATED=1 cargo test -p frictiond-bridge --test header
 *
 * Thread safety: a handle belongs to the thread that opened it; handles of different robots
 * are independent; frictiond_bridge_status_name and frictiond_bridge_last_error may be called
 * from any thread.
 */"
            .into(),
        ),
        include_guard: Some("FRICTIOND_BRIDGE_H".into()),
        no_includes: true,
        sys_includes: vec!["stdint.h".into()],
        includes: vec!["frictiond.h".into()],
        documentation: true,
        documentation_style: cbindgen::DocumentationStyle::C99,
        ..Default::default()
    };
    config.parse.parse_deps = false;
    config.export.exclude = vec!["ALL".into()];
    for (rust, c) in [
        ("SensorSample", "frictiond_SensorSample"),
        ("TorqueCommand", "frictiond_TorqueCommand"),
        ("FrictiondBridge", "frictiond_bridge"),
    ] {
        config.export.rename.insert(rust.into(), c.into());
    }
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(sdk_dir().join("src/status.rs"))
        .with_src(sdk_dir().join("src/ffi.rs"))
        .generate()
        .expect("cbindgen failed on sdk/src");
    let mut out = Vec::new();
    bindings.write(&mut out);
    String::from_utf8(out).expect("cbindgen wrote UTF-8")
}

#[test]
fn header_is_up_to_date() {
    let generated = generate();
    let path = header_path();
    if std::env::var_os("FRICTIOND_UPDATE_GENERATED").is_some_and(|v| v == "1") {
        let tmp = path.with_extension(format!("h.tmp.{}", std::process::id()));
        std::fs::write(&tmp, &generated).unwrap();
        std::fs::rename(&tmp, &path).unwrap();
        eprintln!("wrote {}", path.display());
        return;
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "cannot read {} ({e}); run\n    {REGENERATE}",
            path.display()
        )
    });
    if checked_in != generated {
        let line = checked_in
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| checked_in.lines().count().min(generated.lines().count()));
        panic!(
            "{} is out of date with sdk/src (first difference at line {}); regenerate with\n    \
             {REGENERATE}\nand check it in.",
            path.display(),
            line + 1
        );
    }
}

/// Every function and constant a vendor is told about is declared.
#[test]
fn header_declares_the_five_calls_and_the_status_codes() {
    let h = std::fs::read_to_string(header_path()).unwrap();
    for name in [
        "#include \"frictiond.h\"",
        "typedef struct frictiond_bridge frictiond_bridge;",
        "int32_t frictiond_bridge_open(const char *robot, uint32_t mode, frictiond_bridge **out);",
        "int32_t frictiond_bridge_publish(frictiond_bridge *bridge, const frictiond_SensorSample *sample);",
        "int32_t frictiond_bridge_newest_command(frictiond_bridge *bridge, frictiond_TorqueCommand *out);",
        "void frictiond_bridge_close(frictiond_bridge *bridge);",
        "const char *frictiond_bridge_status_name(int32_t status);",
        "const char *frictiond_bridge_last_error(void);",
        "uint32_t frictiond_bridge_abi_version(void);",
        "#define FRICTIOND_BRIDGE_WAIT_FOREVER UINT64_MAX",
    ] {
        assert!(h.contains(name), "{} lacks {name:?}", header_path().display());
    }
    for status in frictiond_bridge::status::ALL {
        let name = frictiond_bridge::status::name(status).to_str().unwrap();
        assert!(
            h.contains(&format!("#define {name} {status}")),
            "{name} = {status} is not in the header"
        );
    }
}

fn compiles(compiler: &str, args: &[&str]) {
    let include = |p: &Path| format!("-I{}", p.display());
    let out = Command::new(compiler)
        .args(args)
        .arg(include(&sdk_dir().join("include")))
        .arg(include(&sdk_dir().join("../shared/contract/include")))
        .output()
        .unwrap_or_else(|e| panic!("`{compiler}` not found ({e}): CI installs gcc and g++"));
    assert!(
        out.status.success(),
        "{compiler} {args:?}:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn header_compiles_as_c_and_cpp() {
    let dir = std::env::temp_dir().join(format!("frictiond-bridge-header-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join("t.c");
    std::fs::write(
        &src,
        "#include \"frictiond_bridge.h\"\nint main(void) { return (int)frictiond_bridge_abi_version(); }\n",
    )
    .unwrap();
    let (s, o) = (src.to_str().unwrap(), dir.join("t.o"));
    let o = o.to_str().unwrap();
    compiles("cc", &["-std=c11", "-Wall", "-Werror", "-c", s, "-o", o]);
    compiles(
        "c++",
        &[
            "-std=c++11",
            "-Wall",
            "-Werror",
            "-x",
            "c++",
            "-c",
            s,
            "-o",
            o,
        ],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
