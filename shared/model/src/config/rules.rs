//! Every rule a configuration must satisfy before any process uses it (docs/DESIGN.md, "Configuration").
//!
//! Each broken rule gives one [`ConfigIssue`] naming the key and the rule: passivity
//! (K_T = beta K, beta > 0, eq. (45)), condition (38) with the gravity Lipschitz bound of eq. (27)
//! computed from the model, discrete observer stability, positive definite K, D, J_m, positive
//! limits, and the ranges of every other setting.

use std::fmt;

use super::{Config, Gain, Joints, TrajectoryKind};
use crate::chain::Chain;
use crate::coupling::Coupling;
use crate::dynamics::{ArmModel, M7, V7};
use crate::robot::{MotorParams, RobotModel};

/// Largest observer gain times sample time L*T accepted.
///
/// The exact zero-order-hold observer with one sample of computational delay first goes
/// unstable near L*T = 1.7 (a 1-DOF sweep of the discretised observer); 1.0 keeps a margin of 1.7.
pub const OBSERVER_LT_MAX: f64 = 1.0;
/// Above this L*T the closed loop is poorly damped (damping ratio near 0.09 at 0.7): a warning.
pub const OBSERVER_LT_WARN: f64 = 0.5;
/// Largest energy-monitor window, in samples (its ring buffer is allocated at start).
pub const ENERGY_WINDOW_MAX_SAMPLES: f64 = 1_000_000.0;
/// Largest motor inertia [kg m^2] (Table I: about 1).
const MAX_J_M: f64 = 1e4;
/// Largest motor-side stiffness [Nm/rad] (harmonic drives with torque sensors: 1e4 - 1e5).
const MAX_K_M: f64 = 1e9;
/// Largest motor-side damping [Nm s/rad].
const MAX_D_M: f64 = 1e7;
/// Lowest simulation integration rate [Hz].
pub const PLANT_MIN_STEP_HZ: f64 = 10_000.0;
/// Longest shutdown ramp [s], so that SIGINT to exit stays within 100 ms.
pub const SHUTDOWN_RAMP_MAX_S: f64 = 0.08;

/// One broken rule (or, as a warning, one questionable setting).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigIssue {
    /// Dotted key, e.g. `controller.beta`.
    pub key: String,
    /// The rule, with the offending value.
    pub rule: String,
}

impl fmt::Display for ConfigIssue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.key, self.rule)
    }
}

struct Rules {
    /// The robot's joints: per-joint rules look at the first n values (the rest is padding).
    n: usize,
    issues: Vec<ConfigIssue>,
    warnings: Vec<ConfigIssue>,
}

impl Rules {
    fn fail(&mut self, key: &str, rule: String) {
        self.issues.push(ConfigIssue {
            key: key.into(),
            rule,
        });
    }

    fn warn(&mut self, key: &str, rule: String) {
        self.warnings.push(ConfigIssue {
            key: key.into(),
            rule,
        });
    }

    /// `lo < v` (or `lo <= v` when `inclusive`) and `v <= hi`, finite.
    fn range(&mut self, key: &str, v: f64, lo: f64, inclusive: bool, hi: f64, why: &str) -> bool {
        let ok = v.is_finite() && (v > lo || (inclusive && v == lo)) && v <= hi;
        if !ok {
            let lower = if inclusive { ">=" } else { ">" };
            let upper = if hi.is_finite() {
                format!(" and <= {hi}")
            } else {
                String::new()
            };
            self.fail(
                key,
                format!("must be a finite number {lower} {lo}{upper}{why}, got {v}"),
            );
        }
        ok
    }

    fn positive(&mut self, key: &str, v: f64, why: &str) -> bool {
        self.range(key, v, 0.0, false, f64::INFINITY, why)
    }

    fn non_negative(&mut self, key: &str, v: f64, why: &str) -> bool {
        self.range(key, v, 0.0, true, f64::INFINITY, why)
    }

    fn each(&mut self, key: &str, j: &Joints, mut ok: impl FnMut(f64) -> bool, rule: &str) -> bool {
        let bad: Vec<String> =
            j.0.iter()
                .take(self.n)
                .enumerate()
                .filter(|(_, v)| !ok(**v))
                .map(|(i, v)| format!("joint {} = {v}", i + 1))
                .collect();
        if !bad.is_empty() {
            self.fail(key, format!("{rule}; got {}", bad.join(", ")));
        }
        bad.is_empty()
    }

    fn each_positive(&mut self, key: &str, j: &Joints, why: &str) -> bool {
        self.each(
            key,
            j,
            |v| v.is_finite() && v > 0.0,
            &format!("every value must be a finite number > 0{why}"),
        )
    }

    fn each_non_negative(&mut self, key: &str, j: &Joints) -> bool {
        self.each(
            key,
            j,
            |v| v.is_finite() && v >= 0.0,
            "every value must be a finite number >= 0",
        )
    }

    fn each_finite(&mut self, key: &str, j: &Joints) -> bool {
        self.each(key, j, f64::is_finite, "every value must be finite")
    }
}

fn v7(j: &Joints) -> V7 {
    V7::from_column_slice(&j.0)
}

/// Checks every rule. Returns the derived model and beta when the robot and the controller are
/// consistent, the broken rules, and the warnings.
pub(crate) fn check(
    c: &Config,
    chain: Option<Chain>,
) -> (
    Option<(RobotModel, f64)>,
    Vec<ConfigIssue>,
    Vec<ConfigIssue>,
) {
    let mut r = Rules {
        n: c.robot.joints as usize,
        issues: Vec::new(),
        warnings: Vec::new(),
    };
    let model = check_robot(&mut r, c, chain);
    let beta = check_controller(&mut r, c, model.as_ref());
    check_observer(&mut r, c);
    check_energy(&mut r, c);
    check_collision(&mut r, c);
    check_trajectory(&mut r, c);
    check_timing(&mut r, c);
    check_safety(&mut r, c);
    check_plant(&mut r, c);
    let derived = model.zip(beta);
    (derived, r.issues, r.warnings)
}

fn check_robot(r: &mut Rules, c: &Config, chain: Option<Chain>) -> Option<RobotModel> {
    let rb = &c.robot;
    // The name does not enter the model: keep checking the controller against it.
    if let Err(rule) = check_robot_name(&rb.name) {
        r.fail("robot.name", rule);
    }
    let pairs: Vec<(usize, usize)> = rb
        .coupled_pairs
        .iter()
        .map(|[a, b]| (a.wrapping_sub(1), b.wrapping_sub(1)))
        .collect();
    let coupling = match Coupling::new(&pairs) {
        Ok(t) => Some(t),
        Err(e) => {
            r.fail("robot.coupled_pairs", format!("{e} (pairs are 1-based)"));
            None
        }
    };
    let mut ok = r.each_positive("robot.j_m", &rb.j_m, " (J_m must be positive definite)");
    ok &= r.each_positive(
        "robot.k_m",
        &rb.k_m,
        " (K = T^-T K_m T^-1 must be positive definite)",
    );
    ok &= r.each_positive(
        "robot.d_m",
        &rb.d_m,
        " (D = T^-T D_m T^-1 must be positive definite)",
    );
    // Beyond these the derived matrices (K, D, J and their inverses) lose all precision or
    // overflow, and a rule downstream would fail in terms of something else.
    for (key, j, max) in [
        ("robot.j_m", &rb.j_m, MAX_J_M),
        ("robot.k_m", &rb.k_m, MAX_K_M),
        ("robot.d_m", &rb.d_m, MAX_D_M),
    ] {
        ok &= r.each(
            key,
            j,
            |v| v <= max,
            &format!("every value must be at most {max:e} (the derived matrices would overflow)"),
        );
    }
    ok &= r.each_non_negative("robot.f_c", &rb.f_c);
    ok &= r.each_non_negative("robot.f_v", &rb.f_v);
    ok &= r.each_positive("robot.tau_max", &rb.tau_max, "");
    ok &= r.each_positive("robot.speed_max", &rb.speed_max, "");
    if !rb.gravity.iter().all(|g| g.is_finite()) {
        r.fail("robot.gravity", "must be 3 finite numbers".into());
        ok = false;
    }
    for (key, p) in [
        ("robot.payload", &rb.payload),
        ("plant.payload", &c.plant.payload),
    ] {
        if let Some(e) = p.as_ref().and_then(|p| p.inertial().physical().err()) {
            r.fail(
                key,
                format!("{e} (mass [kg], com [m] and inertia [kg m^2] in the tip frame)"),
            );
            ok = false;
        }
    }
    r.range(
        "robot.payload_blend_s",
        rb.payload_blend_s,
        0.0,
        false,
        10.0,
        " [s]",
    );
    let (coupling, chain) = (coupling?, chain?);
    if !ok {
        return None;
    }
    let motors = MotorParams {
        j_m: v7(&rb.j_m),
        k_m: v7(&rb.k_m),
        d_m: v7(&rb.d_m),
        f_c: v7(&rb.f_c),
        f_v: v7(&rb.f_v),
        tau_max: v7(&rb.tau_max),
        speed_max: v7(&rb.speed_max),
    };
    let mut arm = ArmModel::new(chain, rb.gravity);
    if let Some(p) = &rb.payload {
        arm.set_payload(&p.inertial());
    }
    let model = RobotModel::new(coupling, &motors, arm);
    if model.is_none() {
        r.fail(
            "robot.k_m",
            "K = T^-T K_m T^-1 is not positive definite".into(),
        );
    }
    model
}

/// Service names carry the robot name, so it must be a plain identifier.
fn check_robot_name(name: &str) -> Result<(), String> {
    let valid = !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_');
    if valid {
        Ok(())
    } else {
        Err(format!(
            "must be 1 to 64 characters of A-Z, a-z, 0-9, '-' or '_' (it is part of every service name), got {name:?}"
        ))
    }
}

/// Checks a robot name given on a command line with the same rule as `robot.name`.
pub fn robot_name_rule(name: &str) -> Result<(), ConfigIssue> {
    check_robot_name(name).map_err(|rule| ConfigIssue {
        key: "robot.name".into(),
        rule,
    })
}

fn gain_matrix(g: &Gain) -> M7 {
    match g {
        Gain::Diagonal(d) => M7::from_diagonal(&v7(d)),
        Gain::Full(rows) => M7::from_fn(|i, j| rows[i][j]),
    }
}

/// Smallest eigenvalue of the symmetric part of K (K + K_T + K_P)^-1 K_P with K_T = beta K,
/// the right-hand side of condition (38) [Nm/rad]; `None` when the sum is singular.
pub fn condition_38_margin(model: &RobotModel, k_p: &V7, beta: f64) -> Option<f64> {
    let k_p = M7::from_diagonal(k_p);
    let sum = model.k * (1.0 + beta) + k_p;
    let x = model.k * sum.try_inverse()? * k_p;
    let sym = (x + x.transpose()) * 0.5;
    Some(sym.symmetric_eigenvalues().min())
}

/// Gains and beta are checked on their own; proportionality of `k_t` and condition (38) need the
/// model.
fn check_controller(r: &mut Rules, c: &Config, m: Option<&RobotModel>) -> Option<f64> {
    let ct = &c.controller;
    let mut ok = r.each_positive("controller.k_p", &ct.k_p, " (K_P positive definite)");
    ok &= r.each_positive("controller.k_d", &ct.k_d, " (K_D positive definite)");
    ok &= r.each_non_negative("controller.k_s", &ct.k_s);
    let beta = match (&ct.beta, &ct.k_t) {
        (Some(_), Some(_)) => {
            r.fail(
                "controller.k_t",
                "give either controller.beta or controller.k_t, not both".into(),
            );
            None
        }
        (None, None) => {
            r.fail(
                "controller.beta",
                "missing: K_T = beta K needs beta > 0 (eq. (45)), or give controller.k_t".into(),
            );
            None
        }
        (Some(b), None) => r
            .positive("controller.beta", *b, " (K_T = beta K, eq. (45))")
            .then_some(*b),
        (None, Some(k_t)) => beta_of(r, &gain_matrix(k_t), &m?.k),
    };
    let (beta, m) = (beta.filter(|_| ok)?, m?);
    let alpha = m.alpha;
    match condition_38_margin(m, &v7(&ct.k_p), beta) {
        Some(lambda) if lambda > alpha => Some(beta),
        Some(lambda) => {
            r.fail(
                "controller.k_p",
                format!(
                    "condition (38) alpha I < K (K + K_T + K_P)^-1 K_P fails: its smallest eigenvalue is {lambda:.1} Nm/rad, not above the gravity Lipschitz bound alpha = {alpha:.1} Nm/rad; raise k_p or the joint stiffness"
                ),
            );
            None
        }
        None => {
            r.fail(
                "controller.k_p",
                "K + K_T + K_P is singular, condition (38) cannot be evaluated".into(),
            );
            None
        }
    }
}

/// beta with K_T = beta K, or an issue when K_T is not a positive multiple of K.
fn beta_of(r: &mut Rules, k_t: &M7, k: &M7) -> Option<f64> {
    let beta = k_t.dot(k) / k.dot(k);
    let residual = (k_t - k * beta).norm() / k.norm();
    if k_t.iter().all(|v| v.is_finite()) && beta > 0.0 && residual <= 1e-9 {
        return Some(beta);
    }
    r.fail(
        "controller.k_t",
        format!(
            "K_T must equal beta K with beta > 0 (eq. (45)), else A = T^T K (K + K_T)^-1 T^-T is not diagonal and the compensation is not passive (eq. (44)); best beta = {beta:.4}, relative mismatch {residual:.3}. Use controller.beta instead"
        ),
    );
    None
}

fn check_observer(r: &mut Rules, c: &Config) {
    let o = &c.observer;
    let rate = c.timing.rate_hz;
    let period = 1.0 / rate;
    if r.each_positive("observer.l", &o.l, " [1/s]") && rate.is_finite() && rate > 0.0 {
        let lt: Vec<f64> = o.l.0.iter().map(|l| l * period).collect();
        let worst = lt.iter().cloned().fold(0.0, f64::max);
        if worst > OBSERVER_LT_MAX {
            r.fail(
                "observer.l",
                format!(
                    "L * T must be <= {OBSERVER_LT_MAX} for a stable discrete observer with one sample of delay (T = 1 / timing.rate_hz = {period:.3e} s); largest L * T = {worst:.3}"
                ),
            );
        } else if worst > OBSERVER_LT_WARN {
            r.warn(
                "observer.l",
                format!(
                    "L * T = {worst:.3} above {OBSERVER_LT_WARN}: stable but poorly damped; lower L (e.g. 300-400 at 1 kHz)"
                ),
            );
        }
    }
    let nyquist = rate / 2.0;
    r.range(
        "observer.velocity_cutoff_hz",
        o.velocity_cutoff_hz,
        0.0,
        false,
        nyquist,
        " (below the Nyquist frequency timing.rate_hz / 2)",
    );
    r.range(
        "observer.torque_derivative_cutoff_hz",
        o.torque_derivative_cutoff_hz,
        0.0,
        false,
        nyquist,
        " (below the Nyquist frequency timing.rate_hz / 2)",
    );
}

fn check_collision(r: &mut Rules, c: &Config) {
    let k = &c.collision;
    let dt = 1.0 / c.timing.rate_hz;
    if r.each_positive("collision.k_o", &k.k_o, " [1/s]") {
        r.each(
            "collision.k_o",
            &k.k_o,
            |v| v * dt <= 0.5,
            &format!(
                "K_O T must be <= 0.5 (the observer's time constant spans at least two samples; \
                 T = 1 / timing.rate_hz = {dt:e} s)"
            ),
        );
    }
    let contact_ok = r.each_positive(
        "collision.contact_nm",
        &k.contact_nm,
        " (the lower threshold) [Nm]",
    );
    if r.each_positive("collision.collision_nm", &k.collision_nm, " [Nm]") && contact_ok {
        let bad: Vec<String> = (0..r.n)
            .filter(|&i| k.collision_nm.0[i] <= k.contact_nm.0[i])
            .map(|i| {
                format!(
                    "joint {}: {} <= {}",
                    i + 1,
                    k.collision_nm.0[i],
                    k.contact_nm.0[i]
                )
            })
            .collect();
        if !bad.is_empty() {
            r.fail(
                "collision.collision_nm",
                format!(
                    "every collision threshold must be above the joint's contact threshold \
                     (collision.contact_nm); got {}",
                    bad.join(", ")
                ),
            );
        }
    }
    r.range(
        "collision.hysteresis",
        k.hysteresis,
        0.0,
        false,
        0.999,
        " (fraction of a threshold below which its flag clears)",
    );
    r.range(
        "collision.min_duration_s",
        k.min_duration_s,
        0.0,
        true,
        1.0,
        " [s]",
    );
    r.each(
        "collision.k_r",
        &k.k_r,
        |v| v.is_finite() && (0.0..=10.0).contains(&v),
        "every value must be a finite number in [0, 10] (the reflex gain K_R)",
    );
    r.range(
        "collision.entry_s",
        k.entry_s,
        0.0,
        false,
        1.0,
        " (the reaction blends in over this time, no torque step) [s]",
    );
    r.positive("collision.release_s", k.release_s, " [s]");
    if k.recovery == super::Recovery::Acknowledge {
        r.fail(
            "collision.recovery",
            "\"acknowledge\" is not served yet (frictiond does not open the ack service: \
             with it iceoryx2 0.10's port setup hung in 2 of 9 test runs); use \"auto\""
                .into(),
        );
    }
}

fn check_energy(r: &mut Rules, c: &Config) {
    let e = &c.energy;
    if r.positive("energy.window_s", e.window_s, " [s]") {
        let samples = e.window_s * c.timing.rate_hz;
        if !(1.0..=ENERGY_WINDOW_MAX_SAMPLES).contains(&samples) {
            r.fail(
                "energy.window_s",
                format!(
                    "the window must hold 1 to {ENERGY_WINDOW_MAX_SAMPLES} samples at timing.rate_hz, got {samples:.0}"
                ),
            );
        }
    }
    r.each_positive(
        "energy.threshold_j",
        &e.threshold_j,
        " (a positive threshold, Sec. II.C)",
    );
    r.range(
        "energy.hysteresis",
        e.hysteresis,
        0.0,
        false,
        0.999,
        " (fraction of the threshold below which compensation recovers)",
    );
    r.positive("energy.fall_rate", e.fall_rate, " [1/s]");
    r.positive("energy.recovery_rate", e.recovery_rate, " [1/s]");
    r.non_negative("energy.rest_speed", e.rest_speed, " [rad/s]");
    r.non_negative("energy.rest_after_s", e.rest_after_s, " [s]");
    r.each_positive(
        "energy.rest_threshold_j",
        &e.rest_threshold_j,
        " (a positive threshold for a stick-slip at rest)",
    );
    r.range(
        "energy.retrip_factor",
        e.retrip_factor,
        0.0,
        false,
        1.0,
        " (each trip within one rest multiplies the ceiling of rho by it; 1: no lowering)",
    );
    let id = &c.identification;
    r.positive("identification.forgetting_s", id.forgetting_s, " [s]");
    r.positive("identification.min_speed", id.min_speed, " [rad/s]");
    r.positive(
        "identification.drift_alert",
        id.drift_alert,
        " (fraction of the calibrated value)",
    );
    r.non_negative("identification.drift_hold_s", id.drift_hold_s, " [s]");
    r.positive(
        "compensation.hybrid_band",
        c.compensation.hybrid_band,
        " [rad/s]",
    );
    if let Some(d) = &c.plant.drift_ramp {
        r.non_negative("plant.drift_ramp.start_s", d.start_s, " [s]");
        r.positive("plant.drift_ramp.duration_s", d.duration_s, " [s]");
        r.positive("plant.drift_ramp.factor", d.factor, " [-]");
    }
    r.non_negative(
        "compensation.model_deadband",
        c.compensation.model_deadband,
        " [rad/s]",
    );
}

fn check_trajectory(r: &mut Rules, c: &Config) {
    let t = &c.trajectory;
    match t.kind {
        TrajectoryKind::Periodic => {
            let p = &t.periodic;
            r.each_finite("trajectory.periodic.amplitude", &p.amplitude);
            r.each_finite("trajectory.periodic.phase", &p.phase);
            r.non_negative("trajectory.periodic.ramp_s", p.ramp_s, " [s]");
            if r.each_positive("trajectory.periodic.period_s", &p.period_s, " [s]") {
                for i in 0..r.n {
                    let peak =
                        p.amplitude.0[i].abs() * 2.0 * std::f64::consts::PI / p.period_s.0[i];
                    if peak > c.robot.speed_max.0[i] {
                        r.warn(
                            "trajectory.periodic",
                            format!(
                                "joint {} peak speed {peak:.2} rad/s exceeds robot.speed_max {}",
                                i + 1,
                                c.robot.speed_max.0[i]
                            ),
                        );
                    }
                }
            }
        }
        TrajectoryKind::PointToPoint => {
            let p = &t.point_to_point;
            if p.waypoints.is_empty() {
                r.fail(
                    "trajectory.point_to_point.waypoints",
                    "needs at least one waypoint".into(),
                );
            }
            if p.waypoints.len() > crate::config::MAX_WAYPOINTS {
                r.fail(
                    "trajectory.point_to_point.waypoints",
                    format!(
                        "{} waypoints, at most {} (the loop keeps them inline)",
                        p.waypoints.len(),
                        crate::config::MAX_WAYPOINTS
                    ),
                );
            }
            for (i, w) in p.waypoints.iter().enumerate() {
                r.each_finite(
                    &format!("trajectory.point_to_point.waypoints[{}]", i + 1),
                    w,
                );
            }
            r.positive("trajectory.point_to_point.move_s", p.move_s, " [s]");
            r.non_negative("trajectory.point_to_point.dwell_s", p.dwell_s, " [s]");
        }
        TrajectoryKind::Hold | TrajectoryKind::Setpoint => {}
    }
}

fn check_timing(r: &mut Rules, c: &Config) {
    let t = &c.timing;
    let rate_ok = r.range("timing.rate_hz", t.rate_hz, 0.0, false, 20_000.0, " [Hz]");
    if !(1..=99).contains(&t.priority) {
        r.fail(
            "timing.priority",
            format!(
                "must be a SCHED_FIFO priority in 1..=99, got {}",
                t.priority
            ),
        );
    }
    if rate_ok && f64::from(t.spin_us) * 1e-6 >= 1.0 / t.rate_hz {
        r.fail(
            "timing.spin_us",
            format!(
                "must be shorter than the period {:.0} us, got {}",
                1e6 / t.rate_hz,
                t.spin_us
            ),
        );
    }
    r.positive("timing.lockstep_timeout_s", t.lockstep_timeout_s, " [s]");
    if rate_ok {
        let period_us = 1e6 / t.rate_hz;
        r.range(
            "timing.phase_lead_us",
            t.phase_lead_us,
            0.0,
            true,
            period_us / 2.0,
            " [us] (at most half the period)",
        );
        r.range(
            "timing.phase_slew_us",
            t.phase_slew_us,
            0.0,
            false,
            period_us / 8.0,
            " [us] (above 0, at most an eighth of the period)",
        );
        r.range(
            "timing.stats_hz",
            t.stats_hz,
            10.0,
            true,
            t.rate_hz,
            " (LoopStats at 10 Hz or more, at most once per cycle)",
        );
        r.range(
            "timing.keyframe_hz",
            t.keyframe_hz,
            1.0,
            true,
            t.rate_hz,
            " (a keyframe at least every second, so a recording replays from within 1 s of \
             its start; at most once per cycle)",
        );
    }
    if let Some(cpu) = t.cpu {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        if cpu >= cores {
            r.warn(
                "timing.cpu",
                format!("CPU {cpu} does not exist on this machine ({cores} CPUs)"),
            );
        }
    }
}

/// Largest `safety.stamp_tolerance_s` [s]: beyond it a jump of the stamps goes unnoticed.
const STAMP_TOLERANCE_MAX_S: f64 = 1.0;

fn check_safety(r: &mut Rules, c: &Config) {
    let s = &c.safety;
    for (key, v) in [
        ("safety.stale_cycles", s.stale_cycles),
        ("safety.reject_limit", s.reject_limit),
        ("safety.init_cycles", s.init_cycles),
        ("safety.publish_fail_limit", s.publish_fail_limit),
    ] {
        if v == 0 {
            r.fail(key, "must be at least 1".into());
        }
    }
    r.each_positive("safety.max_abs_theta_m", &s.max_abs_theta_m, " [rad]");
    r.each_positive("safety.max_abs_tau", &s.max_abs_tau, " [Nm]");
    r.range(
        "safety.shutdown_ramp_s",
        s.shutdown_ramp_s,
        0.0,
        true,
        SHUTDOWN_RAMP_MAX_S,
        " so that shutdown completes within 100 ms",
    );
    r.range(
        "safety.stamp_tolerance_s",
        s.stamp_tolerance_s,
        0.0,
        true,
        STAMP_TOLERANCE_MAX_S,
        " (a sample's stamp gap may differ from its seq gap by this much)",
    );
}

fn check_plant(r: &mut Rules, c: &Config) {
    let p = &c.plant;
    r.each_positive("plant.drift_factor", &p.drift_factor, "");
    r.range(
        "plant.stribeck_ratio",
        p.stribeck_ratio,
        1.0,
        true,
        f64::INFINITY,
        " (static friction f_s >= Coulomb friction f_c)",
    );
    r.positive("plant.stribeck_velocity", p.stribeck_velocity, " [rad/s]");
    r.each_positive("plant.lugre_sigma0", &p.lugre_sigma0, " [Nm/rad]");
    r.each_non_negative("plant.lugre_sigma1", &p.lugre_sigma1);
    r.non_negative("plant.load_coefficient", p.load_coefficient, " [1/Nm]");
    r.non_negative("plant.encoder_resolution", p.encoder_resolution, " [rad]");
    r.non_negative("plant.torque_noise", p.torque_noise, " [Nm]");
    r.each_finite("plant.torque_offset", &p.torque_offset);
    r.each_finite("plant.initial_q", &p.initial_q);
    if p.delay_samples > 1000 {
        r.fail(
            "plant.delay_samples",
            format!("must be at most 1000, got {}", p.delay_samples),
        );
    }
    if p.watchdog_periods == 0 {
        r.fail("plant.watchdog_periods", "must be at least 1".into());
    }
    let step_hz = c.timing.rate_hz * f64::from(p.substeps);
    if p.substeps == 0 || step_hz < PLANT_MIN_STEP_HZ {
        r.fail(
            "plant.substeps",
            format!(
                "timing.rate_hz * plant.substeps must be >= {PLANT_MIN_STEP_HZ} Hz for stable integration, got {} * {} = {step_hz}",
                c.timing.rate_hz, p.substeps
            ),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{parse, validate, ConfigError};

    fn shipped() -> Config {
        toml::from_str(include_str!("../../../../config/dlr-medical.toml")).unwrap()
    }

    fn issues(c: Config) -> Vec<ConfigIssue> {
        match validate(c) {
            Err(ConfigError::Invalid(i)) => i,
            other => panic!("expected issues, got {other:?}"),
        }
    }

    #[test]
    fn both_shipped_configurations_are_valid() {
        for text in [
            include_str!("../../../../config/dlr-medical.toml"),
            include_str!("../../../../config/dlr-medical-1khz.toml"),
        ] {
            let v = parse(text).unwrap();
            assert!(v.warnings.is_empty(), "{:?}", v.warnings);
            assert_eq!(v.beta, 1.5);
        }
    }

    #[test]
    fn an_absurd_stiffness_is_named_not_a_rule_derived_from_it() {
        let mut c = shipped();
        c.robot.k_m.0[3] = 1e308;
        let found = issues(c);
        assert!(
            found
                .iter()
                .any(|i| i.key == "robot.k_m" && i.rule.contains("at most")),
            "{found:?}"
        );
        assert!(found.iter().all(|i| i.key != "controller.k_p"), "{found:?}");
    }

    #[test]
    fn more_waypoints_than_the_reference_holds_are_refused_by_name() {
        let mut c = shipped();
        c.trajectory.kind = TrajectoryKind::PointToPoint;
        c.trajectory.point_to_point.waypoints = vec![Joints::splat(0.01); 17];
        let found = issues(c);
        assert!(
            found
                .iter()
                .any(|i| i.key == "trajectory.point_to_point.waypoints"
                    && i.rule.contains("17 waypoints, at most 16")),
            "{found:?}"
        );
    }

    #[test]
    fn explicit_k_t_equal_to_beta_k_is_accepted_with_its_beta() {
        let mut c = shipped();
        let k = validate(c.clone()).unwrap().model.k;
        let k_t = k * 2.5;
        c.controller.beta = None;
        c.controller.k_t = Some(Gain::Full(Box::new(std::array::from_fn(|i| {
            std::array::from_fn(|j| k_t[(i, j)])
        }))));
        assert_eq!(validate(c).unwrap().beta, 2.5);
    }

    #[test]
    fn condition_38_uses_the_model_lipschitz_bound() {
        let mut c = shipped();
        let v = validate(c.clone()).unwrap();
        let lambda = |kp: f64| condition_38_margin(&v.model, &V7::repeat(kp), v.beta).unwrap();
        assert!(lambda(4000.0) > v.model.alpha);
        // The margin grows with K_P and stays below K: find a K_P that just fails.
        let mut kp = 4000.0;
        while lambda(kp) > v.model.alpha {
            kp *= 0.5;
        }
        c.controller.k_p = Joints::splat(kp);
        let i = issues(c);
        assert!(
            i.iter()
                .any(|i| i.key == "controller.k_p" && i.rule.contains("(38)")),
            "{i:?}"
        );
    }

    #[test]
    fn observer_bound_is_on_l_times_t_and_warns_when_poorly_damped() {
        let mut c = shipped();
        c.timing.rate_hz = 1000.0;
        c.plant.substeps = 10;
        c.observer.velocity_cutoff_hz = 250.0;
        c.observer.torque_derivative_cutoff_hz = 150.0;
        // L = 700 at 1 kHz: L*T = 0.7, accepted with a warning.
        let v = validate(c.clone()).unwrap();
        assert!(v.warnings.iter().any(|w| w.key == "observer.l"));
        c.observer.l = Joints::splat(1001.0);
        assert!(issues(c).iter().any(|i| i.key == "observer.l"));
    }

    #[test]
    fn every_problem_is_reported_at_once() {
        let mut c = shipped();
        c.controller.beta = Some(-1.0);
        c.energy.window_s = 0.0;
        c.energy.fall_rate = f64::NAN;
        c.energy.recovery_rate = -1.0;
        c.timing.priority = 100;
        c.robot.links = Some(crate::dh::lwr_default_links().to_vec());
        c.robot.links.as_mut().unwrap()[2].inertia = [1.0, 1.0, 1.0, 5.0, 0.0, 0.0];
        let keys: Vec<String> = issues(c).into_iter().map(|i| i.key).collect();
        for k in [
            "controller.beta",
            "energy.window_s",
            "energy.fall_rate",
            "energy.recovery_rate",
            "timing.priority",
            "robot.links[3].inertia",
        ] {
            assert!(keys.iter().any(|x| x == k), "{k} in {keys:?}");
        }
    }
}
