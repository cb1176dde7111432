"""``sc-teleop``: the command-line entry point.

Every user-facing error (bad model file, bad option) is one line on stderr and exit
status 2; no traceback.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

EXIT_USAGE = 2


def _fail(msg: str) -> int:
    print(f"sc-teleop: error: {msg}", file=sys.stderr)
    return EXIT_USAGE


def cmd_info(args) -> int:
    from symbolic import build_functions, load_model  # noqa: F401  (load errors surface here)
    from symbolic.functions import Builder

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
    print(f"base        m0 = {model.m0:g} kg, I0 diag = {fmt(np.diag(model.I0))} kg m^2, c0 = {fmt(model.c0)} m")
    print(f"{'link':>4} {'mass/kg':>8}  {'cc(:,i,i) [m]':>29}  {'joint i -> i+1 (frame i) [m]':>29}  Qi [rad]")
    for i, link in enumerate(model.links, start=1):
        nxt = (link.cc_next if link.cc_next is not None else model.ce) - link.cc_own
        print(f"{i:>4} {link.mass:>8g}  {fmt(link.cc_own):>29}  {fmt(nxt):>29}  {fmt(link.Qi)}")
    print(f"            (last row: joint n -> end-effector point, ce - cc(:,n,n))")
    print(f"total mass  M = {model.total_mass:g} kg")
    print(f"at phi = 0  system centroid r_0g = {fmt(r_0g)} m, end effector p_e = {fmt(p_e)} m (base frame)")
    if model.reconstructed:
        print(f"reconstructed (not given by the source): {', '.join(model.reconstructed)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sc-teleop", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    info = sub.add_parser("info", help="summarize a model file")
    info.add_argument("--model", default=None, help="TOML model file (default: models/rrc7.toml)")
    info.add_argument("--json", action="store_true", help="print the parsed model in SpaceDyn notation as JSON")
    info.set_defaults(func=cmd_info)
    return p


def main(argv: list[str] | None = None) -> int:
    from symbolic.model import ModelError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ModelError as e:
        return _fail(str(e))
    except BrokenPipeError:  # e.g. `sc-teleop info --json | head`
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
