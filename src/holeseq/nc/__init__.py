"""Stage 1, NC programs in and out: a string-keyed registry of dialects (`dialects`), the job
model (`program`, `modal`, `frames`), and `verify`, which proves that a rewrite is the same
job (`rewrite`: render and write). Imports only from the foundation modules.

>>> prog = holeseq.nc.read("panel.mpf")          # doctest: +SKIP
>>> holeseq.nc.write(prog, order, "panel.opt.mpf")  # doctest: +SKIP
"""

from __future__ import annotations

from holeseq.files import atomic_write
from holeseq.nc.dialects import DIALECTS, Dialect, dialect_for, format, parse, read
from holeseq.nc.holelist import HoleList, read_csv
from holeseq.nc.program import Block, Hole, Program, Separator
from holeseq.nc.rewrite import render, write
from holeseq.nc.sinumerik import DEFAULT_FIRING
from holeseq.nc.verify import VerifyReport, verify

__all__ = [
    "DEFAULT_FIRING",
    "DIALECTS",
    "Block",
    "Dialect",
    "Hole",
    "HoleList",
    "Program",
    "Separator",
    "VerifyReport",
    "atomic_write",
    "dialect_for",
    "format",
    "parse",
    "read",
    "read_csv",
    "render",
    "verify",
    "write",
]
