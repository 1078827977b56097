"""The frictiond contract, ABI v9, for Python bridges and tools: payloads, codes, services, QoS.

GENERATED FILE, DO NOT EDIT. shared/contract/tests/python_mirror.rs writes it from the field
tables of the contract (shared/contract/src/payloads.rs, the source of truth, like
shared/contract/include/frictiond.h); after changing the contract, regenerate with

    FRICTIOND_UPDATE_GENERATED=1 cargo test -p frictiond-contract

Only ctypes, no iceoryx2: importing this module checks the layout, so a wrong declaration fails
at once instead of on the wire. iceoryx2 connects a Python port to a Rust or C port only when the
payload's type name, size and alignment are identical; the type name is what `type_name()`
returns.
"""

import ctypes

# Codes (frictiond.h: FRICTIOND_<NAME>).
ABI_VERSION = 9
MAX_JOINTS = 7
REJECT_REASONS = 8
SETPOINT_REJECT_REASONS = 8
LOAD_REJECT_REASONS = 4
KEYFRAME_WORDS = 2048
CONFIG_TEXT_BYTES = 16384
HIST_BUCKETS = 336
APPLIED_NONE = 0
STATUS_BRAKES = 1
STATUS_ESTOP = 2
STATUS_DRIVE_FAULT = 4
MODE_HOLD = 0
MODE_ACTIVE = 1
MODE_FAULT = 2
FAULT_STALE = 1
FAULT_REJECT_LIMIT = 2
FAULT_NON_FINITE = 4
FAULT_ESTOP = 8
FAULT_DRIVE = 16
FAULT_PUBLISH = 32
STATE_INIT = 0
STATE_ACTIVE = 1
STATE_FAULT = 2
COMPENSATION_NONE = 0
COMPENSATION_MODEL = 1
COMPENSATION_OBSERVER = 2
COMPENSATION_HYBRID = 3
TIMING_PERIOD = 0
TIMING_SAMPLE = 1
TIMING_LOCKSTEP = 2
PACING_FREE = 0
PACING_LOCKED = 1
TELEMETRY_NO_STEP = 1
TELEMETRY_SAMPLE = 2
TELEMETRY_SETPOINT = 4
TELEMETRY_PUBLISH_FAILED = 8
TELEMETRY_LOAD = 16
REACTION_NONE = 0
REACTION_STOP = 1
REACTION_GRAVITY = 2
REACTION_REFLEX = 3
REACTION_RECOVERING = 4
TELEMETRY_ACK = 64
TELEMETRY_AWAITING_ACK = 32
DMA_LATENCY_NOT_HELD = -1
POLICY_OTHER = 0
POLICY_FIFO = 1
DEGRADED_NO_MLOCK = 1
DEGRADED_NO_PIN = 2
DEGRADED_NO_FIFO = 4
SIM_BRAKED = 1
SIM_WATCHDOG = 2
SIM_INJECTING = 4


class SensorSample(ctypes.Structure):
    """frictiond_SensorSample: One hardware cycle of measurements, written by the bridge (or hal-sim)."""

    _fields_ = [
        # Contract version, `ABI_VERSION`.
        ("abi_version", ctypes.c_uint32),
        # Active joints (7 for the shipped robot); unused entries are 0.
        ("n_joints", ctypes.c_uint32),
        # +1 per hardware cycle, from 1; a gap means lost samples.
        ("seq", ctypes.c_uint64),
        # Acquisition time [ns, CLOCK_MONOTONIC; simulated time in lockstep].
        ("stamp_ns", ctypes.c_uint64),
        # `seq` of the ACTIVE command whose `u_m` acted over the interval from the previous
        # sample to this one; `APPLIED_NONE` (0) when none did (brakes, zero torque). See
        # "Actuation".
        ("applied_seq", ctypes.c_uint64),
        # Motor positions theta_m, motor coordinates (after the gear, before the coupling)
        # [rad].
        ("theta_m", ctypes.c_double * MAX_JOINTS),
        # Elastic joint torques tau from the strain gauges, link coordinates, eq. (23) [Nm].
        ("tau", ctypes.c_double * MAX_JOINTS),
        # `STATUS_*` bits: 0 brakes engaged, 1 e-stop pressed, 2 drive fault; other bits must be
        # 0.
        ("status", ctypes.c_uint32),
        # Always 0.
        ("reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "frictiond::SensorSample"


class TorqueCommand(ctypes.Structure):
    """frictiond_TorqueCommand: Motor torques computed from one `SensorSample`, written by frictiond."""

    _fields_ = [
        # Contract version, `ABI_VERSION`.
        ("abi_version", ctypes.c_uint32),
        # Active joints.
        ("n_joints", ctypes.c_uint32),
        # `seq` of the `SensorSample` it was computed from.
        ("seq", ctypes.c_uint64),
        # Publish time [ns].
        ("stamp_ns", ctypes.c_uint64),
        # Motor torques u_m, motor coordinates, eq. (8) [Nm].
        ("u_m", ctypes.c_double * MAX_JOINTS),
        # `MODE_*`: 0 HOLD, 1 ACTIVE, 2 FAULT.
        ("mode", ctypes.c_uint32),
        # `FAULT_*` bits (table below).
        ("fault", ctypes.c_uint32),
        # `REACTION_*`: what the controller does about a collision (the bridge may show it or
        # act on it; with `REACTION_STOP` the mode is HOLD).
        ("reaction", ctypes.c_uint32),
        # Always 0.
        ("reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "frictiond::TorqueCommand"


class Telemetry(ctypes.Structure):
    """frictiond_Telemetry: Per-cycle telemetry, written by frictiond every cycle."""

    _fields_ = [
        # Contract version, `ABI_VERSION`.
        ("abi_version", ctypes.c_uint32),
        # Active joints.
        ("n_joints", ctypes.c_uint32),
        # `seq` of the sample used this cycle (or of the last one answered).
        ("seq", ctypes.c_uint64),
        # Publish time [ns].
        ("stamp_ns", ctypes.c_uint64),
        # Cycle index since the loop started.
        ("cycle", ctypes.c_uint64),
        # The daemon run: its start time, the same in every message of one run [ns].
        ("run_id", ctypes.c_uint64),
        # When the cycle woke, CLOCK_MONOTONIC [ns].
        ("wake_ns", ctypes.c_uint64),
        # Actual minus scheduled wake time [ns].
        ("wake_latency_ns", ctypes.c_int64),
        # Wake to the command's publish (`wake_ns + compute_ns` is the command's stamp); 0
        # without a command [ns].
        ("compute_ns", ctypes.c_int64),
        # Command publish time minus sample stamp; 0 in lockstep (simulated stamps) [ns].
        ("sample_age_ns", ctypes.c_int64),
        # `seq` of the setpoint that arrived this cycle (with `TELEMETRY_SETPOINT`), else 0.
        ("setpoint_seq", ctypes.c_uint64),
        # `seq` of the load that arrived this cycle (with `TELEMETRY_LOAD`), else 0.
        ("load_seq", ctypes.c_uint64),
        # `STATE_*`: 0 INIT, 1 ACTIVE, 2 FAULT.
        ("state", ctypes.c_uint32),
        # `COMPENSATION_*`: 0 none, 1 model, 2 observer, 3 hybrid.
        ("compensation", ctypes.c_uint32),
        # `FAULT_*` bits of the command.
        ("fault", ctypes.c_uint32),
        # `MODE_*` of the command.
        ("mode", ctypes.c_uint32),
        # `PACING_*`: 0 free (a free-running period grid, or the sample and lockstep modes), 1
        # period mode's grid phase locked to the sample stamps.
        ("pacing", ctypes.c_uint32),
        # Period mode: this wake minus the phase lock's aim (the newest sample's stamp, while
        # locked the newest on the bridge's grid, plus `timing.phase_lead_us`), wrapped into
        # half a period either side; 0 in the other modes and before the first sample [ns].
        ("phase_error_ns", ctypes.c_int32),
        # `TELEMETRY_*` bits (table below).
        ("flags", ctypes.c_uint32),
        # Bit i: joint i + 1's external torque estimate is above its contact threshold (the
        # lower, `collision.contact_nm`), with hysteresis and the minimum duration.
        ("contact", ctypes.c_uint32),
        # Bit i: the same above the collision threshold (the upper, `collision.collision_nm`).
        ("collision", ctypes.c_uint32),
        # `REACTION_*` in force this cycle.
        ("reaction", ctypes.c_uint32),
        # The link in contact (1-based): the most distal joint whose contact bit is set; 0 none.
        ("contact_link", ctypes.c_uint32),
        # Bit i: motor i + 1's energy monitor is tripped (E_fric above its threshold, or at rest
        # above its rest threshold, and not yet below the hysteresis).
        ("energy_tripped", ctypes.c_uint32),
        # Bit i: motor i + 1's online-identified friction (f_c or f_v) is beyond
        # `identification.drift_alert` of its calibrated value (`robot.f_c`, `robot.f_v`).
        ("friction_drift", ctypes.c_uint32),
        # Bit i: motor i + 1's reference is at rest (commanded slower than `energy.rest_speed`
        # for `energy.rest_after_s`): the energy monitor's rest threshold applies to it.
        ("at_rest", ctypes.c_uint32),
        # The shutdown ramp's scale of the compensation, 1 outside it, 0 to 1 [1].
        ("compensation_scale", ctypes.c_double),
        # Desired link position q_d, link coordinates [rad].
        ("q_d", ctypes.c_double * MAX_JOINTS),
        # Position error q_d - q, link coordinates, q = theta - K^-1 tau [rad].
        ("q_err", ctypes.c_double * MAX_JOINTS),
        # Observer friction estimate tau_f_hat, motor coordinates, eq. (6) [Nm].
        ("tau_f_hat", ctypes.c_double * MAX_JOINTS),
        # Model friction f_c sgn(theta_m') + f_v theta_m', motor coordinates, eq. (4) [Nm].
        ("tau_f_model", ctypes.c_double * MAX_JOINTS),
        # The hybrid feedforward: the online-identified model of eq. (4) on the commanded motor
        # velocity theta_d', motor coordinates (computed in every mode, applied in hybrid) [Nm].
        ("tau_f_ff", ctypes.c_double * MAX_JOINTS),
        # Friction energy per motor, eq. (19): generated by friction and compensation over the
        # worst interval ending now within `energy.window_s`, >= 0 [J].
        ("e_fric", ctypes.c_double * MAX_JOINTS),
        # E_rest per motor: what friction and compensation generated over the worst interval
        # within both the window and the current rest of the motor's reference (`at_rest`), the
        # energy the rest threshold `energy.rest_threshold_j` applies to; 0 in motion [J].
        ("e_rest", ctypes.c_double * MAX_JOINTS),
        # Compensation scale rho per motor, 0 to 1 [1].
        ("rho", ctypes.c_double * MAX_JOINTS),
        # Commanded motor torques u_m [Nm].
        ("u_m", ctypes.c_double * MAX_JOINTS),
        # Model residual: the measured joint torque minus the link torque the model expects for
        # the reference, tau - tau_d (link coordinates). Near 0 when the model and its payload
        # are right (with `feedforward = "dynamics"`, or at rest); an unmodelled load shows here
        # as its torque [Nm].
        ("tau_residual", ctypes.c_double * MAX_JOINTS),
        # External joint torque estimate tau_ext_hat = r of the link-side momentum observer,
        # link coordinates: the true external torque through 1/(s/K_O + 1) [Nm].
        ("tau_ext_hat", ctypes.c_double * MAX_JOINTS),
    ]

    @staticmethod
    def type_name() -> str:
        return "frictiond::Telemetry"


class Histogram(ctypes.Structure):
    """frictiond_Histogram: A fixed-bucket histogram of nanosecond durations, cumulative since the loop started. Bucket edges: docs/CONTRACT.md (`frictiond_contract::histogram::bucket_lower_ns`). Negative values count in bucket 0."""

    _fields_ = [
        # Values recorded since the loop started.
        ("count", ctypes.c_uint64),
        # Smallest value; 0 when empty [ns].
        ("min_ns", ctypes.c_int64),
        # Largest value; 0 when empty [ns].
        ("max_ns", ctypes.c_int64),
        # Sum of all values, for the mean [ns].
        ("sum_ns", ctypes.c_int64),
        # Counts per bucket (edges below).
        ("buckets", ctypes.c_uint64 * 336),
    ]

    @staticmethod
    def type_name() -> str:
        return "frictiond::Histogram"


class LoopStats(ctypes.Structure):
    """frictiond_LoopStats: Loop statistics, written by frictiond at 10 Hz or more."""

    _fields_ = [
        # Contract version, `ABI_VERSION`.
        ("abi_version", ctypes.c_uint32),
        # Active joints.
        ("n_joints", ctypes.c_uint32),
        # +1 per LoopStats.
        ("seq", ctypes.c_uint64),
        # Publish time [ns].
        ("stamp_ns", ctypes.c_uint64),
        # Control period [ns].
        ("period_ns", ctypes.c_uint64),
        # Loop start [ns].
        ("start_ns", ctypes.c_uint64),
        # Cycles since the loop started.
        ("cycles", ctypes.c_uint64),
        # Cycles that ended after the next deadline (skipped to the next grid point).
        ("overruns", ctypes.c_uint64),
        # Samples lost, from gaps in `seq`.
        ("missed_samples", ctypes.c_uint64),
        # Times the sample stream went stale (`safety.stale_cycles`).
        ("stale_episodes", ctypes.c_uint64),
        # Entries into FAULT.
        ("faults", ctypes.c_uint64),
        # Heap allocations on the loop thread since the loop started, outside iceoryx2's
        # connection updates (0 by design).
        ("allocations", ctypes.c_uint64),
        # Heap allocations iceoryx2 made on the loop thread to connect ports that appeared after
        # the start (a monitor, a restarted bridge), counted apart.
        ("port_allocations", ctypes.c_uint64),
        # Sensor streams started: the first, each new publisher (a restarted or another bridge),
        # each after a stale episode.
        ("streams", ctypes.c_uint64),
        # iceoryx2 receive failures (sensor, setpoint).
        ("receive_errors", ctypes.c_uint64),
        # iceoryx2 loan, send or notify failures (command, telemetry, stats, keyframe).
        ("send_errors", ctypes.c_uint64),
        # iceoryx2 failures to connect a port that appeared (`update_connections`).
        ("connect_errors", ctypes.c_uint64),
        # Failed waits: on or for the sensor event (iceoryx2), or the loop's sleep (the kernel).
        ("wait_errors", ctypes.c_uint64),
        # Rejected samples by reason index (reject table above).
        ("rejected", ctypes.c_uint64 * 8),
        # Setpoints not taken, by reason index (setpoint table below).
        ("rejected_setpoints", ctypes.c_uint64 * 8),
        # The daemon run: its start time, as in Telemetry [ns].
        ("run_id", ctypes.c_uint64),
        # CPU the loop is pinned to, -1 if not pinned.
        ("rt_cpu", ctypes.c_int32),
        # `POLICY_*` obtained: 0 SCHED_OTHER, 1 SCHED_FIFO.
        ("rt_policy", ctypes.c_uint32),
        # Real-time priority obtained (0 for SCHED_OTHER).
        ("rt_priority", ctypes.c_int32),
        # 1 when mlockall succeeded.
        ("rt_memory_locked", ctypes.c_uint32),
        # `DEGRADED_*` bits: 0 no mlock, 1 not pinned, 2 no SCHED_FIFO; 0 means fully real-time.
        ("rt_degraded", ctypes.c_uint32),
        # `STATE_*` at publish time.
        ("state", ctypes.c_uint32),
        # `COMPENSATION_*`.
        ("compensation", ctypes.c_uint32),
        # `TIMING_*`: 0 period, 1 sample, 2 lockstep.
        ("timing", ctypes.c_uint32),
        # PM QoS CPU latency target held on /dev/cpu_dma_latency for the daemon's lifetime (0:
        # no deep idle states); `DMA_LATENCY_NOT_HELD` (-1) when not held [us].
        ("rt_dma_latency_us", ctypes.c_int32),
        # `PACING_*` at publish time, as in Telemetry.
        ("pacing", ctypes.c_uint32),
        # Loads not taken, by reason index (load table below).
        ("rejected_loads", ctypes.c_uint64 * 4),
        # `seq` of the load in force, 0 for `robot.payload` of the configuration.
        ("load_seq", ctypes.c_uint64),
        # How far the load in force is blended in, 0 to 1 [-].
        ("load_blend", ctypes.c_double),
        # Mass of the load in force (the blend's target) [kg].
        ("load_mass", ctypes.c_double),
        # Its centre of mass in the tip frame [m].
        ("load_com", ctypes.c_double * 3),
        # Its inertia about the centre of mass, tip-frame axes: Ixx, Iyy, Izz, Ixy, Ixz, Iyz [kg
        # m^2].
        ("load_inertia", ctypes.c_double * 6),
        # Energy monitor threshold per motor [J].
        ("e_fric_threshold", ctypes.c_double * MAX_JOINTS),
        # Contact threshold per joint (`collision.contact_nm`) [Nm].
        ("contact_threshold", ctypes.c_double * MAX_JOINTS),
        # Collision threshold per joint (`collision.collision_nm`) [Nm].
        ("collision_threshold", ctypes.c_double * MAX_JOINTS),
        # Largest |tau_ext_hat| per joint since the loop started [Nm]: how close normal motion
        # came to the thresholds.
        ("tau_ext_peak", ctypes.c_double * MAX_JOINTS),
        # Contacts: times any joint's contact bit rose from none (an event of the world, not of
        # the loop).
        ("contacts", ctypes.c_uint64),
        # Collisions: times any joint's collision bit rose from none.
        ("collisions", ctypes.c_uint64),
        # Reactions ended by an acknowledge (`collision.recovery = "acknowledge"`).
        ("acknowledged", ctypes.c_uint64),
        # `REACTION_*` at publish time.
        ("reaction", ctypes.c_uint32),
        # The link of the last contact (1-based), 0 before any.
        ("contact_link", ctypes.c_uint32),
        # Energy monitor trips: times a motor's trip rose (an event of the friction, not of the
        # loop).
        ("energy_trips", ctypes.c_uint64),
        # Friction drift alerts: times any motor's `friction_drift` bit rose from none.
        ("friction_drift_alerts", ctypes.c_uint64),
        # Bit i: motor i + 1's identified friction is beyond the drift fraction (as in
        # Telemetry).
        ("friction_drift", ctypes.c_uint32),
        # Always 0.
        ("reserved", ctypes.c_uint32),
        # The alert's fraction of the calibrated value (`identification.drift_alert`) [-].
        ("friction_drift_fraction", ctypes.c_double),
        # Calibrated Coulomb friction per motor (`robot.f_c`) [Nm].
        ("f_c_calibrated", ctypes.c_double * MAX_JOINTS),
        # Calibrated viscous friction per motor (`robot.f_v`) [Nm s/rad].
        ("f_v_calibrated", ctypes.c_double * MAX_JOINTS),
        # Online-identified Coulomb friction f_c per motor (recursive least squares with
        # forgetting on the observer's estimate) [Nm].
        ("f_c_hat", ctypes.c_double * MAX_JOINTS),
        # Online-identified viscous friction f_v per motor [Nm s/rad].
        ("f_v_hat", ctypes.c_double * MAX_JOINTS),
        # Standard error of `f_c_hat` [Nm].
        ("f_c_sd", ctypes.c_double * MAX_JOINTS),
        # Standard error of `f_v_hat` [Nm s/rad].
        ("f_v_sd", ctypes.c_double * MAX_JOINTS),
        # Wake latency: actual minus scheduled wake time.
        ("wake_latency", Histogram),
        # Compute time: wake to the command's publish.
        ("compute", Histogram),
        # Sample age: command publish time minus sample stamp.
        ("sample_age", Histogram),
    ]

    @staticmethod
    def type_name() -> str:
        return "frictiond::LoopStats"


class Setpoint(ctypes.Structure):
    """frictiond_Setpoint: An external reference, written by a planner (optional)."""

    _fields_ = [
        # Contract version, `ABI_VERSION`.
        ("abi_version", ctypes.c_uint32),
        # Active joints.
        ("n_joints", ctypes.c_uint32),
        # +1 per setpoint.
        ("seq", ctypes.c_uint64),
        # Write time [ns].
        ("stamp_ns", ctypes.c_uint64),
        # Desired link position q_d, link coordinates [rad].
        ("q_d", ctypes.c_double * MAX_JOINTS),
        # Desired link velocity, link coordinates [rad/s].
        ("qd_dot", ctypes.c_double * MAX_JOINTS),
        # The setpoint expires this long after `stamp_ns`; frictiond then holds the last
        # position [ns].
        ("valid_for_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "frictiond::Setpoint"


class Load(ctypes.Structure):
    """frictiond_Load: A payload rigidly on the tip frame, written by an application (libfranka's `setLoad`); frictiond checks it and blends it in over `robot.payload_blend_s`."""

    _fields_ = [
        # Contract version, `ABI_VERSION`.
        ("abi_version", ctypes.c_uint32),
        # Active joints.
        ("n_joints", ctypes.c_uint32),
        # +1 per load.
        ("seq", ctypes.c_uint64),
        # Write time [ns].
        ("stamp_ns", ctypes.c_uint64),
        # Mass [kg].
        ("mass", ctypes.c_double),
        # Centre of mass in the tip frame [m].
        ("com", ctypes.c_double * 3),
        # Inertia about the centre of mass, tip-frame axes: Ixx, Iyy, Izz, Ixy, Ixz, Iyz [kg
        # m^2].
        ("inertia", ctypes.c_double * 6),
    ]

    @staticmethod
    def type_name() -> str:
        return "frictiond::Load"


class Ack(ctypes.Structure):
    """frictiond_Ack: An acknowledge of the collision reaction in force, written by an operator's tool or the application (not served yet: docs/CONTRACT.md); it ends a reaction of `collision.recovery = 'acknowledge'` once the contact is gone. One arriving while no reaction holds does nothing."""

    _fields_ = [
        # Contract version, `ABI_VERSION`.
        ("abi_version", ctypes.c_uint32),
        # Active joints.
        ("n_joints", ctypes.c_uint32),
        # +1 per acknowledge.
        ("seq", ctypes.c_uint64),
        # Write time [ns].
        ("stamp_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "frictiond::Ack"


class SimTruth(ctypes.Structure):
    """frictiond_SimTruth: Ground truth of the simulation, written by hal-sim only."""

    _fields_ = [
        # Contract version, `ABI_VERSION`.
        ("abi_version", ctypes.c_uint32),
        # Active joints.
        ("n_joints", ctypes.c_uint32),
        # `seq` of the sensor sample taken at this state.
        ("seq", ctypes.c_uint64),
        # Simulated time [ns].
        ("stamp_ns", ctypes.c_uint64),
        # Link positions q [rad].
        ("q", ctypes.c_double * MAX_JOINTS),
        # Link velocities q' [rad/s].
        ("q_dot", ctypes.c_double * MAX_JOINTS),
        # True motor positions theta_m, motor coordinates, before quantisation [rad].
        ("theta_m", ctypes.c_double * MAX_JOINTS),
        # True motor velocities theta_m', motor coordinates [rad/s].
        ("theta_m_dot", ctypes.c_double * MAX_JOINTS),
        # True elastic joint torque tau, link coordinates, before sensor noise [Nm].
        ("tau", ctypes.c_double * MAX_JOINTS),
        # True motor friction tau_fm, motor coordinates, the mean over the period that ended at
        # this sample [Nm].
        ("tau_f", ctypes.c_double * MAX_JOINTS),
        # LuGre bristle deflection z; 0 for the static models [rad].
        ("friction_state", ctypes.c_double * MAX_JOINTS),
        # True external joint torque J_P^T F of the scenario's forces, link coordinates [Nm].
        ("tau_ext", ctypes.c_double * MAX_JOINTS),
        # The scenario's external force, summed over its events, base coordinates [N].
        ("f_ext", ctypes.c_double * 3),
        # Bit i: motor i sticking.
        ("stuck", ctypes.c_uint32),
        # `SIM_*` bits: 0 braked, 1 watchdog fired, 2 fault injection active.
        ("status", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "frictiond::SimTruth"


class Keyframe(ctypes.Structure):
    """frictiond_Keyframe: The whole state of frictiond's cycle at one instant, as words, for replay from any point of a recording (written by frictiond every `timing.keyframe_hz`; daemon/src/snapshot.rs)."""

    _fields_ = [
        # Contract version, `ABI_VERSION`.
        ("abi_version", ctypes.c_uint32),
        # Active joints.
        ("n_joints", ctypes.c_uint32),
        # +1 per keyframe of the run.
        ("seq", ctypes.c_uint64),
        # Publish time [ns].
        ("stamp_ns", ctypes.c_uint64),
        # The daemon run, as in Telemetry [ns].
        ("run_id", ctypes.c_uint64),
        # The state is the one before this cycle ran.
        ("cycle", ctypes.c_uint64),
        # Words of `state` in use.
        ("words", ctypes.c_uint32),
        # Always 0.
        ("reserved", ctypes.c_uint32),
        # The state, in frictiond's own order (daemon/src/snapshot.rs): only the build and
        # configuration that wrote it read it back.
        ("state", ctypes.c_uint64 * 2048),
    ]

    @staticmethod
    def type_name() -> str:
        return "frictiond::Keyframe"


class DaemonConfig(ctypes.Structure):
    """frictiond_DaemonConfig: frictiond's effective configuration (TOML), published once per run before its first cycle and kept for late readers (history 1), so a recording can be replayed with it."""

    _fields_ = [
        # Contract version, `ABI_VERSION`.
        ("abi_version", ctypes.c_uint32),
        # Active joints.
        ("n_joints", ctypes.c_uint32),
        # +1 per configuration the run publishes (1).
        ("seq", ctypes.c_uint64),
        # Publish time [ns].
        ("stamp_ns", ctypes.c_uint64),
        # The daemon run, as in Telemetry [ns].
        ("run_id", ctypes.c_uint64),
        # The configuration as TOML, UTF-8, NUL-padded.
        ("text", ctypes.c_uint8 * 16384),
    ]

    @staticmethod
    def type_name() -> str:
        return "frictiond::DaemonConfig"


# Layout check (frictiond.h has the same static assertions): size, alignment and every
# field's offset.
_LAYOUT = {
    SensorSample: (152, 8, {"abi_version": 0, "n_joints": 4, "seq": 8, "stamp_ns": 16, "applied_seq": 24, "theta_m": 32, "tau": 88, "status": 144, "reserved": 148}),
    TorqueCommand: (96, 8, {"abi_version": 0, "n_joints": 4, "seq": 8, "stamp_ns": 16, "u_m": 24, "mode": 80, "fault": 84, "reaction": 88, "reserved": 92}),
    Telemetry: (768, 8, {"abi_version": 0, "n_joints": 4, "seq": 8, "stamp_ns": 16, "cycle": 24, "run_id": 32, "wake_ns": 40, "wake_latency_ns": 48, "compute_ns": 56, "sample_age_ns": 64, "setpoint_seq": 72, "load_seq": 80, "state": 88, "compensation": 92, "fault": 96, "mode": 100, "pacing": 104, "phase_error_ns": 108, "flags": 112, "contact": 116, "collision": 120, "reaction": 124, "contact_link": 128, "energy_tripped": 132, "friction_drift": 136, "at_rest": 140, "compensation_scale": 144, "q_d": 152, "q_err": 208, "tau_f_hat": 264, "tau_f_model": 320, "tau_f_ff": 376, "e_fric": 432, "e_rest": 488, "rho": 544, "u_m": 600, "tau_residual": 656, "tau_ext_hat": 712}),
    Histogram: (2720, 8, {"count": 0, "min_ns": 8, "max_ns": 16, "sum_ns": 24, "buckets": 32}),
    LoopStats: (9224, 8, {"abi_version": 0, "n_joints": 4, "seq": 8, "stamp_ns": 16, "period_ns": 24, "start_ns": 32, "cycles": 40, "overruns": 48, "missed_samples": 56, "stale_episodes": 64, "faults": 72, "allocations": 80, "port_allocations": 88, "streams": 96, "receive_errors": 104, "send_errors": 112, "connect_errors": 120, "wait_errors": 128, "rejected": 136, "rejected_setpoints": 200, "run_id": 264, "rt_cpu": 272, "rt_policy": 276, "rt_priority": 280, "rt_memory_locked": 284, "rt_degraded": 288, "state": 292, "compensation": 296, "timing": 300, "rt_dma_latency_us": 304, "pacing": 308, "rejected_loads": 312, "load_seq": 344, "load_blend": 352, "load_mass": 360, "load_com": 368, "load_inertia": 392, "e_fric_threshold": 440, "contact_threshold": 496, "collision_threshold": 552, "tau_ext_peak": 608, "contacts": 664, "collisions": 672, "acknowledged": 680, "reaction": 688, "contact_link": 692, "energy_trips": 696, "friction_drift_alerts": 704, "friction_drift": 712, "reserved": 716, "friction_drift_fraction": 720, "f_c_calibrated": 728, "f_v_calibrated": 784, "f_c_hat": 840, "f_v_hat": 896, "f_c_sd": 952, "f_v_sd": 1008, "wake_latency": 1064, "compute": 3784, "sample_age": 6504}),
    Setpoint: (144, 8, {"abi_version": 0, "n_joints": 4, "seq": 8, "stamp_ns": 16, "q_d": 24, "qd_dot": 80, "valid_for_ns": 136}),
    Load: (104, 8, {"abi_version": 0, "n_joints": 4, "seq": 8, "stamp_ns": 16, "mass": 24, "com": 32, "inertia": 56}),
    Ack: (24, 8, {"abi_version": 0, "n_joints": 4, "seq": 8, "stamp_ns": 16}),
    SimTruth: (504, 8, {"abi_version": 0, "n_joints": 4, "seq": 8, "stamp_ns": 16, "q": 24, "q_dot": 80, "theta_m": 136, "theta_m_dot": 192, "tau": 248, "tau_f": 304, "friction_state": 360, "tau_ext": 416, "f_ext": 472, "stuck": 496, "status": 500}),
    Keyframe: (16432, 8, {"abi_version": 0, "n_joints": 4, "seq": 8, "stamp_ns": 16, "run_id": 24, "cycle": 32, "words": 40, "reserved": 44, "state": 48}),
    DaemonConfig: (16416, 8, {"abi_version": 0, "n_joints": 4, "seq": 8, "stamp_ns": 16, "run_id": 24, "text": 32}),
}
for _t, (_size, _align, _offsets) in _LAYOUT.items():
    assert ctypes.sizeof(_t) == _size, f"sizeof({_t.__name__}) = {ctypes.sizeof(_t)}, not {_size}"
    assert ctypes.alignment(_t) == _align, f"alignment of {_t.__name__} is not {_align}"
    assert [f[0] for f in _t._fields_] == list(_offsets), f"{_t.__name__} field order"
    for _field, _offset in _offsets.items():
        _actual = getattr(_t, _field).offset
        assert _actual == _offset, f"{_t.__name__}.{_field} at {_actual}, not {_offset}"

# Services (frictiond.h trailer; shared/contract/src/topic.rs).
SERVICE_ROOT = "frictiond"
EVENT_NEW_SAMPLE = 1  # event id notified after each sample and after each command
REALTIME_SUBSCRIBER_BUFFER = 1  # a real-time reader wants only the newest sample

# QoS each service is created with; frictiond refuses an existing sensor or command service
# without safe overflow or with more than one publisher (one writer per stream).
TOPIC_QOS = {
    "sensor": dict(history_size=1, subscriber_max_buffer_size=1024, subscriber_max_borrowed_samples=2, max_publishers=1, max_subscribers=8, max_nodes=20, enable_safe_overflow=True),
    "command": dict(history_size=1, subscriber_max_buffer_size=1024, subscriber_max_borrowed_samples=2, max_publishers=1, max_subscribers=8, max_nodes=20, enable_safe_overflow=True),
    "telemetry": dict(history_size=1, subscriber_max_buffer_size=1024, subscriber_max_borrowed_samples=2, max_publishers=1, max_subscribers=8, max_nodes=20, enable_safe_overflow=True),
    "stats": dict(history_size=1, subscriber_max_buffer_size=64, subscriber_max_borrowed_samples=2, max_publishers=1, max_subscribers=8, max_nodes=20, enable_safe_overflow=True),
    "setpoint": dict(history_size=1, subscriber_max_buffer_size=1024, subscriber_max_borrowed_samples=2, max_publishers=1, max_subscribers=8, max_nodes=20, enable_safe_overflow=True),
    "sim-truth": dict(history_size=1, subscriber_max_buffer_size=1024, subscriber_max_borrowed_samples=2, max_publishers=1, max_subscribers=8, max_nodes=20, enable_safe_overflow=True),
    "keyframe": dict(history_size=1, subscriber_max_buffer_size=64, subscriber_max_borrowed_samples=2, max_publishers=1, max_subscribers=8, max_nodes=20, enable_safe_overflow=True),
    "config": dict(history_size=1, subscriber_max_buffer_size=4, subscriber_max_borrowed_samples=2, max_publishers=1, max_subscribers=8, max_nodes=20, enable_safe_overflow=True),
    "load": dict(history_size=1, subscriber_max_buffer_size=1024, subscriber_max_borrowed_samples=2, max_publishers=1, max_subscribers=8, max_nodes=20, enable_safe_overflow=True),
    "ack": dict(history_size=1, subscriber_max_buffer_size=1024, subscriber_max_borrowed_samples=2, max_publishers=1, max_subscribers=8, max_nodes=20, enable_safe_overflow=True),
}
STREAM_QOS = TOPIC_QOS["sensor"]  # of the control streams, sensor and command
EVENT_QOS = dict(max_notifiers=4, max_listeners=8, max_nodes=20, event_id_max_value=1)


def service_name(robot: str, topic: str) -> str:
    """`frictiond/<robot>/<topic>`, topic one of sensor, command, telemetry, stats, setpoint, sim-truth, keyframe, config, load, ack."""
    return f"frictiond/{robot}/{topic}"
