"""Figures: a move's axis profiles against its limits (like the thesis' Figures 4.13-4.16)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from holeseq.motion.trajectory import Trajectory

__all__ = ["plot_move"]


def plot_move(traj: Trajectory, out: str | Path) -> None:
    """Machine (left) and workpiece (right) position, velocity, acceleration and jerk against
    time, machine limits dashed; written atomically as PNG (or any matplotlib format).

    Workpiece rates are differences of the samples (for the figure only); machine rates are
    the analytic ones of the trajectory.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = traj.machine
    t = traj.t
    fig, ax = plt.subplots(4, 2, figsize=(12, 11), sharex=True)
    rows = ("position", "velocity", "acceleration", "jerk")
    mach = (traj.axes, traj.velocity, traj.acceleration, traj.jerk)
    lims = (None, m.max_velocity, m.max_acceleration, m.max_jerk)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    # normalise rotary and linear axes on one plot: show value / limit for the rates
    for r in range(4):
        a = ax[r, 0]
        for i, name in enumerate(m.axis_names):
            y = mach[r][:, i]
            if lims[r] is None:
                a.plot(t, y - y[0], color=colors[i], label=f"{name} - {name}0")
            else:
                a.plot(t, y / lims[r][i], color=colors[i], label=name)
        if lims[r] is not None:
            for s in (1, -1):
                a.axhline(s, color="k", ls="--", lw=0.8)
            a.set_ylabel(f"{rows[r]} / limit")
        else:
            a.set_ylabel("travel [mm, deg]")
        a.grid(alpha=0.3)
    ax[0, 0].legend(ncol=5, fontsize=8, loc="best")
    ax[0, 0].set_title(f"machine axes ({traj.strategy}, {traj.path})")
    wp = traj.workpiece.copy()
    derivs = [wp]
    for _ in range(3):
        derivs.append(np.gradient(derivs[-1], t, axis=0) if len(t) > 2 else 0 * wp)
    units = ("[mm, deg]", "[mm/s, deg/s]", "[mm/s², deg/s²]", "[mm/s³, deg/s³]")
    for r in range(4):
        a = ax[r, 1]
        for i, name in enumerate(("x", "y", "z", *(a.lower() for a in m.rotary_names))):
            y = derivs[r][:, i]
            a.plot(t, y - y[0] if r == 0 else y, color=colors[i], label=name)
        a.set_ylabel(f"{rows[r]} {units[r]}")
        a.grid(alpha=0.3)
    ax[0, 1].legend(ncol=5, fontsize=8, loc="best")
    ax[0, 1].set_title("workpiece coordinates (tool tip, rotary axes)")
    for a in ax[-1]:
        a.set_xlabel("time [s]")
    fig.suptitle(
        f"{traj.strategy} move: {traj.duration * 1000:.2f} ms, limiting axis "
        f"{traj.limiting_axis}" + (f" ({traj.fallback})" if traj.fallback else "")
    )
    fig.tight_layout()
    out = Path(out)
    tmp = out.with_name(f".{out.name}.tmp{out.suffix}")
    try:
        fig.savefig(tmp, dpi=110)
        tmp.replace(out)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)
