//! The payload on the tip the controller's model carries (libfranka's `setLoad`): the one of
//! the configuration (`robot.payload`) until a `frictiond::Load` replaces it, each checked and
//! blended in over `robot.payload_blend_s`.
//!
//! The blend weight is a smoothstep w = 3 s^2 - 2 s^3 of the elapsed fraction s, applied to the
//! parameters the dynamics are linear in ([`Inertial::blend`]): g(q) and the feedforward move
//! continuously from the old load's torques to the new one's, with zero rate at both ends, so
//! the command has no step. A new load is refused when the gravity Lipschitz bound alpha of
//! eq. (27) with it would reach the margin of condition (38), which the gains were checked
//! against with the configured load.
//!
//! ```
//! use frictiond::load::LoadBlend;
//! use frictiond_contract::{Load, ABI_VERSION};
//! use frictiond_model::dynamics::ArmModel;
//! use frictiond_model::inertial::Inertial;
//! let arm = ArmModel::lwr_default();
//! let mut blend = LoadBlend::new(Inertial::ZERO, 0.5, 1e4, 7);
//! let mut l = Load::zeroed();
//! (l.n_joints, l.seq, l.mass) = (7, 1, 2.0);
//! blend.offer(&l, &arm).unwrap();
//! let mut last = 0.0;
//! for _ in 0..600 {
//!     let now = blend.advance(1e-3).mass;
//!     assert!(now - last < 2.0 * 1.5 * 1e-3 / 0.5 + 1e-12, "no faster than the smoothstep's peak rate");
//!     last = now;
//! }
//! assert_eq!(last, 2.0);
//! ```

use frictiond_contract::{Load, LoadReject, ABI_VERSION};
use frictiond_model::dynamics::ArmModel;
use frictiond_model::inertial::Inertial;

/// The load in force and the blend towards it.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadBlend {
    /// Where the blend started (mass, com, inertia: [`Inertial::to_array`]).
    from: [f64; 10],
    /// The load in force, the blend's target.
    to: [f64; 10],
    /// Elapsed fraction of the blend, 0 to 1.
    s: f64,
    /// `seq` of the load in force, 0 for the configuration's.
    seq: u64,
    /// 1 / `robot.payload_blend_s` [1/s].
    rate: f64,
    /// The smallest eigenvalue of condition (38)'s matrix [Nm/rad]: alpha must stay below it.
    margin_38: f64,
    n_joints: u32,
}

impl LoadBlend {
    /// The configured load, fully in force.
    pub fn new(configured: Inertial, blend_s: f64, margin_38: f64, n_joints: u32) -> Self {
        let a = configured.to_array();
        Self {
            from: a,
            to: a,
            s: 1.0,
            seq: 0,
            rate: 1.0 / blend_s,
            margin_38,
            n_joints,
        }
    }

    /// Checks `l` and starts the blend from the load acting now towards it. `arm` is the model
    /// whose payload it replaces (to check condition (38) with it). Allocation-free; the bound
    /// costs about 10 us, once per load.
    pub fn offer(&mut self, l: &Load, arm: &ArmModel) -> Result<(), LoadReject> {
        if l.abi_version != ABI_VERSION || l.n_joints != self.n_joints {
            return Err(LoadReject::Mismatch);
        }
        let target = Inertial::from_elements(l.mass, l.com, l.inertia);
        target.physical().map_err(|_| LoadReject::NotPhysical)?;
        if l.seq <= self.seq {
            return Err(LoadReject::Stale);
        }
        let mut with = *arm;
        with.set_payload(&target);
        if with.gravity_lipschitz_bound() >= self.margin_38 {
            return Err(LoadReject::TooHeavy);
        }
        self.from = self.current().to_array();
        self.to = target.to_array();
        self.s = 0.0;
        self.seq = l.seq;
        Ok(())
    }

    /// The load acting now.
    pub fn current(&self) -> Inertial {
        let w = self.s * self.s * (3.0 - 2.0 * self.s);
        Inertial::from_array(&self.from).blend(&Inertial::from_array(&self.to), w)
    }

    /// Moves the blend on by `dt` \[s\] and returns the load acting now.
    pub fn advance(&mut self, dt: f64) -> Inertial {
        self.s = (self.s + dt * self.rate).min(1.0);
        self.current()
    }

    /// The load in force (the target), its `seq` and how far it is blended in (0 to 1).
    pub fn in_force(&self) -> (Inertial, u64, f64) {
        (Inertial::from_array(&self.to), self.seq, self.s)
    }
}

crate::snapshot!(LoadBlend { from, to, s, seq });

#[cfg(test)]
mod tests {
    use super::*;

    fn load(seq: u64, mass: f64) -> Load {
        let mut l = Load::zeroed();
        (l.n_joints, l.seq, l.mass) = (7, seq, mass);
        l.com = [0.0, 0.0, 0.05];
        l.inertia = [1e-3, 1e-3, 1e-3, 0.0, 0.0, 0.0];
        l
    }

    #[test]
    fn loads_are_checked_by_rule() {
        let arm = ArmModel::lwr_default();
        let mut b = LoadBlend::new(Inertial::ZERO, 0.5, 1e4, 7);
        let mut bad = load(1, 1.0);
        bad.abi_version = 1;
        assert_eq!(b.offer(&bad, &arm), Err(LoadReject::Mismatch));
        assert_eq!(b.offer(&load(1, -1.0), &arm), Err(LoadReject::NotPhysical));
        assert_eq!(
            b.offer(&load(1, f64::NAN), &arm),
            Err(LoadReject::NotPhysical)
        );
        assert_eq!(b.offer(&load(0, 1.0), &arm), Err(LoadReject::Stale));
        assert_eq!(b.offer(&load(1, 1e4), &arm), Err(LoadReject::TooHeavy));
        assert_eq!(b.offer(&load(1, 2.0), &arm), Ok(()));
        assert_eq!(b.offer(&load(1, 3.0), &arm), Err(LoadReject::Stale));
        assert_eq!(b.in_force().1, 1);
    }

    #[test]
    fn a_second_load_during_a_blend_starts_where_the_first_one_got_to() {
        let arm = ArmModel::lwr_default();
        let mut b = LoadBlend::new(Inertial::ZERO, 0.5, 1e4, 7);
        b.offer(&load(1, 2.0), &arm).unwrap();
        for _ in 0..250 {
            b.advance(1e-3);
        }
        let halfway = b.current().mass;
        assert!((halfway - 1.0).abs() < 1e-9, "{halfway}");
        b.offer(&load(2, 0.0), &arm).unwrap();
        assert_eq!(b.current().mass, halfway, "no step at the new offer");
        for _ in 0..500 {
            b.advance(1e-3);
        }
        assert_eq!(b.current().mass, 0.0);
    }
}
