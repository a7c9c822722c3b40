"""Held–Karp lower bound: minimum 1-trees with subgradient-optimised node penalties.

For node penalties pi, the minimum 1-tree under costs ``c_ij + pi_i + pi_j`` minus
``2 sum(pi)`` is below every tour's cost; the bound is the best such value over the
iterations. An open path is a tour through the dummy node, whose two edges (free, or fixed
to the first / last hole) cost 0: the 1-tree's special node is the dummy with those edges.
Forbidden pairs keep their ``BIG`` surcharge (a relaxation that only raises the bound where a
tour could not use them anyway).
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from holeseq.sequencing.core import Problem

__all__ = ["held_karp_bound"]

PATIENT_BELOW = 300  # nodes


@njit(cache=True)
def _two_smallest(cost):
    """The two smallest finite entries of ``cost`` and where they are (first ones on ties;
    -1 where there is none): ``(b1, j1, b2, j2)``."""
    b1, b2 = np.inf, np.inf
    j1, j2 = -1, -1
    for j in range(cost.shape[0]):
        c = cost[j]
        if c < b1:
            b2, j2 = b1, j1
            b1, j1 = c, j
        elif c < b2:
            b2, j2 = c, j
    return b1, j1, b2, j2


@njit(cache=True)
def _one_tree(C, F, has_f, big, pi, closed, s, e, deg):
    """Value of the minimum 1-tree under penalties ``pi`` (already minus 2 sum pi); fills
    ``deg`` (degrees of the real nodes)."""
    n = C.shape[0]
    for j in range(n):
        deg[j] = 0
    first = 1 if closed else 0  # node 0 is the special node of a tour
    m = n - first
    key = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    intree = np.zeros(n, dtype=np.bool_)
    total = 0.0
    if m > 0:
        key[first] = 0.0
        for _ in range(m):
            u = -1
            best = np.inf
            for j in range(first, n):
                if not intree[j] and (u < 0 or key[j] < best):
                    best, u = key[j], j
            intree[u] = True
            if parent[u] >= 0:
                total += best
                deg[u] += 1
                deg[parent[u]] += 1
            for j in range(first, n):
                if not intree[j]:
                    c = C[u, j] + pi[u] + pi[j]
                    if has_f and F[u, j]:
                        c += big
                    if c < key[j]:
                        key[j] = c
                        parent[j] = u
    # the special node's two edges
    if closed:
        cost = np.full(n, np.inf)
        for j in range(1, n):
            c = C[0, j] + pi[0] + pi[j]
            if has_f and F[0, j]:
                c += big
            cost[j] = c
        b1, j1, b2, j2 = _two_smallest(cost)
        if j2 >= 0:
            total += b1 + b2
            deg[0] += 2
            deg[j1] += 1
            deg[j2] += 1
        total -= 2.0 * pi.sum()
        return total
    fixed = 0
    if s >= 0:
        total += pi[s]
        deg[s] += 1
        fixed += 1
    if e >= 0:
        total += pi[e]
        deg[e] += 1
        fixed += 1
    need = 2 - fixed
    if need > 0:
        cost = pi.copy()
        if s >= 0:
            cost[s] = np.inf
        if e >= 0:
            cost[e] = np.inf
        b1, j1, b2, j2 = _two_smallest(cost)
        if j1 >= 0:
            total += b1
            deg[j1] += 1
        if need == 2 and j2 >= 0:
            total += b2
            deg[j2] += 1
    total -= 2.0 * pi.sum()
    return total


@njit(cache=True)
def _subgradient(C, F, has_f, big, pi, closed, s, e, ub, iters, mu, state, patience):
    """``iters`` subgradient steps; ``state`` = [best, mu, stall]; the step size is halved
    after ``patience`` steps without a better bound. Returns the best bound."""
    n = C.shape[0]
    deg = np.empty(n, dtype=np.int64)
    best = state[0]
    stall = state[2]
    for _ in range(iters):
        val = _one_tree(C, F, has_f, big, pi, closed, s, e, deg)
        if best == -np.inf or val > best + 1e-12 * abs(best):
            best = val
            stall = 0.0
        else:
            stall += 1.0
            if stall >= patience:
                mu *= 0.5
                stall = 0.0
        norm = 0.0
        for j in range(n):
            g = deg[j] - 2
            norm += g * g
        if norm == 0.0:  # the 1-tree is a tour: optimal
            best = val
            break
        step = mu * max(ub - val, 1e-12 * abs(ub)) / norm
        for j in range(n):
            pi[j] += step * (deg[j] - 2)
        if mu < 1e-6:
            break
    state[0] = best
    state[1] = mu
    state[2] = stall
    return best


def held_karp_bound(
    problem: Problem, upper: float, time_limit: float = 2.0, max_iters: int | None = None
) -> float:
    """A lower bound on the optimal cost of ``problem`` [same unit as its costs].

    Parameters
    ----------
    upper : float
        Any feasible cost (the step size of the subgradient method aims at it).
    time_limit : float
        [s] for the iterations (at least one 1-tree is computed).
    max_iters : int, optional
        A cap on the subgradient steps below the method's own (``50 n + 2000`` under
        300 nodes, else ``20 n`` within [100, 1000]); with ``time_limit=inf`` the bound is the
        same on any machine.
    """
    C, _, F, has_f, big = problem.arrays()
    n = problem.n
    if n <= 1:
        return 0.0
    if problem.closed and n == 2:
        return 2.0 * float(C[0, 1])
    s = -1 if problem.start is None else int(problem.start)
    e = -1 if problem.end is None else int(problem.end)
    pi = np.zeros(n)
    state = np.array([-np.inf, 2.0, 0.0])
    t0 = time.perf_counter()
    batch = max(1, int(2e6 / max(n * n, 1)))
    total_iters = 0
    # small problems afford a patient ascent (measured on TSPLIB: pr226 1.79 % -> 0.34 %
    # below the optimum, pr136 1.38 % -> 0.87 %, in under 2 s); large ones would spend
    # their time limit before it converged
    small = n < PATIENT_BELOW
    patience = 100.0 if small else 20.0
    cap = 50 * n + 2000 if small else max(100, min(1000, 20 * n))
    if max_iters is not None:
        batch = min(batch, max_iters)
    max_iters = cap if max_iters is None else min(cap, max_iters)
    while True:
        _subgradient(C, F, has_f, big, pi, problem.closed, s, e, upper, batch, state[1], state,
                     patience)  # fmt: skip
        total_iters += batch
        if state[1] < 1e-6 or total_iters >= max_iters:
            break
        if time.perf_counter() - t0 > time_limit:
            break
    lb = float(state[0])
    # float rounding of the penalty sums: keep the bound safely below the optimum
    return lb - 1e-9 * abs(lb)
