//! `frictionmon record`: every stream into an MCAP file, from a receiving thread that never
//! waits on the disk.

use std::fs::File;
use std::io::{self, BufWriter, IsTerminal, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};

use frictiond_contract::topic::Topic;

use super::*;
use crate::fleet::session::Endpoints;
use crate::model::Liveness;
use crate::now_ns;
use crate::record::{counts_line, Counts, McapRecorder, Payload, Received};

/// Messages the recorder may hold in memory before it drops (about 250 MB).
pub const MAX_BACKLOG: usize = 500_000;

/// What the receiving thread shares with the writer.
struct Shared {
    finish: AtomicBool,
    pending: AtomicUsize,
    dropped: AtomicU64,
}

/// Receives every stream as fast as it comes (own thread: a lockstep run publishes 60 000
/// cycles per second, 16 ms fill a 1024-sample buffer) and hands batches to the writer.
/// Receive times are taken once per drain (within 1 ms).
fn receive_all(
    robot: &str,
    remote: Option<(&str, &Endpoints)>,
    shared: &Shared,
    tx: &mpsc::Sender<Vec<Received>>,
    ready: mpsc::Sender<Result<(), String>>,
) {
    let source = match open_feed(robot, &Topic::ALL, remote) {
        Ok(s) => s,
        Err(e) => {
            let _ = ready.send(Err(e.to_string()));
            return;
        }
    };
    let _ = ready.send(Ok(()));
    let mut batch: Vec<Received> = Vec::with_capacity(BATCH);
    let mut last_send = Instant::now();
    loop {
        let finishing = shared.finish.load(Ordering::Acquire);
        let before = batch.len();
        let recv_ns = now_ns();
        source.drain_payloads(&mut |payload, publisher| {
            batch.push(Received {
                recv_ns,
                payload,
                publisher,
            })
        });
        let got = batch.len() - before;
        // Few, large batches: every hand-over wakes the writer.
        if !batch.is_empty()
            && (batch.len() >= BATCH || last_send.elapsed() >= BATCH_AGE || finishing)
        {
            let n = batch.len();
            if shared.pending.load(Ordering::Relaxed) + n > MAX_BACKLOG {
                shared.dropped.fetch_add(n as u64, Ordering::Relaxed);
                batch.clear();
            } else {
                shared.pending.fetch_add(n, Ordering::Relaxed);
                let full = std::mem::replace(&mut batch, Vec::with_capacity(BATCH));
                if tx.send(full).is_err() {
                    return;
                }
            }
            last_send = Instant::now();
        }
        if finishing {
            return;
        }
        // A busy stream (a lockstep run) is drained back to back; 2 ms of sleep are 1/8 of a
        // 1024-sample buffer at 64 000 samples per second.
        if got < 256 {
            std::thread::sleep(RX_SLEEP);
        }
    }
}

/// Messages per hand-over from the receiving thread to the writer.
const BATCH: usize = 4096;
/// Longest a message waits in the receiving thread.
const BATCH_AGE: Duration = Duration::from_millis(50);
/// The receiving thread's sleep between drains.
const RX_SLEEP: Duration = Duration::from_millis(2);

fn file_error(path: &Path, e: impl std::fmt::Display) -> AppError {
    AppError::File {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

/// `frictionmon record`: every stream of `robot` into the MCAP file `path` until `duration`
/// (none: until Ctrl-C) with a progress line on stderr; without a running daemon within `wait`
/// the file is removed and the command fails. With `remote` (a host and its gateway's endpoints)
/// the robot is another host's: the file then holds its stats and its decimated telemetry.
pub fn record(
    path: &Path,
    robot: &str,
    remote: Option<(String, Endpoints)>,
    duration: Option<Duration>,
    wait: Duration,
    stop: &AtomicBool,
) -> Result<(), AppError> {
    let file = File::create(path).map_err(|e| file_error(path, e))?;
    let started_ns = now_ns();
    let rec = McapRecorder::new(
        BufWriter::with_capacity(1 << 20, file),
        robot,
        started_ns,
        concat!("frictionmon ", env!("CARGO_PKG_VERSION")),
    )
    .map_err(|e| file_error(path, e))?;
    let shared = Arc::new(Shared {
        finish: AtomicBool::new(false),
        pending: AtomicUsize::new(0),
        dropped: AtomicU64::new(0),
    });
    let (tx, rx) = mpsc::channel::<Vec<Received>>();
    let (ready_tx, ready_rx) = mpsc::channel();
    let receiver = {
        let (robot, shared) = (robot.to_string(), shared.clone());
        std::thread::Builder::new()
            .name("frictionmon-rx".into())
            .spawn(move || {
                let remote = remote.as_ref().map(|(h, e)| (h.as_str(), e));
                receive_all(&robot, remote, &shared, &tx, ready_tx)
            })
            .map_err(|e| AppError::Recorder(e.to_string()))?
    };
    let ready = ready_rx
        .recv()
        .unwrap_or_else(|_| Err("the receiving thread ended".into()));
    let result = match ready {
        Ok(()) => record_loop(path, robot, rec, &rx, &shared, duration, wait, stop),
        Err(e) => Err(AppError::Recorder(e)),
    };
    shared.finish.store(true, Ordering::Release);
    let _ = receiver.join();
    // Nothing worth keeping without a daemon; a file that failed later is kept for recovery.
    if matches!(
        result,
        Err(AppError::NoDaemon { .. }) | Err(AppError::Recorder(_))
    ) {
        let _ = std::fs::remove_file(path);
    }
    result
}

#[allow(clippy::too_many_arguments)]
fn record_loop(
    path: &Path,
    robot: &str,
    mut rec: McapRecorder<BufWriter<File>>,
    rx: &mpsc::Receiver<Vec<Received>>,
    shared: &Shared,
    duration: Option<Duration>,
    wait: Duration,
    stop: &AtomicBool,
) -> Result<(), AppError> {
    let start = Instant::now();
    let mut liveness = Liveness::default();
    let mut seen = false;
    let tty = io::stderr().is_terminal();
    eprintln!(
        "frictionmon: recording frictiond/{robot}/* to {} {}",
        path.display(),
        match duration {
            Some(d) => format!("for {:.1} s", d.as_secs_f64()),
            None => "until Ctrl-C".into(),
        }
    );
    let mut next_progress = start + Duration::from_secs(1);
    let mut write_batch = |rec: &mut McapRecorder<_>, batch: Vec<Received>, seen: &mut bool| {
        shared.pending.fetch_sub(batch.len(), Ordering::Relaxed);
        for r in &batch {
            if let Payload::Stats(s) = &r.payload {
                *seen |= liveness.observe(s, r.recv_ns);
            }
            rec.write(r).map_err(|e| file_error(path, e))?;
        }
        Ok::<(), AppError>(())
    };
    let progress = |counts: &Counts, seen: bool, end: &str| {
        let size = std::fs::metadata(path).map_or(0, |m| m.len());
        let dropped = shared.dropped.load(Ordering::Relaxed);
        let line = format!(
            "frictionmon: recording {}: {:.1} s, {}, {:.1} MB{}{}",
            path.display(),
            start.elapsed().as_secs_f64(),
            counts_line(counts),
            size as f64 / 1e6,
            if dropped > 0 {
                format!(", DROPPED {dropped} (writer behind)")
            } else {
                String::new()
            },
            if seen { "" } else { ", waiting for frictiond" },
        );
        let mut err = io::stderr().lock();
        let _ = if tty {
            write!(err, "\r\x1b[2K{line}{end}")
        } else {
            writeln!(err, "{line}")
        };
    };
    loop {
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(batch) => write_batch(&mut rec, batch, &mut seen)?,
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(AppError::Recorder("the receiving thread ended".into()))
            }
        }
        if !seen && start.elapsed() >= wait {
            return Err(AppError::NoDaemon {
                robot: robot.to_string(),
                wait: wait.as_secs_f64(),
            });
        }
        if stop.load(Ordering::Relaxed) || duration.is_some_and(|d| start.elapsed() >= d) {
            break;
        }
        if Instant::now() >= next_progress {
            progress(&rec.counts(), seen, "");
            next_progress += Duration::from_secs(1);
        }
    }
    // The receiver drains once more after `finish` and then hangs up.
    shared.finish.store(true, Ordering::Release);
    while let Ok(batch) = rx.recv() {
        write_batch(&mut rec, batch, &mut seen)?;
    }
    let counts = rec.counts();
    let file = rec.finish().map_err(|e| file_error(path, e))?;
    let file = file.into_inner().map_err(|e| file_error(path, e.error()))?;
    file.sync_all().map_err(|e| file_error(path, e))?;
    progress(&counts, true, "\n");
    if !seen {
        return Err(AppError::NoDaemon {
            robot: robot.to_string(),
            wait: wait.as_secs_f64(),
        });
    }
    let dropped = shared.dropped.load(Ordering::Relaxed);
    if dropped > 0 {
        return Err(AppError::Dropped { dropped });
    }
    Ok(())
}
