//! Offline replay: a `frictionmon record` file fed through the same [`Cycle`] the daemon runs,
//! every command and telemetry field compared with what the daemon published, bit for bit.
//!
//! Every input of a cycle is in the recording (ABI v7): the telemetry of each cycle says when
//! it woke (`wake_ns`, `wake_latency_ns`, `pacing`, `phase_error_ns`), whether a sensor sample
//! came (`TELEMETRY_SAMPLE`; the sample with the telemetry's `seq`, its publisher from the
//! recording) and a setpoint (`TELEMETRY_SETPOINT`, `setpoint_seq`), the shutdown ramp's scale
//! (`compensation_scale`), when its command went out (`wake_ns + compute_ns`, the command's
//! stamp) and whether that failed (`TELEMETRY_PUBLISH_FAILED`). So every field compares, the
//! timing fields too (they are fed back and must come out the same).
//!
//! Runs: the messages of one daemon run carry its `run_id`; each run is replayed with its own
//! `config` message (or the `--config` given). A run whose recording starts mid-run starts at
//! its first keyframe (the cycle's whole state, [`Cycle::restore`]); a gap in the telemetry
//! resumes at the next keyframe after it. Cycles before a run's first keyframe, or in a gap, are
//! reported as not replayed. JSON carries no NaN or infinity, so a recorded `null` equals any
//! non-finite value.

use std::collections::HashMap;

use frictiond_contract::fields::Fields;
use frictiond_contract::topic::Topic;
use frictiond_contract::{
    Keyframe, Load, SensorSample, Setpoint, Telemetry, TorqueCommand, TELEMETRY_ACK,
    TELEMETRY_LOAD, TELEMETRY_PUBLISH_FAILED, TELEMETRY_SAMPLE, TELEMETRY_SETPOINT,
};
use frictiond_model::config::{self, ConfigError, ValidConfig};
use frictiond_record::compare::first_difference;
use frictiond_record::read::{ReadError, Recording as Mcap};
use frictiond_record::{config_text, Payload};

use crate::cycle::{Cycle, CycleInput, CycleParams, Published};
use crate::snapshot::SnapshotError;
use crate::timing::Wake;

/// Why a recording cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// Not a readable recording, or a message in it is not the JSON of its payload.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// A run's configuration was not recorded and none was given.
    #[error("run {run_id}: the recording holds no frictiond configuration of this run (a recorder of another ABI, or the config message lost): pass --config")]
    NoConfig {
        /// The run.
        run_id: u64,
    },
    /// A run's recorded configuration is not valid here.
    #[error("run {run_id}: its recorded configuration is not valid: {}", .error.messages().join("; "))]
    Config {
        /// The run.
        run_id: u64,
        /// Why.
        error: ConfigError,
    },
    /// A run cannot be replayed at any cycle.
    #[error("run {run_id}: the telemetry starts at cycle {from} and no keyframe of the run follows it: it cannot be replayed (record from the daemon's start, or with keyframes: timing.keyframe_hz)")]
    NoKeyframe {
        /// The run.
        run_id: u64,
        /// Its first recorded cycle.
        from: u64,
    },
    /// A keyframe does not fit the run's configuration.
    #[error("run {run_id}: the keyframe of cycle {cycle} cannot be loaded: {error}")]
    Keyframe {
        /// The run.
        run_id: u64,
        /// Its cycle.
        cycle: u64,
        /// Why.
        error: SnapshotError,
    },
    /// An input the telemetry names is not in the recording.
    #[error("run {run_id}, cycle {cycle}: {what} is missing from the recording")]
    Missing {
        /// The run.
        run_id: u64,
        /// The cycle that took it.
        cycle: u64,
        /// Which input.
        what: String,
    },
    /// Nothing to replay.
    #[error("the recording holds no telemetry")]
    Empty,
}

/// A message with the log time the recording filed it under [ns].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Logged<T> {
    /// Log time [ns].
    pub at_ns: u64,
    /// The message.
    pub value: T,
}

/// What one recording holds for replay, in file order.
#[derive(Debug, Default)]
pub struct Recording {
    /// Effective configurations (TOML) by run.
    pub configs: Vec<(u64, String)>,
    /// Sensor samples with their publisher's id, when recorded.
    pub sensor: Vec<Logged<(SensorSample, Option<u128>)>>,
    /// Commands.
    pub command: Vec<TorqueCommand>,
    /// Telemetry.
    pub telemetry: Vec<Telemetry>,
    /// Setpoints.
    pub setpoint: Vec<Logged<Setpoint>>,
    /// Loads.
    pub load: Vec<Logged<Load>>,
    /// Keyframes.
    pub keyframes: Vec<Keyframe>,
}

impl Recording {
    /// Reads what replay needs of an MCAP file's bytes.
    pub fn parse(bytes: &[u8]) -> Result<Self, ReplayError> {
        let topics = [
            Topic::Sensor,
            Topic::Command,
            Topic::Telemetry,
            Topic::Setpoint,
            Topic::Load,
            Topic::Keyframe,
            Topic::Config,
        ];
        let mcap = Mcap::from_mcap(bytes, &topics)?;
        let mut rec = Recording::default();
        for m in mcap.messages {
            let at_ns = m.log_time;
            match m.payload {
                Payload::Sensor(s) => rec.sensor.push(Logged {
                    at_ns,
                    value: (s, m.publisher),
                }),
                Payload::Command(c) => rec.command.push(c),
                Payload::Telemetry(t) => rec.telemetry.push(t),
                Payload::Setpoint(s) => rec.setpoint.push(Logged { at_ns, value: s }),
                Payload::Load(l) => rec.load.push(Logged { at_ns, value: l }),
                Payload::Keyframe(k) => rec.keyframes.push(*k),
                Payload::Config(c) => {
                    if let Some(text) = config_text(&c) {
                        rec.configs.push((c.run_id, text.to_string()));
                    }
                }
                _ => {}
            }
        }
        Ok(rec)
    }
}

/// The first difference between the recording and the replay.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    /// The daemon run.
    pub run_id: u64,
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

/// What a bit-exact replay covered.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Covered {
    /// Daemon runs replayed.
    pub runs: usize,
    /// Cycles replayed.
    pub cycles: u64,
    /// Of them, cycles started from a keyframe (the first of each stretch after one).
    pub from_keyframes: usize,
    /// Commands compared.
    pub commands: usize,
    /// Recorded cycles not replayed: before a run's first keyframe, or after a gap in the
    /// telemetry until the next one.
    pub skipped: u64,
    /// Commands the daemon sent that the recording does not hold (not compared).
    pub missing_commands: usize,
}

/// How a replay ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Every compared field equal.
    BitExact(Covered),
    /// The first difference.
    Diverged(Divergence),
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Outcome::BitExact(c) => {
                write!(
                    f,
                    "bit-exact, {} cycles ({} commands) of {} run(s)",
                    c.cycles, c.commands, c.runs
                )?;
                if c.from_keyframes > 0 {
                    write!(f, ", {} stretch(es) from keyframes", c.from_keyframes)?;
                }
                if c.skipped > 0 {
                    write!(
                        f,
                        "; {} recorded cycles before a keyframe not replayed",
                        c.skipped
                    )?;
                }
                if c.missing_commands > 0 {
                    write!(
                        f,
                        "; {} commands missing from the recording, not compared",
                        c.missing_commands
                    )?;
                }
                Ok(())
            }
            Outcome::Diverged(d) => write!(
                f,
                "diverges in run {} at cycle {} (seq {}): {}: recorded {}, replayed {}",
                d.run_id, d.cycle, d.seq, d.field, d.recorded, d.replayed
            ),
        }
    }
}

/// The first difference of two payloads, named `what.field`.
fn compare(
    what: &str,
    recorded: &dyn Fields,
    replayed: &dyn Fields,
) -> Option<(String, String, String)> {
    first_difference(recorded, replayed, &[])
        .map(|d| (format!("{what}.{}", d.field), d.recorded, d.replayed))
}

/// Finds the recorded message of a cycle: the first one after `cursor` that `matches`; at the
/// start of a stretch (no cursor), or when none follows (a restarted writer), the one logged
/// nearest the wake.
fn find<T>(
    items: &[Logged<T>],
    cursor: Option<usize>,
    wake_ns: u64,
    matches: impl Fn(&T) -> bool,
) -> Option<usize> {
    cursor
        .and_then(|c| {
            items[c.min(items.len())..]
                .iter()
                .position(|l| matches(&l.value))
                .map(|i| c + i)
        })
        .or_else(|| {
            items
                .iter()
                .enumerate()
                .filter(|(_, l)| matches(&l.value))
                .min_by_key(|(_, l)| l.at_ns.abs_diff(wake_ns))
                .map(|(i, _)| i)
        })
}

/// The configuration of run `run_id`: the one given, else the recorded one.
fn config_of(
    run_id: u64,
    given: Option<&ValidConfig>,
    rec: &Recording,
) -> Result<ValidConfig, ReplayError> {
    if let Some(v) = given {
        return Ok(v.clone());
    }
    let (_, text) = rec
        .configs
        .iter()
        .find(|(r, _)| *r == run_id)
        .ok_or(ReplayError::NoConfig { run_id })?;
    config::parse(text).map_err(|error| ReplayError::Config { run_id, error })
}

/// Replays every run of `rec`, each with `config` if given, else with its recorded one.
pub fn replay(config: Option<&ValidConfig>, rec: &Recording) -> Result<Outcome, ReplayError> {
    if rec.telemetry.is_empty() {
        return Err(ReplayError::Empty);
    }
    let mut runs: Vec<u64> = Vec::new();
    for t in &rec.telemetry {
        if !runs.contains(&t.run_id) {
            runs.push(t.run_id);
        }
    }
    // A sample without a recorded publisher id (another recorder) takes one from its seq: a
    // seq that falls starts the next publisher (a restarted bridge).
    let mut derived = 0u128;
    let mut last_seq = 0;
    let sensor: Vec<Logged<(SensorSample, u128)>> = rec
        .sensor
        .iter()
        .map(|l| {
            let (s, id) = l.value;
            if s.seq < last_seq || derived == 0 {
                derived += 1;
            }
            last_seq = s.seq;
            Logged {
                at_ns: l.at_ns,
                value: (s, id.unwrap_or(derived)),
            }
        })
        .collect();
    let commands: HashMap<u64, &TorqueCommand> =
        rec.command.iter().map(|c| (c.stamp_ns, c)).collect();
    let mut covered = Covered::default();
    for run_id in runs {
        let valid = config_of(run_id, config, rec)?;
        let params = CycleParams {
            run_id,
            ..CycleParams::of(&valid)
        };
        let mut telemetry: Vec<&Telemetry> = rec
            .telemetry
            .iter()
            .filter(|t| t.run_id == run_id)
            .collect();
        telemetry.sort_by_key(|t| t.cycle);
        telemetry.dedup_by_key(|t| t.cycle);
        let mut keyframes: Vec<&Keyframe> = rec
            .keyframes
            .iter()
            .filter(|k| k.run_id == run_id)
            .collect();
        keyframes.sort_by_key(|k| k.cycle);
        let mut cycle: Option<Cycle> = None;
        let mut replayed_any = false;
        let (mut sample_cursor, mut setpoint_cursor, mut load_cursor) = (None, None, None);
        for (i, t) in telemetry.iter().enumerate() {
            let continues = i > 0 && telemetry[i - 1].cycle + 1 == t.cycle;
            if !continues || cycle.is_none() {
                cycle = if t.cycle == 0 {
                    Some(Cycle::new(&params))
                } else {
                    match keyframes.iter().find(|k| k.cycle == t.cycle) {
                        Some(kf) => {
                            let mut c = Cycle::new(&params);
                            c.restore(kf).map_err(|error| ReplayError::Keyframe {
                                run_id,
                                cycle: kf.cycle,
                                error,
                            })?;
                            covered.from_keyframes += 1;
                            Some(c)
                        }
                        None => None,
                    }
                };
                // A new stretch finds its inputs afresh.
                (sample_cursor, setpoint_cursor, load_cursor) = (None, None, None);
            }
            let Some(c) = cycle.as_mut() else {
                covered.skipped += 1;
                continue;
            };
            let missing = |what: String| ReplayError::Missing {
                run_id,
                cycle: t.cycle,
                what,
            };
            let sample = if t.flags & TELEMETRY_SAMPLE != 0 {
                let i = find(&sensor, sample_cursor, t.wake_ns, |(s, _)| s.seq == t.seq)
                    .ok_or_else(|| missing(format!("the sensor sample seq {}", t.seq)))?;
                sample_cursor = Some(i + 1);
                Some(sensor[i].value)
            } else {
                None
            };
            let setpoint = if t.flags & TELEMETRY_SETPOINT != 0 {
                let i = find(&rec.setpoint, setpoint_cursor, t.wake_ns, |s| {
                    s.seq == t.setpoint_seq
                })
                .ok_or_else(|| missing(format!("the setpoint seq {}", t.setpoint_seq)))?;
                setpoint_cursor = Some(i + 1);
                Some(rec.setpoint[i].value)
            } else {
                None
            };
            let load = if t.flags & TELEMETRY_LOAD != 0 {
                let i = find(&rec.load, load_cursor, t.wake_ns, |l| l.seq == t.load_seq)
                    .ok_or_else(|| missing(format!("the load seq {}", t.load_seq)))?;
                load_cursor = Some(i + 1);
                Some(rec.load[i].value)
            } else {
                None
            };
            let input = CycleInput {
                sample: sample.as_ref().map(|(s, p)| (s, *p)),
                setpoint: setpoint.as_ref(),
                load: load.as_ref(),
                ack: t.flags & TELEMETRY_ACK != 0,
                wake: Wake {
                    at_ns: t.wake_ns,
                    latency_ns: t.wake_latency_ns,
                    pacing: t.pacing,
                    phase_error_ns: t.phase_error_ns,
                },
                compensation_scale: t.compensation_scale,
            };
            let mut decision = c.decide(&input);
            let diverged = |(field, recorded, replayed)| {
                Outcome::Diverged(Divergence {
                    run_id,
                    cycle: t.cycle,
                    seq: t.seq,
                    field,
                    recorded,
                    replayed,
                })
            };
            let published = match decision.command.as_mut() {
                Some(cmd) => {
                    cmd.stamp_ns = t.wake_ns.saturating_add_signed(t.compute_ns);
                    let ok = t.flags & TELEMETRY_PUBLISH_FAILED == 0;
                    if ok {
                        match commands.get(&cmd.stamp_ns) {
                            Some(r) => {
                                if let Some(d) = compare("command", *r, cmd) {
                                    return Ok(diverged(d));
                                }
                                covered.commands += 1;
                            }
                            None => covered.missing_commands += 1,
                        }
                    }
                    Some(Published {
                        at_ns: cmd.stamp_ns,
                        ok,
                    })
                }
                None => None,
            };
            let tel = c.finish(decision, published, t.stamp_ns);
            if let Some(d) = compare("telemetry", *t, &tel) {
                return Ok(diverged(d));
            }
            covered.cycles += 1;
            replayed_any = true;
        }
        if !replayed_any {
            return Err(ReplayError::NoKeyframe {
                run_id,
                from: telemetry.first().map_or(0, |t| t.cycle),
            });
        }
        covered.runs += 1;
    }
    Ok(Outcome::BitExact(covered))
}

#[cfg(test)]
mod tests {
    use super::*;
    use frictiond_contract::{KEYFRAME_WORDS, MAX_JOINTS};
    use frictiond_model::config::{from_toml, validate, TimingMode, TrajectoryKind};

    fn valid(mode: TimingMode, kind: TrajectoryKind) -> ValidConfig {
        let mut c = from_toml(include_str!("../../config/dlr-medical.toml")).unwrap();
        c.timing.mode = mode;
        c.trajectory.kind = kind;
        validate(c).unwrap()
    }

    fn lockstep() -> ValidConfig {
        valid(TimingMode::Lockstep, TrajectoryKind::Periodic)
    }

    /// Runs `n` cycles of a daemon of `valid` (run `run_id`) on a slowly drifting robot and
    /// records what it would publish: samples, commands, telemetry, setpoints (every 7th
    /// cycle), a keyframe every 50 cycles, the configuration; `edit` may change a cycle's input
    /// and says whether its command's publish fails.
    fn record_into(
        rec: &mut Recording,
        valid: &ValidConfig,
        run_id: u64,
        n: u64,
        mut edit: impl FnMut(u64, &mut CycleInput) -> bool,
    ) {
        let mut params = CycleParams::of(valid);
        params.run_id = run_id;
        params.keyframe_every = 50;
        let mut cycle = Cycle::new(&params);
        rec.configs
            .push((run_id, toml::to_string(&valid.config).unwrap()));
        for k in 0..n {
            let seq = k + 1;
            let mut s = SensorSample::zeroed();
            s.n_joints = 7;
            s.seq = seq;
            s.stamp_ns = run_id + seq * 333_333;
            for (i, th) in s.theta_m.iter_mut().enumerate() {
                *th = 1e-4 * (seq as f64) * (i as f64 + 1.0);
            }
            s.tau = [1.0, -2.0, 0.5, 3.0, -1.0, 0.2, 0.1];
            rec.sensor.push(Logged {
                at_ns: s.stamp_ns,
                value: (s, Some(9)),
            });
            let mut sp = Setpoint::zeroed();
            sp.n_joints = MAX_JOINTS as u32;
            sp.seq = k / 7 + 1;
            sp.stamp_ns = s.stamp_ns;
            sp.valid_for_ns = 2_000_000;
            sp.q_d = [0.01 * (k as f64).sin(); MAX_JOINTS];
            if k % 7 == 0 {
                rec.setpoint.push(Logged {
                    at_ns: sp.stamp_ns,
                    value: sp,
                });
            }
            let mut l = Load::zeroed();
            (l.n_joints, l.seq, l.stamp_ns) = (MAX_JOINTS as u32, k / 31 + 1, s.stamp_ns);
            l.mass = 0.5 * (k / 31) as f64;
            if k % 31 == 0 {
                rec.load.push(Logged {
                    at_ns: l.stamp_ns,
                    value: l,
                });
            }
            let mut input = CycleInput {
                sample: Some((&s, 9)),
                setpoint: (k % 7 == 0).then_some(&sp),
                load: (k % 31 == 0).then_some(&l),
                ack: k % 23 == 0,
                wake: Wake {
                    at_ns: s.stamp_ns + 5_000,
                    latency_ns: 4_000,
                    ..Wake::default()
                },
                compensation_scale: 1.0,
            };
            let fails = edit(k, &mut input);
            let mut d = cycle.decide(&input);
            let published = d.command.as_mut().map(|cmd| {
                cmd.stamp_ns = input.wake.at_ns + 10_000;
                if !fails {
                    rec.command.push(*cmd);
                }
                Published {
                    at_ns: cmd.stamp_ns,
                    ok: !fails,
                }
            });
            rec.telemetry
                .push(cycle.finish(d, published, input.wake.at_ns + 20_000));
            if cycle.keyframe_due() {
                let mut kf = Keyframe::zeroed();
                cycle.save_keyframe(&mut kf).unwrap();
                rec.keyframes.push(kf);
            }
        }
    }

    fn recorded(valid: &ValidConfig) -> Recording {
        let mut rec = Recording::default();
        record_into(&mut rec, valid, 1_000, 200, |_, _| false);
        rec
    }

    fn bit_exact(o: Outcome) -> Covered {
        match o {
            Outcome::BitExact(c) => c,
            d => panic!("{d}"),
        }
    }

    #[test]
    fn a_faithful_recording_replays_bit_exact() {
        let valid = lockstep();
        let rec = recorded(&valid);
        assert!(rec.command.iter().any(|c| c.u_m.iter().any(|u| *u != 0.0)));
        let c = bit_exact(replay(None, &rec).unwrap());
        assert_eq!((c.runs, c.cycles, c.commands, c.skipped), (1, 200, 200, 0));
    }

    #[test]
    fn the_first_changed_bit_is_reported_with_its_cycle_and_field() {
        let valid = lockstep();
        let mut rec = recorded(&valid);
        let u = &mut rec.command[150].u_m[2];
        *u = f64::from_bits(u.to_bits() + 1);
        let Outcome::Diverged(d) = replay(None, &rec).unwrap() else {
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
        let rec = recorded(&valid);
        let first_active = rec
            .telemetry
            .iter()
            .find(|t| t.state == frictiond_contract::STATE_ACTIVE)
            .unwrap()
            .cycle;
        let Outcome::Diverged(d) = replay(Some(&changed), &rec).unwrap() else {
            panic!("a changed gain must diverge");
        };
        assert!(d.cycle >= first_active, "{d:?}");
    }

    #[test]
    fn a_recording_that_starts_mid_run_replays_from_its_first_keyframe() {
        let valid = valid(TimingMode::Period, TrajectoryKind::Setpoint);
        let mut rec = recorded(&valid);
        let c = bit_exact(replay(None, &rec).unwrap());
        assert!(c.cycles == 200 && c.commands == 200, "{c:?}");
        // Attached at cycle 73: the first keyframe is the state before cycle 100.
        rec.telemetry.retain(|t| t.cycle >= 73);
        rec.command.drain(..73);
        let c = bit_exact(replay(None, &rec).unwrap());
        assert_eq!((c.cycles, c.skipped, c.from_keyframes), (100, 27, 1));
        // A gap: cycles 120..125 lost; the stretch after it resumes at the keyframe of 150.
        rec.telemetry.retain(|t| !(120..125).contains(&t.cycle));
        let c = bit_exact(replay(None, &rec).unwrap());
        assert_eq!((c.cycles, c.skipped, c.from_keyframes), (70, 27 + 25, 2));
        // Without keyframes it cannot start at all.
        rec.keyframes.clear();
        let e = replay(None, &rec).unwrap_err();
        assert!(matches!(e, ReplayError::NoKeyframe { from: 73, .. }), "{e}");
    }

    #[test]
    fn restarts_with_another_configuration_shutdowns_and_failed_publishes_replay() {
        let first = lockstep();
        let mut c = first.config.clone();
        c.controller.k_p.0[1] *= 1.05;
        let second = validate(c).unwrap();
        let mut rec = Recording::default();
        record_into(&mut rec, &first, 1_000, 120, |k, input| {
            // A shutdown ramp at the end, and commands that did not go out.
            if k >= 100 {
                input.compensation_scale = 1.0 - (k - 100) as f64 / 20.0;
            }
            (60..63).contains(&k)
        });
        // The second run: a new daemon, and a restarted bridge counting from 1 again.
        record_into(&mut rec, &second, 5_000_000_000, 120, |_, _| false);
        let c = bit_exact(replay(None, &rec).unwrap());
        assert_eq!((c.runs, c.cycles, c.commands), (2, 240, 237));
        let failed = rec
            .telemetry
            .iter()
            .filter(|t| t.flags & TELEMETRY_PUBLISH_FAILED != 0);
        assert_eq!(failed.count(), 3);
        // Each run needs its own configuration: with the first's, the second diverges.
        let Outcome::Diverged(d) = replay(Some(&first), &rec).unwrap() else {
            panic!("the second run's gain differs");
        };
        assert_eq!(d.run_id, 5_000_000_000);
        rec.configs.retain(|(r, _)| *r == 1_000);
        let e = replay(None, &rec).unwrap_err();
        assert!(
            matches!(
                e,
                ReplayError::NoConfig {
                    run_id: 5_000_000_000
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn a_missing_input_is_named_and_a_foreign_keyframe_refused() {
        let valid = lockstep();
        let mut rec = recorded(&valid);
        rec.sensor.retain(|l| l.value.0.seq != 42);
        let e = replay(None, &rec).unwrap_err();
        assert!(e.to_string().contains("the sensor sample seq 42"), "{e}");
        let mut rec = recorded(&valid);
        rec.telemetry.retain(|t| t.cycle >= 60);
        let kf = rec.keyframes.iter_mut().find(|k| k.cycle == 100).unwrap();
        kf.words = KEYFRAME_WORDS as u32 + 1;
        let e = replay(None, &rec).unwrap_err();
        assert!(matches!(e, ReplayError::Keyframe { cycle: 100, .. }), "{e}");
    }
}
