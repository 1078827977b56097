//! The fault events: what each kind does to the stream, its keys, and their ranges.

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
    pub(super) fn value(self) -> f64 {
        match self {
            Self::Nan => f64::NAN,
            Self::Inf => f64::INFINITY,
            Self::NegInf => f64::NEG_INFINITY,
        }
    }
}

fn default_abi() -> u32 {
    frictiond_contract::ABI_VERSION + 1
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
