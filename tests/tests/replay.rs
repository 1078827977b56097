//! Offline replay of real runs recorded by `frictionmon record`, then `frictiond replay` on the
//! file: bit-exact with the recorded configuration, the first divergence (exit 1) with one gain
//! changed; a recorder started before the daemon, one attached mid-run to a setpoint-streaming
//! run stopped by SIGINT (from its first keyframe), and one across a restart with another gain.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use frictiond_contract::topic::Topic;
use frictiond_contract::{
    Load, LoopStats, Setpoint, Telemetry, MAX_JOINTS, STATE_ACTIVE, TELEMETRY_LOAD,
    TELEMETRY_SETPOINT,
};
use frictiond_ipc::clock::now_ns;
use frictiond_ipc::services::{create_writer, open_publish_subscribe};
use frictiond_model::config::TrajectoryKind;
use frictiond_record::read::Recording;
use frictiond_record::Payload;
use frictiond_tests::{
    config, drain, node, poll_until, subscribe, unique_robot, Proc, TempConfig, TempPath,
};

const SHIPPED: &str = "dlr-medical.toml";

fn replay(file: &str, extra: &[&str]) -> (i32, String) {
    let mut args = vec!["replay", file];
    args.extend_from_slice(extra);
    let mut p = Proc::spawn("frictiond", &args);
    let st = p.expect_exit(Duration::from_secs(120));
    (st.code().unwrap_or(-1), p.log())
}

/// hal-sim in lockstep for 1 s of simulated time, to its clean exit.
fn lockstep_sim(cfg: &str, robot: &str) {
    let mut sim = Proc::spawn(
        "hal-sim",
        &[
            "--config",
            cfg,
            "--robot",
            robot,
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
}

/// SIGINT, and a clean exit within `secs`.
fn interrupt_ok(p: &mut Proc, secs: u64) {
    assert!(
        p.interrupt(Duration::from_secs(secs)).success(),
        "{}",
        p.log()
    );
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
    let mut rec = recorder(&robot, &out, "10");
    lockstep_sim(&cfg, &robot);
    interrupt_ok(&mut rec, 20);
    interrupt_ok(&mut daemon, 10);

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

/// What a recording made by `frictionmon record` holds, read back by the recording crate.
struct Recorded {
    /// Log time of the first message and of the first keyframe [ns].
    first_ns: u64,
    first_keyframe_ns: Option<u64>,
    telemetry: Vec<Telemetry>,
    last_stats: Vec<LoopStats>,
    configs: usize,
}

fn read_back(path: &str) -> Recorded {
    let bytes = std::fs::read(path).unwrap();
    let r = Recording::from_mcap(&bytes, &Topic::ALL).unwrap();
    let mut out = Recorded {
        first_ns: r.messages.first().map_or(0, |m| m.log_time),
        first_keyframe_ns: None,
        telemetry: Vec::new(),
        last_stats: Vec::new(),
        configs: 0,
    };
    for m in &r.messages {
        match &m.payload {
            Payload::Telemetry(t) => out.telemetry.push(*t),
            Payload::Keyframe(_) => {
                out.first_keyframe_ns.get_or_insert(m.log_time);
            }
            Payload::Config(_) => out.configs += 1,
            Payload::Stats(s) => match out.last_stats.iter_mut().find(|l| l.run_id == s.run_id) {
                Some(l) => *l = **s,
                None => out.last_stats.push(**s),
            },
            _ => {}
        }
    }
    out
}

/// A planner in the test: once the daemon is ACTIVE, a setpoint every 2 ms (seq + 1, valid
/// 20 ms) moving joint 1 by up to 20 mrad about the pose it held, until `stop`.
fn planner(robot: String, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<u64> {
    std::thread::spawn(move || {
        let n = node();
        let service = open_publish_subscribe::<Setpoint>(&n, &robot).unwrap();
        let writer = create_writer(&n, &service).unwrap();
        let tel = subscribe::<Telemetry>(&n, &robot);
        let mut seen = Vec::new();
        let Some(pose) = poll_until(Duration::from_secs(10), || {
            drain(&tel, &mut seen);
            seen.iter().find(|t| t.state == STATE_ACTIVE).map(|t| t.q_d)
        }) else {
            return 0;
        };
        let mut sp = Setpoint::zeroed();
        sp.n_joints = MAX_JOINTS as u32;
        sp.valid_for_ns = 20_000_000;
        while !stop.load(Ordering::Relaxed) {
            sp.seq += 1;
            sp.stamp_ns = now_ns();
            sp.q_d = pose;
            sp.q_d[0] += 0.02 * (sp.seq as f64 * 0.004).sin();
            writer.send_copy(sp).unwrap();
            std::thread::sleep(Duration::from_millis(2));
        }
        sp.seq
    })
}

/// `frictionmon record` of `robot` into `out`, waiting up to `wait` s for a daemon, once it is
/// recording.
fn recorder(robot: &str, out: &str, wait: &str) -> Proc {
    let rec = Proc::spawn(
        "frictionmon",
        &["record", "--robot", robot, "--wait", wait, out],
    );
    assert!(
        rec.wait_for_log("recording", Duration::from_secs(10)),
        "recorder: {}",
        rec.log()
    );
    rec
}

/// The recording's replay: exit 0 and its line.
fn replay_bit_exact(out: &str) -> String {
    let (code, log) = replay(out, &[]);
    assert_eq!(code, 0, "{log}");
    assert!(log.contains("bit-exact"), "{log}");
    log
}

/// A recorder started 2 s before the daemon has the run from its first cycle and the
/// configuration the daemon published: replay is bit-exact without `--config`, from cycle 0.
#[test]
fn a_recorder_started_before_the_daemon_replays_without_a_config_file() {
    let robot = unique_robot("replay-before");
    let cfg = config(SHIPPED).display().to_string();
    let file = TempPath::new(".mcap");
    let out = file.0.display().to_string();
    let mut rec = recorder(&robot, &out, "20");
    std::thread::sleep(Duration::from_secs(2));
    let mut daemon = Proc::spawn(
        "frictiond",
        &[
            "run", "--config", &cfg, "--robot", &robot, "--timing", "lockstep",
        ],
    );
    lockstep_sim(&cfg, &robot);
    interrupt_ok(&mut daemon, 10);
    interrupt_ok(&mut rec, 20);
    let r = read_back(&out);
    assert_eq!(r.configs, 1, "the daemon's configuration, once");
    assert_eq!(
        r.telemetry.first().map(|t| t.cycle),
        Some(0),
        "from the first cycle"
    );
    let log = replay_bit_exact(&out);
    assert!(
        !log.contains("from keyframes"),
        "from cycle 0, no keyframe needed: {log}"
    );
    assert!(
        r.last_stats.iter().all(|s| s.allocations == 0),
        "no loop allocation"
    );
    println!("recorder first: {log}");
}

/// A recorder attached 2 s into a run that streams setpoints, with the daemon stopped by
/// SIGINT while it records: replay starts at the first keyframe (within 1 s of the recording's
/// start) and is bit-exact through the setpoints and the shutdown ramp.
#[test]
fn a_recorder_attached_mid_run_replays_setpoints_and_the_shutdown_from_its_first_keyframe() {
    let robot = unique_robot("replay-mid");
    let cfg = TempConfig::new("dlr-medical-1khz.toml", |c| {
        c.trajectory.kind = TrajectoryKind::Setpoint;
    });
    let file = TempPath::new(".mcap");
    let out = file.0.display().to_string();
    let mut daemon = Proc::spawn(
        "frictiond",
        &["run", "--config", cfg.path(), "--robot", &robot],
    );
    let mut sim = Proc::spawn(
        "hal-sim",
        &[
            "--config",
            cfg.path(),
            "--robot",
            &robot,
            "--duration",
            "30",
        ],
    );
    let stop = Arc::new(AtomicBool::new(false));
    let planner = planner(robot.clone(), stop.clone());
    std::thread::sleep(Duration::from_secs(2));
    let mut rec = recorder(&robot, &out, "10");
    std::thread::sleep(Duration::from_secs(2));
    interrupt_ok(&mut daemon, 10);
    std::thread::sleep(Duration::from_millis(300));
    interrupt_ok(&mut rec, 20);
    stop.store(true, Ordering::Relaxed);
    let setpoints_sent = planner.join().unwrap();
    sim.signal("INT");
    sim.expect_exit(Duration::from_secs(10));

    let r = read_back(&out);
    let first_cycle = r.telemetry.first().map_or(0, |t| t.cycle);
    assert!(
        first_cycle > 1000,
        "attached mid-run, at cycle {first_cycle}"
    );
    let first_keyframe = r.first_keyframe_ns.expect("keyframes recorded");
    let lead = first_keyframe.saturating_sub(r.first_ns);
    assert!(
        lead <= 1_000_000_000,
        "first keyframe {lead} ns into the recording"
    );
    assert_eq!(
        r.configs, 1,
        "the running daemon's configuration, from its history"
    );
    let with_setpoint = r
        .telemetry
        .iter()
        .filter(|t| t.flags & TELEMETRY_SETPOINT != 0)
        .count();
    assert!(
        with_setpoint > 300,
        "{with_setpoint} cycles took a setpoint of {setpoints_sent}"
    );
    assert!(
        r.telemetry
            .iter()
            .any(|t| t.compensation_scale > 0.0 && t.compensation_scale < 1.0),
        "the shutdown ramp is recorded"
    );
    assert!(
        r.last_stats.iter().all(|s| s.allocations == 0),
        "no loop allocation"
    );
    let log = replay_bit_exact(&out);
    assert!(log.contains("1 stretch(es) from keyframes"), "{log}");
    println!(
        "mid-run: first keyframe {:.3} s into the recording; {with_setpoint} cycles with a \
         setpoint; {log}",
        lead as f64 * 1e-9
    );
}

/// One recording across a daemon restart with another gain: two runs, each replayed bit-exact
/// with its own recorded configuration; with the first run's configuration for both, the
/// second diverges.
#[test]
fn a_recording_across_a_restart_with_a_changed_gain_replays_both_runs() {
    let robot = unique_robot("replay-restart");
    let first = TempConfig::new(SHIPPED, |_| {});
    let second = TempConfig::new(SHIPPED, |c| c.controller.k_p.0[1] *= 1.05);
    let file = TempPath::new(".mcap");
    let out = file.0.display().to_string();
    let mut rec = recorder(&robot, &out, "10");
    let mut sim = Proc::spawn(
        "hal-sim",
        &[
            "--config",
            first.path(),
            "--robot",
            &robot,
            "--duration",
            "30",
        ],
    );
    for cfg in [&first, &second] {
        let mut daemon = Proc::spawn(
            "frictiond",
            &["run", "--config", cfg.path(), "--robot", &robot],
        );
        assert!(
            daemon.wait_for_log("frictiond: rt:", Duration::from_secs(10)),
            "{}",
            daemon.log()
        );
        std::thread::sleep(Duration::from_millis(1500));
        interrupt_ok(&mut daemon, 10);
    }
    std::thread::sleep(Duration::from_millis(300));
    interrupt_ok(&mut rec, 20);
    sim.signal("INT");
    sim.expect_exit(Duration::from_secs(10));

    let r = read_back(&out);
    assert_eq!(r.configs, 2, "one configuration per run");
    assert_eq!(r.last_stats.len(), 2, "two runs");
    assert!(
        r.last_stats.iter().all(|s| s.allocations == 0),
        "no loop allocation"
    );
    let log = replay_bit_exact(&out);
    assert!(log.contains("of 2 run(s)"), "{log}");
    let (code, diverged) = replay(&out, &["--config", first.path()]);
    assert_eq!(code, 1, "{diverged}");
    let second_run = r.last_stats[1].run_id;
    assert!(
        diverged.contains(&format!("diverges in run {second_run}")),
        "{diverged}"
    );
    println!("restart: {log}");
}

/// Loads (the payload service) are inputs like setpoints: recorded, found again by the cycle
/// that took them, and replayed bit-exact, a second one arriving while the first blends in.
#[test]
fn loads_sent_during_a_recorded_run_replay_bit_exact() {
    let robot = unique_robot("replay-load");
    let cfg = config(SHIPPED).display().to_string();
    let file = TempPath::new(".mcap");
    let out = file.0.display().to_string();
    let telemetry = frictiond_tests::Recorder::<Telemetry>::start(&robot);
    let n = node();
    let loads = open_publish_subscribe::<Load>(&n, &robot)
        .unwrap()
        .publisher_builder()
        .create()
        .unwrap();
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
    let mut rec = recorder(&robot, &out, "10");
    let mut sim = Proc::spawn(
        "hal-sim",
        &[
            "--config",
            &cfg,
            "--robot",
            &robot,
            "--lockstep",
            "--duration",
            "3",
        ],
    );
    for (seq, at, mass) in [(1u64, 3000usize, 1.5), (2, 3600, 0.5)] {
        poll_until(Duration::from_secs(60), || {
            (telemetry.seen() >= at).then_some(())
        })
        .expect("the run goes on");
        let mut l = Load::zeroed();
        (l.n_joints, l.seq, l.mass, l.com) = (MAX_JOINTS as u32, seq, mass, [0.0, 0.0, 0.04]);
        loads.send_copy(l).unwrap();
    }
    assert!(
        sim.expect_exit(Duration::from_secs(60)).success(),
        "{}",
        sim.log()
    );
    interrupt_ok(&mut rec, 20);
    interrupt_ok(&mut daemon, 10);
    let taken: Vec<u64> = telemetry
        .finish()
        .iter()
        .filter(|t| t.flags & TELEMETRY_LOAD != 0)
        .map(|t| t.load_seq)
        .collect();
    assert_eq!(taken, [1, 2], "both loads reached the loop");
    let recorded = Recording::from_mcap(&std::fs::read(&out).unwrap(), &Topic::ALL).unwrap();
    let in_file = recorded
        .messages
        .iter()
        .filter(|m| matches!(m.payload, Payload::Load(_)))
        .count();
    assert_eq!(in_file, 2, "both loads recorded");
    replay_bit_exact(&out);
}
