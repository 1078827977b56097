//! The robot's sensors as a bridge reads them: motor encoders (quantised theta_m), strain-gauge
//! joint torque sensors (tau of eq. (23) plus seeded Gaussian noise and a fixed offset), and an
//! optional transport delay of whole samples.
//!
//! - Encoder: theta_m,meas = r round(theta_m / r), r = `plant.encoder_resolution` \[rad\]
//!   (0: ideal).
//! - Torque: tau_meas = tau + offset + sigma n, n ~ N(0, 1) drawn per joint and sample from a
//!   xoshiro256++ generator seeded with `plant.seed`; sigma = `plant.torque_noise` \[Nm\], offset =
//!   `plant.torque_offset` \[Nm\]. The same seed gives the same noise, bit for bit.
//! - Transport delay: [`DelayLine`] hands out each sample `plant.delay_samples` cycles after it was
//!   taken (its seq and stamp unchanged), from a buffer allocated once.
//!
//! ```
//! use frictiond_model::dynamics::V7;
//! use hal_sim::sensors::{DelayLine, Sensors};
//! let mut sensors = Sensors::new(7, 0.5, 0.0, [0.1; 7], 42);
//! let (theta_m, tau) = sensors.measure(&V7::repeat(1.26), &V7::repeat(2.0));
//! assert_eq!(theta_m[0], 1.5); // quantised to 0.5 rad steps
//! assert_eq!(tau[3], 2.1); // no noise, offset 0.1 Nm
//! let mut line = DelayLine::new(2);
//! assert_eq!(line.push(1u64), None);
//! assert_eq!(line.push(2), None);
//! assert_eq!(line.push(3), Some(1));
//! ```

use frictiond_contract::MAX_JOINTS;
use frictiond_model::dynamics::V7;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Encoders and torque sensors of the active joints.
#[derive(Debug, Clone)]
pub struct Sensors {
    n_joints: usize,
    resolution: f64,
    noise: f64,
    offset: [f64; MAX_JOINTS],
    rng: Xoshiro256PlusPlus,
}

impl Sensors {
    /// Sensors of `n_joints` joints: encoder quantum `resolution` \[rad\], torque noise standard
    /// deviation `noise` \[Nm\], torque `offset` per joint \[Nm\], noise `seed`.
    pub fn new(
        n_joints: usize,
        resolution: f64,
        noise: f64,
        offset: [f64; MAX_JOINTS],
        seed: u64,
    ) -> Self {
        Self {
            n_joints: n_joints.min(MAX_JOINTS),
            resolution,
            noise,
            offset,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
        }
    }

    /// Measured motor positions \[rad\] and joint torques \[Nm\] of the true `theta_m` and `tau`;
    /// entries of inactive joints are 0.
    pub fn measure(&mut self, theta_m: &V7, tau: &V7) -> ([f64; MAX_JOINTS], [f64; MAX_JOINTS]) {
        let mut theta_out = [0.0; MAX_JOINTS];
        let mut tau_out = [0.0; MAX_JOINTS];
        for i in 0..self.n_joints {
            theta_out[i] = if self.resolution > 0.0 {
                (theta_m[i] / self.resolution).round() * self.resolution
            } else {
                theta_m[i]
            };
            let n: f64 = StandardNormal.sample(&mut self.rng);
            tau_out[i] = tau[i] + self.offset[i] + self.noise * n;
        }
        (theta_out, tau_out)
    }
}

/// A fixed transport delay of whole items (samples), preallocated.
#[derive(Debug, Clone)]
pub struct DelayLine<T> {
    buf: Vec<Option<T>>,
    head: usize,
}

impl<T: Copy> DelayLine<T> {
    /// A line that delays by `delay` pushes (0: none).
    pub fn new(delay: usize) -> Self {
        Self {
            buf: vec![None; delay],
            head: 0,
        }
    }

    /// Puts `item` in and returns the one pushed `delay` pushes ago (the item itself for no
    /// delay; nothing until the line has filled).
    pub fn push(&mut self, item: T) -> Option<T> {
        if self.buf.is_empty() {
            return Some(item);
        }
        let out = self.buf[self.head].replace(item);
        self.head = (self.head + 1) % self.buf.len();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_seed_gives_the_same_noise_and_another_seed_other_noise() {
        let draw = |seed| {
            let mut s = Sensors::new(7, 0.0, 0.05, [0.0; 7], seed);
            (0..100)
                .flat_map(|_| s.measure(&V7::zeros(), &V7::zeros()).1)
                .map(f64::to_bits)
                .collect::<Vec<_>>()
        };
        assert_eq!(draw(1), draw(1));
        assert_ne!(draw(1), draw(2));
    }

    #[test]
    fn torque_noise_has_the_configured_spread_and_offset() {
        let mut s = Sensors::new(7, 0.0, 0.05, [0.3; 7], 9);
        let n = 20_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for _ in 0..n {
            let x = s.measure(&V7::zeros(), &V7::repeat(1.0)).1[2] - 1.3;
            sum += x;
            sq += x * x;
        }
        let mean = sum / n as f64;
        let sd = (sq / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 0.003, "{mean}");
        assert!((sd - 0.05).abs() < 0.002, "{sd}");
    }

    #[test]
    fn encoder_quantises_and_inactive_joints_read_zero() {
        let mut s = Sensors::new(3, 1e-3, 0.0, [0.0; 7], 1);
        let (theta, tau) = s.measure(&V7::repeat(0.12345), &V7::repeat(5.0));
        assert!((theta[0] - 0.123).abs() < 1e-15);
        assert_eq!(theta[3], 0.0);
        assert_eq!(tau[6], 0.0);
    }

    #[test]
    fn delay_line_delays_by_whole_items() {
        let mut line = DelayLine::new(3);
        let out: Vec<_> = (1..=6).map(|i| line.push(i)).collect();
        assert_eq!(out, [None, None, None, Some(1), Some(2), Some(3)]);
        let mut none = DelayLine::new(0);
        assert_eq!(none.push(7), Some(7));
    }
}
