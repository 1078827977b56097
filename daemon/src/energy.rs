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
//! torque.
//!
//! The window: eq. (19) leaves t0 open. A fixed t0 = t - window lets the dissipation of a fast
//! move (joules) hide the energy a limit cycle generates after it (tenths of millijoules per
//! slip, measured in docs/results/RESULTS.md, E3). So E_fric takes the t0 within the last
//! `window` that gives the most: the energy friction and compensation generated over any
//! interval ending now, >= 0, 0 while they dissipate. The window is kept as [`BLOCKS`] block
//! minima of the cumulative energy (t0 resolved to window / BLOCKS cycles), allocated once.
//!
//! Reaction: a motor trips when E_fric exceeds its threshold and stays tripped until E_fric
//! falls below hysteresis x threshold (a Schmitt trigger). While tripped, `switch-off` drives the
//! compensation scale rho towards 0 and `scale-down` towards threshold / (the largest E_fric
//! since the trip); released, rho recovers towards its ceiling (1 in motion). rho moves at most
//! `fall_rate` [1/s] down and `recovery_rate` [1/s] up, so neither reaction is a torque step.
//!
//! Rest (what tells the limit cycle of E3 from a stick-slip at a reversal): the caller says
//! which motors' references are at rest (commanded slower than `energy.rest_speed` for
//! `energy.rest_after_s`; per motor, because the differential motor of a coupled pair rests
//! while both its joints move). A resting reference asks nothing of the motor, so energy that friction and compensation generate then
//! is the stick-slip limit cycle (Fig. 5) and nothing else; in motion, a reversal's stick-slip
//! generates as much (RESULTS.md, the benign floor) and is normal. So at rest a second, lower
//! threshold applies to E_rest, the energy generated over any interval that lies both in the
//! window and in the rest (E_rest <= E_fric: the move before the rest does not count), and each
//! trip at rest multiplies the ceiling rho returns to at rest by `retrip_factor`: when the
//! compensation comes back at the stuck end point and the stick-slip starts again, it comes
//! back weaker each time, until the stick-slip cannot restart (with rho < 1 a sticking motor's
//! estimate converges to u_c / (1 - rho) instead of ramping like an integrator up to breakaway).
//! The ceiling is remembered from rest to rest, because a limit cycle that one end point had
//! starts again at the next; a rest that ends without a trip raises it again by
//! 1 / `retrip_factor`, up to 1. In motion rho returns to 1. E_fric stays eq. (19): the
//! measurement is the same, only what it is compared with changes.
//!
//! ```
//! use frictiond::energy::{EnergyMonitor, EnergyParams};
//! use frictiond_model::config::Reaction;
//! use frictiond_model::dynamics::V7;
//! let p = EnergyParams {
//!     j_m: V7::repeat(0.3), f_v: V7::repeat(2.0), l: V7::repeat(700.0),
//!     window: 100, threshold: V7::repeat(0.01), reaction: Reaction::SwitchOff,
//!     hysteresis: 0.5, fall_rate: 50.0, recovery_rate: 2.0,
//!     rest_threshold: V7::repeat(0.001), retrip_factor: 0.5,
//! };
//! let dt = 1e-3;
//! let mut m = EnergyMonitor::new(&p, dt);
//! m.reset(&V7::zeros(), &V7::zeros(), &V7::zeros());
//! // The motor is pushed forward by more than the controller commands: energy is generated.
//! let mut theta = V7::zeros();
//! for _ in 0..50 {
//!     theta += V7::repeat(1e-3);
//!     m.update(&theta, &V7::repeat(1.0), &V7::repeat(-5.0), &V7::zeros(), 0, dt);
//! }
//! assert!(m.e_fric()[0] > 0.01);
//! assert!(m.rho()[0] < 1.0 && m.rho()[0] >= 1.0 - 50.0 * 50.0 * dt); // falls at 50 /s at most
//! ```

use frictiond_contract::MAX_JOINTS;
use frictiond_model::config::Reaction;
use frictiond_model::dynamics::V7;

/// Blocks the window is kept in: t0 is resolved to a block, window / BLOCKS cycles.
pub const BLOCKS: usize = 32;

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
    /// Threshold of E_rest per motor, at rest [J].
    pub rest_threshold: V7,
    /// Factor on the ceiling per trip within one rest, in (0, 1].
    pub retrip_factor: f64,
}

/// The per-motor energy monitor.
#[derive(Debug, Clone)]
pub struct EnergyMonitor {
    p: EnergyParams,
    phi_nominal: V7,
    dt_nominal: f64,
    /// Cumulative energy since `reset`, eq. (19) from the reset on [J].
    total: V7,
    /// Smallest `total` of each of the last [`BLOCKS`] blocks of the window, oldest at `head`.
    block_min: [V7; BLOCKS],
    head: usize,
    /// Cycles per block, and cycles so far in the current block.
    block_len: usize,
    in_block: usize,
    /// Smallest `total` of the current block.
    current_min: V7,
    /// Smallest of `block_min`.
    blocks_lowest: V7,
    e_fric: V7,
    nu: V7,
    s_prev: V7,
    theta_prev: V7,
    tau_am_prev: V7,
    rho: V7,
    /// Per motor: E_fric went above the threshold and has not yet fallen below hysteresis x
    /// threshold.
    tripped: [bool; MAX_JOINTS],
    /// Largest E_fric / threshold (or E_rest / rest threshold) since the trip [-].
    excess_peak: V7,
    /// Per motor: the reference was at rest in the previous cycle.
    at_rest: [bool; MAX_JOINTS],
    /// Smallest `total` since the rest began [J].
    rest_min: V7,
    /// E_rest [J] (module docs), 0 in motion.
    e_rest: V7,
    /// What rho returns to at rest [-] (in motion: 1).
    ceiling: V7,
    /// Per motor: a trip during the current rest.
    tripped_in_rest: [bool; MAX_JOINTS],
}

impl EnergyMonitor {
    /// Allocates the window; nothing allocates afterwards.
    pub fn new(p: &EnergyParams, dt: f64) -> Self {
        Self {
            phi_nominal: p.l.map(|l| (-l * dt).exp()),
            dt_nominal: dt,
            total: V7::zeros(),
            block_min: [V7::zeros(); BLOCKS],
            head: 0,
            block_len: p.window.max(1).div_ceil(BLOCKS),
            in_block: 0,
            current_min: V7::zeros(),
            blocks_lowest: V7::zeros(),
            e_fric: V7::zeros(),
            nu: V7::zeros(),
            s_prev: V7::zeros(),
            theta_prev: V7::zeros(),
            tau_am_prev: V7::zeros(),
            rho: V7::repeat(1.0),
            tripped: [false; MAX_JOINTS],
            excess_peak: V7::zeros(),
            at_rest: [false; MAX_JOINTS],
            rest_min: V7::zeros(),
            e_rest: V7::zeros(),
            ceiling: V7::repeat(1.0),
            tripped_in_rest: [false; MAX_JOINTS],
            p: p.clone(),
        }
    }

    /// Empties the window and starts from motor position `theta_m` [rad], velocity `v` [rad/s]
    /// and joint torque `tau_am` [Nm]; rho = 1.
    pub fn reset(&mut self, theta_m: &V7, v: &V7, tau_am: &V7) {
        // Every block starts at the reset's energy 0: t0 never lies before the reset.
        self.total = V7::zeros();
        self.block_min.fill(V7::zeros());
        self.head = 0;
        self.in_block = 0;
        self.current_min = V7::zeros();
        self.blocks_lowest = V7::zeros();
        self.e_fric = V7::zeros();
        self.nu = *v;
        self.s_prev = self.storage(v, &self.nu.clone());
        self.theta_prev = *theta_m;
        self.tau_am_prev = *tau_am;
        self.rho = V7::repeat(1.0);
        self.tripped = [false; MAX_JOINTS];
        self.at_rest = [false; MAX_JOINTS];
        self.e_rest = V7::zeros();
        self.tripped_in_rest = [false; MAX_JOINTS];
    }

    /// S = 1/2 J_m v^2 + 1/2 f_v L^-1 nu^2 [J], eq. (16).
    fn storage(&self, v: &V7, nu: &V7) -> V7 {
        V7::from_fn(|i, _| {
            0.5 * self.p.j_m[i] * v[i] * v[i] + 0.5 * self.p.f_v[i] / self.p.l[i] * nu[i] * nu[i]
        })
    }

    /// One cycle: motor position `theta_m` [rad] and velocity `v` [rad/s] at the new sample,
    /// `u_cm` [Nm] the controller torque (without compensation) applied since the previous
    /// sample, `tau_am` [Nm] the new joint torque in motor coordinates, `at_rest` bit i: motor
    /// i + 1's reference is at rest (module docs), `dt` [s] the cycle time.
    pub fn update(&mut self, theta_m: &V7, v: &V7, u_cm: &V7, tau_am: &V7, at_rest: u32, dt: f64) {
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
        self.total += s - self.s_prev - work;
        self.current_min = self.current_min.inf(&self.total);
        self.e_fric = self.total - self.current_min.inf(&self.blocks_lowest);
        self.in_block += 1;
        if self.in_block == self.block_len {
            self.block_min[self.head] = self.current_min;
            self.head = (self.head + 1) % BLOCKS;
            // Once per block, not per cycle.
            self.blocks_lowest = self
                .block_min
                .iter()
                .fold(V7::repeat(f64::INFINITY), |m, b| m.inf(b));
            self.current_min = self.total;
            self.in_block = 0;
        }
        self.s_prev = s;
        self.theta_prev = *theta_m;
        self.tau_am_prev = *tau_am;
        for i in 0..MAX_JOINTS {
            let rest = at_rest & (1 << i) != 0;
            if rest != self.at_rest[i] {
                // A rest begins with nothing generated in it; one without a trip lifts the
                // ceiling.
                self.rest_min[i] = self.total[i];
                if !rest && !self.tripped_in_rest[i] {
                    self.ceiling[i] = (self.ceiling[i] / self.p.retrip_factor).min(1.0);
                }
                self.tripped_in_rest[i] = false;
                self.at_rest[i] = rest;
            }
            if rest {
                self.rest_min[i] = self.rest_min[i].min(self.total[i]);
                self.e_rest[i] = (self.total[i] - self.rest_min[i]).min(self.e_fric[i]);
            } else {
                self.e_rest[i] = 0.0;
            }
        }
        self.react(dt);
    }

    fn react(&mut self, dt: f64) {
        for i in 0..self.rho.len() {
            let (thr, rest_thr, rho) = (self.p.threshold[i], self.p.rest_threshold[i], self.rho[i]);
            let excess = (self.e_fric[i] / thr).max(self.e_rest[i] / rest_thr);
            // A Schmitt trigger: tripped above the threshold, released below hysteresis x
            // threshold, so that E_fric wavering about the threshold cannot stall rho half-way.
            if excess > 1.0 {
                if !self.tripped[i] && self.at_rest[i] {
                    self.ceiling[i] *= self.p.retrip_factor;
                    self.tripped_in_rest[i] = true;
                }
                self.excess_peak[i] = if self.tripped[i] {
                    self.excess_peak[i].max(excess)
                } else {
                    excess
                };
                self.tripped[i] = true;
            } else if excess < self.p.hysteresis {
                self.tripped[i] = false;
            }
            let ceiling = if self.at_rest[i] {
                self.ceiling[i]
            } else {
                1.0
            };
            let target = match (self.tripped[i], self.p.reaction) {
                (false, _) => ceiling,
                (true, Reaction::SwitchOff) => 0.0,
                (true, Reaction::ScaleDown) => ceiling.min(1.0 / self.excess_peak[i]),
            };
            // Never a step: rho tau_f_hat is a torque of up to f_s on the motor.
            let step = (target - rho).clamp(-self.p.fall_rate * dt, self.p.recovery_rate * dt);
            self.rho[i] = (rho + step).clamp(0.0, 1.0);
        }
    }

    /// E_fric per motor [J]: eq. (19) from the t0 in the window that gives the most, >= 0.
    pub fn e_fric(&self) -> &V7 {
        &self.e_fric
    }

    /// Compensation scale rho in [0, 1], per motor.
    pub fn rho(&self) -> &V7 {
        &self.rho
    }

    /// E_rest per motor [J]: generated within the window and the current rest, 0 in motion.
    pub fn e_rest(&self) -> &V7 {
        &self.e_rest
    }

    /// Bit i: motor i + 1 is tripped.
    pub fn tripped(&self) -> u32 {
        self.tripped
            .iter()
            .enumerate()
            .fold(0, |m, (i, &t)| m | (u32::from(t) << i))
    }
}

crate::snapshot!(EnergyMonitor {
    total, block_min, head, in_block, current_min, blocks_lowest, e_fric, nu, s_prev, theta_prev,
    tau_am_prev, rho, tripped, excess_peak, at_rest, rest_min, e_rest, ceiling, tripped_in_rest,
} check |m| m.head < BLOCKS && m.in_block < m.block_len, "a window position inside the window");

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 1e-3;

    fn monitor(reaction: Reaction) -> EnergyMonitor {
        // No storage (J_m = f_v = 0): E_fric is the work term of eq. (19) alone.
        let p = EnergyParams {
            j_m: V7::zeros(),
            f_v: V7::zeros(),
            l: V7::repeat(700.0),
            window: 1000,
            threshold: V7::repeat(0.01),
            reaction,
            hysteresis: 0.5,
            fall_rate: 50.0,
            recovery_rate: 2.0,
            rest_threshold: V7::repeat(0.002),
            retrip_factor: 0.5,
        };
        let mut m = EnergyMonitor::new(&p, DT);
        m.reset(&V7::zeros(), &V7::zeros(), &V7::zeros());
        m
    }

    /// `cycles` cycles at constant speed `v` with controller torque `u_cm` and no joint torque:
    /// friction and compensation together deliver -u_cm, so the energy rate is -v u_cm.
    fn drive(m: &mut EnergyMonitor, theta: &mut f64, v: f64, u_cm: f64, cycles: usize) {
        drive_at(m, theta, v, u_cm, false, cycles);
    }

    /// Every motor at rest, or none.
    fn mask(rest: bool) -> u32 {
        if rest {
            0x7f
        } else {
            0
        }
    }

    /// [`drive`] with the reference at rest or not.
    fn drive_at(
        m: &mut EnergyMonitor,
        theta: &mut f64,
        v: f64,
        u_cm: f64,
        rest: bool,
        cycles: usize,
    ) {
        for _ in 0..cycles {
            *theta += v * DT;
            m.update(
                &V7::repeat(*theta),
                &V7::repeat(v),
                &V7::repeat(u_cm),
                &V7::zeros(),
                mask(rest),
                DT,
            );
        }
    }

    #[test]
    fn old_dissipation_does_not_hide_energy_generated_after_it() {
        let mut m = monitor(Reaction::SwitchOff);
        let mut theta = 0.0;
        // 1 J dissipated within the window (a move against friction)...
        drive(&mut m, &mut theta, 1.0, 2.0, 500);
        assert_eq!(m.e_fric()[0], 0.0, "dissipation is no generated energy");
        // ...then 0.02 J generated: a plain window sum would still read -0.98 J.
        drive(&mut m, &mut theta, 0.1, -1.0, 200);
        assert!(
            (m.e_fric()[0] - 0.02).abs() < 1e-9,
            "E_fric {}",
            m.e_fric()[0]
        );
        assert!(m.rho()[0] < 1.0, "the monitor reacts");
    }

    #[test]
    fn generated_energy_leaves_with_the_window() {
        let mut m = monitor(Reaction::SwitchOff);
        let mut theta = 0.0;
        drive(&mut m, &mut theta, 0.1, -1.0, 200);
        let e = m.e_fric()[0];
        assert!((e - 0.02).abs() < 1e-9);
        // At rest nothing changes until the generation is older than the window (1000 cycles
        // plus at most one block of 1000 / BLOCKS).
        drive(&mut m, &mut theta, 0.0, 0.0, 700);
        assert!((m.e_fric()[0] - e).abs() < 1e-12);
        drive(&mut m, &mut theta, 0.0, 0.0, 1000 + 1000 / BLOCKS + 1);
        assert_eq!(m.e_fric()[0], 0.0);
    }

    #[test]
    fn switch_off_latches_until_below_hysteresis_and_rho_never_steps() {
        let mut m = monitor(Reaction::SwitchOff);
        let mut theta = 0.0;
        // Above the threshold for 20 cycles only: rho keeps falling while E_fric stays above
        // hysteresis x threshold (the trip latches), by fall_rate x dt per cycle at most.
        drive(&mut m, &mut theta, 0.1, -1.0, 120);
        assert!(m.e_fric()[0] > 0.01);
        let mut last = m.rho()[0];
        for _ in 0..100 {
            drive(&mut m, &mut theta, 0.0, 0.0, 1);
            let rho = m.rho()[0];
            assert!(last - rho <= 50.0 * DT + 1e-12 && rho <= last);
            last = rho;
        }
        assert_eq!(m.rho()[0], 0.0, "switched off although E_fric held still");
        // Released once the energy has left the window, then back at recovery_rate.
        let mut waited = 0;
        while m.rho()[0] == 0.0 {
            drive(&mut m, &mut theta, 0.0, 0.0, 1);
            waited += 1;
            assert!(waited < 1200, "never released");
        }
        assert!(
            waited > 900,
            "released after {waited} cycles, with E_fric still in the window"
        );
        for _ in 0..100 {
            let before = m.rho()[0];
            drive(&mut m, &mut theta, 0.0, 0.0, 1);
            assert!((m.rho()[0] - before - 2.0 * DT).abs() < 1e-12);
        }
    }

    #[test]
    fn scale_down_aims_at_threshold_over_the_peak_energy() {
        let mut m = monitor(Reaction::ScaleDown);
        let mut theta = 0.0;
        drive(&mut m, &mut theta, 0.1, -1.0, 400); // E_fric 0.04 J: four times the threshold
        drive(&mut m, &mut theta, 0.0, 0.0, 200);
        assert!((m.rho()[0] - 0.25).abs() < 1e-9, "rho {}", m.rho()[0]);
    }

    /// In motion 2 mJ (below the 10 mJ threshold) is normal; at rest the same slip trips on
    /// the 2 mJ rest threshold, while the move's 5 mJ before the rest does not count.
    #[test]
    fn at_rest_a_lower_threshold_applies_to_what_the_rest_generated() {
        let mut m = monitor(Reaction::SwitchOff);
        let mut theta = 0.0;
        drive(&mut m, &mut theta, 0.1, -1.0, 50); // 5 mJ in motion
        assert_eq!(m.tripped(), 0);
        drive_at(&mut m, &mut theta, 0.0, 0.0, true, 10);
        assert_eq!(
            m.e_rest()[0],
            0.0,
            "the move before the rest does not count"
        );
        assert_eq!(m.tripped(), 0);
        drive_at(&mut m, &mut theta, 0.1, -1.0, true, 25); // a 2.5 mJ slip at rest
        assert!((m.e_rest()[0] - 0.0025).abs() < 1e-9);
        assert_eq!(m.tripped(), 0x7f);
        // The same slip in motion: no trip.
        let mut moving = monitor(Reaction::SwitchOff);
        drive(&mut moving, &mut theta, 0.1, -1.0, 25);
        assert_eq!(moving.tripped(), 0);
    }

    /// Each trip at rest halves what rho returns to at rest, remembered into the next rest;
    /// rho never steps; in motion it returns to 1, and a rest without a trip doubles the
    /// ceiling again.
    #[test]
    fn re_trips_at_rest_lower_the_ceiling_from_rest_to_rest() {
        let mut m = monitor(Reaction::SwitchOff);
        let mut theta = 0.0;
        let settle = |m: &mut EnergyMonitor, theta: &mut f64, rest: bool| {
            let mut last = m.rho()[0];
            for _ in 0..4000 {
                drive_at(m, theta, 0.0, 0.0, rest, 1);
                let rho = m.rho()[0];
                assert!((rho - last).abs() <= 50.0 * DT + 1e-12, "a step of rho");
                last = rho;
            }
            m.rho()[0]
        };
        let mut ceilings = Vec::new();
        for _ in 0..2 {
            drive_at(&mut m, &mut theta, 0.1, -1.0, true, 25); // a slip at rest: trip
            assert_ne!(m.tripped(), 0);
            ceilings.push(settle(&mut m, &mut theta, true)); // released, back to the ceiling
        }
        assert!(
            (settle(&mut m, &mut theta, false) - 1.0).abs() < 1e-9,
            "in motion: 1"
        );
        ceilings.push(settle(&mut m, &mut theta, true)); // the next rest remembers
        assert!((settle(&mut m, &mut theta, false) - 1.0).abs() < 1e-9);
        ceilings.push(settle(&mut m, &mut theta, true)); // after a rest without a trip: x 2
        for (c, want) in ceilings.iter().zip([0.5, 0.25, 0.25, 0.5]) {
            assert!((c - want).abs() < 1e-9, "ceilings {ceilings:?}");
        }
    }
}
