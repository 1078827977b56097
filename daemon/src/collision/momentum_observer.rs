//! The link-side generalized-momentum observer (De Luca, Albu-Schaeffer, Haddadin, Hirzinger,
//! IROS 2006, the paper's ref. [10]), per joint, link coordinates.
//!
//! Continuous form: with p = M(q) q' and beta = g(q) - C(q, q')^T q'
//! ([`frictiond_model::momentum`]), the link equation (21) with an external torque gives
//! p' = tau_J - beta + tau_ext, and
//!
//! r = K_O (p - p(0) - integral of (tau_J - beta + r) dt),
//!
//! so r' = K_O (tau_ext - r): r is the external torque through 1/(s/K_O + 1). tau_J is the
//! torque the joint passes to its link, the measured elastic torque plus the joint damping,
//! tau + D K^-1 tau' (eq. (22)): measured after the gearbox, so motor friction does not enter.
//!
//! Discretisation. Over one sample interval T the momentum balance gives the impulse the known
//! torques do not explain, dp_k - T (d_{k-1} + d_k) / 2 with d = tau_J - beta (trapezoidal);
//! dividing by T is the interval-mean external torque. r' = K_O (tau_ext - r) is then integrated
//! exactly with tau_ext held at that mean: with phi = e^{-K_O T},
//!
//! r_k = phi r_{k-1} + (1 - phi) (dp_k - T (d_{k-1} + d_k) / 2) / T.
//!
//! For a constant external torque on an exact model this is 1 - e^{-K_O t} at every sample, for
//! any K_O T (forward Euler would give (1 - K_O T)^k). Written in increments, nothing grows with
//! the run's length (the integral form keeps p(0) and a growing integral).
//!
//! ```
//! use frictiond::collision::MomentumObserver;
//! use frictiond_model::dynamics::V7;
//! let (k_o, dt) = (V7::repeat(200.0), 1e-3);
//! let mut obs = MomentumObserver::new(&k_o, dt);
//! obs.reset(&V7::zeros(), &V7::zeros());
//! // 3 Nm pushes a free unit inertia: p grows by 3 T per sample; tau_J - beta = 0.
//! let mut r = V7::zeros();
//! for k in 1..=20 {
//!     r = obs.update(&V7::repeat(3.0 * k as f64 * dt), &V7::zeros(), dt);
//! }
//! let expected = 3.0 * (1.0 - (-200.0f64 * 20.0 * dt).exp());
//! assert!((r[0] - expected).abs() < 1e-12);
//! ```

use frictiond_model::dynamics::V7;

/// The observer of every joint.
#[derive(Debug, Clone)]
pub struct MomentumObserver {
    k_o: V7,
    dt_nominal: f64,
    /// e^{-K_O T} at the nominal cycle time.
    phi_nominal: V7,
    p_prev: V7,
    drive_prev: V7,
    r: V7,
}

impl MomentumObserver {
    /// Gains K_O per joint [1/s] at the nominal cycle time `dt` [s].
    pub fn new(k_o: &V7, dt: f64) -> Self {
        Self {
            k_o: *k_o,
            dt_nominal: dt,
            phi_nominal: k_o.map(|k| (-k * dt).exp()),
            p_prev: V7::zeros(),
            drive_prev: V7::zeros(),
            r: V7::zeros(),
        }
    }

    /// Starts at momentum `p` [Nm s] and known torque `drive` = tau_J - beta [Nm], r = 0.
    pub fn reset(&mut self, p: &V7, drive: &V7) {
        self.p_prev = *p;
        self.drive_prev = *drive;
        self.r = V7::zeros();
    }

    /// One sample: momentum `p` [Nm s], `drive` = tau_J - beta [Nm], `dt` since the previous
    /// sample [s]. Returns r = tau_ext_hat [Nm].
    pub fn update(&mut self, p: &V7, drive: &V7, dt: f64) -> V7 {
        let unexplained = (p - self.p_prev) - (drive + self.drive_prev) * (0.5 * dt);
        for i in 0..self.r.len() {
            let phi = if dt == self.dt_nominal {
                self.phi_nominal[i]
            } else {
                (-self.k_o[i] * dt).exp()
            };
            self.r[i] = phi * self.r[i] + (1.0 - phi) * unexplained[i] / dt;
        }
        self.p_prev = *p;
        self.drive_prev = *drive;
        self.r
    }

    /// The estimate of the last update [Nm].
    pub fn r(&self) -> &V7 {
        &self.r
    }
}

crate::snapshot!(MomentumObserver {
    p_prev,
    drive_prev,
    r
});

#[cfg(test)]
mod tests {
    use super::*;
    use frictiond_model::dynamics::ArmModel;

    /// On an exact model (the arm's own dynamics integrated finely, the observer sampled at
    /// 1 kHz), a step of external torque during motion appears as 1 - e^{-K_O t} within 2 %.
    #[test]
    fn step_response_on_an_exact_model_is_first_order() {
        let arm = ArmModel::lwr_default();
        let (dt, sub) = (1e-3, 50);
        let h = dt / sub as f64;
        let k_o = V7::from_column_slice(&[50.0, 100.0, 150.0, 200.0, 250.0, 300.0, 400.0]);
        let mut obs = MomentumObserver::new(&k_o, dt);
        let mut q = V7::from_column_slice(&[0.1, 0.6, -0.2, -1.1, 0.3, 0.7, 0.0]);
        let mut qd = V7::zeros();
        // A joint torque that moves the arm: gravity plus a slow wave.
        let tau_j = |t: f64, q: &V7| arm.gravity(q) + V7::repeat(2.0 * (3.0 * t).sin());
        let tau_ext = V7::from_column_slice(&[3.0, -2.0, 1.5, 1.0, -0.5, 0.3, 0.2]);
        let drive = |t: f64, q: &V7, qd: &V7| tau_j(t, q) - arm.momentum(q, qd).beta;
        obs.reset(&arm.momentum(&q, &qd).p, &drive(0.0, &q, &qd));
        let t_step = 0.1;
        let mut worst: f64 = 0.0;
        // 200 ms after the step: ten time constants of the slowest joint.
        for k in 1..=300 {
            let t0 = (k - 1) as f64 * dt;
            for s in 0..sub {
                let t = t0 + s as f64 * h;
                let ext = if t >= t_step { tau_ext } else { V7::zeros() };
                // Midpoint (RK2) on M q'' = tau_J + tau_ext - C q' - g.
                let acc = |q: &V7, qd: &V7, t: f64| {
                    let m = arm.mass_matrix(q);
                    let rhs = tau_j(t, q) + ext - arm.rnea(q, qd, &V7::zeros());
                    m.cholesky().unwrap().solve(&rhs)
                };
                let a1 = acc(&q, &qd, t);
                let (qm, qdm) = (q + qd * (0.5 * h), qd + a1 * (0.5 * h));
                let a2 = acc(&qm, &qdm, t + 0.5 * h);
                q += qdm * h;
                qd += a2 * h;
            }
            let t = k as f64 * dt;
            let r = obs.update(&arm.momentum(&q, &qd).p, &drive(t, &q, &qd), dt);
            for i in 0..7 {
                let expected = if t > t_step + 1e-9 {
                    tau_ext[i] * (1.0 - (-k_o[i] * (t - t_step)).exp())
                } else {
                    0.0
                };
                worst = worst.max((r[i] - expected).abs() / tau_ext[i].abs());
            }
        }
        assert!(worst < 0.02, "worst deviation {worst} of the step");
    }

    #[test]
    fn a_longer_interval_is_integrated_exactly_too() {
        let k_o = V7::repeat(100.0);
        let mut a = MomentumObserver::new(&k_o, 1e-3);
        let mut b = MomentumObserver::new(&k_o, 1e-3);
        a.reset(&V7::zeros(), &V7::zeros());
        b.reset(&V7::zeros(), &V7::zeros());
        let f = 2.0;
        // b sees every sample, a every third (two lost): both follow 1 - e^{-K_O t}.
        for k in 1..=30 {
            let p = V7::repeat(f * k as f64 * 1e-3);
            let rb = b.update(&p, &V7::zeros(), 1e-3);
            if k % 3 == 0 {
                let ra = a.update(&p, &V7::zeros(), 3e-3);
                assert!((ra[0] - rb[0]).abs() < 1e-12);
            }
        }
    }
}
