"""Build folders are keyed by what they are built from: reused for the same sources in the
same place, distinct for other contents or another place (CMake binds a build folder to its
source paths), pruned to the newest few of each kind but never while a process builds or
uses one, and built once however many processes ask for it at the same time."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import generated_for

from sc_teleop.harness import paths
from sc_teleop.harness.build import build_dir
from sc_teleop.harness.paths import PACKAGE, SHIPPED_GENERATED
from sc_teleop.symbolic import load_model


def test_same_folder_same_build_dir_other_place_or_content_another(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    shutil.copytree(SHIPPED_GENERATED, a)
    shutil.copytree(SHIPPED_GENERATED, b)
    assert build_dir(generated=a) == build_dir(generated=a)
    assert build_dir(generated=a) != build_dir(generated=b)                 # same files, another place
    assert build_dir(generated=a) != build_dir(sanitize=True, generated=a)
    before = build_dir(generated=a)
    (a / "sc_teleop.h").write_text((a / "sc_teleop.h").read_text() + "\n")
    assert build_dir(generated=a) != before                                # another content


def test_prune_keeps_the_newest(tmp_path, monkeypatch):
    monkeypatch.setenv(paths.CACHE_ENV, str(tmp_path))
    for k in range(paths.CACHE_KEEP + 3):
        d = paths.cache_dir("probe", f"{k:016d}")
        d.mkdir(parents=True)
        os.utime(d, (1000 + k, 1000 + k))
    paths.prune("probe")
    kept = sorted(p.name for p in (tmp_path / "probe").iterdir())
    assert kept == [f"{k:016d}" for k in range(3, paths.CACHE_KEEP + 3)]


# --- safe in parallel: one build however many processes ask at once ---------------------------

#: the smallest shipped model (n = 6): the cold build the processes share is the shortest
UR5 = PACKAGE / "models" / "ur5.toml"


@pytest.fixture(scope="module")
def ur5_generated() -> Path:
    return generated_for(load_model(UR5))


def _load(generated: Path) -> str:
    return f"import sc_teleop; sc_teleop.load_library({str(generated)!r})"


def _at_once(cmds: list[list[str]], cache: Path) -> list[subprocess.CompletedProcess[str]]:
    env = {**os.environ, paths.CACHE_ENV: str(cache)}
    procs = [subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env) for c in cmds]
    out = []
    for p, c in zip(procs, cmds, strict=True):
        stdout, stderr = p.communicate(timeout=1800)
        out.append(subprocess.CompletedProcess(c, p.returncode, stdout, stderr))
    return out


def test_four_processes_on_a_cold_then_warm_cache_build_once(tmp_path, ur5_generated):
    """Four processes load the library at once on an empty cache, then two load it and two run
    `sc-teleop build` at once on the warm cache: all succeed, one build folder, one build."""
    cache = tmp_path / "cache"
    load = [sys.executable, "-c", _load(ur5_generated)]
    cold = _at_once([load] * 4, cache)
    assert all(r.returncode == 0 for r in cold), [r.stderr[-2000:] for r in cold]
    assert sum(r.stderr.count("building ") for r in cold) == 1, [r.stderr for r in cold]
    assert len([d for d in (cache / "harness").iterdir() if d.is_dir()]) == 1
    cli = [sys.executable, "-m", "sc_teleop.harness.cli", "build", "--generated", str(ur5_generated)]
    warm = _at_once([load] * 2 + [cli] * 2, cache)
    assert all(r.returncode == 0 for r in warm), [r.stderr[-2000:] for r in warm]
    assert sum(r.stderr.count("building ") for r in warm) == 0
    assert len([d for d in (cache / "harness").iterdir() if d.is_dir()]) == 1


def test_cached_build_makes_once_and_again_after_a_failed_make(tmp_path, monkeypatch):
    monkeypatch.setenv(paths.CACHE_ENV, str(tmp_path))
    folder = paths.cache_dir("probe", "0" * 16)
    calls: list[int] = []

    def failing() -> None:
        calls.append(0)
        raise RuntimeError("compile error")

    with pytest.raises(RuntimeError):
        paths.cached_build(folder, failing)
    paths.cached_build(folder, lambda: calls.append(1))
    paths.cached_build(folder, lambda: calls.append(2))
    assert calls == [0, 1]


HOLD = """
import sys
from pathlib import Path
from sc_teleop.harness import paths
folder = paths.cache_dir("probe", "f" * 16)
paths.cached_build(folder, lambda: (folder.mkdir(parents=True, exist_ok=True), (folder / "x").write_text("x")))
print("ready", flush=True)
sys.stdin.readline()
"""


def test_prune_leaves_a_folder_another_process_uses(tmp_path, monkeypatch):
    monkeypatch.setenv(paths.CACHE_ENV, str(tmp_path))
    user = subprocess.Popen([sys.executable, "-c", HOLD], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            env={**os.environ, paths.CACHE_ENV: str(tmp_path)})
    try:
        assert user.stdout is not None and user.stdout.readline().strip() == "ready"
        used = paths.cache_dir("probe", "f" * 16)
        os.utime(used, (1, 1))                                    # the oldest of all
        for k in range(paths.CACHE_KEEP + 2):
            d = paths.cache_dir("probe", f"{k:016d}")
            d.mkdir(parents=True)
            os.utime(d, (1000 + k, 1000 + k))
        paths.prune("probe")
        assert (used / "x").read_text() == "x"
        left = [d for d in (tmp_path / "probe").iterdir() if d.is_dir()]
        assert len(left) == paths.CACHE_KEEP + 1
    finally:
        assert user.stdin is not None
        user.stdin.write("\n")
        user.stdin.flush()
        user.wait(timeout=60)
    paths.prune("probe")                                          # no longer in use: pruned
    assert not used.exists()
