//! The command line without a real daemon: exit codes and messages when none runs, a dead
//! daemon's leftover LoopStats not taken for a live one, bad usage, and `live` in a pipe. A
//! stand-in publisher of LoopStats plays the daemon where one is needed.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

mod common;

use std::time::Duration;

use common::FakeDaemon;
use frictiond_tests::{poll_until, unique_robot, Proc, TempPath};

const EXIT_TIMEOUT: Duration = Duration::from_secs(20);

fn run(args: &[&str]) -> (i32, String) {
    let mut p = Proc::spawn("frictionmon", args);
    let st = p.expect_exit(EXIT_TIMEOUT);
    (st.code().unwrap_or(-1), p.log())
}

#[test]
fn stats_without_a_daemon_fails_with_one_line() {
    let robot = unique_robot("none");
    let (code, log) = run(&["stats", "--robot", &robot, "--wait", "0.5", "--json"]);
    assert_eq!(code, 1, "{log}");
    assert_eq!(
        log,
        format!(
            "frictionmon: no frictiond running for robot {robot} (no fresh LoopStats on \
             frictiond/{robot}/stats within 0.5 s)\n"
        ),
        "exactly one line on stderr, nothing on stdout"
    );
}

#[test]
fn record_without_a_daemon_fails_and_leaves_no_file() {
    let robot = unique_robot("none");
    let file = TempPath::new(".mcap");
    let out = file.0.to_str().unwrap();
    let (code, log) = run(&["record", out, "--robot", &robot, "--wait", "0.5"]);
    assert_eq!(code, 1, "{log}");
    assert!(
        log.lines().last().unwrap().starts_with(&format!(
            "frictionmon: no frictiond running for robot {robot}"
        )),
        "{log}"
    );
    assert!(!file.0.exists(), "no file without a daemon");
}

#[test]
fn bad_usage_exits_2() {
    for args in [
        vec!["stats", "--bogus"],
        vec!["stats", "--duration", "0"],
        vec!["stats", "--duration", "soon"],
        vec!["live", "--robot", "no/slash"],
        vec!["live", "--robot", ""],
        vec!["record"],
        vec!["plot"],
        vec!["plot", "a.mcap", "--out"],
        vec!["frobnicate"],
    ] {
        let (code, log) = run(&args);
        assert_eq!(code, 2, "{args:?}: {log}");
    }
    let (code, log) = run(&["--version"]);
    assert_eq!(code, 0);
    assert!(log.starts_with("frictionmon "), "{log}");
}

#[test]
fn a_dead_daemons_last_loop_stats_is_not_a_running_daemon() {
    let robot = unique_robot("stale");
    let _dead = FakeDaemon::start(&robot, false);
    let (code, log) = run(&["stats", "--robot", &robot, "--wait", "1"]);
    assert_eq!(code, 1, "{log}");
    assert!(log.contains("no frictiond running"), "{log}");
}

#[test]
fn stats_summarises_a_publishing_daemon() {
    let robot = unique_robot("fake");
    let _daemon = FakeDaemon::start(&robot, true);
    let (code, log) = run(&["stats", "--robot", &robot, "--duration", "1", "--json"]);
    assert_eq!(code, 0, "{log}");
    let v: serde_json::Value = serde_json::from_str(&log).unwrap_or_else(|e| panic!("{e}: {log}"));
    assert_eq!(v["robot"], robot.as_str());
    assert_eq!(v["complete"], true);
    assert_eq!(v["daemon"]["state"], "ACTIVE");
    assert_eq!(v["totals"]["overruns"], 4);
    assert_eq!(v["totals"]["rejected"]["out_of_range"], 2);
    assert_eq!(v["window_counts"]["overruns"], 0);
    let (first, last) = (
        v["window"]["first_seq"].as_u64().unwrap(),
        v["window"]["last_seq"].as_u64().unwrap(),
    );
    assert!(last > first, "a window of LoopStats: {first}..{last}");
}

#[test]
fn stats_fails_when_the_daemon_stops_in_the_window() {
    let robot = unique_robot("stops");
    let daemon = FakeDaemon::start(&robot, true);
    let mut p = Proc::spawn(
        "frictionmon",
        &["stats", "--robot", &robot, "--duration", "30", "--json"],
    );
    // Once the monitor subscribed it has the history sample within a poll; then stop.
    poll_until(EXIT_TIMEOUT, || (daemon.subscribers() > 0).then_some(()))
        .expect("the monitor subscribed");
    std::thread::sleep(Duration::from_millis(500));
    drop(daemon);
    let st = p.expect_exit(EXIT_TIMEOUT);
    let log = p.log();
    assert_eq!(st.code(), Some(1), "{log}");
    assert!(log.contains("\"complete\": false"), "{log}");
    assert!(log.contains("stopped publishing LoopStats"), "{log}");
}

#[test]
fn live_in_a_pipe_prints_plain_status_lines_and_exits_0_on_sigint() {
    let robot = unique_robot("pipe");
    let mut p = Proc::spawn("frictionmon", &["live", "--robot", &robot]);
    let waiting = format!(
        "frictionmon {robot}: waiting for frictiond (no LoopStats on frictiond/{robot}/stats)"
    );
    poll_until(Duration::from_secs(10), || {
        p.log().contains(&waiting).then_some(())
    })
    .unwrap_or_else(|| panic!("no waiting line; log:\n{}", p.log()));
    let daemon = FakeDaemon::start(&robot, true);
    let live = format!("frictionmon {robot}: ACTIVE");
    poll_until(Duration::from_secs(10), || {
        p.log().contains(&live).then_some(())
    })
    .unwrap_or_else(|| panic!("no live line; log:\n{}", p.log()));
    drop(daemon);
    let st = p.interrupt(EXIT_TIMEOUT);
    assert_eq!(st.code(), Some(0), "{}", p.log());
    assert!(
        !p.log().contains('\x1b'),
        "no terminal control sequences in a pipe"
    );
}
