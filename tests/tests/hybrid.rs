//! Beyond the paper (issue 24) in process: `experiment::simulate` runs frictiond's cycle against
//! hal-sim's simulator in lockstep, the same code on the same samples as the process runs of
//! experiments.rs and docs/results/RESULTS.md (`scripts/experiments.sh`), in a fraction of the
//! time. Hybrid compensation on E1 and E2, and a friction drift tracked and alerted.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
#![allow(clippy::needless_range_loop)] // per-joint arrays side by side

use frictiond_model::config::{CompensationMode, DriftRamp, Joints};
use frictiond_tests::experiment::{self, simulate, Recording, Scenario};
use frictiond_tests::report::{E1_SECONDS, E1_SKIP_S, E2_AFTER_S, E2_SECONDS, E2_WINDOW_S};

fn mdeg(v: &[f64; 7]) -> [f64; 7] {
    v.map(|x| (x.to_degrees() * 1e5).round() / 100.0)
}

/// Energy monitor trips over the run (LoopStats).
fn trips(r: &Recording) -> u64 {
    r.stats.last().map_or(0, |s| s.energy_trips)
}

/// E1 (periodic, Stribeck friction drifted 1.3x): hybrid within 10 mdeg max and 2 mdeg RMS on
/// every joint, better than the observer on every joint, and the energy monitor never trips.
#[test]
fn e1_hybrid_meets_10_mdeg_max_and_2_mdeg_rms_without_a_trip() {
    let mut max_of = Vec::new();
    for mode in [CompensationMode::Observer, CompensationMode::Hybrid] {
        let r = simulate(&Scenario::new("e1", mode, E1_SECONDS, experiment::e1)).unwrap();
        let (max, rms) = r.trace().tracking(E1_SKIP_S);
        println!(
            "E1 {}: max {:?} RMS {:?} mdeg, trips {}",
            mode.name(),
            mdeg(&max),
            mdeg(&rms),
            trips(&r)
        );
        assert_eq!(
            trips(&r),
            0,
            "{}: the monitor tripped in normal motion",
            mode.name()
        );
        max_of.push((max, rms));
    }
    let ((obs, _), (hyb, hyb_rms)) = (max_of[0], max_of[1]);
    for i in 0..7 {
        assert!(
            hyb[i] <= 0.010f64.to_radians(),
            "joint {}: max {} mdeg",
            i + 1,
            hyb[i].to_degrees() * 1e3
        );
        assert!(hyb_rms[i] <= 0.002f64.to_radians(), "joint {}: RMS", i + 1);
        assert!(
            hyb[i] < obs[i],
            "joint {}: hybrid not better than the observer",
            i + 1
        );
    }
}

/// E2 (point to point, LuGre at Table I): hybrid and observer hold every end point within
/// 1 mdeg, without a trip.
#[test]
fn e2_hybrid_and_observer_end_points_within_1_mdeg_without_a_trip() {
    let res = frictiond_model::config::PlantConfig::default().encoder_resolution;
    for mode in [
        CompensationMode::None,
        CompensationMode::Observer,
        CompensationMode::Hybrid,
    ] {
        let r = simulate(&Scenario::new("e2", mode, E2_SECONDS, experiment::e2)).unwrap();
        let (err, p2p) = r.trace().end_points(E2_WINDOW_S, E2_AFTER_S);
        println!(
            "E2 {}: end-point error {:?} mdeg, peak-to-peak {:?} counts, trips {}",
            mode.name(),
            mdeg(&err),
            p2p.map(|x| (x / res).round()),
            trips(&r)
        );
        if mode != CompensationMode::None {
            assert_eq!(trips(&r), 0, "{}", mode.name());
            for i in 0..7 {
                assert!(
                    err[i] <= 0.001f64.to_radians(),
                    "{} joint {}",
                    mode.name(),
                    i + 1
                );
            }
        }
    }
}

/// The drift experiment: E1 with friction rising from Table I to 1.3x over 60 s. The
/// identified f_c is within 5 % of the truth on every motor from 10 s after the ramp's end, and
/// the alert (20 %, held 1 s) rises once, after the truth passed 1.2x.
#[test]
fn a_drift_of_1_3x_over_60_s_is_tracked_within_5_percent_and_alerted_once() {
    let ramp = DriftRamp {
        start_s: 5.0,
        duration_s: 60.0,
        factor: 1.3,
    };
    let s = Scenario::new("drift", CompensationMode::Hybrid, 80.0, move |c| {
        experiment::e1(c);
        c.plant.drift_factor = Joints::splat(1.0);
        c.plant.drift_ramp = Some(ramp);
    });
    let r = simulate(&s).unwrap();
    let cal = r.config.robot.f_c.0;
    let dt = 1.0 / r.config.timing.rate_hz;
    let t_of = |k: usize| k as f64 * dt;
    let first = r
        .telemetry
        .iter()
        .position(|t| t.friction_drift != 0)
        .unwrap();
    let alerts = r.stats.last().unwrap().friction_drift_alerts;
    println!(
        "first alert at {:.2} s (truth {:.3}x), alerts {alerts}",
        t_of(first),
        ramp.at(t_of(first))
    );
    assert_eq!(alerts, 1);
    assert!(
        ramp.at(t_of(first)) > 1.2,
        "alert before the drift passed 20 %"
    );
    let every = r.telemetry.len() / r.stats.len();
    let mut worst = [0.0f64; 7];
    let mut worst_v = [0.0f64; 7];
    for (k, st) in r.stats.iter().enumerate() {
        let t = t_of((k + 1) * every);
        if t < ramp.start_s + ramp.duration_s + 10.0 {
            continue;
        }
        for i in 0..7 {
            worst[i] = worst[i].max((st.f_c_hat[i] / (cal[i] * 1.3) - 1.0).abs());
            worst_v[i] =
                worst_v[i].max((st.f_v_hat[i] / (r.config.robot.f_v.0[i] * 1.3) - 1.0).abs());
        }
    }
    println!(
        "f_c error from 10 s after the ramp [%]: {:?}",
        worst.map(|x| (x * 1e3).round() / 10.0)
    );
    println!(
        "f_v error from 10 s after the ramp [%]: {:?}",
        worst_v.map(|x| (x * 1e3).round() / 10.0)
    );
    for i in 0..7 {
        assert!(
            worst[i] < 0.05,
            "motor {}: f_c {:.1} % off",
            i + 1,
            worst[i] * 100.0
        );
    }
}
