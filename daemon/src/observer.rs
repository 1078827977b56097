//! The friction observer of paper Sec. II.A, per motor in motor coordinates.
//!
//! Continuous form, eqs. (5)-(6): with the observer state z (an estimated motor velocity),
//! J_m z' = u_m - tau_am - tau_f_hat and tau_f_hat = L J_m (z - theta_m'), so that
//! tau_f_hat = tau_fm / (s/L + 1) (eq. (7)): the true friction through a first-order low-pass of
//! bandwidth L. No rigid-body model enters.
//!
//! What it is fed: the net motor torque n = u_m - tau_am in two parts, `held` (constant over
//! the interval since the previous sample: zero-order hold) and `linear` (given at each sample,
//! linear in between: first-order hold), and the motor velocity v = theta_m' at each sample,
//! linear in between. The controller (controller.rs) passes all of n as `linear`: the
//! interval-mean net torque u_applied - (tau_am,k-1 + tau_am,k) / 2 through the velocity's
//! low-pass, so torque and velocity describe the same interval through the same filter and
//! acceleration is not mistaken for friction; `held` is 0 there. A bridge-level use with the
//! raw signals would pass the applied torque as `held` and -tau_am as `linear`.
//!
//! Discretisation: z' = -L z + n / J_m + L v is integrated exactly over each interval of length
//! T under those holds. With phi = e^{-L T}, c1 = 1 - (1 - phi) / (L T), c0 = 1 - phi - c1,
//! h the held part over the interval and l the linear part at its two ends:
//!
//! z_k = phi z_{k-1} + (1 - phi) / (L J_m) h_k + (c0 l_{k-1} + c1 l_k) / (L J_m)
//!       + c0 v_{k-1} + c1 v_k,      tau_f_hat,k = L J_m (z_k - v_k).
//!
//! For a held friction step at constant velocity this reproduces 1 - e^{-L t} exactly, for any
//! L T (forward Euler would give (1 - L T)^k, unstable above L T = 2).
//!
//! ```
//! use frictiond::observer::FrictionObserver;
//! use frictiond_model::dynamics::V7;
//! let (l, j_m, dt) = (V7::repeat(700.0), V7::repeat(0.3), 1.0 / 3000.0);
//! let mut obs = FrictionObserver::new(&l, &j_m, dt);
//! let v = V7::repeat(0.2);
//! obs.reset(&v, &V7::zeros(), &V7::zeros());
//! // The motor keeps its speed although 2 Nm more torque is applied: 2 Nm of friction.
//! let held = V7::repeat(2.0);
//! let mut est = V7::zeros();
//! for _ in 0..100 {
//!     est = obs.update(&held, &V7::zeros(), &v, dt);
//! }
//! assert!((est[0] - 2.0).abs() < 1e-6);
//! ```

use frictiond_model::dynamics::V7;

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
    /// The linear part of the net torque at the previous sample [Nm].
    linear_prev: V7,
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
            linear_prev: V7::zeros(),
        }
    }

    /// (Re)starts at motor velocity `v` [rad/s] with the linear part of the net torque at
    /// `linear` [Nm] (motor coordinates) and the estimate `tau_f_hat` [Nm]: zero for a reset,
    /// the last or a model value for a bumpless warm start.
    pub fn reset(&mut self, v: &V7, linear: &V7, tau_f_hat: &V7) {
        self.z = v + tau_f_hat.component_div(&self.l.component_mul(&self.j_m));
        self.v_prev = *v;
        self.linear_prev = *linear;
    }

    /// One cycle (module docs): `held` [Nm] the part of the net motor torque u_m - tau_am held
    /// since the previous sample, `linear` [Nm] the part linear between samples at this one,
    /// `v` [rad/s] the motor velocity now, `dt` [s] the time since the previous sample. Returns
    /// tau_f_hat [Nm], eq. (6).
    pub fn update(&mut self, held: &V7, linear: &V7, v: &V7, dt: f64) -> V7 {
        let c = if dt == self.dt_nominal {
            self.nominal
        } else {
            Coefficients::new(&self.l, &self.j_m, dt)
        };
        let lj = self.l.component_mul(&self.j_m);
        self.z = c.phi.component_mul(&self.z)
            + c.b_u.component_mul(held)
            + (c.c0.component_mul(&self.linear_prev) + c.c1.component_mul(linear))
                .component_div(&lj)
            + c.c0.component_mul(&self.v_prev)
            + c.c1.component_mul(v);
        self.v_prev = *v;
        self.linear_prev = *linear;
        lj.component_mul(&(self.z - v))
    }
}

crate::snapshot!(FrictionObserver {
    z,
    v_prev,
    linear_prev
});

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const J: f64 = 0.3;
    const L: f64 = 700.0;

    fn observer(lt: f64) -> (FrictionObserver, f64) {
        let dt = lt / L;
        (
            FrictionObserver::new(&V7::repeat(L), &V7::repeat(J), dt),
            dt,
        )
    }

    /// A friction step F from t = 0 gives F (1 - e^{-L t}) within 1 % of F, both while the
    /// motor is held at constant speed and while friction decelerates a free motor.
    #[test]
    fn friction_step_follows_one_minus_exp_minus_l_t() {
        let f = 2.0;
        for lt in [0.1, 0.23, 0.7] {
            for free in [false, true] {
                let (mut obs, dt) = observer(lt);
                let v0 = 1.0;
                obs.reset(&V7::repeat(v0), &V7::zeros(), &V7::zeros());
                let mut worst = 0.0f64;
                for k in 1..=(10.0 / lt) as usize {
                    let t = k as f64 * dt;
                    // Held: the drive supplies the friction torque, the speed stays. Free: no
                    // torque, friction decelerates the motor (point samples of its velocity).
                    let (u, v) = if free { (0.0, v0 - f / J * t) } else { (f, v0) };
                    let est = obs.update(&V7::repeat(u), &V7::zeros(), &V7::repeat(v), dt)[0];
                    worst = worst.max((est - f * (1.0 - (-L * t).exp())).abs());
                }
                assert!(
                    worst <= 0.01 * f,
                    "L*T = {lt}, free = {free}: error {worst}"
                );
            }
        }
    }

    /// Forward Euler, z += dt ((u - tau_am)/J - L (z - v)), fails the same check at L T = 0.7:
    /// the test can tell a wrong discretisation.
    #[test]
    fn forward_euler_would_fail_the_step_check() {
        let (lt, f) = (0.7, 2.0);
        let dt = lt / L;
        let (mut z, v) = (1.0, 1.0);
        let mut worst = 0.0f64;
        for k in 1..20 {
            let est = L * J * (z - v);
            worst = worst.max((est - f * (1.0 - (-L * (k - 1) as f64 * dt).exp())).abs());
            z += dt * (f / J - L * (z - v));
        }
        assert!(worst > 0.01 * f);
    }

    /// Friction A sin(L t) passes with the gain and phase of 1 / (s/L + 1) at omega = L:
    /// -3 dB (1/sqrt 2) and -45 deg, within 2 %, for the L T of the shipped configurations
    /// (0.13 - 0.35). At L T = 0.7 a period has only 9 samples and the linear interpolation of
    /// the sampled torque costs 4 % of gain.
    #[test]
    fn sinusoidal_friction_at_omega_l_is_minus_3_db_and_minus_45_deg() {
        for lt in [0.1, 0.23, 0.35] {
            let (mut obs, dt) = observer(lt);
            let a = 1.5;
            let v = V7::repeat(0.3);
            // Constant speed: the joint torque tau_am = -friction balances the friction, which
            // the observer sees in the linear part of the net torque, -tau_am.
            obs.reset(&v, &V7::zeros(), &V7::zeros());
            let period = 2.0 * core::f64::consts::PI / L;
            let settle = (20.0 * period / dt) as usize;
            let n = (40.0 * period / dt).round() as usize;
            let (mut s, mut c, mut count) = (0.0, 0.0, 0);
            for k in 1..=settle + n {
                let t = k as f64 * dt;
                let friction = a * (L * t).sin();
                let est = obs.update(&V7::zeros(), &V7::repeat(friction), &v, dt)[0];
                if k > settle {
                    s += est * (L * t).sin();
                    c += est * (L * t).cos();
                    count += 1;
                }
            }
            let (s, c) = (2.0 * s / count as f64, 2.0 * c / count as f64);
            let gain = (s * s + c * c).sqrt() / a;
            let phase = c.atan2(s).to_degrees();
            assert!(
                (gain - 0.5f64.sqrt()).abs() <= 0.02 * 0.5f64.sqrt(),
                "L*T = {lt}: gain {gain}"
            );
            assert!(
                (phase + 45.0).abs() <= 0.02 * 45.0,
                "L*T = {lt}: phase {phase}"
            );
        }
    }

    #[test]
    fn warm_start_is_bumpless() {
        let (mut obs, dt) = observer(0.23);
        let v = V7::repeat(0.5);
        let tau = V7::repeat(3.0);
        obs.reset(&v, &V7::zeros(), &tau);
        // The motor keeps its speed with 3 Nm applied: the estimate stays at 3 Nm from the start.
        for _ in 0..10 {
            let est = obs.update(&tau, &V7::zeros(), &v, dt);
            assert!((est - tau).norm() < 1e-9);
        }
    }

    fn sgn(x: f64) -> f64 {
        if x > 0.0 {
            1.0
        } else if x < 0.0 {
            -1.0
        } else {
            0.0
        }
    }

    proptest! {
        /// On random motions of a motor with Coulomb and viscous friction (a plant whose torque
        /// and friction are held over each cycle, which the discretisation is exact for):
        /// the Coulomb part of the estimate satisfies eq. (15), theta_m' (tau_f_hat,c - tau_f,c)
        /// <= 0 with |tau_f_hat,c| <= f_c, and P_fric of eqs. (17)-(18) is <= 0.
        #[test]
        fn compensation_is_passive_for_coulomb_and_viscous_friction(
            torques in prop::collection::vec(-20.0f64..20.0, 50..400),
            f_c in 0.1f64..10.0, f_v in 0.0f64..30.0, lt in 0.05f64..1.0,
        ) {
            let (mut obs, dt) = observer(lt);
            let phi = (-L * dt).exp();
            let mut v = 0.0;
            let mut nu = 0.0;
            obs.reset(&V7::zeros(), &V7::zeros(), &V7::zeros());
            let mut tau_c_hat_filter = 0.0;
            for k in 0..torques.len() {
                // Drive torque changes every 10 cycles: segments of motion and reversals.
                let u = torques[k / 10 * 10];
                let tau_c = f_c * sgn(v);
                let tau_f = tau_c + f_v * v;
                let v_next = v + dt * (u - tau_f) / J;
                let est = obs.update(&V7::repeat(u), &V7::zeros(), &V7::repeat(v_next), dt)[0];
                // The viscous part of the estimate is f_v nu (eqs. (12)-(14)), nu the filtered speed.
                nu = phi * nu + (1.0 - phi) * v;
                tau_c_hat_filter = phi * tau_c_hat_filter + (1.0 - phi) * tau_c;
                let tau_c_hat = est - f_v * nu;
                prop_assert!((tau_c_hat - tau_c_hat_filter).abs() < 1e-6 * (1.0 + f_c), "linearity");
                v = v_next;
                let tau_c_now = f_c * sgn(v);
                prop_assert!(tau_c_hat.abs() <= f_c * (1.0 + 1e-9) + 1e-9);
                prop_assert!(v * (tau_c_hat - tau_c_now) <= 1e-9, "eq. (15): v {} est {}", v, tau_c_hat);
                let p_fric = v * (est - (tau_c_now + f_v * v)) + f_v * nu * (v - nu);
                prop_assert!(p_fric <= 1e-9, "eq. (18): P_fric {}", p_fric);
            }
        }
    }
}
