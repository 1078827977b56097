//! Hybrid compensation (`compensation.mode = "hybrid"`): the friction model of eq. (4) with
//! the online-identified values (online_friction.rs) as feedforward on the commanded motor
//! velocity theta_d', and the observer estimating only the residual.
//!
//! Why: the observer tracks friction through 1/(s/L + 1) (eq. (7)), so at a velocity reversal
//! the jump of 2 f_c arrives with the lag 1/L, and that is where E1's largest errors are. The
//! feedforward switches with the reference, without lag; the observer is left the model's
//! error (Stribeck, drift faster than the identification, the motor lagging its reference).
//!
//! ff = f_c_hat sgn(theta_d') sat((|theta_d'| - v_rest) / band) + f_v_hat theta_d',
//! r_hat = observer on (u_m - ff - tau_am), compensation = rho (ff + r_hat), rho from the energy
//! monitor (eq. (19) measures all of it). A motor commanded slower than v_rest
//! (`energy.rest_speed`) gets no Coulomb feedforward: its reference rests (or nearly: the
//! differential motor of a coupled pair whose joints move alike), friction there is stiction,
//! and the sign of a reference that small would switch f_c back and forth on nothing.
//!
//! The residual observer is not a second observer: eqs. (5)-(6) are linear in the net torque,
//! and at zero velocity they return the net torque through 1/(s/L + 1), so the observer on
//! (net - ff) is the observer on net (the paper's tau_f_hat, kept for telemetry and the
//! identification) minus LP(ff), the observer on ff alone at v = 0. Hence, exactly,
//!
//! compensation / rho = tau_f_hat + (ff - LP(ff)) = tau_f_hat + HP(ff),  HP = (s/L)/(s/L + 1).
//!
//! **Sec. V's passivity argument** (eqs. (12)-(18): with tau_f_hat the Coulomb part satisfies
//! eq. (15) and friction with compensation dissipates, P_fric <= 0) therefore still holds for
//! the tau_f_hat part; hybrid adds the exogenous torque d = HP(ff), a function of the reference
//! and the slowly identified f_c_hat, f_v_hat, not of the state. What the argument then needs:
//! (i) d is bounded, |d| <= 2 max |ff| <= 2 (f_c_hat + f_v_hat max |theta_d'|); (ii) d vanishes
//! when the reference rests (ff = 0 there, and d decays as e^{-L t}), so at rest the loop is the
//! paper's and the equilibrium of eqs. (48)-(49) is reached as before: a passive loop driven by
//! a bounded input that decays exponentially; (iii) in motion d may generate energy where the
//! reference's sign leads the motor's (at most 2 f_c_hat per unit of motor travel while they
//! disagree), which the energy monitor measures like any other (u_cm of eq. (19) excludes all of
//! the compensation) and rho scales away. The tests check the identity and (i)-(ii).
//!
//! ```
//! use frictiond::hybrid::Hybrid;
//! use frictiond_model::dynamics::V7;
//! let dt = 1.0 / 3000.0;
//! let mut h = Hybrid::new(500.0, &V7::repeat(700.0), &V7::repeat(0.3), 0.002, 0.001, dt);
//! let ff = h.feedforward(&V7::repeat(2.0), &V7::repeat(5.0), &V7::repeat(0.1));
//! assert!((ff[0] - (2.0 + 0.5)).abs() < 1e-12);
//! // Held, the feedforward passes into LP(ff): the residual of an estimate equal to ff is 0.
//! let mut r = V7::zeros();
//! for _ in 0..3000 {
//!     r = h.residual(&ff, &ff, dt);
//! }
//! assert!(r.amax() < 1e-9);
//! ```

use frictiond_model::dynamics::V7;

use crate::filters::LowPass;
use crate::observer::FrictionObserver;

/// The hybrid's feedforward and its share of the observer's estimate.
#[derive(Debug, Clone)]
pub struct Hybrid {
    band: f64,
    v_rest: f64,
    /// The feedforward through the velocity's low-pass, as the observer's net torque.
    net: LowPass,
    /// The observer on the feedforward alone at zero velocity: LP(ff).
    shadow: FrictionObserver,
}

impl Hybrid {
    /// With the observer's velocity cutoff [Hz], gains `l` [1/s] and motor inertias `j_m`
    /// [kg m^2], the sign's ramp `band` above the rest speed `v_rest` [rad/s] and the nominal
    /// cycle `dt` [s].
    pub fn new(velocity_cutoff_hz: f64, l: &V7, j_m: &V7, band: f64, v_rest: f64, dt: f64) -> Self {
        Self {
            band,
            v_rest,
            net: LowPass::new(velocity_cutoff_hz, dt),
            shadow: FrictionObserver::new(l, j_m, dt),
        }
    }

    /// Restarts with no feedforward in the observer (as the observer restarts at 0).
    pub fn reset(&mut self) {
        self.net.reset(&V7::zeros());
        self.shadow.reset(&V7::zeros(), &V7::zeros(), &V7::zeros());
    }

    /// ff [Nm] (module docs) for the commanded motor velocity `v_d` [rad/s].
    pub fn feedforward(&self, f_c: &V7, f_v: &V7, v_d: &V7) -> V7 {
        V7::from_fn(|i, _| {
            let v = v_d[i];
            let coulomb = ((v.abs() - self.v_rest) / self.band).clamp(0.0, 1.0);
            f_c[i].max(0.0) * coulomb * v.signum() + f_v[i].max(0.0) * v
        })
    }

    /// The residual r_hat = tau_f_hat - LP(ff) [Nm] for this cycle's observer estimate
    /// `tau_f_hat` [Nm] and the feedforward `ff_acted` [Nm] of the interval it closes.
    pub fn residual(&mut self, tau_f_hat: &V7, ff_acted: &V7, dt: f64) -> V7 {
        let net = self.net.update(ff_acted, dt);
        tau_f_hat - self.shadow.update(&V7::zeros(), &net, &V7::zeros(), dt)
    }
}

crate::snapshot!(Hybrid { net, shadow });

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const DT: f64 = 1.0 / 3000.0;
    const L: f64 = 700.0;

    fn parts() -> (Hybrid, FrictionObserver, FrictionObserver, LowPass, LowPass) {
        let (l, j) = (V7::repeat(L), V7::repeat(0.3));
        (
            Hybrid::new(500.0, &l, &j, 0.002, 0.001, DT),
            FrictionObserver::new(&l, &j, DT),
            FrictionObserver::new(&l, &j, DT),
            LowPass::new(500.0, DT),
            LowPass::new(500.0, DT),
        )
    }

    proptest! {
        /// On any motion and torques: the observer run on (net - ff) is tau_f_hat - LP(ff), so
        /// the compensation is tau_f_hat + HP(ff) (module docs), and |HP(ff)| <= 2 max |ff|.
        #[test]
        fn the_residual_is_the_observer_on_the_net_torque_less_the_feedforward(
            net in prop::collection::vec(-30.0f64..30.0, 40..300),
            v in prop::collection::vec(-2.0f64..2.0, 40..300),
            ff in prop::collection::vec(-10.0f64..10.0, 40..300),
        ) {
            let (mut h, mut full, mut direct, mut lp_full, mut lp_direct) = parts();
            let n = net.len().min(v.len()).min(ff.len());
            let mut ff_max = 0.0f64;
            for k in 0..n {
                let (u, vel, f) = (V7::repeat(net[k]), V7::repeat(v[k]), V7::repeat(ff[k]));
                ff_max = ff_max.max(ff[k].abs());
                let tau_f_hat = full.update(&V7::zeros(), &lp_full.update(&u, DT), &vel, DT);
                let r = h.residual(&tau_f_hat, &f, DT);
                let r_direct = direct.update(&V7::zeros(), &lp_direct.update(&(u - f), DT), &vel, DT);
                prop_assert!((r - r_direct).amax() < 1e-9 * (1.0 + tau_f_hat.amax()), "{} vs {}", r[0], r_direct[0]);
                let hp = f + r - tau_f_hat;
                prop_assert!(hp.amax() <= 2.0 * ff_max + 1e-9);
            }
        }
    }

    /// Once the reference rests (ff = 0), HP(ff) decays with the observer's e^{-L t} (after the
    /// velocity filter's fraction of a millisecond): after 10 / L the hybrid compensates as the
    /// observer does, to 1e-4 of the feedforward.
    #[test]
    fn at_rest_the_hybrid_is_the_observer() {
        let (mut h, ..) = parts();
        for _ in 0..300 {
            h.residual(&V7::zeros(), &V7::repeat(5.0), DT);
        }
        let mut last = f64::INFINITY;
        let steps = (10.0 / (L * DT)).ceil() as usize;
        for k in 1..=steps {
            let hp = -h.residual(&V7::zeros(), &V7::zeros(), DT)[0];
            let t = k as f64 * DT;
            assert!(hp >= 0.0 && hp <= last, "t {t}: {hp} after {last}");
            if t >= 5.0 / L {
                assert!(
                    hp <= 5.0 * 1.5 * (-L * t).exp() * (L * 3.0 * DT).exp(),
                    "t {t}: {hp}"
                );
            }
            last = hp;
        }
        assert!(last < 1e-4 * 5.0, "{last}");
    }
}
