//! The controller of eq. (35) with friction compensation: equilibrium of eqs. (48)-(49),
//! closed-loop regulation on a flexible-joint plant written in the test, saturation handling,
//! and safety on adversarial input.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

mod common;

use common::{coulomb_viscous, decoupled_config, no_friction, run_closed_loop, FlexPlant};
use frictiond::controller::{Controller, Step, StepInput};
use frictiond_contract::{SensorSample, MODE_ACTIVE, MODE_FAULT};
use frictiond_model::config::{parse, CompensationMode, Joints, TrajectoryKind};
use frictiond_model::dynamics::V7;
use proptest::prelude::*;

fn shipped() -> frictiond_model::config::ValidConfig {
    parse(include_str!("../../config/dlr-medical.toml")).unwrap()
}

/// At theta = theta_d, tau = g(q_d) and zero rates (eqs. (48)-(49)) the motor torque equals the
/// spring torque in motor coordinates, u_m = T^T g(q_d), in every compensation mode.
#[test]
fn equilibrium_output_balances_exactly() {
    let mut valid = shipped();
    valid.config.trajectory.kind = TrajectoryKind::Hold;
    let m = valid.model.clone();
    let q0 = V7::from_column_slice(&[0.2, 0.6, -0.3, -1.2, 0.4, 0.7, -0.5]);
    let g = m.arm.gravity(&q0);
    let theta = q0 + m.k_inv * g;
    let mut s = SensorSample::zeroed();
    s.n_joints = 7;
    s.theta_m
        .copy_from_slice(m.coupling.motor_from_theta(&theta).as_slice());
    s.tau.copy_from_slice(g.as_slice());
    let expected = m.coupling.torque_to_motor(&g);
    for mode in [
        CompensationMode::None,
        CompensationMode::Model,
        CompensationMode::Observer,
    ] {
        valid.config.compensation.mode = mode;
        let mut c = Controller::of(&valid);
        s.seq = 1;
        c.reset(&s, 0.0);
        for k in 2..200 {
            s.seq = k;
            let Step {
                command: cmd,
                telemetry: tel,
                ..
            } = c.step(&s, &StepInput::nominal(c.dt(), k as f64 * c.dt()));
            assert_eq!(cmd.mode, MODE_ACTIVE);
            let u = V7::from_column_slice(&cmd.u_m);
            assert!(
                (u - expected).norm() <= 1e-9 * expected.norm(),
                "{mode:?}: {u} vs {expected}"
            );
            assert!(tel.q_err.iter().all(|e| e.abs() < 1e-12));
        }
    }
}

/// Mean |q_d - q| per joint over the last half second of a hold after a small move.
fn regulation_error(mode: CompensationMode) -> V7 {
    let valid = decoupled_config(|c| {
        c.compensation.mode = mode;
        c.trajectory.kind = TrajectoryKind::PointToPoint;
        c.trajectory.point_to_point.waypoints = vec![Joints::splat(0.05)];
        c.trajectory.point_to_point.move_s = 0.5;
        c.trajectory.point_to_point.dwell_s = 10.0;
    });
    let mut ctl = Controller::of(&valid);
    let mut plant = FlexPlant::new(&valid, coulomb_viscous(&valid));
    let (mut sum, mut n) = (V7::zeros(), 0.0);
    run_closed_loop(&mut ctl, &mut plant, 3.0, |t, cmd, tel| {
        assert_eq!(cmd.mode, MODE_ACTIVE);
        if t > 2.5 {
            sum += V7::from_column_slice(&tel.q_err).abs();
            n += 1.0;
        }
    });
    sum / n
}

#[test]
fn observer_reduces_the_coulomb_regulation_error_at_least_tenfold() {
    let none = regulation_error(CompensationMode::None);
    let observer = regulation_error(CompensationMode::Observer);
    let model = regulation_error(CompensationMode::Model);
    println!("regulation error [mdeg] per joint (none / model / observer):");
    for i in 0..7 {
        println!(
            "  joint {}: {:9.4} {:9.4} {:9.4}",
            i + 1,
            none[i].to_degrees() * 1e3,
            model[i].to_degrees() * 1e3,
            observer[i].to_degrees() * 1e3
        );
    }
    for i in 0..7 {
        assert!(
            observer[i] * 10.0 <= none[i],
            "joint {}: observer {} vs none {}",
            i + 1,
            observer[i],
            none[i]
        );
    }
}

/// A frictionless plant driven into saturation: the observer is fed the torque actually applied,
/// so it must not invent friction out of the clipped part.
#[test]
fn saturation_is_not_mistaken_for_friction() {
    let valid = decoupled_config(|c| {
        c.robot.tau_max = Joints::splat(5.0);
        // A fast velocity filter, so its lag (seen as friction while accelerating) stays small.
        c.observer.velocity_cutoff_hz = 1400.0;
        c.trajectory.kind = TrajectoryKind::PointToPoint;
        c.trajectory.point_to_point.waypoints = vec![Joints::splat(0.5)];
        c.trajectory.point_to_point.move_s = 0.2;
    });
    let mut ctl = Controller::of(&valid);
    let mut plant = FlexPlant::new(&valid, no_friction());
    let (mut saturated, mut worst) = (0, 0.0f64);
    run_closed_loop(&mut ctl, &mut plant, 0.5, |_, cmd, tel| {
        saturated += cmd.u_m.iter().filter(|u| u.abs() >= 5.0).count();
        worst = tel.tau_f_hat.iter().fold(worst, |w, x| w.max(x.abs()));
    });
    assert!(
        saturated > 100,
        "the test saturates the drives ({saturated})"
    );
    assert!(
        worst < 0.5,
        "friction estimate on a frictionless plant: {worst} Nm"
    );
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(1e308),
        Just(-1e308),
        Just(f64::MIN_POSITIVE),
        -10.0f64..10.0,
        -1e6f64..1e6,
        prop::num::f64::ANY,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]
    /// Whatever the samples hold, every command is finite and within the torque limits; a fault
    /// is FAULT with zero torque, and a reset with a sane sample recovers.
    #[test]
    fn outputs_are_finite_and_within_limits_on_any_input(
        samples in prop::collection::vec((prop::array::uniform7(any_f64()), prop::array::uniform7(any_f64())), 1..60),
        dts in prop::collection::vec(prop_oneof![Just(1.0 / 3000.0), Just(0.0), Just(-1.0), Just(f64::NAN), 1e-6f64..1.0], 1..60),
    ) {
        let valid = shipped();
        let tau_max = valid.model.tau_max;
        let mut c = Controller::of(&valid);
        let mut s = SensorSample::zeroed();
        s.n_joints = 7;
        c.reset(&s, 0.0);
        for (k, (theta_m, tau)) in samples.iter().enumerate() {
            s.seq = k as u64 + 2;
            s.theta_m = *theta_m;
            s.tau = *tau;
            let dt = dts[k % dts.len()];
            let Step { command: cmd, telemetry: tel, .. } = c.step(&s, &StepInput::nominal(dt, k as f64 / 3000.0));
            prop_assert!(cmd.mode == MODE_ACTIVE || cmd.mode == MODE_FAULT);
            for i in 0..7 {
                prop_assert!(cmd.u_m[i].is_finite());
                prop_assert!(cmd.u_m[i].abs() <= tau_max[i]);
                if cmd.mode == MODE_FAULT {
                    prop_assert_eq!(cmd.u_m[i], 0.0);
                }
            }
            for a in [tel.q_d, tel.q_err, tel.tau_f_hat, tel.tau_f_model, tel.e_fric, tel.rho, tel.u_m] {
                prop_assert!(a.iter().all(|x| x.is_finite()), "telemetry must stay finite");
            }
        }
        let sane = SensorSample { seq: 1000, theta_m: [0.0; 7], tau: [0.0; 7], ..s };
        prop_assert!(c.reset(&sane, 0.0));
        let Step { command: cmd, .. } = c.step(&SensorSample { seq: 1001, ..sane }, &StepInput::nominal(c.dt(), c.dt()));
        prop_assert_eq!(cmd.mode, MODE_ACTIVE);
    }
}
