"""codegen/blocks.py: the long bodies of the generated C in nested blocks, each value in the
innermost block holding its definition and its reads, and the compiled code that of one scope."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from sc_teleop.codegen import blocks
from sc_teleop.codegen.blocks import live_counts, scoped
from sc_teleop.codegen.emit import emit
from sc_teleop.harness.paths import SHIPPED_GENERATED
from sc_teleop.symbolic import load_model

#: the deepest nesting (closed_forms, thousands of statements) and a batch file's lane loops
COMPARED = ("sct_d_closed_forms.c", "sct_f_sc_nullspace_batch.c")
#: the batch files' flags of the generated Makefile, and a vector ISA: the lane loops vectorized
BATCH_FLAGS = ("-fno-math-errno", "-fno-trapping-math", "-fopenmp-simd", "-DSCT_OPENMP_SIMD", "-march=x86-64-v3")


def _chain(n: int) -> list[str]:
    """A body of ``n`` statements: each value the sum of the two before it and of one read
    far back, every tenth stored."""
    lines = ["    const double t0 = arg[0];", "    const double t1 = arg[1];"]
    for k in range(2, n):
        far = max(0, k - 1 - (k * 37) % 450)
        lines.append(f"    const double t{k} = ((t{k - 1}+t{k - 2})*t{far});")
        if k % 10 == 0:
            lines.append(f"    res[{k // 10}] = t{k};")
    return lines


def test_a_short_body_is_left_as_it_is():
    lines = _chain(150)
    assert scoped(lines, "    ", per_block=200) == lines


def test_every_value_is_declared_once_in_the_innermost_block_of_its_reads():
    lines = _chain(3000)
    out = scoped(lines, "    ", per_block=200)
    depth, scope, stack = 0, {}, [[]]
    for s in out:
        if s.strip() == "{":
            depth += 1
            stack.append([])
        elif s.strip() == "}":
            depth -= 1
            stack.pop()
        m = re.match(r"\s*(?:const double |double )?(t\d+)( =|;)", s)
        if m and (s.lstrip().startswith("const") or m[2] == ";"):
            assert m[1] not in scope, m[1]
            scope[m[1]] = depth
            stack[-1].append(m[1])
        visible = {v for level in stack for v in level}
        for v in re.findall(r"\bt\d+\b", s.split("=", 1)[-1] if "=" in s else ""):
            assert v in visible, (v, s)
    assert len(scope) == 3000 and max(scope.values()) >= 3
    assert sum(1 for s in out if s.strip() == "{") > 10
    # the same statements in the same order
    def statements(body: list[str]) -> list[str]:
        return [re.sub(r"^\s*(const double )?", "", s) for s in body
                if s.strip() not in ("{", "}") and not re.fullmatch(r"\s*double t\d+;", s)]
    assert statements(out) == statements(lines)

def test_live_counts_count_values_defined_before_and_read_at_or_after():
    assert live_counts(["a", "b", None, "c", None], [(), ("a",), ("a", "b"), (), ("c",)]) == [0, 1, 2, 0, 1]


def test_a_statement_off_the_indent_is_refused():
    with pytest.raises(ValueError, match="indent"):
        scoped(["    const double t0 = 1.0;", "  res[0] = t0;"], "    ")


@pytest.mark.skipif(shutil.which("cc") is None or shutil.which("objdump") is None, reason="needs cc and objdump")
def test_the_blocks_change_no_instruction(tmp_path, monkeypatch):
    """The shipped files (in blocks) and the same files generated without blocks (one block
    as long as the body) compile to the same instructions at -O2."""
    monkeypatch.setattr(blocks, "BLOCK_STATEMENTS", 10**9)
    one = tmp_path / "one_scope"
    emit(load_model(), one)
    assert "    {" not in (one / "sct_d_closed_forms.c").read_text()
    assert (SHIPPED_GENERATED / "sct_d_closed_forms.c").read_text().count("\n            {\n") > 0   # nested blocks

    def code(folder: Path, name: str) -> str:
        obj = tmp_path / f"{folder.name}_{name}.o"
        flags = BATCH_FLAGS if name.endswith("_batch.c") else ()
        subprocess.run(["cc", "-std=c99", "-O2", *flags, f"-I{folder}", "-c", str(folder / name), "-o", str(obj)],
                       check=True)
        dis = subprocess.run(["objdump", "-d", "--no-show-raw-insn", str(obj)], capture_output=True, text=True,
                             check=True).stdout
        return dis.split("Disassembly of section", 1)[1]

    for name in COMPARED:
        assert (one / name).read_text() != (SHIPPED_GENERATED / name).read_text(), name
        assert code(one, name) == code(SHIPPED_GENERATED, name), name
