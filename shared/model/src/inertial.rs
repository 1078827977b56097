//! A rigid body's inertial parameters (mass, centre of mass, inertia about it) in some frame:
//! what a URDF `<inertial>` holds, what a DH table's link carries, and what a payload adds to
//! the tip. Bodies rigidly joined are merged by [`Inertial::merge`]; a body is moved to another
//! frame by [`Inertial::transformed`].
//!
//! ```
//! use frictiond_model::inertial::Inertial;
//! use nalgebra::{Matrix3, Vector3};
//! let a = Inertial::point(1.0, Vector3::new(0.0, 0.0, 0.1));
//! let b = Inertial::point(1.0, Vector3::new(0.0, 0.0, -0.1));
//! let both = a.merge(&b);
//! assert_eq!(both.mass, 2.0);
//! assert!(both.com.norm() < 1e-15);
//! // Two point masses 0.2 m apart: 2 * 1 kg * (0.1 m)^2 about x and y.
//! assert!((both.inertia - Matrix3::from_diagonal(&Vector3::new(0.02, 0.02, 0.0))).norm() < 1e-15);
//! assert!(both.physical().is_ok());
//! ```

use nalgebra::{Matrix3, Vector3};

/// Mass, centre of mass and rotational inertia about the centre of mass, all in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertial {
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass \[m\].
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass [kg m^2] (tensor elements: Ixy = -integral x y dm).
    pub inertia: Matrix3<f64>,
}

/// Why inertial parameters are not those of a physical body.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InertialError {
    /// A value is NaN or infinite.
    #[error("mass, centre of mass and inertia must be finite")]
    NotFinite,
    /// The mass is negative.
    #[error("mass must be >= 0 kg, got {0}")]
    NegativeMass(f64),
    /// The tensor is not symmetric positive semidefinite or breaks the triangle inequality.
    #[error(
        "inertia must be symmetric positive semidefinite with principal moments obeying the triangle inequality (I1 + I2 >= I3), got principal moments {0:?} kg m^2"
    )]
    NotPhysical([f64; 3]),
}

impl Inertial {
    /// No body at all.
    pub const ZERO: Self = Self {
        mass: 0.0,
        com: Vector3::new(0.0, 0.0, 0.0),
        inertia: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// A point mass \[kg\] at `com` \[m\].
    pub fn point(mass: f64, com: Vector3<f64>) -> Self {
        Self {
            mass,
            com,
            inertia: Matrix3::zeros(),
        }
    }

    /// From the six tensor elements [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] [kg m^2].
    pub fn from_elements(mass: f64, com: [f64; 3], i: [f64; 6]) -> Self {
        let [ixx, iyy, izz, ixy, ixz, iyz] = i;
        Self {
            mass,
            com: Vector3::from(com),
            inertia: Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz),
        }
    }

    /// The six tensor elements [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] [kg m^2].
    pub fn elements(&self) -> [f64; 6] {
        let i = &self.inertia;
        [
            i[(0, 0)],
            i[(1, 1)],
            i[(2, 2)],
            i[(0, 1)],
            i[(0, 2)],
            i[(1, 2)],
        ]
    }

    /// The same body seen from a frame in which this one has orientation `rot` and origin `p`.
    pub fn transformed(&self, rot: &Matrix3<f64>, p: &Vector3<f64>) -> Self {
        Self {
            mass: self.mass,
            com: rot * self.com + p,
            inertia: rot * self.inertia * rot.transpose(),
        }
    }

    /// The rigid union of two bodies given in the same frame (parallel axis theorem).
    pub fn merge(&self, o: &Self) -> Self {
        let mass = self.mass + o.mass;
        if mass == 0.0 {
            return Self {
                mass,
                com: Vector3::zeros(),
                inertia: self.inertia + o.inertia,
            };
        }
        let com = (self.com * self.mass + o.com * o.mass) / mass;
        let shift = |b: &Self| {
            let d = b.com - com;
            b.inertia + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * b.mass
        };
        Self {
            mass,
            com,
            inertia: shift(self) + shift(o),
        }
    }

    /// `self` scaled by `s` in mass and inertia, centre of mass kept: the dynamics are linear in
    /// mass, first moment and inertia, so blending a payload in blends the torques it needs.
    pub fn scaled(&self, s: f64) -> Self {
        Self {
            mass: self.mass * s,
            com: self.com,
            inertia: self.inertia * s,
        }
    }

    /// The body `w` of the way from `self` to `o` (both in the same frame), blended in the
    /// parameters the dynamics are linear in: mass, first moment m c and the inertia about the
    /// frame's origin. So the torques a model needs move by `w` of their change, and a `w`
    /// that moves smoothly from 0 to 1 blends a payload in without a torque step.
    pub fn blend(&self, o: &Self, w: f64) -> Self {
        let about_origin = |b: &Self| {
            b.inertia
                + (Matrix3::identity() * b.com.norm_squared() - b.com * b.com.transpose()) * b.mass
        };
        let mass = self.mass + (o.mass - self.mass) * w;
        let h = self.com * self.mass + (o.com * o.mass - self.com * self.mass) * w;
        let i_o = about_origin(self) + (about_origin(o) - about_origin(self)) * w;
        let com = if mass > 0.0 {
            h / mass
        } else {
            Vector3::zeros()
        };
        Self {
            mass,
            com,
            inertia: i_o
                - (Matrix3::identity() * com.norm_squared() - com * com.transpose()) * mass,
        }
    }

    /// As 10 numbers: mass, com (3), [Ixx, Iyy, Izz, Ixy, Ixz, Iyz].
    pub fn to_array(&self) -> [f64; 10] {
        let e = self.elements();
        [
            self.mass, self.com.x, self.com.y, self.com.z, e[0], e[1], e[2], e[3], e[4], e[5],
        ]
    }

    /// From [`Inertial::to_array`]'s 10 numbers.
    pub fn from_array(a: &[f64; 10]) -> Self {
        Self::from_elements(
            a[0],
            [a[1], a[2], a[3]],
            [a[4], a[5], a[6], a[7], a[8], a[9]],
        )
    }

    /// Checks that these are the parameters of a real body: finite, mass >= 0, the tensor
    /// symmetric positive semidefinite and its principal moments obeying the triangle
    /// inequality (each at most the sum of the other two), all to a relative 1e-9.
    pub fn physical(&self) -> Result<(), InertialError> {
        let finite = self.mass.is_finite()
            && self.com.iter().all(|v| v.is_finite())
            && self.inertia.iter().all(|v| v.is_finite());
        if !finite {
            return Err(InertialError::NotFinite);
        }
        if self.mass < 0.0 {
            return Err(InertialError::NegativeMass(self.mass));
        }
        let e = self.inertia.symmetric_eigenvalues();
        let tol = 1e-9 * (1e-12 + e.iter().map(|v| v.abs()).sum::<f64>());
        let asym = (self.inertia - self.inertia.transpose()).norm();
        let triangle = (0..3).all(|k| e[k] <= e[(k + 1) % 3] + e[(k + 2) % 3] + tol);
        if asym > tol || e.iter().any(|&v| v < -tol) || !triangle {
            return Err(InertialError::NotPhysical([e[0], e[1], e[2]]));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_then_transform_equals_transform_then_merge() {
        let a = Inertial::from_elements(
            2.0,
            [0.1, -0.2, 0.3],
            [0.05, 0.04, 0.03, 0.001, -0.002, 0.003],
        );
        let b =
            Inertial::from_elements(0.5, [-0.3, 0.1, 0.0], [0.01, 0.02, 0.025, 0.0, 0.0, -0.001]);
        let rot = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 2.0).into_inner();
        let p = Vector3::new(0.5, -0.4, 0.2);
        let x = a.merge(&b).transformed(&rot, &p);
        let y = a.transformed(&rot, &p).merge(&b.transformed(&rot, &p));
        assert!((x.com - y.com).norm() < 1e-14);
        assert!((x.inertia - y.inertia).norm() < 1e-14);
        assert_eq!(x.mass, 2.5);
    }

    #[test]
    fn blend_ends_at_both_bodies_and_is_linear_in_mass_first_moment_and_origin_inertia() {
        let a = Inertial::from_elements(0.5, [0.0, 0.0, 0.05], [1e-3, 1e-3, 5e-4, 0.0, 0.0, 0.0]);
        let b =
            Inertial::from_elements(2.0, [0.02, -0.01, 0.1], [4e-3, 5e-3, 3e-3, 1e-4, 0.0, 0.0]);
        for (w, want) in [(0.0, a), (1.0, b)] {
            let x = a.blend(&b, w);
            assert!((x.mass - want.mass).abs() < 1e-15 && (x.com - want.com).norm() < 1e-15);
            assert!((x.inertia - want.inertia).norm() < 1e-15);
        }
        // Halfway: half of each in every linear parameter, and a physical body.
        let h = a.blend(&b, 0.5);
        assert!((h.mass - 1.25).abs() < 1e-15);
        assert!((h.com * h.mass - (a.com * a.mass + b.com * b.mass) * 0.5).norm() < 1e-15);
        assert!(h.physical().is_ok());
        assert_eq!(Inertial::from_array(&b.to_array()), b);
    }

    #[test]
    fn unphysical_bodies_are_refused_by_rule() {
        let ok = Inertial::from_elements(1.0, [0.0; 3], [0.01, 0.01, 0.015, 0.0, 0.0, 0.0]);
        assert!(ok.physical().is_ok());
        let neg = Inertial { mass: -1.0, ..ok };
        assert_eq!(neg.physical(), Err(InertialError::NegativeMass(-1.0)));
        let nan = Inertial {
            mass: f64::NAN,
            ..ok
        };
        assert_eq!(nan.physical(), Err(InertialError::NotFinite));
        // Positive definite but I3 > I1 + I2: no mass distribution has it.
        let thin = Inertial::from_elements(1.0, [0.0; 3], [0.01, 0.01, 0.03, 0.0, 0.0, 0.0]);
        assert!(matches!(
            thin.physical(),
            Err(InertialError::NotPhysical(_))
        ));
        let indefinite = Inertial::from_elements(1.0, [0.0; 3], [0.01, 0.01, 0.01, 0.02, 0.0, 0.0]);
        assert!(matches!(
            indefinite.physical(),
            Err(InertialError::NotPhysical(_))
        ));
    }
}
