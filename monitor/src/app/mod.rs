//! The imperative shell of `live`, `stats`, `record` and `plot`: ports, clocks, terminal, files
//! and signals around the pure [`crate::model`], [`crate::ui`], [`crate::stats`],
//! [`crate::record`] and [`crate::plot`].

use std::time::Duration;

use crate::model::Model;
use crate::now_ns;
use frictiond_contract::topic::Topic;
use frictiond_record::Payload;

use crate::fleet::remote::RemoteFeed;
use crate::fleet::session::Endpoints;
use crate::source::{Feed, Source, SourceError};

mod fleet;
mod live;
mod plot;
mod record;
mod serve;
mod stats;

pub use fleet::*;
pub use live::*;
pub use plot::*;
pub use record::*;
pub use serve::*;
pub use stats::*;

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
    /// `serve` could not start its WebSocket server.
    #[error("serve: {0}")]
    Serve(String),
    /// A remote robot could not be reached through zenoh.
    #[error("remote: {0}")]
    Remote(String),
    /// `plot` failed.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
}

/// Poll interval of every command's receive loop: 100 Hz, well within the 1024-sample buffers
/// at 3 kHz.
pub const POLL: Duration = Duration::from_millis(10);

/// Folds everything pending on `source` (stats and telemetry) into `model`, then advances its
/// clock; returns the number of messages.
pub fn fold_pending(source: &dyn Feed, model: &mut Model) -> usize {
    let now = now_ns();
    let n = source.drain_payloads(&mut |p, _| match p {
        Payload::Stats(s) => model.on_stats(&s, now),
        Payload::Telemetry(t) => model.on_telemetry(&t),
        _ => {}
    });
    model.tick(now_ns());
    n
}

/// The feed of `robot` on this host with the topics `extra` besides stats, or, with `remote`
/// (its host and the endpoints of its gateway), of a robot of another host (stats and the
/// gateway's decimated telemetry).
pub fn open_feed(
    robot: &str,
    extra: &[Topic],
    remote: Option<(&str, &Endpoints)>,
) -> Result<Box<dyn Feed>, AppError> {
    Ok(match remote {
        None => Box::new(Source::open(robot, extra)?),
        Some((host, endpoints)) => Box::new(
            RemoteFeed::open(host, robot, endpoints)
                .map_err(|e| AppError::Remote(e.to_string()))?,
        ),
    })
}
