"""Stage 4, costs: hole-to-hole times in bulk: full matrices (`time_matrix`), lower-bound
matrices (`bound_matrix`; with the `s2` estimate in one pass, `estimate_and_bound_matrices`),
every hole's k nearest by exact time (`candidate_times`, the cost oracle of large parts), the
moves of a sequence (`move_times`, `retime`).

Imports only from the stages before it and the foundation modules.
"""

from __future__ import annotations

from holeseq.costs.distance import weighted_distance, weighted_distance_matrix
from holeseq.costs.matrix import (
    FULL_MATRIX_LIMIT,
    CandidateTimes,
    bound_matrix,
    candidate_times,
    estimate_and_bound_matrices,
    pair_times,
    time_matrix,
)
from holeseq.costs.retime import move_times, retime

__all__ = [
    "FULL_MATRIX_LIMIT",
    "CandidateTimes",
    "bound_matrix",
    "candidate_times",
    "estimate_and_bound_matrices",
    "move_times",
    "pair_times",
    "retime",
    "time_matrix",
    "weighted_distance",
    "weighted_distance_matrix",
]
