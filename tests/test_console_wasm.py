"""The operator console's build and its WebAssembly module: a page that stands on its own,
a module that imports nothing and gives the x86-64 double build's bits on the compare's
input sets, and the page's replay of the paper's run 2 equal to `sc-teleop reproduce`'s C
back end (the browser itself: tests/test_console_browser.py)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from conftest import REPORTS

from sc_teleop.harness.build import build
from sc_teleop.harness.console import build as console_build
from sc_teleop.harness.console.build import STATIC, WASM
from sc_teleop.harness.paper.claims import paper_runs
from sc_teleop.harness.paper.simulate import simulate
from sc_teleop.harness.paths import CONSOLE_SOURCES, SHIPPED_GENERATED
from sc_teleop.harness.targets.wasm import wasm_rows
from sc_teleop.symbolic.defaults import DEFAULT_DT

pytestmark = pytest.mark.requires("clang-wasm", "node")

CLI = [sys.executable, "-m", "sc_teleop.harness.cli"]
#: the page's replay against the simulator's C back end over the first 10 s of run 2 [rad]
RUN2_TOL = 1e-9
RUN2_T = 10.0


@pytest.fixture(scope="module")
def page(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("console") / "page"
    r = subprocess.run([*CLI, "console", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert f"wrote {out / 'index.html'}" in r.stdout
    return out


def node(*args) -> str:
    r = subprocess.run(["node", str(CONSOLE_SOURCES / "node_run.js"), *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_the_page_stands_on_its_own(page):
    names = {p.name for p in page.iterdir()}
    assert set(STATIC) | {"model.js", "sct_module.js", WASM} <= names
    html = (page / "index.html").read_text()
    refs = re.findall(r'(?:src|href)="([^"]+)"', html)
    assert refs, "index.html loads its scripts"
    for ref in refs:
        assert not re.match(r"^[a-z]+://|^//", ref), f"index.html fetches {ref}"
        assert (page / ref).is_file(), f"index.html names {ref}, not in the folder"
    for f in page.glob("*.js"):
        text = f.read_text()
        assert not re.search(r"\b(fetch|import)\s*\(|XMLHttpRequest", text), f"{f.name} loads something at run time"


def test_the_module_imports_nothing(page):
    js = ("const m = new WebAssembly.Module(require('fs').readFileSync(process.argv[1]));"
          "console.log(JSON.stringify({imports: WebAssembly.Module.imports(m), "
          "exports: WebAssembly.Module.exports(m).map(e => e.name)}))")
    r = subprocess.run(["node", "-e", js, str(page / WASM)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["imports"] == []
    assert {"memory", "sct_d_call", "sct_console_step"} <= set(info["exports"])


def test_the_module_is_compiled_once_per_content(tmp_path, monkeypatch):
    """The same sources in another folder give the cached module, copied (no clang run); a
    failed compile is not cached (it fails again, compiling again)."""
    runs = []
    real = subprocess.run

    def spy(cmd, *args, **kwargs):
        if "-o" in cmd:
            runs.append(cmd)
        return real(cmd, *args, **kwargs)

    monkeypatch.setattr(console_build.subprocess, "run", spy)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first = console_build.compile_wasm(SHIPPED_GENERATED, tmp_path / "a")     # compiled, or cached by another test
    gen = tmp_path / "generated"
    shutil.copytree(SHIPPED_GENERATED, gen)
    runs.clear()
    second = console_build.compile_wasm(gen, tmp_path / "b")
    assert runs == [] and second.read_bytes() == first.read_bytes()
    # broken in the header every source includes: each translation unit fails at once
    header = gen / "sc_teleop.h"
    header.write_text(header.read_text() + "\nint sct_broken(void) { return ; ; ) }\n")
    for k in (1, 2):
        with pytest.raises(console_build.ConsoleError, match="clang for wasm32 failed"):
            console_build.compile_wasm(gen, tmp_path / "b")
        assert len(runs) == k
    assert second.read_bytes() == first.read_bytes(), "a failed compile leaves the page's module"


def test_the_module_gives_the_x86_64_bits_on_the_compare_inputs():
    (row,) = wasm_rows(samples=200, near=20)
    print(f"{row.target}: {row.identical} of {row.total} values bit-identical to x86-64 ({row.note})")
    assert row.ran, row.note
    assert row.bit_identical, {k: v for k, v in row.extra["per_function"].items() if v[0] != v[1]}
    assert row.batch_bit_identical, f"batch entries vs per-call: {row.batch_identical} / {row.total}"
    (line,) = [ln for ln in (REPORTS / "targets.md").read_text().splitlines() if ln.startswith(f"| {row.target} | ")]
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[10] == f"{row.flash:,}", "stale module size: rerun `sc-teleop targets --report harness/reports/targets.md`"


def test_the_page_replays_run_2_as_reproduce_does(page, model):
    """The page's replay (sim.js SCT.replay: sct_loop_step in the module) against the
    simulator's C back end (the generated C through the Python API, simulate.py's RK4)."""
    spec = paper_runs(t_max=RUN2_T)["run2"]
    ref = simulate(model, spec, DEFAULT_DT, "c")
    steps = len(ref.t) - 1
    got = json.loads(node(page, "replay", "run2", steps))
    x = np.array(got["x"])
    assert x.shape == ref.x.shape and set(got["states"]) == {"OK"}
    assert np.allclose(got["t"], ref.t, rtol=0, atol=1e-12)
    err_phi = float(np.max(np.abs(x[:, 4:] - ref.x[:, 4:])))
    err_q = float(np.max(np.abs(x[:, :4] - ref.x[:, :4])))
    print(f"run 2, {ref.t[-1]:g} s ({steps} steps): page vs reproduce C back end: "
          f"max |phi difference| {err_phi:.3e} rad, |quat difference| {err_q:.3e}")
    assert ref.t[-1] == pytest.approx(RUN2_T) and err_phi <= RUN2_TOL and err_q <= RUN2_TOL


def test_the_page_loop_gives_teleop_loops_bits_with_the_limits(page, model):
    """pinv into the singularity with the model's limits (3 m/s along x from the default
    start): the page's loop (sct_loop_step in the module) and teleop_loop (the same C on
    x86-64) agree bit for bit, step for step: rate-limited steps, then the same STALLED."""
    start = [0.5] * model.n                                   # teleop_loop's default start
    r = subprocess.run([str(build().parent / "teleop_loop"), "--law", "pinv"], input="1 0 0 0 0 0 3 5000\n",
                       capture_output=True, text=True)
    assert r.returncode == 3, r.stderr
    rows = [line.split() for line in r.stdout.splitlines() if line and not line.startswith("#")]
    n = model.n
    ref_x = np.array([[float(v) for v in row[1 + n:5 + n] + row[1:1 + n]] for row in rows])   # quat, phi
    ref_pd = np.array([[float(v) for v in row[5 + n:5 + 2 * n]] for row in rows[1:]])
    got = json.loads(node(page, "drive", "pinv", 5000, ",".join(map(str, start)), 1, 0, 0, 0, 0, 0, 3))
    assert got["states"] == [row[-1] for row in rows[1:]] and got["states"][-1] == "STALLED"
    assert set(got["states"][:-1]) == {"RATE_LIMITED"}
    x, pd = np.array(got["x"]), np.array(got["phidot"])
    assert x.shape == ref_x.shape and np.array_equal(x.view(np.uint64), ref_x.view(np.uint64))
    assert np.array_equal(pd.view(np.uint64), ref_pd.view(np.uint64))
    print(f"pinv with limits: {len(got['states'])} steps, page == teleop_loop bit for bit, ending {got['states'][-1]}")


def test_console_serves_the_page_on_localhost(page, tmp_path):
    p = subprocess.Popen([*CLI, "console", "--out", str(tmp_path / "p"), "--serve", "--port", "0"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = ""
        while "serving" not in line:
            line = p.stdout.readline()
            assert line or p.poll() is None, p.stderr.read()
        url = re.search(r"http://127\.0\.0\.1:\d+/", line).group(0)
        with urllib.request.urlopen(url + "index.html", timeout=10) as r:
            assert r.status == 200 and b"sct_module.js" in r.read()
        with urllib.request.urlopen(url + WASM, timeout=10) as r:
            assert r.headers["Content-Type"] == "application/wasm"
            assert r.read() == (tmp_path / "p" / WASM).read_bytes()
    finally:
        p.terminate()
        p.wait(timeout=10)


@pytest.mark.parametrize("args, why", [
    (["--port", "70000"], "--port must be 0..65535"),
    (["--generated", "{other}"], "was generated from model"),
])
def test_console_usage_errors_are_one_line(tmp_path, args, why):
    other = tmp_path / "other"
    other.mkdir()
    (other / "sc_teleop.h").write_text('#define SCT_MODEL_NAME "x"\n#define SCT_MODEL_SHA256 "00"\n')
    args = [a.replace("{other}", str(other)) for a in args]
    r = subprocess.run([*CLI, "console", "--out", str(tmp_path / "o"), *args], capture_output=True, text=True)
    assert r.returncode == 2 and why in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_console_without_the_wasm_toolchain_names_the_install(tmp_path):
    env = {**os.environ, "PATH": str(tmp_path)}          # no clang, no wasm-ld on it
    r = subprocess.run([*CLI, "console", "--out", str(tmp_path / "o")], capture_output=True, text=True, env=env)
    assert r.returncode == 2 and "apt-get install clang lld wasi-libc" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
