//! Physics acceptance tests of the pure core: energy, gravity, stiction against the
//! friction formulas, stability with stiff joints, determinism.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use frictiond_contract::{SimTruth, TorqueCommand, MODE_ACTIVE};
use frictiond_model::config::{self, FrictionModel, ValidConfig};
use frictiond_model::dynamics::V7;
use frictiond_model::robot::{MotorParams, RobotModel};
use hal_sim::friction::Friction;
use hal_sim::plant::Plant;
use hal_sim::sim::Simulator;

const RATE_HZ: f64 = 3000.0;
const SHIPPED_SUBSTEPS: u32 = 4;

fn shipped() -> ValidConfig {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/dlr-medical.toml");
    config::load(std::path::Path::new(path)).expect("shipped configuration is valid")
}

fn v7(a: [f64; 7]) -> V7 {
    V7::from_column_slice(&a)
}

/// The shipped robot with per-motor damping scaled by `damping`, gravity scaled by `gravity`.
fn robot(damping: f64, gravity: f64) -> RobotModel {
    let valid = shipped();
    let r = &valid.config.robot;
    let motors = MotorParams {
        j_m: v7(r.j_m.0),
        k_m: v7(r.k_m.0),
        d_m: v7(r.d_m.0) * damping,
        f_c: v7(r.f_c.0),
        f_v: v7(r.f_v.0),
        tau_max: v7(r.tau_max.0),
        speed_max: v7(r.speed_max.0),
    };
    let g = r.gravity.map(|x| x * gravity);
    RobotModel::new(
        valid.model.coupling,
        &motors,
        valid.model.arm.with_gravity(g),
    )
    .expect("K invertible")
}

fn initial_q() -> V7 {
    v7(shipped().config.plant.initial_q.0)
}

/// Energy: friction, joint damping and gravity off, zero command, 10 s simulated with the
/// shipped integration settings: 3 kHz with 4 substeps (12 kHz) and 1 kHz with 10 (10 kHz). The
/// arm starts at the shipped pose with every motor turning (0.3 to 0.8 rad/s), the links
/// 0.05 rad/s off the motors, and the springs deflected as by the gravity load of that pose, so
/// that energy flows between links, motors and all the elastic modes (up to ~900 Hz) all the time.
///
/// "Drift" is the secular change: the mean total energy over the last 0.5 s minus the mean over
/// the first 0.5 s, relative to the initial energy, must stay below 1e-6. Windowed means remove the
/// bounded oscillation of the discrete energy around its conserved value; the pointwise deviation
/// is checked against a looser 1e-5 bound as well.
#[test]
fn energy_drifts_less_than_1e_6_over_10_s_without_friction_damping_and_gravity() {
    for (rate, substeps) in [(RATE_HZ, SHIPPED_SUBSTEPS), (1000.0, 10)] {
        energy_drift(rate, substeps);
    }
}

fn energy_drift(rate: f64, substeps: u32) {
    let conservative = robot(0.0, 0.0);
    let plant = Plant::new(&conservative, Friction::none(), 1.0 / rate, substeps).unwrap();
    let loaded = Plant::new(&robot(0.0, 1.0), Friction::none(), 1.0 / rate, substeps).unwrap();
    let mut s = loaded.rest_state(&initial_q());
    s.theta_m_dot = v7([0.5, -0.3, 0.4, 0.6, -0.5, 0.8, -0.7]);
    s.q_dot = conservative.coupling.t() * s.theta_m_dot + V7::repeat(0.05);
    let e0 = plant.energy(&s).total();
    let window = (0.5 * rate) as usize;
    let total = (10.0 * rate) as usize;
    let mut first = 0.0;
    let mut last = 0.0;
    let mut worst: f64 = 0.0;
    let (mut spring_min, mut spring_max) = (f64::INFINITY, 0.0f64);
    for k in 0..total {
        plant.step(&mut s, &V7::zeros(), false).unwrap();
        let e = plant.energy(&s);
        let sum = e.total();
        worst = worst.max((sum - e0).abs() / e0);
        spring_min = spring_min.min(e.springs);
        spring_max = spring_max.max(e.springs);
        if k < window {
            first += sum / window as f64;
        } else if k >= total - window {
            last += sum / window as f64;
        }
    }
    let drift = (last - first) / e0;
    eprintln!(
        "energy at {rate} Hz x {substeps}: E0 = {e0:.6} J, drift {drift:.3e}, largest pointwise \
         deviation {worst:.3e}"
    );
    assert!(
        drift.abs() < 1e-6,
        "relative energy drift {drift:e} over 10 s"
    );
    assert!(worst < 1e-5, "pointwise relative energy error {worst:e}");
    // The test is not trivial: the springs exchange energy and the arm moved far.
    let swing = spring_max - spring_min;
    assert!(swing > 1e-3 * e0, "springs {spring_min} .. {spring_max}");
    assert!((s.q - initial_q()).amax() > 1.0);
}

/// With damping on and no friction or input, the energy never grows (the midpoint rule is
/// dissipative for the spring-damper part), and the stiff joints settle.
#[test]
fn energy_never_grows_with_joint_damping() {
    let model = robot(1.0, 0.0);
    let plant = Plant::new(&model, Friction::none(), 1.0 / RATE_HZ, SHIPPED_SUBSTEPS).unwrap();
    let loaded = Plant::new(
        &robot(1.0, 1.0),
        Friction::none(),
        1.0 / RATE_HZ,
        SHIPPED_SUBSTEPS,
    )
    .unwrap();
    let mut s = loaded.rest_state(&initial_q());
    s.q_dot = V7::repeat(0.3);
    let mut e_prev = plant.energy(&s).total();
    for _ in 0..(2.0 * RATE_HZ) as usize {
        plant.step(&mut s, &V7::zeros(), false).unwrap();
        let e = plant.energy(&s).total();
        assert!(
            e <= e_prev + 1e-9 * e_prev,
            "energy grew from {e_prev} to {e}"
        );
        e_prev = e;
    }
    // Relative motion of links and motors has died out: only the common rotation remains.
    let rel = model.coupling.t() * s.theta_m_dot - s.q_dot;
    assert!(rel.amax() < 1e-3, "{rel}");
}

/// Stiff joints (10 x the shipped stiffness, so ~3 kHz modes) with the shipped 12 kHz steps: the
/// implicit spring treatment stays stable and bounded.
#[test]
fn ten_times_stiffer_joints_stay_stable() {
    let valid = shipped();
    let r = &valid.config.robot;
    let motors = MotorParams {
        j_m: v7(r.j_m.0),
        k_m: v7(r.k_m.0) * 10.0,
        d_m: v7(r.d_m.0),
        f_c: v7(r.f_c.0),
        f_v: v7(r.f_v.0),
        tau_max: v7(r.tau_max.0),
        speed_max: v7(r.speed_max.0),
    };
    let model = RobotModel::new(valid.model.coupling, &motors, valid.model.arm).unwrap();
    let plant = Plant::new(
        &model,
        Friction::from_config(&model, &valid.config.plant),
        1.0 / RATE_HZ,
        SHIPPED_SUBSTEPS,
    )
    .unwrap();
    let mut s = plant.rest_state(&initial_q());
    s.q_dot = V7::repeat(1.0);
    let e0 = plant.energy(&s);
    for _ in 0..(1.0 * RATE_HZ) as usize {
        plant.step(&mut s, &V7::zeros(), false).unwrap();
        assert!(s.q.iter().chain(s.theta_m.iter()).all(|x| x.is_finite()));
    }
    let e = plant.energy(&s);
    assert!(
        e.links + e.motors + e.springs
            <= e0.links + e0.motors + e0.springs + (e0.gravity - e.gravity) + 1e-9
    );
}

/// Gravity: brakes off and zero command, the arm falls; with the gravity-compensating command
/// u_m = T^T g(q0) from the model it stays at its start pose.
#[test]
fn arm_falls_without_command_and_holds_with_gravity_compensation() {
    let valid = shipped();
    let shipped_friction = Friction::from_config(&valid.model, &valid.config.plant);
    for (name, friction) in [
        ("no friction", Friction::none()),
        ("shipped friction", shipped_friction),
    ] {
        let plant = Plant::new(&valid.model, friction, 1.0 / RATE_HZ, SHIPPED_SUBSTEPS).unwrap();
        let q0 = initial_q();
        let seconds = 1.0;
        let mut falling = plant.rest_state(&q0);
        let mut held = plant.rest_state(&q0);
        let u_comp = valid
            .model
            .coupling
            .torque_to_motor(&valid.model.arm.gravity(&q0));
        assert!(
            u_comp.amax() > 5.0,
            "the pose must load the motors: {u_comp}"
        );
        let mut held_worst: f64 = 0.0;
        for _ in 0..(seconds * RATE_HZ) as usize {
            plant.step(&mut falling, &V7::zeros(), false).unwrap();
            plant.step(&mut held, &u_comp, false).unwrap();
            held_worst = held_worst.max((held.q - q0).amax());
        }
        let fallen = (falling.q - q0).amax();
        eprintln!("gravity, {name}: fell {fallen:.3} rad in {seconds} s; compensated worst {held_worst:.2e} rad");
        assert!(fallen > 0.2, "{name}: the arm fell only {fallen} rad");
        // Potential energy went down: it really fell.
        let u0 = plant.energy(&plant.rest_state(&q0)).gravity;
        assert!(plant.energy(&falling).gravity < u0 - 1.0, "{name}");
        assert!(
            held_worst < 1e-6,
            "{name}: compensated arm moved {held_worst} rad"
        );
    }
}

/// The shipped configuration with friction law `law`, a drift factor per motor and gravity off.
fn stiction_config(law: FrictionModel) -> ValidConfig {
    let mut c = shipped().config;
    c.plant.friction = law;
    c.plant.drift_factor.0 = [1.2, 0.8, 1.1, 0.9, 1.3, 0.7, 1.0];
    c.robot.gravity = [0.0; 3];
    config::validate(c).expect("valid")
}

/// Friction of motor `i` measured from two consecutive SimTruth records (one control period
/// apart): tau_fm = u_m - (T^T tau_a)_i - J_m,i theta_m,i'' (eq. (20)), with
/// tau_a = tau + D (T theta_m' - q') (eq. (22)) averaged over the period ends. Returns it with the
/// mean velocity of the period.
fn measured_friction(m: &RobotModel, a: &SimTruth, b: &SimTruth, u: f64, i: usize) -> (f64, f64) {
    let tau_a = |t: &SimTruth| {
        let rate = m.coupling.t() * v7(t.theta_m_dot) - v7(t.q_dot);
        v7(t.tau) + m.d * rate
    };
    let tau_am = m.coupling.torque_to_motor(&((tau_a(a) + tau_a(b)) * 0.5));
    let acc = (b.theta_m_dot[i] - a.theta_m_dot[i]) * RATE_HZ;
    let v = 0.5 * (a.theta_m_dot[i] + b.theta_m_dot[i]);
    (u - tau_am[i] - m.j_m[i] * acc, v)
}

/// The command ramps up over 0.1 s and then holds: LuGre's breakaway depends on the rate of the
/// applied force (a step makes the bristles overshoot), and a real controller's torque is
/// continuous.
fn ramp(k: usize) -> f64 {
    (k as f64 / (0.1 * RATE_HZ)).min(1.0)
}

/// Runs the simulator for `periods` with torque `u(k)` on motor 1 (all others 0), returning the
/// SimTruth of every cycle, the first taken before any command.
fn truths(valid: &ValidConfig, periods: usize, u: impl Fn(usize) -> f64) -> Vec<SimTruth> {
    let mut sim = Simulator::new(valid, &[]).unwrap();
    let mut out = Vec::with_capacity(periods + 1);
    for k in 0..=periods {
        let (samples, truth) = sim.acquire(sim.sim_time_ns());
        out.push(truth);
        let mut cmd = TorqueCommand {
            n_joints: 7,
            seq: samples[0].seq,
            mode: MODE_ACTIVE,
            ..TorqueCommand::zeroed()
        };
        cmd.u_m[0] = u(k);
        sim.advance(Some(&cmd)).unwrap();
    }
    out
}

/// Stiction of one law on motor 1, whose joint is not coupled (eq. (26)) and carries no gravity
/// load here, all read from SimTruth: ramped up to 0.9 x breakaway it stays at rest with the
/// friction equal to the holding torque; ramped up to 1.5 x breakaway it accelerates, and once
/// sliding (after 0.5 s) the friction measured from the dynamics and the reported `tau_f` both
/// follow the law's steady-sliding formula sgn(v) g(v) + f_v v.
fn check_stiction(law: FrictionModel) {
    let valid = stiction_config(law);
    let m = &valid.model;
    let f = Friction::from_config(m, &valid.config.plant);
    let breakaway = f.breakaway(0, 0.0);
    let hold = (2.0 * RATE_HZ) as usize;
    let below = truths(&valid, hold, |k| 0.9 * breakaway * ramp(k));
    let (start, end) = (below[0], below[hold]);
    let late = below[hold - (0.5 * RATE_HZ) as usize];
    let moved = (end.theta_m[0] - start.theta_m[0]).abs();
    match law {
        FrictionModel::Lugre => {
            // Pre-sliding: quasi-statically z' = x' (1 - sigma0 z / f_s), so holding 0.9 f_s
            // takes -(f_s / sigma0) ln(1 - 0.9) = 2.3 f_s / sigma0; the lightly damped bristle
            // oscillation adds a little creep that dies out. Sliding instead would go at v ~ v_s
            // (0.01 rad in the last 0.5 s).
            let bound = 10.0 * breakaway / f.sigma0[0];
            assert!(moved <= bound, "{law:?} crept {moved} rad (bound {bound})");
            let creep = (end.theta_m[0] - late.theta_m[0]).abs();
            assert!(creep < 1e-4, "{law:?} still creeping: {creep} rad in 0.5 s");
            assert!(
                end.theta_m_dot[0].abs() < 1e-3,
                "{law:?} {}",
                end.theta_m_dot[0]
            );
            assert!((end.tau_f[0] - 0.9 * breakaway).abs() < 2e-2 * breakaway);
            assert!(
                end.friction_state[0] * f.sigma0[0] > 0.8 * breakaway,
                "bristles carry it"
            );
        }
        _ => {
            assert_eq!(moved, 0.0, "{law:?} moved {moved} rad below breakaway");
            assert_eq!(end.theta_m_dot[0], 0.0);
            // While sticking, the friction is the torque that holds the motor.
            let held = (end.tau_f[0] - 0.9 * breakaway).abs();
            assert!(
                held < 1e-9,
                "{law:?} holding {} vs {}",
                end.tau_f[0],
                0.9 * breakaway
            );
            assert!(end.stuck & 1 != 0, "{law:?} stuck bit");
        }
    }
    let u = |k: usize| 1.5 * breakaway * ramp(k);
    let above = truths(&valid, hold, u);
    let mut worst: f64 = 0.0;
    let mut worst_reported: f64 = 0.0;
    for k in (0.5 * RATE_HZ) as usize..hold {
        let (a, b) = (&above[k], &above[k + 1]);
        let (measured, v) = measured_friction(m, a, b, u(k), 0);
        let tau_m = m.coupling.torque_to_motor(&v7(b.tau))[0];
        worst = worst.max((measured - f.steady(0, v, tau_m)).abs());
        let reported = b.tau_f[0] - f.steady(0, b.theta_m_dot[0], tau_m);
        worst_reported = worst_reported.max(reported.abs());
    }
    let (v_half, v_end) = (above[hold / 4].theta_m_dot[0], above[hold].theta_m_dot[0]);
    eprintln!(
        "{law:?}: v = {v_end:.4} rad/s after 2 s; |measured - formula| <= {worst:.2e} Nm, \
         |reported - formula| <= {worst_reported:.2e} Nm"
    );
    assert!(v_end > v_half && v_half > 0.0, "{law:?} did not accelerate");
    assert!(above[hold].stuck & 1 == 0);
    let tol = 2e-3 * breakaway;
    assert!(
        worst < tol,
        "{law:?}: measured friction off the formula by {worst} Nm"
    );
    assert!(
        worst_reported < tol,
        "{law:?}: reported friction off by {worst_reported} Nm"
    );
}

#[test]
fn coulomb_viscous_sticks_below_f_c_and_slides_by_eq_4() {
    check_stiction(FrictionModel::CoulombViscous);
}

#[test]
fn stribeck_sticks_below_f_s_and_slides_on_the_stribeck_curve() {
    check_stiction(FrictionModel::Stribeck);
}

#[test]
fn lugre_presliding_below_breakaway_and_steady_state_above() {
    check_stiction(FrictionModel::Lugre);
}

/// A coupled motor pair: one motor driven below breakaway while its partner is free to move does
/// not creep, and the load dependence raises the breakaway level with the joint torque.
#[test]
fn load_dependent_coulomb_friction_holds_more_under_gravity() {
    let valid = shipped();
    let mut cfg = valid.config.plant.clone();
    cfg.friction = FrictionModel::CoulombViscous;
    let plain = Friction::from_config(&valid.model, &cfg);
    cfg.load_coefficient = 0.05;
    let loaded = Friction::from_config(&valid.model, &cfg);
    let q0 = initial_q();
    let tau_m = valid
        .model
        .coupling
        .torque_to_motor(&valid.model.arm.gravity(&q0));
    // Pick the motor whose gravity load exceeds its plain Coulomb level most.
    let i = (0..7)
        .max_by(|&a, &b| {
            (tau_m[a].abs() - plain.f_c[a]).total_cmp(&(tau_m[b].abs() - plain.f_c[b]))
        })
        .unwrap();
    assert!(
        tau_m[i].abs() > plain.breakaway(i, tau_m[i]),
        "pose must overcome plain friction"
    );
    assert!(loaded.breakaway(i, tau_m[i]) > plain.breakaway(i, tau_m[i]));
    let run = |friction: Friction| {
        let plant = Plant::new(&valid.model, friction, 1.0 / RATE_HZ, SHIPPED_SUBSTEPS).unwrap();
        let mut s = plant.rest_state(&q0);
        for _ in 0..300 {
            plant.step(&mut s, &V7::zeros(), false).unwrap();
        }
        (s.q - q0).amax()
    };
    let (fell_plain, fell_loaded) = (run(plain), run(loaded));
    assert!(fell_plain > 1e-3, "{fell_plain}");
    assert!(fell_loaded < fell_plain, "{fell_loaded} vs {fell_plain}");
}

/// Brakes: motors locked (theta_m' = 0) while the links still swing on the springs.
#[test]
fn brakes_lock_the_motors_and_the_links_swing_on_the_springs() {
    let valid = shipped();
    let plant = Plant::new(
        &valid.model,
        Friction::from_config(&valid.model, &valid.config.plant),
        1.0 / RATE_HZ,
        SHIPPED_SUBSTEPS,
    )
    .unwrap();
    let q0 = initial_q();
    let mut s = plant.rest_state(&q0);
    s.theta_m_dot = V7::repeat(0.5);
    s.q_dot = V7::repeat(0.2);
    let theta_start = s.theta_m;
    plant.step(&mut s, &V7::repeat(50.0), true).unwrap();
    assert_eq!(s.theta_m_dot, V7::zeros());
    let locked_at = s.theta_m;
    assert!((locked_at - theta_start).amax() < 0.5 * 0.5 / RATE_HZ + 1e-12);
    let mut swing: f64 = 0.0;
    for _ in 0..300 {
        plant.step(&mut s, &V7::repeat(50.0), true).unwrap();
        assert_eq!(s.theta_m, locked_at);
        swing = swing.max((s.q - q0).amax());
    }
    assert!(swing > 1e-5, "links must swing on the springs: {swing}");
    assert_eq!(s.stuck, hal_sim::plant::ALL_MOTORS);
}

/// Same inputs, bit-identical states.
#[test]
fn the_core_is_deterministic_to_the_bit() {
    let valid = shipped();
    let plant = Plant::new(
        &valid.model,
        Friction::from_config(&valid.model, &valid.config.plant),
        1.0 / RATE_HZ,
        SHIPPED_SUBSTEPS,
    )
    .unwrap();
    // Prepared ahead (as lockstep does while the controller computes) or not: the same bits.
    let run = |ahead: bool| {
        let mut s = plant.rest_state(&initial_q());
        let mut trace = Vec::new();
        for k in 0..600 {
            let u = V7::from_fn(|i, _| 8.0 * ((k as f64) * 0.01 + i as f64).sin());
            let brakes = k % 200 > 180;
            if ahead {
                let first = plant.prepare(&s).unwrap();
                plant.step_prepared(&mut s, &first, &u, brakes).unwrap();
            } else {
                plant.step(&mut s, &u, brakes).unwrap();
            }
            trace.extend(
                s.q.iter()
                    .chain(s.theta_m.iter())
                    .chain(s.tau_f.iter())
                    .map(|x| x.to_bits()),
            );
        }
        trace
    };
    let once = run(false);
    assert_eq!(once, run(false));
    assert_eq!(once, run(true));
}
