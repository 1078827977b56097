//! The robot model shared by controller and simulator (paper Sec. III): motor
//! inertias, the coupling T, stiffness K and damping D in link coordinates derived from the
//! per-motor elastic elements, nominal friction, limits, and the rigid-body arm.
//!
//! ```
//! use frictiond_model::config::parse;
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/dlr-medical.toml")).unwrap();
//! let m = parse(&text).unwrap().model;
//! // K is block diagonal with really coupled 2x2 blocks for unequal motors (eq. (24)).
//! assert!(m.k[(1, 2)].abs() > 0.0);
//! assert!((m.k * m.k_inv - frictiond_model::dynamics::M7::identity()).norm() < 1e-9);
//! ```

use crate::coupling::Coupling;
use crate::dynamics::{ArmModel, M7, V7};

/// Robot constants in the coordinates the equations use them in.
#[derive(Debug, Clone)]
pub struct RobotModel {
    /// T of eq. (26).
    pub coupling: Coupling,
    /// Motor inertias J_m (diagonal), motor coordinates [kg m^2].
    pub j_m: V7,
    /// Motor inertia in link coordinates J = T^-T J_m T^-1 [kg m^2], eq. (29).
    pub j: M7,
    /// Joint stiffness K = T^-T K_m T^-1, link coordinates [Nm/rad], eqs. (23), (24).
    pub k: M7,
    /// K^-1 [rad/Nm].
    pub k_inv: M7,
    /// Joint damping D = T^-T D_m T^-1, link coordinates [Nm s/rad], eq. (22).
    pub d: M7,
    /// Nominal Coulomb friction per motor [Nm], eq. (4).
    pub f_c: V7,
    /// Nominal viscous friction per motor [Nm s/rad], eq. (4).
    pub f_v: V7,
    /// Motor torque limit per motor [Nm].
    pub tau_max: V7,
    /// Motor speed limit per motor [rad/s].
    pub speed_max: V7,
    /// Rigid-body model of the links, eq. (21).
    pub arm: ArmModel,
    /// Gravity Lipschitz bound alpha of eq. (27) [Nm/rad].
    pub alpha: f64,
}

/// Per-motor values from which [`RobotModel`] is derived.
#[derive(Debug, Clone)]
pub struct MotorParams {
    /// J_m [kg m^2].
    pub j_m: V7,
    /// Elastic element stiffness, motor coordinates [Nm/rad].
    pub k_m: V7,
    /// Elastic element damping, motor coordinates [Nm s/rad].
    pub d_m: V7,
    /// f_c [Nm].
    pub f_c: V7,
    /// f_v [Nm s/rad].
    pub f_v: V7,
    /// Torque limit [Nm].
    pub tau_max: V7,
    /// Speed limit [rad/s].
    pub speed_max: V7,
}

impl RobotModel {
    /// Derives the link-coordinate matrices. Returns `None` when K is not invertible, which
    /// cannot happen for positive `k_m`.
    pub fn new(coupling: Coupling, motors: &MotorParams, arm: ArmModel) -> Option<Self> {
        let k = coupling.quadratic_to_link(&M7::from_diagonal(&motors.k_m));
        let k_inv = k.cholesky()?.inverse();
        Some(Self {
            j: coupling.quadratic_to_link(&M7::from_diagonal(&motors.j_m)),
            d: coupling.quadratic_to_link(&M7::from_diagonal(&motors.d_m)),
            k,
            k_inv,
            coupling,
            j_m: motors.j_m,
            f_c: motors.f_c,
            f_v: motors.f_v,
            tau_max: motors.tau_max,
            speed_max: motors.speed_max,
            alpha: arm.gravity_lipschitz_bound(),
            arm,
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::config::parse;
    use crate::dynamics::M7;

    fn shipped() -> super::RobotModel {
        let text = include_str!("../../../config/dlr-medical.toml");
        parse(text).unwrap().model
    }

    fn assert_spd(name: &str, m: &M7) {
        assert!(
            (m - m.transpose()).norm() <= 1e-12 * m.norm(),
            "{name} symmetric"
        );
        assert!(m.cholesky().is_some(), "{name} positive definite");
    }

    #[test]
    fn shipped_links_are_the_documented_lwr_model() {
        assert_eq!(
            shipped().arm.nominal_chain(),
            crate::dynamics::ArmModel::lwr_default().nominal_chain()
        );
    }

    #[test]
    fn link_coordinate_matrices_are_spd_and_coupled_as_eq_24() {
        let m = shipped();
        for (name, mat) in [("J", &m.j), ("K", &m.k), ("D", &m.d)] {
            assert_spd(name, mat);
        }
        // k_m = 8000, 7000 on pair (2,3): K block = [[a + b, b - a], [b - a, a + b]].
        assert!((m.k[(1, 1)] - 15000.0).abs() < 1e-9);
        assert!((m.k[(1, 2)] + 1000.0).abs() < 1e-9);
        assert!((m.k[(2, 1)] + 1000.0).abs() < 1e-9);
        // Equal motors (J_m of pair (4,5)) decouple: J block diagonal with 2 j.
        assert!(m.j[(3, 4)].abs() < 1e-12);
        assert!((m.j[(3, 3)] - 2.0 * 0.2984).abs() < 1e-12);
        // Block diagonal: nothing couples joint 1 or different pairs.
        for (a, b) in [(0, 1), (2, 3), (4, 5), (1, 6)] {
            assert_eq!(m.k[(a, b)], 0.0, "K[{a},{b}]");
            assert_eq!(m.d[(a, b)], 0.0, "D[{a},{b}]");
        }
        assert!((m.k * m.k_inv - M7::identity()).norm() < 1e-9);
    }

    #[test]
    fn torque_feedback_proportional_to_k_makes_a_diagonal_eq_44() {
        // A = T^T K (K + K_T)^-1 T^-T. With K_T = beta K it is I / (1 + beta): diagonal, as
        // eq. (45) requires (the paper prints "(beta + 1) I", the inverse factor; what matters
        // for eq. (47) is that A is a positive multiple of I). A diagonal K_T couples A.
        let m = shipped();
        let t = m.coupling.t();
        let t_inv_t = m.coupling.t_inv().transpose();
        let a_of = |k_t: M7| t.transpose() * m.k * (m.k + k_t).try_inverse().unwrap() * t_inv_t;
        let beta = 1.5;
        let a = a_of(m.k * beta);
        assert!((a - M7::identity() / (1.0 + beta)).norm() < 1e-12);
        // A diagonal K_T with unequal entries on a coupled pair.
        let mut diagonal_k_t = M7::from_diagonal(&m.k.diagonal()) * beta;
        diagonal_k_t[(2, 2)] *= 2.0;
        let a = a_of(diagonal_k_t);
        assert!(
            a[(1, 2)].abs() > 1e-3,
            "a diagonal K_T with coupled K couples A"
        );
    }
}
