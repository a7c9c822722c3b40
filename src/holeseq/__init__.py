"""holeseq: shorter cycle times for 5-axis percussion laser drilling.

Read a planner's NC program, estimate how long every hole-to-hole move really takes on the
machine, re-order the holes, and write a program that is provably the same job.

The packages are the pipeline's stages, in the order data flows; each imports only from the
ones before it (``tests/test_layers.py`` holds them to it): `nc` (programs and the job model)
-> `machine` -> `motion` (paths, timing laws) -> `costs` (matrices, candidates) ->
`sequencing` (orders on costs) -> `pipeline` (optimize, estimate) -> `report`, `validation`
-> `fixtures` (sample parts, benchmarks) -> `cli`. Under them all: `errors`, `files`,
`highs`, `version`.
"""

from __future__ import annotations

from holeseq import costs, machine, motion, nc, pipeline, sequencing
from holeseq.costs import CandidateTimes, candidate_times, retime, time_matrix
from holeseq.errors import (
    HoleseqError,
    InputError,
    MachineFileError,
    NCError,
    ReachError,
    VerificationError,
)
from holeseq.machine import Axis, Machine, direction_to_angles, tool_direction
from holeseq.motion import (
    PATH_KINDS,
    STRATEGIES,
    Path,
    SCurve,
    Trajectory,
    make_path,
    scurve_duration,
    trajectory,
    travel_time,
)
from holeseq.pipeline import estimate, optimize
from holeseq.sequencing import SequenceResult, Status, solve
from holeseq.version import __version__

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
    "costs",
    "direction_to_angles",
    "estimate",
    "machine",
    "make_path",
    "motion",
    "nc",
    "optimize",
    "pipeline",
    "retime",
    "scurve_duration",
    "sequencing",
    "solve",
    "time_matrix",
    "tool_direction",
    "trajectory",
    "travel_time",
]
