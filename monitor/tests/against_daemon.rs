//! frictionmon against the real binaries: hal-sim and frictiond in lockstep (`--cpu 1` puts
//! hal-sim on frictiond's CPU), and a real-time daemon for `live`'s reconnection.
//!
//! - `record` started before the run captures every message: telemetry = the daemon's cycles,
//!   sensor = hal-sim's samples published, sim-truth = hal-sim's cycles, stats = every
//!   LoopStats seq; the file parses with the mcap crate, with the expected channels and schemas.
//! - `stats --json` reports the counters the daemon published in the LoopStats it names.
//! - `live` (in a pipe) waits, connects, notices the daemon's exit and reconnects to a new one.
//!
//! Build the other binaries first: `cargo build --release -p frictiond -p hal-sim`. The tests
//! run one at a time (they share two CPUs with the processes they start).
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

mod common;

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::Duration;

use frictiond_contract::LoopStats;
use frictiond_tests::{config, poll_until, unique_robot, Proc, Recorder, TempPath};
use serde_json::Value;

static SERIAL: Mutex<()> = Mutex::new(());

const CONFIG: &str = "dlr-medical.toml";

fn shipped() -> String {
    config(CONFIG).display().to_string()
}

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn lockstep_daemon(robot: &str) -> Proc {
    Proc::spawn(
        "frictiond",
        &[
            "run",
            "--config",
            &shipped(),
            "--robot",
            robot,
            "--timing",
            "lockstep",
        ],
    )
}

fn lockstep_sim(robot: &str, duration: &str, extra: &[&str]) -> Proc {
    let cfg = shipped();
    let mut args = vec![
        "--config",
        &cfg,
        "--robot",
        robot,
        "--lockstep",
        "--duration",
        duration,
        "--cpu",
        "1",
    ];
    args.extend_from_slice(extra);
    Proc::spawn("hal-sim", &args)
}

/// The number after `key ` in `log` (e.g. "samples published 6000").
fn number_after(log: &str, key: &str) -> u64 {
    let at = log
        .rfind(key)
        .unwrap_or_else(|| panic!("{key:?} not in:\n{log}"));
    log[at + key.len()..]
        .trim_start()
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no number after {key:?} in:\n{log}"))
}

#[test]
fn record_captures_every_message_of_a_lockstep_run() {
    let _serial = serial();
    let robot = unique_robot("rec");
    let file = TempPath::new(".mcap");
    let out = file.0.to_str().unwrap().to_string();
    let mut rec = Proc::spawn(
        "frictionmon",
        &["record", &out, "--robot", &robot, "--wait", "60"],
    );
    poll_until(Duration::from_secs(20), || {
        rec.log().contains("frictionmon: recording").then_some(())
    })
    .unwrap_or_else(|| panic!("recorder did not start:\n{}", rec.log()));

    let mut daemon = lockstep_daemon(&robot);
    let mut sim = lockstep_sim(&robot, "2", &[]);
    let st = sim.expect_exit(Duration::from_secs(120));
    assert!(st.success(), "hal-sim: {st}\n{}", sim.log());
    let st = daemon.interrupt(Duration::from_secs(10));
    assert!(st.success(), "frictiond: {st}\n{}", daemon.log());
    let (sim_log, daemon_log) = (sim.log(), daemon.log());
    let sim_cycles = number_after(&sim_log, "summary: cycles");
    let published = number_after(&sim_log, "samples published");
    let daemon_cycles = number_after(&daemon_log, "frictiond: cycles");
    assert_eq!(sim_cycles, 6000, "2 s at 3 kHz");

    // The recorder has everything once its progress line shows the daemon's last cycle.
    let want = format!("telemetry {daemon_cycles},");
    poll_until(Duration::from_secs(30), || {
        rec.log().contains(&want).then_some(())
    })
    .unwrap_or_else(|| panic!("recorder never reached {want:?}:\n{}", rec.log()));
    let st = rec.interrupt(Duration::from_secs(20));
    assert!(st.success(), "record: {st}\n{}", rec.log());

    let bytes = std::fs::read(&file.0).expect("the MCAP file");
    let summary = mcap::Summary::read(&bytes)
        .expect("a finished MCAP")
        .expect("with a summary section");
    let mut schemas = BTreeMap::new();
    for c in summary.channels.values() {
        let s = c.schema.as_ref().expect("every channel has a schema");
        assert_eq!(c.message_encoding, "json");
        assert_eq!(s.encoding, "jsonschema");
        let parsed: Value = serde_json::from_slice(&s.data).expect("schema is JSON");
        assert_eq!(parsed["title"], s.name.as_str());
        schemas.insert(c.topic.clone(), s.name.clone());
    }
    let topic = |s: &str| format!("frictiond/{robot}/{s}");
    let expected: BTreeMap<String, String> = frictiond_contract::topic::Topic::ALL
        .iter()
        .map(|t| (topic(t.suffix()), t.table().type_name.to_string()))
        .collect();
    assert_eq!(schemas, expected);

    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut tel_cycles = Vec::new();
    let mut stats_seqs = Vec::new();
    let mut last_stats_cycles = 0;
    for m in mcap::MessageStream::new(&bytes).expect("messages") {
        let m = m.expect("a readable message");
        *counts.entry(m.channel.topic.clone()).or_default() += 1;
        if m.channel.topic == topic("telemetry") {
            let v: Value = serde_json::from_slice(&m.data).expect("JSON");
            tel_cycles.push(v["cycle"].as_u64().expect("cycle"));
        } else if m.channel.topic == topic("stats") {
            let v: Value = serde_json::from_slice(&m.data).expect("JSON");
            stats_seqs.push(v["seq"].as_u64().expect("seq"));
            last_stats_cycles = v["cycles"].as_u64().expect("cycles");
        } else {
            serde_json::from_slice::<Value>(&m.data).expect("JSON");
        }
    }
    let n = |s: &str| counts.get(&topic(s)).copied().unwrap_or(0);
    println!(
        "recorded {counts:?}; hal-sim cycles {sim_cycles}, samples published {published}; \
         frictiond cycles {daemon_cycles}"
    );
    assert_eq!(n("telemetry"), daemon_cycles, "one telemetry per cycle");
    assert_eq!(
        tel_cycles,
        (0..daemon_cycles).collect::<Vec<_>>(),
        "none lost"
    );
    assert_eq!(last_stats_cycles, daemon_cycles, "the final LoopStats");
    assert_eq!(n("sensor"), published);
    assert_eq!(n("sim-truth"), sim_cycles);
    assert!(
        (published..=published + 2).contains(&n("command")),
        "every sample answered, plus the HOLD at exit: {}",
        n("command")
    );
    let last_seq = *stats_seqs.last().expect("LoopStats recorded");
    assert_eq!(
        stats_seqs,
        (1..=last_seq).collect::<Vec<_>>(),
        "every LoopStats"
    );
    assert_eq!(
        summary.stats.as_ref().unwrap().message_count,
        counts.values().sum::<u64>()
    );
    let last_line = rec.log().lines().last().unwrap_or_default().to_string();
    assert!(
        last_line.contains(&format!("telemetry {daemon_cycles}")),
        "{last_line}"
    );
}

#[test]
fn stats_json_reports_the_counters_the_daemon_published() {
    let _serial = serial();
    let robot = unique_robot("stats");
    let published = Recorder::<LoopStats>::start(&robot);
    let mut daemon = lockstep_daemon(&robot);
    // A long run with faults that move the counters: lost samples and rejected ones.
    let mut sim = lockstep_sim(
        &robot,
        "3600",
        &[
            "--inject",
            "drop@0.5+3000,fraction=0.01",
            "--inject",
            "non-finite@0.2,field=tau,joint=2",
        ],
    );
    poll_until(Duration::from_secs(30), || {
        (published.seen() > 5).then_some(())
    })
    .unwrap_or_else(|| panic!("no LoopStats; frictiond:\n{}", daemon.log()));
    let mut mon = Proc::spawn(
        "frictionmon",
        &["stats", "--robot", &robot, "--duration", "1.5", "--json"],
    );
    let st = mon.expect_exit(Duration::from_secs(30));
    let out = mon.log();
    assert!(st.success(), "stats: {st}\n{out}");
    sim.signal("INT");
    sim.expect_exit(Duration::from_secs(10));
    daemon.interrupt(Duration::from_secs(10));
    let all = published.finish();

    let v: Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}:\n{out}"));
    let seq = |k: &str| v["window"][k].as_u64().unwrap();
    let find = |s: u64| {
        all.iter()
            .find(|x| x.seq == s)
            .unwrap_or_else(|| panic!("LoopStats seq {s} was not published"))
    };
    let (first, last) = (find(seq("first_seq")), find(seq("last_seq")));
    assert!(last.seq > first.seq);
    assert_eq!(v["window"]["start_ns"], first.stamp_ns);
    assert_eq!(v["window"]["end_ns"], last.stamp_ns);
    assert_eq!(v["daemon"]["timing"], "lockstep");
    assert_eq!(v["daemon"]["period_ns"], last.period_ns);
    assert_eq!(v["daemon"]["start_ns"], last.start_ns);
    assert_eq!(v["rt"]["degraded_bits"], last.rt_degraded);
    let counters = |c: &Value, a: &LoopStats, b: Option<&LoopStats>| {
        let d = |f: fn(&LoopStats) -> u64| f(a) - b.map_or(0, f);
        assert_eq!(c["cycles"], d(|s| s.cycles));
        assert_eq!(c["overruns"], d(|s| s.overruns));
        assert_eq!(c["missed_samples"], d(|s| s.missed_samples));
        assert_eq!(c["stale_episodes"], d(|s| s.stale_episodes));
        assert_eq!(c["faults"], d(|s| s.faults));
        assert_eq!(c["allocations"], d(|s| s.allocations));
        assert_eq!(c["port_allocations"], d(|s| s.port_allocations));
        assert_eq!(c["rejected"]["non_finite"], d(|s| s.rejected[2]));
        assert_eq!(c["rejected_total"], d(|s| s.rejected.iter().sum()));
    };
    counters(&v["totals"], last, None);
    counters(&v["window_counts"], last, Some(first));
    assert_eq!(
        v["wake_latency"]["since_start"]["count"],
        last.wake_latency.count
    );
    assert_eq!(v["compute"]["since_start"]["max_ns"], last.compute.max_ns);
    assert_eq!(
        v["compute"]["count"],
        last.compute.count - first.compute.count
    );
    // The faults did move the counters.
    assert!(last.missed_samples > 0 && last.rejected[2] == 1, "{last:?}");
    println!(
        "stats window seq {}..{}: {} cycles, missed {}, rejected {}",
        first.seq, last.seq, v["window_counts"]["cycles"], last.missed_samples, last.rejected[2]
    );
}

#[test]
fn live_waits_connects_and_reconnects_across_a_daemon_restart() {
    let _serial = serial();
    let robot = unique_robot("live");
    let mut mon = Proc::spawn("frictionmon", &["live", "--robot", &robot]);
    let waiting = format!("frictionmon {robot}: waiting for frictiond");
    let connected = format!("frictionmon {robot}: INIT");
    // The position of the first line after `from` that contains `what`.
    let line_after =
        |log: &str, from: usize, what: &str| log[from..].find(what).map(|i| from + i + what.len());
    let at = poll_until(Duration::from_secs(10), || {
        line_after(&mon.log(), 0, &waiting)
    })
    .unwrap_or_else(|| panic!("no waiting line:\n{}", mon.log()));

    // A daemon without a bridge stays in INIT and publishes LoopStats at 20 Hz.
    let run = |robot: &str| {
        Proc::spawn(
            "frictiond",
            &["run", "--config", &shipped(), "--robot", robot],
        )
    };
    let mut d1 = run(&robot);
    let at = poll_until(Duration::from_secs(15), || {
        line_after(&mon.log(), at, &connected)
    })
    .unwrap_or_else(|| panic!("never connected:\n{}\nfrictiond:\n{}", mon.log(), d1.log()));
    assert!(d1.interrupt(Duration::from_secs(10)).success());
    let at = poll_until(Duration::from_secs(10), || {
        line_after(&mon.log(), at, &waiting)
    })
    .unwrap_or_else(|| panic!("daemon exit not noticed:\n{}", mon.log()));
    assert!(
        mon.log()[at..]
            .lines()
            .next()
            .unwrap_or("")
            .contains("last LoopStats"),
        "the waiting line tells when the daemon was last seen:\n{}",
        mon.log()
    );

    let mut d2 = run(&robot);
    poll_until(Duration::from_secs(15), || {
        line_after(&mon.log(), at, &connected)
    })
    .unwrap_or_else(|| panic!("no reconnect:\n{}\nfrictiond:\n{}", mon.log(), d2.log()));
    assert!(d2.interrupt(Duration::from_secs(10)).success());
    let st = mon.interrupt(Duration::from_secs(10));
    assert_eq!(st.code(), Some(0), "{}", mon.log());
}
