//! Writing a recording: an MCAP file with one JSON channel per topic, each with its JSON Schema
//! ([`crate::schema`]); schema name = the contract type name, topic = the service name.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use frictiond_contract::topic::{service_name, Topic};
use frictiond_contract::ABI_VERSION;

use crate::encode::Encoder;
use crate::payload::{log_time, Received};
use crate::schema::schema;

/// Name of the metadata record of the recorder (`robot`, `abi_version`, ...).
pub const RECORDER_METADATA: &str = "frictionmon";

/// Why the file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The MCAP writer failed (I/O or format).
    #[error("{0}")]
    Mcap(#[from] mcap::McapError),
}

/// Messages written per topic, in [`Topic::ALL`] order.
pub type Counts = [u64; Topic::ALL.len()];

/// An MCAP file being written: the header, one schema and one channel per topic, the metadata,
/// then messages as they come; [`McapRecorder::finish`] writes the summary and footer.
pub struct McapRecorder<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    channels: [u16; Topic::ALL.len()],
    counts: Counts,
    encoder: Encoder,
}

impl<W: Write + Seek> McapRecorder<W> {
    /// Starts the file for `robot`; `started_ns` is the recording's start [ns], `writer` names
    /// the program (`frictionmon 0.1.0`).
    pub fn new(w: W, robot: &str, started_ns: u64, writer: &str) -> Result<Self, RecordError> {
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(1)
            .compression_threads(0)
            .profile("")
            .library(writer);
        let mut mcap = opts.create(w)?;
        let mut channels = [0u16; Topic::ALL.len()];
        for t in Topic::ALL {
            let data = schema(t).to_string();
            let schema_id = mcap.add_schema(t.table().type_name, "jsonschema", data.as_bytes())?;
            let metadata = BTreeMap::from([
                ("publish_time".to_string(), "payload stamp_ns".to_string()),
                (
                    "log_time".to_string(),
                    "payload stamp_ns when on this host's CLOCK_MONOTONIC, else the receive time"
                        .to_string(),
                ),
            ]);
            channels[t.index()] =
                mcap.add_channel(schema_id, &service_name(robot, t), "json", &metadata)?;
        }
        mcap.write_metadata(&mcap::records::Metadata {
            name: RECORDER_METADATA.into(),
            metadata: BTreeMap::from([
                ("robot".to_string(), robot.to_string()),
                ("abi_version".to_string(), ABI_VERSION.to_string()),
                ("started_monotonic_ns".to_string(), started_ns.to_string()),
                ("writer".to_string(), writer.to_string()),
            ]),
        })?;
        Ok(Self {
            mcap,
            channels,
            counts: [0; Topic::ALL.len()],
            encoder: Encoder::default(),
        })
    }

    /// Writes one received message.
    pub fn write(&mut self, r: &Received) -> Result<(), RecordError> {
        let text = self.encoder.encode(&r.payload, r.publisher);
        let topic = r.payload.topic().index();
        let stamp = r.payload.stamp_ns();
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[topic],
            sequence: self.counts[topic] as u32,
            log_time: log_time(stamp, r.recv_ns),
            publish_time: stamp,
        };
        self.mcap.write_to_known_channel(&header, text.as_bytes())?;
        self.counts[topic] += 1;
        Ok(())
    }

    /// Messages written so far per topic.
    pub fn counts(&self) -> Counts {
        self.counts
    }

    /// Writes the summary and footer and returns the sink.
    pub fn finish(mut self) -> Result<W, RecordError> {
        self.mcap.finish()?;
        Ok(self.mcap.into_inner())
    }
}

/// The counts of messages by topic: `sensor 3000, command 3000, ...`.
pub fn counts_line(c: &Counts) -> String {
    Topic::ALL
        .iter()
        .map(|t| format!("{} {}", t.suffix(), c[t.index()]))
        .collect::<Vec<_>>()
        .join(", ")
}
