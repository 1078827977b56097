//! The format of frictiond's recordings (`frictionmon record`) and live streams (`frictionmon
//! serve`): every payload as JSON, one MCAP channel per topic with its JSON Schema, and the way
//! back (`frictionmon plot`, `frictiond replay`). All of it is derived from the contract's field
//! tables ([`frictiond_contract::fields`]): the encoder, the schema, the decoder and the
//! comparer walk the table, so a new payload field needs no change here.
//!
//! - [`encode`]: a payload to JSON, with `LoopStats`'s derived fields ([`Encoder`]);
//! - [`schema`]: the JSON Schema of a topic's messages;
//! - [`decode`]: JSON back to a payload, strict on every field of the table;
//! - [`compare`]: the first field in which two payloads differ, bit for bit;
//! - [`McapRecorder`] writes a recording, [`read::Recording`] reads one back.
//!
//! Encoding: the contract's fields in layout order under their contract names; arrays as JSON
//! arrays, a non-finite number (a NaN from a faulty bridge) as `null`, a text field as a
//! string. `LoopStats` adds, for plotting: the names of its codes, `<array>_by_reason` for
//! each named array, per histogram its mean and p50 / p99 / p99.9 since start, and `interval`:
//! counters and percentiles since the previous `LoopStats` of the same run (null for the first).
//!
//! ```
//! use frictiond_contract::{topic::Topic, TorqueCommand};
//! use frictiond_record::{decode, encode, Payload};
//! let mut c = TorqueCommand::zeroed();
//! c.seq = 7;
//! c.u_m[1] = f64::NAN;
//! let mut out = String::new();
//! encode::encode(&mut out, &c);
//! let v: serde_json::Value = serde_json::from_str(&out).unwrap();
//! assert!(v["u_m"][1].is_null());
//! let Payload::Command(back) = decode::decode(Topic::Command, out.as_bytes()).unwrap() else {
//!     unreachable!()
//! };
//! assert_eq!(back.seq, 7);
//! assert!(back.u_m[1].is_nan());
//! ```

pub mod compare;
pub mod decode;
pub mod encode;
mod extras;
mod json;
mod payload;
pub mod read;
pub mod schema;
mod writer;

pub use encode::Encoder;
pub use extras::is_new_run;
pub use payload::{config_text, log_time, Payload, Received, CLOCK_MATCH_NS};
pub use writer::{counts_line, Counts, McapRecorder, RecordError, RECORDER_METADATA};
