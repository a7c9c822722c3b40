"""Hole sequencing: an open-path travelling-salesman problem on the time matrix.

Every method has one signature and is found by name in `METHODS`:
``method(problem, time_limit, seed, incumbent, **options) -> status``; `solve` wraps them with
validation, a lower bound (`lower_bound`), the cost recomputed in float, and Ctrl-C handling.

========================  ==============================================================
``zigzag``                the planners' rows (section 5.2.1), from hole coordinates
``nn-distance``           the industry's nearest neighbour on eq. (5.2) (``distance=``)
``nn``                    nearest neighbour on the time matrix
``two-opt``               nearest neighbour + 2-opt to a local optimum
``chained-2opt``          the thesis' Table 5.2 (double-bridge kicks, until the time limit)
``best``                  fast-tsp (Lin–Kernighan, both cores) + 2-opt/Or-opt on float costs
``exact``                 dynamic programming (<= 15 holes) or LP bound + branch and bound
========================  ==============================================================
"""

from __future__ import annotations

import enum
import inspect
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from holeseq.errors import INTERRUPTS, check_choice, is_interrupt
from holeseq.sequencing.bound import held_karp_bound
from holeseq.sequencing.clusters import OrderedClusters
from holeseq.sequencing.configurations import ConfigurationChoice, best_configurations
from holeseq.sequencing.core import CostRefiner, Problem, symmetric
from holeseq.sequencing.exact import exact
from holeseq.sequencing.heuristics import (
    ALONGSIDE_HOLES,
    ALONGSIDE_SHARE,
    BackgroundBest,
    Incumbent,
    best,
    chained_two_opt,
    nn,
    polish,
    two_opt,
)
from holeseq.sequencing.industry import nn_distance, zigzag, zigzag_order
from holeseq.sequencing.lpbound import MAX_NODES as LP_MAX_NODES
from holeseq.sequencing.lpbound import lp_bound, solve_lp
from holeseq.sequencing.lpbound import warm_up as lp_warm_up
from holeseq.sequencing.sparse import candidate_bound, sparse_search

__all__ = [
    "METHODS",
    "BoundResult",
    "ConfigurationChoice",
    "CostRefiner",
    "OrderedClusters",
    "Problem",
    "SequenceResult",
    "Status",
    "best_configurations",
    "bound_and_tour",
    "held_karp_bound",
    "lower_bound",
    "lp_bound",
    "solve",
    "uses_lp",
    "zigzag_order",
]


class Status(str, enum.Enum):  # noqa: UP042 (StrEnum would change str(status))
    """How a search ended."""

    OPTIMAL = "optimal"  # proven: the cost meets the lower bound, or an exact method
    TIME_LIMIT = "time-limit"  # stopped by the time limit or Ctrl-C: the best order so far
    CONVERGED = "converged"  # the method finished on its own (construction, local optimum)
    INFEASIBLE = "infeasible"  # no order found that keeps the fixed ends and forbidden pairs


METHODS: dict[str, Callable[..., str]] = {
    "zigzag": zigzag,
    "nn-distance": nn_distance,
    "nn": nn,
    "two-opt": two_opt,
    "chained-2opt": chained_two_opt,
    "best": best,
    "exact": exact,
}


@dataclass
class SequenceResult:
    """The outcome of `solve`.

    Attributes
    ----------
    order : ndarray of int, shape (n,)
        A permutation of the holes (for ``closed``, the tour from hole ``start`` or 0).
    cost : float
        Recomputed in float from the cost matrix (the closing edge included for a tour).
    lower_bound : float
        No order is cheaper (`lower_bound`, or the cost itself when proven optimal).
    gap : float
        ``(cost - lower_bound) / lower_bound``: the order is at most this far from optimal.
    status : Status
    method : str
    elapsed_s : float
    interrupted : bool
        Ctrl-C ended the search.
    problems : list of str
        What an infeasible order breaks.
    bound_s : float
        Of ``elapsed_s``, the seconds spent on the lower bound after the search.
    """

    order: np.ndarray
    cost: float
    lower_bound: float
    gap: float
    status: Status
    method: str
    elapsed_s: float
    interrupted: bool = False
    problems: list[str] = field(default_factory=list)
    bound_s: float = 0.0


def _solve_candidates(cand, method, time_limit, start, end, closed, forbidden, t0, seed=0):
    """`solve` on `holeseq.costs.CandidateTimes` (`holeseq.sequencing.sparse`): any method
    name runs the candidate-list search; the bound is the candidates' (exact) one."""

    n = cand.n
    for name, v in (("end", end), ("forbidden", forbidden)):
        if v is not None:
            raise ValueError(f"{name} is not supported on candidate lists (a large part)")
    if closed:
        raise ValueError("closed tours are not supported on candidate lists (a large part)")
    if method == "exact":
        raise ValueError("method 'exact' needs a cost matrix, not candidate lists")
    start = _check_index("start", start, n)
    order, cost = sparse_search(cand, max(0.05, 0.95 * time_limit), start, seed=seed)
    lb = min(candidate_bound(cand), cost)
    gap = (cost - lb) / lb if lb > 0 else float("inf")
    if cost <= lb * (1 + 2e-9):
        status = Status.OPTIMAL
    elif time.perf_counter() - t0 >= 0.95 * time_limit:
        status = Status.TIME_LIMIT
    else:
        status = Status.CONVERGED
    elapsed = time.perf_counter() - t0
    name = f"{method} (candidate lists)"
    return SequenceResult(np.asarray(order), float(cost), float(lb), gap, status, name, elapsed)


def _canonical(problem: Problem, order: np.ndarray) -> np.ndarray:
    """The same tour or path in one orientation (costs are symmetric): a free path runs from
    its smaller end, a tour towards its smaller neighbour of the first hole. Searches that
    find the same tour then return the same order."""
    o = np.asarray(order, dtype=np.int64)
    if len(o) < 3:
        return o
    if problem.closed:
        return o if o[1] < o[-1] else np.concatenate([o[:1], o[:0:-1]])
    if problem.start is None and problem.end is None and problem.clusters is not None:
        return problem.clusters.oriented(o)
    if problem.start is None and problem.end is None and o[0] > o[-1]:
        return o[::-1].copy()
    return o


@dataclass(frozen=True)
class BoundResult:
    """A lower bound [cost unit] and, where branch and bound finished (small problems), the
    optimal closed tour it found on the bound's costs ((N,), else None)."""

    lower_bound: float
    tour: np.ndarray | None = None


def lower_bound(
    problem: Problem,
    order: np.ndarray,
    time_limit: float,
    refine: CostRefiner | None = None,
    stop_gap: float | None = None,
) -> float:
    """A lower bound on ``problem``'s optimal cost in ``time_limit`` [s]: the cutting-plane
    LP (`lp_bound`) up to `LP_MAX_NODES` nodes where the time allows a few of its rounds,
    else (or if it fails) the subgradient Held–Karp bound. ``order`` is a good order (its
    tour seeds the LP; its cost, if it is feasible, is the branch-and-bound target and the
    subgradient's). ``refine``: the LP raises the costs it uses to their final values
    (`CostRefiner`), in ``problem.C``; ``stop_gap``: the LP stops once ``order`` is proven
    within this fraction of optimal."""
    return bound_and_tour(problem, order, time_limit, refine, stop_gap).lower_bound


def uses_lp(N: int, time_limit: float) -> bool:
    """Whether `bound_and_tour` bounds a problem of ``N`` nodes (its closed form) by the LP in
    ``time_limit`` [s] (and so asks its ``better`` after every solve), not by the subgradient
    bound."""
    # the LP's first round (its setup and first solve) takes up to 3e-8 N^2 s (rl5915:
    # 0.8 s); in less time the LP has no bound yet
    return N <= LP_MAX_NODES and time_limit >= 3e-8 * N**2


def bound_and_tour(
    problem: Problem,
    order: np.ndarray,
    time_limit: float,
    refine: CostRefiner | None = None,
    stop_gap: float | None = None,
    better: Callable[[], np.ndarray | None] | None = None,
) -> BoundResult:
    """`lower_bound`, with the tour branch and bound found where it finished. ``better``:
    asked after each of the LP's solves for a better order found meanwhile (or None): its
    cost is then the one ``stop_gap`` is proven for (`lpbound.solve_lp`)."""
    use_lp = uses_lp(problem.N, time_limit)
    if use_lp:
        lp_warm_up()  # a cold numba cache would spend the time limit compiling
    t0 = time.perf_counter()
    lb = -np.inf
    tour = None
    feasible = not problem.violations(order)
    upper = problem.order_cost(order)
    if use_lp:
        lb, tour = solve_lp(
            problem,
            tour=problem.order_to_tour(order),
            upper=upper if feasible else None,
            time_limit=time_limit,
            refine=refine,
            stop_gap=stop_gap,
            better=better,
        )
    left = time_limit - (time.perf_counter() - t0)
    if lb == -np.inf:
        lb = held_karp_bound(problem, upper, time_limit=max(0.05, left))
    return BoundResult(float(lb), tour)


def _check_options(method: str, options: dict) -> None:
    """`ValueError` for an option ``method`` does not take (a misspelt ``max_kick`` would
    otherwise be swallowed by the methods' ``**_``)."""

    params = inspect.signature(METHODS[method]).parameters.values()
    known = [p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY]
    for name in options:
        if name not in known:
            listed = ", ".join(known) if known else "none"
            raise ValueError(f"method {method!r} has no option {name!r} (its options: {listed})")


def _forbidden(forbidden, n: int) -> np.ndarray | None:
    if forbidden is None:
        return None
    F = np.zeros((n, n), dtype=bool)
    arr = np.asarray(forbidden)
    if arr.dtype == bool and arr.shape == (n, n):
        F = arr | arr.T
    else:
        pairs = np.asarray(list(forbidden), dtype=np.int64).reshape(-1, 2)
        if pairs.size and (pairs.min() < 0 or pairs.max() >= n):
            raise ValueError(f"forbidden pairs must name holes 0..{n - 1}")
        F[pairs[:, 0], pairs[:, 1]] = True
        F[pairs[:, 1], pairs[:, 0]] = True
    np.fill_diagonal(F, False)
    return F if F.any() else None


def _check_index(name: str, v, n: int) -> int | None:
    if v is None:
        return None
    if not (isinstance(v, (int, np.integer)) and 0 <= int(v) < n):
        raise ValueError(f"{name} must be a hole index 0..{n - 1}, got {v!r}")
    return int(v)


def solve(
    cost,
    method: str = "best",
    *,
    time_limit: float = 10.0,
    seed: int = 0,
    start: int | None = None,
    end: int | None = None,
    closed: bool = False,
    forbidden=None,
    poses=None,
    distance=None,
    clusters=None,
    bound: bool = True,
    **options,
) -> SequenceResult:
    """Order the holes to minimise the total travel time.

    Parameters
    ----------
    cost : array_like, shape (n, n), or CandidateTimes
        Symmetric travel times [s] (`holeseq.time_matrix`), zero diagonal; or, for a large
        part, `holeseq.candidate_times`' lists (every method then runs the candidate-list
        search of `holeseq.sequencing.sparse`, with its candidate bound; ``start`` only).
    method : str
        A key of `METHODS`.
    time_limit : float
        [s], for the whole call (search and bound); honoured within 5 % + 0.2 s. The first
        bound of a process on a cold numba cache (just after installation) compiles the LP
        bound's kernels first, about 15 s, outside that budget.
    seed : int
        Seed of the randomised methods (``chained-2opt``); those of holeseq's own are
        deterministic for a seed when they end by convergence or ``max_kicks``. ``best``'s
        fast-tsp search has no seed: where it finds the same tour (the optimum, on most parts
        up to a few hundred holes) the order is the same, as every order is returned in one
        orientation; elsewhere its orders are equally good run to run, not identical.
    start, end : int, optional
        Fixed first / last hole of the open path.
    closed : bool
        A closed tour (TSPLIB benchmarking) instead of an open path.
    forbidden : iterable of (i, j) pairs or bool array (n, n), optional
        Pairs of holes that must never follow each other (collisions with fixtures).
    poses : array_like, shape (n, 5), optional
        Hole poses, for ``zigzag``.
    distance : array_like, shape (n, n), optional
        Eq. (5.2) distances (`holeseq.costs.weighted_distance`), for ``nn-distance``.
    clusters : array_like of int, shape (n,), optional
        Each hole's group, 0 .. G-1: the groups are visited one after another in that order,
        each in any order (`holeseq.sequencing.clusters`; not for ``zigzag`` and
        ``nn-distance``, which order by position).
    bound : bool
        Compute the lower bound (`lower_bound`; a share of the time limit).
    **options :
        Passed to the method (``max_kicks`` for ``chained-2opt``; ``tolerance`` for
        ``zigzag``).
    """
    t0 = time.perf_counter()
    check_choice(method, METHODS, "method")
    _check_options(method, options)
    if hasattr(cost, "neighbors") and hasattr(cost, "times"):  # CandidateTimes: a large part
        return _solve_candidates(cost, method, time_limit, start, end, closed, forbidden, t0, seed)
    C = np.asarray(cost, dtype=np.float64)
    if C.ndim != 2 or C.shape[0] != C.shape[1]:
        raise ValueError(f"cost must be a square matrix, got shape {C.shape}")
    n = C.shape[0]
    if n == 0:
        raise ValueError("cost has no holes")
    if not np.all(np.isfinite(C)):
        raise ValueError("cost must be finite")
    if not time_limit > 0:
        raise ValueError(f"time_limit must be > 0, got {time_limit}")
    start = _check_index("start", start, n)
    end = _check_index("end", end, n)
    if closed and end is not None:
        raise ValueError("a closed tour has no end")
    if start is not None and start == end and n > 1:
        raise ValueError("start and end must differ")
    C = symmetric(C)
    F = _forbidden(forbidden, n)
    oc = None
    if clusters is not None:
        if method in ("zigzag", "nn-distance") or closed:
            raise ValueError(f"clusters are for open paths ordered by cost, not {method!r}"
                             + (" (closed)" if closed else ""))  # fmt: skip
        oc = OrderedClusters.around(clusters, C)
        C = oc.apply(C.copy())
        F = oc.forbidden() if F is None else F | oc.forbidden()
    problem = Problem(
        C=C,
        closed=closed,
        start=start,
        end=end,
        forbidden=F,
        poses=None if poses is None else np.asarray(poses, dtype=float),
        distance=None if distance is None else np.asarray(distance, dtype=float),
        clusters=oc,
    )
    inc = Incumbent()
    if n == 1:
        order = np.zeros(1, dtype=np.int64)
        return SequenceResult(order, 0.0, 0.0, 0.0, Status.OPTIMAL, method, 0.0)
    interrupted = False
    status = Status.CONVERGED
    # the bound's share of the time; `exact` proves its own bound. fast-tsp's orders are
    # final early, the LP is not: on Gaussian clusters at 3 s, 0.4 instead of 0.25 proves
    # 0.5 % instead of 1.64 % (2000 points, 20 clusters), the same or better on 600..1200
    # points, orders within 0.05 % (2 cores, measured)
    share = {"best": 0.4, "chained-2opt": 0.25, "exact": 0.0}.get(method, 0.5)
    if n > 2000:  # the bound converges slowly there anyway; leave the time to the search
        share *= 0.5
    # the bound alongside the search (fast-tsp in its thread) where a second core is there
    search = None
    alongside = (method == "best" and bound and ALONGSIDE_HOLES <= n <= 2000
                 and METHODS["best"] is best and (os.cpu_count() or 1) >= 2)  # fmt: skip
    try:
        try:
            if alongside:
                search = BackgroundBest(problem, time_limit * ALONGSIDE_SHARE, inc=inc)
                status = Status.TIME_LIMIT
            else:
                budget = time_limit * (1.0 - share) if bound else time_limit
                status = Status(METHODS[method](problem, budget, seed, inc, **options))
        except INTERRUPTS as exc:
            if not is_interrupt(exc):
                raise
            interrupted = True
            status = Status.TIME_LIMIT
            if inc.order is None:
                raise
        lb = inc.bound
        if bound and not interrupted and status != Status.OPTIMAL and lb == -np.inf:
            # after the search: its order seeds the LP, its cost is the target of branch and
            # bound (and of the subgradient steps); not again where the method proved one
            left = max(0.005, time_limit - (time.perf_counter() - t0))
            tb = time.perf_counter()

            def better() -> np.ndarray | None:
                """The background search's order once it has ended (then None again)."""
                nonlocal search
                if search is None or not search.done():
                    return None
                order, search = search.finish(), None
                return order

            try:
                if search is None:
                    lb = lower_bound(problem, inc.order, left)
                else:
                    lb = bound_and_tour(problem, inc.order, left, better=better).lower_bound
            except INTERRUPTS as exc:  # the order stands; the bound is what was proved before
                if not is_interrupt(exc):
                    raise
                interrupted = True
                status = Status.TIME_LIMIT
            bound_s = time.perf_counter() - tb
        else:
            bound_s = 0.0
        if search is not None and not interrupted:  # the bound ended first: its order
            search.finish()
    finally:  # the caller's numba threads back, whatever happened
        if search is not None:
            search.close()
    order = inc.order
    if problem.violations(order):
        # a construction can walk into a forbidden pair; 2-opt/Or-opt on the penalised
        # costs takes it out where any order can
        order = polish(problem, order)
    order = _canonical(problem, order)
    c = problem.order_cost(order)
    problems = problem.violations(order)
    if problems:
        status = Status.INFEASIBLE
    if status == Status.OPTIMAL:
        lb = max(lb, c)
    elif lb > -np.inf and c <= lb * (1 + 2e-9) and not problems:
        status = Status.OPTIMAL
    lb = float(min(lb, c)) if lb > -np.inf else float("nan")
    c -= problem.offset
    if problem.offset:  # below the penalties, no bound: 0 is one where no cost is negative
        lb = max(lb - problem.offset, 0.0) if np.all(C >= 0) else lb - problem.offset
    gap = (c - lb) / lb if lb and lb > 0 else (0.0 if c == lb else float("nan"))
    return SequenceResult(
        order=order,
        cost=c,
        lower_bound=lb,
        gap=float(gap),
        status=status,
        method=method,
        elapsed_s=time.perf_counter() - t0,
        interrupted=interrupted,
        problems=problems,
        bound_s=bound_s,
    )
