//! The shutdown ramp: after a stop request the compensation scale falls linearly from 1 to 0
//! over `safety.shutdown_ramp_s`, then the loop ends (and publishes HOLD).
//!
//! ```
//! use frictiond::shutdown::ShutdownRamp;
//! let mut r = ShutdownRamp::new(1_000); // 1 us ramp
//! assert_eq!(r.scale(false, 5), (1.0, false));
//! assert_eq!(r.scale(true, 10), (1.0, false)); // asked at 10 ns
//! assert_eq!(r.scale(true, 510), (0.5, false));
//! assert_eq!(r.scale(true, 1_010), (0.0, true));
//! ```

/// The ramp's state: not asked yet, or asked at a time.
#[derive(Debug, Clone, Copy)]
pub struct ShutdownRamp {
    ramp_ns: u64,
    since_ns: Option<u64>,
}

impl ShutdownRamp {
    /// A ramp of `ramp_ns` (0: stop at once).
    pub fn new(ramp_ns: u64) -> Self {
        Self {
            ramp_ns,
            since_ns: None,
        }
    }

    /// (compensation scale, done) at `now_ns`, `requested` telling whether a stop was asked
    /// for; the ramp starts at the first call that says so and then runs to its end.
    pub fn scale(&mut self, requested: bool, now_ns: u64) -> (f64, bool) {
        if !requested && self.since_ns.is_none() {
            return (1.0, false);
        }
        let since = *self.since_ns.get_or_insert(now_ns);
        let elapsed = now_ns.saturating_sub(since);
        if self.ramp_ns == 0 || elapsed >= self.ramp_ns {
            return (0.0, true);
        }
        (1.0 - elapsed as f64 / self.ramp_ns as f64, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ramp_is_linear_monotone_and_ends() {
        let mut r = ShutdownRamp::new(50_000_000);
        let mut last = 1.0;
        let mut t = 1_000;
        assert_eq!(r.scale(true, t), (1.0, false));
        loop {
            t += 333_333;
            let (s, done) = r.scale(true, t);
            assert!(s <= last && (0.0..=1.0).contains(&s));
            let expected = 1.0 - (t - 1_000) as f64 / 50e6;
            assert!(done || (s - expected).abs() < 1e-12);
            last = s;
            if done {
                assert_eq!(s, 0.0);
                assert!(t - 1_000 >= 50_000_000);
                break;
            }
        }
    }

    #[test]
    fn a_zero_ramp_stops_at_once_and_a_started_ramp_cannot_be_taken_back() {
        assert_eq!(ShutdownRamp::new(0).scale(true, 7), (0.0, true));
        let mut r = ShutdownRamp::new(100);
        r.scale(true, 0);
        assert_eq!(r.scale(false, 50), (0.5, false));
    }
}
