//! The clocks of the timing modes as arithmetic: the fixed grid of period mode (targets,
//! latency, overruns, skipped slots) and the spin window of sample mode. No clock is read
//! here; the shell passes the times it measured.
//!
//! ```
//! use frictiond::pacer::Pacer;
//! let mut p = Pacer::new(1_000, 100); // start at 1 us, period 100 ns
//! assert_eq!(p.target_ns(), 1_100);
//! assert_eq!(p.wake(1_103).latency_ns, 3);
//! assert!(!p.advance(1_150)); // done in time: the next target is the next slot
//! assert_eq!(p.target_ns(), 1_200);
//! assert!(p.advance(1_420)); // overran two slots: they are skipped, the grid is kept
//! assert_eq!(p.target_ns(), 1_500);
//! ```

use crate::cycle::{signed_gap, Wake};

/// The fixed grid of period mode: targets `start + k period`, never drifting.
#[derive(Debug, Clone, Copy)]
pub struct Pacer {
    period_ns: u64,
    next_ns: u64,
}

impl Pacer {
    /// A grid starting at `start_ns`, first target one period later.
    pub fn new(start_ns: u64, period_ns: u64) -> Self {
        Self {
            period_ns,
            next_ns: start_ns + period_ns,
        }
    }

    /// When the next cycle should wake [ns].
    pub fn target_ns(&self) -> u64 {
        self.next_ns
    }

    /// The wake measured at `at_ns`, against the target.
    pub fn wake(&self, at_ns: u64) -> Wake {
        Wake {
            at_ns,
            latency_ns: signed_gap(at_ns, self.next_ns),
        }
    }

    /// Moves to the next slot after a cycle that ended at `now_ns`; if that slot has passed
    /// already, skips to the first slot still ahead and returns true (an overrun).
    pub fn advance(&mut self, now_ns: u64) -> bool {
        self.next_ns += self.period_ns;
        if now_ns <= self.next_ns {
            return false;
        }
        self.next_ns += (now_ns - self.next_ns).div_ceil(self.period_ns) * self.period_ns;
        true
    }
}

/// Sample mode with `timing.spin_us`: when to start polling for the next sample and until
/// when, from the time the last one was taken.
#[derive(Debug, Clone, Copy)]
pub struct SpinWindow {
    period_ns: u64,
    spin_ns: u64,
    expected_ns: Option<u64>,
}

impl SpinWindow {
    /// Spinning `spin_ns` before each expected sample (0: never spin, wait for the event).
    pub fn new(period_ns: u64, spin_ns: u64) -> Self {
        Self {
            period_ns,
            spin_ns,
            expected_ns: None,
        }
    }

    /// (start, deadline) of the poll for the next sample [ns]: from `spin_ns` before it is
    /// expected to half a period after. None: wait for the event (no spin configured, or the
    /// last cycle had no sample, so the stream is irregular).
    pub fn window(&self) -> Option<(u64, u64)> {
        let exp = self.expected_ns.filter(|_| self.spin_ns > 0)?;
        Some((exp.saturating_sub(self.spin_ns), exp + self.period_ns / 2))
    }

    /// A cycle took a sample at `at_ns` (or none): the next is expected a period later.
    pub fn taken(&mut self, at_ns: Option<u64>) {
        self.expected_ns = at_ns.map(|t| t + self.period_ns);
    }

    /// Whether a cycle that woke at `at_ns` and ended at `now_ns` overran the period.
    pub fn overran(&self, at_ns: u64, now_ns: u64) -> bool {
        now_ns > at_ns + self.period_ns
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_never_drifts_and_overruns_skip_whole_slots() {
        let period = 333_333;
        let mut p = Pacer::new(10, period);
        for k in 1..=1000u64 {
            assert_eq!(p.target_ns(), 10 + k * period);
            // Each cycle ends a little after its target: late but in time.
            assert!(!p.advance(p.target_ns() + 1_000));
        }
        let before = p.target_ns();
        // A cycle ending 2.5 periods after its target skips the two slots that passed.
        assert!(p.advance(before + period * 5 / 2));
        assert_eq!(p.target_ns(), before + 3 * period);
        assert_eq!((p.target_ns() - 10) % period, 0, "on the grid");
        // Ending exactly on the next slot is in time.
        let t = p.target_ns();
        assert!(!p.advance(t + period));
    }

    #[test]
    fn wake_latency_is_signed() {
        let p = Pacer::new(0, 1_000);
        assert_eq!(p.wake(1_250).latency_ns, 250);
        assert_eq!(p.wake(900).latency_ns, -100);
    }

    #[test]
    fn the_spin_window_follows_the_last_sample_and_gives_up_on_an_irregular_stream() {
        let mut w = SpinWindow::new(1_000, 200);
        assert_eq!(w.window(), None, "nothing seen yet: wait for the event");
        w.taken(Some(5_000));
        assert_eq!(w.window(), Some((5_800, 6_500)));
        w.taken(None);
        assert_eq!(w.window(), None);
        let no_spin = {
            let mut w = SpinWindow::new(1_000, 0);
            w.taken(Some(5_000));
            w
        };
        assert_eq!(no_spin.window(), None);
        assert!(w.overran(0, 1_001) && !w.overran(0, 1_000));
    }
}
