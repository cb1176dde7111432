"""The Python API over the generated C: the one ctypes binding of ``libsct_shared``.

::

    import sc_teleop
    lib = sc_teleop.load_library()                  # the shipped generated/, double
    r = lib.sc_nullspace(quat, phi, S, ell, param)  # {"phidot": (7,), "w0": (3,), "status": Status.SCT_OK}
    r = lib.sc_nullspace(quat=Q, phi=PHI, S=S, ell=3.0, param=0.01)   # Q (N, 4), PHI (N, 7)

``load_library`` builds the generated C of a folder (default: the shipped ``generated/``)
together with the harness (harness.build, CMake) into the build cache, or reuses the cached
build of the same sources, and loads ``libsct_shared.so``. The cache folder is
``$SC_TELEOP_CACHE`` if set, else ``$XDG_CACHE_HOME/sc-teleop`` or ``~/.cache/sc-teleop``
(harness.paths.cache_root); a build is keyed by the hash of the generated folder and the
harness's C, so it is reused until either changes.

A ``Library`` has one method per function of the header (``kinematics``, ``joint_positions``,
``momentum``, ``gjacobian``, ``closed_forms``, the laws ``pinv``, ``nullspace``, ``sc_pinv``,
``sc_nullspace``, ``dls``), named as in the header without the ``sct_d_``/``sct_f_``
prefix, taking the header's inputs by position or by name. The names, sizes and shapes
come from the library's own function table ``sct_functions`` (emitted from the
Builder functions of symbolic/functions.py), listed by ``Library.functions``.

Inputs, for an input of size s (``lib.functions`` gives s):

* one evaluation: shape (s,) (lists are fine); a scalar input (s = 1) also as a number;
* a batch of N: shape (N, s); a scalar input as (N,) or (N, 1). Inputs of one call may mix
  batched and single ones: a single input is used for every row (broadcast); all batched
  inputs must have the same N. The N evaluations are one call of the batch entry
  ``sct_<p>_call_batch`` (codegen/batch.py: the configurations in SIMD lanes, bit for bit the
  per-call function's results; an input used for every row, or one that is not C-contiguous,
  reaches the C through buffers of STAGE_ROWS rows, a few foreign calls per thread, so no
  input is copied to N rows); ``threads=k`` splits a batch into k chunks of whole blocks
  (multiples of ``Library.lanes`` rows), each evaluated in its own Python thread with its
  own work buffer (ctypes releases the GIL during the foreign call, so the chunks run on k
  cores); every row is evaluated alone, so the results do not depend on k. One evaluation
  calls the per-call function ``sct_<p>_call``.

Outputs: a dict of output name -> numpy array, shape (rows,) for a vector, (rows, cols) for
a matrix (row-major, as the C), () for a 1x1, each with a leading N for a batch, plus
``"status"``: the C's status code, a ``Status`` member (an ``IntEnum`` named after the
header's SCT_* codes, codegen.spec.STATUS) for one evaluation, an int array of N for a batch
(``np.bincount`` counts it, ``Status(code)`` names a code). ``out={name: array}`` gives a
batch arrays to write into instead of new ones (any outputs, and ``"status"`` of dtype
``np.intc``; each C-contiguous, of the library's dtype and the result's shape; the result
holds them): a loop over chunks of a study then reuses its memory, where new arrays of a
large batch cost the operating system's first touch of every page (``sc-teleop bench``
measures both). A nonzero status
(``lib.status_string(code)``, e.g. SCT_E_NONFINITE for a NaN input) comes with all-zero
outputs, as the C API documents; it is not a Python error. A wrong shape, an unknown or
missing input name or a non-numeric input is a ``ValueError`` naming the input and the
expected shape. ``precision="float"`` evaluates the ``sct_f_*`` functions on inputs
rounded to float32 and returns float32 arrays.

For loops that call one function many times with one row at a time (the simulator's RK4),
``Library.evaluator(name)`` gives preallocated input and output buffers and a call with
no conversion (``Evaluator``); ``Library.evaluator(name, n=N, threads=k)`` the same for a
batch of N rows through the batch entry. ``Library.loop_step(law, ...)`` binds the operator loop's
step ``sct_loop_step`` (harness/c/sct_loop.h: law, rate scaling, joint-limit safe stop, RK4
over one control period), the same C that teleop_loop and the console run (``LoopStep``).
"""

from __future__ import annotations

import ctypes
import inspect
import weakref
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from sc_teleop.codegen.spec import STATUS, FunctionSpec, Status
from sc_teleop.harness.build import BuildError, check_generated, ensure_built, generated_dir, shared_library_path
from sc_teleop.symbolic.model import Model, load_model

#: the precisions of the generated C, and the numpy type of each
PRECISIONS = {"double": np.float64, "float": np.float32}
_CTYPE = {"double": ctypes.c_double, "float": ctypes.c_float}
_PREFIX = {"double": "d", "float": "f"}

#: what each status code means (the text sct_status_string is emitted with)
_MEANING: dict[int, str] = {value: meaning for _, value, meaning in STATUS}

#: what an evaluation returns: output name -> np.ndarray, and "status" -> a Status (one
#: evaluation) or an int array of N (a batch)
Result = dict[str, Any]


class _CFunctionInfo(ctypes.Structure):
    """sct_function_info of sc_teleop.h."""

    _fields_ = [
        ("name", ctypes.c_char_p),
        ("n_in", ctypes.c_int),
        ("in_names", ctypes.POINTER(ctypes.c_char_p)),
        ("in_sizes", ctypes.POINTER(ctypes.c_int)),
        ("n_out", ctypes.c_int),
        ("out_names", ctypes.POINTER(ctypes.c_char_p)),
        ("out_rows", ctypes.POINTER(ctypes.c_int)),
        ("out_cols", ctypes.POINTER(ctypes.c_int)),
        ("in_total", ctypes.c_int),
        ("out_total", ctypes.c_int),
    ]


@dataclass(frozen=True)
class FunctionInfo(FunctionSpec):
    """One function of the library's table: a codegen.spec.FunctionSpec (its inputs (name,
    size) and outputs (name, rows, cols) in declared order, their totals and slices) with its
    index for ``sct_<p>_call``."""

    index: int = -1

    def output_shape(self, name: str) -> tuple[int, ...]:
        """The shape of one evaluation's output ``name``: (), (rows,) or (rows, cols)."""
        for n, r, c in self.outputs:
            if n == name:
                return _shape(r, c)
        raise ValueError(f"{self.name}: no output {name!r} (outputs: {', '.join(n for n, _, _ in self.outputs)})")


#: rows per foreign call of a batch with staged inputs (``Library._run_staged``): a single
#: input's buffer of STAGE_ROWS rows stays in the core's cache
STAGE_ROWS = 2048

#: the work buffers' alignment [bytes]: the batch entries' lane loops load and store whole
#: vectors of the structure-of-arrays block (32 B for AVX's 4 doubles), which run slower when
#: a vector straddles two cache lines
WORK_ALIGN = 64


def _pointers(rows: Sequence[tuple[np.ndarray, int]]) -> ctypes.Array[ctypes.c_void_p]:
    """The C array of pointers a batch entry takes: to row r of each (array, r), in order (one
    entry at least: C has no empty arrays)."""
    return (ctypes.c_void_p * max(len(rows), 1))(*(a.ctypes.data + r * a.strides[0] for a, r in rows))


def _aligned(size: int, dtype: Any) -> np.ndarray:
    """An uninitialised array of ``size`` elements whose data starts at a WORK_ALIGN boundary."""
    item = np.dtype(dtype).itemsize
    raw = np.empty(size + WORK_ALIGN // item, dtype)
    skip = (-raw.ctypes.data % WORK_ALIGN) // item
    return raw[skip:skip + size]


def _shape(rows: int, cols: int) -> tuple[int, ...]:
    if rows == 1 and cols == 1:
        return ()
    return (rows,) if cols == 1 else (rows, cols)


def _expected(size: int) -> str:
    return "a number or shape (N,)" if size == 1 else f"shape ({size},) or (N, {size})"


class Evaluator:
    """One function of the library with preallocated buffers, for hot loops.

    One row (``n`` None): ``inp`` holds the inputs concatenated in declared order
    (``inputs[name]`` are views into it), ``out`` the outputs (``outputs[name]``: views shaped
    as ``FunctionInfo.output_shape``); ``ev()`` evaluates ``out`` from ``inp`` through
    ``sct_<p>_call`` and returns the status.

    A batch of ``n`` rows: ``inputs[name]`` is an (n, size) array, ``outputs[name]`` (n,) +
    the output's shape, ``status`` (n,); ``ev()`` evaluates them through the batch entry
    (``threads``: as ``Library.call``) and returns ``status``."""

    def __init__(self, lib: Library, info: FunctionInfo, n: int | None = None, threads: int = 1):
        dt = PRECISIONS[lib.precision]
        self.info = info
        ins: dict[str, np.ndarray] = {}
        outs: dict[str, np.ndarray] = {}
        # read-only mappings: the foreign calls hold pointers into these arrays, so an array
        # rebound to a name would silently not be read (write into them: ev.inputs["phi"][:] = ...)
        self.inputs: Mapping[str, np.ndarray] = MappingProxyType(ins)
        self.outputs: Mapping[str, np.ndarray] = MappingProxyType(outs)
        if n is not None:
            if n < 0:
                raise ValueError(f"{info.name}: a batch of n = {n} rows")
            ins.update({name: np.zeros((n, s), dt) for name, s in info.inputs})
            flat = [np.zeros((n, r * c), dt) for _, r, c in info.outputs]
            outs.update({name: a.reshape((n,) + _shape(r, c)) for a, (name, r, c) in zip(flat, info.outputs,
                                                                                        strict=True)})
            self.status = np.zeros(n, np.intc)
            plan = lib._batch_plan(info, list(ins.values()), flat, self.status, threads)
            self._batch: tuple[Library, list[_Chunk]] | None = (lib, plan)
            return
        self._batch = None
        self.inp = np.zeros(info.in_total, dt)
        self.out = np.zeros(info.out_total, dt)
        for name, cols in info.in_slices:
            ins[name] = self.inp[cols]
        for (name, cols), (_, r, c) in zip(info.out_slices, info.outputs, strict=True):
            outs[name] = self.out[cols].reshape(_shape(r, c))
        self._call = lib._call
        self._args = (info.index, self.inp.ctypes.data, self.out.ctypes.data)

    def __call__(self) -> Any:
        if self._batch is not None:
            lib, plan = self._batch
            lib._run_plan(self.info, plan)
            return self.status
        status: int = self._call(*self._args)
        return status


@dataclass
class _Chunk:
    """One foreign call of the batch entry: rows ``start`` .. ``start + n`` of the arrays
    (pointer arrays into them), with its own work buffer."""

    start: int
    n: int
    ins: Any
    outs: Any
    status: int
    work: np.ndarray


#: sct_loop_step's states (harness/c/sct_loop.h SCT_LOOP_*), by value
LOOP_STATES = ("OK", "RATE_LIMITED", "JOINT_LIMIT", "SAFE_STOP", "STALLED")
LOOP_OK, LOOP_RATE_LIMITED, LOOP_JOINT_LIMIT, LOOP_SAFE_STOP, LOOP_STALLED = range(len(LOOP_STATES))


def _loop_structs(n: int) -> tuple[type[ctypes.Structure], type[ctypes.Structure], type[ctypes.Structure]]:
    """ctypes mirrors of sct_loop_config, sct_loop_state, sct_loop_result for n joints."""
    D, P = ctypes.c_double, ctypes.POINTER(ctypes.c_double)

    class Config(ctypes.Structure):
        _fields_ = [("law", ctypes.c_int), ("use_float", ctypes.c_int), ("rk4", ctypes.c_int), ("dt", D),
                    ("S", D * 6), ("ell", D), ("param", D), ("phidot_max", P), ("phi_min", P), ("phi_max", P)]

    class State(ctypes.Structure):
        _fields_ = [("quat", D * 4), ("phi", D * n)]

    class Result(ctypes.Structure):
        _fields_ = [("phidot", D * n), ("w0", D * 3), ("scale", D), ("law_status", ctypes.c_int),
                    ("joint", ctypes.c_int)]

    return Config, State, Result


def _shutdown_pools(pools: dict[int, ThreadPoolExecutor]) -> None:
    for pool in pools.values():
        pool.shutdown(wait=True)
    pools.clear()


def _check_threads(threads: object) -> None:
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be a positive integer, got {threads!r}")


def _double_ptr(v: np.ndarray | None) -> Any:
    """A double* into ``v`` (NULL for None)."""
    return None if v is None else v.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


class LoopStep:
    """``sct_loop_step`` of the library for one law and command, with preallocated structs.

    ``step(quat, phi)`` runs one control period of length ``dt`` from (quat, phi) and returns
    the loop state (``LOOP_STATES``); then ``phidot`` holds the (rate-scaled) law's rates at
    the start of the period, ``w0`` the base angular velocity there, ``quat_next`` and
    ``phi_next`` the RK4 prediction of the zero-momentum state at the period's end (equal to
    the start where the step was not taken), ``scale`` the rate-limit factor and
    ``law_status`` the law's status. Limits: arrays of n (None: none), as sct_loop_config;
    ``use_float``: the law evaluated in float (the state stays double)."""

    def __init__(self, lib: Library, law: str, dt: float, S: ArrayLike, ell: float, param: float = 0.0,
                 phidot_max: ArrayLike | None = None, phi_min: ArrayLike | None = None,
                 phi_max: ArrayLike | None = None, rk4: bool = True, use_float: bool = False):
        dll, n = lib._dll, lib.n
        Config, State, Result = _loop_structs(n)
        fn = dll.sct_loop_step
        fn.argtypes = [ctypes.POINTER(Config), ctypes.POINTER(State), ctypes.POINTER(Result)]
        fn.restype = ctypes.c_int
        dll.sct_loop_find_law.argtypes = [ctypes.c_char_p]
        dll.sct_loop_find_law.restype = ctypes.c_int
        index = dll.sct_loop_find_law(law.encode())
        if index < 0:
            raise ValueError(f"no law {law!r} for the loop step (a function quat, phi, S, ell, param -> phidot, w0)")
        self.n = n
        # the limit arrays live as long as the step (the config holds pointers into them)
        self._limits = [None if v is None else np.ascontiguousarray(v, np.float64) for v in (phidot_max, phi_min,
                                                                                             phi_max)]
        for v in self._limits:
            if v is not None and v.shape != (n,):
                raise ValueError(f"a limit needs {n} values, got shape {v.shape}")
        S6 = np.asarray(S, np.float64)
        if S6.shape != (6,):
            raise ValueError(f"S needs 6 values, got shape {S6.shape}")
        self._cfg = Config(law=index, use_float=int(use_float), rk4=int(rk4), dt=float(dt), S=(ctypes.c_double * 6)(*S6),
                           ell=float(ell), param=float(param), phidot_max=_double_ptr(self._limits[0]),
                           phi_min=_double_ptr(self._limits[1]), phi_max=_double_ptr(self._limits[2]))
        self._x, self._r = State(), Result()
        self._args = (ctypes.byref(self._cfg), ctypes.byref(self._x), ctypes.byref(self._r))
        self._fn = fn
        # numpy views of the structs' arrays (no copy per call)
        self._quat = np.ctypeslib.as_array(self._x.quat)
        self._phi = np.ctypeslib.as_array(self._x.phi)
        self.phidot = np.ctypeslib.as_array(self._r.phidot)
        self.w0 = np.ctypeslib.as_array(self._r.w0)
        self.quat_next, self.phi_next = self._quat, self._phi

    @property
    def scale(self) -> float:
        return float(self._r.scale)

    @property
    def law_status(self) -> int:
        return int(self._r.law_status)

    @property
    def joint(self) -> int:
        """The first joint (0-based) that would leave its range (SCT_LOOP_JOINT_LIMIT), else -1."""
        return int(self._r.joint)

    @property
    def config(self) -> dict[str, Any]:
        """The step's sct_loop_config as values: law (table index), use_float, rk4, dt, S, ell,
        param, and the limit arrays (None: none)."""
        c = self._cfg
        return {"law": int(c.law), "use_float": int(c.use_float), "rk4": int(c.rk4), "dt": float(c.dt),
                "S": np.array(list(c.S)), "ell": float(c.ell), "param": float(c.param),
                "phidot_max": self._limits[0], "phi_min": self._limits[1], "phi_max": self._limits[2]}

    def step(self, quat: ArrayLike, phi: ArrayLike) -> int:
        self._quat[:] = quat
        self._phi[:] = phi
        state: int = self._fn(*self._args)
        return state


class Function:
    """A function of the library, called with its inputs by position or by name (see the
    module docstring for shapes); returns the outputs and ``"status"``."""

    def __init__(self, lib: Library, info: FunctionInfo):
        self._lib = lib
        self.info = info
        self.__name__ = info.name
        self.__signature__ = inspect.Signature(
            [inspect.Parameter(n, inspect.Parameter.POSITIONAL_OR_KEYWORD) for n, _ in info.inputs])
        ins = ", ".join(f"{n}[{s}]" for n, s in info.inputs)
        outs = ", ".join(f"{n}[{r}x{c}]" if c > 1 else f"{n}[{r}]" for n, r, c in info.outputs)
        self.__doc__ = (f"sct_{_PREFIX[lib.precision]}_{info.name}({ins}) -> {outs}, status "
                        "(see sc_teleop.h for the meaning of each).")

    def __call__(self, *args: ArrayLike, threads: int = 1, out: dict[str, np.ndarray] | None = None,
                 **kwargs: ArrayLike) -> Result:
        return self._lib.call(self.info.name, *args, threads=threads, out=out, **kwargs)

    def __repr__(self) -> str:
        return f"<sc_teleop function {self.info.name}{self.__signature__}>"


class Library:
    """The generated library of one model in one precision, loaded from ``libsct_shared.so``.

    ``functions``: the FunctionInfo of every function, read from the library's table;
    ``model_sha256``, ``model_name``, ``n`` (joints), ``precision``, ``path``; one method per
    function (``lib.sc_nullspace(...)``, a ``Function``); ``call(name, ...)`` the same by name;
    ``evaluator(name)`` preallocated buffers for hot loops; ``status_string(code)``."""

    def __init__(self, path: str | Path, precision: str = "double"):
        if precision not in PRECISIONS:
            raise ValueError(f"precision {precision!r}: expected one of {', '.join(PRECISIONS)}")
        self.path = Path(path)
        self.precision = precision
        self._dtype = PRECISIONS[precision]
        try:
            self._dll = dll = ctypes.CDLL(str(self.path))
        except OSError as e:
            raise BuildError(f"{self.path}: cannot load ({e})") from None
        dll.sct_shared_model_sha256.restype = ctypes.c_char_p
        dll.sct_status_string.restype = ctypes.c_char_p
        dll.sct_status_string.argtypes = [ctypes.c_int]
        dll.sct_shared_model_name.restype = ctypes.c_char_p
        self.model_sha256: str = dll.sct_shared_model_sha256().decode()
        self.model_name: str = dll.sct_shared_model_name().decode()
        self.n: int = dll.sct_shared_n_joints()
        p = _PREFIX[precision]
        call = getattr(dll, f"sct_{p}_call")
        call.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
        call.restype = ctypes.c_int
        self._call = call
        batch = getattr(dll, f"sct_{p}_call_batch")
        batch.argtypes = [ctypes.c_int, ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                          ctypes.c_void_p, ctypes.c_long]
        batch.restype = ctypes.c_int
        self._batch = batch
        work = getattr(dll, f"sct_{p}_batch_work")
        work.argtypes = [ctypes.c_int]
        work.restype = ctypes.c_long
        #: configurations per block of the batch entries (SCT_<P>_BATCH_LANES)
        self.lanes: int = getattr(dll, f"sct_shared_batch_lanes_{p}")()
        self._pools: dict[int, ThreadPoolExecutor] = {}
        # the batch's thread pools end with the library (or its close())
        self._finalizer = weakref.finalize(self, _shutdown_pools, self._pools)
        table = (_CFunctionInfo * dll.sct_shared_n_functions()).in_dll(dll, "sct_functions")
        self.functions: list[FunctionInfo] = []
        for index, t in enumerate(table):
            info = FunctionInfo(
                name=t.name.decode(), index=index,
                inputs=tuple((t.in_names[i].decode(), t.in_sizes[i]) for i in range(t.n_in)),
                outputs=tuple((t.out_names[i].decode(), t.out_rows[i], t.out_cols[i]) for i in range(t.n_out)))
            if (info.in_total, info.out_total) != (t.in_total, t.out_total):
                raise BuildError(f"{self.path}: the table's totals of {info.name} do not match its sizes")
            self.functions.append(info)
        self._work = [int(work(f.index)) for f in self.functions]
        self._info = {f.name: f for f in self.functions}
        reserved = set(dir(type(self))) | set(vars(self))
        for info in self.functions:
            if info.name in reserved:
                raise BuildError(f"{self.path}: function name {info.name!r} clashes with a Library attribute")
            setattr(self, info.name, Function(self, info))

    def __repr__(self) -> str:
        return (f"<sc_teleop Library {self.precision}, n = {self.n}, model sha256 {self.model_sha256[:16]}, "
                f"{len(self.functions)} functions: {', '.join(self._info)}>")

    def info(self, name: str) -> FunctionInfo:
        """The FunctionInfo of ``name``."""
        try:
            return self._info[name]
        except KeyError:
            raise ValueError(f"no function {name!r} (functions: {', '.join(self._info)})") from None

    def status_string(self, code: int) -> str:
        """What a status code means: its text in codegen.spec.STATUS, from which the C's
        sct_status_string is emitted; a code outside the list gets the C's answer for it."""
        code = int(code)
        if code in _MEANING:
            return _MEANING[code]
        answer: bytes = self._dll.sct_status_string(code)
        return answer.decode()

    def close(self) -> None:
        """Shut the batch's thread pools down (also done when the library is collected); a
        later threaded batch starts new ones."""
        _shutdown_pools(self._pools)

    def __enter__(self) -> Library:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def evaluator(self, name: str, n: int | None = None, threads: int = 1) -> Evaluator:
        """Preallocated buffers and a conversion-free call of ``name``, one row or (``n``) a
        batch of n rows (see Evaluator)."""
        return Evaluator(self, self.info(name), n, threads)

    def loop_step(self, law: str, dt: float, S: ArrayLike, ell: float, param: float = 0.0, **limits: Any) -> LoopStep:
        """The operator loop's step over ``law`` (see LoopStep; ``limits``: phidot_max,
        phi_min, phi_max, rk4, use_float)."""
        return LoopStep(self, law, dt, S, ell, param, **limits)

    def call_rows(self, name: str, rows: np.ndarray, threads: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """N evaluations of ``name`` from ``rows`` (N, in_total), the inputs concatenated in
        declared order, through the batch entry (``threads``: as ``call``): (outputs
        concatenated (N, out_total), status (N,))."""
        info = self.info(name)
        with np.errstate(over="ignore", invalid="ignore"):
            rows = np.ascontiguousarray(rows, dtype=self._dtype)
        if rows.ndim != 2 or rows.shape[1] != info.in_total:
            raise ValueError(f"{name}: rows have shape {rows.shape}, expected (N, {info.in_total})")
        ins = [np.ascontiguousarray(rows[:, cols]) for _, cols in info.in_slices]
        outs, status = self._run(info, ins, rows.shape[0], threads)
        return (np.hstack(outs) if outs else np.empty((rows.shape[0], 0), self._dtype)), status

    def _run(self, info: FunctionInfo, ins: list[np.ndarray], n: int, threads: int,
             out: dict[str, np.ndarray] | None = None) -> tuple[list[np.ndarray], np.ndarray]:
        """The batch entry on ``ins`` (contiguous (n, size) arrays, declared order): (each
        output as (n, rows * cols), status (n,)), written into the arrays of ``out`` where
        it gives them (``_out_arrays``)."""
        outs, status = self._outputs(info, n, out)
        self._run_plan(info, self._batch_plan(info, ins, outs, status, threads))
        return outs, status

    def _outputs(self, info: FunctionInfo, n: int, out: dict[str, np.ndarray] | None) -> tuple[list[np.ndarray], np.ndarray]:
        """The arrays a batch of n writes: (each output as (n, rows * cols), status (n,)), the
        caller's where ``out`` gives them (``_out_arrays``), else new ones."""
        given = self._out_arrays(info, n, out or {})
        outs = [given.get(name, np.empty((n, r * c), self._dtype)) for name, r, c in info.outputs]
        return outs, given.get("status", np.empty(n, np.intc))

    def _out_arrays(self, info: FunctionInfo, n: int, out: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The caller's output arrays of a batch of n as the batch entry writes them ((n,
        rows * cols) views, status (n,) of C int), each checked: a known name, a writable
        C-contiguous numpy array of the library's dtype and the batch's shape (status:
        dtype intc); a ValueError names the first that is not."""
        shapes: dict[str, tuple[tuple[int, ...], np.dtype[Any]]] = {
            name: ((n,) + _shape(r, c), np.dtype(self._dtype)) for name, r, c in info.outputs}
        shapes["status"] = ((n,), np.dtype(np.intc))
        views = {}
        for name, a in out.items():
            if name not in shapes:
                raise ValueError(f"{info.name}: out has {name!r}, not an output (outputs: {', '.join(shapes)})")
            shape, dtype = shapes[name]
            if not isinstance(a, np.ndarray) or a.shape != shape or a.dtype != dtype:
                what = f"{a.dtype} {a.shape}" if isinstance(a, np.ndarray) else type(a).__name__
                raise ValueError(f"{info.name}: out[{name!r}] must be a numpy array of dtype {np.dtype(dtype)} and shape "
                                 f"{shape}, got {what}")
            if not (a.flags.c_contiguous and a.flags.writeable):
                raise ValueError(f"{info.name}: out[{name!r}] must be C-contiguous and writable")
            views[name] = a if name == "status" else a.reshape(n, -1)
        return views

    def _batch_plan(self, info: FunctionInfo, ins: Sequence[np.ndarray], outs: Sequence[np.ndarray],
                    status: np.ndarray, threads: int) -> list[_Chunk]:
        """The foreign calls of one batch: ``threads`` chunks of whole blocks (fewer for a
        small batch), each with pointers into the arrays and a work buffer of its own."""
        plan = []
        for start, m in self._thread_ranges(len(status), threads):
            plan.append(_Chunk(start, m, _pointers([(a, start) for a in ins]), _pointers([(a, start) for a in outs]),
                               status.ctypes.data + start * status.strides[0],
                               _aligned(max(self._work[info.index], 1), self._dtype)))
        return plan

    def _thread_ranges(self, n: int, threads: int) -> list[tuple[int, int]]:
        """(first row, rows) of each thread's part of a batch of n: ``threads`` parts of
        whole blocks (fewer for a small batch)."""
        _check_threads(threads)
        blocks = -(-n // self.lanes)
        per = -(-blocks // min(threads, max(blocks, 1))) * self.lanes if n else 0
        return [(start, min(per, n - start)) for start in range(0, n, per or 1)]

    def _in_pool(self, jobs: list[Any], one: Callable[[Any], int]) -> list[int]:
        """``one`` of every job, each in a thread of its own when there are several."""
        if len(jobs) <= 1:
            return [one(j) for j in jobs]
        pool = self._pools.get(len(jobs))
        if pool is None:
            pool = self._pools[len(jobs)] = ThreadPoolExecutor(max_workers=len(jobs), thread_name_prefix="sc_teleop-batch")
        return list(pool.map(one, jobs))

    def _check_answers(self, info: FunctionInfo, answers: list[int]) -> None:
        bad = [a for a in answers if a != Status.SCT_OK]
        if bad:
            raise RuntimeError(f"{info.name}: the batch entry answered {Status(bad[0]).name} ({_MEANING[bad[0]]})")

    def _run_plan(self, info: FunctionInfo, plan: list[_Chunk]) -> None:
        def one(c: _Chunk) -> int:
            st: int = self._batch(info.index, c.n, c.ins, c.outs, c.status, c.work.ctypes.data, len(c.work))
            return st

        self._check_answers(info, self._in_pool(plan, one))

    def _run_staged(self, info: FunctionInfo, ins: list[tuple[np.ndarray, bool]], n: int, threads: int,
                    out: dict[str, np.ndarray] | None) -> tuple[list[np.ndarray], np.ndarray]:
        """The batch entry on inputs of which some are single rows used for every row or
        not C-contiguous (``ins``: (array, handed over as it is), declared order; a single
        input as (1, size)): each thread evaluates its rows STAGE_ROWS at a time, the staged
        inputs copied into buffers of STAGE_ROWS rows of its own (a single row once), so no
        input is copied to N rows. Every row is evaluated alone: the same bytes as one call."""
        outs, status = self._outputs(info, n, out)

        def one(part: tuple[int, int]) -> int:
            start, rows = part
            stage = [None if direct else np.empty((min(STAGE_ROWS, rows), a.shape[1]), self._dtype)
                     for a, direct in ins]
            for (a, _), b in zip(ins, stage, strict=True):
                if b is not None and a.shape[0] == 1:
                    b[:] = a                                  # a single row, for every row
            work = _aligned(max(self._work[info.index], 1), self._dtype)
            for s0 in range(start, start + rows, STAGE_ROWS):
                m = min(STAGE_ROWS, start + rows - s0)
                src = []
                for (a, _), b in zip(ins, stage, strict=True):
                    if b is not None and a.shape[0] != 1:
                        b[:m] = a[s0:s0 + m]
                    src.append((a, s0) if b is None else (b, 0))
                in_ptr, out_ptr = _pointers(src), _pointers([(o, s0) for o in outs])
                st: int = self._batch(info.index, m, in_ptr, out_ptr, status.ctypes.data + s0 * status.strides[0],
                                      work.ctypes.data, len(work))
                if st != Status.SCT_OK:
                    return st
            return int(Status.SCT_OK)

        self._check_answers(info, self._in_pool(self._thread_ranges(n, threads), one))
        return outs, status

    def call(self, name: str, *args: ArrayLike, threads: int = 1, out: dict[str, np.ndarray] | None = None,
             **kwargs: ArrayLike) -> Result:
        """Evaluate ``name`` on its inputs (by position or by name); a batch through the batch
        entry, split over ``threads`` threads, its outputs into the arrays of ``out`` where it
        gives them; see the module docstring."""
        info = self.info(name)
        _check_threads(threads)       # also for one evaluation, which runs on the calling thread
        names = [n for n, _ in info.inputs]
        if len(args) > len(names):
            raise ValueError(f"{name}: {len(args)} inputs given, it takes {len(names)} ({', '.join(names)})")
        given = dict(zip(names, args, strict=False))     # the rest come by keyword
        for k, v in kwargs.items():
            if k not in names:
                raise ValueError(f"{name}: unknown input {k!r} (inputs: {', '.join(names)})")
            if k in given:
                raise ValueError(f"{name}: input {k!r} given twice")
            given[k] = v
        arrays, batch = [], None
        for (iname, size) in info.inputs:
            if iname not in given:
                raise ValueError(f"{name}: missing input {iname!r} ({_expected(size)})")
            a, rows = self._convert(name, iname, size, given[iname])
            if rows is not None:
                if batch is not None and rows != batch[0]:
                    raise ValueError(f"{name}: input {iname!r} has N = {rows}, input {batch[1]!r} N = {batch[0]} "
                                     f"(batched inputs need the same N)")
                batch = batch or (rows, iname)
            arrays.append(a)
        res: Result = {}
        if batch is None and out is not None:
            raise ValueError(f"{name}: out is for a batch (inputs with a leading N), not one evaluation")
        if batch is None:           # one evaluation: the per-call function
            buf = np.ascontiguousarray(np.concatenate([a.reshape(-1) for a in arrays]), self._dtype)
            one = np.empty(info.out_total, self._dtype)
            st = self._call(info.index, buf.ctypes.data, one.ctypes.data)
            for (oname, cols), (_, r, c) in zip(info.out_slices, info.outputs, strict=True):
                res[oname] = one[cols].reshape(_shape(r, c))
            res["status"] = Status(int(st))
            return res
        n = batch[0]
        for oname, a in (out or {}).items():
            if any(isinstance(a, np.ndarray) and np.may_share_memory(a, i) for i in arrays):
                raise ValueError(f"{name}: out[{oname!r}] shares memory with an input (the batch entry reads "
                                 "the inputs while it writes the outputs)")
        staged = [(a, a.shape[0] == n and a.flags.c_contiguous) for a in arrays]
        if all(direct for _, direct in staged):
            outs, status = self._run(info, arrays, n, threads, out)
        else:
            outs, status = self._run_staged(info, staged, n, threads, out)
        for block, (oname, r, c) in zip(outs, info.outputs, strict=True):
            res[oname] = block.reshape((n,) + _shape(r, c))
        res["status"] = status if out is not None and "status" in out else status.astype(int)
        return res

    def _convert(self, fn: str, name: str, size: int, value: ArrayLike) -> tuple[np.ndarray, int | None]:
        """(value as (rows, size) or (1, size) of the library's type, N or None for one)."""
        try:
            a = np.asarray(value)
        except (TypeError, ValueError):
            a = None
        if a is None or a.dtype.kind not in "iuf":
            what = "ragged or not an array" if a is None else f"dtype {a.dtype}"
            raise ValueError(f"{fn}: input {name!r} must be numbers, {_expected(size)} ({what})")
        if a.dtype != self._dtype:
            with np.errstate(over="ignore", invalid="ignore"):   # a double beyond float's range is inf
                a = a.astype(self._dtype)
        if size == 1 and a.shape in ((), (1,)):
            return a.reshape(1, 1), None
        if size == 1 and (a.ndim == 1 or (a.ndim == 2 and a.shape[1] == 1)):
            return a.reshape(-1, 1), a.shape[0]
        if size > 1 and a.shape == (size,):
            return a.reshape(1, size), None
        if size > 1 and a.ndim == 2 and a.shape[1] == size:
            return a, a.shape[0]
        raise ValueError(f"{fn}: input {name!r} has shape {a.shape}, expected {_expected(size)}")


def load_library(generated: str | Path | None = None, precision: str = "double", *,
                 model: Model | str | Path | None = None) -> Library:
    """The generated C of ``generated`` (default: the shipped ``generated/``) in
    ``precision`` ("double": sct_d_*, "float": sct_f_*), built with the harness into the
    build cache if no build of these sources is cached, and loaded.

    The cache is ``$SC_TELEOP_CACHE`` if that variable is set, else
    ``$XDG_CACHE_HOME/sc-teleop`` (``~/.cache/sc-teleop``); builds are keyed by the hash of
    the generated folder and harness/c, so a second call reuses the first build.

    ``model`` (a Model or a model file): refuse the folder, before building it, unless it
    was generated from that model file (the header's sha256; harness.build.check_generated),
    and the loaded library unless it carries the same hash; a one-line BuildError names both."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision {precision!r}: expected one of {', '.join(PRECISIONS)}")
    gen = generated_dir(generated)
    m = None if model is None else model if isinstance(model, Model) else load_model(model)
    if m is not None:
        check_generated(m, gen)
    ensure_built(False, gen)
    lib = Library(shared_library_path(gen), precision)
    if m is not None:
        if lib.model_sha256 != m.sha256:
            raise BuildError(f"{lib.path} (from {gen}) was generated from model sha256 {lib.model_sha256[:16]}, "
                             f"not from {m.path} ('{m.name}', sha256 {m.sha256[:16]}): run `sc-teleop generate "
                             f"--model {m.path} --out DIR` and load_library(DIR)")
    return lib


class RawFunction:
    """A CasADi evaluation entry ``symbol(const real** arg, real** res, int* iw, real* w,
    int mem)`` of a shared object of its own (a function emitted by codegen.emit outside the
    generated library, e.g. a formulation the float-accuracy diagnosis compares), in
    ``precision``: called with the inputs as vectors, returns the one output (float64)."""

    def __init__(self, path: str | Path, symbol: str, precision: str, n_out: int, sz_w: int):
        self._dtype = PRECISIONS[precision]
        self._ptr = ctypes.POINTER(_CTYPE[precision])
        self._fn = getattr(ctypes.CDLL(str(path)), symbol)
        self.n_out, self.sz_w = n_out, max(sz_w, 1)

    def __call__(self, *inputs: np.ndarray) -> np.ndarray:
        P = self._ptr
        args = [np.ascontiguousarray(a, self._dtype) for a in inputs]
        out, w, iw = np.zeros(self.n_out, self._dtype), np.zeros(self.sz_w, self._dtype), np.zeros(1, np.int32)
        self._fn((P * len(args))(*(a.ctypes.data_as(P) for a in args)), (P * 1)(out.ctypes.data_as(P)),
                 iw.ctypes.data_as(ctypes.POINTER(ctypes.c_int)), w.ctypes.data_as(P), 0)
        return out.astype(np.float64)
