//! A small test plant: seven independent 1-DOF flexible joints (motor inertia J_m, spring K,
//! damping D, link inertia M, motor friction of hal-sim's laws with true sticking), integrated
//! with fine substeps.
//! With no coupling and no gravity the 7-DOF controller sees exactly this.

#![allow(dead_code)]

use frictiond::controller::{Controller, Step, StepInput};
use frictiond_contract::{SensorSample, TorqueCommand, APPLIED_NONE, MODE_ACTIVE};
use frictiond_model::config::{Config, ValidConfig};
use frictiond_model::dynamics::V7;
pub use hal_sim::friction::Friction;

/// The shipped configuration, decoupled and without gravity, after `edit`.
pub fn decoupled_config(edit: impl FnOnce(&mut Config)) -> ValidConfig {
    let text = include_str!("../../../config/dlr-medical.toml");
    let mut c: Config = toml::from_str(text).unwrap();
    c.robot.coupled_pairs.clear();
    c.robot.gravity = [0.0; 3];
    edit(&mut c);
    frictiond_model::config::validate(c).unwrap_or_else(|e| panic!("{e}"))
}

/// Friction-free motors.
pub fn no_friction() -> Friction {
    Friction::none()
}

/// Table I Coulomb and viscous friction of `valid`, exactly (no drift).
pub fn coulomb_viscous(valid: &ValidConfig) -> Friction {
    let mut f = Friction::none();
    f.f_c = valid.model.f_c;
    f.f_v = valid.model.f_v;
    f
}

pub struct FlexPlant {
    pub theta: V7,
    pub theta_dot: V7,
    pub q: V7,
    pub q_dot: V7,
    pub j_m: V7,
    pub m_link: V7,
    pub k: V7,
    pub d: V7,
    pub friction: Friction,
    stuck: [bool; 7],
    pub t: f64,
    seq: u64,
}

impl FlexPlant {
    pub fn new(valid: &ValidConfig, friction: Friction) -> Self {
        let c = &valid.config.robot;
        Self {
            theta: V7::zeros(),
            theta_dot: V7::zeros(),
            q: V7::zeros(),
            q_dot: V7::zeros(),
            j_m: V7::from_column_slice(&c.j_m.0),
            m_link: V7::from_column_slice(&[2.0, 1.5, 1.0, 0.5, 0.3, 0.1, 0.05]),
            k: V7::from_column_slice(&c.k_m.0),
            d: V7::from_column_slice(&c.d_m.0),
            friction,
            stuck: [true; 7],
            t: 0.0,
            seq: 0,
        }
    }

    /// Applies `u` (held) for `dt` in `substeps` steps.
    pub fn step(&mut self, u: &V7, dt: f64, substeps: usize) {
        let h = dt / substeps as f64;
        for _ in 0..substeps {
            for i in 0..7 {
                let tau_a = self.k[i] * (self.theta[i] - self.q[i])
                    + self.d[i] * (self.theta_dot[i] - self.q_dot[i]);
                let net = u[i] - tau_a;
                let v = self.theta_dot[i];
                if self.stuck[i] && net.abs() > self.friction.breakaway(i, 0.0) {
                    self.stuck[i] = false;
                }
                if !self.stuck[i] {
                    let dir = if v != 0.0 { v.signum() } else { net.signum() };
                    let tau_f = dir * self.friction.level(i, v, 0.0) + self.friction.f_v[i] * v;
                    let v_new = v + h * (net - tau_f) / self.j_m[i];
                    let sticks = self.friction.breakaway(i, 0.0) > 0.0;
                    if v != 0.0 && v_new.signum() != v.signum() && sticks {
                        self.theta_dot[i] = 0.0;
                        self.stuck[i] = true;
                    } else {
                        self.theta_dot[i] = v_new;
                    }
                }
                self.theta[i] += h * self.theta_dot[i];
                self.q_dot[i] += h * tau_a / self.m_link[i];
                self.q[i] += h * self.q_dot[i];
            }
        }
        self.t += dt;
    }

    /// The sensor sample of the current state (ideal sensors).
    pub fn sample(&mut self) -> SensorSample {
        self.seq += 1;
        let mut s = SensorSample::zeroed();
        s.n_joints = 7;
        s.seq = self.seq;
        s.stamp_ns = (self.t * 1e9) as u64;
        let tau = self.k.component_mul(&(self.theta - self.q));
        s.theta_m.copy_from_slice(self.theta.as_slice());
        s.tau.copy_from_slice(tau.as_slice());
        s
    }
}

/// Runs the controller against the plant for `seconds`; calls `each` with every command.
pub fn run_closed_loop(
    ctl: &mut Controller,
    plant: &mut FlexPlant,
    seconds: f64,
    mut each: impl FnMut(f64, &TorqueCommand, &frictiond_contract::Telemetry),
) {
    let dt = ctl.dt();
    let s = plant.sample();
    ctl.reset(&s, 0.0);
    let mut u = V7::zeros();
    // The command acting over the next interval, which the sample closing it names (lockstep).
    let mut acting = APPLIED_NONE;
    for k in 1..=(seconds / dt).round() as usize {
        plant.step(&u, dt, 20);
        let mut s = plant.sample();
        s.applied_seq = acting;
        let t = k as f64 * dt;
        let Step {
            command: cmd,
            telemetry: tel,
            ..
        } = ctl.step(&s, &StepInput::nominal(dt, t));
        u = V7::from_column_slice(&cmd.u_m);
        acting = if cmd.mode == MODE_ACTIVE {
            cmd.seq
        } else {
            APPLIED_NONE
        };
        each(t, &cmd, &tel);
    }
}
