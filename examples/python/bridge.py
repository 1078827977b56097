#!/usr/bin/env python3
"""A minimal frictiond hardware bridge in Python (iceoryx2 0.10, docs/CONTRACT.md).

Every hardware cycle it publishes a SensorSample on `frictiond/<robot>/sensor`, notifies the
sensor event with event id 1, and applies the TorqueCommand that frictiond answers on
`frictiond/<robot>/command`.

The robot here is a simulated stand-in: --joints motors (default 7, as many as frictiond's
configuration has) with the Table I inertias and viscous friction
that integrate the commanded motor torque, no links (so the joint torques are 0), and brakes that
hold the motors whenever no valid ACTIVE command is in force. A real bridge reads its encoders
and strain gauges in `Robot.read` and writes the drive torques, or engages the brakes, in
`Robot.step`.

Timing:
  --lockstep  publish sample k, notify, wait up to 1 s for the command with seq k, apply it for
              one period. Pair with `frictiond run --timing lockstep`. Stamps are simulated time
              from 0 (CONTRACT.md); --rate must equal frictiond's timing.rate_hz, as frictiond
              integrates with its own period in lockstep.
  default     real time: a fixed period on CLOCK_MONOTONIC; each cycle publishes a sample stamped
              with time.monotonic_ns() (frictiond's clock) and applies the newest command.

Commands are applied only when fresh (CONTRACT.md, "Fresh commands"): an ACTIVE command must
answer the newest sample (lockstep) or the newest or the one before (real time); HOLD and FAULT
act at once whatever their seq. Before creating its node it removes the leftovers of killed
iceoryx2 processes that would hang iceoryx2's cleanup (CONTRACT.md, "Leftovers").

Each sample names the command that acted on the motors since the previous sample in
`applied_seq` (CONTRACT.md, "Actuation"; 0 while braked): frictiond's friction observer pairs
each interval with that torque, so a drive that applies commands a period late is no error.

At the end (after --cycles, or Ctrl-C) it prints one line:
  bridge: samples N, commands N, answered N, unanswered N, active N, last mode ACTIVE
where `answered` counts samples that got a command carrying their seq, `active` the ACTIVE
commands received.
"""

import argparse
import math
import os
import re
import signal
import sys
import threading
import time

import iceoryx2 as iox2

from frictiond_contract import (
    ABI_VERSION,
    APPLIED_NONE,
    EVENT_NEW_SAMPLE,
    EVENT_QOS,
    MAX_JOINTS,
    MODE_ACTIVE,
    MODE_FAULT,
    MODE_HOLD,
    REALTIME_SUBSCRIBER_BUFFER,
    STATUS_BRAKES,
    STREAM_QOS,
    SensorSample,
    TorqueCommand,
    service_name,
)

MODE_NAMES = {MODE_HOLD: "HOLD", MODE_ACTIVE: "ACTIVE", MODE_FAULT: "FAULT", None: "none"}
LOCKSTEP_TIMEOUT_S = 1.0  # frictiond's timing.lockstep_timeout_s
WATCHDOG_PERIODS = 20  # real time: brake when no new valid command for this many periods
WAIT_SLICE_S = 0.01  # longest single blocking wait, so Ctrl-C is seen at once


def open_service(open_, create, open_error, create_error, timeout_s=2.0):
    """Opens an existing service without requirements, or creates it with the contract QoS.

    Like shared/ipc/src/services.rs: whoever comes first creates the service with the contract QoS
    (history 1, so a late frictiond still gets the first sample), so any start order connects.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return open_()
        except open_error as e:
            if e.args[0] not in ("DoesNotExist", "IsMarkedForDestruction", "HangsInCreation"):
                raise
        try:
            return create()
        except create_error as e:
            racing = e.args[0] in ("AlreadyExists", "IsBeingCreatedByAnotherInstance")
            if not racing or time.monotonic() > deadline:
                raise
        time.sleep(0.005)


def pubsub(node, name, payload):
    def builder():
        return node.service_builder(iox2.ServiceName.new(name)).publish_subscribe(payload)

    def create():
        b = builder()
        for setting, value in STREAM_QOS.items():
            b = getattr(b, setting)(value)
        return b.create()

    return open_service(
        lambda: builder().open(),
        create,
        iox2.PublishSubscribeOpenError,
        iox2.PublishSubscribeCreateError,
    )


def event(node, name):
    def builder():
        return node.service_builder(iox2.ServiceName.new(name)).event()

    def create():
        b = builder()
        for setting, value in EVENT_QOS.items():
            b = getattr(b, setting)(value)
        return b.create()

    return open_service(
        lambda: builder().open(), create, iox2.EventOpenError, iox2.EventCreateError
    )


class Ports:
    """The bridge's four ports: sample publisher + notifier, command subscriber + listener."""

    def __init__(self, node, robot):
        sensor, command = service_name(robot, "sensor"), service_name(robot, "command")
        self.services = [pubsub(node, sensor, SensorSample), event(node, sensor),
                         pubsub(node, command, TorqueCommand), event(node, command)]
        self.samples = self.services[0].publisher_builder().create()
        self.sample_event = self.services[1].notifier_builder().create()
        self.commands = (self.services[2].subscriber_builder()
                         .buffer_size(REALTIME_SUBSCRIBER_BUFFER).create())
        self.command_event = self.services[3].listener_builder().create()
        self.new_sample = iox2.EventId.new(EVENT_NEW_SAMPLE)

    def publish(self, sample):
        self.samples.send_copy(sample)
        self.sample_event.notify_with_custom_event_id(self.new_sample)

    def newest_command(self, tally):
        """The newest command received since the last call (a copy), or None."""
        newest = None
        while (s := self.commands.receive()) is not None:
            newest = TorqueCommand.from_buffer_copy(s.payload().contents)
            s.delete()  # return the shared-memory sample at once (max 2 borrowed)
            tally.received(newest)
        return newest

    def wait_command(self, timeout_s):
        try:
            self.command_event.timed_wait(iox2.Duration.from_secs_f64(timeout_s))
        except iox2.ListenerWaitError:
            pass  # interrupted by a signal: the caller checks `stop`


def usable(cmd, n_joints):
    """Whether to apply `cmd`: ACTIVE, our ABI, our joints, every torque finite."""
    return (cmd.mode == MODE_ACTIVE and cmd.abi_version == ABI_VERSION
            and cmd.n_joints == n_joints and all(math.isfinite(u) for u in cmd.u_m))


def fresh(cmd, newest_seq, real_time):
    """Whether `cmd` may act: HOLD and FAULT always; ACTIVE only answering the newest sample,
    or in real time the one before it."""
    if cmd.mode != MODE_ACTIVE:
        return True
    return cmd.seq == newest_seq or (real_time and cmd.seq == newest_seq - 1)


def remove_leftovers(min_age_s=1.0, prefix="iox2_", root="/tmp/iceoryx2"):
    """Removes what killed iceoryx2 0.10.0 processes leave and what would hang or break every
    later cleanup (the rules of shared/ipc/src/leftovers.rs): connection files naming a port id with
    pid 0 (bits 64..96), write-only shared memory objects, and static configs and node files
    still locked (0600), older than `min_age_s` and held by no process."""
    def files(d):
        try:
            return [os.path.join(d, n) for n in os.listdir(d)]
        except OSError:
            return []

    def impossible(name):
        parts = name[: -len(".connection")].rsplit("_", 2) if name.endswith(".connection") else []
        ids = [int(p) for p in parts[1:] if p.isdigit()]
        return len(ids) == 2 and any((i >> 64) & 0xFFFFFFFF == 0 for i in ids)

    now, uid, candidates = time.time(), os.geteuid(), []
    node_dirs = [d for d in files(os.path.join(root, "nodes")) if os.path.isdir(d)]
    places = [("/dev/shm", "shm"), (os.path.join(root, "services"), "service")]
    places += [(os.path.join(root, "nodes"), "monitor")] + [(d, "node") for d in node_dirs]
    for d, kind in places:
        for path in files(d):
            name = os.path.basename(path)
            try:
                st = os.lstat(path)
            except OSError:
                continue
            if not name.startswith(prefix) or st.st_uid != uid or not os.path.isfile(path):
                continue
            old, mode = now - st.st_mtime >= min_age_s, st.st_mode & 0o777
            if kind == "shm" and impossible(name):
                candidates.append((path, True))
            elif old and ((kind == "shm" and mode & 0o444 == 0)
                          or (kind == "service" and name.endswith(".service") and mode == 0o600)
                          or (kind == "monitor" and ".node_monitor" in name and mode & 0o444 == 0)
                          or (kind == "node" and mode == 0o600)):
                candidates.append((path, False))
    if not candidates:
        return
    in_use = set()
    for pid in (p for p in os.listdir("/proc") if p.isdigit()):
        for fd in files(f"/proc/{pid}/fd"):
            try:
                in_use.add(os.readlink(fd))
            except OSError:
                pass
        try:
            with open(f"/proc/{pid}/maps") as maps:
                in_use.update(line.split()[5] for line in maps if len(line.split()) > 5)
        except OSError:
            pass
    for path, impossible_id in candidates:
        if impossible_id or path not in in_use:
            try:
                os.unlink(path)
            except OSError:
                pass


def start_janitor(period_s=0.2):
    """Sweeps the leftovers from a daemon thread, so a later iceoryx2 call is freed too."""
    def sweep():
        while True:
            remove_leftovers()
            time.sleep(period_s)
    threading.Thread(target=sweep, name="iox2-janitor", daemon=True).start()


class Robot:
    """Simulated stand-in: J theta_m'' = u_m - f_v theta_m' per motor, brakes when no command."""

    J = (0.6504, 1.2681, 1.2681, 0.2984, 0.2984, 0.2984, 0.2984)  # Table I [kg m^2]
    F_V = (5.640, 24.22, 27.15, 3.820, 3.160, 1.160, 1.770)  # Table I viscous [Nm s/rad]

    def __init__(self, rate_hz, n_joints):
        self.dt = 1.0 / rate_hz
        self.n_joints = n_joints
        self.theta_m = [0.0] * MAX_JOINTS  # straight up: no gravity torque at the start
        self.velocity = [0.0] * MAX_JOINTS
        self.braked = True
        self.acting_seq = APPLIED_NONE  # the command acting until the next sample

    def read(self, seq, stamp_ns):
        """Encoders and strain gauges (here: the simulated state; no links, so tau = 0)."""
        s = SensorSample(abi_version=ABI_VERSION, n_joints=self.n_joints, seq=seq, stamp_ns=stamp_ns,
                         applied_seq=self.acting_seq)
        s.theta_m[:] = self.theta_m
        s.status = STATUS_BRAKES if self.braked else 0
        return s

    def step(self, cmd):
        """One period under `cmd` (None: brakes), semi-implicit Euler."""
        self.braked = cmd is None
        # Reported in the next sample: frictiond pairs this period with this command's torque.
        self.acting_seq = APPLIED_NONE if cmd is None else cmd.seq
        for i in range(self.n_joints):
            if self.braked:
                self.velocity[i] = 0.0
                continue
            accel = (cmd.u_m[i] - self.F_V[i] * self.velocity[i]) / self.J[i]
            self.velocity[i] += accel * self.dt
            self.theta_m[i] += self.velocity[i] * self.dt


class Tally:
    def __init__(self):
        self.samples = self.commands = self.answered = self.active = 0
        self.last_mode = None

    def received(self, cmd):
        self.commands += 1
        self.active += cmd.mode == MODE_ACTIVE
        self.last_mode = cmd.mode

    def summary(self):
        mode = MODE_NAMES.get(self.last_mode, str(self.last_mode))
        return (f"bridge: samples {self.samples}, commands {self.commands}, "
                f"answered {self.answered}, unanswered {self.samples - self.answered}, "
                f"active {self.active}, last mode {mode}")


def await_command(ports, tally, seq, timeout_s, stop):
    """Lockstep: the command with seq `seq`, or None after `timeout_s` (None: until `stop`)."""
    start = time.monotonic()
    announced = False
    while not stop.is_set():
        cmd = ports.newest_command(tally)
        if cmd is not None and fresh(cmd, seq, real_time=False):
            tally.answered += cmd.seq == seq
            return cmd
        waited = time.monotonic() - start
        slice_s = WAIT_SLICE_S
        if timeout_s is None:
            # Until frictiond first answers: a subscriber that appears late gets the sample as
            # history when the publisher updates its connections.
            ports.samples.update_connections()
            if not announced and waited > 1.0:
                print(f"bridge: waiting for frictiond to answer sample {seq}", file=sys.stderr)
                announced = True
        elif waited >= timeout_s:
            return None
        else:
            slice_s = min(WAIT_SLICE_S, timeout_s - waited)
        ports.wait_command(slice_s)
    return None


def run_lockstep(ports, robot, cycles, tally, stop):
    period_ns = round(robot.dt * 1e9)
    seq = 0
    while not stop.is_set() and (cycles is None or seq < cycles):
        seq += 1
        ports.publish(robot.read(seq, (seq - 1) * period_ns))  # simulated time from 0
        tally.samples += 1
        timeout = LOCKSTEP_TIMEOUT_S if tally.answered else None
        cmd = await_command(ports, tally, seq, timeout, stop)
        if stop.is_set():
            break
        robot.step(cmd if cmd is not None and usable(cmd, robot.n_joints) else None)


def run_realtime(ports, robot, cycles, tally, stop):
    period_ns = round(robot.dt * 1e9)
    next_ns = time.monotonic_ns()
    seq = 0
    applied, age, last_seq = None, 0, 0  # command in force, periods since it came, its seq
    while not stop.is_set() and (cycles is None or seq < cycles):
        seq += 1
        ports.publish(robot.read(seq, time.monotonic_ns()))
        tally.samples += 1
        next_ns += period_ns
        delay = next_ns - time.monotonic_ns()
        if delay > 0:
            time.sleep(delay * 1e-9)
        else:
            next_ns -= delay  # late: restart the grid now
        cmd = ports.newest_command(tally)
        if cmd is not None and fresh(cmd, seq, real_time=True):
            if cmd.seq > last_seq:
                tally.answered += 1  # the newest answer; older ones were overwritten (buffer 1)
                last_seq = cmd.seq
            applied, age = (cmd if usable(cmd, robot.n_joints) else None), 0
        age += 1
        if age > WATCHDOG_PERIODS:
            applied = None
        robot.step(applied)


def robot_name(s):
    if not re.fullmatch(r"[A-Za-z0-9_-]{1,64}", s):
        raise argparse.ArgumentTypeError("1 to 64 characters of A-Z a-z 0-9 - _")
    return s


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--robot", type=robot_name, default="sim", help="robot name (default sim)")
    p.add_argument("--rate", type=float, default=1000.0, help="hardware rate [Hz] (default 1000)")
    p.add_argument("--cycles", type=int, help="stop after N samples (default: until Ctrl-C)")
    p.add_argument("--lockstep", action="store_true",
                   help="one command per sample, simulated time (pair with --timing lockstep)")
    p.add_argument("--joints", type=int, default=MAX_JOINTS,
                   help=f"motors, as robot.joints of frictiond's configuration (default {MAX_JOINTS})")
    args = p.parse_args(argv)
    if not args.rate > 0:
        p.error("--rate must be positive")
    if not 1 <= args.joints <= MAX_JOINTS:
        p.error(f"--joints must be 1 to {MAX_JOINTS}")

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())

    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    remove_leftovers()
    start_janitor()
    node = (iox2.NodeBuilder.new()
            .name(iox2.NodeName.new("frictiond-python-bridge"))
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)  # Python handles signals
            .create(iox2.ServiceType.Ipc))
    ports = Ports(node, args.robot)
    mode = "lockstep" if args.lockstep else "real time"
    print(f"bridge: robot {args.robot}, {args.rate:g} Hz, {mode}; services "
          f"frictiond/{args.robot}/sensor, frictiond/{args.robot}/command", file=sys.stderr)

    robot, tally = Robot(args.rate, args.joints), Tally()
    run = run_lockstep if args.lockstep else run_realtime
    try:
        run(ports, robot, args.cycles, tally, stop)
    finally:
        print(tally.summary(), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
