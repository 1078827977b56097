//! One control step (docs/DESIGN.md, "One cycle"): the MIMO flexible-joint controller of eq. (35) in link
//! coordinates with the friction observer (eqs. (5)-(8)), the energy monitor (eq. (19)) and the
//! motor-coordinate transforms of eqs. (25), (29). Pure: no I/O, no clock, no allocation after
//! [`Controller::new`]; the daemon, the tests and offline replay call the same [`Controller::step`].
//!
//! The law, with K_T = beta K (eq. (45)), so K_T K^-1 = beta I and (K + K_T) K^-1 = (1 + beta) I:
//!
//! theta_d = q_d + K^-1 g(q_d)
//! u_c  = K_P (theta_d - theta) + K_D (theta_d' - theta') - beta tau - K_S K^-1 tau'
//!        + (1 + beta) g(q_d)                                             (eq. (35))
//! u_cm = T^T u_c                                                         (eq. (25))
//! u_m  = sat(u_cm + rho tau_f_hat)                                       (eq. (8))
//!
//! At the equilibrium of eqs. (48)-(49) (theta = theta_d, tau = g(q_d), zero rates) u_c = g(q_d):
//! the motor torque exactly balances the spring.
//!
//! `controller.feedforward = "dynamics"` extends g(q_d) to the whole link torque of the
//! reference, tau_d = M(q_d) q_d'' + C(q_d, q_d') q_d' + g(q_d) (one RNEA), and adds the motor
//! inertia J q_d''; for a resting reference both reduce exactly to eq. (35). It removes the
//! tracking error the arm's own dynamics cause, leaving what friction causes.
//!
//! ```
//! use frictiond::controller::{Controller, StepInput, StepOutcome};
//! use frictiond_model::config::parse;
//! use frictiond_contract::{SensorSample, MODE_ACTIVE};
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/dlr-medical.toml")).unwrap();
//! let valid = parse(&text).unwrap();
//! let mut c = Controller::of(&valid);
//! let mut s = SensorSample::zeroed();
//! s.n_joints = 7;
//! s.seq = 1;
//! c.reset(&s, 0.0);
//! s.seq = 2;
//! let step = c.step(&s, &StepInput::nominal(c.dt(), c.dt()));
//! assert_eq!(step.outcome, StepOutcome::Active);
//! let (cmd, tel) = (step.command, step.telemetry);
//! assert_eq!(cmd.mode, MODE_ACTIVE);
//! assert_eq!(cmd.seq, 2);
//! assert!(cmd.u_m.iter().all(|u| u.is_finite()));
//! assert_eq!(tel.seq, 2);
//! ```

use frictiond_contract::{
    Load, LoadReject, SensorSample, Setpoint, SetpointReject, Telemetry, TorqueCommand,
    FAULT_NON_FINITE, MAX_JOINTS, MODE_ACTIVE, MODE_FAULT, MODE_HOLD, STATE_ACTIVE, STATE_FAULT,
    TELEMETRY_AWAITING_ACK,
};
use frictiond_model::config::rules::condition_38_margin;
use frictiond_model::config::{
    CollisionReaction, CompensationMode, Feedforward, TrajectoryConfig, ValidConfig,
};
use frictiond_model::coupling::{Coupling, Paired};
use frictiond_model::dynamics::{ArmModel, M7, V7};
use frictiond_model::inertial::Inertial;
use frictiond_model::robot::RobotModel;

use crate::actuation::{Acted, CommandHistory};
use crate::collision::{
    CollisionParams, Decision, Detector, Flags, MomentumObserver, ReactionMachine, Transition,
};
use crate::energy::{EnergyMonitor, EnergyParams};
use crate::filters::{FilteredDerivative, LowPass, LowPass2};
use crate::friction::model_friction;
use crate::hybrid::Hybrid;
use crate::load::LoadBlend;
use crate::observer::FrictionObserver;
use crate::online_friction::{OnlineFriction, OnlineParams};
use crate::reference::Reference;

/// How a step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepOutcome {
    /// The command carries the control law's torque (mode ACTIVE).
    Active,
    /// An input or internal value was not finite: zero torque, FAULT with the non-finite bit,
    /// and the controller stays poisoned until the next `reset`.
    NonFinite,
}

/// What one step produced.
#[derive(Debug, Clone, Copy)]
pub struct Step {
    /// The command to publish.
    pub command: TorqueCommand,
    /// The cycle's telemetry (timing fields left 0 for the caller).
    pub telemetry: Telemetry,
    /// How it ended.
    pub outcome: StepOutcome,
}

/// What a cycle needs besides the sample.
#[derive(Debug, Clone, Copy)]
pub struct StepInput {
    /// Time since the previous sample [s] (a multiple of the period after lost samples).
    pub dt: f64,
    /// Time of this sample [s], on the clock `reset` was given.
    pub t: f64,
    /// CLOCK_MONOTONIC now [ns], for setpoint expiry.
    pub now_ns: u64,
    /// Overall compensation scale in [0, 1] (ramped to 0 on shutdown).
    pub compensation_scale: f64,
}

impl StepInput {
    /// A plain cycle: no setpoint, full compensation.
    pub fn nominal(dt: f64, t: f64) -> Self {
        Self {
            dt,
            t,
            now_ns: 0,
            compensation_scale: 1.0,
        }
    }
}

/// The control law's gains and model (eqs. (35), (45)).
#[derive(Debug, Clone)]
pub struct LawParams {
    /// The robot: coupling, stiffness, damping, inertias, nominal friction, limits, links.
    pub model: RobotModel,
    /// K_P per joint [Nm/rad].
    pub k_p: V7,
    /// K_D per joint [Nm s/rad].
    pub k_d: V7,
    /// K_S per joint [1/s], for the torque-rate feedback K_S K^-1 tau'.
    pub k_s: V7,
    /// beta of K_T = beta K (eq. (45)).
    pub beta: f64,
    /// Gravity only, or the reference's whole dynamics.
    pub feedforward: Feedforward,
    /// Model compensation: no friction below this motor speed [rad/s].
    pub deadband: f64,
    /// Hybrid: the feedforward's sign ramps over this commanded motor speed [rad/s].
    pub hybrid_band: f64,
}

/// Cut-offs of the signal conditioning [Hz].
#[derive(Debug, Clone, Copy)]
pub struct FilterParams {
    /// Motor velocity (and the observer's net torque).
    pub velocity_cutoff_hz: f64,
    /// Joint torque derivative.
    pub torque_derivative_cutoff_hz: f64,
}

/// Everything a [`Controller`] is built from, in narrow parts.
#[derive(Debug, Clone)]
pub struct ControllerParams {
    /// Nominal cycle time [s].
    pub dt: f64,
    /// Friction compensation.
    pub mode: CompensationMode,
    /// Gains and model.
    pub law: LawParams,
    /// Signal conditioning.
    pub filters: FilterParams,
    /// Observer gains L per motor [1/s] (eq. (6)).
    pub observer_l: V7,
    /// The energy monitor's.
    pub energy: EnergyParams,
    /// Whether the energy monitor acts (rho = 1 otherwise).
    pub energy_enabled: bool,
    /// A motor's reference is at rest for the energy monitor when commanded slower than
    /// `rest_speed` [rad/s] for `rest_after_s` [s].
    pub rest_speed: f64,
    /// See `rest_speed`.
    pub rest_after_s: f64,
    /// Online friction identification (hybrid's feedforward values, drift alert).
    pub online: OnlineParams,
    /// The reference.
    pub trajectory: TrajectoryConfig,
    /// The configured payload on the tip (`robot.payload`) and how long a new one takes to
    /// blend in (`robot.payload_blend_s`) [s].
    pub load: (Inertial, f64),
    /// The link side: external torque observer, detection, reaction.
    pub collision: CollisionParams,
}

impl ControllerParams {
    /// The parameters of a validated configuration.
    pub fn of(valid: &ValidConfig) -> Self {
        let c = &valid.config;
        let dt = 1.0 / c.timing.rate_hz;
        let l = v7(&c.observer.l.0);
        Self {
            dt,
            mode: c.compensation.mode,
            law: LawParams {
                model: valid.model.clone(),
                k_p: v7(&c.controller.k_p.0),
                k_d: v7(&c.controller.k_d.0),
                k_s: v7(&c.controller.k_s.0),
                beta: valid.beta,
                feedforward: c.controller.feedforward,
                deadband: c.compensation.model_deadband,
                hybrid_band: c.compensation.hybrid_band,
            },
            filters: FilterParams {
                velocity_cutoff_hz: c.observer.velocity_cutoff_hz,
                torque_derivative_cutoff_hz: c.observer.torque_derivative_cutoff_hz,
            },
            observer_l: l,
            energy: EnergyParams {
                j_m: valid.model.j_m,
                f_v: valid.model.f_v,
                l,
                window: (c.energy.window_s / dt).round().max(1.0) as usize,
                threshold: v7(&c.energy.threshold_j.0),
                reaction: c.energy.reaction,
                hysteresis: c.energy.hysteresis,
                fall_rate: c.energy.fall_rate,
                recovery_rate: c.energy.recovery_rate,
                rest_threshold: v7(&c.energy.rest_threshold_j.0),
                retrip_factor: c.energy.retrip_factor,
            },
            energy_enabled: c.energy.enabled,
            rest_speed: c.energy.rest_speed,
            rest_after_s: c.energy.rest_after_s,
            online: OnlineParams {
                l,
                f_c: valid.model.f_c,
                f_v: valid.model.f_v,
                forgetting_s: c.identification.forgetting_s,
                min_speed: c.identification.min_speed,
                drift_alert: c.identification.drift_alert,
                drift_hold_s: c.identification.drift_hold_s,
            },
            trajectory: c.trajectory.clone(),
            load: (
                c.robot.payload.map_or(Inertial::ZERO, |p| p.inertial()),
                c.robot.payload_blend_s,
            ),
            collision: CollisionParams::of(&c.collision),
        }
    }
}

/// Controller gains and model, link coordinates unless noted.
#[derive(Debug, Clone)]
struct Law {
    coupling: Coupling,
    k_inv: Paired,
    /// D K^-1, for tau_a = tau + D K^-1 tau' (eq. (22)).
    d_k_inv: Paired,
    /// K_S K^-1.
    k_s_k_inv: Paired,
    k_p: V7,
    k_d: V7,
    beta: f64,
    arm: ArmModel,
    f_c: V7,
    f_v: V7,
    tau_max: V7,
    deadband: f64,
    /// Motor inertia in link coordinates, for the `dynamics` feedforward [kg m^2].
    j: Paired,
    feedforward: Feedforward,
}

/// The control core: built once from a validated configuration.
#[derive(Debug, Clone)]
pub struct Controller {
    law: Law,
    mode: CompensationMode,
    dt: f64,
    velocity: FilteredDerivative,
    torque_rate: FilteredDerivative,
    /// The net motor torque u_m - tau_am through the velocity's filter, for the observer.
    net_torque: LowPass,
    observer: FrictionObserver,
    energy: EnergyMonitor,
    energy_enabled: bool,
    /// How long each motor's reference has not moved [s]; how slow and how long make a rest.
    still_for: V7,
    rest_speed: f64,
    rest_after_s: f64,
    online: OnlineFriction,
    hybrid: Hybrid,
    reference: Reference,
    load: LoadBlend,
    /// The link side (collision/): on or off, the observer, the low-pass of its known torque,
    /// the detector, the reaction and its gain K_R.
    collision_enabled: bool,
    momentum: MomentumObserver,
    /// q of the previous sample and its filtered derivative q' [rad, rad/s].
    q_prev: V7,
    link_velocity: LowPass2,
    drive_filter: LowPass2,
    detector: Detector,
    reaction: ReactionMachine,
    k_r: V7,
    /// Where the reference paused for the reaction in force [s].
    paused_at: f64,
    /// The commands sent, for the torque that acted over each sample interval.
    history: CommandHistory,
    /// tau_am of the previous sample [Nm].
    tau_am_prev: V7,
    /// tau_d of the previous cycle, for theta_d' [Nm].
    tau_d_prev: Option<V7>,
    /// Set when an internal value became non-finite: only `reset` clears it.
    poisoned: bool,
    /// Time of the last step [s] (on the clock of the stream it came from): where the reference
    /// paused when the controller is reset after a fault.
    t_last: Option<f64>,
}

fn v7(a: &[f64; MAX_JOINTS]) -> V7 {
    V7::from_column_slice(a)
}

impl Controller {
    /// Builds the core; nothing allocates afterwards.
    pub fn new(p: &ControllerParams) -> Self {
        let m = &p.law.model;
        let dt = p.dt;
        let k_s = M7::from_diagonal(&p.law.k_s);
        // Products of the coupling's forms keep its pattern exactly (coupling.rs).
        let paired = |x: M7| {
            m.coupling
                .paired(&x)
                .expect("the link-coordinate forms have the pattern of T (eq. (26))")
        };
        Self {
            law: Law {
                coupling: m.coupling,
                k_inv: paired(m.k_inv),
                d_k_inv: paired(m.d * m.k_inv),
                k_s_k_inv: paired(k_s * m.k_inv),
                k_p: p.law.k_p,
                k_d: p.law.k_d,
                beta: p.law.beta,
                arm: m.arm,
                f_c: m.f_c,
                f_v: m.f_v,
                tau_max: m.tau_max,
                deadband: p.law.deadband,
                j: paired(m.j),
                feedforward: p.law.feedforward,
            },
            mode: p.mode,
            dt,
            velocity: FilteredDerivative::new(p.filters.velocity_cutoff_hz, dt),
            net_torque: LowPass::new(p.filters.velocity_cutoff_hz, dt),
            torque_rate: FilteredDerivative::new(p.filters.torque_derivative_cutoff_hz, dt),
            observer: FrictionObserver::new(&p.observer_l, &m.j_m, dt),
            energy: EnergyMonitor::new(&p.energy, dt),
            energy_enabled: p.energy_enabled,
            still_for: V7::zeros(),
            rest_speed: p.rest_speed,
            rest_after_s: p.rest_after_s,
            online: OnlineFriction::new(&p.online, dt),
            hybrid: Hybrid::new(
                p.filters.velocity_cutoff_hz,
                &p.observer_l,
                &m.j_m,
                p.law.hybrid_band,
                p.rest_speed,
                dt,
            ),
            reference: Reference::new(&p.trajectory),
            load: LoadBlend::new(
                p.load.0,
                p.load.1,
                condition_38_margin(m, &p.law.k_p, p.law.beta).unwrap_or(0.0),
                m.arm.n() as u32,
            ),
            collision_enabled: p.collision.enabled,
            momentum: MomentumObserver::new(&p.collision.k_o, dt),
            q_prev: V7::zeros(),
            link_velocity: LowPass2::new(p.collision.velocity_cutoff_hz, dt),
            drive_filter: LowPass2::new(p.collision.velocity_cutoff_hz, dt),
            detector: Detector::new(
                &p.collision.contact,
                &p.collision.collision,
                p.collision.hysteresis,
                p.collision.min_duration_s,
                m.arm.n(),
                p.collision.settle_s(),
            ),
            reaction: ReactionMachine::new(
                p.collision.reaction,
                p.collision.recovery,
                p.collision.entry_s,
                p.collision.release_s,
            ),
            k_r: p.collision.k_r,
            paused_at: 0.0,
            history: CommandHistory::new(Acted::zero()),
            tau_am_prev: V7::zeros(),
            tau_d_prev: None,
            poisoned: false,
            t_last: None,
        }
    }

    /// The robot's joints, 1 to 7 (the `n_joints` of every payload; the rest is padding).
    pub fn n_joints(&self) -> u32 {
        self.law.arm.n() as u32
    }

    /// The core of a validated configuration ([`ControllerParams::of`]).
    pub fn of(valid: &ValidConfig) -> Self {
        Self::new(&ControllerParams::of(valid))
    }

    /// The nominal cycle time [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The compensation mode.
    pub fn mode(&self) -> CompensationMode {
        self.mode
    }

    /// (Re)starts bumplessly at the pose of `sample` at time `t` [s]: the reference starts (the
    /// first time) or resumes where it paused (after a fault, see [`Reference::resume`]) at the
    /// measured link position q = theta - K^-1 tau, filters start at rest, the observer at
    /// tau_f_hat = 0 and the energy window empty. Returns false (and stays poisoned) when the
    /// sample holds a non-finite value.
    pub fn reset(&mut self, sample: &SensorSample, t: f64) -> bool {
        let (theta_m, tau) = (v7(&sample.theta_m), v7(&sample.tau));
        if !theta_m.iter().chain(tau.iter()).all(|v| v.is_finite()) {
            self.poisoned = true;
            return false;
        }
        self.restart(&theta_m, &tau, t, self.t_last);
        true
    }

    /// [`Controller::reset`] on finite measurements; the reference resumes where it paused at
    /// `paused_at` [s], or starts when `None`.
    fn restart(&mut self, theta_m: &V7, tau: &V7, t: f64, paused_at: Option<f64>) {
        let (theta_m, tau) = (*theta_m, *tau);
        let c = &self.law.coupling;
        let q0 = c.theta_from_motor(&theta_m) - self.law.k_inv.mul(&tau);
        let tau_am = c.torque_to_motor(&tau);
        self.velocity.reset(&theta_m);
        self.net_torque.reset(&V7::zeros());
        self.tau_am_prev = tau_am;
        self.torque_rate.reset(&tau);
        self.observer
            .reset(&V7::zeros(), &V7::zeros(), &V7::zeros());
        self.hybrid.reset();
        // What was identified stays: a restart does not change the friction.
        self.online.restart(&V7::zeros());
        self.energy.reset(&theta_m, &V7::zeros(), &tau_am);
        self.still_for = V7::zeros();
        // At rest: p = 0, and the known torque is the spring's against gravity. A reaction in
        // force stays (a restart does not mean the contact is gone); its quiet time decides.
        let drive = tau - self.law.arm.gravity(&q0);
        self.drive_filter.reset(&drive);
        self.q_prev = q0;
        self.link_velocity.reset(&V7::zeros());
        self.momentum.reset(&V7::zeros(), &drive);
        self.detector.reset();
        match paused_at {
            None => self.reference.start(&q0, t),
            Some(paused_at) => self.reference.resume(&q0, t, paused_at),
        }
        // Whatever held the motors before (brakes, another controller) is not friction: start as
        // if the drive had balanced the measured joint torque.
        self.history.reset(Acted {
            u_m: tau_am,
            ..Acted::zero()
        });
        self.tau_d_prev = None;
        self.poisoned = false;
    }

    /// One cycle on a sample (validated by the caller; this is still safe on any input): the
    /// command to publish and the cycle's telemetry (timing fields left 0 for the caller).
    pub fn step(&mut self, sample: &SensorSample, input: &StepInput) -> Step {
        // The payload blends on with the cycles that control (and stands still in HOLD).
        self.load.advance(self.dt);
        self.apply_load();
        let mut cmd = TorqueCommand::zeroed();
        cmd.n_joints = self.n_joints();
        cmd.seq = sample.seq;
        let mut tel = Telemetry::zeroed();
        tel.n_joints = self.n_joints();
        tel.seq = sample.seq;
        tel.compensation = self.mode.code();

        let theta_m = v7(&sample.theta_m);
        let tau = v7(&sample.tau);
        let inputs_finite = theta_m.iter().chain(tau.iter()).all(|v| v.is_finite())
            && input.dt.is_finite()
            && input.dt > 0.0
            && input.t.is_finite()
            && input.compensation_scale.is_finite();
        if self.poisoned || !inputs_finite {
            return self.fault(cmd, tel);
        }
        let dt = input.dt;

        // Signal conditioning (step 2): one velocity for observer and controller.
        let mut v = self.velocity.update(&theta_m, dt);
        let mut tau_dot = self.torque_rate.update(&tau, dt);

        // The link side (collision/): tau_ext_hat, the flags and the reaction.
        let (r, flags, decision) = self.link_side(&theta_m, &tau, &tau_dot, input.t, dt);
        let awaiting_ack = decision.awaiting_ack;
        if self.reaction.kind() == CollisionReaction::Stop {
            if self.reaction.engaged() {
                return self.hold(cmd, tel, &theta_m, &tau, &r, flags, awaiting_ack);
            }
            if decision.transition == Some(Transition::Released) {
                // Released from a stop: restart at rest as after any brake hold (reaction.rs),
                // the reference resuming where the stop paused it.
                self.restart(&theta_m, &tau, input.t, Some(self.paused_at));
                (v, tau_dot) = (V7::zeros(), V7::zeros());
            }
        }
        self.t_last = Some(input.t);
        let law = &self.law;
        let c = &law.coupling;
        let theta = c.theta_from_motor(&theta_m);
        let theta_dot = c.theta_from_motor(&v);

        // tau_a = tau + D K^-1 tau' (eq. (22)), in motor coordinates (eq. (25)).
        let tau_am = c.torque_to_motor(&(tau + law.d_k_inv.mul(&tau_dot)));

        // Reference (step 4): theta_d = q_d + K^-1 tau_d, with tau_d = g(q_d) (eq. (35)), or with
        // `dynamics` feedforward the whole link torque of the reference,
        // tau_d = M(q_d) q_d'' + C(q_d, q_d') q_d' + g(q_d), plus the motor inertia J q_d''.
        let d = self.reference.at(input.t, input.now_ns);
        let (tau_d, motor_ff) = match law.feedforward {
            Feedforward::Gravity => (law.arm.gravity(&d.q_d), V7::zeros()),
            Feedforward::Dynamics => (
                law.arm.rnea(&d.q_d, &d.q_d_dot, &d.q_d_ddot),
                law.j.mul(&d.q_d_ddot),
            ),
        };
        let tau_d_dot = self
            .tau_d_prev
            .map_or(V7::zeros(), |prev| (tau_d - prev) / dt);
        let q = theta - law.k_inv.mul(&tau);
        let mut q_d = d.q_d;
        let theta_d = q_d + law.k_inv.mul(&tau_d);
        let theta_d_dot = d.q_d_dot + law.k_inv.mul(&tau_d_dot);

        // Eq. (35) with K_T K^-1 = beta I and (K + K_T) K^-1 = (1 + beta) I.
        let torque_feedback = -tau * law.beta - law.k_s_k_inv.mul(&tau_dot);
        let mut u_c = law.k_p.component_mul(&(theta_d - theta))
            + law.k_d.component_mul(&(theta_d_dot - theta_dot))
            + torque_feedback
            + tau_d * (1.0 + law.beta)
            + motor_ff;
        let w = self.reaction.weight();
        if w > 0.0 {
            // The reaction's law (reaction.rs): eq. (35) at the measured pose, at rest, with
            // tau_d = g(q) (+ K_R tau_ext_hat for the reflex), blended in by w.
            let mut tau_r = law.arm.gravity(&q);
            if self.reaction.kind() == CollisionReaction::Reflex {
                tau_r += self.k_r.component_mul(&r);
            }
            let u_r = law.k_p.component_mul(&(q + law.k_inv.mul(&tau_r) - theta))
                - law.k_d.component_mul(&theta_dot)
                + torque_feedback
                + tau_r * (1.0 + law.beta);
            u_c = u_c * (1.0 - w) + u_r * w;
            q_d = q_d * (1.0 - w) + q * w;
        }
        let u_cm = c.torque_to_motor(&u_c);
        // The hybrid's feedforward on the commanded motor velocity, with the values identified
        // up to the previous cycle (hybrid.rs).
        let v_d = c.motor_from_theta(&theta_d_dot);
        let feedforward = self
            .hybrid
            .feedforward(self.online.f_c(), self.online.f_v(), &v_d);
        // The energy monitor's rest, per motor: commanded slower than rest_speed for
        // rest_after_s (energy.rs).
        let mut at_rest = 0u32;
        for i in 0..MAX_JOINTS {
            let still = w == 0.0 && v_d[i].abs() <= self.rest_speed;
            self.still_for[i] = if still { self.still_for[i] + dt } else { 0.0 };
            at_rest |= u32::from(self.still_for[i] >= self.rest_after_s) << i;
        }

        // Observer (step 7) on the torque that acted over the interval this sample closes (the
        // bridge names it, `applied_seq`), filtered like the velocity: the interval-mean net
        // torque and the encoder difference describe the same interval, and the same low-pass
        // keeps them consistent, so acceleration is not mistaken for friction (the estimate is
        // tau_fm / (s/L + 1) through the velocity filter). All of it is the observer's linear
        // part (first-order hold between the filtered interval means, observer.rs).
        let intervals = (dt / self.dt).round().max(1.0) as u64;
        let acted = self
            .history
            .acting_over(sample.seq, sample.applied_seq, intervals);
        let net = self
            .net_torque
            .update(&(acted.u_m - (self.tau_am_prev + tau_am) * 0.5), dt);
        let tau_f_hat = self.observer.update(&V7::zeros(), &net, &v, dt);
        // Only hybrid applies the residual; the other modes need not filter the feedforward.
        let residual = if self.mode == CompensationMode::Hybrid {
            self.hybrid.residual(&tau_f_hat, &acted.feedforward, dt)
        } else {
            tau_f_hat
        };
        self.online.update(&v, &tau_f_hat, dt);
        self.tau_am_prev = tau_am;
        // Energy monitor (step 8) on the same interval: the torque that acted minus the
        // compensation in it is the controller's part u_cm of eq. (19), saturation included, so
        // E_fric is the energy of compensation and friction alone (energy.rs).
        if self.energy_enabled {
            self.energy.update(
                &theta_m,
                &v,
                &(acted.u_m - acted.compensation),
                &tau_am,
                at_rest,
                dt,
            );
        }
        let rho = if self.energy_enabled {
            *self.energy.rho()
        } else {
            V7::repeat(1.0)
        };
        let tau_f_model = model_friction(&law.f_c, &law.f_v, &v, law.deadband);

        // Compensation (step 9), saturation and finite check (step 10).
        let scale = input.compensation_scale.clamp(0.0, 1.0);
        let compensation = match self.mode {
            CompensationMode::None => V7::zeros(),
            CompensationMode::Model => tau_f_model * scale,
            CompensationMode::Observer => rho.component_mul(&tau_f_hat) * scale,
            CompensationMode::Hybrid => rho.component_mul(&(feedforward + residual)) * scale,
        };
        let u_m = (u_cm + compensation).zip_map(&law.tau_max, |u, max| u.clamp(-max, max));

        tel.q_d.copy_from_slice(q_d.as_slice());
        tel.q_err.copy_from_slice((q_d - q).as_slice());
        tel.tau_f_hat.copy_from_slice(tau_f_hat.as_slice());
        tel.tau_f_model.copy_from_slice(tau_f_model.as_slice());
        tel.tau_f_ff.copy_from_slice(feedforward.as_slice());
        tel.energy_tripped = self.energy.tripped();
        tel.friction_drift = self.online.drift();
        tel.at_rest = at_rest;
        tel.e_fric.copy_from_slice(self.energy.e_fric().as_slice());
        tel.e_rest.copy_from_slice(self.energy.e_rest().as_slice());
        tel.rho.copy_from_slice(rho.as_slice());
        tel.tau_residual.copy_from_slice((tau - tau_d).as_slice());
        self.link_telemetry(&mut cmd, &mut tel, &r, flags, awaiting_ack);

        let all_finite = u_m.iter().all(|x| x.is_finite())
            && feedforward.iter().all(|x| x.is_finite())
            && tel.q_err.iter().all(|x| x.is_finite())
            && tau_f_hat.iter().all(|x| x.is_finite())
            && r.iter().all(|x| x.is_finite())
            && self.energy.e_fric().iter().all(|x| x.is_finite());
        if !all_finite {
            self.poisoned = true;
            return self.fault(cmd, tel);
        }
        self.history.record(
            sample.seq,
            &Acted {
                u_m,
                compensation,
                feedforward,
            },
        );
        self.tau_d_prev = Some(tau_d);
        cmd.mode = MODE_ACTIVE;
        cmd.u_m.copy_from_slice(u_m.as_slice());
        tel.state = STATE_ACTIVE;
        tel.mode = MODE_ACTIVE;
        tel.u_m = cmd.u_m;
        Step {
            command: cmd,
            telemetry: tel,
            outcome: StepOutcome::Active,
        }
    }

    /// The link side of one cycle (collision/): the momentum observer on q = theta - K^-1 tau
    /// and q' = theta', detection, the reaction's decision (and what it changes in
    /// the reference). Returns tau_ext_hat, the flags and the decision.
    fn link_side(
        &mut self,
        theta_m: &V7,
        tau: &V7,
        tau_dot: &V7,
        t: f64,
        dt: f64,
    ) -> (V7, Flags, Decision) {
        let quiet = Decision {
            transition: None,
            awaiting_ack: false,
        };
        if !self.collision_enabled {
            return (V7::zeros(), Flags::default(), quiet);
        }
        let law = &self.law;
        let c = &law.coupling;
        // q from the spring deflection, q' its derivative through the link side's own
        // low-pass, and the known torques through the same (collision/mod.rs: why).
        let q = c.theta_from_motor(theta_m) - law.k_inv.mul(tau);
        let q_dot = self.link_velocity.update(&((q - self.q_prev) / dt), dt);
        self.q_prev = q;
        let m = law.arm.momentum(&q, &q_dot);
        let tau_j = tau + law.d_k_inv.mul(tau_dot);
        let drive = self.drive_filter.update(&(tau_j - m.beta), dt);
        let r = self.momentum.update(&m.p, &drive, dt);
        let flags = self.detector.update(&r, dt);
        let decision = self.reaction.update(flags.contact, flags.collision, dt);
        match decision.transition {
            Some(Transition::Entered) => {
                // A stop pauses the reference before this cycle (the last that controlled).
                self.paused_at = self.t_last.unwrap_or(t);
            }
            Some(Transition::Released) if self.reaction.kind() != CollisionReaction::Stop => {
                // Back onto the reference from here, bumplessly (reference.rs).
                self.reference.resume(&q, t, self.paused_at);
                self.tau_d_prev = None;
            }
            _ => {}
        }
        (r, flags, decision)
    }

    /// The link side's part of the command and the telemetry.
    fn link_telemetry(
        &self,
        cmd: &mut TorqueCommand,
        tel: &mut Telemetry,
        r: &V7,
        flags: Flags,
        awaiting_ack: bool,
    ) {
        tel.tau_ext_hat.copy_from_slice(r.as_slice());
        (tel.contact, tel.collision, tel.contact_link) =
            (flags.contact, flags.collision, flags.link);
        tel.reaction = self.reaction.code();
        cmd.reaction = tel.reaction;
        if awaiting_ack {
            tel.flags |= TELEMETRY_AWAITING_ACK;
        }
    }

    /// A cycle of the `stop` reaction: HOLD, the brakes hold the motors; the friction observer
    /// and the energy monitor wait (they would take the brakes for friction), the link side
    /// goes on.
    #[allow(clippy::too_many_arguments)]
    fn hold(
        &mut self,
        mut cmd: TorqueCommand,
        mut tel: Telemetry,
        theta_m: &V7,
        tau: &V7,
        r: &V7,
        flags: Flags,
        awaiting_ack: bool,
    ) -> Step {
        let law = &self.law;
        let q = law.coupling.theta_from_motor(theta_m) - law.k_inv.mul(tau);
        tel.q_d.copy_from_slice(q.as_slice());
        tel.e_fric.copy_from_slice(self.energy.e_fric().as_slice());
        self.link_telemetry(&mut cmd, &mut tel, r, flags, awaiting_ack);
        if !r.iter().chain(q.iter()).all(|x| x.is_finite()) {
            self.poisoned = true;
            return self.fault(cmd, tel);
        }
        cmd.mode = MODE_HOLD;
        tel.state = STATE_ACTIVE;
        tel.mode = MODE_HOLD;
        Step {
            command: cmd,
            telemetry: tel,
            outcome: StepOutcome::Active,
        }
    }

    /// Zero torque, FAULT, the non-finite bit; nothing non-finite leaves.
    fn fault(&mut self, mut cmd: TorqueCommand, mut tel: Telemetry) -> Step {
        cmd.mode = MODE_FAULT;
        cmd.fault = FAULT_NON_FINITE;
        cmd.u_m = [0.0; MAX_JOINTS];
        for a in [
            &mut tel.q_err,
            &mut tel.tau_f_hat,
            &mut tel.tau_f_model,
            &mut tel.tau_f_ff,
            &mut tel.e_fric,
            &mut tel.e_rest,
            &mut tel.q_d,
            &mut tel.tau_ext_hat,
        ] {
            a.iter_mut()
                .for_each(|x| *x = if x.is_finite() { *x } else { 0.0 });
        }
        tel.rho = [0.0; MAX_JOINTS];
        tel.u_m = [0.0; MAX_JOINTS];
        tel.state = STATE_FAULT;
        tel.mode = MODE_FAULT;
        tel.fault = FAULT_NON_FINITE;
        Step {
            command: cmd,
            telemetry: tel,
            outcome: StepOutcome::NonFinite,
        }
    }

    /// Offers a payload for the tip ([`LoadBlend::offer`]).
    pub fn offer_load(&mut self, l: &Load) -> Result<(), LoadReject> {
        self.load.offer(l, &self.law.arm)
    }

    /// Puts the load acting now into the arm's model (after a step of the blend, or a restore).
    pub fn apply_load(&mut self) {
        let payload = self.load.current();
        if payload != *self.law.arm.payload() {
            self.law.arm.set_payload(&payload);
        }
    }

    /// The load in force, its seq and how far it is blended in.
    pub fn load_in_force(&self) -> (Inertial, u64, f64) {
        self.load.in_force()
    }

    /// Offers an external setpoint to the reference (a rejected one leaves the previous one in
    /// force); the reason it was not taken.
    pub fn offer_setpoint(&mut self, sp: &Setpoint) -> Result<(), SetpointReject> {
        if sp.n_joints != self.n_joints() {
            return Err(SetpointReject::Mismatch);
        }
        self.reference.offer_setpoint(sp)
    }

    /// An acknowledge of the reaction in force (`collision.recovery = "acknowledge"`); whether
    /// a reaction was in force to take it.
    pub fn acknowledge(&mut self) -> bool {
        self.reaction.acknowledge()
    }

    /// The online-identified friction per motor: f_c [Nm], f_v [Nm s/rad] and their standard
    /// errors (online_friction.rs).
    pub fn friction_identified(&self) -> [V7; 4] {
        [
            *self.online.f_c(),
            *self.online.f_v(),
            self.online.f_c_sd(),
            self.online.f_v_sd(),
        ]
    }

    /// Whether a non-finite value was seen since the last successful `reset`.
    pub fn is_poisoned(&self) -> bool {
        self.poisoned
    }
}
crate::snapshot!(Controller {
    load,
    velocity,
    torque_rate,
    net_torque,
    observer,
    energy,
    reference,
    history,
    tau_am_prev,
    tau_d_prev,
    poisoned,
    t_last,
    momentum,
    q_prev,
    link_velocity,
    drive_filter,
    detector,
    reaction,
    paused_at,
    still_for,
    online,
    hybrid,
});
