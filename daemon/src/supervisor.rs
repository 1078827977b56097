//! The daemon's state machine: INIT -> ACTIVE -> FAULT -> INIT.
//!
//! - INIT: no valid sample yet, or recovering; `init_cycles` valid samples in a row -> ACTIVE
//!   (the shell then resets the controller at that sample: bumpless).
//! - ACTIVE -> FAULT: no new sample for `stale_cycles` cycles; `reject_limit` rejected samples in
//!   a row; a non-finite internal value; the e-stop or drive-fault bit; `publish_fail_limit`
//!   command publishes in a row failed.
//! - ACTIVE -> INIT: a new sensor stream (a restarted bridge): the controller starts again at the
//!   new stream's samples.
//! - FAULT -> INIT: a valid sample without e-stop or drive fault, when `auto_recovery` is on.
//!
//! In INIT the command is HOLD, in FAULT it is FAULT, both with zero torque. Pure: the shell
//! tells it what each cycle brought.
//!
//! ```
//! use frictiond::supervisor::{DaemonState, Observation, Supervisor, SupervisorConfig};
//! let mut s = Supervisor::new(SupervisorConfig { stale_cycles: 3, reject_limit: 2, init_cycles: 2, auto_recovery: true });
//! let ok = Observation::Sample { valid: true, status: 0 };
//! s.observe(ok);
//! assert!(s.observe(ok).entered_active);
//! assert_eq!(s.state(), DaemonState::Active);
//! for _ in 0..3 { s.observe(Observation::NoSample); }
//! assert_eq!(s.state(), DaemonState::Fault);
//! ```

use frictiond_contract::{
    FAULT_DRIVE, FAULT_ESTOP, FAULT_NON_FINITE, FAULT_PUBLISH, FAULT_REJECT_LIMIT, FAULT_STALE,
    MODE_FAULT, MODE_HOLD, STATE_ACTIVE, STATE_FAULT, STATE_INIT, STATUS_DRIVE_FAULT, STATUS_ESTOP,
};

/// The daemon state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DaemonState {
    /// Waiting for valid samples, holding.
    Init,
    /// Controlling.
    Active,
    /// Safe stop.
    Fault,
}

impl DaemonState {
    /// The contract code (`STATE_*`).
    pub const fn code(self) -> u32 {
        match self {
            Self::Init => STATE_INIT,
            Self::Active => STATE_ACTIVE,
            Self::Fault => STATE_FAULT,
        }
    }

    /// Command mode outside ACTIVE (`MODE_HOLD` in INIT, `MODE_FAULT` in FAULT).
    pub const fn idle_mode(self) -> u32 {
        match self {
            Self::Fault => MODE_FAULT,
            _ => MODE_HOLD,
        }
    }

    /// Name for logs.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Init => "INIT",
            Self::Active => "ACTIVE",
            Self::Fault => "FAULT",
        }
    }
}

/// The `[safety]` limits the state machine uses.
#[derive(Debug, Clone, Copy)]
pub struct SupervisorConfig {
    /// FAULT after this many cycles without a new sample.
    pub stale_cycles: u32,
    /// FAULT after this many rejected samples in a row.
    pub reject_limit: u32,
    /// Valid samples in a row needed in INIT.
    pub init_cycles: u32,
    /// FAULT -> INIT by itself.
    pub auto_recovery: bool,
}

/// What a cycle brought.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Observation {
    /// A new sample: whether it passed validation, and its status bits.
    Sample {
        /// Passed validation.
        valid: bool,
        /// `STATUS_*` bits.
        status: u32,
    },
    /// No new sample this cycle.
    NoSample,
}

/// What changed this cycle.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Transition {
    /// Entered ACTIVE: reset the controller at this sample.
    pub entered_active: bool,
    /// Entered FAULT.
    pub entered_fault: bool,
    /// The stream just went stale (counted once per episode).
    pub stale_episode: bool,
}

/// The state machine.
#[derive(Debug, Clone)]
pub struct Supervisor {
    cfg: SupervisorConfig,
    state: DaemonState,
    fault_bits: u32,
    valid_run: u32,
    reject_run: u32,
    stale_run: u32,
}

impl Supervisor {
    /// Starts in INIT.
    pub fn new(cfg: SupervisorConfig) -> Self {
        Self {
            cfg,
            state: DaemonState::Init,
            fault_bits: 0,
            valid_run: 0,
            reject_run: 0,
            stale_run: 0,
        }
    }

    /// The current state.
    pub fn state(&self) -> DaemonState {
        self.state
    }

    /// `FAULT_*` bits of the current fault (0 outside FAULT).
    pub fn fault_bits(&self) -> u32 {
        self.fault_bits
    }

    fn enter_fault(&mut self, bits: u32, t: &mut Transition) {
        if self.state != DaemonState::Fault {
            t.entered_fault = true;
            self.fault_bits = 0;
        }
        self.state = DaemonState::Fault;
        self.fault_bits |= bits;
        self.valid_run = 0;
    }

    /// Advances by one cycle.
    pub fn observe(&mut self, obs: Observation) -> Transition {
        let mut t = Transition::default();
        match obs {
            Observation::NoSample => {
                self.stale_run = self.stale_run.saturating_add(1);
                if self.stale_run == self.cfg.stale_cycles {
                    t.stale_episode = true;
                    if self.state == DaemonState::Active {
                        self.enter_fault(FAULT_STALE, &mut t);
                    }
                }
                if self.state == DaemonState::Init && self.stale_run >= self.cfg.stale_cycles {
                    self.valid_run = 0;
                }
            }
            Observation::Sample { valid: false, .. } => {
                self.stale_run = 0;
                self.valid_run = 0;
                self.reject_run = self.reject_run.saturating_add(1);
                if self.reject_run >= self.cfg.reject_limit {
                    self.enter_fault(FAULT_REJECT_LIMIT, &mut t);
                }
            }
            Observation::Sample {
                valid: true,
                status,
            } => {
                self.stale_run = 0;
                self.reject_run = 0;
                let hardware = (if status & STATUS_ESTOP != 0 {
                    FAULT_ESTOP
                } else {
                    0
                }) | (if status & STATUS_DRIVE_FAULT != 0 {
                    FAULT_DRIVE
                } else {
                    0
                });
                if hardware != 0 {
                    self.enter_fault(hardware, &mut t);
                    return t;
                }
                match self.state {
                    DaemonState::Fault if self.cfg.auto_recovery => {
                        self.state = DaemonState::Init;
                        self.fault_bits = 0;
                        self.valid_run = 1;
                    }
                    DaemonState::Fault | DaemonState::Active => {}
                    DaemonState::Init => self.valid_run += 1,
                }
                if self.state == DaemonState::Init && self.valid_run >= self.cfg.init_cycles {
                    self.state = DaemonState::Active;
                    t.entered_active = true;
                }
            }
        }
        t
    }

    /// The stream is known dead at once (lockstep timeout): a stale episode, FAULT from ACTIVE.
    pub fn stream_lost(&mut self) -> Transition {
        let mut t = Transition::default();
        if self.stale_run < self.cfg.stale_cycles {
            t.stale_episode = true;
        }
        self.stale_run = self.stale_run.max(self.cfg.stale_cycles);
        self.valid_run = 0;
        if self.state == DaemonState::Active {
            self.enter_fault(FAULT_STALE, &mut t);
        }
        t
    }

    /// The controller saw a non-finite value.
    pub fn controller_fault(&mut self) -> Transition {
        let mut t = Transition::default();
        self.enter_fault(FAULT_NON_FINITE, &mut t);
        t
    }

    /// `publish_fail_limit` command publishes in a row failed: the bridge gets nothing.
    pub fn publish_fault(&mut self) -> Transition {
        let mut t = Transition::default();
        self.enter_fault(FAULT_PUBLISH, &mut t);
        t
    }

    /// A new sensor stream begins (before its first sample is observed): what was counted of the
    /// old one no longer holds, and ACTIVE returns to INIT so the controller restarts bumplessly
    /// on the new stream. FAULT stays (recovery needs its valid samples, as always).
    pub fn new_stream(&mut self) {
        self.valid_run = 0;
        self.reject_run = 0;
        self.stale_run = 0;
        if self.state == DaemonState::Active {
            self.state = DaemonState::Init;
        }
    }
}

impl crate::snapshot::Snapshot for DaemonState {
    fn save(&self, w: &mut crate::snapshot::Writer) {
        w.word(u64::from(self.code()));
    }
    fn load(
        &mut self,
        r: &mut crate::snapshot::Reader,
    ) -> Result<(), crate::snapshot::SnapshotError> {
        let code = r.word()?;
        *self = [DaemonState::Init, DaemonState::Active, DaemonState::Fault]
            .into_iter()
            .find(|s| u64::from(s.code()) == code)
            .ok_or_else(|| r.invalid("a daemon state"))?;
        Ok(())
    }
}

crate::snapshot!(Supervisor {
    state,
    fault_bits,
    valid_run,
    reject_run,
    stale_run
});

#[cfg(test)]
mod tests {
    use super::*;

    const OK: Observation = Observation::Sample {
        valid: true,
        status: 0,
    };
    const BAD: Observation = Observation::Sample {
        valid: false,
        status: 0,
    };

    fn sup(auto_recovery: bool) -> Supervisor {
        Supervisor::new(SupervisorConfig {
            stale_cycles: 4,
            reject_limit: 3,
            init_cycles: 5,
            auto_recovery,
        })
    }

    fn active(auto: bool) -> Supervisor {
        let mut s = sup(auto);
        for i in 0..5 {
            let t = s.observe(OK);
            assert_eq!(t.entered_active, i == 4);
        }
        s
    }

    #[test]
    fn init_needs_init_cycles_valid_samples_in_a_row() {
        let mut s = sup(true);
        for _ in 0..4 {
            s.observe(OK);
        }
        s.observe(BAD);
        for _ in 0..4 {
            s.observe(OK);
        }
        assert_eq!(
            s.state(),
            DaemonState::Init,
            "the reject restarted the count"
        );
        assert!(s.observe(OK).entered_active);
        assert_eq!(s.state().idle_mode(), MODE_HOLD);
    }

    #[test]
    fn stale_stream_faults_after_stale_cycles_once_per_episode() {
        let mut s = active(true);
        for i in 1..=10 {
            let t = s.observe(Observation::NoSample);
            assert_eq!(t.entered_fault, i == 4, "cycle {i}");
            assert_eq!(t.stale_episode, i == 4);
        }
        assert_eq!(s.fault_bits(), FAULT_STALE);
        assert_eq!(s.state().idle_mode(), MODE_FAULT);
    }

    #[test]
    fn rejects_in_a_row_fault_and_valid_samples_recover() {
        let mut s = active(true);
        s.observe(BAD);
        s.observe(BAD);
        s.observe(OK);
        s.observe(BAD);
        s.observe(BAD);
        assert_eq!(s.state(), DaemonState::Active, "not in a row");
        assert!(s.observe(BAD).entered_fault);
        assert_eq!(s.fault_bits(), FAULT_REJECT_LIMIT);
        s.observe(OK);
        assert_eq!(s.state(), DaemonState::Init, "auto recovery");
        assert_eq!(s.fault_bits(), 0);
        for _ in 0..3 {
            s.observe(OK);
        }
        assert!(
            s.observe(OK).entered_active,
            "init_cycles counted from the first valid"
        );
    }

    #[test]
    fn estop_and_drive_fault_hold_fault_until_cleared() {
        let mut s = active(true);
        let estop = Observation::Sample {
            valid: true,
            status: STATUS_ESTOP,
        };
        assert!(s.observe(estop).entered_fault);
        assert!(!s.observe(estop).entered_fault);
        assert_eq!(s.state(), DaemonState::Fault);
        s.observe(Observation::Sample {
            valid: true,
            status: STATUS_DRIVE_FAULT,
        });
        assert_eq!(s.fault_bits(), FAULT_ESTOP | FAULT_DRIVE);
        s.observe(OK);
        assert_eq!(s.state(), DaemonState::Init);
    }

    #[test]
    fn without_auto_recovery_fault_is_final() {
        let mut s = active(false);
        s.controller_fault();
        assert_eq!(s.fault_bits(), FAULT_NON_FINITE);
        for _ in 0..20 {
            s.observe(OK);
        }
        assert_eq!(s.state(), DaemonState::Fault);
    }

    #[test]
    fn a_lost_stream_faults_at_once_and_counts_one_episode() {
        let mut s = active(true);
        let t = s.stream_lost();
        assert!(t.entered_fault && t.stale_episode);
        assert!(!s.stream_lost().stale_episode);
        assert!(!s.observe(Observation::NoSample).stale_episode);
        assert_eq!(s.fault_bits(), FAULT_STALE);
    }

    #[test]
    fn a_new_stream_restarts_init_and_a_publish_fault_is_a_fault() {
        let mut s = active(true);
        s.new_stream();
        assert_eq!(s.state(), DaemonState::Init);
        for i in 0..5 {
            assert_eq!(s.observe(OK).entered_active, i == 4, "sample {i}");
        }
        assert!(s.publish_fault().entered_fault);
        assert_eq!(s.fault_bits(), FAULT_PUBLISH);
        s.new_stream();
        assert_eq!(
            s.state(),
            DaemonState::Fault,
            "a new stream does not clear a fault"
        );
        s.observe(OK);
        assert_eq!(s.state(), DaemonState::Init);
    }

    #[test]
    fn init_never_faults_on_a_silent_bridge() {
        let mut s = sup(true);
        for _ in 0..100 {
            assert!(!s.observe(Observation::NoSample).entered_fault);
        }
        assert_eq!(s.state(), DaemonState::Init);
    }
}
