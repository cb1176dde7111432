"""The lane-parallel batch entries (codegen/batch.py) against the per-call functions, bit for
bit: every function, both precisions, on inputs that take every branch of the per-call
wrapper (non-finite values, quaternions on both sides of SCT_QUAT_TOL, rejected params,
results that overflow, angles on both sides of the trig's fast limit), for row counts around
the block size; with the Python API's build (libsct_shared: the real build flags) and with
the generated Makefile at -O2 -march=native (-fopenmp-simd); the argument checks; results
independent of the thread count."""

from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sc_teleop.codegen.spec import QUAT_TOL, Status
from sc_teleop.harness import clib
from sc_teleop.harness.build import build_dir, ensure_built
from sc_teleop.harness.clib import load_library
from sc_teleop.harness.configs import random_phi, random_quat
from sc_teleop.harness.paths import C_SOURCES, SHIPPED_GENERATED
from sc_teleop.symbolic import load_model, trig
from sc_teleop.symbolic.laws import LAW_PARAM

PRECISIONS = ("double", "float")
DTYPE = {"double": np.float64, "float": np.float32}
UINT = {"double": np.uint64, "float": np.uint32}


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def libs(model):
    return {p: load_library(precision=p, model=model) for p in PRECISIONS}


def adversarial_rows(model, info, n: int, precision: str, seed: int = 0) -> np.ndarray:
    """n rows of ``info``'s inputs: random configurations, and rows that take each branch of
    the wrapper and both paths of the trig (table of the precision), mixed in the same blocks."""
    rng = np.random.default_rng(seed)
    S = rng.standard_normal((n, 6))
    cols = {"quat": random_quat(rng, n), "phi": random_phi(rng, n, model.n), "S": S / np.linalg.norm(S, axis=1)[:, None],
            "ell": rng.uniform(0.5, 3.0, (n, 1)), "param": np.full((n, 1), LAW_PARAM.get(info.name, 0.0))}
    names = [name for name, _ in info.inputs]
    rows = np.hstack([cols[name] for name in names]).astype(float)
    off = dict(zip(names, np.cumsum([0] + [s for _, s in info.inputs])[:-1], strict=True))
    phi = slice(off["phi"], off["phi"] + model.n)
    lim = trig.TABLES[precision].fast_limit
    dt = DTYPE[precision]
    edges = [lim, -lim, float(np.nextafter(dt(lim), dt(np.inf))), float(np.nextafter(dt(-lim), dt(-np.inf))),
             float(np.nextafter(dt(lim), dt(0))), 3e6, -7e7, 1e15, -1e16, 1e300]
    for k in range(n):
        kind = k % 9
        if kind == 1:                          # a non-finite input anywhere
            rows[k, rng.integers(rows.shape[1])] = rng.choice([np.nan, np.inf, -np.inf])
        elif kind == 2:                        # angles at and beyond the trig's fast limit
            rows[k, phi] = rng.choice(edges, model.n)
        elif kind == 3:                        # an angle at the limit, the others ordinary
            rows[k, phi.start + rng.integers(model.n)] = rng.choice(edges[:5])
        elif kind == 4:                        # |q|^2 - 1 inside and outside SCT_QUAT_TOL, and q = 0
            q = rows[k, off["quat"]:off["quat"] + 4]
            rows[k, off["quat"]:off["quat"] + 4] = q * np.sqrt(1 + rng.choice([0.9, -0.9, 2.0, -2.0]) * QUAT_TOL) \
                if rng.random() < 0.8 else 0.0
        elif kind == 5 and "param" in off:     # the laws' param rejected, or on the edge
            rows[k, off["param"]] = rng.choice([0.0, -0.01, 1e-300, -0.0])
        elif kind == 6 and "ell" in off:       # results that overflow (SCT_E_SINGULAR)
            big = float(np.finfo(dt).max)
            rows[k, off["ell"]] = big if k % 2 else -big
    with np.errstate(over="ignore"):                # beyond float's range: an infinity, as the API reads it
        return rows.astype(dt).astype(float)


def per_call(lib, name: str, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row by row through the per-call function (sct_<p>_call)."""
    ev = lib.evaluator(name)
    out = np.empty((len(rows), ev.info.out_total), ev.out.dtype)
    st = np.empty(len(rows), int)
    for k, r in enumerate(rows):
        ev.inp[:] = r
        st[k] = ev()
        out[k] = ev.out
    return out, st


@pytest.mark.parametrize("precision", PRECISIONS)
def test_every_batch_entry_is_bit_identical_to_the_per_call_function(libs, model, precision):
    lib = libs[precision]
    B = lib.lanes
    seen = set()
    for info in lib.functions:
        for n in (0, 1, B - 1, B + 1, 3 * B + 7):
            rows = adversarial_rows(model, info, n, precision, seed=n)
            ref, ref_st = per_call(lib, info.name, rows)
            got, st = lib.call_rows(info.name, rows)
            assert got.shape == ref.shape and got.dtype == ref.dtype
            assert np.array_equal(st, ref_st), (info.name, n)
            assert np.array_equal(got.view(UINT[precision]), ref.view(UINT[precision])), (info.name, n)
            seen |= set(st.tolist())
    # the inputs took every branch of the wrapper
    assert seen == {int(s) for s in Status if s <= Status.SCT_E_SINGULAR}, seen


@pytest.mark.parametrize("precision", PRECISIONS)
def test_a_bad_lane_gets_its_status_and_zero_outputs_and_leaves_the_others(libs, model, precision):
    lib = libs[precision]
    info = lib.info("sc_nullspace")
    rows = adversarial_rows(model, info, lib.lanes, precision, seed=5)
    rows[:, 4:] = rows[0, 4:]                  # every lane the same configuration but the quaternion
    rows[:, :4] = [1.0, 0.0, 0.0, 0.0]
    rows[3, 5] = np.nan                         # lane 3: a NaN angle
    rows[4, :4] = 0.0                           # lane 4: q = 0
    rows[5, -1] = 0.0                           # lane 5: eps = 0
    got, st = lib.call_rows("sc_nullspace", rows)
    assert st[3] == Status.SCT_E_NONFINITE and st[4] == Status.SCT_E_QUAT and st[5] == Status.SCT_E_PARAM
    assert not got[3:6].any() and not np.signbit(got[3:6]).any()      # +0.0, as the per-call zero()
    good = np.delete(np.arange(lib.lanes), [3, 4, 5])
    assert (st[good] == Status.SCT_OK).all()
    assert np.array_equal(got[good].view(UINT[precision]), np.repeat(got[:1], len(good), 0).view(UINT[precision]))


@pytest.mark.parametrize("threads", [2, 3])
def test_results_do_not_depend_on_the_thread_count(libs, model, threads):
    lib = libs["double"]
    for name in ("sc_nullspace", "momentum"):
        info = lib.info(name)
        rows = adversarial_rows(model, info, 1000, "double", seed=11)
        one, st1 = lib.call_rows(name, rows)
        many, st = lib.call_rows(name, rows, threads=threads)
        assert np.array_equal(st, st1) and np.array_equal(many.view(np.uint64), one.view(np.uint64)), name
    cols = {"quat": rows[:, :4], "phi": rows[:, 4:11]}
    a, b = lib.momentum(**cols), lib.momentum(**cols, threads=threads)
    assert all(np.array_equal(a[k].view(np.uint64), b[k].view(np.uint64)) for k in a if k != "status")
    with pytest.raises(ValueError, match="threads must be a positive integer"):
        lib.momentum(**cols, threads=0)


def test_batch_evaluator_is_the_batch_entry_with_preallocated_arrays(libs, model):
    lib = libs["double"]
    info = lib.info("dls")
    rows = adversarial_rows(model, info, 77, "double", seed=2)
    ref, ref_st = lib.call_rows("dls", rows)
    ev = lib.evaluator("dls", n=77, threads=2)
    for name, cols in info.in_slices:
        ev.inputs[name][:] = rows[:, cols]
    assert np.array_equal(ev(), ref_st)
    got = np.hstack([ev.outputs[name].reshape(77, -1) for name, _, _ in info.outputs])
    assert np.array_equal(got.view(np.uint64), ref.view(np.uint64))


def test_batch_entry_refuses_bad_arguments_with_the_spec_status(libs):
    lib = libs["double"]
    dll, info = lib._dll, lib.info("sc_nullspace")
    need = dll.sct_d_batch_work(info.index)
    assert need == lib._work[info.index] > 0 and dll.sct_d_batch_work(99) == -1
    n = 5
    ins = [np.zeros((n, s)) for _, s in info.inputs]
    outs = [np.full((n, r * c), 7.0) for _, r, c in info.outputs]
    status = np.full(n, -1, np.intc)
    work = np.zeros(need)
    P = ctypes.c_void_p

    def call(index=info.index, n=n, in_=True, out=True, st=True, w=True, size=need):
        ip = (P * len(ins))(*(a.ctypes.data for a in ins)) if in_ else None
        op = (P * len(outs))(*(a.ctypes.data for a in outs)) if out else None
        return lib._batch(index, n, ip, op, status.ctypes.data if st else None, work.ctypes.data if w else None, size)

    assert call(size=need - 1) == Status.SCT_E_BATCH
    assert call(n=-1) == Status.SCT_E_BATCH
    assert call(in_=False) == call(out=False) == call(st=False) == call(w=False) == Status.SCT_E_BATCH
    assert call(index=SCT_N_FUNCTIONS_OF(lib)) == Status.SCT_E_INDEX
    assert (status == -1).all() and all((o == 7.0).all() for o in outs)        # nothing written
    assert call(n=0, in_=False, out=False, st=False, w=False, size=0) == Status.SCT_OK
    assert call() == Status.SCT_OK and (status == Status.SCT_E_QUAT).all()     # q = 0 in every row
    assert lib.status_string(Status.SCT_E_BATCH) == Status.SCT_E_BATCH.meaning


def SCT_N_FUNCTIONS_OF(lib) -> int:  # noqa: N802 - the header's name
    return len(lib.functions)


def _host_build(tmp: Path, cflags: str) -> Path:
    """sct_harness over the shipped generated/ built by its Makefile with ``cflags``."""
    obj = tmp / "obj"
    subprocess.run(["make", "-s", "-C", str(SHIPPED_GENERATED), "-j2", f"OBJDIR={obj}", f"CFLAGS={cflags}"],
                   check=True, capture_output=True)
    exe = tmp / "sct_harness"
    srcs = [C_SOURCES / f for f in ("sct_harness.c", "sct_parse.c", "sct_batch_rows.c")]
    subprocess.run(["cc", "-std=c99", "-O2", f"-I{SHIPPED_GENERATED}", f"-I{C_SOURCES}", *map(str, srcs),
                    str(obj / "libsc_teleop.a"), "-lm", "-o", str(exe)], check=True, capture_output=True)
    return obj


def _avx2() -> bool:
    try:
        return " avx2" in Path("/proc/cpuinfo").read_text()
    except OSError:
        return False


FUSED = re.compile(r"\svfn?m(add|sub)[a-z0-9]*\s")
#: packed and scalar floating-point arithmetic (AVX encodings) in an x86-64 disassembly
PACKED = re.compile(r"\sv(mul|add|sub|div)p[sd]\s")
SCALAR = re.compile(r"\sv(mul|add|sub|div)s[sd]\s")


def _fused(obj: Path) -> int:
    """Fused multiply-add instructions (vfmadd..., vfmaddsub...) in an x86-64 object."""
    return len(FUSED.findall(subprocess.run(["objdump", "-d", str(obj)], capture_output=True, text=True).stdout))


@pytest.mark.skipif(shutil.which("make") is None or shutil.which("cc") is None or shutil.which("objdump") is None,
                    reason="needs make, cc and objdump")
def test_native_simd_build_of_the_makefile_is_bit_identical_and_vectorized(libs, model, tmp_path):
    """-O2 -march=native through the generated Makefile (which adds the batch files' flags and
    -fopenmp-simd). The batch objects hold no fused multiply-add and give the per-call
    function's bits. GCC 12's SLP vectorizer forms vfmaddsub/vfmsubadd in some per-call
    objects at -march=native on an FMA machine although -std=c99 (and -ffp-contract=off)
    forbid contraction (sct_d_kinematics.o here): there the per-call function's bits are
    those of a build without FMA (for the machine's base ISA, = CasADi), which the batch must
    equal: batch == per-call is compared there with the per-call function of the shared
    harness build, whose per-call objects are for the base ISA (only its batch files get
    -march=native: SCT_BATCH_NATIVE)."""
    obj = _host_build(tmp_path, "-O2 -march=native")
    base = build_dir()
    base_exe = ensure_built()

    def per_call_without_fma(precision: str, name: str, text: str) -> str:
        base_obj = base / "generated" / "CMakeFiles" / "sc_teleop.dir" / f"sct_{precision[0]}_{name}.c.o"
        assert _fused(base_obj) == 0, (precision, name)
        return subprocess.run([str(base_exe), "--precision", precision, name], input=text,
                              capture_output=True, text=True, check=True).stdout

    make = subprocess.run(["make", "-n", "-C", str(SHIPPED_GENERATED), f"OBJDIR={tmp_path / 'obj2'}"],
                          capture_output=True, text=True).stdout
    assert "-fopenmp-simd -DSCT_OPENMP_SIMD" in make and "-fno-math-errno -fno-trapping-math" in make
    assert not [o.name for o in obj.glob("*_batch.o") if _fused(o)]
    if _avx2():        # the lane loops are vector code: packed arithmetic, xmm or ymm as -march=native
        for p in ("d", "f"):   # tunes (GCC's znver1 prefers 128-bit vectors, znver3 256-bit ones)
            dis = subprocess.run(["objdump", "-d", str(obj / f"sct_{p}_sc_nullspace_batch.o")], capture_output=True,
                                 text=True).stdout
            assert len(PACKED.findall(dis)) > 1000 and len(SCALAR.findall(dis)) < 100, p
    exe = tmp_path / "sct_harness"
    for precision in PRECISIONS:
        lib = libs[precision]
        for info in lib.functions:
            rows = adversarial_rows(model, info, 3 * lib.lanes + 5, precision, seed=7)
            text = "\n".join(" ".join(repr(float(x)) for x in r) for r in rows) + "\n"
            per, batch = [subprocess.run([str(exe), "--precision", precision, *flag, info.name], input=text,
                                         capture_output=True, text=True, check=True).stdout for flag in ([], ["--batch"])]
            assert batch.count("\n") == len(rows)
            if _fused(obj / f"sct_{precision[0]}_{info.name}.o"):
                per = per_call_without_fma(precision, info.name, text)
            assert batch == per, (precision, info.name)
            ref, ref_st = lib.call_rows(info.name, rows)
            got = np.array([[float(x) for x in line.split()] for line in batch.splitlines()])
            assert np.array_equal(got[:, -1], ref_st), (precision, info.name)
            assert np.array_equal(got[:, :-1].astype(DTYPE[precision]).view(UINT[precision]),
                                  ref.view(UINT[precision])), (precision, info.name)


def test_the_python_api_aligns_its_work_buffers(libs):
    """The lane loops move whole vectors of the work buffer: the Python API hands every
    batch entry a buffer starting at a WORK_ALIGN boundary."""
    lib = libs["double"]
    info = lib.info("sc_nullspace")
    n = 5 * lib.lanes
    ins = [np.zeros((n, size)) for _, size in info.inputs]
    outs = [np.zeros((n, r * c)) for _, r, c in info.outputs]
    for chunk in lib._batch_plan(info, ins, outs, np.zeros(n, np.intc), 3):
        assert chunk.work.ctypes.data % clib.WORK_ALIGN == 0
    for size in (1, 7, 1000, 4097):
        for dtype in (np.float64, np.float32):
            a = clib._aligned(size, dtype)
            assert a.size == size and a.dtype == dtype and a.ctypes.data % clib.WORK_ALIGN == 0
