//! The command watchdog: which torque the motors get each control period, or whether the
//! brakes lock them (theta_m' = 0 held, the links still swing on the springs).
//!
//! Per period the bridge hands over the command meant for it, or none:
//!
//! - a valid command (abi_version `ABI_VERSION`, the configured n_joints, mode ACTIVE, every active u_m
//!   finite) releases the brakes and applies u_m saturated to +-`robot.tau_max`;
//! - mode HOLD engages the brakes until the next ACTIVE command (no trip);
//! - mode FAULT, or a malformed command (wrong abi_version or n_joints, unknown mode, a NaN or
//!   infinite torque), engages the brakes at once and counts as a trip;
//! - no command: the last applied torque is held (zero-order hold) until `plant.watchdog_periods`
//!   periods in a row went by without a valid one; then the brakes engage (a trip).
//!
//! Before the first ACTIVE command the brakes are engaged (as HOLD). Nothing here reads a command
//! field it has not checked, and nothing panics on a malformed one.
//!
//! ```
//! use frictiond_contract::{TorqueCommand, MODE_ACTIVE, SIM_BRAKED, SIM_WATCHDOG};
//! use frictiond_model::dynamics::V7;
//! use hal_sim::watchdog::Watchdog;
//! let mut w = Watchdog::new(7, V7::repeat(10.0), 2);
//! let mut cmd = TorqueCommand::zeroed();
//! cmd.n_joints = 7;
//! cmd.mode = MODE_ACTIVE;
//! cmd.u_m[0] = 25.0;
//! let out = w.period(Some(&cmd));
//! assert_eq!((out.u_m[0], out.brakes), (10.0, false)); // saturated
//! assert!(!w.period(None).brakes); // held for one period
//! let out = w.period(None); // the second period without a command trips
//! assert!(out.brakes && out.status == SIM_BRAKED | SIM_WATCHDOG);
//! ```

use frictiond_contract::{
    TorqueCommand, ABI_VERSION, APPLIED_NONE, MODE_ACTIVE, MODE_FAULT, MODE_HOLD, SIM_BRAKED,
    SIM_WATCHDOG,
};
use frictiond_model::dynamics::V7;

/// What is wrong with a command that cannot be applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Malformed {
    /// `abi_version` is not [`ABI_VERSION`].
    #[error("abi_version {0} is not {ABI_VERSION}")]
    AbiVersion(u32),
    /// `n_joints` differs from the configuration.
    #[error("n_joints {0} differs from the configuration")]
    JointCount(u32),
    /// `mode` is none of HOLD, ACTIVE, FAULT.
    #[error("unknown mode {0}")]
    Mode(u32),
    /// An active u_m is NaN or infinite.
    #[error("non-finite u_m")]
    NonFinite,
}

/// Why the brakes are engaged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BrakeReason {
    /// Not engaged.
    Released,
    /// No ACTIVE command yet, or mode HOLD.
    Hold,
    /// The watchdog fired: timeout, mode FAULT or a malformed command.
    Tripped,
}

/// The motors' input for one period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// Motor torques, motor coordinates \[Nm\] (0 while braked).
    pub u_m: V7,
    /// Motors locked.
    pub brakes: bool,
    /// `SIM_BRAKED` / `SIM_WATCHDOG` bits.
    pub status: u32,
    /// The command given was malformed.
    pub malformed: Option<Malformed>,
    /// A valid ACTIVE command was applied this period.
    pub applied: bool,
    /// `seq` of the ACTIVE command whose torque acts this period (a held one included),
    /// `APPLIED_NONE` while braked: what the next sample reports as `applied_seq`.
    pub acting_seq: u64,
}

/// The watchdog and torque gate.
#[derive(Debug, Clone)]
pub struct Watchdog {
    n_joints: usize,
    tau_max: V7,
    limit: u32,
    since_valid: u32,
    reason: BrakeReason,
    u_m: V7,
    acting_seq: u64,
    trips: u64,
}

/// Checks a command without trusting any field.
pub fn check(cmd: &TorqueCommand, n_joints: usize) -> Result<u32, Malformed> {
    if cmd.abi_version != ABI_VERSION {
        return Err(Malformed::AbiVersion(cmd.abi_version));
    }
    if cmd.n_joints as usize != n_joints {
        return Err(Malformed::JointCount(cmd.n_joints));
    }
    match cmd.mode {
        MODE_ACTIVE if cmd.u_m.iter().take(n_joints).all(|u| u.is_finite()) => Ok(MODE_ACTIVE),
        MODE_ACTIVE => Err(Malformed::NonFinite),
        MODE_HOLD | MODE_FAULT => Ok(cmd.mode),
        other => Err(Malformed::Mode(other)),
    }
}

impl Watchdog {
    /// A watchdog for `n_joints` motors with torque limits `tau_max` \[Nm\] that brakes after
    /// `limit` periods without a valid command.
    pub fn new(n_joints: usize, tau_max: V7, limit: u32) -> Self {
        Self {
            n_joints,
            tau_max,
            limit: limit.max(1),
            since_valid: 0,
            reason: BrakeReason::Hold,
            u_m: V7::zeros(),
            acting_seq: APPLIED_NONE,
            trips: 0,
        }
    }

    /// Times the watchdog fired.
    pub fn trips(&self) -> u64 {
        self.trips
    }

    /// Decides the input of one period from the command meant for it, if any.
    pub fn period(&mut self, cmd: Option<&TorqueCommand>) -> Output {
        let mut malformed = None;
        let mut applied = false;
        match cmd.map(|c| (c, check(c, self.n_joints))) {
            Some((c, Ok(MODE_ACTIVE))) => {
                self.since_valid = 0;
                self.reason = BrakeReason::Released;
                self.u_m = V7::from_fn(|i, _| {
                    if i < self.n_joints {
                        c.u_m[i].clamp(-self.tau_max[i], self.tau_max[i])
                    } else {
                        0.0
                    }
                });
                self.acting_seq = c.seq;
                applied = true;
            }
            Some((_, Ok(MODE_HOLD))) => {
                self.since_valid = 0;
                if self.reason != BrakeReason::Tripped {
                    self.reason = BrakeReason::Hold;
                }
            }
            Some((_, Ok(_))) => self.trip(),
            Some((_, Err(e))) => {
                malformed = Some(e);
                self.trip();
            }
            None => {
                self.since_valid = self.since_valid.saturating_add(1);
                if self.since_valid >= self.limit && self.reason == BrakeReason::Released {
                    self.trip();
                }
            }
        }
        let brakes = self.reason != BrakeReason::Released;
        if brakes {
            self.u_m = V7::zeros();
            self.acting_seq = APPLIED_NONE;
        }
        let mut status = 0;
        if brakes {
            status |= SIM_BRAKED;
        }
        if self.reason == BrakeReason::Tripped {
            status |= SIM_WATCHDOG;
        }
        Output {
            u_m: self.u_m,
            brakes,
            status,
            malformed,
            applied,
            acting_seq: self.acting_seq,
        }
    }

    fn trip(&mut self) {
        if self.reason != BrakeReason::Tripped {
            self.trips += 1;
        }
        self.reason = BrakeReason::Tripped;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn active(u: f64) -> TorqueCommand {
        let mut c = TorqueCommand::zeroed();
        c.n_joints = 7;
        c.mode = MODE_ACTIVE;
        c.u_m = [u; 7];
        c
    }

    #[test]
    fn brakes_until_the_first_active_command() {
        let mut w = Watchdog::new(7, V7::repeat(100.0), 3);
        assert_eq!(w.period(None).status, SIM_BRAKED);
        assert_eq!(w.period(None).status, SIM_BRAKED);
        let out = w.period(Some(&active(1.0)));
        assert_eq!((out.brakes, out.status, out.applied), (false, 0, true));
        assert_eq!(w.trips(), 0);
    }

    #[test]
    fn trips_after_exactly_n_periods_without_a_valid_command() {
        let mut w = Watchdog::new(7, V7::repeat(100.0), 3);
        w.period(Some(&active(2.0)));
        for _ in 0..2 {
            let out = w.period(None);
            assert!(!out.brakes);
            assert_eq!(out.u_m, V7::repeat(2.0), "zero-order hold");
        }
        let out = w.period(None);
        assert!(out.brakes);
        assert_eq!(out.u_m, V7::zeros());
        assert_eq!(out.status, SIM_BRAKED | SIM_WATCHDOG);
        w.period(None);
        assert_eq!(w.trips(), 1, "one trip per episode");
        assert!(!w.period(Some(&active(1.0))).brakes, "recovers on ACTIVE");
    }

    #[test]
    fn hold_brakes_without_a_trip_and_fault_trips() {
        let mut w = Watchdog::new(7, V7::repeat(100.0), 3);
        w.period(Some(&active(2.0)));
        let mut hold = active(0.0);
        hold.mode = MODE_HOLD;
        assert_eq!(w.period(Some(&hold)).status, SIM_BRAKED);
        assert_eq!(w.trips(), 0);
        let mut fault = hold;
        fault.mode = MODE_FAULT;
        assert_eq!(w.period(Some(&fault)).status, SIM_BRAKED | SIM_WATCHDOG);
        assert_eq!(w.trips(), 1);
    }

    #[test]
    fn malformed_commands_brake_and_are_reported() {
        type Spoil = fn(&mut TorqueCommand);
        let cases: [(Spoil, Malformed); 4] = [
            (
                |c| c.abi_version = ABI_VERSION + 1,
                Malformed::AbiVersion(ABI_VERSION + 1),
            ),
            (|c| c.n_joints = 6, Malformed::JointCount(6)),
            (|c| c.mode = 9, Malformed::Mode(9)),
            (|c| c.u_m[4] = f64::NAN, Malformed::NonFinite),
        ];
        for (spoil, why) in cases {
            let mut w = Watchdog::new(7, V7::repeat(100.0), 3);
            w.period(Some(&active(2.0)));
            let mut c = active(2.0);
            spoil(&mut c);
            let out = w.period(Some(&c));
            assert_eq!(out.malformed, Some(why));
            assert!(out.brakes && out.u_m == V7::zeros());
        }
        // Unused entries are not checked.
        let mut c = active(1.0);
        c.n_joints = 3;
        c.u_m[5] = f64::INFINITY;
        assert_eq!(check(&c, 3), Ok(MODE_ACTIVE));
    }
}
