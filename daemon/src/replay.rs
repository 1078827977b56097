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

use frictiond_contract::topic::Topic;
use frictiond_contract::{SensorSample, Telemetry, TorqueCommand};
use frictiond_model::config::ValidConfig;
use frictiond_record::compare::first_difference;
use frictiond_record::read::{ReadError, Recording as Mcap};
use frictiond_record::{Payload, DAEMON_METADATA};

use crate::cycle::{Cycle, CycleInput, Published};
use crate::timing::Wake;

/// Why a recording cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// Not a readable recording, or a message in it is not the JSON of its payload.
    #[error(transparent)]
    Read(#[from] ReadError),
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

impl Recording {
    /// Reads the sensor, command and telemetry messages and the daemon's configuration of an
    /// MCAP file's bytes.
    pub fn parse(bytes: &[u8]) -> Result<Self, ReplayError> {
        let mcap = Mcap::from_mcap(bytes, &[Topic::Sensor, Topic::Command, Topic::Telemetry])?;
        let mut rec = Recording {
            config: mcap
                .metadata(DAEMON_METADATA)
                .filter_map(|m| m.get("config").cloned())
                .last(),
            ..Recording::default()
        };
        for m in mcap.messages {
            match m.payload {
                Payload::Sensor(s) => rec.sensor.push(s),
                Payload::Command(c) => rec.command.push(c),
                Payload::Telemetry(t) => rec.telemetry.push(t),
                _ => {}
            }
        }
        Ok(rec)
    }
}

/// Timing fields: the machine's, not the control law's.
const TIMING_FIELDS: &[&str] = &["stamp_ns", "wake_latency_ns", "compute_ns", "sample_age_ns"];

/// The first difference of two payloads of `what`, named `what.field`.
fn compare(
    what: &str,
    recorded: &dyn frictiond_contract::fields::Fields,
    replayed: &dyn frictiond_contract::fields::Fields,
) -> Option<(String, String, String)> {
    first_difference(recorded, replayed, TIMING_FIELDS)
        .map(|d| (format!("{what}.{}", d.field), d.recorded, d.replayed))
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
    let mut cycle = Cycle::of(valid);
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
                if let Some(d) = compare("command", r, &cmd) {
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
        if let Some(d) = compare("telemetry", *t, &tel) {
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
    use frictiond_model::config::{from_toml, validate, TimingMode};

    fn lockstep() -> ValidConfig {
        let mut c = from_toml(include_str!("../../config/dlr-medical.toml")).unwrap();
        c.timing.mode = TimingMode::Lockstep;
        validate(c).unwrap()
    }

    /// A recording as the daemon would publish it: 200 samples of a robot drifting slowly, so
    /// the controller computes non-trivial torques.
    fn recorded(valid: &ValidConfig) -> Recording {
        let mut cycle = Cycle::of(valid);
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
            .find(|t| t.state == frictiond_contract::STATE_ACTIVE)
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
        let mut cycle = Cycle::of(&valid);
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
