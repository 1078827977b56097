//! Experiment E1 in lockstep (paper Sec. VI, Figs. 7-9): 10 s of the periodic trajectory on the
//! simulated DLR robot with friction drifted to 1.3 x Table I. The max tracking error q_d - q
//! (q from SimTruth) with the observer is at least 5x smaller than without compensation on every
//! joint, and model-based compensation (nominal values, so 30 % off) is worse than the observer.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::collections::HashMap;
use std::time::Duration;

use frictiond_shared::contract::{SimTruth, Telemetry, STATE_ACTIVE};
use frictiond_tests::{config, unique_robot, Proc, Recorder};

const SECONDS: f64 = 10.0;
/// Startup (INIT, brake release, the 1 s fade-in of the amplitude) is not part of the experiment.
const SKIP_S: f64 = 2.0;

/// Max |q_d - q| per joint [rad] for one compensation mode.
fn max_tracking_error(compensation: &str) -> [f64; 7] {
    let robot = unique_robot(compensation);
    let truth_rec = Recorder::<SimTruth>::start(&robot);
    let tel_rec = Recorder::<Telemetry>::start(&robot);
    let cfg = config("dlr-medical.toml");
    let cfg = cfg.to_str().unwrap();
    let mut daemon = Proc::spawn(
        "frictiond",
        &[
            "run",
            "--config",
            cfg,
            "--robot",
            &robot,
            "--timing",
            "lockstep",
            "--compensation",
            compensation,
        ],
    );
    let duration = format!("{}", SECONDS + SKIP_S);
    let mut sim = Proc::spawn(
        "hal-sim",
        &[
            "--config",
            cfg,
            "--robot",
            &robot,
            "--lockstep",
            "--drift",
            "1.3",
            "--duration",
            &duration,
        ],
    );
    let st = sim.expect_exit(Duration::from_secs(120));
    assert!(st.success(), "hal-sim exit: {st}\n{}", sim.log());
    daemon.signal("INT");
    let st = daemon.expect_exit(Duration::from_secs(5));
    assert!(st.success(), "frictiond exit: {st}\n{}", daemon.log());
    let (truth, tel) = (truth_rec.finish(), tel_rec.finish());

    let q_d: HashMap<u64, [f64; 7]> = tel
        .iter()
        .filter(|t| t.state == STATE_ACTIVE)
        .map(|t| (t.seq, t.q_d))
        .collect();
    let mut worst = [0.0f64; 7];
    let mut at = [0.0f64; 7];
    let mut joined = 0;
    for s in truth.iter().filter(|s| s.stamp_ns as f64 * 1e-9 > SKIP_S) {
        if let Some(qd) = q_d.get(&s.seq) {
            joined += 1;
            for i in 0..7 {
                let e = (qd[i] - s.q[i]).abs();
                if e > worst[i] {
                    worst[i] = e;
                    at[i] = s.stamp_ns as f64 * 1e-9;
                }
            }
        }
    }
    let expected = (SECONDS * 3000.0) as usize;
    assert!(
        joined * 100 >= expected * 99,
        "{compensation}: only {joined} of {expected} cycles joined (truth {}, telemetry {}); frictiond:\n{}\nhal-sim:\n{}",
        truth.len(),
        tel.len(),
        daemon.log(),
        sim.log()
    );
    println!("{compensation:>8}: max error at t = {at:.3?} s");
    worst
}

#[test]
fn observer_tracks_at_least_5x_better_than_none_and_better_than_model() {
    let none = max_tracking_error("none");
    let model = max_tracking_error("model");
    let observer = max_tracking_error("observer");
    println!("max tracking error [deg], periodic trajectory, friction drift 1.3:");
    println!("joint      none     model  observer");
    for i in 0..7 {
        println!(
            "{:5} {:9.4} {:9.4} {:9.4}",
            i + 1,
            none[i].to_degrees(),
            model[i].to_degrees(),
            observer[i].to_degrees()
        );
    }
    for i in 0..7 {
        assert!(
            observer[i] * 5.0 <= none[i],
            "joint {}: observer {:.5} deg vs none {:.5} deg",
            i + 1,
            observer[i].to_degrees(),
            none[i].to_degrees()
        );
        assert!(
            model[i] > observer[i],
            "joint {}: model {:.5} deg vs observer {:.5} deg",
            i + 1,
            model[i].to_degrees(),
            observer[i].to_degrees()
        );
    }
}
