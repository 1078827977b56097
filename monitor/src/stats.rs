//! `frictionmon stats`: one summary of the daemon's loop over a window, from the first and the
//! last `LoopStats` received (both cumulative, so the window is their difference), as text or
//! as stable JSON.
//!
//! The JSON (schema `frictionmon.stats/2`) is documented field by field in `monitor/README.md`
//! ("stats --json"); a test checks that every documented key is emitted and nothing else.
//! Fields are only ever added under a new schema version; durations are integer nanoseconds
//! (`_ns`), rates Hz, energies J; a value that cannot be computed (an empty window) is `null`.
//!
//! ```
//! use frictiond_contract::LoopStats;
//! use frictionmon::stats::summarize;
//! let mut a = LoopStats::zeroed();
//! a.seq = 1; a.stamp_ns = 2_000_000_000; a.start_ns = 1_000_000_000; a.cycles = 3000;
//! let mut b = a;
//! b.seq = 101; b.stamp_ns = 7_000_000_000; b.cycles = 18_000; b.overruns = 2;
//! let s = summarize("sim", &a, &b, 0, true);
//! assert_eq!(s.window.duration_s, 5.0);
//! assert_eq!(s.window_counts.get("cycles"), 15_000);
//! assert_eq!(s.totals.get("overruns"), 2);
//! assert!(frictionmon::stats::to_json(&s).contains("\"schema\": \"frictionmon.stats/2\""));
//! ```

use std::collections::BTreeMap;
use std::fmt::Write as _;

use frictiond_contract::histogram::mean_ns;
use frictiond_contract::{Histogram, LoopStats, MAX_JOINTS};
use serde::Serialize;

use crate::friction::{drift_motors, fmt_ratio, ratio};
use crate::model::{self, window_between, Dist};
use crate::names::{
    compensation_name, degraded_reasons, fmt_opt_ns, fmt_uptime, pacing_name, policy_name,
    reaction_name, state_name, timing_name,
};

/// Schema identifier of the JSON output.
pub const SCHEMA: &str = "frictionmon.stats/2";

/// The whole summary; serialises to the documented JSON.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Always [`SCHEMA`].
    pub schema: &'static str,
    /// Robot name.
    pub robot: String,
    /// False when the daemon stopped publishing (or the run was interrupted) before the end.
    pub complete: bool,
    /// The window.
    pub window: WindowInfo,
    /// The daemon, as of the last snapshot.
    pub daemon: DaemonInfo,
    /// Real-time status, as of the last snapshot.
    pub rt: RtInfo,
    /// Cumulative counters of the last snapshot (since the loop started).
    pub totals: Counters,
    /// Counters of the window (last minus first snapshot).
    pub window_counts: Counters,
    /// Wake latency over the window.
    pub wake_latency: Metric,
    /// Compute time over the window.
    pub compute: Metric,
    /// Sample age over the window.
    pub sample_age: Metric,
    /// Energy threshold per active motor [J].
    pub e_fric_threshold_j: Vec<f64>,
    /// The energy monitor's events.
    pub energy: EnergyInfo,
    /// The payload on the tip in force, as of the last snapshot.
    pub load: LoadInfo,
    /// The link side, as of the last snapshot (its counters are in `totals`).
    pub collision: CollisionInfo,
    /// The online friction identification, as of the last snapshot.
    pub friction: FrictionInfo,
}

/// The energy monitor's events (`LoopStats.energy_trips`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnergyInfo {
    /// Times a motor's energy monitor tripped, since the loop started.
    pub trips: u64,
}

/// The online friction identification per active motor against the calibration
/// (`LoopStats.f_c_hat`, ..., `friction_drift`; [`crate::friction`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrictionInfo {
    /// Identified Coulomb friction f_c [Nm].
    pub f_c_hat_nm: Vec<f64>,
    /// Its standard error [Nm].
    pub f_c_sd_nm: Vec<f64>,
    /// Calibrated Coulomb friction (`robot.f_c`) [Nm].
    pub f_c_calibrated_nm: Vec<f64>,
    /// `f_c_hat / f_c_calibrated` [-], null when not calibrated (0).
    pub f_c_ratio: Vec<Option<f64>>,
    /// Identified viscous friction f_v [Nm s/rad].
    pub f_v_hat_nm_s_per_rad: Vec<f64>,
    /// Its standard error [Nm s/rad].
    pub f_v_sd_nm_s_per_rad: Vec<f64>,
    /// Calibrated viscous friction (`robot.f_v`) [Nm s/rad].
    pub f_v_calibrated_nm_s_per_rad: Vec<f64>,
    /// `f_v_hat / f_v_calibrated` [-], null when not calibrated (0).
    pub f_v_ratio: Vec<Option<f64>>,
    /// The motors (1-based) whose identified friction is beyond the alert.
    pub drift_motors: Vec<u32>,
    /// The alert's fraction of the calibrated value (`identification.drift_alert`) [-].
    pub drift_alert_fraction: f64,
    /// Drift alerts since the loop started.
    pub drift_alerts: u64,
}

/// The link side (`LoopStats`: thresholds, the largest estimate, the reaction).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CollisionInfo {
    /// `none`, `stop`, `gravity`, `reflex`, `recovering` (or `?N`).
    pub reaction: String,
    /// The link of the last contact (1-based), 0 before any.
    pub contact_link: u32,
    /// Contact threshold per active joint [Nm].
    pub contact_threshold_nm: Vec<f64>,
    /// Collision threshold per active joint [Nm].
    pub collision_threshold_nm: Vec<f64>,
    /// Largest |tau_ext_hat| per active joint since the loop started [Nm].
    pub tau_ext_peak_nm: Vec<f64>,
}

/// The payload on the tip (`LoopStats.load_*`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoadInfo {
    /// `seq` of the `frictiond::Load` in force, 0 for the configuration's `robot.payload`.
    pub seq: u64,
    /// How far it is blended in, 0 to 1.
    pub blend: f64,
    /// Mass [kg].
    pub mass_kg: f64,
    /// Centre of mass in the tip frame [m].
    pub com_m: [f64; 3],
    /// Inertia about it, Ixx, Iyy, Izz, Ixy, Ixz, Iyz [kg m^2].
    pub inertia_kg_m2: [f64; 6],
}

/// What the window covers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WindowInfo {
    /// Stamp of the first snapshot [ns, CLOCK_MONOTONIC].
    pub start_ns: u64,
    /// Stamp of the last snapshot [ns].
    pub end_ns: u64,
    /// `end_ns - start_ns` [s].
    pub duration_s: f64,
    /// `seq` of the first snapshot.
    pub first_seq: u64,
    /// `seq` of the last snapshot.
    pub last_seq: u64,
    /// Daemon restarts seen during the window (the window then starts at the restart).
    pub restarts: u64,
}

/// The daemon.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DaemonInfo {
    /// `INIT`, `ACTIVE`, `FAULT` (or `?N`).
    pub state: String,
    /// `none`, `model`, `observer`, `hybrid` (or `?N`).
    pub compensation: String,
    /// `period`, `sample`, `lockstep`.
    pub timing: String,
    /// `free` or `locked` (period mode's phase lock) at the last snapshot.
    pub pacing: String,
    /// Control period [ns].
    pub period_ns: u64,
    /// `1e9 / period_ns` [Hz], null when the period is 0.
    pub rate_hz_nominal: Option<f64>,
    /// Cycles per second over the window [Hz], null for an empty window.
    pub rate_hz_measured: Option<f64>,
    /// Loop start [ns].
    pub start_ns: u64,
    /// Loop uptime at the last snapshot [s].
    pub uptime_s: f64,
    /// Active joints.
    pub n_joints: u32,
}

/// Real-time status.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RtInfo {
    /// Pinned CPU, null when not pinned.
    pub cpu: Option<i32>,
    /// `SCHED_FIFO` or `SCHED_OTHER`.
    pub policy: String,
    /// Priority obtained.
    pub priority: i32,
    /// mlockall succeeded.
    pub memory_locked: bool,
    /// PM QoS CPU latency target held on /dev/cpu_dma_latency [us], null when not held.
    pub dma_latency_us: Option<i32>,
    /// True when any degraded bit is set.
    pub degraded: bool,
    /// The raw `rt_degraded` bits.
    pub degraded_bits: u32,
    /// `no_mlock`, `not_pinned`, `no_fifo` (`bitN` for unknown bits).
    pub degraded_reasons: Vec<String>,
}

/// Loop counters: every counter of the contract's `LoopStats` table under its name, in table
/// order; an array counter (`rejected`) as an object by entry name plus `<name>_total`.
#[derive(Debug, Clone, PartialEq)]
pub struct Counters(pub model::Counters);

impl Counters {
    /// The total of the counter named `name` (0 for a name the contract does not have).
    pub fn get(&self, name: &str) -> u64 {
        self.0.get(name)
    }
}

impl Serialize for Counters {
    fn serialize<S: serde::Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = ser.serialize_map(None)?;
        for c in &self.0 .0 {
            if c.field.len == 0 {
                m.serialize_entry(c.field.name, &c.total())?;
                continue;
            }
            let by_name: BTreeMap<String, u64> = c
                .values
                .iter()
                .enumerate()
                .map(|(i, v)| (c.field.entry_name(i).into_owned(), *v))
                .collect();
            m.serialize_entry(c.field.name, &by_name)?;
            m.serialize_entry(&format!("{}_total", c.field.name), &c.total())?;
        }
        m.end()
    }
}

/// One measured duration over the window.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metric {
    /// Values in the window.
    pub count: u64,
    /// Mean [ns].
    pub mean_ns: Option<f64>,
    /// Median [ns], bucket midpoint (within 3.2 %).
    pub p50_ns: Option<u64>,
    /// 99th percentile [ns].
    pub p99_ns: Option<u64>,
    /// 99.9th percentile [ns].
    pub p999_ns: Option<u64>,
    /// Largest value in the window [ns], to bucket resolution.
    pub max_ns: Option<u64>,
    /// Since the loop started.
    pub since_start: SinceStart,
}

/// Since-start extremes, exact.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SinceStart {
    /// Values since start.
    pub count: u64,
    /// Smallest [ns], null when empty.
    pub min_ns: Option<i64>,
    /// Largest [ns], null when empty.
    pub max_ns: Option<i64>,
    /// Mean [ns], null when empty.
    pub mean_ns: Option<f64>,
}

fn metric(d: &Dist, cumulative: &Histogram) -> Metric {
    let nonempty = cumulative.count > 0;
    Metric {
        count: d.count,
        mean_ns: d.mean_ns,
        p50_ns: d.p50_ns,
        p99_ns: d.p99_ns,
        p999_ns: d.p999_ns,
        max_ns: d.max_ns,
        since_start: SinceStart {
            count: cumulative.count,
            min_ns: nonempty.then_some(cumulative.min_ns),
            max_ns: nonempty.then_some(cumulative.max_ns),
            mean_ns: mean_ns(cumulative),
        },
    }
}

/// The summary of the window from `first` to `last` (same daemon run), `restarts` seen on the
/// way; `complete` false when the window ended early.
pub fn summarize(
    robot: &str,
    first: &LoopStats,
    last: &LoopStats,
    restarts: u64,
    complete: bool,
) -> Summary {
    let w = window_between(last, Some(first));
    let n = (last.n_joints as usize).min(MAX_JOINTS);
    Summary {
        schema: SCHEMA,
        robot: robot.to_string(),
        complete,
        window: WindowInfo {
            start_ns: first.stamp_ns,
            end_ns: last.stamp_ns,
            duration_s: w.span_ns as f64 / 1e9,
            first_seq: first.seq,
            last_seq: last.seq,
            restarts,
        },
        daemon: DaemonInfo {
            state: state_name(last.state).into_owned(),
            compensation: compensation_name(last.compensation).into_owned(),
            timing: timing_name(last.timing).into_owned(),
            pacing: pacing_name(last.pacing).into_owned(),
            period_ns: last.period_ns,
            rate_hz_nominal: (last.period_ns > 0).then(|| 1e9 / last.period_ns as f64),
            rate_hz_measured: w.rate_hz(),
            start_ns: last.start_ns,
            uptime_s: last.stamp_ns.saturating_sub(last.start_ns) as f64 / 1e9,
            n_joints: last.n_joints,
        },
        rt: RtInfo {
            cpu: (last.rt_cpu >= 0).then_some(last.rt_cpu),
            policy: policy_name(last.rt_policy).into_owned(),
            priority: last.rt_priority,
            memory_locked: last.rt_memory_locked == 1,
            dma_latency_us: (last.rt_dma_latency_us >= 0).then_some(last.rt_dma_latency_us),
            degraded: last.rt_degraded != 0,
            degraded_bits: last.rt_degraded,
            degraded_reasons: degraded_reasons(last.rt_degraded)
                .into_iter()
                .map(|c| c.into_owned())
                .collect(),
        },
        totals: Counters(window_between(last, None).counts),
        window_counts: Counters(w.counts.clone()),
        wake_latency: metric(&w.wake, &last.wake_latency),
        compute: metric(&w.compute, &last.compute),
        sample_age: metric(&w.sample_age, &last.sample_age),
        e_fric_threshold_j: last.e_fric_threshold[..n].to_vec(),
        energy: EnergyInfo {
            trips: last.energy_trips,
        },
        load: LoadInfo {
            seq: last.load_seq,
            blend: last.load_blend,
            mass_kg: last.load_mass,
            com_m: last.load_com,
            inertia_kg_m2: last.load_inertia,
        },
        collision: CollisionInfo {
            reaction: reaction_name(last.reaction).into_owned(),
            contact_link: last.contact_link,
            contact_threshold_nm: last.contact_threshold[..n].to_vec(),
            collision_threshold_nm: last.collision_threshold[..n].to_vec(),
            tau_ext_peak_nm: last.tau_ext_peak[..n].to_vec(),
        },
        friction: friction_info(last, n),
    }
}

fn friction_info(s: &LoopStats, n: usize) -> FrictionInfo {
    let ratios = |hat: &[f64; MAX_JOINTS], calibrated: &[f64; MAX_JOINTS]| {
        (0..n).map(|i| ratio(hat[i], calibrated[i])).collect()
    };
    FrictionInfo {
        f_c_hat_nm: s.f_c_hat[..n].to_vec(),
        f_c_sd_nm: s.f_c_sd[..n].to_vec(),
        f_c_calibrated_nm: s.f_c_calibrated[..n].to_vec(),
        f_c_ratio: ratios(&s.f_c_hat, &s.f_c_calibrated),
        f_v_hat_nm_s_per_rad: s.f_v_hat[..n].to_vec(),
        f_v_sd_nm_s_per_rad: s.f_v_sd[..n].to_vec(),
        f_v_calibrated_nm_s_per_rad: s.f_v_calibrated[..n].to_vec(),
        f_v_ratio: ratios(&s.f_v_hat, &s.f_v_calibrated),
        drift_motors: drift_motors(s.friction_drift),
        drift_alert_fraction: s.friction_drift_fraction,
        drift_alerts: s.friction_drift_alerts,
    }
}

/// The stable JSON, pretty-printed, with a trailing newline.
pub fn to_json(s: &Summary) -> String {
    // Serialising plain structs, strings and finite-or-null numbers cannot fail.
    let mut out =
        serde_json::to_string_pretty(s).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    out.push('\n');
    out
}

/// The human-readable summary.
pub fn to_text(s: &Summary) -> String {
    let mut o = String::new();
    let d = &s.daemon;
    let _ = writeln!(
        o,
        "frictiond {}: {} compensation {} timing {}, {} joints, up {}{}",
        s.robot,
        d.state,
        d.compensation,
        d.timing,
        d.n_joints,
        fmt_uptime((d.uptime_s * 1e9) as u64),
        if s.complete {
            ""
        } else {
            " (INCOMPLETE: the daemon stopped publishing)"
        }
    );
    let _ = writeln!(
        o,
        "window {:.3} s (LoopStats seq {}..{}{}): {} cycles, {} Hz measured, {} Hz nominal",
        s.window.duration_s,
        s.window.first_seq,
        s.window.last_seq,
        if s.window.restarts > 0 {
            format!(", {} restarts", s.window.restarts)
        } else {
            String::new()
        },
        s.window_counts.get("cycles"),
        d.rate_hz_measured.map_or("-".into(), |r| format!("{r:.1}")),
        d.rate_hz_nominal.map_or("-".into(), |r| format!("{r:.1}")),
    );
    let rt = &s.rt;
    let _ = writeln!(
        o,
        "rt: cpu {}, {} priority {}, memory {}, cpu_dma_latency {}{}",
        rt.cpu.map_or("not pinned".into(), |c| c.to_string()),
        rt.policy,
        rt.priority,
        if rt.memory_locked {
            "locked"
        } else {
            "not locked"
        },
        rt.dma_latency_us
            .map_or("not held".into(), |us| format!("{us} us")),
        if rt.degraded {
            format!(" -- DEGRADED: {}", rt.degraded_reasons.join(", "))
        } else {
            String::new()
        }
    );
    let _ = writeln!(
        o,
        "{:<13}{:>10}{:>10}{:>10}{:>10}{:>10}   (window; max to bucket resolution)",
        "", "p50", "p99", "p99.9", "max", "mean"
    );
    for (name, m) in [
        ("wake latency", &s.wake_latency),
        ("compute", &s.compute),
        ("sample age", &s.sample_age),
    ] {
        let _ = writeln!(
            o,
            "{name:<13}{:>10}{:>10}{:>10}{:>10}{:>10}",
            fmt_opt_ns(m.p50_ns),
            fmt_opt_ns(m.p99_ns),
            fmt_opt_ns(m.p999_ns),
            fmt_opt_ns(m.max_ns),
            fmt_opt_ns(m.mean_ns.map(|v| v.max(0.0).round() as u64)),
        );
    }
    let f = &s.friction;
    for (name, ratios) in [("f_c", &f.f_c_ratio), ("f_v", &f.f_v_ratio)] {
        let r: Vec<String> = ratios.iter().map(|r| fmt_ratio(*r)).collect();
        let _ = writeln!(o, "friction {name} identified/calibrated  {}", r.join(" "));
    }
    let drifted: Vec<String> = f.drift_motors.iter().map(u32::to_string).collect();
    let _ = writeln!(
        o,
        "friction drift beyond {:.0} %: {} ({} alerts since start)",
        f.drift_alert_fraction * 100.0,
        match drifted.len() {
            0 => "none".to_string(),
            1 => format!("motor {}", drifted[0]),
            _ => format!("motors {}", drifted.join(", ")),
        },
        f.drift_alerts,
    );
    let _ = writeln!(o, "{:<20}{:>12}{:>12}", "counter", "window", "total");
    let (w, t) = (&s.window_counts.0 .0, &s.totals.0 .0);
    for (cw, ct) in w.iter().zip(t) {
        let _ = writeln!(o, "{:<20}{:>12}{:>12}", cw.label(), cw.total(), ct.total());
        if cw.field.len > 0 {
            for (i, (a, b)) in cw.values.iter().zip(&ct.values).enumerate() {
                let _ = writeln!(o, "  {:<18}{a:>12}{b:>12}", cw.field.entry_name(i));
            }
        }
    }
    o
}
