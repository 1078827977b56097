//! Sample mode: wait for the sensor event with a 1.5-period deadline and serve the sample at
//! once; with `timing.spin_us`, poll from that long before the expected sample to half a period
//! after it, falling back to the event. A poll leaves the event pending (iceoryx2 then sends no
//! further event datagram, so the bridge's notify is free); it is taken after serving, outside
//! the turnaround.

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use frictiond_contract::TIMING_SAMPLE;

use super::{
    poll_sample, signed_gap, Arrival, LoopIo, MissingSample, SpinWindow, Timing, TimingRules, Wake,
};

pub(super) const RULES: TimingRules = TimingRules {
    code: TIMING_SAMPLE,
    missing_sample: MissingSample::Silent,
    announce_state: true,
    host_stamps: true,
};

/// The spin window and whether the last wait polled.
#[derive(Debug, Clone)]
pub struct SampleMode {
    spin: SpinWindow,
    period_ns: u64,
    polled: bool,
}

impl SampleMode {
    /// Period `period_ns`, polling `spin_ns` before each expected sample (0: events only).
    pub fn new(period_ns: u64, spin_ns: u64) -> Self {
        Self {
            spin: SpinWindow::new(period_ns, spin_ns),
            period_ns,
            polled: false,
        }
    }
}

impl Timing for SampleMode {
    fn wait(&mut self, io: &dyn LoopIo, _stop: &AtomicBool) -> Option<Arrival> {
        let mut got = None;
        let window = self.spin.window();
        self.polled = window.is_some();
        if let Some((start, deadline)) = window {
            io.sleep_until_ns(start);
            got = poll_sample(io, deadline);
        }
        if got.is_none() {
            io.wait_sensor_event(Duration::from_nanos(self.period_ns * 3 / 2));
            got = io.newest_sample();
        }
        let at = io.now_ns();
        self.spin.taken(got.map(|_| at));
        Some(Arrival {
            sample: got,
            wake: Wake {
                at_ns: at,
                latency_ns: got.map_or(0, |(s, _)| signed_gap(at, s.stamp_ns)),
                ..Wake::default()
            },
        })
    }

    fn finish(&mut self, io: &dyn LoopIo, arrival: &Arrival) -> bool {
        if self.polled {
            io.clear_sensor_events();
        }
        self.spin.overran(arrival.wake.at_ns, io.now_ns())
    }
}
