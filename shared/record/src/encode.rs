//! Payloads to JSON, walking their field tables; hand-written for speed (3 kHz x several
//! streams), into a reused String.
//!
//! ```
//! use frictiond_contract::SensorSample;
//! use frictiond_record::encode::encode;
//! let mut s = SensorSample::zeroed();
//! s.theta_m[0] = 0.25;
//! let mut out = String::new();
//! encode(&mut out, &s);
//! assert!(out.starts_with(r#"{"abi_version":"#) && out.contains(r#""theta_m":[0.25,0.0"#));
//! ```

use frictiond_contract::fields::Fields;
use frictiond_contract::LoopStats;

use crate::extras;
use crate::json::Obj;
use crate::payload::Payload;

/// Appends the JSON of `p`, every field of its table and nothing else.
pub fn encode(out: &mut String, p: &dyn Fields) {
    let mut o = Obj::new(out);
    o.fields(p, "", &|_, _, _| {});
    o.end();
}

/// Appends the JSON of a `LoopStats` with its derived keys; `prev` is the previous one of the
/// same run, if any, for `interval`.
pub fn encode_stats(out: &mut String, s: &LoopStats, prev: Option<&LoopStats>) {
    let mut o = Obj::new(out);
    o.fields(s, "", &|path, p, o| extras::stats(path, p, s, prev, o));
    o.end();
}

/// Encodes received payloads one after another, as a recording or a live stream carries them:
/// `LoopStats` intervals are taken against the previous `LoopStats` of the same daemon run.
#[derive(Default)]
pub struct Encoder {
    buf: String,
    prev_stats: Option<Box<LoopStats>>,
}

impl Encoder {
    /// The JSON text of `payload` (valid until the next call); a sensor sample also carries
    /// `publisher_id`, the iceoryx2 id of its publisher (null when not known), a telemetry
    /// `stepped`.
    pub fn encode(&mut self, payload: &Payload, publisher: Option<u128>) -> &str {
        self.buf.clear();
        match payload {
            Payload::Sensor(p) => {
                let mut o = Obj::new(&mut self.buf);
                o.fields(p, "", &|_, _, _| {});
                match publisher {
                    Some(id) => o.str(extras::PUBLISHER_ID, &format!("{id:032x}")),
                    None => o.null(extras::PUBLISHER_ID),
                }
                o.end();
            }
            Payload::Telemetry(t) => {
                let mut o = Obj::new(&mut self.buf);
                o.fields(t, "", &|_, _, _| {});
                o.bool(extras::STEPPED, extras::stepped(t));
                o.end();
            }
            Payload::Stats(p) => {
                let prev = self
                    .prev_stats
                    .as_deref()
                    .filter(|prev| !extras::is_new_run(prev, p));
                encode_stats(&mut self.buf, p, prev);
                match &mut self.prev_stats {
                    Some(b) => **b = **p,
                    None => self.prev_stats = Some(p.clone()),
                }
            }
            p => encode(&mut self.buf, p.fields()),
        }
        &self.buf
    }
}
