//! A payload on the tip, like libfranka's `setLoad`: hal-sim's arm carries 2 kg that frictiond's
//! model does not know, on the DLR arm's E1 trajectory in lockstep. Told through the `load`
//! service during motion, frictiond blends it in without a torque step and tracks within 2x of
//! the nominal plant on every joint; not told, the model residual tau - tau_d (Telemetry,
//! `frictionmon live`'s "resid Nm") shows the unmodelled load clearly.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
#![allow(clippy::needless_range_loop)] // per-joint arrays side by side

use std::time::Duration;

use frictiond_contract::{Load, Telemetry, MAX_JOINTS, TELEMETRY_LOAD};
use frictiond_ipc::services::open_publish_subscribe;
use frictiond_model::config::CollisionReaction;
use frictiond_tests::{config, node, poll_until, unique_robot, Proc, Recorder, TempConfig};

/// Simulated seconds per run, and when the load is sent and from when the tracking is judged.
const RUN_S: f64 = 25.0;
const LOAD_AT_S: f64 = 5.0;
const JUDGE_FROM_S: f64 = 12.0;
const MASS_KG: f64 = 2.0;
const COM: [f64; 3] = [0.0, 0.0, 0.05];
const INERTIA: [f64; 6] = [2e-3, 2e-3, 2e-3, 0.0, 0.0, 0.0];

/// One lockstep run: hal-sim with or without the payload, frictiond told at LOAD_AT_S or not.
fn run(tag: &str, plant_payload: bool, tell: bool) -> (Vec<Telemetry>, f64) {
    let cfg_path = config("dlr-medical.toml");
    let valid = frictiond_model::config::load(&cfg_path).unwrap();
    let rate = valid.config.timing.rate_hz;
    let dir = std::env::temp_dir().join(format!("frictiond-payload-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // hal-sim's own configuration: [plant] is the file's last table.
    let mut plant = std::fs::read_to_string(&cfg_path).unwrap();
    if plant_payload {
        plant +=
            &format!("payload = {{ mass = {MASS_KG:?}, com = {COM:?}, inertia = {INERTIA:?} }}\n");
    }
    let plant_cfg = dir.join("plant.toml");
    std::fs::write(&plant_cfg, plant).unwrap();
    // An unmodelled payload is an external torque to the link side: it is reported here, not
    // reacted to, so that the runs compare the tracking.
    let daemon_cfg = TempConfig::new("dlr-medical.toml", |c| {
        c.collision.reaction = CollisionReaction::Report;
    });
    let robot = unique_robot(tag);
    let telemetry = Recorder::<Telemetry>::start(&robot);
    let n = node();
    let load_pub = open_publish_subscribe::<Load>(&n, &robot)
        .unwrap()
        .publisher_builder()
        .create()
        .unwrap();
    let mut d = Proc::spawn(
        "frictiond",
        &[
            "run",
            "--config",
            daemon_cfg.path(),
            "--robot",
            &robot,
            "--timing",
            "lockstep",
        ],
    );
    let duration = RUN_S.to_string();
    let mut sim = Proc::spawn(
        "hal-sim",
        &[
            "--config",
            plant_cfg.to_str().unwrap(),
            "--robot",
            &robot,
            "--lockstep",
            "--duration",
            &duration,
        ],
    );
    if tell {
        let at = (LOAD_AT_S * rate) as usize;
        poll_until(Duration::from_secs(60), || {
            (telemetry.seen() >= at).then_some(())
        })
        .expect("the run reaches the time of the load");
        let mut l = Load::zeroed();
        (l.n_joints, l.seq, l.mass, l.com, l.inertia) =
            (MAX_JOINTS as u32, 1, MASS_KG, COM, INERTIA);
        load_pub.send_copy(l).unwrap();
    }
    assert!(
        sim.expect_exit(Duration::from_secs(120)).success(),
        "{}",
        sim.log()
    );
    assert!(d.interrupt(Duration::from_secs(5)).success(), "{}", d.log());
    let _ = std::fs::remove_dir_all(&dir);
    (telemetry.finish(), rate)
}

/// Per joint: max |q_err| [rad] and max |tau_residual| [Nm] of the cycles from `from_s` on.
fn judge(t: &[Telemetry], rate: f64, from_s: f64) -> ([f64; MAX_JOINTS], [f64; MAX_JOINTS]) {
    let mut err = [0.0f64; MAX_JOINTS];
    let mut res = [0.0f64; MAX_JOINTS];
    for x in t.iter().filter(|x| x.cycle as f64 >= from_s * rate) {
        for j in 0..MAX_JOINTS {
            err[j] = err[j].max(x.q_err[j].abs());
            res[j] = res[j].max(x.tau_residual[j].abs());
        }
    }
    (err, res)
}

fn mdeg(v: &[f64; MAX_JOINTS]) -> Vec<f64> {
    v.iter()
        .map(|x| (x.to_degrees() * 1e4).round() / 10.0)
        .collect()
}

#[test]
fn a_payload_told_during_motion_blends_in_without_a_step_and_an_untold_one_shows() {
    let tau_max = frictiond_model::config::load(&config("dlr-medical.toml"))
        .unwrap()
        .model
        .tau_max;
    let (nominal, rate) = run("pl-nominal", false, false);
    let (told, _) = run("pl-told", true, true);
    let (untold, _) = run("pl-untold", true, false);
    let (err_nom, res_nom) = judge(&nominal, rate, JUDGE_FROM_S);
    let (err_told, res_told) = judge(&told, rate, JUDGE_FROM_S);
    let (err_untold, res_untold) = judge(&untold, rate, JUDGE_FROM_S);
    println!(
        "E1 max |q_err| mdeg: nominal {:?}, told {:?}, not told {:?}",
        mdeg(&err_nom),
        mdeg(&err_told),
        mdeg(&err_untold)
    );
    println!("max |tau - tau_d| Nm: nominal {res_nom:.3?}, told {res_told:.3?}, not told {res_untold:.3?}");

    // Told: the load arrived in motion, and the command moved no faster around it than 2 % of
    // tau_max per cycle.
    let at = told
        .iter()
        .position(|t| t.flags & TELEMETRY_LOAD != 0)
        .expect("the load arrived");
    assert!(told[at].cycle as f64 >= LOAD_AT_S * rate, "sent in motion");
    let window = &told[at.saturating_sub(10)..(at + (rate as usize)).min(told.len())];
    let mut jump = [0.0f64; MAX_JOINTS];
    for w in window.windows(2) {
        for j in 0..MAX_JOINTS {
            jump[j] = jump[j].max((w[1].u_m[j] - w[0].u_m[j]).abs());
        }
    }
    println!("largest command change per cycle in the second after the load: {jump:.4?} Nm");
    for j in 0..MAX_JOINTS {
        assert!(
            jump[j] < 0.02 * tau_max[j],
            "motor {}: {} Nm per cycle",
            j + 1,
            jump[j]
        );
        assert!(
            err_told[j] <= 2.0 * err_nom[j],
            "joint {}: told {} mdeg vs nominal {} mdeg",
            j + 1,
            err_told[j].to_degrees() * 1e3,
            err_nom[j].to_degrees() * 1e3
        );
    }
    // The link side sees the untold load as a lasting contact, and nothing once it is told.
    let contact = |t: &[Telemetry]| {
        t.iter()
            .filter(|x| x.cycle as f64 >= JUDGE_FROM_S * rate && x.contact != 0)
            .count()
    };
    assert!(
        contact(&untold) > 0,
        "the untold load is flagged as a contact"
    );
    assert_eq!(contact(&told), 0, "a told load is no contact");
    assert_eq!(contact(&nominal), 0);
    // Not told: the residual of the joints the load bends (2, 4, 6) is many times the nominal
    // one and above 1 Nm; told, it is back near nominal.
    for j in [1, 3] {
        assert!(
            res_untold[j] > 1.0 && res_untold[j] > 5.0 * res_nom[j],
            "joint {}: {res_untold:?} vs {res_nom:?}",
            j + 1
        );
        assert!(
            res_told[j] < 2.0 * res_nom[j] + 0.1,
            "joint {}: {res_told:?} vs {res_nom:?}",
            j + 1
        );
    }
}
