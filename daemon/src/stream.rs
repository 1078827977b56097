//! The sensor stream: which samples belong together, so that seq, stamp and position are compared
//! within one stream only (docs/CONTRACT.md, "Streams").
//!
//! A stream is the samples of one iceoryx2 publisher (its id is in every sample's header): a
//! restarted bridge is a new publisher and so a new stream, whatever its seq, with or without a
//! pause. A stale episode also ends the stream (a bridge that paused starts afresh). A rejected
//! sample never becomes the reference, so one absurd seq costs that sample only. Pure: the shell
//! passes the publisher id with each sample.
//!
//! ```
//! use frictiond::stream::Stream;
//! use frictiond_shared::contract::SensorSample;
//! use frictiond_shared::validate::{RejectReason, SampleLimits};
//! let limits = SampleLimits {
//!     n_joints: 7, max_abs_theta_m: [10.0; 7], max_abs_tau: [200.0; 7],
//!     speed_max: [2.0; 7], period_ns: 1_000_000, stamp_tolerance_ns: 0,
//! };
//! let sample = |seq: u64, ms: u64| SensorSample { n_joints: 7, seq, stamp_ns: ms * 1_000_000, ..SensorSample::zeroed() };
//! let mut stream = Stream::default();
//! assert!(stream.admit(7, &sample(1, 1), &limits).unwrap().new_stream);
//! assert_eq!(stream.admit(7, &sample(3, 3), &limits).unwrap().steps, 2);
//! assert_eq!(stream.admit(7, &sample(1 << 62, 4), &limits), Err(RejectReason::StampInconsistent));
//! assert_eq!(stream.admit(7, &sample(4, 4), &limits).unwrap().steps, 1); // not poisoned
//! assert!(stream.admit(8, &sample(1, 1), &limits).unwrap().new_stream); // a restarted bridge
//! ```

use frictiond_shared::contract::SensorSample;
use frictiond_shared::validate::{validate_sample, Last, RejectReason, SampleLimits};

/// An accepted sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Accepted {
    /// Periods since the previous accepted sample of the stream (1 for the first).
    pub steps: u64,
    /// This sample begins a new stream.
    pub new_stream: bool,
}

/// The current stream: its publisher and its last accepted sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stream {
    publisher: Option<u128>,
    last: Option<Last>,
    /// Set when the stream ended by silence; the next sample starts a new one.
    ended: bool,
}

impl Stream {
    /// Whether a sample of `publisher` would begin a new stream.
    pub fn is_new(&self, publisher: u128) -> bool {
        self.ended || self.publisher != Some(publisher)
    }

    /// Validates `s`, sent by `publisher`, within its stream; an accepted sample becomes the
    /// reference of the next one.
    pub fn admit(
        &mut self,
        publisher: u128,
        s: &SensorSample,
        limits: &SampleLimits,
    ) -> Result<Accepted, RejectReason> {
        let new_stream = self.is_new(publisher);
        if new_stream {
            *self = Self {
                publisher: Some(publisher),
                last: None,
                ended: false,
            };
        }
        validate_sample(s, limits, self.last.as_ref())?;
        let steps = self.last.map_or(1, |l| s.seq - l.seq);
        self.last = Some(Last::of(s));
        Ok(Accepted { steps, new_stream })
    }

    /// The stream went stale: the next sample, from whichever publisher, starts a new stream.
    pub fn end(&mut self) {
        self.ended = true;
    }
}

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
        let (l, mut st) = (limits(), Stream::default());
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
    }

    #[test]
    fn absurd_samples_are_rejected_without_poisoning_the_stream() {
        let (l, mut st) = (limits(), Stream::default());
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
        let (l, mut st) = (limits(), Stream::default());
        st.admit(1, &sample(10, 10 * T), &l).unwrap();
        // A stamp gap of 1000 periods for one seq step would be inconsistent...
        assert!(st.admit(1, &sample(11, 1010 * T), &l).is_err());
        // ...unless the stream went stale in between: then it starts afresh.
        st.end();
        assert!(st.is_new(1));
        assert!(st.admit(1, &sample(11, 1010 * T), &l).unwrap().new_stream);
    }
}
