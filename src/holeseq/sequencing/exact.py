"""Provably optimal orders for small parts: dynamic programming (Held–Karp, up to
`DP_LIMIT` holes); beyond, the cutting-plane LP with HiGHS branch and bound (`lpbound`), where
it finishes; the plain MILP with lazily added subtour cuts (`_milp`) when the best order found
breaks a constraint (no upper cost to fix edges against)."""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from holeseq.sequencing.core import Problem
from holeseq.sequencing.heuristics import Incumbent
from holeseq.sequencing.heuristics import best as best_heuristic
from holeseq.sequencing.lpbound import MAX_NODES as LP_MAX_NODES
from holeseq.sequencing.lpbound import solve_lp
from holeseq.sequencing.lpbound import warm_up as lp_warm_up

DP_LIMIT = 15


@njit(cache=True)
def _dp(C, F, has_f, big, closed, s, e):
    n = C.shape[0]
    full = (1 << n) - 1
    INF = np.inf
    dp = np.full((1 << n, n), INF)
    par = np.full((1 << n, n), -1, dtype=np.int64)
    if closed:
        dp[1, 0] = 0.0
    elif s >= 0:
        dp[1 << s, s] = 0.0
    else:
        for j in range(n):
            dp[1 << j, j] = 0.0
    for S in range(1, full + 1):
        for j in range(n):
            v = dp[S, j]
            if v == INF or not (S >> j) & 1:
                continue
            for k in range(n):
                if (S >> k) & 1:
                    continue
                if e >= 0 and k == e and (S | (1 << k)) != full:
                    continue  # the fixed end comes last
                c = C[j, k]
                if has_f and F[j, k]:
                    c += big
                T = S | (1 << k)
                if v + c < dp[T, k]:
                    dp[T, k] = v + c
                    par[T, k] = j
    best = INF
    bj = -1
    for j in range(n):
        v = dp[full, j]
        if closed:
            c = C[j, 0]
            if has_f and F[j, 0]:
                c += big
            v = v + c if j != 0 or n == 1 else v
        if e >= 0 and j != e:
            continue
        if v < best:
            best, bj = v, j
    order = np.empty(n, dtype=np.int64)
    S = full
    j = bj
    for k in range(n - 1, -1, -1):
        order[k] = j
        pj = par[S, j]
        S &= ~(1 << j)
        j = pj
    return order, best


def dynamic_programming(problem: Problem) -> np.ndarray:
    C, _, F, has_f, big = problem.arrays()
    s = -1 if problem.start is None else int(problem.start)
    e = -1 if problem.end is None or problem.closed else int(problem.end)
    order, _ = _dp(C, F, has_f, big, problem.closed, s, e)
    return order


def _milp(problem: Problem, time_limit: float, inc: Incumbent) -> bool:
    """Symmetric edge formulation on the closed-tour form; True when proven optimal."""
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import coo_matrix

    t0 = time.perf_counter()
    C, _dcost, F, has_f, _big = problem.arrays()
    n, N = problem.n, problem.N
    iu, ju = np.triu_indices(N, 1)
    m = iu.size
    cost = np.empty(m)
    lo = np.zeros(m)
    hi = np.ones(m)
    real = (iu < n) & (ju < n)
    cost[real] = C[iu[real], ju[real]]
    if has_f:
        hi[real & (F[np.minimum(iu, n - 1), np.minimum(ju, n - 1)] > 0)] = 0.0
    dummy = ~real
    cost[dummy] = 0.0
    for x in (problem.start, problem.end):
        if x is not None and not problem.closed:
            lo[dummy & ((iu == x) | (ju == x))] = 1.0
    rows = np.concatenate([iu, ju])
    cols = np.concatenate([np.arange(m), np.arange(m)])
    A = [coo_matrix((np.ones(2 * m), (rows, cols)), shape=(N, m))]
    lb_rows = [np.full(N, 2.0)]
    ub_rows = [np.full(N, 2.0)]
    while True:
        remaining = time_limit - (time.perf_counter() - t0)
        if remaining <= 0.05:
            return False
        from scipy.sparse import vstack

        res = milp(
            cost,
            constraints=LinearConstraint(vstack(A).tocsr(), np.concatenate(lb_rows),
                                         np.concatenate(ub_rows)),
            integrality=np.ones(m),
            bounds=Bounds(lo, hi),
            options={"time_limit": remaining, "disp": False},
        )  # fmt: skip
        if res.x is None:
            return False
        x = res.x > 0.5
        # connected components of the chosen edges
        adj = [[] for _ in range(N)]
        for k in np.flatnonzero(x):
            adj[iu[k]].append(ju[k])
            adj[ju[k]].append(iu[k])
        comp = -np.ones(N, dtype=int)
        c = 0
        for v in range(N):
            if comp[v] >= 0:
                continue
            stack = [v]
            comp[v] = c
            while stack:
                u = stack.pop()
                for w in adj[u]:
                    if comp[w] < 0:
                        comp[w] = c
                        stack.append(w)
            c += 1
        if c == 1:
            tour = [0]
            prev = -1
            while len(tour) < N:
                nxt = next(w for w in adj[tour[-1]] if w != prev)
                prev = tour[-1]
                tour.append(nxt)
            inc.offer(problem, problem.tour_to_order(np.array(tour)))
            return res.status == 0
        for k in range(c):
            S = comp == k
            cut = (S[iu] & ~S[ju]) | (~S[iu] & S[ju])
            A.append(coo_matrix(cut.astype(float)[None, :]))
            lb_rows.append(np.array([2.0]))
            ub_rows.append(np.array([np.inf]))


def exact(problem: Problem, time_limit: float, seed: int, inc: Incumbent, **_) -> str:
    """Optimal: DP up to 15 holes; else the best heuristic order, then the cutting-plane LP
    (`lpbound.solve_lp`: subtour, blossom and comb rows, reduced-cost fixing against that order,
    HiGHS branch and bound) until its bound meets the order's cost; "time-limit" if it did
    not in time."""
    if problem.n <= DP_LIMIT:
        inc.offer(problem, dynamic_programming(problem))
        return "optimal"
    if problem.N <= LP_MAX_NODES:
        lp_warm_up()  # compiled before the clock starts (seconds on a cold numba cache)
    t0 = time.perf_counter()
    best_heuristic(problem, min(2.0, 0.2 * time_limit), seed, inc)
    feasible = not problem.violations(inc.order)
    if problem.N <= LP_MAX_NODES and feasible:
        upper = problem.order_cost(inc.order)
        bound, tour = solve_lp(problem, problem.order_to_tour(inc.order), upper,
                               time_limit - (time.perf_counter() - t0),
                               branch_nodes=2000)  # fmt: skip
        if tour is not None:
            inc.offer(problem, problem.tour_to_order(tour))
        inc.bound = max(inc.bound, bound)
        cost = problem.order_cost(inc.order)
        # the bound keeps a 1e-9 margin below its value
        return "optimal" if cost <= bound * (1 + 2e-9) + 1e-12 else "time-limit"
    if _milp(problem, time_limit - (time.perf_counter() - t0), inc):
        return "optimal"
    return "time-limit"
