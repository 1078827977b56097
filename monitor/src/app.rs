//! The imperative shell of `live`, `stats` and `record`: ports, clocks, terminal, files and
//! signals around the pure [`crate::model`], [`crate::ui`], [`crate::stats`] and
//! [`crate::record`].

use std::fs::File;
use std::io::{self, BufWriter, IsTerminal, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};

use frictiond_shared::contract::LoopStats;
use frictiond_shared::services::Topic;
use ratatui::backend::Backend;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
use ratatui::Terminal;

use crate::model::{is_new_run, Liveness, Model};
use crate::now_ns;
use crate::record::{counts_line, Counts, McapRecorder, Payload, Received};
use crate::source::{drain, drain_opt, Source, SourceError};
use crate::stats::{summarize, to_json, to_text};
use crate::ui::{self, UiState};

/// Why a command failed (exit code 1, this one line on stderr).
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// The iceoryx2 ports could not be opened.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// No daemon published fresh LoopStats in time.
    #[error("no frictiond running for robot {robot} (no fresh LoopStats on frictiond/{robot}/stats within {wait:.1} s)")]
    NoDaemon {
        /// Robot name.
        robot: String,
        /// How long the monitor waited [s].
        wait: f64,
    },
    /// The daemon stopped publishing during `stats`.
    #[error("frictiond for robot {robot} stopped publishing LoopStats after {after:.1} s; the summary covers that much")]
    Stopped {
        /// Robot name.
        robot: String,
        /// Seconds of window collected.
        after: f64,
    },
    /// The terminal failed.
    #[error("terminal: {0}")]
    Terminal(String),
    /// A file could not be written.
    #[error("{path}: {reason}")]
    File {
        /// The file.
        path: String,
        /// What failed.
        reason: String,
    },
    /// The recorder dropped messages because writing fell behind.
    #[error(
        "{dropped} messages dropped because the writer fell behind; the file is complete otherwise"
    )]
    Dropped {
        /// Messages dropped.
        dropped: u64,
    },
    /// The recorder's receiving thread failed.
    #[error("recorder: {0}")]
    Recorder(String),
}

/// Poll interval of every command's receive loop: 100 Hz, well within the 1024-sample buffers
/// at 3 kHz.
pub const POLL: Duration = Duration::from_millis(10);

/// Folds everything pending on `source` (stats and telemetry) into `model`, then advances its
/// clock; returns the number of messages.
pub fn fold_pending(source: &Source, model: &mut Model) -> usize {
    let now = now_ns();
    let mut n = drain(&source.stats, |s| model.on_stats(s, now));
    n += drain_opt(&source.telemetry, |t| model.on_telemetry(t));
    model.tick(now_ns());
    n
}

// ---------------------------------------------------------------------------------------------
// live

/// A key or terminal event the live screen reacts to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// `q`, Esc or Ctrl-C.
    Quit,
    /// `p` or space: freeze or unfreeze the display.
    Pause,
    /// `j` or down.
    NextJoint,
    /// `k` or up.
    PrevJoint,
    /// The terminal was resized: draw now.
    Redraw,
}

/// Cadence of the live screen.
#[derive(Debug, Clone, Copy)]
pub struct LiveTiming {
    /// Time between frames.
    pub frame: Duration,
    /// Longest wait for input between receives.
    pub poll: Duration,
}

impl Default for LiveTiming {
    fn default() -> Self {
        Self {
            frame: Duration::from_millis(100),
            poll: POLL,
        }
    }
}

/// The input of the live screen from the controlling terminal.
///
/// crossterm 0.29 reads a hung-up terminal forever (its read loop takes EOF for "no data yet"),
/// so the terminal is polled first and crossterm is only asked when input is there, or right
/// after an event (it may hold more it parsed from the same read). A hang-up is an error, which
/// ends the live screen. Resizes need no event: every frame takes the terminal's size.
pub struct TermInput {
    tty: Option<File>,
    maybe_buffered: bool,
}

impl TermInput {
    /// Opens `/dev/tty` for polling (without it, crossterm is polled directly).
    pub fn open() -> Self {
        Self {
            tty: File::open("/dev/tty").ok(),
            maybe_buffered: false,
        }
    }

    /// One input within `timeout`, if any.
    pub fn next(&mut self, timeout: Duration) -> io::Result<Option<Input>> {
        if let (Some(tty), false) = (&self.tty, self.maybe_buffered) {
            use std::os::fd::AsRawFd;
            let mut pfd = libc::pollfd {
                fd: tty.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            };
            let ms = timeout.as_millis().min(i32::MAX as u128) as i32;
            // SAFETY: one valid pollfd for the duration of the call.
            if unsafe { libc::poll(&mut pfd, 1, ms) } < 0 {
                let e = io::Error::last_os_error();
                return match e.kind() {
                    io::ErrorKind::Interrupted => Ok(None),
                    _ => Err(e),
                };
            }
            if pfd.revents & (libc::POLLHUP | libc::POLLERR | libc::POLLNVAL) != 0 {
                return Err(io::Error::new(
                    io::ErrorKind::BrokenPipe,
                    "the terminal hung up",
                ));
            }
            if pfd.revents & libc::POLLIN == 0 {
                return Ok(None);
            }
        }
        let wait = if self.tty.is_some() {
            Duration::ZERO
        } else {
            timeout
        };
        if !event::poll(wait)? {
            self.maybe_buffered = false;
            return Ok(None);
        }
        self.maybe_buffered = true;
        Ok(input_of(event::read()?))
    }
}

/// The meaning of a terminal event.
pub fn input_of(e: Event) -> Option<Input> {
    match e {
        Event::Key(k) if k.kind != KeyEventKind::Release => match k.code {
            KeyCode::Char('q') | KeyCode::Esc => Some(Input::Quit),
            KeyCode::Char('c') if k.modifiers.contains(KeyModifiers::CONTROL) => Some(Input::Quit),
            KeyCode::Char('p') | KeyCode::Char(' ') => Some(Input::Pause),
            KeyCode::Char('j') | KeyCode::Down => Some(Input::NextJoint),
            KeyCode::Char('k') | KeyCode::Up => Some(Input::PrevJoint),
            _ => None,
        },
        Event::Resize(..) => Some(Input::Redraw),
        _ => None,
    }
}

/// The live screen's loop on any ratatui backend: receive, fold, draw every `timing.frame`,
/// react to `input`; ends on quit, `stop`, or after `run_for`.
pub fn live_loop<B: Backend>(
    terminal: &mut Terminal<B>,
    source: &Source,
    model: &mut Model,
    stop: &AtomicBool,
    timing: LiveTiming,
    run_for: Option<Duration>,
    mut input: impl FnMut(Duration) -> io::Result<Option<Input>>,
) -> Result<(), AppError> {
    let mut ui_state = UiState::default();
    let mut frozen: Option<Model> = None;
    let start = Instant::now();
    let mut next_frame = start;
    let mut redraw = true;
    while !stop.load(Ordering::Relaxed) && run_for.is_none_or(|d| start.elapsed() < d) {
        fold_pending(source, model);
        let now = Instant::now();
        if redraw || now >= next_frame {
            let shown = frozen.as_ref().unwrap_or(model);
            terminal
                .draw(|f| ui::draw(f, shown, &ui_state))
                .map_err(|e| AppError::Terminal(e.to_string()))?;
            next_frame = now + timing.frame;
            redraw = false;
        }
        let wait = timing
            .poll
            .min(next_frame.saturating_duration_since(Instant::now()));
        match input(wait).map_err(|e| AppError::Terminal(e.to_string()))? {
            Some(Input::Quit) => break,
            Some(Input::Pause) => {
                ui_state.paused = !ui_state.paused;
                frozen = ui_state.paused.then(|| model.clone());
                redraw = true;
            }
            Some(Input::NextJoint) => {
                ui_state.next_joint(model.n_joints());
                redraw = true;
            }
            Some(Input::PrevJoint) => {
                ui_state.prev_joint(model.n_joints());
                redraw = true;
            }
            Some(Input::Redraw) => redraw = true,
            None => {}
        }
    }
    Ok(())
}

/// Without a terminal: one status line every `every` on `out` until `stop` or `run_for`; a
/// closed output (the reader of a pipe left) ends it quietly.
pub fn plain_loop(
    source: &Source,
    model: &mut Model,
    stop: &AtomicBool,
    out: &mut dyn Write,
    every: Duration,
    run_for: Option<Duration>,
) -> Result<(), AppError> {
    let start = Instant::now();
    let mut next = start + every;
    while !stop.load(Ordering::Relaxed) && run_for.is_none_or(|d| start.elapsed() < d) {
        fold_pending(source, model);
        let now = Instant::now();
        if now >= next {
            let line = ui::status_line(model);
            if writeln!(out, "{line}").and_then(|_| out.flush()).is_err() {
                return Ok(());
            }
            next = (next + every).max(now);
        }
        std::thread::sleep(POLL.min(next.saturating_duration_since(Instant::now())));
    }
    Ok(())
}

/// `frictionmon live`: the terminal UI, or plain status lines when stdout is not a terminal.
pub fn live(robot: &str, stop: &Arc<AtomicBool>) -> Result<(), AppError> {
    let source = Source::open(robot, &[Topic::Telemetry])?;
    let mut model = Model::new(robot);
    if !io::stdout().is_terminal() {
        return plain_loop(
            &source,
            &mut model,
            stop,
            &mut io::stdout().lock(),
            Duration::from_secs(1),
            None,
        );
    }
    // Raw mode, alternate screen, and a panic hook that restores the terminal.
    let mut terminal = ratatui::try_init().map_err(|e| AppError::Terminal(e.to_string()))?;
    let done = Arc::new(AtomicBool::new(false));
    exit_if_stuck_after_stop(stop.clone(), done.clone());
    let mut input = TermInput::open();
    let result = live_loop(
        &mut terminal,
        &source,
        &mut model,
        stop,
        LiveTiming::default(),
        None,
        |t| input.next(t),
    );
    ratatui::restore();
    done.store(true, Ordering::Relaxed);
    result
}

/// Last resort: once a signal asked to stop, the process ends within 3 s even if a terminal
/// call never returns.
fn exit_if_stuck_after_stop(stop: Arc<AtomicBool>, done: Arc<AtomicBool>) {
    let _ = std::thread::Builder::new()
        .name("frictionmon-watchdog".into())
        .spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(100));
            }
            std::thread::sleep(Duration::from_secs(3));
            if !done.load(Ordering::Relaxed) {
                std::process::exit(1);
            }
        });
}

// ---------------------------------------------------------------------------------------------
// stats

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

// ---------------------------------------------------------------------------------------------
// record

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
    shared: &Shared,
    tx: &mpsc::Sender<Vec<Received>>,
    ready: mpsc::Sender<Result<(), String>>,
) {
    let source = match Source::open(
        robot,
        &[
            Topic::Sensor,
            Topic::Command,
            Topic::Telemetry,
            Topic::SimTruth,
        ],
    ) {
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
        let mut push = |payload| batch.push(Received { recv_ns, payload });
        drain(&source.stats, |s| push(Payload::Stats(Box::new(*s))));
        drain_opt(&source.sensor, |s| push(Payload::Sensor(*s)));
        drain_opt(&source.command, |s| push(Payload::Command(*s)));
        drain_opt(&source.telemetry, |s| push(Payload::Telemetry(*s)));
        drain_opt(&source.truth, |s| push(Payload::SimTruth(*s)));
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
/// the file is removed and the command fails.
pub fn record(
    path: &Path,
    robot: &str,
    duration: Option<Duration>,
    wait: Duration,
    stop: &AtomicBool,
) -> Result<(), AppError> {
    let file = File::create(path).map_err(|e| file_error(path, e))?;
    let started_ns = now_ns();
    let rec = McapRecorder::new(BufWriter::with_capacity(1 << 20, file), robot, started_ns)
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
            .spawn(move || receive_all(&robot, &shared, &tx, ready_tx))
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
