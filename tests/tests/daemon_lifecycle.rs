//! frictiond's state machine and lifecycle over real shared memory: NaN samples from hal-sim are
//! rejected by reason and lead to FAULT after `safety.reject_limit`; SIGINT ends with HOLD and
//! exit 0; both processes run with the file-size bound (`frictiond_ipc::file_size`); a second daemon for the same robot (with another TMPDIR) and a `require_rt` daemon that cannot get its
//! real-time setup refuse to start.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::time::{Duration, Instant};

use frictiond_contract::RejectReason;
use frictiond_contract::{
    LoopStats, SensorSample, TorqueCommand, DEGRADED_NO_PIN, FAULT_REJECT_LIMIT, MODE_ACTIVE,
    MODE_FAULT, MODE_HOLD,
};
use frictiond_ipc::file_size::SHM_OBJECT_LIMIT;
use frictiond_tests::{config, poll_until, unique_robot, Proc, Recorder, TempConfig};

const SHIPPED: &str = "dlr-medical.toml";

/// The soft RLIMIT_FSIZE of process `pid` [bytes], from /proc.
fn file_size_limit(pid: u32) -> Option<u64> {
    let limits = std::fs::read_to_string(format!("/proc/{pid}/limits")).ok()?;
    let line = limits.lines().find(|l| l.starts_with("Max file size"))?;
    line["Max file size".len()..]
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

fn run_args<'a>(cfg: &'a str, robot: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec!["run", "--config", cfg, "--robot", robot];
    a.extend_from_slice(extra);
    a
}

#[test]
fn nan_torques_are_rejected_by_reason_and_fault_after_reject_limit() {
    let robot = unique_robot("nan");
    let cfg = config(SHIPPED);
    let cfg = cfg.to_str().unwrap();
    let sensor = Recorder::<SensorSample>::start(&robot);
    let commands = Recorder::<TorqueCommand>::start(&robot);
    let stats = Recorder::<LoopStats>::start(&robot);
    let mut d = Proc::spawn(
        "frictiond",
        &run_args(cfg, &robot, &["--timing", "lockstep"]),
    );
    // 100 ms of NaN joint torques from t = 1 s, then 1 s of healthy samples.
    let mut sim = Proc::spawn(
        "hal-sim",
        &[
            "--config",
            cfg,
            "--robot",
            &robot,
            "--lockstep",
            "--cpu",
            "1",
            "--duration",
            "2",
            "--inject",
            "non-finite@1+0.1,field=tau",
        ],
    );
    assert!(
        sim.expect_exit(Duration::from_secs(60)).success(),
        "{}",
        sim.log()
    );
    d.signal("INT");
    assert!(
        d.expect_exit(Duration::from_secs(5)).success(),
        "{}",
        d.log()
    );
    let (samples, cmds, stats) = (sensor.finish(), commands.finish(), stats.finish());

    let nan: Vec<u64> = samples
        .iter()
        .filter(|s| s.tau.iter().any(|t| !t.is_finite()))
        .map(|s| s.seq)
        .collect();
    assert_eq!(nan.len(), 300, "100 ms of NaN at 3 kHz");
    assert!(
        cmds.iter().all(|c| c.u_m.iter().all(|u| u.is_finite())),
        "every command finite"
    );
    let answer = |seq: u64| cmds.iter().find(|c| c.seq == seq).copied();
    // Every rejected sample is answered with zero torque; the reject_limit-th in a row enters
    // FAULT.
    let reject_limit = 5;
    for (i, &seq) in nan.iter().enumerate() {
        let c = answer(seq).unwrap_or_else(|| panic!("sample {seq} unanswered"));
        assert!(
            c.u_m.iter().all(|&u| u == 0.0),
            "rejected sample {seq} gets zero torque"
        );
        if i + 1 >= reject_limit {
            assert_eq!(c.mode, MODE_FAULT, "rejected sample #{} (seq {seq})", i + 1);
            assert_ne!(c.fault & FAULT_REJECT_LIMIT, 0);
        }
    }
    let last = stats.last().expect("LoopStats");
    assert_eq!(last.rejected[RejectReason::NonFinite.index()], 300);
    let others: u64 = RejectReason::ALL
        .iter()
        .filter(|r| **r != RejectReason::NonFinite)
        .map(|r| last.rejected[r.index()])
        .sum();
    assert_eq!(others, 0, "no other reject reason");
    assert_eq!(last.faults, 1);
    // Auto recovery: ACTIVE again after the NaN burst.
    let after = nan.last().unwrap() + 100;
    assert!(
        cmds.iter().any(|c| c.seq > after && c.mode == MODE_ACTIVE),
        "ACTIVE again after the burst"
    );
    println!(
        "NaN burst: {} samples rejected as non_finite, FAULT at the {reject_limit}th, recovered",
        nan.len()
    );
}

#[test]
fn sigint_ends_with_hold_and_exit_0() {
    let robot = unique_robot("sigint");
    let cfg = config(SHIPPED);
    let cfg = cfg.to_str().unwrap();
    let commands = Recorder::<TorqueCommand>::start(&robot);
    let mut sim = Proc::spawn("hal-sim", &["--config", cfg, "--robot", &robot]);
    let mut d = Proc::spawn("frictiond", &run_args(cfg, &robot, &[]));
    let active = poll_until(Duration::from_secs(10), || {
        std::thread::sleep(Duration::from_millis(100));
        d.log().contains("rt:").then_some(())
    });
    assert!(active.is_some(), "daemon started: {}", d.log());
    for p in [&d, &sim] {
        assert_eq!(
            file_size_limit(p.pid()),
            Some(SHM_OBJECT_LIMIT),
            "{}",
            p.log()
        );
    }
    std::thread::sleep(Duration::from_secs(1));
    let asked = Instant::now();
    d.signal("INT");
    let st = d.expect_exit(Duration::from_secs(5));
    let took = asked.elapsed();
    std::thread::sleep(Duration::from_millis(50));
    sim.signal("INT");
    sim.expect_exit(Duration::from_secs(5));
    let cmds = commands.finish();
    assert_eq!(st.code(), Some(0), "exit code; log:\n{}", d.log());
    assert!(cmds.iter().any(|c| c.mode == MODE_ACTIVE), "it controlled");
    let last = cmds.last().expect("commands");
    assert_eq!(last.mode, MODE_HOLD, "last command HOLD");
    assert!(last.u_m.iter().all(|&u| u == 0.0));
    println!("SIGINT to exit: {:.1} ms", took.as_secs_f64() * 1e3);
}

#[test]
fn a_second_daemon_for_the_same_robot_refuses_to_start_whatever_its_tmpdir() {
    let robot = unique_robot("twice");
    let cfg = config(SHIPPED);
    let cfg = cfg.to_str().unwrap();
    let mut first = Proc::spawn("frictiond", &run_args(cfg, &robot, &[]));
    let up = poll_until(Duration::from_secs(10), || {
        std::thread::sleep(Duration::from_millis(50));
        first.log().contains("rt:").then_some(())
    });
    assert!(up.is_some(), "{}", first.log());
    // The lock does not follow TMPDIR (nor any other variable).
    let mut cmd = std::process::Command::new(frictiond_tests::bin("frictiond"));
    cmd.env("TMPDIR", "/var/tmp");
    let mut second = Proc::start("frictiond", cmd, &run_args(cfg, &robot, &[]));
    let st = second.expect_exit(Duration::from_secs(10));
    assert_eq!(st.code(), Some(1), "{}", second.log());
    assert!(
        second.log().contains("already running for robot"),
        "{}",
        second.log()
    );
    assert!(
        first.wait_timeout(Duration::ZERO).is_none(),
        "the first keeps running"
    );
    first.signal("INT");
    assert!(first.expect_exit(Duration::from_secs(5)).success());
}

#[test]
fn require_rt_refuses_without_real_time_and_otherwise_runs_degraded() {
    // CPU 64 does not exist here: pinning fails, so the real-time setup is incomplete.
    let strict = TempConfig::new(SHIPPED, |c| {
        c.timing.cpu = Some(64);
        c.timing.require_rt = true;
    });
    let robot = unique_robot("strict");
    let mut d = Proc::spawn("frictiond", &run_args(strict.path(), &robot, &[]));
    let st = d.expect_exit(Duration::from_secs(10));
    assert_eq!(st.code(), Some(1));
    let log = d.log();
    assert!(log.contains("timing.require_rt is set"), "{log}");
    assert!(log.contains("CPU 64"), "{log}");

    let lenient = TempConfig::new(SHIPPED, |c| c.timing.cpu = Some(64));
    let robot = unique_robot("degraded");
    let stats = Recorder::<LoopStats>::start(&robot);
    let mut d = Proc::spawn("frictiond", &run_args(lenient.path(), &robot, &[]));
    let degraded = poll_until(Duration::from_secs(10), || {
        std::thread::sleep(Duration::from_millis(100));
        d.log().contains("DEGRADED").then_some(())
    });
    assert!(degraded.is_some(), "flagged in the log: {}", d.log());
    std::thread::sleep(Duration::from_millis(300));
    d.signal("INT");
    assert!(d.expect_exit(Duration::from_secs(5)).success());
    let stats = stats.finish();
    let last = stats.last().expect("LoopStats while degraded");
    assert_ne!(
        last.rt_degraded & DEGRADED_NO_PIN,
        0,
        "flagged in LoopStats"
    );
    assert_eq!(last.rt_cpu, -1);
}
