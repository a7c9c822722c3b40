"""Each hole's configuration for a fixed order: under tool-centre-point control a hole (a tool
tip and a beam direction) is reached by more than one set of rotary axis positions, and the
choice decides how far the rotary axes turn between holes. For holes visited in a given order,
the cheapest choice is a shortest path through the layers of the holes' candidates (exact,
O(n k^2)); alternated with the order search it is the generalised TSP's first half
(issue 22). Costs only: the candidates' move times come from the caller.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["ConfigurationChoice", "best_configurations"]


@dataclass(frozen=True)
class ConfigurationChoice:
    """The cheapest candidate of every hole along the order, shape (n,), and its cost [s]."""

    choice: np.ndarray
    cost: float


@njit(cache=True)
def _layers(start_cost, step_cost, count):
    n = count.shape[0]
    K = start_cost.shape[0]
    cost = np.full(K, np.inf)
    for c in range(count[0]):
        cost[c] = start_cost[c]
    back = np.zeros((n, K), dtype=np.int64)
    for m in range(n - 1):
        new = np.full(K, np.inf)
        for b in range(count[m + 1]):
            for a in range(count[m]):
                v = cost[a] + step_cost[m, a, b]
                if v < new[b]:
                    new[b] = v
                    back[m + 1, b] = a
        cost = new
    last = 0
    for c in range(count[n - 1]):
        if cost[c] < cost[last]:
            last = c
    choice = np.empty(n, dtype=np.int64)
    choice[n - 1] = last
    for m in range(n - 1, 0, -1):
        choice[m - 1] = back[m, choice[m]]
    return choice, cost[last]


def best_configurations(start_cost, step_cost, count=None) -> ConfigurationChoice:
    """The candidate of each hole, visited in order, that minimises the total cost.

    Parameters
    ----------
    start_cost : array_like, shape (K,)
        [s] to reach each candidate of the first hole (0 without a start).
    step_cost : array_like, shape (n - 1, K, K)
        ``step_cost[m, a, b]`` [s]: from candidate ``a`` of the m-th hole to candidate ``b``
        of the next.
    count : array_like of int, shape (n,), optional
        How many candidates each hole has (1 .. K; its first ``count`` entries); default K.
    """
    s = np.ascontiguousarray(start_cost, dtype=np.float64)
    T = np.ascontiguousarray(step_cost, dtype=np.float64)
    if s.ndim != 1 or s.size == 0:
        raise ValueError(f"start_cost must be (K,) with K >= 1, got shape {s.shape}")
    K = s.size
    if T.ndim != 3 or T.shape[1:] != (K, K):
        raise ValueError(f"step_cost must be (n - 1, {K}, {K}), got shape {T.shape}")
    n = T.shape[0] + 1
    c = np.full(n, K, dtype=np.int64) if count is None else np.asarray(count, dtype=np.int64)
    if c.shape != (n,) or c.min() < 1 or c.max() > K:
        raise ValueError(f"count must be (n,) = ({n},) with values 1..{K}, got {c.tolist()}")
    choice, cost = _layers(s, T, c)
    if not np.isfinite(cost):
        raise ValueError("no choice of candidates has a finite cost")
    return ConfigurationChoice(choice, float(cost))
