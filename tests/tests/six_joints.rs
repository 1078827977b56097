//! The n < 7 path end to end: the UR5 (6 joints, from its URDF) in hal-sim and frictiond in
//! lockstep, watched by `frictionmon stats`. Every payload says 6 joints, nothing past joint 6
//! moves or is commanded, frictiond rejects nothing, and the arm follows its trajectory.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::time::Duration;

use frictiond_contract::{SensorSample, Telemetry, MAX_JOINTS};
use frictiond_tests::{config, unique_robot, Proc, Recorder};

#[test]
fn a_six_joint_urdf_robot_runs_end_to_end_in_lockstep() {
    let cfg_path = config("ur5.toml");
    let cfg = cfg_path.to_str().unwrap();
    let robot = unique_robot("six");
    let samples = Recorder::<SensorSample>::start(&robot);
    let telemetry = Recorder::<Telemetry>::start(&robot);
    let mut d = Proc::spawn(
        "frictiond",
        &[
            "run", "--config", cfg, "--robot", &robot, "--timing", "lockstep",
        ],
    );
    // 30 s of simulated time: long enough for frictionmon to look while it runs.
    let mut sim = Proc::spawn(
        "hal-sim",
        &[
            "--config",
            cfg,
            "--robot",
            &robot,
            "--lockstep",
            "--duration",
            "30",
        ],
    );
    let mut mon = Proc::spawn(
        "frictionmon",
        &["stats", "--robot", &robot, "--duration", "0.3", "--json"],
    );
    assert!(
        mon.expect_exit(Duration::from_secs(20)).success(),
        "{}",
        mon.log()
    );
    assert!(
        sim.expect_exit(Duration::from_secs(120)).success(),
        "{}",
        sim.log()
    );
    assert!(d.interrupt(Duration::from_secs(5)).success(), "{}", d.log());
    let log = mon.log();
    let json: serde_json::Value = {
        let (a, b) = (log.find('{').unwrap(), log.rfind('}').unwrap());
        serde_json::from_str(&log[a..=b]).unwrap_or_else(|e| panic!("{e}: {log}"))
    };
    assert_eq!(json["daemon"]["n_joints"], 6, "{log}");
    assert_eq!(
        json["e_fric_threshold_j"].as_array().unwrap().len(),
        6,
        "{log}"
    );
    assert_eq!(json["totals"]["rejected_total"], 0, "{log}");
    assert_eq!(json["totals"]["allocations"], 0, "{log}");

    let (samples, telemetry) = (samples.finish(), telemetry.finish());
    assert_eq!(samples.len(), 30_000, "every sample recorded");
    assert!(samples
        .iter()
        .all(|s| s.n_joints == 6 && s.theta_m[6] == 0.0 && s.tau[6] == 0.0));
    let active: Vec<&Telemetry> = telemetry
        .iter()
        .filter(|t| t.u_m.iter().any(|&u| u != 0.0))
        .collect();
    assert!(active.len() > 29_000, "{} active cycles", active.len());
    if let Some(t) = telemetry
        .iter()
        .find(|t| t.n_joints != 6 || t.u_m[6] != 0.0 || t.q_err[6] != 0.0)
    {
        panic!("telemetry past joint 6: {t:?}");
    }
    // After the ramp, the joints follow the 0.2 rad periodic trajectory closely, every one of
    // them moves, and the friction observer works on each.
    let steady = &active[active.len() / 3..];
    let mut worst = [0.0f64; MAX_JOINTS];
    let mut span = [(f64::MAX, f64::MIN); MAX_JOINTS];
    for t in steady {
        for j in 0..6 {
            worst[j] = worst[j].max(t.q_err[j].abs());
            span[j] = (span[j].0.min(t.q_d[j]), span[j].1.max(t.q_d[j]));
        }
    }
    println!(
        "UR5 lockstep: max |q_err| per joint {:?} mrad over {} cycles",
        worst[..6]
            .iter()
            .map(|w| (w * 1e4).round() / 10.0)
            .collect::<Vec<_>>(),
        steady.len()
    );
    for j in 0..6 {
        assert!(
            worst[j] < 0.01,
            "joint {}: max |q_err| {} rad",
            j + 1,
            worst[j]
        );
        assert!(
            span[j].1 - span[j].0 > 0.2,
            "joint {} moves: {:?}",
            j + 1,
            span[j]
        );
    }
    assert!(steady
        .iter()
        .any(|t| t.tau_f_hat[..6].iter().all(|f| f.abs() > 0.0)));
}
