//! Fault injection: time-stamped events that corrupt, withhold or reorder the outgoing sensor
//! stream, as a pure transform of the samples (the plant and the ground truth are untouched).
//!
//! Times are seconds of simulated time since the start (cycle c is at t = c / rate, in lockstep
//! and in real time alike; the sample taken in cycle 0 has seq 1), so a scenario replays
//! identically. They refer to the cycle that publishes, after any `plant.delay_samples`. An event with a duration
//! acts on the cycles with `at <= t < at + duration`; duration 0 means exactly one cycle.
//!
//! | kind | keys | effect on the stream |
//! |---|---|---|
//! | `freeze` | at, duration | nothing is published; afterwards seq resumes with a gap (lost samples) |
//! | `drop` | at, duration, fraction | each sample is lost with probability `fraction` (seeded) |
//! | `delay-spike` | at, duration | samples are held back, then released together, in order and late |
//! | `non-finite` | at, duration, field (`theta-m` / `tau`), joint (1-based, all if absent), value (`nan`, `inf`, `-inf`) | the field reads NaN / Inf |
//! | `seq-jump` | at, by | seq jumps by `by` (may be negative) from then on |
//! | `seq-repeat` | at | one sample repeats the previous seq |
//! | `estop` | at, duration | status bit 1 (e-stop pressed) |
//! | `drive-fault` | at, duration | status bit 2 (drive fault) |
//! | `abi-version` | at, duration, value (default ABI_VERSION + 1) | abi_version is wrong |
//!
//! A scenario file is TOML with one `[[fault]]` table per event; on the command line
//! `--inject KIND@AT[+DURATION][,KEY=VALUE...]` gives one event with the same keys.
//!
//! ```
//! use frictiond_contract::SensorSample;
//! use hal_sim::faults::{parse_inject, parse_scenario, Injector};
//! let faults = parse_scenario("[[fault]]\nkind = \"freeze\"\nat = 0.001\nduration = 0.002\n", 7).unwrap();
//! assert_eq!(faults, vec![parse_inject("freeze@0.001+0.002", 7).unwrap()]);
//! let mut inj = Injector::new(&faults, 1000.0, 1);
//! let mut out = Vec::with_capacity(inj.burst_capacity());
//! let mut published = Vec::new();
//! for c in 0..5u64 {
//!     let mut s = SensorSample::zeroed();
//!     s.seq = c + 1;
//!     inj.apply(c, Some(s), &mut out);
//!     published.extend(out.iter().map(|s| s.seq));
//! }
//! assert_eq!(published, [1, 4, 5]); // cycles 1 and 2 frozen
//! ```

mod event;
mod inject;
mod parse;

pub use event::{Fault, Field, InvalidValue, NonFiniteValue};
pub use inject::Injector;
pub use parse::{parse_inject, parse_scenario, FaultError};

#[cfg(test)]
mod tests {
    use super::*;
    use frictiond_contract::SensorSample;

    fn run(faults: &[Fault], cycles: u64) -> Vec<Vec<SensorSample>> {
        let mut inj = Injector::new(faults, 1000.0, 3);
        let mut out = Vec::with_capacity(inj.burst_capacity());
        (0..cycles)
            .map(|c| {
                let mut s = SensorSample::zeroed();
                s.n_joints = 7;
                s.seq = c + 1;
                inj.apply(c, Some(s), &mut out);
                out.clone()
            })
            .collect()
    }

    fn seqs(cycles: &[Vec<SensorSample>]) -> Vec<u64> {
        cycles.iter().flatten().map(|s| s.seq).collect()
    }

    #[test]
    fn scenario_and_inject_spell_the_same_events() {
        let text = r#"
            [[fault]]
            kind = "drop"
            at = 1
            duration = 2.5
            fraction = 0.25

            [[fault]]
            kind = "non-finite"
            at = 0.5
            field = "tau"
            joint = 3
            value = "-inf"

            [[fault]]
            kind = "seq-jump"
            at = 4
            by = -10
        "#;
        let from_file = parse_scenario(text, 7).unwrap();
        let inline: Vec<Fault> = [
            "drop@1+2.5,fraction=0.25",
            "non-finite@0.5,field=tau,joint=3,value=-inf",
            "seq-jump@4,by=-10",
        ]
        .iter()
        .map(|s| parse_inject(s, 7).unwrap())
        .collect();
        assert_eq!(from_file, inline);
    }

    #[test]
    fn bad_events_name_the_key() {
        let e = parse_scenario(
            "[[fault]]\nkind = \"drop\"\nat = 1\nduration = 1\nfraction = 2\n",
            7,
        )
        .unwrap_err();
        assert_eq!(e.key, "fault[0].fraction");
        let e = parse_scenario("[[fault]]\nkind = \"freeze\"\nat = 1\n", 7).unwrap_err();
        assert!(e.key == "fault[0]" && e.message.contains("duration"), "{e}");
        let e = parse_scenario(
            "[[fault]]\nkind = \"freeze\"\nat = 1\nduration = 1\nlength = 2\n",
            7,
        )
        .unwrap_err();
        assert!(e.message.contains("length"), "{e}");
        let e = parse_scenario("[[fault]]\nkind = \"melt\"\nat = 1\n", 7).unwrap_err();
        assert!(e.message.contains("melt"), "{e}");
        assert_eq!(parse_scenario("faults = 1", 7).unwrap_err().key, "faults");
        let e = parse_inject("non-finite@1,field=tau,joint=8", 7).unwrap_err();
        assert!(e.key.ends_with(".joint"), "{e}");
        assert!(parse_inject("freeze", 7).is_err());
        assert!(parse_inject("seq-jump@1,by=0", 7).is_err());
        assert!(parse_inject("estop@-1", 7).is_err());
    }

    #[test]
    fn freeze_leaves_a_seq_gap() {
        let out = run(&[parse_inject("freeze@0.003+0.002", 7).unwrap()], 8);
        assert_eq!(seqs(&out), [1, 2, 3, 6, 7, 8]);
    }

    #[test]
    fn drop_loses_about_the_fraction_reproducibly() {
        let f = [parse_inject("drop@0+1,fraction=0.3", 7).unwrap()];
        let a = seqs(&run(&f, 1000));
        assert_eq!(a, seqs(&run(&f, 1000)));
        let lost = 1000 - a.len();
        assert!((220..380).contains(&lost), "{lost}");
    }

    #[test]
    fn delay_spike_releases_held_samples_in_order_in_one_burst() {
        let out = run(&[parse_inject("delay-spike@0.002+0.003", 7).unwrap()], 7);
        let sizes: Vec<usize> = out.iter().map(Vec::len).collect();
        assert_eq!(sizes, [1, 1, 0, 0, 0, 4, 1]);
        assert_eq!(seqs(&out), [1, 2, 3, 4, 5, 6, 7]);
    }

    #[test]
    fn field_status_and_abi_faults_corrupt_only_their_window() {
        let f = [
            parse_inject("non-finite@0.001,field=theta-m,joint=2,value=inf", 7).unwrap(),
            parse_inject("non-finite@0.002+0.002,field=tau", 7).unwrap(),
            parse_inject("estop@0.001+0.001", 7).unwrap(),
            parse_inject("drive-fault@0.003", 7).unwrap(),
            parse_inject("abi-version@0.004", 7).unwrap(),
        ];
        let out: Vec<SensorSample> = run(&f, 6).into_iter().flatten().collect();
        assert!(out[1].theta_m[1].is_infinite() && out[1].theta_m[0] == 0.0);
        assert!(out[2].tau.iter().all(|x| x.is_nan()) && out[3].tau[6].is_nan());
        assert!(out[4].tau[0] == 0.0);
        assert_eq!(
            out.iter().map(|s| s.status).collect::<Vec<_>>(),
            [0, 2, 0, 4, 0, 0]
        );
        let abi = frictiond_contract::ABI_VERSION;
        assert_eq!(out[4].abi_version, abi + 1);
        assert_eq!(out[5].abi_version, abi);
    }

    #[test]
    fn seq_jump_and_repeat() {
        let f = [
            parse_inject("seq-jump@0.002,by=100", 7).unwrap(),
            parse_inject("seq-repeat@0.004", 7).unwrap(),
        ];
        assert_eq!(seqs(&run(&f, 6)), [1, 2, 103, 104, 104, 106]);
    }

    #[test]
    fn no_faults_is_the_identity() {
        let out = run(&[], 5);
        assert_eq!(seqs(&out), [1, 2, 3, 4, 5]);
        let inj = Injector::new(&[], 1000.0, 1);
        assert!(!inj.active(0));
    }
}
