//! Why a sensor sample is rejected: the reasons `LoopStats::rejected` counts, by index
//! (docs/CONTRACT.md, the reject table), and why a setpoint is not taken
//! (`LoopStats::rejected_setpoints`). The rules themselves are frictiond's.
//!
//! ```
//! use frictiond_contract::RejectReason;
//! assert_eq!(RejectReason::NonFinite.index(), 2);
//! assert_eq!(RejectReason::NonFinite.name(), "non_finite");
//! ```

/// Why a sample was rejected; the discriminant indexes `LoopStats::rejected`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[repr(u8)]
pub enum RejectReason {
    /// `abi_version` differs from the contract's `ABI_VERSION`.
    #[error("abi_version differs from the contract's")]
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
    /// `stamp_ns` not after the last accepted one, or its gap disagrees with the gap in `seq`.
    #[error("stamp_ns does not increase or disagrees with seq")]
    StampInconsistent = 5,
    /// A motor moved farther than `robot.speed_max` allows since the last accepted sample.
    #[error("theta_m jumped beyond robot.speed_max")]
    ThetaJump = 6,
    /// A `status` bit the contract does not define.
    #[error("unknown status bits")]
    UnknownStatus = 7,
}

impl RejectReason {
    /// All reasons, in index order.
    pub const ALL: [RejectReason; 8] = [
        RejectReason::AbiVersion,
        RejectReason::JointCount,
        RejectReason::NonFinite,
        RejectReason::OutOfRange,
        RejectReason::SeqNotIncreasing,
        RejectReason::StampInconsistent,
        RejectReason::ThetaJump,
        RejectReason::UnknownStatus,
    ];

    /// Every reason's [`RejectReason::name`], in index order.
    pub const NAMES: &'static [&'static str] = &{
        let mut names = [""; Self::ALL.len()];
        let mut i = 0;
        while i < names.len() {
            names[i] = Self::ALL[i].name();
            i += 1;
        }
        names
    };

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
            RejectReason::StampInconsistent => "stamp_inconsistent",
            RejectReason::ThetaJump => "theta_jump",
            RejectReason::UnknownStatus => "unknown_status",
        }
    }
}

/// Why a setpoint was not taken; the discriminant indexes `LoopStats::rejected_setpoints`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[repr(u8)]
pub enum SetpointReject {
    /// Wrong `abi_version` or `n_joints`.
    #[error("setpoint abi_version or n_joints differs from the configuration")]
    Mismatch = 0,
    /// A NaN or infinite value.
    #[error("setpoint holds a non-finite value")]
    NonFinite = 1,
    /// `seq` not greater than that of the setpoint in use.
    #[error("setpoint seq does not increase")]
    Stale = 2,
    /// The daemon was not ACTIVE: no reference to take it.
    #[error("the daemon was not ACTIVE")]
    Inactive = 3,
    /// The reference is not `trajectory.kind = "setpoint"`: taken, and ignored.
    #[error("trajectory.kind is not setpoint")]
    Unused = 4,
}

impl SetpointReject {
    /// All reasons, in index order.
    pub const ALL: [SetpointReject; 5] = [
        SetpointReject::Mismatch,
        SetpointReject::NonFinite,
        SetpointReject::Stale,
        SetpointReject::Inactive,
        SetpointReject::Unused,
    ];

    /// Every reason's [`SetpointReject::name`], in index order.
    pub const NAMES: &'static [&'static str] = &{
        let mut names = [""; Self::ALL.len()];
        let mut i = 0;
        while i < names.len() {
            names[i] = Self::ALL[i].name();
            i += 1;
        }
        names
    };

    /// Index into `LoopStats::rejected_setpoints`.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Short stable name, used in the monitor and JSON output.
    pub const fn name(self) -> &'static str {
        match self {
            SetpointReject::Mismatch => "mismatch",
            SetpointReject::NonFinite => "non_finite",
            SetpointReject::Stale => "stale",
            SetpointReject::Inactive => "inactive",
            SetpointReject::Unused => "unused",
        }
    }
}
