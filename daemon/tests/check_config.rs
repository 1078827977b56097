//! `frictiond check-config`: both shipped configurations validate; each invalid configuration
//! gives exit code 2 and one message naming the offending key and the rule.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const FRICTIOND: &str = env!("CARGO_BIN_EXE_frictiond");

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../config")
        .join(name)
}

fn check(path: &Path) -> Output {
    Command::new(FRICTIOND)
        .arg("check-config")
        .arg(path)
        .output()
        .expect("frictiond runs")
}

/// Sets `key = value` in `[table]` of a TOML text (appending it if absent); `None` removes it.
fn set(text: &str, table: &str, key: &str, value: Option<&str>) -> String {
    let mut out = Vec::new();
    let mut current = String::new();
    let mut done = false;
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        let t = line.trim();
        if t.starts_with('[') {
            current = t.trim_matches(|c| c == '[' || c == ']').to_string();
        }
        let is_key = current == table && t.split('=').next().map(str::trim) == Some(key);
        if is_key {
            if let Some(v) = value {
                out.push(format!("{key} = {v}"));
            }
            done = true;
            continue;
        }
        out.push(line.to_string());
        let table_ends = lines.peek().is_none_or(|l| l.trim().starts_with('['));
        if current == table && !done && table_ends {
            if let Some(v) = value {
                out.push(format!("{key} = {v}"));
            }
            done = true;
        }
    }
    assert!(done, "[{table}] not found");
    out.join("\n") + "\n"
}

fn temp_file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("frictiond-check-config-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn shipped_configurations_validate() {
    for name in [
        "dlr-medical.toml",
        "dlr-medical-1khz.toml",
        "panda.toml",
        "ur5.toml",
    ] {
        let out = check(&shipped(name));
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{name}: {}{stdout}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(stdout.contains("is valid"), "{stdout}");
        assert!(stdout.contains("condition (38)"), "{stdout}");
        assert!(
            !stdout.contains("warning"),
            "{name} should validate without warnings: {stdout}"
        );
    }
}

#[test]
fn invalid_configurations_exit_2_naming_the_key() {
    let base = std::fs::read_to_string(shipped("dlr-medical.toml")).unwrap();
    let diag_k_t = Some("[15000.0, 15000.0, 15000.0, 11000.0, 11000.0, 7500.0, 7500.0]");
    let cases: Vec<(&str, String, &str, &str)> = vec![
        (
            "k_t_not_proportional",
            set(
                &set(&base, "controller", "beta", None),
                "controller",
                "k_t",
                diag_k_t,
            ),
            "controller.k_t",
            "beta K",
        ),
        (
            "beta_zero",
            set(&base, "controller", "beta", Some("0.0")),
            "controller.beta",
            "> 0",
        ),
        (
            "beta_negative",
            set(&base, "controller", "beta", Some("-1.0")),
            "controller.beta",
            "> 0",
        ),
        (
            "beta_nan",
            set(&base, "controller", "beta", Some("nan")),
            "controller.beta",
            "finite",
        ),
        (
            "beta_missing",
            set(&base, "controller", "beta", None),
            "controller.beta",
            "missing",
        ),
        (
            "l_t_above_bound",
            set(&base, "observer", "l", Some("4000.0")),
            "observer.l",
            "L * T",
        ),
        (
            "stiffness_not_pd",
            set(
                &base,
                "robot",
                "k_m",
                Some("[15000.0, 8000.0, 7000.0, -6000.0, 5000.0, 4000.0, 3500.0]"),
            ),
            "robot.k_m",
            "positive definite",
        ),
        (
            "damping_zero",
            set(&base, "robot", "d_m", Some("0.0")),
            "robot.d_m",
            "positive definite",
        ),
        (
            "inertia_zero",
            set(&base, "robot", "j_m", Some("0.0")),
            "robot.j_m",
            "positive definite",
        ),
        (
            "negative_limit",
            set(&base, "robot", "tau_max", Some("-1.0")),
            "robot.tau_max",
            "> 0",
        ),
        (
            "unknown_key",
            set(&base, "controller", "k_i", Some("1.0")),
            "controller.k_i",
            "unknown field",
        ),
        (
            "unknown_table",
            format!("{base}\n[extra]\nx = 1\n"),
            "extra",
            "unknown field",
        ),
        (
            "wrong_joint_count",
            set(&base, "robot", "joints", Some("6")),
            "robot.joints",
            "must equal the 7 revolute joints",
        ),
        (
            "short_array",
            set(
                &base,
                "robot",
                "f_c",
                Some("[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]"),
            ),
            "robot.f_c",
            "got 6",
        ),
        (
            "malformed_toml",
            set(&base, "controller", "k_p", Some("[1.0, 2.0")),
            "controller.k_p",
            "",
        ),
        (
            "condition_38",
            set(&base, "controller", "k_p", Some("1.0")),
            "controller.k_p",
            "condition (38)",
        ),
        (
            "velocity_cutoff_above_nyquist",
            set(&base, "observer", "velocity_cutoff_hz", Some("2000.0")),
            "observer.velocity_cutoff_hz",
            "Nyquist",
        ),
        (
            "priority_zero",
            set(&base, "timing", "priority", Some("0")),
            "timing.priority",
            "1..=99",
        ),
        (
            "hysteresis_above_one",
            set(&base, "energy", "hysteresis", Some("1.5")),
            "energy.hysteresis",
            "<=",
        ),
        (
            "bad_robot_name",
            set(&base, "robot", "name", Some("\"my robot!\"")),
            "robot.name",
            "service name",
        ),
        (
            "self_pair",
            set(&base, "robot", "coupled_pairs", Some("[[2, 2]]")),
            "robot.coupled_pairs",
            "itself",
        ),
        (
            "too_few_substeps",
            set(&base, "plant", "substeps", Some("1")),
            "plant.substeps",
            "10000",
        ),
        (
            "shutdown_ramp_too_long",
            set(&base, "safety", "shutdown_ramp_s", Some("0.5")),
            "safety.shutdown_ramp_s",
            "100 ms",
        ),
        (
            "bad_enum",
            set(&base, "compensation", "mode", Some("\"magic\"")),
            "compensation.mode",
            "unknown variant",
        ),
    ];
    for (name, text, key, rule) in &cases {
        let path = temp_file(&format!("{name}.toml"), text);
        let out = check(&path);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{name}: exit code; stderr: {stderr}"
        );
        assert!(out.stdout.is_empty(), "{name}: no summary on error");
        let line = stderr
            .lines()
            .find(|l| l.contains(key))
            .unwrap_or_else(|| panic!("{name}: no message names {key}: {stderr}"));
        assert!(
            line.contains(rule),
            "{name}: {line:?} should state the rule ({rule})"
        );
    }
    let _ = std::fs::remove_dir_all(temp_file("x", "").parent().unwrap());
}

#[test]
fn urdf_robots_say_where_their_limits_come_from_and_bad_urdfs_exit_2_naming_file_element_rule() {
    let out = check(&shipped("ur5.toml"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("ur5 (6 joints"), "{stdout}");
    assert!(
        stdout.contains("shoulder_pan_joint, shoulder_lift_joint"),
        "{stdout}"
    );
    assert!(
        stdout.contains("tau_max [150.0, 150.0, 150.0, 28.0, 28.0, 28.0] Nm")
            && stdout.contains("robot.tau_max and robot.speed_max from the URDF"),
        "{stdout}"
    );
    // The TOML wins over the URDF.
    let base = std::fs::read_to_string(shipped("panda.toml")).unwrap();
    let urdf = std::fs::read_to_string(shipped("robots/panda/panda.urdf")).unwrap();
    let dir = std::env::temp_dir().join(format!("frictiond-check-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let own = set(&base, "robot", "tau_max", Some("50.0"));
    let own = set(&own, "robot", "urdf", Some("\"panda.urdf\""));
    std::fs::write(dir.join("panda.urdf"), &urdf).unwrap();
    std::fs::write(dir.join("own.toml"), &own).unwrap();
    let out = check(&dir.join("own.toml"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("tau_max [50.0, 50.0") && stdout.contains("(robot.speed_max from the URDF"),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let joint2 = r#"<joint name="panda_joint2" type="revolute">"#;
    let cases: [(&str, String, &str, &str); 6] = [
        (
            "missing.toml",
            set(&base, "robot", "urdf", Some("\"nowhere.urdf\"")),
            "nowhere.urdf",
            "cannot read",
        ),
        (
            "prismatic.toml",
            urdf.replace(joint2, r#"<joint name="panda_joint2" type="prismatic">"#),
            "<joint name=\"panda_joint2\" type=\"prismatic\">",
            "only revolute",
        ),
        (
            "tip.toml",
            set(&base, "robot", "tip_link", Some("\"panda_flange\"")),
            "<link name=\"panda_flange\"> not found",
            "tip link",
        ),
        (
            "mass.toml",
            urdf.replacen(
                r#"<mass value="4.970684"/>"#,
                r#"<mass value="-4.970684"/>"#,
                1,
            ),
            "<link name=\"panda_link1\"><inertial>",
            "mass must be >= 0",
        ),
        (
            "nan.toml",
            urdf.replacen(r#"<mass value="4.970684"/>"#, r#"<mass value="NaN"/>"#, 1),
            "<link name=\"panda_link1\"><inertial>",
            "finite",
        ),
        (
            "count.toml",
            set(
                &base,
                "robot",
                "f_c",
                Some("[1.0, 1.0, 1.0, 1.0, 1.0, 1.0]"),
            ),
            "robot.f_c",
            "expected 7 numbers",
        ),
    ];
    for (name, text, element, rule) in &cases {
        // A case is either a changed URDF beside the shipped TOML or a changed TOML.
        let toml = if text.starts_with("<?xml") {
            let urdf_name = name.replace(".toml", ".urdf");
            std::fs::write(dir.join(&urdf_name), text).unwrap();
            set(&base, "robot", "urdf", Some(&format!("\"{urdf_name}\"")))
        } else {
            text.replace("robots/panda/panda.urdf", "panda.urdf")
        };
        std::fs::write(dir.join(name), toml).unwrap();
        let out = check(&dir.join(name));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        let line = stderr
            .lines()
            .find(|l| l.contains(element))
            .unwrap_or_else(|| panic!("{name}: no message names {element}: {stderr}"));
        assert!(
            line.contains(rule),
            "{name}: {line:?} should state the rule ({rule})"
        );
        if *element != "robot.f_c" {
            assert!(
                line.contains("robot.urdf") && line.contains(dir.to_str().unwrap()),
                "{name}: names the file: {line}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn missing_file_and_bad_usage_exit_2() {
    let out = check(Path::new("/nonexistent/frictiond.toml"));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read"));
    let out = Command::new(FRICTIOND)
        .arg("check-config")
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "missing argument is a usage error"
    );
}
