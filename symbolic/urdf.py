"""URDF import: a serial arm in URDF -> our model (SpaceDyn notation) on a user-supplied
free-flying base (``sc-teleop import-urdf``, and ``[urdf]`` sections of model files).

Parsed with ``xml.etree.ElementTree`` only (no meshes, no ROS). Conventions:

* **URDF frames.** A joint's child link frame is ``T_parent_link * T_origin * Rot(axis, q)``
  with ``T_origin`` from ``<origin xyz rpy>``, URDF rpy being ``R = Rz(yaw) Ry(pitch)
  Rx(roll)``; ``<axis>`` (default ``1 0 0``, normalized here) is in the joint (= child link)
  frame.
* **Bodies.** Fixed joints, and movable joints named with ``freeze`` (held at position 0),
  fold their child link into the parent: masses add, the centroid is mass-weighted, the
  inertia tensors (full 3x3, ``<inertial><origin rpy>`` applied) add with the
  parallel-axis theorem. Each remaining (revolute or continuous) joint starts a body whose
  *primary* link is the joint's child.
* **Our link frame** is the primary link's URDF frame turned by the constant rotation
  ``A`` that maps z onto the joint axis (``A = E`` for axis z; the smallest rotation for
  ``z . axis >= 0``, composed with ``Rx(pi)`` otherwise): ``Rot(axis, q) = A Rz(q) A^T``, so
  our joint i is about the link z axis as symbolic/kinematics.py requires. The body's
  centroid, inertia and child offsets are expressed in that frame.
* ``joint_rpy`` Qi is the exact SpaceDyn decomposition ``Rx(Q1) Ry(Q2) Rz(Q3)`` of the
  rotation of frame i in frame i-1; angles within 1e-12 of a multiple of pi/2 are snapped
  to it (written as "pi/2" etc.), all other numbers are kept to full precision.
* **Base.** The URDF root link (with everything fixed to it) is rigidly attached to the
  satellite: its frame origin at ``mount`` (base frame, relative to the satellite's
  centroid; default: the default model's c0), its axes the base axes. Its mass is folded
  into the base, which moves the base centroid: m0, I0 (then possibly a full 3x3) and c0
  describe the satellite plus root link, c0 measured from the new centroid.
* **End effector**: the origin and axes of the ``tip`` link's frame (default: the leaf of
  the movable tree); ce and Qe relative to the last moving body's centroid and frame.
* **Limits.** Our joint angle is the URDF joint position (``Rot(axis, q) = A Rz(q) A^T``),
  so ``<limit>`` carries over unchanged: a revolute joint's ``velocity`` (if > 0) becomes
  ``rate_limit`` and ``lower``, ``upper`` (if lower < upper) ``angle_range``; a continuous
  joint has no range, only ``rate_limit``; frozen and fixed joints contribute nothing.

Every error is a :class:`symbolic.model.ModelError`, one line naming the file and the
URDF element (``joint[NAME]``, ``link[NAME]``) or the option.
"""

from __future__ import annotations

import hashlib
import json
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .fields import MIN_JOINTS, ModelError, Reader, default_mount

#: Movable joint types we model (both revolute; their <limit> is copied, see the module docstring).
SUPPORTED = ("revolute", "continuous")
KNOWN_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
ANGLE_SNAP = 1e-12
_ENTRY_SNAP = 4.0 * np.finfo(float).eps

CLI_FIELDS = {"tip": "--tip", "freeze": "--freeze", "mount": "--mount"}


# ----------------------------------------------------------------------------- rotations


def _snap_entries(R: np.ndarray) -> np.ndarray:
    """cos(pi/2) = 6e-17 etc. -> exact 0, +-1 (as symbolic/kinematics.py does)."""
    R = np.array(R, dtype=float)
    for target in (0.0, 1.0, -1.0):
        R[np.abs(R - target) < _ENTRY_SNAP] = target
    return R + 0.0                                  # -0.0 -> 0.0


def _rx(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def urdf_rpy(rpy) -> np.ndarray:
    """URDF ``<origin rpy="r p y">``: fixed-axis roll, pitch, yaw, R = Rz(y) Ry(p) Rx(r)."""
    return _snap_entries(_rz(rpy[2]) @ _ry(rpy[1]) @ _rx(rpy[0]))


def spacedyn_rpy_matrix(Q) -> np.ndarray:
    """Our (SpaceDyn) convention: Rx(Q1) Ry(Q2) Rz(Q3)."""
    return _rx(Q[0]) @ _ry(Q[1]) @ _rz(Q[2])


def _snap_angle(t: float) -> float:
    k = round(t / (math.pi / 2))
    if abs(t - k * (math.pi / 2)) <= ANGLE_SNAP:
        if k % 4 == 0:
            return 0.0
        if k % 4 == 2:
            return math.pi
        return math.pi / 2 if k % 4 == 1 else -math.pi / 2
    return t + 0.0


def matrix_to_spacedyn_rpy(R: np.ndarray) -> np.ndarray:
    """Q with Rx(Q1) Ry(Q2) Rz(Q3) = R (a rotation matrix).

    Q2 = atan2(R02, hypot(R00, R01)) and Q1 = atan2(-R12, R22) (any value at gimbal lock);
    Q3 is then read from Ry(Q2)^T Rx(Q1)^T R, which compensates the error of Q1 so the
    product reproduces R to rounding even near Q2 = +-pi/2.
    """
    R = np.asarray(R, dtype=float)
    b = math.atan2(R[0, 2], math.hypot(R[0, 0], R[0, 1]))
    a = math.atan2(-R[1, 2], R[2, 2]) if abs(R[1, 2]) + abs(R[2, 2]) > 0.0 else 0.0
    a, b = _snap_angle(a), _snap_angle(b)
    M = _ry(b).T @ _rx(a).T @ R
    c = _snap_angle(math.atan2(M[1, 0], M[0, 0]))
    return np.array([a, b, c])


def axis_alignment(axis: np.ndarray) -> np.ndarray:
    """A constant rotation A with A e_z = axis (unit): E for +z, the smallest rotation for
    axis . e_z >= 0, else (smallest rotation onto -axis) Rx(pi). Exact for +-x, +-y, +-z."""
    a = np.asarray(axis, dtype=float)

    def smallest(u):                                 # e_z -> u, u_z >= 0 (Rodrigues)
        K = np.array([[0.0, 0.0, u[0]], [0.0, 0.0, u[1]], [-u[0], -u[1], 0.0]])  # S(e_z x u)
        return np.eye(3) + K + (K @ K) / (1.0 + u[2])

    if a[2] >= 0.0:
        return _snap_entries(smallest(a))
    return _snap_entries(smallest(-a) @ np.diag([1.0, -1.0, -1.0]))


def _pa(m: float, d: np.ndarray) -> np.ndarray:
    """Parallel-axis term m (|d|^2 E - d d^T)."""
    return m * (float(d @ d) * np.eye(3) - np.outer(d, d))


# ----------------------------------------------------------------------------- parsing


@dataclass
class _Inertial:
    mass: float
    com: np.ndarray        # centroid in the link frame
    inertia: np.ndarray    # about the centroid, link frame axes


@dataclass
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    R: np.ndarray          # origin rotation (joint frame in parent link frame)
    p: np.ndarray          # origin translation
    axis: np.ndarray
    mimic: str | None
    velocity: float | None = None     # <limit velocity>, rad/s
    lower: float | None = None        # <limit lower upper>, rad
    upper: float | None = None


@dataclass
class _Body:
    primary: str                   # link whose frame (turned by A) is the body frame
    joint: _Joint | None           # the movable joint that carries it (None: root body)
    links: dict = field(default_factory=dict)      # link -> (R, p) in the primary link frame
    children: list = field(default_factory=list)   # movable joints leaving this body


class _Urdf:
    def __init__(self, path: Path, data: bytes):
        self.path = path
        self.rd = Reader(path)
        try:
            root = ET.fromstring(data)
        except ET.ParseError as e:
            raise ModelError(path, "(xml)", f"bad XML: {e}") from None
        if root.tag != "robot":
            raise ModelError(path, "(xml)", f"root element is <{root.tag}>, expected <robot>")
        self.robot = root.get("name") or ""
        self.links: dict[str, _Inertial | None] = {}
        for el in root.findall("link"):
            name = el.get("name")
            if not name:
                raise self.fail("link", "a <link> has no name")
            if name in self.links:
                raise self.fail(f"link[{name}]", "duplicate link name")
            self.links[name] = self._inertial(el, f"link[{name}]")
        if not self.links:
            raise self.fail("robot", "no <link> elements")
        self.joints: dict[str, _Joint] = {}
        for el in root.findall("joint"):
            j = self._joint(el)
            if j.name in self.joints:
                raise self.fail(f"joint[{j.name}]", "duplicate joint name")
            self.joints[j.name] = j

    def fail(self, field_: str, message: str) -> ModelError:
        return ModelError(self.path, field_, message)

    def floats(self, text: str | None, field_: str, n: int, default=None) -> np.ndarray:
        if text is None:
            if default is None:
                raise self.fail(field_, "missing")
            return np.array(default, dtype=float)
        parts = text.split()
        try:
            vals = [float(t) for t in parts]
        except ValueError:
            raise self.fail(field_, f"cannot read {text.strip()[:40]!r} as {n} number(s)") from None
        if len(vals) != n:
            raise self.fail(field_, f"expected {n} number(s), got {len(vals)} in {text.strip()[:40]!r}")
        if not all(math.isfinite(v) for v in vals):
            raise self.fail(field_, f"numbers must be finite, got {text.strip()[:40]!r}")
        return np.array(vals, dtype=float) + 0.0

    def origin(self, el, field_: str) -> tuple[np.ndarray, np.ndarray]:
        o = el.find("origin")
        if o is None:
            return np.eye(3), np.zeros(3)
        xyz = self.floats(o.get("xyz"), f"{field_}.origin.xyz", 3, default=[0.0, 0.0, 0.0])
        rpy = self.floats(o.get("rpy"), f"{field_}.origin.rpy", 3, default=[0.0, 0.0, 0.0])
        return urdf_rpy(rpy), xyz

    def _inertial(self, link, field_: str) -> _Inertial | None:
        el = link.find("inertial")
        if el is None:
            return None
        f = f"{field_}.inertial"
        m_el = el.find("mass")
        if m_el is None:
            raise self.fail(f"{f}.mass", "missing")
        mass = float(self.floats(m_el.get("value"), f"{f}.mass", 1)[0])
        if mass < 0.0:
            raise self.fail(f"{f}.mass", f"must not be negative, got {mass!r}")
        i_el = el.find("inertia")
        if i_el is None:
            raise self.fail(f"{f}.inertia", "missing")
        v = {k: float(self.floats(i_el.get(k), f"{f}.inertia.{k}", 1)[0])
             for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        I = np.array([[v["ixx"], v["ixy"], v["ixz"]],
                      [v["ixy"], v["iyy"], v["iyz"]],
                      [v["ixz"], v["iyz"], v["izz"]]])
        R, p = self.origin(el, f)
        return _Inertial(mass, p, R @ I @ R.T)

    def _joint(self, el) -> _Joint:
        name = el.get("name")
        if not name:
            raise self.fail("joint", "a <joint> has no name")
        f = f"joint[{name}]"
        jtype = el.get("type")
        if jtype is None:
            raise self.fail(f"{f}.type", "missing")
        if jtype not in KNOWN_TYPES:
            raise self.fail(f"{f}.type", f"unknown joint type {jtype!r} (URDF: {', '.join(KNOWN_TYPES)})")
        ends = {}
        for tag in ("parent", "child"):
            e = el.find(tag)
            if e is None or not e.get("link"):
                raise self.fail(f"{f}.{tag}", f"missing <{tag} link=...>")
            if e.get("link") not in self.links:
                raise self.fail(f"{f}.{tag}", f"unknown link {e.get('link')!r}")
            ends[tag] = e.get("link")
        R, p = self.origin(el, f)
        a_el = el.find("axis")
        axis = self.floats(None if a_el is None else a_el.get("xyz"), f"{f}.axis.xyz", 3,
                           default=[1.0, 0.0, 0.0])
        norm = float(np.linalg.norm(axis))
        if jtype in ("revolute", "continuous", "prismatic") and not norm > 0.0:
            raise self.fail(f"{f}.axis.xyz", "the axis must not be zero")
        if norm > 0.0:
            axis = axis / norm
        mimic = el.find("mimic")
        if mimic is not None and not mimic.get("joint"):
            raise self.fail(f"{f}.mimic", "missing joint=...")
        lim = el.find("limit")
        limit = {}
        if lim is not None:
            for key in ("velocity", "lower", "upper"):
                if lim.get(key) is not None:
                    limit[key] = float(self.floats(lim.get(key), f"{f}.limit.{key}", 1)[0])
        return _Joint(name, jtype, ends["parent"], ends["child"], R, p, axis,
                      None if mimic is None else mimic.get("joint"), **limit)


# ----------------------------------------------------------------------------- import


def joint_limits(j: _Joint) -> dict:
    """rate_limit and angle_range of a movable joint from its <limit> (None: not given):
    velocity if > 0; lower, upper if lower < upper and the joint is revolute (a continuous
    joint has no range)."""
    rate = j.velocity if j.velocity is not None and j.velocity > 0.0 else None
    lo, hi = (0.0 if j.lower is None else j.lower), (0.0 if j.upper is None else j.upper)
    rng = (lo, hi) if j.type == "revolute" and lo < hi else None
    return {"rate_limit": rate, "angle_range": rng}



@dataclass
class Imported:
    """An imported arm on its base, in SpaceDyn notation (see the module docstring)."""

    name: str
    robot: str
    urdf_path: Path
    urdf_bytes: bytes
    m0: float
    I0: np.ndarray
    c0: np.ndarray
    links: list            # dicts: mass, inertia, cc_own, cc_next (None last), Qi, rate_limit, angle_range
    ce: np.ndarray
    Qe: np.ndarray
    joint_names: list
    joint_types: list
    joint_axes: list       # URDF axis of each joint (unit), joint frame
    body_links: list       # URDF links of each body: [primary, folded...]
    root_links: list       # URDF links folded into the base
    root: str
    tip: str
    frozen: list
    mount: np.ndarray
    base_mass: float       # the satellite alone
    base_inertia: np.ndarray

    @property
    def urdf_sha256(self) -> str:
        return hashlib.sha256(self.urdf_bytes).hexdigest()

    @property
    def n(self) -> int:
        return len(self.links)

    def doc(self) -> dict:
        """The [base], [[links]], [end_effector] tables as symbolic.model reads them."""
        return {
            "base": {"mass": self.m0, "inertia": self.I0.tolist(), "centroid_to_joint1": self.c0.tolist()},
            "links": [
                {"mass": lk["mass"], "inertia": lk["inertia"].tolist(), "centroid_to_joint": lk["cc_own"].tolist(),
                 "joint_rpy": lk["Qi"].tolist(), "joint_type": "revolute",
                 **({} if lk["cc_next"] is None else {"centroid_to_next_joint": lk["cc_next"].tolist()}),
                 **({} if lk["rate_limit"] is None else {"rate_limit": lk["rate_limit"]}),
                 **({} if lk["angle_range"] is None else {"angle_range": list(lk["angle_range"])})}
                for lk in self.links
            ],
            "end_effector": {"centroid_to_point": self.ce.tolist(), "point_rpy": self.Qe.tolist()},
        }


def import_urdf(
    path: str | Path,
    *,
    base_mass: float,
    base_inertia,
    mount=None,
    tip: str | None = None,
    freeze=(),
    name: str | None = None,
    opt_path: str | Path = "sc-teleop import-urdf",
    opt_fields: dict | None = None,
) -> Imported:
    """Import the arm of URDF ``path`` on a satellite of ``base_mass`` and ``base_inertia``
    (3 diagonal moments or 3x3, about its centroid, base frame). ``opt_path``/``opt_fields``
    name the options in error messages (the CLI's ``--tip``, or a TOML's ``urdf.tip``)."""
    path = Path(path)
    of = {**CLI_FIELDS, **(opt_fields or {})}

    def opt_fail(key: str, message: str) -> ModelError:
        return ModelError(opt_path, of[key], message)

    try:
        data = path.read_bytes()
    except OSError as e:
        raise ModelError(path, "(file)", f"cannot read: {e.strerror or e}") from None
    u = _Urdf(path, data)

    I_sat = np.asarray(base_inertia, dtype=float)
    I_sat = np.diag(I_sat) if I_sat.shape == (3,) else I_sat
    if mount is None:
        mount = default_mount()
    mount = np.array(mount, dtype=float) + 0.0
    freeze = list(freeze)
    for j in freeze:
        if j not in u.joints:
            raise opt_fail("freeze", f"no joint {j!r} in {path.name}")
    frozen = set(freeze)

    # --- the tree
    parent_joint: dict[str, _Joint] = {}
    children: dict[str, list[_Joint]] = {ln: [] for ln in u.links}
    for j in u.joints.values():
        if j.child == j.parent:
            raise u.fail(f"joint[{j.name}]", f"connects link {j.child!r} to itself (cycle)")
        if j.child in parent_joint:
            raise u.fail(f"link[{j.child}]", f"has two parent joints, {parent_joint[j.child].name} and {j.name} "
                                             "(not a tree)")
        parent_joint[j.child] = j
        children[j.parent].append(j)
    roots = [ln for ln in u.links if ln not in parent_joint]
    if not roots:
        raise u.fail("robot", "no root link: the joints form a cycle")
    if len(roots) > 1:
        raise u.fail("robot", f"several root links ({', '.join(roots)}): the URDF must be one tree")
    root = roots[0]
    seen, stack = set(), [root]
    while stack:
        ln = stack.pop()
        seen.add(ln)
        stack.extend(j.child for j in children[ln])
    if len(seen) != len(u.links):
        cyc = sorted(set(u.links) - seen)
        raise u.fail(f"link[{cyc[0]}]", f"on a cycle of joints (links {', '.join(cyc)} are not reachable "
                                        f"from the root {root!r})")

    def movable(j: _Joint) -> bool:
        return j.type != "fixed" and j.name not in frozen

    for j in u.joints.values():         # document order
        if not movable(j):
            continue
        if j.type not in SUPPORTED:
            raise u.fail(f"joint[{j.name}]", f"unsupported joint type {j.type!r} (only revolute and continuous "
                                             f"move; --freeze {j.name} fixes it at position 0)")
        if j.mimic is not None:
            raise u.fail(f"joint[{j.name}]", f"mimic joints are not supported (it follows {j.mimic!r}; "
                                             f"--freeze {j.name} fixes it at position 0)")

    # --- bodies: links joined by fixed (or frozen) joints
    bodies: list[_Body] = []
    body_of: dict[str, int] = {}

    def grow(k: int, link: str, R: np.ndarray, p: np.ndarray) -> None:
        bodies[k].links[link] = (R, p)
        body_of[link] = k
        for j in children[link]:
            Rj, pj = R @ j.R, p + R @ j.p
            if movable(j):
                bodies[k].children.append(j)
            else:
                grow(k, j.child, _snap_entries(Rj), pj)

    pending = [(root, None, -1)]
    parent_body: dict[int, int] = {}
    while pending:
        link, joint, pb = pending.pop(0)
        k = len(bodies)
        bodies.append(_Body(primary=link, joint=joint))
        parent_body[k] = pb
        grow(k, link, np.eye(3), np.zeros(3))
        pending.extend((j.child, j, k) for j in bodies[k].children)

    # --- the chain root -> tip
    if tip is not None:
        if tip not in u.links:
            raise opt_fail("tip", f"no link {tip!r} in {path.name}")
        tip_body = body_of[tip]
    else:
        k = 0
        while len(bodies[k].children) == 1:
            k = body_of[bodies[k].children[0].child]
        if len(bodies[k].children) > 1:
            js = bodies[k].children
            raise u.fail(f"link[{js[0].parent}]", "the arm branches into movable joints "
                         f"{', '.join(j.name for j in js)}: choose the chain with --tip LINK and fix the other "
                         "branches with --freeze JOINT")
        tip_body, tip = k, bodies[k].primary
    chain = [tip_body]
    while parent_body[chain[-1]] >= 0:
        chain.append(parent_body[chain[-1]])
    chain.reverse()
    for pos, k in enumerate(chain):
        nxt = bodies[chain[pos + 1]].joint.name if pos + 1 < len(chain) else None
        off = [j for j in bodies[k].children if j.name != nxt]
        if off:
            names = ", ".join(j.name for j in off)
            if nxt is None:
                raise u.fail(f"link[{off[0].parent}]", f"movable joint(s) {names} lie beyond the tip {tip!r}: "
                             "--freeze them, or choose a --tip further out")
            raise u.fail(f"link[{off[0].parent}]", f"the chain to the tip {tip!r} continues at joint {nxt} but "
                         f"the link also carries movable joint(s) {names}: --freeze them, or choose another --tip")
    n = len(chain) - 1
    if n < MIN_JOINTS:
        raise u.fail("chain", f"{root} -> {tip} has {n} movable joint(s), need at least {MIN_JOINTS} for a 6-D task")

    # --- mass properties of each body, in its primary link frame
    def mass_properties(k: int) -> tuple[float, np.ndarray, np.ndarray]:
        parts = []
        for ln, (R, p) in bodies[k].links.items():
            iner = u.links[ln]
            if iner is not None and iner.mass > 0.0:
                parts.append((iner.mass, p + R @ iner.com, R @ iner.inertia @ R.T))
            elif iner is not None and np.any(iner.inertia != 0.0):
                raise u.fail(f"link[{ln}].inertial.mass", "zero mass with a nonzero inertia")
        M = sum(m for m, _, _ in parts)
        if M == 0.0:
            return 0.0, np.zeros(3), np.zeros((3, 3))
        c = sum(m * x for m, x, _ in parts) / M if len(parts) > 1 else parts[0][1]
        I = sum(Ik + _pa(m, x - c) for m, x, Ik in parts) if len(parts) > 1 else parts[0][2]
        return float(M), c + 0.0, 0.5 * (I + I.T) + 0.0

    rd = Reader(path)
    A = [np.eye(3)] + [axis_alignment(bodies[k].joint.axis) for k in chain[1:]]
    links = []
    for i, k in enumerate(chain[1:], start=1):
        b = bodies[k]
        M, c, I = mass_properties(k)
        if M == 0.0:
            raise u.fail(f"link[{b.primary}].inertial", "missing: a moving link needs mass and inertia (neither it "
                         "nor the links fixed to it have an <inertial> with mass)")
        c_F = A[i].T @ c
        I_F = A[i].T @ I @ A[i]
        I_F = 0.5 * (I_F + I_F.T) + 0.0
        rd.inertia(I_F.tolist(), f"link[{b.primary}].inertial")
        links.append({"mass": M, "inertia": I_F, "cc_own": -c_F + 0.0, "cc_next": None, "c": c_F,
                      **joint_limits(b.joint)})

    def joint_frame(i: int) -> tuple[np.ndarray, np.ndarray]:
        """Joint i (1..n) in body i-1's frame F_{i-1}: rotation of F_i at q = 0, origin."""
        j = bodies[chain[i]].joint
        Rp, pp = bodies[chain[i - 1]].links[j.parent]
        Rj, pj = Rp @ j.R, pp + Rp @ j.p
        return _snap_entries(A[i - 1].T @ Rj @ A[i]), A[i - 1].T @ pj + 0.0

    Qi, d = zip(*(joint_frame(i) for i in range(1, n + 1)), strict=True)
    for i in range(n):
        links[i]["Qi"] = matrix_to_spacedyn_rpy(Qi[i])
        if i + 1 < n:
            links[i]["cc_next"] = d[i + 1] - links[i]["c"] + 0.0

    # --- base: satellite + root body
    M_r, c_r, I_r = mass_properties(0)
    m0 = float(base_mass) + M_r
    x_r = mount + c_r                        # root body centroid, relative to the satellite centroid
    g = (M_r * x_r) / m0 if M_r > 0.0 else np.zeros(3)
    I0 = I_sat + I_r + _pa(float(base_mass), g) + _pa(M_r, x_r - g) if M_r > 0.0 else I_sat.copy()
    I0 = 0.5 * (I0 + I0.T) + 0.0
    rd.inertia(I0.tolist(), "base (satellite + URDF root link)")
    c0 = mount + d[0] - g + 0.0

    # --- end effector
    Rt, pt = bodies[tip_body].links[tip]
    ce = A[n].T @ pt - links[-1]["c"] + 0.0
    Qe = matrix_to_spacedyn_rpy(_snap_entries(A[n].T @ Rt))

    for lk in links:
        del lk["c"]
    return Imported(
        name=name or u.robot or path.stem,
        robot=u.robot,
        urdf_path=path,
        urdf_bytes=data,
        m0=m0,
        I0=I0,
        c0=c0,
        links=links,
        ce=ce,
        Qe=Qe,
        joint_names=[bodies[k].joint.name for k in chain[1:]],
        joint_types=[bodies[k].joint.type for k in chain[1:]],
        joint_axes=[bodies[k].joint.axis for k in chain[1:]],
        body_links=[list(bodies[k].links) for k in chain[1:]],
        root_links=list(bodies[0].links),
        root=root,
        tip=tip,
        frozen=freeze,
        mount=mount,
        base_mass=float(base_mass),
        base_inertia=I_sat,
    )


# ----------------------------------------------------------------------------- TOML


def _num(x: float) -> str:
    x = float(x) + 0.0
    return repr(x)


def _angle(x: float) -> str:
    for text, value in (("pi/2", math.pi / 2), ("-pi/2", -math.pi / 2), ("pi", math.pi), ("-pi", -math.pi)):
        if x == value:
            return f'"{text}"'
    return _num(x)


def _vec(v, angle: bool = False) -> str:
    f = _angle if angle else _num
    return "[" + ", ".join(f(x) for x in v) + "]"


def _inertia(I: np.ndarray) -> str:
    if np.count_nonzero(I - np.diag(np.diag(I))) == 0:
        return _vec(np.diag(I))
    return "[\n" + "".join(f"  {_vec(row)},\n" for row in I) + "]"


def _axis_text(a) -> str:
    return "[" + ", ".join(f"{x:g}" for x in a) + "]"


def to_toml(imp: Imported, command: str) -> str:
    """The model file text (layout of models/rrc7.toml), deterministic."""
    src = imp.urdf_path.name
    L = []
    L.append(f"# sc-teleop robot model written by `sc-teleop import-urdf` from the URDF {src}.")
    L.append("# Do not edit by hand: re-run the command under [provenance] (models/urdf/README.md).")
    L.append("#")
    L.append(f"# URDF robot {imp.robot!r}, sha256 {imp.urdf_sha256}.")
    L.append(f"# Chain: {imp.root} -> " + " -> ".join(f"({j}) {b[0]}" for j, b in zip(imp.joint_names, imp.body_links, strict=True))
             + f"; end-effector point: origin of link {imp.tip}.")
    if imp.frozen:
        L.append(f"# Frozen at position 0 (folded like fixed joints): {', '.join(imp.frozen)}.")
    L.append("# Base: the satellite given on the command line plus the URDF root link"
             f" ({', '.join(imp.root_links)}),")
    L.append(f"# whose frame sits at {_vec(imp.mount)} m from the satellite centroid, axes along the base axes.")
    L.append("# Link i's frame is the URDF frame of its moving link turned so that z is the joint axis;")
    L.append("# Qi = [roll, pitch, yaw] with R = Rx(Q1) Ry(Q2) Rz(Q3) (SpaceDyn), not URDF's Rz Ry Rx.")
    L.append("# SI units, radians; angles may be written as numbers or as strings \"pi\", \"-pi/2\".")
    L.append("")
    L.append("[model]")
    L.append(f"name = {_toml_string(imp.name)}")
    desc = (f"{imp.robot or imp.name} ({imp.n} joints) from URDF {src} on a {imp.base_mass:g} kg free-flying base "
            f"(sc-teleop import-urdf)")
    L.append(f"description = {_toml_string(desc)}")
    L.append("")
    L.append("[provenance]")
    L.append(f"source = {_toml_string('URDF ' + src)}")
    L.append(f'source_sha256 = "{imp.urdf_sha256}"')
    L.append(f"command = {_toml_string(command)}")
    L.append("")
    L.append("[base]")
    root_mass = imp.m0 - imp.base_mass
    L.append(f"mass = {_num(imp.m0)}" + f"  # m0 [kg] = satellite {imp.base_mass:g} + root link(s) {root_mass:.12g}")
    L.append(f"inertia = {_inertia(imp.I0)}" + ("  # I0 [kg m^2] about the base centroid, base frame"
                                                if "\n" not in _inertia(imp.I0) else ""))
    L.append(f"centroid_to_joint1 = {_vec(imp.c0)}  # c0 [m], base frame")
    L.append("")
    L.append("# One [[links]] table per moving URDF link (with the links fixed to it), base to tip; fields as in")
    L.append("# models/rrc7.toml: mass, inertia about the centroid (link frame), centroid_to_joint cc(:,i,i),")
    L.append("# centroid_to_next_joint cc(:,i,i+1), joint_rpy Qi, joint_type; rate_limit and angle_range from the")
    L.append("# URDF <limit> (the joint angle is the URDF joint position).")
    for i, lk in enumerate(imp.links):
        L.append("")
        folded = imp.body_links[i][1:]
        L.append(f"# link {i + 1}: URDF joint {imp.joint_names[i]} ({imp.joint_types[i]}, axis "
                 f"{_axis_text(imp.joint_axes[i])}) -> link {imp.body_links[i][0]}"
                 + (f" + fixed {', '.join(folded)}" if folded else ""))
        L.append("[[links]]")
        L.append(f"mass = {_num(lk['mass'])}")
        L.append(f"inertia = {_inertia(lk['inertia'])}")
        L.append(f"centroid_to_joint = {_vec(lk['cc_own'])}")
        if lk["cc_next"] is not None:
            L.append(f"centroid_to_next_joint = {_vec(lk['cc_next'])}")
        L.append(f"joint_rpy = {_vec(lk['Qi'], angle=True)}")
        L.append('joint_type = "revolute"')
        if lk["rate_limit"] is not None:
            L.append(f"rate_limit = {_num(lk['rate_limit'])}  # phidot_max [rad/s]: URDF <limit velocity>")
        if lk["angle_range"] is not None:
            L.append(f"angle_range = {_vec(lk['angle_range'])}  # [phi_min, phi_max] [rad]: URDF <limit lower upper>")
    L.append("")
    L.append("[end_effector]")
    L.append(f"centroid_to_point = {_vec(imp.ce)}  # ce [m]: origin of link {imp.tip}, link-n frame")
    L.append(f"point_rpy = {_vec(imp.Qe, angle=True)}  # Qe [rad]: axes of link {imp.tip} in link n")
    return "\n".join(L) + "\n"


def _toml_string(s: str) -> str:
    """A TOML basic string (JSON's escapes are valid TOML)."""
    return json.dumps(s, ensure_ascii=False)
