//! Reading a `frictionmon record` file back into a [`Run`] and its series of `LoopStats`
//! ([`Recorded`]): the `telemetry`, `sim-truth` and `stats` messages (decoded by the recording
//! format's one decoder, [`frictiond_record::read`]), the robot, and the daemon's
//! configuration (`config`, for its rate). A file cut short (a recorder killed before it
//! finished) is read up to where it ends.

use std::path::Path;

use frictiond_contract::topic::Topic;
use frictiond_contract::LoopStats;
use frictiond_record::read::Recording;
use frictiond_record::Payload;

use super::{PlotError, Run};

/// A recording read back.
#[derive(Debug, Clone, Default)]
pub struct Recorded {
    /// The run (with the last `LoopStats`).
    pub run: Run,
    /// Every `LoopStats`, in the order recorded.
    pub stats: Vec<LoopStats>,
}

/// Reads the MCAP file `path` (see the module docs).
pub fn load(path: &Path) -> Result<Recorded, PlotError> {
    let fail = |reason: String| PlotError::Read {
        path: path.display().to_string(),
        reason,
    };
    let bytes = std::fs::read(path).map_err(|e| fail(e.to_string()))?;
    let source = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into(),
    );
    let recorded = from_mcap(&bytes, &source).map_err(fail)?;
    if recorded.run.telemetry.is_empty() {
        return Err(PlotError::NoTelemetry {
            path: path.display().to_string(),
        });
    }
    Ok(recorded)
}

/// Reads an MCAP recording held in `bytes`; `source` names it in the titles. Errors: not MCAP,
/// a damaged record before the first message, or a message of a plotted topic that is not the
/// recorder's JSON.
pub fn from_mcap(bytes: &[u8], source: &str) -> Result<Recorded, String> {
    let topics = [
        Topic::Telemetry,
        Topic::SimTruth,
        Topic::Stats,
        Topic::Config,
    ];
    let rec = Recording::from_mcap(bytes, &topics).map_err(|e| e.to_string())?;
    let mut run = Run {
        source: source.into(),
        robot: rec.robot.clone(),
        ..Run::default()
    };
    let mut stats = Vec::new();
    for m in rec.messages {
        match m.payload {
            Payload::Telemetry(t) => run.telemetry.push(t),
            Payload::SimTruth(t) => run.truth.push(t),
            Payload::Stats(s) => {
                stats.push(*s);
                run.stats = Some(s);
            }
            Payload::Config(c) => {
                run.config_rate_hz = frictiond_record::config_text(&c)
                    .and_then(|t| frictiond_model::config::from_toml(t).ok())
                    .map(|c| c.timing.rate_hz)
                    .or(run.config_rate_hz);
            }
            _ => {}
        }
    }
    Ok(Recorded { run, stats })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test code: a panic is the failure report

    use std::io::Cursor;

    use frictiond_contract::histogram::record;
    use frictiond_contract::{LoopStats, SimTruth, Telemetry, TELEMETRY_NO_STEP, TIMING_LOCKSTEP};

    use super::*;
    use crate::record::{McapRecorder, Payload, Received};

    fn recording(payloads: Vec<Payload>) -> Vec<u8> {
        let mut rec = McapRecorder::new(Cursor::new(Vec::new()), "loadtest", 1, "test").unwrap();
        for (k, payload) in payloads.into_iter().enumerate() {
            rec.write(&Received {
                recv_ns: k as u64,
                payload,
                publisher: None,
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
        let Recorded { run, stats: all } = from_mcap(&bytes, "x.mcap").unwrap();
        assert_eq!(all.len(), 2, "every LoopStats");
        assert_eq!((all[0].seq, all[1].seq), (s.seq, 2));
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
        let run = from_mcap(&bytes[..bytes.len() * 2 / 3], "cut").unwrap().run;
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
