"""MuJoCo's equations agree with ours: for every shipped model and a URDF arm imported here
(Panda's URDF on a light 50 kg base, where the base reacts strongly to the arm), on 1000
random configurations (uniform base attitude too), the base momentum matrices H_b, H_bphi
(eq. 1), the system centroid r_0g and the generalized Jacobian J (section 3 of
symbolic/MATH.md) that harness/dynamics/agreement.py derives from MuJoCo's mass matrix,
site Jacobian and subtree centroid equal the generated C's to 1e-12 of each matrix's norm;
and each law's joint rates with our zero-momentum base velocity
[v0; w0] = -H_b^{-1} H_bphi phidot give MuJoCo's total linear momentum and angular momentum
about the system centroid zero to 1e-12 of their scale (harness/dynamics/agreement.py
``momentum_scale``: mass x speed). ``python3 -m pytest -s -n 0`` prints the worst values."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import generated_for, unit_screws

from sc_teleop.harness.clib import load_library
from sc_teleop.harness.configs import random_phi, random_quat
from sc_teleop.harness.dynamics import agreement as ag
from sc_teleop.harness.paths import PACKAGE
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.defaults import ELL_PAPER
from sc_teleop.symbolic.laws import LAW_NAMES, LAW_PARAM
from sc_teleop.symbolic.model import Model
from sc_teleop.symbolic.urdf import import_urdf, to_toml

pytestmark = pytest.mark.requires("mujoco")

MODELS = PACKAGE / "models"
SHIPPED = ("rrc7", "rrc7_reading_b", "panda", "ur5")
#: the imported arm: Panda's URDF on a 50 kg satellite (the shipped panda's is 2469 kg)
IMPORTED = "panda_light_base"
IMPORT_ARGS = {"base_mass": 50.0, "base_inertia": [12.0, 9.0, 7.0], "tip": "panda_hand_tcp",
               "freeze": ["panda_finger_joint1", "panda_finger_joint2"]}
CONFIGS = 1000
#: MuJoCo against the generated C, relative to each matrix's norm (momentum: to its scale)
TOL = 1e-12


def _imported_model(folder: Path) -> Model:
    imp = import_urdf(MODELS / "urdf" / "panda.urdf", name=IMPORTED, **IMPORT_ARGS)
    path = folder / f"{IMPORTED}.toml"
    path.write_text(to_toml(imp, "tests/test_mujoco_physics.py"))
    return load_model(path)


@pytest.fixture(scope="module", params=[*SHIPPED, IMPORTED])
def case(request, tmp_path_factory):
    """(model, its generated C loaded, MuJoCo scene, configurations quat (N, 4), phi (N, n))."""
    if request.param == IMPORTED:
        model = _imported_model(tmp_path_factory.mktemp("imported"))
    else:
        model = load_model(MODELS / f"{request.param}.toml")
    lib = load_library(generated_for(model), model=model)
    rng = np.random.default_rng(20261220)
    return model, lib, ag.scene(model), random_quat(rng, CONFIGS), random_phi(rng, CONFIGS, model.n)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    """Largest entry of |a - b| relative to the norm of b (matrix: Frobenius)."""
    return float(np.abs(a - b).max() / np.linalg.norm(b))


def test_mujoco_momentum_matrices_centroid_and_jacobian_equal_the_generated_c(case):
    model, lib, sc, Q, PHI = case
    mom, kin, gj = lib.momentum(Q, PHI), lib.kinematics(Q, PHI), lib.gjacobian(Q, PHI)
    assert not np.any(mom["status"]) and not np.any(kin["status"]) and not np.any(gj["status"])
    worst = dict.fromkeys(("H_b", "H_bphi", "r_0g", "J"), 0.0)
    for k in range(CONFIGS):
        ph = ag.physics(sc, Q[k], PHI[k])
        for name, mine, ours in (("H_b", ph.H_b, mom["H_b"][k]), ("H_bphi", ph.H_bphi, mom["H_bphi"][k]),
                                 ("r_0g", ph.r_0g, kin["r_0g"][k]), ("J", ph.J, gj["J"][k])):
            worst[name] = max(worst[name], _rel(mine, ours))
    print(f"\n{model.name}: MuJoCo vs generated C on {CONFIGS} configurations, worst |diff| / norm: "
          + ", ".join(f"{k} {v:.2e}" for k, v in worst.items()))
    assert max(worst.values()) <= TOL, worst


def test_mujoco_total_momentum_is_zero_under_every_law(case):
    """Joint rates of each law in the C, the base velocity of eq. (1) with zero momentum, in
    MuJoCo: P and L_g vanish; the law's w0 (eq. 2) is that base velocity's w0."""
    model, lib, sc, Q, PHI = case
    S = unit_screws(np.random.default_rng(7), CONFIGS)
    mom = lib.momentum(Q, PHI)
    laws = [law for law in LAW_NAMES if law in {f.name for f in lib.functions}]
    assert len(laws) == (5 if model.n == 7 else 3)
    lines = []
    for law in laws:
        res = lib.call(law, Q, PHI, S, ELL_PAPER, LAW_PARAM[law])
        assert not np.any(res["status"]), law
        worst_P = worst_L = worst_w0 = 0.0
        for k in range(CONFIGS):
            phidot = res["phidot"][k]
            G = np.linalg.solve(mom["H_b"][k], mom["H_bphi"][k])        # [v0; w0] = -G phidot
            base = -G @ phidot
            P, L_g = ag.total_momentum(sc, Q[k], PHI[k], np.concatenate([base, phidot]))
            P_scale, L_scale = ag.momentum_scale(sc)
            worst_P = max(worst_P, float(np.abs(P).max()) / P_scale)
            worst_L = max(worst_L, float(np.abs(L_g).max()) / L_scale)
            w0_scale = float(np.linalg.norm(G[3:]) * np.linalg.norm(phidot))
            worst_w0 = max(worst_w0, float(np.abs(res["w0"][k] - base[3:]).max()) / w0_scale)
        lines.append(f"  {law:<12} |P| / scale {worst_P:.2e}, |L_g| / scale {worst_L:.2e}, "
                     f"law's w0 {worst_w0:.2e}")
        assert max(worst_P, worst_L, worst_w0) <= TOL, (law, worst_P, worst_L, worst_w0)
    print(f"\n{model.name}: MuJoCo's total momentum under the C laws ({CONFIGS} configurations), worst:\n"
          + "\n".join(lines))
