//! `frictiond calibrate` end to end: hal-sim with Coulomb-viscous friction drifted from Table I
//! by a known factor per motor, and frictiond taking setpoints, in lockstep on the DLR arm (three
//! differentially coupled pairs: friction is per motor, and each sweep of a coupled joint turns
//! both motors of its pair). The calibration of all 7 joints must find every motor's f_c and f_v
//! within 5 %; Ctrl-C must bring the motion to rest without a jump and exit 130 with a report.
//! Everything started here is stopped, and no service of the test's robot is left.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use frictiond_contract::{Telemetry, MAX_JOINTS, STATE_ACTIVE, TELEMETRY_NO_STEP};
use frictiond_model::config::{FrictionModel, Joints, TrajectoryKind};
use frictiond_tests::{config, drain, node, subscribe, unique_robot, Proc, TempConfig};
use iceoryx2::prelude::*;

/// The true friction is Table I times this, per motor.
const DRIFT: [f64; MAX_JOINTS] = [1.1, 0.9, 1.2, 0.8, 1.15, 0.95, 1.05];

/// One lockstep pair at a time: two would halve each other's speed on a 2-CPU machine.
static PAIR: Mutex<()> = Mutex::new(());

/// frictiond (setpoints, lockstep) and hal-sim (the drifted Coulomb-viscous plant, lockstep).
struct Robot {
    name: String,
    daemon_cfg: TempConfig,
    _sim_cfg: TempConfig,
    daemon: Proc,
    sim: Proc,
}

impl Robot {
    fn start(tag: &str) -> Self {
        let name = unique_robot(tag);
        let daemon_cfg = TempConfig::new("dlr-medical.toml", |c| {
            c.trajectory.kind = TrajectoryKind::Setpoint;
        });
        let sim_cfg = TempConfig::new("dlr-medical.toml", |c| {
            c.plant.friction = FrictionModel::CoulombViscous;
            c.plant.drift_factor = Joints::all(DRIFT);
            c.plant.torque_noise = 0.01;
        });
        let daemon = Proc::spawn(
            "frictiond",
            &[
                "run",
                "--config",
                daemon_cfg.path(),
                "--robot",
                &name,
                "--timing",
                "lockstep",
            ],
        );
        let sim = Proc::spawn(
            "hal-sim",
            &["--config", sim_cfg.path(), "--robot", &name, "--lockstep"],
        );
        Self {
            name,
            daemon_cfg,
            _sim_cfg: sim_cfg,
            daemon,
            sim,
        }
    }

    /// Stops both (SIGINT), expecting clean exits, and checks nothing of the robot is left.
    fn stop(mut self) {
        let d = self.daemon.interrupt(Duration::from_secs(10));
        let s = self.sim.interrupt(Duration::from_secs(10));
        assert!(d.success(), "frictiond: {d}\n{}", self.daemon.log());
        assert!(s.success(), "hal-sim: {s}\n{}", self.sim.log());
        let left = services_of(&self.name);
        assert!(left.is_empty(), "services left: {left:?}");
        // frictiond leaves its instance lock file (released by the kernel) behind.
        frictiond_tests::forget_killed_daemon(&self.name);
    }
}

/// The iceoryx2 services whose name holds `robot`.
fn services_of(robot: &str) -> Vec<String> {
    let mut found = Vec::new();
    let _ = ipc::Service::list(iceoryx2::config::Config::global_config(), |s| {
        let name = s.static_details.name().as_str().to_string();
        if name.contains(robot) {
            found.push(name);
        }
        CallbackProgression::Continue
    });
    found
}

/// A report directory in the temp dir, removed when dropped.
struct TempDir(std::path::PathBuf);

impl TempDir {
    fn new() -> Self {
        Self(std::env::temp_dir().join(unique_robot("calibration")))
    }

    fn path(&self) -> &str {
        self.0.to_str().unwrap()
    }

    fn json(&self) -> serde_json::Value {
        let text = std::fs::read_to_string(self.0.join("report.json")).unwrap();
        serde_json::from_str(&text).unwrap()
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn every_motor_of_the_coupled_dlr_arm_is_identified_within_5_percent() {
    let _pair = PAIR.lock().unwrap_or_else(|e| e.into_inner());
    let robot = Robot::start("calib");
    let report = TempDir::new();
    let started = Instant::now();
    // 0.2 rad per sweep at 0.05 to 0.5 rad/s: 144 s of robot time, 10 s to 40 s of wall time
    // in lockstep here (the lower on an idle machine).
    let mut cal = Proc::spawn(
        "frictiond",
        &[
            "calibrate",
            "--config",
            robot.daemon_cfg.path(),
            "--robot",
            &robot.name,
            "--range",
            "0.2",
            "--report",
            report.path(),
        ],
    );
    let st = cal.expect_exit(Duration::from_secs(240));
    let wall = started.elapsed();
    let log = cal.log();
    assert!(st.success(), "calibrate: {st}\n{log}");
    assert_eq!(
        log.matches(": sweep ").count(),
        70,
        "one line per sweep: {log}"
    );

    let json = report.json();
    let toml: toml::Table = json["toml_text"].as_str().unwrap().parse().unwrap();
    assert!(
        log.contains("[robot]") && log.contains("threshold_j = ["),
        "{log}"
    );
    let nominal = frictiond_model::config::read(&config("dlr-medical.toml")).unwrap();
    let values = |table: &str, key: &str| -> Vec<f64> {
        toml[table][key]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_float().unwrap())
            .collect()
    };
    let (f_c, f_v) = (values("robot", "f_c"), values("robot", "f_v"));
    let threshold = values("energy", "threshold_j");
    let motors = json["motors"].as_array().unwrap();
    assert_eq!(motors.len(), 7);
    let mut worst: f64 = 0.0;
    for m in 0..MAX_JOINTS {
        let true_c = nominal.robot.f_c.0[m] * DRIFT[m];
        let true_v = nominal.robot.f_v.0[m] * DRIFT[m];
        let fit = &motors[m]["coulomb_viscous"];
        let ci = |k: &str| fit[k]["half_width"].as_f64().unwrap();
        let (err_c, err_v) = (f_c[m] / true_c - 1.0, f_v[m] / true_v - 1.0);
        println!(
            "motor {}: f_c {:.4} (true {true_c:.4}, {:+.2} %, 95 % CI +-{:.4}), f_v {:.4} (true \
             {true_v:.4}, {:+.2} %, CI +-{:.4}), {} plateaus, E_fric max {:.2e} J -> threshold \
             {:.1e} J; {}",
            m + 1,
            f_c[m],
            100.0 * err_c,
            ci("f_c"),
            f_v[m],
            100.0 * err_v,
            ci("f_v"),
            fit["n"],
            motors[m]["e_fric_max_j"].as_f64().unwrap(),
            threshold[m],
            motors[m]["stribeck_summary"].as_str().unwrap(),
        );
        worst = worst.max(err_c.abs()).max(err_v.abs());
        // Coupled motors see the sweeps of both joints of their pair: 20 plateaus, else 10; a
        // lapse of the setpoint stream (this machine busy) can cost a fast sweep's short plateau.
        let expected = if m == 0 { 10 } else { 20 };
        let n = fit["n"].as_u64().unwrap();
        assert!(
            n >= expected / 2 && n <= expected,
            "motor {}: {n} plateaus",
            m + 1
        );
        // Coulomb-viscous friction has no Stribeck rise.
        assert_eq!(
            motors[m]["stribeck"]["outcome"],
            "not-supported",
            "motor {}",
            m + 1
        );
        let e = motors[m]["e_fric_max_j"].as_f64().unwrap();
        assert!(e > 0.0 && threshold[m] >= 2.0 * e && threshold[m] <= 2.0 * e * 1.1);
        let svg = std::fs::read_to_string(report.0.join(format!("motor-{}.svg", m + 1))).unwrap();
        assert!(svg.starts_with("<svg") && svg.matches("<circle").count() >= expected as usize);
    }
    println!(
        "worst error {:.2} %, calibration wall time {:.1} s",
        100.0 * worst,
        wall.as_secs_f64()
    );
    assert!(worst < 0.05, "worst error {:.2} %", 100.0 * worst);
    robot.stop();
}

/// Records q_d of every ACTIVE step from a thread of its own (the lockstep pair runs at tens of
/// kHz: only the positions are kept).
struct QdRecorder {
    stop: Arc<AtomicBool>,
    handle: std::thread::JoinHandle<Vec<(u64, [f64; MAX_JOINTS])>>,
}

impl QdRecorder {
    fn start(robot: &str) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let robot = robot.to_string();
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let handle = std::thread::spawn(move || {
            frictiond_tests::fifo_current_thread(frictiond_tests::RECORDER_PRIORITY);
            let n = node();
            let sub = subscribe::<Telemetry>(&n, &robot);
            let _ = ready_tx.send(());
            let mut out = Vec::new();
            let mut batch = Vec::new();
            while !flag.load(Ordering::Relaxed) {
                batch.clear();
                drain(&sub, &mut batch);
                out.extend(
                    batch
                        .iter()
                        .filter(|t| t.state == STATE_ACTIVE && t.flags & TELEMETRY_NO_STEP == 0)
                        .map(|t| (t.seq, t.q_d)),
                );
                if batch.is_empty() {
                    std::thread::sleep(Duration::from_millis(1));
                }
            }
            out
        });
        ready_rx.recv().unwrap();
        Self { stop, handle }
    }

    fn finish(self) -> Vec<(u64, [f64; MAX_JOINTS])> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap()
    }
}

#[test]
fn ctrl_c_brings_the_motion_to_rest_and_exits_130_with_what_it_has() {
    let _pair = PAIR.lock().unwrap_or_else(|e| e.into_inner());
    let robot = Robot::start("calib-int");
    let report = TempDir::new();
    let qd = QdRecorder::start(&robot.name);
    // Fast sweeps of six joints: a long plan, interrupted at speed.
    let mut cal = Proc::spawn(
        "frictiond",
        &[
            "calibrate",
            "--config",
            robot.daemon_cfg.path(),
            "--robot",
            &robot.name,
            "--joints",
            "2,3,4,5,6,7",
            "--min-speed",
            "0.4",
            "--max-speed",
            "0.5",
            "--speeds",
            "2",
            "--report",
            report.path(),
        ],
    );
    assert!(
        cal.wait_for_log("sweep 2/", Duration::from_secs(30)),
        "{}",
        cal.log()
    );
    let st = cal.interrupt(Duration::from_secs(10));
    // Telemetry of the robot at rest after the exit: the last setpoint expires into a hold.
    std::thread::sleep(Duration::from_millis(300));
    let q_d = qd.finish();
    let log = cal.log();
    assert_eq!(st.code(), Some(130), "{log}");
    assert!(log.contains("interrupted: bringing joint"), "{log}");
    assert!(log.contains("[robot]"), "the TOML fragment: {log}");
    let json = report.json();
    assert_eq!(json["interrupted"], true);
    assert!(json["sweeps_done"].as_u64().unwrap() >= 2, "{json}");
    assert!(json["sweeps_done"].as_u64().unwrap() < 24, "{json}");

    // No jump anywhere: per cycle q_d moves at most the fastest speed times the largest step of
    // the plan per setpoint (0.5 rad/s x 10 ms), also through the stop.
    assert!(q_d.len() > 10_000, "{} steps recorded", q_d.len());
    let q0 = q_d[0].1;
    let mut worst: f64 = 0.0;
    for w in q_d.windows(2) {
        for j in 0..MAX_JOINTS {
            worst = worst.max((w[1].1[j] - w[0].1[j]).abs());
        }
    }
    assert!(worst <= 0.5 * 0.01 + 1e-9, "a q_d step of {worst} rad");
    // At rest at the end, within the range about the start.
    let tail = &q_d[q_d.len() - 1000..];
    assert!(
        tail.iter().all(|(_, q)| *q == tail[0].1),
        "q_d still moving at the end"
    );
    for (j, (end, start)) in tail[0].1.iter().zip(q0).enumerate() {
        assert!(
            (end - start).abs() <= 0.15 + 1e-9,
            "joint {}: {} from its start",
            j + 1,
            end - start
        );
    }
    println!(
        "interrupted after {} sweeps; largest q_d step {:.2} mrad",
        json["sweeps_done"],
        worst * 1e3
    );
    robot.stop();
}

#[test]
fn bad_usage_exits_2_naming_the_problem() {
    let cfg = TempConfig::new("dlr-medical.toml", |c| {
        c.trajectory.kind = TrajectoryKind::Setpoint;
    });
    let shipped = config("dlr-medical.toml");
    let cases: [(&[&str], &str); 4] = [
        (&["--config", shipped.to_str().unwrap()], "trajectory.kind"),
        (&["--config", cfg.path(), "--joints", "8"], "joint 8"),
        (&["--config", cfg.path(), "--range", "0.05"], "plateau"),
        (&["--config", cfg.path(), "--max-speed", "5"], "speed_max"),
    ];
    for (args, needle) in cases {
        let mut all = vec!["calibrate"];
        all.extend_from_slice(args);
        let mut p = Proc::spawn("frictiond", &all);
        let st = p.expect_exit(Duration::from_secs(10));
        assert_eq!(st.code(), Some(2), "{args:?}: {}", p.log());
        assert!(p.log().contains(needle), "{args:?}: {}", p.log());
    }
}
