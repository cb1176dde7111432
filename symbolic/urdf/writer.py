"""The imported arm as model-file text (the layout of models/rrc7.toml): deterministic,
with comments naming each link's URDF joint and links and the angles that are multiples of
pi/2 written as "pi/2" (a TOML library writes neither comments nor such strings)."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable

import numpy as np

from .importer import Imported


def _num(x: float) -> str:
    x = float(x) + 0.0
    return repr(x)


def _angle(x: float) -> str:
    for text, value in (("pi/2", math.pi / 2), ("-pi/2", -math.pi / 2), ("pi", math.pi), ("-pi", -math.pi)):
        if x == value:
            return f'"{text}"'
    return _num(x)


def _vec(v: Iterable[float], angle: bool = False) -> str:
    f = _angle if angle else _num
    return "[" + ", ".join(f(x) for x in v) + "]"


def _inertia(I: np.ndarray) -> str:
    if np.count_nonzero(I - np.diag(np.diag(I))) == 0:
        return _vec(np.diag(I))
    return "[\n" + "".join(f"  {_vec(row)},\n" for row in I) + "]"


def _axis_text(a: Iterable[float]) -> str:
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
    L.append("# centroid_to_next_joint cc(:,i,i+1), joint_rpy Qi, joint_type; rate_limit, effort_limit and angle_range")
    L.append("# from the URDF <limit> (the joint angle is the URDF joint position).")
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
        if lk["effort_limit"] is not None:
            L.append(f"effort_limit = {_num(lk['effort_limit'])}  # tau_max [N m]: URDF <limit effort>")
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
