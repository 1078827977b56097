//! Names of the contract's codes and bits (docs/CONTRACT.md), for logs, the monitor and
//! recordings. Codes come from another process: an unknown value is named `?N` (a code) or
//! `bitN` (a bit), never trusted.
//!
//! ```
//! use frictiond_contract::names::{degraded_reasons, fault_names, state_name};
//! use frictiond_contract::{FAULT_PUBLISH, FAULT_STALE};
//! assert_eq!(state_name(1), "ACTIVE");
//! assert_eq!(state_name(9), "?9");
//! assert_eq!(degraded_reasons(0b101), ["no_mlock", "no_fifo"]);
//! assert_eq!(fault_names(FAULT_STALE | FAULT_PUBLISH | 1 << 9), ["stale", "publish", "bit9"]);
//! ```

use std::borrow::Cow;

use crate::payloads::{
    COMPENSATION_HYBRID, COMPENSATION_MODEL, COMPENSATION_NONE, COMPENSATION_OBSERVER,
    DEGRADED_NO_FIFO, DEGRADED_NO_MLOCK, DEGRADED_NO_PIN, FAULT_DRIVE, FAULT_ESTOP,
    FAULT_NON_FINITE, FAULT_PUBLISH, FAULT_REJECT_LIMIT, FAULT_STALE, MODE_ACTIVE, MODE_FAULT,
    MODE_HOLD, PACING_FREE, PACING_LOCKED, POLICY_FIFO, POLICY_OTHER, REACTION_GRAVITY,
    REACTION_NONE, REACTION_RECOVERING, REACTION_REFLEX, REACTION_STOP, STATE_ACTIVE, STATE_FAULT,
    STATE_INIT, TIMING_LOCKSTEP, TIMING_PERIOD, TIMING_SAMPLE,
};

fn unknown(code: u32) -> Cow<'static, str> {
    Cow::Owned(format!("?{code}"))
}

/// Daemon state (`STATE_*`).
pub fn state_name(code: u32) -> Cow<'static, str> {
    match code {
        STATE_INIT => "INIT".into(),
        STATE_ACTIVE => "ACTIVE".into(),
        STATE_FAULT => "FAULT".into(),
        c => unknown(c),
    }
}

/// Compensation mode (`COMPENSATION_*`), as on frictiond's command line.
pub fn compensation_name(code: u32) -> Cow<'static, str> {
    match code {
        COMPENSATION_NONE => "none".into(),
        COMPENSATION_MODEL => "model".into(),
        COMPENSATION_OBSERVER => "observer".into(),
        COMPENSATION_HYBRID => "hybrid".into(),
        c => unknown(c),
    }
}

/// Timing mode (`TIMING_*`), as on frictiond's command line.
pub fn timing_name(code: u32) -> Cow<'static, str> {
    match code {
        TIMING_PERIOD => "period".into(),
        TIMING_SAMPLE => "sample".into(),
        TIMING_LOCKSTEP => "lockstep".into(),
        c => unknown(c),
    }
}

/// Pacing (`PACING_*`).
pub fn pacing_name(code: u32) -> Cow<'static, str> {
    match code {
        PACING_FREE => "free".into(),
        PACING_LOCKED => "locked".into(),
        c => unknown(c),
    }
}

/// Collision reaction (`REACTION_*`), as in `collision.reaction`.
pub fn reaction_name(code: u32) -> Cow<'static, str> {
    match code {
        REACTION_NONE => "none".into(),
        REACTION_STOP => "stop".into(),
        REACTION_GRAVITY => "gravity".into(),
        REACTION_REFLEX => "reflex".into(),
        REACTION_RECOVERING => "recovering".into(),
        c => unknown(c),
    }
}

/// Command mode (`MODE_*`).
pub fn mode_name(code: u32) -> Cow<'static, str> {
    match code {
        MODE_HOLD => "HOLD".into(),
        MODE_ACTIVE => "ACTIVE".into(),
        MODE_FAULT => "FAULT".into(),
        c => unknown(c),
    }
}

/// Scheduling policy (`POLICY_*`).
pub fn policy_name(code: u32) -> Cow<'static, str> {
    match code {
        POLICY_OTHER => "SCHED_OTHER".into(),
        POLICY_FIFO => "SCHED_FIFO".into(),
        c => unknown(c),
    }
}

/// Names of the `DEGRADED_*` bits set in `bits`, in bit order; unknown bits as `bitN`.
pub fn degraded_reasons(bits: u32) -> Vec<Cow<'static, str>> {
    bit_names(
        bits,
        &[
            (DEGRADED_NO_MLOCK, "no_mlock"),
            (DEGRADED_NO_PIN, "not_pinned"),
            (DEGRADED_NO_FIFO, "no_fifo"),
        ],
    )
}

/// Names of the `FAULT_*` bits set in `bits`, in bit order; unknown bits as `bitN`.
pub fn fault_names(bits: u32) -> Vec<Cow<'static, str>> {
    bit_names(
        bits,
        &[
            (FAULT_STALE, "stale"),
            (FAULT_REJECT_LIMIT, "reject_limit"),
            (FAULT_NON_FINITE, "non_finite"),
            (FAULT_ESTOP, "estop"),
            (FAULT_DRIVE, "drive"),
            (FAULT_PUBLISH, "publish"),
        ],
    )
}

fn bit_names(bits: u32, known: &[(u32, &'static str)]) -> Vec<Cow<'static, str>> {
    (0..32)
        .map(|i| 1u32 << i)
        .filter(|b| bits & b != 0)
        .map(|b| match known.iter().find(|(k, _)| *k == b) {
            Some((_, n)) => Cow::Borrowed(*n),
            None => Cow::Owned(format!("bit{}", b.trailing_zeros())),
        })
        .collect()
}
