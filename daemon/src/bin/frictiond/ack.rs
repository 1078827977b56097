//! `frictiond ack CONFIG`: acknowledges the collision reaction in force on the robot of CONFIG
//! (`collision.recovery = "acknowledge"`), through the contract's `frictiond::Ack`, and says
//! whether a running frictiond took it (its `LoopStats.acknowledged` rose) within two seconds.

use std::time::{Duration, Instant};

use frictiond_contract::{Ack, LoopStats};
use frictiond_ipc::clock::now_ns;
use frictiond_ipc::services::{create_node, create_writer, open_publish_subscribe};
use iceoryx2::prelude::*;

/// How long to wait for the daemon to show the acknowledge taken.
const WAIT: Duration = Duration::from_secs(2);

/// What became of the acknowledge.
pub enum Outcome {
    /// A reaction was in force and took it.
    Taken,
    /// frictiond runs, but no reaction waited for an acknowledge.
    NothingToAcknowledge,
    /// No LoopStats arrived: frictiond does not run for this robot.
    NoDaemon,
}

/// Sends one acknowledge to `robot` with `n_joints` joints.
pub fn send(robot: &str, n_joints: u32) -> Result<Outcome, String> {
    set_log_level_from_env_or(LogLevel::Error);
    let node = create_node("frictiond-ack").map_err(|e| e.to_string())?;
    let stats = open_publish_subscribe::<LoopStats>(&node, robot).map_err(|e| e.to_string())?;
    let stats = stats
        .subscriber_builder()
        .create()
        .map_err(|e| format!("stats subscriber: {e}"))?;
    let acks = open_publish_subscribe::<Ack>(&node, robot).map_err(|e| e.to_string())?;
    let writer = create_writer(&node, &acks).map_err(|e| e.to_string())?;
    let newest = || {
        let mut last = None;
        while let Ok(Some(s)) = stats.receive() {
            last = Some(s.payload().acknowledged);
        }
        last
    };
    // The daemon's count before, from its history sample or the next one.
    let start = Instant::now();
    let mut before = newest();
    while before.is_none() && start.elapsed() < WAIT {
        std::thread::sleep(Duration::from_millis(20));
        before = newest();
    }
    let Some(before) = before else {
        return Ok(Outcome::NoDaemon);
    };
    let stamp = now_ns();
    let ack = Ack {
        n_joints,
        // Unique and increasing from one acknowledge to the next.
        seq: stamp,
        stamp_ns: stamp,
        ..Ack::zeroed()
    };
    writer
        .send_copy(ack)
        .map_err(|e| format!("ack publish: {e}"))?;
    // Kept alive until the daemon has read it (it reads every cycle).
    let sent = Instant::now();
    while sent.elapsed() < WAIT {
        std::thread::sleep(Duration::from_millis(20));
        if newest().is_some_and(|n| n > before) {
            return Ok(Outcome::Taken);
        }
    }
    Ok(Outcome::NothingToAcknowledge)
}
