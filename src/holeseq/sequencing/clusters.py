"""Ordered clusters: groups of holes visited one after another in a fixed order, each
group's holes in any order, the moves between consecutive groups free to choose.

The program's groups (holes between blocks that must not move) are such clusters: sequenced
one at a time, each from where the previous one ended, the end of a group is chosen without
regard to the next. Sequenced jointly, a group ends where the whole program gains.

Every sequencer works on it unchanged through one transform (the clustered TSP's classic
one): every move between consecutive clusters costs ``penalty`` more, moves between clusters
further apart are forbidden. A valid order crosses ``G - 1`` times, so its penalised cost is
its cost plus ``offset = (G - 1) penalty``; an order crossing more often pays at least
``2 penalty`` more, which no 2-opt or Or-opt move (3 edges out, 3 in) can win back when
``penalty > 1.5 max(C)``. Bounds: every path crosses at least ``G - 1`` times (a path from
the first cluster reaches the last over every boundary), so a lower bound of the penalised
problem, less ``offset``, bounds the clustered problem, whatever ``penalty`` is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CLUSTER_PENALTY_FACTOR", "OrderedClusters"]

# penalty = this x the largest move + 1 [s]: above the 1.5 x the local searches need (see the
# module docstring), small enough that costs keep their precision beside it
CLUSTER_PENALTY_FACTOR = 4.0


@dataclass(frozen=True)
class OrderedClusters:
    """Each node's cluster (0 .. G-1, visited in that order) and the penalty [s] added to
    every move between consecutive clusters."""

    labels: np.ndarray  # (n,) int64
    penalty: float

    @classmethod
    def around(cls, labels, C: np.ndarray) -> OrderedClusters:
        """Clusters ``labels`` (n,) with the penalty for the costs ``C`` (n, n) [s]."""
        lab = np.asarray(labels, dtype=np.int64)
        if lab.ndim != 1 or lab.size != C.shape[0]:
            raise ValueError(f"clusters must give one label per hole ({C.shape[0]}), "
                             f"got shape {lab.shape}")  # fmt: skip
        if lab.size and (lab.min() < 0 or np.setdiff1d(np.arange(lab.max() + 1), lab).size):
            raise ValueError("clusters must be labelled 0, 1, ... with no label left out")
        finite = C[np.isfinite(C)]
        top = float(finite.max()) if finite.size else 0.0
        return cls(lab, CLUSTER_PENALTY_FACTOR * max(top, 0.0) + 1.0)

    @property
    def count(self) -> int:
        return int(self.labels.max()) + 1 if self.labels.size else 0

    @property
    def offset(self) -> float:
        """[s] every valid order pays in penalties."""
        return max(self.count - 1, 0) * self.penalty

    def extra(self, a, b) -> np.ndarray:
        """The penalty of the moves a -> b (arrays of node indices) [s]."""
        return self.penalty * (self.labels[a] != self.labels[b])

    def apply(self, C: np.ndarray) -> np.ndarray:
        """``C`` with the penalty added to the moves between clusters, in place."""
        C += self.penalty * (self.labels[:, None] != self.labels[None, :])
        return C

    def forbidden(self) -> np.ndarray:
        """(n, n) bool: the moves between clusters that are not consecutive."""
        return np.abs(self.labels[:, None] - self.labels[None, :]) >= 2

    def in_order(self, order) -> bool:
        """Whether ``order`` visits the clusters one after another, in their order."""
        lab = self.labels[np.asarray(order, dtype=np.int64)]
        return bool(np.all(np.diff(lab) >= 0))

    def oriented(self, order) -> np.ndarray:
        """``order``, reversed if it visits the clusters last to first."""
        o = np.asarray(order, dtype=np.int64)
        lab = self.labels[o]
        backwards = lab.size > 1 and lab[0] > lab[-1] and bool(np.all(np.diff(lab) <= 0))
        return o[::-1].copy() if backwards else o
