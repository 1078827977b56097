//! Rigid-body dynamics of the 7-joint arm: the link equation
//! tau = M(q) q'' + C(q, q') q' + g(q) (paper eq. (21)) and the gravity Lipschitz constant alpha of
//! eq. (27).
//!
//! The arm is described by standard (distal) Denavit-Hartenberg parameters, one [`Link`] per joint.
//! Array index `i` (0-based) is joint `i + 1` of the DH table and of the paper. Frame 0 is the base,
//! joint `i` turns about the z axis of frame `i`, and link `i` is rigidly attached to frame `i + 1`.
//!
//! Algorithms: recursive Newton-Euler ([`ArmModel::rnea`]), the composite rigid body algorithm
//! ([`ArmModel::mass_matrix`]), analytic partial derivatives of M for the Christoffel-symbol
//! Coriolis matrix ([`ArmModel::coriolis_matrix`]), and an energy formulation of gravity
//! ([`ArmModel::gravity`], [`ArmModel::potential_energy`]). Everything works on fixed-size
//! nalgebra types on the stack: no function here allocates.
//!
//! ```
//! use frictiond_model::dynamics::{ArmModel, V7};
//! let arm = ArmModel::lwr_default();
//! let q = V7::from_column_slice(&[0.1, 0.5, -0.2, -1.0, 0.3, 0.8, 0.0]);
//! let qd = V7::repeat(0.2);
//! let qdd = V7::repeat(-0.5);
//! let tau = arm.rnea(&q, &qd, &qdd);
//! let model = arm.mass_matrix(&q) * qdd + arm.coriolis_matrix(&q, &qd) * qd + arm.gravity(&q);
//! assert!((tau - model).norm() < 1e-9 * (1.0 + tau.norm()));
//! assert!(arm.mass_matrix(&q).cholesky().is_some());
//! // Upright, every centre of mass lies on the vertical axis: no gravity torque.
//! assert!(arm.gravity(&V7::zeros()).norm() < 1e-12);
//! // alpha of eq. (27) bounds the slope of g(q) [Nm/rad].
//! assert!(arm.gravity_lipschitz_bound() > 0.0);
//! ```

// The recursions are written with explicit joint indices so that they read like the equations.
#![allow(clippy::needless_range_loop)]

use core::f64::consts::FRAC_PI_2;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::trig;
pub use crate::vector::{M7, N, V7};

/// Parameters of one joint and the link it moves.
///
/// Kinematics are standard (distal) Denavit-Hartenberg: the transform from frame i-1 to frame i is
/// A_i = Rot_z(q_i + theta_offset) Trans_z(d) Trans_x(a) Rot_x(alpha). Inertial parameters are those
/// of link i, expressed in frame i (the frame at the distal end of the link).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// DH link length a, along x_i \[m\].
    pub a: f64,
    /// DH link twist alpha, about x_i \[rad\].
    pub alpha: f64,
    /// DH link offset d, along z_{i-1} \[m\].
    pub d: f64,
    /// Constant added to the joint angle: theta = q + theta_offset \[rad\].
    pub theta_offset: f64,
    /// Link mass \[kg\].
    pub mass: f64,
    /// Centre of mass of the link in frame i \[m\].
    pub com: [f64; 3],
    /// Inertia tensor about the centre of mass, frame i axes, as
    /// [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] [kg m^2]. These are tensor elements (Ixy = -integral of x y dm),
    /// so the tensor is [[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]].
    pub inertia: [f64; 6],
}

impl Link {
    fn com_vec(&self) -> Vector3<f64> {
        Vector3::new(self.com[0], self.com[1], self.com[2])
    }

    fn inertia_tensor(&self) -> Matrix3<f64> {
        let [ixx, iyy, izz, ixy, ixz, iyz] = self.inertia;
        Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz)
    }

    /// Rotation (frame i axes in frame i-1) and origin of frame i in frame i-1, from
    /// `(st, ct)`, the sine and cosine of theta = q + theta_offset, and `(sa, ca)`, those of alpha.
    fn transform(
        &self,
        (st, ct): (f64, f64),
        (sa, ca): (f64, f64),
    ) -> (Matrix3<f64>, Vector3<f64>) {
        let r = Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca);
        (r, Vector3::new(self.a * ct, self.a * st, self.d))
    }

    /// Vector from the origin of frame i-1 (on this joint's axis) to this link's centre of mass, in
    /// frame i-1 axes rotated by -theta about z. Its norm and its distance from the joint axis do
    /// not depend on q.
    fn origin_to_com_unrotated(&self) -> Vector3<f64> {
        let (sa, ca) = self.alpha.sin_cos();
        let [x, y, z] = self.com;
        Vector3::new(self.a + x, ca * y - sa * z, self.d + sa * y + ca * z)
    }
}

/// Inertia [Ixx, Iyy, Izz, 0, 0, 0] about the centre of a uniform solid cylinder of mass `m` \[kg\],
/// radius `r` \[m\] and length `l` \[m\] whose axis is frame axis `axis` (0 = x, 1 = y, 2 = z).
fn cylinder_inertia(m: f64, r: f64, l: f64, axis: usize) -> [f64; 6] {
    let along = 0.5 * m * r * r;
    let across = m * (3.0 * r * r + l * l) / 12.0;
    let mut i = [across, across, across, 0.0, 0.0, 0.0];
    i[axis] = along;
    i
}

/// sin and cos of each joint's theta = q + theta_offset.
type Angles = [(f64, f64); N];

/// What the recursions need of a link that does not depend on q, computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LinkKinematics {
    /// sin and cos of the twist alpha.
    sa: f64,
    ca: f64,
    /// The origin of frame i seen from that of frame i-1, in frame i: (a, d sin alpha,
    /// d cos alpha) [m].
    p_star: Vector3<f64>,
    /// p_star plus the centre of mass: the COM seen from the origin of frame i-1 [m].
    p_star_com: Vector3<f64>,
    /// Centre of mass in frame i [m].
    com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, frame i axes [kg m^2].
    inertia: Matrix3<f64>,
}

impl LinkKinematics {
    fn of(l: &Link) -> Self {
        let (sa, ca) = l.alpha.sin_cos();
        Self {
            sa,
            ca,
            p_star: Vector3::new(l.a, l.d * sa, l.d * ca),
            p_star_com: Vector3::new(l.a, l.d * sa, l.d * ca) + l.com_vec(),
            com: l.com_vec(),
            inertia: l.inertia_tensor(),
        }
    }

    /// R^T v: a vector of frame i-1 in frame i, with R = Rot_z(theta) Rot_x(alpha) and
    /// `(st, ct)` the sine and cosine of theta.
    #[inline(always)]
    fn child_from_parent(&self, (st, ct): (f64, f64), v: &Vector3<f64>) -> Vector3<f64> {
        let (x, y) = (ct * v.x + st * v.y, ct * v.y - st * v.x);
        Vector3::new(x, self.ca * y + self.sa * v.z, self.ca * v.z - self.sa * y)
    }

    /// R v: a vector of frame i in frame i-1.
    #[inline(always)]
    fn parent_from_child(&self, (st, ct): (f64, f64), v: &Vector3<f64>) -> Vector3<f64> {
        let (y, z) = (self.ca * v.y - self.sa * v.z, self.sa * v.y + self.ca * v.z);
        Vector3::new(ct * v.x - st * y, st * v.x + ct * y, z)
    }
}

/// A 7-joint serial arm with revolute joints: kinematics, inertial parameters and gravity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmModel {
    links: [Link; 7],
    gravity: Vector3<f64>,
    /// What RNEA needs of each link that does not depend on q.
    kinematics: [LinkKinematics; 7],
}

/// Spatial motion vector in base coordinates: angular velocity and the velocity of the body point
/// that coincides with the base origin.
#[derive(Clone, Copy)]
struct Motion {
    w: Vector3<f64>,
    v: Vector3<f64>,
}

/// Spatial force vector in base coordinates: moment about the base origin and force.
#[derive(Clone, Copy)]
struct Force {
    n: Vector3<f64>,
    f: Vector3<f64>,
}

impl Motion {
    /// Spatial cross product for motions, self x m.
    fn cross(&self, m: &Motion) -> Motion {
        Motion {
            w: self.w.cross(&m.w),
            v: self.w.cross(&m.v) + self.v.cross(&m.w),
        }
    }

    /// Spatial cross product for forces, self x* f.
    fn cross_force(&self, f: &Force) -> Force {
        Force {
            n: self.w.cross(&f.n) + self.v.cross(&f.f),
            f: self.w.cross(&f.f),
        }
    }

    /// Power pairing of a motion and a force.
    fn dot(&self, f: &Force) -> f64 {
        self.w.dot(&f.n) + self.v.dot(&f.f)
    }
}

/// Spatial inertia about the base origin: mass, first moment h = m c, rotational inertia.
#[derive(Clone, Copy)]
struct SpatialInertia {
    m: f64,
    h: Vector3<f64>,
    i: Matrix3<f64>,
}

impl SpatialInertia {
    /// From mass, centre of mass c and inertia about c (both in base coordinates), by the parallel
    /// axis theorem.
    fn from_body(m: f64, c: &Vector3<f64>, ic: &Matrix3<f64>) -> Self {
        let i = ic + m * (Matrix3::identity() * c.norm_squared() - c * c.transpose());
        Self { m, h: m * c, i }
    }

    /// Momentum of the body moving with twist `s`.
    fn apply(&self, s: &Motion) -> Force {
        Force {
            n: self.i * s.w + self.h.cross(&s.v),
            f: self.m * s.v - self.h.cross(&s.w),
        }
    }

    fn add(&self, o: &SpatialInertia) -> SpatialInertia {
        SpatialInertia {
            m: self.m + o.m,
            h: self.h + o.h,
            i: self.i + o.i,
        }
    }
}

/// Frame orientations and origins in base coordinates, frames 0..=7.
struct Frames {
    rot: [Matrix3<f64>; N + 1],
    org: [Vector3<f64>; N + 1],
}

impl Frames {
    /// Unit axis of joint i in base coordinates.
    fn axis(&self, i: usize) -> Vector3<f64> {
        self.rot[i].column(2).into_owned()
    }
}

impl ArmModel {
    /// A model from its links and the gravity acceleration in base coordinates [m/s^2].
    pub fn new(links: [Link; 7], gravity: [f64; 3]) -> Self {
        Self {
            kinematics: links.map(|l| LinkKinematics::of(&l)),
            links,
            gravity: Vector3::new(gravity[0], gravity[1], gravity[2]),
        }
    }

    /// The KUKA LWR4+-class default arm ([`ArmModel::lwr_default_links`]), base z up, gravity
    /// [0, 0, -9.81] m/s^2.
    pub fn lwr_default() -> Self {
        Self::new(Self::lwr_default_links(), [0.0, 0.0, -9.81])
    }

    /// Links of a KUKA LWR4+-class arm.
    ///
    /// Public numbers: the DH table (alpha = [pi/2, -pi/2, -pi/2, pi/2, pi/2, -pi/2, 0] rad,
    /// d = [0.3105, 0, 0.4, 0, 0.39, 0, 0.078] m, a = 0, no offsets: KUKA LWR4+ public description)
    /// and the link masses 4, 4, 3, 2.7, 1.7, 1.8, 0.3 kg (Corke's Robotics Toolbox LWR model,
    /// after Gaz, Flacco, De Luca, "Identifying the dynamic model used by the KUKA LWR: a reverse
    /// engineering approach", ICRA 2014).
    ///
    /// Derived by us, not published values: the centres of mass and the inertias. The COMs are put
    /// on the link's own centre line, so with q = 0 (arm upright) every COM lies on the base z
    /// axis: link 1 0.1 m below the shoulder; links 2 and 3 0.1 m above the shoulder and below the
    /// elbow (the two halves of the 0.4 m upper arm); links 4 and 5 0.0975 m above the elbow and
    /// below the wrist (the two halves of the 0.39 m forearm); link 6 at the wrist centre; link 7
    /// 0.02 m below the flange. Inertias are those of uniform solid cylinders of the link's mass
    /// along that centre line (radii 0.06, 0.06, 0.06, 0.055, 0.05, 0.05, 0.04 m; lengths 0.2, 0.2,
    /// 0.2, 0.195, 0.195, 0.1, 0.04 m). Replace them with identified values for a real robot.
    pub fn lwr_default_links() -> [Link; 7] {
        const ALPHA: [f64; 7] = [
            FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, 0.0,
        ];
        const D: [f64; 7] = [0.3105, 0.0, 0.4, 0.0, 0.39, 0.0, 0.078];
        const MASS: [f64; 7] = [4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3];
        // At q = 0 the y axis of frames 1 and 5 points up, that of frame 3 down, and the z axis of
        // frames 2, 4, 6, 7 up: hence the signs.
        const COM: [[f64; 3]; 7] = [
            [0.0, -0.1, 0.0],
            [0.0, 0.0, 0.1],
            [0.0, 0.1, 0.0],
            [0.0, 0.0, 0.0975],
            [0.0, -0.0975, 0.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, -0.02],
        ];
        // (radius [m], length [m], axis of the cylinder in the link frame)
        const CYL: [(f64, f64, usize); 7] = [
            (0.06, 0.2, 1),
            (0.06, 0.2, 2),
            (0.06, 0.2, 1),
            (0.055, 0.195, 2),
            (0.05, 0.195, 1),
            (0.05, 0.1, 2),
            (0.04, 0.04, 2),
        ];
        core::array::from_fn(|i| Link {
            a: 0.0,
            alpha: ALPHA[i],
            d: D[i],
            theta_offset: 0.0,
            mass: MASS[i],
            com: COM[i],
            inertia: cylinder_inertia(MASS[i], CYL[i].0, CYL[i].1, CYL[i].2),
        })
    }

    /// The links, index 0 = joint 1.
    pub fn links(&self) -> &[Link; 7] {
        &self.links
    }

    /// Gravity acceleration in base coordinates [m/s^2].
    pub fn gravity_vector(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Inverse dynamics by the recursive Newton-Euler algorithm: the joint torques \[Nm\] that
    /// produce accelerations `qdd` at `q`, `qd` with no external load,
    /// tau = M(q) q'' + C(q, q') q' + g(q) (eq. (21)).
    pub fn rnea(&self, q: &V7, qd: &V7, qdd: &V7) -> V7 {
        self.rnea_with(q, qd, qdd, &-self.gravity)
    }

    /// Gravity torques g(q) = dU/dq \[Nm\] (eq. (21)), equal to `rnea(q, 0, 0)`. Computed from the
    /// first moments of the distal composite bodies: g_i = z_i . (g0 x (h_i - m_i o_i)), with
    /// m_i, h_i the mass and first moment of links i..7 and z_i, o_i the axis and origin of joint i.
    pub fn gravity(&self, q: &V7) -> V7 {
        let fr = self.forward(q);
        let mut mass = 0.0;
        let mut h = Vector3::zeros();
        let mut tau = V7::zeros();
        for i in (0..N).rev() {
            let l = &self.links[i];
            let c = fr.org[i + 1] + fr.rot[i + 1] * l.com_vec();
            mass += l.mass;
            h += l.mass * c;
            tau[i] = fr.axis(i).dot(&self.gravity.cross(&(h - mass * fr.org[i])));
        }
        tau
    }

    /// Coriolis and centrifugal torques C(q, q') q' \[Nm\] (eq. (21)): RNEA with q'' = 0 and without
    /// gravity.
    pub fn coriolis(&self, q: &V7, qd: &V7) -> V7 {
        self.rnea_with(q, qd, &V7::zeros(), &Vector3::zeros())
    }

    /// Joint-space inertia matrix M(q) [kg m^2] (eq. (21)) by the composite rigid body algorithm:
    /// M_ij = s_i . (I^c_j s_j) for i <= j, with s_i the spatial axis of joint i and I^c_j the
    /// spatial inertia of links j..7, all in base coordinates.
    pub fn mass_matrix(&self, q: &V7) -> M7 {
        self.mass_matrix_at(&self.angles(q))
    }

    /// [`ArmModel::mass_matrix`] and [`ArmModel::rnea`] at the same `q`, which share the sines
    /// and cosines of the joint angles (the plant needs both every substep).
    pub fn mass_matrix_and_rnea(&self, q: &V7, qd: &V7, qdd: &V7) -> (M7, V7) {
        let a = self.angles(q);
        (
            self.mass_matrix_at(&a),
            self.rnea_at(&a, qd, qdd, &-self.gravity),
        )
    }

    /// sin and cos of theta_i = q_i + theta_offset_i.
    fn angles(&self, q: &V7) -> Angles {
        let (s, c) = trig::sin_cos(&V7::from_fn(|i, _| q[i] + self.links[i].theta_offset));
        core::array::from_fn(|i| (s[i], c[i]))
    }

    fn mass_matrix_at(&self, a: &Angles) -> M7 {
        let fr = self.forward_at(a);
        let s = Self::joint_axes(&fr);
        let ic = self.composite_inertias(&fr);
        let mut m = M7::zeros();
        for j in 0..N {
            let f = ic[j].apply(&s[j]);
            for i in 0..=j {
                let v = s[i].dot(&f);
                m[(i, j)] = v;
                m[(j, i)] = v;
            }
        }
        m
    }

    /// Coriolis matrix C(q, q') [kg m^2/s] of eq. (21) from the Christoffel symbols of M:
    /// C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) q'_k, so that C q' equals
    /// [`ArmModel::coriolis`] and M' - 2C is skew-symmetric. The partial derivatives of M are
    /// analytic (derivatives of the CRBA expressions), not finite differences.
    pub fn coriolis_matrix(&self, q: &V7, qd: &V7) -> M7 {
        let dm = self.mass_matrix_partials(q);
        let mut c = M7::zeros();
        for i in 0..N {
            for j in 0..N {
                let mut acc = 0.0;
                for k in 0..N {
                    acc += (dm[k][(i, j)] + dm[j][(i, k)] - dm[i][(j, k)]) * qd[k];
                }
                c[(i, j)] = 0.5 * acc;
            }
        }
        c
    }

    /// Kinetic energy 1/2 q'^T M(q) q' \[J\], summed link by link from the centre-of-mass velocity
    /// and angular velocity (independent of the CRBA).
    pub fn kinetic_energy(&self, q: &V7, qd: &V7) -> f64 {
        let fr = self.forward(q);
        let mut twist = Motion {
            w: Vector3::zeros(),
            v: Vector3::zeros(),
        };
        let mut ke = 0.0;
        for k in 0..N {
            let z = fr.axis(k);
            twist.w += z * qd[k];
            twist.v += fr.org[k].cross(&z) * qd[k];
            let l = &self.links[k];
            let r = fr.rot[k + 1];
            let c = fr.org[k + 1] + r * l.com_vec();
            let vc = twist.v + twist.w.cross(&c);
            let wl = r.transpose() * twist.w;
            ke += 0.5 * l.mass * vc.norm_squared() + 0.5 * wl.dot(&(l.inertia_tensor() * wl));
        }
        ke
    }

    /// Gravitational potential energy U_g(q) = -sum_k m_k g0 . c_k(q) \[J\], zero at the base origin;
    /// g(q) = dU_g/dq (eq. (21)).
    pub fn potential_energy(&self, q: &V7) -> f64 {
        let fr = self.forward(q);
        let mut u = 0.0;
        for k in 0..N {
            let l = &self.links[k];
            let c = fr.org[k + 1] + fr.rot[k + 1] * l.com_vec();
            u -= l.mass * self.gravity.dot(&c);
        }
        u
    }

    /// A rigorous upper bound alpha [Nm/rad] of ||dg/dq||_2 over all q, hence of the Lipschitz
    /// constant of g in eq. (27): ||g(q1) - g(q2)|| <= alpha ||q1 - q2||.
    ///
    /// Derivation. H = dg/dq is the Hessian of U_g = -sum_k m_k g0 . c_k. For joint i (axis z_i
    /// through o_i), dc_k/dq_i = z_i x (c_k - o_i) for k >= i, else 0. With i <= j, z_i and o_i do
    /// not depend on q_j when i < j, so for all i <= j
    ///   H_ij = -sum_{k >= j} m_k g0 . (z_i x (z_j x (c_k - o_j)))
    ///        = -sum_{k >= j} m_k (z_j x (c_k - o_j)) . (g0 x z_i).
    /// Hence |H_ij| <= F_i sum_{k >= j} m_k D_jk, where
    /// - F_i = |g0 x z_0| (exact, z_0 is fixed in the base) for i = 0 and |g0| otherwise;
    ///   for a base with z up, row and column 0 vanish, as they must (joint 1 is vertical);
    /// - D_jk >= |z_j x (c_k - o_j)|, the distance of COM k from axis j, over all q. Splitting
    ///   c_k - o_j into the DH steps from frame j to frame k and the step from o_k to c_k: the
    ///   step d_j z_j is along the axis and drops out, the step a_j x_{j+1} is perpendicular to it,
    ///   each step between is at most hypot(a_l, d_l) long, and |c_k - o_k| is constant. So
    ///   D_jj = distance of COM j from its own axis (exact, constant), and for k > j
    ///   D_jk = |a_j| + sum_{l=j+1}^{k-1} hypot(a_l, d_l) + |c_k - o_k|.
    ///
    /// This is the bound |g0| sum m_k R_jk with R_jk the sum of |a|, |d| and |com_k|, sharpened by
    /// the three exact observations above; it is still rigorous. With B_ij = F_min(i,j)
    /// sum_{k >= max(i,j)} m_k D_max(i,j),k, 0 <= |H| <= B entrywise, so
    /// ||H||_2 <= || |H| ||_2 <= ||B||_2 = rho(B), the Perron root of the symmetric nonnegative B.
    /// rho(B) is bounded from above by the Collatz-Wielandt quotient max_i (B x)_i / x_i for a
    /// positive x, taken after power iteration (so it is nearly tight), times 1 + 1e-12 for
    /// rounding. Masses enter by absolute value.
    pub fn gravity_lipschitz_bound(&self) -> f64 {
        let g_norm = self.gravity.norm();
        let f0 = self.gravity.cross(&Vector3::z()).norm();
        // s[j] = sum_{k >= j} |m_k| D_jk
        let mut s = [0.0; N];
        for j in 0..N {
            let e = self.links[j].origin_to_com_unrotated();
            let mut acc = self.links[j].mass.abs() * e.x.hypot(e.y);
            let mut reach = self.links[j].a.abs();
            for k in j + 1..N {
                let lk = &self.links[k];
                acc += lk.mass.abs() * (reach + lk.origin_to_com_unrotated().norm());
                reach += lk.a.hypot(lk.d);
            }
            s[j] = acc;
        }
        let b = M7::from_fn(|i, j| {
            let f = if i.min(j) == 0 { f0 } else { g_norm };
            f * s[i.max(j)]
        });
        // Power iteration on B + I (same Perron vector, no rival eigenvalue of equal modulus).
        let mut x = V7::repeat(1.0);
        for _ in 0..200 {
            let y = b * x + x;
            x = y / y.max();
        }
        let floor = 1e-12 * x.max();
        x.apply(|v| *v = v.max(floor));
        let bx = b * x;
        let mut rho: f64 = 0.0;
        for i in 0..N {
            rho = rho.max(bx[i] / x[i]);
        }
        rho * (1.0 + 1e-12)
    }

    /// RNEA with the base accelerating at `base_accel` (= -g0 to include gravity), computed in link
    /// frames.
    fn rnea_with(&self, q: &V7, qd: &V7, qdd: &V7, base_accel: &Vector3<f64>) -> V7 {
        self.rnea_at(&self.angles(q), qd, qdd, base_accel)
    }

    /// [`ArmModel::rnea_with`] at the joint angles' sines and cosines, in link frames. The rotation
    /// of joint i is R_i = Rot_z(theta_i) Rot_x(alpha_i), applied factor by factor (8 products
    /// instead of a matrix's 9 and no matrix to build), and the origin of frame i seen from frame
    /// i-1, in frame i, is the constant R_i^T p_i = (a, d sin alpha, d cos alpha).
    fn rnea_at(&self, sc: &Angles, qd: &V7, qdd: &V7, base_accel: &Vector3<f64>) -> V7 {
        let mut force = [Vector3::zeros(); N];
        let mut moment = [Vector3::zeros(); N];
        // Angular velocity and acceleration of link i and linear acceleration of the origin of
        // frame i, all in frame i.
        let mut w = Vector3::zeros();
        let mut wd = Vector3::zeros();
        let mut vd = *base_accel;
        for i in 0..N {
            let (l, k) = (&self.links[i], &self.kinematics[i]);
            let ps = &k.p_star;
            // w_prev + z q'_i and w_prev x z q'_i, with z the joint axis in frame i-1.
            let w_in = Vector3::new(w.x, w.y, w.z + qd[i]);
            let wd_in = Vector3::new(wd.x + w.y * qd[i], wd.y - w.x * qd[i], wd.z + qdd[i]);
            w = k.child_from_parent(sc[i], &w_in);
            wd = k.child_from_parent(sc[i], &wd_in);
            vd = wd.cross(ps) + w.cross(&w.cross(ps)) + k.child_from_parent(sc[i], &vd);
            let c = &k.com;
            let vc = wd.cross(c) + w.cross(&w.cross(c)) + vd;
            force[i] = l.mass * vc;
            moment[i] = k.inertia * wd + w.cross(&(k.inertia * w));
        }
        // f, n: force on link i from link i-1 and its moment about o_i (joint i), in frame i+1.
        let mut f = Vector3::zeros();
        let mut n = Vector3::zeros();
        let mut tau = V7::zeros();
        for i in (0..N).rev() {
            let k = &self.kinematics[i];
            let (f_out, n_out) = if i + 1 < N {
                let next = &self.kinematics[i + 1];
                (
                    next.parent_from_child(sc[i + 1], &f),
                    next.parent_from_child(sc[i + 1], &n),
                )
            } else {
                (Vector3::zeros(), Vector3::zeros())
            };
            f = force[i] + f_out;
            n = moment[i] + k.p_star_com.cross(&force[i]) + n_out + k.p_star.cross(&f_out);
            // z_i expressed in frame i+1 is R_i^T z = (0, sin alpha, cos alpha).
            tau[i] = k.sa * n.y + k.ca * n.z;
        }
        tau
    }

    fn forward(&self, q: &V7) -> Frames {
        self.forward_at(&self.angles(q))
    }

    fn forward_at(&self, a: &Angles) -> Frames {
        let mut rot = [Matrix3::identity(); N + 1];
        let mut org = [Vector3::zeros(); N + 1];
        for i in 0..N {
            let k = &self.kinematics[i];
            let (r, p) = self.links[i].transform(a[i], (k.sa, k.ca));
            org[i + 1] = org[i] + rot[i] * p;
            rot[i + 1] = rot[i] * r;
        }
        Frames { rot, org }
    }

    /// Spatial axes s_i = (z_i, o_i x z_i) of the joints in base coordinates.
    fn joint_axes(fr: &Frames) -> [Motion; N] {
        core::array::from_fn(|i| {
            let z = fr.axis(i);
            Motion {
                w: z,
                v: fr.org[i].cross(&z),
            }
        })
    }

    /// Spatial inertias of the composite bodies: element j holds links j..7.
    fn composite_inertias(&self, fr: &Frames) -> [SpatialInertia; N] {
        let mut ic = [SpatialInertia {
            m: 0.0,
            h: Vector3::zeros(),
            i: Matrix3::zeros(),
        }; N];
        let mut acc = ic[0];
        for k in (0..N).rev() {
            let l = &self.links[k];
            let r = fr.rot[k + 1];
            let c = fr.org[k + 1] + r * l.com_vec();
            let icom = r * l.inertia_tensor() * r.transpose();
            acc = acc.add(&SpatialInertia::from_body(l.mass, &c, &icom));
            ic[k] = acc;
        }
        ic
    }

    /// dM/dq_k for every k, analytic. For i <= j with M_ij = s_i . (I^c_j s_j): turning joint k moves
    /// the axes s_m with m > k (ds_m = s_k x s_m) and the bodies k..7 (dI = s_k x* I - I s_k x). The
    /// inner product of quantities that all move rigidly together is invariant, so
    /// - k <= i: dM_ij/dq_k = 0;
    /// - i < k < j: dM_ij/dq_k = s_i . (s_k x* (I^c_j s_j));
    /// - k >= j, k > i: only bodies k..7 move: dM_ij/dq_k = s_i . (s_k x* (I^c_k s_j) - I^c_k (s_k x s_j)).
    fn mass_matrix_partials(&self, q: &V7) -> [M7; N] {
        let fr = self.forward(q);
        let s = Self::joint_axes(&fr);
        let ic = self.composite_inertias(&fr);
        let fj: [Force; N] = core::array::from_fn(|j| ic[j].apply(&s[j]));
        let mut dm = [M7::zeros(); N];
        for k in 1..N {
            for j in 0..N {
                for i in 0..=j.min(k - 1) {
                    let v = if k < j {
                        s[i].dot(&s[k].cross_force(&fj[j]))
                    } else {
                        let moved = s[k].cross_force(&ic[k].apply(&s[j]));
                        let turned = ic[k].apply(&s[k].cross(&s[j]));
                        s[i].dot(&moved) - s[i].dot(&turned)
                    };
                    dm[k][(i, j)] = v;
                    dm[k][(j, i)] = v;
                }
            }
        }
        dm
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;
    use proptest::prelude::*;

    /// A deliberately irregular arm: nonzero a, offsets, off-axis COMs, products of inertia and a
    /// tilted gravity, so that every term of the algorithms is exercised.
    fn generic_arm() -> ArmModel {
        let a = [0.05, -0.1, 0.2, 0.0, 0.15, 0.03, 0.1];
        let alpha = [0.3, -FRAC_PI_2, 1.1, FRAC_PI_2, -0.7, 2.0, 0.4];
        let d = [0.3, 0.1, -0.25, 0.2, 0.35, -0.05, 0.08];
        let off = [0.1, -0.3, 0.7, 0.0, 1.2, -2.0, 0.5];
        let mass = [3.0, 2.5, 2.0, 1.5, 1.2, 0.8, 0.4];
        let links = core::array::from_fn(|i| {
            let f = i as f64;
            Link {
                a: a[i],
                alpha: alpha[i],
                d: d[i],
                theta_offset: off[i],
                mass: mass[i],
                com: [0.02 * f - 0.05, 0.04 - 0.01 * f, 0.03 * (f - 3.0)],
                inertia: [
                    0.05 + 0.01 * f,
                    0.04 + 0.005 * f,
                    0.03 + 0.002 * f,
                    0.004,
                    -0.003,
                    0.002,
                ],
            }
        });
        ArmModel::new(links, [1.0, -2.0, -9.5])
    }

    fn arms() -> [ArmModel; 2] {
        [ArmModel::lwr_default(), generic_arm()]
    }

    /// SplitMix64: a small seeded generator for the loops that do not use proptest.
    struct Rng(u64);
    impl Rng {
        fn next_f64(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64
        }
        fn v7(&mut self, lo: f64, hi: f64) -> V7 {
            V7::from_fn(|_, _| lo + (hi - lo) * self.next_f64())
        }
    }

    fn v7(a: [f64; 7]) -> V7 {
        V7::from_column_slice(&a)
    }

    fn angles() -> impl Strategy<Value = [f64; 7]> {
        proptest::array::uniform7(-PI..PI)
    }

    fn rates() -> impl Strategy<Value = [f64; 7]> {
        proptest::array::uniform7(-3.0..3.0f64)
    }

    fn close(a: &V7, b: &V7, rel: f64) -> bool {
        (a - b).norm() <= rel * (1.0 + a.norm().max(b.norm()))
    }

    /// Central-difference Jacobian of g.
    fn gravity_jacobian(arm: &ArmModel, q: &V7) -> M7 {
        let h = 1e-6;
        let mut jac = M7::zeros();
        for j in 0..N {
            let mut qp = *q;
            let mut qm = *q;
            qp[j] += h;
            qm[j] -= h;
            jac.set_column(j, &((arm.gravity(&qp) - arm.gravity(&qm)) / (2.0 * h)));
        }
        jac
    }

    proptest! {
        #[test]
        fn mass_matrix_is_symmetric_positive_definite(q in angles()) {
            for arm in arms() {
                let m = arm.mass_matrix(&v7(q));
                prop_assert!((m - m.transpose()).norm() <= 1e-12 * m.norm());
                prop_assert!(m.cholesky().is_some());
                prop_assert!(m.symmetric_eigenvalues().min() > 1e-6);
            }
        }

        #[test]
        fn rnea_at_rest_equals_gravity(q in angles()) {
            for arm in arms() {
                let q = v7(q);
                let z = V7::zeros();
                prop_assert!(close(&arm.rnea(&q, &z, &z), &arm.gravity(&q), 1e-9));
            }
        }

        #[test]
        fn rnea_equals_m_qdd_plus_c_qd_plus_g(q in angles(), qd in rates(), qdd in rates()) {
            for arm in arms() {
                let (q, qd, qdd) = (v7(q), v7(qd), v7(qdd));
                let tau = arm.rnea(&q, &qd, &qdd);
                let m = arm.mass_matrix(&q);
                let g = arm.gravity(&q);
                let by_matrix = m * qdd + arm.coriolis_matrix(&q, &qd) * qd + g;
                let by_vector = m * qdd + arm.coriolis(&q, &qd) + g;
                prop_assert!(close(&tau, &by_matrix, 1e-9));
                prop_assert!(close(&tau, &by_vector, 1e-9));
            }
        }

        #[test]
        fn mass_matrix_columns_match_rnea(q in angles()) {
            // CRBA against RNEA with gravity off and q' = 0: column j is the response to e_j.
            for arm in arms() {
                let q = v7(q);
                let m = arm.mass_matrix(&q);
                for j in 0..N {
                    let col = arm.rnea_with(&q, &V7::zeros(), &V7::ith(j, 1.0), &Vector3::zeros());
                    prop_assert!(close(&col, &m.column(j).into_owned(), 1e-10));
                }
            }
        }

        #[test]
        fn kinetic_energy_is_half_qd_m_qd(q in angles(), qd in rates()) {
            for arm in arms() {
                let (q, qd) = (v7(q), v7(qd));
                let ke = arm.kinetic_energy(&q, &qd);
                let quad = 0.5 * qd.dot(&(arm.mass_matrix(&q) * qd));
                prop_assert!((ke - quad).abs() <= 1e-10 * (1.0 + ke.abs()));
            }
        }
    }

    #[test]
    fn mass_matrix_partials_match_finite_differences() {
        let mut rng = Rng(7);
        let h = 1e-6;
        for arm in arms() {
            for _ in 0..50 {
                let q = rng.v7(-PI, PI);
                let dm = arm.mass_matrix_partials(&q);
                for k in 0..N {
                    let mut qp = q;
                    let mut qm = q;
                    qp[k] += h;
                    qm[k] -= h;
                    let fd = (arm.mass_matrix(&qp) - arm.mass_matrix(&qm)) / (2.0 * h);
                    assert!((fd - dm[k]).norm() < 1e-7 * (1.0 + fd.norm()), "k = {k}");
                }
            }
        }
    }

    #[test]
    fn mdot_minus_two_c_is_skew_symmetric() {
        let mut rng = Rng(11);
        let h = 1e-6;
        for arm in arms() {
            for _ in 0..100 {
                let q = rng.v7(-PI, PI);
                let qd = rng.v7(-3.0, 3.0);
                let mdot =
                    (arm.mass_matrix(&(q + qd * h)) - arm.mass_matrix(&(q - qd * h))) / (2.0 * h);
                let c = arm.coriolis_matrix(&q, &qd);
                let s = mdot - 2.0 * c;
                assert!((s + s.transpose()).norm() < 1e-6 * (1.0 + mdot.norm()));
                // And the skew part is not trivially zero: C carries real information.
                assert!(c.norm() > 1e-6);
            }
        }
    }

    #[test]
    fn power_balance_dke_dt_equals_qd_dot_tau_minus_g() {
        // Along q(t) = q + t q' + t^2/2 q'', d/dt KE = q'^T (tau - g) at t = 0.
        let mut rng = Rng(13);
        let h = 1e-5;
        for arm in arms() {
            for _ in 0..100 {
                let q = rng.v7(-PI, PI);
                let qd = rng.v7(-3.0, 3.0);
                let qdd = rng.v7(-3.0, 3.0);
                let ke = |t: f64| {
                    arm.kinetic_energy(&(q + qd * t + qdd * (0.5 * t * t)), &(qd + qdd * t))
                };
                let dke = (ke(h) - ke(-h)) / (2.0 * h);
                let power = qd.dot(&(arm.rnea(&q, &qd, &qdd) - arm.gravity(&q)));
                assert!(
                    (dke - power).abs() < 1e-6 * (1.0 + power.abs()),
                    "{dke} vs {power}"
                );
            }
        }
    }

    #[test]
    fn gravity_is_gradient_of_potential_energy() {
        let mut rng = Rng(17);
        let h = 1e-6;
        for arm in arms() {
            for _ in 0..100 {
                let q = rng.v7(-PI, PI);
                let g = arm.gravity(&q);
                let grad = V7::from_fn(|j, _| {
                    let mut qp = q;
                    let mut qm = q;
                    qp[j] += h;
                    qm[j] -= h;
                    (arm.potential_energy(&qp) - arm.potential_energy(&qm)) / (2.0 * h)
                });
                assert!((g - grad).norm() < 1e-6 * (1.0 + g.norm()), "{g} vs {grad}");
            }
        }
    }

    #[test]
    fn gravity_upright_is_zero() {
        let arm = ArmModel::lwr_default();
        let g = arm.gravity(&V7::zeros());
        assert!(g.norm() < 1e-12, "{g}");
        assert!(arm.rnea(&V7::zeros(), &V7::zeros(), &V7::zeros()).norm() < 1e-12);
    }

    #[test]
    fn gravity_arm_horizontal_matches_hand_calculation() {
        // q2 = pi/2 turns the whole arm above the shoulder about -y0 until it points along -x0.
        // Raising q2 then lowers every COM, so joint 2 needs tau_2 = -g0 sum m_k r_k with r_k the
        // horizontal distance of COM k from the shoulder; the elbow axis (joint 4) is +y0 and
        // raising q4 lifts the forearm: tau_4 = +g0 sum_{k >= 4} m_k (r_k - d3).
        let arm = ArmModel::lwr_default();
        let l = arm.links();
        let g0 = 9.81;
        let (d3, d5, d7) = (l[2].d, l[4].d, l[6].d);
        // Lever arms of links 2..7 along the arm, from the DH numbers and the COMs in their frames
        // (frame 3's y axis points back toward the shoulder, frame 5's forward, away from it).
        let r = [
            l[1].com[2],
            d3 - l[2].com[1],
            d3 + l[3].com[2],
            d3 + d5 + l[4].com[1],
            d3 + d5 + l[5].com[2],
            d3 + d5 + d7 + l[6].com[2],
        ];
        let by_hand = [0.1, 0.3, 0.4975, 0.6925, 0.79, 0.848];
        for (a, b) in r.iter().zip(by_hand) {
            assert!((a - b).abs() < 1e-12, "{r:?}");
        }
        let mut tau2 = 0.0;
        let mut tau4 = 0.0;
        for (k, rk) in r.iter().enumerate() {
            tau2 -= g0 * l[k + 1].mass * rk;
            if k + 1 >= 3 {
                tau4 += g0 * l[k + 1].mass * (rk - d3);
            }
        }
        // Joint 6 (axis -y0 at the wrist) carries link 7's COM 0.058 m beyond it.
        let tau6 = -g0 * l[6].mass * (d7 + l[6].com[2]);
        let q = v7([0.0, FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let g = arm.gravity(&q);
        let expect = v7([0.0, tau2, 0.0, tau4, 0.0, tau6, 0.0]);
        assert!((g - expect).norm() < 1e-9, "{g} vs {expect}");
        assert!((tau2 + 53.924589).abs() < 1e-5, "{tau2}");
        assert!(close(
            &arm.rnea(&q, &V7::zeros(), &V7::zeros()),
            &expect,
            1e-12
        ));
    }

    #[test]
    fn gravity_lipschitz_bound_dominates_jacobian_norm() {
        let mut rng = Rng(19);
        for (n, arm) in arms().iter().enumerate() {
            let alpha = arm.gravity_lipschitz_bound();
            let mut worst: f64 = 0.0;
            let mut samples: [V7; 3] = [V7::zeros(); 3];
            samples[1][1] = FRAC_PI_2;
            samples[2][1] = FRAC_PI_2;
            samples[2][3] = 0.1;
            for i in 0..3000 {
                let q = if i < 3 { samples[i] } else { rng.v7(-PI, PI) };
                let jac = gravity_jacobian(arm, &q);
                // dg/dq is a Hessian: symmetric.
                assert!((jac - jac.transpose()).norm() < 1e-5 * (1.0 + jac.norm()));
                worst = worst.max(jac.singular_values().max());
            }
            assert!(alpha >= worst, "arm {n}: bound {alpha} < sampled {worst}");
            if n == 0 {
                assert!(alpha < 20.0 * worst, "bound {alpha} vs sampled {worst}");
            }
        }
    }

    #[test]
    fn gravity_lipschitz_bound_scales_with_gravity() {
        let links = ArmModel::lwr_default_links();
        assert_eq!(
            ArmModel::new(links, [0.0; 3]).gravity_lipschitz_bound(),
            0.0
        );
        let a1 = ArmModel::new(links, [0.0, 0.0, -9.81]).gravity_lipschitz_bound();
        let a2 = ArmModel::new(links, [0.0, 0.0, -19.62]).gravity_lipschitz_bound();
        assert!((a2 - 2.0 * a1).abs() < 1e-9 * a2);
    }

    #[test]
    fn link_round_trips_through_toml_and_rejects_unknown_fields() {
        let link = ArmModel::lwr_default_links()[2];
        let text = toml::to_string(&link).unwrap();
        assert_eq!(toml::from_str::<Link>(&text).unwrap(), link);
        let bad = text + "\nlength = 1.0\n";
        assert!(toml::from_str::<Link>(&bad).is_err());
    }
}
