"""Cross-check of the symbolic momentum, generalized Jacobian, kinematics and joint points against
Pinocchio (an independent rigid-body library), symbolic/MATH.md sections 1-3.

Run for every shipped model (models/*.toml; the URDF-based ones are also checked against
Pinocchio's own URDF parser in tests/test_urdf.py). The robot is rebuilt as a Pinocchio
model directly from the parsed :class:`Model`
(``pinocchio_model``), not from our kinematics code:

* root joint ``JointModelFreeFlyer`` at the universe origin; its frame is the base
  centroid frame (origin r_0, attitude R_0) and carries the base inertia (m0, I0, centroid
  at the joint origin);
* link i: a ``JointModelRZ`` placed in the parent joint frame at translation c0 (i = 1) or
  cc_next_{i-1} - cc_own_{i-1} (i > 1), rotation Rx(Qi_1) Ry(Qi_2) Rz(Qi_3). Joint i's
  frame therefore has origin p_i and, after rotating by phi_i about its z, attitude
  R_i = R_{i-1} Rx Ry Rz(Qi_3 + phi_i); the link inertia (m_i, I_i about the centroid,
  link frame) sits at the centroid offset -cc_own_i (r_i = p_i - R_i cc_own_i);
* an operational frame "end_effector" on joint n at translation ce - cc_own_n, rotation
  Rx(Qe_1) Ry(Qe_2) Rz(Qe_3) (p_e = r_n + R_n ce, R_e = R_n rpy(Qe)); the joint points
  p_j of joint_positions are the origins of Pinocchio's joint frames 2..n+1 (oMi).

Pinocchio's rpyToMatrix is Rz Ry Rx (a different convention), so rotations are built here.

Coordinate conversions (R0 = base attitude, D = blockdiag(R0, R0), S(.) the skew matrix,
r_0g = system centroid minus base centroid, world frame):

* Pinocchio's configuration is q = [r_0; x, y, z, w; phi] (quaternion xyzw; ours is
  wxyz) with r_0 = 0.  Its velocity is v = [v_l; w_l; phidot] with the free-flyer twist
  in the LOCAL base frame: v_l = R0^T v0 (velocity of the joint origin = base centroid),
  w_l = R0^T w0.  Hence  v = blockdiag(D^T, E_n) [v0; w0; phidot].
* ``computeCentroidalMap`` gives Ag = [Ag_b | Ag_phi] with [P; L_g] = Ag v, world frame,
  L_g about the system centroid.  Our momentum is about the base centroid:
  L_0 = L_g + r_0g x P, i.e. [P; L_0] = T [P; L_g] with T = [E 0; S(r_0g) E].  So

      H_b = T Ag_b D^T,        H_bphi = T Ag_phi.

  Also, with Ag in [v0; w0] coordinates, Ag_b D^T = [M E, -M S(r_0g); 0, Ht_w] and
  Ag_phi = [H_vphi; Ht_wphi] (L_g does not depend on v0 because sum m_k r_gk = 0), which
  checks eq. (2) as well.
* ``getFrameJacobian(..., LOCAL_WORLD_ALIGNED)`` of the end-effector frame gives
  Jf = [Jf_b | Jf_phi]: the world-frame velocity of the frame origin p_e and the angular
  velocity of link n.  Jf_phi is J_m (the arm columns do not depend on whether the base
  moves).  In [v0; w0] coordinates the base block is J_b = Jf_b D^T, which must equal
  [E, -S(p_e - r_0); 0, E].  Then

      J = J_m - J_b H_b^{-1} H_bphi          (all from Pinocchio's quantities).

All comparisons are relative and normwise per matrix (Frobenius norm), tolerance 1e-10,
at N_CONFIGS random configurations (uniform random unit quaternion, phi ~ U[-pi, pi],
fixed seed).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from conftest import require

require("pinocchio")
import pinocchio as pin  # noqa: E402

from sc_teleop.symbolic import load_model  # noqa: E402
from sc_teleop.symbolic.functions import Builder  # noqa: E402

N_CONFIGS = 120
SEED = 20240611
RTOL = 1e-10


# --------------------------------------------------------------------------- helpers


def _rx(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rpy(Q) -> np.ndarray:
    """SpaceDyn roll-pitch-yaw, active: Rx(Q1) Ry(Q2) Rz(Q3)."""
    return _rx(Q[0]) @ _ry(Q[1]) @ _rz(Q[2])


def _skew(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _blockdiag(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    out = np.zeros((A.shape[0] + B.shape[0], A.shape[1] + B.shape[1]))
    out[: A.shape[0], : A.shape[1]] = A
    out[A.shape[0]:, A.shape[1]:] = B
    return out


def _relerr(ours: np.ndarray, ref: np.ndarray) -> float:
    """Normwise relative error ||ours - ref||_F / ||ref||_F (absolute if ref = 0)."""
    scale = np.linalg.norm(ref)
    return float(np.linalg.norm(ours - ref) / (scale if scale > 0.0 else 1.0))


def pinocchio_model(model) -> tuple[object, int]:
    """The robot of ``model`` (a parsed :class:`symbolic.model.Model`) as a Pinocchio model.

    Returns ``(pmodel, ee_frame_id)``.  Joint 1 of Pinocchio is the free flyer (base
    centroid frame, base inertia); joints 2..n+1 are the arm joints (RZ); frame
    ``ee_frame_id`` is the end-effector point with attitude R_n rpy(Qe).  See the module
    docstring for the placements.
    """
    pm = pin.Model()
    pm.name = f"{model.name}_pinocchio"
    parent = pm.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    pm.appendBodyToJoint(parent, pin.Inertia(model.m0, np.zeros(3), np.array(model.I0)), pin.SE3.Identity())
    offset = np.array(model.c0, dtype=float)       # next joint origin in the parent joint frame
    for i, link in enumerate(model.links, start=1):
        placement = pin.SE3(_rpy(link.Qi), offset)
        jid = pm.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i}")
        pm.appendBodyToJoint(
            jid, pin.Inertia(link.mass, -np.array(link.cc_own), np.array(link.inertia)), pin.SE3.Identity()
        )
        if link.cc_next is not None:
            offset = np.array(link.cc_next) - np.array(link.cc_own)
        parent = jid
    ee_placement = pin.SE3(_rpy(model.Qe), np.array(model.ce) - np.array(model.links[-1].cc_own))
    fid = pm.addFrame(pin.Frame("end_effector", parent, ee_placement, pin.FrameType.OP_FRAME))
    return pm, fid


def _random_configs(n: int, count: int = N_CONFIGS, seed: int = SEED):
    rng = np.random.default_rng(seed)
    quats = rng.normal(size=(count, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)   # uniform on S^3
    phis = rng.uniform(-np.pi, np.pi, size=(count, n))
    return list(zip(quats, phis, strict=True))


def _pin_q(quat_wxyz: np.ndarray, phi: np.ndarray) -> np.ndarray:
    w, x, y, z = quat_wxyz
    return np.concatenate([np.zeros(3), [x, y, z, w], phi])


def _pinocchio_quantities(pm, pd, fid: int, quat: np.ndarray, phi: np.ndarray) -> dict:
    """Everything Pinocchio says about one configuration, converted to our coordinates."""
    q = _pin_q(quat, phi)
    pin.forwardKinematics(pm, pd, q)
    pin.updateFramePlacements(pm, pd)
    pin.computeJointJacobians(pm, pd, q)
    com = pin.centerOfMass(pm, pd, q).copy()
    Ag = pin.computeCentroidalMap(pm, pd, q).copy()
    Jf = pin.getFrameJacobian(pm, pd, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).copy()
    R0 = pd.oMi[1].rotation.copy()
    r0 = pd.oMi[1].translation.copy()
    D = _blockdiag(R0, R0)
    r_0g = com - r0
    T = np.eye(6)
    T[3:, :3] = _skew(r_0g)
    Ag_b = Ag[:, :6] @ D.T                 # [P; L_g] per [v0; w0]
    Ag_phi = Ag[:, 6:]
    H_b = T @ Ag_b
    H_bphi = T @ Ag_phi
    J_b = Jf[:, :6] @ D.T                  # end-effector twist per [v0; w0]
    J_m = Jf[:, 6:]
    J = J_m - J_b @ np.linalg.solve(H_b, H_bphi)
    oMf = pd.oMf[fid]
    return {
        "R0": R0,
        "r0": r0,
        "r_0g": r_0g,
        "Ag_b": Ag_b,
        "Ag_phi": Ag_phi,
        "H_b": H_b,
        "H_bphi": H_bphi,
        "J_b": J_b,
        "J_m": J_m,
        "J": J,
        "p_e": oMf.translation - r0,
        "R_e": oMf.rotation.copy(),
        "p_j": np.column_stack([pd.oMi[j].translation - r0 for j in range(2, pm.njoints)]),
    }


# --------------------------------------------------------------------------- fixtures


#: every shipped model (the URDF-based ones are also checked against Pinocchio's own URDF
#: parser in tests/test_urdf.py)
SHIPPED = sorted((Path(__file__).resolve().parent.parent / "models").glob("*.toml"))


@pytest.fixture(scope="module", params=SHIPPED, ids=[p.stem for p in SHIPPED])
def setup(request):
    model = load_model(request.param)
    b = Builder(model)
    funcs = {"momentum": b.momentum(), "gjacobian": b.gjacobian(), "kinematics": b.kinematics(),
             "joint_positions": b.joint_positions()}
    pm, fid = pinocchio_model(model)
    pd = pm.createData()
    rows = []
    for quat, phi in _random_configs(model.n):
        ref = _pinocchio_quantities(pm, pd, fid, quat, phi)
        H_b, H_bphi, Ht_w, Ht_wphi = (np.array(x) for x in funcs["momentum"](quat, phi))
        J = np.array(funcs["gjacobian"](quat, phi))
        p_e, R_e, r_0g = (np.array(x) for x in funcs["kinematics"](quat, phi))
        ours = {
            "H_b": H_b, "H_bphi": H_bphi, "Ht_w": Ht_w, "Ht_wphi": Ht_wphi,
            "J": J, "p_e": p_e.ravel(), "R_e": R_e, "r_0g": r_0g.ravel(),
            "p_j": np.array(funcs["joint_positions"](quat, phi)),
        }
        rows.append((quat, phi, ours, ref))
    return model, pm, fid, rows


def _max_err(rows, key_ours, get_ref):
    return max(_relerr(ours[key_ours], get_ref(ref)) for _, _, ours, ref in rows)


# --------------------------------------------------------------------------- tests


def test_pinocchio_model_matches_parsed_model(setup):
    model, pm, fid, _ = setup
    assert pm.nq == 7 + model.n and pm.nv == 6 + model.n
    masses = [pm.inertias[j].mass for j in range(1, pm.njoints)]
    assert masses == pytest.approx([model.m0] + [lk.mass for lk in model.links], rel=1e-15)
    assert pin.computeTotalMass(pm) == pytest.approx(model.total_mass, rel=1e-14)


def test_base_attitude_matches_quaternion(setup):
    """Pinocchio's base placement from the xyzw quaternion reproduces ours (via R_e)."""
    _, _, _, rows = setup
    for quat, _, _, ref in rows:
        w, x, y, z = quat
        R0 = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ])
        assert _relerr(ref["R0"], R0) < RTOL
        assert np.linalg.norm(ref["r0"]) == 0.0


def test_end_effector_pose_matches_pinocchio_frame_placement(setup):
    _, _, _, rows = setup
    err_p = _max_err(rows, "p_e", lambda r: r["p_e"])
    err_R = _max_err(rows, "R_e", lambda r: r["R_e"])
    assert err_p < RTOL, f"p_e max rel err {err_p:.3e}"
    assert err_R < RTOL, f"R_e max rel err {err_R:.3e}"


def test_joint_points_match_pinocchio_joint_placements(setup):
    """joint_positions' p_j (3 x n) are the origins of Pinocchio's arm joint frames."""
    _, _, _, rows = setup
    assert rows[0][2]["p_j"].shape == rows[0][3]["p_j"].shape
    err = _max_err(rows, "p_j", lambda r: r["p_j"])
    assert err < RTOL, f"p_j max rel err {err:.3e}"


def test_system_centroid_matches_pinocchio_center_of_mass(setup):
    _, _, _, rows = setup
    err = _max_err(rows, "r_0g", lambda r: r["r_0g"])
    assert err < RTOL, f"r_0g max rel err {err:.3e}"


def test_momentum_matches_pinocchio_centroidal_map(setup):
    """H_b = T Ag_b D^T and H_bphi = T Ag_phi (eq. 1, momentum about the base centroid)."""
    _, _, _, rows = setup
    err_b = _max_err(rows, "H_b", lambda r: r["H_b"])
    err_phi = _max_err(rows, "H_bphi", lambda r: r["H_bphi"])
    assert err_b < RTOL, f"H_b max rel err {err_b:.3e}"
    assert err_phi < RTOL, f"H_bphi max rel err {err_phi:.3e}"


def test_centroidal_momentum_matches_pinocchio_centroidal_map(setup):
    """Eq. (2): rows L_g of Ag in [v0; w0] coordinates are [0, Ht_w] and Ht_wphi."""
    _, _, _, rows = setup
    err_w = _max_err(rows, "Ht_w", lambda r: r["Ag_b"][3:, 3:])
    err_wphi = _max_err(rows, "Ht_wphi", lambda r: r["Ag_phi"][3:, :])
    assert err_w < RTOL, f"Ht_w max rel err {err_w:.3e}"
    assert err_wphi < RTOL, f"Ht_wphi max rel err {err_wphi:.3e}"
    for _, _, ours, ref in rows:
        # L_g does not depend on v0; P = M v0 - M S(r_0g) w0 + H_vphi phidot.
        assert np.linalg.norm(ref["Ag_b"][3:, :3]) <= RTOL * np.linalg.norm(ours["Ht_w"])


def test_base_jacobian_block_matches_pinocchio(setup):
    """Jf_b D^T = J_b = [E, -S(p_e - r_0); 0, E] (symbolic/MATH.md section 3)."""
    _, _, _, rows = setup
    for _, _, ours, ref in rows:
        J_b = np.eye(6)
        J_b[:3, 3:] = -_skew(ours["p_e"])
        assert _relerr(ref["J_b"], J_b) < RTOL


def test_generalized_jacobian_matches_pinocchio(setup):
    """J = J_m - J_b H_b^{-1} H_bphi, every factor from Pinocchio."""
    _, _, _, rows = setup
    err = _max_err(rows, "J", lambda r: r["J"])
    assert err < RTOL, f"J max rel err {err:.3e}"


# --------------------------------------------------------------------------- generic model


def _randomized_model(model, seed: int = SEED + 1):
    """``model`` with every geometric and inertial parameter replaced by a generic random
    value (full inertias, arbitrary Qi, c0, cc, ce, Qe): exercises code paths rrc7's
    diagonal inertias, multiples of pi/2 and Qe = 0 leave untested."""

    rng = np.random.default_rng(seed)

    def inertia(scale):
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        I = Q @ np.diag(scale * rng.uniform(1.0, 2.0, 3)) @ Q.T   # triangle inequality holds
        return 0.5 * (I + I.T)

    links = []
    for k, link in enumerate(model.links):
        last = k == model.n - 1
        links.append(dataclasses.replace(
            link,
            mass=float(rng.uniform(5.0, 50.0)),
            inertia=inertia(0.5),
            cc_own=rng.uniform(-0.4, 0.4, 3),
            cc_next=None if last else rng.uniform(-0.4, 0.4, 3),
            Qi=rng.uniform(-np.pi, np.pi, 3),
        ))
    return dataclasses.replace(
        model,
        name=f"{model.name}_randomized",
        m0=float(rng.uniform(50.0, 500.0)),
        I0=inertia(50.0),
        c0=rng.uniform(-1.0, 1.0, 3),
        links=tuple(links),
        ce=rng.uniform(-0.3, 0.3, 3),
        Qe=rng.uniform(-np.pi, np.pi, 3),
    )


def test_generic_model_matches_pinocchio():
    """All of the above on a randomized generic model (fewer configurations)."""
    model = _randomized_model(load_model())
    b = Builder(model)
    fm, fj, fk, fp = b.momentum(), b.gjacobian(), b.kinematics(), b.joint_positions()
    pm, fid = pinocchio_model(model)
    pd = pm.createData()
    worst = {}
    for quat, phi in _random_configs(model.n, count=30, seed=SEED + 2):
        ref = _pinocchio_quantities(pm, pd, fid, quat, phi)
        H_b, H_bphi, Ht_w, Ht_wphi = (np.array(x) for x in fm(quat, phi))
        J = np.array(fj(quat, phi))
        p_e, R_e, r_0g = (np.array(x) for x in fk(quat, phi))
        for key, ours, theirs in [
            ("H_b", H_b, ref["H_b"]),
            ("H_bphi", H_bphi, ref["H_bphi"]),
            ("Ht_w", Ht_w, ref["Ag_b"][3:, 3:]),
            ("Ht_wphi", Ht_wphi, ref["Ag_phi"][3:, :]),
            ("J", J, ref["J"]),
            ("p_e", p_e.ravel(), ref["p_e"]),
            ("R_e", R_e, ref["R_e"]),
            ("r_0g", r_0g.ravel(), ref["r_0g"]),
            ("p_j", np.array(fp(quat, phi)), ref["p_j"]),
        ]:
            worst[key] = max(worst.get(key, 0.0), _relerr(ours, theirs))
    bad = {k: v for k, v in worst.items() if not v < RTOL}
    assert not bad, f"max rel errors above {RTOL:g}: {bad}"
