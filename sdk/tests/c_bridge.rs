//! The example C bridge (`examples/c/bridge.c`), built with the system compiler by its Makefile
//! against the SDK this test was built with (the shared and the static library), runs against
//! the real frictiond: in lockstep every sample is answered and nothing is rejected; in real
//! time it is served at 3 kHz without a loop allocation; a second bridge of the same robot and
//! bad arguments are refused with the SDK's status names.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, OnceLock};
use std::time::Duration;

use frictiond_contract::{LoopStats, SensorSample, REJECT_REASONS, STATE_ACTIVE, TIMING_SAMPLE};
use frictiond_tests::example_bridge::{number, summary, LockstepRun};
use frictiond_tests::{config, unique_robot, Proc, Recorder};

const CYCLES: u64 = 3000;

/// The lockstep run keeps both CPUs busy; the real-time run must not share them with it.
static ONE_RUN_AT_A_TIME: Mutex<()> = Mutex::new(());

/// The two example builds: (shared-library build, static build), made once per test binary.
fn bridges() -> &'static (PathBuf, PathBuf) {
    static BUILT: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    BUILT.get_or_init(|| {
        // cargo builds this crate's cdylib and staticlib next to the test binary (deps/).
        let exe = std::env::current_exe().unwrap();
        let lib_dir = exe.parent().unwrap().to_path_buf();
        for lib in ["libfrictiond_bridge.so", "libfrictiond_bridge.a"] {
            assert!(
                lib_dir.join(lib).exists(),
                "{} missing: run with cargo test",
                lib_dir.join(lib).display()
            );
        }
        let out = lib_dir.join("examples-c");
        std::fs::create_dir_all(&out).unwrap();
        let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/c");
        // -B: always rebuilt, against this very library and headers.
        let made = Command::new("make")
            .arg("-B")
            .arg("-C")
            .arg(&examples)
            .arg(format!("OUT={}", out.display()))
            .arg(format!("LIBDIR={}", lib_dir.display()))
            .output()
            .unwrap_or_else(|e| panic!("`make` not found ({e}): CI installs make, gcc and g++"));
        assert!(
            made.status.success(),
            "make -C examples/c failed:\n{}{}",
            String::from_utf8_lossy(&made.stdout),
            String::from_utf8_lossy(&made.stderr)
        );
        (out.join("bridge"), out.join("bridge-static"))
    })
}

fn bridge(program: &Path, fifo: bool, args: &[&str]) -> Proc {
    let path = program.to_str().unwrap();
    if fifo {
        // As a real bridge runs: a loaded test machine must not starve its 3 kHz tick.
        let mut all = vec!["-f", "60", path];
        all.extend_from_slice(args);
        Proc::start("bridge", Command::new("chrt"), &all)
    } else {
        Proc::start("bridge", Command::new(path), args)
    }
}

fn assert_nothing_rejected(last: &LoopStats) {
    assert_eq!(
        last.rejected, [0; REJECT_REASONS],
        "rejected {:?}",
        last.rejected
    );
    assert_eq!(last.allocations, 0, "no allocation in the loop");
}

#[test]
fn c_bridge_in_lockstep_gets_every_sample_answered() {
    lockstep("dlr-medical.toml");
}

/// The n < 7 path: the 6-joint UR5 and a bridge with 6 motors.
#[test]
fn c_bridge_of_a_six_joint_robot_in_lockstep_gets_every_sample_answered() {
    lockstep("ur5.toml");
}

/// The C bridge with as many motors as `config_name` has joints, against frictiond in lockstep.
fn lockstep(config_name: &str) {
    let _one = ONE_RUN_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (_, static_build) = bridges();
    let cfg = config(config_name);
    let shipped = frictiond_model::config::load(&cfg).unwrap().config;
    let rate = shipped.timing.rate_hz;
    let period_ns = (1e9 / rate).round() as u64;
    let robot = unique_robot("c-lock");
    let samples = Recorder::<SensorSample>::start(&robot);
    let stats = Recorder::<LoopStats>::start(&robot);
    // The bridge first: it waits without limit for frictiond's first answer.
    let (rate_arg, cycles_arg) = (rate.to_string(), CYCLES.to_string());
    let joints = shipped.robot.joints.to_string();
    let mut b = bridge(
        static_build,
        false,
        &[
            "--robot",
            &robot,
            "--lockstep",
            "--rate",
            &rate_arg,
            "--cycles",
            &cycles_arg,
            "--joints",
            &joints,
        ],
    );
    let mut d = Proc::spawn(
        "frictiond",
        &[
            "run",
            "--config",
            cfg.to_str().unwrap(),
            "--robot",
            &robot,
            "--timing",
            "lockstep",
        ],
    );
    let st = b.expect_exit(Duration::from_secs(120));
    let log = b.log();
    assert_eq!(st.code(), Some(0), "bridge: {log}\nfrictiond: {}", d.log());
    assert!(d.interrupt(Duration::from_secs(5)).success(), "{}", d.log());
    let (samples, stats) = (samples.finish(), stats.finish());
    // The samples as C wrote them, field by field where the contract puts them.
    let (moved, cycles) = LockstepRun {
        log: &log,
        samples: &samples,
        stats: &stats,
        cycles: CYCLES,
        period_ns,
        init: u64::from(shipped.safety.init_cycles),
        n_joints: shipped.robot.joints,
    }
    .check();
    println!(
        "C bridge, lockstep, {config_name} ({joints} joints): {CYCLES} samples, all answered, rejected 0, cycles {cycles}, max |theta_m| {moved:.3} rad"
    );
}

#[test]
fn c_bridge_in_real_time_is_served_without_a_loop_allocation() {
    let _one = ONE_RUN_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (shared_build, _) = bridges();
    let cfg = config("dlr-medical.toml");
    let rate = frictiond_model::config::read(&cfg).unwrap().timing.rate_hz;
    let robot = unique_robot("c-rt");
    let stats = Recorder::<LoopStats>::start(&robot);
    // frictiond first, waiting on the sensor event: the bridge's ports appear while it waits,
    // and its first command connects them (counted apart, never as a loop allocation).
    let mut d = Proc::spawn(
        "frictiond",
        &[
            "run",
            "--config",
            cfg.to_str().unwrap(),
            "--robot",
            &robot,
            "--timing",
            "sample",
        ],
    );
    assert!(
        d.wait_for_log("frictiond: rt:", Duration::from_secs(10)),
        "{}",
        d.log()
    );
    let cycles = (2.0 * rate) as u64;
    let (rate_arg, cycles_arg) = (rate.to_string(), cycles.to_string());
    let mut b = bridge(
        shared_build,
        true,
        &[
            "--robot",
            &robot,
            "--rate",
            &rate_arg,
            "--cycles",
            &cycles_arg,
        ],
    );
    let st = b.expect_exit(Duration::from_secs(60));
    let log = b.log();
    assert_eq!(st.code(), Some(0), "bridge: {log}\nfrictiond: {}", d.log());
    assert!(d.interrupt(Duration::from_secs(5)).success(), "{}", d.log());
    let stats = stats.finish();

    let f = summary(&log);
    let answered = number(&f, "answered", &log);
    assert_eq!(number(&f, "samples", &log), cycles, "{log}");
    // A tick without a fresh answer happens on a loaded machine; most ticks have one.
    assert!(
        answered * 10 >= cycles * 9,
        "{answered} of {cycles} answered: {log}"
    );
    assert_eq!(f["last mode"], "ACTIVE", "{log}");
    assert!(
        stats.iter().any(|s| s.state == STATE_ACTIVE),
        "frictiond went ACTIVE"
    );
    let last = stats.last().expect("LoopStats");
    assert_nothing_rejected(last);
    assert_eq!(last.timing, TIMING_SAMPLE);
    assert!(
        last.port_allocations > 0,
        "the bridge's ports were connected in the loop"
    );
    println!(
        "C bridge, real time: {cycles} samples at {rate} Hz, {answered} answered; frictiond: \
         cycles {}, rejected 0, loop allocations 0 (+{} connecting ports)",
        last.cycles, last.port_allocations
    );
}

#[test]
fn a_second_c_bridge_and_bad_arguments_are_refused_by_name() {
    let (shared_build, _) = bridges();
    let robot = unique_robot("c-two");
    // Waits for a frictiond that never comes: it holds the robot's sensor writer.
    let mut first = bridge(shared_build, false, &["--robot", &robot, "--lockstep"]);
    assert!(
        first.wait_for_log("bridge: robot", Duration::from_secs(10)),
        "{}",
        first.log()
    );
    let mut second = bridge(shared_build, false, &["--robot", &robot, "--lockstep"]);
    let st = second.expect_exit(Duration::from_secs(30));
    assert_eq!(st.code(), Some(1), "{}", second.log());
    assert!(
        second.log().contains("FRICTIOND_BRIDGE_ERR_WRITER_TAKEN"),
        "{}",
        second.log()
    );

    let mut bad = bridge(shared_build, false, &["--robot", "no spaces"]);
    assert_eq!(bad.expect_exit(Duration::from_secs(10)).code(), Some(2));
    assert!(
        bad.log().contains("FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT"),
        "{}",
        bad.log()
    );

    // SIGINT ends the first one's wait: exit 0 with its summary.
    assert!(
        first.interrupt(Duration::from_secs(5)).success(),
        "{}",
        first.log()
    );
    let f = summary(&first.log());
    assert_eq!(f["answered"], "0");
}
