//! Reading a `frictionmon record` file back into a [`Run`]: the JSON messages of the
//! `telemetry`, `sim-truth` and `stats` channels (the fields the plots use) and the metadata
//! records (`frictionmon`: the robot; `frictiond`: the daemon's configuration, for its rate).
//! A file cut short (a recorder killed before it finished) is read up to where it ends.

use std::path::Path;

use frictiond_shared::contract::{
    Histogram, LoopStats, SimTruth, Telemetry, HIST_BUCKETS, MAX_JOINTS,
};
use mcap::records::Record;
use serde::Deserialize;

use super::{PlotError, Run};

/// A `f64[7]` of the recording: a non-finite value was written as `null`.
type J7 = [Option<f64>; MAX_JOINTS];

fn j7(v: &J7) -> [f64; MAX_JOINTS] {
    v.map(|x| x.unwrap_or(f64::NAN))
}

#[derive(Deserialize)]
struct TelemetryJson {
    n_joints: u32,
    seq: u64,
    stamp_ns: u64,
    cycle: u64,
    state: u32,
    compensation: u32,
    flags: u32,
    q_err: J7,
    tau_f_hat: J7,
    tau_f_model: J7,
    e_fric: J7,
    rho: J7,
}

#[derive(Deserialize)]
struct TruthJson {
    n_joints: u32,
    seq: u64,
    stamp_ns: u64,
    tau_f: J7,
}

#[derive(Deserialize)]
struct HistogramJson {
    count: u64,
    min_ns: i64,
    max_ns: i64,
    sum_ns: i64,
    buckets: Vec<u64>,
}

#[derive(Deserialize)]
struct StatsJson {
    n_joints: u32,
    seq: u64,
    stamp_ns: u64,
    period_ns: u64,
    start_ns: u64,
    cycles: u64,
    state: u32,
    compensation: u32,
    timing: u32,
    e_fric_threshold: J7,
    wake_latency: HistogramJson,
}

impl TelemetryJson {
    fn payload(&self) -> Telemetry {
        let mut t = Telemetry::zeroed();
        t.n_joints = self.n_joints;
        t.seq = self.seq;
        t.stamp_ns = self.stamp_ns;
        t.cycle = self.cycle;
        t.state = self.state;
        t.compensation = self.compensation;
        t.flags = self.flags;
        t.q_err = j7(&self.q_err);
        t.tau_f_hat = j7(&self.tau_f_hat);
        t.tau_f_model = j7(&self.tau_f_model);
        t.e_fric = j7(&self.e_fric);
        t.rho = j7(&self.rho);
        t
    }
}

impl TruthJson {
    fn payload(&self) -> SimTruth {
        let mut t = SimTruth::zeroed();
        t.n_joints = self.n_joints;
        t.seq = self.seq;
        t.stamp_ns = self.stamp_ns;
        t.tau_f = j7(&self.tau_f);
        t
    }
}

impl StatsJson {
    fn payload(&self) -> Result<LoopStats, String> {
        let h = &self.wake_latency;
        let buckets: [u64; HIST_BUCKETS] = h.buckets.as_slice().try_into().map_err(|_| {
            format!(
                "wake_latency.buckets has {} entries, not {HIST_BUCKETS}",
                h.buckets.len()
            )
        })?;
        let mut s = LoopStats::zeroed();
        s.n_joints = self.n_joints;
        s.seq = self.seq;
        s.stamp_ns = self.stamp_ns;
        s.period_ns = self.period_ns;
        s.start_ns = self.start_ns;
        s.cycles = self.cycles;
        s.state = self.state;
        s.compensation = self.compensation;
        s.timing = self.timing;
        s.e_fric_threshold = j7(&self.e_fric_threshold);
        s.wake_latency = Histogram {
            count: h.count,
            min_ns: h.min_ns,
            max_ns: h.max_ns,
            sum_ns: h.sum_ns,
            buckets,
        };
        Ok(s)
    }
}

/// The streams the plots read.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Telemetry,
    Truth,
    Stats,
    Other,
}

/// Reads the MCAP file `path` (see the module docs).
pub fn load(path: &Path) -> Result<Run, PlotError> {
    let fail = |reason: String| PlotError::Read {
        path: path.display().to_string(),
        reason,
    };
    let bytes = std::fs::read(path).map_err(|e| fail(e.to_string()))?;
    let source = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into(),
    );
    let run = from_mcap(&bytes, &source).map_err(fail)?;
    if run.telemetry.is_empty() {
        return Err(PlotError::NoTelemetry {
            path: path.display().to_string(),
        });
    }
    Ok(run)
}

/// Reads an MCAP recording held in `bytes`; `source` names it in the titles. Errors: not MCAP,
/// a damaged record before the first message, or a message of a plotted channel that is not
/// the recorder's JSON.
pub fn from_mcap(bytes: &[u8], source: &str) -> Result<Run, String> {
    if !bytes.starts_with(mcap::MAGIC) {
        return Err("not an MCAP file (it does not start with the MCAP magic)".into());
    }
    let records = mcap::read::ChunkFlattener::new_with_options(
        bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .map_err(|e| format!("not a readable MCAP file: {e}"))?;
    let mut run = Run {
        source: source.into(),
        ..Run::default()
    };
    let mut channels: std::collections::HashMap<u16, (Kind, String)> = Default::default();
    let mut last_stats: Option<Vec<u8>> = None;
    let mut messages = 0u64;
    for record in records {
        let record = match record {
            Ok(r) => r,
            // A recording cut short: keep what came before.
            Err(_) if messages > 0 => break,
            Err(e) => return Err(format!("damaged MCAP file: {e}")),
        };
        match record {
            Record::Channel(c) => {
                let mut parts = c.topic.rsplitn(2, '/');
                let kind = match parts.next() {
                    Some("telemetry") => Kind::Telemetry,
                    Some("sim-truth") => Kind::Truth,
                    Some("stats") => Kind::Stats,
                    _ => Kind::Other,
                };
                if kind != Kind::Other && c.message_encoding == "json" {
                    let robot = parts.next().and_then(|p| p.strip_prefix("frictiond/"));
                    if let (true, Some(r)) = (run.robot.is_empty(), robot) {
                        run.robot = r.into();
                    }
                    channels.insert(c.id, (kind, c.topic.clone()));
                }
            }
            Record::Metadata(m) => match m.name.as_str() {
                "frictionmon" => {
                    if let Some(r) = m.metadata.get("robot") {
                        run.robot = r.clone();
                    }
                }
                "frictiond" => {
                    run.config_rate_hz = m
                        .metadata
                        .get("config")
                        .and_then(|c| frictiond_shared::config::from_toml(c).ok())
                        .map(|c| c.timing.rate_hz);
                }
                _ => {}
            },
            Record::Message { header, data } => {
                messages += 1;
                let Some((kind, topic)) = channels.get(&header.channel_id) else {
                    continue;
                };
                let bad =
                    |e: &dyn std::fmt::Display| format!("{topic} message {}: {e}", header.sequence);
                match kind {
                    Kind::Telemetry => run.telemetry.push(
                        serde_json::from_slice::<TelemetryJson>(&data)
                            .map_err(|e| bad(&e))?
                            .payload(),
                    ),
                    Kind::Truth => run.truth.push(
                        serde_json::from_slice::<TruthJson>(&data)
                            .map_err(|e| bad(&e))?
                            .payload(),
                    ),
                    // Only the last one is plotted: parsed at the end.
                    Kind::Stats => last_stats = Some(data.into_owned()),
                    Kind::Other => {}
                }
            }
            _ => {}
        }
    }
    if let Some(data) = last_stats {
        let s = serde_json::from_slice::<StatsJson>(&data)
            .map_err(|e| e.to_string())
            .and_then(|s| s.payload())
            .map_err(|e| format!("the last LoopStats message: {e}"))?;
        run.stats = Some(Box::new(s));
    }
    Ok(run)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test code: a panic is the failure report

    use std::io::Cursor;

    use frictiond_shared::contract::{TELEMETRY_NO_STEP, TIMING_LOCKSTEP};
    use frictiond_shared::histogram::record;

    use super::*;
    use crate::record::{McapRecorder, Payload, Received};

    fn recording(payloads: Vec<Payload>) -> Vec<u8> {
        let mut rec = McapRecorder::new(Cursor::new(Vec::new()), "loadtest", 1).unwrap();
        for (k, payload) in payloads.into_iter().enumerate() {
            rec.write(&Received {
                recv_ns: k as u64,
                payload,
            })
            .unwrap();
        }
        rec.finish().unwrap().into_inner()
    }

    #[test]
    fn reads_back_what_the_recorder_wrote() {
        let mut t = Telemetry::zeroed();
        t.n_joints = 7;
        t.seq = 5;
        t.cycle = 9;
        t.flags = TELEMETRY_NO_STEP;
        t.q_err[2] = 1.5e-5;
        t.tau_f_hat[0] = 2.25;
        t.tau_f_model[6] = -1.0;
        t.e_fric[3] = 1e-4;
        t.rho = [0.5; 7];
        t.rho[1] = f64::NAN;
        let mut truth = SimTruth::zeroed();
        truth.seq = 5;
        truth.tau_f[4] = 3.0;
        let mut s = LoopStats::zeroed();
        s.period_ns = 333_333;
        s.timing = TIMING_LOCKSTEP;
        s.e_fric_threshold = [1e-3; 7];
        record(&mut s.wake_latency, 12_345);
        let mut last = s;
        last.seq = 2;
        let bytes = recording(vec![
            Payload::Stats(Box::new(s)),
            Payload::Telemetry(t),
            Payload::SimTruth(truth),
            Payload::Stats(Box::new(last)),
        ]);
        let run = from_mcap(&bytes, "x.mcap").unwrap();
        assert_eq!(run.robot, "loadtest");
        assert_eq!(run.source, "x.mcap");
        assert_eq!(run.telemetry.len(), 1);
        let r = &run.telemetry[0];
        assert_eq!(
            (r.seq, r.cycle, r.flags, r.n_joints),
            (5, 9, TELEMETRY_NO_STEP, 7)
        );
        assert_eq!(r.q_err, t.q_err);
        assert_eq!(r.tau_f_hat, t.tau_f_hat);
        assert_eq!(r.tau_f_model, t.tau_f_model);
        assert_eq!(r.e_fric, t.e_fric);
        assert!(r.rho[1].is_nan(), "null reads back as NaN");
        assert_eq!(r.rho[0], 0.5);
        assert_eq!(run.truth.len(), 1);
        assert_eq!(run.truth[0].tau_f, truth.tau_f);
        let stats = run.stats.unwrap();
        assert_eq!(stats.seq, 2, "the last LoopStats");
        assert_eq!(stats.wake_latency, s.wake_latency);
        assert_eq!(stats.e_fric_threshold, s.e_fric_threshold);
        assert_eq!((stats.period_ns, stats.timing), (333_333, TIMING_LOCKSTEP));
    }

    #[test]
    fn a_file_cut_short_reads_up_to_its_end_and_garbage_is_not_mcap() {
        let mut payloads = Vec::new();
        for k in 0..20_000u64 {
            let mut t = Telemetry::zeroed();
            t.cycle = k;
            payloads.push(Payload::Telemetry(t));
        }
        let bytes = recording(payloads);
        let run = from_mcap(&bytes[..bytes.len() * 2 / 3], "cut").unwrap();
        assert!(
            !run.telemetry.is_empty() && run.telemetry.len() < 20_000,
            "{}",
            run.telemetry.len()
        );
        let cycles: Vec<u64> = run.telemetry.iter().map(|t| t.cycle).collect();
        assert_eq!(cycles, (0..cycles.len() as u64).collect::<Vec<_>>());
        let e = from_mcap(b"hello, world\n", "g").unwrap_err();
        assert!(e.contains("not an MCAP file"), "{e}");
    }
}
