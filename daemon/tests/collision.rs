//! The link side in closed loop, in process: frictiond's whole cycle (stream, supervisor,
//! controller) against hal-sim's simulator (the 7-DOF flexible-joint arm with motor friction,
//! sensor noise and quantisation), one command per sample as in lockstep. No external force:
//! tau_ext_hat stays far below the contact thresholds over the E1 trajectory, whatever the motor
//! friction does (it is measured after the gearbox); a constant force on a link appears as its
//! true joint torque through 1/(s/K_O + 1).
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
#![allow(clippy::needless_range_loop)] // per-joint arrays side by side

use frictiond::cycle::{Cycle, CycleInput, Published};
use frictiond::timing::Wake;
use frictiond_contract::{SimTruth, Telemetry, STATE_ACTIVE};
use frictiond_model::config::{
    CollisionReaction, Config, FrictionModel, Joints, TimingMode, TrajectoryKind, ValidConfig,
};
use hal_sim::forces::parse_forces;
use hal_sim::sim::Simulator;

/// An edit of a configuration.
type Edit<'a> = dyn Fn(&mut Config) + 'a;

fn config(edit: impl FnOnce(&mut Config)) -> ValidConfig {
    config_of("dlr-medical.toml", edit)
}

/// A shipped configuration in lockstep, after `edit`.
fn config_of(file: &str, edit: impl FnOnce(&mut Config)) -> ValidConfig {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../config")
        .join(file);
    let mut c = frictiond_model::config::read(&path).unwrap();
    c.timing.mode = TimingMode::Lockstep;
    edit(&mut c);
    frictiond_model::config::validate(c).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs `seconds` of simulated time; `each` sees every ACTIVE cycle's telemetry with the truth
/// of the sample it ran on.
fn run(valid: &ValidConfig, scenario: &str, seconds: f64, each: impl FnMut(&Telemetry, &SimTruth)) {
    run_acked(valid, scenario, seconds, None, each)
}

/// [`run`], with an acknowledge arriving in the cycle at `ack_at` [s].
fn run_acked(
    valid: &ValidConfig,
    scenario: &str,
    seconds: f64,
    ack_at: Option<f64>,
    mut each: impl FnMut(&Telemetry, &SimTruth),
) {
    let n = valid.config.robot.joints as usize;
    let mut sim = Simulator::new(valid, &[])
        .unwrap()
        .with_forces(parse_forces(scenario, n).unwrap());
    let mut cycle = Cycle::of(valid);
    let cycles = (seconds * valid.config.timing.rate_hz).round() as u64;
    let rate = valid.config.timing.rate_hz;
    let ack_cycle = ack_at.map(|t| (t * rate).round() as u64);
    for k in 0..cycles {
        let stamp = sim.sim_time_ns();
        let (samples, truth) = sim.acquire(stamp);
        let sample = samples.last().copied();
        sim.prepare().unwrap();
        let input = CycleInput {
            sample: sample.as_ref().map(|s| (s, 1)),
            wake: Wake {
                at_ns: stamp,
                ..Wake::default()
            },
            ack: ack_cycle == Some(k),
            ..CycleInput::idle(Wake::default())
        };
        let decision = cycle.decide(&input);
        let cmd = decision.command;
        let tel = cycle.finish(
            decision,
            Some(Published {
                at_ns: stamp,
                ok: true,
            }),
            stamp,
        );
        if tel.state == STATE_ACTIVE {
            each(&tel, &truth);
        }
        sim.advance(cmd.as_ref()).unwrap();
    }
}

/// Largest |tau_ext_hat| per joint over the run.
fn peak(valid: &ValidConfig, seconds: f64) -> [f64; 7] {
    let mut p = [0.0f64; 7];
    run(valid, "", seconds, |tel, _| {
        for i in 0..7 {
            p[i] = p[i].max(tel.tau_ext_hat[i].abs());
        }
    });
    p
}

/// The contact thresholds' rule (config/dlr-medical.toml): the estimate's benign floor, its
/// largest magnitude in motion without contact, stays below a tenth of each, over E1 (Stribeck
/// friction drifted 1.3x), E2 (point to point, LuGre) and E3 (strong stiction).
#[test]
fn without_external_torque_the_estimate_stays_below_a_tenth_of_the_contact_threshold() {
    let e1 = |c: &mut Config| {
        c.plant.friction = FrictionModel::Stribeck;
        c.plant.drift_factor = Joints::splat(1.3);
    };
    let e2 = |c: &mut Config| {
        c.trajectory.kind = TrajectoryKind::PointToPoint;
        c.plant.friction = FrictionModel::Lugre;
    };
    let e3 = |c: &mut Config| {
        e2(c);
        c.plant.friction = FrictionModel::Stribeck;
        c.plant.stribeck_ratio = 2.0;
    };
    let runs: [(&str, &str, &Edit<'_>); 5] = [
        ("E1", "dlr-medical.toml", &e1),
        ("E2", "dlr-medical.toml", &e2),
        ("E3", "dlr-medical.toml", &e3),
        ("Panda E1", "panda.toml", &e1),
        ("UR5", "ur5.toml", &|_| {}),
    ];
    for (name, file, edit) in runs {
        let valid = config_of(file, edit);
        let floor = peak(&valid, 12.0);
        let contact = valid.config.collision.contact_nm.0;
        println!("{name} benign floor of |tau_ext_hat| [Nm]: {floor:.4?}");
        for i in 0..7 {
            assert!(
                floor[i] < 0.1 * contact[i],
                "{name}, joint {}: {} Nm against {} Nm",
                i + 1,
                floor[i],
                contact[i]
            );
        }
    }
}

/// Friction drift (1.3x), Stribeck and LuGre friction change the motion only through the
/// tracking; the link side does not see them: its floor stays within 10 % of the
/// Coulomb-viscous run's (the sensor noise; measured: within 0.5 %).
#[test]
fn motor_friction_does_not_enter_the_link_side() {
    let base = peak(
        &config(|c| c.plant.friction = FrictionModel::CoulombViscous),
        6.0,
    );
    for (name, edit) in [
        (
            "drift 1.3x",
            Box::new(|c: &mut Config| {
                c.plant.friction = FrictionModel::CoulombViscous;
                c.plant.drift_factor = Joints::splat(1.3);
            }) as Box<dyn Fn(&mut Config)>,
        ),
        (
            "stribeck",
            Box::new(|c: &mut Config| c.plant.friction = FrictionModel::Stribeck),
        ),
        (
            "lugre",
            Box::new(|c: &mut Config| c.plant.friction = FrictionModel::Lugre),
        ),
    ] {
        let p = peak(&config(|c| edit(c)), 6.0);
        println!("{name}: {p:.4?} (coulomb-viscous {base:.4?})");
        for i in 0..7 {
            assert!(
                (p[i] - base[i]).abs() <= 0.1 * base[i].max(0.01),
                "{name}, joint {}: {} Nm against {} Nm",
                i + 1,
                p[i],
                base[i]
            );
        }
    }
}

/// A constant force on link 4 in the middle of E1: the estimate follows the true external joint
/// torque (SimTruth) through the observer's transfer, the second-order low-pass of q' and the
/// known torques times 1/(s/K_O + 1), and only joints 1-4 see it.
#[test]
fn a_clamp_on_link_4_appears_as_its_true_torque_through_the_observer() {
    let valid = config(|c| {
        c.collision.reaction = CollisionReaction::Report;
        c.collision.contact_nm = Joints::splat(50.0);
        c.collision.collision_nm = Joints::splat(100.0);
    });
    let scenario = "[[force]]\nkind = \"clamp\"\nlink = 4\npoint = [0.0, -0.3, 0.0]\nforce = [0.0, 0.0, -20.0]\nat = 3.0\nrise_s = 0.0\n";
    let c = &valid.config.collision;
    let dt = 1.0 / valid.config.timing.rate_hz;
    let a = 1.0 - (-2.0 * std::f64::consts::PI * c.velocity_cutoff_hz * dt).exp();
    let mut stages = [[0.0f64; 7]; 3];
    let (mut worst, mut scale) = ([0.0f64; 7], [0.0f64; 7]);
    run(&valid, scenario, 4.0, |tel, truth| {
        for i in 0..7 {
            // The truth through the same filters, exactly discretised.
            stages[0][i] += a * (truth.tau_ext[i] - stages[0][i]);
            stages[1][i] += a * (stages[0][i] - stages[1][i]);
            let phi = (-c.k_o.0[i] * dt).exp();
            stages[2][i] = phi * stages[2][i] + (1.0 - phi) * stages[1][i];
            if truth.stamp_ns as f64 * 1e-9 > 2.5 {
                worst[i] = worst[i].max((tel.tau_ext_hat[i] - stages[2][i]).abs());
                scale[i] = scale[i].max(truth.tau_ext[i].abs());
            }
        }
    });
    println!(
        "worst |tau_ext_hat - truth through the observer| [Nm]: {worst:.3?}, truth {scale:.2?}"
    );
    for i in 0..4 {
        // 20 N down, 0.3 m along the forearm: about 6 Nm on the elbow, 10 on the shoulder.
        assert!(
            scale[i] > 5.0 || (i != 1 && i != 3),
            "joint {} must feel it",
            i + 1
        );
        assert!(
            worst[i] < 0.05 * scale[i] + 0.3,
            "joint {}: {} of {}",
            i + 1,
            worst[i],
            scale[i]
        );
    }
    for i in 4..7 {
        assert_eq!(scale[i], 0.0);
        assert!(worst[i] < 0.05, "joint {} sees {} Nm", i + 1, worst[i]);
    }
}

/// `collision.recovery = "acknowledge"`: after a push the stop holds, quiet for `release_s`,
/// until an acknowledge arrives; then the arm restarts from rest and follows its reference again.
#[test]
fn an_acknowledge_ends_a_stop_that_waits_for_one() {
    use frictiond_contract::{REACTION_NONE, REACTION_STOP, TELEMETRY_AWAITING_ACK};
    let mut valid = config(|c| {
        c.collision.reaction = CollisionReaction::Stop;
        c.collision.release_s = 0.5;
    });
    // Refused in a configuration file until the daemon serves the ack service (rules.rs); the
    // cycle's acknowledge is tested here as replay feeds it.
    valid.config.collision.recovery = frictiond_model::config::Recovery::Acknowledge;
    let push = "[[force]]\nkind = \"push\"\nlink = 4\npoint = [0.0, -0.3, 0.0]\ndirection = [0.0, 0.0, -1.0]\nforce_n = 20.0\nstiffness = 2000.0\nat = 2.0\nduration = 0.2\nrise_s = 0.001\n";
    let mut log: Vec<(f64, u32, u32)> = Vec::new();
    run_acked(&valid, push, 5.0, Some(4.0), |tel, truth| {
        log.push((truth.stamp_ns as f64 * 1e-9, tel.reaction, tel.flags));
    });
    let at = |t0: f64| *log.iter().find(|(t, ..)| *t >= t0).unwrap();
    assert_eq!(at(1.9).1, REACTION_NONE);
    assert_eq!(at(2.1).1, REACTION_STOP, "stopped by the push");
    // Quiet since the push withdrew (2.2 s) for longer than release_s: it waits.
    let (_, reaction, flags) = at(3.5);
    assert_eq!(reaction, REACTION_STOP);
    assert!(
        flags & TELEMETRY_AWAITING_ACK != 0,
        "telemetry says it waits"
    );
    assert_eq!(at(3.99).1, REACTION_STOP);
    assert_ne!(at(4.01).1, REACTION_STOP, "released by the acknowledge");
    assert_eq!(at(4.9).1, REACTION_NONE);
}
