"""Self-checks of the numpy reference implementation (harness/reference).

Every test asserts a number with a tolerance. Models are built here from the numbers
in symbolic/MODEL.md (the paper's appendix plus a stated choice of the unknown Qi,
c0, ce, Qe), so these tests do not depend on the project's model loader.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

# Make the repo root importable however pytest is started (harness/ has no __init__.py).
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sc_teleop.harness.reference import (  # noqa: E402
    LAWS,
    adjugate,
    body_frames,
    body_velocity_maps,
    closed_forms,
    gjacobian,
    kinematics,
    momentum,
    quat_to_R,
    skew,
)

PI = np.pi
IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])
PHI1 = np.array([0.0, -PI / 2, 0.0, PI / 2, 0.0, PI / 2, 0.0])
PHI2 = np.array([1.3328, -2.0443, -0.7994, 1.4801, -1.3123, 1.029, -0.7661])
S_PAPER = np.array([-1.0 / np.sqrt(2.0), 0.0, -1.0 / np.sqrt(2.0), 0.0, 0.0, 0.0])


def appendix_model() -> dict:
    """Masses, inertias and cc of the paper's appendix (symbolic/MODEL.md 'Given by the paper')."""
    inertia_diagonals = [
        [0.2452, 0.2452, 0.1],
        [0.1, 1.315, 1.315],
        [0.1, 0.7115, 0.7115],
        [0.1464, 0.1464, 0.064],
        [0.1599, 0.1599, 0.064],
        [0.1599, 0.1599, 0.064],
        [0.9652, 0.9652, 0.185],
    ]
    return {
        "m0": 2469.0,
        "I0": np.diag([7010.0, 2320.0, 6200.0]).tolist(),
        "m": [20.0] * 6 + [37.0],
        "I": [np.diag(d).tolist() for d in inertia_diagonals],
        "cc_own": [[0, 0, -0.2], [0, 0, 0], [0, 0, -0.3], [0, 0, 0], [0, 0, -0.3], [0, 0, 0], [0, 0, 0.05]],
        "cc_next": [
            [0.12319, 0, 0.2],
            [-0.10795, -0.5461, 0],
            [-0.07938, 0, -0.3],
            [0.07938, 0.5461, 0],
            [-0.0492, 0, -0.3],
            [0.0492, 0, 0.05],
        ],
    }


def reading_b_model() -> dict:
    """symbolic/MODEL.md reading B: the project's default reconstruction."""
    model = appendix_model()
    x_rot = [PI / 2, -PI / 2, -PI / 2, -PI / 2, -PI / 2, PI / 2]
    model.update(
        Qi=[[-PI, 0.0, -PI / 2]] + [[x, 0.0, 0.0] for x in x_rot],
        c0=[2.0, 0.0, 0.0],
        ce=[0.0, 0.0, -0.05],
        Qe=[0.0, 0.0, 0.0],
    )
    return model


def independent_numbers_model() -> dict:
    """symbolic/MODEL.md 'Independent numbers to check against' (SpaceDyn v2r1 output)."""
    model = appendix_model()
    x_rot = [0.0, -PI / 2, PI / 2, -PI / 2, PI / 2, -PI / 2, PI / 2]
    model.update(
        Qi=[[x, 0.0, 0.0] for x in x_rot],
        c0=[0.0, 0.0, 1.0],
        ce=[0.0, 0.0, 0.1],
        Qe=[0.0, 0.0, 0.0],
    )
    return model


def six_joint_model() -> dict:
    """Reading B with the last link removed (link 6 carries the tool point)."""
    model = reading_b_model()
    for key in ("m", "I", "cc_own", "Qi"):
        model[key] = model[key][:6]
    model["cc_next"] = model["cc_next"][:5]
    return model


def random_configs(count: int, seed: int, n: int = 7):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = rng.normal(size=4)
        yield q / np.linalg.norm(q), rng.uniform(-PI, PI, size=n)


def quat_exp(w: np.ndarray, t: float) -> np.ndarray:
    """Unit quaternion of the rotation by angle |w| t about w."""
    angle = np.linalg.norm(w) * t
    if angle == 0.0:
        return IDENTITY_QUAT.copy()
    axis = w / np.linalg.norm(w)
    return np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * axis))


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, av = a[0], a[1:]
    bw, bv = b[0], b[1:]
    return np.concatenate(([aw * bw - av @ bv], aw * bv + bw * av + np.cross(av, bv)))


def vee(W: np.ndarray) -> np.ndarray:
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


def zero_momentum_base_twist(mom: dict, phidot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    base = -np.linalg.solve(mom["H_b"], mom["H_bphi"] @ phidot)
    return base[0:3], base[3:6]


def rel_err(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(np.asarray(b)))


# ---------------------------------------------------------------- 1) SpaceDyn numbers


def test_independent_numbers_match_spacedyn():
    """symbolic/MODEL.md 'Independent numbers': singular values of J and p_e to 1e-4."""
    model = independent_numbers_model()
    phi = np.array([0.0, -PI / 2, 0.0, PI / 2, 0.0, PI / 2, 0.0])
    J = gjacobian(model, IDENTITY_QUAT, phi)["J"]
    sv = np.linalg.svd(J, compute_uv=False)
    expected_sv = np.array([1.9392, 1.5193, 1.4118, 0.55780, 0.47936, 0.25624])
    np.testing.assert_allclose(sv, expected_sv, rtol=0, atol=1e-4)
    p_e = kinematics(model, IDENTITY_QUAT, phi)["p_e"]
    np.testing.assert_allclose(p_e, [-0.34273, 0.05, 0.61737], rtol=0, atol=1e-4)


# ---------------------------------------------------------------- 2) closed-form identities


@pytest.mark.parametrize("quat,phi", list(random_configs(8, seed=1)))
def test_cofactor_vector_is_null_vector(quat, phi):
    cf = closed_forms(reading_b_model(), quat, phi)
    J = gjacobian(reading_b_model(), quat, phi)["J"]
    n_cof = cf["n_cof"]
    assert np.linalg.norm(J @ n_cof) <= 1e-10 * np.linalg.norm(J) * np.linalg.norm(n_cof)


@pytest.mark.parametrize("quat,phi", list(random_configs(8, seed=2)))
def test_cofactor_norm_squared_equals_det_A(quat, phi):
    """Cauchy-Binet: |n|^2 = det(J J^T) (symbolic/MATH.md section 4)."""
    cf = closed_forms(reading_b_model(), quat, phi)
    assert abs(cf["n_cof"] @ cf["n_cof"] - cf["det_A"]) <= 1e-10 * abs(cf["det_A"])


@pytest.mark.parametrize("quat,phi", list(random_configs(8, seed=3)))
def test_A_times_adjugate_is_det_A_identity(quat, phi):
    model = reading_b_model()
    J = gjacobian(model, quat, phi)["J"]
    cf = closed_forms(model, quat, phi)
    residual = J @ J.T @ cf["adj_A"] - cf["det_A"] * np.eye(6)
    assert np.linalg.norm(residual) <= 1e-10 * abs(cf["det_A"])


@pytest.mark.parametrize("quat,phi", list(random_configs(4, seed=4)))
def test_adjugate_is_det_times_inverse_where_regular(quat, phi):
    model = reading_b_model()
    J = gjacobian(model, quat, phi)["J"]
    A = J @ J.T
    cf = closed_forms(model, quat, phi)
    assert rel_err(cf["adj_A"], cf["det_A"] * np.linalg.inv(A)) <= 1e-10


def _adjugate_by_minors(A: np.ndarray) -> np.ndarray:
    k = A.shape[0]
    cof = np.empty_like(A)
    for i in range(k):
        for j in range(k):
            minor = np.delete(np.delete(A, i, axis=0), j, axis=1)
            cof[i, j] = (-1) ** (i + j) * np.linalg.det(minor)
    return cof.T


@pytest.mark.parametrize("rank", [6, 5, 4])
def test_svd_adjugate_matches_cofactor_definition(rank):
    """The SVD adjugate equals the textbook one, also for singular A (rank 5: adj != 0; rank 4: adj = 0)."""
    rng = np.random.default_rng(10 + rank)
    J = rng.normal(size=(6, 7))
    J[rank:] = rng.normal(size=(6 - rank, rank)) @ J[:rank]  # force rank deficiency
    A = J @ J.T
    adj_minors = _adjugate_by_minors(A)
    scale = np.linalg.norm(A) ** 5  # size of a 5x5 minor
    assert np.linalg.norm(adjugate(A) - adj_minors) <= 1e-12 * scale
    if rank == 5:
        assert np.linalg.norm(adj_minors) >= 1e-6 * scale  # the nonvanishing case is really tested


# ---------------------------------------------------------------- 3) zero momentum


@pytest.mark.parametrize("quat,phi", list(random_configs(4, seed=5)))
def test_zero_momentum_from_body_velocity_maps(quat, phi):
    """With [v0; w0] = -H_b^{-1} H_bphi phidot the bodies' total momentum is zero."""
    model = reading_b_model()
    phidot = np.random.default_rng(50).normal(size=7)
    mom = momentum(model, quat, phi)
    v0, w0 = zero_momentum_base_twist(mom, phidot)
    frames = body_frames(model, quat, phi)
    G = body_velocity_maps(model, quat, phi)
    masses = [model["m0"]] + model["m"]
    inertias = [np.asarray(model["I0"])] + [np.asarray(I) for I in model["I"]]
    x = np.concatenate((v0, w0, phidot))
    P = np.zeros(3)
    L = np.zeros(3)  # about the inertial origin (base centroid at this instant)
    scale_P = scale_L = 0.0
    for k in range(8):
        v_k, w_k = G[k, 0:3] @ x, G[k, 3:6] @ x
        R_k = frames["R"][k]
        P += masses[k] * v_k
        L += R_k @ inertias[k] @ R_k.T @ w_k + masses[k] * np.cross(frames["r"][k], v_k)
        scale_P += masses[k] * np.linalg.norm(v_k)
        scale_L += np.linalg.norm(R_k @ inertias[k] @ R_k.T @ w_k) + masses[k] * np.linalg.norm(frames["r"][k]) * np.linalg.norm(v_k)
    assert np.linalg.norm(P) <= 1e-12 * scale_P
    assert np.linalg.norm(L) <= 1e-12 * scale_L
    # Eq. (2): the base angular velocity from H_b also satisfies the centroidal equation.
    residual = mom["Ht_w"] @ w0 + mom["Ht_wphi"] @ phidot
    assert np.linalg.norm(residual) <= 1e-12 * np.linalg.norm(mom["Ht_wphi"] @ phidot)


@pytest.mark.parametrize("quat,phi", list(random_configs(3, seed=6)))
def test_zero_momentum_by_finite_differences(quat, phi):
    """Body velocities taken by central differences of body_frames (not from the velocity
    maps) along the zero-momentum motion give zero linear and angular momentum."""
    model = reading_b_model()
    phidot = np.random.default_rng(60).normal(size=7)
    v0, w0 = zero_momentum_base_twist(momentum(model, quat, phi), phidot)
    h = 1e-5

    def state(t):
        f = body_frames(model, quat_mul(quat_exp(w0, t), quat), phi + t * phidot)
        return f["r"] + t * v0, f["R"]  # r_0 moves with v0; frames are relative to it

    (r_p, R_p), (r_m, R_m) = state(h), state(-h)
    f0 = body_frames(model, quat, phi)
    masses = [model["m0"]] + model["m"]
    inertias = [np.asarray(model["I0"])] + [np.asarray(I) for I in model["I"]]
    P = np.zeros(3)
    L = np.zeros(3)
    scale = 0.0
    for k in range(8):
        v_k = (r_p[k] - r_m[k]) / (2 * h)
        w_k = vee((R_p[k] - R_m[k]) / (2 * h) @ f0["R"][k].T)
        I_w = f0["R"][k] @ inertias[k] @ f0["R"][k].T
        P += masses[k] * v_k
        L += I_w @ w_k + masses[k] * np.cross(f0["r"][k], v_k)
        scale += masses[k] * np.linalg.norm(v_k) + np.linalg.norm(I_w @ w_k)
    assert np.linalg.norm(P) <= 1e-7 * scale
    assert np.linalg.norm(L) <= 1e-7 * scale


@pytest.mark.parametrize("quat,phi", list(random_configs(3, seed=7)))
def test_centroidal_matrices_agree_with_base_matrices(quat, phi):
    """symbolic/MATH.md section 2: Ht_w = H_w + M S(r_0g)^2, Ht_wphi = H_bphi[3:] - S(r_0g) H_bphi[:3].
    The two pairs are summed separately in the code, so this cross-checks both."""
    model = reading_b_model()
    mom = momentum(model, quat, phi)
    S_0g = skew(kinematics(model, quat, phi)["r_0g"])
    M = model["m0"] + sum(model["m"])
    H_b, H_bphi = mom["H_b"], mom["H_bphi"]
    assert rel_err(mom["Ht_w"], H_b[3:6, 3:6] + M * S_0g @ S_0g) <= 1e-12
    assert rel_err(mom["Ht_wphi"], H_bphi[3:6] - S_0g @ H_bphi[0:3]) <= 1e-12
    # Eq. (1) block structure: upper-left M E, off-diagonal -/+ M S(r_0g).
    assert rel_err(H_b[0:3, 0:3], M * np.eye(3)) <= 1e-14
    assert rel_err(H_b[0:3, 3:6], -M * S_0g) <= 1e-12
    assert rel_err(H_b[3:6, 0:3], M * S_0g) <= 1e-12


@pytest.mark.parametrize("quat,phi", list(random_configs(3, seed=8)))
def test_generalized_jacobian_matches_finite_differences(quat, phi):
    """J phidot is the end-effector twist of the zero-momentum motion, taken numerically."""
    model = reading_b_model()
    phidot = np.random.default_rng(80).normal(size=7)
    mom = momentum(model, quat, phi)
    v0, w0 = zero_momentum_base_twist(mom, phidot)
    h = 1e-5

    def pose(t):
        k = kinematics(model, quat_mul(quat_exp(w0, t), quat), phi + t * phidot)
        return k["p_e"] + t * v0, k["R_e"]

    (p_p, R_p), (p_m, R_m) = pose(h), pose(-h)
    R_e = kinematics(model, quat, phi)["R_e"]
    twist_fd = np.concatenate(((p_p - p_m) / (2 * h), vee((R_p - R_m) / (2 * h) @ R_e.T)))
    J = gjacobian(model, quat, phi)["J"]
    assert rel_err(J @ phidot, twist_fd) <= 1e-8


# ---------------------------------------------------------------- 4) sc_pinv achieved twist


@pytest.mark.parametrize("quat,phi", [(IDENTITY_QUAT, PHI1), (IDENTITY_QUAT, PHI2)] + list(random_configs(3, seed=9)))
def test_sc_pinv_achieved_twist_is_det_A_times_command(quat, phi):
    model = reading_b_model()
    ell = 3.0
    out = LAWS["sc_pinv"](model, quat, phi, S_PAPER, ell, None)
    J = gjacobian(model, quat, phi)["J"]
    det_A = closed_forms(model, quat, phi)["det_A"]
    assert rel_err(J @ out["phidot"], ell * det_A * S_PAPER) <= 1e-10


# ---------------------------------------------------------------- 5) attitude invariance


@pytest.mark.parametrize("phi_seed", [11, 12, 13])
def test_det_A_and_cTc_independent_of_base_attitude(phi_seed):
    model = reading_b_model()
    phi = np.random.default_rng(phi_seed).uniform(-PI, PI, size=7)
    ref = closed_forms(model, IDENTITY_QUAT, phi)
    for quat, _ in random_configs(4, seed=phi_seed + 100):
        cf = closed_forms(model, quat, phi)
        assert abs(cf["det_A"] - ref["det_A"]) <= 1e-10 * abs(ref["det_A"])
        assert abs(cf["cTc"] - ref["cTc"]) <= 1e-10 * abs(ref["cTc"])


# ---------------------------------------------------------------- 6) reading B at phi1


def test_reading_b_det_A_at_phi1_matches_model_md():
    """symbolic/MODEL.md reading B: det(J J^T) is about 0.0491 at the start of the runs (measured 0.049139)."""
    det_A = float(closed_forms(reading_b_model(), IDENTITY_QUAT, PHI1)["det_A"])
    assert det_A == pytest.approx(0.0491, rel=1e-3)


# ---------------------------------------------------------------- laws, consistency


@pytest.mark.parametrize("quat,phi", [(IDENTITY_QUAT, PHI1)] + list(random_configs(3, seed=14)))
def test_pinv_and_nullspace_track_the_command_exactly(quat, phi):
    model = reading_b_model()
    J = gjacobian(model, quat, phi)["J"]
    for name in ("pinv", "nullspace"):
        out = LAWS[name](model, quat, phi, S_PAPER, 3.0, None)
        assert rel_err(J @ out["phidot"], 3.0 * S_PAPER) <= 1e-9, name


@pytest.mark.parametrize("quat,phi", [(IDENTITY_QUAT, PHI1)] + list(random_configs(3, seed=15)))
def test_nullspace_law_minimizes_coupling_momentum_over_the_null_space(quat, phi):
    """Eq. (3) is 3 equations for 1 null-space parameter (the paper calls the pair
    overdetermined), so eq. (9) only makes the coupling momentum Ht_wphi phidot
    orthogonal to c = Ht_wphi n: the least-squares minimum along phidot_pinv + gamma n."""
    model = reading_b_model()
    mom = momentum(model, quat, phi)
    cf = closed_forms(model, quat, phi)
    rates = LAWS["nullspace"](model, quat, phi, S_PAPER, 3.0, None)["phidot"]
    h = mom["Ht_wphi"] @ rates
    c = cf["c"]
    assert abs(c @ h) <= 1e-10 * np.linalg.norm(c) * np.linalg.norm(mom["Ht_wphi"]) * np.linalg.norm(rates)
    gammas = np.linspace(-1.0, 1.0, 9) * np.linalg.norm(rates) / np.linalg.norm(cf["n_cof"])
    for gamma in gammas:
        other = mom["Ht_wphi"] @ (rates + gamma * cf["n_cof"])
        assert np.linalg.norm(h) <= np.linalg.norm(other) * (1 + 1e-12)
    # The pinv law lies on the same line (same task motion), so it cannot do better.
    pinv_rates = LAWS["pinv"](model, quat, phi, S_PAPER, 3.0, None)["phidot"]
    assert np.linalg.norm(h) <= np.linalg.norm(mom["Ht_wphi"] @ pinv_rates) * (1 + 1e-12)


@pytest.mark.parametrize("quat,phi", [(IDENTITY_QUAT, PHI1)] + list(random_configs(3, seed=16)))
def test_sc_laws_are_det_A_times_regular_laws(quat, phi):
    """Away from singularities adj(A) = det(A) A^{-1}, and with c^T c above eps the
    clamp is inactive, so the SC laws are the regular ones scaled by det(A)."""
    model = reading_b_model()
    cf = closed_forms(model, quat, phi)
    eps = 1e-3 * float(cf["cTc"])
    for sc, regular in (("sc_pinv", "pinv"), ("sc_nullspace", "nullspace")):
        a = LAWS[sc](model, quat, phi, S_PAPER, 3.0, eps)
        b = LAWS[regular](model, quat, phi, S_PAPER, 3.0, None)
        assert rel_err(a["phidot"], cf["det_A"] * b["phidot"]) <= 1e-9, sc
        assert np.linalg.norm(a["w0"] - cf["det_A"] * b["w0"]) <= 1e-9 * np.linalg.norm(a["phidot"]), sc


def test_sc_nullspace_clamp_bounds_sbar_by_one_over_eps():
    """With eps above c^T c, sbar = 1/eps: the result is linear in 1/eps between the
    unprojected (sbar = 0) and fully projected (sbar = 1/cTc) rates."""
    model = reading_b_model()
    cf = closed_forms(model, IDENTITY_QUAT, PHI1)
    cTc = float(cf["cTc"])
    eps = 4.0 * cTc
    clamped = LAWS["sc_nullspace"](model, IDENTITY_QUAT, PHI1, S_PAPER, 3.0, eps)["phidot"]
    unprojected = LAWS["sc_pinv"](model, IDENTITY_QUAT, PHI1, S_PAPER, 3.0, None)["phidot"]
    projected = LAWS["sc_nullspace"](model, IDENTITY_QUAT, PHI1, S_PAPER, 3.0, 1e-3 * cTc)["phidot"]
    expected = unprojected + (cTc / eps) * (projected - unprojected)
    assert rel_err(clamped, expected) <= 1e-10


def test_dls_tends_to_pinv_as_lambda_vanishes():
    model = reading_b_model()
    pinv_rates = LAWS["pinv"](model, IDENTITY_QUAT, PHI1, S_PAPER, 3.0, None)["phidot"]
    dls_rates = LAWS["dls"](model, IDENTITY_QUAT, PHI1, S_PAPER, 3.0, 1e-6)["phidot"]
    assert rel_err(dls_rates, pinv_rates) <= 1e-9
    damped = LAWS["dls"](model, IDENTITY_QUAT, PHI1, S_PAPER, 3.0, 0.5)["phidot"]
    assert np.linalg.norm(damped) < 0.9 * np.linalg.norm(pinv_rates)


def test_law_base_rate_satisfies_centroidal_momentum():
    model = reading_b_model()
    mom = momentum(model, IDENTITY_QUAT, PHI2)
    for name, law in LAWS.items():
        out = law(model, IDENTITY_QUAT, PHI2, S_PAPER, 3.0, 0.01)
        residual = mom["Ht_w"] @ out["w0"] + mom["Ht_wphi"] @ out["phidot"]
        assert np.linalg.norm(residual) <= 1e-12 * np.linalg.norm(mom["Ht_wphi"] @ out["phidot"]), name


# ---------------------------------------------------------------- shapes and validation


def test_output_shapes_and_keys():
    model = reading_b_model()
    q, phi = IDENTITY_QUAT, PHI1
    shapes = {
        "kinematics": (kinematics(model, q, phi), {"p_e": (3,), "R_e": (3, 3), "r_0g": (3,)}),
        "momentum": (momentum(model, q, phi), {"H_b": (6, 6), "H_bphi": (6, 7), "Ht_w": (3, 3), "Ht_wphi": (3, 7)}),
        "gjacobian": (gjacobian(model, q, phi), {"J": (6, 7)}),
        "closed_forms": (
            closed_forms(model, q, phi),
            {"det_A": (), "adj_A": (6, 6), "n_cof": (7,), "c": (3,), "cTc": ()},
        ),
        "body_frames": (body_frames(model, q, phi), {"r": (8, 3), "R": (8, 3, 3), "p": (7, 3), "z": (7, 3)}),
    }
    for name, (out, expected) in shapes.items():
        assert {k: np.shape(v) for k, v in out.items()} == expected, name
    for name, law in LAWS.items():
        out = law(model, q, phi, S_PAPER, 3.0, 0.01)
        assert {k: np.shape(v) for k, v in out.items()} == {"phidot": (7,), "w0": (3,)}, name


def test_body_frames_follow_the_spacedyn_recursion():
    """Joint 1 at R_0 c0, joint axes R_i e_z, and each joint reached from both adjacent centroids."""
    model = reading_b_model()
    quat = next(random_configs(1, seed=17))[0]
    f = body_frames(model, quat, PHI2)
    R0 = quat_to_R(quat)
    assert np.linalg.norm(f["r"][0]) == 0.0
    assert rel_err(f["p"][0], R0 @ np.asarray(model["c0"])) <= 1e-15
    for i in range(1, 8):
        assert np.linalg.norm(f["z"][i - 1] - f["R"][i][:, 2]) <= 1e-15
        own = f["r"][i] + f["R"][i] @ np.asarray(model["cc_own"][i - 1])
        assert np.linalg.norm(own - f["p"][i - 1]) <= 1e-14
        if i < 7:
            nxt = f["r"][i] + f["R"][i] @ np.asarray(model["cc_next"][i - 1])
            assert np.linalg.norm(nxt - f["p"][i]) <= 1e-14
        assert np.linalg.norm(f["R"][i].T @ f["R"][i] - np.eye(3)) <= 1e-14


def test_six_joint_model_has_no_null_vector_and_rejects_nullspace_laws():
    model = six_joint_model()
    phi = PHI1[:6]
    cf = closed_forms(model, IDENTITY_QUAT, phi)
    assert set(cf) == {"det_A", "adj_A"}
    J = gjacobian(model, IDENTITY_QUAT, phi)["J"]
    # Square J: det(J J^T) = det(J)^2.
    assert abs(cf["det_A"] - np.linalg.det(J) ** 2) <= 1e-10 * abs(cf["det_A"])
    for name in ("nullspace", "sc_nullspace"):
        with pytest.raises(ValueError, match="requires n = 7 joints, model has n = 6"):
            LAWS[name](model, IDENTITY_QUAT, phi, S_PAPER, 3.0, 0.01)
    out = LAWS["sc_pinv"](model, IDENTITY_QUAT, phi, S_PAPER, 3.0, None)
    assert rel_err(J @ out["phidot"], 3.0 * cf["det_A"] * S_PAPER) <= 1e-10


@pytest.mark.parametrize(
    "call,name",
    [
        (lambda m: kinematics(m, [1.0, 0.0, 0.0], PHI1), "quat"),
        (lambda m: kinematics(m, [2.0, 0.0, 0.0, 0.0], PHI1), "quat"),
        (lambda m: momentum(m, IDENTITY_QUAT, PHI1[:6]), "phi"),
        (lambda m: gjacobian({**m, "c0": [0.0, 0.0]}, IDENTITY_QUAT, PHI1), "c0"),
        (lambda m: closed_forms({**m, "I": m["I"][:6]}, IDENTITY_QUAT, PHI1), "I"),
        (lambda m: body_frames({**m, "cc_next": m["cc_next"][:5]}, IDENTITY_QUAT, PHI1), "cc_next"),
        (lambda m: LAWS["pinv"](m, IDENTITY_QUAT, PHI1, S_PAPER[:3], 3.0, None), "S"),
        (lambda m: LAWS["sc_pinv"](m, IDENTITY_QUAT, PHI1, S_PAPER, [3.0, 1.0], None), "ell"),
        (lambda m: LAWS["dls"](m, IDENTITY_QUAT, PHI1, S_PAPER, 3.0, None), "param"),
    ],
)
def test_bad_input_raises_value_error_naming_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call(reading_b_model())
