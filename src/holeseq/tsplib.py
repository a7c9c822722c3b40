"""TSPLIB instances (EUC_2D) for benchmarking the sequencers."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import InputError

__all__ = ["euc2d_matrix", "read_tsplib"]


def read_tsplib(path: str | Path) -> tuple[str, np.ndarray]:
    """Name and coordinates (n, 2) of a TSPLIB file with ``EDGE_WEIGHT_TYPE : EUC_2D``."""
    path = Path(path)
    name, kind, coords, section = path.stem, None, [], False
    for lineno, line in enumerate(path.read_text().splitlines(), 1):
        line = line.strip()
        if not line or line == "EOF":
            if line == "EOF":
                break
            continue
        if section:
            parts = line.split()
            try:
                coords.append((float(parts[1]), float(parts[2])))
            except (IndexError, ValueError):
                raise InputError(f"bad node line {line!r}", path=path, line=lineno) from None
            continue
        if line.startswith("NODE_COORD_SECTION"):
            section = True
            continue
        key, _, value = line.partition(":")
        key, value = key.strip().upper(), value.strip()
        if key == "NAME":
            name = value
        elif key == "EDGE_WEIGHT_TYPE":
            kind = value
    if kind != "EUC_2D":
        raise InputError(f"EDGE_WEIGHT_TYPE {kind!r} is not supported (EUC_2D only)", path=path)
    return name, np.array(coords)


def euc2d_matrix(xy: np.ndarray) -> np.ndarray:
    """TSPLIB distances nint(sqrt(dx^2 + dy^2)), nint(x) = int(x + 0.5); shape (n, n)."""
    d = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))
    return np.floor(d + 0.5)
