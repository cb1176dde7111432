"""Code generation: checked-in generated/ equals a fresh generation, deterministic,
strict-warning clean, documented, and usable from a plain Makefile."""

from __future__ import annotations

import filecmp
import re
import shutil
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from sc_teleop.codegen import VERSION
from sc_teleop.codegen.api import INLINE_FINITE
from sc_teleop.codegen.emit import emit, flat_functions, tree_digest
from sc_teleop.harness.paths import SHIPPED_GENERATED as GENERATED
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.functions import Builder

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]
FLOAT_STRICT = STRICT + ["-Wdouble-promotion", "-Wfloat-conversion"]


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.is_file())


def test_checked_in_generated_equals_fresh_generation(tmp_path):
    """`sc-teleop generate --out DIR` writes the complete generated/: diff -r is empty."""
    out = tmp_path / "gen"
    r = subprocess.run([sys.executable, "-m", "sc_teleop.harness.cli", "generate", "--out", str(out), "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert _files(out) == _files(GENERATED), "file sets differ"
    match, mismatch, errors = filecmp.cmpfiles(GENERATED, out, _files(out), shallow=False)
    assert not mismatch and not errors, f"differ: {mismatch} {errors} (run `sc-teleop generate`)"


def test_generation_is_deterministic(tmp_path):
    model = load_model()
    emit(model, tmp_path / "a")
    emit(model, tmp_path / "b")
    assert tree_digest(tmp_path / "a") == tree_digest(tmp_path / "b")


def test_header_records_generator_version_and_model_hash():
    model = load_model()
    header = (GENERATED / "sc_teleop.h").read_text()
    assert f'#define SCT_VERSION "{VERSION}"' in header
    assert f'#define SCT_CASADI_VERSION "{ca.__version__}"' in header
    assert f'#define SCT_MODEL_SHA256 "{model.sha256}"' in header
    for p in GENERATED.glob("*.c"):
        assert model.sha256 in p.read_text()[:600], p.name


def test_header_documents_every_function_input_and_output():
    header = (GENERATED / "sc_teleop.h").read_text()
    names = list(Builder(load_model()).functions())
    assert names[:2] == ["kinematics", "joint_positions"] and len(names) == 10
    assert f"#define SCT_N_FUNCTIONS {len(names)}" in header
    for fn in names:
        block = re.search(rf"/\* {fn}: (.*?)\*/", header, re.S)
        assert block, fn
        assert f"int sct_d_{fn}(" in header and f"int sct_f_{fn}(" in header
        assert "[rad" in block.group(1) and "Returns SCT_OK" in block.group(1)


def test_no_malloc_in_generated_code():
    for p in GENERATED.glob("*.c"):
        text = p.read_text()
        assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", text), p.name


@pytest.mark.parametrize("precision", ["d", "f"])
def test_generated_sources_compile_with_strict_warnings(precision):
    flags = FLOAT_STRICT if precision == "f" else STRICT
    files = sorted(GENERATED.glob(f"sct_{precision}_*.c")) + [GENERATED / "sct_info.c"]
    for f in files:
        r = subprocess.run(["gcc", *flags, "-fsyntax-only", "-I", str(GENERATED), str(f)],
                           capture_output=True, text=True)
        assert r.returncode == 0, f"{f.name}:\n{r.stderr[:2000]}"


def test_float_sources_call_no_double_math():
    for p in GENERATED.glob("sct_f_*.c"):
        code = "\n".join(line for line in p.read_text().splitlines() if not line.lstrip().startswith(("/*", "*", "#")))
        assert not re.search(r"(?<![\w.])(sin|cos|sqrt|fabs|fmax)\(", code), p.name
        assert not re.search(r"(?<![\w.])\d+\.\d*(e[+-]?\d+)?(?![\w.f])", code), p.name


TINY_FIRMWARE = r"""
#include <math.h>
#include <stdio.h>
#include "sc_teleop.h"
int main(void)
{
    const sct_f_real quat[4] = {1.0f, 0.0f, 0.0f, 0.0f};
    const sct_f_real phi[SCT_N] = {0.0f, -1.5707964f, 0.0f, 1.5707964f, 0.0f, 1.5707964f, 0.0f};
    const sct_f_real S[6] = {-0.70710677f, 0.0f, -0.70710677f, 0.0f, 0.0f, 0.0f};
    sct_f_real phidot[SCT_N], w0[3];
    int st = sct_f_sc_nullspace(quat, phi, S, 3.0f, 0.01f, phidot, w0);
    printf("%d %.6g %.6g\n", st, (double)phidot[0], (double)phidot[6]);
    return st;
}
"""


def test_plain_makefile_builds_float_library_for_firmware(tmp_path):
    src = tmp_path / "generated"
    shutil.copytree(GENERATED, src)
    r = subprocess.run(["make", "-s", "-j2", "-C", str(src), "PRECISION=float", f"OBJDIR={tmp_path / 'obj'}",
                        "CFLAGS=-O1 " + " ".join(FLOAT_STRICT[1:])], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    (tmp_path / "fw.c").write_text(TINY_FIRMWARE)
    exe = tmp_path / "fw"
    r = subprocess.run(["gcc", "-std=c99", "-I", str(src), str(tmp_path / "fw.c"), str(tmp_path / "obj" / "libsc_teleop.a"),
                        "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True).stdout.split()

    phi1 = [0.0, -1.5707964, 0.0, 1.5707964, 0.0, 1.5707964, 0.0]
    S = [-0.70710677, 0.0, -0.70710677, 0.0, 0.0, 0.0]
    expect = np.array(Builder(load_model()).law("sc_nullspace")([1, 0, 0, 0], phi1, S, 3.0, 0.01)[0]).ravel()
    scale = np.abs(expect).max()
    assert out[0] == "0"
    assert abs(float(out[1]) - expect[0]) < 1e-4 * scale and abs(float(out[2]) - expect[6]) < 1e-4 * scale


def test_generate_for_a_six_joint_model_leaves_out_the_nullspace_laws(tmp_path):
    text = (GENERATED.parent / "models" / "rrc7.toml").read_text()
    # drop link 7: link 6 becomes the last (its cc_next goes, ce takes its place)
    head, _, _ = text.rpartition("[[links]]")
    head = head.replace("centroid_to_next_joint = [0.0492, 0.0, 0.05]\n", "")
    model_file = tmp_path / "six.toml"
    model_file.write_text(head + "[end_effector]\ncentroid_to_point = [0.0492, 0.0, 0.05]\n")
    out = tmp_path / "gen6"
    r = subprocess.run([sys.executable, "-m", "sc_teleop.harness.cli", "generate", "--model", str(model_file),
                        "--out", str(out), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    header = (out / "sc_teleop.h").read_text()
    assert "#define SCT_N 6 " in header
    assert "sct_d_sc_pinv(" in header and "sct_d_sc_nullspace(" not in header
    assert load_model(model_file).sha256 in header


@pytest.mark.parametrize("p", ["d", "f"])
def test_wrappers_check_every_input_and_output_value(p):
    """Each checked wrapper's finiteness tests cover every input value (scalars by value)
    and every output element (1 x 1 outputs too: they are arrays; `det_A - det_A` of the
    pointer would compile and test nothing), inline or, for long arrays, by the loops."""

    api = (GENERATED / f"sct_{p}_api.c").read_text()
    specs, _ = flat_functions(load_model())
    for spec in specs:
        body = api[api.index(f"int sct_{p}_{spec.name}("):]
        body = body[:body.index("\n}\n")]
        tests = re.findall(r"if \(!\((.*)\)\) \{", body)
        assert len(tests) == 2, spec.name
        arrays = ([(n, s, s == 1) for n, s in spec.inputs], [(n, r * c, False) for n, r, c in spec.outputs])
        for group, expr in zip(arrays, tests, strict=True):
            for name, size, scalar in group:
                if scalar:
                    assert f"({name} - {name})" in expr, (spec.name, name)
                elif size > INLINE_FINITE:
                    assert f"sum_of({name}, {size})" in expr and f"each_finite({name}, {size})" in expr
                else:
                    for i in range(size):
                        v = f"{name}[{i}]"
                        assert f"({v} - {v})" in expr and v in expr.split("||")[0], (spec.name, v)


def _api_test_program(fn: str, setup: str) -> str:
    """A program that evaluates sct_d_<fn>'s output test after ``setup`` (C statements on
    the output arrays, 64 doubles each, preset to 0.5), with the API's helpers."""
    api = (GENERATED / "sct_d_api.c").read_text()
    helpers = api[api.index("static sct_d_real sum_of("):api.index("static void zero(")]
    body = api[api.index(f"int sct_d_{fn}("):]
    expr = re.findall(r"if \(!\((.*)\)\) \{", body[:body.index("\n}\n")])[1]
    names = sorted(set(re.findall(r"\b([A-Za-z_]\w*)\[\d+\]", expr)) |
                   set(re.findall(r"(?:sum_of|each_finite)\((\w+),", expr)))
    return ("#include <math.h>\n#include <stdio.h>\ntypedef double sct_d_real;\n" + helpers +
            "int main(void) { " + "".join(f"double {n}[64]; " for n in names) +
            "int i; for (i = 0; i < 64; ++i) { " + " ".join(f"{n}[i] = 0.5;" for n in names) + " } " +
            setup + f" printf(\"%d\\n\", ({expr})); return 0; }}\n")


@pytest.mark.parametrize("setup, finite", [
    ("", 1),
    ("det_A[0] = INFINITY;", 0),                     # the 1 x 1 output
    ("cTc[0] = NAN;", 0),
    ("adj_A[35] = -INFINITY;", 0),                   # a long array, through the loops
    ("adj_A[0] = NAN; adj_A[1] = INFINITY;", 0),
    ("det_A[0] = 1e308; adj_A[0] = 1e308;", 1),      # finite, the sum overflows: the exact test decides
    ("n_cof[6] = 1e308; c[2] = 1e308;", 1),
])
def test_output_test_of_the_wrapper(tmp_path, setup, finite):
    (tmp_path / "t.c").write_text(_api_test_program("closed_forms", setup))
    subprocess.run(["gcc", "-std=c99", "-O2", str(tmp_path / "t.c"), "-o", str(tmp_path / "t"), "-lm"], check=True)
    out = subprocess.run([str(tmp_path / "t")], capture_output=True, text=True, check=True).stdout.split()
    assert out == [str(finite)]
