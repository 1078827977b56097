//! `frictionmon stats`: one summary of the loop, text or JSON.

use std::io::{self, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use frictiond_contract::LoopStats;

use super::*;
use crate::model::{is_new_run, Liveness};
use crate::now_ns;
use crate::source::{drain, Source};
use crate::stats::{summarize, to_json, to_text};

/// Waits up to `wait` for a `LoopStats` that proves a running daemon; returns it.
fn first_live_stats(
    source: &Source,
    liveness: &mut Liveness,
    robot: &str,
    wait: Duration,
    stop: &AtomicBool,
) -> Result<Box<LoopStats>, AppError> {
    let start = Instant::now();
    loop {
        let mut found: Option<Box<LoopStats>> = None;
        drain(&source.stats, |s| {
            let evidence = liveness.observe(s, now_ns());
            if evidence || found.is_some() {
                found = Some(Box::new(*s));
            }
        });
        if let Some(f) = found {
            return Ok(f);
        }
        if start.elapsed() >= wait || stop.load(Ordering::Relaxed) {
            return Err(AppError::NoDaemon {
                robot: robot.to_string(),
                wait: wait.as_secs_f64(),
            });
        }
        std::thread::sleep(POLL);
    }
}

/// `frictionmon stats`: one summary after `duration` on stdout (text or JSON).
pub fn stats(
    robot: &str,
    duration: Duration,
    wait: Duration,
    json: bool,
    stop: &AtomicBool,
) -> Result<(), AppError> {
    let source = Source::open(robot, &[])?;
    let mut liveness = Liveness::default();
    let mut first = first_live_stats(&source, &mut liveness, robot, wait, stop)?;
    let mut last = first.clone();
    let mut restarts = 0;
    let start = Instant::now();
    let mut stopped = false;
    let mut fold = |s: &LoopStats, first: &mut LoopStats, last: &mut LoopStats| {
        if is_new_run(last, s) {
            restarts += 1;
            *first = *s;
        }
        *last = *s;
    };
    while start.elapsed() < duration && !stop.load(Ordering::Relaxed) {
        std::thread::sleep(POLL.min(duration.saturating_sub(start.elapsed())));
        drain(&source.stats, |s| {
            liveness.observe(s, now_ns());
            fold(s, &mut first, &mut last);
        });
        if !liveness.alive(now_ns()) {
            stopped = true;
            break;
        }
    }
    drain(&source.stats, |s| fold(s, &mut first, &mut last));
    let interrupted = stop.load(Ordering::Relaxed);
    let summary = summarize(robot, &first, &last, restarts, !stopped && !interrupted);
    let text = if json {
        to_json(&summary)
    } else {
        to_text(&summary)
    };
    let mut out = io::stdout().lock();
    let _ = out.write_all(text.as_bytes()).and_then(|_| out.flush());
    if stopped {
        return Err(AppError::Stopped {
            robot: robot.to_string(),
            after: summary.window.duration_s,
        });
    }
    Ok(())
}
