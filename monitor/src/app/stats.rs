//! `frictionmon stats`: one summary of the loop, text or JSON.

use std::io::{self, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use frictiond_contract::LoopStats;
use frictiond_record::Payload;

use super::*;
use crate::fleet::session::Endpoints;
use crate::model::{is_new_run, Liveness};
use crate::now_ns;
use crate::source::Feed;
use crate::stats::{summarize, to_json, to_text};

/// Calls `f` with every pending `LoopStats` of `feed`.
fn drain_stats(feed: &dyn Feed, mut f: impl FnMut(&LoopStats)) -> usize {
    feed.drain_payloads(&mut |p, _| {
        if let Payload::Stats(s) = p {
            f(&s);
        }
    })
}

/// Waits up to `wait` for a `LoopStats` that proves a running daemon; returns it.
fn first_live_stats(
    source: &dyn Feed,
    liveness: &mut Liveness,
    robot: &str,
    wait: Duration,
    stop: &AtomicBool,
) -> Result<Box<LoopStats>, AppError> {
    let start = Instant::now();
    loop {
        let mut found: Option<Box<LoopStats>> = None;
        drain_stats(source, |s| {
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

/// `frictionmon stats`: one summary after `duration` on stdout (text or JSON), of `robot` here
/// or, with `remote` (its host and the endpoints to reach it), on another host.
pub fn stats(
    robot: &str,
    remote: Option<(&str, &Endpoints)>,
    duration: Duration,
    wait: Duration,
    json: bool,
    stop: &AtomicBool,
) -> Result<(), AppError> {
    let source = open_feed(robot, &[], remote)?;
    let source = source.as_ref();
    let mut liveness = Liveness::default();
    let mut first = first_live_stats(source, &mut liveness, robot, wait, stop)?;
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
        drain_stats(source, |s| {
            liveness.observe(s, now_ns());
            fold(s, &mut first, &mut last);
        });
        if !liveness.alive(now_ns()) {
            stopped = true;
            break;
        }
    }
    drain_stats(source, |s| fold(s, &mut first, &mut last));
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
