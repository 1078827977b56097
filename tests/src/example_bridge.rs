//! What an example bridge (examples/python, examples/c) must show after a lockstep run against
//! frictiond: its summary line, the samples as frictiond received them field by field, and
//! frictiond's LoopStats. One check for both languages.

use std::collections::HashMap;

use frictiond_contract::RejectReason;
use frictiond_contract::{
    LoopStats, SensorSample, ABI_VERSION, APPLIED_NONE, REJECT_REASONS, TIMING_LOCKSTEP,
};

/// The summary line of the example bridges as (key, value), e.g. ("answered", "3000") and
/// ("last mode", "ACTIVE") from
/// `bridge: samples 3000, commands 3000, answered 3000, ..., last mode ACTIVE`.
pub fn summary(log: &str) -> HashMap<String, String> {
    let line = log
        .lines()
        .find_map(|l| {
            l.strip_prefix("bridge: ")
                .filter(|r| r.starts_with("samples "))
        })
        .unwrap_or_else(|| panic!("no summary line in the bridge's output:\n{log}"));
    line.split(", ")
        .filter_map(|kv| kv.rsplit_once(' '))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// The number `key` of the summary `fields` of `log`.
pub fn number(fields: &HashMap<String, String>, key: &str, log: &str) -> u64 {
    fields
        .get(key)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no number `{key}` in the summary: {log}"))
}

/// A finished lockstep run of an example bridge.
pub struct LockstepRun<'a> {
    /// The bridge's output.
    pub log: &'a str,
    /// Every sample, as a recorder beside frictiond received them.
    pub samples: &'a [SensorSample],
    /// frictiond's LoopStats.
    pub stats: &'a [LoopStats],
    /// Samples the bridge was asked to publish.
    pub cycles: u64,
    /// The bridge's period [ns] (its stamps are simulated time from 0).
    pub period_ns: u64,
    /// `safety.init_cycles`: frictiond answers with HOLD until then.
    pub init: u64,
    /// The robot's joints (`robot.joints`): every sample says so and leaves the rest 0.
    pub n_joints: u32,
}

impl LockstepRun<'_> {
    /// Asserts that every sample was answered by the command with its seq and control took over
    /// (the bridge's summary), that every sample field is where the contract puts it, the
    /// commands acted and moved the motors (`applied_seq`, theta_m), and that frictiond rejected
    /// nothing, lost nothing and allocated nothing in its loop. Returns the largest |theta_m|
    /// [rad] and frictiond's cycles.
    pub fn check(&self) -> (f64, u64) {
        let (log, cycles) = (self.log, self.cycles);
        let f = summary(log);
        assert_eq!(number(&f, "samples", log), cycles, "{log}");
        assert_eq!(
            number(&f, "answered", log),
            cycles,
            "every sample got its command: {log}"
        );
        assert_eq!(number(&f, "unanswered", log), 0, "{log}");
        // INIT answers the first init_cycles - 1 samples with HOLD, the rest are ACTIVE.
        assert!(
            number(&f, "active", log) + self.init >= cycles,
            "ACTIVE after INIT: {log}"
        );
        assert_eq!(f["last mode"], "ACTIVE", "{log}");

        assert_eq!(self.samples.len() as u64, cycles, "every sample recorded");
        for (i, s) in self.samples.iter().enumerate() {
            let seq = i as u64 + 1;
            assert_eq!(
                (s.abi_version, s.n_joints, s.seq, s.reserved),
                (ABI_VERSION, self.n_joints, seq, 0),
                "{s:?}"
            );
            assert!(
                s.theta_m[self.n_joints as usize..]
                    .iter()
                    .all(|&t| t == 0.0),
                "no motor past n_joints: {s:?}"
            );
            assert_eq!(
                s.stamp_ns,
                (seq - 1) * self.period_ns,
                "simulated time from 0"
            );
            assert!(s.tau.iter().all(|&t| t == 0.0) && s.theta_m.iter().all(|t| t.is_finite()));
            // Lockstep: command k acts from sample k to k + 1 (CONTRACT.md, "Actuation").
            assert!(
                s.applied_seq == APPLIED_NONE || s.applied_seq == seq - 1,
                "sample {seq} names command {}",
                s.applied_seq
            );
        }
        let acted = self
            .samples
            .iter()
            .filter(|s| s.applied_seq != APPLIED_NONE)
            .count() as u64;
        assert!(
            acted + self.init + 1 >= cycles,
            "{acted} of {cycles} samples name the ACTIVE command that acted"
        );
        let moved = self
            .samples
            .iter()
            .flat_map(|s| s.theta_m)
            .fold(0.0_f64, |m, t| m.max(t.abs()));
        assert!(
            moved > 0.01,
            "the motors followed frictiond's torques: {moved} rad"
        );

        let last = self.stats.last().expect("LoopStats");
        let rejected: Vec<String> = RejectReason::ALL
            .iter()
            .map(|r| format!("{} {}", r.name(), last.rejected[r.index()]))
            .collect();
        assert_eq!(
            last.rejected,
            [0; REJECT_REASONS],
            "rejected: {}",
            rejected.join(", ")
        );
        assert!(last.cycles >= cycles, "cycles {}", last.cycles);
        assert_eq!(last.missed_samples, 0);
        assert_eq!(last.timing, TIMING_LOCKSTEP);
        assert_eq!(last.allocations, 0, "no allocation in the loop");
        (moved, last.cycles)
    }
}
