//! A vendor bridge in another language against the real frictiond: `examples/python/bridge.py`
//! (iceoryx2's Python bindings, ctypes payloads) runs 3000 lockstep cycles. iceoryx2 connects
//! ports only when payload type name, size and alignment agree, and frictiond rejects samples
//! with a wrong layout, so this fails when the Python declarations drift from the contract.
//!
//! Needs `python3`; the test provisions iceoryx2's Python binding itself: when the system's
//! python3 lacks iceoryx2 0.10, it creates a virtual environment under `target/py-iceoryx2`
//! and installs `iceoryx2==0.10.0` there from PyPI (once; later runs reuse it).
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

use frictiond_contract::{LoopStats, SensorSample};
use frictiond_tests::example_bridge::LockstepRun;
use frictiond_tests::venv::{has_module, python_venv};
use frictiond_tests::{config, unique_robot, Proc, Recorder};

const CYCLES: u64 = 3000;
const PACKAGE: &str = "iceoryx2==0.10.0";

/// A python3 with iceoryx2 0.10: the system's, or a virtual environment under target/ made for
/// the tests.
fn python() -> &'static Path {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(|| {
        let system = PathBuf::from("python3");
        if has_module(&system, "iceoryx2", "iceoryx2", "0.10.") {
            return system;
        }
        python_venv("py-iceoryx2", PACKAGE, "iceoryx2", "iceoryx2", "0.10.")
    })
}

/// The Python bridge, killed and reaped when dropped.
fn bridge(args: &[&str]) -> Proc {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/python/bridge.py");
    let mut all = vec![script.to_str().expect("utf-8 path")];
    all.extend_from_slice(args);
    Proc::start("bridge.py", Command::new(python()), &all)
}

#[test]
fn python_bridge_in_lockstep_gets_every_sample_answered() {
    lockstep("dlr-medical.toml");
}

/// The n < 7 path: a 6-joint robot (the UR5's URDF) and a 6-motor bridge.
#[test]
fn python_bridge_of_a_six_joint_robot_in_lockstep_gets_every_sample_answered() {
    lockstep("ur5.toml");
}

/// The Python bridge with as many motors as `config_name` has joints against frictiond in
/// lockstep: every sample answered, nothing rejected, lost or allocated.
fn lockstep(config_name: &str) {
    let cfg_path = config(config_name);
    let cfg = cfg_path.to_str().unwrap();
    let shipped = frictiond_model::config::load(&cfg_path)
        .expect("shipped configuration")
        .config;
    let joints = shipped.robot.joints.to_string();
    // In lockstep frictiond integrates with its own period: the bridge runs at the same rate.
    let rate = shipped.timing.rate_hz;
    let period_ns = (1e9 / rate).round() as u64;
    let robot = unique_robot("py");
    let samples = Recorder::<SensorSample>::start(&robot);
    let stats = Recorder::<LoopStats>::start(&robot);
    let mut d = Proc::spawn(
        "frictiond",
        &[
            "run", "--config", cfg, "--robot", &robot, "--timing", "lockstep",
        ],
    );
    // No wait for frictiond: the contract QoS make any start order connect.
    let (rate_arg, cycles_arg) = (rate.to_string(), CYCLES.to_string());
    let mut bridge = bridge(&[
        "--robot",
        &robot,
        "--lockstep",
        "--rate",
        &rate_arg,
        "--cycles",
        &cycles_arg,
        "--joints",
        &joints,
    ]);
    let st = bridge.expect_exit(Duration::from_secs(120));
    let log = bridge.log();
    assert_eq!(
        st.code(),
        Some(0),
        "bridge exit; log:\n{log}\nfrictiond:\n{}",
        d.log()
    );
    d.signal("INT");
    assert!(
        d.expect_exit(Duration::from_secs(5)).success(),
        "{}",
        d.log()
    );
    let (samples, stats) = (samples.finish(), stats.finish());
    // Rust's view of the Python layout too: every field where the contract puts it.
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
        "python bridge ({config_name}, {joints} joints): {CYCLES} samples, all answered; frictiond: cycles {cycles}, rejected 0, \
         missed 0, loop allocations 0; max |theta_m| {moved:.3} rad"
    );
}
