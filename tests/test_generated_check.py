"""Every command that takes --generated checks it against --model (harness.build.check_generated,
the header's SCT_MODEL_SHA256) before it reads anything else of the folder: a folder of
another model is one stderr line naming both, exit 2, no traceback, whether the other model
has another n (ur5, n = 6) or the same n (rrc7_reading_b, n = 7)."""

from __future__ import annotations

import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from sc_teleop.harness.build import GeneratedMismatch, check_generated
from sc_teleop.harness.paths import SHIPPED_GENERATED
from sc_teleop.symbolic import load_model

REPO = Path(__file__).resolve().parents[1]
MODELS = REPO / "models"
UR5, READING_B = MODELS / "ur5.toml", MODELS / "rrc7_reading_b.toml"


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "sc_teleop.harness.cli", *map(str, args)]


@pytest.fixture(scope="module")
def ur5_generated(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ur5") / "generated"
    r = subprocess.run(_cli("generate", "--model", UR5, "--out", out, "--quiet"), capture_output=True, text=True,
                       cwd=REPO, timeout=600)
    assert r.returncode == 0, r.stderr
    return out


def _cases(ur5_gen: Path, empty: Path, tmp: Path) -> dict[str, tuple[list[str], tuple[str, ...]]]:
    """case -> (argv, strings the one error line must contain)."""
    shipped = str(SHIPPED_GENERATED)
    rrc7 = ("'rrc7'",)
    return {
        "compare: ur5 model, rrc7 folder (other n)": (
            _cli("compare", "--model", UR5, "--generated", shipped, "--samples", "5"), rrc7 + (str(UR5), "'ur5'")),
        "compare: reading_b model, shipped folder (same n)": (
            _cli("compare", "--model", READING_B, "--samples", "5"), rrc7 + (str(READING_B), "'rrc7_reading_b'")),
        "compare: default model, ur5 folder": (
            _cli("compare", "--generated", ur5_gen, "--samples", "5"), ("'ur5'", str(ur5_gen), "'rrc7'")),
        "compare: a folder without a header": (
            _cli("compare", "--generated", empty, "--samples", "5"), (str(empty), "no sc_teleop.h")),
        "bench: ur5 model, rrc7 folder": (
            _cli("bench", "--quick", "--model", UR5, "--generated", shipped), rrc7 + (str(UR5),)),
        "bench: default model, ur5 folder": (
            _cli("bench", "--quick", "--generated", ur5_gen), ("'ur5'", "'rrc7'")),
        "bench: reading_b model, shipped folder": (
            _cli("bench", "--quick", "--model", READING_B), rrc7 + (str(READING_B),)),
        "runs: ur5 model, rrc7 folder": (
            _cli("runs", "--model", UR5, "--generated", shipped, "--no-report"), rrc7 + (str(UR5),)),
        "runs: reading_b model, shipped folder": (
            _cli("runs", "--model", READING_B, "--generated", shipped, "--no-report"), rrc7 + (str(READING_B),)),
        "embedded: ur5 model, shipped folder": (
            _cli("embedded", "--model", UR5, "--quiet", "--report", tmp / "embedded.md"), rrc7 + (str(UR5),)),
        "embedded: default model, ur5 folder": (
            _cli("embedded", "--generated", ur5_gen, "--quiet", "--report", tmp / "embedded.md"), ("'ur5'", "'rrc7'")),
    }


@pytest.fixture(scope="module")
def results(ur5_generated, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mismatch")
    empty = tmp / "not-generated"
    empty.mkdir()
    cases = _cases(ur5_generated, empty, tmp)
    with ThreadPoolExecutor(max_workers=4) as pool:
        futs = {k: pool.submit(subprocess.run, argv, capture_output=True, text=True, cwd=tmp, timeout=300)
                for k, (argv, _) in cases.items()}
        return {k: (cases[k][1], f.result()) for k, f in futs.items()}, tmp


CASE_IDS = list(_cases(Path("u"), Path("e"), Path("t")))


@pytest.mark.parametrize("case", CASE_IDS)
def test_mismatched_generated_folder_is_one_line_exit_2(results, case):
    res, tmp = results
    must, r = res[case]
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr[-2000:]
    assert lines[0].startswith("sc-teleop: error: "), lines[0]
    for s in must:
        assert s in lines[0], (s, lines[0])
    assert r.stdout == ""
    assert not (tmp / "embedded.md").exists() and not (tmp / "out").exists(), "a refused command wrote output"


def test_check_accepts_the_folder_of_its_own_model(ur5_generated):
    assert check_generated(load_model(UR5), ur5_generated) == ur5_generated.resolve()
    assert check_generated(load_model(), None) == SHIPPED_GENERATED


def test_check_refuses_another_model_with_the_same_n():
    model = load_model(READING_B)
    assert model.n == load_model().n
    with pytest.raises(GeneratedMismatch, match="rrc7_reading_b"):
        check_generated(model, None)
