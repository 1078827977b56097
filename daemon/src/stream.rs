//! The sensor stream: which samples belong together, so that seq, stamp and position are compared
//! within one stream only (docs/CONTRACT.md, "Streams").
//!
//! A stream is the samples of one iceoryx2 publisher (its id is in every sample's header): a
//! restarted bridge is a new publisher and so a new stream, whatever its seq, with or without a
//! pause. A stale episode also ends the stream (a bridge that paused starts afresh). A rejected
//! sample never becomes the reference, so one absurd seq costs that sample only; after
//! `safety.reject_limit` rejections in a row against the reference, the reference is dropped
//! (it was the absurd one) and the next valid sample re-anchors the stream. Pure: the shell
//! passes the publisher id with each sample.
//!
//! ```
//! use frictiond::stream::Stream;
//! use frictiond_contract::SensorSample;
//! use frictiond::validate::SampleLimits;
//! use frictiond_contract::RejectReason;
//! let limits = SampleLimits {
//!     n_joints: 7, max_abs_theta_m: [10.0; 7], max_abs_tau: [200.0; 7],
//!     speed_max: [2.0; 7], period_ns: 1_000_000, stamp_tolerance_ns: 0,
//! };
//! let sample = |seq: u64, ms: u64| SensorSample { n_joints: 7, seq, stamp_ns: ms * 1_000_000, ..SensorSample::zeroed() };
//! let mut stream = Stream::new(5);
//! assert!(stream.admit(7, &sample(1, 1), &limits).unwrap().new_stream);
//! assert_eq!(stream.admit(7, &sample(3, 3), &limits).unwrap().steps, 2);
//! assert_eq!(stream.admit(7, &sample(1 << 62, 4), &limits), Err(RejectReason::StampInconsistent));
//! assert_eq!(stream.admit(7, &sample(4, 4), &limits).unwrap().steps, 1); // not poisoned
//! assert!(stream.admit(8, &sample(1, 1), &limits).unwrap().new_stream); // a restarted bridge
//! ```

use crate::validate::{validate_sample, Last, SampleLimits};
use frictiond_contract::RejectReason;
use frictiond_contract::SensorSample;

/// An accepted sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Accepted {
    /// Periods since the previous accepted sample of the stream (1 for the first).
    pub steps: u64,
    /// This sample begins a new stream.
    pub new_stream: bool,
}

/// The current stream: its publisher and its last accepted sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stream {
    publisher: Option<u128>,
    last: Option<Last>,
    /// Set when the stream ended by silence; the next sample starts a new one.
    ended: bool,
    /// Rejections in a row against the reference (seq, stamp, position).
    relational_run: u32,
    /// After this many, the reference is dropped (`safety.reject_limit`).
    resync_after: u32,
}

impl Stream {
    /// A stream that re-anchors after `resync_after` rejections in a row against its reference.
    pub fn new(resync_after: u32) -> Self {
        Self {
            publisher: None,
            last: None,
            ended: false,
            relational_run: 0,
            resync_after: resync_after.max(1),
        }
    }

    /// Whether a sample of `publisher` would begin a new stream.
    pub fn is_new(&self, publisher: u128) -> bool {
        self.ended || self.last.is_none() || self.publisher != Some(publisher)
    }

    /// Validates `s`, sent by `publisher`, within its stream; an accepted sample becomes the
    /// reference of the next one, and begins a new stream if its publisher is new (a rejected
    /// one changes nothing, so a dead bridge's last sample cannot end a good stream).
    pub fn admit(
        &mut self,
        publisher: u128,
        s: &SensorSample,
        limits: &SampleLimits,
    ) -> Result<Accepted, RejectReason> {
        let new_stream = self.is_new(publisher);
        let reference = if new_stream { None } else { self.last.as_ref() };
        if let Err(r) = validate_sample(s, limits, reference) {
            let relational = matches!(
                r,
                RejectReason::SeqNotIncreasing
                    | RejectReason::StampInconsistent
                    | RejectReason::ThetaJump
            );
            self.relational_run = if relational {
                self.relational_run.saturating_add(1)
            } else {
                0
            };
            if self.relational_run >= self.resync_after {
                // The reference, not the samples, is what is wrong: start afresh.
                self.last = None;
                self.relational_run = 0;
            }
            return Err(r);
        }
        let steps = reference.map_or(1, |l| s.seq - l.seq);
        self.publisher = Some(publisher);
        self.last = Some(Last::of(s));
        self.ended = false;
        self.relational_run = 0;
        Ok(Accepted { steps, new_stream })
    }

    /// The stream went stale: the next sample, from whichever publisher, starts a new stream.
    pub fn end(&mut self) {
        self.ended = true;
    }
}

crate::snapshot!(Stream {
    publisher,
    last,
    ended,
    relational_run
});

#[cfg(test)]
mod tests {
    use super::*;

    const T: u64 = 1_000_000;

    fn limits() -> SampleLimits {
        SampleLimits {
            n_joints: 7,
            max_abs_theta_m: [10.0; 7],
            max_abs_tau: [200.0; 7],
            speed_max: [2.0; 7],
            period_ns: T,
            stamp_tolerance_ns: 2 * T,
        }
    }

    fn sample(seq: u64, stamp_ns: u64) -> SensorSample {
        SensorSample {
            n_joints: 7,
            seq,
            stamp_ns,
            ..SensorSample::zeroed()
        }
    }

    #[test]
    fn a_restart_from_seq_1_without_a_pause_is_a_new_stream() {
        let (l, mut st) = (limits(), Stream::new(5));
        for seq in 1..=600 {
            st.admit(1, &sample(seq, seq * T), &l).unwrap();
        }
        // Same seq and stamp range again, from another publisher: accepted at once.
        let a = st.admit(2, &sample(1, T), &l).unwrap();
        assert_eq!(
            a,
            Accepted {
                steps: 1,
                new_stream: true
            }
        );
        assert_eq!(st.admit(2, &sample(2, 2 * T), &l).unwrap().steps, 1);
        // The old publisher's last sample, still in a buffer, starts a stream again (and so
        // two live bridges would never let the daemon settle).
        assert!(st.admit(1, &sample(601, 601 * T), &l).unwrap().new_stream);
        // A rejected sample of another publisher changes nothing.
        let mut bad = sample(1, T);
        bad.n_joints = 3;
        assert!(st.admit(3, &bad, &l).is_err());
        assert!(!st.admit(1, &sample(602, 602 * T), &l).unwrap().new_stream);
    }

    #[test]
    fn an_absurd_reference_is_dropped_after_reject_limit_relational_rejections() {
        let (l, mut st) = (limits(), Stream::new(5));
        // An absurd first sample becomes the reference...
        st.admit(1, &sample(u64::MAX, u64::MAX), &l).unwrap();
        // ...every sane one is rejected against it, five times...
        for seq in 1..=5 {
            assert_eq!(
                st.admit(1, &sample(seq, seq * T), &l),
                Err(RejectReason::SeqNotIncreasing)
            );
        }
        // ...then the stream re-anchors on the next valid sample.
        let a = st.admit(1, &sample(6, 6 * T), &l).unwrap();
        assert_eq!(
            a,
            Accepted {
                steps: 1,
                new_stream: true
            }
        );
        assert_eq!(st.admit(1, &sample(7, 7 * T), &l).unwrap().steps, 1);
    }

    #[test]
    fn absurd_samples_are_rejected_without_poisoning_the_stream() {
        // Fewer absurd samples in a row than the resync count: the reference stays.
        let (l, mut st) = (limits(), Stream::new(6));
        for seq in 1..=300 {
            st.admit(1, &sample(seq, seq * T), &l).unwrap();
        }
        let absurd = [
            sample(1 << 62, 301 * T),
            sample(301, u64::MAX),
            sample(301, 1 << 63),
            sample(u64::MAX, u64::MAX),
            sample(300, 301 * T),
        ];
        for s in absurd {
            assert!(st.admit(1, &s, &l).is_err(), "{s:?}");
        }
        for seq in 301..=400 {
            let a = st.admit(1, &sample(seq, seq * T), &l).unwrap();
            assert_eq!(
                a,
                Accepted {
                    steps: 1,
                    new_stream: false
                },
                "seq {seq}"
            );
        }
    }

    #[test]
    fn a_stale_episode_ends_the_stream_of_the_same_publisher() {
        let (l, mut st) = (limits(), Stream::new(5));
        st.admit(1, &sample(10, 10 * T), &l).unwrap();
        // A stamp gap of 1000 periods for one seq step would be inconsistent...
        assert!(st.admit(1, &sample(11, 1010 * T), &l).is_err());
        // ...unless the stream went stale in between: then it starts afresh.
        st.end();
        assert!(st.is_new(1));
        assert!(st.admit(1, &sample(11, 1010 * T), &l).unwrap().new_stream);
    }
}
