//! Friction energy monitoring with switch-off / scale-down, paper Sec. II.C, per motor.
//!
//! E_fric(t) = S(t) - S(t0) - integral_{t0}^{t} theta_m' (u_cm - tau_am) dt  (eq. (19)), with the
//! storage S = 1/2 J_m theta_m'^2 + 1/2 f_v L^-1 nu_m^2 (eq. (16)) and nu_m the motor velocity
//! through the observer's low-pass (eq. (14)). By eqs. (17)-(18) E_fric is the energy friction and
//! compensation together dissipate (< 0) or generate (> 0): with Coulomb and viscous friction it
//! stays <= 0, stiction overcompensation (Fig. 5) makes it positive.
//!
//! u_cm is the torque that acted on the motor over the interval minus the compensation in it,
//! u_cm = u_m - rho tau_f_hat with u_m after saturation (the controller calls
//! [`EnergyMonitor::update`] with the command the bridge reports as applied). With the motor
//! equation J_m theta_m'' = u_m - tau_am - tau_fm, eq. (19) is then exactly the energy of
//! compensation and friction, integral theta_m' (rho tau_f_hat - tau_fm) dt plus the filter
//! storage: clipping a braking torque is not mistaken for generated energy, and a command that
//! acts one period late is paired with its own interval.
//!
//! Discrete form: the power integral uses position increments, sum dtheta_m (u_cm - tau_am),
//! with u_cm held over the interval and tau_am averaged over it, which is exact for a held
//! torque. The window t - t0 slides: a ring buffer of per-cycle energy increments, allocated
//! once, so old dissipation cannot hide a new limit cycle.
//!
//! Reaction when E_fric exceeds its threshold: `switch-off` drives the compensation scale rho
//! towards 0, `scale-down` towards threshold / E_fric. Once E_fric falls below hysteresis x
//! threshold, rho recovers towards 1; in between it holds. rho moves at most `fall_rate` [1/s]
//! down and `recovery_rate` [1/s] up, so neither reaction is a torque step.
//!
//! ```
//! use frictiond::energy::{EnergyMonitor, EnergyParams};
//! use frictiond_shared::config::Reaction;
//! use frictiond_shared::dynamics::V7;
//! let p = EnergyParams {
//!     j_m: V7::repeat(0.3), f_v: V7::repeat(2.0), l: V7::repeat(700.0),
//!     window: 100, threshold: V7::repeat(0.01), reaction: Reaction::SwitchOff,
//!     hysteresis: 0.5, fall_rate: 50.0, recovery_rate: 2.0,
//! };
//! let dt = 1e-3;
//! let mut m = EnergyMonitor::new(&p, dt);
//! m.reset(&V7::zeros(), &V7::zeros(), &V7::zeros());
//! // The motor is pushed forward by more than the controller commands: energy is generated.
//! let mut theta = V7::zeros();
//! for _ in 0..50 {
//!     theta += V7::repeat(1e-3);
//!     m.update(&theta, &V7::repeat(1.0), &V7::repeat(-5.0), &V7::zeros(), dt);
//! }
//! assert!(m.e_fric()[0] > 0.01);
//! assert!(m.rho()[0] < 1.0 && m.rho()[0] > 0.9); // falling at 50 /s, never a step
//! ```

use frictiond_shared::config::Reaction;
use frictiond_shared::dynamics::V7;

/// Parameters of [`EnergyMonitor`].
#[derive(Debug, Clone)]
pub struct EnergyParams {
    /// Motor inertias J_m [kg m^2].
    pub j_m: V7,
    /// Viscous friction f_v used in the storage (eq. (16)) [Nm s/rad].
    pub f_v: V7,
    /// Observer gains L [1/s].
    pub l: V7,
    /// Window length [cycles], at least 1.
    pub window: usize,
    /// Positive threshold per motor [J].
    pub threshold: V7,
    /// Switch off or scale down.
    pub reaction: Reaction,
    /// Recovery below hysteresis x threshold, in (0, 1).
    pub hysteresis: f64,
    /// Largest rate at which rho falls [1/s].
    pub fall_rate: f64,
    /// Recovery rate of rho [1/s].
    pub recovery_rate: f64,
}

/// The per-motor energy monitor.
#[derive(Debug, Clone)]
pub struct EnergyMonitor {
    p: EnergyParams,
    phi_nominal: V7,
    dt_nominal: f64,
    /// Per-cycle increments of E_fric [J], oldest at `head` once full.
    ring: Box<[V7]>,
    head: usize,
    filled: usize,
    e_fric: V7,
    nu: V7,
    s_prev: V7,
    theta_prev: V7,
    tau_am_prev: V7,
    rho: V7,
}

impl EnergyMonitor {
    /// Allocates the window; nothing allocates afterwards.
    pub fn new(p: &EnergyParams, dt: f64) -> Self {
        Self {
            phi_nominal: p.l.map(|l| (-l * dt).exp()),
            dt_nominal: dt,
            ring: vec![V7::zeros(); p.window.max(1)].into_boxed_slice(),
            head: 0,
            filled: 0,
            e_fric: V7::zeros(),
            nu: V7::zeros(),
            s_prev: V7::zeros(),
            theta_prev: V7::zeros(),
            tau_am_prev: V7::zeros(),
            rho: V7::repeat(1.0),
            p: p.clone(),
        }
    }

    /// Empties the window and starts from motor position `theta_m` [rad], velocity `v` [rad/s]
    /// and joint torque `tau_am` [Nm]; rho = 1.
    pub fn reset(&mut self, theta_m: &V7, v: &V7, tau_am: &V7) {
        self.ring.fill(V7::zeros());
        self.head = 0;
        self.filled = 0;
        self.e_fric = V7::zeros();
        self.nu = *v;
        self.s_prev = self.storage(v, &self.nu.clone());
        self.theta_prev = *theta_m;
        self.tau_am_prev = *tau_am;
        self.rho = V7::repeat(1.0);
    }

    /// S = 1/2 J_m v^2 + 1/2 f_v L^-1 nu^2 [J], eq. (16).
    fn storage(&self, v: &V7, nu: &V7) -> V7 {
        V7::from_fn(|i, _| {
            0.5 * self.p.j_m[i] * v[i] * v[i] + 0.5 * self.p.f_v[i] / self.p.l[i] * nu[i] * nu[i]
        })
    }

    /// One cycle: motor position `theta_m` [rad] and velocity `v` [rad/s] at the new sample,
    /// `u_cm` [Nm] the controller torque (without compensation) applied since the previous
    /// sample, `tau_am` [Nm] the new joint torque in motor coordinates, `dt` [s] the cycle time.
    pub fn update(&mut self, theta_m: &V7, v: &V7, u_cm: &V7, tau_am: &V7, dt: f64) {
        let phi = if dt == self.dt_nominal {
            self.phi_nominal
        } else {
            self.p.l.map(|l| (-l * dt).exp())
        };
        // nu_m = s / (s/L + 1) theta_m (eq. (14)), exact for a held velocity.
        self.nu = phi.component_mul(&self.nu) + (V7::repeat(1.0) - phi).component_mul(v);
        let s = self.storage(v, &self.nu);
        let tau_mean = (self.tau_am_prev + tau_am) * 0.5;
        let work = (theta_m - self.theta_prev).component_mul(&(u_cm - tau_mean));
        let increment = s - self.s_prev - work;
        let oldest = if self.filled == self.ring.len() {
            self.ring[self.head]
        } else {
            self.filled += 1;
            V7::zeros()
        };
        self.ring[self.head] = increment;
        self.head = (self.head + 1) % self.ring.len();
        self.e_fric += increment - oldest;
        self.s_prev = s;
        self.theta_prev = *theta_m;
        self.tau_am_prev = *tau_am;
        self.react(dt);
    }

    fn react(&mut self, dt: f64) {
        for i in 0..self.rho.len() {
            let (e, thr, rho) = (self.e_fric[i], self.p.threshold[i], self.rho[i]);
            let target = if e > thr {
                match self.p.reaction {
                    Reaction::SwitchOff => 0.0,
                    Reaction::ScaleDown => rho.min(thr / e),
                }
            } else if e < self.p.hysteresis * thr {
                1.0
            } else {
                rho
            };
            // Never a step: rho tau_f_hat is a torque of up to f_s on the motor.
            let step = (target - rho).clamp(-self.p.fall_rate * dt, self.p.recovery_rate * dt);
            self.rho[i] = (rho + step).clamp(0.0, 1.0);
        }
    }

    /// E_fric over the window, per motor [J], eq. (19).
    pub fn e_fric(&self) -> &V7 {
        &self.e_fric
    }

    /// Compensation scale rho in [0, 1], per motor.
    pub fn rho(&self) -> &V7 {
        &self.rho
    }
}
