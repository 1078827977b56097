//! Signal conditioning (step 2 of a cycle, docs/DESIGN.md): the motor velocity theta_m' from differentiated
//! encoder positions and the joint-torque derivative tau' from differentiated torque
//! measurements, each through a first-order low-pass ([`FilteredDerivative`]). The velocity the
//! observer sees is the velocity the controller sees.
//!
//! ```
//! use frictiond::filters::FilteredDerivative;
//! use frictiond_model::dynamics::V7;
//! let dt = 1.0 / 3000.0;
//! let mut d = FilteredDerivative::new(500.0, dt);
//! d.reset(&V7::zeros());
//! let mut x = V7::zeros();
//! let mut v = V7::zeros();
//! for _ in 0..300 {
//!     x += V7::repeat(0.5 * dt); // a ramp of 0.5 rad/s
//!     v = d.update(&x, dt);
//! }
//! assert!((v[0] - 0.5).abs() < 1e-9);
//! ```

use frictiond_model::dynamics::V7;

/// Two [`LowPass`] in cascade: a second-order low-pass (critically damped) with cutoff f_c each.
#[derive(Debug, Clone)]
pub struct LowPass2 {
    first: LowPass,
    second: LowPass,
}

impl LowPass2 {
    /// Both stages at `cutoff_hz` [Hz] for a nominal cycle time `dt` [s].
    pub fn new(cutoff_hz: f64, dt: f64) -> Self {
        Self {
            first: LowPass::new(cutoff_hz, dt),
            second: LowPass::new(cutoff_hz, dt),
        }
    }

    /// Both stages at rest on `y`.
    pub fn reset(&mut self, y: &V7) {
        self.first.reset(y);
        self.second.reset(y);
    }

    /// One sample `x`, `dt` after the previous [s].
    pub fn update(&mut self, x: &V7, dt: f64) -> V7 {
        let y = self.first.update(x, dt);
        self.second.update(&y, dt)
    }
}

/// First-order low-pass with cutoff f_c, exact for an input held over the cycle:
/// y_k = y_{k-1} + (1 - e^{-2 pi f_c dt}) (x_k - y_{k-1}).
#[derive(Debug, Clone)]
pub struct LowPass {
    omega_c: f64,
    dt_nominal: f64,
    alpha_nominal: f64,
    y: V7,
}

impl LowPass {
    /// A filter with cutoff `cutoff_hz` [Hz] for the nominal sample time `dt` [s].
    pub fn new(cutoff_hz: f64, dt: f64) -> Self {
        let omega_c = 2.0 * core::f64::consts::PI * cutoff_hz;
        Self {
            omega_c,
            dt_nominal: dt,
            alpha_nominal: 1.0 - (-omega_c * dt).exp(),
            y: V7::zeros(),
        }
    }

    /// Sets the output to `y`.
    pub fn reset(&mut self, y: &V7) {
        self.y = *y;
    }

    /// The output after input `x`, held for `dt` [s].
    pub fn update(&mut self, x: &V7, dt: f64) -> V7 {
        // A gap of several periods changes the coefficient; the common case reuses it.
        let alpha = if dt == self.dt_nominal {
            self.alpha_nominal
        } else {
            1.0 - (-self.omega_c * dt).exp()
        };
        self.y += (x - self.y) * alpha;
        self.y
    }
}

/// Backward difference (x_k - x_{k-1}) / dt through a [`LowPass`].
///
/// Group delay at low frequency: dt / 2 (the difference) + 1 / (2 pi f_c) (the low-pass).
#[derive(Debug, Clone)]
pub struct FilteredDerivative {
    lp: LowPass,
    prev: V7,
}

impl FilteredDerivative {
    /// A filter with cutoff `cutoff_hz` [Hz] for the nominal sample time `dt` [s].
    pub fn new(cutoff_hz: f64, dt: f64) -> Self {
        Self {
            lp: LowPass::new(cutoff_hz, dt),
            prev: V7::zeros(),
        }
    }

    /// Starts from signal value `x` at rest (derivative 0).
    pub fn reset(&mut self, x: &V7) {
        self.prev = *x;
        self.lp.reset(&V7::zeros());
    }

    /// The filtered derivative after sample `x`, taken `dt` [s] after the previous one.
    pub fn update(&mut self, x: &V7, dt: f64) -> V7 {
        let raw = (x - self.prev) / dt;
        self.prev = *x;
        self.lp.update(&raw, dt)
    }
}

crate::snapshot!(LowPass { y });
crate::snapshot!(LowPass2 { first, second });
crate::snapshot!(FilteredDerivative { lp, prev });

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sine_response_matches_the_first_order_filter() {
        // At the cutoff, a first-order low-pass passes 1/sqrt(2) with -45 deg (plus the half
        // sample of the backward difference).
        let fc = 100.0;
        let dt = 1.0 / 20_000.0;
        let w = 2.0 * core::f64::consts::PI * fc;
        let mut f = FilteredDerivative::new(fc, dt);
        f.reset(&V7::zeros());
        let (mut peak, mut t_peak) = (0.0f64, 0.0);
        let n = 40_000;
        for k in 1..=n {
            let t = k as f64 * dt;
            let y = f.update(&V7::repeat((w * t).sin() / w), dt)[0];
            if k > n / 2 && y > peak {
                peak = y;
                t_peak = t;
            }
        }
        assert!((peak - 0.5f64.sqrt()).abs() < 0.01, "gain {peak}");
        // Phase: the input derivative cos(w t) peaks at w t = 2 pi m; the output 45 deg later.
        let phase = (w * t_peak).rem_euclid(2.0 * core::f64::consts::PI) - w * dt / 2.0;
        assert!(
            (phase - core::f64::consts::FRAC_PI_4).abs() < 0.04,
            "phase {phase}"
        );
    }

    #[test]
    fn a_gap_uses_its_true_duration() {
        let dt = 1e-3;
        let mut f = FilteredDerivative::new(1e6, dt);
        f.reset(&V7::zeros());
        let v = f.update(&V7::repeat(3.0 * dt), 3.0 * dt);
        assert!((v[0] - 1.0).abs() < 1e-9);
    }
}
