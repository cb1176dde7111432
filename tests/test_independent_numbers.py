"""symbolic/MODEL.md "Independent numbers": SpaceDyn v2r1 values for an illustrative model,
reproduced by the symbolic functions to 1e-4."""

from __future__ import annotations

import re

import numpy as np

from sc_teleop.symbolic import DEFAULT_MODEL, load_model
from sc_teleop.symbolic.functions import Builder

QI_X = ["0", "-pi/2", "pi/2", "-pi/2", "pi/2", "-pi/2", "pi/2"]


def _rpy(roll: str) -> str:
    roll = roll if roll == "0" else f'"{roll}"'
    return f"joint_rpy = [{roll}, 0.0, 0.0]"


def illustrative_model(tmp_path):
    text = DEFAULT_MODEL.read_text()
    rolls = iter(QI_X)
    text = re.sub(r"joint_rpy = \[[^\]]*\]", lambda m: _rpy(next(rolls)), text)
    text = re.sub(r"centroid_to_joint1 = \[[^\]]*\]", "centroid_to_joint1 = [0.0, 0.0, 1.0]", text)
    text = re.sub(r"centroid_to_point = \[[^\]]*\]", "centroid_to_point = [0.0, 0.0, 0.1]", text)
    path = tmp_path / "illustrative.toml"
    path.write_text(text)
    return load_model(path)


def test_spacedyn_singular_values_and_end_effector_position(tmp_path):
    model = illustrative_model(tmp_path)
    assert [link.Qi[0] for link in model.links] == [0.0] + [s * np.pi / 2 for s in (-1, 1, -1, 1, -1, 1)]
    f = Builder(model).functions()
    phi1 = [0.0, -np.pi / 2, 0.0, np.pi / 2, 0.0, np.pi / 2, 0.0]
    q = [1.0, 0.0, 0.0, 0.0]
    sigma = np.linalg.svd(np.array(f["gjacobian"](q, phi1)), compute_uv=False)
    p_e = np.array(f["kinematics"](q, phi1)[0]).ravel()
    np.testing.assert_allclose(sigma, [1.9392, 1.5193, 1.4118, 0.55780, 0.47936, 0.25624], atol=1e-4)
    np.testing.assert_allclose(p_e, [-0.34273, 0.05, 0.61737], atol=1e-4)


def test_reading_b_det_A_at_phi1_matches_model_md():
    """symbolic/MODEL.md reading B: det(J J^T) = 0.0491 at the start of the paper's runs."""
    f = Builder(load_model(DEFAULT_MODEL.parent / "rrc7_reading_b.toml")).functions()
    phi1 = [0.0, -np.pi / 2, 0.0, np.pi / 2, 0.0, np.pi / 2, 0.0]
    det = f["closed_forms"]([1.0, 0.0, 0.0, 0.0], phi1)[0]
    assert abs(float(det) - 0.0491) <= 0.00005
