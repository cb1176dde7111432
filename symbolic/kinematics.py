"""Forward kinematics of the free-flying chain (symbolic/MATH.md section 1, SpaceDyn ``calc_pos``).

Everything is first computed in the **base frame** with the base centroid at the origin
(r_0 = 0, R_0 = E); the attitude enters only through one rotation at the end. This is
exact because a free-flying robot's configuration-dependent geometry is rigidly carried
by the base: for a body k, r_k - r_0 = R_0 (r_k - r_0)|_{R_0=E} and R_k = R_0 R_k|_{R_0=E}.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, cast

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from .model import Model
from .rotations import rpy, snap
from .trig import sincos_sx


def _sx(x: object) -> ca.SX:
    """x as the SX it is (CasADi's stubs type some results as Any or a union)."""
    return cast(ca.SX, x)


def skew(v: Any) -> ca.SX:
    """S(v): S(v) w = v x w."""
    return _sx(ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    ))


def quat_to_R(quat: Any) -> ca.SX:
    """R_0 from the unit quaternion quat = [w, x, y, z] (base -> inertial, active)."""
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    return _sx(ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    ))


def _rz_sym(c: ca.SX, s: ca.SX) -> ca.SX:
    """Rz(phi) from c = cos(phi), s = sin(phi)."""
    return _sx(ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1)))


def joint_trig(phi: ca.SX, trig: str) -> tuple[list[ca.SX], list[ca.SX]]:
    """(cos phi_i, sin phi_i) for every joint: ``trig`` = "sx", the arithmetic of
    symbolic/trig.py (what the double-precision C evaluates, bit for bit), or "libm",
    CasADi's cos and sin (cos, sin or cosf, sinf in C emitted from the graph)."""
    n = phi.shape[0]
    if trig == "libm":
        return [ca.cos(phi[i]) for i in range(n)], [ca.sin(phi[i]) for i in range(n)]
    if trig == "sx":
        sc = [sincos_sx(phi[i]) for i in range(n)]
        return [c for _, c in sc], [s for s, _ in sc]
    raise ValueError(f"trig must be 'sx' or 'libm', got {trig!r}")


@dataclass
class Chain:
    """Base-frame kinematics of one configuration (r_0 = 0, R_0 = E).

    R[i], r[i]: attitude and centroid of body i (i = 0 is the base); p[i], z[i]: position
    and axis of joint i+1 (0-based list index i for joint i+1); p_e, R_e: end effector.
    """

    R: list[ca.SX]
    r: list[ca.SX]
    p: list[ca.SX]
    z: list[ca.SX]
    p_e: ca.SX
    R_e: ca.SX
    e: list[ca.SX] = field(default_factory=list)   # e[j] = p_e - p_j, accumulated from the tip (tip_vectors)
    d: list[ca.SX] = field(default_factory=list)   # d[i] = r_{i+1} - p_e, link centroid relative to the end effector


def chain(model: Model, cos_phi: list[ca.SX], sin_phi: list[ca.SX]) -> Chain:
    """Recursive kinematics, symbolic/MATH.md section 1:
    R_i = R_{i-1} Rx(Qi_1) Ry(Qi_2) Rz(Qi_3 + phi_i), p_1 = c0, r_i = p_i - R_i cc(:,i,i),
    p_{i+1} = r_i + R_i cc(:,i,i+1), p_e = r_n + R_n ce, z_i = R_i e_z,
    from cos_phi[i] = cos(phi_i), sin_phi[i] = sin(phi_i) (joint_trig, or symbols).
    """
    R_prev = ca.SX.eye(3)
    R, r, p, z = [R_prev], [ca.SX.zeros(3, 1)], [], []
    p_i = ca.SX(model.c0.reshape(3, 1))
    for i, link in enumerate(model.links):
        C = ca.SX(snap(rpy(link.Qi)))
        R_i = ca.mtimes(ca.mtimes(R_prev, C), _rz_sym(cos_phi[i], sin_phi[i]))
        r_i = p_i - ca.mtimes(R_i, ca.SX(link.cc_own.reshape(3, 1)))
        R.append(R_i)
        r.append(r_i)
        p.append(p_i)
        z.append(R_i[:, 2])
        if link.cc_next is not None:
            p_i = r_i + ca.mtimes(R_i, ca.SX(link.cc_next.reshape(3, 1)))
        R_prev = R_i
    p_e = r[-1] + ca.mtimes(R[-1], ca.SX(model.ce.reshape(3, 1)))
    R_e = ca.mtimes(R[-1], ca.SX(snap(rpy(model.Qe))))
    e, d = tip_vectors(model, R)
    return Chain(R=R, r=r, p=p, z=z, p_e=p_e, R_e=R_e, e=e, d=d)


def tip_vectors(model: Model, R: list[ca.SX]) -> tuple[list[ca.SX], list[ca.SX]]:
    """Positions relative to the end effector, from the tip over the constant link vectors
    l_i = cc(:,i,i+1) - cc(:,i,i) (ce - cc(:,n,n) for the last):
        e_n = R_n l_n,  e_j = e_{j+1} + R_j l_j      (e_j = p_e - p_j),
        d_i = -e_i - R_i cc(:,i,i)                    (d_i = r_i - p_e).
    The same vectors as differences of the base-centroid positions of ``chain``, without
    forming positions 2 m from the base centroid that would cancel (symbolic/MATH.md section 1);
    the laws are built from these alone (momentum._about_centroid, jacobian)."""
    n = model.n
    ell = [(lk.cc_next if lk.cc_next is not None else model.ce) - lk.cc_own for lk in model.links]
    e: list[ca.SX] = [ca.mtimes(R[n], _const_col(ell[n - 1]))]      # built from the tip, then reversed
    for j in range(n - 2, -1, -1):
        e.append(e[-1] + ca.mtimes(R[j + 1], _const_col(ell[j])))
    e.reverse()
    d = [-e[i] - ca.mtimes(R[i + 1], _const_col(model.links[i].cc_own)) for i in range(n)]
    return e, d


def _const_col(v: ArrayLike) -> ca.SX:
    return ca.SX(np.asarray(v, dtype=float).reshape(3, 1))


def point_jacobians(ch: Chain, body: int, point: ca.SX) -> tuple[ca.SX, ca.SX]:
    """J_T, J_R (3 x n) of a point fixed on link ``body`` (1..n), base held fixed:
    column j <= body is z_j x (point - p_j), resp. z_j; zero beyond (symbolic/MATH.md section 2)."""
    n = len(ch.p)
    JT, JR = [], []
    for j in range(n):
        if j < body:
            JT.append(ca.cross(ch.z[j], point - ch.p[j]))
            JR.append(ch.z[j])
        else:
            JT.append(ca.SX.zeros(3, 1))
            JR.append(ca.SX.zeros(3, 1))
    return ca.horzcat(*JT), ca.horzcat(*JR)
