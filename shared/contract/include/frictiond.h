/*
 * frictiond contract, ABI v9: payloads, constants, iceoryx2 type names, service names
 * and QoS, for bridges written in C or C++ (the static assertions need C11 or C++11).
 *
 * GENERATED FILE, DO NOT EDIT. cbindgen generates the structs and constants from
 * shared/contract/src/payloads.rs; shared/contract/tests/c_header.rs appends the trailer from
 * the Rust values of the frictiond-contract crate. After changing the contract, regenerate
 * with
 *
 *     FRICTIOND_UPDATE_GENERATED=1 cargo test -p frictiond-contract
 *
 * and check the result in. Units are SI (rad, rad/s, Nm, J, s); times are CLOCK_MONOTONIC
 * nanoseconds. Field order is layout order; the static assertions at the end of this file let
 * the compiler check the layout.
 */

#ifndef FRICTIOND_H
#define FRICTIOND_H

#include <stdint.h>

// Contract version carried in every payload's `abi_version`.
#define FRICTIOND_ABI_VERSION 9

// Capacity of every per-joint array.
#define FRICTIOND_MAX_JOINTS 7

// Number of reject reasons counted in `LoopStats::rejected` (room for future reasons).
#define FRICTIOND_REJECT_REASONS 8

// Number of setpoint reject reasons counted in `LoopStats::rejected_setpoints` (room for
// future reasons).
#define FRICTIOND_SETPOINT_REJECT_REASONS 8

// Number of load reject reasons counted in `LoopStats::rejected_loads`.
#define FRICTIOND_LOAD_REJECT_REASONS 4

// Words of state a `Keyframe` holds.
#define FRICTIOND_KEYFRAME_WORDS 2048

// Bytes of the effective configuration text a `DaemonConfig` holds (UTF-8, NUL-padded).
#define FRICTIOND_CONFIG_TEXT_BYTES 16384

// Number of buckets of every `Histogram`; the edges are given in docs/CONTRACT.md.
#define FRICTIOND_HIST_BUCKETS 336

// `SensorSample::applied_seq` when no ACTIVE command acted over the interval (sample seqs
// start at 1).
#define FRICTIOND_APPLIED_NONE 0

// `SensorSample::status` bit: brakes engaged.
#define FRICTIOND_STATUS_BRAKES (1 << 0)

// `SensorSample::status` bit: e-stop pressed.
#define FRICTIOND_STATUS_ESTOP (1 << 1)

// `SensorSample::status` bit: drive fault.
#define FRICTIOND_STATUS_DRIVE_FAULT (1 << 2)

// `TorqueCommand::mode`: no torque authority, keep the brakes engaged.
#define FRICTIOND_MODE_HOLD 0

// `TorqueCommand::mode`: apply `u_m`.
#define FRICTIOND_MODE_ACTIVE 1

// `TorqueCommand::mode`: safe stop, brakes.
#define FRICTIOND_MODE_FAULT 2

// `TorqueCommand::fault` bit: no new sample for `safety.stale_cycles` cycles.
#define FRICTIOND_FAULT_STALE (1 << 0)

// `TorqueCommand::fault` bit: `safety.reject_limit` rejected samples in a row.
#define FRICTIOND_FAULT_REJECT_LIMIT (1 << 1)

// `TorqueCommand::fault` bit: non-finite internal state or output.
#define FRICTIOND_FAULT_NON_FINITE (1 << 2)

// `TorqueCommand::fault` bit: the bridge reported e-stop pressed.
#define FRICTIOND_FAULT_ESTOP (1 << 3)

// `TorqueCommand::fault` bit: the bridge reported a drive fault.
#define FRICTIOND_FAULT_DRIVE (1 << 4)

// `TorqueCommand::fault` bit: `safety.publish_fail_limit` command publishes in a row failed.
#define FRICTIOND_FAULT_PUBLISH (1 << 5)

// `Telemetry::state` / `LoopStats::state`: no valid sample yet, or recovering.
#define FRICTIOND_STATE_INIT 0

// Daemon state: controlling.
#define FRICTIOND_STATE_ACTIVE 1

// Daemon state: fault, zero torque.
#define FRICTIOND_STATE_FAULT 2

// Compensation mode code: no friction compensation.
#define FRICTIOND_COMPENSATION_NONE 0

// Compensation mode code: model-based f_c sgn(v) + f_v v with nominal Table I values.
#define FRICTIOND_COMPENSATION_MODEL 1

// Compensation mode code: friction observer, eqs. (5)-(8).
#define FRICTIOND_COMPENSATION_OBSERVER 2

// Compensation mode code: hybrid, the online-identified model as feedforward on the commanded
// motor velocity and the observer on the residual.
#define FRICTIOND_COMPENSATION_HYBRID 3

// Timing mode code: fixed absolute-time grid, newest sample.
#define FRICTIOND_TIMING_PERIOD 0

// Timing mode code: wait on the sensor event with a 1.5-period deadline.
#define FRICTIOND_TIMING_SAMPLE 1

// Timing mode code: one command per sample, time from sample stamps (simulation).
#define FRICTIOND_TIMING_LOCKSTEP 2

// `Telemetry::pacing` / `LoopStats::pacing`: the cycle is not phase locked (a free-running
// period grid, or the sample and lockstep modes, where the sample itself paces the cycle).
#define FRICTIOND_PACING_FREE 0

// Pacing: period mode's grid is phase locked to the bridge's sample stamps.
#define FRICTIOND_PACING_LOCKED 1

// `Telemetry::flags` bit: the controller did not run on a new sample this cycle (none arrived,
// or it was rejected, or the daemon is not ACTIVE). While ACTIVE, q_d, q_err, tau_f_hat,
// tau_f_model, e_fric, rho and u_m then repeat those of the last cycle that ran it (u_m is what
// still acts); outside ACTIVE they are 0, as no compensation acts.
#define FRICTIOND_TELEMETRY_NO_STEP (1 << 0)

// `Telemetry::flags` bit: a sensor sample arrived this cycle (accepted or not).
#define FRICTIOND_TELEMETRY_SAMPLE (1 << 1)

// `Telemetry::flags` bit: a setpoint arrived this cycle; its seq is `setpoint_seq`.
#define FRICTIOND_TELEMETRY_SETPOINT (1 << 2)

// `Telemetry::flags` bit: this cycle's command could not be published.
#define FRICTIOND_TELEMETRY_PUBLISH_FAILED (1 << 3)

// `Telemetry::flags` bit: a load arrived this cycle; its seq is `load_seq`.
#define FRICTIOND_TELEMETRY_LOAD (1 << 4)

// `TorqueCommand::reaction` / `Telemetry::reaction` / `LoopStats::reaction`: following the
// reference (no collision, or `collision.reaction = "report"`).
#define FRICTIOND_REACTION_NONE 0

// Reaction: stopped on a collision (`stop`): the command is HOLD, the brakes hold the motors.
#define FRICTIOND_REACTION_STOP 1

// Reaction: gravity compensation only (`gravity`): the arm yields to the contact.
#define FRICTIOND_REACTION_GRAVITY 2

// Reaction: reflex (`reflex`), tau_d = g(q) + K_R tau_ext_hat: the arm backs away.
#define FRICTIOND_REACTION_REFLEX 3

// Reaction: back on the reference through the bumpless rejoin after a collision.
#define FRICTIOND_REACTION_RECOVERING 4

// `Telemetry::flags` bit: an acknowledge arrived this cycle (`frictiond::Ack`; replay feeds it
// back from this bit).
#define FRICTIOND_TELEMETRY_ACK (1 << 6)

// `Telemetry::flags` bit: the reaction waits for an acknowledge (`collision.recovery =
// "acknowledge"`) although the external torque has been below every contact threshold for
// `collision.release_s`.
#define FRICTIOND_TELEMETRY_AWAITING_ACK (1 << 5)

// `LoopStats::rt_dma_latency_us` when the PM QoS latency target is not held.
#define FRICTIOND_DMA_LATENCY_NOT_HELD -1

// `LoopStats::rt_policy`: SCHED_OTHER (no real-time priority).
#define FRICTIOND_POLICY_OTHER 0

// `LoopStats::rt_policy`: SCHED_FIFO.
#define FRICTIOND_POLICY_FIFO 1

// `LoopStats::rt_degraded` bit: mlockall failed.
#define FRICTIOND_DEGRADED_NO_MLOCK (1 << 0)

// `LoopStats::rt_degraded` bit: CPU pinning failed.
#define FRICTIOND_DEGRADED_NO_PIN (1 << 1)

// `LoopStats::rt_degraded` bit: SCHED_FIFO could not be set.
#define FRICTIOND_DEGRADED_NO_FIFO (1 << 2)

// `SimTruth::status` bit: the simulated brakes are engaged.
#define FRICTIOND_SIM_BRAKED (1 << 0)

// `SimTruth::status` bit: the command watchdog has fired.
#define FRICTIOND_SIM_WATCHDOG (1 << 1)

// `SimTruth::status` bit: a fault injection is active.
#define FRICTIOND_SIM_INJECTING (1 << 2)

// One hardware cycle of measurements, written by the bridge (or hal-sim).
typedef struct frictiond_SensorSample {
  // Contract version, `ABI_VERSION`.
  uint32_t abi_version;
  // Active joints (7 for the shipped robot); unused entries are 0.
  uint32_t n_joints;
  // +1 per hardware cycle, from 1; a gap means lost samples.
  uint64_t seq;
  // Acquisition time [ns, CLOCK_MONOTONIC; simulated time in lockstep].
  uint64_t stamp_ns;
  // `seq` of the ACTIVE command whose `u_m` acted over the interval from the previous sample to
  // this one; `APPLIED_NONE` (0) when none did (brakes, zero torque). See "Actuation".
  uint64_t applied_seq;
  // Motor positions theta_m, motor coordinates (after the gear, before the coupling) [rad].
  double theta_m[FRICTIOND_MAX_JOINTS];
  // Elastic joint torques tau from the strain gauges, link coordinates, eq. (23) [Nm].
  double tau[FRICTIOND_MAX_JOINTS];
  // `STATUS_*` bits: 0 brakes engaged, 1 e-stop pressed, 2 drive fault; other bits must be 0.
  uint32_t status;
  // Always 0.
  uint32_t reserved;
} frictiond_SensorSample;

// Motor torques computed from one `SensorSample`, written by frictiond.
typedef struct frictiond_TorqueCommand {
  // Contract version, `ABI_VERSION`.
  uint32_t abi_version;
  // Active joints.
  uint32_t n_joints;
  // `seq` of the `SensorSample` it was computed from.
  uint64_t seq;
  // Publish time [ns].
  uint64_t stamp_ns;
  // Motor torques u_m, motor coordinates, eq. (8) [Nm].
  double u_m[FRICTIOND_MAX_JOINTS];
  // `MODE_*`: 0 HOLD, 1 ACTIVE, 2 FAULT.
  uint32_t mode;
  // `FAULT_*` bits (table below).
  uint32_t fault;
  // `REACTION_*`: what the controller does about a collision (the bridge may show it or act
  // on it; with `REACTION_STOP` the mode is HOLD).
  uint32_t reaction;
  // Always 0.
  uint32_t reserved;
} frictiond_TorqueCommand;

// Per-cycle telemetry, written by frictiond every cycle.
typedef struct frictiond_Telemetry {
  // Contract version, `ABI_VERSION`.
  uint32_t abi_version;
  // Active joints.
  uint32_t n_joints;
  // `seq` of the sample used this cycle (or of the last one answered).
  uint64_t seq;
  // Publish time [ns].
  uint64_t stamp_ns;
  // Cycle index since the loop started.
  uint64_t cycle;
  // The daemon run: its start time, the same in every message of one run [ns].
  uint64_t run_id;
  // When the cycle woke, CLOCK_MONOTONIC [ns].
  uint64_t wake_ns;
  // Actual minus scheduled wake time [ns].
  int64_t wake_latency_ns;
  // Wake to the command's publish (`wake_ns + compute_ns` is the command's stamp); 0 without a
  // command [ns].
  int64_t compute_ns;
  // Command publish time minus sample stamp; 0 in lockstep (simulated stamps) [ns].
  int64_t sample_age_ns;
  // `seq` of the setpoint that arrived this cycle (with `TELEMETRY_SETPOINT`), else 0.
  uint64_t setpoint_seq;
  // `seq` of the load that arrived this cycle (with `TELEMETRY_LOAD`), else 0.
  uint64_t load_seq;
  // `STATE_*`: 0 INIT, 1 ACTIVE, 2 FAULT.
  uint32_t state;
  // `COMPENSATION_*`: 0 none, 1 model, 2 observer, 3 hybrid.
  uint32_t compensation;
  // `FAULT_*` bits of the command.
  uint32_t fault;
  // `MODE_*` of the command.
  uint32_t mode;
  // `PACING_*`: 0 free (a free-running period grid, or the sample and lockstep modes), 1 period
  // mode's grid phase locked to the sample stamps.
  uint32_t pacing;
  // Period mode: this wake minus the phase lock's aim (the newest sample's stamp, while
  // locked the newest on the bridge's grid, plus `timing.phase_lead_us`), wrapped into half a
  // period either side; 0 in the other modes and before the first sample [ns].
  int32_t phase_error_ns;
  // `TELEMETRY_*` bits (table below).
  uint32_t flags;
  // Bit i: joint i + 1's external torque estimate is above its contact threshold (the lower,
  // `collision.contact_nm`), with hysteresis and the minimum duration.
  uint32_t contact;
  // Bit i: the same above the collision threshold (the upper, `collision.collision_nm`).
  uint32_t collision;
  // `REACTION_*` in force this cycle.
  uint32_t reaction;
  // The link in contact (1-based): the most distal joint whose contact bit is set; 0 none.
  uint32_t contact_link;
  // Bit i: motor i + 1's energy monitor is tripped (E_fric above its threshold, or at rest
  // above its rest threshold, and not yet below the hysteresis).
  uint32_t energy_tripped;
  // Bit i: motor i + 1's online-identified friction (f_c or f_v) is beyond
  // `identification.drift_alert` of its calibrated value (`robot.f_c`, `robot.f_v`).
  uint32_t friction_drift;
  // Bit i: motor i + 1's reference is at rest (commanded slower than `energy.rest_speed` for
  // `energy.rest_after_s`): the energy monitor's rest threshold applies to it.
  uint32_t at_rest;
  // The shutdown ramp's scale of the compensation, 1 outside it, 0 to 1 [1].
  double compensation_scale;
  // Desired link position q_d, link coordinates [rad].
  double q_d[FRICTIOND_MAX_JOINTS];
  // Position error q_d - q, link coordinates, q = theta - K^-1 tau [rad].
  double q_err[FRICTIOND_MAX_JOINTS];
  // Observer friction estimate tau_f_hat, motor coordinates, eq. (6) [Nm].
  double tau_f_hat[FRICTIOND_MAX_JOINTS];
  // Model friction f_c sgn(theta_m') + f_v theta_m', motor coordinates, eq. (4) [Nm].
  double tau_f_model[FRICTIOND_MAX_JOINTS];
  // The hybrid feedforward: the online-identified model of eq. (4) on the commanded motor
  // velocity theta_d', motor coordinates (computed in every mode, applied in hybrid) [Nm].
  double tau_f_ff[FRICTIOND_MAX_JOINTS];
  // Friction energy per motor, eq. (19): generated by friction and compensation over the worst
  // interval ending now within `energy.window_s`, >= 0 [J].
  double e_fric[FRICTIOND_MAX_JOINTS];
  // E_rest per motor: what friction and compensation generated over the worst interval
  // within both the window and the current rest of the motor's reference (`at_rest`), the
  // energy the rest threshold `energy.rest_threshold_j` applies to; 0 in motion [J].
  double e_rest[FRICTIOND_MAX_JOINTS];
  // Compensation scale rho per motor, 0 to 1 [1].
  double rho[FRICTIOND_MAX_JOINTS];
  // Commanded motor torques u_m [Nm].
  double u_m[FRICTIOND_MAX_JOINTS];
  // Model residual: the measured joint torque minus the link torque the model expects for
  // the reference, tau - tau_d (link coordinates). Near 0 when the model and its payload are
  // right (with `feedforward = "dynamics"`, or at rest); an unmodelled load shows here as
  // its torque [Nm].
  double tau_residual[FRICTIOND_MAX_JOINTS];
  // External joint torque estimate tau_ext_hat = r of the link-side momentum observer, link
  // coordinates: the true external torque through 1/(s/K_O + 1) [Nm].
  double tau_ext_hat[FRICTIOND_MAX_JOINTS];
} frictiond_Telemetry;

// A fixed-bucket histogram of nanosecond durations, cumulative since the loop started.
//
// Bucket edges: docs/CONTRACT.md (`frictiond_contract::histogram::bucket_lower_ns`). Negative values
// count in bucket 0.
typedef struct frictiond_Histogram {
  // Values recorded since the loop started.
  uint64_t count;
  // Smallest value; 0 when empty [ns].
  int64_t min_ns;
  // Largest value; 0 when empty [ns].
  int64_t max_ns;
  // Sum of all values, for the mean [ns].
  int64_t sum_ns;
  // Counts per bucket (edges below).
  uint64_t buckets[FRICTIOND_HIST_BUCKETS];
} frictiond_Histogram;

// Loop statistics, written by frictiond at 10 Hz or more.
typedef struct frictiond_LoopStats {
  // Contract version, `ABI_VERSION`.
  uint32_t abi_version;
  // Active joints.
  uint32_t n_joints;
  // +1 per LoopStats.
  uint64_t seq;
  // Publish time [ns].
  uint64_t stamp_ns;
  // Control period [ns].
  uint64_t period_ns;
  // Loop start [ns].
  uint64_t start_ns;
  // Cycles since the loop started.
  uint64_t cycles;
  // Cycles that ended after the next deadline (skipped to the next grid point).
  uint64_t overruns;
  // Samples lost, from gaps in `seq`.
  uint64_t missed_samples;
  // Times the sample stream went stale (`safety.stale_cycles`).
  uint64_t stale_episodes;
  // Entries into FAULT.
  uint64_t faults;
  // Heap allocations on the loop thread since the loop started, outside iceoryx2's connection
  // updates (0 by design).
  uint64_t allocations;
  // Heap allocations iceoryx2 made on the loop thread to connect ports that appeared after the
  // start (a monitor, a restarted bridge), counted apart.
  uint64_t port_allocations;
  // Sensor streams started: the first, each new publisher (a restarted or another bridge), each
  // after a stale episode.
  uint64_t streams;
  // iceoryx2 receive failures (sensor, setpoint).
  uint64_t receive_errors;
  // iceoryx2 loan, send or notify failures (command, telemetry, stats, keyframe).
  uint64_t send_errors;
  // iceoryx2 failures to connect a port that appeared (`update_connections`).
  uint64_t connect_errors;
  // Failed waits: on or for the sensor event (iceoryx2), or the loop's sleep (the kernel).
  uint64_t wait_errors;
  // Rejected samples by reason index (reject table above).
  uint64_t rejected[FRICTIOND_REJECT_REASONS];
  // Setpoints not taken, by reason index (setpoint table below).
  uint64_t rejected_setpoints[FRICTIOND_SETPOINT_REJECT_REASONS];
  // The daemon run: its start time, as in Telemetry [ns].
  uint64_t run_id;
  // CPU the loop is pinned to, -1 if not pinned.
  int32_t rt_cpu;
  // `POLICY_*` obtained: 0 SCHED_OTHER, 1 SCHED_FIFO.
  uint32_t rt_policy;
  // Real-time priority obtained (0 for SCHED_OTHER).
  int32_t rt_priority;
  // 1 when mlockall succeeded.
  uint32_t rt_memory_locked;
  // `DEGRADED_*` bits: 0 no mlock, 1 not pinned, 2 no SCHED_FIFO; 0 means fully real-time.
  uint32_t rt_degraded;
  // `STATE_*` at publish time.
  uint32_t state;
  // `COMPENSATION_*`.
  uint32_t compensation;
  // `TIMING_*`: 0 period, 1 sample, 2 lockstep.
  uint32_t timing;
  // PM QoS CPU latency target held on /dev/cpu_dma_latency for the daemon's lifetime (0: no deep
  // idle states); `DMA_LATENCY_NOT_HELD` (-1) when not held [us].
  int32_t rt_dma_latency_us;
  // `PACING_*` at publish time, as in Telemetry.
  uint32_t pacing;
  // Loads not taken, by reason index (load table below).
  uint64_t rejected_loads[FRICTIOND_LOAD_REJECT_REASONS];
  // `seq` of the load in force, 0 for `robot.payload` of the configuration.
  uint64_t load_seq;
  // How far the load in force is blended in, 0 to 1 [-].
  double load_blend;
  // Mass of the load in force (the blend's target) [kg].
  double load_mass;
  // Its centre of mass in the tip frame [m].
  double load_com[3];
  // Its inertia about the centre of mass, tip-frame axes: Ixx, Iyy, Izz, Ixy, Ixz, Iyz [kg m^2].
  double load_inertia[6];
  // Energy monitor threshold per motor [J].
  double e_fric_threshold[FRICTIOND_MAX_JOINTS];
  // Contact threshold per joint (`collision.contact_nm`) [Nm].
  double contact_threshold[FRICTIOND_MAX_JOINTS];
  // Collision threshold per joint (`collision.collision_nm`) [Nm].
  double collision_threshold[FRICTIOND_MAX_JOINTS];
  // Largest |tau_ext_hat| per joint since the loop started [Nm]: how close normal motion came
  // to the thresholds.
  double tau_ext_peak[FRICTIOND_MAX_JOINTS];
  // Contacts: times any joint's contact bit rose from none (an event of the world, not of
  // the loop).
  uint64_t contacts;
  // Collisions: times any joint's collision bit rose from none.
  uint64_t collisions;
  // Reactions ended by an acknowledge (`collision.recovery = "acknowledge"`).
  uint64_t acknowledged;
  // `REACTION_*` at publish time.
  uint32_t reaction;
  // The link of the last contact (1-based), 0 before any.
  uint32_t contact_link;
  // Energy monitor trips: times a motor's trip rose (an event of the friction, not of the
  // loop).
  uint64_t energy_trips;
  // Friction drift alerts: times any motor's `friction_drift` bit rose from none.
  uint64_t friction_drift_alerts;
  // Bit i: motor i + 1's identified friction is beyond the drift fraction (as in Telemetry).
  uint32_t friction_drift;
  // Always 0.
  uint32_t reserved;
  // The alert's fraction of the calibrated value (`identification.drift_alert`) [-].
  double friction_drift_fraction;
  // Calibrated Coulomb friction per motor (`robot.f_c`) [Nm].
  double f_c_calibrated[FRICTIOND_MAX_JOINTS];
  // Calibrated viscous friction per motor (`robot.f_v`) [Nm s/rad].
  double f_v_calibrated[FRICTIOND_MAX_JOINTS];
  // Online-identified Coulomb friction f_c per motor (recursive least squares with
  // forgetting on the observer's estimate) [Nm].
  double f_c_hat[FRICTIOND_MAX_JOINTS];
  // Online-identified viscous friction f_v per motor [Nm s/rad].
  double f_v_hat[FRICTIOND_MAX_JOINTS];
  // Standard error of `f_c_hat` [Nm].
  double f_c_sd[FRICTIOND_MAX_JOINTS];
  // Standard error of `f_v_hat` [Nm s/rad].
  double f_v_sd[FRICTIOND_MAX_JOINTS];
  // Wake latency: actual minus scheduled wake time.
  struct frictiond_Histogram wake_latency;
  // Compute time: wake to the command's publish.
  struct frictiond_Histogram compute;
  // Sample age: command publish time minus sample stamp.
  struct frictiond_Histogram sample_age;
} frictiond_LoopStats;

// An external reference, written by a planner (optional).
typedef struct frictiond_Setpoint {
  // Contract version, `ABI_VERSION`.
  uint32_t abi_version;
  // Active joints.
  uint32_t n_joints;
  // +1 per setpoint.
  uint64_t seq;
  // Write time [ns].
  uint64_t stamp_ns;
  // Desired link position q_d, link coordinates [rad].
  double q_d[FRICTIOND_MAX_JOINTS];
  // Desired link velocity, link coordinates [rad/s].
  double qd_dot[FRICTIOND_MAX_JOINTS];
  // The setpoint expires this long after `stamp_ns`; frictiond then holds the last position
  // [ns].
  uint64_t valid_for_ns;
} frictiond_Setpoint;

// A payload rigidly on the tip frame, written by an application (libfranka's `setLoad`);
// frictiond checks it and blends it in over `robot.payload_blend_s`.
typedef struct frictiond_Load {
  // Contract version, `ABI_VERSION`.
  uint32_t abi_version;
  // Active joints.
  uint32_t n_joints;
  // +1 per load.
  uint64_t seq;
  // Write time [ns].
  uint64_t stamp_ns;
  // Mass [kg].
  double mass;
  // Centre of mass in the tip frame [m].
  double com[3];
  // Inertia about the centre of mass, tip-frame axes: Ixx, Iyy, Izz, Ixy, Ixz, Iyz [kg m^2].
  double inertia[6];
} frictiond_Load;

// An acknowledge of the collision reaction in force, written by an operator's tool or the
// application (not served yet: docs/CONTRACT.md); it ends a reaction of `collision.recovery = "acknowledge"`
// once the contact is gone. One arriving while no reaction holds does nothing.
typedef struct frictiond_Ack {
  // Contract version, `ABI_VERSION`.
  uint32_t abi_version;
  // Active joints.
  uint32_t n_joints;
  // +1 per acknowledge.
  uint64_t seq;
  // Write time [ns].
  uint64_t stamp_ns;
} frictiond_Ack;

// Ground truth of the simulation, written by hal-sim only.
typedef struct frictiond_SimTruth {
  // Contract version, `ABI_VERSION`.
  uint32_t abi_version;
  // Active joints.
  uint32_t n_joints;
  // `seq` of the sensor sample taken at this state.
  uint64_t seq;
  // Simulated time [ns].
  uint64_t stamp_ns;
  // Link positions q [rad].
  double q[FRICTIOND_MAX_JOINTS];
  // Link velocities q' [rad/s].
  double q_dot[FRICTIOND_MAX_JOINTS];
  // True motor positions theta_m, motor coordinates, before quantisation [rad].
  double theta_m[FRICTIOND_MAX_JOINTS];
  // True motor velocities theta_m', motor coordinates [rad/s].
  double theta_m_dot[FRICTIOND_MAX_JOINTS];
  // True elastic joint torque tau, link coordinates, before sensor noise [Nm].
  double tau[FRICTIOND_MAX_JOINTS];
  // True motor friction tau_fm, motor coordinates, the mean over the period that ended at this
  // sample [Nm].
  double tau_f[FRICTIOND_MAX_JOINTS];
  // LuGre bristle deflection z; 0 for the static models [rad].
  double friction_state[FRICTIOND_MAX_JOINTS];
  // True external joint torque J_P^T F of the scenario's forces, link coordinates [Nm].
  double tau_ext[FRICTIOND_MAX_JOINTS];
  // The scenario's external force, summed over its events, base coordinates [N].
  double f_ext[3];
  // Bit i: motor i sticking.
  uint32_t stuck;
  // `SIM_*` bits: 0 braked, 1 watchdog fired, 2 fault injection active.
  uint32_t status;
} frictiond_SimTruth;

// The whole state of frictiond's cycle at one instant, as words, for replay from any point of
// a recording (written by frictiond every `timing.keyframe_hz`; daemon/src/snapshot.rs).
typedef struct frictiond_Keyframe {
  // Contract version, `ABI_VERSION`.
  uint32_t abi_version;
  // Active joints.
  uint32_t n_joints;
  // +1 per keyframe of the run.
  uint64_t seq;
  // Publish time [ns].
  uint64_t stamp_ns;
  // The daemon run, as in Telemetry [ns].
  uint64_t run_id;
  // The state is the one before this cycle ran.
  uint64_t cycle;
  // Words of `state` in use.
  uint32_t words;
  // Always 0.
  uint32_t reserved;
  // The state, in frictiond's own order (daemon/src/snapshot.rs): only the build and
  // configuration that wrote it read it back.
  uint64_t state[FRICTIOND_KEYFRAME_WORDS];
} frictiond_Keyframe;

// frictiond's effective configuration (TOML), published once per run before its first cycle
// and kept for late readers (history 1), so a recording can be replayed with it.
typedef struct frictiond_DaemonConfig {
  // Contract version, `ABI_VERSION`.
  uint32_t abi_version;
  // Active joints.
  uint32_t n_joints;
  // +1 per configuration the run publishes (1).
  uint64_t seq;
  // Publish time [ns].
  uint64_t stamp_ns;
  // The daemon run, as in Telemetry [ns].
  uint64_t run_id;
  // The configuration as TOML, UTF-8, NUL-padded.
  uint8_t text[FRICTIOND_CONFIG_TEXT_BYTES];
} frictiond_DaemonConfig;

#endif  /* FRICTIOND_H */

/* ---- Generated by shared/contract/tests/c_header.rs from the Rust values. ---- */
/* cbindgen closes its include guard before the trailer, so the trailer has its own. */
#ifndef FRICTIOND_H_TRAILER
#define FRICTIOND_H_TRAILER

/* Static assertions, active in C11 and C++11 and later. */
#if defined(__cplusplus)
#define FRICTIOND_STATIC_ASSERT(cond, msg) static_assert(cond, msg)
#define FRICTIOND_ALIGNOF(type) alignof(type)
#elif defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L
#define FRICTIOND_STATIC_ASSERT(cond, msg) _Static_assert(cond, msg)
#define FRICTIOND_ALIGNOF(type) _Alignof(type)
#else
#define FRICTIOND_STATIC_ASSERT(cond, msg)
#endif

/* iceoryx2 payload type names: a bridge declares exactly these, with the size and
 * alignment below (C: iox2_service_builder_pub_sub_set_payload_type_details; C++: a static
 * IOX2_TYPE_NAME member), or iceoryx2 refuses to connect it to frictiond. */
#define FRICTIOND_SENSOR_SAMPLE_TYPE_NAME "frictiond::SensorSample"
#define FRICTIOND_TORQUE_COMMAND_TYPE_NAME "frictiond::TorqueCommand"
#define FRICTIOND_TELEMETRY_TYPE_NAME "frictiond::Telemetry"
#define FRICTIOND_HISTOGRAM_TYPE_NAME "frictiond::Histogram"
#define FRICTIOND_LOOP_STATS_TYPE_NAME "frictiond::LoopStats"
#define FRICTIOND_SETPOINT_TYPE_NAME "frictiond::Setpoint"
#define FRICTIOND_LOAD_TYPE_NAME "frictiond::Load"
#define FRICTIOND_ACK_TYPE_NAME "frictiond::Ack"
#define FRICTIOND_SIM_TRUTH_TYPE_NAME "frictiond::SimTruth"
#define FRICTIOND_KEYFRAME_TYPE_NAME "frictiond::Keyframe"
#define FRICTIOND_DAEMON_CONFIG_TYPE_NAME "frictiond::DaemonConfig"

/* Size and alignment of each struct [bytes], ABI v9. */
#define FRICTIOND_SENSOR_SAMPLE_SIZE 152
#define FRICTIOND_SENSOR_SAMPLE_ALIGN 8
#define FRICTIOND_TORQUE_COMMAND_SIZE 96
#define FRICTIOND_TORQUE_COMMAND_ALIGN 8
#define FRICTIOND_TELEMETRY_SIZE 768
#define FRICTIOND_TELEMETRY_ALIGN 8
#define FRICTIOND_HISTOGRAM_SIZE 2720
#define FRICTIOND_HISTOGRAM_ALIGN 8
#define FRICTIOND_LOOP_STATS_SIZE 9224
#define FRICTIOND_LOOP_STATS_ALIGN 8
#define FRICTIOND_SETPOINT_SIZE 144
#define FRICTIOND_SETPOINT_ALIGN 8
#define FRICTIOND_LOAD_SIZE 104
#define FRICTIOND_LOAD_ALIGN 8
#define FRICTIOND_ACK_SIZE 24
#define FRICTIOND_ACK_ALIGN 8
#define FRICTIOND_SIM_TRUTH_SIZE 504
#define FRICTIOND_SIM_TRUTH_ALIGN 8
#define FRICTIOND_KEYFRAME_SIZE 16432
#define FRICTIOND_KEYFRAME_ALIGN 8
#define FRICTIOND_DAEMON_CONFIG_SIZE 16416
#define FRICTIOND_DAEMON_CONFIG_ALIGN 8

FRICTIOND_STATIC_ASSERT(sizeof(frictiond_SensorSample) == FRICTIOND_SENSOR_SAMPLE_SIZE, "size of frictiond_SensorSample differs from ABI v9");
FRICTIOND_STATIC_ASSERT(FRICTIOND_ALIGNOF(frictiond_SensorSample) == FRICTIOND_SENSOR_SAMPLE_ALIGN, "alignment of frictiond_SensorSample differs from ABI v9");
FRICTIOND_STATIC_ASSERT(sizeof(frictiond_TorqueCommand) == FRICTIOND_TORQUE_COMMAND_SIZE, "size of frictiond_TorqueCommand differs from ABI v9");
FRICTIOND_STATIC_ASSERT(FRICTIOND_ALIGNOF(frictiond_TorqueCommand) == FRICTIOND_TORQUE_COMMAND_ALIGN, "alignment of frictiond_TorqueCommand differs from ABI v9");
FRICTIOND_STATIC_ASSERT(sizeof(frictiond_Telemetry) == FRICTIOND_TELEMETRY_SIZE, "size of frictiond_Telemetry differs from ABI v9");
FRICTIOND_STATIC_ASSERT(FRICTIOND_ALIGNOF(frictiond_Telemetry) == FRICTIOND_TELEMETRY_ALIGN, "alignment of frictiond_Telemetry differs from ABI v9");
FRICTIOND_STATIC_ASSERT(sizeof(frictiond_Histogram) == FRICTIOND_HISTOGRAM_SIZE, "size of frictiond_Histogram differs from ABI v9");
FRICTIOND_STATIC_ASSERT(FRICTIOND_ALIGNOF(frictiond_Histogram) == FRICTIOND_HISTOGRAM_ALIGN, "alignment of frictiond_Histogram differs from ABI v9");
FRICTIOND_STATIC_ASSERT(sizeof(frictiond_LoopStats) == FRICTIOND_LOOP_STATS_SIZE, "size of frictiond_LoopStats differs from ABI v9");
FRICTIOND_STATIC_ASSERT(FRICTIOND_ALIGNOF(frictiond_LoopStats) == FRICTIOND_LOOP_STATS_ALIGN, "alignment of frictiond_LoopStats differs from ABI v9");
FRICTIOND_STATIC_ASSERT(sizeof(frictiond_Setpoint) == FRICTIOND_SETPOINT_SIZE, "size of frictiond_Setpoint differs from ABI v9");
FRICTIOND_STATIC_ASSERT(FRICTIOND_ALIGNOF(frictiond_Setpoint) == FRICTIOND_SETPOINT_ALIGN, "alignment of frictiond_Setpoint differs from ABI v9");
FRICTIOND_STATIC_ASSERT(sizeof(frictiond_Load) == FRICTIOND_LOAD_SIZE, "size of frictiond_Load differs from ABI v9");
FRICTIOND_STATIC_ASSERT(FRICTIOND_ALIGNOF(frictiond_Load) == FRICTIOND_LOAD_ALIGN, "alignment of frictiond_Load differs from ABI v9");
FRICTIOND_STATIC_ASSERT(sizeof(frictiond_Ack) == FRICTIOND_ACK_SIZE, "size of frictiond_Ack differs from ABI v9");
FRICTIOND_STATIC_ASSERT(FRICTIOND_ALIGNOF(frictiond_Ack) == FRICTIOND_ACK_ALIGN, "alignment of frictiond_Ack differs from ABI v9");
FRICTIOND_STATIC_ASSERT(sizeof(frictiond_SimTruth) == FRICTIOND_SIM_TRUTH_SIZE, "size of frictiond_SimTruth differs from ABI v9");
FRICTIOND_STATIC_ASSERT(FRICTIOND_ALIGNOF(frictiond_SimTruth) == FRICTIOND_SIM_TRUTH_ALIGN, "alignment of frictiond_SimTruth differs from ABI v9");
FRICTIOND_STATIC_ASSERT(sizeof(frictiond_Keyframe) == FRICTIOND_KEYFRAME_SIZE, "size of frictiond_Keyframe differs from ABI v9");
FRICTIOND_STATIC_ASSERT(FRICTIOND_ALIGNOF(frictiond_Keyframe) == FRICTIOND_KEYFRAME_ALIGN, "alignment of frictiond_Keyframe differs from ABI v9");
FRICTIOND_STATIC_ASSERT(sizeof(frictiond_DaemonConfig) == FRICTIOND_DAEMON_CONFIG_SIZE, "size of frictiond_DaemonConfig differs from ABI v9");
FRICTIOND_STATIC_ASSERT(FRICTIOND_ALIGNOF(frictiond_DaemonConfig) == FRICTIOND_DAEMON_CONFIG_ALIGN, "alignment of frictiond_DaemonConfig differs from ABI v9");

/* Service names: "frictiond/<robot>/<suffix>", e.g. "frictiond/sim/sensor".
 * FRICTIOND_SERVICE_NAME("sim", FRICTIOND_SENSOR_SERVICE_SUFFIX) builds one from string literals. */
#define FRICTIOND_SERVICE_ROOT "frictiond"
#define FRICTIOND_SERVICE_NAME(robot, suffix) FRICTIOND_SERVICE_ROOT "/" robot "/" suffix
#define FRICTIOND_SENSOR_SERVICE_SUFFIX "sensor"
#define FRICTIOND_COMMAND_SERVICE_SUFFIX "command"
#define FRICTIOND_TELEMETRY_SERVICE_SUFFIX "telemetry"
#define FRICTIOND_STATS_SERVICE_SUFFIX "stats"
#define FRICTIOND_SETPOINT_SERVICE_SUFFIX "setpoint"
#define FRICTIOND_SIM_TRUTH_SERVICE_SUFFIX "sim-truth"
#define FRICTIOND_KEYFRAME_SERVICE_SUFFIX "keyframe"
#define FRICTIOND_CONFIG_SERVICE_SUFFIX "config"
#define FRICTIOND_LOAD_SERVICE_SUFFIX "load"
#define FRICTIOND_ACK_SERVICE_SUFFIX "ack"

/* Publish-subscribe services: payload and QoS. A port opens the existing service without
 * requirements and creates it with exactly these values when it does not exist yet. */
/* sensor: frictiond_SensorSample */
#define FRICTIOND_SENSOR_PAYLOAD frictiond_SensorSample
#define FRICTIOND_SENSOR_PAYLOAD_TYPE_NAME FRICTIOND_SENSOR_SAMPLE_TYPE_NAME
#define FRICTIOND_SENSOR_HISTORY_SIZE 1
#define FRICTIOND_SENSOR_SUBSCRIBER_MAX_BUFFER_SIZE 1024
#define FRICTIOND_SENSOR_SUBSCRIBER_MAX_BORROWED_SAMPLES 2
#define FRICTIOND_SENSOR_MAX_PUBLISHERS 1
#define FRICTIOND_SENSOR_MAX_SUBSCRIBERS 8
#define FRICTIOND_SENSOR_MAX_NODES 20
#define FRICTIOND_SENSOR_ENABLE_SAFE_OVERFLOW 1
#define FRICTIOND_SENSOR_HAS_EVENT 1
/* command: frictiond_TorqueCommand */
#define FRICTIOND_COMMAND_PAYLOAD frictiond_TorqueCommand
#define FRICTIOND_COMMAND_PAYLOAD_TYPE_NAME FRICTIOND_TORQUE_COMMAND_TYPE_NAME
#define FRICTIOND_COMMAND_HISTORY_SIZE 1
#define FRICTIOND_COMMAND_SUBSCRIBER_MAX_BUFFER_SIZE 1024
#define FRICTIOND_COMMAND_SUBSCRIBER_MAX_BORROWED_SAMPLES 2
#define FRICTIOND_COMMAND_MAX_PUBLISHERS 1
#define FRICTIOND_COMMAND_MAX_SUBSCRIBERS 8
#define FRICTIOND_COMMAND_MAX_NODES 20
#define FRICTIOND_COMMAND_ENABLE_SAFE_OVERFLOW 1
#define FRICTIOND_COMMAND_HAS_EVENT 1
/* telemetry: frictiond_Telemetry */
#define FRICTIOND_TELEMETRY_PAYLOAD frictiond_Telemetry
#define FRICTIOND_TELEMETRY_PAYLOAD_TYPE_NAME FRICTIOND_TELEMETRY_TYPE_NAME
#define FRICTIOND_TELEMETRY_HISTORY_SIZE 1
#define FRICTIOND_TELEMETRY_SUBSCRIBER_MAX_BUFFER_SIZE 1024
#define FRICTIOND_TELEMETRY_SUBSCRIBER_MAX_BORROWED_SAMPLES 2
#define FRICTIOND_TELEMETRY_MAX_PUBLISHERS 1
#define FRICTIOND_TELEMETRY_MAX_SUBSCRIBERS 8
#define FRICTIOND_TELEMETRY_MAX_NODES 20
#define FRICTIOND_TELEMETRY_ENABLE_SAFE_OVERFLOW 1
#define FRICTIOND_TELEMETRY_HAS_EVENT 0
/* stats: frictiond_LoopStats */
#define FRICTIOND_STATS_PAYLOAD frictiond_LoopStats
#define FRICTIOND_STATS_PAYLOAD_TYPE_NAME FRICTIOND_LOOP_STATS_TYPE_NAME
#define FRICTIOND_STATS_HISTORY_SIZE 1
#define FRICTIOND_STATS_SUBSCRIBER_MAX_BUFFER_SIZE 64
#define FRICTIOND_STATS_SUBSCRIBER_MAX_BORROWED_SAMPLES 2
#define FRICTIOND_STATS_MAX_PUBLISHERS 1
#define FRICTIOND_STATS_MAX_SUBSCRIBERS 8
#define FRICTIOND_STATS_MAX_NODES 20
#define FRICTIOND_STATS_ENABLE_SAFE_OVERFLOW 1
#define FRICTIOND_STATS_HAS_EVENT 0
/* setpoint: frictiond_Setpoint */
#define FRICTIOND_SETPOINT_PAYLOAD frictiond_Setpoint
#define FRICTIOND_SETPOINT_PAYLOAD_TYPE_NAME FRICTIOND_SETPOINT_TYPE_NAME
#define FRICTIOND_SETPOINT_HISTORY_SIZE 1
#define FRICTIOND_SETPOINT_SUBSCRIBER_MAX_BUFFER_SIZE 1024
#define FRICTIOND_SETPOINT_SUBSCRIBER_MAX_BORROWED_SAMPLES 2
#define FRICTIOND_SETPOINT_MAX_PUBLISHERS 1
#define FRICTIOND_SETPOINT_MAX_SUBSCRIBERS 8
#define FRICTIOND_SETPOINT_MAX_NODES 20
#define FRICTIOND_SETPOINT_ENABLE_SAFE_OVERFLOW 1
#define FRICTIOND_SETPOINT_HAS_EVENT 0
/* sim-truth: frictiond_SimTruth */
#define FRICTIOND_SIM_TRUTH_PAYLOAD frictiond_SimTruth
#define FRICTIOND_SIM_TRUTH_PAYLOAD_TYPE_NAME FRICTIOND_SIM_TRUTH_TYPE_NAME
#define FRICTIOND_SIM_TRUTH_HISTORY_SIZE 1
#define FRICTIOND_SIM_TRUTH_SUBSCRIBER_MAX_BUFFER_SIZE 1024
#define FRICTIOND_SIM_TRUTH_SUBSCRIBER_MAX_BORROWED_SAMPLES 2
#define FRICTIOND_SIM_TRUTH_MAX_PUBLISHERS 1
#define FRICTIOND_SIM_TRUTH_MAX_SUBSCRIBERS 8
#define FRICTIOND_SIM_TRUTH_MAX_NODES 20
#define FRICTIOND_SIM_TRUTH_ENABLE_SAFE_OVERFLOW 1
#define FRICTIOND_SIM_TRUTH_HAS_EVENT 0
/* keyframe: frictiond_Keyframe */
#define FRICTIOND_KEYFRAME_PAYLOAD frictiond_Keyframe
#define FRICTIOND_KEYFRAME_PAYLOAD_TYPE_NAME FRICTIOND_KEYFRAME_TYPE_NAME
#define FRICTIOND_KEYFRAME_HISTORY_SIZE 1
#define FRICTIOND_KEYFRAME_SUBSCRIBER_MAX_BUFFER_SIZE 64
#define FRICTIOND_KEYFRAME_SUBSCRIBER_MAX_BORROWED_SAMPLES 2
#define FRICTIOND_KEYFRAME_MAX_PUBLISHERS 1
#define FRICTIOND_KEYFRAME_MAX_SUBSCRIBERS 8
#define FRICTIOND_KEYFRAME_MAX_NODES 20
#define FRICTIOND_KEYFRAME_ENABLE_SAFE_OVERFLOW 1
#define FRICTIOND_KEYFRAME_HAS_EVENT 0
/* config: frictiond_DaemonConfig */
#define FRICTIOND_CONFIG_PAYLOAD frictiond_DaemonConfig
#define FRICTIOND_CONFIG_PAYLOAD_TYPE_NAME FRICTIOND_DAEMON_CONFIG_TYPE_NAME
#define FRICTIOND_CONFIG_HISTORY_SIZE 1
#define FRICTIOND_CONFIG_SUBSCRIBER_MAX_BUFFER_SIZE 4
#define FRICTIOND_CONFIG_SUBSCRIBER_MAX_BORROWED_SAMPLES 2
#define FRICTIOND_CONFIG_MAX_PUBLISHERS 1
#define FRICTIOND_CONFIG_MAX_SUBSCRIBERS 8
#define FRICTIOND_CONFIG_MAX_NODES 20
#define FRICTIOND_CONFIG_ENABLE_SAFE_OVERFLOW 1
#define FRICTIOND_CONFIG_HAS_EVENT 0
/* load: frictiond_Load */
#define FRICTIOND_LOAD_PAYLOAD frictiond_Load
#define FRICTIOND_LOAD_PAYLOAD_TYPE_NAME FRICTIOND_LOAD_TYPE_NAME
#define FRICTIOND_LOAD_HISTORY_SIZE 1
#define FRICTIOND_LOAD_SUBSCRIBER_MAX_BUFFER_SIZE 1024
#define FRICTIOND_LOAD_SUBSCRIBER_MAX_BORROWED_SAMPLES 2
#define FRICTIOND_LOAD_MAX_PUBLISHERS 1
#define FRICTIOND_LOAD_MAX_SUBSCRIBERS 8
#define FRICTIOND_LOAD_MAX_NODES 20
#define FRICTIOND_LOAD_ENABLE_SAFE_OVERFLOW 1
#define FRICTIOND_LOAD_HAS_EVENT 0
/* ack: frictiond_Ack */
#define FRICTIOND_ACK_PAYLOAD frictiond_Ack
#define FRICTIOND_ACK_PAYLOAD_TYPE_NAME FRICTIOND_ACK_TYPE_NAME
#define FRICTIOND_ACK_HISTORY_SIZE 1
#define FRICTIOND_ACK_SUBSCRIBER_MAX_BUFFER_SIZE 1024
#define FRICTIOND_ACK_SUBSCRIBER_MAX_BORROWED_SAMPLES 2
#define FRICTIOND_ACK_MAX_PUBLISHERS 1
#define FRICTIOND_ACK_MAX_SUBSCRIBERS 8
#define FRICTIOND_ACK_MAX_NODES 20
#define FRICTIOND_ACK_ENABLE_SAFE_OVERFLOW 1
#define FRICTIOND_ACK_HAS_EVENT 0

/* Event services, same names as their streams (sensor, command), all with this QoS. */
#define FRICTIOND_EVENT_MAX_NOTIFIERS 4
#define FRICTIOND_EVENT_MAX_LISTENERS 8
#define FRICTIOND_EVENT_MAX_NODES 20
#define FRICTIOND_EVENT_ID_MAX_VALUE 1
/* Event id notified after each sensor sample and after each command. */
#define FRICTIOND_EVENT_NEW_SAMPLE 1

/* Buffer size real-time subscribers request (frictiond on sensor and setpoint, bridges on
 * command): they only ever want the newest sample. */
#define FRICTIOND_REALTIME_SUBSCRIBER_BUFFER 1

/* Indices into frictiond_LoopStats.rejected, by reject reason (room for FRICTIOND_REJECT_REASONS). */
#define FRICTIOND_REJECT_ABI_VERSION 0
#define FRICTIOND_REJECT_JOINT_COUNT 1
#define FRICTIOND_REJECT_NON_FINITE 2
#define FRICTIOND_REJECT_OUT_OF_RANGE 3
#define FRICTIOND_REJECT_SEQ_NOT_INCREASING 4
#define FRICTIOND_REJECT_STAMP_INCONSISTENT 5
#define FRICTIOND_REJECT_THETA_JUMP 6
#define FRICTIOND_REJECT_UNKNOWN_STATUS 7

#endif  /* FRICTIOND_H_TRAILER */
