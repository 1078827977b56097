//! Why a sensor sample is rejected: the reasons `LoopStats::rejected` counts, by index
//! (docs/CONTRACT.md, the reject table), and why a setpoint is not taken
//! (`LoopStats::rejected_setpoints`). The rules themselves are frictiond's.
//!
//! ```
//! use frictiond_contract::{RejectReason, SetpointReject};
//! assert_eq!(RejectReason::NonFinite.index(), 2);
//! assert_eq!(RejectReason::NonFinite.name(), "non_finite");
//! assert_eq!(SetpointReject::NAMES[3], "inactive");
//! ```

/// An enum of reasons, each with its index (the discriminant, into a `LoopStats` array) and its
/// short stable name (logs, the monitor, JSON), and `ALL` and `NAMES` in index order.
macro_rules! reasons {
    (
        $(#[$doc:meta])*
        pub enum $t:ident {
            $($(#[doc = $vdoc:literal])* #[error($msg:literal)] $v:ident = $i:literal => $name:literal,)*
        }
    ) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
        #[repr(u8)]
        pub enum $t {
            $($(#[doc = $vdoc])* #[error($msg)] $v = $i,)*
        }

        impl $t {
            /// All reasons, in index order.
            pub const ALL: &'static [$t] = &[$($t::$v),*];

            /// Every reason's name, in index order.
            pub const NAMES: &'static [&'static str] = &[$($name),*];

            /// Index into its `LoopStats` array.
            pub const fn index(self) -> usize {
                self as usize
            }

            /// Short stable name, used in logs, the monitor and JSON output.
            pub const fn name(self) -> &'static str {
                match self {
                    $($t::$v => $name,)*
                }
            }
        }
    };
}

reasons! {
    /// Why a sample was rejected; the discriminant indexes `LoopStats::rejected`.
    pub enum RejectReason {
        /// `abi_version` differs from the contract's `ABI_VERSION`.
        #[error("abi_version differs from the contract's")]
        AbiVersion = 0 => "abi_version",
        /// `n_joints` differs from the configuration.
        #[error("n_joints differs from the configuration")]
        JointCount = 1 => "joint_count",
        /// A NaN or infinite position or torque.
        #[error("non-finite theta_m or tau")]
        NonFinite = 2 => "non_finite",
        /// A position or torque beyond its configured range.
        #[error("theta_m or tau out of range")]
        OutOfRange = 3 => "out_of_range",
        /// `seq` not greater than the last accepted one.
        #[error("seq does not increase")]
        SeqNotIncreasing = 4 => "seq_not_increasing",
        /// `stamp_ns` not after the last accepted one, or its gap disagrees with the gap in `seq`.
        #[error("stamp_ns does not increase or disagrees with seq")]
        StampInconsistent = 5 => "stamp_inconsistent",
        /// A motor moved farther than `robot.speed_max` allows since the last accepted sample.
        #[error("theta_m jumped beyond robot.speed_max")]
        ThetaJump = 6 => "theta_jump",
        /// A `status` bit the contract does not define.
        #[error("unknown status bits")]
        UnknownStatus = 7 => "unknown_status",
    }
}

reasons! {
    /// Why a setpoint was not taken; the discriminant indexes `LoopStats::rejected_setpoints`.
    pub enum SetpointReject {
        /// Wrong `abi_version` or `n_joints`.
        #[error("setpoint abi_version or n_joints differs from the configuration")]
        Mismatch = 0 => "mismatch",
        /// A NaN or infinite value.
        #[error("setpoint holds a non-finite value")]
        NonFinite = 1 => "non_finite",
        /// `seq` not greater than that of the setpoint in use.
        #[error("setpoint seq does not increase")]
        Stale = 2 => "stale",
        /// The daemon was not ACTIVE: no reference to take it.
        #[error("the daemon was not ACTIVE")]
        Inactive = 3 => "inactive",
        /// The reference is not `trajectory.kind = "setpoint"`: taken, and ignored.
        #[error("trajectory.kind is not setpoint")]
        Unused = 4 => "unused",
    }
}

reasons! {
    /// Why a load (a payload on the tip) was not taken; the discriminant indexes
    /// `LoopStats::rejected_loads`.
    pub enum LoadReject {
        /// Wrong `abi_version` or `n_joints`.
        #[error("load abi_version or n_joints differs from the configuration")]
        Mismatch = 0 => "mismatch",
        /// Not a physical body: non-finite, negative mass, or an inertia no body has.
        #[error("load is not a physical body")]
        NotPhysical = 1 => "not_physical",
        /// `seq` not greater than that of the load in force.
        #[error("load seq does not increase")]
        Stale = 2 => "stale",
        /// With it, the gravity Lipschitz bound alpha would break condition (38).
        #[error("load too heavy for the gains: condition (38) would fail")]
        TooHeavy = 3 => "too_heavy",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_are_positions_and_names_are_distinct() {
        for (i, r) in RejectReason::ALL.iter().enumerate() {
            assert_eq!((r.index(), r.name()), (i, RejectReason::NAMES[i]));
        }
        for (i, r) in SetpointReject::ALL.iter().enumerate() {
            assert_eq!((r.index(), r.name()), (i, SetpointReject::NAMES[i]));
        }
        let mut names = RejectReason::NAMES.to_vec();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), RejectReason::NAMES.len());
    }
}
