//! SplitMix64 (Steele, Lea, Flood 2014): a small seeded generator for the deterministic joint
//! states that tests, benches and the reference comparisons draw (the C++ Pinocchio bench uses
//! the same one, so both sides see the same states).
//!
//! ```
//! use frictiond_model::splitmix::SplitMix64;
//! let mut a = SplitMix64(7);
//! let x = a.range(-1.0, 1.0);
//! assert!((-1.0..1.0).contains(&x));
//! assert_eq!(SplitMix64(7).range(-1.0, 1.0), x, "seeded: the same sequence");
//! ```

use crate::vector::V7;

/// The generator's state.
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// Uniform in [0, 1), 53 bits.
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }

    /// A joint-space vector, each entry uniform in [lo, hi).
    pub fn v7(&mut self, lo: f64, hi: f64) -> V7 {
        V7::from_fn(|_, _| self.range(lo, hi))
    }
}
