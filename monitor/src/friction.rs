//! The online friction identification against the calibration: frictiond identifies f_c and
//! f_v per motor while it runs (recursive least squares with forgetting,
//! daemon/src/online_friction.rs) and publishes them with their standard errors in every
//! `LoopStats`, beside the calibrated values (`robot.f_c`, `robot.f_v`) and the drift alert's
//! mask. The monitor shows each as a ratio to its calibrated value (1.00x: as calibrated) and
//! keeps the ratios of the last [`TREND_NS`] for the live screen's trend.
//!
//! ```
//! use frictiond_contract::LoopStats;
//! use frictionmon::friction::{drift_motors, fmt_ratio, ratio, Trend};
//! assert_eq!(ratio(2.6, 2.0), Some(1.3));
//! assert_eq!(fmt_ratio(ratio(2.6, 2.0)), "1.30x");
//! assert_eq!(ratio(2.6, 0.0), None, "not calibrated");
//! assert_eq!(drift_motors(0b101), [1, 3]);
//! let mut trend = Trend::default();
//! let mut s = LoopStats::zeroed();
//! s.f_c_calibrated[0] = 2.0;
//! for k in 0..300u64 {
//!     s.stamp_ns = k * 100_000_000; // 10 Hz for 30 s
//!     s.f_c_hat[0] = if k < 150 { 2.0 } else { 2.5 };
//!     trend.push(&s);
//! }
//! assert_eq!(trend.bins(0, 2), [Some(1.0), Some(1.25)]);
//! assert_eq!(trend.bins(1, 2), [None, None], "motor 2 is not calibrated");
//! ```

use std::collections::VecDeque;

use frictiond_contract::{LoopStats, MAX_JOINTS};

/// The span of the live trend [ns].
pub const TREND_NS: u64 = 30_000_000_000;

/// `identified / calibrated`, `None` when the calibrated value is 0 (or not finite): nothing
/// to compare with.
pub fn ratio(identified: f64, calibrated: f64) -> Option<f64> {
    (calibrated != 0.0 && calibrated.is_finite()).then(|| identified / calibrated)
}

/// `f_c_hat / f_c_calibrated` per motor of `s` (see [`ratio`]).
pub fn f_c_ratios(s: &LoopStats) -> [Option<f64>; MAX_JOINTS] {
    core::array::from_fn(|i| ratio(s.f_c_hat[i], s.f_c_calibrated[i]))
}

/// A ratio as the screen and the summary show it: `1.23x`, `-` for none (or not finite).
pub fn fmt_ratio(r: Option<f64>) -> String {
    r.filter(|r| r.is_finite())
        .map_or_else(|| "-".into(), |r| format!("{r:.2}x"))
}

/// The motors (1-based) whose bit is set in a `friction_drift` mask, in order; bits beyond
/// the active motors included (the mask comes from another process).
pub fn drift_motors(mask: u32) -> Vec<u32> {
    (0..32)
        .filter(|i| mask & (1 << i) != 0)
        .map(|i| i + 1)
        .collect()
}

/// The ratios `f_c_hat / f_c_calibrated` of the `LoopStats` of the last [`TREND_NS`] (by their
/// stamps), for the live screen's trend.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trend {
    /// (stamp [ns], ratio per motor), oldest first.
    samples: VecDeque<(u64, [Option<f64>; MAX_JOINTS])>,
}

impl Trend {
    /// Folds one `LoopStats`; drops what is older than [`TREND_NS`] before it.
    pub fn push(&mut self, s: &LoopStats) {
        let start = s.stamp_ns.saturating_sub(TREND_NS);
        while self.samples.front().is_some_and(|(t, _)| *t <= start) {
            self.samples.pop_front();
        }
        self.samples.push_back((s.stamp_ns, f_c_ratios(s)));
    }

    /// Forgets everything (a daemon restart).
    pub fn clear(&mut self) {
        self.samples.clear();
    }

    /// The ratio of `motor` (0-based) over [`TREND_NS`] up to the newest sample, in `n` equal
    /// bins, oldest first: the mean of the finite ratios in each, `None` for a bin without one.
    pub fn bins(&self, motor: usize, n: usize) -> Vec<Option<f64>> {
        let mut sums = vec![(0.0, 0u32); n];
        let Some(&(newest, _)) = self.samples.back() else {
            return vec![None; n];
        };
        let start = newest.saturating_sub(TREND_NS);
        for (t, r) in &self.samples {
            let Some(v) = r.get(motor).copied().flatten().filter(|v| v.is_finite()) else {
                continue;
            };
            let bin = (t.saturating_sub(start) as u128 * n as u128 / TREND_NS as u128) as usize;
            if let Some(b) = sums.get_mut(bin.min(n.saturating_sub(1))) {
                b.0 += v;
                b.1 += 1;
            }
        }
        sums.into_iter()
            .map(|(sum, k)| (k > 0).then(|| sum / f64::from(k)))
            .collect()
    }
}
