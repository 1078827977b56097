//! The friction observer of paper Sec. II.A, per motor in motor coordinates.
//!
//! Continuous form, eqs. (5)-(6): with the observer state z (an estimated motor velocity),
//! J_m z' = u_m - tau_am - tau_f_hat and tau_f_hat = L J_m (z - theta_m'), so that
//! tau_f_hat = tau_fm / (s/L + 1) (eq. 7): the true friction through a first-order low-pass of
//! bandwidth L. No rigid-body model enters.
//!
//! Discretisation: z' = -L z + (u_m - tau_am) / J_m + L theta_m' is integrated exactly over each
//! cycle, with u_m held (it is: the torque applied during the cycle, after scaling and
//! saturation, so saturation is never mistaken for friction) and tau_am and theta_m' linear
//! between their samples. With phi = e^{-L T}, c1 = 1 - (1 - phi) / (L T), c0 = 1 - phi - c1:
//!
//! z_k = phi z_{k-1} + (1 - phi) / (L J_m) u_{k-1} - (c0 tau_am,k-1 + c1 tau_am,k) / (L J_m)
//!       + c0 v_{k-1} + c1 v_k,      tau_f_hat,k = L J_m (z_k - v_k).
//!
//! For a held friction step at constant velocity this reproduces 1 - e^{-L t} exactly, for any
//! L T (forward Euler would give (1 - L T)^k, unstable above L T = 2).
//!
//! ```
//! use frictiond::observer::FrictionObserver;
//! use frictiond_shared::dynamics::V7;
//! let (l, j_m, dt) = (V7::repeat(700.0), V7::repeat(0.3), 1.0 / 3000.0);
//! let mut obs = FrictionObserver::new(&l, &j_m, dt);
//! let v = V7::repeat(0.2);
//! obs.reset(&v, &V7::zeros(), &V7::zeros());
//! // The motor keeps its speed although 2 Nm more torque is applied: 2 Nm of friction.
//! let u = V7::repeat(2.0);
//! let mut est = V7::zeros();
//! for _ in 0..100 {
//!     est = obs.update(&u, &V7::zeros(), &v, dt);
//! }
//! assert!((est[0] - 2.0).abs() < 1e-6);
//! ```

use frictiond_shared::dynamics::V7;

/// Discrete-time coefficients of one cycle length.
#[derive(Debug, Clone, Copy)]
struct Coefficients {
    phi: V7,
    c0: V7,
    c1: V7,
    /// (1 - phi) / (L J_m)
    b_u: V7,
}

impl Coefficients {
    fn new(l: &V7, j_m: &V7, dt: f64) -> Self {
        let phi = l.map(|l| (-l * dt).exp());
        let c1 = V7::from_fn(|i, _| 1.0 - (1.0 - phi[i]) / (l[i] * dt));
        let c0 = V7::from_fn(|i, _| 1.0 - phi[i] - c1[i]);
        let b_u = V7::from_fn(|i, _| (1.0 - phi[i]) / (l[i] * j_m[i]));
        Self { phi, c0, c1, b_u }
    }
}

/// The friction observer of eqs. (5)-(7) for every motor.
#[derive(Debug, Clone)]
pub struct FrictionObserver {
    l: V7,
    j_m: V7,
    dt_nominal: f64,
    nominal: Coefficients,
    z: V7,
    v_prev: V7,
    tau_am_prev: V7,
    tau_f_hat: V7,
}

impl FrictionObserver {
    /// An observer with gains `l` [1/s] and motor inertias `j_m` [kg m^2] for the nominal cycle
    /// time `dt` [s].
    pub fn new(l: &V7, j_m: &V7, dt: f64) -> Self {
        Self {
            l: *l,
            j_m: *j_m,
            dt_nominal: dt,
            nominal: Coefficients::new(l, j_m, dt),
            z: V7::zeros(),
            v_prev: V7::zeros(),
            tau_am_prev: V7::zeros(),
            tau_f_hat: V7::zeros(),
        }
    }

    /// (Re)starts at motor velocity `v` [rad/s] and joint torque `tau_am` [Nm] (motor
    /// coordinates) with the estimate `tau_f_hat` [Nm]: zero for a reset, the last or a model
    /// value for a bumpless warm start.
    pub fn reset(&mut self, v: &V7, tau_am: &V7, tau_f_hat: &V7) {
        self.z = v + tau_f_hat.component_div(&self.l.component_mul(&self.j_m));
        self.v_prev = *v;
        self.tau_am_prev = *tau_am;
        self.tau_f_hat = *tau_f_hat;
    }

    /// One cycle: `u_applied` [Nm] is the motor torque applied since the previous sample,
    /// `tau_am` [Nm] and `v` [rad/s] the new joint torque (motor coordinates) and motor velocity,
    /// `dt` [s] the time since the previous sample. Returns tau_f_hat [Nm], eq. (6).
    pub fn update(&mut self, u_applied: &V7, tau_am: &V7, v: &V7, dt: f64) -> V7 {
        let c = if dt == self.dt_nominal {
            self.nominal
        } else {
            Coefficients::new(&self.l, &self.j_m, dt)
        };
        let lj = self.l.component_mul(&self.j_m);
        self.z = c.phi.component_mul(&self.z) + c.b_u.component_mul(u_applied)
            - (c.c0.component_mul(&self.tau_am_prev) + c.c1.component_mul(tau_am))
                .component_div(&lj)
            + c.c0.component_mul(&self.v_prev)
            + c.c1.component_mul(v);
        self.v_prev = *v;
        self.tau_am_prev = *tau_am;
        self.tau_f_hat = lj.component_mul(&(self.z - v));
        self.tau_f_hat
    }

    /// The last estimate tau_f_hat [Nm].
    pub fn tau_f_hat(&self) -> &V7 {
        &self.tau_f_hat
    }
}
