//! Friction tracked over time: eq. (4), tau_f = f_c sgn(theta_m') + f_v theta_m', identified
//! online per motor from the observer's estimate by recursive least squares with exponential
//! forgetting, with standard errors, and an alert when a parameter drifts from its calibrated
//! value (`robot.f_c`, `robot.f_v`, which `frictiond calibrate` measures).
//!
//! Why regress tau_f_hat: by eq. (7) it is the friction through 1/(s/L + 1), whatever
//! compensation acts. The regressors go through the same low-pass, so the fit is not biased
//! by the observer's lag: LP(f_c sgn v + f_v v) = f_c LP(sgn v) + f_v LP(v). Observations are
//! taken only while |theta_m'| has stayed above `identification.min_speed` with one sign for
//! 5 / L (the low-passed sign is then within e^{-5} of +-1): near zero speed the friction is
//! stiction, the Stribeck curve or pre-sliding, which eq. (4) does not describe and which the
//! hybrid's observer handles as the residual. Everything is the same as the offline
//! identification (calibration.rs) except that it weighs old observations by
//! e^{-age / forgetting_s} and runs online.
//!
//! RLS per motor with phi = (LP(sgn v), LP(v)), one observation every [`DECIMATION`] cycles
//! (motors take turns, so a cycle updates about a third of them; at 3 kHz that is still three
//! observations per observer time constant, over which consecutive ones are correlated anyway),
//! lambda = e^{-DECIMATION T / forgetting_s}:
//! k = P phi / (lambda + phi^T P phi), x += k (y - phi^T x), P = (P - k phi^T P) / lambda.
//! P starts at diag(1, 1 / min_speed^2) (the prior is worth one observation at the lowest
//! speed) around the calibrated values, and is bounded by that (no wind-up when one sign or
//! one speed is all the motion has for a while). The standard error is the larger of two:
//! sqrt(s^2 P_ii / (L T)), s^2 the residual variance with the same forgetting (the estimate's
//! noise is correlated over the observer's time constant, so L T consecutive observations count
//! as one), and the estimate's own spread about its mean over the forgetting time. The second
//! is what is honest for a motion that hardly tells f_c from f_v (E1 moves at 0.06 - 0.13
//! rad/s: f_v wanders by half its value while f_c stays within 2 %), where residuals are not
//! independent at all.
//!
//! The alert: a motor's bit rises when f_c or f_v is beyond `drift_alert` x its calibrated value
//! by more than two standard errors for `drift_hold_s`, and falls below 3/4 of that (hysteresis:
//! one drift is one alert). A parameter whose standard error is above a quarter of the alert's
//! level is not identified by the motion there is, and does not count.
//!
//! ```
//! use frictiond::online_friction::{OnlineFriction, OnlineParams};
//! use frictiond_model::dynamics::V7;
//! let dt = 1.0 / 3000.0;
//! let p = OnlineParams {
//!     l: V7::repeat(700.0), f_c: V7::repeat(2.0), f_v: V7::repeat(5.0),
//!     forgetting_s: 1.0, min_speed: 0.05, drift_alert: 0.2, drift_hold_s: 0.5,
//! };
//! let mut id = OnlineFriction::new(&p, dt);
//! // The motor sweeps at 0.1 - 0.5 rad/s both ways; its friction is 30 % above calibration.
//! let mut est = V7::zeros();
//! for k in 0..30_000 {
//!     let t = k as f64 * dt;
//!     let v = V7::repeat(0.3 * (t * 2.0).sin().signum() + 0.2 * (t * 7.0).sin());
//!     let truth = v.map(|v| 1.3 * (2.0 * v.signum() + 5.0 * v));
//!     est = est * 0.79 + truth * 0.21; // an observer: the truth through a low-pass
//!     id.update(&v, &est, dt);
//! }
//! assert!((id.f_c()[0] / 2.6 - 1.0).abs() < 0.02, "{}", id.f_c()[0]);
//! assert!((id.f_v()[0] / 6.5 - 1.0).abs() < 0.02, "{}", id.f_v()[0]);
//! assert_eq!(id.drift() & 1, 1, "30 % beyond a 20 % alert");
//! ```

use frictiond_contract::MAX_JOINTS;
use frictiond_model::dynamics::V7;

use crate::friction::sgn;

/// Parameters of [`OnlineFriction`].
#[derive(Debug, Clone)]
pub struct OnlineParams {
    /// Observer gains L per motor [1/s]: the low-pass of the regressors.
    pub l: V7,
    /// Calibrated Coulomb friction per motor [Nm]: the prior and the alert's reference.
    pub f_c: V7,
    /// Calibrated viscous friction per motor [Nm s/rad].
    pub f_v: V7,
    /// Forgetting time constant [s].
    pub forgetting_s: f64,
    /// Observations only above this |theta_m'| [rad/s].
    pub min_speed: f64,
    /// Alert beyond this fraction of the calibrated value [-].
    pub drift_alert: f64,
    /// ...held this long [s].
    pub drift_hold_s: f64,
}

/// A motor is observed every this many cycles (module docs).
pub const DECIMATION: u64 = 3;
/// Fraction of the alert's level below which a raised bit falls.
const RELEASE: f64 = 0.75;
/// Standard errors the deviation must exceed the alert's level by.
const SIGNIFICANCE: f64 = 2.0;
/// A parameter counts for the alert only with a standard error below this fraction of the
/// alert's level.
const IDENTIFIED: f64 = 0.25;
/// Settling of the low-passed sign after a reversal, in observer time constants 1 / L.
const SETTLE_TIME_CONSTANTS: f64 = 5.0;

/// P11 of the prior (and its bound): one observation's worth of LP(sgn v) = 1.
const PRIOR_11: f64 = 1.0;

/// P22 of the prior (and its bound): one observation at the lowest speed.
fn prior_22(p: &OnlineParams) -> f64 {
    1.0 / (p.min_speed * p.min_speed)
}

/// The online identification of every motor; fixed size, no allocation.
#[derive(Debug, Clone)]
pub struct OnlineFriction {
    p: OnlineParams,
    dt_nominal: f64,
    phi_nominal: V7,
    lambda_nominal: f64,
    /// 1 / (L T): observations per observer time constant, at least 1.
    per_time_constant: V7,
    /// P of each motor: P11, P12, P22 (phi = (LP(sgn v), LP(v))).
    p11: V7,
    p12: V7,
    p22: V7,
    f_c: V7,
    f_v: V7,
    /// Residual variance s^2 [Nm^2].
    var: V7,
    /// Mean and spread (variance) of the estimates over the forgetting time.
    mean_c: V7,
    mean_v: V7,
    spread_c: V7,
    spread_v: V7,
    /// The low-passed regressors.
    sgn_lp: V7,
    v_lp: V7,
    /// Time |v| has stayed above min_speed with one sign [s] (negative: below, or reversed).
    since: V7,
    /// Time beyond the alert's level [s].
    beyond: V7,
    drift: u32,
    /// Cycles since the start, for the motors' turns.
    cycle: u64,
}

impl OnlineFriction {
    /// Starts at the calibrated values with the prior's uncertainty (module docs).
    pub fn new(p: &OnlineParams, dt: f64) -> Self {
        Self {
            dt_nominal: dt,
            per_time_constant: p.l.map(|l| 1.0 / (l * dt).min(1.0)),
            phi_nominal: p.l.map(|l| (-l * dt).exp()),
            lambda_nominal: (-(DECIMATION as f64) * dt / p.forgetting_s).exp(),
            p11: V7::repeat(PRIOR_11),
            p12: V7::zeros(),
            p22: V7::repeat(prior_22(p)),
            f_c: p.f_c,
            f_v: p.f_v,
            var: V7::zeros(),
            mean_c: p.f_c,
            mean_v: p.f_v,
            spread_c: V7::zeros(),
            spread_v: V7::zeros(),
            sgn_lp: V7::zeros(),
            v_lp: V7::zeros(),
            since: V7::zeros(),
            beyond: V7::zeros(),
            drift: 0,
            cycle: 0,
            p: p.clone(),
        }
    }

    /// The regressors restart at motor velocity `v` [rad/s] (the observer restarted).
    pub fn restart(&mut self, v: &V7) {
        self.sgn_lp = v.map(sgn);
        self.v_lp = *v;
        self.since = V7::zeros();
    }

    /// One cycle: motor velocity `v` [rad/s] and the observer's estimate `tau_f_hat` [Nm] at
    /// the new sample, `dt` [s] since the previous one.
    pub fn update(&mut self, v: &V7, tau_f_hat: &V7, dt: f64) {
        let (phi, lambda) = if dt == self.dt_nominal {
            (self.phi_nominal, self.lambda_nominal)
        } else {
            (
                self.p.l.map(|l| (-l * dt).exp()),
                (-(DECIMATION as f64) * dt / self.p.forgetting_s).exp(),
            )
        };
        self.cycle = self.cycle.wrapping_add(1);
        let (p11_max, p22_max) = (PRIOR_11, prior_22(&self.p));
        for i in 0..MAX_JOINTS {
            let s = sgn(v[i]);
            self.sgn_lp[i] = phi[i] * self.sgn_lp[i] + (1.0 - phi[i]) * s;
            self.v_lp[i] = phi[i] * self.v_lp[i] + (1.0 - phi[i]) * v[i];
            let fast = v[i].abs() > self.p.min_speed;
            // `since` carries the sign it was counted for.
            self.since[i] = if fast && sgn(self.since[i]) * s >= 0.0 {
                self.since[i] + s * dt
            } else if fast {
                s * dt
            } else {
                0.0
            };
            if self.since[i].abs() < SETTLE_TIME_CONSTANTS / self.p.l[i]
                || !(self.cycle + i as u64).is_multiple_of(DECIMATION)
            {
                continue;
            }
            let (x1, x2) = (self.sgn_lp[i], self.v_lp[i]);
            let e = tau_f_hat[i] - (self.f_c[i] * x1 + self.f_v[i] * x2);
            let (q1, q2) = (
                self.p11[i] * x1 + self.p12[i] * x2,
                self.p12[i] * x1 + self.p22[i] * x2,
            );
            let den = lambda + x1 * q1 + x2 * q2;
            let (k1, k2) = (q1 / den, q2 / den);
            self.f_c[i] += k1 * e;
            self.f_v[i] += k2 * e;
            self.p11[i] = (self.p11[i] - k1 * q1) / lambda;
            self.p12[i] = (self.p12[i] - k1 * q2) / lambda;
            self.p22[i] = (self.p22[i] - k2 * q2) / lambda;
            // Bounded by the prior: no wind-up in a direction the motion does not excite.
            let shrink = (p11_max / self.p11[i]).min(p22_max / self.p22[i]).min(1.0);
            self.p11[i] *= shrink;
            self.p12[i] *= shrink;
            self.p22[i] *= shrink;
            let ewma = |m: &mut f64, x: f64| *m = lambda * *m + (1.0 - lambda) * x;
            ewma(&mut self.var[i], e * e);
            ewma(&mut self.mean_c[i], self.f_c[i]);
            ewma(&mut self.mean_v[i], self.f_v[i]);
            let (dc, dv) = (self.f_c[i] - self.mean_c[i], self.f_v[i] - self.mean_v[i]);
            ewma(&mut self.spread_c[i], dc * dc);
            ewma(&mut self.spread_v[i], dv * dv);
        }
        self.alert(dt);
    }

    fn alert(&mut self, dt: f64) {
        // On variances, without a square root or a division: this runs every cycle.
        let level = self.p.drift_alert;
        for i in 0..MAX_JOINTS {
            // Whether the parameter x (calibrated cal, variance var of its estimate) is beyond
            // `at` x cal by more than SIGNIFICANCE standard errors; a parameter not identified
            // (module docs) is never beyond.
            let beyond = |x: f64, cal: f64, var: f64, at: f64| {
                let identified = cal > 0.0 && var <= (IDENTIFIED * level * cal).powi(2);
                let d = (x - cal).abs() - at * cal;
                identified && d > 0.0 && d * d > SIGNIFICANCE * SIGNIFICANCE * var
            };
            let (var_c, var_v) = (self.variance_c(i), self.variance_v(i));
            let (f_c, f_v) = (self.p.f_c[i], self.p.f_v[i]);
            let bit = 1u32 << i;
            if beyond(self.f_c[i], f_c, var_c, level) || beyond(self.f_v[i], f_v, var_v, level) {
                self.beyond[i] += dt;
                if self.beyond[i] >= self.p.drift_hold_s {
                    self.drift |= bit;
                }
            } else {
                self.beyond[i] = 0.0;
                let at = RELEASE * level;
                if !beyond(self.f_c[i], f_c, var_c, at) && !beyond(self.f_v[i], f_v, var_v, at) {
                    self.drift &= !bit;
                }
            }
        }
    }

    /// The variance of the estimate (module docs): the larger of the RLS one, its observations
    /// counted once per observer time constant, and the estimate's spread.
    fn variance(&self, i: usize, p: f64, spread: f64) -> f64 {
        (self.var[i] * p * self.per_time_constant[i]).max(spread)
    }

    fn variance_c(&self, i: usize) -> f64 {
        self.variance(i, self.p11[i], self.spread_c[i])
    }

    fn variance_v(&self, i: usize) -> f64 {
        self.variance(i, self.p22[i], self.spread_v[i])
    }

    /// Identified Coulomb friction per motor [Nm].
    pub fn f_c(&self) -> &V7 {
        &self.f_c
    }

    /// Identified viscous friction per motor [Nm s/rad].
    pub fn f_v(&self) -> &V7 {
        &self.f_v
    }

    /// Standard error of [`Self::f_c`] [Nm].
    pub fn f_c_sd(&self) -> V7 {
        V7::from_fn(|i, _| self.variance_c(i).sqrt())
    }

    /// Standard error of [`Self::f_v`] [Nm s/rad].
    pub fn f_v_sd(&self) -> V7 {
        V7::from_fn(|i, _| self.variance_v(i).sqrt())
    }

    /// Bit i: motor i + 1 has drifted (module docs).
    pub fn drift(&self) -> u32 {
        self.drift
    }
}

crate::snapshot!(OnlineFriction {
    p11,
    p12,
    p22,
    f_c,
    f_v,
    var,
    mean_c,
    mean_v,
    spread_c,
    spread_v,
    sgn_lp,
    v_lp,
    since,
    beyond,
    drift,
    cycle,
});

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 1.0 / 3000.0;

    fn params() -> OnlineParams {
        OnlineParams {
            l: V7::repeat(700.0),
            f_c: V7::repeat(4.0),
            f_v: V7::repeat(3.0),
            forgetting_s: 3.0,
            min_speed: 0.06,
            drift_alert: 0.2,
            drift_hold_s: 1.0,
        }
    }

    /// A periodic motion like E1's (amplitude 0.2 rad, period 10 s: up to 0.126 rad/s) with
    /// friction `scale(t)` x calibration, Stribeck excess 0.5 f_c at v_s = 0.02 rad/s, seen
    /// through the observer's low-pass with noise. Calls `each(t, id, true f_c)` every cycle.
    fn run(
        seconds: f64,
        scale: impl Fn(f64) -> f64,
        mut each: impl FnMut(f64, &OnlineFriction, f64),
    ) {
        let p = params();
        let mut id = OnlineFriction::new(&p, DT);
        let phi = (-700.0 * DT).exp();
        let mut est = V7::zeros();
        let mut noise = frictiond_model::splitmix::SplitMix64(7);
        for k in 0..(seconds / DT) as usize {
            let t = k as f64 * DT;
            let v = V7::repeat(
                0.2 * 2.0 * std::f64::consts::PI / 10.0 * (t * 0.2 * std::f64::consts::PI).cos(),
            );
            let f_c = 4.0 * scale(t);
            let truth = v.map(|v| {
                sgn(v) * f_c * (1.0 + 0.5 * (-(v / 0.02) * (v / 0.02)).exp()) + 3.0 * scale(t) * v
            });
            est = est * phi + (truth + noise.v7(-0.1, 0.1)) * (1.0 - phi);
            id.update(&v, &est, DT);
            each(t, &id, f_c);
        }
    }

    #[test]
    fn a_constant_friction_is_found_with_its_uncertainty() {
        let mut last = None;
        run(40.0, |_| 1.3, |_, id, _| last = Some(id.clone()));
        let id = last.unwrap();
        let (f_c, f_v) = (id.f_c()[0], id.f_v()[0]);
        assert!((f_c / 5.2 - 1.0).abs() < 0.02, "f_c {f_c}");
        assert!((f_v / 3.9 - 1.0).abs() < 0.1, "f_v {f_v}");
        let sd = id.f_c_sd()[0];
        assert!(sd > 0.0 && sd < 0.05 * 5.2, "sd {sd}");
    }

    /// Friction rising 1.3x over 60 s: within 5 % 10 s after the end, and one alert, raised
    /// only after the true value passed the alert's 20 %.
    #[test]
    fn a_drift_is_tracked_and_alerted_once_after_it_passes_the_level() {
        let ramp = |t: f64| 1.0 + 0.3 * ((t - 10.0) / 60.0).clamp(0.0, 1.0);
        let (mut rises, mut first_rise, mut prev, mut err_end) = (0, None, 0u32, 0.0f64);
        run(85.0, ramp, |t, id, f_c| {
            let d = id.drift() & 1;
            if d == 1 && prev == 0 {
                rises += 1;
                first_rise.get_or_insert((t, f_c));
            }
            prev = d;
            if t > 80.0 {
                err_end = err_end.max((id.f_c()[0] / f_c - 1.0).abs());
            }
        });
        assert_eq!(rises, 1);
        let (t, f_c) = first_rise.unwrap();
        assert!(
            f_c > 1.2 * 4.0,
            "alert at t = {t} s with the truth at {f_c} Nm"
        );
        assert!(err_end < 0.05, "tracking error {err_end}");
    }

    #[test]
    fn at_rest_nothing_is_learnt_and_the_prior_holds() {
        let p = params();
        let mut id = OnlineFriction::new(&p, DT);
        for _ in 0..30_000 {
            id.update(&V7::zeros(), &V7::repeat(3.0), DT);
        }
        assert_eq!(id.f_c(), &p.f_c);
        assert_eq!(id.drift(), 0);
    }
}
