//! The link side of the paper's idea (its introduction and ref. [10]): because the joint torque is
//! measured after the gearbox, the external torque on the links is observed apart from the motor
//! friction, with the same observer technique on the link equation (21). Detection with two
//! thresholds per joint, isolation of the link, and a reaction with its recovery.
//!
//! | module | what |
//! |---|---|
//! | [`momentum_observer`] | r = tau_ext_hat from the generalized momentum, exact discretisation |
//! | [`detector`] | contact and collision flags (hysteresis, minimum duration), the link |
//! | [`reaction`] | report, stop, gravity, reflex; blend in and out; recovery |
//!
//! Which q and q'. The controller ([`crate::controller`]) feeds the observer the motor side
//! through the elasticity (eq. (23)): q = theta - K^-1 tau, the spring deflection measured
//! directly, and q' = theta', the controller's filtered motor velocity, without the spring's
//! deflection rate K^-1 tau'. That term would need the torque signal differentiated, and the
//! observer differentiates p = M q' once more: the torque sensor's noise would enter twice
//! differentiated (on the DLR arm, 0.05 Nm of noise at 3 kHz gave +-12 Nm in tau_ext_hat with
//! it). Leaving it out costs nothing in steady state, where the deflection rate averages to
//! zero (the estimate converges to the same g - tau + ... balance), and lags the estimate by the
//! joint's elastic transient at a sudden contact (measured in docs/results/RESULTS.md, E4).
//! tau_J - beta passes through the velocity's low-pass, so both sides of the momentum balance
//! describe the same interval and acceleration is not mistaken for an external torque (as for
//! the friction observer, observer.rs).
//!
//! ```
//! use frictiond::collision::CollisionParams;
//! use frictiond_model::config::parse;
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/dlr-medical.toml")).unwrap();
//! let p = CollisionParams::of(&parse(&text).unwrap().config.collision);
//! assert!(p.enabled && (0..7).all(|i| p.collision[i] > p.contact[i]));
//! ```

pub mod detector;
pub mod momentum_observer;
pub mod reaction;

pub use detector::{Detector, Flags};
pub use momentum_observer::MomentumObserver;
pub use reaction::{Decision, ReactionMachine, Transition};

use frictiond_model::config::{CollisionConfig, CollisionReaction, Recovery};
use frictiond_model::dynamics::V7;

/// The link side's parameters, from `[collision]`.
#[derive(Debug, Clone)]
pub struct CollisionParams {
    /// Observer, detection and reaction on.
    pub enabled: bool,
    /// Cutoff of the link velocity's second-order low-pass [Hz].
    pub velocity_cutoff_hz: f64,
    /// K_O per joint [1/s].
    pub k_o: V7,
    /// Contact threshold per joint [Nm].
    pub contact: V7,
    /// Collision threshold per joint [Nm].
    pub collision: V7,
    /// Fraction of a threshold below which its flag clears [-].
    pub hysteresis: f64,
    /// Time above a threshold before its flag rises [s].
    pub min_duration_s: f64,
    /// What a collision does.
    pub reaction: CollisionReaction,
    /// K_R per joint [-].
    pub k_r: V7,
    /// Blend time into and out of a reaction [s].
    pub entry_s: f64,
    /// How a reaction ends.
    pub recovery: Recovery,
    /// Quiet time that ends a reaction [s].
    pub release_s: f64,
}

impl CollisionParams {
    /// The settling time after a (re)start [s], during which no flag rises: 25 time constants of
    /// the slowest joint's observer and of the link velocity's low-pass (0.22 s at 300 1/s and
    /// 30 Hz). Five were enough in lockstep and across the kill loop's restarts; in real time
    /// the first ACTIVE cycles (brakes released, commands acting a period late, the machine
    /// busiest) read as a contact for some 50 ms more (tests/tests/collision.rs, real time).
    pub fn settle_s(&self) -> f64 {
        25.0 / self.k_o.min() + 25.0 / (2.0 * core::f64::consts::PI * self.velocity_cutoff_hz)
    }

    /// The parameters of a validated `[collision]` table.
    pub fn of(c: &CollisionConfig) -> Self {
        let v = |j: &frictiond_model::config::Joints| V7::from_column_slice(&j.0);
        Self {
            enabled: c.enabled,
            velocity_cutoff_hz: c.velocity_cutoff_hz,
            k_o: v(&c.k_o),
            contact: v(&c.contact_nm),
            collision: v(&c.collision_nm),
            hysteresis: c.hysteresis,
            min_duration_s: c.min_duration_s,
            reaction: c.reaction,
            k_r: v(&c.k_r),
            entry_s: c.entry_s,
            recovery: c.recovery,
            release_s: c.release_s,
        }
    }
}
