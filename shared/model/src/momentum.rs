//! What the link-side momentum observer needs from the arm (De Luca et al., IROS 2006, the
//! paper's ref. [10]): the generalized momentum p = M(q) q' and beta(q, q') = g(q) - C(q, q')^T q',
//! so that along any motion of eq. (21) with an external joint torque tau_ext
//!
//! p' = tau + C^T q' - g + tau_ext = tau - beta + tau_ext.
//!
//! Both in one O(n) pass, without forming M or C (a CRBA and the Christoffel symbols would cost
//! several times more, and the loop runs this every cycle). With s_i the spatial axis of joint i,
//! v_i = sum_{j <= i} s_j q'_j the twist of link i and H_i the spatial momentum of links i..n (all
//! in base coordinates):
//!
//! - p_i = dT/dq'_i = s_i . H_i (T the kinetic energy);
//! - (C^T q')_i = dT/dq_i: turning joint i by e at fixed rates turns links i..n and the axes beyond
//!   i rigidly, which is the same as turning the twist v_{i-1} they ride on by -e, so
//!   dT/dq_i = -(s_i x v_{i-1}) . H_i = -(s_i x v_i) . H_i (s_i x s_i = 0). That C^T q' = dT/dq
//!   for the Christoffel C follows from C + C^T = M' (the symbols' sum is symmetric in the two
//!   velocity indices);
//! - g_i as in [`ArmModel::gravity`], from the composite mass and first moment.
//!
//! Padding joints (past n) have M = I and C = g = 0: p_i = q'_i and beta_i = 0.
//!
//! ```
//! use frictiond_model::dynamics::{ArmModel, V7};
//! let arm = ArmModel::lwr_default();
//! let q = V7::from_column_slice(&[0.1, 0.5, -0.2, -1.0, 0.3, 0.8, 0.0]);
//! let qd = V7::repeat(0.4);
//! let m = arm.momentum(&q, &qd);
//! assert!((m.p - arm.mass_matrix(&q) * qd).norm() < 1e-12);
//! let beta = arm.gravity(&q) - arm.coriolis_matrix(&q, &qd).transpose() * qd;
//! assert!((m.beta - beta).norm() < 1e-10);
//! ```

// The recursions are written with explicit joint indices so that they read like the equations.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix3, Vector3};

use crate::dynamics::{joint_rotation, ArmModel, N, V7};

/// The generalized momentum and the torque that changes it besides tau and tau_ext.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Momentum {
    /// p = M(q) q' [Nm s].
    pub p: V7,
    /// beta = g(q) - C(q, q')^T q' [Nm].
    pub beta: V7,
}

impl ArmModel {
    /// p = M(q) q' and beta = g(q) - C(q, q')^T q' at (q, q') (module docs). Like
    /// [`ArmModel::rnea`], in link frames with rotations applied to vectors only: link i's
    /// twist (w_i, v_i at its origin) forward, then its subtree's momentum (n_i about the origin,
    /// h_i linear) and first moment backward; with a_i the axis,
    /// p_i = a_i . n_i, (C^T q')_i = -((a_i x w_i) . n_i + (a_i x v_i) . h_i),
    /// g_i = a_i . (g0_i x F_i).
    pub fn momentum(&self, q: &V7, qd: &V7) -> Momentum {
        let sc = self.angles(q);
        let joints = self.chain.joints();
        let n = self.n();
        let mut rot = [Matrix3::identity(); N];
        let mut w = [Vector3::zeros(); N];
        let mut v = [Vector3::zeros(); N];
        let mut g0 = [Vector3::zeros(); N];
        let (mut w_prev, mut v_prev, mut g_prev) =
            (Vector3::zeros(), Vector3::zeros(), self.gravity);
        for i in 0..n {
            let j = &joints[i];
            let r = joint_rotation(j, sc[i]);
            let rt = r.transpose();
            rot[i] = r;
            w[i] = rt * w_prev + j.axis * qd[i];
            v[i] = rt * (v_prev + w_prev.cross(&j.origin_xyz));
            g0[i] = rt * g_prev;
            (w_prev, v_prev, g_prev) = (w[i], v[i], g0[i]);
        }
        let mut p = *qd;
        let mut beta = V7::zeros();
        // The subtree beyond joint i + 1, in link i + 1's frame: angular momentum about its
        // origin, linear momentum, first moment about its origin, mass.
        let (mut n_c, mut h_c, mut f_c, mut m_c) =
            (Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), 0.0);
        for i in (0..n).rev() {
            let j = &joints[i];
            let b = &j.body;
            let linear = (v[i] + w[i].cross(&b.com)) * b.mass;
            let (mut n_i, mut h_i, mut f_i) = (
                b.inertia * w[i] + b.com.cross(&linear),
                linear,
                b.com * b.mass,
            );
            if i + 1 < n {
                let (r, o) = (&rot[i + 1], &joints[i + 1].origin_xyz);
                let h_out = r * h_c;
                n_i += r * n_c + o.cross(&h_out);
                h_i += h_out;
                f_i += r * f_c + o * m_c;
            }
            let a = &j.axis;
            p[i] = a.dot(&n_i);
            let ct_qd = -(a.cross(&w[i]).dot(&n_i) + a.cross(&v[i]).dot(&h_i));
            beta[i] = a.dot(&g0[i].cross(&f_i)) - ct_qd;
            (n_c, h_c, f_c, m_c) = (n_i, h_i, f_i, m_c + b.mass);
        }
        Momentum { p, beta }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inertial::Inertial;
    use crate::splitmix::SplitMix64 as Rng;
    use core::f64::consts::PI;

    /// The dynamics' test arms (DH, irregular DH, URDF-like with 7 and 3 joints) and the LWR
    /// with a payload.
    fn arms() -> Vec<ArmModel> {
        let mut loaded = ArmModel::lwr_default();
        loaded.set_payload(&Inertial::from_elements(
            2.0,
            [0.01, 0.0, 0.05],
            [0.01, 0.01, 0.01, 0.0, 0.0, 0.0],
        ));
        let mut arms = crate::dynamics::tests::arms().to_vec();
        arms.push(loaded);
        arms
    }

    #[test]
    fn momentum_is_m_qd_and_beta_is_g_minus_c_transpose_qd() {
        let mut rng = Rng(21);
        for arm in arms() {
            for _ in 0..200 {
                let q = rng.v7(-PI, PI);
                let qd = rng.v7(-3.0, 3.0);
                let m = arm.momentum(&q, &qd);
                let p = arm.mass_matrix(&q) * qd;
                let beta = arm.gravity(&q) - arm.coriolis_matrix(&q, &qd).transpose() * qd;
                assert!((m.p - p).norm() <= 1e-12 * (1.0 + p.norm()), "{m:?} {p}");
                assert!((m.beta - beta).norm() <= 1e-11 * (1.0 + beta.norm()));
            }
        }
    }

    #[test]
    fn momentum_rate_is_tau_minus_beta() {
        // Along q(t) = q + t q' + t^2/2 q'' driven by tau = rnea(q, q', q''): p' = tau - beta at
        // t = 0, by central differences of p (independent of the Christoffel symbols).
        let mut rng = Rng(22);
        let h = 1e-5;
        for arm in arms() {
            for _ in 0..50 {
                let (q, qd, qdd) = (rng.v7(-PI, PI), rng.v7(-2.0, 2.0), rng.v7(-2.0, 2.0));
                let at =
                    |t: f64| arm.momentum(&(q + qd * t + qdd * (0.5 * t * t)), &(qd + qdd * t));
                let p_dot = (at(h).p - at(-h).p) / (2.0 * h);
                let tau = arm.rnea(&q, &qd, &qdd);
                let rhs = tau - arm.momentum(&q, &qd).beta;
                assert!(
                    (p_dot - rhs).norm() <= 1e-6 * (1.0 + rhs.norm()),
                    "{p_dot} {rhs}"
                );
            }
        }
    }
}
