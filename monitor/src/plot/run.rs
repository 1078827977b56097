//! One run of frictiond as [`super::render`] plots it: the contract's payloads as recorded,
//! from an MCAP file ([`super::load`]) or from a test's own subscribers (the experiment
//! report), and what the titles say about it.

use std::collections::HashMap;

use frictiond_contract::{LoopStats, SimTruth, Telemetry, MAX_JOINTS};

use crate::names::{compensation_name, timing_name};

/// A recorded run.
#[derive(Debug, Clone, Default)]
pub struct Run {
    /// Where it came from, in the titles: the MCAP file's name, or an experiment's.
    pub source: String,
    /// Robot name.
    pub robot: String,
    /// Every `Telemetry`, in the order received (cycle order within a daemon run).
    pub telemetry: Vec<Telemetry>,
    /// Every `SimTruth` (empty for a real robot).
    pub truth: Vec<SimTruth>,
    /// The last `LoopStats` (period, timing, thresholds, the wake-latency histogram).
    pub stats: Option<Box<LoopStats>>,
    /// The configured rate [Hz] (the daemon's configuration), used without a `LoopStats`.
    pub config_rate_hz: Option<f64>,
}

impl Run {
    /// The control period [s]: the last `LoopStats`' `period_ns`, else the configured rate's.
    pub fn period_s(&self) -> Option<f64> {
        self.stats
            .as_ref()
            .filter(|s| s.period_ns > 0)
            .map(|s| s.period_ns as f64 * 1e-9)
            .or_else(|| {
                self.config_rate_hz
                    .filter(|r| r.is_finite() && *r > 0.0)
                    .map(|r| 1.0 / r)
            })
    }

    /// Active joints: the largest `n_joints` of the telemetry, at most 7.
    pub fn n_joints(&self) -> usize {
        self.telemetry
            .iter()
            .map(|t| t.n_joints as usize)
            .max()
            .unwrap_or(0)
            .min(MAX_JOINTS)
    }

    /// The time of each telemetry [s] from the first one: `cycle` x the control period (the
    /// control clock: simulated time in lockstep), continued across a daemon restart (`cycle`
    /// going back) one period after the last cycle before it; without a known period, the
    /// telemetry stamps (CLOCK_MONOTONIC).
    pub fn times(&self) -> Vec<f64> {
        let Some(first) = self.telemetry.first() else {
            return Vec::new();
        };
        let Some(period) = self.period_s() else {
            return self
                .telemetry
                .iter()
                .map(|t| t.stamp_ns.saturating_sub(first.stamp_ns) as f64 * 1e-9)
                .collect();
        };
        let (mut base, mut offset, mut prev) = (first.cycle, 0.0, first.cycle);
        self.telemetry
            .iter()
            .map(|t| {
                if t.cycle < prev {
                    offset += (prev - base + 1) as f64 * period;
                    base = t.cycle;
                }
                prev = t.cycle;
                offset + (t.cycle - base) as f64 * period
            })
            .collect()
    }

    /// The time of each of `stats` on the axis of [`Run::times`] [s]: a `LoopStats` at the
    /// last cycle it counts (`cycles - 1`) of its daemon run (`run_id`), placed by that run's
    /// telemetry; `None` for one of a run without telemetry. Without a known period, by the
    /// stamps, as the telemetry.
    pub fn stats_times(&self, stats: &[LoopStats]) -> Vec<Option<f64>> {
        let Some(first) = self.telemetry.first() else {
            return vec![None; stats.len()];
        };
        let Some(period) = self.period_s() else {
            return stats
                .iter()
                .map(|s| Some((s.stamp_ns as f64 - first.stamp_ns as f64) * 1e-9))
                .collect();
        };
        // Each run's cycle 0 on the axis, from its first telemetry.
        let mut origins: HashMap<u64, f64> = HashMap::new();
        for (t, time) in self.telemetry.iter().zip(self.times()) {
            origins
                .entry(t.run_id)
                .or_insert(time - t.cycle as f64 * period);
        }
        stats
            .iter()
            .map(|s| {
                let origin = origins.get(&s.run_id)?;
                Some(origin + s.cycles.saturating_sub(1) as f64 * period)
            })
            .collect()
    }

    /// The run in one line, for the titles: robot, rate and timing mode, compensation (from
    /// the last `LoopStats`), recorded span and source, e.g.
    /// `robot sim, 3000 Hz lockstep, observer, 2.00 s, run.mcap`.
    pub fn summary(&self) -> String {
        let mut parts = vec![format!("robot {}", self.robot)];
        let rate = self.period_s().map(|p| format!("{:.0} Hz", 1.0 / p));
        let timing = self
            .stats
            .as_ref()
            .map(|s| timing_name(s.timing).into_owned());
        match (rate, timing) {
            (Some(r), Some(t)) => parts.push(format!("{r} {t}")),
            (Some(x), None) | (None, Some(x)) => parts.push(x),
            (None, None) => {}
        }
        if let Some(s) = &self.stats {
            parts.push(compensation_name(s.compensation).into_owned());
        }
        let span = self.times().last().copied().unwrap_or(0.0);
        parts.push(format!("{span:.2} s"));
        if !self.source.is_empty() {
            parts.push(self.source.clone());
        }
        parts.join(", ")
    }
}
