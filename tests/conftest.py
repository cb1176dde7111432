"""Shared fixtures: the default model, its CasADi functions, and test configurations."""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import subprocess
from importlib.util import find_spec
from pathlib import Path

import casadi
import numpy as np
import pytest

from sc_teleop.codegen.emit import emit
from sc_teleop.harness.bench.probe import EIGEN_INSTALL, BenchError, eigen_include
from sc_teleop.harness.campaign.cluster import DASK_INSTALL
from sc_teleop.harness.cli import main as cli_main
from sc_teleop.harness.configs import SingularSearch, random_phi, random_quat
from sc_teleop.harness.console import build as console_wasm
from sc_teleop.harness.dynamics.backend import MUJOCO_INSTALL
from sc_teleop.harness.paths import PACKAGE, SHIPPED_GENERATED, cache_dir, cached_build, tree_hash
from sc_teleop.harness.targets import linux, tools
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.functions import Builder
from sc_teleop.symbolic.model import Model

#: the checkout's committed reports (tests hold them current)
REPORTS = Path(__file__).resolve().parents[1] / "harness" / "reports"

STATE_FUNCTIONS = ("kinematics", "joint_positions", "momentum", "gjacobian", "closed_forms")


# --- tools beyond Python, gcc and cmake ------------------------------------------------------

#: with SC_TELEOP_REQUIRE_ALL=1 (set by .ci/run, which installs every tool) a test whose tool
#: is missing fails instead of skipping: CI never skips silently
REQUIRE_ALL = "SC_TELEOP_REQUIRE_ALL"


def _have_eigen() -> bool:
    try:
        eigen_include()
        return True
    except BenchError:
        return False


#: tool -> (is it installed, the one-line install command)
TOOLS = {
    "arm-none-eabi": (tools.have_m4, f"apt-get install {tools.APT_M4}"),
    "qemu-arm": (linux.have_linux_qemu, f"apt-get install {linux.APT_LINUX}"),
    # the other Linux targets, by their qemu-user binary (linux.LINUX_TARGETS)
    **{t.qemu: (t.available, f"apt-get install {t.apt}") for t in linux.LINUX_TARGETS if t is not linux.ARMHF},
    "qemu-system-arm": (lambda: shutil.which("qemu-system-arm") is not None, "apt-get install qemu-system-arm"),
    "g++": (lambda: shutil.which(os.environ.get("CXX", "c++")) is not None, "apt-get install g++"),
    "eigen": (_have_eigen, EIGEN_INSTALL),
    "pinocchio": (lambda: find_spec("pinocchio") is not None, "pip install pin"),
    "sc-teleop": (lambda: shutil.which("sc-teleop") is not None, "pip install -e ."),
    "ruff": (lambda: find_spec("ruff") is not None, "pip install ruff"),
    "mypy": (lambda: find_spec("mypy") is not None, "pip install mypy"),
    "mujoco": (lambda: find_spec("mujoco") is not None, MUJOCO_INSTALL),
    "dask": (lambda: find_spec("distributed") is not None, DASK_INSTALL),
    # the operator console: its WebAssembly module (clang, lld, wasi-libc), node, a headless browser
    "clang-wasm": (lambda: not console_wasm.missing_toolchain(), f"apt-get install {console_wasm.WASM_APT}"),
    "node": (lambda: shutil.which("node") is not None, "apt-get install nodejs"),
    # the flight C's MISRA C:2012 check and its second compiler of the strict-warning build
    "cppcheck": (lambda: shutil.which("cppcheck") is not None, "apt-get install cppcheck"),
    "clang": (lambda: shutil.which("clang") is not None, "apt-get install clang"),
    # the manual: MkDocs, Material, mkdocstrings (the docs extra, in the test extra)
    "mkdocs": (lambda: all(find_spec(m) is not None for m in ("mkdocs", "material", "mkdocstrings")),
               "pip install -e '.[docs]'"),
    "chromium": (lambda: all(shutil.which(t) for t in ("chromium", "chromedriver")) and find_spec("selenium") is not None,
                 "apt-get install chromium chromium-driver && pip install selenium"),
}


def require(*tools: str) -> None:
    """Skip the calling test (or module) unless every tool is installed; the reason is the
    install command. Under SC_TELEOP_REQUIRE_ALL=1 a missing tool fails the test instead."""
    missing = [t for t in tools if not TOOLS[t][0]()]
    if not missing:
        return
    reason = "; ".join(f"needs {t}: {TOOLS[t][1]}" for t in missing)
    if os.environ.get(REQUIRE_ALL) == "1":
        pytest.fail(f"{reason} ({REQUIRE_ALL}=1: a missing tool is a failure)", pytrace=False)
    pytest.skip(reason, allow_module_level=True)


def pytest_configure(config):
    config.addinivalue_line("markers", "requires(*tools): skip unless the tools (conftest.TOOLS) are installed; "
                                       f"fail instead under {REQUIRE_ALL}=1")
    config.addinivalue_line("markers", "float_trig: asserts float bits that depend on the generated float C computing "
                                       "sin and cos by arithmetic (not the platform libm's sinf/cosf)")


#: the modules that take longest (wall time of each module with a cold build cache), run first:
#: the workers (pytest-xdist, one group each at a time) then end together instead of one of
#: them finishing a long module alone
LONG_FIRST = ("test_shipped_models.py", "test_targets_isa.py", "test_misra.py", "test_console_browser.py",
              "test_wheel.py", "test_mujoco_physics.py", "test_campaign.py", "test_paper_claims.py",
              "test_harness.py", "test_embedded.py", "test_bench.py")
#: modules run on the worker of another module, whose worker-wide data they share (module ->
#: group): the paper's runs at the default step (harness.paper.reproduce.cached_runs)
SHARED_GROUP = {"test_simulator.py": "test_paper_claims.py"}


@pytest.hookimpl(tryfirst=True)     # before pytest-xdist reads the groups
def pytest_collection_modifyitems(session, config, items):
    rank = {name: k for k, name in enumerate(LONG_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))     # stable: each module's order kept
    for item in items:
        item.add_marker(pytest.mark.xdist_group(SHARED_GROUP.get(item.path.name, item.path.name)))


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    for mark in item.iter_markers("requires"):
        require(*mark.args)


def cli_in_process(*argv: str) -> subprocess.CompletedProcess[str]:
    """`sc-teleop ARGV` run by the CLI's main in this process: its exit status (an uncaught
    exception propagates, failing the test), standard output and error. The cases of one
    kind run here by the dozen; a few tests of each command run the real process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = cli_main(list(argv))
        except SystemExit as e:                  # argparse's own exit
            rc = e.code if isinstance(e.code, int) else 1
    return subprocess.CompletedProcess(["sc-teleop", *argv], rc, out.getvalue(), err.getvalue())


def generated_for(model: Model) -> Path:
    """The generated C of ``model`` that every test module and every run shares: the shipped
    folder for the default model, else emitted once into the build cache under a key of the
    model file, the emitter's sources and CasADi's version (harness.build keys a build by its
    folder, so the builds of it are shared too). Read only: a test that changes generated files
    works on a copy."""
    if model.sha256 == load_model().sha256:
        return SHIPPED_GENERATED
    sources = sorted(PACKAGE.glob("symbolic/**/*.py")) + sorted(PACKAGE.glob("codegen/**/*.py"))
    folder = cache_dir("generated", tree_hash(model.sha256, casadi.__version__, *sources))
    return cached_build(folder, lambda: emit(model, folder))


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
    out = f.call(dict(zip(f.name_in(), args, strict=True)))
    return {k: np.array(v) for k, v in out.items()}
