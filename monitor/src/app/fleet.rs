//! `frictionmon gateway` and `frictionmon fleet`: the shells of [`crate::fleet`].

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use zenoh::handlers::RingChannel;
use zenoh::sample::SampleKind;
use zenoh::Wait;

use super::{Input, TermInput};
use crate::fleet::gateway::{self, GatewayOptions};
use crate::fleet::keys::ROOT;
use crate::fleet::screen;
use crate::fleet::session::{open, Endpoints};
use crate::fleet::view::FleetView;
use crate::fleet::FleetError;
use crate::now_ns;

/// Messages the fleet view buffers between polls; older ones are dropped, never waited for.
const FLEET_BUFFER: usize = 8192;

/// `frictionmon gateway`: until `stop`; prints what it counted.
pub fn gateway(options: &GatewayOptions, stop: &AtomicBool) -> Result<(), FleetError> {
    eprintln!(
        "frictionmon gateway: host {} on {:?}, connecting to {:?}, telemetry at {} Hz",
        options.host, options.endpoints.listen, options.endpoints.connect, options.rate_hz
    );
    let counts = gateway::run(options, stop)?;
    eprintln!(
        "frictionmon gateway: {} robot(s), {} messages published, {} dropped",
        counts.robots, counts.published, counts.dropped
    );
    Ok(())
}

/// `frictionmon fleet`: the view every `interval` (a terminal screen on a terminal, else text
/// lines, or one JSON line with `json`), for `duration` or until `stop` (or q on the screen).
pub fn fleet(
    endpoints: &Endpoints,
    json: bool,
    interval: Duration,
    duration: Option<Duration>,
    stop: &AtomicBool,
) -> Result<(), FleetError> {
    let session = open(endpoints)?;
    let all = format!("{ROOT}/**");
    let data = session
        .declare_subscriber(all.clone())
        .with(RingChannel::new(FLEET_BUFFER))
        .wait()
        .map_err(FleetError::zenoh)?;
    let tokens = session
        .liveliness()
        .declare_subscriber(all)
        .history(true)
        .with(RingChannel::new(FLEET_BUFFER))
        .wait()
        .map_err(FleetError::zenoh)?;
    let mut view = FleetView::default();
    let start = Instant::now();
    let mut last_print: Option<Instant> = None;
    let screen = !json && std::io::stdout().is_terminal();
    let mut terminal = if screen {
        Some(ratatui::try_init().map_err(|e| FleetError::Usage(format!("terminal: {e}")))?)
    } else {
        None
    };
    let mut input = TermInput::open();
    let mut out = std::io::stdout();
    let mut result = Ok(());
    while !stop.load(Ordering::Relaxed) && duration.is_none_or(|d| start.elapsed() < d) {
        while let Ok(Some(s)) = tokens.try_recv() {
            view.liveliness(s.key_expr().as_str(), s.kind() == SampleKind::Put, now_ns());
        }
        while let Ok(Some(s)) = data.try_recv() {
            view.fold(s.key_expr().as_str(), &s.payload().to_bytes(), now_ns());
        }
        if last_print.is_none_or(|t| t.elapsed() >= interval) {
            last_print = Some(Instant::now());
            if let Some(t) = terminal.as_mut() {
                let rows = view.rows();
                if let Err(e) = t.draw(|f| screen::draw(f, &rows)) {
                    result = Err(FleetError::Usage(format!("terminal: {e}")));
                    break;
                }
            } else {
                let text = if json {
                    view.to_json() + "\n"
                } else {
                    view.to_text() + "\n"
                };
                if out
                    .write_all(text.as_bytes())
                    .and_then(|_| out.flush())
                    .is_err()
                {
                    break;
                }
            }
        }
        if terminal.is_some() {
            match input.next(Duration::from_millis(5)) {
                Ok(Some(Input::Quit)) | Err(_) => break,
                _ => {}
            }
        } else {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    if terminal.is_some() {
        ratatui::restore();
    }
    result
}
