//! The reaction to a collision, one per robot (`collision.reaction`), and its recovery.
//!
//! - `report`: flags and counters only.
//! - `stop`: HOLD, the brakes hold the motors. The motors are handed to the brakes at once, as
//!   in every HOLD; the links keep their pose through the springs.
//! - `gravity`: the desired joint torque becomes g(q) at the measured pose, so the arm yields.
//! - `reflex`: tau_d = g(q) + K_R tau_ext_hat, so the arm backs away along the external torque.
//!
//! `gravity` and `reflex` blend in from the command before them over `entry_s` (a smoothstep
//! weight w from 0 to 1 between the nominal law and the reaction's), so neither steps the torque.
//! A reaction ends once every joint's estimate has stayed below its contact threshold for
//! `release_s`; with `recovery = "acknowledge"` it also waits for an acknowledge. The reference
//! then resumes from the measured pose through the bumpless rejoin of [`crate::reference`],
//! while w blends back to 0 over `entry_s` (after `stop` the controller restarts as after a
//! brake hold).
//!
//! ```
//! use frictiond::collision::{ReactionMachine, Transition};
//! use frictiond_contract::{REACTION_GRAVITY, REACTION_NONE, REACTION_RECOVERING};
//! use frictiond_model::config::{CollisionReaction, Recovery};
//! let mut m = ReactionMachine::new(CollisionReaction::Gravity, Recovery::Auto, 0.01, 0.05);
//! let dt = 0.001;
//! assert_eq!(m.update(0b1000, 0b1000, dt).transition, Some(Transition::Entered));
//! assert_eq!(m.code(), REACTION_GRAVITY);
//! for _ in 0..49 {
//!     m.update(0, 0, dt); // quiet, not yet long enough
//! }
//! assert_eq!(m.update(0, 0, dt).transition, Some(Transition::Released));
//! assert_eq!(m.code(), REACTION_RECOVERING);
//! for _ in 0..10 {
//!     m.update(0, 0, dt);
//! }
//! assert_eq!((m.code(), m.weight()), (REACTION_NONE, 0.0));
//! ```

use frictiond_contract::{
    REACTION_GRAVITY, REACTION_NONE, REACTION_RECOVERING, REACTION_REFLEX, REACTION_STOP,
};
use frictiond_model::config::{CollisionReaction, Recovery};

/// What changed this cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition {
    /// A collision started a reaction.
    Entered,
    /// The reaction ended: resume the reference (the blend back starts).
    Released,
}

/// The machine's answer for one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// What changed, if anything.
    pub transition: Option<Transition>,
    /// Quiet for long enough, but waiting for an acknowledge.
    pub awaiting_ack: bool,
}

/// The reaction state of one robot.
#[derive(Debug, Clone)]
pub struct ReactionMachine {
    kind: CollisionReaction,
    recovery: Recovery,
    entry_s: f64,
    release_s: f64,
    /// In a reaction (since a collision, until released).
    engaged: bool,
    /// Blend progress 0..1 towards the reaction's law (rising while engaged, falling after).
    x: f64,
    /// Time every estimate has been below its contact threshold while engaged [s].
    quiet_s: f64,
    /// An acknowledge arrived during this reaction.
    acked: bool,
}

/// 3 x^2 - 2 x^3: 0 and 1 with zero slope at both ends.
fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

impl ReactionMachine {
    /// The configured reaction, recovery, blend time `entry_s` [s] and quiet time `release_s` [s].
    pub fn new(kind: CollisionReaction, recovery: Recovery, entry_s: f64, release_s: f64) -> Self {
        Self {
            kind,
            recovery,
            entry_s,
            release_s,
            engaged: false,
            x: 0.0,
            quiet_s: 0.0,
            acked: false,
        }
    }

    /// Back to following, no reaction (a restart).
    pub fn reset(&mut self) {
        (self.engaged, self.x, self.quiet_s, self.acked) = (false, 0.0, 0.0, false);
    }

    /// The configured reaction.
    pub fn kind(&self) -> CollisionReaction {
        self.kind
    }

    /// An acknowledge: ends a reaction that waits for one (or will), no effect otherwise.
    /// Returns whether it was taken.
    pub fn acknowledge(&mut self) -> bool {
        if self.engaged {
            self.acked = true;
        }
        self.engaged
    }

    /// One cycle on the detector's flags, `dt` after the previous [s].
    pub fn update(&mut self, contact: u32, collision: u32, dt: f64) -> Decision {
        let mut d = Decision {
            transition: None,
            awaiting_ack: false,
        };
        let reacts = self.kind != CollisionReaction::Report;
        if !self.engaged {
            if collision != 0 && reacts {
                (self.engaged, self.quiet_s, self.acked) = (true, 0.0, false);
                d.transition = Some(Transition::Entered);
            }
        } else {
            self.quiet_s = if contact == 0 { self.quiet_s + dt } else { 0.0 };
            let quiet = self.quiet_s >= self.release_s * (1.0 - 1e-9);
            let acked = self.recovery == Recovery::Auto || self.acked;
            if quiet && acked {
                self.engaged = false;
                d.transition = Some(Transition::Released);
            } else {
                d.awaiting_ack = quiet;
            }
        }
        let step = if self.entry_s > 0.0 {
            dt / self.entry_s
        } else {
            1.0
        };
        if d.transition != Some(Transition::Entered) {
            self.x = if self.engaged {
                (self.x + step).min(1.0)
            } else {
                (self.x - step).max(0.0)
            };
        }
        d
    }

    /// Whether a reaction holds (from the collision until released).
    pub fn engaged(&self) -> bool {
        self.engaged
    }

    /// The weight of the reaction's law against the nominal one, 0 to 1 (smoothstep).
    pub fn weight(&self) -> f64 {
        smoothstep(self.x)
    }

    /// `REACTION_*` now.
    pub fn code(&self) -> u32 {
        match (self.engaged, self.kind) {
            (true, CollisionReaction::Stop) => REACTION_STOP,
            (true, CollisionReaction::Gravity) => REACTION_GRAVITY,
            (true, CollisionReaction::Reflex) => REACTION_REFLEX,
            (false, _) if self.x > 0.0 => REACTION_RECOVERING,
            _ => REACTION_NONE,
        }
    }
}

crate::snapshot!(ReactionMachine {
    engaged,
    x,
    quiet_s,
    acked
});

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_weight_rises_and_falls_smoothly_and_a_new_collision_while_recovering_turns_it_back() {
        let dt = 0.001;
        let mut m = ReactionMachine::new(CollisionReaction::Reflex, Recovery::Auto, 0.01, 0.005);
        m.update(1, 1, dt);
        assert_eq!(
            m.weight(),
            0.0,
            "the entry cycle itself still acts as before"
        );
        let mut prev = 0.0;
        for _ in 0..10 {
            m.update(1, 0, dt);
            assert!(m.weight() > prev && m.weight() - prev < 0.16);
            prev = m.weight();
        }
        assert!((m.weight() - 1.0).abs() < 1e-12);
        for _ in 0..5 {
            m.update(0, 0, dt);
        }
        assert_eq!(m.code(), REACTION_RECOVERING);
        m.update(0, 0, dt);
        let w = m.weight();
        assert!(w < 1.0 && w > 0.5);
        assert_eq!(m.update(1, 1, dt).transition, Some(Transition::Entered));
        assert_eq!(m.code(), REACTION_REFLEX);
        assert_eq!(m.weight(), w, "the blend turns back from where it was");
    }

    #[test]
    fn acknowledge_recovery_waits_for_the_acknowledge_and_report_never_reacts() {
        let dt = 0.001;
        let mut m =
            ReactionMachine::new(CollisionReaction::Stop, Recovery::Acknowledge, 0.01, 0.002);
        assert!(!m.acknowledge(), "nothing to acknowledge");
        m.update(1, 1, dt);
        for _ in 0..10 {
            let d = m.update(0, 0, dt);
            assert_eq!(d.transition, None);
        }
        assert!(m.update(0, 0, dt).awaiting_ack);
        assert_eq!(m.code(), REACTION_STOP);
        assert!(m.acknowledge());
        assert_eq!(m.update(0, 0, dt).transition, Some(Transition::Released));
        let mut r = ReactionMachine::new(CollisionReaction::Report, Recovery::Auto, 0.01, 0.002);
        assert_eq!(r.update(1, 1, dt).transition, None);
        assert_eq!(r.code(), REACTION_NONE);
    }
}
