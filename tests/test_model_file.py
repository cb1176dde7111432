"""The model file: the shipped models/rrc7.toml, ``sc-teleop info``, and malformed files.

(a) the shipped file parses to the paper's appendix values (symbolic/MODEL.md) plus the
    Reading B reconstruction, and the parsed Model is immutable;
(b) ``sc-teleop info`` / ``info --json`` work and the JSON has exactly the SpaceDyn keys;
(c) malformed files, generated in a temporary folder by editing the shipped file's text,
    are rejected by ``load_model`` with a one-line ``ModelError`` "<file>: <field>: ..." and
    by ``sc-teleop info --model FILE`` with exit status 2, one stderr line, no traceback.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import cli_in_process

import sc_teleop.symbolic as symbolic
from sc_teleop.symbolic import ModelError, load_model

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "models" / "rrc7.toml"
READING_B = REPO / "models" / "rrc7_reading_b.toml"
PI = math.pi

# ---------------------------------------------------------------- the paper's numbers (symbolic/MODEL.md)
M0 = 2469.0
I0_DIAG = [7010.0, 2320.0, 6200.0]
MASSES = [20.0] * 6 + [37.0]
INERTIA_DIAGS = [
    [0.2452, 0.2452, 0.1],
    [0.1, 1.315, 1.315],
    [0.1, 0.7115, 0.7115],
    [0.1464, 0.1464, 0.064],
    [0.1599, 0.1599, 0.064],
    [0.1599, 0.1599, 0.064],
    [0.9652, 0.9652, 0.185],
]
CC_OWN = [[0, 0, -0.2], [0, 0, 0], [0, 0, -0.3], [0, 0, 0], [0, 0, -0.3], [0, 0, 0], [0, 0, 0.05]]
CC_NEXT = [
    [0.12319, 0, 0.2],
    [-0.10795, -0.5461, 0],
    [-0.07938, 0, -0.3],
    [0.07938, 0.5461, 0],
    [-0.0492, 0, -0.3],
    [0.0492, 0, 0.05],
]
# Reading B
QI = [[-PI, 0, -PI / 2]] + [[a, 0, 0] for a in (PI / 2, -PI / 2, -PI / 2, -PI / 2, -PI / 2, PI / 2)]
C0 = [2.0, 0.0, 0.0]
CE = [0.0, 0.0, -0.05]
QE = [0.0, 0.0, 0.0]
RECONSTRUCTED = {
    "base.centroid_to_joint1",
    "links.joint_rpy",
    "end_effector.centroid_to_point",
    "end_effector.point_rpy",
}
JSON_KEYS = {"m0", "I0", "m", "I", "c0", "cc_own", "cc_next", "Qi", "ce", "Qe", "phidot_max", "effort_max", "phi_min", "phi_max",
             "phi_start"}
#: the limits and the start pose the rrc7 files assume (the paper gives none; [provenance] assumed)
RATE_LIMIT, ANGLE_RANGE, START = 1.0, (-1.5 * PI, 1.5 * PI), 0.5
ASSUMED = ("links.rate_limit", "links.angle_range", "links.start")


@pytest.fixture(scope="module")
def shipped():
    return load_model(SHIPPED)


# ============================================================================ (a) shipped model


def test_default_model_is_the_shipped_file(shipped):
    assert Path(symbolic.DEFAULT_MODEL).resolve() == SHIPPED.resolve()
    default = load_model()
    assert default.sha256 == shipped.sha256 == hashlib.sha256(SHIPPED.read_bytes()).hexdigest()
    assert shipped.path == str(SHIPPED)


def test_shipped_model_base_equals_paper_appendix(shipped):
    assert shipped.name == "rrc7"
    assert shipped.m0 == M0
    np.testing.assert_array_equal(shipped.I0, np.diag(I0_DIAG))
    assert shipped.I0.shape == (3, 3)


def test_shipped_model_links_equal_paper_appendix(shipped):
    assert shipped.n == 7 and len(shipped.links) == 7
    for i, link in enumerate(shipped.links):
        assert link.mass == MASSES[i], i + 1
        np.testing.assert_array_equal(link.inertia, np.diag(INERTIA_DIAGS[i]), err_msg=f"I{i + 1}")
        np.testing.assert_array_equal(link.cc_own, CC_OWN[i], err_msg=f"cc(:,{i + 1},{i + 1})")
        if i < 6:
            np.testing.assert_array_equal(link.cc_next, CC_NEXT[i], err_msg=f"cc(:,{i + 1},{i + 2})")
        assert link.joint_type == "revolute"
    assert shipped.links[-1].cc_next is None
    assert shipped.total_mass == pytest.approx(M0 + 6 * 20 + 37, rel=1e-15)


def test_reading_b_model_unknowns_are_model_md_reading_b():
    model = load_model(READING_B)
    for i, link in enumerate(model.links):
        np.testing.assert_allclose(link.Qi, QI[i], rtol=0, atol=1e-15, err_msg=f"Qi(:,{i + 1})")
    np.testing.assert_array_equal(model.c0, C0)
    np.testing.assert_array_equal(model.ce, CE)
    np.testing.assert_array_equal(model.Qe, QE)
    assert set(model.reconstructed) == RECONSTRUCTED


def test_shipped_and_reading_b_models_differ_only_in_reconstructed_fields(shipped):
    """The default model (identified by `sc-teleop identify`) keeps every number
    the paper gives and marks all it changes as reconstructed."""
    b = load_model(READING_B)
    assert set(shipped.reconstructed) == RECONSTRUCTED
    assert shipped.m0 == b.m0 and np.array_equal(shipped.I0, b.I0)
    for la, lb in zip(shipped.links, b.links, strict=True):
        assert la.mass == lb.mass and np.array_equal(la.inertia, lb.inertia)
        assert np.array_equal(la.cc_own, lb.cc_own)
        assert (la.cc_next is None and lb.cc_next is None) or np.array_equal(la.cc_next, lb.cc_next)


@pytest.mark.parametrize("field", ["m0", "I0", "c0", "ce", "Qe", "links", "name", "path"])
def test_model_fields_cannot_be_assigned(shipped, field):
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(shipped, field, getattr(shipped, field))


@pytest.mark.parametrize("field", ["mass", "inertia", "cc_own", "cc_next", "Qi", "joint_type"])
def test_link_fields_cannot_be_assigned(shipped, field):
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(shipped.links[0], field, getattr(shipped.links[0], field))


def _arrays(model):
    yield "I0", model.I0
    yield "c0", model.c0
    yield "ce", model.ce
    yield "Qe", model.Qe
    for i, link in enumerate(model.links, start=1):
        for name in ("inertia", "cc_own", "cc_next", "Qi"):
            a = getattr(link, name)
            if a is not None:
                yield f"links[{i}].{name}", a


def test_model_arrays_are_read_only(shipped):
    names = []
    for name, a in _arrays(shipped):
        names.append(name)
        with pytest.raises(ValueError, match="read-only"):
            a[(0,) * a.ndim] = 1.0
        with pytest.raises(ValueError, match="read-only"):
            a += 0.0
    assert len(names) == 4 + 7 * 4 - 1


def test_model_links_is_a_tuple(shipped):
    assert isinstance(shipped.links, tuple)
    with pytest.raises(TypeError):
        shipped.links[0] = shipped.links[1]  # type: ignore[index]


def test_to_spacedyn_returns_copies(shipped):
    d = shipped.to_spacedyn()
    d["I0"][0][0] = -1.0
    d["m"][0] = -1.0
    assert shipped.I0[0, 0] == I0_DIAG[0] and shipped.links[0].mass == 20.0


# ============================================================================ (b) sc-teleop info


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "sc_teleop.harness.cli", *args],
        capture_output=True, text=True, cwd=cwd or REPO, timeout=60,
    )


def test_cli_info_summarizes_default_model(tmp_path):
    r = _cli("info", cwd=tmp_path)  # the default model is found from any working directory
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    out = r.stdout
    assert "rrc7" in out
    assert "n = 7" in out
    assert "m0 = 2469 kg" in out
    assert "M = 2626 kg" in out
    assert str(SHIPPED) in out
    assert len([ln for ln in out.splitlines() if re.match(r"^\s+\d+\s+(20|37)\s", ln)]) == 7


def _check_spacedyn_json(d: dict, model=None):
    """Keys, shapes and the paper's values; the reconstructed fields against ``model``."""
    model = load_model(SHIPPED) if model is None else model
    assert set(d) == JSON_KEYS
    n = 7
    assert d["m0"] == M0
    assert np.shape(d["I0"]) == (3, 3)
    np.testing.assert_array_equal(d["I0"], np.diag(I0_DIAG))
    assert np.shape(d["m"]) == (n,)
    assert d["m"] == MASSES
    assert np.shape(d["I"]) == (n, 3, 3)
    np.testing.assert_array_equal(d["I"], [np.diag(v) for v in INERTIA_DIAGS])
    assert np.shape(d["c0"]) == (3,)
    np.testing.assert_array_equal(d["c0"], model.c0)
    assert np.shape(d["cc_own"]) == (n, 3)
    np.testing.assert_array_equal(d["cc_own"], CC_OWN)
    assert np.shape(d["cc_next"]) == (n - 1, 3)
    np.testing.assert_array_equal(d["cc_next"], CC_NEXT)
    assert np.shape(d["Qi"]) == (n, 3)
    np.testing.assert_allclose(d["Qi"], [link.Qi for link in model.links], rtol=0, atol=1e-15)
    assert np.shape(d["ce"]) == (3,)
    np.testing.assert_array_equal(d["ce"], model.ce)
    assert np.shape(d["Qe"]) == (3,)
    np.testing.assert_array_equal(d["Qe"], model.Qe)
    assert d["phidot_max"] == [RATE_LIMIT] * n
    assert d["phi_min"] == [ANGLE_RANGE[0]] * n and d["phi_max"] == [ANGLE_RANGE[1]] * n
    assert d["phi_start"] == [START] * n


def test_cli_info_json_has_spacedyn_keys_shapes_and_values(shipped):
    r = _cli("info", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    _check_spacedyn_json(d)
    assert d == json.loads(shipped.to_json())


def test_cli_info_json_explicit_model_equals_default():
    a = _cli("info", "--json")
    b = _cli("info", "--json", "--model", str(SHIPPED))
    assert a.returncode == b.returncode == 0
    assert json.loads(a.stdout) == json.loads(b.stdout)


@pytest.mark.requires("sc-teleop")
def test_console_script_info_json():
    r = subprocess.run(["sc-teleop", "info", "--json"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    _check_spacedyn_json(json.loads(r.stdout))


# ============================================================================ text editing helpers

TEXT = SHIPPED.read_text(encoding="utf-8")


def _segments(text: str) -> list[list]:
    """[[header, [lines]]]: the preamble (header "") and one segment per table header line."""
    segs: list[list] = [["", []]]
    for line in text.splitlines(keepends=True):
        if line.startswith("["):
            segs.append([line.strip(), [line]])
        else:
            segs[-1][1].append(line)
    return segs


def _join(segs) -> str:
    return "".join(line for _, lines in segs for line in lines)


def _find(segs, where) -> int:
    """where: "base", "end_effector", ... or ("links", i) with i 1-based."""
    if isinstance(where, tuple):
        idx = [k for k, (h, _) in enumerate(segs) if h == "[[links]]"]
        return idx[where[1] - 1]
    (k,) = [k for k, (h, _) in enumerate(segs) if h == f"[{where}]"]
    return k


_DROP = object()


def edit(text: str, where, key: str, value=_DROP) -> str:
    """Set (replacing the line, or adding it) or drop (value omitted) `key` in one table."""
    segs = _segments(text)
    k = _find(segs, where)
    lines = segs[k][1]
    pat = re.compile(rf"^{re.escape(key)}\s*=")
    hits = [i for i, ln in enumerate(lines) if pat.match(ln)]
    if value is _DROP:
        assert hits, (where, key)
        del lines[hits[0]]
    elif hits:
        lines[hits[0]] = f"{key} = {value}\n"
    else:
        lines.insert(1, f"{key} = {value}\n")
    return _join(segs)


def drop_tables(text: str, *wheres) -> str:
    segs = _segments(text)
    ks = {_find(segs, w) for w in wheres}
    return _join([s for k, s in enumerate(segs) if k not in ks])


def top_level(text: str, line: str) -> str:
    """Add a top-level key (it must precede the first table header)."""
    segs = _segments(text)
    segs[0][1].append(line + "\n")
    return _join(segs)


def replace_once(text: str, old: str, new: str) -> str:
    assert text.count(old) >= 1, old
    return text.replace(old, new, 1)


def six_joints(text: str) -> str:
    return edit(drop_tables(text, ("links", 7)), ("links", 6), "centroid_to_next_joint")


def five_joints(text: str) -> str:
    return edit(drop_tables(text, ("links", 6), ("links", 7)), ("links", 5), "centroid_to_next_joint")


def no_links(text: str) -> str:
    return drop_tables(text, *[("links", i) for i in range(1, 8)])


# ============================================================================ (c) malformed files

MISSING = object()  # the file is not created


def _bad(id_, make, field):
    return pytest.param(make, field, id=id_)


BAD = [
    # --- missing fields, in each section
    _bad("missing-model.name", lambda t: edit(t, "model", "name"), "model.name"),
    _bad("missing-base.mass", lambda t: edit(t, "base", "mass"), "base.mass"),
    _bad("missing-base.inertia", lambda t: edit(t, "base", "inertia"), "base.inertia"),
    _bad("missing-base.centroid_to_joint1", lambda t: edit(t, "base", "centroid_to_joint1"),
         "base.centroid_to_joint1"),
    _bad("missing-links3.mass", lambda t: edit(t, ("links", 3), "mass"), "links[3].mass"),
    _bad("missing-links2.inertia", lambda t: edit(t, ("links", 2), "inertia"), "links[2].inertia"),
    _bad("missing-links7.centroid_to_joint", lambda t: edit(t, ("links", 7), "centroid_to_joint"),
         "links[7].centroid_to_joint"),
    _bad("missing-links5.joint_rpy", lambda t: edit(t, ("links", 5), "joint_rpy"), "links[5].joint_rpy"),
    _bad("missing-links1.joint_type", lambda t: edit(t, ("links", 1), "joint_type"), "links[1].joint_type"),
    _bad("missing-end_effector.centroid_to_point", lambda t: edit(t, "end_effector", "centroid_to_point"),
         "end_effector.centroid_to_point"),
    _bad("missing-cc_next-middle-link4", lambda t: edit(t, ("links", 4), "centroid_to_next_joint"),
         "links[4].centroid_to_next_joint"),
    # --- missing sections
    _bad("missing-section-model", lambda t: drop_tables(t, "model"), "model"),
    _bad("missing-section-base", lambda t: drop_tables(t, "base"), "base"),
    _bad("missing-section-end_effector", lambda t: drop_tables(t, "end_effector"), "end_effector"),
    _bad("missing-section-links", no_links, "links"),
    # --- shapes
    _bad("vector-length-2-c0", lambda t: edit(t, "base", "centroid_to_joint1", "[2.0, 0.0]"),
         "base.centroid_to_joint1"),
    _bad("vector-length-4-cc_next", lambda t: edit(t, ("links", 2), "centroid_to_next_joint", "[0, 0, 0, 0]"),
         "links[2].centroid_to_next_joint"),
    _bad("vector-length-2-point_rpy", lambda t: edit(t, "end_effector", "point_rpy", "[0.0, 0.0]"),
         "end_effector.point_rpy"),
    _bad("vector-not-a-list", lambda t: edit(t, "end_effector", "centroid_to_point", "0.05"),
         "end_effector.centroid_to_point"),
    _bad("inertia-length-2", lambda t: edit(t, "base", "inertia", "[7010.0, 2320.0]"), "base.inertia"),
    _bad("inertia-3x3-short-row", lambda t: edit(t, ("links", 2), "inertia", "[[1, 0, 0], [0, 1], [0, 0, 1]]"),
         "links[2].inertia[1]"),
    # --- masses
    _bad("zero-mass-link3", lambda t: edit(t, ("links", 3), "mass", "0.0"), "links[3].mass"),
    _bad("negative-mass-base", lambda t: edit(t, "base", "mass", "-2469.0"), "base.mass"),
    _bad("negative-zero-mass", lambda t: edit(t, ("links", 6), "mass", "-0.0"), "links[6].mass"),
    # --- inertias
    _bad("inertia-not-symmetric", lambda t: edit(t, ("links", 2), "inertia",
                                                  "[[0.1, 0.01, 0.0], [0.0, 1.315, 0.0], [0.0, 0.0, 1.315]]"),
         "links[2].inertia"),
    _bad("inertia-negative-diagonal", lambda t: edit(t, ("links", 4), "inertia", "[0.1464, -0.1464, 0.064]"),
         "links[4].inertia"),
    _bad("inertia-zero-diagonal", lambda t: edit(t, "base", "inertia", "[7010.0, 0.0, 6200.0]"), "base.inertia"),
    _bad("inertia-symmetric-indefinite", lambda t: edit(t, ("links", 1), "inertia",
                                                         "[[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]"),
         "links[1].inertia"),
    _bad("inertia-triangle-inequality", lambda t: edit(t, ("links", 1), "inertia", "[0.1, 0.1, 0.5]"),
         "links[1].inertia"),
    _bad("inertia-triangle-inequality-base", lambda t: edit(t, "base", "inertia", "[1000.0, 2000.0, 3100.0]"),
         "base.inertia"),
    # --- joint count
    _bad("five-joints", five_joints, "links"),
    _bad("links-not-array-of-tables", lambda t: top_level(no_links(t), "links = 3"), "links"),
    # --- unknown names
    _bad("unknown-key-links6", lambda t: edit(t, ("links", 6), "colour", '"red"'), "links[6].colour"),
    _bad("unknown-key-base", lambda t: edit(t, "base", "volume", "1.0"), "base.volume"),
    _bad("unknown-key-end_effector", lambda t: edit(t, "end_effector", "ce", "[0, 0, 0]"), "end_effector.ce"),
    _bad("unknown-section", lambda t: t + '\n[gripper]\nmass = 1.0\n', "gripper"),
    _bad("unknown-reconstructed-field", lambda t: replace_once(t, '"links.joint_rpy"', '"links.joint_angles"'),
         "provenance.reconstructed"),
    _bad("section-not-a-table", lambda t: top_level(drop_tables(t, "end_effector"), "end_effector = 1"),
         "end_effector"),
    # --- wrong types
    _bad("string-mass", lambda t: edit(t, ("links", 2), "mass", '"20.0"'), "links[2].mass"),
    _bad("boolean-mass", lambda t: edit(t, "base", "mass", "true"), "base.mass"),
    _bad("boolean-in-vector", lambda t: edit(t, "base", "centroid_to_joint1", "[true, 0.0, 0.0]"),
         "base.centroid_to_joint1[0]"),
    _bad("string-inertia", lambda t: edit(t, "base", "inertia", '"diag"'), "base.inertia"),
    _bad("angle-string-in-non-angle-field", lambda t: edit(t, ("links", 1), "centroid_to_joint", '["pi", 0, 0]'),
         "links[1].centroid_to_joint[0]"),
    _bad("model-name-empty", lambda t: edit(t, "model", "name", '""'), "model.name"),
    _bad("model-name-not-string", lambda t: edit(t, "model", "name", "7"), "model.name"),
    # --- angles
    _bad("bad-angle-string", lambda t: edit(t, ("links", 3), "joint_rpy", '["-pi/2x", 0.0, 0.0]'),
         "links[3].joint_rpy[0]"),
    _bad("bad-angle-word", lambda t: edit(t, ("links", 4), "joint_rpy", '[0.0, "tau", 0.0]'),
         "links[4].joint_rpy[1]"),
    _bad("angle-division-by-zero", lambda t: edit(t, ("links", 2), "joint_rpy", '["pi/0", 0.0, 0.0]'),
         "links[2].joint_rpy[0]"),
    # --- links structure
    _bad("cc_next-on-last-link", lambda t: edit(t, ("links", 7), "centroid_to_next_joint", "[0.0, 0.0, 0.1]"),
         "links[7].centroid_to_next_joint"),
    _bad("unsupported-joint-type", lambda t: edit(t, ("links", 2), "joint_type", '"prismatic"'),
         "links[2].joint_type"),
    # --- non-finite (valid TOML floats)
    _bad("nan-mass", lambda t: edit(t, ("links", 1), "mass", "nan"), "links[1].mass"),
    _bad("inf-mass", lambda t: edit(t, "base", "mass", "inf"), "base.mass"),
    _bad("inf-in-vector", lambda t: edit(t, "base", "centroid_to_joint1", "[2.0, -inf, 0.0]"),
         "base.centroid_to_joint1[1]"),
    _bad("nan-in-inertia", lambda t: edit(t, ("links", 7), "inertia", "[0.9652, nan, 0.185]"),
         "links[7].inertia[1]"),
    _bad("nan-angle", lambda t: edit(t, ("links", 1), "joint_rpy", '["-pi", nan, "-pi/2"]'),
         "links[1].joint_rpy[1]"),
    _bad("integer-too-large-for-float", lambda t: edit(t, "base", "mass", "1" + "0" * 400), "base.mass"),
    # --- joint limits (links[i].rate_limit, links[i].angle_range; provenance.assumed)
    _bad("rate-limit-string", lambda t: edit(t, ("links", 2), "rate_limit", '"fast"'), "links[2].rate_limit"),
    _bad("rate-limit-boolean", lambda t: edit(t, ("links", 2), "rate_limit", "true"), "links[2].rate_limit"),
    _bad("rate-limit-list", lambda t: edit(t, ("links", 2), "rate_limit", "[1.0]"), "links[2].rate_limit"),
    _bad("rate-limit-zero", lambda t: edit(t, ("links", 3), "rate_limit", "0.0"), "links[3].rate_limit"),
    _bad("rate-limit-negative", lambda t: edit(t, ("links", 3), "rate_limit", "-1.0"), "links[3].rate_limit"),
    _bad("rate-limit-inf", lambda t: edit(t, ("links", 4), "rate_limit", "inf"), "links[4].rate_limit"),
    _bad("rate-limit-nan", lambda t: edit(t, ("links", 4), "rate_limit", "nan"), "links[4].rate_limit"),
    _bad("rate-limit-angle-string", lambda t: edit(t, ("links", 4), "rate_limit", '"pi"'), "links[4].rate_limit"),
    _bad("effort-limit-string", lambda t: edit(t, ("links", 2), "effort_limit", '"strong"'), "links[2].effort_limit"),
    _bad("effort-limit-zero", lambda t: edit(t, ("links", 3), "effort_limit", "0.0"), "links[3].effort_limit"),
    _bad("effort-limit-negative", lambda t: edit(t, ("links", 3), "effort_limit", "-5"), "links[3].effort_limit"),
    _bad("effort-limit-inf", lambda t: edit(t, ("links", 4), "effort_limit", "inf"), "links[4].effort_limit"),
    _bad("effort-limit-nan", lambda t: edit(t, ("links", 4), "effort_limit", "nan"), "links[4].effort_limit"),
    _bad("angle-range-not-a-list", lambda t: edit(t, ("links", 5), "angle_range", "3.14"), "links[5].angle_range"),
    _bad("angle-range-one-number", lambda t: edit(t, ("links", 5), "angle_range", "[1.0]"), "links[5].angle_range"),
    _bad("angle-range-three-numbers", lambda t: edit(t, ("links", 5), "angle_range", "[-1.0, 0.0, 1.0]"),
         "links[5].angle_range"),
    _bad("angle-range-lower-equals-upper", lambda t: edit(t, ("links", 6), "angle_range", "[0.5, 0.5]"),
         "links[6].angle_range"),
    _bad("angle-range-lower-above-upper", lambda t: edit(t, ("links", 6), "angle_range", '["pi", "-pi"]'),
         "links[6].angle_range"),
    _bad("angle-range-string-number", lambda t: edit(t, ("links", 7), "angle_range", '["-1", 1.0]'),
         "links[7].angle_range[0]"),
    _bad("angle-range-boolean", lambda t: edit(t, ("links", 7), "angle_range", "[-1.0, true]"),
         "links[7].angle_range[1]"),
    _bad("angle-range-inf", lambda t: edit(t, ("links", 1), "angle_range", "[-inf, 1.0]"), "links[1].angle_range[0]"),
    _bad("angle-range-nan", lambda t: edit(t, ("links", 1), "angle_range", "[-1.0, nan]"), "links[1].angle_range[1]"),
    _bad("angle-range-bad-angle", lambda t: edit(t, ("links", 1), "angle_range", '["-pi/0", "pi"]'),
         "links[1].angle_range[0]"),
    _bad("unknown-key-near-rate_limit", lambda t: edit(t, ("links", 2), "rate_limits", "1.0"), "links[2].rate_limits"),
    _bad("unknown-key-joint_limit", lambda t: edit(t, ("links", 2), "joint_limit", "[-1.0, 1.0]"),
         "links[2].joint_limit"),
    _bad("assumed-unknown-field", lambda t: replace_once(t, '"links.rate_limit"', '"links.rate"'), "provenance.assumed"),
    _bad("assumed-not-a-list", lambda t: edit(t, "provenance", "assumed", '"links.rate_limit"'), "provenance.assumed"),
    # --- the file itself
    _bad("bad-toml-syntax", lambda t: edit(t, "base", "mass", "= 2469.0"), "(toml)"),
    _bad("bad-toml-duplicate-key", lambda t: edit(t, "base", "centroid_to_joint1", "[2.0, 0.0, 0.0]\nmass = 1.0"),
         "(toml)"),
    _bad("non-utf8-bytes", lambda t: t.encode("utf-8").replace(b"# sc-teleop", b"# sc-teleop \xff\xfe", 1),
         "(file)"),
    _bad("missing-file", MISSING, "(file)"),
    _bad("key-with-newline-one-line-message", lambda t: edit(t, "base", '"bad\\nkey"', "1.0"), "base.*"),
]


def _write_case(folder: Path, case_id: str, make) -> Path:
    path = folder / f"{case_id}.toml"
    if make is MISSING:
        return path
    data = make(TEXT)
    if isinstance(data, str):
        assert data != TEXT, case_id
        path.write_text(data, encoding="utf-8")
    else:
        path.write_bytes(data)
    return path


def _case_ids():
    return [p.id for p in BAD]


def test_enough_malformed_cases():
    assert len(BAD) >= 24
    assert len(set(_case_ids())) == len(BAD)


@pytest.mark.parametrize("make, field", BAD)
def test_load_model_rejects_malformed_file_with_one_line_error(tmp_path, request, make, field):
    path = _write_case(tmp_path, request.node.callspec.id, make)
    with pytest.raises(ModelError) as ei:
        load_model(path)
    msg = str(ei.value)
    assert "\n" not in msg and "\r" not in msg, msg
    assert ei.value.path == str(path)
    if field.endswith("*"):  # the exact spelling of the field is not prescribed
        assert msg.startswith(f"{path}: {field[:-1]}"), msg
    else:
        assert msg.startswith(f"{path}: {field}: "), msg
        assert ei.value.field == field
    assert isinstance(ei.value, ValueError)


@pytest.fixture(scope="module")
def cli_results(tmp_path_factory):
    """`sc-teleop info --model FILE` for every case (in this process: conftest.cli_in_process;
    the real process runs in the tests above and in tests/test_model_errors_cli.py)."""
    folder = tmp_path_factory.mktemp("bad_models")
    paths = {p.id: _write_case(folder, p.id, p.values[0]) for p in BAD}
    return {cid: (path, cli_in_process("info", "--model", str(path))) for cid, path in paths.items()}


@pytest.mark.parametrize("make, field", BAD)
def test_cli_info_rejects_malformed_file_with_status_2_and_one_line(cli_results, request, make, field):
    path, r = cli_results[request.node.callspec.id]
    assert "Traceback" not in r.stderr, r.stderr
    assert r.returncode == 2, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("sc-teleop: error: "), lines[0]
    assert f"{path}: {field.rstrip('*')}" in lines[0] if field.endswith("*") else f"{path}: {field}: " in lines[0], lines[0]
    assert r.stdout == ""


# ============================================================================ accepted variants


def _load(tmp_path: Path, text: str):
    p = tmp_path / "variant.toml"
    p.write_text(text, encoding="utf-8")
    return load_model(p)


def test_full_3x3_inertia_is_accepted(tmp_path):
    full = [[7010.0, 150.0, -20.0], [150.0, 2320.0, 35.0], [-20.0, 35.0, 6200.0]]
    text = edit(TEXT, "base", "inertia", json.dumps(full))
    text = edit(text, ("links", 2), "inertia", "[[0.1, 0.0, 0.0], [0.0, 1.315, 0.0], [0.0, 0.0, 1.315]]")
    m = _load(tmp_path, text)
    np.testing.assert_array_equal(m.I0, full)
    np.testing.assert_array_equal(m.links[1].inertia, np.diag(INERTIA_DIAGS[1]))
    assert not m.I0.flags.writeable


def test_planar_lamina_inertia_on_triangle_boundary_is_accepted(tmp_path):
    m = _load(tmp_path, edit(TEXT, ("links", 1), "inertia", "[0.1, 0.1, 0.2]"))
    np.testing.assert_array_equal(m.links[0].inertia, np.diag([0.1, 0.1, 0.2]))


def test_exactly_six_joints_is_accepted(tmp_path):
    m = _load(tmp_path, six_joints(TEXT))
    assert m.n == 6 and m.links[-1].cc_next is None
    r = _cli("info", "--json", "--model", str(tmp_path / "variant.toml"))
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert len(d["m"]) == 6 and len(d["cc_next"]) == 5


def test_angle_strings_and_integers_are_read(tmp_path):
    text = edit(TEXT, ("links", 3), "joint_rpy", '["3*pi/4", "+pi", " - pi / 2 "]')
    text = edit(text, ("links", 4), "joint_rpy", '["0.5*pi", -1, 2.5]')
    text = edit(text, ("links", 5), "mass", "20")
    m = _load(tmp_path, text)
    np.testing.assert_allclose(m.links[2].Qi, [3 * PI / 4, PI, -PI / 2], rtol=0, atol=1e-15)
    np.testing.assert_allclose(m.links[3].Qi, [PI / 2, -1.0, 2.5], rtol=0, atol=1e-15)
    assert m.links[4].mass == 20.0 and isinstance(m.links[4].mass, float)


def test_optional_fields_default(tmp_path):
    text = edit(drop_tables(TEXT, "provenance"), "end_effector", "point_rpy")
    text = edit(text, "model", "description")
    m = _load(tmp_path, text)
    np.testing.assert_array_equal(m.Qe, [0.0, 0.0, 0.0])
    assert m.reconstructed == () and m.source == "" and m.description == ""
