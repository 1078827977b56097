//! Friction identification for `frictiond calibrate`: the excitation (constant-velocity sweeps
//! of one joint at a time), each sweep's plateau reduced to one observation per motor, and the
//! least-squares fits with their confidence intervals. Pure; the binary does the I/O.
//!
//! Why the observer's estimate: tau_f_hat is the motor friction through a first-order low-pass
//! of unit DC gain (eq. (7)), estimated from the motor equation alone (eqs. (5)-(6)), so over a
//! constant-velocity plateau its mean is the friction at that speed, whatever compensation acts
//! and without any rigid-body model. Friction is per motor (motor coordinates); a link sweep of
//! a coupled joint moves both motors of its pair (theta_m = T^-1 theta, eqs. (25)-(26)), so each
//! of them gets observations from the sweeps of both joints of the pair. The velocity a plateau
//! mean is paired with is taken after the same lag ([`FirstOrderLag`]), so both means describe
//! the same interval also where the velocity still oscillates.
//!
//! The model is eq. (4), tau_f = f_c sgn(v) + f_v v, fitted by ordinary least squares over the
//! plateau means ([`fit_coulomb_viscous`]): one observation per sweep and motor, so the residual
//! variance measures how well the law holds from sweep to sweep (the samples within a plateau
//! are strongly correlated and would understate the error). Standard errors are
//! sqrt(s^2 (X^T X)^-1), 95 % intervals use Student's t with n - 2 degrees of freedom.
//! [`stribeck`] asks whether the lowest speeds lie above the straight line fitted through the
//! others by more than 3 standard errors, and only then fits
//! f_c + (f_s - f_c) exp(-(v/v_s)^2) + f_v v (a grid over v_s, linear least squares for the rest).
//!
//! ```
//! use frictiond::calibration::{fit_coulomb_viscous, Observation};
//! let (f_c, f_v) = (2.0, 5.0);
//! // Plateau means at four speeds each way, with +-10 mNm of disturbance.
//! let noise = [0.01, -0.01, 0.004, -0.007, -0.003, 0.008, -0.009, 0.006];
//! let obs: Vec<Observation> = [0.05, 0.1, 0.2, 0.4, -0.05, -0.1, -0.2, -0.4]
//!     .iter()
//!     .zip(noise)
//!     .map(|(&v, e)| Observation { v, tau: f_c * v.signum() + f_v * v + e })
//!     .collect();
//! let fit = fit_coulomb_viscous(&obs).unwrap();
//! assert!(fit.f_c.contains(f_c) && fit.f_v.contains(f_v));
//! assert!(fit.f_c.half_width < 0.02);
//! ```

use std::f64::consts::PI;

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use crate::friction::sgn;

/// Peak link acceleration of a sweep's cosine velocity ramp [rad/s^2].
pub const SWEEP_ACCEL: f64 = 5.0;
/// Shortest ramp of a sweep or of a stop [s].
pub const MIN_RAMP_S: f64 = 0.05;
/// Peak link speed of the positioning moves between sweeps (quintic) [rad/s].
pub const MOVE_SPEED: f64 = 0.25;
/// Shortest positioning move [s].
pub const MIN_MOVE_S: f64 = 0.5;
/// Shortest plateau left for the fit after settling [s].
pub const MIN_PLATEAU_S: f64 = 0.05;
/// The lowest speed group of [`stribeck`]: |v| up to this times the lowest |v| [-].
pub const LOW_SPEED_BAND: f64 = 1.25;
/// How far above the straight line the lowest speeds must be to count as Stribeck [standard
/// errors].
pub const STRIBECK_SIGMAS: f64 = 3.0;

/// What the joint does during one segment of a [`Plan`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// A quintic move between two offsets, at rest at both ends (positioning; no data).
    Move,
    /// Cosine velocity ramp to `speed` [rad/s] over `ramp_s` [s], plateau, ramp down.
    Sweep {
        /// Plateau velocity, link side, signed [rad/s].
        speed: f64,
        /// Length of each ramp [s].
        ramp_s: f64,
    },
    /// At rest.
    Dwell,
}

/// One piece of the excitation: joint `joint` goes from offset `from` to `to` (about its start
/// position) over `[start_s, start_s + duration_s)` of plan time; every other joint rests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// The link joint that moves, 0-based.
    pub joint: usize,
    /// How.
    pub motion: Motion,
    /// Plan time it starts at [s].
    pub start_s: f64,
    /// Its length [s].
    pub duration_s: f64,
    /// Offset from the start position at its start [rad].
    pub from: f64,
    /// Offset at its end [rad].
    pub to: f64,
}

impl Segment {
    /// Plan time it ends at [s].
    pub fn end_s(&self) -> f64 {
        self.start_s + self.duration_s
    }

    /// Offset [rad] and velocity [rad/s] at `s` seconds into the segment (clamped to it).
    pub fn at(&self, s: f64) -> (f64, f64) {
        let s = s.clamp(0.0, self.duration_s);
        match self.motion {
            Motion::Dwell => (self.to, 0.0),
            Motion::Move => {
                let (p, dp) = quintic(s / self.duration_s);
                let d = self.to - self.from;
                (self.from + d * p, d * dp / self.duration_s)
            }
            Motion::Sweep { speed, ramp_s } => {
                let plateau_end = self.duration_s - ramp_s;
                if s < ramp_s {
                    let (p, v) = ramp_up(speed, ramp_s, s);
                    (self.from + p, v)
                } else if s < plateau_end {
                    (self.from + speed * (s - ramp_s / 2.0), speed)
                } else {
                    let (p, v) = ramp_down(speed, ramp_s, s - plateau_end);
                    (self.from + speed * (plateau_end - ramp_s / 2.0) + p, v)
                }
            }
        }
    }

    /// For a sweep: the plan-time window of its plateau after `settle_s`, the samples the fit
    /// uses.
    pub fn plateau(&self, settle_s: f64) -> Option<(f64, f64)> {
        match self.motion {
            Motion::Sweep { ramp_s, .. } => {
                Some((self.start_s + ramp_s + settle_s, self.end_s() - ramp_s))
            }
            _ => None,
        }
    }

    /// The plateau velocity of a sweep [rad/s].
    pub fn speed(&self) -> Option<f64> {
        match self.motion {
            Motion::Sweep { speed, .. } => Some(speed),
            _ => None,
        }
    }
}

/// Smoothstep of degree 5 on [0, 1] and its derivative: at rest at both ends.
fn quintic(x: f64) -> (f64, f64) {
    let x = x.clamp(0.0, 1.0);
    let p = x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
    let dp = 30.0 * x * x * (1.0 - x) * (1.0 - x);
    (p, dp)
}

/// Distance and velocity `s` into a cosine ramp from 0 to `speed` over `ramp_s`.
fn ramp_up(speed: f64, ramp_s: f64, s: f64) -> (f64, f64) {
    let w = PI / ramp_s;
    (
        speed / 2.0 * (s - (w * s).sin() / w),
        speed / 2.0 * (1.0 - (w * s).cos()),
    )
}

/// Distance and velocity `s` into a cosine ramp from `speed` to 0 over `ramp_s`.
fn ramp_down(speed: f64, ramp_s: f64, s: f64) -> (f64, f64) {
    let s = s.clamp(0.0, ramp_s);
    let w = PI / ramp_s;
    (
        speed / 2.0 * (s + (w * s).sin() / w),
        speed / 2.0 * (1.0 + (w * s).cos()),
    )
}

/// The length of a cosine ramp to or from `speed` whose peak acceleration is [`SWEEP_ACCEL`] [s].
pub fn ramp_s(speed: f64) -> f64 {
    (PI * speed.abs() / (2.0 * SWEEP_ACCEL)).max(MIN_RAMP_S)
}

/// What to sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct ExcitationSpec {
    /// Link joints, 0-based, swept in this order.
    pub joints: Vec<usize>,
    /// Plateau speeds, link side [rad/s], each swept both ways.
    pub speeds: Vec<f64>,
    /// Travel of each sweep, centred on the start position [rad].
    pub range: f64,
    /// Settling after each ramp before the plateau's samples count [s].
    pub settle_s: f64,
}

/// Why an excitation cannot be planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// No joint to sweep.
    #[error("no joint to sweep")]
    NoJoints,
    /// A speed is not a positive finite number.
    #[error("speed {0} rad/s: must be a positive finite number")]
    BadSpeed(f64),
    /// Fewer than two different speeds: f_c and f_v cannot be told apart.
    #[error("at least two different speeds are needed to tell f_c from f_v")]
    OneSpeed,
    /// The range is not a positive finite number.
    #[error("range {0} rad: must be a positive finite number")]
    BadRange(f64),
    /// The settling time is negative or not finite.
    #[error("settle time {0} s: must be a finite number >= 0")]
    BadSettle(f64),
    /// The fastest sweep leaves too short a plateau.
    #[error(
        "at {speed} rad/s a range of {range} rad leaves a plateau of {plateau_s:.3} s after the \
         ramps and {settle_s} s of settling; at least {MIN_PLATEAU_S} s are needed: widen the \
         range or lower the speed"
    )]
    PlateauTooShort {
        /// The speed [rad/s].
        speed: f64,
        /// The range [rad].
        range: f64,
        /// What is left [s].
        plateau_s: f64,
        /// The settling time [s].
        settle_s: f64,
    },
}

/// The whole excitation: per joint, a move to one end of the range, then for each speed (slowest
/// first) a sweep across the range and one back, each followed by a dwell of the settling
/// time, then a move back to the start position.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The segments, back to back from plan time 0.
    pub segments: Vec<Segment>,
    /// Settling time of every plateau [s].
    pub settle_s: f64,
}

impl Plan {
    /// Plans `spec`.
    pub fn new(spec: &ExcitationSpec) -> Result<Self, PlanError> {
        if spec.joints.is_empty() {
            return Err(PlanError::NoJoints);
        }
        if let Some(&v) = spec.speeds.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(PlanError::BadSpeed(v));
        }
        let (lo, hi) = spec
            .speeds
            .iter()
            .fold((f64::MAX, 0.0f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        if spec.speeds.len() < 2 || hi <= lo {
            return Err(PlanError::OneSpeed);
        }
        if !(spec.range.is_finite() && spec.range > 0.0) {
            return Err(PlanError::BadRange(spec.range));
        }
        if !(spec.settle_s.is_finite() && spec.settle_s >= 0.0) {
            return Err(PlanError::BadSettle(spec.settle_s));
        }
        let mut speeds = spec.speeds.clone();
        speeds.sort_by(f64::total_cmp);
        // The fastest sweep has the shortest plateau.
        let fastest = Sweep::across(hi, spec.range);
        let plateau_s = fastest.duration_s - 2.0 * fastest.ramp_s - spec.settle_s;
        if plateau_s < MIN_PLATEAU_S {
            return Err(PlanError::PlateauTooShort {
                speed: hi,
                range: spec.range,
                plateau_s,
                settle_s: spec.settle_s,
            });
        }
        let half = spec.range / 2.0;
        let mut segments = Vec::new();
        let mut t = 0.0;
        let mut push = |joint, motion, duration_s: f64, from, to| {
            segments.push(Segment {
                joint,
                motion,
                start_s: t,
                duration_s,
                from,
                to,
            });
            t += duration_s;
        };
        for &joint in &spec.joints {
            push(joint, Motion::Move, move_s(half), 0.0, -half);
            for &v in &speeds {
                let sweep = Sweep::across(v, spec.range);
                for (speed, from, to) in [(v, -half, half), (-v, half, -half)] {
                    let motion = Motion::Sweep {
                        speed,
                        ramp_s: sweep.ramp_s,
                    };
                    push(joint, motion, sweep.duration_s, from, to);
                    push(joint, Motion::Dwell, spec.settle_s, to, to);
                }
            }
            push(joint, Motion::Move, move_s(half), -half, 0.0);
        }
        Ok(Self {
            segments,
            settle_s: spec.settle_s,
        })
    }

    /// Its length [s].
    pub fn duration_s(&self) -> f64 {
        self.segments.last().map_or(0.0, Segment::end_s)
    }

    /// The segment running at plan time `t` [s]; `None` before 0 and from the end on.
    pub fn segment_at(&self, t: f64) -> Option<usize> {
        if t < 0.0 {
            return None;
        }
        let i = self.segments.partition_point(|s| s.end_s() <= t);
        (i < self.segments.len()).then_some(i)
    }

    /// The moving joint with its offset [rad] and velocity [rad/s] at plan time `t`; after the
    /// end, the last joint at rest at its start position.
    pub fn at(&self, t: f64) -> (usize, f64, f64) {
        match self.segment_at(t) {
            Some(i) => {
                let s = &self.segments[i];
                let (p, v) = s.at(t - s.start_s);
                (s.joint, p, v)
            }
            None => {
                let joint = self.segments.last().map_or(0, |s| s.joint);
                (joint, 0.0, 0.0)
            }
        }
    }

    /// The sweeps, in order, as indices into `segments`.
    pub fn sweeps(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.segments.len()).filter(|&i| self.segments[i].speed().is_some())
    }
}

/// A sweep's timing at one speed across one range.
struct Sweep {
    ramp_s: f64,
    duration_s: f64,
}

impl Sweep {
    fn across(speed: f64, range: f64) -> Self {
        let ramp_s = ramp_s(speed);
        // The two ramps cover speed * ramp_s together, the plateau the rest.
        let duration_s = range / speed + ramp_s;
        Self { ramp_s, duration_s }
    }
}

/// A positioning move over `distance` at a peak of [`MOVE_SPEED`] (a quintic peaks at 15/8 of
/// the mean speed).
fn move_s(distance: f64) -> f64 {
    (15.0 / 8.0 * distance.abs() / MOVE_SPEED).max(MIN_MOVE_S)
}

/// Bringing a joint moving at `velocity` from `offset` to rest (Ctrl-C): a cosine ramp down
/// at [`SWEEP_ACCEL`].
///
/// ```
/// use frictiond::calibration::Stop;
/// let stop = Stop::new(0.1, 0.5);
/// let (p, v) = stop.at(stop.duration_s());
/// assert_eq!(v, 0.0);
/// assert!((p - (0.1 + 0.5 * stop.duration_s() / 2.0)).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stop {
    offset: f64,
    velocity: f64,
    ramp_s: f64,
}

impl Stop {
    /// From `offset` [rad] at `velocity` [rad/s].
    pub fn new(offset: f64, velocity: f64) -> Self {
        Self {
            offset,
            velocity,
            ramp_s: ramp_s(velocity),
        }
    }

    /// How long it takes [s].
    pub fn duration_s(&self) -> f64 {
        self.ramp_s
    }

    /// Offset [rad] and velocity [rad/s] `s` seconds into the stop; at rest from its end on.
    pub fn at(&self, s: f64) -> (f64, f64) {
        let (p, v) = ramp_down(self.velocity, self.ramp_s, s);
        (self.offset + p, if s >= self.ramp_s { 0.0 } else { v })
    }
}

/// The observer's first-order lag of eq. (7), 1 / (s/L + 1), for a signal sampled at
/// irregular instants and linear in between (integrated exactly, as the observer integrates).
///
/// tau_f_hat is the friction through this lag; passing the motor position through it too makes
/// the plateau's mean velocity that of the same interval. Without it, a velocity still
/// oscillating over a short plateau (the DLR shoulder's elastic mode after the fastest ramp:
/// +-10 % at 0.5 rad/s) gives friction and velocity means 1/L apart, an error odd in v that
/// mirrored sweeps turn into a bias of f_v (+0.8 % on motor 2 at L = 400 before this).
///
/// ```
/// use frictiond::calibration::FirstOrderLag;
/// let mut lag = FirstOrderLag::new(400.0);
/// // A ramp x = t comes out 1/L behind once settled.
/// let mut y = 0.0;
/// for k in 0..=3000 {
///     let t = k as f64 / 3000.0;
///     y = lag.filter(t, t);
/// }
/// assert!((1.0 - y - 1.0 / 400.0).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrderLag {
    l: f64,
    last: Option<(f64, f64, f64)>,
}

impl FirstOrderLag {
    /// A lag of bandwidth `l` [1/s] (the observer gain L).
    pub fn new(l: f64) -> Self {
        Self { l, last: None }
    }

    /// The output at time `t` [s] for input `x`; the first call starts at rest at `x`.
    pub fn filter(&mut self, t: f64, x: f64) -> f64 {
        let y = match self.last {
            Some((t0, x0, y0)) if t > t0 => {
                let lh = self.l * (t - t0);
                let phi = (-lh).exp();
                let c1 = 1.0 - (1.0 - phi) / lh;
                let c0 = 1.0 - phi - c1;
                phi * y0 + c0 * x0 + c1 * x
            }
            Some((_, _, y0)) => y0,
            None => x,
        };
        self.last = Some((t, x, y));
        y
    }
}

/// One plateau of one motor reduced to its means.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlateauMean {
    /// Mean motor velocity: the distance over the time of the samples [rad/s].
    pub v: f64,
    /// Mean of tau_f_hat [Nm].
    pub tau: f64,
    /// Samples averaged.
    pub samples: usize,
    /// Standard deviation of tau_f_hat within the plateau [Nm].
    pub tau_sd: f64,
    /// Slowest and fastest mean velocity of the plateau's chunks [rad/s].
    pub v_range: (f64, f64),
}

impl PlateauMean {
    /// Whether the motor kept its direction and at least half its mean speed throughout (no
    /// chunk stuck or reversed), so the mean is one point of the friction curve.
    pub fn steady(&self) -> bool {
        let (lo, hi) = self.v_range;
        let s = self.v.signum();
        self.samples >= 2 && lo * s >= 0.5 * self.v.abs() && hi * s > 0.0
    }

    /// The observation it gives.
    pub fn observation(&self) -> Observation {
        Observation {
            v: self.v,
            tau: self.tau,
        }
    }
}

/// Accumulates one motor's plateau samples, in time order, without storing them: means, and
/// chunk means for the plot and the steadiness check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateauAccumulator {
    chunk_s: f64,
    n: usize,
    sum_tau: f64,
    sum_tau2: f64,
    /// Distance and time between consecutive samples, summed (a gap is left out).
    sum_dtheta: f64,
    sum_dt: f64,
    last: Option<(f64, f64)>,
    chunk: Chunk,
    v_range: Option<(f64, f64)>,
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Chunk {
    dtheta: f64,
    dt: f64,
    sum_tau: f64,
    n: usize,
}

impl PlateauAccumulator {
    /// Chunks of about `chunk_s` [s].
    pub fn new(chunk_s: f64) -> Self {
        Self {
            chunk_s,
            n: 0,
            sum_tau: 0.0,
            sum_tau2: 0.0,
            sum_dtheta: 0.0,
            sum_dt: 0.0,
            last: None,
            chunk: Chunk::default(),
            v_range: None,
        }
    }

    /// A sample at time `t` [s] of motor position `theta` [rad] and estimate `tau_f_hat` [Nm];
    /// returns a chunk's (mean velocity, mean tau_f_hat) when one is complete.
    pub fn push(&mut self, t: f64, theta: f64, tau_f_hat: f64) -> Option<(f64, f64)> {
        self.n += 1;
        self.sum_tau += tau_f_hat;
        self.sum_tau2 += tau_f_hat * tau_f_hat;
        self.chunk.sum_tau += tau_f_hat;
        self.chunk.n += 1;
        if let Some((t0, th0)) = self.last.filter(|&(t0, _)| t > t0) {
            self.sum_dtheta += theta - th0;
            self.sum_dt += t - t0;
            self.chunk.dtheta += theta - th0;
            self.chunk.dt += t - t0;
        }
        self.last = Some((t, theta));
        if self.chunk.dt < self.chunk_s {
            return None;
        }
        let c = std::mem::take(&mut self.chunk);
        let v = c.dtheta / c.dt;
        self.v_range = Some(self.v_range.map_or((v, v), |(lo, hi)| {
            if v.abs() < lo.abs() {
                (v, hi)
            } else if v.abs() > hi.abs() {
                (lo, v)
            } else {
                (lo, hi)
            }
        }));
        Some((v, c.sum_tau / c.n as f64))
    }

    /// The samples before and after do not follow each other (a disturbance was left out): no
    /// distance is counted across.
    pub fn gap(&mut self) {
        self.last = None;
        self.chunk = Chunk::default();
    }

    /// Samples pushed so far.
    pub fn samples(&self) -> usize {
        self.n
    }

    /// The means; `None` before two samples in a row.
    pub fn mean(&self) -> Option<PlateauMean> {
        if self.sum_dt <= 0.0 || self.n < 2 {
            return None;
        }
        let n = self.n as f64;
        let tau = self.sum_tau / n;
        let v = self.sum_dtheta / self.sum_dt;
        Some(PlateauMean {
            v,
            tau,
            samples: self.n,
            tau_sd: (self.sum_tau2 / n - tau * tau).max(0.0).sqrt(),
            v_range: self.v_range.unwrap_or((v, v)),
        })
    }
}

/// One observation of the friction curve: a plateau's mean motor velocity and mean estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Observation {
    /// Motor velocity [rad/s].
    pub v: f64,
    /// Friction [Nm].
    pub tau: f64,
}

/// An estimated parameter with its standard error and 95 % confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// The estimate.
    pub value: f64,
    /// Its standard error.
    pub se: f64,
    /// Half the width of its 95 % confidence interval.
    pub half_width: f64,
}

impl Estimate {
    fn new(value: f64, variance: f64, t: f64) -> Self {
        let se = variance.max(0.0).sqrt();
        Self {
            value,
            se,
            half_width: t * se,
        }
    }

    /// The 95 % confidence interval.
    pub fn interval(&self) -> (f64, f64) {
        (self.value - self.half_width, self.value + self.half_width)
    }

    /// Whether `x` lies in the 95 % confidence interval.
    pub fn contains(&self, x: f64) -> bool {
        let (lo, hi) = self.interval();
        lo <= x && x <= hi
    }
}

/// Why a fit could not be made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FitError {
    /// Not enough observations for the parameters and an error estimate.
    #[error("{have} observations, at least {need} needed")]
    TooFew {
        /// Observations given (moving ones).
        have: usize,
        /// Needed.
        need: usize,
    },
    /// All observations at one speed (or a non-finite one): the parameters are not determined.
    #[error("the observations do not determine the parameters (one speed only, or not finite)")]
    Singular,
}

/// The fit of eq. (4) to a motor's observations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CoulombViscous {
    /// Coulomb friction f_c [Nm].
    pub f_c: Estimate,
    /// Viscous friction f_v [Nm s/rad].
    pub f_v: Estimate,
    /// Standard deviation of the residuals, sqrt(RSS / (n - 2)) [Nm].
    pub residual_sd: f64,
    /// Observations fitted.
    pub n: usize,
    /// Covariance of (f_c, f_v).
    pub covariance: [[f64; 2]; 2],
}

impl CoulombViscous {
    /// The fitted friction at motor velocity `v`, eq. (4) [Nm].
    pub fn eval(&self, v: f64) -> f64 {
        self.f_c.value * sgn(v) + self.f_v.value * v
    }
}

/// Ordinary least squares of eq. (4), tau = f_c sgn(v) + f_v v, over `obs`; observations at
/// rest are left out. Needs three moving ones at two speeds at least.
pub fn fit_coulomb_viscous(obs: &[Observation]) -> Result<CoulombViscous, FitError> {
    if obs.iter().any(|o| !(o.v.is_finite() && o.tau.is_finite())) {
        return Err(FitError::Singular);
    }
    let moving = || obs.iter().filter(|o| o.v != 0.0);
    let n = moving().count();
    if n < 3 {
        return Err(FitError::TooFew { have: n, need: 3 });
    }
    // X = [sgn v, v]: X^T X = [[n, sum |v|], [sum |v|, sum v^2]].
    let (mut sa, mut s2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
    for o in moving() {
        sa += o.v.abs();
        s2 += o.v * o.v;
        y1 += sgn(o.v) * o.tau;
        y2 += o.v * o.tau;
    }
    let nf = n as f64;
    let det = nf * s2 - sa * sa;
    // Zero when every |v| is the same: sgn v and v are then proportional.
    if det <= 1e-12 * nf * s2 {
        return Err(FitError::Singular);
    }
    let inv = [[s2 / det, -sa / det], [-sa / det, nf / det]];
    let f_c = inv[0][0] * y1 + inv[0][1] * y2;
    let f_v = inv[1][0] * y1 + inv[1][1] * y2;
    let rss: f64 = moving()
        .map(|o| (o.tau - f_c * sgn(o.v) - f_v * o.v).powi(2))
        .sum();
    let dof = n - 2;
    let s2_res = rss / dof as f64;
    let t = t_975(dof);
    let covariance = [
        [s2_res * inv[0][0], s2_res * inv[0][1]],
        [s2_res * inv[1][0], s2_res * inv[1][1]],
    ];
    Ok(CoulombViscous {
        f_c: Estimate::new(f_c, covariance[0][0], t),
        f_v: Estimate::new(f_v, covariance[1][1], t),
        residual_sd: s2_res.sqrt(),
        n,
        covariance,
    })
}

/// The Stribeck fit: tau = sgn(v) (f_c + (f_s - f_c) exp(-(v/v_s)^2)) + f_v v, the curve
/// hal-sim's `stribeck` law follows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StribeckFit {
    /// Coulomb friction f_c [Nm].
    pub f_c: Estimate,
    /// Static friction f_s [Nm] (its interval is for v_s fixed at the estimate).
    pub f_s: Estimate,
    /// Stribeck velocity v_s, the grid point of least squares [rad/s].
    pub v_s: f64,
    /// Viscous friction f_v [Nm s/rad].
    pub f_v: Estimate,
    /// Standard deviation of the residuals, sqrt(RSS / (n - 4)) [Nm].
    pub residual_sd: f64,
}

impl StribeckFit {
    /// The fitted friction at motor velocity `v` [Nm].
    pub fn eval(&self, v: f64) -> f64 {
        let g =
            self.f_c.value + (self.f_s.value - self.f_c.value) * (-(v / self.v_s).powi(2)).exp();
        sgn(v) * g + self.f_v.value * v
    }
}

/// The answer of [`stribeck`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "outcome", rename_all = "kebab-case")]
pub enum StribeckTest {
    /// Fewer than two speeds above the lowest, or too few observations: nothing to test against.
    Untestable,
    /// The lowest speeds lie on the straight line of the others (within 3 standard errors).
    NotSupported {
        /// Mean excess of |tau| at the lowest speeds over f_c + f_v |v| of the others [Nm].
        excess: f64,
        /// Its standard error [Nm].
        se: f64,
    },
    /// The lowest speeds lie above it by more than 3 standard errors.
    Supported {
        /// Mean excess [Nm].
        excess: f64,
        /// Its standard error [Nm].
        se: f64,
        /// The Stribeck curve fitted to all observations.
        fit: StribeckFit,
    },
}

/// Whether the data show a Stribeck rise at the lowest speeds, and if so its fit.
///
/// The lowest-speed observations (|v| within [`LOW_SPEED_BAND`] of the lowest) are compared
/// with eq. (4) fitted to the others: their mean excess of sgn(v) tau over f_c + f_v |v|
/// against its standard error (the residual variance over their count, plus the variance of
/// the line at their mean speed). Above [`STRIBECK_SIGMAS`] standard errors the Stribeck curve
/// is fitted: for each v_s of a log grid from a tenth of the lowest speed to the highest, linear
/// least squares in (f_c, f_s - f_c, f_v); the v_s of least residual wins.
pub fn stribeck(obs: &[Observation]) -> StribeckTest {
    let moving: Vec<Observation> = obs.iter().copied().filter(|o| o.v != 0.0).collect();
    let Some(v_min) = moving.iter().map(|o| o.v.abs()).min_by(f64::total_cmp) else {
        return StribeckTest::Untestable;
    };
    let (low, high): (Vec<Observation>, Vec<Observation>) = moving
        .iter()
        .copied()
        .partition(|o| o.v.abs() <= LOW_SPEED_BAND * v_min);
    let Ok(line) = fit_coulomb_viscous(&high) else {
        return StribeckTest::Untestable;
    };
    let m = low.len() as f64;
    let excess = low
        .iter()
        .map(|o| sgn(o.v) * o.tau - line.f_c.value - line.f_v.value * o.v.abs())
        .sum::<f64>()
        / m;
    let u = low.iter().map(|o| o.v.abs()).sum::<f64>() / m;
    let c = line.covariance;
    let var_line = c[0][0] + 2.0 * c[0][1] * u + c[1][1] * u * u;
    let se = (line.residual_sd.powi(2) / m + var_line).sqrt();
    // A floor for data without noise (synthetic, or a bit-exact simulation): rounding is no rise.
    let scale = moving.iter().map(|o| o.tau.abs()).fold(0.0, f64::max);
    if excess <= STRIBECK_SIGMAS * se.max(1e-9 * scale) {
        return StribeckTest::NotSupported { excess, se };
    }
    match fit_stribeck(&moving) {
        Some(fit) => StribeckTest::Supported { excess, se, fit },
        None => StribeckTest::NotSupported { excess, se },
    }
}

/// Grid points of v_s in [`fit_stribeck`].
const V_S_GRID: usize = 120;

fn fit_stribeck(obs: &[Observation]) -> Option<StribeckFit> {
    let n = obs.len();
    if n < 5 {
        return None;
    }
    let v_min = obs.iter().map(|o| o.v.abs()).fold(f64::MAX, f64::min);
    let v_max = obs.iter().map(|o| o.v.abs()).fold(0.0, f64::max);
    let (lo, hi) = ((v_min / 10.0).ln(), v_max.ln());
    let solve = |v_s: f64| -> Option<(Vector3<f64>, Matrix3<f64>, f64)> {
        let row = |v: f64| Vector3::new(sgn(v), sgn(v) * (-(v / v_s).powi(2)).exp(), v);
        let mut xtx = Matrix3::zeros();
        let mut xty = Vector3::zeros();
        for o in obs {
            let x = row(o.v);
            xtx += x * x.transpose();
            xty += x * o.tau;
        }
        let inv = xtx.try_inverse()?;
        let b = inv * xty;
        let rss = obs.iter().map(|o| (o.tau - row(o.v).dot(&b)).powi(2)).sum();
        Some((b, inv, rss))
    };
    let (v_s, (b, inv, rss)) = (0..V_S_GRID)
        .map(|k| (lo + (hi - lo) * k as f64 / (V_S_GRID - 1) as f64).exp())
        .filter_map(|v_s| solve(v_s).map(|s| (v_s, s)))
        .filter(|(_, (b, _, _))| b[1] > 0.0)
        .min_by(|a, b| a.1 .2.total_cmp(&b.1 .2))?;
    let dof = n - 4;
    let s2 = rss / dof as f64;
    let t = t_975(dof);
    // f_s = b0 + b1: var = C00 + 2 C01 + C11.
    let var_fs = s2 * (inv[(0, 0)] + 2.0 * inv[(0, 1)] + inv[(1, 1)]);
    Some(StribeckFit {
        f_c: Estimate::new(b[0], s2 * inv[(0, 0)], t),
        f_s: Estimate::new(b[0] + b[1], var_fs, t),
        v_s,
        f_v: Estimate::new(b[2], s2 * inv[(2, 2)], t),
        residual_sd: s2.sqrt(),
    })
}

/// The two-sided 95 % quantile of Student's t with `dof` degrees of freedom (`dof` 0 gives
/// infinity: no error estimate).
pub fn t_975(dof: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match dof {
        0 => f64::INFINITY,
        1..=30 => TABLE[dof - 1],
        _ => {
            // Cornish-Fisher expansion about the normal quantile (error < 1e-4 above 30).
            let z: f64 = 1.959_964;
            let n = dof as f64;
            z + (z.powi(3) + z) / (4.0 * n)
                + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * n * n)
        }
    }
}

/// The energy threshold rule of Sec. II.C as the shipped configuration states it: 2 x the
/// largest E_fric (eq. (19)) seen in benign motion, rounded up to 2 significant digits [J];
/// `None` for a floor that is not positive and finite (the motor never moved).
///
/// ```
/// use frictiond::calibration::energy_threshold;
/// assert_eq!(energy_threshold(2.87e-4), Some(5.8e-4));
/// assert_eq!(energy_threshold(0.0045), Some(0.009));
/// assert_eq!(energy_threshold(0.0), None);
/// ```
pub fn energy_threshold(benign_max_j: f64) -> Option<f64> {
    (benign_max_j.is_finite() && benign_max_j > 0.0)
        .then(|| round_up_2_significant(2.0 * benign_max_j))
}

/// `x` > 0 rounded up to two significant digits (5.71e-4 -> 5.8e-4, 58 -> 58).
pub fn round_up_2_significant(x: f64) -> f64 {
    let e = x.log10().floor() as i32 - 1;
    // Divide by an exact power of ten rather than multiply by an inexact one, so that 58 / 1e5
    // is the double nearest 5.8e-4; the slack keeps an exact 5.8e-4 from becoming 5.9e-4.
    let scaled = if e >= 0 {
        x / 10f64.powi(e)
    } else {
        x * 10f64.powi(-e)
    };
    let m = (scaled * (1.0 - 1e-12)).ceil();
    if e >= 0 {
        m * 10f64.powi(e)
    } else {
        m / 10f64.powi(-e)
    }
}

/// `n` speeds log-spaced from `min` to `max` [rad/s] (`min` alone for `n` = 1).
///
/// ```
/// use frictiond::calibration::log_speeds;
/// let v = log_speeds(0.05, 0.5, 3);
/// assert!((v[1] - (0.05f64 * 0.5).sqrt()).abs() < 1e-12);
/// assert_eq!(v.len(), 3);
/// ```
pub fn log_speeds(min: f64, max: f64, n: usize) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![min],
        _ => (0..n)
            .map(|k| {
                let x = k as f64 / (n - 1) as f64;
                (min.ln() + x * (max.ln() - min.ln())).exp()
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn spec() -> ExcitationSpec {
        ExcitationSpec {
            joints: vec![0, 2],
            speeds: log_speeds(0.05, 0.5, 5),
            range: 0.3,
            settle_s: 0.1,
        }
    }

    /// Deterministic pseudo-normal noise (sum of uniforms), so a test needs no RNG crate.
    fn noise(seed: &mut u64) -> f64 {
        let mut s = 0.0;
        for _ in 0..12 {
            *seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            s += (*seed >> 11) as f64 / (1u64 << 53) as f64;
        }
        s - 6.0
    }

    fn synthetic(f_c: f64, f_v: f64, sd: f64, seed: u64) -> Vec<Observation> {
        let mut seed = seed;
        let speeds = log_speeds(0.05, 0.5, 5);
        speeds
            .iter()
            .flat_map(|&v| [v, -v])
            .map(|v| Observation {
                v,
                tau: f_c * sgn(v) + f_v * v + sd * noise(&mut seed),
            })
            .collect()
    }

    #[test]
    fn the_plan_is_continuous_and_each_sweep_crosses_the_range_at_its_speed() {
        let plan = Plan::new(&spec()).unwrap();
        assert_eq!(plan.sweeps().count(), 2 * 5 * 2);
        // Position is continuous and at rest between segments; velocity is the derivative.
        let dt = 1e-4;
        let mut prev = plan.at(0.0);
        let mut t = dt;
        while t < plan.duration_s() + 0.1 {
            let cur = plan.at(t);
            if cur.0 == prev.0 {
                let dp = (cur.1 - prev.1) / dt;
                assert!(
                    (dp - (cur.2 + prev.2) / 2.0).abs() < 2e-3,
                    "t {t}: {dp} vs {cur:?}"
                );
            } else {
                // The next joint starts where the last one rested: at its start position.
                assert!(
                    prev.1.abs() < 1e-9 && prev.2.abs() < 1e-6 && cur.1.abs() < 1e-9,
                    "t {t}: {prev:?} {cur:?}"
                );
            }
            assert!(cur.1.abs() <= 0.15 + 1e-12, "within the range: {cur:?}");
            prev = cur;
            t += dt;
        }
        assert_eq!(plan.at(plan.duration_s() + 1.0).1, 0.0);
        for i in plan.sweeps() {
            let s = plan.segments[i];
            let (a, b) = s.plateau(plan.settle_s).unwrap();
            assert!(b - a >= MIN_PLATEAU_S);
            let v = s.speed().unwrap();
            let mid = (a + b) / 2.0 - s.start_s;
            assert_eq!(s.at(mid).1, v);
            assert!(
                (s.at(s.duration_s).0 - s.to).abs() < 1e-12,
                "ends at its end"
            );
            assert!((s.at(0.0).0 - s.from).abs() < 1e-12);
        }
    }

    #[test]
    fn a_plan_refuses_what_it_cannot_do() {
        let mut s = spec();
        s.range = 0.05;
        assert!(matches!(
            Plan::new(&s),
            Err(PlanError::PlateauTooShort { .. })
        ));
        let mut s = spec();
        s.speeds = vec![0.1, 0.1];
        assert_eq!(Plan::new(&s), Err(PlanError::OneSpeed));
        let mut s = spec();
        s.speeds = vec![0.1, -0.1];
        assert_eq!(Plan::new(&s), Err(PlanError::BadSpeed(-0.1)));
        let mut s = spec();
        s.joints.clear();
        assert_eq!(Plan::new(&s), Err(PlanError::NoJoints));
    }

    #[test]
    fn a_stop_brings_the_joint_to_rest_smoothly() {
        let stop = Stop::new(-0.05, -0.4);
        let (mut p0, mut v0) = stop.at(0.0);
        assert_eq!((p0, v0), (-0.05, -0.4));
        let dt = 1e-4;
        let mut s = dt;
        while s <= stop.duration_s() + 0.01 {
            let (p, v) = stop.at(s);
            assert!(((p - p0) / dt - (v + v0) / 2.0).abs() < 1e-3);
            assert!(
                (v - v0).abs() <= SWEEP_ACCEL * dt * 1.01,
                "bounded deceleration"
            );
            (p0, v0) = (p, v);
            s += dt;
        }
        assert_eq!(v0, 0.0);
    }

    #[test]
    fn the_accumulator_gives_the_mean_speed_and_friction_across_gaps() {
        let mut acc = PlateauAccumulator::new(0.01);
        let mut chunks = 0;
        for k in 0..3000 {
            let t = k as f64 / 3000.0;
            if k == 1500 {
                acc.gap();
            }
            // Standing still over the gap: only the distance of the moving samples counts.
            let theta = if k < 1500 { 0.2 * t } else { 0.2 * t + 0.5 };
            chunks += usize::from(acc.push(t, theta, 3.0 + 0.1 * (k % 2) as f64).is_some());
        }
        let m = acc.mean().unwrap();
        assert!((m.v - 0.2).abs() < 1e-9, "{m:?}");
        assert!((m.tau - 3.05).abs() < 1e-12);
        assert!((m.tau_sd - 0.05).abs() < 1e-9);
        assert!(m.steady());
        assert!(chunks > 90);
    }

    #[test]
    fn a_plateau_that_stuck_is_not_steady() {
        let mut acc = PlateauAccumulator::new(0.01);
        for k in 0..300 {
            let t = k as f64 / 3000.0;
            let theta = if k < 150 { 0.1 * t } else { 0.005 };
            acc.push(t, theta, 1.0);
        }
        assert!(!acc.mean().unwrap().steady());
    }

    #[test]
    fn exact_data_give_the_parameters_exactly() {
        let fit = fit_coulomb_viscous(&synthetic(6.731, 24.22, 0.0, 1)).unwrap();
        assert!((fit.f_c.value - 6.731).abs() < 1e-12);
        assert!((fit.f_v.value - 24.22).abs() < 1e-12);
        assert!(fit.f_c.half_width < 1e-9);
        assert!(matches!(
            stribeck(&synthetic(6.731, 24.22, 0.0, 1)),
            StribeckTest::NotSupported { .. }
        ));
    }

    #[test]
    fn degenerate_data_are_refused() {
        let one_speed = [0.1, -0.1, 0.1, -0.1].map(|v| Observation { v, tau: v });
        assert_eq!(fit_coulomb_viscous(&one_speed), Err(FitError::Singular));
        let two = [0.1, -0.2].map(|v| Observation { v, tau: v });
        assert_eq!(
            fit_coulomb_viscous(&two),
            Err(FitError::TooFew { have: 2, need: 3 })
        );
        assert_eq!(stribeck(&two), StribeckTest::Untestable);
    }

    #[test]
    fn the_interval_covers_the_truth_about_95_percent_of_the_time() {
        let trials = 400;
        let mut covered = (0, 0);
        for seed in 0..trials {
            let fit = fit_coulomb_viscous(&synthetic(4.446, 3.82, 0.05, seed)).unwrap();
            covered.0 += usize::from(fit.f_c.contains(4.446));
            covered.1 += usize::from(fit.f_v.contains(3.82));
        }
        // Binomial(400, 0.95): 380 +- 4.4; 3.5 sigma either way.
        for c in [covered.0, covered.1] {
            assert!((365..=395).contains(&c), "{covered:?} of {trials}");
        }
    }

    #[test]
    fn a_stribeck_rise_is_found_and_fitted() {
        let (f_c, f_s, v_s, f_v) = (3.0, 4.5, 0.03, 2.0);
        let mut seed = 7;
        let obs: Vec<Observation> = log_speeds(0.01, 0.5, 8)
            .iter()
            .flat_map(|&v| [v, -v])
            .map(|v| {
                let g = f_c + (f_s - f_c) * (-(v / v_s).powi(2)).exp();
                Observation {
                    v,
                    tau: sgn(v) * g + f_v * v + 0.005 * noise(&mut seed),
                }
            })
            .collect();
        let StribeckTest::Supported { excess, se, fit } = stribeck(&obs) else {
            panic!("{:?}", stribeck(&obs));
        };
        assert!(excess > 3.0 * se);
        assert!((fit.f_c.value - f_c).abs() < 0.05, "{fit:?}");
        assert!((fit.f_s.value - f_s).abs() < 0.15, "{fit:?}");
        assert!((fit.v_s - v_s).abs() < 0.01, "{fit:?}");
        assert!((fit.f_v.value - f_v).abs() < 0.1, "{fit:?}");
        assert!((fit.eval(0.2) - (f_c + f_v * 0.2)).abs() < 0.05);
    }

    #[test]
    fn the_threshold_rule_rounds_up_to_two_significant_digits() {
        assert_eq!(round_up_2_significant(5.71e-4), 5.8e-4);
        assert_eq!(round_up_2_significant(5.8e-4), 5.8e-4);
        assert_eq!(round_up_2_significant(0.0123), 0.013);
        assert_eq!(round_up_2_significant(1.0), 1.0);
        assert_eq!(round_up_2_significant(123.4), 130.0);
        assert_eq!(energy_threshold(4.45e-3), Some(8.9e-3));
        assert_eq!(energy_threshold(f64::NAN), None);
    }

    #[test]
    fn t_quantiles_approach_the_normal() {
        assert_eq!(t_975(8), 2.306);
        assert!((t_975(31) - 2.040).abs() < 1e-3);
        assert!((t_975(120) - 1.980).abs() < 1e-3);
        assert!(t_975(0).is_infinite());
    }

    proptest! {
        #[test]
        fn noisy_synthetic_data_are_recovered_within_their_standard_errors(
            f_c in 0.5f64..10.0,
            f_v in 0.5f64..30.0,
            sd in 0.001f64..0.1,
            seed in 0u64..1000,
        ) {
            let fit = fit_coulomb_viscous(&synthetic(f_c, f_v, sd, seed)).unwrap();
            // Against the true standard errors (the design's (X^T X)^-1 times the true noise):
            // a miss by 5 of them is a 1-in-10^6 event, so the property never flakes.
            let s2 = fit.residual_sd.powi(2);
            let true_se = |c: f64| (c / s2).sqrt() * sd;
            prop_assert!((fit.f_c.value - f_c).abs() <= 5.0 * true_se(fit.covariance[0][0]));
            prop_assert!((fit.f_v.value - f_v).abs() <= 5.0 * true_se(fit.covariance[1][1]));
            // The interval is as wide as the noise says, within what 8 degrees of freedom allow.
            let ratio = fit.f_c.se / true_se(fit.covariance[0][0]);
            prop_assert!(ratio > 0.1 && ratio < 3.0, "{ratio}");
        }
    }
}
