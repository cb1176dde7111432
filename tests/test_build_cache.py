"""Build folders are keyed by what they are built from: reused for the same sources in the
same place, distinct for other contents or another place (CMake binds a build folder to its
source paths), and pruned to the newest few of each kind."""

from __future__ import annotations

import os
import shutil

from sc_teleop.harness import paths
from sc_teleop.harness.build import build_dir
from sc_teleop.harness.paths import SHIPPED_GENERATED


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
