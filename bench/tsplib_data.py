"""The TSPLIB instances the benchmarks read: the repository's copy (``tests/data/tsplib``) or
the folder named by ``--tsplib``; a missing file is a one-line message naming the option."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from holeseq.fixtures.tsplib import euc2d_matrix, read_tsplib

DEFAULT = Path(__file__).resolve().parents[1] / "tests" / "data" / "tsplib"


def add_option(ap) -> None:
    ap.add_argument(
        "--tsplib",
        type=Path,
        default=DEFAULT,
        help=f"folder of TSPLIB .tsp files and optimal.csv (default: {DEFAULT})",
    )


def _require(path: Path) -> Path:
    if not path.is_file():
        print(f"error: {path} not found (give the folder that holds it with --tsplib DIR)",
              file=sys.stderr)  # fmt: skip
        sys.exit(2)
    return path


def optima(folder: Path) -> dict[str, tuple[int, int]]:
    """``name -> (nodes, optimal closed-tour length)`` from ``optimal.csv``, by size."""
    with open(_require(folder / "optimal.csv"), newline="") as f:
        return {r["name"]: (int(r["n"]), int(r["optimal_length"])) for r in csv.DictReader(f)}


def matrix(folder: Path, name: str) -> np.ndarray:
    """TSPLIB-rounded distances of instance ``name``, shape (n, n)."""
    return euc2d_matrix(read_tsplib(_require(folder / f"{name}.tsp"))[1])
