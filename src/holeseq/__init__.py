"""holeseq: shorter cycle times for 5-axis percussion laser drilling.

Read a planner's NC program, estimate how long every hole-to-hole move really takes on the
machine, re-order the holes, and write a program that is provably the same job.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from . import nc, sequencing
from .errors import (
    HoleseqError,
    InputError,
    MachineFileError,
    NCError,
    ReachError,
    VerificationError,
)
from .kinematics import direction_to_angles, tool_direction
from .machine import Axis, Machine
from .matrix import CandidateTimes, candidate_times, time_matrix
from .paths import PATH_KINDS, Path, make_path
from .retime import retime
from .scurve import SCurve, scurve_duration
from .sequencing import SequenceResult, Status, solve
from .timing import STRATEGIES
from .trajectory import Trajectory, trajectory, travel_time

try:
    __version__ = version("holeseq")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

__all__ = [
    "PATH_KINDS",
    "STRATEGIES",
    "Axis",
    "CandidateTimes",
    "HoleseqError",
    "InputError",
    "Machine",
    "MachineFileError",
    "NCError",
    "Path",
    "ReachError",
    "SCurve",
    "SequenceResult",
    "Status",
    "Trajectory",
    "VerificationError",
    "__version__",
    "candidate_times",
    "direction_to_angles",
    "make_path",
    "nc",
    "retime",
    "scurve_duration",
    "sequencing",
    "solve",
    "time_matrix",
    "tool_direction",
    "trajectory",
    "travel_time",
]
