#!/usr/bin/env python3
"""Independent rigid-body dynamics reference for frictiond, backed by Pinocchio.

frictiond has its own serial-chain dynamics model (RNEA, gravity, mass matrix,
Coriolis). This script is the independent reference the Rust tests compare it
against: every number it prints comes from Pinocchio (PyPI package ``pin``,
4.1.x), not from code written in this repository. The script only builds the
model, maps joint coordinates and formats I/O.

Install (the Rust tests expect this venv):
    python3 -m venv target/py-pinocchio
    target/py-pinocchio/bin/pip install pin==4.1.0

Usage:
    pinocchio_reference.py URDF BASE_LINK TIP_LINK --gravity GX GY GZ [--describe]

Model:
  * Fixed base. BASE_LINK must be the URDF root link (otherwise exit 2).
  * The kept joints are the joints on the path BASE_LINK -> TIP_LINK, in chain
    order (base first). They must be revolute or continuous (otherwise exit 2).
    Every other joint (fingers, joints past the tip, other branches) is locked
    at its neutral position (zero angle/offset) with
    pinocchio.buildReducedModel, so the mass of bodies past the tip and on
    side branches attached to moving links IS included, rigidly, in the
    dynamics. Fixed joints are merged by Pinocchio.
  * Gravity (GX, GY, GZ) is expressed in the base (= root link) frame.
  * Continuous joints take one angle each, like revolute joints; the script
    converts the angle to Pinocchio's (cos, sin) configuration.
  * Armature (rotor inertia) is zero; URDF damping/friction is ignored.

--describe: print one JSON object and exit:
    {"joints": [names, base->tip], "n": n, "total_mass": kg,
     "joint_types": [Pinocchio joint short names]}
  total_mass is the mass moved by the kept joints: all bodies of the subtree
  below the first kept joint (including locked bodies past the tip).

Otherwise: read JSON lines from stdin, each
    {"q": [n floats], "q_dot": [n floats], "q_ddot": [n floats]}
and for each write one JSON line (flushed):
    {"tau": [n], "g": [n], "M": [[n] * n], "c": [n]}
  tau = rnea(q, q_dot, q_ddot)
  g   = computeGeneralizedGravity(q)
  M   = crba(q), symmetrised (Pinocchio fills only the upper triangle)
  c   = C(q, q_dot) q_dot = nonLinearEffects(q, q_dot) - g
        (cross-checked against computeCoriolisMatrix(q, q_dot) @ q_dot)
  so tau = M q_ddot + c + g. Floats are printed with repr precision.
  Blank lines are skipped.

Exit codes: 0 ok; 1 bad stdin line (stderr names the line number);
2 bad arguments / model (including pinocchio not importable);
3 internal cross-check failure (Pinocchio results inconsistent).
"""

import argparse
import json
import math
import sys
import xml.etree.ElementTree as ET

try:
    import numpy as np
    import pinocchio as pin
except ImportError as e:  # pragma: no cover - environment problem
    sys.stderr.write(
        "pinocchio_reference: cannot import pinocchio/numpy (%s); install with "
        "`python3 -m venv target/py-pinocchio && "
        "target/py-pinocchio/bin/pip install pin==4.1.0` and run this script "
        "with target/py-pinocchio/bin/python\n" % e
    )
    sys.exit(2)

# Pinocchio joint models that have one rotational DoF.
REVOLUTE_BOUNDED = {
    "JointModelRX",
    "JointModelRY",
    "JointModelRZ",
    "JointModelRevoluteUnaligned",
}
REVOLUTE_UNBOUNDED = {  # URDF "continuous": nq = 2 (cos, sin), nv = 1
    "JointModelRUBX",
    "JointModelRUBY",
    "JointModelRUBZ",
    "JointModelRevoluteUnboundedUnaligned",
}


def fail(msg, code):
    sys.stderr.write("pinocchio_reference: %s\n" % msg)
    sys.exit(code)


def urdf_root_link(text):
    """Name of the URDF root link: the one link that is no joint's child."""
    try:
        robot = ET.fromstring(text)
    except ET.ParseError as e:
        fail("URDF is not valid XML: %s" % e, 2)
    links = [l.get("name") for l in robot.findall("link")]
    children = {c.get("link") for c in robot.findall("joint/child")}
    roots = [l for l in links if l not in children]
    if len(roots) != 1:
        fail("URDF must have exactly one root link, found %r" % roots, 2)
    return roots[0]


class Reference:
    def __init__(self, urdf_path, base_link, tip_link, gravity):
        try:
            with open(urdf_path, "r", encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            fail("cannot read URDF %s: %s" % (urdf_path, e), 2)

        root = urdf_root_link(text)
        if base_link != root:
            fail(
                "BASE_LINK %r is not the URDF root link %r (only base = root "
                "is supported)" % (base_link, root),
                2,
            )

        # Fixed base; the model needs no meshes (geometry is not loaded).
        try:
            full = pin.buildModelFromXML(text)
        except Exception as e:  # pinocchio raises ValueError/RuntimeError
            fail("Pinocchio cannot build a model from %s: %s" % (urdf_path, e), 2)

        if not full.existFrame(tip_link, pin.FrameType.BODY):
            fail("TIP_LINK %r is not a link of %s" % (tip_link, urdf_path), 2)
        tip_frame = full.frames[full.getFrameId(tip_link, pin.FrameType.BODY)]

        # Walk from the tip's supporting joint up to the universe (joint 0).
        path = []
        j = tip_frame.parentJoint
        while j != 0:
            path.append(j)
            j = full.parents[j]
        path.reverse()  # base -> tip
        if not path:
            fail("no moving joint between %r and %r" % (base_link, tip_link), 2)
        for j in path:
            kind = full.joints[j].shortname()
            if kind not in REVOLUTE_BOUNDED and kind not in REVOLUTE_UNBOUNDED:
                fail(
                    "joint %r on the path %s -> %s is %s; only revolute and "
                    "continuous joints are supported on the chain"
                    % (full.names[j], base_link, tip_link, kind),
                    2,
                )

        keep = set(path)
        lock = [j for j in range(1, full.njoints) if j not in keep]
        q_ref = pin.neutral(full)
        model = pin.buildReducedModel(full, lock, q_ref) if lock else full.copy()

        self.names = [full.names[j] for j in path]
        ids = [model.getJointId(name) for name in self.names]
        # The reduced model keeps the original (parent-before-child) order, so
        # the chain is joints 1..n; check instead of assuming.
        if ids != list(range(1, len(ids) + 1)) or model.nv != len(ids):
            fail("unexpected joint order in reduced model: %r" % ids, 3)

        model.gravity.linear = np.array(gravity, dtype=float)
        model.armature[:] = 0.0
        self.model = model
        self.data = model.createData()
        self.n = len(ids)
        self.joints = [model.joints[i] for i in ids]
        self.types = [jm.shortname() for jm in self.joints]

    def describe(self):
        total_mass = sum(self.model.inertias[i].mass for i in range(1, self.model.njoints))
        return {
            "joints": self.names,
            "n": self.n,
            "total_mass": float(total_mass),
            "joint_types": self.types,
        }

    def config(self, q):
        """One angle per joint -> Pinocchio configuration vector."""
        qp = pin.neutral(self.model)
        for angle, jm in zip(q, self.joints):
            if jm.nq == 1:
                qp[jm.idx_q] = angle
            else:  # continuous: (cos, sin)
                qp[jm.idx_q] = math.cos(angle)
                qp[jm.idx_q + 1] = math.sin(angle)
        return qp

    def tangent(self, v):
        out = np.zeros(self.model.nv)
        for x, jm in zip(v, self.joints):
            out[jm.idx_v] = x
        return out

    def from_tangent(self, vec):
        return [float(vec[jm.idx_v]) for jm in self.joints]

    def evaluate(self, q, qd, qdd):
        m, d = self.model, self.data
        qp, v, a = self.config(q), self.tangent(qd), self.tangent(qdd)
        # Pinocchio returns views into `data`: copy before the next call.
        tau = np.array(pin.rnea(m, d, qp, v, a), copy=True)
        g = np.array(pin.computeGeneralizedGravity(m, d, qp), copy=True)
        M = np.array(pin.crba(m, d, qp), copy=True)
        M = np.triu(M) + np.triu(M, 1).T
        nle = np.array(pin.nonLinearEffects(m, d, qp, v), copy=True)
        c = nle - g
        C = np.array(pin.computeCoriolisMatrix(m, d, qp, v), copy=True)

        scale = 1.0 + max(np.max(np.abs(tau)), np.max(np.abs(M)), np.max(np.abs(nle)))
        tol = 1e-9 * scale
        if np.max(np.abs(C @ v - c)) > tol:
            fail("cross-check failed: C(q,qd) qd != nle - g (%r vs %r)" % (C @ v, c), 3)
        if np.max(np.abs(M @ a + nle - tau)) > tol:
            fail("cross-check failed: rnea != M qdd + nle", 3)

        idx = [jm.idx_v for jm in self.joints]
        return {
            "tau": self.from_tangent(tau),
            "g": self.from_tangent(g),
            "M": [[float(M[i, j]) for j in idx] for i in idx],
            "c": self.from_tangent(c),
        }


def parse_line(line, n):
    obj = json.loads(line)
    if not isinstance(obj, dict):
        raise ValueError("expected a JSON object")
    out = []
    for key in ("q", "q_dot", "q_ddot"):
        if key not in obj:
            raise ValueError("missing key %r" % key)
        vals = obj[key]
        if not isinstance(vals, list) or len(vals) != n:
            raise ValueError("%r must be a list of %d numbers" % (key, n))
        row = []
        for x in vals:
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise ValueError("%r holds a non-number %r" % (key, x))
            x = float(x)
            if not math.isfinite(x):
                raise ValueError("%r holds a non-finite number" % key)
            row.append(x)
        out.append(row)
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("urdf")
    p.add_argument("base_link")
    p.add_argument("tip_link")
    p.add_argument("--gravity", nargs=3, type=float, required=True,
                   metavar=("GX", "GY", "GZ"))
    p.add_argument("--describe", action="store_true")
    args = p.parse_args(argv)  # argparse exits 2 on bad usage

    ref = Reference(args.urdf, args.base_link, args.tip_link, args.gravity)
    out = sys.stdout
    if args.describe:
        out.write(json.dumps(ref.describe()) + "\n")
        out.flush()
        return 0

    for lineno, line in enumerate(sys.stdin, start=1):
        if not line.strip():
            continue
        try:
            q, qd, qdd = parse_line(line, ref.n)
        except ValueError as e:  # json.JSONDecodeError is a ValueError
            fail("stdin line %d: %s" % (lineno, e), 1)
        out.write(json.dumps(ref.evaluate(q, qd, qdd), allow_nan=False) + "\n")
        out.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
