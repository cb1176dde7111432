"""The search for the paper's missing model data (harness/identify.py; claim C7)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sc_teleop.harness.paper import identify as idf
from sc_teleop.harness.paper.simulate import PHI1, PHI2, wrap
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.fields import MODELS
from sc_teleop.symbolic.rotations import rpy

_B = MODELS / "rrc7_reading_b.toml"
#: symbolic/MODEL.md reading B: models/rrc7_reading_b.toml once identify has replaced the default
READING_B = load_model(_B if _B.exists() else None)


def test_qi1_grid_is_the_24_axis_aligned_rotations():
    grid = idf.axis_aligned_rpy()
    mats = [np.round(rpy(np.array(g) * math.pi / 2), 9) for g in grid]
    assert len(grid) == 24
    for i, a in enumerate(mats):
        assert np.allclose(a @ a.T, np.eye(3)) and np.isclose(np.linalg.det(a), 1.0)
        assert not any(np.array_equal(a, b) for b in mats[:i])


def test_candidate_model_of_a_model_file_is_the_same_model():
    cand = idf.of_model(READING_B)
    m = idf.candidate_model(READING_B, cand)
    for a, b in zip(m.links, READING_B.links, strict=True):
        assert np.allclose(rpy(a.Qi), rpy(b.Qi), atol=1e-15)
    assert np.array_equal(m.c0, READING_B.c0)


def test_restricted_search_refinds_the_reading_b_residual():
    """Smoke version of `sc-teleop identify`: reading B against its six single sign flips,
    c0 length 2 m only; the winner is reading B with C7 = 0.2038 rad (symbolic/MODEL.md)."""
    b = idf.of_model(READING_B)
    flips = [b.signs] + [tuple(-s if j == k else s for j, s in enumerate(b.signs)) for k in range(6)]
    res = idf.identify(READING_B, qi1="model", dt=0.02, horizon=3.0, top=1, c0_lengths=(2.0,),
                       final_dt=0.01, jobs=1, signs=flips, yaw_offsets=(0,),
                       qi1_keep=None, refine_c0=False)
    assert res["best"]["cand"].signs == b.signs
    assert res["best"]["d"] == pytest.approx(0.2038, abs=5e-4)
    assert res["reference"]["d"] == pytest.approx(res["best"]["d"], abs=1e-12)
    assert all(r["d"] > res["best"]["d"] for lab, r in res["sensitivity"] if lab.startswith("flip"))


def test_path_score_is_the_distance_to_phi2_at_the_closest_state():
    t, P, _, _ = idf.run3_path(READING_B, 0.02, 0.5)
    d = np.linalg.norm(wrap(P - np.array(PHI2)), axis=1)
    assert P.shape == (len(t), 7) and np.allclose(P[0], PHI1)
    assert d[0] == pytest.approx(np.linalg.norm(wrap(np.array(PHI1) - PHI2)))
