"""What every timing law returns (`Plan`), the s2/s3 accuracy knobs, and the helpers the laws
share: sampling a u-profile, eq. (4.13), the canonical direction of a move."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from holeseq.machine import Machine
from holeseq.motion import kernels
from holeseq.motion.paths import Path, make_path

__all__ = [
    "FP_ITERS",
    "GRID_POINTS",
    "G_MIN",
    "SHAPE_TOL",
    "STEP0",
    "VERIFY_SAMPLES",
    "Plan",
    "canonical",
    "chain",
    "profile_many",
]

# Accuracy knobs of s2/s3 (documented in kernels): grid points in u (odd, so that u = 1/2,
# the peak of a profile without cruise, is on it); s3 search: fixed-point iterations, first
# and last pattern-search step [decades of g], smallest g; exact-check instants.
GRID_POINTS = 17
FP_ITERS = 3
STEP0 = 0.5
SHAPE_TOL = 3e-2
G_MIN = 1e-3
VERIFY_SAMPLES = 32


@dataclass
class Plan:
    """A timed move: ``duration`` [s] and how to sample it.

    ``info`` holds what the strategy found: the u-limits (s2), the shape (s3), the per-axis
    synchronised velocity limits (s1).
    """

    strategy: str
    path: Path
    duration: float
    sampler: Callable = field(repr=False)
    info: dict = field(default_factory=dict)

    def sample(self, t) -> tuple[np.ndarray, ...]:
        """``u (N,)``, machine ``q, q_dot, q_ddot, q_dddot`` (each (N, 5)) at times ``t`` [s]."""
        return self.sampler(np.clip(np.asarray(t, dtype=float), 0.0, self.duration))


@njit(cache=True)
def profile_many(f, g, lam, t):
    out = np.empty((4, t.shape[0]))
    for k in range(t.shape[0]):
        out[0, k], out[1, k], out[2, k], out[3, k] = kernels.profile_u(f, g, lam, t[k])
    return out


def chain(path: Path, u, ud, udd, uddd):
    """Eq. (4.13): machine derivatives in time from path derivatives in u."""
    q, d1, d2, d3 = path.evaluate(u)
    ud, udd, uddd = ud[:, None], udd[:, None], uddd[:, None]
    return (
        u,
        q,
        d1 * ud,
        d1 * udd + d2 * ud**2,
        d1 * uddd + 3 * d2 * ud * udd + d3 * ud**3,
    )


def canonical(machine: Machine, path: Path) -> Path:
    """The path the time is computed on: the move in its canonical direction (the profile
    found there, being symmetric in time, is the reverse path's too)."""
    if kernels.reversed_is_canonical(path.p0, path.p1):
        return make_path(machine, path.p1, path.p0, path.kind)
    return path
