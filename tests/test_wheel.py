"""The package as a user gets it: a wheel installed into a fresh virtual environment, its
commands run from an empty folder outside the checkout.

The venv gets the dependencies (casadi, numpy, ...) from the interpreter that runs the tests,
wherever they live (the system's site-packages or an active venv's), so nothing is downloaded;
sc_teleop itself comes from the wheel, which the test checks.
Every command must work from package data alone and write only where it is told (or
under ./out of the current folder), never into site-packages.
"""

from __future__ import annotations

import os
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import require

REPO = Path(__file__).resolve().parents[1]


def _run(argv, cwd, env, timeout=600) -> subprocess.CompletedProcess:
    r = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{' '.join(map(str, argv))} exited {r.returncode}:\n{r.stdout[-2000:]}\n{r.stderr[-3000:]}"
    return r


def _tree(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in folder.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts}


def _dependency_paths() -> list[str]:
    """The running interpreter's site-packages folders, which hold the wheel's dependencies."""
    paths = [*site.getsitepackages(), site.getusersitepackages()]
    return [p for p in dict.fromkeys(paths) if Path(p).is_dir()]


@pytest.fixture(scope="module")
def wheel_env(tmp_path_factory):
    base = tmp_path_factory.mktemp("wheel")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["SC_TELEOP_CACHE"] = str(base / "cache")
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(base / "dist"), str(REPO)], base, env)
    (whl,) = (base / "dist").glob("sc_teleop-*.whl")
    # A bare venv, then a .pth file naming the running interpreter's site-packages folders:
    # `--system-site-packages` would expose the base interpreter's, which lack the dependencies
    # when the tests run inside a venv. The checkout's own editable install is left out, so the
    # only sc_teleop the venv can import is the wheel's.
    _run([sys.executable, "-m", "venv", str(base / "venv")], base, env)
    py = base / "venv" / "bin" / "python"
    venv_site = Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], base, env).stdout.strip())
    (venv_site / "_sc_teleop_test_deps.pth").write_text("".join(f"{d}\n" for d in _dependency_paths()))
    _run([str(py), "-m", "pip", "install", "-q", "--no-deps", str(whl)], base, env)
    site = Path(_run([str(py), "-c", "import sc_teleop, pathlib; print(pathlib.Path(sc_teleop.__file__).parent)"],
                     base, env).stdout.strip())
    work = base / "empty"
    work.mkdir()
    return {"whl": whl, "py": py, "cli": base / "venv" / "bin" / "sc-teleop", "site": site, "work": work,
            "env": env, "before": _tree(site)}


def test_wheel_installs_one_top_level_package(wheel_env):
    with zipfile.ZipFile(wheel_env["whl"]) as z:
        tops = {n.split("/")[0] for n in z.namelist() if not n.split("/")[0].endswith(".dist-info")}
        top_level = z.read(next(n for n in z.namelist() if n.endswith("dist-info/top_level.txt"))).decode().split()
        names = set(z.namelist())
    assert tops == {"sc_teleop"} and top_level == ["sc_teleop"]
    for data in ("sc_teleop/models/rrc7.toml", "sc_teleop/generated/sc_teleop.h", "sc_teleop/generated/CMakeLists.txt",
                 "sc_teleop/harness/c/sct_harness.c", "sc_teleop/harness/c/CMakeLists.txt",
                 "sc_teleop/harness/bench/sct_bench.c", "sc_teleop/symbolic/MATH.md",
                 "sc_teleop/harness/targets/firmware/fw_main.c", "sc_teleop/harness/targets/firmware/mps2.ld",
                 "sc_teleop/harness/c/sct_loop.c", "sc_teleop/harness/console/index.html",
                 "sc_teleop/harness/console/sct_console.c", "sc_teleop/harness/console/node_run.js"):
        assert data in names, f"{data} is not in the wheel"
    assert not any(n.startswith("sc_teleop/tests/") for n in names)


def test_wheel_is_the_imported_package_and_old_names_are_gone(wheel_env):
    assert str(wheel_env["site"]).startswith(str(wheel_env["py"].parent.parent)), wheel_env["site"]
    for name in ("symbolic", "codegen", "harness"):
        r = subprocess.run([str(wheel_env["py"]), "-c", f"import {name}"], cwd=wheel_env["work"], env=wheel_env["env"],
                           capture_output=True, text=True)
        assert r.returncode != 0 and "ModuleNotFoundError" in r.stderr, f"`import {name}` works in the venv"


def test_wheel_commands_run_from_an_empty_folder(wheel_env):
    cli, work, env = str(wheel_env["cli"]), wheel_env["work"], wheel_env["env"]
    info = _run([cli, "info"], work, env).stdout
    assert "rrc7" in info and "n = 7" in info
    gen = _run([cli, "generate", "--out", "g", "--quiet"], work, env).stdout
    shipped = {p.name: p.read_bytes() for p in (wheel_env["site"] / "generated").iterdir()}
    assert f"generated {len(shipped)} files" in gen
    assert {p.name: p.read_bytes() for p in (work / "g").iterdir()} == shipped, "the emission is the shipped C"
    # the shipped C from package data (the emission above is the same bytes), built once for
    # these commands and the campaign's
    _run([cli, "build"], work, env)
    cmp_ = _run([cli, "compare", "--samples", "200", "--quiet"], work, env).stdout
    assert cmp_.rstrip().splitlines()[-1].endswith(" passed, 0 failed"), cmp_[-500:]
    # the runs cut at 20 s of simulated time: the command from package data, not the paper's numbers
    rep = _run([cli, "reproduce", "--out", "r", "--quiet", "--no-csv", "--t-max", "20"], work, env).stdout
    assert (work / "r" / "reproduce.md").is_file() and (work / "r" / "figures" / "figure1.png").is_file()
    assert "wrote r/reproduce.md" in rep
    assert sorted(p.name for p in work.iterdir()) == ["g", "r"], "a command wrote outside the folders it was given"
    assert _tree(wheel_env["site"]) == wheel_env["before"], "a command wrote into site-packages"


def test_wheel_runs_a_campaign_from_an_empty_folder(wheel_env):
    """The plant's C and the default dispersions ship as package data: a campaign of the wheel
    builds its plant library, runs, stores and reports from a folder of its own."""
    require("mujoco")
    require("dask")
    cli, env = str(wheel_env["cli"]), wheel_env["env"]
    work = wheel_env["work"].parent / "empty_campaign"
    work.mkdir()
    out = _run([cli, "campaign", "--runs", "2", "--duration", "0.5", "--workers", "1", "--out", "c"], work, env).stdout
    assert "stored 3 runs (0 failed)" in out and "report: c/report.md" in out
    assert sorted(p.name for p in (work / "c").iterdir()) == ["campaign.sqlite", "figures", "report.md"]
    assert sorted(p.name for p in work.iterdir()) == ["c"], "a command wrote outside the folder it was given"
    assert _tree(wheel_env["site"]) == wheel_env["before"], "a command wrote into site-packages"


@pytest.mark.requires("clang-wasm", "node")
def test_wheel_console_page_works_from_its_folder_alone(wheel_env):
    """`sc-teleop console --out DIR` from the wheel: the folder holds the whole page, and the
    page's own files (model.js, sct_module.js, sim.js) run the loop with nothing else around."""
    cli, env = str(wheel_env["cli"]), wheel_env["env"]
    work = wheel_env["work"].parent / "console_work"
    work.mkdir()
    out = _run([cli, "console", "--out", "c"], work, env).stdout
    assert "wrote c/index.html" in out
    assert {"index.html", "console.js", "render.js", "sim.js", "model.js", "sct_module.js"} <= {p.name for p in (work / "c").iterdir()}
    alone = wheel_env["work"].parent / "page_alone"
    (work / "c").rename(alone)
    node_run = wheel_env["site"] / "harness" / "console" / "node_run.js"
    r = _run(["node", str(node_run), str(alone), "replay", "run2", "100"], alone, env)
    assert '"states":["OK"' in r.stdout
    assert sorted(p.name for p in work.iterdir()) == [], "the console wrote outside its --out folder"
    assert _tree(wheel_env["site"]) == wheel_env["before"], "a command wrote into site-packages"
