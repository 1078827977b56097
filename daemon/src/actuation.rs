//! Which torque acted over a sample interval: the commands frictiond sent, looked up by the
//! `SensorSample::applied_seq` the bridge reports (docs/CONTRACT.md, "Actuation").
//!
//! The observer (eqs. (5)-(7)) and the energy monitor (eq. (19)) integrate the motor equation
//! over the interval between two samples, so they need the torque that acted then. In lockstep
//! that is the command answering the previous sample; a real-time bridge or drive applies a
//! command from its next cycle on, one period later, and pairing the interval with the newest
//! command would turn every torque step into a false friction spike of about
//! (1 - e^{-L T}) x the step. The bridge names the command it applied, and the history of the
//! last [`DEPTH`] commands answers with exactly the torque sent.
//!
//! ```
//! use frictiond::actuation::{Acted, CommandHistory};
//! use frictiond_shared::contract::APPLIED_NONE;
//! use frictiond_shared::dynamics::V7;
//! let rest = Acted { u_m: V7::repeat(1.0), compensation: V7::zeros() };
//! let mut h = CommandHistory::new(rest);
//! h.record(7, &V7::repeat(20.0), &V7::repeat(0.5));
//! h.record(8, &V7::repeat(21.0), &V7::repeat(0.5));
//! assert_eq!(h.acting(7).u_m[0], 20.0); // applied one period late
//! assert_eq!(h.acting(APPLIED_NONE).u_m[0], 1.0); // braked: the rest torque
//! ```

use frictiond_shared::contract::APPLIED_NONE;
use frictiond_shared::dynamics::V7;

/// Commands remembered: a bridge may apply a command up to this many samples after the one it
/// answered.
pub const DEPTH: usize = 8;

/// The torque of one command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Acted {
    /// Motor torque sent, after scaling and saturation [Nm], eq. (8).
    pub u_m: V7,
    /// The friction compensation in it, rho tau_f_hat (or the model friction) [Nm].
    pub compensation: V7,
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
    pub fn record(&mut self, seq: u64, u_m: &V7, compensation: &V7) {
        self.seqs[self.next] = seq;
        self.acted[self.next] = Acted {
            u_m: *u_m,
            compensation: *compensation,
        };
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

    /// Reported `applied_seq`s that named no remembered command, since start.
    pub fn unmatched(&self) -> u64 {
        self.unmatched
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn torque(u: f64) -> V7 {
        V7::repeat(u)
    }

    #[test]
    fn each_reported_seq_gets_the_torque_sent_for_it_for_the_last_depth_commands() {
        let rest = Acted {
            u_m: torque(-1.0),
            compensation: torque(0.0),
        };
        let mut h = CommandHistory::new(rest);
        assert_eq!(h.acting(3), rest, "nothing sent yet");
        for seq in 1..=20u64 {
            h.record(seq, &torque(seq as f64), &torque(0.1 * seq as f64));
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
}
