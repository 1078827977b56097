//! The paper's experiments with the real processes: hal-sim and frictiond over shared memory,
//! recorded from the outside (frictiond's `Telemetry` and `LoopStats`, hal-sim's `SimTruth`:
//! a [`Recording`], which is what `frictionmon record` would write, and which
//! [`Recording::plot_run`] hands to `frictionmon plot`'s renderer), and the figures of merit
//! computed from it (a [`Trace`]: `Telemetry` joined with `SimTruth` by seq). Used by the CI tests
//! (`tests/tests/experiments.rs`) and by the report generator (`src/bin/experiments.rs`,
//! `scripts/experiments.sh`), so the committed figures and the asserted ones come from the same
//! code.

use std::collections::HashMap;
use std::time::Duration;

use frictiond_contract::{LoopStats, SimTruth, Telemetry, MAX_JOINTS, STATE_ACTIVE};
use frictiond_model::config::{CompensationMode, Config, FrictionModel, TrajectoryKind};

use crate::{Proc, Recorder, TempConfig};

/// Per-joint values.
pub type J7 = [f64; MAX_JOINTS];

/// How hal-sim and frictiond are clocked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clocking {
    /// One command per sample, simulated time: deterministic and faster than real time.
    Lockstep,
    /// hal-sim on its real-time grid (a command acts one period late), frictiond in period
    /// mode, both SCHED_FIFO when allowed.
    RealTime,
}

/// An edit of the configuration.
pub type Edit = std::sync::Arc<dyn Fn(&mut Config) + Send + Sync>;

/// One run: a shipped configuration (the 3 kHz DLR arm unless [`Scenario::on`]) with edits.
#[derive(Clone)]
pub struct Scenario {
    /// Name in progress lines and file names.
    pub name: String,
    /// The shipped configuration's file name.
    pub base: &'static str,
    /// Compensation mode.
    pub compensation: CompensationMode,
    /// Clocking.
    pub clocking: Clocking,
    /// Simulated (lockstep) or wall (real time) length [s].
    pub seconds: f64,
    /// Edits of the configuration (the plant section is hal-sim's, the rest frictiond's).
    pub edit: Edit,
    /// hal-sim's scenario file (`[[force]]` and `[[fault]]` tables), if any.
    pub scenario: Option<String>,
}

impl Scenario {
    /// A scenario of `seconds` in lockstep.
    pub fn new(
        name: &str,
        compensation: CompensationMode,
        seconds: f64,
        edit: impl Fn(&mut Config) + Send + Sync + 'static,
    ) -> Self {
        Self {
            name: name.into(),
            base: "dlr-medical.toml",
            compensation,
            clocking: Clocking::Lockstep,
            seconds,
            edit: std::sync::Arc::new(edit),
            scenario: None,
        }
    }

    /// The same with hal-sim's scenario `toml` (external forces, faults).
    pub fn with_scenario(mut self, toml: &str) -> Self {
        self.scenario = Some(toml.into());
        self
    }

    /// The same on another shipped configuration (another robot).
    pub fn on(mut self, base: &'static str) -> Self {
        self.base = base;
        self
    }

    /// The same in real time.
    pub fn real_time(mut self) -> Self {
        self.clocking = Clocking::RealTime;
        self
    }
}

/// E1 (Figs. 7-9): the periodic trajectory, Stribeck friction drifted to 1.3 x Table I.
pub fn e1(c: &mut Config) {
    c.trajectory.kind = TrajectoryKind::Periodic;
    c.plant.friction = FrictionModel::Stribeck;
    c.plant.drift_factor = frictiond_model::config::Joints::splat(1.3);
}

/// E2 (Figs. 10-12): point-to-point moves with dwells, LuGre friction at Table I: the
/// model-based compensation's values are right, as on the paper's robot, and the friction has
/// what real friction has at an end point, pre-sliding (bristle deflection under torque) and
/// the Stribeck effect. With Stribeck's law instead, a stopped motor sticks exactly (Karnopp),
/// its velocity is 0, and f_c sgn(theta_m') has nothing to chatter on.
pub fn e2(c: &mut Config) {
    c.trajectory.kind = TrajectoryKind::PointToPoint;
    c.plant.friction = FrictionModel::Lugre;
    c.plant.drift_factor = frictiond_model::config::Joints::splat(1.0);
}

/// E3 (Fig. 5): point-to-point on Stribeck friction with a stiction ratio `ratio` and Stribeck
/// velocity `v_s` [rad/s]; the other plant and observer values stay the shipped ones.
pub fn e3(ratio: f64, v_s: f64) -> impl Fn(&mut Config) + Send + Sync + 'static {
    move |c| {
        e2(c);
        c.plant.friction = FrictionModel::Stribeck;
        c.plant.stribeck_ratio = ratio;
        c.plant.stribeck_velocity = v_s;
    }
}

/// The energy monitor measuring but never acting (a threshold no run reaches): the observer
/// alone, with E_fric still in the telemetry.
pub fn monitor_passive(c: &mut Config) {
    c.energy.threshold_j = frictiond_model::config::Joints::splat(1e9);
    c.energy.rest_threshold_j = frictiond_model::config::Joints::splat(1e9);
}

/// One control cycle as seen from outside.
#[derive(Debug, Clone, Copy)]
pub struct Cycle {
    /// The sample's seq.
    pub seq: u64,
    /// Simulated time of the sample [s].
    pub t: f64,
    /// Desired link position [rad].
    pub q_d: J7,
    /// True link position [rad].
    pub q: J7,
    /// True motor position [rad].
    pub theta_m: J7,
    /// True motor friction [Nm].
    pub tau_f: J7,
    /// Observer estimate [Nm].
    pub tau_f_hat: J7,
    /// Model friction [Nm].
    pub tau_f_model: J7,
    /// Friction energy over the window [J].
    pub e_fric: J7,
    /// Friction energy generated within the window and the motor's rest [J].
    pub e_rest: J7,
    /// Bit i: motor i + 1's energy monitor is tripped.
    pub energy_tripped: u32,
    /// Compensation scale.
    pub rho: J7,
    /// Motor torque commanded on this sample [Nm].
    pub u_m: J7,
}

/// A run's cycles in ACTIVE, in seq order, with what is needed to judge them.
#[derive(Debug, Clone)]
pub struct Trace {
    /// The cycles.
    pub cycles: Vec<Cycle>,
    /// The configuration that ran.
    pub config: Config,
    /// The true friction of every sample by seq, also of those frictiond did not see [Nm].
    pub truth_tau_f: HashMap<u64, J7>,
}

fn spawn(real_time: bool, priority: u8, program: &str, args: &[&str]) -> Proc {
    if real_time {
        Proc::spawn_real_time(program, priority, args)
    } else {
        Proc::spawn(program, args)
    }
}

/// Everything one run published that the experiments use, as received.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The scenario's name.
    pub name: String,
    /// The robot name it ran under.
    pub robot: String,
    /// The configuration that ran.
    pub config: Config,
    /// frictiond's `Telemetry`, every cycle.
    pub telemetry: Vec<Telemetry>,
    /// hal-sim's `SimTruth`, every sample.
    pub truth: Vec<SimTruth>,
    /// frictiond's `LoopStats`.
    pub stats: Vec<LoopStats>,
    /// Whether it ran in real time.
    pub real_time: bool,
}

/// What a machine stall spoils of a real-time run, before and after it [s]: from just before it
/// until the loop has recovered from the FAULT it causes (INIT, and the blend back onto the
/// trajectory, >= 0.5 s) and the robot is back on the track the stale stream threw it off (with
/// hal-sim's watchdog holding: < 1.5 s in lockstep, tests/experiments.rs).
pub const STALL_SPOILS_S: (f64, f64) = (0.05, 2.0);

impl Recording {
    /// Every cycle in ACTIVE joined with the truth ([`Trace::from_recordings`]).
    pub fn trace_all(&self) -> Trace {
        Trace::from_recordings(&self.truth, &self.telemetry, self.config.clone())
    }

    /// The cycles in ACTIVE joined with the truth ([`Trace::from_recordings`]); in real time
    /// without those a machine stall spoiled ([`Recording::stall_windows`]): they say nothing
    /// about the controller.
    pub fn trace(&self) -> Trace {
        let mut trace = self.trace_all();
        let spoiled = self.stall_windows();
        trace.cycles.retain(|c| !spoiled.contain(c.t));
        trace
    }

    /// What machine stalls spoiled of a real-time run ([`crate::machine_stalls`],
    /// [`STALL_SPOILS_S`]); nothing in lockstep.
    pub fn stall_windows(&self) -> StallWindows {
        let rate = self.config.timing.rate_hz;
        let (before, after) = STALL_SPOILS_S;
        let stalls = if self.real_time {
            crate::machine_stalls(&self.telemetry)
        } else {
            Vec::new()
        };
        StallWindows {
            spans: stalls
                .iter()
                .map(|&(seq, _)| {
                    let t = sample_time(seq, rate);
                    (t - before, t + after)
                })
                .collect(),
            rate,
        }
    }

    /// The run as `frictionmon plot` reads it from an MCAP file, titled with the scenario's
    /// name, for [`frictionmon::plot::render`].
    pub fn plot_run(&self) -> frictionmon::plot::Run {
        frictionmon::plot::Run {
            source: self.name.clone(),
            robot: self.robot.clone(),
            telemetry: self.telemetry.clone(),
            truth: self.truth.clone(),
            stats: self.stats.last().map(|s| Box::new(*s)),
            config_rate_hz: Some(self.config.timing.rate_hz),
        }
    }
}

/// The intervals of sample time [s] machine stalls spoiled ([`Recording::stall_windows`]).
#[derive(Debug, Clone)]
pub struct StallWindows {
    spans: Vec<(f64, f64)>,
    rate: f64,
}

impl StallWindows {
    /// Whether sample time `t` [s] is in one.
    pub fn contain(&self, t: f64) -> bool {
        self.overlap(t, t)
    }

    /// Whether the sample with `seq` is in one.
    pub fn contain_seq(&self, seq: u64) -> bool {
        self.contain(sample_time(seq, self.rate))
    }

    /// Whether one overlaps [from, to] [s].
    pub fn overlap(&self, from: f64, to: f64) -> bool {
        self.spans.iter().any(|&(a, b)| b >= from && a <= to)
    }
}

/// The sample time of the sample with `seq` at `rate` [Hz]: seq 1 is taken at 0 [s].
fn sample_time(seq: u64, rate: f64) -> f64 {
    seq.saturating_sub(1) as f64 / rate
}

impl Recording {
    /// What the run's last LoopStats counted: `stale 1, faults 1, missed 20, overruns 2`.
    pub fn counters(&self) -> String {
        self.stats.last().map_or("no LoopStats".into(), |s| {
            format!(
                "stale {}, faults {}, missed {}, overruns {}",
                s.stale_episodes, s.faults, s.missed_samples, s.overruns
            )
        })
    }
}

/// Runs the real-time scenario `s` up to `attempts` times, until machine stalls spoil less than
/// half of a run ([`Recording::trace`] leaves them out), and returns it with a line per stalled
/// attempt; an error when every attempt was spoiled (the machine cannot run real time) or a run
/// failed.
pub fn record_without_stall(
    s: &Scenario,
    attempts: usize,
) -> Result<(Recording, Vec<String>), String> {
    record_until(s, attempts, |r| {
        2 * r.trace().cycles.len() >= r.trace_all().cycles.len()
    })
}

/// Runs the real-time scenario `s` up to `attempts` times, until one without a machine stall, or
/// whose stalls leave it `usable`; returns it with a line per stalled attempt. An error when no
/// attempt was usable, or a run failed.
pub fn record_until(
    s: &Scenario,
    attempts: usize,
    usable: impl Fn(&Recording) -> bool,
) -> Result<(Recording, Vec<String>), String> {
    let mut notes = Vec::new();
    for attempt in 1..=attempts {
        let r = record(s)?;
        let stalls = crate::machine_stalls(&r.telemetry);
        if stalls.is_empty() {
            return Ok((r, notes));
        }
        let all = r.trace_all().cycles.len();
        let kept = r.trace().cycles.len();
        let longest = stalls.iter().map(|s| s.1).max().unwrap_or(0);
        let ok = usable(&r);
        notes.push(format!(
            "{} attempt {attempt}: {} machine stall(s), the longest {:.1} ms ({}): {} of {} \
             cycles left out{}",
            s.name,
            stalls.len(),
            longest as f64 * 1e-6,
            r.counters(),
            all - kept,
            all,
            if ok { "" } else { ", run discarded" }
        ));
        if ok {
            return Ok((r, notes));
        }
    }
    Err(format!(
        "{}: machine stalls spoiled every one of {attempts} real-time runs:\n{}",
        s.name,
        notes.join("\n")
    ))
}

/// Runs `s` to its end; an error names what went wrong, with both logs.
pub fn run(s: &Scenario) -> Result<Trace, String> {
    record(s).map(|r| r.trace())
}

/// Runs `s` to its end and returns what it published; an error names what went wrong, with
/// both logs.
pub fn record(s: &Scenario) -> Result<Recording, String> {
    // A robot name: letters, digits, '-' and '_', at most 64 characters.
    let tag: String = s
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .take(40)
        .collect();
    let robot = crate::unique_robot(&tag);
    let cfg = TempConfig::new(s.base, |c| {
        (s.edit)(c);
        c.compensation.mode = s.compensation;
    });
    let config = frictiond_model::config::read(std::path::Path::new(cfg.path()))
        .map_err(|e| format!("{}: {e}", s.name))?;
    let truth_rec = Recorder::<SimTruth>::start(&robot);
    let tel_rec = Recorder::<Telemetry>::start(&robot);
    let stats_rec = Recorder::<LoopStats>::start(&robot);
    let real_time = s.clocking == Clocking::RealTime;
    let timing = if real_time { "period" } else { "lockstep" };
    let mut daemon = spawn(
        real_time,
        80,
        "frictiond",
        &[
            "run",
            "--config",
            cfg.path(),
            "--robot",
            &robot,
            "--timing",
            timing,
        ],
    );
    let duration = format!("{}", s.seconds);
    let scenario = s.scenario.as_ref().map(|text| {
        let path = std::env::temp_dir().join(format!("{robot}-scenario.toml"));
        std::fs::write(&path, text).expect("temp dir writable");
        TempFile(path)
    });
    let mut sim_args = vec![
        "--config",
        cfg.path(),
        "--robot",
        &robot,
        "--duration",
        &duration,
    ];
    if let Some(f) = &scenario {
        sim_args.extend(["--scenario", f.0.to_str().expect("utf-8 temp path")]);
    }
    if !real_time {
        sim_args.push("--lockstep");
    }
    let mut sim = spawn(real_time, 70, "hal-sim", &sim_args);
    let limit = Duration::from_secs_f64(if real_time {
        s.seconds + 30.0
    } else {
        s.seconds * 20.0 + 60.0
    });
    // hal-sim ends by itself; a frictiond that exits first (in lockstep hal-sim would then wait
    // out a command timeout per cycle) or a run beyond the limit ends the wait with both logs.
    let started = std::time::Instant::now();
    let st = loop {
        if let Some(st) = sim.wait_timeout(Duration::from_millis(200)) {
            break st;
        }
        let daemon_gone = daemon.wait_timeout(Duration::ZERO);
        if daemon_gone.is_some() || started.elapsed() > limit {
            return Err(format!(
                "{}: hal-sim did not end within {:?} (limit {limit:?}), frictiond {daemon_gone:?}\nfrictiond:\n{}\nhal-sim:\n{}",
                s.name,
                started.elapsed(),
                daemon.log(),
                sim.log()
            ));
        }
    };
    daemon.signal("INT");
    let dst = daemon.wait_timeout(Duration::from_secs(10));
    let (truth, telemetry, stats) = (truth_rec.finish(), tel_rec.finish(), stats_rec.finish());
    if !st.success() || dst.is_none_or(|d| !d.success()) {
        return Err(format!(
            "{}: hal-sim {st}, frictiond {dst:?}\nfrictiond:\n{}\nhal-sim:\n{}",
            s.name,
            daemon.log(),
            sim.log()
        ));
    }
    Ok(Recording {
        name: s.name.clone(),
        robot,
        config,
        telemetry,
        truth,
        stats,
        real_time,
    })
}

/// A file removed when dropped.
struct TempFile(std::path::PathBuf);

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// The first ACTIVE telemetry of each seq (the cycle that ran on that sample) with the truth of
/// the same sample, in time order.
fn join(truth: &[SimTruth], tel: &[Telemetry]) -> Vec<Cycle> {
    let mut by_seq: HashMap<u64, &Telemetry> = HashMap::new();
    for t in tel.iter().filter(|t| t.state == STATE_ACTIVE) {
        by_seq.entry(t.seq).or_insert(t);
    }
    let mut out: Vec<Cycle> = truth
        .iter()
        .filter_map(|s| {
            by_seq.get(&s.seq).map(|t| Cycle {
                seq: s.seq,
                t: s.stamp_ns as f64 * 1e-9,
                q_d: t.q_d,
                q: s.q,
                theta_m: s.theta_m,
                tau_f: s.tau_f,
                tau_f_hat: t.tau_f_hat,
                tau_f_model: t.tau_f_model,
                e_fric: t.e_fric,
                e_rest: t.e_rest,
                energy_tripped: t.energy_tripped,
                rho: t.rho,
                u_m: t.u_m,
            })
        })
        .collect();
    out.sort_by(|a, b| a.t.total_cmp(&b.t));
    out
}

impl Trace {
    /// Joins recordings of hal-sim's `SimTruth` and frictiond's `Telemetry` of a run of `config`.
    pub fn from_recordings(truth: &[SimTruth], tel: &[Telemetry], config: Config) -> Self {
        Self {
            cycles: join(truth, tel),
            config,
            truth_tau_f: truth.iter().map(|s| (s.seq, s.tau_f)).collect(),
        }
    }

    /// The cycles from `t0` [s] on.
    pub fn after(&self, t0: f64) -> &[Cycle] {
        let i = self.cycles.partition_point(|c| c.t < t0);
        &self.cycles[i..]
    }

    /// The control period [s].
    pub fn dt(&self) -> f64 {
        1.0 / self.config.timing.rate_hz
    }

    /// Max and RMS of |q_d - q| per joint from `t0` on [rad].
    pub fn tracking(&self, t0: f64) -> (J7, J7) {
        let c = self.after(t0);
        let mut max = [0.0; MAX_JOINTS];
        let mut sq = [0.0; MAX_JOINTS];
        for x in c {
            for i in 0..MAX_JOINTS {
                let e = x.q_d[i] - x.q[i];
                max[i] = f64::max(max[i], e.abs());
                sq[i] += e * e;
            }
        }
        let n = c.len().max(1) as f64;
        (max, sq.map(|s| (s / n).sqrt()))
    }

    /// Largest E_fric and smallest rho per joint from `t0` on.
    pub fn energy(&self, t0: f64) -> (J7, J7) {
        let mut e = [f64::MIN; MAX_JOINTS];
        let mut rho = [1.0f64; MAX_JOINTS];
        for x in self.after(t0) {
            for i in 0..MAX_JOINTS {
                e[i] = e[i].max(x.e_fric[i]);
                rho[i] = rho[i].min(x.rho[i]);
            }
        }
        (e, rho)
    }

    /// Energy monitor trips: rising edges of a motor's trip between consecutive cycles (what a
    /// machine stall spoiled left out, as from every figure of a real-time run).
    pub fn trips(&self) -> u32 {
        self.cycles
            .windows(2)
            .map(|w| (w[1].energy_tripped & !w[0].energy_tripped).count_ones())
            .sum::<u32>()
            + self
                .cycles
                .first()
                .map_or(0, |c| c.energy_tripped.count_ones())
    }

    /// The dwells of a point-to-point run: index ranges where q_d stays constant for at least
    /// `min_s` [s].
    pub fn dwells(&self, min_s: f64) -> Vec<std::ops::Range<usize>> {
        let c = &self.cycles;
        let mut out = Vec::new();
        let mut start = 0;
        for k in 1..=c.len() {
            if k == c.len() || c[k].q_d != c[k - 1].q_d {
                if c.get(k - 1).is_some_and(|e| e.t - c[start].t >= min_s) {
                    out.push(start..k);
                }
                start = k;
            }
        }
        out
    }

    /// Over the last `window_s` [s] of every dwell that starts after `after_s` [s] (the first
    /// one is the start-up hold): the worst |mean(q_d - q)| [rad] and the
    /// worst oscillation of the motor position [rad], per joint: peak-to-peak of theta_m about
    /// its least-squares line, so that a motor still creeping to rest is not taken for a limit
    /// cycle.
    pub fn end_points(&self, window_s: f64, after_s: f64) -> (J7, J7) {
        let mut err = [0.0f64; MAX_JOINTS];
        let mut p2p = [0.0f64; MAX_JOINTS];
        for d in self.dwells(window_s * 2.0) {
            let span = &self.cycles[d];
            if span[0].t < after_s {
                continue;
            }
            let t_end = span[span.len() - 1].t;
            let w: Vec<&Cycle> = span.iter().filter(|c| c.t > t_end - window_s).collect();
            for i in 0..MAX_JOINTS {
                let n = w.len() as f64;
                let mean = w.iter().map(|c| c.q_d[i] - c.q[i]).sum::<f64>() / n;
                let (tm, xm) = (
                    w.iter().map(|c| c.t).sum::<f64>() / n,
                    w.iter().map(|c| c.theta_m[i]).sum::<f64>() / n,
                );
                let sxy: f64 = w.iter().map(|c| (c.t - tm) * (c.theta_m[i] - xm)).sum();
                let sxx: f64 = w.iter().map(|c| (c.t - tm).powi(2)).sum();
                let slope = sxy / sxx.max(f64::MIN_POSITIVE);
                let (lo, hi) = w.iter().fold((f64::MAX, f64::MIN), |(lo, hi), c| {
                    let r = c.theta_m[i] - xm - slope * (c.t - tm);
                    (lo.min(r), hi.max(r))
                });
                err[i] = err[i].max(mean.abs());
                p2p[i] = p2p[i].max(hi - lo);
            }
        }
        (err, p2p)
    }

    /// Slips per joint in the dwells that start after `after_s` [s], their first `settle_s` [s]
    /// left out: episodes in which the motor moves faster than `speed` [rad/s] (the true
    /// motor position's difference quotient) after standing still.
    pub fn slips(&self, after_s: f64, settle_s: f64, speed: f64) -> [usize; MAX_JOINTS] {
        let rate = self.config.timing.rate_hz;
        let mut slips = [0; MAX_JOINTS];
        for d in self.dwells(2.0 * settle_s) {
            let span = &self.cycles[d];
            if span[0].t < after_s {
                continue;
            }
            let t0 = span[0].t + settle_s;
            let w: Vec<&Cycle> = span.iter().filter(|c| c.t > t0).collect();
            for (i, n) in slips.iter_mut().enumerate() {
                let mut moving = false;
                for p in w.windows(2) {
                    let now = ((p[1].theta_m[i] - p[0].theta_m[i]) * rate).abs() > speed;
                    *n += usize::from(now && !moving);
                    moving = now;
                }
            }
        }
        slips
    }

    /// What the observer should output for the recorded true friction: tau_f through the
    /// velocity filter (the observer's net torque is filtered like the velocity) and the
    /// observer's own low-pass 1 / (s/L + 1) (eq. (7)), discretised as the daemon does.
    pub fn expected_estimate(&self, joint: usize) -> Vec<f64> {
        let period = self.dt();
        let l = self.config.observer.l.0[joint];
        let w = 2.0 * std::f64::consts::PI * self.config.observer.velocity_cutoff_hz;
        let (mut y1, mut y1_prev, mut y2) = (0.0, 0.0, 0.0);
        let mut prev_seq: Option<u64> = None;
        self.cycles
            .iter()
            .map(|c| {
                // After samples frictiond did not see, its filters take one step over the whole
                // gap, on the mean friction of the intervals in it (SimTruth's tau_f is already
                // the mean over the interval its sample closes).
                let seqs = prev_seq.map_or(c.seq..=c.seq, |p| p + 1..=c.seq);
                prev_seq = Some(c.seq);
                let n = seqs.clone().count().max(1);
                let x = seqs
                    .map(|q| {
                        self.truth_tau_f
                            .get(&q)
                            .map_or(c.tau_f[joint], |f| f[joint])
                    })
                    .sum::<f64>()
                    / n as f64;
                let dt = n as f64 * period;
                let a = (-w * dt).exp();
                let phi = (-l * dt).exp();
                let c1 = 1.0 - (1.0 - phi) / (l * dt);
                let c0 = 1.0 - phi - c1;
                y1 = a * y1 + (1.0 - a) * x;
                y2 = phi * y2 + c0 * y1_prev + c1 * y1;
                y1_prev = y1;
                y2
            })
            .collect()
    }

    /// RMS of tau_f_hat minus [`Self::expected_estimate`] from `t0` on, relative to the largest
    /// |tau_f| then, for `joint`.
    pub fn estimate_residual(&self, joint: usize, t0: f64) -> f64 {
        let expected = self.expected_estimate(joint);
        let i0 = self.cycles.partition_point(|c| c.t < t0);
        let (mut sq, mut amp) = (0.0, 0.0f64);
        for (c, e) in self.cycles[i0..].iter().zip(&expected[i0..]) {
            sq += (c.tau_f_hat[joint] - e).powi(2);
            amp = amp.max(c.tau_f[joint].abs());
        }
        let n = (self.cycles.len() - i0).max(1) as f64;
        (sq / n).sqrt() / amp.max(f64::MIN_POSITIVE)
    }
}
