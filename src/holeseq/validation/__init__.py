"""Stage 7, validation: the model against the machine: recorded traces (`read_trace`), the
timing models compared with them (`validate`), machine limits fitted to them (`calibrate`).

Imports only from the stages before it (the report's stage aside) and the foundation modules.
"""

from __future__ import annotations

from holeseq.validation.calibration import Calibration, calibrate
from holeseq.validation.comparison import MATURED, Validation, default_models, validate
from holeseq.validation.trace import Move, Trace, read_trace, simulate_trace, split_moves

__all__ = [
    "MATURED",
    "Calibration",
    "Move",
    "Trace",
    "Validation",
    "calibrate",
    "default_models",
    "read_trace",
    "simulate_trace",
    "split_moves",
    "validate",
]
