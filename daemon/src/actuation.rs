//! Which torque acted over a sample interval: the commands frictiond sent, looked up by the
//! `SensorSample::applied_seq` the bridge reports (docs/CONTRACT.md, "Actuation").
//!
//! The observer (eqs. (5)-(7)) and the energy monitor (eq. (19)) integrate the motor equation
//! over the interval between two samples, so they need the torque that acted then. In lockstep
//! that is the command answering the previous sample; a real-time bridge or drive applies a
//! command from its next cycle on, one period later, and pairing the interval with the newest
//! command would turn every torque step into a false friction spike of about
//! (1 - e^{-L T}) x the step. The bridge names the command it applied, and the history of the
//! last [`DEPTH`] commands answers with exactly the torque sent. When frictiond did not see the
//! samples before (a period-mode grid that skipped one), the sample closes several intervals;
//! each earlier one gets the command that was newest then, at the bridge's lag
//! ([`CommandHistory::acting_over`]).
//!
//! ```
//! use frictiond::actuation::{Acted, CommandHistory};
//! use frictiond_contract::APPLIED_NONE;
//! use frictiond_model::dynamics::V7;
//! let rest = Acted { u_m: V7::repeat(1.0), ..Acted::zero() };
//! let mut h = CommandHistory::new(rest);
//! h.record(7, &Acted { u_m: V7::repeat(20.0), ..Acted::zero() });
//! h.record(8, &Acted { u_m: V7::repeat(21.0), ..Acted::zero() });
//! assert_eq!(h.acting(7).u_m[0], 20.0); // applied one period late
//! assert_eq!(h.acting(APPLIED_NONE).u_m[0], 1.0); // braked: the rest torque
//! ```

use frictiond_contract::APPLIED_NONE;
use frictiond_model::dynamics::V7;

/// Commands remembered: a bridge may apply a command up to this many samples after the one it
/// answered.
pub const DEPTH: usize = 8;

/// Sample intervals one sample may close for [`CommandHistory::acting_over`].
pub const MAX_GAP: u64 = 64;

/// The torque of one command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Acted {
    /// Motor torque sent, after scaling and saturation [Nm], eq. (8).
    pub u_m: V7,
    /// The friction compensation in it, rho tau_f_hat (or the model friction) [Nm].
    pub compensation: V7,
    /// The hybrid feedforward of that cycle, unscaled (hybrid.rs): the friction the identified
    /// model expected over the interval [Nm].
    pub feedforward: V7,
}

impl Acted {
    /// No torque at all.
    pub fn zero() -> Self {
        Self {
            u_m: V7::zeros(),
            compensation: V7::zeros(),
            feedforward: V7::zeros(),
        }
    }
}

/// The last [`DEPTH`] commands sent, by seq; fixed size, no allocation.
#[derive(Debug, Clone)]
pub struct CommandHistory {
    seqs: [u64; DEPTH],
    acted: [Acted; DEPTH],
    next: usize,
    rest: Acted,
    unmatched: u64,
}

impl CommandHistory {
    /// An empty history; `rest` is the torque taken for an interval without an ACTIVE command.
    pub fn new(rest: Acted) -> Self {
        Self {
            seqs: [APPLIED_NONE; DEPTH],
            acted: [rest; DEPTH],
            next: 0,
            rest,
            unmatched: 0,
        }
    }

    /// Forgets every command (a new stream may count the same seqs again) and sets the rest
    /// torque: what held the motors before the first command, taken as balanced, not friction.
    pub fn reset(&mut self, rest: Acted) {
        self.seqs = [APPLIED_NONE; DEPTH];
        self.rest = rest;
        self.next = 0;
    }

    /// Remembers the command answering sample `seq`.
    pub fn record(&mut self, seq: u64, acted: &Acted) {
        self.seqs[self.next] = seq;
        self.acted[self.next] = *acted;
        self.next = (self.next + 1) % DEPTH;
    }

    /// The torque that acted when the bridge reports `applied_seq`: the rest torque for
    /// `APPLIED_NONE`, the command sent for that seq, or (a seq not among the last [`DEPTH`],
    /// counted in [`Self::unmatched`]) the newest command sent.
    pub fn acting(&mut self, applied_seq: u64) -> Acted {
        if applied_seq == APPLIED_NONE {
            return self.rest;
        }
        if let Some(i) = self.seqs.iter().position(|&s| s == applied_seq) {
            return self.acted[i];
        }
        self.unmatched += 1;
        let newest = (self.next + DEPTH - 1) % DEPTH;
        if self.seqs[newest] == APPLIED_NONE {
            self.rest
        } else {
            self.acted[newest]
        }
    }

    /// The mean torque over the `n` sample intervals the sample `seq` closes (`n` > 1 when
    /// frictiond did not see the samples in between), when the bridge reports `applied_seq` for
    /// the last of them. Before that the bridge applied, with the same lag seq - applied_seq,
    /// the newest command frictiond had sent by then.
    pub fn acting_over(&mut self, seq: u64, applied_seq: u64, n: u64) -> Acted {
        if n <= 1 || applied_seq == APPLIED_NONE {
            return self.acting(applied_seq);
        }
        // Longer gaps end in a stale FAULT; the cap bounds the cycle's work on any input.
        let n = n.min(MAX_GAP);
        let mut sum = self.acting(applied_seq);
        let lag = seq.saturating_sub(applied_seq);
        for j in 1..n {
            let a = self.newest_up_to((seq - j.min(seq)).saturating_sub(lag));
            sum.u_m += a.u_m;
            sum.compensation += a.compensation;
            sum.feedforward += a.feedforward;
        }
        let n = n as f64;
        Acted {
            u_m: sum.u_m / n,
            compensation: sum.compensation / n,
            feedforward: sum.feedforward / n,
        }
    }

    /// The newest command sent for a seq <= `seq`: the rest torque before the first command,
    /// the oldest remembered when `seq` is older than them all.
    fn newest_up_to(&self, seq: u64) -> Acted {
        let remembered = || {
            self.seqs
                .iter()
                .enumerate()
                .filter(|(_, &s)| s != APPLIED_NONE)
        };
        match remembered()
            .filter(|(_, &s)| s <= seq)
            .max_by_key(|(_, &s)| s)
        {
            Some((i, _)) => self.acted[i],
            None if remembered().count() < DEPTH => self.rest,
            None => remembered()
                .min_by_key(|(_, &s)| s)
                .map_or(self.rest, |(i, _)| self.acted[i]),
        }
    }

    /// Reported `applied_seq`s that named no remembered command, since start.
    pub fn unmatched(&self) -> u64 {
        self.unmatched
    }
}

crate::snapshot!(Acted {
    u_m,
    compensation,
    feedforward
});
crate::snapshot!(CommandHistory { seqs, acted, next, rest, unmatched }
    check |h| h.next < DEPTH, "a history position below DEPTH");

#[cfg(test)]
mod tests {
    use super::*;

    fn torque(u: f64) -> V7 {
        V7::repeat(u)
    }

    /// A command of `u` with compensation `c`, of which `c` is feedforward.
    fn acted(u: f64, c: f64) -> Acted {
        Acted {
            u_m: torque(u),
            compensation: torque(c),
            feedforward: torque(c),
        }
    }

    #[test]
    fn each_reported_seq_gets_the_torque_sent_for_it_for_the_last_depth_commands() {
        let rest = Acted {
            u_m: torque(-1.0),
            ..Acted::zero()
        };
        let mut h = CommandHistory::new(rest);
        assert_eq!(h.acting(3), rest, "nothing sent yet");
        for seq in 1..=20u64 {
            h.record(seq, &acted(seq as f64, 0.1 * seq as f64));
        }
        for seq in 13..=20u64 {
            assert_eq!(h.acting(seq).u_m, torque(seq as f64));
            assert_eq!(h.acting(seq).compensation, torque(0.1 * seq as f64));
        }
        assert_eq!(h.unmatched(), 1);
        assert_eq!(h.acting(12).u_m, torque(20.0), "too old: the newest");
        assert_eq!(h.unmatched(), 2);
        h.reset(rest);
        assert_eq!(h.acting(APPLIED_NONE), rest);
        assert_eq!(h.acting(20), rest, "forgotten after a reset");
    }

    /// frictiond saw samples 10, 11 and 13 (not 12) of a bridge that applies each command two
    /// samples after the one it answers: sample 13 closes (11, 12] under command 10 (the newest
    /// sent by then: 12 - 2) and (12, 13] under command 11, which it reports.
    #[test]
    fn over_unseen_samples_each_interval_gets_the_command_newest_then() {
        let mut h = CommandHistory::new(Acted::zero());
        h.record(10, &acted(10.0, 1.0));
        h.record(11, &acted(20.0, 3.0));
        h.record(13, &acted(40.0, 5.0));
        let a = h.acting_over(13, 11, 2);
        assert_eq!(a.u_m, torque(15.0));
        assert_eq!(a.compensation, torque(2.0));
        assert_eq!(a.feedforward, torque(2.0));
        assert_eq!(h.acting_over(14, 13, 1).u_m, torque(40.0), "no gap");
        // Before the first command: the rest torque.
        assert_eq!(h.acting_over(11, 10, 3).u_m, torque(10.0 / 3.0));
        assert_eq!(h.unmatched(), 0);
    }
}
