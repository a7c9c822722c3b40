"""Stage 6, the pipeline: the main job (`optimize`: read -> reach -> times -> sequence ->
bound) and the estimate of a program as it stands (`estimate`).

Imports only from the stages before it and the foundation modules.
"""

from __future__ import annotations

from holeseq.pipeline.optimizer import (
    EXACT_MATRIX_LIMIT,
    OptimizeResult,
    Timing,
    choose_timing,
    estimate,
    group_timings,
    optimize,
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
