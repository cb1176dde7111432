"""Figures 1-6 of the paper from simulated runs (matplotlib, PNG).

Figures 1-5: joint velocities over time (and the joint speed on a log scale, where a late
rise stays visible after the fast initial phase) and the end-effector path in the x-z plane.
Figure 6: base attitude reaction, (a) runs 2 vs 3, (b) runs 5 vs 4, plotted against the
end-effector travel (runs are compared at equal travel, harness/paper/CLAIMS.md) and over time.
With an ``overlay`` (the kinematic engine's runs beside closed-loop runs, harness/dynamics/
engine.py), its curves are drawn thin and dashed in the same colours.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from sc_teleop.harness.paper.simulate import Trajectory
from sc_teleop.harness.paths import write_atomic

#: the time axis of Figures 1-5 ends where the run has covered this share of its travel
#: (the SC runs creep towards their stall for minutes; the CSV holds the whole run)
TRAVEL_SHOWN = 0.999


def _plt() -> Any:
    import matplotlib  # noqa: PLC0415 (backend chosen first)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 (backend chosen first)

    return plt


def save_figure(fig: Any, path: Path) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (write_atomic) and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    _plt().close(fig)
    return write_atomic(path, buf.getvalue())


def t_shown(tr: Trajectory) -> float:
    s = np.maximum.accumulate(tr.travel)
    if s[-1] <= 0:
        return float(tr.t[-1])
    k = int(np.searchsorted(s, TRAVEL_SHOWN * s[-1]))
    return float(tr.t[min(k, len(tr.t) - 1)])


def motion_figure(tr: Trajectory, number: int, path: Path, overlay: Trajectory | None = None) -> Path:
    """Figure ``number``: joint velocities (one legend entry per joint) and x-z path
    (``overlay``'s dashed)."""
    plt = _plt()
    fig, (ax1, ax3, ax2) = plt.subplots(1, 3, figsize=(15, 4.2), gridspec_kw={"width_ratios": [1.5, 1, 1]})
    te = t_shown(tr)
    k = int(np.searchsorted(tr.t, te)) + 1
    for i in range(tr.phidot.shape[1]):
        ax1.plot(tr.t[:k], tr.phidot[:k, i], label=f"joint {i + 1}", lw=1.2)
    if overlay is not None:
        ko = int(np.searchsorted(overlay.t, te)) + 1
        for i in range(overlay.phidot.shape[1]):
            ax1.plot(overlay.t[:ko], overlay.phidot[:ko, i], "--", color=f"C{i}", lw=0.7)
        ax3.semilogy(overlay.t[:ko], np.maximum(overlay.joint_speed[:ko], 1e-300), "--", color="0.5", lw=0.9,
                     label=f"|phidot| {overlay.backend} (kinematic)")
        po = overlay.p_e
        ax2.plot(po[:, 0], po[:, 2], "--", color="C1", lw=1.0, label="end-effector path, kinematic")
    ax1.set_xlabel("time t [s]")
    ax1.set_ylabel("joint velocity [rad/s]")
    ax1.set_xlim(0, te)
    ax1.grid(alpha=0.3)
    ax1.legend(ncol=4, fontsize=8, loc="best")
    ax1.set_title(f"joint velocities (l = {tr.spec.ell:g}; stop: {tr.stop} at t = {tr.t[-1]:.3g} s)", fontsize=9)
    ax3.semilogy(tr.t[:k], np.maximum(tr.joint_speed[:k], 1e-300), color="k", lw=1.2, label="|phidot|")
    ax3.set_xlabel("time t [s]")
    ax3.set_ylabel("joint speed |phidot| [rad/s] (log)")
    ax3.set_xlim(0, te)
    ax3.grid(alpha=0.3, which="both")
    ax3.legend(fontsize=8, loc="best")
    ax3.set_title("joint speed, log scale (shows a late rise)", fontsize=9)
    p = tr.p_e
    ax2.plot(p[:, 0], p[:, 2], "-", color="C0", lw=1.5, label="end-effector path")
    d = tr.direction
    s_end = max(tr.travel[-1], 1e-3)
    line = p[0] + np.outer(np.linspace(0, 1.15 * s_end, 2), d)
    ax2.plot(line[:, 0], line[:, 2], "--", color="0.5", lw=1, label="commanded line")
    ax2.plot(p[0, 0], p[0, 2], "o", color="C2", label="start")
    ax2.plot(p[-1, 0], p[-1, 2], "s", color="C3", label=f"end ({tr.travel[-1]:.4f} m)")
    ax2.set_xlabel("x [m] (inertial frame)")
    ax2.set_ylabel("z [m] (inertial frame)")
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="best")
    ax2.set_title("end-effector path, x-z plane", fontsize=9)
    fig.suptitle(f"{tr.spec.title} [{tr.spec.law}" + (f", {tr.spec.variant} n" if tr.spec.law == "sc_nullspace" else "")
                 + f", dt = {tr.dt:g} s, {tr.backend}]", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def attitude_figure(pairs: list[tuple[str, Trajectory, Trajectory]], path: Path,
                    overlay: list[tuple[str, Trajectory, Trajectory]] | None = None) -> Path:
    """Figure 6: base rotation angle |log R_0| against travel (top) and time (bottom)
    (``overlay``'s pairs thin, dotted)."""
    plt = _plt()
    fig, axes = plt.subplots(2, len(pairs), figsize=(11, 7), squeeze=False)
    for col, (tag, pin, nul) in enumerate(pairs):
        ax, axt = axes[0, col], axes[1, col]
        for tr, style in ((pin, "-"), (nul, "--")):
            lab = f"{tr.spec.name} {tr.spec.law}"
            ax.plot(tr.travel, np.degrees(tr.base_angle), style, lw=1.6, label=lab)
            axt.plot(tr.t, np.degrees(tr.base_angle), style, lw=1.6, label=lab)
        for tr, color in zip(overlay[col][1:] if overlay else (), ("C0", "C1"), strict=False):
            lab = f"{tr.spec.name} {tr.spec.law} (kinematic)"
            ax.plot(tr.travel, np.degrees(tr.base_angle), ":", color=color, lw=1.0, label=lab)
            axt.plot(tr.t, np.degrees(tr.base_angle), ":", color=color, lw=1.0, label=lab)
        s = min(pin.travel[-1], nul.travel[-1])
        ax.axvline(s, color="0.6", lw=0.8, ls=":")
        ax.set_xlabel("end-effector travel along the commanded line [m]")
        ax.set_ylabel("base rotation angle |log R_0| [deg]")
        ax.set_title(f"({tag}) {pin.spec.name} vs {nul.spec.name}: initial configuration "
                     f"{'phi1 (non-optimal)' if tag == 'a' else 'phi2 (optimal)'}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
        te = max(t_shown(pin), t_shown(nul))
        axt.set_xlim(0, te)
        axt.set_xlabel("time t [s]")
        axt.set_ylabel("base rotation angle [deg]")
        axt.grid(alpha=0.3)
        axt.legend(fontsize=8, loc="best")
    fig.suptitle("Figure 6: base attitude reaction under SC pseudoinverse and SC null-space control", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def all_figures(runs: dict[str, Trajectory], out: Path, unit: dict[str, Trajectory] | None = None,
                overlay: dict[str, Trajectory] | None = None) -> list[Path]:
    """Figures 1-6, and Figures 3 and 4 again for the unit null-vector reading (``unit``);
    ``overlay``: the kinematic engine's runs drawn beside ``runs``."""
    out.mkdir(parents=True, exist_ok=True)
    ov = overlay or {}
    files = [motion_figure(runs[f"run{k}"], k, out / f"figure{k}.png", ov.get(f"run{k}")) for k in range(1, 6)]
    for k in (3, 4):
        if unit and f"run{k}" in unit:
            files.append(motion_figure(unit[f"run{k}"], k, out / f"figure{k}_unit.png"))
    pairs = [("a", "run2", "run3"), ("b", "run5", "run4")]
    files.append(attitude_figure([(t, runs[a], runs[b]) for t, a, b in pairs], out / "figure6.png",
                                 [(t, ov[a], ov[b]) for t, a, b in pairs] if overlay else None))
    return files
