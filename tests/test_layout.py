"""The layout shows the data flow: symbolic <- codegen <- harness, never the other way;
the numpy reference is independent of the symbolic code; no import cycles; imports at
module top, except optional dependencies; the package root imports the harness only when
its C library API is first used."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = "sc_teleop"
ROOMS = ("symbolic", "codegen", "harness")
#: what each room may import from the package (its own modules always)
ALLOWED = {
    "symbolic": set(),
    "codegen": {"symbolic"},
    "harness": {"symbolic", "codegen"},
}
#: an independent second derivation imports nothing of the package but itself
INDEPENDENT = "harness.reference"
#: imported inside functions on purpose: optional (pinocchio, its cmeel prefix), or a
#: backend that must be chosen before pyplot is imported (matplotlib)
OPTIONAL = {"pinocchio", "cmeel", "matplotlib"}


def _modules() -> dict[str, Path]:
    mods = {}
    for room in ROOMS:
        for p in sorted((REPO / room).rglob("*.py")):
            rel = p.relative_to(REPO).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            mods[".".join(parts)] = p
    return mods


def _imports(name: str, path: Path) -> list[tuple[str, bool, int]]:
    """(imported module relative to the package or an external name, at module top, line)."""
    tree = ast.parse(path.read_text(), str(path))
    is_pkg = path.name == "__init__.py"
    top_level = {id(n) for n in tree.body}
    for n in tree.body:        # `if TYPE_CHECKING:` and try/except blocks at module level count as top
        if isinstance(n, (ast.If, ast.Try)):
            top_level |= {id(m) for m in ast.walk(n)}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base if is_pkg else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            # `from X import y`: y may be a module of X; _internal resolves to the longest module
            targets = [f"{mod}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            t = t[len(PACKAGE) + 1:] if t.startswith(PACKAGE + ".") else ("" if t == PACKAGE else t)
            out.append((t, id(node) in top_level, node.lineno))
    return out


MODULES = _modules()


def _internal(target: str) -> str | None:
    """The package module ``target`` names (or None for an external one)."""
    if target == "":
        return ""
    if target.split(".")[0] not in ROOMS:
        return None
    while target and target not in MODULES:
        target = target.rpartition(".")[0]
    return target or None


def test_every_room_has_modules():
    for room in ROOMS:
        assert any(m.split(".")[0] == room for m in MODULES), room


@pytest.mark.parametrize("name", sorted(MODULES))
def test_imports_follow_the_data_flow(name):
    room = name.split(".")[0]
    bad = []
    for target, _, line in _imports(name, MODULES[name]):
        mod = _internal(target)
        if mod is None:
            continue
        if mod == "":
            bad.append(f"line {line}: imports the package root (it imports the whole API)")
            continue
        to_room = mod.split(".")[0]
        if to_room != room and to_room not in ALLOWED[room]:
            bad.append(f"line {line}: {room} imports {mod}")
        if name.startswith(INDEPENDENT) and not mod.startswith(INDEPENDENT):
            bad.append(f"line {line}: the independent reference imports {mod}")
    assert not bad, f"{name}: " + "; ".join(bad)


@pytest.mark.parametrize("name", sorted(MODULES))
def test_imports_at_module_top(name):
    late = [f"line {line}: {t or PACKAGE}" for t, top, line in _imports(name, MODULES[name])
            if not top and t.split(".")[0] not in OPTIONAL]
    assert not late, f"{name} imports inside functions: " + "; ".join(late)


def test_no_import_cycles():
    graph = {m: set() for m in MODULES}
    for name, path in MODULES.items():
        for target, _, _ in _imports(name, path):
            mod = _internal(target)
            if mod and mod != name:
                graph[name].add(mod)
    # a module imports its package's __init__ implicitly; those edges are not cycles
    index, low, stack, on, sccs, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                sccs.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not sccs, f"import cycles: {sccs}"


def test_the_checker_sees_a_wrong_way_import(tmp_path):
    """The checker itself: a symbolic module importing harness is caught, a late import is seen."""
    p = tmp_path / "probe.py"
    p.write_text("from sc_teleop.harness import build\n\ndef f():\n    import numpy\n")
    imps = _imports("symbolic.probe", p)
    assert ("harness.build", True, 1) in imps and ("numpy", False, 4) in imps
    assert _internal("harness.build") == "harness.build" and _internal("numpy") is None


ROOT_INIT = REPO / "__init__.py"
#: what the package root may import when it is imported; the harness's C library API
#: (harness/clib.py) it loads on first use (PEP 562 __getattr__), for type checkers only
#: under TYPE_CHECKING
ROOT_EAGER = {"symbolic", "codegen"}


def test_root_imports_symbolic_eagerly_and_the_harness_only_lazily():
    tree = ast.parse(ROOT_INIT.read_text(), str(ROOT_INIT))
    guarded = {id(m) for n in tree.body if isinstance(n, ast.If) and ast.unparse(n.test) == "TYPE_CHECKING"
               for m in ast.walk(n)}
    bad = []
    for target, _, line in _imports("", ROOT_INIT):
        mod = _internal(target)
        if mod is None:
            continue
        node_guarded = any(isinstance(n, (ast.Import, ast.ImportFrom)) and n.lineno == line and id(n) in guarded
                           for n in ast.walk(tree))
        if mod.split(".")[0] not in ROOT_EAGER and not node_guarded:
            bad.append(f"line {line}: the root imports {mod} when it is imported")
    assert not bad, "; ".join(bad)


def test_import_symbolic_loads_nothing_of_the_harness():
    r = subprocess.run([sys.executable, "-X", "importtime", "-c", "import sc_teleop.symbolic"], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    loaded = [line.rsplit("|", 1)[-1].strip() for line in r.stderr.splitlines() if "|" in line]
    assert "sc_teleop.symbolic" in loaded
    assert not [m for m in loaded if m.startswith("sc_teleop.harness")], loaded


def test_root_gives_the_library_api_on_first_use():
    code = ("import sys, sc_teleop\n"
            "assert 'sc_teleop.harness.clib' not in sys.modules\n"
            "from sc_teleop.harness import clib\n"
            "assert sc_teleop.load_library is clib.load_library and sc_teleop.Library is clib.Library\n"
            "print('ok')")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
