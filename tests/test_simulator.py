"""The zero-momentum simulator (harness/simulate.py; symbolic/MATH.md section 6)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import unit_screws

from sc_teleop.harness import reference as ref
from sc_teleop.harness.build import BuildError
from sc_teleop.harness.clib import load_library
from sc_teleop.harness.paper import claims as cl
from sc_teleop.harness.paper.reproduce import cached_runs
from sc_teleop.harness.paper.simulate import (
    DEFAULT_DT,
    PHI1,
    S_PAPER,
    STALL_RATIO,
    UNSTABLE_SPEED,
    CBackend,
    RunSpec,
    SimulationError,
    _first_violation,
    _violation,
    make_backend,
    quat_mul,
    quat_rate,
    rotation_vector,
    simulate,
    unit_variant_law,
)
from sc_teleop.symbolic.functions import Builder


def _rk4_quat(w, q, h, k):
    for _ in range(k):
        f = lambda qq: np.array(quat_rate(w, qq))  # noqa: E731
        k1 = f(q)
        k2 = f(q + h / 2 * k1)
        k3 = f(q + h / 2 * k2)
        k4 = f(q + h * k3)
        q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        q = q / np.linalg.norm(q)
    return q


def test_quaternion_rate_integrates_a_constant_inertial_rate_to_the_exact_rotation():
    """qdot = 1/2 [0; w0] (x) q with w0 inertial: q(t) = exp(w0 t / 2) (x) q(0)."""
    rng = np.random.default_rng(3)
    w = rng.standard_normal(3)
    q0 = rng.standard_normal(4)
    q0 /= np.linalg.norm(q0)
    q = _rk4_quat(w, q0, 0.01, 100)
    th = np.linalg.norm(w) * 1.0
    e = np.r_[math.cos(th / 2), math.sin(th / 2) * w / np.linalg.norm(w)]
    assert np.allclose(q, quat_mul(e, q0), atol=1e-10)


def test_rotation_vector_is_the_axis_angle_of_the_quaternion():
    rng = np.random.default_rng(5)
    for _ in range(20):
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        ang = rng.uniform(0, math.pi)
        q = np.r_[math.cos(ang / 2), math.sin(ang / 2) * axis]
        assert np.allclose(rotation_vector(q)[0], ang * axis, atol=1e-12)
        assert np.allclose(rotation_vector(-q)[0], ang * axis, atol=1e-12)
    assert np.allclose(rotation_vector([1.0, 1e-12, 0, 0])[0], [2e-12, 0, 0], rtol=1e-9)


def test_unit_null_vector_law_matches_its_definition(model, functions):
    """phidot = x - u sbar_u c_u^T Ht_wphi x with u = n/|n| (eq. 13, unit reading), computed
    here literally with numpy from the reference, against the simulator's division-free form."""

    law = unit_variant_law(Builder(model), functions)
    sd = model.to_spacedyn()
    rng = np.random.default_rng(11)
    for S, eps in zip(unit_screws(rng, 30), np.r_[[0.01] * 15, [10.0] * 15], strict=True):
        q = rng.standard_normal(4)
        q /= np.linalg.norm(q)
        phi = rng.uniform(-np.pi, np.pi, 7)
        cf = ref.closed_forms(sd, q, phi)
        mom = ref.momentum(sd, q, phi)
        x = ref.sc_pinv(sd, q, phi, S, 2.0)["phidot"]
        u = cf["n_cof"] / np.linalg.norm(cf["n_cof"])
        cu = mom["Ht_wphi"] @ u
        want = x - u * (cu @ (mom["Ht_wphi"] @ x)) / max(cu @ cu, eps)
        got = np.array(law(q, phi, S, 2.0, eps)[0]).ravel()
        assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


#: the back-end comparison uses the first COMPARE_T s of every run (the whole of runs 1 and 8)
COMPARE_T = 20.0


@pytest.fixture(scope="session")
def both_backends(model):
    return cached_runs(model, "casadi", DEFAULT_DT, COMPARE_T), cached_runs(model, "c", DEFAULT_DT, COMPARE_T)


@pytest.fixture(scope="session")
def full_runs(model):
    return cached_runs(model, "casadi", DEFAULT_DT)


#: the non-SC nullspace law of run 8 divides by c^T c -> 0 as it blows up: each evaluation
#: amplifies rounding by about c^T c(0)/c^T c (README, Accuracy: eps cond^2 for the non-SC
#: laws), so two correct double computations, C and CasADi, separate there. They are compared
#: up to the first state with c^T c < 1e-4 c^T c(0) (measured: they differ by 1e-12 at
#: 2.2e-5, 1e-9 at 1.6e-5).
ILL_CONDITIONED_RUNS = {"run8": 1e-4}


def test_c_in_the_loop_and_casadi_give_the_same_trajectory_to_1e_9(both_backends):
    """Every run, every CSV column: the generated C (ctypes, libsct_shared) in the RK4 loop and
    the CasADi Functions agree to 1e-9 (relative to the column's size, at least 1); run 8 up
    to its blow-up (ILL_CONDITIONED_RUNS), where it is 4x its initial speed."""
    (cas, _), (c, _) = both_backends
    assert cas.keys() == c.keys()
    for k in cas:
        a, b = cas[k], c[k]
        assert a.stop == b.stop, k
        assert a.backend == "casadi" and b.backend == "c"
        na, da = a.columns()
        _, db = b.columns()
        if k in ILL_CONDITIONED_RUNS:
            m = int(np.argmax(a.cTc < ILL_CONDITIONED_RUNS[k] * a.cTc[0]))
            assert m > 100, (k, m)
            da, db = da[:m], db[:m]
        assert da.shape == db.shape, k
        err = np.abs(da - db).max(axis=0) / np.maximum(np.abs(da).max(axis=0), 1.0)
        assert err.max() <= 1e-9, (k, na[int(err.argmax())], err.max())


def test_c_chunk_diagnostics_are_the_per_call_ones_bit_for_bit(both_backends, model):
    """The C back end forms a chunk's diagnostics with one batch call of each function over
    the chunk's states; every row is what one evaluation per function at that state gives
    (the per-call functions, phidot and w0 of the law there), bit for bit."""
    _, (c, _) = both_backends
    lib = load_library(model=model)
    for k, tr in c.items():
        s = tr.spec
        for i in sorted({0, 1, len(tr.d) // 2, len(tr.d) - 2}):
            q, phi = tr.x[i, :4], tr.x[i, 4:]
            law = lib.call(s.law, quat=q, phi=phi, S=s.S, ell=s.ell, param=s.param)
            kin = lib.call("kinematics", quat=q, phi=phi)
            cf = lib.call("closed_forms", quat=q, phi=phi)
            J = lib.call("gjacobian", quat=q, phi=phi)["J"]
            want = np.concatenate([law["phidot"], law["w0"], kin["p_e"], kin["r_0g"], [cf["det_A"]], [cf["cTc"]],
                                   J @ law["phidot"]])
            assert want.shape == tr.d[i].shape, k
            assert np.array_equal(want.view(np.uint64), tr.d[i].view(np.uint64)), (k, i)


def test_shared_library_is_refused_for_another_model(model):
    other = dataclasses.replace(model, sha256="0" * 64)
    with pytest.raises(BuildError, match="sha256"):
        load_library(model=other)
    with pytest.raises(SimulationError, match="sha256"):
        CBackend(other, "sc_pinv", lib=load_library())
    assert load_library(model=model).n == 7


def test_unit_variant_is_not_offered_by_the_c_backend(model):
    with pytest.raises(SimulationError):
        make_backend("c", model, "sc_nullspace", "unit")


def test_stall_is_located_inside_the_step(full_runs):
    """The stop rule fires where |v_e| = STALL_RATIO |v_e(0)| (bisection on the last step)."""
    r5 = full_runs[0]["run5"]
    assert r5.stop == "stalled"
    assert r5.ee_speed[-1] / r5.ee_speed[0] == pytest.approx(STALL_RATIO, rel=1e-6)
    assert r5.ee_speed[-2] / r5.ee_speed[0] > STALL_RATIO


def test_system_centroid_stays_fixed_and_the_base_starts_at_the_origin(both_backends, functions):
    """r_0 = r_g - r_0g: r_0(0) = 0, and the centroid r_0 + r_0g is the same at every state."""
    r3 = both_backends[0][0]["run3"]
    assert np.abs(r3.r_0[0]).max() == 0.0
    kin = functions["kinematics"]
    for i in (0, len(r3.t) // 3, len(r3.t) - 1):
        r_0g = np.array(kin(r3.q[i], r3.phi[i])[2]).ravel()
        assert np.allclose(r3.r_0[i] + r_0g, r3.r_0[0] + np.array(kin(r3.q[0], r3.phi[0])[2]).ravel(), atol=1e-12)


def test_joint_path_does_not_depend_on_the_command_magnitude(model):
    """symbolic/MATH.md section 6: phidot = l f(phi, R_0), so the run at l/2 is the run at l slowed by 2."""
    spec = RunSpec("r", "sc_nullspace", PHI1, 2.0, param=cl.EPS_PAPER)
    fast = simulate(model, spec, 0.005)
    slow = simulate(model, dataclasses.replace(spec, ell=spec.ell / 2, t_max=4.0), 0.01)
    assert np.abs(fast.x - slow.x).max() < 1e-7


def test_sc_pinv_end_effector_twist_is_l_det_A_S(both_backends):
    """Eq. (14): J phidot = l det(A) S along the whole run (the diagnostics' v_e)."""
    r2 = both_backends[0][0]["run2"]
    ve = r2.d[:, -6:]
    want = r2.spec.ell * r2.det_A[:, None] * np.array(S_PAPER)[None, :]
    assert np.abs(ve - want).max() <= 1e-12 * r2.spec.ell


@pytest.mark.parametrize("first", [True, False])
def test_chunk_screen_answers_what_the_rule_answers_row_by_row(first):
    """simulate's per-chunk screen (_first_violation) gives the first row and rule that
    _violation gives row by row, for rows at, just inside and just outside both thresholds,
    non-finite rows and the start row (no stall rule there)."""
    n, v0 = 7, 0.3
    rng = np.random.default_rng(5)
    rows = []
    for speed in (1.0, UNSTABLE_SPEED * (1 - 1e-15), UNSTABLE_SPEED, UNSTABLE_SPEED * (1 + 1e-15)):
        for hand in (v0, STALL_RATIO * v0 * (1 + 1e-15), STALL_RATIO * v0, STALL_RATIO * v0 * (1 - 1e-15)):
            d = rng.standard_normal(n + 13)
            d[:n] *= speed / np.linalg.norm(d[:n])
            d[-6:] *= hand / np.linalg.norm(d[-6:])
            rows.append(d)
    bad = rng.standard_normal(n + 13)
    bad[3] = np.nan
    rows.append(bad)
    D = np.array(rows)

    def row_by_row(D):
        return next(((i, r) for i in range(len(D)) if (r := _violation(D[i], n, v0, first and i == 0))), None)

    hits = 0
    for start in range(len(D)):
        for order in (D[start:], D[start:][::-1]):
            want = row_by_row(order)
            assert _first_violation(order, n, v0, first) == want
            hits += want is not None
    assert hits > 0
