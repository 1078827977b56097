//! Fixed bucket edges of [`Histogram`] and the allocation-free operations on it.
//!
//! Edges (nanoseconds): 16 linear buckets of 16 ns cover [0, 256); above that every power of two
//! [2^e, 2^(e+1)), e = 8..27, is split into 16 equal sub-buckets, so a bucket is at most 1/16 of its
//! lower edge wide and a percentile read at the bucket midpoint is within 3.2 % (or 8 ns below
//! 256 ns). The last bucket also takes every value of 2^28 ns (268 ms) and above.
//!
//! ```
//! use frictiond_contract::Histogram;
//! use frictiond_contract::histogram::{percentile_ns, record};
//! let mut h = Histogram::zeroed();
//! for v in 1..=1000 {
//!     record(&mut h, v * 1000);
//! }
//! let p50 = percentile_ns(&h, 0.5).unwrap() as f64;
//! assert!((p50 - 500_000.0).abs() / 500_000.0 < 0.05);
//! ```

use crate::payloads::{Histogram, HIST_BUCKETS};

const LINEAR_BUCKETS: usize = 16;
const LINEAR_WIDTH_NS: u64 = 16;
const FIRST_EXP: u32 = 8;
const SUB_BITS: u32 = 4;

/// Bucket index of a value [ns]; negative values go to bucket 0.
pub const fn bucket_index(v_ns: i64) -> usize {
    if v_ns < (LINEAR_BUCKETS as i64) * (LINEAR_WIDTH_NS as i64) {
        if v_ns < 0 {
            return 0;
        }
        return (v_ns as u64 / LINEAR_WIDTH_NS) as usize;
    }
    let v = v_ns as u64;
    let e = 63 - v.leading_zeros();
    let sub = ((v >> (e - SUB_BITS)) & ((1 << SUB_BITS) - 1)) as usize;
    let idx = LINEAR_BUCKETS + ((e - FIRST_EXP) as usize) * (1 << SUB_BITS) + sub;
    if idx >= HIST_BUCKETS {
        HIST_BUCKETS - 1
    } else {
        idx
    }
}

/// Lower edge of bucket `i` [ns].
pub const fn bucket_lower_ns(i: usize) -> u64 {
    if i < LINEAR_BUCKETS {
        return i as u64 * LINEAR_WIDTH_NS;
    }
    let k = i - LINEAR_BUCKETS;
    let e = FIRST_EXP + (k >> SUB_BITS) as u32;
    let sub = (k & ((1 << SUB_BITS) - 1)) as u64;
    (1u64 << e) + sub * (1u64 << (e - SUB_BITS))
}

/// Upper edge of bucket `i` [ns] (exclusive; the last bucket is open above).
pub const fn bucket_upper_ns(i: usize) -> u64 {
    bucket_lower_ns(i + 1)
}

/// Adds one value [ns].
pub fn record(h: &mut Histogram, v_ns: i64) {
    if h.count == 0 {
        h.min_ns = v_ns;
        h.max_ns = v_ns;
    } else {
        h.min_ns = h.min_ns.min(v_ns);
        h.max_ns = h.max_ns.max(v_ns);
    }
    h.count += 1;
    h.sum_ns = h.sum_ns.saturating_add(v_ns);
    h.buckets[bucket_index(v_ns)] += 1;
}

/// Mean [ns], `None` when empty.
pub fn mean_ns(h: &Histogram) -> Option<f64> {
    (h.count > 0).then(|| h.sum_ns as f64 / h.count as f64)
}

/// The `q`-quantile (0..=1) [ns] at the midpoint of its bucket, clamped to [min, max];
/// `None` when empty.
pub fn percentile_ns(h: &Histogram, q: f64) -> Option<u64> {
    if h.count == 0 {
        return None;
    }
    let rank = ((q.clamp(0.0, 1.0) * h.count as f64).ceil() as u64).max(1);
    let mut seen = 0u64;
    for (i, &c) in h.buckets.iter().enumerate() {
        seen += c;
        if seen >= rank {
            let mid = if i == HIST_BUCKETS - 1 {
                bucket_lower_ns(i)
            } else {
                (bucket_lower_ns(i) + bucket_upper_ns(i)) / 2
            };
            let lo = h.min_ns.max(0) as u64;
            let hi = h.max_ns.max(0) as u64;
            return Some(mid.clamp(lo, hi));
        }
    }
    Some(h.max_ns.max(0) as u64)
}

/// Counts recorded in `newer` but not in `older` (both cumulative), for windowed statistics.
/// Min and max are those of `newer` since windowed extremes are not recoverable.
pub fn difference(newer: &Histogram, older: &Histogram) -> Histogram {
    let mut d = *newer;
    d.count = newer.count.saturating_sub(older.count);
    d.sum_ns = newer.sum_ns.saturating_sub(older.sum_ns);
    for (b, o) in d.buckets.iter_mut().zip(older.buckets.iter()) {
        *b = b.saturating_sub(*o);
    }
    d
}

/// Distribution of one measured duration over a window.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Dist {
    /// Values in the window.
    pub count: u64,
    /// Mean [ns].
    pub mean_ns: Option<f64>,
    /// Median [ns] (bucket midpoint, within 3.2 %).
    pub p50_ns: Option<u64>,
    /// 99th percentile [ns].
    pub p99_ns: Option<u64>,
    /// 99.9th percentile [ns].
    pub p999_ns: Option<u64>,
    /// Largest value [ns]: the upper edge of the highest non-empty bucket of the window,
    /// at most the since-start maximum (so within one bucket, 6.25 %, of the true one).
    pub max_ns: Option<u64>,
    /// Lower edge of the highest non-empty bucket [ns]: the true maximum is at least this.
    pub max_floor_ns: Option<u64>,
}

/// [`Dist`] of the window histogram `w`, `cumulative` being the since-start histogram it was
/// taken from (for the maximum).
pub fn dist(w: &Histogram, cumulative: &Histogram) -> Dist {
    let top = w
        .buckets
        .iter()
        .rposition(|&c| c > 0)
        .filter(|_| w.count > 0);
    let cum_max = cumulative.max_ns.max(0) as u64;
    let max_ns = (w.count > 0).then(|| match top {
        Some(i) if i + 1 < HIST_BUCKETS => bucket_upper_ns(i).min(cum_max),
        _ => cum_max,
    });
    let max_floor_ns = top.map(|i| bucket_lower_ns(i).min(cum_max));
    Dist {
        count: w.count,
        mean_ns: mean_ns(w),
        p50_ns: percentile_ns(w, 0.5),
        p99_ns: percentile_ns(w, 0.99),
        p999_ns: percentile_ns(w, 0.999),
        max_ns,
        max_floor_ns,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn edges_are_contiguous_and_increasing() {
        assert_eq!(bucket_lower_ns(0), 0);
        assert_eq!(bucket_lower_ns(LINEAR_BUCKETS), 256);
        for i in 0..HIST_BUCKETS - 1 {
            assert!(bucket_lower_ns(i) < bucket_upper_ns(i));
            assert_eq!(
                bucket_index(bucket_lower_ns(i) as i64),
                i,
                "lower edge of {i}"
            );
            assert_eq!(bucket_index(bucket_upper_ns(i) as i64 - 1), i, "top of {i}");
        }
        assert_eq!(bucket_lower_ns(HIST_BUCKETS), 1 << 28);
        assert_eq!(bucket_index(i64::MAX), HIST_BUCKETS - 1);
        assert_eq!(bucket_index(-5), 0);
    }

    #[test]
    fn bucket_width_is_at_most_a_sixteenth_of_its_lower_edge() {
        for i in LINEAR_BUCKETS..HIST_BUCKETS {
            let w = bucket_upper_ns(i) - bucket_lower_ns(i);
            assert!(w * 16 <= bucket_lower_ns(i), "bucket {i}");
        }
    }

    proptest! {
        #[test]
        fn percentiles_are_within_5_percent(values in prop::collection::vec(300i64..100_000_000, 1..400), q in 0.0f64..1.0) {
            let mut h = Histogram::zeroed();
            for &v in &values { record(&mut h, v); }
            let mut sorted = values.clone();
            sorted.sort_unstable();
            let rank = ((q * sorted.len() as f64).ceil() as usize).max(1);
            let exact = sorted[rank - 1] as f64;
            let est = percentile_ns(&h, q).unwrap() as f64;
            prop_assert!((est - exact).abs() <= 0.05 * exact, "q {} exact {} est {}", q, exact, est);
            prop_assert_eq!(h.count, values.len() as u64);
            prop_assert_eq!(h.max_ns, *sorted.last().unwrap());
        }
    }

    #[test]
    fn difference_isolates_the_newer_values() {
        let mut h = Histogram::zeroed();
        record(&mut h, 1_000);
        let old = h;
        record(&mut h, 50_000);
        let d = difference(&h, &old);
        assert_eq!(d.count, 1);
        assert_eq!(d.buckets[bucket_index(50_000)], 1);
        assert_eq!(d.buckets[bucket_index(1_000)], 0);
    }
}
