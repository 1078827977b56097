//! The MCAP file.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use frictiond_shared::contract::ABI_VERSION;
use frictiond_shared::services::service_name;

use super::*;

/// Why the file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The MCAP writer failed (I/O or format).
    #[error("{0}")]
    Mcap(#[from] mcap::McapError),
    /// The robot name makes no service name.
    #[error("robot name {0:?} does not make a valid service name")]
    Robot(String),
}

/// Messages written per stream, in [`Stream::ALL`] order.
pub type Counts = [u64; 5];

/// An MCAP file being written: the header, one schema and one channel per stream, a metadata
/// record, then messages as they come; [`McapRecorder::finish`] writes the summary and footer.
pub struct McapRecorder<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    channels: [u16; 5],
    counts: Counts,
    encoder: Encoder,
}

impl<W: Write + Seek> McapRecorder<W> {
    /// Starts the file for `robot`; `started_ns` is the recording's start [ns].
    pub fn new(w: W, robot: &str, started_ns: u64) -> Result<Self, RecordError> {
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(1)
            .compression_threads(0)
            .profile("")
            .library(concat!("frictionmon ", env!("CARGO_PKG_VERSION")));
        let mut mcap = opts.create(w)?;
        let mut channels = [0u16; 5];
        for s in Stream::ALL {
            let data = schema(s).to_string();
            let schema_id = mcap.add_schema(s.type_name(), "jsonschema", data.as_bytes())?;
            let topic = service_name(robot, s.topic())
                .map_err(|_| RecordError::Robot(robot.to_string()))?
                .to_string();
            let metadata = BTreeMap::from([
                ("publish_time".to_string(), "payload stamp_ns".to_string()),
                (
                    "log_time".to_string(),
                    "payload stamp_ns when on this host's CLOCK_MONOTONIC, else the receive time"
                        .to_string(),
                ),
            ]);
            channels[s as usize] = mcap.add_channel(schema_id, &topic, "json", &metadata)?;
        }
        // The daemon's effective configuration, for `frictiond replay` (absent when no daemon
        // runs, or it runs as another user).
        if let Ok(config) =
            std::fs::read_to_string(frictiond_shared::rundir::effective_config_path(robot))
        {
            mcap.write_metadata(&mcap::records::Metadata {
                name: "frictiond".into(),
                metadata: BTreeMap::from([("config".to_string(), config)]),
            })?;
        }
        mcap.write_metadata(&mcap::records::Metadata {
            name: "frictionmon".into(),
            metadata: BTreeMap::from([
                ("robot".to_string(), robot.to_string()),
                ("abi_version".to_string(), ABI_VERSION.to_string()),
                ("started_monotonic_ns".to_string(), started_ns.to_string()),
                (
                    "frictionmon_version".to_string(),
                    env!("CARGO_PKG_VERSION").to_string(),
                ),
            ]),
        })?;
        Ok(Self {
            mcap,
            channels,
            counts: [0; 5],
            encoder: Encoder::default(),
        })
    }

    /// Writes one received message.
    pub fn write(&mut self, r: &Received) -> Result<(), RecordError> {
        let text = self.encoder.encode(&r.payload);
        let stream = r.payload.stream() as usize;
        let stamp = r.payload.stamp_ns();
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[stream],
            sequence: self.counts[stream] as u32,
            log_time: log_time(stamp, r.recv_ns),
            publish_time: stamp,
        };
        self.mcap.write_to_known_channel(&header, text.as_bytes())?;
        self.counts[stream] += 1;
        Ok(())
    }

    /// Messages written so far per stream.
    pub fn counts(&self) -> Counts {
        self.counts
    }

    /// Writes the summary and footer and returns the sink.
    pub fn finish(mut self) -> Result<W, RecordError> {
        self.mcap.finish()?;
        Ok(self.mcap.into_inner())
    }
}

/// The names of a stream's counts for messages: `sensor 3000, command 3000, ...`.
pub fn counts_line(c: &Counts) -> String {
    Stream::ALL
        .iter()
        .map(|s| format!("{} {}", s.name(), c[*s as usize]))
        .collect::<Vec<_>>()
        .join(", ")
}
