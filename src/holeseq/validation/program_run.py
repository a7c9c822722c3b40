"""A whole program as a control ran it, against the estimate of its cycle time.

A recording (`tools/linuxcnc/record.py --program`: the samples where the joints start or stop
moving, ``t_s`` and the five joints) gives every move's interval; the program's run from the
end of its first move into a hole (LinuxCNC blends the approach into it) to the start of the
move after its last hole is what the estimate must predict: the moves between the holes, the
dwells and the time the control spends between blocks (`between_blocks_s`).
"""

from __future__ import annotations

import gzip
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from holeseq.errors import InputError
from holeseq.machine import approach_pose, hole_poses
from holeseq.machine.model import Machine
from holeseq.motion.trajectory import travel_time
from holeseq.pipeline import estimate

__all__ = ["ProgramRun", "compare_run", "recorded_moves"]


def recorded_moves(path: str | Path) -> list[tuple[float, float]]:
    """``(last sample at rest, first sample at the goal)`` [s] of every move of a recording
    (CSV, gzip or not: ``t_s`` then the joints; samples between may be left out)."""
    p = Path(path)
    opener = gzip.open if p.suffix == ".gz" else open
    with opener(p, "rt") as f:
        d = np.genfromtxt(f, delimiter=",", names=True)
    if d.size < 2 or "t_s" not in (d.dtype.names or ()):
        raise InputError("not a recording (t_s and the joints)", path=p)
    t = d["t_s"]
    q = np.column_stack([d[k] for k in d.dtype.names[1:]])
    moving = np.any(q[1:] != q[:-1], axis=1)  # between samples i and i + 1
    out = []
    i = 0
    while i < moving.size:
        if moving[i]:
            j = i
            while j + 1 < moving.size and moving[j + 1]:
                j += 1
            out.append((float(t[i]), float(t[j + 1])))
            i = j + 1
        else:
            i += 1
    return out


@dataclass(frozen=True)
class ProgramRun:
    """A recorded run against the estimate, from the first hole to the last [s]."""

    holes: int
    measured_s: float
    estimated_s: float  # moves between the holes + dwells + between blocks
    between_blocks_s: float  # of it, the control's time between blocks
    move_error_mean_ms: float  # per move, measured - model (midway, as `validate`)
    move_error_max_ms: float

    @property
    def error_pct(self) -> float:
        return 100.0 * (self.estimated_s - self.measured_s) / self.measured_s

    @property
    def error_without_blocks_pct(self) -> float:
        return (
            100.0 * (self.estimated_s - self.between_blocks_s - self.measured_s) / self.measured_s
        )


def compare_run(job, machine: Machine, recording: str | Path, blend: str = "G64") -> ProgramRun:
    """The recorded run of ``job`` on ``machine`` against ``estimate`` with the ``linuxcnc``
    controller: the estimate's cycle less its approach move (blended into the first hole's by
    LinuxCNC, not in the measured span)."""
    moves = recorded_moves(recording)
    n = job.n_holes
    if len(moves) != n + 1:
        raise InputError(
            f"{len(moves)} moves recorded, the program has {n} holes: expected the approach "
            "into the first hole, the moves between the holes and the one after the last",
            path=recording,
        )
    est = estimate(job, machine, controller="linuxcnc")
    poses = hole_poses(job, machine)
    a = approach_pose(job, machine)
    first = 0.0 if a is None else travel_time(machine, a[0], poses[0], "linuxcnc", blend=blend)
    between = np.array([
        travel_time(machine, poses[i], poses[i + 1], "linuxcnc", blend=blend) for i in range(n - 1)
    ])  # fmt: skip
    # a move's samples: the last at rest and the first at the goal, a period beyond midway
    period = float(machine.controller.get("servo_period", 0.001))
    err = np.array([b - a_ - period for a_, b in moves[1:-1]]) - between
    return ProgramRun(
        holes=n,
        measured_s=moves[-1][0] - moves[0][1],
        estimated_s=float(est["cycle_s"]) - first,
        between_blocks_s=float(est["between_blocks_s"]),
        move_error_mean_ms=1e3 * float(err.mean()) if err.size else 0.0,
        move_error_max_ms=1e3 * float(np.abs(err).max()) if err.size else 0.0,
    )
