//! The contract between processes (`docs/CONTRACT.md`), ABI version `ABI_VERSION`.
//!
//! Every payload is `#[repr(C)]`, fixed-size, pointer-free and `ZeroCopySend`, with the iceoryx2
//! type name a C, C++ or Python bridge must declare. Field order is layout order. Units are SI
//! (rad, rad/s, Nm, J, s); times are CLOCK_MONOTONIC nanoseconds. `n_joints` tells how many of the
//! `MAX_JOINTS` entries are active; unused entries are 0.
//!
//! ```
//! use frictiond_contract::{SensorSample, ABI_VERSION};
//! let mut s = SensorSample::zeroed();
//! s.n_joints = 7;
//! s.theta_m[0] = 0.1;
//! assert_eq!(s.abi_version, ABI_VERSION);
//! assert_eq!(core::mem::size_of::<SensorSample>(), 152);
//! ```

use frictiond_contract_derive::Table;
use iceoryx2_bb_derive_macros::ZeroCopySend;

use crate::fields::{Described, Table};
use crate::reject::{LoadReject, RejectReason, SetpointReject};
use crate::ZeroCopySend;

/// Contract version carried in every payload's `abi_version`.
pub const ABI_VERSION: u32 = 9;
/// Capacity of every per-joint array.
pub const MAX_JOINTS: usize = 7;
/// Number of reject reasons counted in `LoopStats::rejected` (room for future reasons).
pub const REJECT_REASONS: usize = 8;
/// Number of setpoint reject reasons counted in `LoopStats::rejected_setpoints` (room for
/// future reasons).
pub const SETPOINT_REJECT_REASONS: usize = 8;
/// Number of load reject reasons counted in `LoopStats::rejected_loads`.
pub const LOAD_REJECT_REASONS: usize = 4;
/// Words of state a `Keyframe` holds.
pub const KEYFRAME_WORDS: usize = 2048;
/// Bytes of the effective configuration text a `DaemonConfig` holds (UTF-8, NUL-padded).
pub const CONFIG_TEXT_BYTES: usize = 16384;
/// Number of buckets of every `Histogram`; the edges are given in docs/CONTRACT.md.
pub const HIST_BUCKETS: usize = 336;

/// `SensorSample::applied_seq` when no ACTIVE command acted over the interval (sample seqs
/// start at 1).
pub const APPLIED_NONE: u64 = 0;

/// `SensorSample::status` bit: brakes engaged.
pub const STATUS_BRAKES: u32 = 1 << 0;
/// `SensorSample::status` bit: e-stop pressed.
pub const STATUS_ESTOP: u32 = 1 << 1;
/// `SensorSample::status` bit: drive fault.
pub const STATUS_DRIVE_FAULT: u32 = 1 << 2;

/// `TorqueCommand::mode`: no torque authority, keep the brakes engaged.
pub const MODE_HOLD: u32 = 0;
/// `TorqueCommand::mode`: apply `u_m`.
pub const MODE_ACTIVE: u32 = 1;
/// `TorqueCommand::mode`: safe stop, brakes.
pub const MODE_FAULT: u32 = 2;

/// `TorqueCommand::fault` bit: no new sample for `safety.stale_cycles` cycles.
pub const FAULT_STALE: u32 = 1 << 0;
/// `TorqueCommand::fault` bit: `safety.reject_limit` rejected samples in a row.
pub const FAULT_REJECT_LIMIT: u32 = 1 << 1;
/// `TorqueCommand::fault` bit: non-finite internal state or output.
pub const FAULT_NON_FINITE: u32 = 1 << 2;
/// `TorqueCommand::fault` bit: the bridge reported e-stop pressed.
pub const FAULT_ESTOP: u32 = 1 << 3;
/// `TorqueCommand::fault` bit: the bridge reported a drive fault.
pub const FAULT_DRIVE: u32 = 1 << 4;
/// `TorqueCommand::fault` bit: `safety.publish_fail_limit` command publishes in a row failed.
pub const FAULT_PUBLISH: u32 = 1 << 5;

/// `Telemetry::state` / `LoopStats::state`: no valid sample yet, or recovering.
pub const STATE_INIT: u32 = 0;
/// Daemon state: controlling.
pub const STATE_ACTIVE: u32 = 1;
/// Daemon state: fault, zero torque.
pub const STATE_FAULT: u32 = 2;

/// Compensation mode code: no friction compensation.
pub const COMPENSATION_NONE: u32 = 0;
/// Compensation mode code: model-based f_c sgn(v) + f_v v with nominal Table I values.
pub const COMPENSATION_MODEL: u32 = 1;
/// Compensation mode code: friction observer, eqs. (5)-(8).
pub const COMPENSATION_OBSERVER: u32 = 2;
/// Compensation mode code: hybrid, the online-identified model as feedforward on the commanded
/// motor velocity and the observer on the residual.
pub const COMPENSATION_HYBRID: u32 = 3;

/// Timing mode code: fixed absolute-time grid, newest sample.
pub const TIMING_PERIOD: u32 = 0;
/// Timing mode code: wait on the sensor event with a 1.5-period deadline.
pub const TIMING_SAMPLE: u32 = 1;
/// Timing mode code: one command per sample, time from sample stamps (simulation).
pub const TIMING_LOCKSTEP: u32 = 2;

/// `Telemetry::pacing` / `LoopStats::pacing`: the cycle is not phase locked (a free-running
/// period grid, or the sample and lockstep modes, where the sample itself paces the cycle).
pub const PACING_FREE: u32 = 0;
/// Pacing: period mode's grid is phase locked to the bridge's sample stamps.
pub const PACING_LOCKED: u32 = 1;

/// `Telemetry::flags` bit: the controller did not run on a new sample this cycle (none arrived,
/// or it was rejected, or the daemon is not ACTIVE). While ACTIVE, q_d, q_err, tau_f_hat,
/// tau_f_model, e_fric, rho and u_m then repeat those of the last cycle that ran it (u_m is what
/// still acts); outside ACTIVE they are 0, as no compensation acts.
pub const TELEMETRY_NO_STEP: u32 = 1 << 0;
/// `Telemetry::flags` bit: a sensor sample arrived this cycle (accepted or not).
pub const TELEMETRY_SAMPLE: u32 = 1 << 1;
/// `Telemetry::flags` bit: a setpoint arrived this cycle; its seq is `setpoint_seq`.
pub const TELEMETRY_SETPOINT: u32 = 1 << 2;
/// `Telemetry::flags` bit: this cycle's command could not be published.
pub const TELEMETRY_PUBLISH_FAILED: u32 = 1 << 3;
/// `Telemetry::flags` bit: a load arrived this cycle; its seq is `load_seq`.
pub const TELEMETRY_LOAD: u32 = 1 << 4;

/// `TorqueCommand::reaction` / `Telemetry::reaction` / `LoopStats::reaction`: following the
/// reference (no collision, or `collision.reaction = "report"`).
pub const REACTION_NONE: u32 = 0;
/// Reaction: stopped on a collision (`stop`): the command is HOLD, the brakes hold the motors.
pub const REACTION_STOP: u32 = 1;
/// Reaction: gravity compensation only (`gravity`): the arm yields to the contact.
pub const REACTION_GRAVITY: u32 = 2;
/// Reaction: reflex (`reflex`), tau_d = g(q) + K_R tau_ext_hat: the arm backs away.
pub const REACTION_REFLEX: u32 = 3;
/// Reaction: back on the reference through the bumpless rejoin after a collision.
pub const REACTION_RECOVERING: u32 = 4;

/// `Telemetry::flags` bit: an acknowledge arrived this cycle (`frictiond::Ack`; replay feeds it
/// back from this bit).
pub const TELEMETRY_ACK: u32 = 1 << 6;
/// `Telemetry::flags` bit: the reaction waits for an acknowledge (`collision.recovery =
/// "acknowledge"`) although the external torque has been below every contact threshold for
/// `collision.release_s`.
pub const TELEMETRY_AWAITING_ACK: u32 = 1 << 5;

/// `LoopStats::rt_dma_latency_us` when the PM QoS latency target is not held.
pub const DMA_LATENCY_NOT_HELD: i32 = -1;

/// `LoopStats::rt_policy`: SCHED_OTHER (no real-time priority).
pub const POLICY_OTHER: u32 = 0;
/// `LoopStats::rt_policy`: SCHED_FIFO.
pub const POLICY_FIFO: u32 = 1;

/// `LoopStats::rt_degraded` bit: mlockall failed.
pub const DEGRADED_NO_MLOCK: u32 = 1 << 0;
/// `LoopStats::rt_degraded` bit: CPU pinning failed.
pub const DEGRADED_NO_PIN: u32 = 1 << 1;
/// `LoopStats::rt_degraded` bit: SCHED_FIFO could not be set.
pub const DEGRADED_NO_FIFO: u32 = 1 << 2;

/// `SimTruth::status` bit: the simulated brakes are engaged.
pub const SIM_BRAKED: u32 = 1 << 0;
/// `SimTruth::status` bit: the command watchdog has fired.
pub const SIM_WATCHDOG: u32 = 1 << 1;
/// `SimTruth::status` bit: a fault injection is active.
pub const SIM_INJECTING: u32 = 1 << 2;

/// One hardware cycle of measurements, written by the bridge (or hal-sim).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Table)]
#[type_name("frictiond::SensorSample")]
#[repr(C)]
pub struct SensorSample {
    /// Contract version, `ABI_VERSION`.
    pub abi_version: u32,
    /// Active joints (7 for the shipped robot); unused entries are 0.
    pub n_joints: u32,
    /// +1 per hardware cycle, from 1; a gap means lost samples.
    pub seq: u64,
    /// Acquisition time [ns, CLOCK_MONOTONIC; simulated time in lockstep].
    pub stamp_ns: u64,
    /// `seq` of the ACTIVE command whose `u_m` acted over the interval from the previous sample to
    /// this one; `APPLIED_NONE` (0) when none did (brakes, zero torque). See "Actuation".
    pub applied_seq: u64,
    /// Motor positions theta_m, motor coordinates (after the gear, before the coupling) [rad].
    pub theta_m: [f64; MAX_JOINTS],
    /// Elastic joint torques tau from the strain gauges, link coordinates, eq. (23) [Nm].
    pub tau: [f64; MAX_JOINTS],
    /// `STATUS_*` bits: 0 brakes engaged, 1 e-stop pressed, 2 drive fault; other bits must be 0.
    pub status: u32,
    /// Always 0.
    pub reserved: u32,
}

/// Motor torques computed from one `SensorSample`, written by frictiond.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Table)]
#[type_name("frictiond::TorqueCommand")]
#[repr(C)]
pub struct TorqueCommand {
    /// Contract version, `ABI_VERSION`.
    pub abi_version: u32,
    /// Active joints.
    pub n_joints: u32,
    /// `seq` of the `SensorSample` it was computed from.
    pub seq: u64,
    /// Publish time [ns].
    pub stamp_ns: u64,
    /// Motor torques u_m, motor coordinates, eq. (8) [Nm].
    pub u_m: [f64; MAX_JOINTS],
    /// `MODE_*`: 0 HOLD, 1 ACTIVE, 2 FAULT.
    pub mode: u32,
    /// `FAULT_*` bits (table below).
    pub fault: u32,
    /// `REACTION_*`: what the controller does about a collision (the bridge may show it or act
    /// on it; with `REACTION_STOP` the mode is HOLD).
    pub reaction: u32,
    /// Always 0.
    pub reserved: u32,
}

/// Per-cycle telemetry, written by frictiond every cycle.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Table)]
#[type_name("frictiond::Telemetry")]
#[repr(C)]
pub struct Telemetry {
    /// Contract version, `ABI_VERSION`.
    pub abi_version: u32,
    /// Active joints.
    pub n_joints: u32,
    /// `seq` of the sample used this cycle (or of the last one answered).
    pub seq: u64,
    /// Publish time [ns].
    pub stamp_ns: u64,
    /// Cycle index since the loop started.
    pub cycle: u64,
    /// The daemon run: its start time, the same in every message of one run [ns].
    pub run_id: u64,
    /// When the cycle woke, CLOCK_MONOTONIC [ns].
    pub wake_ns: u64,
    /// Actual minus scheduled wake time [ns].
    pub wake_latency_ns: i64,
    /// Wake to the command's publish (`wake_ns + compute_ns` is the command's stamp); 0 without a
    /// command [ns].
    pub compute_ns: i64,
    /// Command publish time minus sample stamp; 0 in lockstep (simulated stamps) [ns].
    pub sample_age_ns: i64,
    /// `seq` of the setpoint that arrived this cycle (with `TELEMETRY_SETPOINT`), else 0.
    pub setpoint_seq: u64,
    /// `seq` of the load that arrived this cycle (with `TELEMETRY_LOAD`), else 0.
    pub load_seq: u64,
    /// `STATE_*`: 0 INIT, 1 ACTIVE, 2 FAULT.
    pub state: u32,
    /// `COMPENSATION_*`: 0 none, 1 model, 2 observer, 3 hybrid.
    pub compensation: u32,
    /// `FAULT_*` bits of the command.
    pub fault: u32,
    /// `MODE_*` of the command.
    pub mode: u32,
    /// `PACING_*`: 0 free (a free-running period grid, or the sample and lockstep modes), 1 period
    /// mode's grid phase locked to the sample stamps.
    pub pacing: u32,
    /// Period mode: this wake minus the phase lock's aim (the newest sample's stamp, while
    /// locked the newest on the bridge's grid, plus `timing.phase_lead_us`), wrapped into half a
    /// period either side; 0 in the other modes and before the first sample [ns].
    pub phase_error_ns: i32,
    /// `TELEMETRY_*` bits (table below).
    pub flags: u32,
    /// Bit i: joint i + 1's external torque estimate is above its contact threshold (the lower,
    /// `collision.contact_nm`), with hysteresis and the minimum duration.
    pub contact: u32,
    /// Bit i: the same above the collision threshold (the upper, `collision.collision_nm`).
    pub collision: u32,
    /// `REACTION_*` in force this cycle.
    pub reaction: u32,
    /// The link in contact (1-based): the most distal joint whose contact bit is set; 0 none.
    pub contact_link: u32,
    /// Bit i: motor i + 1's energy monitor is tripped (E_fric above its threshold, or at rest
    /// above its rest threshold, and not yet below the hysteresis).
    pub energy_tripped: u32,
    /// Bit i: motor i + 1's online-identified friction (f_c or f_v) is beyond
    /// `identification.drift_alert` of its calibrated value (`robot.f_c`, `robot.f_v`).
    pub friction_drift: u32,
    /// Bit i: motor i + 1's reference is at rest (commanded slower than `energy.rest_speed` for
    /// `energy.rest_after_s`): the energy monitor's rest threshold applies to it.
    pub at_rest: u32,
    /// The shutdown ramp's scale of the compensation, 1 outside it, 0 to 1 [1].
    pub compensation_scale: f64,
    /// Desired link position q_d, link coordinates [rad].
    pub q_d: [f64; MAX_JOINTS],
    /// Position error q_d - q, link coordinates, q = theta - K^-1 tau [rad].
    pub q_err: [f64; MAX_JOINTS],
    /// Observer friction estimate tau_f_hat, motor coordinates, eq. (6) [Nm].
    pub tau_f_hat: [f64; MAX_JOINTS],
    /// Model friction f_c sgn(theta_m') + f_v theta_m', motor coordinates, eq. (4) [Nm].
    pub tau_f_model: [f64; MAX_JOINTS],
    /// The hybrid feedforward: the online-identified model of eq. (4) on the commanded motor
    /// velocity theta_d', motor coordinates (computed in every mode, applied in hybrid) [Nm].
    pub tau_f_ff: [f64; MAX_JOINTS],
    /// Friction energy per motor, eq. (19): generated by friction and compensation over the worst
    /// interval ending now within `energy.window_s`, >= 0 [J].
    pub e_fric: [f64; MAX_JOINTS],
    /// E_rest per motor: what friction and compensation generated over the worst interval
    /// within both the window and the current rest of the motor's reference (`at_rest`), the
    /// energy the rest threshold `energy.rest_threshold_j` applies to; 0 in motion [J].
    pub e_rest: [f64; MAX_JOINTS],
    /// Compensation scale rho per motor, 0 to 1 [1].
    pub rho: [f64; MAX_JOINTS],
    /// Commanded motor torques u_m [Nm].
    pub u_m: [f64; MAX_JOINTS],
    /// Model residual: the measured joint torque minus the link torque the model expects for
    /// the reference, tau - tau_d (link coordinates). Near 0 when the model and its payload are
    /// right (with `feedforward = "dynamics"`, or at rest); an unmodelled load shows here as
    /// its torque [Nm].
    pub tau_residual: [f64; MAX_JOINTS],
    /// External joint torque estimate tau_ext_hat = r of the link-side momentum observer, link
    /// coordinates: the true external torque through 1/(s/K_O + 1) [Nm].
    pub tau_ext_hat: [f64; MAX_JOINTS],
}

/// A fixed-bucket histogram of nanosecond durations, cumulative since the loop started.
///
/// Bucket edges: docs/CONTRACT.md (`frictiond_contract::histogram::bucket_lower_ns`). Negative values
/// count in bucket 0.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Table)]
#[type_name("frictiond::Histogram")]
#[repr(C)]
pub struct Histogram {
    /// Values recorded since the loop started.
    pub count: u64,
    /// Smallest value; 0 when empty [ns].
    pub min_ns: i64,
    /// Largest value; 0 when empty [ns].
    pub max_ns: i64,
    /// Sum of all values, for the mean [ns].
    pub sum_ns: i64,
    /// Counts per bucket (edges below).
    pub buckets: [u64; HIST_BUCKETS],
}

/// Loop statistics, written by frictiond at 10 Hz or more.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Table)]
#[type_name("frictiond::LoopStats")]
#[repr(C)]
pub struct LoopStats {
    /// Contract version, `ABI_VERSION`.
    pub abi_version: u32,
    /// Active joints.
    pub n_joints: u32,
    /// +1 per LoopStats.
    pub seq: u64,
    /// Publish time [ns].
    pub stamp_ns: u64,
    /// Control period [ns].
    pub period_ns: u64,
    /// Loop start [ns].
    pub start_ns: u64,
    /// Cycles since the loop started.
    #[field(counter = "normal")]
    pub cycles: u64,
    /// Cycles that ended after the next deadline (skipped to the next grid point).
    #[field(counter)]
    pub overruns: u64,
    /// Samples lost, from gaps in `seq`.
    #[field(counter)]
    pub missed_samples: u64,
    /// Times the sample stream went stale (`safety.stale_cycles`).
    #[field(counter)]
    pub stale_episodes: u64,
    /// Entries into FAULT.
    #[field(counter)]
    pub faults: u64,
    /// Heap allocations on the loop thread since the loop started, outside iceoryx2's connection
    /// updates (0 by design).
    #[field(counter)]
    pub allocations: u64,
    /// Heap allocations iceoryx2 made on the loop thread to connect ports that appeared after the
    /// start (a monitor, a restarted bridge), counted apart.
    #[field(counter = "normal")]
    pub port_allocations: u64,
    /// Sensor streams started: the first, each new publisher (a restarted or another bridge), each
    /// after a stale episode.
    #[field(counter = "normal")]
    pub streams: u64,
    /// iceoryx2 receive failures (sensor, setpoint).
    #[field(counter)]
    pub receive_errors: u64,
    /// iceoryx2 loan, send or notify failures (command, telemetry, stats, keyframe).
    #[field(counter)]
    pub send_errors: u64,
    /// iceoryx2 failures to connect a port that appeared (`update_connections`).
    #[field(counter)]
    pub connect_errors: u64,
    /// Failed waits: on or for the sensor event (iceoryx2), or the loop's sleep (the kernel).
    #[field(counter)]
    pub wait_errors: u64,
    /// Rejected samples by reason index (reject table above).
    #[field(counter, names = RejectReason::NAMES)]
    pub rejected: [u64; REJECT_REASONS],
    /// Setpoints not taken, by reason index (setpoint table below).
    #[field(counter, names = SetpointReject::NAMES)]
    pub rejected_setpoints: [u64; SETPOINT_REJECT_REASONS],
    /// The daemon run: its start time, as in Telemetry [ns].
    pub run_id: u64,
    /// CPU the loop is pinned to, -1 if not pinned.
    pub rt_cpu: i32,
    /// `POLICY_*` obtained: 0 SCHED_OTHER, 1 SCHED_FIFO.
    pub rt_policy: u32,
    /// Real-time priority obtained (0 for SCHED_OTHER).
    pub rt_priority: i32,
    /// 1 when mlockall succeeded.
    pub rt_memory_locked: u32,
    /// `DEGRADED_*` bits: 0 no mlock, 1 not pinned, 2 no SCHED_FIFO; 0 means fully real-time.
    pub rt_degraded: u32,
    /// `STATE_*` at publish time.
    pub state: u32,
    /// `COMPENSATION_*`.
    pub compensation: u32,
    /// `TIMING_*`: 0 period, 1 sample, 2 lockstep.
    pub timing: u32,
    /// PM QoS CPU latency target held on /dev/cpu_dma_latency for the daemon's lifetime (0: no deep
    /// idle states); `DMA_LATENCY_NOT_HELD` (-1) when not held [us].
    pub rt_dma_latency_us: i32,
    /// `PACING_*` at publish time, as in Telemetry.
    pub pacing: u32,
    /// Loads not taken, by reason index (load table below).
    #[field(counter, names = LoadReject::NAMES)]
    pub rejected_loads: [u64; LOAD_REJECT_REASONS],
    /// `seq` of the load in force, 0 for `robot.payload` of the configuration.
    pub load_seq: u64,
    /// How far the load in force is blended in, 0 to 1 [-].
    pub load_blend: f64,
    /// Mass of the load in force (the blend's target) [kg].
    pub load_mass: f64,
    /// Its centre of mass in the tip frame [m].
    pub load_com: [f64; 3],
    /// Its inertia about the centre of mass, tip-frame axes: Ixx, Iyy, Izz, Ixy, Ixz, Iyz [kg m^2].
    pub load_inertia: [f64; 6],
    /// Energy monitor threshold per motor [J].
    pub e_fric_threshold: [f64; MAX_JOINTS],
    /// Contact threshold per joint (`collision.contact_nm`) [Nm].
    pub contact_threshold: [f64; MAX_JOINTS],
    /// Collision threshold per joint (`collision.collision_nm`) [Nm].
    pub collision_threshold: [f64; MAX_JOINTS],
    /// Largest |tau_ext_hat| per joint since the loop started [Nm]: how close normal motion came
    /// to the thresholds.
    pub tau_ext_peak: [f64; MAX_JOINTS],
    /// Contacts: times any joint's contact bit rose from none (an event of the world, not of
    /// the loop).
    #[field(counter = "normal")]
    pub contacts: u64,
    /// Collisions: times any joint's collision bit rose from none.
    #[field(counter = "normal")]
    pub collisions: u64,
    /// Reactions ended by an acknowledge (`collision.recovery = "acknowledge"`).
    #[field(counter = "normal")]
    pub acknowledged: u64,
    /// `REACTION_*` at publish time.
    pub reaction: u32,
    /// The link of the last contact (1-based), 0 before any.
    pub contact_link: u32,
    /// Energy monitor trips: times a motor's trip rose (an event of the friction, not of the
    /// loop).
    #[field(counter = "normal")]
    pub energy_trips: u64,
    /// Friction drift alerts: times any motor's `friction_drift` bit rose from none.
    #[field(counter = "normal")]
    pub friction_drift_alerts: u64,
    /// Bit i: motor i + 1's identified friction is beyond the drift fraction (as in Telemetry).
    pub friction_drift: u32,
    /// Always 0.
    pub reserved: u32,
    /// The alert's fraction of the calibrated value (`identification.drift_alert`) [-].
    pub friction_drift_fraction: f64,
    /// Calibrated Coulomb friction per motor (`robot.f_c`) [Nm].
    pub f_c_calibrated: [f64; MAX_JOINTS],
    /// Calibrated viscous friction per motor (`robot.f_v`) [Nm s/rad].
    pub f_v_calibrated: [f64; MAX_JOINTS],
    /// Online-identified Coulomb friction f_c per motor (recursive least squares with
    /// forgetting on the observer's estimate) [Nm].
    pub f_c_hat: [f64; MAX_JOINTS],
    /// Online-identified viscous friction f_v per motor [Nm s/rad].
    pub f_v_hat: [f64; MAX_JOINTS],
    /// Standard error of `f_c_hat` [Nm].
    pub f_c_sd: [f64; MAX_JOINTS],
    /// Standard error of `f_v_hat` [Nm s/rad].
    pub f_v_sd: [f64; MAX_JOINTS],
    /// Wake latency: actual minus scheduled wake time.
    pub wake_latency: Histogram,
    /// Compute time: wake to the command's publish.
    pub compute: Histogram,
    /// Sample age: command publish time minus sample stamp.
    pub sample_age: Histogram,
}

/// An external reference, written by a planner (optional).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Table)]
#[type_name("frictiond::Setpoint")]
#[repr(C)]
pub struct Setpoint {
    /// Contract version, `ABI_VERSION`.
    pub abi_version: u32,
    /// Active joints.
    pub n_joints: u32,
    /// +1 per setpoint.
    pub seq: u64,
    /// Write time [ns].
    pub stamp_ns: u64,
    /// Desired link position q_d, link coordinates [rad].
    pub q_d: [f64; MAX_JOINTS],
    /// Desired link velocity, link coordinates [rad/s].
    pub qd_dot: [f64; MAX_JOINTS],
    /// The setpoint expires this long after `stamp_ns`; frictiond then holds the last position
    /// [ns].
    pub valid_for_ns: u64,
}

/// A payload rigidly on the tip frame, written by an application (libfranka's `setLoad`);
/// frictiond checks it and blends it in over `robot.payload_blend_s`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Table)]
#[type_name("frictiond::Load")]
#[repr(C)]
pub struct Load {
    /// Contract version, `ABI_VERSION`.
    pub abi_version: u32,
    /// Active joints.
    pub n_joints: u32,
    /// +1 per load.
    pub seq: u64,
    /// Write time [ns].
    pub stamp_ns: u64,
    /// Mass [kg].
    pub mass: f64,
    /// Centre of mass in the tip frame [m].
    pub com: [f64; 3],
    /// Inertia about the centre of mass, tip-frame axes: Ixx, Iyy, Izz, Ixy, Ixz, Iyz [kg m^2].
    pub inertia: [f64; 6],
}

/// An acknowledge of the collision reaction in force, written by an operator's tool or the
/// application (not served yet: docs/CONTRACT.md); it ends a reaction of `collision.recovery = "acknowledge"`
/// once the contact is gone. One arriving while no reaction holds does nothing.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Table)]
#[type_name("frictiond::Ack")]
#[repr(C)]
pub struct Ack {
    /// Contract version, `ABI_VERSION`.
    pub abi_version: u32,
    /// Active joints.
    pub n_joints: u32,
    /// +1 per acknowledge.
    pub seq: u64,
    /// Write time [ns].
    pub stamp_ns: u64,
}

/// Ground truth of the simulation, written by hal-sim only.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Table)]
#[type_name("frictiond::SimTruth")]
#[repr(C)]
pub struct SimTruth {
    /// Contract version, `ABI_VERSION`.
    pub abi_version: u32,
    /// Active joints.
    pub n_joints: u32,
    /// `seq` of the sensor sample taken at this state.
    pub seq: u64,
    /// Simulated time [ns].
    pub stamp_ns: u64,
    /// Link positions q [rad].
    pub q: [f64; MAX_JOINTS],
    /// Link velocities q' [rad/s].
    pub q_dot: [f64; MAX_JOINTS],
    /// True motor positions theta_m, motor coordinates, before quantisation [rad].
    pub theta_m: [f64; MAX_JOINTS],
    /// True motor velocities theta_m', motor coordinates [rad/s].
    pub theta_m_dot: [f64; MAX_JOINTS],
    /// True elastic joint torque tau, link coordinates, before sensor noise [Nm].
    pub tau: [f64; MAX_JOINTS],
    /// True motor friction tau_fm, motor coordinates, the mean over the period that ended at this
    /// sample [Nm].
    pub tau_f: [f64; MAX_JOINTS],
    /// LuGre bristle deflection z; 0 for the static models [rad].
    pub friction_state: [f64; MAX_JOINTS],
    /// True external joint torque J_P^T F of the scenario's forces, link coordinates [Nm].
    pub tau_ext: [f64; MAX_JOINTS],
    /// The scenario's external force, summed over its events, base coordinates [N].
    pub f_ext: [f64; 3],
    /// Bit i: motor i sticking.
    pub stuck: u32,
    /// `SIM_*` bits: 0 braked, 1 watchdog fired, 2 fault injection active.
    pub status: u32,
}

/// The whole state of frictiond's cycle at one instant, as words, for replay from any point of
/// a recording (written by frictiond every `timing.keyframe_hz`; daemon/src/snapshot.rs).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Table)]
#[type_name("frictiond::Keyframe")]
#[repr(C)]
pub struct Keyframe {
    /// Contract version, `ABI_VERSION`.
    pub abi_version: u32,
    /// Active joints.
    pub n_joints: u32,
    /// +1 per keyframe of the run.
    pub seq: u64,
    /// Publish time [ns].
    pub stamp_ns: u64,
    /// The daemon run, as in Telemetry [ns].
    pub run_id: u64,
    /// The state is the one before this cycle ran.
    pub cycle: u64,
    /// Words of `state` in use.
    pub words: u32,
    /// Always 0.
    pub reserved: u32,
    /// The state, in frictiond's own order (daemon/src/snapshot.rs): only the build and
    /// configuration that wrote it read it back.
    pub state: [u64; KEYFRAME_WORDS],
}

/// frictiond's effective configuration (TOML), published once per run before its first cycle
/// and kept for late readers (history 1), so a recording can be replayed with it.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Table)]
#[type_name("frictiond::DaemonConfig")]
#[repr(C)]
pub struct DaemonConfig {
    /// Contract version, `ABI_VERSION`.
    pub abi_version: u32,
    /// Active joints.
    pub n_joints: u32,
    /// +1 per configuration the run publishes (1).
    pub seq: u64,
    /// Publish time [ns].
    pub stamp_ns: u64,
    /// The daemon run, as in Telemetry [ns].
    pub run_id: u64,
    /// The configuration as TOML, UTF-8, NUL-padded.
    pub text: [u8; CONFIG_TEXT_BYTES],
}

macro_rules! zeroed_with_abi {
    ($($t:ident),*) => {$(
        impl $t {
            /// All fields 0 except `abi_version` = `ABI_VERSION`.
            pub const fn zeroed() -> Self {
                // SAFETY: every field is an integer, a float or an array or struct of them; the
                // all-zero bit pattern is a valid value of each.
                let mut v: Self = unsafe { core::mem::zeroed() };
                v.abi_version = ABI_VERSION;
                v
            }
        }
        impl Default for $t {
            fn default() -> Self {
                Self::zeroed()
            }
        }
    )*};
}
zeroed_with_abi!(
    SensorSample,
    TorqueCommand,
    Telemetry,
    LoopStats,
    Setpoint,
    Load,
    Ack,
    SimTruth,
    Keyframe,
    DaemonConfig
);

impl Histogram {
    /// An empty histogram.
    pub const fn zeroed() -> Self {
        Self {
            count: 0,
            min_ns: 0,
            max_ns: 0,
            sum_ns: 0,
            buckets: [0; HIST_BUCKETS],
        }
    }
}

impl Default for Histogram {
    fn default() -> Self {
        Self::zeroed()
    }
}

/// Every struct of the contract with the size and alignment the ABI fixes for it (checked at
/// compile time below); the C header, the Python mirror and their checks walk this list.
pub const LAYOUT: [(&Table, usize, usize); 11] = [
    (SensorSample::TABLE, 152, 8),
    (TorqueCommand::TABLE, 96, 8),
    (Telemetry::TABLE, 768, 8),
    (Histogram::TABLE, 32 + 8 * HIST_BUCKETS, 8),
    (LoopStats::TABLE, 1064 + 3 * (32 + 8 * HIST_BUCKETS), 8),
    (Setpoint::TABLE, 144, 8),
    (Load::TABLE, 104, 8),
    (Ack::TABLE, 24, 8),
    (SimTruth::TABLE, 504, 8),
    (Keyframe::TABLE, 48 + 8 * KEYFRAME_WORDS, 8),
    (DaemonConfig::TABLE, 32 + CONFIG_TEXT_BYTES, 8),
];

const _: () = {
    let mut i = 0;
    while i < LAYOUT.len() {
        assert!(
            LAYOUT[i].0.size == LAYOUT[i].1,
            "an ABI size changed: update LAYOUT and ABI_VERSION"
        );
        assert!(LAYOUT[i].0.align == LAYOUT[i].2, "an ABI alignment changed");
        i += 1;
    }
};

// Every reason has its slot.
const _: () = assert!(RejectReason::ALL.len() <= REJECT_REASONS);
const _: () = assert!(SetpointReject::ALL.len() <= SETPOINT_REJECT_REASONS);
const _: () = assert!(LoadReject::ALL.len() <= LOAD_REJECT_REASONS);

/// Lists scalar constants with their values, for the generated mirrors (the C header's macros
/// come from cbindgen, the Python module from this list).
macro_rules! constant_list {
    ($($c:ident),* $(,)?) => {
        /// Every scalar constant of the contract with its value, in source order (checked
        /// against this file by `tests/c_header.rs`).
        #[allow(clippy::unnecessary_cast)] // some are i64 already
        pub const CONSTANTS: &[(&str, i64)] = &[$((stringify!($c), $c as i64)),*];
    };
}
constant_list!(
    ABI_VERSION,
    MAX_JOINTS,
    REJECT_REASONS,
    SETPOINT_REJECT_REASONS,
    LOAD_REJECT_REASONS,
    KEYFRAME_WORDS,
    CONFIG_TEXT_BYTES,
    HIST_BUCKETS,
    APPLIED_NONE,
    STATUS_BRAKES,
    STATUS_ESTOP,
    STATUS_DRIVE_FAULT,
    MODE_HOLD,
    MODE_ACTIVE,
    MODE_FAULT,
    FAULT_STALE,
    FAULT_REJECT_LIMIT,
    FAULT_NON_FINITE,
    FAULT_ESTOP,
    FAULT_DRIVE,
    FAULT_PUBLISH,
    STATE_INIT,
    STATE_ACTIVE,
    STATE_FAULT,
    COMPENSATION_NONE,
    COMPENSATION_MODEL,
    COMPENSATION_OBSERVER,
    COMPENSATION_HYBRID,
    TIMING_PERIOD,
    TIMING_SAMPLE,
    TIMING_LOCKSTEP,
    PACING_FREE,
    PACING_LOCKED,
    TELEMETRY_NO_STEP,
    TELEMETRY_SAMPLE,
    TELEMETRY_SETPOINT,
    TELEMETRY_PUBLISH_FAILED,
    TELEMETRY_LOAD,
    REACTION_NONE,
    REACTION_STOP,
    REACTION_GRAVITY,
    REACTION_REFLEX,
    REACTION_RECOVERING,
    TELEMETRY_ACK,
    TELEMETRY_AWAITING_ACK,
    DMA_LATENCY_NOT_HELD,
    POLICY_OTHER,
    POLICY_FIFO,
    DEGRADED_NO_MLOCK,
    DEGRADED_NO_PIN,
    DEGRADED_NO_FIFO,
    SIM_BRAKED,
    SIM_WATCHDOG,
    SIM_INJECTING,
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_names_match_the_contract() {
        // SAFETY: type_name only returns the literal given to the derive.
        unsafe {
            assert_eq!(SensorSample::type_name(), "frictiond::SensorSample");
            assert_eq!(TorqueCommand::type_name(), "frictiond::TorqueCommand");
            assert_eq!(Telemetry::type_name(), "frictiond::Telemetry");
            assert_eq!(LoopStats::type_name(), "frictiond::LoopStats");
            assert_eq!(Setpoint::type_name(), "frictiond::Setpoint");
            assert_eq!(SimTruth::type_name(), "frictiond::SimTruth");
        }
    }

    #[test]
    fn sensor_sample_field_offsets_follow_the_spec_order() {
        use core::mem::offset_of;
        assert_eq!(offset_of!(SensorSample, abi_version), 0);
        assert_eq!(offset_of!(SensorSample, n_joints), 4);
        assert_eq!(offset_of!(SensorSample, seq), 8);
        assert_eq!(offset_of!(SensorSample, stamp_ns), 16);
        assert_eq!(offset_of!(SensorSample, applied_seq), 24);
        assert_eq!(offset_of!(SensorSample, theta_m), 32);
        assert_eq!(offset_of!(SensorSample, tau), 88);
        assert_eq!(offset_of!(SensorSample, status), 144);
        assert_eq!(offset_of!(SensorSample, reserved), 148);
        assert_eq!(offset_of!(TorqueCommand, u_m), 24);
        assert_eq!(offset_of!(TorqueCommand, mode), 80);
        assert_eq!(offset_of!(TorqueCommand, fault), 84);
    }

    #[test]
    fn zeroed_payloads_carry_the_abi_version() {
        assert_eq!(SensorSample::zeroed().abi_version, ABI_VERSION);
        assert_eq!(LoopStats::default().abi_version, ABI_VERSION);
        assert_eq!(SimTruth::zeroed().theta_m, [0.0; MAX_JOINTS]);
    }
}
