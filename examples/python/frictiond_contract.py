"""The frictiond contract, ABI v5, for Python bridges: payloads, codes, service names, QoS.

Mirrors docs/CONTRACT.md and shared/include/frictiond.h (generated from shared/src/contract.rs
and shared/src/services.rs, the source of truth). Only ctypes, no iceoryx2: importing this
module checks the layout, so a wrong declaration fails at once instead of on the wire.

iceoryx2 connects a Python port to a Rust or C port only when the payload's type name, size and
alignment are identical; the type name is what `type_name()` returns.
"""

import ctypes

# Codes (frictiond.h: FRICTIOND_<NAME>).
ABI_VERSION = 5
APPLIED_NONE = 0  # SensorSample.applied_seq: no ACTIVE command acted (brakes, zero torque)
MAX_JOINTS = 7

STATUS_BRAKES = 1 << 0  # SensorSample.status: brakes engaged
STATUS_ESTOP = 1 << 1  # e-stop pressed
STATUS_DRIVE_FAULT = 1 << 2  # drive fault

MODE_HOLD = 0  # TorqueCommand.mode: no torque authority, brakes engaged, u_m is 0
MODE_ACTIVE = 1  # apply u_m
MODE_FAULT = 2  # safe stop, brakes, u_m is 0
MODE_NAMES = {MODE_HOLD: "HOLD", MODE_ACTIVE: "ACTIVE", MODE_FAULT: "FAULT", None: "none"}

FAULT_STALE = 1 << 0  # TorqueCommand.fault bits
FAULT_REJECT_LIMIT = 1 << 1
FAULT_NON_FINITE = 1 << 2
FAULT_ESTOP = 1 << 3
FAULT_DRIVE = 1 << 4
FAULT_PUBLISH = 1 << 5

Joints = ctypes.c_double * MAX_JOINTS


class SensorSample(ctypes.Structure):
    """frictiond_SensorSample, bridge -> frictiond, one per hardware cycle."""

    _fields_ = [
        ("abi_version", ctypes.c_uint32),  # ABI_VERSION
        ("n_joints", ctypes.c_uint32),  # active joints
        ("seq", ctypes.c_uint64),  # +1 per hardware cycle, from 1
        ("stamp_ns", ctypes.c_uint64),  # acquisition time, CLOCK_MONOTONIC [ns]
        # seq of the ACTIVE command that acted since the previous sample, APPLIED_NONE if none
        # (CONTRACT.md, "Actuation"): frictiond's observer pairs each interval with that torque
        ("applied_seq", ctypes.c_uint64),
        ("theta_m", Joints),  # motor positions, motor coordinates [rad]
        ("tau", Joints),  # joint torques (strain gauges), link coordinates [Nm]
        ("status", ctypes.c_uint32),  # STATUS_* bits
        ("reserved", ctypes.c_uint32),  # 0
    ]

    @staticmethod
    def type_name() -> str:
        return "frictiond::SensorSample"


class TorqueCommand(ctypes.Structure):
    """frictiond_TorqueCommand, frictiond -> bridge, one per sample."""

    _fields_ = [
        ("abi_version", ctypes.c_uint32),
        ("n_joints", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),  # seq of the SensorSample it was computed from
        ("stamp_ns", ctypes.c_uint64),  # publish time [ns]
        ("u_m", Joints),  # motor torques, motor coordinates [Nm]
        ("mode", ctypes.c_uint32),  # MODE_*
        ("fault", ctypes.c_uint32),  # FAULT_* bits
    ]

    @staticmethod
    def type_name() -> str:
        return "frictiond::TorqueCommand"


# Layout check against docs/CONTRACT.md (frictiond.h has the same _Static_asserts): size,
# alignment and every field offset.
_LAYOUT = {
    SensorSample: (152, {"abi_version": 0, "n_joints": 4, "seq": 8, "stamp_ns": 16,
                         "applied_seq": 24, "theta_m": 32, "tau": 88, "status": 144,
                         "reserved": 148}),
    TorqueCommand: (88, {"abi_version": 0, "n_joints": 4, "seq": 8, "stamp_ns": 16,
                         "u_m": 24, "mode": 80, "fault": 84}),
}
for _t, (_size, _offsets) in _LAYOUT.items():
    assert ctypes.sizeof(_t) == _size, f"sizeof({_t.__name__}) = {ctypes.sizeof(_t)}, not {_size}"
    assert ctypes.alignment(_t) == 8, f"alignment of {_t.__name__} is not 8"
    assert [f[0] for f in _t._fields_] == list(_offsets), f"{_t.__name__} field order"
    for _field, _offset in _offsets.items():
        _actual = getattr(_t, _field).offset
        assert _actual == _offset, f"{_t.__name__}.{_field} at {_actual}, not {_offset}"
assert SensorSample.theta_m.offset == 32 and TorqueCommand.u_m.offset == 24

# Services (frictiond.h trailer; shared/src/services.rs).
EVENT_NEW_SAMPLE = 1  # event id notified after each sample and after each command
REALTIME_SUBSCRIBER_BUFFER = 1  # a bridge wants only the newest command

# QoS applied when a service is created; frictiond refuses an existing sensor or command
# service without safe overflow or with more than one publisher (one writer per stream).
STREAM_QOS = dict(
    history_size=1,
    subscriber_max_buffer_size=1024,
    subscriber_max_borrowed_samples=2,
    max_publishers=1,
    max_subscribers=8,
    max_nodes=20,
    enable_safe_overflow=True,
)
EVENT_QOS = dict(max_notifiers=4, max_listeners=8, max_nodes=20, event_id_max_value=1)


def service_name(robot: str, topic: str) -> str:
    """`frictiond/<robot>/<topic>`, topic one of sensor, command, telemetry, stats, ..."""
    return f"frictiond/{robot}/{topic}"
