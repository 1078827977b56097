//! The view model: a pure fold of received `Telemetry` and `LoopStats` (no clock, no I/O; the
//! shell passes the receive time).
//!
//! - Liveness ([`Liveness`]): a daemon is running when a `LoopStats` with a fresh stamp (within
//!   [`FRESH_NS`] of the receive time, same host CLOCK_MONOTONIC) or a new `(start_ns, seq)`
//!   arrived within the last [`FRESH_NS`]. The history sample of a dead daemon proves nothing.
//! - Windowed loop statistics ([`Window`]): the difference of the newest cumulative `LoopStats`
//!   and the newest snapshot at least `window_ns` older (or since the loop started while the
//!   monitor has seen less than that), with percentiles from the difference of the histograms.
//! - Telemetry bins ([`Bin`], [`BIN_NS`] wide, by telemetry stamp): per joint the largest
//!   friction energy and position error and the smallest rho of the cycles that ran the
//!   controller (a cycle flagged `TELEMETRY_NO_STEP` only repeats them), and the largest wake
//!   latency, compute time and sample age; they feed the sparklines, the joint table's window
//!   extremes and the exact windowed maxima.
//! - The identified friction ([`crate::friction::Trend`]): `f_c_hat / f_c_calibrated` per motor
//!   of the `LoopStats` of the last 30 s, for the joint table's trend.
//! - A daemon restart (new `start_ns`, or `seq` going back) resets the window and the trend.
//!
//! ```
//! use frictiond_contract::{LoopStats, Telemetry};
//! use frictionmon::model::Model;
//! let mut m = Model::new("sim");
//! let mut s = LoopStats::zeroed();
//! s.seq = 1;
//! s.stamp_ns = 10_000_000_000;
//! s.start_ns = 9_000_000_000;
//! m.on_stats(&s, 10_000_100_000);
//! assert!(m.alive());
//! let mut t = Telemetry::zeroed();
//! t.n_joints = 7;
//! t.stamp_ns = 10_000_000_000;
//! t.e_fric[2] = 0.004;
//! m.on_telemetry(&t);
//! assert_eq!(m.joints()[2].e_fric_j, 0.004);
//! m.tick(12_000_000_000);
//! assert!(!m.alive(), "no LoopStats for 2 s");
//! ```

use std::collections::VecDeque;

use frictiond_contract::fields::{values, Counter as CounterKind, Field, Value};
use frictiond_contract::histogram::difference;
pub use frictiond_contract::histogram::{dist, Dist};
use frictiond_contract::{Histogram, LoopStats, Telemetry, MAX_JOINTS, TELEMETRY_NO_STEP};

use crate::friction::{f_c_ratios, Trend};

/// A `LoopStats` proves a running daemon for this long [ns], and its stamp must be at most this
/// far from the receive time to count as fresh.
pub const FRESH_NS: u64 = 1_000_000_000;
/// Default length of the statistics window [ns].
pub const DEFAULT_WINDOW_NS: u64 = 5_000_000_000;
/// Width of one telemetry bin [ns] (one sparkline column).
pub const BIN_NS: u64 = 100_000_000;
/// Telemetry bins kept (60 s).
pub const MAX_BINS: usize = 600;

/// Radians to millidegrees.
pub const MDEG_PER_RAD: f64 = 180_000.0 / std::f64::consts::PI;

/// Whether `LoopStats` show a running daemon.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Liveness {
    last_evidence_ns: Option<u64>,
    last_key: Option<(u64, u64)>,
}

impl Liveness {
    /// Folds one `LoopStats` received at `now_ns`; true when it proves a running daemon (a fresh
    /// stamp, or a `(start_ns, seq)` different from the previous one received).
    pub fn observe(&mut self, s: &LoopStats, now_ns: u64) -> bool {
        let key = (s.start_ns, s.seq);
        let fresh = now_ns.abs_diff(s.stamp_ns) <= FRESH_NS;
        let new = self.last_key.is_some_and(|k| k != key);
        self.last_key = Some(key);
        if fresh || new {
            self.last_evidence_ns = Some(now_ns);
        }
        fresh || new
    }

    /// Whether the last evidence is at most [`FRESH_NS`] old at `now_ns`.
    pub fn alive(&self, now_ns: u64) -> bool {
        self.last_evidence_ns
            .is_some_and(|t| now_ns.saturating_sub(t) <= FRESH_NS)
    }
}

/// One `LoopStats` counter (a field the contract's table marks `counter`) over a window or
/// since the loop started; an array counter (rejected samples by reason) keeps its entries.
#[derive(Debug, Clone)]
pub struct Counter {
    /// The field.
    pub field: &'static Field,
    /// Its value, one entry per array element (one for a scalar).
    pub values: Vec<u64>,
}

impl PartialEq for Counter {
    fn eq(&self, other: &Self) -> bool {
        self.field.name == other.field.name && self.values == other.values
    }
}

impl Counter {
    /// The value (the sum, for an array).
    pub fn total(&self) -> u64 {
        self.values.iter().fold(0u64, |a, b| a.saturating_add(*b))
    }

    /// Whether a non-zero value is worth a look (an anomaly, not a normal event).
    pub fn is_anomaly(&self) -> bool {
        self.field.counter == Some(CounterKind::Anomaly)
    }

    /// Its label for people: the field name with spaces.
    pub fn label(&self) -> String {
        self.field.name.replace('_', " ")
    }
}

/// Every `LoopStats` counter, in table order: what a new counter in the contract needs to be
/// shown by the live screen, the headless summary and its JSON.
#[derive(Debug, Clone, PartialEq)]
pub struct Counters(pub Vec<Counter>);

impl Counters {
    /// The counters of `newer` minus those of `older` (saturating); `None`: since the start.
    pub fn between(newer: &LoopStats, older: Option<&LoopStats>) -> Self {
        let zero = LoopStats::zeroed();
        let older = older.unwrap_or(&zero);
        Counters(
            values(newer)
                .zip(values(older))
                .filter(|((f, _), _)| f.counter.is_some())
                .filter_map(|((f, n), (_, o))| match (n, o) {
                    (Value::U64(n), Value::U64(o)) => Some(Counter {
                        field: f,
                        values: n.iter().zip(o).map(|(n, o)| n.saturating_sub(*o)).collect(),
                    }),
                    _ => None,
                })
                .collect(),
        )
    }

    /// The total of the counter named `name` (0 for a name the contract does not have).
    pub fn get(&self, name: &str) -> u64 {
        self.0
            .iter()
            .find(|c| c.field.name == name)
            .map_or(0, Counter::total)
    }
}

/// Counters and distributions between two cumulative `LoopStats` of one daemon run.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// Covered time [ns] (stamp difference, or since the loop started).
    pub span_ns: u64,
    /// True when the window starts at the loop start (one snapshot only).
    pub since_start: bool,
    /// Every counter over the window.
    pub counts: Counters,
    /// Wake latency.
    pub wake: Dist,
    /// Compute time.
    pub compute: Dist,
    /// Sample age.
    pub sample_age: Dist,
}

impl Window {
    /// Cycles in the window.
    pub fn cycles(&self) -> u64 {
        self.counts.get("cycles")
    }

    /// Measured loop rate [Hz], when the window covers time.
    pub fn rate_hz(&self) -> Option<f64> {
        (self.span_ns > 0).then(|| self.cycles() as f64 * 1e9 / self.span_ns as f64)
    }
}

/// The window from `older` to `newer` (cumulative snapshots of the same run); `None` for
/// `older` means since the loop started.
pub fn window_between(newer: &LoopStats, older: Option<&LoopStats>) -> Window {
    let span_ns = match older {
        None => newer.stamp_ns.saturating_sub(newer.start_ns),
        Some(o) => newer.stamp_ns.saturating_sub(o.stamp_ns),
    };
    let zero = LoopStats::zeroed();
    let o = older.unwrap_or(&zero);
    let d = |n: &Histogram, o: &Histogram| dist(&difference(n, o), n);
    Window {
        span_ns,
        since_start: older.is_none(),
        counts: Counters::between(newer, older),
        wake: d(&newer.wake_latency, &o.wake_latency),
        compute: d(&newer.compute, &o.compute),
        sample_age: d(&newer.sample_age, &o.sample_age),
    }
}

pub use frictiond_record::is_new_run;

/// Telemetry of one [`BIN_NS`] interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bin {
    /// `stamp_ns / BIN_NS`.
    pub index: u64,
    /// Telemetry messages in the bin.
    pub count: u32,
    /// Of them, cycles that ran the controller (no `TELEMETRY_NO_STEP`); the estimate extremes
    /// below are over these only.
    pub steps: u32,
    /// Largest friction energy per motor [J].
    pub e_fric_max_j: [f64; MAX_JOINTS],
    /// Smallest compensation scale rho per motor (infinite without a step).
    pub rho_min: [f64; MAX_JOINTS],
    /// Largest |q_d - q| per joint [rad].
    pub err_abs_max_rad: [f64; MAX_JOINTS],
    /// Largest |tau - tau_d| per joint, the model residual [Nm].
    pub residual_abs_max_nm: [f64; MAX_JOINTS],
    /// Largest wake latency [ns].
    pub wake_max_ns: i64,
    /// Largest compute time [ns].
    pub compute_max_ns: i64,
    /// Largest sample age [ns].
    pub age_max_ns: i64,
}

impl Bin {
    fn empty(index: u64) -> Self {
        Self {
            index,
            count: 0,
            steps: 0,
            e_fric_max_j: [0.0; MAX_JOINTS],
            rho_min: [f64::INFINITY; MAX_JOINTS],
            err_abs_max_rad: [0.0; MAX_JOINTS],
            residual_abs_max_nm: [0.0; MAX_JOINTS],
            wake_max_ns: 0,
            compute_max_ns: 0,
            age_max_ns: 0,
        }
    }

    fn add(&mut self, t: &Telemetry) {
        if self.count == 0 {
            self.wake_max_ns = t.wake_latency_ns;
            self.compute_max_ns = t.compute_ns;
            self.age_max_ns = t.sample_age_ns;
        }
        self.count = self.count.saturating_add(1);
        if t.flags & TELEMETRY_NO_STEP == 0 {
            self.steps = self.steps.saturating_add(1);
            for i in 0..MAX_JOINTS {
                // f64::max and min ignore a NaN from the wire.
                self.e_fric_max_j[i] = self.e_fric_max_j[i].max(t.e_fric[i]);
                self.rho_min[i] = self.rho_min[i].min(t.rho[i]);
                self.err_abs_max_rad[i] = self.err_abs_max_rad[i].max(t.q_err[i].abs());
                self.residual_abs_max_nm[i] =
                    self.residual_abs_max_nm[i].max(t.tau_residual[i].abs());
            }
        }
        self.wake_max_ns = self.wake_max_ns.max(t.wake_latency_ns);
        self.compute_max_ns = self.compute_max_ns.max(t.compute_ns);
        self.age_max_ns = self.age_max_ns.max(t.sample_age_ns);
    }
}

/// One joint: the newest friction values, and the extremes over the statistics window of the
/// cycles that ran the controller (the newest values when none did in the window).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointRow {
    /// Observer friction estimate, motor coordinates [Nm].
    pub tau_f_hat_nm: f64,
    /// Model friction, motor coordinates [Nm].
    pub tau_f_model_nm: f64,
    /// Largest friction energy E_fric over the window [J].
    pub e_fric_j: f64,
    /// Energy threshold [J], from `LoopStats`.
    pub threshold_j: Option<f64>,
    /// Smallest compensation scale rho over the window, 0..1.
    pub rho: f64,
    /// Largest |q_d - q| over the window [mdeg].
    pub err_mdeg: f64,
    /// Largest model residual |tau - tau_d| over the window: a wrong model or an unannounced
    /// payload [Nm].
    pub residual_nm: f64,
    /// The newest external torque estimate tau_ext_hat of the link side [Nm].
    pub tau_ext_nm: f64,
    /// Its contact flag (above the contact threshold) in the newest telemetry.
    pub contact: bool,
    /// Its collision flag (above the collision threshold) in the newest telemetry.
    pub collision: bool,
    /// The motor's identified Coulomb friction over its calibrated value in the newest
    /// `LoopStats` [-], `None` before one or when not calibrated.
    pub f_c_ratio: Option<f64>,
    /// The motor's friction drift bit (f_c or f_v beyond the alert) in the newest `LoopStats`.
    pub friction_drift: bool,
}

/// Link to the daemon as the screen shows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Link {
    /// LoopStats arrive.
    Live,
    /// No running daemon; `last_seen_ago_ns`: age of the newest LoopStats ever received.
    Waiting {
        /// Time since the newest LoopStats' stamp [ns].
        last_seen_ago_ns: Option<u64>,
    },
}

/// The view model of `frictionmon live` (and of the plain status line).
#[derive(Debug, Clone)]
pub struct Model {
    robot: String,
    window_ns: u64,
    now_ns: u64,
    liveness: Liveness,
    restarts: u64,
    stats: Option<Box<LoopStats>>,
    snapshots: VecDeque<Box<LoopStats>>,
    telemetry: Option<Telemetry>,
    telemetry_received: u64,
    stats_received: u64,
    bins: VecDeque<Bin>,
    friction: Trend,
}

impl Model {
    /// An empty model for `robot` with the default window.
    pub fn new(robot: &str) -> Self {
        Self::with_window(robot, DEFAULT_WINDOW_NS)
    }

    /// An empty model with a statistics window of `window_ns` [ns].
    pub fn with_window(robot: &str, window_ns: u64) -> Self {
        Self {
            robot: robot.to_string(),
            window_ns: window_ns.max(1),
            now_ns: 0,
            liveness: Liveness::default(),
            restarts: 0,
            stats: None,
            snapshots: VecDeque::new(),
            telemetry: None,
            telemetry_received: 0,
            stats_received: 0,
            bins: VecDeque::new(),
            friction: Trend::default(),
        }
    }

    /// Robot name.
    pub fn robot(&self) -> &str {
        &self.robot
    }

    /// Window length asked for [ns].
    pub fn window_ns(&self) -> u64 {
        self.window_ns
    }

    /// The time of the last fold or tick [ns].
    pub fn now_ns(&self) -> u64 {
        self.now_ns
    }

    /// Advances the model's clock (receive time) to `now_ns`.
    pub fn tick(&mut self, now_ns: u64) {
        self.now_ns = self.now_ns.max(now_ns);
    }

    /// Folds a `LoopStats` received at `now_ns`.
    pub fn on_stats(&mut self, s: &LoopStats, now_ns: u64) {
        self.tick(now_ns);
        self.stats_received += 1;
        self.liveness.observe(s, now_ns);
        if let Some(prev) = &self.stats {
            if is_new_run(prev, s) {
                self.restarts += 1;
                self.snapshots.clear();
                self.telemetry = None;
                self.friction.clear();
            }
        }
        self.friction.push(s);
        let spacing = self.window_ns / 100;
        let push = self
            .snapshots
            .back()
            .is_none_or(|b| s.stamp_ns.saturating_sub(b.stamp_ns) >= spacing);
        if push {
            self.snapshots.push_back(Box::new(*s));
        }
        // Keep the front as the newest snapshot at or before the window start.
        let start = s.stamp_ns.saturating_sub(self.window_ns);
        while self.snapshots.len() > 2 && self.snapshots[1].stamp_ns <= start {
            self.snapshots.pop_front();
        }
        match &mut self.stats {
            Some(b) => **b = *s,
            None => self.stats = Some(Box::new(*s)),
        }
    }

    /// Folds one `Telemetry`.
    pub fn on_telemetry(&mut self, t: &Telemetry) {
        self.telemetry_received += 1;
        self.telemetry = Some(*t);
        let index = t.stamp_ns / BIN_NS;
        match self.bins.back().map(|b| b.index) {
            Some(last) if index <= last => {}
            Some(last) if index - last <= MAX_BINS as u64 => {
                for i in last + 1..=index {
                    self.bins.push_back(Bin::empty(i));
                }
            }
            _ => {
                self.bins.clear();
                self.bins.push_back(Bin::empty(index));
            }
        }
        while self.bins.len() > MAX_BINS {
            self.bins.pop_front();
        }
        if let Some(b) = self.bins.back_mut() {
            b.add(t);
        }
    }

    /// Whether a daemon is running (see [`Liveness`]).
    pub fn alive(&self) -> bool {
        self.liveness.alive(self.now_ns)
    }

    /// What the screen shows: live data, or the waiting screen.
    pub fn link(&self) -> Link {
        if self.alive() {
            Link::Live
        } else {
            Link::Waiting {
                last_seen_ago_ns: self
                    .stats
                    .as_ref()
                    .map(|s| self.now_ns.saturating_sub(s.stamp_ns)),
            }
        }
    }

    /// Daemon restarts seen.
    pub fn restarts(&self) -> u64 {
        self.restarts
    }

    /// Telemetry messages received.
    pub fn telemetry_received(&self) -> u64 {
        self.telemetry_received
    }

    /// LoopStats received.
    pub fn stats_received(&self) -> u64 {
        self.stats_received
    }

    /// The newest `LoopStats`.
    pub fn stats(&self) -> Option<&LoopStats> {
        self.stats.as_deref()
    }

    /// The newest `Telemetry`.
    pub fn telemetry(&self) -> Option<&Telemetry> {
        self.telemetry.as_ref()
    }

    /// Daemon state code: the newest telemetry's (per cycle), else the newest LoopStats'.
    pub fn state(&self) -> Option<u32> {
        self.telemetry
            .map(|t| t.state)
            .or(self.stats.as_ref().map(|s| s.state))
    }

    /// Loop uptime [ns] at the newest LoopStats.
    pub fn uptime_ns(&self) -> Option<u64> {
        self.stats
            .as_ref()
            .map(|s| s.stamp_ns.saturating_sub(s.start_ns))
    }

    /// Nominal loop rate [Hz] from `period_ns`.
    pub fn nominal_rate_hz(&self) -> Option<f64> {
        self.stats
            .as_ref()
            .filter(|s| s.period_ns > 0)
            .map(|s| 1e9 / s.period_ns as f64)
    }

    /// The statistics window. Its maxima are the exact ones of the telemetry received over the
    /// window when that reaches the histogram's highest bucket (it does unless the monitor lost
    /// telemetry), else the histogram's (to bucket resolution).
    pub fn window(&self) -> Option<Window> {
        let newest = self.stats.as_deref()?;
        let mut w = window_between(newest, self.window_base());
        if let Some((wake, compute, age)) = self.telemetry_maxima(w.span_ns) {
            let set = |d: &mut Dist, v: i64| {
                let v = v.max(0) as u64;
                if d.count > 0 && d.max_floor_ns.is_some_and(|floor| v >= floor) {
                    d.max_ns = Some(v);
                }
            };
            set(&mut w.wake, wake);
            set(&mut w.compute, compute);
            set(&mut w.sample_age, age);
        }
        Some(w)
    }

    /// The snapshot the window starts at; `None`: the window starts at the loop start.
    pub fn window_base(&self) -> Option<&LoopStats> {
        let newest = self.stats.as_deref()?;
        self.snapshots
            .front()
            .map(|b| &**b)
            .filter(|b| b.stamp_ns < newest.stamp_ns)
    }

    /// The bins of the last `span_ns` (by the newest bin), newest first.
    fn recent_bins(&self, span_ns: u64) -> impl Iterator<Item = &Bin> {
        let first = self
            .bins
            .back()
            .map_or(0, |b| b.index.saturating_sub(span_ns / BIN_NS));
        self.bins.iter().rev().take_while(move |b| b.index >= first)
    }

    /// Largest (wake, compute, age) [ns] over the bins of the last `span_ns`, if any telemetry.
    fn telemetry_maxima(&self, span_ns: u64) -> Option<(i64, i64, i64)> {
        self.recent_bins(span_ns)
            .filter(|b| b.count > 0)
            .map(|b| (b.wake_max_ns, b.compute_max_ns, b.age_max_ns))
            .reduce(|a, b| (a.0.max(b.0), a.1.max(b.1), a.2.max(b.2)))
    }

    /// Telemetry messages per second over the last second of complete bins.
    pub fn telemetry_rate_hz(&self) -> Option<f64> {
        let n = self.bins.len();
        if n < 2 {
            return None;
        }
        let per_s = (1_000_000_000 / BIN_NS) as usize;
        let complete = &self.bins.range(n.saturating_sub(1 + per_s)..n - 1);
        let (count, bins) = complete
            .clone()
            .fold((0u64, 0u64), |(c, k), b| (c + u64::from(b.count), k + 1));
        Some(count as f64 * 1e9 / (bins * BIN_NS) as f64)
    }

    /// Active joints: the newest telemetry's `n_joints` (at most `MAX_JOINTS`).
    pub fn n_joints(&self) -> usize {
        self.telemetry
            .map(|t| t.n_joints)
            .or(self.stats.as_ref().map(|s| s.n_joints))
            .map_or(0, |n| (n as usize).min(MAX_JOINTS))
    }

    /// Per joint rows (see [`JointRow`]).
    pub fn joints(&self) -> Vec<JointRow> {
        let Some(t) = &self.telemetry else {
            return Vec::new();
        };
        let newest = (
            t.e_fric,
            t.rho,
            t.q_err.map(f64::abs),
            t.tau_residual.map(f64::abs),
        );
        let [e_fric, rho, err, residual] = self
            .step_extremes()
            .unwrap_or([newest.0, newest.1, newest.2, newest.3]);
        (0..self.n_joints())
            .map(|i| JointRow {
                tau_f_hat_nm: t.tau_f_hat[i],
                tau_f_model_nm: t.tau_f_model[i],
                e_fric_j: e_fric[i],
                threshold_j: self.stats.as_ref().map(|s| s.e_fric_threshold[i]),
                rho: rho[i],
                err_mdeg: err[i] * MDEG_PER_RAD,
                residual_nm: residual[i],
                tau_ext_nm: t.tau_ext_hat[i],
                contact: t.contact & (1 << i) != 0,
                collision: t.collision & (1 << i) != 0,
                f_c_ratio: self.stats.as_ref().and_then(|s| f_c_ratios(s)[i]),
                friction_drift: self
                    .stats
                    .as_ref()
                    .is_some_and(|s| s.friction_drift & (1 << i) != 0),
            })
            .collect()
    }

    /// Per joint (largest E_fric, smallest rho, largest |q_err|, largest |tau_residual|) over
    /// the bins of the statistics window, cycles that ran the controller only; `None` when none
    /// did.
    fn step_extremes(&self) -> Option<[[f64; MAX_JOINTS]; 4]> {
        let zip = |a: [f64; MAX_JOINTS], b: [f64; MAX_JOINTS], f: fn(f64, f64) -> f64| {
            core::array::from_fn(|i| f(a[i], b[i]))
        };
        self.recent_bins(self.window_ns)
            .filter(|b| b.steps > 0)
            .map(|b| {
                [
                    b.e_fric_max_j,
                    b.rho_min,
                    b.err_abs_max_rad,
                    b.residual_abs_max_nm,
                ]
            })
            .reduce(|a, b| {
                [
                    zip(a[0], b[0], f64::max),
                    zip(a[1], b[1], f64::min),
                    zip(a[2], b[2], f64::max),
                    zip(a[3], b[3], f64::max),
                ]
            })
    }

    /// Largest friction energy per bin of joint `j` [J], the last `n` bins, oldest first.
    pub fn energy_series(&self, j: usize, n: usize) -> Vec<f64> {
        self.series(n, |b| b.e_fric_max_j.get(j).copied().unwrap_or(0.0))
    }

    /// Largest |position error| per bin of joint `j` [mdeg], the last `n` bins, oldest first.
    pub fn error_series(&self, j: usize, n: usize) -> Vec<f64> {
        self.series(n, |b| {
            b.err_abs_max_rad.get(j).copied().unwrap_or(0.0) * MDEG_PER_RAD
        })
    }

    /// `f_c_hat / f_c_calibrated` of motor `j` over the last 30 s of `LoopStats` in `n` bins,
    /// oldest first ([`Trend::bins`]).
    pub fn friction_trend(&self, j: usize, n: usize) -> Vec<Option<f64>> {
        self.friction.bins(j, n)
    }

    fn series(&self, n: usize, f: impl Fn(&Bin) -> f64) -> Vec<f64> {
        let skip = self.bins.len().saturating_sub(n);
        self.bins.iter().skip(skip).map(f).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use frictiond_contract::histogram::record;

    const S: u64 = 1_000_000_000;

    fn stats(seq: u64, stamp_ns: u64, cycles: u64, latencies: &[i64]) -> LoopStats {
        let mut s = LoopStats::zeroed();
        s.seq = seq;
        s.stamp_ns = stamp_ns;
        s.start_ns = 100 * S;
        s.period_ns = 333_333;
        s.cycles = cycles;
        s.n_joints = 7;
        for &l in latencies {
            record(&mut s.wake_latency, l);
        }
        s
    }

    #[test]
    fn history_of_a_dead_daemon_is_not_life_but_a_new_seq_is() {
        let mut l = Liveness::default();
        let old = stats(5, 100 * S, 10, &[]);
        assert!(!l.observe(&old, 200 * S), "stale stamp, first seen");
        assert!(!l.alive(200 * S));
        assert!(!l.observe(&old, 200 * S + 1), "same seq again");
        let mut next = old;
        next.seq = 6;
        assert!(l.observe(&next, 200 * S + 2), "a new publication");
        assert!(l.alive(201 * S));
        assert!(!l.alive(202 * S), "1 s without evidence");
        let mut fresh = next;
        fresh.stamp_ns = 300 * S;
        let mut l2 = Liveness::default();
        assert!(l2.observe(&fresh, 300 * S + 900_000_000));
    }

    #[test]
    fn window_percentiles_come_from_the_difference_of_two_snapshots() {
        let mut m = Model::with_window("r", 2 * S);
        // 1000 values of 1 us before the window, then 1000 of 10 us and 10 of 500 us in it.
        let early: Vec<i64> = vec![1_000; 1000];
        let s1 = stats(1, 101 * S, 1000, &early);
        m.on_stats(&s1, 101 * S);
        let w = m.window().unwrap();
        assert!(w.since_start);
        assert_eq!(w.span_ns, S);
        let mut all = early.clone();
        all.extend(std::iter::repeat_n(10_000, 1000));
        all.extend(std::iter::repeat_n(500_000, 10));
        let s2 = stats(2, 103 * S, 2010, &all);
        m.on_stats(&s2, 103 * S);
        let w = m.window().unwrap();
        assert!(!w.since_start);
        assert_eq!(w.span_ns, 2 * S);
        assert_eq!(w.cycles(), 1010);
        assert_eq!(w.wake.count, 1010);
        let p50 = w.wake.p50_ns.unwrap() as f64;
        assert!((p50 - 10_000.0).abs() < 320.0, "p50 {p50}");
        let p999 = w.wake.p999_ns.unwrap() as f64;
        assert!((p999 - 500_000.0).abs() < 16_000.0, "p99.9 {p999}");
        assert_eq!(
            w.wake.max_ns,
            Some(500_000),
            "clamped to the cumulative max"
        );
        assert!((w.rate_hz().unwrap() - 505.0).abs() < 1e-9);
    }

    #[test]
    fn the_window_slides_and_a_restart_resets_it() {
        let mut m = Model::with_window("r", 2 * S);
        for k in 0..10u64 {
            m.on_stats(
                &stats(k + 1, 101 * S + k * S, 1000 * k, &[]),
                101 * S + k * S,
            );
        }
        let w = m.window().unwrap();
        assert_eq!(
            w.span_ns,
            2 * S,
            "base is the snapshot 2 s before the newest"
        );
        assert_eq!(w.cycles(), 2000);
        let mut r = stats(1, 111 * S, 10, &[]);
        r.start_ns = 110 * S;
        m.on_stats(&r, 111 * S);
        assert_eq!(m.restarts(), 1);
        let w = m.window().unwrap();
        assert!(w.since_start);
        assert_eq!(w.cycles(), 10);
    }

    fn tel(stamp_ns: u64, e: f64, err: f64, wake: i64) -> Telemetry {
        let mut t = Telemetry::zeroed();
        t.n_joints = 7;
        t.stamp_ns = stamp_ns;
        t.e_fric = [e; 7];
        t.q_err = [err; 7];
        t.wake_latency_ns = wake;
        t
    }

    #[test]
    fn bins_keep_the_largest_values_and_fill_gaps() {
        let mut m = Model::new("r");
        m.on_telemetry(&tel(10 * S, 0.001, -0.002, 5_000));
        m.on_telemetry(&tel(10 * S + 50_000_000, 0.003, 0.001, 7_000));
        m.on_telemetry(&tel(10 * S + 350_000_000, 0.002, f64::NAN, 1_000));
        let e = m.energy_series(0, 10);
        assert_eq!(e, [0.003, 0.0, 0.0, 0.002]);
        let err = m.error_series(0, 2);
        assert_eq!(err.len(), 2);
        assert_eq!(err[1], 0.0, "NaN ignored");
        assert!((m.error_series(0, 4)[0] - 0.002 * MDEG_PER_RAD).abs() < 1e-9);
        assert_eq!(m.telemetry_received(), 3);
        let (wake, _, _) = m.telemetry_maxima(S).unwrap();
        assert_eq!(wake, 7_000);
    }

    #[test]
    fn bins_are_bounded() {
        let mut m = Model::new("r");
        for k in 0..(MAX_BINS as u64 + 50) {
            m.on_telemetry(&tel(k * BIN_NS, 0.0, 0.0, 0));
        }
        assert_eq!(m.energy_series(0, usize::MAX).len(), MAX_BINS);
        m.on_telemetry(&tel(100_000 * S, 0.0, 0.0, 0));
        assert_eq!(
            m.energy_series(0, usize::MAX).len(),
            1,
            "a long gap restarts"
        );
    }

    #[test]
    fn telemetry_rate_counts_complete_bins() {
        let mut m = Model::new("r");
        for k in 0..3300u64 {
            m.on_telemetry(&tel(10 * S + k * 333_333, 0.0, 0.0, 0));
        }
        let r = m.telemetry_rate_hz().unwrap();
        assert!((r - 3000.0).abs() < 10.0, "{r}");
    }

    #[test]
    fn joints_use_telemetry_and_the_threshold_of_loop_stats() {
        let mut m = Model::new("r");
        let mut s = stats(1, 101 * S, 0, &[]);
        s.e_fric_threshold = [0.01; 7];
        m.on_stats(&s, 101 * S);
        let mut t = tel(101 * S, 0.004, 1e-5, 0);
        t.n_joints = 3;
        t.rho[1] = 0.5;
        m.on_telemetry(&t);
        let j = m.joints();
        assert_eq!(j.len(), 3);
        assert_eq!(j[1].rho, 0.5);
        assert_eq!(j[2].threshold_j, Some(0.01));
        assert!((j[0].err_mdeg - 1e-5 * MDEG_PER_RAD).abs() < 1e-12);
        let mut bad = t;
        bad.n_joints = 1000;
        m.on_telemetry(&bad);
        assert_eq!(
            m.joints().len(),
            MAX_JOINTS,
            "n_joints from the wire is clamped"
        );
    }

    #[test]
    fn joints_show_window_extremes_of_the_cycles_that_ran_the_controller() {
        let mut m = Model::new("r");
        let mut stepped = tel(10 * S, 0.004, 2e-5, 0);
        stepped.rho = [1.0; 7];
        stepped.rho[3] = 0.25;
        m.on_telemetry(&stepped);
        let mut later = tel(11 * S, 0.001, -1e-5, 0);
        later.rho = [1.0; 7];
        m.on_telemetry(&later);
        // Cycles without a step: zeros (outside ACTIVE) or repeats must not read as "rho 0".
        let mut idle = tel(12 * S, 0.0, 0.0, 0);
        idle.flags = TELEMETRY_NO_STEP;
        m.on_telemetry(&idle);
        let j = m.joints();
        assert_eq!(j[0].e_fric_j, 0.004, "largest in the window");
        assert_eq!(j[3].rho, 0.25, "smallest in the window");
        assert_eq!(j[0].rho, 1.0, "the unstepped cycle's 0 does not count");
        assert!((j[0].err_mdeg - 2e-5 * MDEG_PER_RAD).abs() < 1e-12);
        // Past the window only unstepped cycles remain: the newest values show.
        let mut idle = tel(31 * S, 0.0, 0.0, 0);
        idle.flags = TELEMETRY_NO_STEP;
        idle.rho[3] = 0.75;
        m.on_telemetry(&idle);
        assert_eq!(m.joints()[3].rho, 0.75);
    }

    #[test]
    fn joints_carry_the_identified_friction_and_a_restart_forgets_its_trend() {
        let mut m = Model::new("r");
        let mut s = stats(1, 101 * S, 0, &[]);
        s.f_c_calibrated = [2.0; 7];
        s.f_c_calibrated[6] = 0.0;
        s.f_c_hat = [2.0; 7];
        s.f_c_hat[1] = 2.5;
        s.friction_drift = 1 << 1;
        m.on_stats(&s, 101 * S);
        m.on_telemetry(&tel(101 * S, 0.0, 0.0, 0));
        let j = m.joints();
        assert_eq!(j[1].f_c_ratio, Some(1.25));
        assert_eq!(j[6].f_c_ratio, None, "not calibrated");
        assert!(j[1].friction_drift && !j[0].friction_drift);
        assert_eq!(m.friction_trend(1, 3), [None, None, Some(1.25)]);
        // A restart 10 s later, as calibrated: the old run's 1.25x is not averaged in.
        let mut r = s;
        (r.seq, r.stamp_ns, r.start_ns) = (1, 111 * S, 110 * S);
        r.f_c_hat = [2.0; 7];
        m.on_stats(&r, 111 * S);
        assert_eq!(m.friction_trend(1, 3), [None, None, Some(1.0)]);
    }

    #[test]
    fn link_reports_waiting_with_the_age_of_the_last_stats() {
        let mut m = Model::new("r");
        assert_eq!(
            m.link(),
            Link::Waiting {
                last_seen_ago_ns: None
            }
        );
        m.on_stats(&stats(1, 101 * S, 0, &[]), 101 * S);
        assert_eq!(m.link(), Link::Live);
        m.tick(104 * S);
        assert_eq!(
            m.link(),
            Link::Waiting {
                last_seen_ago_ns: Some(3 * S)
            }
        );
    }
}
