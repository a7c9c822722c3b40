"""The cycle-time estimate of a program as it stands."""

from __future__ import annotations

import numpy as np

from holeseq.machine import approach_pose, hole_poses
from holeseq.machine.controllers import between_blocks_s
from holeseq.machine.model import Machine
from holeseq.pipeline.timing import (
    describe_timings,
    group_of,
    group_timings,
    joint_warnings,
    walk_times,
)

__all__ = ["estimate"]


def estimate(job, machine: Machine, *, strategy: str | None = None, path: str | None = None,
             start: str = "program", controller: str | None = None) -> dict:  # fmt: skip
    """Cycle-time estimate of the program as it stands: travel (program order) + firing + the
    time the control spends between blocks (`between_blocks_s`: LinuxCNC's around dwells)."""
    timings = group_timings(job, machine, strategy, path, controller)
    machine, strategy = timings[0].machine, timings[0].strategy
    poses = hole_poses(job, machine)
    machine.check_reach(poses, job.lines, job.path)
    approach = None
    if start == "program":
        a = approach_pose(job, machine)
        approach = None if a is None else a[0]
    n = poses.shape[0]
    nodes = poses if approach is None else np.vstack([poses, approach])
    order = np.concatenate(job.groups)
    walk = order if approach is None else np.concatenate([[n], order])
    moves = walk_times(timings, group_of(job.groups, nodes.shape[0]), nodes, walk)
    travel = float(moves.sum())
    firing = float(job.firing_time_s)
    unknown = int(job.firing_unknown)
    between = between_blocks_s(timings[0].controller, machine, job.dwell_blocks)
    k = int(np.argmax(moves)) if moves.size else 0
    return {
        "holes": int(n),
        "groups": len(job.groups),
        **describe_timings(timings),
        "travel_s": travel,
        "firing_time_s": firing,
        "firing_unknown_holes": unknown,
        "between_blocks_s": between,
        "cycle_s": None if unknown else travel + firing + between,
        "moves": int(moves.size),
        "mean_move_s": float(moves.mean()) if moves.size else 0.0,
        "slowest_move_s": float(moves.max()) if moves.size else 0.0,
        "slowest_move_index": k,
        **(
            {"joint_limit_warnings": joint_warnings(machine, nodes, walk)}
            if strategy == "linuxcnc"
            else {}
        ),
    }
