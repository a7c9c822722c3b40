"""The joint limits LinuxCNC's G0 does not keep.

LinuxCNC's planner keeps only the ``[AXIS_*]`` limits; in TCP mode the joints' own velocity and
acceleration follow from the kinematics and are not checked (measured: up to 2-3x their
``[JOINT_*]`` limits, no warning). `joint_excess` shows it.
"""

from __future__ import annotations

import numpy as np

from holeseq.machine import Machine
from holeseq.motion.paths import make_path
from holeseq.motion.timing import plan_linuxcnc

__all__ = ["joint_excess"]


def joint_excess(machine: Machine, p0, p1, blend: str = "G64", samples: int = 256) -> dict:
    """Peak joint velocity and acceleration over their ``[JOINT_*]`` limits (the machine's
    axes) of the LinuxCNC G0 from ``p0`` to ``p1``: ``{axis: {"velocity": r, "acceleration":
    r}}`` for every axis that exceeds a limit (empty if none)."""
    pl = plan_linuxcnc(machine, make_path(machine, p0, p1, "tcp-axes-linear"), blend=blend)
    info = pl.info
    if pl.duration == 0.0:
        return {}
    v, a = info["u_dot_max"], info["u_ddot_max"]
    u = np.linspace(0.0, 1.0, samples)
    # the trapezoid in u: u_dot = min(sqrt(2 a u), v, sqrt(2 a (1 - u))), |u_ddot| = a there
    ud = np.minimum(np.minimum(np.sqrt(2 * a * u), np.sqrt(2 * a * (1 - u))), v)
    udd = np.where(ud < v * (1 - 1e-12), a, 0.0) * np.where(u < 0.5, 1.0, -1.0)
    _, d1, d2, _ = pl.path.evaluate(u)
    vel = np.abs(d1 * ud[:, None]).max(axis=0) / machine.max_velocity
    acc = np.abs(d2 * ud[:, None] ** 2 + d1 * udd[:, None]).max(axis=0) / machine.max_acceleration
    out = {}
    for i, ax in enumerate(machine.axis_names):
        if vel[i] > 1.0 + 1e-9 or acc[i] > 1.0 + 1e-9:
            out[ax] = {"velocity": float(vel[i]), "acceleration": float(acc[i])}
    return out
