//! Validation of an incoming [`SensorSample`] (SPEC section 3): a rejected sample is counted by
//! reason and never used.
//!
//! ```
//! use frictiond_shared::contract::SensorSample;
//! use frictiond_shared::validate::{validate_sample, RejectReason, SampleLimits};
//! let limits = SampleLimits { n_joints: 7, max_abs_theta_m: [10.0; 7], max_abs_tau: [200.0; 7] };
//! let mut s = SensorSample::zeroed();
//! s.n_joints = 7;
//! s.seq = 5;
//! assert_eq!(validate_sample(&s, &limits, Some(4)), Ok(()));
//! assert_eq!(validate_sample(&s, &limits, Some(5)), Err(RejectReason::SeqNotIncreasing));
//! s.tau[3] = f64::NAN;
//! assert_eq!(validate_sample(&s, &limits, None), Err(RejectReason::NonFinite));
//! ```

use crate::contract::{SensorSample, ABI_VERSION, MAX_JOINTS, REJECT_REASONS};

/// Why a sample was rejected; the discriminant indexes `LoopStats::rejected`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[repr(u8)]
pub enum RejectReason {
    /// `abi_version` differs from [`ABI_VERSION`].
    #[error("abi_version differs from {ABI_VERSION}")]
    AbiVersion = 0,
    /// `n_joints` differs from the configuration.
    #[error("n_joints differs from the configuration")]
    JointCount = 1,
    /// A NaN or infinite position or torque.
    #[error("non-finite theta_m or tau")]
    NonFinite = 2,
    /// A position or torque beyond its configured range.
    #[error("theta_m or tau out of range")]
    OutOfRange = 3,
    /// `seq` not greater than the last accepted one.
    #[error("seq does not increase")]
    SeqNotIncreasing = 4,
}

impl RejectReason {
    /// All reasons, in index order.
    pub const ALL: [RejectReason; 5] = [
        RejectReason::AbiVersion,
        RejectReason::JointCount,
        RejectReason::NonFinite,
        RejectReason::OutOfRange,
        RejectReason::SeqNotIncreasing,
    ];

    /// Index into `LoopStats::rejected`.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Short stable name, used in logs, the monitor and JSON output.
    pub const fn name(self) -> &'static str {
        match self {
            RejectReason::AbiVersion => "abi_version",
            RejectReason::JointCount => "joint_count",
            RejectReason::NonFinite => "non_finite",
            RejectReason::OutOfRange => "out_of_range",
            RejectReason::SeqNotIncreasing => "seq_not_increasing",
        }
    }
}

const _: () = assert!(RejectReason::ALL.len() <= REJECT_REASONS);

/// The configured acceptance ranges of a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleLimits {
    /// Joints the configuration expects.
    pub n_joints: u32,
    /// Largest |theta_m| per motor [rad].
    pub max_abs_theta_m: [f64; MAX_JOINTS],
    /// Largest |tau| per joint (the sensor's range) [Nm].
    pub max_abs_tau: [f64; MAX_JOINTS],
}

/// Checks a sample against the configuration; `last_seq` is the seq of the last accepted sample.
/// Checks run in the order of [`RejectReason::ALL`], so the first problem found is reported.
pub fn validate_sample(
    s: &SensorSample,
    limits: &SampleLimits,
    last_seq: Option<u64>,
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
    if last_seq.is_some_and(|last| s.seq <= last) {
        return Err(RejectReason::SeqNotIncreasing);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn limits() -> SampleLimits {
        SampleLimits {
            n_joints: 7,
            max_abs_theta_m: [6.0; MAX_JOINTS],
            max_abs_tau: [150.0; MAX_JOINTS],
        }
    }

    fn good() -> SensorSample {
        let mut s = SensorSample::zeroed();
        s.n_joints = 7;
        s.seq = 10;
        s.theta_m = [0.1, -0.2, 0.3, 1.0, -1.0, 2.0, -2.0];
        s.tau = [10.0, -20.0, 5.0, 1.0, 0.0, -3.0, 149.0];
        s
    }

    #[test]
    fn each_reason_is_detected() {
        let l = limits();
        assert_eq!(validate_sample(&good(), &l, Some(9)), Ok(()));
        type Mutation = fn(&mut SensorSample);
        let cases: [(Mutation, RejectReason); 7] = [
            (|s| s.abi_version = 2, RejectReason::AbiVersion),
            (|s| s.n_joints = 6, RejectReason::JointCount),
            (|s| s.theta_m[6] = f64::INFINITY, RejectReason::NonFinite),
            (|s| s.tau[0] = f64::NAN, RejectReason::NonFinite),
            (|s| s.theta_m[2] = 6.5, RejectReason::OutOfRange),
            (|s| s.tau[1] = -151.0, RejectReason::OutOfRange),
            (|s| s.seq = 9, RejectReason::SeqNotIncreasing),
        ];
        for (i, (mutate, reason)) in cases.iter().enumerate() {
            let mut s = good();
            mutate(&mut s);
            assert_eq!(validate_sample(&s, &l, Some(9)), Err(*reason), "case {i}");
        }
    }

    #[test]
    fn first_sample_has_no_seq_constraint_and_inactive_entries_are_ignored() {
        let mut l = limits();
        l.n_joints = 3;
        let mut s = good();
        s.n_joints = 3;
        s.seq = 0;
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
            seq in any::<u64>(), n in any::<u32>(), abi in any::<u32>(),
        ) {
            let mut s = good();
            s.theta_m = theta; s.tau = tau; s.seq = seq; s.n_joints = n; s.abi_version = abi;
            if validate_sample(&s, &limits(), Some(100)).is_ok() {
                prop_assert!(theta.iter().chain(&tau).all(|v| v.is_finite()));
                prop_assert!(seq > 100 && n == 7 && abi == ABI_VERSION);
            }
        }
    }
}
