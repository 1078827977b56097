//! `frictionmon live`: the terminal UI (or a plain line per second when not a terminal),
//! reconnecting when the daemon restarts.

use std::fs::File;
use std::io::{self, IsTerminal, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use frictiond_contract::topic::Topic;
use ratatui::backend::Backend;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
use ratatui::Terminal;

use super::*;
use crate::fleet::session::Endpoints;
use crate::model::Model;
use crate::source::Feed;
use crate::ui::{self, UiState};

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
    source: &dyn Feed,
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
    source: &dyn Feed,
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

/// `frictionmon live`: the terminal UI, or plain status lines when stdout is not a terminal; of
/// `robot` here or, with `remote` (its host and its gateway's endpoints), on another host.
pub fn live(
    robot: &str,
    remote: Option<(&str, &Endpoints)>,
    stop: &Arc<AtomicBool>,
) -> Result<(), AppError> {
    let source = open_feed(robot, &[Topic::Telemetry], remote)?;
    let source = source.as_ref();
    let mut model = Model::new(robot);
    if !io::stdout().is_terminal() {
        return plain_loop(
            source,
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
        source,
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
