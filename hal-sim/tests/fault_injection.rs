//! Every fault injection is observable in the stream a controller receives over shared memory,
//! from a scenario file and from `--inject`, with SimTruth flagging the injection.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

mod common;

use std::collections::HashMap;
use std::time::Duration;

use common::{active, counter, unique_robot, Controller, HalSim, RATE_HZ};
use frictiond_contract::{SensorSample, SIM_INJECTING, STATUS_DRIVE_FAULT, STATUS_ESTOP};

const SCENARIO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/every-fault.toml");

/// Runs `cycles` lockstep periods with `flags`, a controller answering every sample it gets;
/// returns the samples, their truth leads (see `Record`), the SimTruth status per truth seq, and
/// stderr.
fn run(
    tag: &str,
    cycles: u64,
    flags: &[&str],
) -> (Vec<SensorSample>, Vec<u64>, HashMap<u64, u32>, String) {
    let robot = unique_robot(tag);
    let ctl = Controller::connect(&robot);
    let d = format!("{}", cycles as f64 / RATE_HZ);
    let mut args = vec!["--lockstep", "--duration", &d];
    args.extend_from_slice(flags);
    let sim = HalSim::spawn(&robot, &args);
    let rec = ctl.run(
        |s, _| Some(active(s, [0.0; 7])),
        |r| r.truths.len() as u64 >= cycles,
        Duration::from_secs(60),
    );
    let (status, stderr) = sim.wait(Duration::from_secs(30));
    assert!(status.success(), "{stderr}");
    let truth = rec.truths.iter().map(|t| (t.seq, t.status)).collect();
    (rec.samples, rec.truth_lead, truth, stderr)
}

#[test]
fn every_scenario_fault_is_observable_in_the_stream() {
    let (samples, lead, truth, stderr) = run("scenario", 3000, &["--scenario", SCENARIO]);
    let seqs: Vec<u64> = samples.iter().map(|s| s.seq).collect();
    let by_seq = |q: u64| {
        samples
            .iter()
            .find(|s| s.seq == q)
            .unwrap_or_else(|| panic!("seq {q} missing"))
    };
    let has = |q: u64| seqs.contains(&q);

    // freeze: a gap of exactly seq 301..=330.
    let i = seqs.iter().position(|&q| q == 300).unwrap();
    assert_eq!(seqs[i + 1], 331, "freeze gap");
    // drop: about half of 601..=900 lost, everything around it present.
    let lost = (601..=900).filter(|&q| !has(q)).count();
    assert!((100..200).contains(&lost), "dropped {lost} of 300");
    assert!(has(600) && has(901));
    // delay spike: seq 1051..=1066 arrive in order with nothing between them, stamped when
    // they were taken, but only after the simulation has run on to cycle 1065 (their SimTruth
    // went out on time); an undisturbed sample arrives in its own cycle.
    let j = seqs.iter().position(|&q| q == 1051).unwrap();
    assert_eq!(&seqs[j..j + 16], &(1051..=1066).collect::<Vec<_>>()[..]);
    assert_eq!(seqs[j - 1], 1050);
    assert_eq!(
        by_seq(1051).stamp_ns,
        (1050.0 * 1e9 / RATE_HZ).round() as u64
    );
    assert!(
        lead[j] >= 14,
        "sample 1051 arrived with truth lead {}",
        lead[j]
    );
    let quiet = seqs.iter().position(|&q| q == 1000).unwrap();
    assert!(
        lead[quiet] <= 1,
        "undisturbed sample 1000: lead {}",
        lead[quiet]
    );
    assert_eq!(
        counter(&stderr, "late"),
        15,
        "commands for the held samples came late"
    );
    // non-finite fields.
    assert!(by_seq(1201).tau[2].is_nan() && by_seq(1201).tau[1].is_finite());
    assert!(by_seq(1202).tau[2].is_finite());
    for q in 1231..=1233 {
        assert!(
            by_seq(q).theta_m.iter().all(|x| *x == f64::INFINITY),
            "theta_m of {q}"
        );
    }
    assert!(by_seq(1234).theta_m.iter().all(|x| x.is_finite()));
    // seq jump: 1500 is followed by 2501.
    let k = seqs.iter().position(|&q| q == 1500).unwrap();
    assert_eq!(seqs[k + 1], 2501);
    // seq repeat: 2800 twice, then 2802.
    let r = seqs.iter().position(|&q| q == 2800).unwrap();
    assert_eq!(&seqs[r..r + 3], &[2800, 2800, 2802]);
    // status bits (seq offset 1000 from here on).
    let estop: Vec<u64> = samples
        .iter()
        .filter(|s| s.status & STATUS_ESTOP != 0)
        .map(|s| s.seq)
        .collect();
    assert_eq!(estop, (3101..=3130).collect::<Vec<_>>());
    let drive: Vec<u64> = samples
        .iter()
        .filter(|s| s.status & STATUS_DRIVE_FAULT != 0)
        .map(|s| s.seq)
        .collect();
    assert_eq!(drive, [3251]);
    let abi: Vec<u64> = samples
        .iter()
        .filter(|s| s.abi_version != frictiond_contract::ABI_VERSION)
        .map(|s| s.seq)
        .collect();
    assert_eq!(abi, (3401..=3406).collect::<Vec<_>>());
    assert!(samples
        .iter()
        .filter(|s| s.abi_version != frictiond_contract::ABI_VERSION)
        .all(|s| s.abi_version == 99));
    // SimTruth (seq = cycle + 1, never injected) flags every window and nothing else.
    for seq in [301, 700, 1055, 1201, 1501, 1801, 2101, 2251, 2401] {
        assert!(truth[&seq] & SIM_INJECTING != 0, "truth {seq} not flagged");
    }
    for seq in [1, 250, 1000, 1400, 1499, 2000, 2500, 3000] {
        assert!(truth[&seq] & SIM_INJECTING == 0, "truth {seq} flagged");
    }
    assert_eq!(counter(&stderr, "fault events"), 10, "{stderr}");
    assert!(counter(&stderr, "samples injected") > 0);
    assert_eq!(
        counter(&stderr, "malformed"),
        0,
        "the controller's answers stay valid"
    );
}

#[test]
fn inject_flags_work_like_the_scenario_file() {
    let (samples, _, _, stderr) = run(
        "inject",
        300,
        &[
            "--inject",
            "estop@0.01+0.001",
            "--inject",
            "non-finite@0.02,field=tau,joint=7,value=-inf",
            "--inject",
            "freeze@0.05+0.002",
        ],
    );
    let estop: Vec<u64> = samples
        .iter()
        .filter(|s| s.status & STATUS_ESTOP != 0)
        .map(|s| s.seq)
        .collect();
    assert_eq!(estop, [31, 32, 33]);
    let bad = samples.iter().find(|s| s.seq == 61).unwrap();
    assert_eq!(bad.tau[6], f64::NEG_INFINITY);
    assert!(
        !samples.iter().any(|s| (151..=156).contains(&s.seq)),
        "freeze"
    );
    assert!(samples.iter().any(|s| s.seq == 157));
    assert_eq!(counter(&stderr, "fault events"), 3);
}
