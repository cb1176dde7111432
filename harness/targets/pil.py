"""Processor in the loop: the flight build of the operator loop's step on an emulated
Cortex-M4F (``mps2-an386``) or Cortex-M7 (``mps2-an500``), one frame per control period.

The image (harness/targets/firmware/fw_pil.c with the firmware's startup, linker script and
semihosting) links the generated library of both precisions and harness/c/sct_loop.c, built
as the bare-metal firmware is (harness.targets.firmware: ``arm-none-eabi-gcc -O2 -std=c99``,
newlib-nano), and runs under ``qemu-system-arm -icount shift=0`` (one instruction per ns of
virtual time: deterministic, and SysTick counts executed instructions). Transport:
semihosting on two FIFOs in the run's own temporary folder (``pil.req``, ``pil.ans``), the
frames of fw_pil.c's comment, FNV-1a checksummed. ``PilBoard.exchange`` writes one request
and blocks for its answer up to ``ANSWER_TIMEOUT`` s; a qemu that exits or a firmware that
stops answering is a ``PilError`` (one line) and the emulator is killed with its process
group, its folder removed. ``PilStep`` wraps the host's loop step (harness.clib.LoopStep,
the SIL build of the same precision): each step goes to both, and the first bit that
differs stops the run (``PilMismatch``).
"""

from __future__ import annotations

import os
import select
import shutil
import signal
import struct
import subprocess
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sc_teleop.harness import process
from sc_teleop.harness.clib import LoopStep
from sc_teleop.harness.paths import C_SOURCES, cache_root, in_use, tree_hash
from sc_teleop.harness.targets import firmware as fw
from sc_teleop.harness.targets import tools
from sc_teleop.symbolic.errors import UsageError

#: the PIL image's own C besides the firmware's startup and semihosting
PIL_C = ("fw_startup.c", "fw_semihost.c", "fw_pil.c")
#: seconds the board may take to answer one frame (qemu's start included for the first)
ANSWER_TIMEOUT = 30.0
#: the boards' processor clock in qemu (SysTick's source, CMSDK SYSCLK): 25 MHz
QEMU_CLOCK_HZ = 25e6
#: frame faults of fw_pil.c (0: the frame was used)
FRAME_FAULTS = {1: "bad magic", 2: "bad checksum", 3: "short frame", 4: "law index out of range"}
_REQ, _ANS, _HELLO = b"SCTQ", b"SCTA", b"SCTH"


class PilError(UsageError, RuntimeError):
    """A processor-in-the-loop run that cannot go on (a missing tool, a board that exits or
    stops answering): one line, exit 2 on the command line."""


class PilMismatch(RuntimeError):
    """The board's answer differs from the host's (SIL) in some bit."""


def fnv1a(data: bytes) -> int:
    h = 2166136261
    for b in data:
        h = ((h ^ b) * 16777619) & 0xFFFFFFFF
    return h


@dataclass(frozen=True)
class Layout:
    """The frames' sizes for n joints (fw_pil.c)."""

    n: int

    @property
    def req_doubles(self) -> int:
        return 1 + 6 + 2 + 4 + 4 * self.n

    @property
    def req_bytes(self) -> int:
        return 4 * 6 + 8 * self.req_doubles + 4

    @property
    def ans_doubles(self) -> int:
        return 1 + self.n + 3 + 4 + self.n

    @property
    def ans_bytes(self) -> int:
        return 4 * 6 + 8 * self.ans_doubles + 12


def request(lay: Layout, seq: int, cfg: dict[str, Any], quat: np.ndarray, phi: np.ndarray) -> bytes:
    """The request frame of one step: the loop step's config (LoopStep.config) and the sensed state."""
    n = lay.n
    lim = [cfg[k] for k in ("phidot_max", "phi_min", "phi_max")]
    flags = sum(1 << i for i, v in enumerate(lim) if v is not None)
    doubles = np.concatenate([[cfg["dt"]], cfg["S"], [cfg["ell"], cfg["param"]], quat, phi,
                              *(np.zeros(n) if v is None else v for v in lim)]).astype("<f8")
    body = _REQ + struct.pack("<5I", seq, cfg["law"], cfg["use_float"], cfg["rk4"], flags) + doubles.tobytes()
    return body + struct.pack("<I", fnv1a(body))


@dataclass
class Answer:
    seq: int
    fault: int
    state: int
    law_status: int
    joint: int
    values: np.ndarray           # scale, phidot (n), w0 (3), quat (4), phi (n): the state after the step
    ticks: int
    stack: int

    def part(self, n: int, name: str) -> np.ndarray:
        k = {"scale": (0, 1), "phidot": (1, 1 + n), "w0": (1 + n, 4 + n), "quat": (4 + n, 8 + n),
             "phi": (8 + n, 8 + 2 * n)}[name]
        return self.values[k[0]:k[1]]


def parse_answer(lay: Layout, data: bytes) -> Answer:
    if len(data) != lay.ans_bytes or data[:4] != _ANS:
        raise PilError(f"the board answered a malformed frame ({len(data)} bytes)")
    (check,) = struct.unpack("<I", data[-4:])
    if check != fnv1a(data[:-4]):
        raise PilError("the board's answer has a wrong checksum")
    seq, fault, state, law_status, joint = struct.unpack("<Iiiii", data[4:24])
    values = np.frombuffer(data[24:24 + 8 * lay.ans_doubles], "<f8").copy()
    ticks, stack = struct.unpack("<II", data[-12:-4])
    return Answer(seq, fault, state, law_status, joint, values, ticks, stack)


# --- the image -------------------------------------------------------------------------------

def build_image(generated: Path, board: fw.Board) -> Path:
    """The PIL image for ``board`` from ``generated`` (both precisions) and sct_loop.c, in the
    build cache keyed by every source, the flags and the compiler. The float library's objects
    are the float firmware's of the board (harness.targets.firmware.build_objects: the same
    flags; its ``-DSCT_FLOAT`` selects only the header's generic names, which the library's
    sources do not use), the rest is compiled here."""
    gcc = tools.tool(fw.TRIPLE, "gcc")
    version = process.run([gcc, "--version"], PilError).splitlines()[0]
    srcs = [generated / s for s in tools.sources(generated)]
    own = [fw.FIRMWARE_SOURCES / f for f in PIL_C]
    flags = [*board.cpu, *fw.CFLAGS]
    key = tree_hash(version, " ".join(flags), generated / "sc_teleop.h", *srcs, *own, C_SOURCES / "sct_loop.c",
                    C_SOURCES / "sct_loop.h", fw.FIRMWARE_SOURCES / "fw_semihost.h", fw.FIRMWARE_SOURCES / "mps2.ld")
    folder = in_use(cache_root() / "pil" / f"{board.name}-{key[:16]}")
    elf = folder / "fw_pil.elf"
    if elf.exists():
        return elf
    objs = folder / "obj"
    objs.mkdir(parents=True, exist_ok=True)
    shared = fw.build_objects(generated, board, "float").library if "float" in board.precisions else []
    reused = {o.stem: str(o) for o in shared}
    paths = [*srcs, *own, C_SOURCES / "sct_loop.c"]
    inc = ["-I", str(generated), "-I", str(C_SOURCES), "-I", str(fw.FIRMWARE_SOURCES)]

    def cc(src: Path) -> str:
        if src.stem in reused:
            return reused[src.stem]
        o = objs / f"{src.stem}.o"
        tmp = o.with_name(f"{o.stem}.tmp{os.getpid()}.o")
        process.run([gcc, *flags, *inc, "-c", str(src), "-o", str(tmp)], PilError, cwd=objs)
        for su in objs.glob(f"{o.stem}.tmp{os.getpid()}.su"):
            su.replace(o.with_suffix(".su"))
        tmp.replace(o)
        return str(o)

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        out = list(pool.map(cc, paths))
    tmp_elf = elf.with_suffix(f".tmp{os.getpid()}")
    process.run([gcc, *board.cpu, "-O2", *fw.LDFLAGS, "-T", str(fw.FIRMWARE_SOURCES / "mps2.ld"), *out, "-lm",
                 "-o", str(tmp_elf)], PilError, cwd=folder)
    tmp_elf.replace(elf)
    return elf


def require_tools() -> None:
    if not fw.have_tools():
        raise PilError(f"the processor in the loop needs qemu-system-arm and arm-none-eabi-gcc (Debian: {fw.INSTALL})")


class PilBoard:
    """One emulated board running the PIL image, in lockstep (module docstring)."""

    def __init__(self, elf: Path, board: fw.Board, n: int, timeout: float = ANSWER_TIMEOUT):
        self.board, self.layout, self.timeout = board, Layout(n), timeout
        self.folder = Path(tempfile.mkdtemp(prefix="sct-pil-"))
        self.proc: subprocess.Popen[bytes] | None = None
        self._req = self._ans = -1
        try:
            for name in ("pil.req", "pil.ans"):
                os.mkfifo(self.folder / name)
            # read-write ends: opening never blocks, and qemu's own opens find a peer
            self._req = os.open(self.folder / "pil.req", os.O_RDWR)
            self._ans = os.open(self.folder / "pil.ans", os.O_RDWR)
            self.proc = subprocess.Popen([*fw.qemu_command(board, elf), "-icount", "shift=0"], cwd=self.folder,
                                         stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                         start_new_session=True)
            hello = self._read(20)
            magic, n_fw, req_b, ans_b, check = struct.unpack("<4sIIII", hello)
            if magic != _HELLO or check != fnv1a(hello[:16]):
                raise PilError(f"{board.name}: the image's first frame is not its hello")
            if (n_fw, req_b, ans_b) != (n, self.layout.req_bytes, self.layout.ans_bytes):
                raise PilError(f"{board.name}: the image is for {n_fw} joints and frames of {req_b} / {ans_b} "
                               f"bytes, the host for {n} and {self.layout.req_bytes} / {self.layout.ans_bytes}")
        except BaseException:
            self.close()
            raise

    def _read(self, size: int) -> bytes:
        data = b""
        deadline = time.monotonic() + self.timeout
        while len(data) < size:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([self._ans], [], [], max(0.0, min(left, 0.5)))
            if ready:
                data += os.read(self._ans, size - len(data))
                continue
            if self.proc is not None and self.proc.poll() is not None:
                tail = self.proc.stdout.read().decode(errors="replace").strip() if self.proc.stdout else ""
                raise PilError(f"{self.board.name}: qemu exited (status {self.proc.returncode}) without answering"
                               + (f": {tail.splitlines()[-1]}" if tail else ""))
            if left <= 0:
                raise PilError(f"{self.board.name}: the board did not answer within {self.timeout:g} s")
        return data

    def exchange(self, frame: bytes) -> Answer:
        """Send one request frame, block for the board's answer."""
        os.write(self._req, frame)
        return parse_answer(self.layout, self._read(self.layout.ans_bytes))

    def close(self) -> None:
        """Stop the image (the end of its request FIFO, then the emulator's process group) and
        remove the run's folder."""
        if self._req >= 0:
            os.close(self._req)
            self._req = -1
        if self.proc is not None:
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
            if self.proc.stdout:
                self.proc.stdout.close()
        if self._ans >= 0:
            os.close(self._ans)
            self._ans = -1
        shutil.rmtree(self.folder, ignore_errors=True)

    def __enter__(self) -> PilBoard:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _bits(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x, np.float64).view(np.uint64)


@dataclass
class StepRecord:
    """One control step: the request, the board's answer, the host's wall time of the exchange."""

    frame: bytes
    answer: Answer
    wall: float


@dataclass
class PilStep:
    """The loop step computed on the board, checked against the host's (SIL) bit for bit;
    the interface of harness.clib.LoopStep that harness.dynamics.engine.closed_loop reads."""

    board: PilBoard
    sil: LoopStep
    records: list[StepRecord] = field(default_factory=list)
    keep_frames: bool = False

    def __post_init__(self) -> None:
        n = self.sil.n
        self.phidot, self.w0 = np.zeros(n), np.zeros(3)
        self.quat_next, self.phi_next = np.zeros(4), np.zeros(n)
        self.law_status, self.scale, self.joint = 0, 1.0, -1
        self._cfg = self.sil.config

    def step(self, quat: np.ndarray, phi: np.ndarray) -> int:
        n, k = self.sil.n, len(self.records)
        quat, phi = np.array(quat, np.float64), np.array(phi, np.float64)
        frame = request(self.board.layout, k, self._cfg, quat, phi)
        t0 = time.perf_counter()
        a = self.board.exchange(frame)
        wall = time.perf_counter() - t0
        if a.fault != 0 or a.seq != k:
            raise PilError(f"{self.board.board.name}: step {k}: the board rejected the frame "
                           f"({FRAME_FAULTS.get(a.fault, a.fault)}, answer to frame {a.seq})")
        state = self.sil.step(quat, phi)
        host = {"state": state, "law_status": self.sil.law_status, "joint": self.sil.joint}
        board = {"state": a.state, "law_status": a.law_status, "joint": a.joint}
        for name in host:
            if host[name] != board[name]:
                raise PilMismatch(f"step {k}: {name} board {board[name]}, host {host[name]}")
        for name, value in (("scale", np.array([self.sil.scale])), ("phidot", self.sil.phidot), ("w0", self.sil.w0),
                            ("quat", self.sil.quat_next), ("phi", self.sil.phi_next)):
            b = a.part(n, name)
            if not np.array_equal(_bits(b), _bits(value)):
                i = int(np.flatnonzero(_bits(b) != _bits(value))[0])
                raise PilMismatch(f"step {k}: {name}[{i}] board {b[i]!r} (0x{int(_bits(b)[i]):016x}), host "
                                  f"{value[i]!r} (0x{int(_bits(value)[i]):016x})")
        self.phidot[:], self.w0[:] = a.part(n, "phidot"), a.part(n, "w0")
        self.quat_next[:], self.phi_next[:] = a.part(n, "quat"), a.part(n, "phi")
        self.law_status, self.scale, self.joint = a.law_status, float(a.part(n, "scale")[0]), a.joint
        self.records.append(StepRecord(frame if self.keep_frames else b"", a, wall))
        return a.state
