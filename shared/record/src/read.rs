//! Reading a recording back: its metadata and its messages, decoded ([`crate::decode`]). A
//! file cut short (a recorder killed before it finished) is read up to where it ends.
//!
//! ```
//! use frictiond_contract::{topic::Topic, Telemetry};
//! use frictiond_record::read::Recording;
//! use frictiond_record::{McapRecorder, Payload, Received};
//! let mut rec = McapRecorder::new(std::io::Cursor::new(Vec::new()), "sim", 0, "doc").unwrap();
//! let mut t = Telemetry::zeroed();
//! t.cycle = 4;
//! rec.write(&Received { recv_ns: 1, payload: Payload::Telemetry(t), publisher: None }).unwrap();
//! let bytes = rec.finish().unwrap().into_inner();
//! let r = Recording::from_mcap(&bytes, &Topic::ALL).unwrap();
//! assert_eq!(r.robot, "sim");
//! assert!(matches!(&r.messages[0].payload, Payload::Telemetry(t) if t.cycle == 4));
//! ```

use std::collections::{BTreeMap, HashMap};

use frictiond_contract::topic::{Topic, SERVICE_ROOT};
use mcap::records::Record;

use crate::decode::{decode_value, DecodeError};
use crate::extras::{parse_publisher_id, PUBLISHER_ID};
use crate::payload::Payload;
use crate::writer::RECORDER_METADATA;

/// Why a recording cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// It does not start with the MCAP magic.
    #[error("not an MCAP file (it does not start with the MCAP magic)")]
    NotMcap,
    /// A record before the first message is damaged.
    #[error("damaged MCAP file: {0}")]
    Damaged(String),
    /// A message is not the JSON of its payload.
    #[error("{topic} message {index}: {error}")]
    Message {
        /// The channel's topic.
        topic: String,
        /// The message's index on its channel (its MCAP sequence).
        index: u32,
        /// What is wrong.
        error: DecodeError,
    },
}

/// One message of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    /// Its MCAP log time [ns] ([`crate::log_time`]).
    pub log_time: u64,
    /// The payload.
    pub payload: Payload,
    /// The iceoryx2 id of the sensor sample's publisher, when recorded.
    pub publisher: Option<u128>,
}

/// What a recording holds.
#[derive(Debug, Default)]
pub struct Recording {
    /// The robot, from the recorder's metadata (else the first channel's topic).
    pub robot: String,
    /// Metadata records in file order: (name, key-value pairs).
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// The messages of the topics asked for, in file order.
    pub messages: Vec<Recorded>,
    /// The file ended before its footer (read up to where it ends).
    pub truncated: bool,
}

impl Recording {
    /// Reads the MCAP file in `bytes`, decoding the messages of `topics` and skipping others.
    pub fn from_mcap(bytes: &[u8], topics: &[Topic]) -> Result<Self, ReadError> {
        if !bytes.starts_with(mcap::MAGIC) {
            return Err(ReadError::NotMcap);
        }
        let records = mcap::read::ChunkFlattener::new_with_options(
            bytes,
            mcap::read::Options::IgnoreEndMagic.into(),
        )
        .map_err(|e| ReadError::Damaged(e.to_string()))?;
        let mut rec = Recording::default();
        let mut channels: HashMap<u16, (Topic, String)> = HashMap::new();
        let mut ended = false;
        for record in records {
            let record = match record {
                Ok(r) => r,
                // A recording cut short: keep what came before.
                Err(_) if !rec.messages.is_empty() || !channels.is_empty() => {
                    rec.truncated = true;
                    break;
                }
                Err(e) => return Err(ReadError::Damaged(e.to_string())),
            };
            match record {
                Record::Channel(c) => {
                    let mut parts = c.topic.rsplitn(2, '/');
                    let topic = parts.next().and_then(Topic::from_suffix);
                    let robot = parts
                        .next()
                        .and_then(|p| p.strip_prefix(SERVICE_ROOT))
                        .and_then(|p| p.strip_prefix('/'));
                    if let (true, Some(r)) = (rec.robot.is_empty(), robot) {
                        rec.robot = r.into();
                    }
                    if let Some(t) = topic.filter(|t| topics.contains(t)) {
                        if c.message_encoding == "json" {
                            channels.insert(c.id, (t, c.topic.clone()));
                        }
                    }
                }
                Record::Metadata(m) => {
                    if m.name == RECORDER_METADATA {
                        if let Some(r) = m.metadata.get("robot") {
                            rec.robot = r.clone();
                        }
                    }
                    rec.metadata.push((m.name, m.metadata));
                }
                Record::Message { header, data } => {
                    let Some((topic, name)) = channels.get(&header.channel_id) else {
                        continue;
                    };
                    let fail = |error| ReadError::Message {
                        topic: name.clone(),
                        index: header.sequence,
                        error,
                    };
                    let v: serde_json::Value = serde_json::from_slice(&data)
                        .map_err(|e| fail(DecodeError::Json(e.to_string())))?;
                    let payload = decode_value(*topic, &v).map_err(fail)?;
                    let publisher = v
                        .get(PUBLISHER_ID)
                        .and_then(serde_json::Value::as_str)
                        .and_then(parse_publisher_id);
                    rec.messages.push(Recorded {
                        log_time: header.log_time,
                        payload,
                        publisher,
                    });
                }
                Record::Footer(_) => ended = true,
                _ => {}
            }
        }
        rec.truncated |= !ended;
        Ok(rec)
    }

    /// The metadata records named `name`, in file order.
    pub fn metadata<'a>(
        &'a self,
        name: &'a str,
    ) -> impl Iterator<Item = &'a BTreeMap<String, String>> + 'a {
        self.metadata
            .iter()
            .filter(move |(n, _)| n == name)
            .map(|(_, m)| m)
    }
}
