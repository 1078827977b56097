//! The simulated flexible-joint robot of paper Sec. III, eqs. (20)-(26), and its integrator.
//!
//! Equations (link coordinates unless marked "motor"):
//!
//! - theta = T theta_m (eq. (25)), T of eq. (26) ([`frictiond_model::coupling`]);
//! - elastic torque tau = K (T theta_m - q) (eq. (23)), K = T^-T K_m T^-1 [Nm/rad];
//! - total joint torque tau_a = tau + D K^-1 tau' = K (theta - q) + D (theta' - q') (eq. (22));
//! - links: M(q) q'' + C(q, q') q' + g(q) = tau_a + tau_ext (eq. (21)), from the shared
//!   rigid-body model, with the external joint torque of [`crate::forces`] held over a period;
//! - motors (motor coordinates): J_m theta_m'' = u_m - T^T tau_a - tau_fm (eq. (20)), with the
//!   per-motor friction tau_fm of [`crate::friction`].
//!
//! Integrator (one call of [`Plant::step`] = one control period of `substeps` equal steps h). The
//! joints are stiff: K ~ 1e4 Nm/rad against wrist inertias of ~1e-4 kg m^2 gives modes near
//! 900 Hz and an overdamped link-side D, so the linear spring-damper coupling, the viscous
//! friction and the motor sticking constraints are integrated implicitly by the midpoint rule,
//! and only the slow rigid-body terms explicitly:
//!
//! 1. predict the midpoint q_h = q + h/2 q' and v_h = q' + h/2 q'' (q'' extrapolated from the
//!    last two steps), and evaluate
//!    M_h = M(q_h) and n_h = C(q_h, v_h) v_h + g(q_h) once (CRBA and RNEA);
//! 2. solve the linear midpoint equations for the velocity increments dv (links) and dw (motors):
//!    M_h dv = h (tau_a,mid - n_h), J_m dw = h (u_m - T^T tau_a,mid - tau_fm),
//!    tau_a,mid = K s_mid + D s'_mid, s = T theta_m - q, with the 14 x 14 system reduced to two
//!    7 x 7 Cholesky solves (the link block, then its Schur complement on the motors);
//! 3. q += h (q' + dv / 2), theta_m += h (theta_m' + dw / 2), then the velocities.
//!
//! Steps 1 and the link half of 2 do not need the motor torque: [`Plant::prepare`] computes them
//! on their own, so that lockstep does the first substep's share while the controller computes
//! (the result is the same to the bit).
//!
//! With constant M this is the implicit midpoint rule, which conserves the quadratic energy of the
//! undamped springs exactly and is A-stable for any stiffness and damping; M and the Coriolis,
//! centrifugal and gravity terms at the predicted midpoint keep it second order. Without
//! friction, damping and gravity the total energy drifts by about -1.2e-7 (relative, 10 s, shipped
//! 3 kHz x 4 substeps; -1.8e-7 at 1 kHz x 10), see `tests/physics.rs`. The velocity predictor
//! matters: q' + h/2 q''(last step) gives 2.3e-6 in the same test, q' alone 3.1e-5.
//!
//! Sticking of the static friction laws: a sticking motor is a constraint dw = -theta_m' (it
//! ends the step at rest) inside the same solve, and its friction is the constraint torque. An
//! active-set loop releases a motor whose holding torque exceeds the breakaway level, and sticks a
//! slipping motor whose velocity would cross zero within the step. The brakes lock every motor
//! the same way, with unlimited holding torque (the links still swing on the springs).
//!
//! Everything is on fixed-size nalgebra types: no allocation.
//!
//! ```
//! use frictiond_model::config::parse;
//! use frictiond_model::dynamics::V7;
//! use hal_sim::friction::Friction;
//! use hal_sim::plant::Plant;
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/dlr-medical.toml")).unwrap();
//! let valid = parse(&text).unwrap();
//! let friction = Friction::from_config(&valid.model, &valid.config.plant);
//! let plant = Plant::new(&valid.model, friction, 1.0 / 3000.0, 4).unwrap();
//! let q0 = V7::from_column_slice(&valid.config.plant.initial_q.0);
//! let mut state = plant.rest_state(&q0);
//! // Motors locked: the springs carry gravity and nothing moves.
//! plant.step(&mut state, &V7::zeros(), true).unwrap();
//! assert!((state.q - q0).norm() < 1e-9);
//! assert_eq!(state.theta_m_dot, V7::zeros());
//! ```

use frictiond_model::config::FrictionModel;
use frictiond_model::coupling::{Coupling, OffPattern, Paired};
use frictiond_model::dynamics::{ArmModel, M7, N, V7};
use frictiond_model::robot::RobotModel;

use crate::friction::Friction;

/// Every motor's bit in [`PlantState::stuck`].
pub const ALL_MOTORS: u32 = (1 << N) - 1;

/// Active-set iterations per step before the last solution is accepted (each one changes the
/// stick state of at least one motor; in practice one or two suffice).
const MAX_ACTIVE_SET_ITERATIONS: usize = 2 * N + 2;

/// A LuGre motor slower than this fraction of v_s counts as sticking (pre-sliding) in
/// [`PlantState::stuck`]; the law itself needs no stick state.
const LUGRE_REST_FRACTION: f64 = 1e-2;

/// Why a step could not be taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PlantError {
    /// The step matrices are not positive definite: the state or the input is not finite.
    #[error("plant step failed: state or input is not finite")]
    NotFinite,
    /// The substep count is 0 or the period is not positive.
    #[error("plant needs a positive period and at least one substep")]
    BadStep,
    /// A link-coordinate matrix of the model does not have the coupling's pattern.
    #[error("plant model: {0}")]
    Pattern(#[from] OffPattern),
}

/// The simulated state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// Link positions q \[rad\].
    pub q: V7,
    /// Link velocities q' [rad/s].
    pub q_dot: V7,
    /// Motor positions theta_m, motor coordinates \[rad\].
    pub theta_m: V7,
    /// Motor velocities theta_m', motor coordinates [rad/s].
    pub theta_m_dot: V7,
    /// LuGre bristle deflection z per motor \[rad\] (0 for the static laws).
    pub z: V7,
    /// Bit i: motor i is sticking (or locked by the brakes).
    pub stuck: u32,
    /// Friction torque tau_fm per motor, the mean over the last control period (its impulse
    /// over the period, what an observer integrating over sample intervals sees) \[Nm\]; while
    /// braked, the holding torque of brake and friction together.
    pub tau_f: V7,
    /// Mean link accelerations q'' over the last step [rad/s^2], for the midpoint predictor.
    pub q_ddot: V7,
    /// The same over the step before [rad/s^2].
    pub q_ddot_prev: V7,
    /// External joint torque on the links, held over the control period (set before each
    /// period, [`crate::forces`]) \[Nm\].
    pub tau_ext: V7,
}

/// Mechanical energy of a state \[J\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy {
    /// Links, 1/2 q'^T M(q) q'.
    pub links: f64,
    /// Motors, 1/2 theta_m'^T J_m theta_m'.
    pub motors: f64,
    /// Springs, 1/2 s^T K s with s = T theta_m - q.
    pub springs: f64,
    /// Gravity U_g(q).
    pub gravity: f64,
}

impl Energy {
    /// The sum.
    pub fn total(&self) -> f64 {
        self.links + self.motors + self.springs + self.gravity
    }
}

/// The flexible-joint robot and its fixed-step integrator.
#[derive(Debug, Clone)]
pub struct Plant {
    arm: ArmModel,
    coupling: Coupling,
    k: Paired,
    k_inv: M7,
    j_m: V7,
    friction: Friction,
    /// The friction's f_c and f_v at construction, which [`Plant::scale_friction`] scales.
    friction_nominal: (V7, V7),
    substeps: u32,
    /// Substep h \[s\].
    h: f64,
    /// h/2 K + D: maps s' to the midpoint tau_a at fixed velocity.
    e: Paired,
    /// B = h/2 D + h^2/4 K: h tau_a,mid grows by B (T dw - dv) with the velocity increments.
    b: M7,
    /// B T.
    bt: M7,
    /// J_m + T^T B T: the motor block of the midpoint system.
    motor_block: M7,
    /// J_m + T^T B T + h/2 diag(f_v): the same with the midpoint viscous friction.
    motor_block_viscous: M7,
}

/// The part of a substep that does not depend on the motor torque ([`Plant::prepare`]).
#[derive(Debug, Clone, Copy)]
pub struct Prepared {
    /// The Cholesky factor L of M_h + B (upper triangle unused).
    l: M7,
    /// Z = L^-1 B T.
    z: M7,
    /// r = L^-1 h (tau_star - n_h).
    r: V7,
    /// Z^T Z: how the motors are coupled through the link block.
    through_links: M7,
    /// The motors' right-hand side without the torque: Z^T r - h T^T tau_star.
    b0_free: V7,
    /// The spring torque on the motors, T^T K s [Nm].
    load: V7,
}

/// What the motor solve of one step returns.
struct MotorStep {
    dw: V7,
    tau_f: V7,
    z: V7,
    stuck: u32,
}

impl Plant {
    /// A plant with period `dt_control` \[s\] split into `substeps` steps.
    pub fn new(
        model: &RobotModel,
        friction: Friction,
        dt_control: f64,
        substeps: u32,
    ) -> Result<Self, PlantError> {
        if substeps == 0 || dt_control.is_nan() || dt_control <= 0.0 {
            return Err(PlantError::BadStep);
        }
        let h = dt_control / f64::from(substeps);
        let c = model.coupling;
        let b = model.d * (0.5 * h) + model.k * (0.25 * h * h);
        let bt = b * c.t();
        let motor_block = M7::from_diagonal(&model.j_m) + c.t().transpose() * bt;
        Ok(Self {
            arm: model.arm,
            coupling: c,
            k: c.paired(&model.k)?,
            k_inv: model.k_inv,
            j_m: model.j_m,
            e: c.paired(&(model.k * (0.5 * h) + model.d))?,
            motor_block,
            motor_block_viscous: motor_block + M7::from_diagonal(&(friction.f_v * (0.5 * h))),
            b,
            bt,
            friction_nominal: (friction.f_c, friction.f_v),
            friction,
            substeps,
            h,
        })
    }

    /// Friction `factor` times what it was built with, f_c and f_v alike (a drift over time,
    /// `plant.drift_ramp`), from the next step on.
    pub fn scale_friction(&mut self, factor: f64) {
        let (f_c, f_v) = self.friction_nominal;
        self.friction.f_c = f_c * factor;
        self.friction.f_v = f_v * factor;
        self.motor_block_viscous =
            self.motor_block + M7::from_diagonal(&(self.friction.f_v * (0.5 * self.h)));
    }

    /// At rest at link pose `q0` with the springs carrying gravity: T theta_m = q0 + K^-1 g(q0),
    /// every motor sticking.
    pub fn rest_state(&self, q0: &V7) -> PlantState {
        let theta = q0 + self.k_inv * self.arm.gravity(q0);
        let theta_m = self.coupling.motor_from_theta(&theta);
        PlantState {
            q: *q0,
            q_dot: V7::zeros(),
            theta_m,
            theta_m_dot: V7::zeros(),
            z: V7::zeros(),
            stuck: ALL_MOTORS,
            tau_f: V7::zeros(),
            q_ddot: V7::zeros(),
            q_ddot_prev: V7::zeros(),
            tau_ext: V7::zeros(),
        }
    }

    /// The rigid-body model of the links (with the true payload).
    pub fn arm(&self) -> &ArmModel {
        &self.arm
    }

    /// Elastic joint torque tau = K (T theta_m - q) \[Nm\], eq. (23).
    pub fn tau(&self, s: &PlantState) -> V7 {
        self.k
            .mul(&(self.coupling.theta_from_motor(&s.theta_m) - s.q))
    }

    /// Mechanical energy of links, motors, springs and gravity.
    pub fn energy(&self, s: &PlantState) -> Energy {
        let spring = self.coupling.theta_from_motor(&s.theta_m) - s.q;
        Energy {
            links: self.arm.kinetic_energy(&s.q, &s.q_dot),
            motors: 0.5 * s.theta_m_dot.dot(&s.theta_m_dot.component_mul(&self.j_m)),
            springs: 0.5 * spring.dot(&self.k.mul(&spring)),
            gravity: self.arm.potential_energy(&s.q),
        }
    }

    /// Advances one control period: `substeps` steps with motor torque `u_m` (motor coordinates,
    /// \[Nm\]) held, or with every motor locked when `brakes` is set. The period is fixed at
    /// construction, because the matrices of the implicit spring-damper step depend on it.
    pub fn step(&self, s: &mut PlantState, u_m: &V7, brakes: bool) -> Result<(), PlantError> {
        let first = self.prepare(s)?;
        self.step_prepared(s, &first, u_m, brakes)
    }

    /// [`Plant::step`] with its first substep's [`Prepared`] part already computed from `s`
    /// (by [`Plant::prepare`], for instance while the controller computes `u_m`): the same
    /// result, bit for bit.
    pub fn step_prepared(
        &self,
        s: &mut PlantState,
        first: &Prepared,
        u_m: &V7,
        brakes: bool,
    ) -> Result<(), PlantError> {
        self.complete(s, first, u_m, brakes)?;
        let mut impulse = s.tau_f;
        for _ in 1..self.substeps {
            let p = self.prepare(s)?;
            self.complete(s, &p, u_m, brakes)?;
            impulse += s.tau_f;
        }
        s.tau_f = impulse / self.substeps as f64;
        Ok(())
    }

    /// What a substep from state `s` computes before it needs the motor torque: the midpoint
    /// M_h and n_h, the link block's factor and its elimination onto the motors.
    pub fn prepare(&self, s: &PlantState) -> Result<Prepared, PlantError> {
        let h = self.h;
        // Midpoint predictor; the velocity extrapolates the link acceleration of the last two
        // steps (taken at t - h/2 and t - 3h/2) to t + h/4, so that v_h is second order.
        let q_h = s.q + s.q_dot * (0.5 * h);
        let v_h = s.q_dot + (s.q_ddot * 1.75 - s.q_ddot_prev * 0.75) * (0.5 * h);
        let (m, n) = self.arm.mass_matrix_and_rnea(&q_h, &v_h, &V7::zeros());
        let c = &self.coupling;
        let spring = c.theta_from_motor(&s.theta_m) - s.q;
        let spring_rate = c.theta_from_motor(&s.theta_m_dot) - s.q_dot;
        let k_spring = self.k.mul(&spring);
        // h tau_a,mid = h tau_star + B (T dw - dv).
        let tau_star = k_spring + self.e.mul(&spring_rate);
        // With M_h + B = L L^T, Z = L^-1 B T and r = L^-1 h (tau_star - n_h): the link block
        // eliminated leaves the motors B T^T (M_h + B)^-1 B T = Z^T Z and (B T)^T dv_0 = Z^T r,
        // and then dv = (M_h + B)^-1 (h (tau_star - n_h) + B T dw) = L^-T (r + Z dw).
        let l = (m + self.b)
            .cholesky()
            .ok_or(PlantError::NotFinite)?
            .unpack_dirty();
        let mut z = self.bt;
        l.solve_lower_triangular_unchecked_mut(&mut z);
        let mut r = (tau_star + s.tau_ext - n) * h;
        l.solve_lower_triangular_unchecked_mut(&mut r);
        // Z^T Z is symmetric: half the dot products.
        let mut through_links = M7::zeros();
        for j in 0..N {
            for i in 0..=j {
                let v = z.column(i).dot(&z.column(j));
                through_links[(i, j)] = v;
                through_links[(j, i)] = v;
            }
        }
        Ok(Prepared {
            through_links,
            b0_free: z.tr_mul(&r) - c.torque_to_motor(&tau_star) * h,
            load: c.torque_to_motor(&k_spring),
            l,
            z,
            r,
        })
    }

    /// The substep from `s` with its prepared part `p` and motor torque `u_m`.
    fn complete(
        &self,
        s: &mut PlantState,
        p: &Prepared,
        u_m: &V7,
        brakes: bool,
    ) -> Result<(), PlantError> {
        let h = self.h;
        let b0 = u_m * h + p.b0_free;
        let motors = self.solve_motors(&p.through_links, &b0, s, &p.load, brakes)?;
        let mut dv = p.r + p.z * motors.dw;
        p.l.ad_solve_lower_triangular_unchecked_mut(&mut dv);
        s.q += (s.q_dot + dv * 0.5) * h;
        s.theta_m += (s.theta_m_dot + motors.dw * 0.5) * h;
        s.q_dot += dv;
        s.theta_m_dot += motors.dw;
        s.q_ddot_prev = s.q_ddot;
        s.q_ddot = dv / h;
        s.z = motors.z;
        s.stuck = motors.stuck;
        s.tau_f = motors.tau_f;
        Ok(())
    }

    /// Solves G dw = b - h tau_fm for the motor velocity increments, with the friction law and
    /// the stick constraints. G = J_m + T^T B T - `through_links` and `b0` are the motor system
    /// without friction (the link block eliminated).
    fn solve_motors(
        &self,
        through_links: &M7,
        b0: &V7,
        s: &PlantState,
        load: &V7,
        brakes: bool,
    ) -> Result<MotorStep, PlantError> {
        let h = self.h;
        let f = &self.friction;
        let w = &s.theta_m_dot;
        let g0 = &(self.motor_block - through_links);
        // Viscous friction at the midpoint velocity: f_v (w + dw/2).
        let g = self.motor_block_viscous - through_links;
        let b_visc = b0 - f.f_v.component_mul(w) * h;
        if brakes {
            let dw = constrained_solve(&g, &b_visc, w, ALL_MOTORS)?;
            let tau_f = (b0 - g0 * dw) / h;
            return Ok(MotorStep {
                dw,
                tau_f,
                z: s.z,
                stuck: ALL_MOTORS,
            });
        }
        if f.model == FrictionModel::Lugre {
            let mut z = s.z;
            let mut bristles = V7::zeros();
            for i in 0..N {
                z[i] = f.lugre_advance(i, s.z[i], w[i], h, load[i]);
                bristles[i] = f.lugre_bristles(i, 0.5 * (s.z[i] + z[i]), (z[i] - s.z[i]) / h);
            }
            let dw = constrained_solve(&g, &(b_visc - bristles * h), w, 0)?;
            let w_new = w + dw;
            let mut stuck = 0;
            for i in 0..N {
                if w_new[i].abs() < LUGRE_REST_FRACTION * f.v_s {
                    stuck |= 1 << i;
                }
            }
            let tau_f = bristles + f.f_v.component_mul(&(w + dw * 0.5));
            return Ok(MotorStep {
                dw,
                tau_f,
                z,
                stuck,
            });
        }
        // Static laws: active set of sticking motors. A motor at rest starts sticking; its
        // direction of slip is that of its velocity, or of its holding torque once released.
        let mut breakaway = V7::zeros();
        let mut stuck = 0u32;
        let mut dir = V7::zeros();
        for i in 0..N {
            breakaway[i] = f.breakaway(i, load[i]);
            dir[i] = w[i].signum() * f64::from(u8::from(w[i] != 0.0));
            let can_stick = breakaway[i] > 0.0;
            if can_stick && (s.stuck & (1 << i) != 0 || w[i] == 0.0) {
                stuck |= 1 << i;
            }
        }
        let mut kinetic = V7::zeros();
        let mut iterations = 0;
        let (dw, hold) = loop {
            for i in 0..N {
                kinetic[i] = if stuck & (1 << i) == 0 {
                    dir[i] * f.level(i, w[i], load[i])
                } else {
                    0.0
                };
            }
            let dw = constrained_solve(&g, &(b_visc - kinetic * h), w, stuck)?;
            let hold = (b0 - g0 * dw) / h;
            iterations += 1;
            if iterations == MAX_ACTIVE_SET_ITERATIONS {
                break (dw, hold);
            }
            let mut changed = false;
            for i in 0..N {
                let bit = 1 << i;
                if stuck & bit != 0 {
                    if hold[i].abs() > breakaway[i] {
                        stuck &= !bit;
                        dir[i] = hold[i].signum();
                        changed = true;
                    }
                } else if breakaway[i] > 0.0 && (w[i] + dw[i]) * dir[i] < 0.0 {
                    stuck |= bit;
                    changed = true;
                }
            }
            if !changed {
                break (dw, hold);
            }
        };
        let mut tau_f = kinetic + f.f_v.component_mul(&(w + dw * 0.5));
        for i in 0..N {
            if stuck & (1 << i) != 0 {
                tau_f[i] = hold[i];
            }
        }
        Ok(MotorStep {
            dw,
            tau_f,
            z: s.z,
            stuck,
        })
    }
}

/// Solves `g dw = b` with dw_i = -w_i (the motor ends the step at rest) for every motor in
/// `fixed`, by replacing those rows and columns with the identity.
fn constrained_solve(g: &M7, b: &V7, w: &V7, fixed: u32) -> Result<V7, PlantError> {
    let mut gc = *g;
    let mut bc = *b;
    for i in 0..N {
        if fixed & (1 << i) == 0 {
            continue;
        }
        let dwi = -w[i];
        for j in 0..N {
            bc[j] -= g[(j, i)] * dwi;
            gc[(i, j)] = 0.0;
            gc[(j, i)] = 0.0;
        }
        gc[(i, i)] = 1.0;
    }
    for i in 0..N {
        if fixed & (1 << i) != 0 {
            bc[i] = -w[i];
        }
    }
    gc.cholesky()
        .map(|c| c.solve(&bc))
        .ok_or(PlantError::NotFinite)
}
