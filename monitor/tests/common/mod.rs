//! What only the monitor's tests need beside the shared harness (`frictiond-tests`): a fake
//! daemon publishing LoopStats through the daemon's own ports.

#![allow(dead_code)]

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use frictiond_contract::{LoopStats, STATE_ACTIVE};
use frictiond_ipc::controller::ControllerPorts;
use frictiond_ipc::services::open_publish_subscribe;
use frictiond_tests::node;
use frictionmon::now_ns;
use iceoryx2::prelude::*;

/// Publishes LoopStats for `robot` from a thread: `fresh` ones at 20 Hz (stamped now, seq + 1),
/// or one stale sample (stamped 10 s ago) that stays in the history like a dead daemon's.
pub struct FakeDaemon {
    stop: Arc<AtomicBool>,
    subscribers: Arc<AtomicUsize>,
    handle: Option<std::thread::JoinHandle<()>>,
}

impl FakeDaemon {
    /// Starts publishing (before returning).
    pub fn start(robot: &str, fresh: bool) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let subscribers = Arc::new(AtomicUsize::new(0));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let (robot, flag, subs) = (robot.to_string(), stop.clone(), subscribers.clone());
        let handle = std::thread::spawn(move || {
            let n = node();
            let ports = ControllerPorts::builder()
                .open(&n, &robot)
                .expect("controller ports");
            // For the subscriber count only.
            let service = open_publish_subscribe::<LoopStats>(&n, &robot).expect("service");
            let mut s = LoopStats::zeroed();
            s.n_joints = 7;
            s.period_ns = 333_333;
            s.start_ns = now_ns() - 60_000_000_000;
            s.state = STATE_ACTIVE;
            s.overruns = 4;
            s.rejected[3] = 2;
            let publish = |s: &mut LoopStats, stamp: u64| {
                s.seq += 1;
                s.stamp_ns = stamp;
                s.cycles = (stamp - s.start_ns) / s.period_ns;
                assert!(ports.publish_stats(s), "stats sent");
            };
            if !fresh {
                publish(&mut s, now_ns() - 10_000_000_000);
            }
            let _ = ready_tx.send(());
            while !flag.load(Ordering::Relaxed) {
                subs.store(
                    service.dynamic_config().number_of_subscribers(),
                    Ordering::Relaxed,
                );
                if fresh {
                    publish(&mut s, now_ns());
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        });
        ready_rx.recv().expect("fake daemon started");
        Self {
            stop,
            subscribers,
            handle: Some(handle),
        }
    }

    /// Subscribers of its LoopStats service right now.
    pub fn subscribers(&self) -> usize {
        self.subscribers.load(Ordering::Relaxed)
    }
}

impl Drop for FakeDaemon {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}
