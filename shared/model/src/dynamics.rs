//! Rigid-body dynamics of a serial chain of 1 to 7 revolute joints ([`crate::chain`]): the link
//! equation tau = M(q) q'' + C(q, q') q' + g(q) (paper eq. (21)) and the gravity Lipschitz
//! constant alpha of eq. (27).
//!
//! Array index `i` (0-based) is joint `i + 1` of the chain and of the paper. Joint i's frame sits
//! at its origin in link i-1's frame and turns by q_i about its axis; link i is attached to it.
//!
//! Algorithms: recursive Newton-Euler in link frames ([`ArmModel::rnea`]), the composite rigid
//! body algorithm ([`ArmModel::mass_matrix`]), analytic partial derivatives of M for the
//! Christoffel-symbol Coriolis matrix ([`ArmModel::coriolis_matrix`]), and an energy formulation
//! of gravity ([`ArmModel::gravity`], [`ArmModel::potential_energy`]). Everything works on
//! fixed-size nalgebra types on the stack: no function here allocates. Joints past `n` are the
//! chain's padding: M = I, g = 0 and C = 0 on their rows, so `rnea` returns q'' there.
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

use nalgebra::{Matrix3, Vector3};

use crate::chain::{Chain, ChainJoint};
use crate::inertial::Inertial;
use crate::trig;
pub use crate::vector::{M7, N, V7};

/// sin and cos of each joint angle.
type Angles = [(f64, f64); N];

/// Rotation of link i's frame in link i-1's frame, R_i = R0_i Rot(axis_i, q_i) (Rodrigues), from
/// the sine and cosine of q_i.
#[inline(always)]
pub(crate) fn joint_rotation(j: &ChainJoint, (s, c): (f64, f64)) -> Matrix3<f64> {
    let a = &j.axis;
    let t = 1.0 - c;
    let turn = Matrix3::new(
        c + a.x * a.x * t,
        a.x * a.y * t - a.z * s,
        a.x * a.z * t + a.y * s,
        a.y * a.x * t + a.z * s,
        c + a.y * a.y * t,
        a.y * a.z * t - a.x * s,
        a.z * a.x * t - a.y * s,
        a.z * a.y * t + a.x * s,
        c + a.z * a.z * t,
    );
    j.origin_rot * turn
}

/// A serial arm of revolute joints with its gravity, and the payload on its tip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmModel {
    /// The chain the dynamics use: `nominal` with the payload on its last link.
    pub(crate) chain: Chain,
    nominal: Chain,
    payload: Inertial,
    pub(crate) gravity: Vector3<f64>,
}

/// Spatial motion vector in base coordinates: angular velocity and the velocity of the body point
/// that coincides with the base origin.
#[derive(Clone, Copy)]
pub(crate) struct Motion {
    pub(crate) w: Vector3<f64>,
    pub(crate) v: Vector3<f64>,
}

/// Spatial force vector in base coordinates: moment about the base origin and force.
#[derive(Clone, Copy)]
struct Force {
    n: Vector3<f64>,
    f: Vector3<f64>,
}

impl Motion {
    const ZERO: Self = Self {
        w: Vector3::new(0.0, 0.0, 0.0),
        v: Vector3::new(0.0, 0.0, 0.0),
    };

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

/// Link orientations and joint origins in base coordinates, one per joint.
pub(crate) struct Frames {
    pub(crate) rot: [Matrix3<f64>; N],
    pub(crate) org: [Vector3<f64>; N],
}

impl ArmModel {
    /// A model of `chain` under the gravity acceleration `gravity` in base coordinates [m/s^2],
    /// without payload.
    pub fn new(chain: Chain, gravity: [f64; 3]) -> Self {
        Self {
            chain,
            nominal: chain,
            payload: Inertial::ZERO,
            gravity: Vector3::from(gravity),
        }
    }

    /// The KUKA LWR4+-class default arm ([`crate::dh::lwr_default_links`]), base z up, gravity
    /// [0, 0, -9.81] m/s^2.
    pub fn lwr_default() -> Self {
        let chain = crate::dh::to_chain(&crate::dh::lwr_default_links());
        #[allow(clippy::expect_used)] // a constant table, checked by the tests
        Self::new(chain.expect("the LWR table is a chain"), [0.0, 0.0, -9.81])
    }

    /// The same arm under another gravity [m/s^2].
    pub fn with_gravity(&self, gravity: [f64; 3]) -> Self {
        Self {
            gravity: Vector3::from(gravity),
            ..*self
        }
    }

    /// Number of joints, 1 to 7.
    pub fn n(&self) -> usize {
        self.chain.n()
    }

    /// The chain without payload.
    pub fn nominal_chain(&self) -> &Chain {
        &self.nominal
    }

    /// The payload on the tip frame the dynamics include.
    pub fn payload(&self) -> &Inertial {
        &self.payload
    }

    /// Puts `payload` (in the tip frame; checked by the caller, [`Inertial::physical`]) on the
    /// tip in place of the one before. Allocation-free: a control loop may call it every cycle
    /// to blend a payload in.
    pub fn set_payload(&mut self, payload: &Inertial) {
        self.payload = *payload;
        self.chain = self.nominal.with_payload(payload);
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
    /// m_i, h_i the mass and first moment of links i..n and z_i, o_i the axis and origin of joint i.
    pub fn gravity(&self, q: &V7) -> V7 {
        let fr = self.forward(q);
        let joints = self.chain.joints();
        let mut mass = 0.0;
        let mut h = Vector3::zeros();
        let mut tau = V7::zeros();
        for i in (0..self.n()).rev() {
            let b = &joints[i].body;
            mass += b.mass;
            h += b.mass * (fr.org[i] + fr.rot[i] * b.com);
            let z = fr.rot[i] * joints[i].axis;
            tau[i] = z.dot(&self.gravity.cross(&(h - mass * fr.org[i])));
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
    /// spatial inertia of links j..n, all in base coordinates.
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

    /// sin and cos of q_i.
    pub(crate) fn angles(&self, q: &V7) -> Angles {
        let (s, c) = trig::sin_cos(q);
        core::array::from_fn(|i| (s[i], c[i]))
    }

    fn mass_matrix_at(&self, a: &Angles) -> M7 {
        let fr = self.forward_at(a);
        let s = self.joint_axes(&fr);
        let ic = self.composite_inertias(&fr);
        let n = self.n();
        let mut m = M7::identity();
        for j in 0..n {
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
        let n = self.n();
        let mut c = M7::zeros();
        for i in 0..n {
            for j in 0..n {
                let mut acc = 0.0;
                for k in 0..n {
                    acc += (dm[k][(i, j)] + dm[j][(i, k)] - dm[i][(j, k)]) * qd[k];
                }
                c[(i, j)] = 0.5 * acc;
            }
        }
        c
    }

    /// Kinetic energy 1/2 q'^T M(q) q' \[J\], summed link by link from the centre-of-mass velocity
    /// and angular velocity (independent of the CRBA), plus the padding's 1/2 q'_i^2.
    pub fn kinetic_energy(&self, q: &V7, qd: &V7) -> f64 {
        let fr = self.forward(q);
        let joints = self.chain.joints();
        let mut twist = Motion::ZERO;
        let mut ke = 0.0;
        for k in 0..N {
            if k >= self.n() {
                ke += 0.5 * qd[k] * qd[k];
                continue;
            }
            let z = fr.rot[k] * joints[k].axis;
            twist.w += z * qd[k];
            twist.v += fr.org[k].cross(&z) * qd[k];
            let b = &joints[k].body;
            let c = fr.org[k] + fr.rot[k] * b.com;
            let vc = twist.v + twist.w.cross(&c);
            let wl = fr.rot[k].transpose() * twist.w;
            ke += 0.5 * b.mass * vc.norm_squared() + 0.5 * wl.dot(&(b.inertia * wl));
        }
        ke
    }

    /// Gravitational potential energy U_g(q) = -sum_k m_k g0 . c_k(q) \[J\], zero at the base origin;
    /// g(q) = dU_g/dq (eq. (21)).
    pub fn potential_energy(&self, q: &V7) -> f64 {
        let fr = self.forward(q);
        let joints = self.chain.joints();
        let mut u = 0.0;
        for k in 0..self.n() {
            let b = &joints[k].body;
            u -= b.mass * self.gravity.dot(&(fr.org[k] + fr.rot[k] * b.com));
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
    /// - F_i = |g0 x z_1| (exact, joint 1's axis is fixed in the base) for i = 1 and |g0|
    ///   otherwise; for a base with z up and a vertical joint 1, row and column 1 vanish;
    /// - D_jk >= |z_j x (c_k - o_j)|, the distance of COM k from axis j, over all q. Splitting
    ///   c_k - o_j into the steps o_{j+1} - o_j, ..., o_k - o_{k-1}, c_k - o_k: the first turns
    ///   rigidly about axis j, so only its part across the axis counts, |a_j x p_{j+1}| with p the
    ///   origin of the next joint in link j's frame; every other step is at most its constant
    ///   length |p_l| or |com_k|. So D_jj = distance of COM j from its own axis (exact, constant),
    ///   and for k > j D_jk = |a_j x p_{j+1}| + sum_{l=j+2}^{k} |p_l| + |com_k|. (For a DH table
    ///   these are |a_j|, hypot(a_l, d_l) and the COM's distance from the previous frame's origin.)
    ///
    /// With B_ij = F_min(i,j) sum_{k >= max(i,j)} m_k D_max(i,j),k, 0 <= |H| <= B entrywise, so
    /// ||H||_2 <= || |H| ||_2 <= ||B||_2 = rho(B), the Perron root of the symmetric nonnegative B.
    /// rho(B) is bounded from above by the Collatz-Wielandt quotient max_i (B x)_i / x_i for a
    /// positive x, taken after power iteration (so it is nearly tight), times 1 + 1e-12 for
    /// rounding. Masses enter by absolute value.
    pub fn gravity_lipschitz_bound(&self) -> f64 {
        let joints = self.chain.joints();
        let n = self.n();
        let g_norm = self.gravity.norm();
        let f0 = self
            .gravity
            .cross(&(joints[0].origin_rot * joints[0].axis))
            .norm();
        // s[j] = sum_{k >= j} |m_k| D_jk
        let mut s = [0.0; N];
        for j in 0..n {
            let a = &joints[j].axis;
            let mut acc = joints[j].body.mass.abs() * a.cross(&joints[j].body.com).norm();
            if j + 1 < n {
                let mut reach = a.cross(&joints[j + 1].origin_xyz).norm();
                for k in j + 1..n {
                    if k > j + 1 {
                        reach += joints[k].origin_xyz.norm();
                    }
                    let b = &joints[k].body;
                    acc += b.mass.abs() * (reach + b.com.norm());
                }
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

    /// [`ArmModel::rnea_with`] at the joint angles' sines and cosines. Velocities and
    /// accelerations are propagated out and forces back in, each in its link's frame, through
    /// R_i of [`joint_rotation`] and the joint origins p_i (in link i-1's frame).
    fn rnea_at(&self, sc: &Angles, qd: &V7, qdd: &V7, base_accel: &Vector3<f64>) -> V7 {
        let joints = self.chain.joints();
        let n = self.n();
        let mut rot = [Matrix3::identity(); N];
        let mut force = [Vector3::zeros(); N];
        let mut moment = [Vector3::zeros(); N];
        // Angular velocity and acceleration of link i and linear acceleration of the origin of
        // joint i, all in link i's frame (the base's before the first joint).
        let mut w = Vector3::zeros();
        let mut wd = Vector3::zeros();
        let mut vd = *base_accel;
        for i in 0..n {
            let j = &joints[i];
            let r = joint_rotation(j, sc[i]);
            rot[i] = r;
            let p = &j.origin_xyz;
            let vd_origin = vd + wd.cross(p) + w.cross(&w.cross(p));
            let rt = r.transpose();
            let w_in = rt * w;
            let spin = j.axis * qd[i];
            w = w_in + spin;
            wd = rt * wd + j.axis * qdd[i] + w_in.cross(&spin);
            vd = rt * vd_origin;
            let b = &j.body;
            let vc = vd + wd.cross(&b.com) + w.cross(&w.cross(&b.com));
            force[i] = b.mass * vc;
            moment[i] = b.inertia * wd + w.cross(&(b.inertia * w));
        }
        // f, nm: force on link i from link i-1 and its moment about o_i (joint i), link i's frame.
        let mut f = Vector3::zeros();
        let mut nm = Vector3::zeros();
        let mut tau = *qdd;
        for i in (0..n).rev() {
            let j = &joints[i];
            let (f_out, n_out) = if i + 1 < n {
                let f_out = rot[i + 1] * f;
                let n_out = rot[i + 1] * nm + joints[i + 1].origin_xyz.cross(&f_out);
                (f_out, n_out)
            } else {
                (Vector3::zeros(), Vector3::zeros())
            };
            f = force[i] + f_out;
            nm = moment[i] + j.body.com.cross(&force[i]) + n_out;
            tau[i] = j.axis.dot(&nm);
        }
        tau
    }

    pub(crate) fn forward(&self, q: &V7) -> Frames {
        self.forward_at(&self.angles(q))
    }

    fn forward_at(&self, a: &Angles) -> Frames {
        let joints = self.chain.joints();
        let mut rot = [Matrix3::identity(); N];
        let mut org = [Vector3::zeros(); N];
        let (mut r, mut o) = (Matrix3::identity(), Vector3::zeros());
        for i in 0..self.n() {
            o += r * joints[i].origin_xyz;
            r *= joint_rotation(&joints[i], a[i]);
            rot[i] = r;
            org[i] = o;
        }
        Frames { rot, org }
    }

    /// Spatial axes s_i = (z_i, o_i x z_i) of the joints in base coordinates (zero past n).
    pub(crate) fn joint_axes(&self, fr: &Frames) -> [Motion; N] {
        let joints = self.chain.joints();
        core::array::from_fn(|i| {
            if i >= self.n() {
                return Motion::ZERO;
            }
            let z = fr.rot[i] * joints[i].axis;
            Motion {
                w: z,
                v: fr.org[i].cross(&z),
            }
        })
    }

    /// Spatial inertias of the composite bodies: element j holds links j..n.
    fn composite_inertias(&self, fr: &Frames) -> [SpatialInertia; N] {
        let joints = self.chain.joints();
        let mut ic = [SpatialInertia {
            m: 0.0,
            h: Vector3::zeros(),
            i: Matrix3::zeros(),
        }; N];
        let mut acc = ic[0];
        for k in (0..self.n()).rev() {
            let b = &joints[k].body;
            let r = fr.rot[k];
            let c = fr.org[k] + r * b.com;
            let icom = r * b.inertia * r.transpose();
            acc = acc.add(&SpatialInertia::from_body(b.mass, &c, &icom));
            ic[k] = acc;
        }
        ic
    }

    /// dM/dq_k for every k, analytic. For i <= j with M_ij = s_i . (I^c_j s_j): turning joint k moves
    /// the axes s_m with m > k (ds_m = s_k x s_m) and the bodies k..n (dI = s_k x* I - I s_k x). The
    /// inner product of quantities that all move rigidly together is invariant, so
    /// - k <= i: dM_ij/dq_k = 0;
    /// - i < k < j: dM_ij/dq_k = s_i . (s_k x* (I^c_j s_j));
    /// - k >= j, k > i: only bodies k..n move: dM_ij/dq_k = s_i . (s_k x* (I^c_k s_j) - I^c_k (s_k x s_j)).
    fn mass_matrix_partials(&self, q: &V7) -> [M7; N] {
        let fr = self.forward(q);
        let s = self.joint_axes(&fr);
        let ic = self.composite_inertias(&fr);
        let n = self.n();
        let fj: [Force; N] = core::array::from_fn(|j| ic[j].apply(&s[j]));
        let mut dm = [M7::zeros(); N];
        for k in 1..n {
            for j in 0..n {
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
pub(crate) mod tests {
    use super::*;
    use core::f64::consts::PI;
    use proptest::prelude::*;

    use crate::chain::rpy;
    use crate::dh::{lwr_default_links, to_chain, Link};
    use core::f64::consts::FRAC_PI_2;

    /// A deliberately irregular DH arm: nonzero a, offsets, off-axis COMs, products of inertia
    /// and a tilted gravity, so that every term of the algorithms is exercised.
    fn generic_arm() -> ArmModel {
        let a = [0.05, -0.1, 0.2, 0.0, 0.15, 0.03, 0.1];
        let alpha = [0.3, -FRAC_PI_2, 1.1, FRAC_PI_2, -0.7, 2.0, 0.4];
        let d = [0.3, 0.1, -0.25, 0.2, 0.35, -0.05, 0.08];
        let off = [0.1, -0.3, 0.7, 0.0, 1.2, -2.0, 0.5];
        let mass = [3.0, 2.5, 2.0, 1.5, 1.2, 0.8, 0.4];
        let links: [Link; 7] = core::array::from_fn(|i| {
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
        ArmModel::new(to_chain(&links).unwrap(), [1.0, -2.0, -9.5])
    }

    /// A chain no DH table describes: rpy origins, off-axis joint axes, `n` joints of 7.
    fn urdf_like_arm(n: usize) -> ArmModel {
        let joints: Vec<ChainJoint> = (0..n)
            .map(|i| {
                let f = i as f64;
                ChainJoint::new(
                    rpy(0.3 * f - 0.5, 0.7 - 0.2 * f, 1.1 * f),
                    Vector3::new(0.05 * f, -0.08, 0.2 - 0.03 * f),
                    Vector3::new(0.2 * f - 0.4, 0.6, 0.5 + 0.1 * f),
                    Inertial::from_elements(
                        2.5 - 0.3 * f,
                        [0.03, -0.02 * f, 0.1],
                        [0.04, 0.05, 0.03, 0.003, -0.002, 0.001],
                    ),
                )
            })
            .collect();
        let chain = Chain::new(&joints, rpy(0.2, -0.1, 0.4), Vector3::new(0.0, 0.01, 0.07));
        ArmModel::new(chain.unwrap(), [0.5, 1.0, -9.7])
    }

    /// The arms every test of the dynamics runs on (also the momentum's, momentum.rs).
    pub(crate) fn arms() -> [ArmModel; 4] {
        [
            ArmModel::lwr_default(),
            generic_arm(),
            urdf_like_arm(7),
            urdf_like_arm(3),
        ]
    }

    use crate::splitmix::SplitMix64 as Rng;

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
        let l = lwr_default_links();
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
        let arm = ArmModel::lwr_default();
        assert_eq!(arm.with_gravity([0.0; 3]).gravity_lipschitz_bound(), 0.0);
        let a1 = arm.gravity_lipschitz_bound();
        let a2 = arm
            .with_gravity([0.0, 0.0, -19.62])
            .gravity_lipschitz_bound();
        assert!((a2 - 2.0 * a1).abs() < 1e-9 * a2);
    }
}
