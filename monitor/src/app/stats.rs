//! `frictionmon stats`: one summary of the loop, text or JSON.

use std::io::{self, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use frictiond_contract::LoopStats;

use super::*;
use crate::fleet::remote::RemoteStats;
use crate::fleet::session::Endpoints;
use crate::model::{is_new_run, Liveness};
use crate::now_ns;
use crate::source::{drain, Source};
use crate::stats::{summarize, to_json, to_text};

/// Where `stats` reads `LoopStats` from: this host's iceoryx2 services, or another host's
/// gateway (`--remote HOST/ROBOT`).
pub enum StatsFeed {
    /// This host.
    Local(Box<Source>),
    /// A robot of another host, through its gateway.
    Remote(RemoteStats),
}

impl StatsFeed {
    /// Opens the feed of `robot` here, or of `remote` (host, robot) through `endpoints`.
    pub fn open(robot: &str, remote: Option<(&str, &Endpoints)>) -> Result<Self, AppError> {
        Ok(match remote {
            None => StatsFeed::Local(Box::new(Source::open(robot, &[])?)),
            Some((host, endpoints)) => StatsFeed::Remote(
                RemoteStats::open(host, robot, endpoints)
                    .map_err(|e| AppError::Remote(e.to_string()))?,
            ),
        })
    }

    fn drain(&mut self, f: impl FnMut(&LoopStats)) -> usize {
        match self {
            StatsFeed::Local(s) => drain(&s.stats, f),
            StatsFeed::Remote(r) => r.drain(f),
        }
    }
}

/// Waits up to `wait` for a `LoopStats` that proves a running daemon; returns it.
fn first_live_stats(
    source: &mut StatsFeed,
    liveness: &mut Liveness,
    robot: &str,
    wait: Duration,
    stop: &AtomicBool,
) -> Result<Box<LoopStats>, AppError> {
    let start = Instant::now();
    loop {
        let mut found: Option<Box<LoopStats>> = None;
        source.drain(|s| {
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
    let mut source = StatsFeed::open(robot, remote)?;
    let mut liveness = Liveness::default();
    let mut first = first_live_stats(&mut source, &mut liveness, robot, wait, stop)?;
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
        source.drain(|s| {
            liveness.observe(s, now_ns());
            fold(s, &mut first, &mut last);
        });
        if !liveness.alive(now_ns()) {
            stopped = true;
            break;
        }
    }
    source.drain(|s| fold(s, &mut first, &mut last));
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
