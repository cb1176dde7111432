"""Shared fixtures: the default model, its CasADi functions, and test configurations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sc_teleop.harness.configs import SingularSearch, random_phi, random_quat
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.functions import Builder

#: the checkout's committed reports (tests hold them current)
REPORTS = Path(__file__).resolve().parents[1] / "harness" / "reports"

STATE_FUNCTIONS = ("kinematics", "momentum", "gjacobian", "closed_forms")


@pytest.fixture(scope="session")
def model():
    return load_model()


@pytest.fixture(scope="session")
def builder(model):
    return Builder(model)


@pytest.fixture(scope="session")
def functions(builder):
    return builder.functions()


@pytest.fixture(scope="session")
def spacedyn(model):
    return model.to_spacedyn()


@pytest.fixture(scope="session")
def search(builder):
    return SingularSearch(builder)


@pytest.fixture(scope="session")
def typical_det(search):
    return search.typical_det(np.random.default_rng(7), 400)


@pytest.fixture(scope="session")
def random_configs(model):
    """1000 configurations: uniform unit quaternion, phi uniform in [-pi, pi]."""
    rng = np.random.default_rng(20261213)
    return random_quat(rng, 1000), random_phi(rng, 1000, model.n)


@pytest.fixture(scope="session")
def near_singular_configs(search, typical_det):
    """100 configurations with det(A)/typical in [1e-10, 1e-8], and their singular points."""
    rng = np.random.default_rng(4242)
    near, sing = search.near_singular(rng, 100, lo=1e-10, hi=1e-8, typical=typical_det)
    return random_quat(rng, 100), near, sing


def unit_screws(rng, k):
    S = rng.standard_normal((k, 6))
    return S / np.linalg.norm(S, axis=1, keepdims=True)


def evaluate(f, args) -> dict:
    """Call a casadi.Function with positional args; outputs as numpy arrays by name."""
    out = f.call(dict(zip(f.name_in(), args)))
    return {k: np.array(v) for k, v in out.items()}
