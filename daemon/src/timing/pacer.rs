//! The clocks of the timing modes as arithmetic: the fixed grid of period mode (targets,
//! latency, overruns, skipped slots), the phase lock that steers that grid onto the bridge's
//! sample stamps, and the spin window of sample mode. No clock is read here; the shell passes
//! the times it measured.
//!
//! ```
//! use frictiond::timing::Pacer;
//! let mut p = Pacer::new(1_000, 100); // start at 1 us, period 100 ns
//! assert_eq!(p.target_ns(), 1_100);
//! assert_eq!(p.wake(1_103).latency_ns, 3);
//! assert!(!p.advance(1_150)); // done in time: the next target is the next slot
//! assert_eq!(p.target_ns(), 1_200);
//! assert!(p.advance(1_420)); // overran two slots: they are skipped, the grid is kept
//! assert_eq!(p.target_ns(), 1_500);
//! ```

use frictiond_contract::{PACING_FREE, PACING_LOCKED};

use super::{signed_gap, Wake};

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
            ..Wake::default()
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

impl Pacer {
    /// Moves the next target by `delta_ns` (the phase lock's correction); the grid stays fixed
    /// from there on.
    pub fn shift(&mut self, delta_ns: i64) {
        self.next_ns = self.next_ns.saturating_add_signed(delta_ns);
    }
}

/// Regular samples in a row before the grid is steered.
const LOCK_ACQUIRE: u32 = 16;
/// Once locked, each regular gap adds one to the lock's score up to this; a stamp off the grid
/// costs [`LOCK_OFF_GRID_COST`], and the lock lets go below [`LOCK_ACQUIRE`]. A bridge paused
/// now and then keeps the lock; a stream at another rate, half of whose stamps are off the
/// grid, loses it within a few samples.
const LOCK_SCORE_MAX: u32 = 2 * LOCK_ACQUIRE;
/// See [`LOCK_SCORE_MAX`].
const LOCK_OFF_GRID_COST: u32 = LOCK_ACQUIRE / 2;
/// Cycles in a row without a new sample after which the lock lets go.
const LOCK_SILENT: u32 = 3;
/// A sample gap counts as regular within this fraction of a period of a whole number (1 to
/// 3) of periods: a missed or dropped sample keeps the phase, a different rate does not.
const LOCK_GAP_TOLERANCE: u64 = 4;
/// Longest regular gap, in periods.
const LOCK_GAP_MAX: u64 = 3;
/// The stream's rate error is averaged over this many gaps (an EMA of each gap's distance from
/// whole periods: jitter cancels out of it, a different rate does not).
const LOCK_RATE_DIV: i64 = 64;
/// Each gap's distance enters the average clipped to this many slews: one late stamp (a
/// pause of the host: +j, then -j on the next gap) moves it by at most slew / 4, below the
/// limit, while a rate off by more than the slew still averages above it.
const LOCK_RATE_CLIP: i64 = 16;
/// The steering gain is 1 / this per cycle (a time constant of 8 cycles, which averages the
/// wake jitter of both sides before the slew limit).
const LOCK_GAIN_DIV: i64 = 8;

/// Period mode's phase lock: steers the grid so each cycle wakes `lead` after the bridge's
/// sample stamp, so the command is computed on a sample a few microseconds old instead of one
/// uniformly 0..T old. It regulates the measured wake (not the timer target), so the mean wake
/// latency is absorbed. The grid is steered only while the stream is regular
/// ([`LOCK_ACQUIRE`] regular gaps in a row: each a whole number of periods within a quarter
/// period, and the averaged rate error below the slew, so the lock can follow it; once locked,
/// a stamp off the grid now and then is taken as a miss, [`LOCK_SCORE_MAX`]), and by at
/// most `slew` per cycle; otherwise it runs free from wherever it is.
///
/// ```
/// use frictiond::timing::PhaseLock;
/// use frictiond_contract::{PACING_FREE, PACING_LOCKED};
/// let (period, lead) = (1_000_000, 20_000);
/// let mut lock = PhaseLock::new(period, lead, 2_000);
/// // The bridge samples at 300 us into each of our periods; we wake at 0.
/// let mut steer = lock.observe(0, Some(300_000));
/// assert_eq!(steer.pacing, PACING_FREE);
/// for k in 1..=16u64 {
///     steer = lock.observe(k * period, Some(k * period + 300_000));
/// }
/// assert_eq!(steer.pacing, PACING_LOCKED);
/// assert_eq!(steer.phase_error_ns, -320_000); // 320 us too early
/// assert_eq!(steer.correction_ns, 2_000); // later, at the slew limit
/// ```
#[derive(Debug, Clone, Copy)]
pub struct PhaseLock {
    period_ns: u64,
    lead_ns: u64,
    slew_ns: i64,
    newest_stamp: Option<u64>,
    /// Regular gaps, capped at [`LOCK_SCORE_MAX`], less the cost of stamps off the grid.
    score: u32,
    silent: u32,
    rate_error_ns: i64,
}

/// What the phase lock makes of one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Steer {
    /// Move the next target by this much [ns] ([`Pacer::shift`]).
    pub correction_ns: i64,
    /// `PACING_*`.
    pub pacing: u32,
    /// Wake minus (reference stamp + lead), wrapped into +-T/2 [ns]; 0 before the first stamp.
    /// The reference is the newest stamp, or while locked the newest on the bridge's grid.
    pub phase_error_ns: i32,
}

impl PhaseLock {
    /// A lock waking `lead_ns` after each stamp, moving at most `slew_ns` per cycle.
    pub fn new(period_ns: u64, lead_ns: u64, slew_ns: u64) -> Self {
        Self {
            period_ns,
            lead_ns,
            slew_ns: slew_ns.min(i64::MAX as u64) as i64,
            newest_stamp: None,
            score: 0,
            silent: 0,
            rate_error_ns: 0,
        }
    }

    /// Whether the grid is being steered: the next wake should find a new sample.
    pub fn locked(&self) -> bool {
        self.score >= LOCK_ACQUIRE
    }

    /// A cycle woke at `at_ns` and took a new sample stamped `stamp_ns` (none: nothing new).
    /// Stamps come from another process: any value is taken, an odd one only breaks the lock.
    pub fn observe(&mut self, at_ns: u64, stamp_ns: Option<u64>) -> Steer {
        let period = self.period_ns;
        match (stamp_ns, self.newest_stamp) {
            (Some(st), Some(prev)) => match self.gap_offset(st, prev) {
                Some(off) => {
                    self.rate_error_ns += (off - self.rate_error_ns) / LOCK_RATE_DIV;
                    // A rate the slew cannot follow: the average stays, the lock lets go.
                    self.score = if self.rate_error_ns.abs() <= self.slew_ns {
                        (self.score + 1).min(LOCK_SCORE_MAX)
                    } else {
                        0
                    };
                    self.adopt(st);
                }
                // Locked, a stamp off the bridge's grid (the bridge was paused, or late) is a
                // miss: it neither steers nor becomes the reference, as long as the lock holds.
                None if self.locked() => {
                    self.score -= LOCK_OFF_GRID_COST;
                    if self.silent_too_long() || !self.locked() {
                        self.release();
                        self.adopt(st);
                    }
                }
                None => {
                    self.release();
                    self.adopt(st);
                }
            },
            (None, _) => {
                if self.silent_too_long() {
                    self.release();
                }
            }
            (Some(st), None) => self.adopt(st),
        }
        let error = self.newest_stamp.map_or(0, |st| {
            let p = i128::from(period);
            let e = (i128::from(at_ns) - i128::from(st) - i128::from(self.lead_ns)).rem_euclid(p);
            (if e > p / 2 { e - p } else { e }) as i64
        });
        let locked = self.locked();
        Steer {
            correction_ns: if locked {
                (-error / LOCK_GAIN_DIV).clamp(-self.slew_ns, self.slew_ns)
            } else {
                0
            },
            pacing: if locked { PACING_LOCKED } else { PACING_FREE },
            phase_error_ns: error.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32,
        }
    }

    /// How far the gap from `prev` to `st` is from a whole number (1 to [`LOCK_GAP_MAX`]) of
    /// periods, clipped for the rate average [ns]; none if it is not within a quarter period.
    fn gap_offset(&self, st: u64, prev: u64) -> Option<i64> {
        let period = self.period_ns;
        let gap = st.checked_sub(prev).filter(|g| *g > 0)?;
        let n = gap.saturating_add(period / 2) / period;
        let whole = n.saturating_mul(period);
        let regular =
            (1..=LOCK_GAP_MAX).contains(&n) && gap.abs_diff(whole) <= period / LOCK_GAP_TOLERANCE;
        // |gap - whole| <= period / 4 here, so the difference fits an i64.
        let clip = self.slew_ns.saturating_mul(LOCK_RATE_CLIP);
        regular.then(|| (gap as i64 - whole as i64).clamp(-clip, clip))
    }

    /// Counts a cycle without a regular sample: whether that makes [`LOCK_SILENT`] in a row,
    /// after which the lock lets go.
    fn silent_too_long(&mut self) -> bool {
        self.silent = self.silent.saturating_add(1);
        self.silent >= LOCK_SILENT
    }

    /// Lets go on an irregular stream: the next [`LOCK_ACQUIRE`] gaps and the rate average start
    /// from scratch.
    fn release(&mut self) {
        self.score = 0;
        self.rate_error_ns = 0;
    }

    /// `st` becomes the reference the next gaps are measured from.
    fn adopt(&mut self, st: u64) {
        self.newest_stamp = Some(st);
        self.silent = 0;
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

    /// How long to poll before waiting on the event [ns] (also lockstep's poll).
    pub fn spin_ns(&self) -> u64 {
        self.spin_ns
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

    /// A bridge sampling every `bridge_period` from `offset`, with stamps jittered by a
    /// deterministic pattern; the grid woken `latency` after each target. Returns per cycle the
    /// wake minus the stamp of the sample taken (none: no new one) and the steer.
    fn run_lock(
        period: u64,
        bridge_period: u64,
        offset: u64,
        latency: u64,
        cycles: u64,
    ) -> Vec<(Option<i64>, Steer)> {
        let (lead, slew) = (20_000, 2_000);
        let mut grid = Pacer::new(0, period);
        let mut lock = PhaseLock::new(period, lead, slew);
        let mut taken = 0u64; // samples taken so far
        let mut out = Vec::new();
        for k in 0..cycles {
            let at = grid.target_ns() + latency + (k * 7_919) % 5_000;
            // The newest sample published by `at` (published 3 us after its stamp).
            let stamp = |i: u64| offset + i * bridge_period + (i * 104_729) % 4_000;
            let mut newest = None;
            while stamp(taken) + 3_000 <= at {
                newest = Some(stamp(taken));
                taken += 1;
            }
            let steer = lock.observe(at, newest);
            out.push((newest.map(|st| at as i64 - st as i64), steer));
            assert!(steer.correction_ns.abs() <= slew as i64, "slew bound");
            grid.shift(steer.correction_ns);
            assert!(!grid.advance(at + 5_000));
        }
        out
    }

    #[test]
    fn the_lock_pulls_the_wake_to_lead_after_each_stamp_at_a_bounded_slew() {
        let period = 333_333;
        // The bridge samples 200 us into our period; we wake 30 us late on average.
        let out = run_lock(period, period, 200_000, 30_000, 3_000);
        let first_locked = out.iter().position(|(_, s)| s.pacing == PACING_LOCKED);
        assert_eq!(
            first_locked,
            Some(LOCK_ACQUIRE as usize),
            "locked after 16 regular gaps"
        );
        // Closing 200 - 20 - 30 us at 2 us per cycle takes about 90 cycles after the lock.
        let settled = &out[400..];
        assert!(settled.iter().all(|(_, s)| s.pacing == PACING_LOCKED));
        let ages: Vec<i64> = settled
            .iter()
            .map(|(a, _)| a.expect("a new sample every cycle"))
            .collect();
        let (lo, hi) = (ages.iter().min().unwrap(), ages.iter().max().unwrap());
        assert!(
            *lo >= 3_000 && *hi <= 35_000,
            "wake minus stamp in [{lo}, {hi}] ns, lead 20 us, jitter 5 + 4 us"
        );
        let mean = ages.iter().sum::<i64>() / ages.len() as i64;
        assert!((mean - 20_000).abs() < 3_000, "mean {mean} ns, lead 20 us");
    }

    #[test]
    fn a_stream_at_another_rate_leaves_the_grid_free_running() {
        let period = 333_333;
        // 10 % and 2 % fast, 1.5 times slower, 5 times slower.
        for bridge in [
            period * 9 / 10,
            period * 49 / 50,
            period * 3 / 2,
            period * 5,
        ] {
            let out = run_lock(period, bridge, 100_000, 30_000, 2_000);
            // The rate error needs a few dozen gaps to average out (2 % fast locks briefly).
            assert!(
                out[100..]
                    .iter()
                    .all(|(_, s)| s.pacing == PACING_FREE && s.correction_ns == 0),
                "bridge period {bridge} ns"
            );
        }
        // Half the rate is regular: every other wake follows a sample.
        let out = run_lock(period, period * 2, 100_000, 30_000, 2_000);
        assert!(out[1_000..].iter().all(|(_, s)| s.pacing == PACING_LOCKED));
        let ages: Vec<i64> = out[1_000..].iter().filter_map(|(a, _)| *a).collect();
        assert!(
            ages.len() >= 490 && ages.iter().all(|a| (3_000..=40_000).contains(a)),
            "{ages:?}"
        );
    }

    #[test]
    fn a_late_stamp_now_and_then_keeps_the_lock() {
        // A 1 kHz stream whose every 10th sample is stamped 150 us late and every 25th 500 us
        // late, off the grid (the host paused the bridge): a late stamp makes one gap long
        // and the next short. They begin once the lock has its full score.
        let period = 1_000_000;
        let mut lock = PhaseLock::new(period, 10_000, 2_000);
        for k in 0..2_000u64 {
            let late = match k {
                _ if k < u64::from(LOCK_SCORE_MAX) => 0,
                _ if k % 25 == 24 => 500_000,
                _ if k % 10 == 9 => 150_000,
                _ => 0,
            };
            let st = k * period + 500_000 + late;
            let s = lock.observe(st + 10_000, Some(st));
            assert!(
                k < u64::from(LOCK_ACQUIRE) || s.pacing == PACING_LOCKED,
                "released at cycle {k}"
            );
            if k > 100 && late == 0 {
                assert_eq!(s.phase_error_ns, 0, "cycle {k}: steered by a late stamp");
            }
        }
    }

    #[test]
    fn a_locked_grid_lets_go_of_a_stream_that_moves_or_changes_rate() {
        let period = 1_000_000;
        let lead = 10_000;
        let locked_on = |stamps: &mut dyn Iterator<Item = u64>| {
            let mut lock = PhaseLock::new(period, lead, 2_000);
            for k in 0..100u64 {
                lock.observe(k * period + lead, Some(k * period));
            }
            assert!(lock.locked());
            stamps
                .map(|st| lock.observe(st + lead, Some(st)).pacing)
                .collect::<Vec<_>>()
        };
        // The bridge restarts 400 us later in the period: let go after LOCK_SILENT stamps off
        // the grid, locked again LOCK_ACQUIRE gaps later.
        let moved = locked_on(&mut (100..300u64).map(|k| k * period + 400_000));
        let first_free = moved.iter().position(|p| *p == PACING_FREE);
        assert_eq!(first_free, Some(LOCK_SILENT as usize - 1));
        assert!(moved[first_free.unwrap() + LOCK_ACQUIRE as usize..]
            .iter()
            .all(|p| *p == PACING_LOCKED));
        // The bridge slows to 2/3 of the rate: every other stamp is off the grid.
        let slow = locked_on(&mut (0..300u64).map(|i| 100 * period + i * period * 3 / 2));
        let first_free = slow.iter().position(|p| *p == PACING_FREE).unwrap();
        assert!(first_free < 8, "let go after {first_free} stamps");
        assert!(slow[first_free..].iter().all(|p| *p == PACING_FREE));
    }

    #[test]
    fn silence_and_odd_stamps_release_the_lock_and_never_panic() {
        let period = 1_000_000;
        let mut lock = PhaseLock::new(period, 20_000, 2_000);
        for k in 0..20u64 {
            lock.observe(k * period, Some(k * period + 500_000));
        }
        assert_eq!(
            lock.observe(20 * period, None).pacing,
            PACING_LOCKED,
            "one miss keeps it"
        );
        assert_eq!(lock.observe(21 * period, None).pacing, PACING_LOCKED);
        let released = lock.observe(22 * period, None);
        assert_eq!((released.pacing, released.correction_ns), (PACING_FREE, 0));
        // A stamp that goes backwards, one far in the future, and the extremes.
        for st in [0, u64::MAX, 1, u64::MAX / 2, 5] {
            let s = lock.observe(23 * period, Some(st));
            assert_eq!(s.pacing, PACING_FREE);
            assert!(s.phase_error_ns.unsigned_abs() as u64 <= period / 2);
        }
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
