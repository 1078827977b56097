//! Differential coupling between motor and link coordinates, paper Sec. III, eqs. (25), (26), (29).
//!
//! Sign convention (fixed here, once): for a coupled pair (a, b) the 2x2 block of T is
//! `1/2 [[1, 1], [-1, 1]]` (eq. (26)), so theta_a = (theta_m,a + theta_m,b) / 2 and
//! theta_b = (theta_m,b - theta_m,a) / 2: both motors turning "+" drive joint a "+", motor b
//! against motor a drives joint b "+".
//!
//! ```
//! use frictiond_model::coupling::Coupling;
//! use frictiond_model::dynamics::V7;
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
    /// T, T^T, T^-1 and T^-T with their sparsity.
    t_p: Paired,
    t_tr_p: Paired,
    t_inv_p: Paired,
    t_inv_tr_p: Paired,
}

/// A joint-space matrix with the sparsity of T (eq. (26)): row i holds entries at column i and
/// at its partner's (the other joint of its pair; itself when uncoupled). K, K^-1, D, J in link
/// coordinates, and their products with each other and with diagonal matrices, all have it, so a
/// product with a vector takes 14 multiplications instead of 49. With at most two nonzero terms
/// per row, the product equals the dense one bit for bit (addition commutes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Paired {
    diag: V7,
    off: V7,
    partner: [usize; N],
}

impl Paired {
    /// The entries of `m` on the pattern of `partner`.
    fn of(m: &M7, partner: [usize; N]) -> Self {
        Self {
            diag: m.diagonal(),
            off: V7::from_fn(|i, _| {
                if partner[i] == i {
                    0.0
                } else {
                    m[(i, partner[i])]
                }
            }),
            partner,
        }
    }

    /// M x.
    #[inline]
    pub fn mul(&self, x: &V7) -> V7 {
        let swapped = V7::from_fn(|i, _| x[self.partner[i]]);
        self.diag.component_mul(x) + self.off.component_mul(&swapped)
    }

    /// The dense matrix.
    pub fn dense(&self) -> M7 {
        let mut m = M7::from_diagonal(&self.diag);
        for i in 0..N {
            if self.partner[i] != i {
                m[(i, self.partner[i])] = self.off[i];
            }
        }
        m
    }
}

/// A matrix given to [`Coupling::paired`] has an entry outside the coupling's pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("entry ({row}, {col}) (0-based) is outside the pattern of the coupled pairs")]
pub struct OffPattern {
    /// Row of the first such entry.
    pub row: usize,
    /// Its column.
    pub col: usize,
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
        Ok(Self::from_matrices(t, t_inv))
    }

    fn from_matrices(t: M7, t_inv: M7) -> Self {
        let partner =
            core::array::from_fn(|i| (0..N).find(|&j| j != i && t[(i, j)] != 0.0).unwrap_or(i));
        Self {
            t_p: Paired::of(&t, partner),
            t_tr_p: Paired::of(&t.transpose(), partner),
            t_inv_p: Paired::of(&t_inv, partner),
            t_inv_tr_p: Paired::of(&t_inv.transpose(), partner),
            t,
            t_inv,
        }
    }

    /// No coupling: T = I.
    pub fn identity() -> Self {
        Self::from_matrices(M7::identity(), M7::identity())
    }

    /// `m` in the sparse form of [`Paired`], or where it leaves the pattern of T.
    pub fn paired(&self, m: &M7) -> Result<Paired, OffPattern> {
        let partner = self.t_p.partner;
        for row in 0..N {
            for col in 0..N {
                if col != row && col != partner[row] && m[(row, col)] != 0.0 {
                    return Err(OffPattern { row, col });
                }
            }
        }
        Ok(Paired::of(m, partner))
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
        self.t_p.mul(theta_m)
    }

    /// Motor position theta_m = T^-1 theta [rad].
    pub fn motor_from_theta(&self, theta: &V7) -> V7 {
        self.t_inv_p.mul(theta)
    }

    /// A link-coordinate torque in motor coordinates, tau_m = T^T tau [Nm], eq. (25).
    pub fn torque_to_motor(&self, tau: &V7) -> V7 {
        self.t_tr_p.mul(tau)
    }

    /// A motor-coordinate torque in link coordinates, u = T^-T u_m [Nm], eq. (29).
    pub fn torque_to_link(&self, u_m: &V7) -> V7 {
        self.t_inv_tr_p.mul(u_m)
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

    /// 0-based disjoint pairs from a shuffle of the joints.
    fn pairs() -> impl Strategy<Value = Vec<(usize, usize)>> {
        (Just((0..N).collect::<Vec<_>>()).prop_shuffle(), 0..=3usize)
            .prop_map(|(j, n)| (0..n).map(|k| (j[2 * k], j[2 * k + 1])).collect())
    }

    #[test]
    fn an_entry_off_the_pattern_is_named() {
        let c = dlr();
        let mut m = c.quadratic_to_link(&M7::from_diagonal(&V7::repeat(2.0)));
        assert!(c.paired(&m).is_ok());
        m[(1, 3)] = 1e-300;
        assert_eq!(c.paired(&m), Err(OffPattern { row: 1, col: 3 }));
        assert_eq!(
            Coupling::identity().paired(
                &c.quadratic_to_link(&M7::from_diagonal(&V7::from_fn(|i, _| 1.0 + i as f64)))
            ),
            Err(OffPattern { row: 1, col: 2 })
        );
    }

    proptest! {
        #[test]
        fn paired_products_equal_the_dense_ones_bit_for_bit(
            pairs in pairs(),
            p in prop::array::uniform7(0.01f64..100.0),
            q in prop::array::uniform7(0.01f64..100.0),
            x in v7(),
        ) {
            // The forms of eq. (29), their inverses and products keep the pattern exactly.
            let c = Coupling::new(&pairs).unwrap();
            let a = c.quadratic_to_link(&M7::from_diagonal(&V7::from_column_slice(&p)));
            let b = c.quadratic_to_link(&M7::from_diagonal(&V7::from_column_slice(&q)));
            let a_inv = a.cholesky().unwrap().inverse();
            for m in [a, a_inv, b * a_inv, M7::from_diagonal(&V7::from_column_slice(&q)) * a_inv, *c.t(), *c.t_inv()] {
                let sparse = c.paired(&m).unwrap();
                prop_assert_eq!(sparse.dense(), m);
                prop_assert_eq!(sparse.mul(&x), m * x);
            }
            prop_assert_eq!(c.theta_from_motor(&x), c.t() * x);
            prop_assert_eq!(c.motor_from_theta(&x), c.t_inv() * x);
            prop_assert_eq!(c.torque_to_motor(&x), c.t().tr_mul(&x));
            prop_assert_eq!(c.torque_to_link(&x), c.t_inv().tr_mul(&x));
        }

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
