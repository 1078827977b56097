//! The fleet view: one row per robot on every host, folded from what the gateways publish (pure:
//! the receive time is an argument).
//!
//! ```
//! use frictiond_contract::{LoopStats, STATE_ACTIVE};
//! use frictiond_record::encode::encode;
//! use frictionmon::fleet::view::FleetView;
//! let mut s = LoopStats::zeroed();
//! s.state = STATE_ACTIVE;
//! s.missed_samples = 3;
//! let mut json = String::new();
//! encode(&mut json, &s);
//! let mut v = FleetView::default();
//! v.fold("frictiond/cell-a/arm1/stats", json.as_bytes(), 0);
//! v.liveliness("frictiond/cell-a/arm1", true, 0);
//! let row = &v.rows()[0];
//! assert_eq!((row.host.as_str(), row.robot.as_str(), row.alive), ("cell-a", "arm1", true));
//! assert_eq!((row.state.as_str(), row.missed_samples), ("ACTIVE", 3));
//! ```

use std::collections::BTreeMap;

use frictiond_contract::histogram::percentile_ns;
use frictiond_contract::topic::Topic;
use frictiond_contract::LoopStats;
use frictiond_record::decode::decode;
use frictiond_record::Payload;
use serde::Serialize;

use super::event::Event;
use super::keys::{parse, FleetTopic};
use super::window::WindowSummary;
use crate::names::{compensation_name, state_name};

/// Schema identifier of `frictionmon fleet --json`.
pub const SCHEMA: &str = "frictionmon.fleet/1";

/// One robot.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Row {
    /// Host (the gateway's name).
    pub host: String,
    /// Robot.
    pub robot: String,
    /// Its gateway holds its liveliness token: the daemon publishes fresh stats.
    pub alive: bool,
    /// State machine state of the last `LoopStats` ("" before the first).
    pub state: String,
    /// Compensation mode.
    pub compensation: String,
    /// Counters of the last `LoopStats` (since its loop started).
    pub cycles: u64,
    /// See `cycles`.
    pub missed_samples: u64,
    /// See `cycles`.
    pub overruns: u64,
    /// See `cycles`.
    pub faults: u64,
    /// See `cycles`.
    pub contacts: u64,
    /// See `cycles`.
    pub collisions: u64,
    /// 99th percentile of the wake latency since the loop started [ns].
    pub wake_latency_p99_ns: Option<u64>,
    /// Largest E_fric / threshold over the joints in the last window.
    pub e_fric_ratio: Option<f64>,
    /// Smallest rho over the joints in the last window.
    pub rho_min: Option<f64>,
    /// Largest |q_err| over the joints in the last window [mdeg].
    pub q_err_max_mdeg: Option<f64>,
    /// Stamp of the last `LoopStats` [ns, the robot host's CLOCK_MONOTONIC].
    pub stats_stamp_ns: u64,
    /// When the last message of this robot arrived [ns, this host's CLOCK_MONOTONIC].
    pub received_ns: u64,
    /// The last event ("" before the first).
    pub last_event: String,
    /// Messages that could not be decoded.
    pub bad_messages: u64,
    /// Cycles whose telemetry the robot's gateway lost before reading it, summed over windows.
    pub telemetry_lost: u64,
    /// `LoopStats` this view did not receive (gaps in their `seq`): dropped by the network or
    /// by a gateway under congestion.
    pub stats_missed: u64,
    #[serde(skip)]
    stats_seq: Option<u64>,
    #[serde(skip)]
    stats_start_ns: u64,
}

/// All robots seen.
#[derive(Debug, Clone, Default)]
pub struct FleetView {
    rows: BTreeMap<(String, String), Row>,
    thresholds: BTreeMap<(String, String), Vec<f64>>,
}

impl FleetView {
    fn row(&mut self, host: &str, robot: &str) -> &mut Row {
        self.rows
            .entry((host.to_string(), robot.to_string()))
            .or_insert_with(|| Row {
                host: host.to_string(),
                robot: robot.to_string(),
                ..Row::default()
            })
    }

    /// Folds one message of key `key` received at `now_ns`; other keys are ignored.
    pub fn fold(&mut self, key: &str, bytes: &[u8], now_ns: u64) {
        let Some((host, robot, Some(topic))) = parse(key) else {
            return;
        };
        let (host, robot) = (host.to_string(), robot.to_string());
        match topic {
            FleetTopic::Stats => match decode(Topic::Stats, bytes) {
                Ok(Payload::Stats(s)) => {
                    let n = (s.n_joints as usize).min(s.e_fric_threshold.len());
                    self.thresholds.insert(
                        (host.clone(), robot.clone()),
                        s.e_fric_threshold[..n].to_vec(),
                    );
                    let r = self.row(&host, &robot);
                    apply_stats(r, &s);
                    r.received_ns = now_ns;
                }
                _ => self.row(&host, &robot).bad_messages += 1,
            },
            FleetTopic::Window => match serde_json::from_slice::<WindowSummary>(bytes) {
                Ok(w) => {
                    let thresholds = self.thresholds.get(&(host.clone(), robot.clone())).cloned();
                    let r = self.row(&host, &robot);
                    apply_window(r, &w, thresholds.as_deref());
                    r.received_ns = now_ns;
                }
                Err(_) => self.row(&host, &robot).bad_messages += 1,
            },
            FleetTopic::Events => match serde_json::from_slice::<Event>(bytes) {
                Ok(e) => {
                    let r = self.row(&host, &robot);
                    r.last_event = serde_json::to_string(&e).unwrap_or_default();
                    r.received_ns = now_ns;
                }
                Err(_) => self.row(&host, &robot).bad_messages += 1,
            },
            FleetTopic::Telemetry => self.row(&host, &robot).received_ns = now_ns,
        }
    }

    /// A liveliness token `key` (`frictiond/<host>/<robot>`) appeared or went away.
    pub fn liveliness(&mut self, key: &str, alive: bool, now_ns: u64) {
        if let Some((host, robot, None)) = parse(key) {
            let r = self.row(host, robot);
            r.alive = alive;
            r.received_ns = now_ns;
        }
    }

    /// The rows, by host and robot.
    pub fn rows(&self) -> Vec<Row> {
        self.rows.values().cloned().collect()
    }

    /// The `--json` line.
    pub fn to_json(&self) -> String {
        #[derive(Serialize)]
        struct Doc<'a> {
            schema: &'static str,
            robots: Vec<&'a Row>,
        }
        serde_json::to_string(&Doc {
            schema: SCHEMA,
            robots: self.rows.values().collect(),
        })
        .unwrap_or_default()
    }

    /// The text table.
    pub fn to_text(&self) -> String {
        let mut out = format!(
            "{:<12} {:<16} {:<5} {:<8} {:<10} {:>10} {:>7} {:>6} {:>8} {:>9} {:>6}\n",
            "host",
            "robot",
            "alive",
            "state",
            "comp",
            "wake p99",
            "missed",
            "faults",
            "contacts",
            "E_fric/th",
            "rho"
        );
        for r in self.rows.values() {
            let opt = |v: Option<f64>, d: usize| v.map_or("-".to_string(), |v| format!("{v:.d$}"));
            out.push_str(&format!(
                "{:<12} {:<16} {:<5} {:<8} {:<10} {:>10} {:>7} {:>6} {:>8} {:>9} {:>6}\n",
                r.host,
                r.robot,
                if r.alive { "yes" } else { "no" },
                r.state,
                r.compensation,
                r.wake_latency_p99_ns
                    .map_or("-".to_string(), |ns| format!("{:.1} us", ns as f64 * 1e-3)),
                r.missed_samples,
                r.faults,
                r.contacts + r.collisions,
                opt(r.e_fric_ratio, 2),
                opt(r.rho_min, 2),
            ));
        }
        out
    }
}

fn apply_stats(r: &mut Row, s: &LoopStats) {
    if let Some(prev) = r
        .stats_seq
        .filter(|&p| s.seq > p && s.start_ns == r.stats_start_ns)
    {
        r.stats_missed += s.seq - prev - 1;
    }
    r.stats_seq = Some(s.seq);
    r.stats_start_ns = s.start_ns;
    r.state = state_name(s.state).to_string();
    r.compensation = compensation_name(s.compensation).to_string();
    r.cycles = s.cycles;
    r.missed_samples = s.missed_samples;
    r.overruns = s.overruns;
    r.faults = s.faults;
    r.contacts = s.contacts;
    r.collisions = s.collisions;
    r.wake_latency_p99_ns = percentile_ns(&s.wake_latency, 0.99);
    r.stats_stamp_ns = s.stamp_ns;
}

fn apply_window(r: &mut Row, w: &WindowSummary, thresholds: Option<&[f64]>) {
    r.telemetry_lost += w.lost;
    r.rho_min = w.rho_min.iter().copied().reduce(f64::min);
    r.q_err_max_mdeg = w
        .q_err_max_abs
        .iter()
        .copied()
        .reduce(f64::max)
        .map(|v| v * crate::model::MDEG_PER_RAD);
    r.e_fric_ratio = thresholds.and_then(|th| {
        w.e_fric_max
            .iter()
            .zip(th)
            .filter(|(_, t)| **t > 0.0)
            .map(|(e, t)| e / t)
            .reduce(f64::max)
    });
}
