"""Physics of the symbolic equations: zero momentum body by body, the generalized
Jacobian against the motion it predicts, and attitude invariance (symbolic/MATH.md sections 2-3)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import evaluate, unit_screws


def quat_mul(a, b):
    """Hamilton product a (x) b, [w, x, y, z]."""
    aw, ax, ay, az = a[0], a[1], a[2], a[3]
    bw, bx, by, bz = b[0], b[1], b[2], b[3]
    return ca.vertcat(
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


@pytest.fixture(scope="module")
def body_velocity_fn(builder, model):
    """AD of the body poses along q(t) = exp(t w0) q, phi(t) = phi + t phidot, r_0(t) = t v0:
    returns each body's linear and angular velocity at t = 0, independent of H_b, H_bphi."""
    n = model.n
    t = ca.SX.sym("t")
    q, phi, phidot = ca.SX.sym("q", 4), ca.SX.sym("phi", n), ca.SX.sym("phidot", n)
    v0, w0 = ca.SX.sym("v0", 3), ca.SX.sym("w0", 3)
    # exp of a pure rotation, to second order in t is enough for a derivative at t = 0
    dq = ca.vertcat(1 - ca.dot(w0, w0) * t * t / 8, 0.5 * t * w0)
    poses = builder.body_poses()
    r, R = poses(quat_mul(dq, q), phi + t * phidot)
    r = r + ca.repmat(t * v0, 1, n + 1)
    v = ca.jacobian(ca.vec(r), t)
    Rdot = ca.jacobian(ca.vec(R), t)
    return ca.Function("bodyvel", [q, phi, phidot, v0, w0, t], [r, R, v, Rdot])


def test_zero_momentum_summed_body_by_body(functions, model, body_velocity_fn, random_configs):
    quats, phis = random_configs
    rng = np.random.default_rng(11)
    masses = [model.m0] + [link.mass for link in model.links]
    inertias = [model.I0] + [link.inertia for link in model.links]
    worst = 0.0
    for q, p in zip(quats[:100], phis[:100], strict=True):
        phidot = rng.standard_normal(model.n)
        mom = evaluate(functions["momentum"], [q, p])
        vw = -np.linalg.solve(mom["H_b"], mom["H_bphi"] @ phidot)     # eq. (1) with [P; L] = 0
        r, R, v, Rdot = (np.array(x) for x in body_velocity_fn(q, p, phidot, vw[:3], vw[3:], 0.0))
        v = v.reshape(model.n + 1, 3)
        R = R.reshape(3, 3 * (model.n + 1), order="F")
        Rdot = Rdot.reshape(3, 3 * (model.n + 1), order="F")
        P, L, scale = np.zeros(3), np.zeros(3), 0.0
        for k in range(model.n + 1):
            Rk, Rdk = R[:, 3 * k:3 * k + 3], Rdot[:, 3 * k:3 * k + 3]
            W = Rdk @ Rk.T
            omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
            Ik = Rk @ inertias[k] @ Rk.T
            P += masses[k] * v[k]
            L += Ik @ omega + np.cross(r[:, k], masses[k] * v[k])
            scale += masses[k] * np.linalg.norm(v[k]) * (1 + np.linalg.norm(r[:, k])) + np.linalg.norm(Ik @ omega)
        worst = max(worst, np.abs(np.r_[P, L]).max() / scale)
    assert worst <= 1e-10, worst


def test_law_w0_satisfies_zero_angular_momentum(functions, random_configs):
    quats, phis = random_configs
    S = unit_screws(np.random.default_rng(12), 50)
    for q, p, s in zip(quats[:50], phis[:50], S, strict=True):
        mom = evaluate(functions["momentum"], [q, p])
        for law in ("pinv", "sc_pinv", "sc_nullspace", "dls"):
            out = evaluate(functions[law], [q, p, s, 3.0, 0.05])
            resid = mom["Ht_w"] @ out["w0"].ravel() + mom["Ht_wphi"] @ out["phidot"].ravel()
            scale = np.abs(mom["Ht_wphi"]).max() * np.abs(out["phidot"]).max()
            assert np.abs(resid).max() <= 1e-12 * scale


def _rk4_zero_momentum(functions, q, p, s, dt, steps):
    """Integrate phidot = sc_pinv, q' = 1/2 [0; w0] (x) q (w0 inertial). Returns arrays."""
    law = functions["sc_pinv"]

    def f(x):
        out = law(x[:4], x[4:], s, 3.0, 0.0)
        phidot, w0 = np.array(out[0]).ravel(), np.array(out[1]).ravel()
        qd = 0.5 * np.array(quat_mul(np.r_[0.0, w0], x[:4])).ravel()
        return np.r_[qd, phidot]

    xs = [np.r_[q, p]]
    for _ in range(steps):
        x = xs[-1]
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        xs.append(x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    return np.array(xs)


def test_generalized_jacobian_predicts_end_effector_motion(functions, random_configs):
    """J phidot == finite-difference end-effector twist along an integrated zero-momentum
    motion; the base position follows from the fixed system centroid (r_0 = -r_0g)."""
    quats, phis = random_configs
    S = unit_screws(np.random.default_rng(13), 10)
    kin, gj = functions["kinematics"], functions["gjacobian"]
    h = 1e-4
    for q, p, s in zip(quats[:10], phis[:10], S, strict=True):
        xs = _rk4_zero_momentum(functions, q, p, s, h, 40)
        pos, rot = [], []
        for x in xs:
            p_e, R_e, r_0g = (np.array(v) for v in kin(x[:4] / np.linalg.norm(x[:4]), x[4:]))
            pos.append(p_e.ravel() - r_0g.ravel())
            rot.append(R_e)
        k = 20
        x = xs[k]
        v_fd = (pos[k + 1] - pos[k - 1]) / (2 * h)
        W = (rot[k + 1] - rot[k - 1]) / (2 * h) @ rot[k].T
        w_fd = np.array([W[2, 1], W[0, 2], W[1, 0]])
        phidot = np.array(functions["sc_pinv"](x[:4], x[4:], s, 3.0, 0.0)[0]).ravel()
        twist = np.array(gj(x[:4], x[4:])).dot(phidot)
        err = np.abs(twist - np.r_[v_fd, w_fd]).max() / np.abs(twist).max()
        assert err <= 1e-6, err


def test_det_and_cTc_do_not_depend_on_base_attitude(functions, random_configs):
    quats, phis = random_configs
    cf = functions["closed_forms"]
    for p in phis[:50]:
        vals = np.array([[float(cf(q, p)[0]), float(cf(q, p)[4])] for q in quats[:8]])
        spread = (vals.max(axis=0) - vals.min(axis=0)) / np.abs(vals).max(axis=0)
        assert spread.max() <= 1e-12, spread
