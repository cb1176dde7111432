"""``sc-teleop console``: the operator console, a static page that teleoperates the
free-flyer in the browser with the generated C as WebAssembly.

The page (harness/console/: index.html, console.css, render.js, console.js, sim.js) is
copied into the output folder with three written files:

* ``sct_console.wasm``: the generated double and float C of the model, the operator loop's
  step (harness/c/sct_loop.c, the one teleop_loop runs) and sct_console.c, compiled by
  Debian's clang for ``wasm32-wasi`` and linked by lld against wasi-libc (its memcpy and
  memset; nothing else is linked and the module imports nothing);
* ``sct_module.js``: the same module as base64 text, so the page loads it with a classic
  ``<script>`` and works from file:// (no fetch, no ES modules);
* ``model.js``: what the page needs from the model that the module does not carry: the
  laws and their default parameters (symbolic/laws.py LAW_PARAM), the control period
  (symbolic/defaults.py DEFAULT_DT), start configurations (the model's start pose
  ``Model.phi_start``, the default for any arm but the paper's, whose default is phi1),
  the replayable runs (the
  paper's runs 1-5 for the paper's arm, the ``sc-teleop runs`` experiment for any other
  model), the base's box.

``--serve`` serves the folder on 127.0.0.1 (http.server; ``.wasm`` as application/wasm).
"""

from __future__ import annotations

import argparse
import base64
import functools
import http.server
import json
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

from sc_teleop.harness import process
from sc_teleop.harness.build import check_generated
from sc_teleop.harness.cli import MODEL_HELP
from sc_teleop.harness.dynamics.mjcf import base_box
from sc_teleop.harness.paper.claims import paper_runs
from sc_teleop.harness.paper.runs import PINV_STEP, SC_NULLSPACE_STEP, experiment
from sc_teleop.harness.paper.simulate import PHI1, PHI2
from sc_teleop.harness.paths import C_SOURCES, CONSOLE_SOURCES, cache_dir, cached_build, output_folder, prune, tree_hash, write_atomic
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.defaults import DEFAULT_DT
from sc_teleop.symbolic.errors import UsageError
from sc_teleop.symbolic.laws import LAW_NAMES, LAW_PARAM, NULLSPACE_LAWS, SC_LAWS, has_nullspace
from sc_teleop.symbolic.model import Model

#: the page's static files (harness/console/), copied as they are
STATIC = ("index.html", "console.css", "render.js", "console.js", "sim.js")
WASM = "sct_console.wasm"
#: what the module exports besides the generated API's sct_d_call and sct_status_string
EXPORTS = ("sct_d_call", "sct_status_string", "sct_console_scratch", "sct_console_scratch_size", "sct_console_n",
           "sct_console_n_functions", "sct_console_function_name", "sct_console_out_total", "sct_console_n_states",
           "sct_console_state_name", "sct_console_limits", "sct_console_step", "sct_console_batch_area",
           "sct_console_batch_rows", "sct_console_batch")
CLANG_FLAGS = ("--target=wasm32-wasi", "-O2", "-std=c99", "-ffp-contract=off", "-Wall", "-Wextra", "-Wpedantic",
               "-Werror", "-nostdlib", "-Wl,--no-entry", "-Wl,--strip-all")
#: the Debian packages of the wasm toolchain
WASM_APT = "clang lld wasi-libc"
INSTALL = f"apt-get install {WASM_APT}"
#: where Debian's wasi-libc puts libc.a
WASI_LIBC = Path("/usr/lib/wasm32-wasi/libc.a")
#: the paper's parameter names of the laws that take one
PARAM_NAME = {"sc_nullspace": "eps", "dls": "lambda"}
DEFAULT_PORT = 8765


class ConsoleError(RuntimeError):
    """The console cannot be built (no wasm toolchain, a compile error); one line."""


def missing_toolchain() -> bool:
    """True unless clang, wasm-ld and wasi-libc are installed."""
    return shutil.which("clang") is None or shutil.which("wasm-ld") is None or not WASI_LIBC.exists()


def clang() -> str:
    path = shutil.which("clang")
    if path is None or missing_toolchain():
        raise ConsoleError(f"the console needs clang, wasm-ld and wasi-libc for wasm32: {INSTALL}")
    return path


def compile_wasm(generated: Path, out: Path) -> Path:
    """sct_console.wasm from the generated folder (module docstring) into ``out``: compiled
    once per content of its sources and headers, the flags, clang's version and wasi-libc
    (a folder of the build cache's console/), then copied."""
    cc = clang()
    sources = sorted(generated.glob("*.c")) + [C_SOURCES / "sct_loop.c", CONSOLE_SOURCES / "sct_console.c"]
    headers = sorted(generated.glob("*.h")) + sorted(C_SOURCES.glob("*.h")) + sorted(CONSOLE_SOURCES.glob("*.h"))
    version = process.run([cc, "--version"], ConsoleError)
    libc = WASI_LIBC.stat()
    folder = cache_dir("console", tree_hash(version, *CLANG_FLAGS, *EXPORTS, f"{libc.st_size} {libc.st_mtime_ns}",
                                            *sources, *headers))

    def make() -> None:
        tmp = folder / f"{WASM}.{os.getpid()}.tmp"
        cmd = [cc, *CLANG_FLAGS, *(f"-Wl,--export={e}" for e in EXPORTS), f"-I{generated}", f"-I{C_SOURCES}",
               *map(str, sources), "-lc", "-o", str(tmp)]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            first = next((line for line in r.stderr.splitlines() if "error" in line), r.stderr.strip()[:200])
            if "wasm32-wasi" in r.stderr and ("libc" in r.stderr or "stdlib.h" in r.stderr or "math.h" in r.stderr):
                first += f" (wasi-libc: {INSTALL})"
            raise ConsoleError(f"clang for wasm32 failed: {first}")
        tmp.replace(folder / WASM)

    cached_build(folder, make)
    prune("console")
    return write_atomic(out / WASM, (folder / WASM).read_bytes())


def model_data(model: Model) -> dict[str, Any]:
    """The page's SCT_MODEL (module docstring)."""
    laws = [name for name in LAW_NAMES if has_nullspace(model.n) or name not in NULLSPACE_LAWS]
    phi0, S, ell, eps, det0 = experiment(model)
    paper = model.sha256 == load_model().sha256
    # the first is the page's default: the paper's phi1 for its arm, else the model's start
    starts = {"phi1": list(PHI1), "phi2": list(PHI2)} if paper else {}
    starts["start"] = model.phi_start.tolist()
    starts["max_det"] = [float(v) for v in phi0]
    runs: list[dict[str, Any]] = []
    if paper:
        for s in list(paper_runs().values())[:5]:
            runs.append({"name": s.name, "title": s.title, "law": s.law, "phi0": list(s.phi0), "S": list(s.S),
                         "ell": s.ell, "param": s.param, "dt": DEFAULT_DT * s.step_scale})
    else:
        own = [("pinv", ell * det0, 0.0, PINV_STEP), ("sc_pinv", ell, 0.0, 1.0)]
        if has_nullspace(model.n):
            own.append(("sc_nullspace", ell, eps, SC_NULLSPACE_STEP))
        for law, l_, param, scale in own:
            runs.append({"name": law, "title": f"{model.name}: {law} from the largest-det(A) start (sc-teleop runs)",
                         "law": law, "phi0": starts["max_det"], "S": list(S), "ell": l_, "param": param,
                         "dt": DEFAULT_DT * scale})
    return {
        "name": model.name,
        "description": model.description,
        "n": model.n,
        "dt": DEFAULT_DT,
        "laws": laws,
        "sc_laws": [name for name in SC_LAWS if name in laws],
        "law_param": {name: LAW_PARAM[name] for name in laws},
        "param_name": {k: v for k, v in PARAM_NAME.items() if k in laws},
        "has_nullspace": has_nullspace(model.n),
        "starts": starts,
        "runs": runs,
        "base_box": base_box(model),
        "ee_offset": float(np.linalg.norm(model.ce)),
    }


def build_console(model: Model, generated: Path, out: Path) -> Path:
    """Write the page for ``model`` into ``out``; returns index.html."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConsoleError(f"cannot create the output folder {out}: {e.strerror or e}") from None
    wasm = compile_wasm(generated, out)
    text = base64.b64encode(wasm.read_bytes()).decode("ascii")
    (out / "sct_module.js").write_text(f"/* sct_console.wasm of model '{model.name}', base64 (sc-teleop console) */\n"
                                       f"const SCT_WASM_BASE64 = \"{text}\";\n")
    (out / "model.js").write_text(f"/* model '{model.name}' for the operator console (sc-teleop console) */\n"
                                  f"const SCT_MODEL = {json.dumps(model_data(model), indent=1)};\n")
    for name in STATIC:
        shutil.copyfile(CONSOLE_SOURCES / name, out / name)
    return out / "index.html"


class _Handler(http.server.SimpleHTTPRequestHandler):
    """Static files, the module as application/wasm (WebAssembly.instantiateStreaming)."""

    extensions_map = {**http.server.SimpleHTTPRequestHandler.extensions_map, ".wasm": "application/wasm"}


def serve(folder: Path, port: int) -> None:
    """Serve ``folder`` on 127.0.0.1:port until interrupted."""
    handler = functools.partial(_Handler, directory=str(folder))
    with http.server.ThreadingHTTPServer(("127.0.0.1", port), handler) as httpd:
        print(f"serving {folder} at http://127.0.0.1:{httpd.server_address[1]}/ (Ctrl-C stops)", flush=True)
        try:
            httpd.serve_forever()
        except KeyboardInterrupt:
            pass


def cmd_console(args: argparse.Namespace) -> int:
    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port must be 0..65535, got {args.port}")
    model = load_model(args.model)
    gen = check_generated(model, args.generated)
    out = output_folder("console", args.out)       # before the WebAssembly build
    try:
        index = build_console(model, gen, out)
    except (ConsoleError, OSError) as e:
        raise UsageError(str(e)) from None
    print(f"wrote {index} (open it in a browser; the folder works on its own)")
    if args.serve:
        try:
            serve(out, args.port)
        except OSError as e:
            raise UsageError(f"cannot serve on 127.0.0.1:{args.port}: {e.strerror or e}") from None
    return 0


def register(p: argparse.ArgumentParser) -> None:
    p.description = ("Build a static page (HTML, JS, the generated C as WebAssembly) that simulates the "
                     "zero-momentum free-flyer in real time under the chosen law, driven by keyboard, gamepad or "
                     "on-screen controls; optionally serve it on 127.0.0.1.")
    p.add_argument("--model", default=None, help=MODEL_HELP)
    p.add_argument("--generated", default=None, help="folder generated for --model (default: the shipped generated/)")
    p.add_argument("--out", default=None, help="output folder (default: ./out/console)")
    p.add_argument("--serve", action="store_true", help="serve the folder on 127.0.0.1 after building it")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"port for --serve (default {DEFAULT_PORT}; 0: any)")
    p.set_defaults(func=cmd_console)
