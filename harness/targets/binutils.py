"""Readers of the binutils' output (objdump -d, nm, size) and of GCC's -fstack-usage files,
and the worst stack of a call graph: what the Cortex-M4F analysis, the firmware and the
Linux targets measure their objects and images with."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from sc_teleop.harness.targets.tools import CrossError, run

#: Arm VFP fused multiply-add mnemonics (counted by parse_objdump)
FUSED = re.compile(r"^v(fma|fms|fnma|fnms)\.")
_FUNC_HEAD = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
_INSN = re.compile(r"^\s+([0-9a-f]+):\t([0-9a-f]{4}(?: [0-9a-f]{4})?|[0-9a-f]{8})\s+\t?(\S+)\s*(.*)$")
_RELOC = re.compile(r"^\s+[0-9a-f]+: (R_ARM_THM_CALL|R_ARM_THM_JUMP24|R_ARM_THM_JUMP19|R_ARM_CALL|R_ARM_JUMP24)\s+(\S+)")
_BL_LINKED = re.compile(r"^(bl|blx|b|b\.w)$")
_DATA = (".word", ".short", ".byte")


@dataclass
class Disasm:
    insns: int = 0
    calls: set[str] = field(default_factory=set)
    tail_calls: set[str] = field(default_factory=set)
    fused: int = 0
    f64: int = 0
    #: every stack-reserving instruction summed: the frame when there is one prologue,
    #: an upper bound when shrink-wrapping duplicated it on several paths
    frame: int = 0


def _strip_section(sym: str) -> str:
    sym = re.sub(r"[+-]0x[0-9a-f]+$", "", sym)
    return sym[len(".text."):] if sym.startswith(".text.") else sym


def parse_objdump(text: str, linked: bool = False) -> dict[str, Disasm]:
    """Per symbol of ``objdump -d`` (``-dr``: calls from the relocations; ``linked``: from
    the branch targets of a linked image) its instructions, calls, FMA and f64 counts, frame."""
    funcs: dict[str, Disasm] = {}
    cur = None
    for line in text.splitlines():
        m = _FUNC_HEAD.match(line)
        if m:
            cur = funcs.setdefault(m.group(2), Disasm())
            continue
        if cur is None:
            continue
        r = _RELOC.match(line)
        if r:
            (cur.calls if r.group(1) in ("R_ARM_THM_CALL", "R_ARM_CALL") else cur.tail_calls).add(_strip_section(r.group(2)))
            continue
        m = _INSN.match(line)
        if not m:
            continue
        mnem, ops = m.group(3), m.group(4)
        if mnem in _DATA:
            continue
        cur.insns += 1
        if FUSED.match(mnem):
            cur.fused += 1
        if ".f64" in mnem:
            cur.f64 += 1
        cur.frame += stack_adjust(mnem, ops)
        if linked and _BL_LINKED.match(mnem):
            t = re.search(r"<([^>+]+)(\+0x[0-9a-f]+)?>", ops)
            if t and not t.group(2):
                (cur.calls if mnem.startswith("bl") else cur.tail_calls).add(t.group(1))
    return funcs


def stack_adjust(mnem: str, ops: str) -> int:
    """Bytes one instruction pushes onto the stack (push, stmdb sp!, vpush, sub sp, #)."""
    regs = re.search(r"\{([^}]*)\}", ops)
    if mnem in ("push", "push.w") or (mnem.startswith("stmdb") and ops.startswith("sp!")):
        return 4 * _count_regs(regs.group(1)) if regs else 0
    if (mnem == "vpush" or (mnem.startswith("vstmdb") and ops.startswith("sp!"))) and regs:
        return _count_regs(regs.group(1), vfp=True)
    if mnem in ("sub", "sub.w", "subw") and re.match(r"sp,\s*(sp,\s*)?#", ops):
        imm = re.search(r"#(\d+)", ops)
        return int(imm.group(1)) if imm else 0
    pre = re.search(r"\[sp, #-(\d+)\]!", ops) if re.match(r"(str|str\.w|vstr)$", mnem) else None
    return int(pre.group(1)) if pre else 0


def _count_regs(text: str, vfp: bool = False) -> int:
    n = 0
    for part in text.split(","):
        part = part.strip()
        m = re.match(r"([rsd])(\d+)-[rsd](\d+)$", part)
        size = 8 if part.startswith("d") else 4
        if m:
            n += (int(m.group(3)) - int(m.group(2)) + 1) * (size if vfp else 1)
        elif part:
            n += size if vfp else 1
    return n


def parse_su(path: Path) -> dict[str, tuple[int, str]]:
    """symbol -> (bytes, qualifier) of a -fstack-usage file."""
    out = {}
    for line in path.read_text().splitlines():
        loc, nbytes, qual = line.rsplit("\t", 2)
        out[loc.rsplit(":", 1)[-1]] = (int(nbytes), qual)
    return out


def su_entry(su: dict[str, tuple[int, str]], sym: str) -> tuple[int, str] | None:
    """The .su line of a symbol; GCC writes clones as ``f.constprop`` for ``f.constprop.0``."""
    return su.get(sym) or su.get(re.sub(r"\.\d+$", "", sym))


def parse_size(text: str) -> tuple[int, int, int]:
    """Berkeley ``size`` output of one file: text, data, bss."""
    row = text.strip().splitlines()[-1].split()
    return int(row[0]), int(row[1]), int(row[2])


def undefined_symbols(nm: str, obj: Path) -> set[str]:
    return {ln.split()[-1] for ln in run([nm, "-u", str(obj)]).splitlines() if ln.strip()}


def defined_symbols(nm: str, elf: Path) -> set[str]:
    out = set()
    for ln in run([nm, str(elf)]).splitlines():
        parts = ln.split()
        if len(parts) == 3 and parts[1] in "TtWw":
            out.add(parts[2])
    return out




def stack_chain(root: str, frames: dict[str, int], graph: dict[str, set[str]]) -> tuple[int, list[str]]:
    """(the deepest stack of a call from ``root``: the sum of the frames along the worst
    chain of ``graph``, that chain); recursion is an error."""
    memo: dict[str, tuple[int, list[str]]] = {}

    def walk(f: str, seen: tuple[str, ...]) -> tuple[int, list[str]]:
        if f in memo:
            return memo[f]
        best, chain = 0, []
        for g in sorted(graph.get(f, ())):
            if g in seen:
                raise CrossError(f"recursion through {g} in the call graph of {root}")
            s, c = walk(g, seen + (g,))
            if s > best:
                best, chain = s, c
        memo[f] = (frames.get(f, 0) + best, [f] + chain)
        return memo[f]

    return walk(root, (root,))


def fused_in_objdump(text: str, fused: re.Pattern[str], prefixes: tuple[str, ...] = ("sct_d_", "sct_f_")) -> tuple[int, int]:
    """(fused multiply-add instructions, all instructions) of the symbols named
    ``prefixes*`` in ``objdump -d`` output (any ISA: address, encoding, mnemonic by tabs)."""
    n_fused = n_all = 0
    inside = False
    for line in text.splitlines():
        m = _FUNC_HEAD.match(line)
        if m:
            inside = m.group(2).startswith(prefixes)
            continue
        if not inside:
            continue
        parts = line.split("\t")
        if len(parts) < 3 or not parts[0].strip().endswith(":"):
            continue
        mnem = parts[2].split()[0] if parts[2].split() else ""
        if not mnem or mnem.startswith("."):
            continue
        n_all += 1
        n_fused += bool(fused.match(mnem))
    return n_fused, n_all
