//! The loop's [`LoopIo`]: the daemon's ports and CLOCK_MONOTONIC, as the timing modes wait on
//! them.

use std::time::Duration;

use frictiond::timing::LoopIo;
use frictiond_contract::SensorSample;
use frictiond_ipc::clock::{now_ns, sleep_until_ns};
use frictiond_ipc::controller::ControllerPorts;

/// The ports of one cycle's wait.
pub struct Io<'a>(pub &'a ControllerPorts);

impl LoopIo for Io<'_> {
    fn now_ns(&self) -> u64 {
        now_ns()
    }

    fn sleep_until_ns(&self, t_ns: u64) {
        if !sleep_until_ns(t_ns, None) {
            self.0.count_wait_error();
        }
    }

    fn newest_sample(&self) -> Option<(SensorSample, u128)> {
        self.0.newest_sample()
    }

    fn wait_sensor_event(&self, timeout: Duration) -> bool {
        self.0.wait_sensor_event(timeout)
    }

    fn clear_sensor_events(&self) {
        self.0.clear_sensor_events()
    }

    fn update_connections(&self) {
        self.0.update_connections()
    }
}
