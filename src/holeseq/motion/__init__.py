"""Stage 3, motion: the path of a move (q(u) and its derivatives: `paths`), the timing laws
that put a time on it (s-curve, s1-s3, LinuxCNC's trapezoid: `timing` and their compiled
`kernels`; s4, time-optimal: `topp`), and the timed move (`trajectory`, `travel_time`).

Imports only from `holeseq.nc`, `holeseq.machine` and the foundation modules.
"""

from __future__ import annotations

from holeseq.motion.linuxcnc import joint_excess
from holeseq.motion.paths import PATH_KINDS, Path, make_path
from holeseq.motion.plan import Plan
from holeseq.motion.scurve import SCurve, scurve_duration
from holeseq.motion.spec import KernelArgs, Knobs, PathKind, Strategy, TimingSpec
from holeseq.motion.timing import KERNEL_STRATEGIES, STRATEGIES, plan
from holeseq.motion.trajectory import Trajectory, move_plan, trajectory, travel_time

__all__ = [
    "KERNEL_STRATEGIES",
    "PATH_KINDS",
    "STRATEGIES",
    "KernelArgs",
    "Knobs",
    "Path",
    "PathKind",
    "Plan",
    "SCurve",
    "Strategy",
    "TimingSpec",
    "Trajectory",
    "joint_excess",
    "make_path",
    "move_plan",
    "plan",
    "scurve_duration",
    "trajectory",
    "travel_time",
]
