"""The Python API over the generated C (harness/clib.py): every function, one evaluation
and a batch, equals the C harness (same C: bit for bit) and CasADi (double on x86-64: bit
for bit); the function table is codegen's; the status is codegen.spec.Status; bad input is
a one-line ValueError naming the input; a non-finite input is the C's status with zero
outputs; the model check; the build cache."""

from __future__ import annotations

import dataclasses
import platform
import re
import threading
from pathlib import Path

import numpy as np
import pytest

import sc_teleop
from sc_teleop.codegen.emit import flat_functions
from sc_teleop.codegen.spec import STATUS, Status
from sc_teleop.harness import build as build_mod
from sc_teleop.harness.build import BuildError, ensure_built
from sc_teleop.harness.clib import STAGE_ROWS, Library, load_library
from sc_teleop.harness.compare import (
    api_normalized,
    eval_casadi,
    make_samples,
    run_harness,
)
from sc_teleop.harness.paths import cache_root
from sc_teleop.symbolic import load_model

ROOT = Path(__file__).resolve().parent.parent
N = 40
#: platform.machine() of an x86-64 host
X86_64 = ("x86_64", "AMD64")


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def libs(model):
    return {p: load_library(precision=p, model=model) for p in ("double", "float")}


@pytest.fixture(scope="module")
def flat(model):
    return flat_functions(model)


@pytest.fixture(scope="module")
def rows(model, flat):
    """{function: (N, in_total) inputs}, every number a float32 (so that the harness's text
    input reads the same numbers in both precisions)."""
    smp = make_samples(model, N, 0, seed=3)
    return {s.name: smp.rows(s).astype(np.float32).astype(np.float64) for s in flat[0]}


def split(info, rows: np.ndarray) -> dict[str, np.ndarray]:
    """The columns of rows (N, in_total) per input, as the API takes them."""
    return dict(info.split_inputs(rows))


def flatten(info, res, n: int | None) -> np.ndarray:
    """The API's outputs as (N, out_total), row-major as the C."""
    k = 1 if n is None else n
    return np.hstack([np.reshape(res[name], (k, r * c)) for name, r, c in info.outputs])


def test_functions_are_read_from_the_library_and_match_codegen(libs, flat, model):
    specs = [(s.name, s.inputs, s.outputs) for s in flat[0]]
    for lib in libs.values():
        assert [(f.name, f.inputs, f.outputs) for f in lib.functions] == specs
        assert [f.index for f in lib.functions] == list(range(len(specs)))
        assert [(f.in_total, f.out_total) for f in lib.functions] == [(s.in_total, s.out_total) for s in flat[0]]
        assert lib.n == model.n and lib.model_sha256 == model.sha256 and lib.model_name == model.name
        for f in lib.functions:
            assert callable(getattr(lib, f.name))
    assert libs["double"].precision == "double" and libs["float"].precision == "float"


@pytest.mark.parametrize("precision", ["double", "float"])
def test_every_function_single_and_batch_equal_the_c_harness_bit_for_bit(libs, rows, precision):
    lib = libs[precision]
    exe = ensure_built()
    dt = np.float64 if precision == "double" else np.float32
    for info in lib.functions:
        x = rows[info.name]
        c_out, c_status = run_harness(exe, info.name, precision, x)
        batch = getattr(lib, info.name)(**split(info, x))
        assert batch["status"].shape == (N,) and np.array_equal(batch["status"], c_status), info.name
        for name, _r, _c in info.outputs:
            assert batch[name].shape == (N,) + info.output_shape(name) and batch[name].dtype == dt, (info.name, name)
        got = flatten(info, batch, N)
        assert np.array_equal(got, c_out.astype(dt)), info.name      # %.17g / %.9g round-trip
        singles = []
        for k in range(N):
            one = getattr(lib, info.name)(*[v[k] for v in split(info, x).values()])
            assert type(one["status"]) is Status and one["status"] == c_status[k]
            for name, _, _ in info.outputs:
                assert one[name].shape == info.output_shape(name)
            singles.append(flatten(info, one, None)[0])
        assert np.array_equal(np.array(singles), got), f"{info.name}: batch differs from a loop of single calls"


@pytest.mark.skipif(platform.machine() not in X86_64, reason="README: C == CasADi bit for bit in double on x86-64")
def test_every_function_equals_casadi_bit_for_bit_in_double(libs, rows, flat):
    lib = libs["double"]
    for spec in flat[0]:
        x = rows[spec.name]
        got = flatten(lib.info(spec.name), lib.call(spec.name, **split(lib.info(spec.name), x)), N)
        xn = x.copy()
        xn[:, :4] = api_normalized(xn[:, :4])
        cas = eval_casadi(flat[1][spec.name], xn)
        assert got.dtype == cas.dtype == np.float64
        differ = got.view(np.uint64) != cas.view(np.uint64)
        assert not differ.any(), (spec.name, int(differ.sum()), np.abs(got - cas).max())


def test_inputs_by_name_broadcast_and_lists_give_the_same_numbers(libs, rows):
    lib = libs["double"]
    x = rows["sc_nullspace"]
    cols = split(lib.info("sc_nullspace"), x)
    q, S = cols["quat"][0], cols["S"][0]
    by_row = np.array([lib.sc_nullspace(q, cols["phi"][k], S, 3.0, 0.01)["phidot"] for k in range(N)])
    bcast = lib.sc_nullspace(phi=cols["phi"], quat=list(q), S=S, ell=3.0, param=[0.01])["phidot"]
    column = lib.sc_nullspace(q, cols["phi"], S, np.full((N, 1), 3.0), np.full(N, 0.01))["phidot"]
    assert np.array_equal(by_row, bcast) and np.array_equal(by_row, column)
    one = lib.sc_nullspace(q.tolist(), cols["phi"][0].tolist(), S.tolist(), 3, 0.01)
    assert np.array_equal(one["phidot"], by_row[0])
    assert lib.closed_forms([1, 0, 0, 0], cols["phi"][0])["det_A"].shape == ()


@pytest.mark.parametrize("kwargs, match", [
    (dict(phi=np.zeros(6)), r"sc_nullspace: input 'phi' has shape \(6,\), expected shape \(7,\) or \(N, 7\)"),
    (dict(quat=np.zeros((2, 3, 4))), r"input 'quat' has shape \(2, 3, 4\), expected shape \(4,\) or \(N, 4\)"),
    (dict(ell=np.ones((3, 2))), r"input 'ell' has shape \(3, 2\), expected a number or shape \(N,\)"),
    (dict(S="abc"), r"input 'S' must be numbers, shape \(6,\) or \(N, 6\)"),
    (dict(S=[1, 2, [3]]), r"input 'S' must be numbers"),
    (dict(param=1j), r"input 'param' must be numbers"),
    (dict(eps=0.01), r"unknown input 'eps' \(inputs: quat, phi, S, ell, param\)"),
    (dict(phi=np.zeros((3, 7)), S=np.zeros((4, 6))), r"input 'S' has N = 4, input 'phi' N = 3"),
])
def test_bad_input_is_a_value_error_naming_the_input(libs, kwargs, match):
    args = dict(quat=[1.0, 0, 0, 0], phi=np.zeros(7), S=np.eye(6)[0], ell=1.0, param=0.01)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match) as e:
        libs["double"].sc_nullspace(**args)
    assert "\n" not in str(e.value)


def test_missing_and_surplus_inputs_are_value_errors(libs):
    lib = libs["double"]
    with pytest.raises(ValueError, match=r"missing input 'param' \(a number or shape \(N,\)\)"):
        lib.sc_nullspace([1, 0, 0, 0], np.zeros(7), np.eye(6)[0], 1.0)
    with pytest.raises(ValueError, match="3 inputs given, it takes 2"):
        lib.kinematics([1, 0, 0, 0], np.zeros(7), 1.0)
    with pytest.raises(ValueError, match="input 'quat' given twice"):
        lib.kinematics([1, 0, 0, 0], np.zeros(7), quat=[1, 0, 0, 0])
    with pytest.raises(ValueError, match="no function 'sc_foo'"):
        lib.call("sc_foo")


@pytest.mark.parametrize("precision", ["double", "float"])
def test_nonfinite_input_gives_the_status_and_zero_outputs(libs, rows, precision):
    lib = libs[precision]
    for info in lib.functions:
        x = rows[info.name][:6].copy()
        for k, (_name, cols) in enumerate(info.in_slices):
            x[k % 6, cols.start] = (np.nan, np.inf, -np.inf)[k % 3]
        bad = {k % 6 for k in range(len(info.inputs))}
        res = lib.call(info.name, **split(info, x))
        out = flatten(info, res, 6)
        for r in range(6):
            if r in bad:
                assert res["status"][r] == Status.SCT_E_NONFINITE, (info.name, r)
                assert np.all(out[r] == 0), info.name
            else:
                assert res["status"][r] == Status.SCT_OK and np.all(np.isfinite(out[r])), (info.name, r)
        one = lib.call(info.name, **{k: v[0] for k, v in split(info, x).items()})
        assert one["status"] == Status.SCT_E_NONFINITE and np.all(flatten(info, one, None) == 0)
    assert lib.status_string(Status.SCT_E_NONFINITE) == "an input is NaN or infinite"


def test_status_is_an_enum_of_the_header_codes_single_and_batched(libs):
    """One list (codegen.spec.STATUS) names the codes: Status's members are the header's
    SCT_* #defines with their values, a single result's status is a member, a batched one an
    integer array that np.bincount counts and Status(code) decodes."""
    header = (ROOT / "generated" / "sc_teleop.h").read_text()
    for name, value, _ in STATUS:
        assert Status[name] == value and re.search(rf"^#define {name} {value}\b", header, re.M), name
    assert [s.name for s in Status] == [name for name, _, _ in STATUS]
    lib = libs["double"]
    phi = np.zeros((4, 7))
    phi[1, 0] = np.nan
    quat = np.array([[1.0, 0, 0, 0], [1.0, 0, 0, 0], [2.0, 0, 0, 0], [1.0, 0, 0, 0]])
    param = np.array([0.01, 0.01, 0.01, 0.0])
    rb = lib.sc_nullspace(quat, phi, np.eye(6)[0], 1.0, param)
    assert rb["status"].dtype.kind == "i" and rb["status"].shape == (4,)
    assert [Status(int(c)) for c in rb["status"]] == [Status.SCT_OK, Status.SCT_E_NONFINITE, Status.SCT_E_QUAT,
                                                      Status.SCT_E_PARAM]
    assert np.bincount(rb["status"]).tolist() == [1, 1, 1, 1]
    for k in range(4):
        one = lib.sc_nullspace(quat[k], phi[k], np.eye(6)[0], 1.0, param[k])
        assert type(one["status"]) is Status and one["status"] is Status(int(rb["status"][k]))
        assert str(one["status"]) == str(int(rb["status"][k]))      # prints as the number


def test_status_string_is_the_c_text_of_every_code(libs):
    lib = libs["float"]
    c_text = lib._dll.sct_status_string
    for name, value, meaning in STATUS:
        assert lib.status_string(Status[name]) == meaning == c_text(value).decode(), name
    outside = max(s.value for s in Status) + 1
    assert lib.status_string(outside) == c_text(outside).decode() == "unknown status"


def test_a_library_of_another_model_is_refused_naming_both(model):
    other = dataclasses.replace(model, sha256="0" * 64)
    with pytest.raises(BuildError, match=rf"sha256 {model.sha256[:16]}\)?, not from .*sha256 {'0' * 16}") as e:
        load_library(model=other)
    assert "\n" not in str(e.value)
    with pytest.raises(BuildError, match="panda"):
        load_library(model=ROOT / "models" / "panda.toml")
    assert load_library(model=model.path).model_sha256 == model.sha256


def test_second_load_reuses_the_cached_build(libs, monkeypatch):
    path = libs["double"].path
    before = path.stat().st_mtime_ns

    def no_build(*a, **k):
        raise AssertionError("load_library rebuilt a cached library")

    monkeypatch.setattr(build_mod, "build", no_build)
    again = load_library()
    assert again.path == path and path.stat().st_mtime_ns == before
    assert cache_root() in path.parents


def test_evaluator_is_the_same_call_with_preallocated_buffers(libs, rows):
    lib = libs["double"]
    ev = lib.evaluator("sc_pinv")
    x = rows["sc_pinv"]
    ref = lib.sc_pinv(**split(lib.info("sc_pinv"), x))
    for k in range(N):
        ev.inp[:] = x[k]
        assert ev() == ref["status"][k]
        assert np.array_equal(ev.outputs["phidot"], ref["phidot"][k]) and np.array_equal(ev.outputs["w0"], ref["w0"][k])


def test_package_root_exports_the_api(libs):
    assert sc_teleop.load_library is load_library and sc_teleop.Library is Library
    lib = sc_teleop.load_library()
    assert isinstance(lib, sc_teleop.Library) and isinstance(lib.functions[0], sc_teleop.FunctionInfo)
    with pytest.raises(ValueError, match="precision 'half'"):
        sc_teleop.load_library(precision="half")


@pytest.mark.parametrize("precision", ["double", "float"])
def test_out_arrays_receive_the_batch_bit_for_bit(libs, rows, precision):
    """out= writes the batch into the caller's arrays: the same bits as new arrays, the
    result holds the given arrays, and a second call reuses them."""
    lib = libs[precision]
    info = lib.info("sc_nullspace")
    cols = split(info, rows["sc_nullspace"])
    fresh = lib.sc_nullspace(**cols)
    dtype = np.float64 if precision == "double" else np.float32
    out = {"phidot": np.full((N, 7), np.nan, dtype), "w0": np.full((N, 3), np.nan, dtype),
           "status": np.full(N, -1, np.intc)}
    got = lib.sc_nullspace(**cols, out=out)
    for name in ("phidot", "w0"):
        assert got[name] is out[name] or got[name].base is out[name]
        assert np.array_equal(got[name].view(np.uint8), fresh[name].view(np.uint8)), name
    assert got["status"] is out["status"] and np.array_equal(got["status"], fresh["status"])
    partial = lib.sc_nullspace(**cols, out={"w0": out["w0"]}, threads=2)
    assert np.array_equal(partial["phidot"], fresh["phidot"]) and partial["w0"].base is out["w0"]
    assert partial["status"].dtype == fresh["status"].dtype


@pytest.mark.parametrize("out, match", [
    ({"phi": np.zeros((N, 7))}, r"out has 'phi', not an output \(outputs: phidot, w0, status\)"),
    ({"phidot": np.zeros((N, 6))}, r"out\['phidot'\] must be a numpy array of dtype float64 and shape \(40, 7\), "
                                   r"got float64 \(40, 6\)"),
    ({"phidot": np.zeros((N, 7), np.float32)}, r"out\['phidot'\] must be a numpy array of dtype float64"),
    ({"phidot": [[0.0] * 7] * N}, r"out\['phidot'\] must be a numpy array .* got list"),
    ({"status": np.zeros(N, np.int64)}, r"out\['status'\] must be a numpy array of dtype int32 and shape \(40,\)"),
    ({"phidot": np.zeros((7, N)).T}, r"out\['phidot'\] must be C-contiguous and writable"),
])
def test_bad_out_is_a_value_error_naming_the_array(libs, rows, out, match):
    lib = libs["double"]
    cols = split(lib.info("sc_nullspace"), rows["sc_nullspace"])
    with pytest.raises(ValueError, match=match) as e:
        lib.sc_nullspace(**cols, out=out)
    assert "\n" not in str(e.value)


def test_out_is_refused_for_one_evaluation_and_for_an_input_buffer(libs, rows):
    lib = libs["double"]
    with pytest.raises(ValueError, match="out is for a batch"):
        lib.sc_nullspace([1, 0, 0, 0], np.zeros(7), np.eye(6)[0], 1.0, 0.01, out={"phidot": np.zeros(7)})
    phi = np.ascontiguousarray(rows["sc_nullspace"][:, 4:11])
    before = phi.copy()
    with pytest.raises(ValueError, match=r"out\['phidot'\] shares memory with an input"):
        lib.sc_nullspace(quat=[1, 0, 0, 0], phi=phi, S=np.eye(6)[0], ell=1.0, param=0.01, out={"phidot": phi})
    assert np.array_equal(phi, before)


@pytest.mark.parametrize("threads", [1, 2])
def test_staged_inputs_give_the_bytes_of_materialized_ones(libs, threads):
    """Single inputs (used for every row) and strided ones go through buffers of STAGE_ROWS
    rows, several foreign calls per thread: the same bytes as every input as a C-contiguous
    (N, size) array, for N over two buffers and not a multiple of the lanes."""
    lib = libs["double"]
    n = 2 * STAGE_ROWS + 77
    rng = np.random.default_rng(11)
    wide = rng.uniform(-np.pi, np.pi, (n, 9))               # phi as a strided view of wider rows
    phi, ell = wide[:, 1:8], wide[:, 8]
    q, S = np.array([0.5, 0.5, 0.5, 0.5]), np.eye(6)[2]
    assert not phi.flags.c_contiguous and not ell.flags.c_contiguous
    staged = lib.sc_nullspace(q, phi, S, ell, 0.01, threads=threads)
    full = lib.sc_nullspace(np.tile(q, (n, 1)), np.ascontiguousarray(phi), np.tile(S, (n, 1)),
                            np.ascontiguousarray(ell), np.full(n, 0.01))
    for name in ("phidot", "w0", "status"):
        assert np.array_equal(staged[name], full[name]), name
    assert np.array_equal(staged["phidot"].view(np.uint64), full["phidot"].view(np.uint64))
    out = {"phidot": np.empty((n, 7)), "status": np.empty(n, np.intc)}
    into = lib.sc_nullspace(q, phi, S, ell, 0.01, threads=threads, out=out)
    assert into["phidot"].base is out["phidot"] and np.array_equal(into["phidot"], full["phidot"])


@pytest.mark.parametrize("threads", [0, -1, 1.5, True, "2"])
def test_a_bad_thread_count_is_refused_for_one_evaluation_and_a_batch(libs, threads):
    lib = libs["double"]
    q, phi = [1.0, 0.0, 0.0, 0.0], [0.1] * lib.n
    with pytest.raises(ValueError, match="threads must be a positive integer"):
        lib.kinematics(q, phi, threads=threads)
    with pytest.raises(ValueError, match="threads must be a positive integer"):
        lib.kinematics(q, np.full((40, lib.n), 0.1), threads=threads)


def test_an_evaluators_arrays_cannot_be_rebound(libs):
    """The foreign calls hold pointers into the evaluator's arrays: rebinding a name is an
    error (it would silently not be read); writing into the arrays is how to feed it."""
    lib = libs["double"]
    for ev in (lib.evaluator("kinematics"), lib.evaluator("kinematics", n=40)):
        with pytest.raises(TypeError):
            ev.inputs["phi"] = np.zeros_like(ev.inputs["phi"])
        with pytest.raises(TypeError):
            ev.outputs["p_e"] = np.zeros_like(ev.outputs["p_e"])
    ev = lib.evaluator("kinematics", n=40)
    ev.inputs["quat"][:] = [1.0, 0.0, 0.0, 0.0]
    ev.inputs["phi"][:] = 0.2
    assert (ev() == 0).all()
    one = lib.kinematics([1.0, 0.0, 0.0, 0.0], [0.2] * lib.n)
    assert np.array_equal(ev.outputs["p_e"][7].view(np.uint64), one["p_e"].view(np.uint64))


def test_the_batch_thread_pools_end_with_the_library(model):
    with load_library(model=model) as lib:
        lib.kinematics([1.0, 0.0, 0.0, 0.0], np.full((200, lib.n), 0.1), threads=2)
        assert any(t.name.startswith("sc_teleop-batch") for t in threading.enumerate())
    assert not lib._pools
    lib.kinematics([1.0, 0.0, 0.0, 0.0], np.full((200, lib.n), 0.1), threads=1)     # still usable, one thread
