//! A force on a point of a link: where the point is and the joint torques it causes,
//! tau_ext = J_P(q)^T F, with J_P the point's translational Jacobian. Joints distal to the link
//! feel nothing: that is what lets the link-side observer name the link (isolation).
//!
//! Links are numbered like joints, 1-based: link k is the body joint k turns.
//!
//! ```
//! use frictiond_model::dynamics::{ArmModel, V7};
//! use nalgebra::Vector3;
//! let arm = ArmModel::lwr_default();
//! let q = V7::from_column_slice(&[0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0]);
//! let tau = arm.external_torque(&q, 4, &Vector3::new(0.0, 0.05, 0.1), &Vector3::new(20.0, 0.0, 0.0));
//! assert!(tau.rows(4, 3).iter().all(|t| *t == 0.0), "joints 5..7 do not feel a push on link 4");
//! assert!(tau.rows(0, 4).norm() > 1.0);
//! ```

use nalgebra::{Matrix3, Vector3};

use crate::dynamics::{ArmModel, V7};

impl ArmModel {
    /// Orientation and origin of link `link`'s frame (1-based, at joint `link`) in base
    /// coordinates [m].
    ///
    /// # Panics
    /// When `link` is 0 or above the number of joints.
    pub fn link_frame(&self, q: &V7, link: usize) -> (Matrix3<f64>, Vector3<f64>) {
        assert!(
            (1..=self.n()).contains(&link),
            "link {link} of {}",
            self.n()
        );
        let fr = self.forward(q);
        (fr.rot[link - 1], fr.org[link - 1])
    }

    /// Base coordinates of the point `point` of link `link` (in the link's frame) [m].
    pub fn link_point(&self, q: &V7, link: usize, point: &Vector3<f64>) -> Vector3<f64> {
        let (r, o) = self.link_frame(q, link);
        o + r * point
    }

    /// The joint torques [Nm] of the force `force` (base coordinates) [N] acting on the point
    /// `point` of link `link` (link frame) [m]: tau_i = z_i . ((p - o_i) x F) for i <= link, 0
    /// beyond.
    pub fn external_torque(
        &self,
        q: &V7,
        link: usize,
        point: &Vector3<f64>,
        force: &Vector3<f64>,
    ) -> V7 {
        let fr = self.forward(q);
        let s = self.joint_axes(&fr);
        let p = fr.org[link - 1] + fr.rot[link - 1] * point;
        let mut tau = V7::zeros();
        for i in 0..link {
            tau[i] = s[i].w.dot(&(p - fr.org[i]).cross(force));
        }
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::splitmix::SplitMix64 as Rng;
    use core::f64::consts::PI;

    #[test]
    fn external_torque_is_the_point_jacobian_transpose_times_the_force() {
        // J_P by central differences of the point's position: tau = J_P^T F.
        let arm = ArmModel::lwr_default();
        let mut rng = Rng(31);
        let h = 1e-6;
        for _ in 0..50 {
            let q = rng.v7(-PI, PI);
            let link = 1 + (rng.next_f64() * 7.0) as usize;
            let point = Vector3::new(rng.range(-0.1, 0.1), rng.range(-0.1, 0.1), 0.1);
            let force = Vector3::new(rng.range(-20.0, 20.0), rng.range(-20.0, 20.0), 5.0);
            let tau = arm.external_torque(&q, link, &point, &force);
            for j in 0..7 {
                let (mut qp, mut qm) = (q, q);
                qp[j] += h;
                qm[j] -= h;
                let dp = (arm.link_point(&qp, link, &point) - arm.link_point(&qm, link, &point))
                    / (2.0 * h);
                assert!((tau[j] - dp.dot(&force)).abs() < 1e-6, "joint {j}");
            }
        }
    }
}
