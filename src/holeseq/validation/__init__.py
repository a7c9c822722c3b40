"""Stage 7, validation: the model against the machine: recorded traces (`read_trace`), the
timing models compared with them (`validate`), machine limits fitted to them (`calibrate`),
a whole program's recorded run against its estimate (`compare_run`).

Imports only from the stages before it (the report's stage aside) and the foundation modules.
"""

from __future__ import annotations

from holeseq.validation.calibration import Calibration, calibrate
from holeseq.validation.comparison import MATURED, Validation, default_models, validate
from holeseq.validation.program_run import ProgramRun, compare_run, recorded_moves
from holeseq.validation.trace import Move, Trace, read_trace, simulate_trace, split_moves

__all__ = [
    "MATURED",
    "Calibration",
    "Move",
    "ProgramRun",
    "Trace",
    "Validation",
    "calibrate",
    "compare_run",
    "default_models",
    "read_trace",
    "recorded_moves",
    "simulate_trace",
    "split_moves",
    "validate",
]
