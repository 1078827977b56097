//! `frictionmon serve`: every stream of a robot live to Foxglove over its WebSocket protocol,
//! through the official `foxglove` crate, with the channels and JSON schemas of the MCAP
//! recording ([`crate::record`]), so the layout of docs/foxglove/ serves both.
//!
//! Log times are wall-clock nanoseconds, as Foxglove expects live: a payload stamped on this
//! host's CLOCK_MONOTONIC is placed at its stamp (shifted by the offset of CLOCK_REALTIME taken
//! at start), anything else (simulated time in lockstep) at its receive time. A stream is encoded
//! only while a client subscribes to it.

use std::io::{self, IsTerminal, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use frictiond_contract::topic::Topic;
use frictiond_ipc::services::service_name;

use super::*;
use crate::fleet::session::Endpoints;
use crate::model::Liveness;
use crate::record::schema::schema;
use crate::record::{counts_line, Encoder, Payload, CLOCK_MATCH_NS};
use crate::source::Feed;

/// Sleep between drains.
const RX_SLEEP: Duration = Duration::from_millis(5);

/// The WebSocket server could not start.
fn server_error(host: &str, port: u16, e: impl std::fmt::Display) -> AppError {
    AppError::Serve(format!("cannot serve on {host}:{port}: {e}"))
}

/// CLOCK_REALTIME minus CLOCK_MONOTONIC now [ns].
fn wall_offset_ns() -> i128 {
    let wall = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i128);
    wall - i128::from(now_ns())
}

/// The topics' Foxglove channels, in [`Topic::ALL`] order.
fn channels(ctx: &Arc<Context>, robot: &str) -> Result<Vec<Arc<RawChannel>>, AppError> {
    Topic::ALL
        .iter()
        .map(|&t| {
            let topic = service_name(robot, t)
                .map_err(|e| AppError::Serve(e.to_string()))?
                .to_string();
            ChannelBuilder::new(topic)
                .context(ctx)
                .message_encoding("json")
                .schema(Schema::new(
                    t.table().type_name,
                    "jsonschema",
                    schema(t).to_string().into_bytes(),
                ))
                .build_raw()
                .map_err(|e| AppError::Serve(e.to_string()))
        })
        .collect()
}

/// `frictionmon serve`: streams `robot`'s telemetry, stats, sensor, command and sim-truth to
/// Foxglove clients on `host:port` until Ctrl-C, with a status line on stderr every second.
pub fn serve(
    robot: &str,
    remote: Option<(&str, &Endpoints)>,
    host: &str,
    port: u16,
    stop: &AtomicBool,
) -> Result<(), AppError> {
    let ctx = Context::new();
    let channels = channels(&ctx, robot)?;
    let source = open_feed(robot, &Topic::ALL, remote)?;
    let server = WebSocketServer::new()
        .name(format!("frictionmon {robot}"))
        .bind(host, port)
        .context(&ctx)
        .start_blocking()
        .map_err(|e| server_error(host, port, e))?;
    eprintln!(
        "frictionmon: serving frictiond/{robot}/* on ws://{host}:{}; in Foxglove: Open connection, \
         Foxglove WebSocket, this URL; layout: docs/foxglove/frictiond-{robot}.json or \
         `frictionmon layout --robot {robot}`",
        server.port()
    );
    let result = forward(robot, source.as_ref(), &channels, &server, stop);
    server.stop().wait_blocking();
    result
}

fn forward(
    robot: &str,
    source: &dyn Feed,
    channels: &[Arc<RawChannel>],
    server: &foxglove::WebSocketServerHandle,
    stop: &AtomicBool,
) -> Result<(), AppError> {
    let offset = wall_offset_ns();
    let mut encoder = Encoder::default();
    let mut liveness = Liveness::default();
    let mut sent = [0u64; Topic::ALL.len()];
    let tty = io::stderr().is_terminal();
    let mut next_status = Instant::now() + Duration::from_secs(1);
    while !stop.load(Ordering::Relaxed) {
        let recv_ns = now_ns();
        let wall_recv = (i128::from(recv_ns) + offset).max(0) as u64;
        let mut send = |payload: Payload, publisher: Option<u128>| {
            let stream = payload.topic().index();
            if let Payload::Stats(s) = &payload {
                liveness.observe(s, recv_ns);
            }
            // Stats are always encoded: their intervals need the previous one.
            if !channels[stream].has_sinks() && payload.topic() != Topic::Stats {
                return;
            }
            let stamp = payload.stamp_ns();
            let log = if stamp.abs_diff(recv_ns) <= CLOCK_MATCH_NS {
                (i128::from(stamp) + offset).max(0) as u64
            } else {
                wall_recv
            };
            let text = encoder.encode(&payload, publisher);
            if channels[stream].has_sinks() {
                channels[stream].log_with_meta(
                    text.as_bytes(),
                    PartialMetadata {
                        log_time: Some(log),
                    },
                );
                sent[stream] += 1;
            }
        };
        let n = source.drain_payloads(&mut send);
        if Instant::now() >= next_status {
            next_status += Duration::from_secs(1);
            let line = format!(
                "frictionmon: serving frictiond/{robot}/*: {} client(s), sent {}{}",
                server.client_count(),
                counts_line(&sent),
                if liveness.alive(now_ns()) {
                    ""
                } else {
                    ", waiting for frictiond"
                }
            );
            let mut err = io::stderr().lock();
            let _ = if tty {
                write!(err, "\r\x1b[2K{line}")
            } else {
                writeln!(err, "{line}")
            };
        }
        // Back to back while a stream is busy (a lockstep run), else 5 ms: a fifth of the
        // 1024-sample buffers at 3 kHz.
        if n < 512 {
            std::thread::sleep(RX_SLEEP);
        }
    }
    if tty {
        eprintln!();
    }
    Ok(())
}
