//! Offline replay of a real run: frictiond and hal-sim in lockstep, recorded by
//! `frictionmon record`, then `frictiond replay` on the file: bit-exact with the recorded
//! configuration, and the first divergence (exit 1) with one gain changed.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::time::Duration;

use frictiond_tests::{config, unique_robot, Proc, TempConfig, TempPath};

const SHIPPED: &str = "dlr-medical.toml";

fn replay(file: &str, extra: &[&str]) -> (i32, String) {
    let mut args = vec!["replay", file];
    args.extend_from_slice(extra);
    let mut p = Proc::spawn("frictiond", &args);
    let st = p.expect_exit(Duration::from_secs(120));
    (st.code().unwrap_or(-1), p.log())
}

#[test]
fn a_recorded_lockstep_run_replays_bit_exact_and_a_changed_gain_diverges() {
    let robot = unique_robot("replay");
    let cfg = config(SHIPPED).display().to_string();
    let file = TempPath::new(".mcap");
    let out = file.0.display().to_string();
    let mut daemon = Proc::spawn(
        "frictiond",
        &[
            "run", "--config", &cfg, "--robot", &robot, "--timing", "lockstep",
        ],
    );
    assert!(
        daemon.wait_for_log("frictiond: rt:", Duration::from_secs(10)),
        "{}",
        daemon.log()
    );
    let mut rec = Proc::spawn(
        "frictionmon",
        &["record", "--robot", &robot, "--wait", "10", &out],
    );
    assert!(
        rec.wait_for_log("recording", Duration::from_secs(10)),
        "recorder: {}",
        rec.log()
    );
    let mut sim = Proc::spawn(
        "hal-sim",
        &[
            "--config",
            &cfg,
            "--robot",
            &robot,
            "--lockstep",
            "--duration",
            "1",
        ],
    );
    assert!(
        sim.expect_exit(Duration::from_secs(60)).success(),
        "{}",
        sim.log()
    );
    assert!(
        rec.interrupt(Duration::from_secs(20)).success(),
        "{}",
        rec.log()
    );
    assert!(
        daemon.interrupt(Duration::from_secs(10)).success(),
        "{}",
        daemon.log()
    );

    let (code, log) = replay(&out, &[]);
    assert_eq!(code, 0, "{log}");
    let cycles: u64 = log
        .split("bit-exact, ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no cycle count in {log}"));
    assert!(
        cycles >= 3000,
        "every sample of 1 s at 3 kHz replayed: {log}"
    );

    let changed = TempConfig::new(SHIPPED, |c| {
        c.controller.k_p.0[1] *= 1.01;
        c.timing.mode = frictiond_model::config::TimingMode::Lockstep;
    });
    let (code, log) = replay(&out, &["--config", changed.path()]);
    assert_eq!(code, 1, "{log}");
    assert!(log.contains("diverges in run"), "{log}");
}
