//! hal-sim over real iceoryx2 shared memory, against a test controller with its own node in the
//! test process: lockstep exchange, determinism of the byte stream, the watchdog, the command
//! line and Ctrl-C.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

mod common;

use std::time::Duration;

use common::{
    active, counter, run_to_exit, unique_robot, Controller, HalSim, Record, CONFIG, RATE_HZ,
};
use frictiond_contract::{SensorSample, SIM_BRAKED, SIM_WATCHDOG, STATUS_BRAKES};
use frictiond_model::config;
use frictiond_model::dynamics::V7;

/// A trivial controller: gravity compensation of the start pose from the model, a little torque
/// feedback (so the sensor noise is inside the loop) and a 1 Hz swing of motor 1.
fn trivial_controller(
) -> impl FnMut(&SensorSample, &Record) -> Option<frictiond_contract::TorqueCommand> {
    let valid = config::load(std::path::Path::new(CONFIG)).unwrap();
    let m = valid.model;
    let q0 = V7::from_column_slice(&valid.config.plant.initial_q.0);
    let hold = m.coupling.torque_to_motor(&m.arm.gravity(&q0));
    move |s, _| {
        let tau_m = m.coupling.torque_to_motor(&V7::from_column_slice(&s.tau));
        let mut u = hold - (tau_m - hold) * 0.1;
        u[0] += 4.0 * (2.0 * std::f64::consts::PI * s.stamp_ns as f64 * 1e-9).sin();
        let mut a = [0.0; 7];
        a.copy_from_slice(u.as_slice());
        Some(active(s, a))
    }
}

fn duration_of(cycles: u64) -> String {
    format!("{}", cycles as f64 / RATE_HZ)
}

/// Runs hal-sim in lockstep for `cycles` with `extra` flags against the trivial controller.
fn lockstep_run(tag: &str, cycles: u64, extra: &[&str]) -> (Record, String) {
    let robot = unique_robot(tag);
    let ctl = Controller::connect(&robot);
    let d = duration_of(cycles);
    let mut args = vec!["--lockstep", "--duration", &d];
    args.extend_from_slice(extra);
    let sim = HalSim::spawn(&robot, &args);
    let n = cycles as usize;
    let rec = ctl.run(
        trivial_controller(),
        |r| r.samples.len() >= n && r.truths.len() >= n,
        Duration::from_secs(120),
    );
    let (status, stderr) = sim.wait(Duration::from_secs(30));
    assert!(status.success(), "{stderr}");
    (rec, stderr)
}

#[test]
fn lockstep_exchanges_10000_cycles_without_lost_or_repeated_seq() {
    let (rec, stderr) = lockstep_run("ten-k", 10_000, &[]);
    let seqs: Vec<u64> = rec.samples.iter().map(|s| s.seq).collect();
    assert_eq!(
        seqs,
        (1..=10_000).collect::<Vec<_>>(),
        "lost or repeated seq"
    );
    for s in &rec.samples {
        assert_eq!(
            s.stamp_ns,
            ((s.seq - 1) as f64 * 1e9 / RATE_HZ).round() as u64,
            "simulated time"
        );
        assert_eq!(
            (s.abi_version, s.n_joints, s.reserved),
            (frictiond_contract::ABI_VERSION, 7, 0)
        );
    }
    assert_eq!(
        rec.truths.iter().map(|t| t.seq).collect::<Vec<_>>(),
        seqs,
        "one SimTruth per cycle"
    );
    assert_eq!(counter(&stderr, "commands applied"), 10_000, "{stderr}");
    for name in ["late", "missing", "malformed", "watchdog trips"] {
        assert_eq!(counter(&stderr, name), 0, "{name}: {stderr}");
    }
    // The physics ran: motor 1 swung with the command, the brakes released after sample 1.
    let swing = rec
        .truths
        .iter()
        .map(|t| t.theta_m[0])
        .fold(f64::NEG_INFINITY, f64::max)
        - rec
            .truths
            .iter()
            .map(|t| t.theta_m[0])
            .fold(f64::INFINITY, f64::min);
    assert!(swing > 1e-3, "motor 1 swing {swing}");
    assert_eq!(rec.samples[0].status, STATUS_BRAKES);
    assert!(rec.samples[1..].iter().all(|s| s.status == 0));
}

#[test]
fn two_lockstep_runs_with_one_seed_are_byte_identical_and_another_seed_differs() {
    let bytes = |r: &Record| {
        r.samples
            .iter()
            .flat_map(|s| frictiond_contract::fields::to_le_bytes(s))
            .collect::<Vec<u8>>()
    };
    let (a, _) = lockstep_run("seed-a", 3000, &["--seed", "7"]);
    let (b, _) = lockstep_run("seed-b", 3000, &["--seed", "7"]);
    let (c, _) = lockstep_run("seed-c", 3000, &["--seed", "8"]);
    assert_eq!(a.samples.len(), 3000);
    assert!(bytes(&a) == bytes(&b), "same seed, different streams");
    let truth = |r: &Record| {
        r.truths
            .iter()
            .map(|t| t.q.map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(truth(&a), truth(&b));
    assert_eq!(c.samples.len(), 3000);
    let differing = a
        .samples
        .iter()
        .zip(&c.samples)
        .filter(|(x, y)| x.tau != y.tau)
        .count();
    assert!(
        differing > 2990,
        "another seed must change the sensor noise: {differing} of 3000 differ"
    );
    assert!(a
        .samples
        .iter()
        .zip(&c.samples)
        .all(|(x, y)| x.seq == y.seq && x.stamp_ns == y.stamp_ns));
}

/// Lockstep: the controller answers up to seq 300 and then falls silent. The command of sample
/// 300 drives period 300; the 20 periods after it get none; the watchdog brakes at the end of the
/// 20th, so sample 321 is the first one braked, exactly.
#[test]
fn watchdog_brakes_exactly_n_periods_after_the_controller_stops_in_lockstep() {
    let robot = unique_robot("wd-lock");
    let ctl = Controller::connect(&robot);
    let sim = HalSim::spawn(
        &robot,
        &[
            "--lockstep",
            "--lockstep-timeout",
            "0.002",
            "--watchdog-periods",
            "20",
            "--duration",
            &duration_of(600),
        ],
    );
    let mut policy = trivial_controller();
    let rec = ctl.run(
        move |s, r| if s.seq <= 300 { policy(s, r) } else { None },
        |r| r.samples.len() >= 600,
        Duration::from_secs(60),
    );
    let (status, stderr) = sim.wait(Duration::from_secs(30));
    assert!(status.success(), "{stderr}");
    for s in &rec.samples[1..] {
        let braked = s.status & STATUS_BRAKES != 0;
        assert_eq!(braked, s.seq >= 321, "sample {} braked = {braked}", s.seq);
    }
    for t in rec.truths.iter().filter(|t| t.seq >= 321) {
        assert_eq!(
            t.status & (SIM_BRAKED | SIM_WATCHDOG),
            SIM_BRAKED | SIM_WATCHDOG,
            "truth {}",
            t.seq
        );
        assert_eq!(t.theta_m_dot, [0.0; 7], "motors locked at {}", t.seq);
    }
    assert_eq!(counter(&stderr, "watchdog trips"), 1, "{stderr}");
    assert_eq!(counter(&stderr, "missing"), 300, "{stderr}");
}

/// Real time: the controller stops answering after sample 300. hal-sim applies the last command
/// at the first tick after it arrives; when it was sent, hal-sim had published at least the
/// newest sample the controller had received (`newest_at_send`, at least 300 when the controller
/// lags). Every sample from that tick + N = 20 periods + one more (the sample after the trip)
/// on is braked; one period of margin covers the controller being preempted between receiving
/// and sending.
#[test]
fn watchdog_brakes_within_n_periods_after_the_controller_stops_in_real_time() {
    let robot = unique_robot("wd-rt");
    let ctl = Controller::connect(&robot);
    let sim = HalSim::spawn(&robot, &["--watchdog-periods", "20", "--duration", "0.4"]);
    let mut policy = trivial_controller();
    let rec = ctl.run(
        move |s, r| if s.seq <= 300 { policy(s, r) } else { None },
        |r| r.samples.last().is_some_and(|s| s.seq >= 1150),
        Duration::from_secs(60),
    );
    let (status, stderr) = sim.wait(Duration::from_secs(30));
    assert!(status.success(), "{stderr}");
    let last_cmd = rec.commands.last().expect("commands were sent").seq;
    assert_eq!(last_cmd, 300);
    let sent_at = *rec.newest_at_send.last().unwrap();
    let first_braked = rec
        .samples
        .iter()
        .find(|s| s.seq > last_cmd && s.status & STATUS_BRAKES != 0)
        .expect("brakes engaged")
        .seq;
    let bound = sent_at + 1 + 20 + 1 + 1;
    eprintln!("last command for 300 sent at sample {sent_at}; first braked sample {first_braked}");
    assert!(
        first_braked <= bound,
        "braked only at sample {first_braked} (bound {bound})"
    );
    assert!(rec
        .samples
        .iter()
        .filter(|s| s.seq >= first_braked)
        .all(|s| s.status & STATUS_BRAKES != 0));
    assert!(counter(&stderr, "watchdog trips") >= 1, "{stderr}");
    assert!(counter(&stderr, "commands applied") > 0, "{stderr}");
}

/// A malformed command (NaN torque) is counted and brakes at once; the next valid one releases.
#[test]
fn malformed_command_is_counted_and_brakes_without_a_crash() {
    let robot = unique_robot("malformed");
    let ctl = Controller::connect(&robot);
    let sim = HalSim::spawn(&robot, &["--lockstep", "--duration", &duration_of(200)]);
    let mut policy = trivial_controller();
    let rec = ctl.run(
        move |s, r| {
            let mut c = policy(s, r)?;
            if s.seq == 100 {
                c.u_m[3] = f64::NAN;
            }
            if s.seq == 150 {
                c.abi_version = frictiond_contract::ABI_VERSION + 1;
            }
            Some(c)
        },
        |r| r.samples.len() >= 200,
        Duration::from_secs(60),
    );
    let (status, stderr) = sim.wait(Duration::from_secs(30));
    assert!(status.success(), "{stderr}");
    assert_eq!(counter(&stderr, "malformed"), 2, "{stderr}");
    let braked: Vec<u64> = rec
        .samples
        .iter()
        .filter(|s| s.status & STATUS_BRAKES != 0)
        .map(|s| s.seq)
        .collect();
    assert_eq!(braked, [1, 101, 151]);
}

#[test]
fn bad_configuration_or_flags_exit_2_naming_the_key() {
    let (code, err) = run_to_exit(&["--config", CONFIG, "--drift", "0"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("plant.drift_factor"), "{err}");
    let (code, err) = run_to_exit(&["--config", CONFIG, "--substeps", "1"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("plant.substeps"), "{err}");
    let (code, err) = run_to_exit(&["--config", CONFIG, "--inject", "drop@1+1,fraction=2"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("fraction"), "{err}");
    let (code, err) = run_to_exit(&["--config", CONFIG, "--friction", "tanh"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("tanh"), "{err}");
    let scenario = std::env::temp_dir().join(format!("hal-sim-bad-{}.toml", std::process::id()));
    std::fs::write(&scenario, "[[fault]]\nkind = \"estop\"\nat = -1\n").unwrap();
    let (code, err) = run_to_exit(&["--config", CONFIG, "--scenario", scenario.to_str().unwrap()]);
    std::fs::remove_file(&scenario).unwrap();
    assert_eq!(code, Some(2));
    assert!(err.contains("fault[0].at"), "{err}");
    let (code, _) = run_to_exit(&["--lockstep"]);
    assert_eq!(code, Some(2), "missing --config");
    let (code, err) = run_to_exit(&["--config", "/nonexistent.toml"]);
    assert_eq!(code, Some(2), "{err}");
}

#[test]
fn real_time_run_prints_startup_and_summary_and_exits_0() {
    let robot = unique_robot("rt");
    let (code, err) = run_to_exit(&[
        "--config",
        CONFIG,
        "--robot",
        &robot,
        "--duration",
        "0.05",
        "--friction",
        "lugre",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let first = err.lines().next().unwrap();
    for part in [robot.as_str(), "3000 Hz", "real time", "friction lugre"] {
        assert!(first.contains(part), "{part} missing from {first}");
    }
    assert_eq!(counter(&err, "cycles"), 150);
    assert_eq!(counter(&err, "samples published"), 150);
    // No controller: every period after the first misses its command; brakes stay on (HOLD).
    assert_eq!(counter(&err, "missing"), 149);
    assert_eq!(counter(&err, "watchdog trips"), 0);
}

#[test]
fn ctrl_c_stops_cleanly_with_a_summary() {
    let robot = unique_robot("sigint");
    let sim = HalSim::spawn(&robot, &["--lockstep"]);
    std::thread::sleep(Duration::from_millis(300));
    let pid = sim.pid().to_string();
    assert!(std::process::Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap()
        .success());
    let (status, stderr) = sim.wait(Duration::from_secs(10));
    assert!(status.success(), "{stderr}");
    assert!(stderr.contains("summary:"), "{stderr}");
}
