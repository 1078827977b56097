//! Fault injection: time-stamped events that corrupt, withhold or reorder the outgoing sensor
//! stream, as a pure transform of the samples (the plant and the ground truth are untouched).
//!
//! Times are seconds of simulated time since the start (cycle c is at t = c / rate, in lockstep
//! and in real time alike; the sample taken in cycle 0 has seq 1), so a scenario replays
//! identically. They refer to the cycle that publishes, after any `plant.delay_samples`. An event with a duration
//! acts on the cycles with `at <= t < at + duration`; duration 0 means exactly one cycle.
//!
//! | kind | keys | effect on the stream |
//! |---|---|---|
//! | `freeze` | at, duration | nothing is published; afterwards seq resumes with a gap (lost samples) |
//! | `drop` | at, duration, fraction | each sample is lost with probability `fraction` (seeded) |
//! | `delay-spike` | at, duration | samples are held back, then released together, in order and late |
//! | `non-finite` | at, duration, field (`theta-m` / `tau`), joint (1-based, all if absent), value (`nan`, `inf`, `-inf`) | the field reads NaN / Inf |
//! | `seq-jump` | at, by | seq jumps by `by` (may be negative) from then on |
//! | `seq-repeat` | at | one sample repeats the previous seq |
//! | `estop` | at, duration | status bit 1 (e-stop pressed) |
//! | `drive-fault` | at, duration | status bit 2 (drive fault) |
//! | `abi-version` | at, duration, value (default ABI_VERSION + 1) | abi_version is wrong |
//!
//! A scenario file is TOML with one `[[fault]]` table per event; on the command line
//! `--inject KIND@AT[+DURATION][,KEY=VALUE...]` gives one event with the same keys.
//!
//! ```
//! use frictiond_shared::contract::SensorSample;
//! use hal_sim::faults::{parse_inject, parse_scenario, Injector};
//! let faults = parse_scenario("[[fault]]\nkind = \"freeze\"\nat = 0.001\nduration = 0.002\n", 7).unwrap();
//! assert_eq!(faults, vec![parse_inject("freeze@0.001+0.002", 7).unwrap()]);
//! let mut inj = Injector::new(&faults, 1000.0, 1);
//! let mut out = Vec::with_capacity(inj.burst_capacity());
//! let mut published = Vec::new();
//! for c in 0..5u64 {
//!     let mut s = SensorSample::zeroed();
//!     s.seq = c + 1;
//!     inj.apply(c, Some(s), &mut out);
//!     published.extend(out.iter().map(|s| s.seq));
//! }
//! assert_eq!(published, [1, 4, 5]); // cycles 1 and 2 frozen
//! ```

use std::collections::VecDeque;

use frictiond_shared::contract::{SensorSample, MAX_JOINTS, STATUS_DRIVE_FAULT, STATUS_ESTOP};
use rand_xoshiro::rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::Deserialize;

/// A field of the sample that a `non-finite` event corrupts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Field {
    /// Motor positions.
    ThetaM,
    /// Joint torques.
    Tau,
}

/// The value a `non-finite` event writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
pub enum NonFiniteValue {
    /// NaN.
    #[default]
    #[serde(rename = "nan")]
    Nan,
    /// +Inf.
    #[serde(rename = "inf")]
    Inf,
    /// -Inf.
    #[serde(rename = "-inf")]
    NegInf,
}

impl NonFiniteValue {
    fn value(self) -> f64 {
        match self {
            Self::Nan => f64::NAN,
            Self::Inf => f64::INFINITY,
            Self::NegInf => f64::NEG_INFINITY,
        }
    }
}

fn default_abi() -> u32 {
    frictiond_shared::contract::ABI_VERSION + 1
}

/// One time-stamped fault event (times in seconds of simulated time).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Fault {
    /// Publish nothing for `duration`.
    Freeze {
        /// Start \[s\].
        at: f64,
        /// Length \[s\].
        duration: f64,
    },
    /// Lose each sample with probability `fraction`.
    Drop {
        /// Start \[s\].
        at: f64,
        /// Length \[s\].
        duration: f64,
        /// Probability in [0, 1].
        fraction: f64,
    },
    /// Hold samples back for `duration`, then release them together.
    DelaySpike {
        /// Start \[s\].
        at: f64,
        /// Length \[s\].
        duration: f64,
    },
    /// Write NaN or Inf into a field.
    NonFinite {
        /// Start \[s\].
        at: f64,
        /// Length \[s\]; 0: one sample.
        #[serde(default)]
        duration: f64,
        /// The field.
        field: Field,
        /// Joint, 1-based; all active joints when absent.
        #[serde(default)]
        joint: Option<usize>,
        /// The value.
        #[serde(default)]
        value: NonFiniteValue,
    },
    /// Jump seq by `by` from then on.
    SeqJump {
        /// When \[s\].
        at: f64,
        /// Offset added to every later seq.
        by: i64,
    },
    /// One sample carries the previous seq again.
    SeqRepeat {
        /// When \[s\].
        at: f64,
    },
    /// Set the e-stop status bit.
    Estop {
        /// Start \[s\].
        at: f64,
        /// Length \[s\]; 0: one sample.
        #[serde(default)]
        duration: f64,
    },
    /// Set the drive-fault status bit.
    DriveFault {
        /// Start \[s\].
        at: f64,
        /// Length \[s\]; 0: one sample.
        #[serde(default)]
        duration: f64,
    },
    /// Write a wrong abi_version.
    AbiVersion {
        /// Start \[s\].
        at: f64,
        /// Length \[s\]; 0: one sample.
        #[serde(default)]
        duration: f64,
        /// The version written.
        #[serde(default = "default_abi")]
        value: u32,
    },
}

impl Fault {
    /// Start and length \[s\].
    pub fn window(&self) -> (f64, f64) {
        match *self {
            Fault::Freeze { at, duration }
            | Fault::Drop { at, duration, .. }
            | Fault::DelaySpike { at, duration }
            | Fault::NonFinite { at, duration, .. }
            | Fault::Estop { at, duration }
            | Fault::DriveFault { at, duration }
            | Fault::AbiVersion { at, duration, .. } => (at, duration),
            Fault::SeqJump { at, .. } | Fault::SeqRepeat { at } => (at, 0.0),
        }
    }

    /// Checks the values; the error names the key of the event.
    pub fn validate(&self, n_joints: usize) -> Result<(), InvalidValue> {
        let invalid = |key, message| Err(InvalidValue { key, message });
        let (at, duration) = self.window();
        if !(at.is_finite() && at >= 0.0) {
            return invalid("at", format!("must be a finite time >= 0 [s], got {at}"));
        }
        if !(duration.is_finite() && duration >= 0.0) {
            return invalid(
                "duration",
                format!("must be a finite time >= 0 [s], got {duration}"),
            );
        }
        match *self {
            Fault::Drop { fraction, .. } if !(0.0..=1.0).contains(&fraction) => invalid(
                "fraction",
                format!("must be a probability in [0, 1], got {fraction}"),
            ),
            Fault::NonFinite { joint: Some(j), .. } if j == 0 || j > n_joints => invalid(
                "joint",
                format!("must be a joint number in 1..={n_joints}, got {j}"),
            ),
            Fault::SeqJump { by: 0, .. } => invalid("by", "must not be 0".into()),
            _ => Ok(()),
        }
    }
}

/// A value of an event out of its range.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct InvalidValue {
    /// The event's key.
    pub key: &'static str,
    /// The rule and the value.
    pub message: String,
}

/// Why a scenario or an `--inject` event could not be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct FaultError {
    /// Where: `fault[i]` (scenario) or the `--inject` text, with the key when known.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

fn from_value(value: toml::Value, key: &str, n_joints: usize) -> Result<Fault, FaultError> {
    let fault = Fault::deserialize(value).map_err(|e| FaultError {
        key: key.into(),
        message: e.message().trim().to_string(),
    })?;
    fault.validate(n_joints).map_err(|e| FaultError {
        key: format!("{key}.{}", e.key),
        message: e.message,
    })?;
    Ok(fault)
}

/// Parses a scenario file: `[[fault]]` tables, nothing else.
pub fn parse_scenario(text: &str, n_joints: usize) -> Result<Vec<Fault>, FaultError> {
    let mut table: toml::Table = toml::from_str(text).map_err(|e| FaultError {
        key: "(file)".into(),
        message: e.message().trim().to_string(),
    })?;
    let faults = table.remove("fault");
    if let Some(key) = table.keys().next() {
        return Err(FaultError {
            key: key.clone(),
            message: "unknown key; a scenario holds only [[fault]] tables".into(),
        });
    }
    let Some(faults) = faults else {
        return Ok(Vec::new());
    };
    let toml::Value::Array(items) = faults else {
        return Err(FaultError {
            key: "fault".into(),
            message: "must be an array of tables ([[fault]])".into(),
        });
    };
    items
        .into_iter()
        .enumerate()
        .map(|(i, v)| from_value(v, &format!("fault[{i}]"), n_joints))
        .collect()
}

/// Parses `KIND@AT[+DURATION][,KEY=VALUE...]`, e.g. `drop@1+2,fraction=0.1` or
/// `non-finite@0.5,field=tau,joint=3,value=inf`. Values that read as TOML numbers are numbers.
pub fn parse_inject(spec: &str, n_joints: usize) -> Result<Fault, FaultError> {
    let err = |message: String| FaultError {
        key: format!("--inject {spec}"),
        message,
    };
    let mut parts = spec.split(',');
    let head = parts.next().unwrap_or_default();
    let (kind, when) = head
        .split_once('@')
        .ok_or_else(|| err("expected KIND@AT[+DURATION][,KEY=VALUE...]".into()))?;
    let (at, duration) = match when.split_once('+') {
        Some((a, d)) => (a, Some(d)),
        None => (when, None),
    };
    let number = |s: &str, what: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| err(format!("{what} must be a number of seconds, got {s:?}")))
    };
    let mut table = toml::Table::new();
    table.insert("kind".into(), toml::Value::String(kind.trim().into()));
    table.insert("at".into(), toml::Value::Float(number(at, "AT")?));
    if let Some(d) = duration {
        table.insert(
            "duration".into(),
            toml::Value::Float(number(d, "DURATION")?),
        );
    }
    for part in parts {
        let (k, v) = part
            .split_once('=')
            .ok_or_else(|| err(format!("expected KEY=VALUE, got {part:?}")))?;
        let v = v.trim();
        let value = match (v.parse::<i64>(), v.parse::<f64>()) {
            (Ok(i), _) => toml::Value::Integer(i),
            (_, Ok(f)) if !v.contains("inf") && !v.contains("nan") => toml::Value::Float(f),
            _ => toml::Value::String(v.into()),
        };
        table.insert(k.trim().into(), value);
    }
    from_value(
        toml::Value::Table(table),
        &format!("--inject {spec}"),
        n_joints,
    )
}

/// A fault with its window in cycles [start, end).
#[derive(Debug, Clone)]
struct Scheduled {
    fault: Fault,
    start: u64,
    end: u64,
}

impl Scheduled {
    fn active(&self, cycle: u64) -> bool {
        (self.start..self.end).contains(&cycle)
    }
}

/// Applies a scenario to the outgoing stream, cycle by cycle.
#[derive(Debug, Clone)]
pub struct Injector {
    faults: Vec<Scheduled>,
    rng: Xoshiro256PlusPlus,
    seq_offset: i64,
    last_seq: Option<u64>,
    held: VecDeque<SensorSample>,
    affected: u64,
    events: u64,
}

/// Stream of the drop decisions, kept apart from the sensor noise so that injecting faults does
/// not change the noise of the samples that get through.
const DROP_STREAM: u64 = 0x6661_756c_7473_2121;

impl Injector {
    /// An injector for `faults` at control rate `rate_hz`; drop decisions are seeded by `seed`.
    pub fn new(faults: &[Fault], rate_hz: f64, seed: u64) -> Self {
        let to_cycle = |t: f64| (t * rate_hz - 1e-9).ceil().max(0.0) as u64;
        let faults: Vec<Scheduled> = faults
            .iter()
            .map(|f| {
                let (at, duration) = f.window();
                let start = to_cycle(at);
                Scheduled {
                    fault: f.clone(),
                    start,
                    end: to_cycle(at + duration).max(start + 1),
                }
            })
            .collect();
        let hold = faults
            .iter()
            .filter(|s| matches!(s.fault, Fault::DelaySpike { .. }))
            .map(|s| s.end - s.start)
            .sum::<u64>() as usize;
        Self {
            faults,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed ^ DROP_STREAM),
            seq_offset: 0,
            last_seq: None,
            held: VecDeque::with_capacity(hold + 1),
            affected: 0,
            events: 0,
        }
    }

    /// Most samples [`Injector::apply`] can release in one cycle: size the output buffer with it.
    pub fn burst_capacity(&self) -> usize {
        self.held.capacity() + 1
    }

    /// Samples changed, lost or delayed so far.
    pub fn affected(&self) -> u64 {
        self.affected
    }

    /// Fault events that have started so far.
    pub fn events(&self) -> u64 {
        self.events
    }

    /// Whether an event is acting at `cycle` (or samples are still held back).
    pub fn active(&self, cycle: u64) -> bool {
        !self.held.is_empty() || self.faults.iter().any(|s| s.active(cycle))
    }

    /// Transforms the sample of `cycle` (if the transport delivered one) and puts what is
    /// published this cycle, in order, into `out` (cleared first). Does not allocate when `out`
    /// has [`Injector::burst_capacity`].
    pub fn apply(&mut self, cycle: u64, sample: Option<SensorSample>, out: &mut Vec<SensorSample>) {
        out.clear();
        let mut lose = false;
        let mut hold = false;
        let mut touched = false;
        let mut repeat = false;
        let mut s = sample;
        for sch in &self.faults {
            if cycle == sch.start {
                self.events += 1;
                if let Fault::SeqJump { by, .. } = sch.fault {
                    self.seq_offset = self.seq_offset.saturating_add(by);
                }
            }
            if !sch.active(cycle) {
                continue;
            }
            let Some(s) = s.as_mut() else { continue };
            match sch.fault {
                Fault::Freeze { .. } => lose = true,
                Fault::Drop { fraction, .. } => {
                    let u = (self.rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                    lose |= u < fraction;
                }
                Fault::DelaySpike { .. } => hold = true,
                Fault::NonFinite {
                    field,
                    joint,
                    value,
                    ..
                } => {
                    let n = (s.n_joints as usize).min(MAX_JOINTS);
                    let target = match field {
                        Field::ThetaM => &mut s.theta_m,
                        Field::Tau => &mut s.tau,
                    };
                    let range = joint.map_or(0..n, |j| j - 1..j);
                    for x in &mut target[range] {
                        *x = value.value();
                    }
                }
                Fault::SeqJump { .. } => {}
                Fault::SeqRepeat { .. } => repeat = true,
                Fault::Estop { .. } => s.status |= STATUS_ESTOP,
                Fault::DriveFault { .. } => s.status |= STATUS_DRIVE_FAULT,
                Fault::AbiVersion { value, .. } => s.abi_version = value,
            }
            touched = true;
        }
        if !hold {
            out.extend(self.held.drain(..));
        }
        let Some(mut s) = s else { return };
        s.seq = s.seq.wrapping_add_signed(self.seq_offset);
        if self.seq_offset != 0 {
            touched = true;
        }
        if repeat {
            s.seq = self.last_seq.unwrap_or(s.seq);
        }
        if touched {
            self.affected += 1;
        }
        if lose {
            return;
        }
        if hold {
            self.held.push_back(s);
        } else {
            self.last_seq = Some(s.seq);
            out.push(s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(faults: &[Fault], cycles: u64) -> Vec<Vec<SensorSample>> {
        let mut inj = Injector::new(faults, 1000.0, 3);
        let mut out = Vec::with_capacity(inj.burst_capacity());
        (0..cycles)
            .map(|c| {
                let mut s = SensorSample::zeroed();
                s.n_joints = 7;
                s.seq = c + 1;
                inj.apply(c, Some(s), &mut out);
                out.clone()
            })
            .collect()
    }

    fn seqs(cycles: &[Vec<SensorSample>]) -> Vec<u64> {
        cycles.iter().flatten().map(|s| s.seq).collect()
    }

    #[test]
    fn scenario_and_inject_spell_the_same_events() {
        let text = r#"
            [[fault]]
            kind = "drop"
            at = 1
            duration = 2.5
            fraction = 0.25

            [[fault]]
            kind = "non-finite"
            at = 0.5
            field = "tau"
            joint = 3
            value = "-inf"

            [[fault]]
            kind = "seq-jump"
            at = 4
            by = -10
        "#;
        let from_file = parse_scenario(text, 7).unwrap();
        let inline: Vec<Fault> = [
            "drop@1+2.5,fraction=0.25",
            "non-finite@0.5,field=tau,joint=3,value=-inf",
            "seq-jump@4,by=-10",
        ]
        .iter()
        .map(|s| parse_inject(s, 7).unwrap())
        .collect();
        assert_eq!(from_file, inline);
    }

    #[test]
    fn bad_events_name_the_key() {
        let e = parse_scenario(
            "[[fault]]\nkind = \"drop\"\nat = 1\nduration = 1\nfraction = 2\n",
            7,
        )
        .unwrap_err();
        assert_eq!(e.key, "fault[0].fraction");
        let e = parse_scenario("[[fault]]\nkind = \"freeze\"\nat = 1\n", 7).unwrap_err();
        assert!(e.key == "fault[0]" && e.message.contains("duration"), "{e}");
        let e = parse_scenario(
            "[[fault]]\nkind = \"freeze\"\nat = 1\nduration = 1\nlength = 2\n",
            7,
        )
        .unwrap_err();
        assert!(e.message.contains("length"), "{e}");
        let e = parse_scenario("[[fault]]\nkind = \"melt\"\nat = 1\n", 7).unwrap_err();
        assert!(e.message.contains("melt"), "{e}");
        assert_eq!(parse_scenario("faults = 1", 7).unwrap_err().key, "faults");
        let e = parse_inject("non-finite@1,field=tau,joint=8", 7).unwrap_err();
        assert!(e.key.ends_with(".joint"), "{e}");
        assert!(parse_inject("freeze", 7).is_err());
        assert!(parse_inject("seq-jump@1,by=0", 7).is_err());
        assert!(parse_inject("estop@-1", 7).is_err());
    }

    #[test]
    fn freeze_leaves_a_seq_gap() {
        let out = run(&[parse_inject("freeze@0.003+0.002", 7).unwrap()], 8);
        assert_eq!(seqs(&out), [1, 2, 3, 6, 7, 8]);
    }

    #[test]
    fn drop_loses_about_the_fraction_reproducibly() {
        let f = [parse_inject("drop@0+1,fraction=0.3", 7).unwrap()];
        let a = seqs(&run(&f, 1000));
        assert_eq!(a, seqs(&run(&f, 1000)));
        let lost = 1000 - a.len();
        assert!((220..380).contains(&lost), "{lost}");
    }

    #[test]
    fn delay_spike_releases_held_samples_in_order_in_one_burst() {
        let out = run(&[parse_inject("delay-spike@0.002+0.003", 7).unwrap()], 7);
        let sizes: Vec<usize> = out.iter().map(Vec::len).collect();
        assert_eq!(sizes, [1, 1, 0, 0, 0, 4, 1]);
        assert_eq!(seqs(&out), [1, 2, 3, 4, 5, 6, 7]);
    }

    #[test]
    fn field_status_and_abi_faults_corrupt_only_their_window() {
        let f = [
            parse_inject("non-finite@0.001,field=theta-m,joint=2,value=inf", 7).unwrap(),
            parse_inject("non-finite@0.002+0.002,field=tau", 7).unwrap(),
            parse_inject("estop@0.001+0.001", 7).unwrap(),
            parse_inject("drive-fault@0.003", 7).unwrap(),
            parse_inject("abi-version@0.004", 7).unwrap(),
        ];
        let out: Vec<SensorSample> = run(&f, 6).into_iter().flatten().collect();
        assert!(out[1].theta_m[1].is_infinite() && out[1].theta_m[0] == 0.0);
        assert!(out[2].tau.iter().all(|x| x.is_nan()) && out[3].tau[6].is_nan());
        assert!(out[4].tau[0] == 0.0);
        assert_eq!(
            out.iter().map(|s| s.status).collect::<Vec<_>>(),
            [0, 2, 0, 4, 0, 0]
        );
        let abi = frictiond_shared::contract::ABI_VERSION;
        assert_eq!(out[4].abi_version, abi + 1);
        assert_eq!(out[5].abi_version, abi);
    }

    #[test]
    fn seq_jump_and_repeat() {
        let f = [
            parse_inject("seq-jump@0.002,by=100", 7).unwrap(),
            parse_inject("seq-repeat@0.004", 7).unwrap(),
        ];
        assert_eq!(seqs(&run(&f, 6)), [1, 2, 103, 104, 104, 106]);
    }

    #[test]
    fn no_faults_is_the_identity() {
        let out = run(&[], 5);
        assert_eq!(seqs(&out), [1, 2, 3, 4, 5]);
        let inj = Injector::new(&[], 1000.0, 1);
        assert!(!inj.active(0));
    }
}
