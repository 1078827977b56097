//! Offline replay: a `frictionmon record` file fed through the same [`Cycle`] the daemon runs,
//! every command and telemetry field compared with what the daemon published.
//!
//! The recording's telemetry (one message per cycle, numbered by `cycle`) says which sample
//! each cycle served: the sample whose seq it carries, the first time that seq appears; a cycle
//! whose seq was served before ran without a sample. Samples the daemon never took (skipped by
//! period mode) are recorded but never fed. Timing fields (stamps, wake latency, compute time,
//! sample age) are not compared: they are the machine's, not the control law's. JSON carries no
//! NaN or infinity, so a recorded `null` equals any non-finite value. Not replayed: setpoints
//! (not recorded) and the shutdown ramp (its scale is not recorded; the last
//! `safety.shutdown_ramp_s` of a run that ended while samples still came may differ). A sensor
//! seq that decreases is taken as a new publisher (a restarted bridge).

use std::collections::BTreeMap;

use frictiond_shared::config::ValidConfig;
use frictiond_shared::contract::{SensorSample, Telemetry, TorqueCommand, MAX_JOINTS};
use serde_json::Value;

use crate::cycle::{Cycle, CycleInput, Published, Wake};

/// Why a recording cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// Not an MCAP file, or a damaged one.
    #[error("not a readable MCAP recording: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A message is not the JSON of its schema.
    #[error("{topic} message {index}: {reason}")]
    Message {
        /// The channel's topic.
        topic: String,
        /// Index of the message on that topic.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// The recording holds no effective configuration and none was given.
    #[error("the recording holds no frictiond configuration (recorded without a running daemon, or as another user): pass --config")]
    NoConfig,
    /// The telemetry does not cover every cycle.
    #[error("telemetry of cycles {from}..{to} is missing from the recording: it cannot be replayed past cycle {from}")]
    Incomplete {
        /// First missing cycle.
        from: u64,
        /// First cycle present again.
        to: u64,
    },
    /// Nothing to replay.
    #[error("the recording holds no telemetry")]
    Empty,
}

/// What one recording holds for replay.
#[derive(Debug, Default)]
pub struct Recording {
    /// The daemon's effective configuration (TOML), if recorded.
    pub config: Option<String>,
    /// Sensor samples in arrival order.
    pub sensor: Vec<SensorSample>,
    /// Commands in arrival order.
    pub command: Vec<TorqueCommand>,
    /// Telemetry in arrival order.
    pub telemetry: Vec<Telemetry>,
}

/// The first difference between the recording and the replay.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    /// Cycle of the daemon.
    pub cycle: u64,
    /// Seq of the sample (or the last one) of that cycle.
    pub seq: u64,
    /// `command.FIELD` or `telemetry.FIELD[i]`.
    pub field: String,
    /// As recorded.
    pub recorded: String,
    /// As replayed.
    pub replayed: String,
}

/// How a replay ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Every compared field equal.
    BitExact {
        /// Cycles replayed.
        cycles: u64,
        /// Commands compared.
        commands: usize,
    },
    /// The first difference.
    Diverged(Divergence),
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Outcome::BitExact { cycles, commands } => {
                write!(f, "bit-exact, {cycles} cycles ({commands} commands)")
            }
            Outcome::Diverged(d) => write!(
                f,
                "diverges at cycle {} (seq {}): {}: recorded {}, replayed {}",
                d.cycle, d.seq, d.field, d.recorded, d.replayed
            ),
        }
    }
}

fn u64_of(v: &Value, k: &str) -> Result<u64, String> {
    v.get(k)
        .and_then(Value::as_u64)
        .ok_or_else(|| format!("{k}: not an unsigned integer"))
}

fn u32_of(v: &Value, k: &str) -> Result<u32, String> {
    u32::try_from(u64_of(v, k)?).map_err(|_| format!("{k}: beyond u32"))
}

fn joints_of(v: &Value, k: &str) -> Result<[f64; MAX_JOINTS], String> {
    let a = v
        .get(k)
        .and_then(Value::as_array)
        .filter(|a| a.len() == MAX_JOINTS)
        .ok_or_else(|| format!("{k}: not an array of {MAX_JOINTS} numbers"))?;
    let mut out = [0.0; MAX_JOINTS];
    for (o, x) in out.iter_mut().zip(a) {
        // The recorder writes non-finite values as null.
        *o = if x.is_null() {
            f64::NAN
        } else {
            x.as_f64().ok_or_else(|| format!("{k}: not a number"))?
        };
    }
    Ok(out)
}

fn sensor_of(v: &Value) -> Result<SensorSample, String> {
    Ok(SensorSample {
        abi_version: u32_of(v, "abi_version")?,
        n_joints: u32_of(v, "n_joints")?,
        seq: u64_of(v, "seq")?,
        stamp_ns: u64_of(v, "stamp_ns")?,
        applied_seq: u64_of(v, "applied_seq")?,
        theta_m: joints_of(v, "theta_m")?,
        tau: joints_of(v, "tau")?,
        status: u32_of(v, "status")?,
        reserved: u32_of(v, "reserved")?,
    })
}

fn command_of(v: &Value) -> Result<TorqueCommand, String> {
    Ok(TorqueCommand {
        abi_version: u32_of(v, "abi_version")?,
        n_joints: u32_of(v, "n_joints")?,
        seq: u64_of(v, "seq")?,
        stamp_ns: u64_of(v, "stamp_ns")?,
        u_m: joints_of(v, "u_m")?,
        mode: u32_of(v, "mode")?,
        fault: u32_of(v, "fault")?,
    })
}

fn telemetry_of(v: &Value) -> Result<Telemetry, String> {
    let i64_of = |k: &str| {
        v.get(k)
            .and_then(Value::as_i64)
            .ok_or_else(|| format!("{k}: not an integer"))
    };
    Ok(Telemetry {
        abi_version: u32_of(v, "abi_version")?,
        n_joints: u32_of(v, "n_joints")?,
        seq: u64_of(v, "seq")?,
        stamp_ns: u64_of(v, "stamp_ns")?,
        cycle: u64_of(v, "cycle")?,
        wake_latency_ns: i64_of("wake_latency_ns")?,
        compute_ns: i64_of("compute_ns")?,
        sample_age_ns: i64_of("sample_age_ns")?,
        state: u32_of(v, "state")?,
        compensation: u32_of(v, "compensation")?,
        fault: u32_of(v, "fault")?,
        mode: u32_of(v, "mode")?,
        pacing: u32_of(v, "pacing")?,
        phase_error_ns: i64_of("phase_error_ns")?
            .try_into()
            .map_err(|_| "phase_error_ns: out of range".to_string())?,
        flags: u32_of(v, "flags")?,
        reserved: 0,
        q_d: joints_of(v, "q_d")?,
        q_err: joints_of(v, "q_err")?,
        tau_f_hat: joints_of(v, "tau_f_hat")?,
        tau_f_model: joints_of(v, "tau_f_model")?,
        e_fric: joints_of(v, "e_fric")?,
        rho: joints_of(v, "rho")?,
        u_m: joints_of(v, "u_m")?,
    })
}

impl Recording {
    /// Reads the sensor, command and telemetry channels (by topic suffix) and the `frictiond`
    /// metadata of an MCAP file's bytes.
    pub fn parse(bytes: &[u8]) -> Result<Self, ReplayError> {
        let mut rec = Recording::default();
        if let Some(summary) = mcap::Summary::read(bytes)? {
            for index in &summary.metadata_indexes {
                let meta = mcap::read::metadata(bytes, index)?;
                if meta.name == "frictiond" {
                    rec.config = meta.metadata.get("config").cloned();
                }
            }
        }
        let mut counts: BTreeMap<String, usize> = BTreeMap::new();
        for m in mcap::MessageStream::new(bytes)? {
            let m = m?;
            let topic = m.channel.topic.clone();
            let index = counts.entry(topic.clone()).or_default();
            *index += 1;
            let fail = |reason: String| ReplayError::Message {
                topic: topic.clone(),
                index: *index - 1,
                reason,
            };
            let kind = topic.rsplit('/').next().unwrap_or_default();
            if !matches!(kind, "sensor" | "command" | "telemetry") {
                continue;
            }
            let v: Value = serde_json::from_slice(&m.data).map_err(|e| fail(e.to_string()))?;
            match kind {
                "sensor" => rec.sensor.push(sensor_of(&v).map_err(fail)?),
                "command" => rec.command.push(command_of(&v).map_err(fail)?),
                _ => rec.telemetry.push(telemetry_of(&v).map_err(fail)?),
            }
        }
        Ok(rec)
    }
}

/// Equal bit for bit, or both non-finite (JSON cannot tell them apart).
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (!a.is_finite() && !b.is_finite())
}

fn compare_joints(
    what: &str,
    recorded: &[f64; MAX_JOINTS],
    replayed: &[f64; MAX_JOINTS],
) -> Option<(String, String, String)> {
    recorded
        .iter()
        .zip(replayed)
        .enumerate()
        .find(|(_, (a, b))| !same(**a, **b))
        .map(|(i, (a, b))| (format!("{what}[{i}]"), format!("{a:e}"), format!("{b:e}")))
}

fn compare_u64(what: &str, a: u64, b: u64) -> Option<(String, String, String)> {
    (a != b).then(|| (what.to_string(), a.to_string(), b.to_string()))
}

fn compare_command(r: &TorqueCommand, p: &TorqueCommand) -> Option<(String, String, String)> {
    compare_u64("command.seq", r.seq, p.seq)
        .or_else(|| compare_u64("command.mode", r.mode.into(), p.mode.into()))
        .or_else(|| compare_u64("command.fault", r.fault.into(), p.fault.into()))
        .or_else(|| compare_u64("command.n_joints", r.n_joints.into(), p.n_joints.into()))
        .or_else(|| compare_joints("command.u_m", &r.u_m, &p.u_m))
}

fn compare_telemetry(r: &Telemetry, p: &Telemetry) -> Option<(String, String, String)> {
    compare_u64("telemetry.seq", r.seq, p.seq)
        .or_else(|| compare_u64("telemetry.state", r.state.into(), p.state.into()))
        .or_else(|| compare_u64("telemetry.mode", r.mode.into(), p.mode.into()))
        .or_else(|| compare_u64("telemetry.fault", r.fault.into(), p.fault.into()))
        .or_else(|| compare_u64("telemetry.flags", r.flags.into(), p.flags.into()))
        .or_else(|| {
            compare_u64(
                "telemetry.compensation",
                r.compensation.into(),
                p.compensation.into(),
            )
        })
        .or_else(|| compare_joints("telemetry.q_d", &r.q_d, &p.q_d))
        .or_else(|| compare_joints("telemetry.q_err", &r.q_err, &p.q_err))
        .or_else(|| compare_joints("telemetry.tau_f_hat", &r.tau_f_hat, &p.tau_f_hat))
        .or_else(|| compare_joints("telemetry.tau_f_model", &r.tau_f_model, &p.tau_f_model))
        .or_else(|| compare_joints("telemetry.e_fric", &r.e_fric, &p.e_fric))
        .or_else(|| compare_joints("telemetry.rho", &r.rho, &p.rho))
        .or_else(|| compare_joints("telemetry.u_m", &r.u_m, &p.u_m))
}

/// Replays `rec` through a fresh [`Cycle`] of `valid`.
pub fn replay(valid: &ValidConfig, rec: &Recording) -> Result<Outcome, ReplayError> {
    let mut telemetry: Vec<&Telemetry> = rec.telemetry.iter().collect();
    telemetry.sort_by_key(|t| t.cycle);
    telemetry.dedup_by_key(|t| t.cycle);
    let first = telemetry.first().ok_or(ReplayError::Empty)?;
    if first.cycle != 0 {
        return Err(ReplayError::Incomplete {
            from: 0,
            to: first.cycle,
        });
    }
    if let Some(w) = telemetry.windows(2).find(|w| w[1].cycle != w[0].cycle + 1) {
        return Err(ReplayError::Incomplete {
            from: w[0].cycle + 1,
            to: w[1].cycle,
        });
    }
    // Samples by seq within each publisher; a seq that falls starts the next publisher.
    let mut publisher = 1u128;
    let mut samples: Vec<(SensorSample, u128)> = Vec::with_capacity(rec.sensor.len());
    for s in &rec.sensor {
        if samples.last().is_some_and(|(l, _)| s.seq < l.seq) {
            publisher += 1;
        }
        samples.push((*s, publisher));
    }
    let mut commands = rec.command.iter().peekable();
    let mut next_sample = 0;
    let mut last_served: Option<u64> = None;
    let mut cycle = Cycle::new(valid);
    let mut compared = 0;
    for t in &telemetry {
        // The sample this cycle served: the next unserved one with its seq. A cycle without a
        // sample carries the seq it served last; never look ahead for that one (a restarted
        // bridge may count through the same seq again, much later).
        let served = samples[next_sample..]
            .iter()
            .position(|(s, _)| s.seq == t.seq)
            .filter(|_| last_served != Some(t.seq))
            .map(|i| next_sample + i);
        let sample = served.map(|i| {
            next_sample = i + 1;
            last_served = Some(t.seq);
            &samples[i]
        });
        let wake = Wake {
            at_ns: sample.map_or(t.stamp_ns, |(s, _)| s.stamp_ns),
            latency_ns: 0,
            pacing: t.pacing,
            phase_error_ns: t.phase_error_ns,
        };
        let input = CycleInput {
            sample: sample.map(|(s, p)| (s, *p)),
            ..CycleInput::idle(wake)
        };
        let decision = cycle.decide(&input);
        let diverged = |(field, recorded, replayed)| {
            Outcome::Diverged(Divergence {
                cycle: t.cycle,
                seq: t.seq,
                field,
                recorded,
                replayed,
            })
        };
        let published = match decision.command {
            Some(cmd) => {
                let Some(r) = commands.next() else {
                    return Ok(diverged((
                        "command".into(),
                        "none".into(),
                        format!("seq {}", cmd.seq),
                    )));
                };
                if let Some(d) = compare_command(r, &cmd) {
                    return Ok(diverged(d));
                }
                compared += 1;
                Some(Published {
                    at_ns: r.stamp_ns,
                    ok: true,
                })
            }
            None => None,
        };
        let tel = cycle.finish(decision, published, t.stamp_ns);
        if let Some(d) = compare_telemetry(t, &tel) {
            return Ok(diverged(d));
        }
    }
    Ok(Outcome::BitExact {
        cycles: telemetry.len() as u64,
        commands: compared,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use frictiond_shared::config::{from_toml, validate, TimingMode};

    fn lockstep() -> ValidConfig {
        let mut c = from_toml(include_str!("../../config/dlr-medical.toml")).unwrap();
        c.timing.mode = TimingMode::Lockstep;
        validate(c).unwrap()
    }

    /// A recording as the daemon would publish it: 200 samples of a robot drifting slowly, so
    /// the controller computes non-trivial torques.
    fn recorded(valid: &ValidConfig) -> Recording {
        let mut cycle = Cycle::new(valid);
        let mut rec = Recording::default();
        for seq in 1..=200u64 {
            let mut s = SensorSample::zeroed();
            s.n_joints = 7;
            s.seq = seq;
            s.stamp_ns = seq * 333_333;
            for (i, th) in s.theta_m.iter_mut().enumerate() {
                *th = 1e-4 * (seq as f64) * (i as f64 + 1.0);
            }
            s.tau = [1.0, -2.0, 0.5, 3.0, -1.0, 0.2, 0.1];
            rec.sensor.push(s);
            let input = CycleInput {
                sample: Some((&s, 1)),
                ..CycleInput::idle(Wake {
                    at_ns: s.stamp_ns,
                    ..Wake::default()
                })
            };
            let mut d = cycle.decide(&input);
            let cmd = d.command.as_mut().unwrap();
            cmd.stamp_ns = s.stamp_ns + 10_000;
            rec.command.push(*cmd);
            let published = Published {
                at_ns: cmd.stamp_ns,
                ok: true,
            };
            rec.telemetry
                .push(cycle.finish(d, Some(published), s.stamp_ns + 20_000));
        }
        rec
    }

    #[test]
    fn a_faithful_recording_replays_bit_exact() {
        let valid = lockstep();
        let rec = recorded(&valid);
        assert!(rec.command.iter().any(|c| c.u_m.iter().any(|u| *u != 0.0)));
        assert_eq!(
            replay(&valid, &rec).unwrap(),
            Outcome::BitExact {
                cycles: 200,
                commands: 200
            }
        );
    }

    #[test]
    fn the_first_changed_bit_is_reported_with_its_cycle_and_field() {
        let valid = lockstep();
        let mut rec = recorded(&valid);
        let u = &mut rec.command[150].u_m[2];
        *u = f64::from_bits(u.to_bits() + 1);
        let Outcome::Diverged(d) = replay(&valid, &rec).unwrap() else {
            panic!("one ulp must be seen");
        };
        assert_eq!(
            (d.cycle, d.seq, d.field.as_str()),
            (150, 151, "command.u_m[2]")
        );
        // A changed gain diverges at the first ACTIVE cycle's telemetry or command.
        let mut c = valid.config.clone();
        c.controller.k_p.0[0] *= 1.01;
        let changed = validate(c).unwrap();
        let first_active = rec
            .telemetry
            .iter()
            .find(|t| t.state == frictiond_shared::contract::STATE_ACTIVE)
            .unwrap()
            .cycle;
        let Outcome::Diverged(d) = replay(&changed, &recorded(&valid)).unwrap() else {
            panic!("a changed gain must diverge");
        };
        assert!(d.cycle >= first_active, "{d:?}");
    }

    #[test]
    fn idle_cycles_before_a_restarted_bridge_are_not_matched_to_its_later_samples() {
        let mut c = from_toml(include_str!("../../config/dlr-medical.toml")).unwrap();
        c.timing.mode = TimingMode::Period;
        let valid = validate(c).unwrap();
        let mut cycle = Cycle::new(&valid);
        let mut rec = Recording::default();
        // Bridge 1: seq 1..=30, then 3 cycles without a sample; bridge 2 counts from 1 again.
        let mut feed = |s: Option<(SensorSample, u128)>, rec: &mut Recording| {
            let wake = Wake {
                at_ns: s.map_or(0, |(s, _)| s.stamp_ns),
                ..Wake::default()
            };
            if let Some((s, _)) = s {
                rec.sensor.push(s);
            }
            let input = CycleInput {
                sample: s.as_ref().map(|(s, p)| (s, *p)),
                ..CycleInput::idle(wake)
            };
            let d = cycle.decide(&input);
            let published = d.command.map(|c| {
                rec.command.push(c);
                Published {
                    at_ns: c.stamp_ns,
                    ok: true,
                }
            });
            rec.telemetry.push(cycle.finish(d, published, 0));
        };
        let sample = |seq: u64, stamp: u64| {
            let mut s = SensorSample::zeroed();
            s.n_joints = 7;
            s.seq = seq;
            s.stamp_ns = stamp;
            s
        };
        for seq in 1..=30 {
            feed(Some((sample(seq, seq * 333_333), 1)), &mut rec);
        }
        for _ in 0..3 {
            feed(None, &mut rec);
        }
        for seq in 1..=40 {
            feed(Some((sample(seq, (100 + seq) * 333_333), 2)), &mut rec);
        }
        let Outcome::BitExact { cycles, .. } = replay(&valid, &rec).unwrap() else {
            panic!("{}", replay(&valid, &rec).unwrap());
        };
        assert_eq!(cycles, 73);
    }

    #[test]
    fn missing_telemetry_is_refused_rather_than_guessed() {
        let valid = lockstep();
        let mut rec = recorded(&valid);
        rec.telemetry.retain(|t| !(40..45).contains(&t.cycle));
        let err = replay(&valid, &rec).unwrap_err();
        assert!(
            matches!(err, ReplayError::Incomplete { from: 40, to: 45 }),
            "{err}"
        );
    }
}
