"""``sc-teleop``: the command-line entry point.

Every user-facing error (bad model file, bad option) is one line on stderr and exit
status 2; no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time

import numpy as np

from sc_teleop.codegen.emit import emit, instruction_counts, tree_digest
from sc_teleop.harness.build import BuildError, GeneratedMismatch, build, check_generated, ensure_built
from sc_teleop.harness.compare import main_compare
from sc_teleop.harness.paths import SHIPPED_GENERATED, out_dir
from sc_teleop.symbolic import build_functions, load_model  # noqa: F401  (load errors surface here)
from sc_teleop.symbolic.errors import UsageError
from sc_teleop.symbolic.functions import Builder

EXIT_USAGE = 2


def _fail(msg: str) -> int:
    print(f"sc-teleop: error: {msg}", file=sys.stderr)
    return EXIT_USAGE


def cmd_info(args) -> int:
    model = load_model(args.model)
    if args.json:
        print(model.to_json())
        return 0
    kin = Builder(model).kinematics()
    p_e, _, r_0g = (np.array(v).ravel() for v in kin([1, 0, 0, 0], np.zeros(model.n)))
    fmt = lambda v: "[" + ", ".join(f"{x: .5f}" for x in v) + "]"  # noqa: E731
    print(f"model       {model.name}: {model.description}")
    print(f"file        {model.path}  (sha256 {model.sha256[:16]})")
    print(f"joints      n = {model.n} (all revolute)")
    I0 = model.I0
    I0_text = f"I0 diag = {fmt(np.diag(I0))}" if np.count_nonzero(I0 - np.diag(np.diag(I0))) == 0 else \
        "I0 = [" + "; ".join(fmt(r) for r in I0) + "]"
    print(f"base        m0 = {model.m0:g} kg, {I0_text} kg m^2, c0 = {fmt(model.c0)} m")
    print(f"{'link':>4} {'mass/kg':>8}  {'cc(:,i,i) [m]':>29}  {'joint i -> i+1 (frame i) [m]':>29}  Qi [rad]")
    for i, link in enumerate(model.links, start=1):
        nxt = (link.cc_next if link.cc_next is not None else model.ce) - link.cc_own
        print(f"{i:>4} {link.mass:>8g}  {fmt(link.cc_own):>29}  {fmt(nxt):>29}  {fmt(link.Qi)}")
    print("            (last row: joint n -> end-effector point, ce - cc(:,n,n))")
    print(f"total mass  M = {model.total_mass:g} kg")
    print(f"at phi = 0  system centroid r_0g = {fmt(r_0g)} m, end effector p_e = {fmt(p_e)} m (base frame)")
    lim = lambda v: "[" + ", ".join(f"{x: .5f}" if np.isfinite(x) else "none" for x in v) + "]"  # noqa: E731
    print(f"limits      phidot_max = {lim(model.phidot_max)} rad/s")
    print(f"            phi_min    = {lim(model.phi_min)} rad")
    print(f"            phi_max    = {lim(model.phi_max)} rad")
    if model.reconstructed:
        print(f"reconstructed (not given by the source): {', '.join(model.reconstructed)}")
    if model.assumed:
        print(f"assumed (not given by the source): {', '.join(model.assumed)}")
    return 0


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def cmd_generate(args) -> int:
    t0 = time.perf_counter()
    model = load_model(args.model)
    out = out_dir("generated", args.out)
    files = emit(model, out, progress=None if args.quiet else (lambda f: _progress(f"  emitting {f}")))
    dt = time.perf_counter() - t0
    counts = instruction_counts(model)
    size = sum(f.stat().st_size for f in files)
    print(f"generated {len(files)} files ({size / 1024:.0f} KiB) for model '{model.name}' in {out} ({dt:.1f} s)")
    print("SX instructions: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    return 0


def cmd_build(args) -> int:
    t0 = time.perf_counter()
    try:
        exe = build(sanitize=args.sanitize, generated=args.generated, quiet=not args.verbose)
    except BuildError as e:
        return _fail(str(e))
    print(f"built {exe.parent}: {exe.name}, libsct_shared.so, teleop_loop ({time.perf_counter() - t0:.1f} s)")
    return 0


def cmd_compare(args) -> int:
    if args.samples < 1:
        return _fail("--samples must be at least 1")
    model = load_model(args.model)
    generated = check_generated(model, args.generated)
    try:
        exe = ensure_built(sanitize=args.sanitize, generated=generated)
    except BuildError as e:
        return _fail(str(e))
    precisions = ["double", "float"] if args.precision == "both" else [args.precision]
    ok = main_compare(model, exe, args.samples, precisions, seed=args.seed, quiet=args.quiet)
    return 0 if ok else 1


def cmd_all(args) -> int:
    """The main job: regenerate into ./out/generated (and say whether it equals the shipped
    generated/), build, compare both precisions, then the plugins' steps (reproduce)."""

    ns = argparse.Namespace
    gen = str(out_dir("generated"))

    def same_as_shipped(_):
        same = tree_digest(gen) == tree_digest(SHIPPED_GENERATED)
        print(f"{gen} {'is identical to' if same else 'DIFFERS from'} the shipped {SHIPPED_GENERATED}")
        return 0

    steps = [
        ("generate", cmd_generate, ns(model=None, out=gen, quiet=True)),
        ("generate (check)", same_as_shipped, None),
        ("build", cmd_build, ns(sanitize=False, generated=gen, verbose=False)),
        ("compare", cmd_compare, ns(model=None, generated=gen, samples=args.samples, precision="both",
                                    sanitize=False, seed=0, quiet=False)),
    ]
    for mod in _plugins():
        if hasattr(mod, "main_job_step"):
            steps.append((mod.__name__.split(".")[-1], lambda a, m=mod: m.main_job_step(), None))
    for name, fn, a in steps:
        _progress(f"== sc-teleop {name}")
        rc = fn(a)
        if rc != 0:
            return rc
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sc-teleop", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    info = sub.add_parser("info", help="summarize a model file")
    info.add_argument("--model", default=None, help="TOML model file (default: models/rrc7.toml)")
    info.add_argument("--json", action="store_true", help="print the parsed model in SpaceDyn notation as JSON")
    info.set_defaults(func=cmd_info)

    gen = sub.add_parser("generate", help="emit C (double and float) for a model")
    gen.add_argument("--model", default=None, help="TOML model file (default: models/rrc7.toml)")
    gen.add_argument("--out", default=None, help="output folder (default: ./out/generated)")
    gen.add_argument("--quiet", action="store_true")
    gen.set_defaults(func=cmd_generate)

    bld = sub.add_parser("build", help="build the harness and the generated library (CMake)")
    bld.add_argument("--sanitize", action="store_true", help="build with -fsanitize=address,undefined")
    bld.add_argument("--generated", default=None, help="generated folder (default: the shipped generated/)")
    bld.add_argument("--verbose", action="store_true")
    bld.set_defaults(func=cmd_build)

    cmp_ = sub.add_parser("compare", help="C vs CasADi vs numpy reference: error table")
    cmp_.add_argument("--samples", type=int, default=2000, help="random configurations (plus 10%% near-singular)")
    cmp_.add_argument("--precision", choices=["double", "float", "both"], default="double")
    cmp_.add_argument("--model", default=None, help="TOML model file (default: models/rrc7.toml)")
    cmp_.add_argument("--generated", default=None, help="folder generated for --model")
    cmp_.add_argument("--sanitize", action="store_true", help="use the ASan/UBSan build of the harness")
    cmp_.add_argument("--seed", type=int, default=0)
    cmp_.add_argument("--quiet", action="store_true", help="no progress messages")
    cmp_.set_defaults(func=cmd_compare)

    al = sub.add_parser("all", help="the main job: generate, build, compare, reproduce")
    al.add_argument("--samples", type=int, default=2000)
    al.set_defaults(func=cmd_all)

    for mod in _plugins():
        mod.register(sub)
    return p


#: Modules that add subcommands: each has register(subparsers); a module may also define
#: main_job_step() -> int, run by `sc-teleop all` after compare.
PLUGINS = ("sc_teleop.harness.paper.reproduce", "sc_teleop.harness.paper.runs", "sc_teleop.harness.paper.identify",
           "sc_teleop.harness.targets.embedded", "sc_teleop.harness.targets.matrix", "sc_teleop.harness.bench.benchmark",
           "sc_teleop.harness.checks.robustness", "sc_teleop.harness.checks.float_accuracy", "sc_teleop.harness.import_urdf",
           "sc_teleop.harness.console.build")


def _plugins():
    mods = []
    for name in PLUGINS:
        try:
            mods.append(importlib.import_module(name))
        except ModuleNotFoundError as e:
            if e.name != name:
                raise
    return mods


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (UsageError, GeneratedMismatch) as e:
        return _fail(str(e))
    except BrokenPipeError:  # e.g. `sc-teleop info --json | head`
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
