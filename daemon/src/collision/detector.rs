//! Detection and isolation on the external torque estimate, per joint, with two thresholds like
//! libfranka's `setCollisionBehavior`: contact above the lower, collision above the upper.
//!
//! A flag rises once |tau_ext_hat| has stayed above its threshold for `min_duration_s` (a single
//! noisy sample does not count), and clears once it falls below `hysteresis` times the threshold
//! (so a torque near the threshold does not chatter). After a (re)start nothing is flagged for
//! `settle_s` ([`crate::collision::CollisionParams::settle_s`]): the observer starts from rest
//! while the links may still swing on their springs (a restart after a kill finds the motors
//! braked and the links ringing).
//! Isolation: a force on link k causes torque
//! on joints 1..k only ([`frictiond_model::contact`]), so the most distal joint with its contact
//! flag names the link.
//!
//! ```
//! use frictiond::collision::Detector;
//! use frictiond_model::dynamics::V7;
//! let mut d = Detector::new(&V7::repeat(1.0), &V7::repeat(2.0), 0.5, 0.002, 7, 0.05);
//! let mut r = V7::zeros();
//! r[3] = 1.5; // joint 4 between the thresholds
//! r[1] = 2.5; // joint 2 above both
//! let mut f = d.update(&r, 0.001);
//! assert_eq!(f.contact, 0, "not for long enough yet");
//! f = d.update(&r, 0.001);
//! assert_eq!((f.contact, f.collision, f.link), (0b1010, 0b0010, 4));
//! ```

use frictiond_model::dynamics::V7;

/// The flags of one cycle.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Flags {
    /// Bit i: joint i + 1 above its contact threshold.
    pub contact: u32,
    /// Bit i: joint i + 1 above its collision threshold.
    pub collision: u32,
    /// The link in contact, 1-based: the most distal joint with its contact bit; 0 none.
    pub link: u32,
}

/// One threshold per joint with its flag and how long the estimate has been above it.
#[derive(Debug, Clone)]
struct Level {
    threshold: V7,
    above_s: V7,
    bits: u32,
}

impl Level {
    fn new(threshold: &V7) -> Self {
        Self {
            threshold: *threshold,
            above_s: V7::zeros(),
            bits: 0,
        }
    }

    fn update(&mut self, r: &V7, dt: f64, hysteresis: f64, min_duration_s: f64, n: usize) {
        for i in 0..n {
            let (mag, thr, bit) = (r[i].abs(), self.threshold[i], 1u32 << i);
            if mag > thr {
                self.above_s[i] += dt;
                // A float sum of dt: allow for its rounding.
                if self.above_s[i] >= min_duration_s * (1.0 - 1e-9) {
                    self.bits |= bit;
                }
            } else {
                self.above_s[i] = 0.0;
                if mag < hysteresis * thr {
                    self.bits &= !bit;
                }
            }
        }
    }
}

/// Detection on every joint.
#[derive(Debug, Clone)]
pub struct Detector {
    contact: Level,
    collision: Level,
    hysteresis: f64,
    min_duration_s: f64,
    n: usize,
    settle_s: f64,
    /// Time left before flags may rise again after a reset [s].
    settling_s: f64,
}

impl Detector {
    /// Thresholds per joint [Nm] (`collision` above `contact`), the hysteresis fraction, the
    /// minimum duration [s], the robot's joint count (padding joints are never flagged) and the
    /// time after a [`Detector::reset`] during which nothing is flagged [s].
    pub fn new(
        contact: &V7,
        collision: &V7,
        hysteresis: f64,
        min_duration_s: f64,
        n: usize,
        settle_s: f64,
    ) -> Self {
        Self {
            contact: Level::new(contact),
            collision: Level::new(collision),
            hysteresis,
            min_duration_s,
            n,
            settle_s,
            settling_s: 0.0,
        }
    }

    /// Clears every flag; none rises for the settling time.
    pub fn reset(&mut self) {
        for l in [&mut self.contact, &mut self.collision] {
            l.above_s = V7::zeros();
            l.bits = 0;
        }
        self.settling_s = self.settle_s;
    }

    /// One cycle on the estimate `r` [Nm], `dt` after the previous [s].
    pub fn update(&mut self, r: &V7, dt: f64) -> Flags {
        if self.settling_s > 0.0 {
            self.settling_s -= dt;
            return Flags::default();
        }
        let (h, m, n) = (self.hysteresis, self.min_duration_s, self.n);
        self.contact.update(r, dt, h, m, n);
        self.collision.update(r, dt, h, m, n);
        // A collision is a contact too, whatever the lower flag's own timing.
        let contact = self.contact.bits | self.collision.bits;
        Flags {
            contact,
            collision: self.collision.bits,
            link: 32 - contact.leading_zeros(),
        }
    }
}

crate::snapshot!(Level { above_s, bits });
crate::snapshot!(Detector {
    contact,
    collision,
    settling_s
});

#[cfg(test)]
mod tests {
    use super::*;

    fn one(r0: f64) -> V7 {
        let mut r = V7::zeros();
        r[0] = r0;
        r
    }

    #[test]
    fn a_flag_needs_the_minimum_duration_and_clears_with_hysteresis() {
        let mut d = Detector::new(&V7::repeat(1.0), &V7::repeat(3.0), 0.5, 0.003, 7, 0.0);
        let dt = 0.001;
        // Two samples above, one below: never long enough.
        for _ in 0..10 {
            assert_eq!(d.update(&one(1.2), dt).contact, 0);
            assert_eq!(d.update(&one(1.2), dt).contact, 0);
            assert_eq!(d.update(&one(0.9), dt).contact, 0);
        }
        for _ in 0..2 {
            assert_eq!(d.update(&one(1.2), dt).contact, 0);
        }
        assert_eq!(d.update(&one(1.2), dt).contact, 1, "3 ms above");
        // Between hysteresis and threshold the flag stays; below hysteresis it clears.
        assert_eq!(d.update(&one(0.6), dt).contact, 1);
        assert_eq!(d.update(&one(-0.7), dt).contact, 1);
        assert_eq!(d.update(&one(0.4), dt), Flags::default());
    }

    #[test]
    fn the_most_distal_joint_names_the_link_and_padding_is_never_flagged() {
        let mut d = Detector::new(&V7::repeat(1.0), &V7::repeat(3.0), 0.5, 0.0, 5, 0.0025);
        let r = V7::from_column_slice(&[4.0, 0.2, 1.5, 0.0, 0.0, 9.0, 9.0]);
        let f = d.update(&r, 0.001);
        let flagged = Flags {
            contact: 0b101,
            collision: 0b1,
            link: 3,
        };
        assert_eq!(f, flagged);
        d.reset();
        for _ in 0..3 {
            assert_eq!(
                d.update(&r, 0.001),
                Flags::default(),
                "settling after a reset"
            );
        }
        assert_eq!(d.update(&r, 0.001), flagged);
    }
}
