"""The bound itself: cutting-plane rounds, reduced-cost fixing and branch and bound below
`BRANCH_NODES` nodes, and the entry points `lp_bound` and `solve_lp`."""

from __future__ import annotations

import time
from collections.abc import Callable

import highspy
import numpy as np

from holeseq.sequencing.core import CostRefiner, Problem
from holeseq.sequencing.heuristics import Incumbent, nn
from holeseq.sequencing.lpbound.graph import _components, _single_linkage
from holeseq.sequencing.lpbound.knobs import (
    BRANCH_NODES,
    END_GAME,
    LEAN_NODES,
    MAX_NODES,
    START_NEIGHBOURS,
)
from holeseq.sequencing.lpbound.model import _Model, _nearest_edges
from holeseq.sequencing.lpbound.separation import _blossom_cuts, _comb_cuts, _set_of, _subtour_cuts


def _branch_and_bound(lp: _Model, L: float, rc: np.ndarray, upper: float, time_limit: float):
    """HiGHS branch and bound on the LP's rows over the edges a tour no dearer than
    ``upper`` can use (reduced cost fixing: a tour with edge e costs at least L + rc_e),
    subtour rows added lazily. Returns (a lower bound, the optimal tour (N,) when it
    finished, else None)."""
    t0 = time.perf_counter()
    N = lp.N
    a, b = np.nonzero(np.triu(rc <= (upper - L) + 1e-9 * abs(upper), 1))
    m = _Model(lp.problem, presolve=True)
    m.add_edges(np.column_stack([a, b]))
    fixed = [v for v in (lp.s, lp.e) if v >= 0]  # edges every tour has (x >= 1)
    m.add_edges(np.array([[v, lp.n] for v in fixed], dtype=np.int64).reshape(-1, 2))
    m.add_cuts([(list(lp.sets[lp.set_row == r]), float(lp.rhs[r])) for r in range(lp.rhs.size)])
    m.h.changeColsIntegrality(m.eu.size, np.arange(m.eu.size, dtype=np.int32),
                              np.full(m.eu.size, highspy.HighsVarType.kInteger))  # fmt: skip
    m.h.setOptionValue("mip_rel_gap", 0.0)  # its dual bound is what we take
    m.h.setOptionValue("mip_abs_gap", 0.0)
    S_ = highspy.HighsModelStatus
    done = (S_.kOptimal, S_.kTimeLimit, S_.kInterrupt)
    deadline = t0 + 0.9 * time_limit  # HiGHS takes a while to stop

    def stop(event) -> None:  # HiGHS' own MIP time limit is checked too seldom
        if time.perf_counter() > deadline:
            event.interrupt()

    m.h.cbMipInterrupt += stop
    best = -np.inf
    tour = None
    while (left := time_limit - (time.perf_counter() - t0)) > 0.05:
        m.h.setOptionValue("time_limit", m.h.getRunTime() + float(left))
        m.h.run()
        status = m.h.getModelStatus()
        if status not in done:
            break
        best = max(best, float(m.h.getInfo().mip_dual_bound))
        if status != highspy.HighsModelStatus.kOptimal:
            break
        x = np.asarray(m.h.getSolution().col_value)
        lab, c = _components(N, m.eu, m.ev, x, 0.5, 2.0)
        if c == 1:  # a tour: optimal
            tour = _walk(N, m.eu[x > 0.5], m.ev[x > 0.5])
            break
        m.add_cuts([([S], float(S.sum()) - 1.0) for S in (_set_of(N, lab == k) for k in range(c))])
    return min(best, upper), tour


def _cluster_cuts(problem: Problem) -> list:
    """The subtour rows of the groups' unions before and after each boundary (the real
    nodes of groups 0..k and of k+1..G-1, k < G - 1), for a problem with ordered clusters:
    together they make an LP path cross each boundary at least once (x(delta(S)) >= 2
    for both sides, the dummy node's two edges counted in one of them), so from its first
    solve the LP pays the penalties every order pays (`Problem.offset`). Separation finds
    them in round 3; before, the bound is mostly penalty short (the bundled panel's after
    rounds 1 and 2: 134 and 232 s, with these rows 502 s; its order 534.69 s)."""
    oc = problem.clusters
    if oc is None or oc.count < 2:
        return []
    cuts = []
    N = problem.N
    for k in range(oc.count - 1):
        for side in (oc.labels <= k, oc.labels > k):
            S = np.zeros(N, dtype=np.bool_)
            S[: problem.n] = side
            if 2 <= S.sum() <= N - 2:
                cuts.append(([S], float(S.sum()) - 1.0))
    return cuts


def _refine_priced(lp: _Model, refine: CostRefiner, L: float, add: np.ndarray,
                   rc: np.ndarray) -> tuple[float, np.ndarray, int]:  # fmt: skip
    """The priced edges ``add`` (m, 2) with reduced costs ``rc`` refined: the bound ``L``
    with their new reduced costs (only their costs changed; each edge adds min(rc, 0) to it,
    `_price`), those still negative, and how many were refined. What pricing again gives,
    but for the edges beyond the ``limit`` most negative that the raised ones would have let
    in (the next round's pricing sees them), without another pass over every edge."""
    real = add[:, 1] < lp.n  # the dummy's edges cost 0 and stay so
    a, b = add[real, 0], add[real, 1]
    cost = np.zeros(rc.size)
    cost[real] = lp.C[a, b]
    count = lp.refine(refine, add)
    new_rc = rc.copy()
    new_rc[real] += lp.C[a, b] - cost[real]
    cost[real] = lp.C[a, b]
    L += float(np.minimum(new_rc, 0.0).sum() - rc.sum())
    keep = new_rc < -1e-9 * np.maximum(1.0, np.abs(cost))
    return L, add[keep], count


def _within(lb: float, upper: float | None, offset: float, gap: float | None) -> bool:
    """Whether ``upper`` is proven within ``gap`` (a fraction) of the optimum by ``lb``."""
    if gap is None or upper is None or not np.isfinite(lb) or lb - offset <= 0:
        return False
    return (upper - lb) <= gap * (lb - offset)


def _walk(N: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The closed tour through N nodes whose N edges are (a, b)."""
    nb = [[] for _ in range(N)]
    for u, v in zip(a.tolist(), b.tolist(), strict=True):
        nb[u].append(v)
        nb[v].append(u)
    tour = [0]
    prev = -1
    while len(tour) < N:
        nxt = nb[tour[-1]][0] if nb[tour[-1]][0] != prev else nb[tour[-1]][1]
        prev = tour[-1]
        tour.append(nxt)
    return np.array(tour, dtype=np.int64)


_WARM = False


def warm_up() -> None:
    """Compile this module's kernels (seconds on a cold numba cache, milliseconds after)
    on a tiny problem, so that a bound's time limit goes to the bound; once per process."""
    global _WARM
    if _WARM:
        return
    rng = np.random.default_rng(0)
    # clusters of three: the comb search sees tight sets to shrink
    P = (rng.uniform(0.0, 10.0, (10, 1, 2)) + rng.uniform(0.0, 0.5, (10, 3, 2))).reshape(-1, 2)
    C = np.sqrt(((P[:, None] - P[None]) ** 2).sum(axis=2))
    for closed in (True, False):
        problem = Problem(C=C, closed=closed, start=None if closed else 0)
        lp_bound(problem, upper=float(C.sum()), time_limit=60.0)
    _WARM = True


def lp_bound(
    problem: Problem,
    tour: np.ndarray | None = None,
    upper: float | None = None,
    time_limit: float = 2.0,
    **options,
) -> float:
    """A lower bound on the optimal cost of ``problem`` [same unit as its costs] from the
    subtour LP with blossom cuts, valid over all edges (see the module docstring).

    Parameters
    ----------
    tour : ndarray, shape (N,), optional
        A good closed tour of the problem's closed form (its edges seed the LP, its intervals
        are tried as subtour sets); a nearest-neighbour tour if not given.
    upper : float, optional
        The cost of a feasible order; with it and ``branch``, the time left after the LP
        goes to branch and bound on the edges a cheaper tour could use (small problems).
    time_limit : float
        [s]; the best bound of the dual solutions is returned when it runs out (the last
        solve, where a round would not fit, takes in the edges just priced, `END_GAME`).
    **options :
        Of `solve_lp`: ``blossoms`` (rows beyond the subtour LP, default True), ``branch``
        (default True), ``neighbours`` (each node's cheapest edges the LP starts from;
        default `START_NEIGHBOURS`),
        ``max_rounds`` (a cap on the LP solves, for results that do not depend on the clock),
        ``refine`` (a `CostRefiner`: estimates below the true costs, raised where the LP
        looks), ``stop_gap`` (stop once ``upper`` is proven within this fraction).
    """
    return solve_lp(problem, tour, upper, time_limit, **options)[0]


def solve_lp(
    problem: Problem,
    tour: np.ndarray | None = None,
    upper: float | None = None,
    time_limit: float = 2.0,
    blossoms: bool = True,
    branch: bool = True,
    neighbours: int | None = None,
    branch_nodes: int = BRANCH_NODES,
    lp_share: float = 0.5,
    max_rounds: int | None = None,
    refine: CostRefiner | None = None,
    stop_gap: float | None = None,
    better: Callable[[], np.ndarray | None] | None = None,
) -> tuple[float, np.ndarray | None]:
    """`lp_bound` and, when branch and bound (up to ``branch_nodes`` nodes) finished, the
    optimal closed tour (N,) it found (else None). ``max_rounds`` caps the cutting-plane
    rounds (LP solves) whatever the clock says: with ``time_limit=inf`` the bound is then
    the same on any machine. ``refine``: costs that may be raised (`CostRefiner`): after
    every solve, the edges the LP uses and those it prices in are refined first.
    ``stop_gap``: stop once ``upper`` is proven within this fraction of optimal (the
    problem's ``offset`` taken off both). ``better``: asked after every solve for an order
    found meanwhile (a search in another thread; None if there is none): where it keeps the
    problem's rules, its cost becomes ``upper`` if lower (branch and bound, decided at the
    start, still needs ``upper`` then)."""
    t0 = time.perf_counter()
    n, N = problem.n, problem.N
    C, _, F, has_f, big = problem.arrays()
    if N > MAX_NODES or N < 4:
        return -np.inf, None
    lp = _Model(problem)
    if neighbours is None:
        neighbours = START_NEIGHBOURS[N >= LEAN_NODES]
    edges = [_nearest_edges(C, n, F, has_f, min(neighbours, n - 1), big)]
    if not problem.closed:
        edges.append(np.column_stack([np.arange(n), np.full(n, n)]))
    if tour is None:  # a nearest-neighbour tour: a feasible edge set, intervals to try
        inc = Incumbent()
        nn(problem, 1.0, 0, inc)
        tour = problem.order_to_tour(inc.order)
    tour = np.asarray(tour, dtype=np.int64)
    edges.append(np.column_stack([tour, np.roll(tour, -1)]))
    # the minimum spanning tree links clusters that nearest neighbours do not
    tree = _single_linkage(C, n, N)
    edges.append(tree[3])
    lp.add_edges(np.concatenate(edges))
    lp.add_cuts(_cluster_cuts(problem))
    best = -np.inf
    k = neighbours
    bb = branch and upper is not None and N <= branch_nodes
    # where branch and bound follows, the cutting planes stop at half the time at the latest
    lp_limit = lp_share * time_limit if bb else time_limit
    rounds = 0
    priced_at = None  # when the last solve was priced [s, perf_counter]
    full_round = 0.0  # the last round's seconds, its cuts included
    separating = 0.0  # the last round's seconds from its pricing to its cuts' solve
    columns_only = False
    while (left := lp_limit - (time.perf_counter() - t0)) > 0.0:
        if max_rounds is not None and rounds >= max_rounds:
            break
        rounds += 1
        if not lp.solve(left):
            if lp.infeasible and k < n - 1:  # the edge set holds no tour: widen it
                k = min(2 * k, n - 1)
                lp.add_edges(_nearest_edges(C, n, F, has_f, k, big))
                continue
            break
        refined = 0 if refine is None else lp.refine(refine)
        # every dual solution gives a valid bound: the LP need not be optimal over all edges
        L, add, _rc = lp.price(4 * N)
        if refine is not None and add.shape[0]:  # priced in at their refined costs
            L, add, refined_add = _refine_priced(lp, refine, L, add, _rc)
            refined += refined_add
        best = max(best, L)
        if better is not None and (order := better()) is not None:
            if not problem.violations(order):
                c = problem.order_cost(order)
                upper = c if upper is None else min(upper, c)
        now = time.perf_counter()
        if now - t0 > lp_limit or _within(best, upper, problem.offset, stop_gap):
            break
        if priced_at is not None and not columns_only:
            full_round = now - priced_at
        priced_at = now
        # the end (`END_GAME`): instead of a round the clock would cut short (which proves
        # nothing), the edges just priced in are solved again without new rows (a few primal
        # iterations), which brings the bound up to this LP's value
        left = lp_limit - (now - t0)
        columns_only = bool(add.shape[0]) and lp.value > best and left < END_GAME * full_round
        if columns_only:
            lp.add_edges(add)
            continue
        if left < separating:  # no time would be left to solve its cuts
            break
        lp.purge()
        cuts = _subtour_cuts(lp, tour)
        if blossoms:
            cuts += _blossom_cuts(lp) + _comb_cuts(lp, tree)
            if not cuts:  # before giving up: other levels, and tight sets up to sizes
                cuts = _comb_cuts(lp, tree, wide=True)
        added = lp.add_edges(add) if add.shape[0] else 0
        separating = time.perf_counter() - now
        if cuts:
            lp.add_cuts(cuts)
        elif added == 0 and refined == 0:  # optimal over every edge, no cut found
            break
    left = time_limit - (time.perf_counter() - t0)
    found = None
    if (
        bb
        and np.isfinite(best)
        and left > 0.1
        and not _within(best, upper, problem.offset, stop_gap)
    ):
        rc = np.full((N, N), np.inf)
        L, _add, _rc = lp.price(0, rc)
        bb_bound, found = _branch_and_bound(lp, L, rc, upper, left)
        best = max(best, L, bb_bound)
    return best - 1e-9 * abs(best), found
