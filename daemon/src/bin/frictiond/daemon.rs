//! The loop's state, all of it allocated before the first cycle: the robot's ports, the pure
//! cycle, the real-time setup and the counters only the shell knows. [`Daemon::serve`] is one
//! cycle's I/O around [`Cycle::decide`] and [`Cycle::finish`], with the statistics and the
//! keyframes when they are due.

use std::sync::atomic::Ordering;
use std::sync::Arc;

use frictiond::cycle::{Cycle, CycleInput, Published};
use frictiond::timing::Wake;
use frictiond_contract::{Keyframe, LoopStats, SensorSample};
use frictiond_ipc::clock::now_ns;
use frictiond_ipc::controller::ControllerPorts;

use crate::loop_alloc;
use crate::rt::RtStatus;
use crate::status::Shared;

/// The loop's state.
pub struct Daemon {
    /// The robot's ports.
    pub ports: ControllerPorts,
    /// The pure cycle: stream, supervisor, controller, counters.
    pub cycle: Cycle,
    /// The real-time setup, reported in every `LoopStats`.
    rt: RtStatus,
    shared: Arc<Shared>,
    alloc_base: (u64, u64),
    /// When the loop started, CLOCK_MONOTONIC [ns].
    start_ns: u64,
    /// The statistics as last published (their seq counts publishes).
    last_stats: LoopStats,
    /// The keyframe being written (8 KiB, allocated before the loop).
    keyframe: Box<Keyframe>,
}

impl Daemon {
    /// The loop's state before its start.
    pub fn new(ports: ControllerPorts, cycle: Cycle, rt: RtStatus, shared: Arc<Shared>) -> Self {
        Self {
            ports,
            cycle,
            rt,
            shared,
            alloc_base: (0, 0),
            start_ns: 0,
            last_stats: LoopStats::zeroed(),
            keyframe: Box::new(Keyframe::zeroed()),
        }
    }

    /// The loop starts now (at `start_ns`): allocations are counted from here.
    pub fn start(&mut self, start_ns: u64) {
        self.alloc_base = loop_alloc::counts();
        self.start_ns = start_ns;
    }

    /// Serves one cycle on what arrived: decide, publish the command, finish, publish the
    /// telemetry (every cycle) and the statistics when due.
    pub fn serve(&mut self, sample: Option<&(SensorSample, u128)>, wake: Wake, scale: f64) {
        let setpoint = self.ports.newest_setpoint();
        let load = self.ports.newest_load();
        let input = CycleInput {
            sample: sample.map(|(s, p)| (s, *p)),
            setpoint: setpoint.as_ref(),
            load: load.as_ref(),
            // Not served yet (docs/CONTRACT.md, frictiond::Ack).
            ack: false,
            wake,
            compensation_scale: scale,
        };
        let mut decision = self.cycle.decide(&input);
        let published = decision.command.as_mut().map(|cmd| {
            cmd.stamp_ns = now_ns();
            Published {
                at_ns: cmd.stamp_ns,
                ok: self.ports.publish_command(cmd),
            }
        });
        let tel = self.cycle.finish(decision, published, now_ns());
        self.ports.publish_telemetry(&tel);
        if self.cycle.stats_due() {
            self.publish_stats();
        }
        if self.cycle.keyframe_due() {
            self.publish_keyframe();
        }
    }

    /// The cycle's whole state, for replay from here (a few microseconds, every
    /// `timing.keyframe_hz`). A state that does not fit is not published (the tests prove the
    /// shipped one fits).
    fn publish_keyframe(&mut self) {
        if self.cycle.save_keyframe(&mut self.keyframe).is_ok() {
            self.keyframe.seq += 1;
            self.keyframe.stamp_ns = now_ns();
            self.ports.publish_keyframe(&self.keyframe);
        }
    }

    fn publish_stats(&mut self) {
        let mut stats: LoopStats = *self.cycle.stats();
        let (a, p) = loop_alloc::counts();
        stats.allocations = a - self.alloc_base.0;
        stats.port_allocations = p - self.alloc_base.1;
        let errors = self.ports.errors();
        stats.receive_errors = errors.receive;
        stats.send_errors = errors.send;
        stats.connect_errors = errors.connect;
        stats.wait_errors = errors.wait;
        stats.rt_cpu = self.rt.cpu.map_or(-1, |c| c as i32);
        stats.rt_policy = self.rt.policy;
        stats.rt_priority = self.rt.priority;
        stats.rt_memory_locked = self.rt.memory_locked as u32;
        stats.rt_degraded = self.rt.degraded;
        stats.rt_dma_latency_us = self.rt.dma_latency_us;
        stats.start_ns = self.start_ns;
        stats.stamp_ns = now_ns();
        stats.seq = self.last_stats.seq + 1;
        self.ports.publish_stats(&stats);
        let sh = &self.shared;
        sh.state.store(stats.state as u64, Ordering::Relaxed);
        sh.cycles.store(stats.cycles, Ordering::Relaxed);
        sh.overruns.store(stats.overruns, Ordering::Relaxed);
        sh.rejected
            .store(stats.rejected.iter().sum(), Ordering::Relaxed);
        sh.faults.store(stats.faults, Ordering::Relaxed);
        sh.allocations.store(stats.allocations, Ordering::Relaxed);
        self.last_stats = stats;
    }

    /// The last word: HOLD, then the final statistics. Allocation-free, so it also serves
    /// after a panic.
    pub fn publish_hold(&mut self) {
        let mut cmd = self.cycle.hold();
        cmd.stamp_ns = now_ns();
        self.ports.publish_command(&cmd);
        self.publish_stats();
    }

    /// The statistics as last published.
    pub fn last_stats(&self) -> &LoopStats {
        &self.last_stats
    }
}
