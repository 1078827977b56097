//! Validation of an incoming [`SensorSample`]: a rejected sample is counted by reason and never
//! used. The checks against the previous sample ([`Last`]) run within one stream only (one
//! publisher, see docs/CONTRACT.md), so a restarted bridge starts afresh, and a rejected sample
//! does not become the reference: one absurd seq, stamp or position costs one sample.
//!
//! ```
//! use frictiond_contract::SensorSample;
//! use frictiond::validate::{validate_sample, Last, SampleLimits};
//! use frictiond_contract::RejectReason;
//! let limits = SampleLimits {
//!     n_joints: 7, max_abs_theta_m: [10.0; 7], max_abs_tau: [200.0; 7],
//!     speed_max: [2.0; 7], period_ns: 1_000_000, stamp_tolerance_ns: 50_000_000,
//! };
//! let mut s = SensorSample::zeroed();
//! s.n_joints = 7;
//! s.seq = 5;
//! s.stamp_ns = 5_000_000;
//! let last = Last::of(&SensorSample { seq: 4, stamp_ns: 4_000_000, ..s });
//! assert_eq!(validate_sample(&s, &limits, Some(&last)), Ok(()));
//! assert_eq!(validate_sample(&s, &limits, Some(&Last::of(&s))), Err(RejectReason::SeqNotIncreasing));
//! s.seq = 1 << 62; // a seq the stamps do not account for
//! assert_eq!(validate_sample(&s, &limits, Some(&last)), Err(RejectReason::StampInconsistent));
//! s.tau[3] = f64::NAN;
//! assert_eq!(validate_sample(&s, &limits, None), Err(RejectReason::NonFinite));
//! ```

use frictiond_contract::{
    RejectReason, SensorSample, ABI_VERSION, MAX_JOINTS, STATUS_BRAKES, STATUS_DRIVE_FAULT,
    STATUS_ESTOP,
};
use frictiond_model::config::Config;

/// The configured acceptance ranges of a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleLimits {
    /// Joints the configuration expects.
    pub n_joints: u32,
    /// Largest |theta_m| per motor [rad].
    pub max_abs_theta_m: [f64; MAX_JOINTS],
    /// Largest |tau| per joint (the sensor's range) [Nm].
    pub max_abs_tau: [f64; MAX_JOINTS],
    /// Motor speed limit per motor (`robot.speed_max`) [rad/s].
    pub speed_max: [f64; MAX_JOINTS],
    /// Control period [ns]: one seq step is one period.
    pub period_ns: u64,
    /// Slack of the seq / stamp agreement for the bridge's jitter (`safety.stamp_tolerance_s`) [ns].
    pub stamp_tolerance_ns: u64,
}

impl SampleLimits {
    /// The limits a configuration sets.
    pub fn of(c: &Config) -> Self {
        Self {
            n_joints: c.robot.joints,
            max_abs_theta_m: c.safety.max_abs_theta_m.0,
            max_abs_tau: c.safety.max_abs_tau.0,
            speed_max: c.robot.speed_max.0,
            period_ns: (1e9 / c.timing.rate_hz).round() as u64,
            stamp_tolerance_ns: (c.safety.stamp_tolerance_s * 1e9) as u64,
        }
    }
}

/// The status bits the contract defines.
pub const KNOWN_STATUS: u32 = STATUS_BRAKES | STATUS_ESTOP | STATUS_DRIVE_FAULT;

/// Slack of the position-jump bound for encoder noise and quantisation [rad].
pub const THETA_JUMP_FLOOR: f64 = 1e-3;

/// Longest time the position-jump bound grows over [s] (after that, only the range check holds).
const THETA_JUMP_HORIZON_S: f64 = 10.0;

/// What the checks need of the last accepted sample of the stream.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Last {
    /// Its seq.
    pub seq: u64,
    /// Its stamp [ns].
    pub stamp_ns: u64,
    /// Its motor positions [rad].
    pub theta_m: [f64; MAX_JOINTS],
}

impl Last {
    /// The reference a sample makes once accepted.
    pub fn of(s: &SensorSample) -> Self {
        Self {
            seq: s.seq,
            stamp_ns: s.stamp_ns,
            theta_m: s.theta_m,
        }
    }
}

/// Checks a sample against the configuration and against `last`, the last accepted sample of
/// the same stream. Checks run in the order of [`RejectReason::ALL`], so the first problem found
/// is reported. Against `last`, with gaps `dseq` and `dstamp` and period T:
///
/// - `seq > last.seq`;
/// - `stamp_ns > last.stamp_ns`, `dseq T <= 2 dstamp + tol` and `dstamp <= 2 dseq T + tol`
///   (the gaps agree within a factor of two plus the jitter slack `tol`: a bridge that fell
///   behind and catches up stamps several samples close together, a late one lags);
/// - `|theta_m - last.theta_m| <= 2 speed_max max(dseq T, dstamp) + THETA_JUMP_FLOOR` per motor.
///
/// All arithmetic is overflow-free for any field values.
pub fn validate_sample(
    s: &SensorSample,
    limits: &SampleLimits,
    last: Option<&Last>,
) -> Result<(), RejectReason> {
    if s.abi_version != ABI_VERSION {
        return Err(RejectReason::AbiVersion);
    }
    if s.n_joints != limits.n_joints {
        return Err(RejectReason::JointCount);
    }
    let n = (limits.n_joints as usize).min(MAX_JOINTS);
    if s.theta_m[..n]
        .iter()
        .chain(&s.tau[..n])
        .any(|v| !v.is_finite())
    {
        return Err(RejectReason::NonFinite);
    }
    let in_range = (0..n).all(|i| {
        s.theta_m[i].abs() <= limits.max_abs_theta_m[i] && s.tau[i].abs() <= limits.max_abs_tau[i]
    });
    if !in_range {
        return Err(RejectReason::OutOfRange);
    }
    if s.status & !KNOWN_STATUS != 0 {
        return Err(RejectReason::UnknownStatus);
    }
    let Some(last) = last else {
        return Ok(());
    };
    if s.seq <= last.seq {
        return Err(RejectReason::SeqNotIncreasing);
    }
    if s.stamp_ns <= last.stamp_ns {
        return Err(RejectReason::StampInconsistent);
    }
    let dseq_ns = u128::from(s.seq - last.seq) * u128::from(limits.period_ns);
    let dstamp = u128::from(s.stamp_ns - last.stamp_ns);
    let tol = u128::from(limits.stamp_tolerance_ns);
    if dseq_ns > 2 * dstamp + tol || dstamp > 2 * dseq_ns + tol {
        return Err(RejectReason::StampInconsistent);
    }
    let dt = (dseq_ns.max(dstamp) as f64 * 1e-9).min(THETA_JUMP_HORIZON_S);
    let moved_ok = (0..n).all(|i| {
        (s.theta_m[i] - last.theta_m[i]).abs() <= 2.0 * limits.speed_max[i] * dt + THETA_JUMP_FLOOR
    });
    if !moved_ok {
        return Err(RejectReason::ThetaJump);
    }
    Ok(())
}

crate::snapshot!(Last {
    seq,
    stamp_ns,
    theta_m
});

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const T: u64 = 1_000_000;

    fn limits() -> SampleLimits {
        SampleLimits {
            n_joints: 7,
            max_abs_theta_m: [6.0; MAX_JOINTS],
            max_abs_tau: [150.0; MAX_JOINTS],
            speed_max: [2.0; MAX_JOINTS],
            period_ns: T,
            stamp_tolerance_ns: 5 * T,
        }
    }

    /// The sample before [`good`] in its stream.
    fn last() -> Last {
        Last {
            seq: 9,
            stamp_ns: 9 * T,
            ..Last::of(&good())
        }
    }

    fn good() -> SensorSample {
        let mut s = SensorSample::zeroed();
        s.n_joints = 7;
        s.seq = 10;
        s.stamp_ns = 10 * T;
        s.theta_m = [0.1, -0.2, 0.3, 1.0, -1.0, 2.0, -2.0];
        s.tau = [10.0, -20.0, 5.0, 1.0, 0.0, -3.0, 149.0];
        s
    }

    #[test]
    fn each_reason_is_detected() {
        let l = limits();
        assert_eq!(validate_sample(&good(), &l, Some(&last())), Ok(()));
        type Mutation = fn(&mut SensorSample);
        let cases: [(Mutation, RejectReason); 15] = [
            (
                |s| s.abi_version = ABI_VERSION - 1,
                RejectReason::AbiVersion,
            ),
            (|s| s.n_joints = 6, RejectReason::JointCount),
            (|s| s.theta_m[6] = f64::INFINITY, RejectReason::NonFinite),
            (|s| s.tau[0] = f64::NAN, RejectReason::NonFinite),
            (|s| s.theta_m[2] = 6.5, RejectReason::OutOfRange),
            (|s| s.tau[1] = -151.0, RejectReason::OutOfRange),
            (|s| s.status = 1 << 3, RejectReason::UnknownStatus),
            (|s| s.seq = 9, RejectReason::SeqNotIncreasing),
            (|s| s.stamp_ns = 9 * T, RejectReason::StampInconsistent),
            (|s| s.stamp_ns = 0, RejectReason::StampInconsistent),
            (|s| s.seq = 1 << 62, RejectReason::StampInconsistent),
            (|s| s.seq = u64::MAX, RejectReason::StampInconsistent),
            (|s| s.stamp_ns = u64::MAX, RejectReason::StampInconsistent),
            (|s| s.stamp_ns = 1 << 63, RejectReason::StampInconsistent),
            // 2 rad/s over 1 ms allows 4 mrad + 1 mrad of noise.
            (|s| s.theta_m[4] += 0.006, RejectReason::ThetaJump),
        ];
        for (i, (mutate, reason)) in cases.iter().enumerate() {
            let mut s = good();
            mutate(&mut s);
            assert_eq!(
                validate_sample(&s, &l, Some(&last())),
                Err(*reason),
                "case {i}"
            );
        }
    }

    #[test]
    fn gaps_that_agree_within_the_tolerance_are_accepted() {
        let l = limits();
        let mut s = good();
        // Ten samples lost: both gaps are ten periods, and the motors had ten periods to move.
        s.seq = 19;
        s.stamp_ns = 19 * T;
        s.theta_m[0] += 0.03;
        assert_eq!(validate_sample(&s, &l, Some(&last())), Ok(()));
        // A burst (a late sample, then an early one) and a late sample are within the slack.
        s = good();
        s.stamp_ns = 9 * T + T / 20;
        assert_eq!(validate_sample(&s, &l, Some(&last())), Ok(()));
        // ...but seq may not run ahead of the stamps beyond the slack.
        s = good();
        s.seq += 10;
        assert_eq!(
            validate_sample(&s, &l, Some(&last())),
            Err(RejectReason::StampInconsistent)
        );
        s = good();
        s.stamp_ns = 9 * T + 6 * T;
        assert_eq!(validate_sample(&s, &l, Some(&last())), Ok(()));
        s.stamp_ns = 9 * T + 8 * T;
        assert_eq!(
            validate_sample(&s, &l, Some(&last())),
            Err(RejectReason::StampInconsistent)
        );
        // The motor bound scales with each motor's speed limit.
        let mut fast = limits();
        fast.speed_max[4] = 4.0;
        s = good();
        s.theta_m[4] += 0.006;
        assert_eq!(validate_sample(&s, &fast, Some(&last())), Ok(()));
    }

    #[test]
    fn first_sample_has_no_seq_constraint_and_inactive_entries_are_ignored() {
        let mut l = limits();
        l.n_joints = 3;
        let mut s = good();
        s.n_joints = 3;
        s.seq = 0;
        s.stamp_ns = 0;
        s.tau[5] = f64::NAN;
        assert_eq!(validate_sample(&s, &l, None), Ok(()));
    }

    #[test]
    fn indices_are_distinct_and_names_stable() {
        for (i, r) in RejectReason::ALL.iter().enumerate() {
            assert_eq!(r.index(), i);
        }
        assert_eq!(RejectReason::SeqNotIncreasing.name(), "seq_not_increasing");
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic_and_non_finite_is_never_accepted(
            theta in prop::array::uniform7(prop::num::f64::ANY),
            tau in prop::array::uniform7(prop::num::f64::ANY),
            seq in any::<u64>(), stamp in any::<u64>(), status in any::<u32>(),
            n in any::<u32>(), abi in any::<u32>(),
        ) {
            let mut s = good();
            s.theta_m = theta; s.tau = tau; s.seq = seq; s.n_joints = n; s.abi_version = abi;
            s.stamp_ns = stamp; s.status = status;
            if validate_sample(&s, &limits(), Some(&last())).is_ok() {
                prop_assert!(theta.iter().chain(&tau).all(|v| v.is_finite()));
                prop_assert!(seq > 9 && n == 7 && abi == ABI_VERSION);
                prop_assert!(stamp > 9 * T && status & !KNOWN_STATUS == 0);
            }
        }
    }
}
