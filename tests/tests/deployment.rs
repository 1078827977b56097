//! Where users deploy it: restarted and foreign bridges, second writers, leftovers of killed
//! processes, pre-created services that would block, and every way of
//! stopping. Real binaries over real shared memory.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::os::unix::fs::OpenOptionsExt;
use std::time::{Duration, Instant, SystemTime};

use frictiond_contract::RejectReason;
use frictiond_contract::{
    LoopStats, SimTruth, Telemetry, TorqueCommand, MODE_ACTIVE, MODE_HOLD, SIM_BRAKED, STATE_ACTIVE,
};
use frictiond_ipc::services::{create_writer, open_publish_subscribe, OpenServiceError};
use frictiond_tests::{
    config, node, poll_until, rest_sample, unique_robot, Bridge, Proc, Recorder,
};
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::prelude::*;

const SHIPPED: &str = "dlr-medical.toml";
/// `safety.init_cycles` of the shipped configuration.
const INIT_CYCLES: u64 = 10;
/// The shipped period [ns] (3 kHz).
const PERIOD_NS: u64 = 333_333;

fn shipped() -> String {
    config(SHIPPED).to_str().unwrap().to_string()
}

fn daemon(robot: &str, extra: &[&str]) -> Proc {
    let cfg = shipped();
    let mut a = vec!["run", "--config", cfg.as_str(), "--robot", robot];
    a.extend_from_slice(extra);
    Proc::spawn("frictiond", &a)
}

fn hal_sim(robot: &str, extra: &[&str]) -> Proc {
    let cfg = shipped();
    let mut a = vec!["--config", cfg.as_str(), "--robot", robot];
    a.extend_from_slice(extra);
    Proc::spawn("hal-sim", &a)
}

/// Waits until the daemon's log shows its ports are open (the line after the startup).
fn wait_started(d: &Proc) {
    assert!(
        d.wait_for_log("frictiond: rt:", Duration::from_secs(10)),
        "frictiond did not start: {}",
        d.log()
    );
}

fn stop(p: &mut Proc) -> std::process::ExitStatus {
    p.signal("INT");
    p.expect_exit(Duration::from_secs(10))
}

/// Commands of each bridge run, split where seq restarts.
fn runs(cmds: &[TorqueCommand]) -> Vec<Vec<TorqueCommand>> {
    let mut out: Vec<Vec<TorqueCommand>> = vec![Vec::new()];
    for c in cmds {
        if out
            .last()
            .and_then(|r| r.last())
            .is_some_and(|l| c.seq < l.seq)
        {
            out.push(Vec::new());
        }
        out.last_mut().unwrap().push(*c);
    }
    out
}

#[test]
fn a_restarted_hal_sim_is_active_again_within_init_cycles_plus_2_samples() {
    for (name, daemon_timing, sim_args) in [
        (
            "lockstep",
            "lockstep",
            &["--lockstep", "--duration", "0.2"][..],
        ),
        ("real time", "sample", &["--duration", "0.4"][..]),
    ] {
        let robot = unique_robot("restart");
        let commands = Recorder::<TorqueCommand>::start(&robot);
        let mut d = daemon(&robot, &["--timing", daemon_timing]);
        wait_started(&d);
        for _ in 0..2 {
            // The second run starts the moment the first exits, from seq 1 again.
            let mut sim = hal_sim(&robot, sim_args);
            assert!(
                sim.expect_exit(Duration::from_secs(30)).success(),
                "{}",
                sim.log()
            );
        }
        assert!(stop(&mut d).success(), "{}", d.log());
        let runs = runs(&commands.finish());
        assert_eq!(runs.len(), 2, "{name}: two bridge runs answered");
        for (i, run) in runs.iter().enumerate() {
            // Counted in samples the daemon answered: a loaded machine may make it skip some
            // (real time), which says nothing about the restart.
            let answered = run
                .iter()
                .position(|c| c.mode == MODE_ACTIVE)
                .unwrap_or_else(|| panic!("{name}: run {i} never ACTIVE; log {}", d.log()))
                + 1;
            let first_active = run[answered - 1];
            assert!(
                answered as u64 <= INIT_CYCLES + 2,
                "{name}: run {i} ACTIVE only at its sample {answered} (seq {})",
                first_active.seq
            );
            println!("{name}: run {i} ACTIVE at seq {}", first_active.seq);
        }
    }
}

#[test]
fn a_new_publisher_starts_a_new_stream_without_any_pause_and_one_absurd_seq_costs_one_sample() {
    let robot = unique_robot("stream");
    let stats = Recorder::<LoopStats>::start(&robot);
    let mut d = daemon(&robot, &["--timing", "lockstep"]);
    wait_started(&d);
    let answer = |b: &Bridge, seq: u64, stamp: u64| {
        b.send(&rest_sample(seq, stamp));
        b.await_command(seq, Duration::from_secs(5))
            .unwrap_or_else(|| panic!("sample {seq} unanswered: {}", d.log()))
    };
    let first = Bridge::open(&robot);
    for seq in 1..=300 {
        answer(&first, seq, (seq - 1) * PERIOD_NS);
    }
    // One sample at 2^62 (its stamp one period on): rejected, and the stream goes on.
    let absurd = answer(&first, 1 << 62, 300 * PERIOD_NS);
    assert_ne!(
        absurd.mode, MODE_ACTIVE,
        "the absurd sample is not acted on"
    );
    for seq in 301..=600 {
        let c = answer(&first, seq, (seq - 1) * PERIOD_NS);
        assert_eq!(c.mode, MODE_ACTIVE, "seq {seq} after the absurd one");
    }
    // A restarted bridge: a new publisher at once, seq and stamps from the start again.
    drop(first);
    let second = Bridge::open(&robot);
    let mut active_at = None;
    for seq in 1..=100 {
        let c = answer(&second, seq, (seq - 1) * PERIOD_NS);
        if c.mode == MODE_ACTIVE && active_at.is_none() {
            active_at = Some(seq);
        }
        if let Some(a) = active_at {
            assert_eq!(c.mode, MODE_ACTIVE, "seq {seq} after ACTIVE at {a}");
        }
    }
    assert!(stop(&mut d).success(), "{}", d.log());
    let a = active_at.expect("the restarted bridge is controlled");
    assert!(a <= INIT_CYCLES + 2, "ACTIVE at seq {a}");
    let last = *stats.finish().last().expect("LoopStats");
    assert_eq!(last.rejected[RejectReason::StampInconsistent.index()], 1);
    assert_eq!(last.rejected.iter().sum::<u64>(), 1, "{:?}", last.rejected);
    assert_eq!(last.streams, 2);
    assert_eq!(last.missed_samples, 0, "the absurd seq counted no gap");
    println!("absurd seq rejected once; restarted bridge ACTIVE at seq {a}");
}

#[test]
fn a_second_command_publisher_and_a_second_bridge_are_refused() {
    let robot = unique_robot("second");
    let telemetry = Recorder::<Telemetry>::start(&robot);
    let mut sim = hal_sim(&robot, &[]);
    let mut d = daemon(&robot, &[]);
    wait_started(&d);
    std::thread::sleep(Duration::from_millis(500));

    let n = node();
    let command = open_publish_subscribe::<TorqueCommand>(&n, &robot).unwrap();
    assert!(matches!(
        command.publisher_builder().create(),
        Err(PublisherCreateError::ExceedsMaxSupportedPublishers)
    ));
    match create_writer(&n, &command) {
        Err(OpenServiceError::WriterTaken { service, pid }) => {
            assert_eq!(service, format!("frictiond/{robot}/command"));
            assert_eq!(pid, Some(d.pid() as i32));
        }
        other => panic!("a second command writer: {:?}", other.err()),
    }
    let mut second = hal_sim(&robot, &[]);
    let st = second.expect_exit(Duration::from_secs(15));
    assert_eq!(st.code(), Some(1), "{}", second.log());
    assert!(
        second.log().contains(&format!(
            "service frictiond/{robot}/sensor already has its one writer (pid {})",
            sim.pid()
        )),
        "{}",
        second.log()
    );
    std::thread::sleep(Duration::from_millis(200));
    assert!(
        sim.wait_timeout(Duration::ZERO).is_none(),
        "the first bridge runs on"
    );
    assert!(stop(&mut d).success(), "{}", d.log());
    stop(&mut sim);
    let tel = telemetry.finish();
    let last_active = tel.iter().rev().find(|t| t.state == STATE_ACTIVE);
    assert!(last_active.is_some(), "controlled throughout");
    let stream_changes = tel.windows(2).filter(|w| w[1].seq < w[0].seq).count();
    assert_eq!(
        stream_changes, 0,
        "one stream: the second bridge wrote nothing"
    );
}

/// The readable (initialised) connection files in /dev/shm that are not in `before`.
fn new_connections(before: &std::collections::BTreeSet<String>) -> Vec<String> {
    use std::os::unix::fs::PermissionsExt;
    frictiond_tests::shm_files()
        .into_iter()
        .filter(|f| f.ends_with(".connection") && !before.contains(f))
        .filter(|f| {
            std::fs::metadata(format!("/dev/shm/{f}"))
                .is_ok_and(|m| m.permissions().mode() & 0o400 != 0)
        })
        .collect()
}

/// Makes a dead pair (hal-sim and frictiond SIGKILLed while connected) and replaces one of
/// their connection files by what iceoryx2 0.10.0 leaves after a SIGKILL: zero bytes,
/// write-only. Dead-node cleanup opens that file and, unpatched, spins on it forever.
fn fabricate_leftover() -> String {
    let robot = unique_robot("dead");
    let before = frictiond_tests::shm_files();
    let mut sim = hal_sim(&robot, &[]);
    let mut d = daemon(&robot, &[]);
    let connections = poll_until(Duration::from_secs(10), || {
        std::thread::sleep(Duration::from_millis(50));
        let c = new_connections(&before);
        (c.len() >= 2).then_some(c)
    })
    .expect("the pair connected");
    std::thread::sleep(Duration::from_millis(200));
    d.signal("KILL");
    sim.signal("KILL");
    d.expect_exit(Duration::from_secs(5));
    sim.expect_exit(Duration::from_secs(5));
    frictiond_tests::forget_killed_daemon(&robot);
    let name = connections
        .into_iter()
        .find(|c| std::fs::remove_file(format!("/dev/shm/{c}")).is_ok())
        .expect("a connection of the dead pair");
    let f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o200)
        .open(format!("/dev/shm/{name}"))
        .expect("fabricate the leftover");
    // Fresh, so no janitor takes it before the process under test meets it at start.
    f.set_modified(SystemTime::now()).unwrap();
    name
}

#[test]
fn a_leftover_of_a_killed_process_does_not_hang_any_of_our_processes() {
    let robot = unique_robot("leftover");
    // frictiond: ports open (its startup line) within 5 s.
    let leftover = fabricate_leftover();
    let started = Instant::now();
    let mut d = daemon(&robot, &[]);
    let up = d.wait_for_log("frictiond: rt:", Duration::from_secs(5));
    assert!(up, "frictiond hung on {leftover}: {}", d.log());
    println!(
        "frictiond started in {:?} beside {leftover}",
        started.elapsed()
    );
    assert!(stop(&mut d).success());

    // hal-sim: a whole 0.5 s run within 5 s.
    let leftover = fabricate_leftover();
    let started = Instant::now();
    let mut sim = hal_sim(&robot, &["--duration", "0.5"]);
    let st = sim.wait_timeout(Duration::from_secs(5));
    assert!(
        st.is_some_and(|s| s.success()),
        "hal-sim hung on {leftover}: {}",
        sim.log()
    );
    println!("hal-sim ran in {:?} beside {leftover}", started.elapsed());

    // frictionmon: connects and reports on a running daemon within 5 s.
    let mut d = daemon(&robot, &[]);
    wait_started(&d);
    let leftover = fabricate_leftover();
    let started = Instant::now();
    let mut mon = Proc::spawn(
        "frictionmon",
        &["stats", "--robot", &robot, "--duration", "0.5", "--json"],
    );
    let st = mon.wait_timeout(Duration::from_secs(5));
    assert!(
        st.is_some_and(|s| s.success()),
        "frictionmon hung on {leftover}: {}",
        mon.log()
    );
    assert!(mon.log().contains("\"cycles\""), "{}", mon.log());
    println!(
        "frictionmon reported in {:?} beside {leftover}",
        started.elapsed()
    );
    assert!(stop(&mut d).success());
}

/// The monitor files of the iceoryx2 node of process `pid` (the ones it holds open).
fn node_monitor_files(pid: u32) -> Vec<std::path::PathBuf> {
    std::fs::read_dir(format!("/proc/{pid}/fd"))
        .into_iter()
        .flatten()
        .filter_map(|e| std::fs::read_link(e.ok()?.path()).ok())
        .filter(|p| p.to_string_lossy().contains(".node_monitor"))
        .collect()
}

#[test]
fn a_dead_node_whose_cleanup_was_killed_half_way_is_repaired_and_its_robot_restarts() {
    let robot = unique_robot("monitor");
    let mut d = daemon(&robot, &[]);
    wait_started(&d);
    let monitor = node_monitor_files(d.pid());
    assert_eq!(
        monitor.len(),
        3,
        "state, context and owner lock: {monitor:?}"
    );
    d.signal("KILL");
    assert!(d.wait_timeout(Duration::from_secs(5)).is_some());
    frictiond_tests::forget_killed_daemon(&robot);
    // What a process cleaning this dead node leaves when it is killed after removing the
    // context: iceoryx2 then sees no node and never frees its ports' writer slots.
    let context = monitor
        .iter()
        .find(|p| p.to_string_lossy().ends_with("_context"))
        .unwrap();
    std::fs::remove_file(context).unwrap();
    let started = Instant::now();
    let mut d = daemon(&robot, &[]);
    wait_started(&d);
    println!(
        "restarted beside the broken monitor in {:?}: {}",
        started.elapsed(),
        d.log().lines().next().unwrap_or_default()
    );
    assert!(stop(&mut d).success(), "{}", d.log());
    assert!(
        monitor.iter().all(|p| !p.exists()),
        "the dead node was cleaned up: {monitor:?}"
    );
}

#[test]
fn a_service_pre_created_without_safe_overflow_is_refused_at_start() {
    let robot = unique_robot("blocking");
    let n = node();
    let name = ServiceName::new(&format!("frictiond/{robot}/sensor")).unwrap();
    let _service = n
        .service_builder(&name)
        .publish_subscribe::<frictiond_contract::SensorSample>()
        .max_publishers(1)
        .enable_safe_overflow(false)
        .create()
        .unwrap();
    let mut d = daemon(&robot, &[]);
    let st = d.expect_exit(Duration::from_secs(10));
    assert_eq!(st.code(), Some(1), "{}", d.log());
    let log = d.log();
    assert!(
        log.contains(&format!("service frictiond/{robot}/sensor"))
            && log.contains("enable_safe_overflow = false"),
        "{log}"
    );
}

#[test]
fn every_signal_and_a_panic_end_with_hold_as_the_bridges_last_command() {
    for (signal, code) in [("TERM", 0), ("HUP", 0), ("QUIT", 0), ("panic", 3)] {
        let robot = unique_robot("stop");
        let commands = Recorder::<TorqueCommand>::start(&robot);
        let mut sim = hal_sim(&robot, &[]);
        // The test-only fault hook panics the loop after 1.5 s at 3 kHz.
        let hook = ["--test-panic-after", "4500"];
        let mut d = daemon(&robot, if signal == "panic" { &hook[..] } else { &[] });
        wait_started(&d);
        std::thread::sleep(Duration::from_millis(1000));
        if signal != "panic" {
            d.signal(signal);
        }
        let st = d.expect_exit(Duration::from_secs(10));
        std::thread::sleep(Duration::from_millis(50));
        stop(&mut sim);
        assert_eq!(st.code(), Some(code), "{signal}: {}", d.log());
        let cmds = commands.finish();
        assert!(
            cmds.iter().any(|c| c.mode == MODE_ACTIVE),
            "{signal}: it controlled"
        );
        let last = cmds.last().unwrap();
        assert_eq!(last.mode, MODE_HOLD, "{signal}: the last command");
        assert!(last.u_m.iter().all(|&u| u == 0.0));
        if signal == "panic" {
            assert!(d.log().contains("panicked"), "{}", d.log());
        }
    }
}

#[test]
fn lockstep_shutdown_ends_with_a_hold_that_hal_sim_applies() {
    let robot = unique_robot("lockhold");
    let truth = Recorder::<SimTruth>::start(&robot);
    let mut sim = hal_sim(&robot, &["--lockstep"]);
    let mut d = daemon(&robot, &["--timing", "lockstep"]);
    wait_started(&d);
    std::thread::sleep(Duration::from_millis(1000));
    assert!(stop(&mut d).success(), "{}", d.log());
    // Well within the lockstep timeout (1 s): hal-sim has applied the HOLD and now waits.
    std::thread::sleep(Duration::from_millis(300));
    stop(&mut sim);
    let truth = truth.finish();
    assert!(
        truth.iter().any(|t| t.status & SIM_BRAKED == 0),
        "the brakes were released while controlled"
    );
    let last = truth.last().expect("SimTruth");
    assert_eq!(
        last.status, SIM_BRAKED,
        "after the daemon's last HOLD: braked by HOLD, not by the watchdog"
    );
    assert!(sim.log().contains("holds"), "{}", sim.log());
}

/// Scheduling policy of each thread of `pid` by name (0 SCHED_OTHER, 1 SCHED_FIFO), from
/// /proc/PID/task/TID/stat (field 41, counted after the parenthesised name).
fn thread_policies(pid: u32) -> Vec<(String, u32)> {
    let tasks = std::fs::read_dir(format!("/proc/{pid}/task")).expect("task dir");
    tasks
        .filter_map(|t| {
            let dir = t.ok()?.path();
            let name = std::fs::read_to_string(dir.join("comm")).ok()?;
            let stat = std::fs::read_to_string(dir.join("stat")).ok()?;
            let after_name = &stat[stat.rfind(')')? + 2..];
            let policy = after_name.split(' ').nth(38)?.parse().ok()?;
            Some((name.trim().to_string(), policy))
        })
        .collect()
}

#[test]
fn housekeeping_threads_never_compete_with_a_real_time_loop() {
    // hal-sim started under chrt, as the soak and the real-time tests run it: every thread
    // inherits SCHED_FIFO, and a janitor sweep of /proc at the loop's priority on the loop's
    // CPU made the bridge miss its periods (stale episodes every few seconds).
    if !std::process::Command::new("chrt")
        .args(["-f", "1", "true"])
        .status()
        .is_ok_and(|s| s.success())
    {
        eprintln!("SKIPPED: SCHED_FIFO not permitted here (needs root or CAP_SYS_NICE)");
        return;
    }
    let robot = unique_robot("housekeeping");
    let cfg = shipped();
    let mut sim = Proc::spawn_fifo(
        "hal-sim",
        20,
        &["--config", &cfg, "--robot", &robot, "--cpu", "0"],
    );
    let mut d = daemon(&robot, &[]);
    wait_started(&d);
    assert!(sim.wait_for_log("hal-sim: robot", Duration::from_secs(10)));
    for (p, loop_thread) in [(&sim, "hal-sim"), (&d, "frictiond")] {
        let threads = poll_until(Duration::from_secs(5), || {
            let t = thread_policies(p.pid());
            t.iter().any(|(n, _)| n == "iox2-reaper").then_some(t)
        })
        .unwrap_or_else(|| panic!("{loop_thread}: no housekeeping threads: {}", p.log()));
        for (name, policy) in &threads {
            let expected = if name == loop_thread { 1 } else { 0 };
            if name.starts_with("iox2-") || name == loop_thread {
                assert_eq!(
                    *policy, expected,
                    "{loop_thread}: thread {name}: {threads:?}"
                );
            }
        }
    }
    stop(&mut d);
    stop(&mut sim);
}

#[test]
fn repeated_faults_and_recoveries_keep_the_robot_on_its_trajectory() {
    // A long run faults now and then (a stalled bridge, an e-stop); each recovery used to
    // re-centre the periodic trajectory on the pose where it paused, and over the 30-minute
    // soak the robot random-walked out of range. Twelve e-stops of 50 ms, 0.9 s apart, in
    // lockstep: the robot stays in the trajectory's envelope and each restart is bumpless.
    let text = std::fs::read_to_string(shipped()).unwrap();
    let c = frictiond_model::config::parse(&text).unwrap().config;
    let robot = unique_robot("recoveries");
    let truth_rec = Recorder::<SimTruth>::start(&robot);
    let tel_rec = Recorder::<Telemetry>::start(&robot);
    let mut d = daemon(&robot, &["--timing", "lockstep"]);
    let cfg = shipped();
    let mut args = vec![
        "--config".to_string(),
        cfg,
        "--robot".into(),
        robot.clone(),
        "--lockstep".into(),
        "--duration".into(),
        "14".into(),
    ];
    const ESTOPS: usize = 12;
    for k in 0..ESTOPS {
        args.push("--inject".into());
        args.push(format!("estop@{:.2}+0.05", 2.0 + 0.9 * k as f64));
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut sim = Proc::spawn("hal-sim", &args);
    let st = sim.expect_exit(Duration::from_secs(120));
    assert!(st.success(), "hal-sim: {st}\n{}", sim.log());
    assert!(stop(&mut d).success(), "{}", d.log());
    let (truth, tel) = (truth_rec.finish(), tel_rec.finish());

    let q_of: std::collections::HashMap<u64, [f64; 7]> =
        truth.iter().map(|s| (s.seq, s.q)).collect();
    let mut entries = 0;
    for w in tel.windows(2) {
        if w[1].state == STATE_ACTIVE && w[0].state != STATE_ACTIVE {
            entries += 1;
            let q = q_of[&w[1].seq];
            for (i, (q_d, q)) in w[1].q_d.iter().zip(q).enumerate() {
                let jump = (q_d - q).abs();
                assert!(
                    jump < 2e-3,
                    "entry {entries}, joint {}: q_d - q = {jump}",
                    i + 1
                );
            }
        }
    }
    let lost: u64 = tel
        .windows(2)
        .map(|w| w[1].cycle.saturating_sub(w[0].cycle + 1))
        .sum();
    assert_eq!(
        entries,
        ESTOPS + 1,
        "the first start and one recovery per e-stop; {} telemetry recorded, {lost} cycles \
         missing between them, the first in state {:?}",
        tel.len(),
        tel.first().map(|t| t.state)
    );
    let (q0, a) = (c.plant.initial_q.0, c.trajectory.periodic.amplitude.0);
    for s in &truth {
        for i in 0..7 {
            let off = (s.q[i] - q0[i]).abs();
            assert!(
                off <= 2.0 * a[i] + 0.02,
                "joint {} at {} s: {off} rad from the start pose, envelope {}",
                i + 1,
                s.stamp_ns as f64 * 1e-9,
                2.0 * a[i]
            );
        }
    }
    let last = tel
        .iter()
        .rev()
        .take(3000)
        .filter(|t| t.state == STATE_ACTIVE);
    for t in last {
        let q = q_of[&t.seq];
        for (q_d, q) in t.q_d.iter().zip(q) {
            assert!((q_d - q).abs() < 0.01, "tracking after the last recovery");
        }
    }
}
