"""Stage 6, the pipeline: the main job (`optimizer`: reach -> times -> sequence -> bound ->
result), one group's sequencing (`groups`), how each group is timed (`timing`), and the
estimate of a program as it stands (`estimate`).

Imports only from the stages before it and the foundation modules.
"""

from __future__ import annotations

from holeseq.pipeline.estimate import estimate
from holeseq.pipeline.groups import EXACT_MATRIX_LIMIT
from holeseq.pipeline.optimizer import OptimizeResult, optimize
from holeseq.pipeline.timing import (
    Timing,
    choose_timing,
    group_timings,
    order_times,
    walk_times,
)

__all__ = [
    "EXACT_MATRIX_LIMIT",
    "OptimizeResult",
    "Timing",
    "choose_timing",
    "estimate",
    "group_timings",
    "optimize",
    "order_times",
    "walk_times",
]
