//! Differential coupling between motor and link coordinates, paper Sec. III, eqs. (25), (26), (29).
//!
//! Sign convention (fixed here, once): for a coupled pair (a, b) the 2x2 block of T is
//! `1/2 [[1, 1], [-1, 1]]` (eq. (26)), so theta_a = (theta_m,a + theta_m,b) / 2 and
//! theta_b = (theta_m,b - theta_m,a) / 2: both motors turning "+" drive joint a "+", motor b
//! against motor a drives joint b "+".
//!
//! ```
//! use frictiond_shared::coupling::Coupling;
//! use frictiond_shared::dynamics::V7;
//! let c = Coupling::new(&[(1, 2), (3, 4), (5, 6)]).unwrap();
//! let theta_m = V7::from_column_slice(&[0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
//! let theta = c.theta_from_motor(&theta_m);
//! assert_eq!(theta[1], 1.0); // both motors of pair (2,3) together turn joint 2
//! assert_eq!(theta[2], 0.0);
//! ```

use crate::dynamics::{M7, N, V7};

/// Why a coupling could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CouplingError {
    /// A pair names a joint beyond the arm.
    #[error("pair ({0}, {1}) names a joint outside 1..={N}")]
    OutOfRange(usize, usize),
    /// A pair couples a joint with itself.
    #[error("pair ({0}, {0}) couples a joint with itself")]
    SelfPair(usize),
    /// A joint appears in two pairs.
    #[error("joint {0} appears in more than one pair")]
    Reused(usize),
}

/// The coupling matrix T of eq. (26) and its inverse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coupling {
    t: M7,
    t_inv: M7,
}

impl Coupling {
    /// Builds T from 0-based joint pairs; uncoupled joints map one to one.
    pub fn new(pairs: &[(usize, usize)]) -> Result<Self, CouplingError> {
        let mut t = M7::identity();
        let mut t_inv = M7::identity();
        let mut used = [false; N];
        for &(a, b) in pairs {
            if a >= N || b >= N {
                return Err(CouplingError::OutOfRange(a + 1, b + 1));
            }
            if a == b {
                return Err(CouplingError::SelfPair(a + 1));
            }
            for j in [a, b] {
                if used[j] {
                    return Err(CouplingError::Reused(j + 1));
                }
                used[j] = true;
            }
            // Block 1/2 [[1, 1], [-1, 1]] (eq. (26)); its inverse is [[1, -1], [1, 1]].
            t[(a, a)] = 0.5;
            t[(a, b)] = 0.5;
            t[(b, a)] = -0.5;
            t[(b, b)] = 0.5;
            t_inv[(a, a)] = 1.0;
            t_inv[(a, b)] = -1.0;
            t_inv[(b, a)] = 1.0;
            t_inv[(b, b)] = 1.0;
        }
        Ok(Self { t, t_inv })
    }

    /// No coupling: T = I.
    pub fn identity() -> Self {
        Self {
            t: M7::identity(),
            t_inv: M7::identity(),
        }
    }

    /// T of eq. (26).
    pub fn t(&self) -> &M7 {
        &self.t
    }

    /// T^-1.
    pub fn t_inv(&self) -> &M7 {
        &self.t_inv
    }

    /// Link-side motor position theta = T theta_m [rad], eq. (25).
    pub fn theta_from_motor(&self, theta_m: &V7) -> V7 {
        self.t * theta_m
    }

    /// Motor position theta_m = T^-1 theta [rad].
    pub fn motor_from_theta(&self, theta: &V7) -> V7 {
        self.t_inv * theta
    }

    /// A link-coordinate torque in motor coordinates, tau_m = T^T tau [Nm], eq. (25).
    pub fn torque_to_motor(&self, tau: &V7) -> V7 {
        self.t.tr_mul(tau)
    }

    /// A motor-coordinate torque in link coordinates, u = T^-T u_m [Nm], eq. (29).
    pub fn torque_to_link(&self, u_m: &V7) -> V7 {
        self.t_inv.tr_mul(u_m)
    }

    /// A motor-coordinate quadratic form (inertia, stiffness, damping) in link coordinates,
    /// P = T^-T P_m T^-1, eq. (29). Energy is preserved: x_m^T P_m x_m = x^T P x for x = T x_m.
    pub fn quadratic_to_link(&self, p_m: &M7) -> M7 {
        self.t_inv.transpose() * p_m * self.t_inv
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn dlr() -> Coupling {
        Coupling::new(&[(1, 2), (3, 4), (5, 6)]).unwrap()
    }

    fn v7() -> impl Strategy<Value = V7> {
        prop::array::uniform7(-10.0f64..10.0).prop_map(|a| V7::from_column_slice(&a))
    }

    #[test]
    fn inverse_is_exact() {
        let c = dlr();
        assert!((c.t_inv() * c.t() - M7::identity()).norm() < 1e-15);
        assert!((c.t() * c.t_inv() - M7::identity()).norm() < 1e-15);
    }

    #[test]
    fn block_matches_eq_26() {
        let c = dlr();
        let t = c.t();
        assert_eq!(t[(0, 0)], 1.0);
        for (a, b) in [(1, 2), (3, 4), (5, 6)] {
            assert_eq!(
                [t[(a, a)], t[(a, b)], t[(b, a)], t[(b, b)]],
                [0.5, 0.5, -0.5, 0.5]
            );
        }
        assert_eq!(t[(0, 1)], 0.0);
        assert_eq!(t[(2, 3)], 0.0);
    }

    #[test]
    fn inertia_of_unequal_motors_is_really_coupled() {
        // The J_link block of one pair: = [[j1 + j2, j2 - j1], [j2 - j1, j1 + j2]].
        let c = dlr();
        let j_m = M7::from_diagonal(&V7::from_column_slice(&[
            0.6504, 1.0, 1.5, 0.2984, 0.2984, 0.2, 0.4,
        ]));
        let j = c.quadratic_to_link(&j_m);
        assert!((j[(1, 1)] - 2.5).abs() < 1e-12);
        assert!((j[(1, 2)] - 0.5).abs() < 1e-12);
        assert!((j[(2, 1)] - 0.5).abs() < 1e-12);
        assert!((j[(3, 3)] - 2.0 * 0.2984).abs() < 1e-12);
        assert!(j[(3, 4)].abs() < 1e-12, "equal motors decouple");
        assert!((j[(5, 6)] - 0.2).abs() < 1e-12);
        assert!((j - j.transpose()).norm() < 1e-12);
        assert!(j.cholesky().is_some());
    }

    #[test]
    fn bad_pairs_are_refused() {
        assert_eq!(
            Coupling::new(&[(6, 7)]),
            Err(CouplingError::OutOfRange(7, 8))
        );
        assert_eq!(Coupling::new(&[(2, 2)]), Err(CouplingError::SelfPair(3)));
        assert_eq!(
            Coupling::new(&[(1, 2), (2, 3)]),
            Err(CouplingError::Reused(3))
        );
    }

    proptest! {
        #[test]
        fn power_is_invariant(u in v7(), theta_m_dot in v7()) {
            // u_m = T^T u and theta' = T theta_m' give u^T theta' = u_m^T theta_m'.
            let c = dlr();
            let theta_dot = c.theta_from_motor(&theta_m_dot);
            let u_m = c.torque_to_motor(&u);
            prop_assert!((u.dot(&theta_dot) - u_m.dot(&theta_m_dot)).abs() < 1e-9 * (1.0 + u.norm() * theta_m_dot.norm()));
            prop_assert!((c.torque_to_link(&u_m) - u).norm() < 1e-12 * (1.0 + u.norm()));
            prop_assert!((c.motor_from_theta(&theta_dot) - theta_m_dot).norm() < 1e-12 * (1.0 + theta_m_dot.norm()));
        }

        #[test]
        fn transformed_forms_are_spd_and_keep_energy(d in prop::array::uniform7(0.01f64..100.0), x_m in v7()) {
            let c = dlr();
            let p_m = M7::from_diagonal(&V7::from_column_slice(&d));
            let p = c.quadratic_to_link(&p_m);
            prop_assert!((p - p.transpose()).norm() <= 1e-12 * p.norm());
            prop_assert!(p.cholesky().is_some());
            let x = c.theta_from_motor(&x_m);
            let (e_m, e) = ((x_m.transpose() * p_m * x_m)[0], (x.transpose() * p * x)[0]);
            prop_assert!((e_m - e).abs() <= 1e-9 * (1.0 + e_m.abs()));
        }
    }
}
