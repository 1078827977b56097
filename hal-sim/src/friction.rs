//! Motor friction tau_fm of eq. (20), per motor, motor coordinates: the three laws of the
//! `[plant]` section, with true sticking.
//!
//! Parameters are the nominal Table I values of `[robot]` times `plant.drift_factor` per motor
//! (temperature drift), so a model-based compensation with the nominal values is wrong the way the
//! paper describes:
//!
//! - f_c,i = drift_i f_c,i(Table I) (1 + lambda |tau_m,i|) \[Nm\]: Coulomb level; lambda is
//!   `plant.load_coefficient` [1/Nm] and tau_m = T^T tau is the elastic torque the motor's gear
//!   carries (eq. (25)), so Coulomb friction grows with load (0 = off);
//! - f_v,i = drift_i f_v,i(Table I) [Nm s/rad]: viscous coefficient;
//! - f_s,i = `plant.stribeck_ratio` f_c,i \[Nm\]: static (breakaway) level of `stribeck` and `lugre`;
//! - v_s = `plant.stribeck_velocity` [rad/s], motor side.
//!
//! The laws, with v = theta_m' [rad/s]:
//!
//! - `coulomb-viscous`, eq. (4): tau_fm = f_c sgn(v) + f_v v while slipping; breakaway level f_c.
//! - `stribeck`: tau_fm = g(v) sgn(v) + f_v v with the Stribeck curve
//!   g(v) = f_c + (f_s - f_c) exp(-(v / v_s)^2); breakaway level g(0) = f_s.
//! - `lugre` (Canudas de Wit et al., 1995): bristle deflection z \[rad\] with
//!   z' = v - sigma0 |v| z / g(v), tau_fm = sigma0 z + sigma1 z' + f_v v, sigma0 =
//!   `plant.lugre_sigma0` [Nm/rad], sigma1 = `plant.lugre_sigma1` [Nm s/rad]. It sticks by itself
//!   (pre-sliding: below breakaway the bristles deflect elastically by at most f_s / sigma0), and
//!   its steady state at constant v is the Stribeck law. z is advanced with v frozen over a
//!   substep by the exact solution z(h) = z_ss + (z - z_ss) exp(-sigma0 |v| h / g(v)),
//!   z_ss = sgn(v) g(v) / sigma0, which is stable for any step.
//!
//! Sticking of the two static laws (Karnopp-style, with an explicit stick state instead of a tanh
//! or a velocity band): a sticking motor has theta_m'' = 0 and its friction is whatever torque
//! holds it, as long as |holding torque| <= the breakaway level. The plant
//! ([`crate::plant`]) enforces this as a constraint inside its implicit step; this module gives the
//! levels.
//!
//! ```
//! use frictiond_model::config::FrictionModel;
//! use hal_sim::friction::Friction;
//! let f = Friction::uniform(FrictionModel::Stribeck, 2.0, 1.0, 1.5, 0.02);
//! assert_eq!(f.breakaway(0, 0.0), 3.0); // f_s = 1.5 f_c at rest
//! // Far above v_s the Stribeck curve is the Coulomb level: 2 + 1 * 1 Nm at 1 rad/s.
//! assert!((f.steady(0, 1.0, 0.0) - 3.0).abs() < 1e-12);
//! assert!((f.steady(0, -1.0, 0.0) + 3.0).abs() < 1e-12);
//! ```

use frictiond_model::config::{FrictionModel, PlantConfig};
use frictiond_model::dynamics::V7;
use frictiond_model::robot::RobotModel;

/// Friction parameters of all motors, drift already applied.
#[derive(Debug, Clone, PartialEq)]
pub struct Friction {
    /// The law.
    pub model: FrictionModel,
    /// Coulomb level at zero load f_c \[Nm\].
    pub f_c: V7,
    /// Viscous coefficient f_v [Nm s/rad].
    pub f_v: V7,
    /// Static over Coulomb level f_s / f_c [-] (`stribeck`, `lugre`).
    pub stribeck_ratio: f64,
    /// Stribeck velocity v_s [rad/s].
    pub v_s: f64,
    /// LuGre bristle stiffness sigma0 [Nm/rad].
    pub sigma0: V7,
    /// LuGre bristle damping sigma1 [Nm s/rad].
    pub sigma1: V7,
    /// Load dependence lambda of the Coulomb level [1/Nm].
    pub load_coefficient: f64,
}

impl Friction {
    /// The true friction of the simulated robot: Table I of `model` times `plant.drift_factor`.
    pub fn from_config(model: &RobotModel, plant: &PlantConfig) -> Self {
        let drift = V7::from_column_slice(&plant.drift_factor.0);
        Self {
            model: plant.friction,
            f_c: model.f_c.component_mul(&drift),
            f_v: model.f_v.component_mul(&drift),
            stribeck_ratio: plant.stribeck_ratio,
            v_s: plant.stribeck_velocity,
            sigma0: V7::from_column_slice(&plant.lugre_sigma0.0),
            sigma1: V7::from_column_slice(&plant.lugre_sigma1.0),
            load_coefficient: plant.load_coefficient,
        }
    }

    /// The same parameters on every motor, no load dependence; LuGre sigma0 = 1e4 Nm/rad and
    /// sigma1 = 10 Nm s/rad (the shipped values).
    pub fn uniform(
        model: FrictionModel,
        f_c: f64,
        f_v: f64,
        stribeck_ratio: f64,
        v_s: f64,
    ) -> Self {
        Self {
            model,
            f_c: V7::repeat(f_c),
            f_v: V7::repeat(f_v),
            stribeck_ratio,
            v_s,
            sigma0: V7::repeat(1e4),
            sigma1: V7::repeat(10.0),
            load_coefficient: 0.0,
        }
    }

    /// No friction at all (every level 0).
    pub fn none() -> Self {
        Self::uniform(FrictionModel::CoulombViscous, 0.0, 0.0, 1.0, 1.0)
    }

    /// Coulomb level of motor `i` carrying the elastic torque `tau_m` \[Nm\]:
    /// f_c (1 + lambda |tau_m|) \[Nm\].
    pub fn coulomb(&self, i: usize, tau_m: f64) -> f64 {
        self.f_c[i] * (1.0 + self.load_coefficient * tau_m.abs())
    }

    /// Stribeck curve g(v) = f_c + (f_s - f_c) exp(-(v / v_s)^2) \[Nm\]; for `coulomb-viscous` it is
    /// the constant f_c.
    pub fn level(&self, i: usize, v: f64, tau_m: f64) -> f64 {
        let f_c = self.coulomb(i, tau_m);
        match self.model {
            FrictionModel::CoulombViscous => f_c,
            FrictionModel::Stribeck | FrictionModel::Lugre => {
                let r = v / self.v_s;
                f_c * (1.0 + (self.stribeck_ratio - 1.0) * (-r * r).exp())
            }
        }
    }

    /// Largest holding torque of a sticking motor \[Nm\]: f_c (`coulomb-viscous`) or f_s.
    pub fn breakaway(&self, i: usize, tau_m: f64) -> f64 {
        self.level(i, 0.0, tau_m)
    }

    /// The friction of a motor slipping at the constant velocity v, without the viscous part:
    /// sgn(v) g(v) \[Nm\] (eq. (4) for `coulomb-viscous`; the LuGre steady state).
    pub fn kinetic(&self, i: usize, v: f64, tau_m: f64) -> f64 {
        v.signum() * self.level(i, v, tau_m)
    }

    /// Friction of a motor slipping at the constant velocity v, viscous part included:
    /// sgn(v) g(v) + f_v v \[Nm\]. What every law gives in steady sliding (v != 0).
    pub fn steady(&self, i: usize, v: f64, tau_m: f64) -> f64 {
        self.kinetic(i, v, tau_m) + self.f_v[i] * v
    }

    /// LuGre: bristle deflection after `h` \[s\] at the constant velocity v [rad/s], from `z` \[rad\],
    /// by the exact solution of z' = v - sigma0 |v| z / g(v).
    pub fn lugre_advance(&self, i: usize, z: f64, v: f64, h: f64, tau_m: f64) -> f64 {
        if v == 0.0 {
            return z;
        }
        let g = self.level(i, v, tau_m);
        let z_ss = v.signum() * g / self.sigma0[i];
        z_ss + (z - z_ss) * (-self.sigma0[i] * v.abs() * h / g).exp()
    }

    /// LuGre friction torque sigma0 z + sigma1 z' from the deflection at the middle of a step and
    /// its rate \[Nm\] (the viscous part f_v v is added by the caller).
    pub fn lugre_bristles(&self, i: usize, z_mid: f64, z_dot: f64) -> f64 {
        self.sigma0[i] * z_mid + self.sigma1[i] * z_dot
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stribeck_curve_falls_from_static_to_coulomb_level() {
        let f = Friction::uniform(FrictionModel::Stribeck, 4.0, 0.0, 1.5, 0.02);
        assert_eq!(f.level(0, 0.0, 0.0), 6.0);
        // g(v_s) = f_c + (f_s - f_c) / e.
        assert!((f.level(0, 0.02, 0.0) - (4.0 + 2.0 / std::f64::consts::E)).abs() < 1e-12);
        assert!((f.level(0, 1.0, 0.0) - 4.0).abs() < 1e-12);
        assert_eq!(f.level(0, 0.01, 0.0), f.level(0, -0.01, 0.0));
    }

    #[test]
    fn coulomb_viscous_is_eq_4_and_breaks_away_at_f_c() {
        let f = Friction::uniform(FrictionModel::CoulombViscous, 1.5, 5.0, 1.5, 0.02);
        assert_eq!(f.breakaway(0, 0.0), 1.5);
        assert!((f.steady(0, 0.001, 0.0) - (1.5 + 0.005)).abs() < 1e-15);
        assert!((f.steady(0, -2.0, 0.0) + (1.5 + 10.0)).abs() < 1e-15);
    }

    #[test]
    fn coulomb_level_grows_with_load() {
        let mut f = Friction::uniform(FrictionModel::Stribeck, 2.0, 0.0, 1.5, 0.02);
        f.load_coefficient = 0.01;
        assert!((f.coulomb(0, -50.0) - 3.0).abs() < 1e-12);
        assert!((f.breakaway(0, 50.0) - 4.5).abs() < 1e-12);
    }

    #[test]
    fn drift_factor_scales_table_one() {
        let text = include_str!("../../config/dlr-medical.toml");
        let mut valid = frictiond_model::config::parse(text).unwrap();
        valid.config.plant.drift_factor.0[2] = 1.3;
        let f = Friction::from_config(&valid.model, &valid.config.plant);
        assert!((f.f_c[2] - 1.3 * 9.332).abs() < 1e-12);
        assert!((f.f_v[2] - 1.3 * 27.15).abs() < 1e-12);
        assert_eq!(f.f_c[1], 6.731);
    }

    #[test]
    fn lugre_bristles_reach_the_stribeck_steady_state() {
        let f = Friction::uniform(FrictionModel::Lugre, 2.0, 0.0, 1.5, 0.02);
        let (v, h) = (0.05, 1e-4);
        let mut z = 0.0;
        for _ in 0..10_000 {
            z = f.lugre_advance(0, z, v, h, 0.0);
        }
        assert!((f.sigma0[0] * z - f.kinetic(0, v, 0.0)).abs() < 1e-9);
        // At rest the bristles keep their deflection.
        assert_eq!(f.lugre_advance(0, 1e-4, 0.0, h, 0.0), 1e-4);
        // Stable for any step: a huge step lands on the steady state.
        let big = f.lugre_advance(0, 0.0, -1.0, 10.0, 0.0);
        assert!((f.sigma0[0] * big + f.level(0, -1.0, 0.0)).abs() < 1e-12);
    }
}
