"""One group sequenced: its matrices (exact for every hole's nearest, estimates and bounds
elsewhere; `holeseq.pipeline.optimizer` tells why), the search, the order's moves timed exactly
and polished again, its lower bound; above `FULL_MATRIX_LIMIT` holes, the candidate-list search."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

from holeseq.costs import weighted_distance
from holeseq.costs.matrix import (
    FULL_MATRIX_LIMIT,
    candidate_times,
    estimate_and_bound_matrices,
    pair_bounds,
    pair_times,
    time_matrix,
)
from holeseq.errors import INTERRUPTS, InputError, is_interrupt
from holeseq.machine.model import Machine
from holeseq.pipeline.timing import order_times
from holeseq.sequencing import (
    OrderedClusters,
    Status,
    bound_and_tour,
    lp_warm_up,
    solve,
    uses_lp,
)
from holeseq.sequencing.core import Problem
from holeseq.sequencing.exact import DP_LIMIT
from holeseq.sequencing.heuristics import (
    ALONGSIDE_HOLES,
    ALONGSIDE_SHARE,
    BackgroundBest,
    polish,
)
from holeseq.sequencing.sparse import candidate_bound, sparse_search

__all__ = [
    "BEST_MIN_S",
    "EXACT_MATRIX_LIMIT",
    "EXACT_NEIGHBOURS",
    "GROUP_OVERHEAD_S",
    "JOINT_LIMIT",
    "LARGE_K",
    "SEARCH_AFTER_ROUNDS",
    "SEARCH_DELAY_MAX",
    "SEARCH_SHARE",
    "STOP_GAP",
    "GroupOrder",
    "GroupSearch",
    "sequence_group",
]


# below this budget [s] a group is searched by chained 2-opt, not fast-tsp (which takes about
# 0.09 s on any group, whatever its time limit: measured on 20-hole groups)
BEST_MIN_S = 0.15


# the search time a group costs besides its search: setting up its bound and search (1.8 ms
# median, 2.7 ms mean on 21-hole groups, measured); reserved from the limit for every group
GROUP_OVERHEAD_S = 0.003


# of a group's budget, the search's share when its bound is computed afterwards on the bound
# matrix; the rest is the bound's. The order is final early (bench/quality.py: the same travel
# at 1 s as at 30 s on three sample parts), the bound is not: on the bundled panel (both
# groups jointly, 2 cores) 0.3 instead of 0.5 gives gaps of 0.34 % instead of 0.35 % at 10 s
# and 0.46 % instead of 0.51 % at 3 s, the same order (534.79 s)
SEARCH_SHARE = 0.3
# a group's bound stops once its order is proven this close to optimal (a fraction): closer
# is not worth a planner's wait (the moves' own model is no closer to the machine than that)
STOP_GAP = 1e-3
EXACT_MATRIX_LIMIT = 120  # holes in a group: below it, the full exact matrix is cheap
# every hole's nearest timed exactly for the search and the bound (the s2 estimate elsewhere
# is 0.4 .. 1.9 x the s3 time, 1 % .. 99 %, and misleads the search; with 16 exact neighbours
# the bundled panel's search wrote 535.54 s, with 24 534.79 .. 534.98 s). Nearest by the
# estimate (`_exact_neighbours`, with `BOUND_NEIGHBOURS`): 21 pairs a hole on the panel,
# fewer than finding the 24 nearest by s3 took (45 a hole, and their bounds); the panel's
# bound at 3 s 532.1 s instead of 531.7 s with 24, the same orders (2 cores)
EXACT_NEIGHBOURS = 32
# where a group's bound runs alongside its search (`ALONGSIDE_HOLES`), the search starts
# after the LP's first rounds, or at this share of the budget if they take longer: their
# pricing times the pairs the LP's duals point at exactly (on the bundled panel ~1950 pairs
# in round 2, among them moves s2 puts 38 % above their s3 time, which the best orders use).
# On those costs one fast-tsp thread found the panel's best known order (534.69 s) in 5 of
# 6 runs of 8 s, on the estimates alone none in 10 (534.79 s); the pipeline at 10 s: 534.69 s
# in 3 runs of 3 (2026-12-23). Deferred only where the LP's first round fits in the delay
SEARCH_AFTER_ROUNDS = 2
SEARCH_DELAY_MAX = 0.15
# holes of groups sequenced jointly: their search and bound matrices and penalised copies,
# 4 x 72 MB at 3000
JOINT_LIMIT = 3000


@dataclass(frozen=True)
class GroupSearch:
    """What one search of a group gave: the order of its nodes, its lower bound [s] (NaN:
    none), how the search ended, the bound's seconds, whether it was interrupted."""

    order: np.ndarray
    lower_bound: float
    status: Status
    bound_s: float
    interrupted: bool


@dataclass(frozen=True)
class GroupOrder:
    """One group sequenced: the order of its holes (indices into its members), its lower
    bound [s] (NaN: none), status, whether interrupted, the matrix and search seconds (of
    the search the bound's), and whether it took the large-part search."""

    order: np.ndarray
    lower_bound: float
    status: Status
    interrupted: bool
    matrix_s: float
    search_s: float
    bound_s: float
    large: bool


def _group_matrix(machine, nodes, strategy, path, k, labels=None, quiet=True):
    """The group's matrices (see the module docstring): ``E`` to search on (exact times of
    the k nearest, the s2 estimate elsewhere), ``B`` for the bound (exact times of the k
    nearest, lower bounds elsewhere), and which entries are exact. With ``labels`` (the
    groups of a joint sequencing, (n,)), only the blocks an order can use are timed: each
    group's own and those between consecutive groups, exactly where both groups are small.
    Not ``quiet``: progress bars on a terminal for the parts over ~2 s."""
    n = nodes.shape[0]
    # cheap timings are exact everywhere; and the bound matrix keeps the axes' limits, which
    # LinuxCNC does not and s2 need not (it would be no bound for them)
    if n <= EXACT_MATRIX_LIMIT or strategy in ("s1", "s2", "linuxcnc"):
        H = time_matrix(machine, nodes, strategy, path, quiet=quiet)
        return H, H, np.ones((n, n), dtype=bool)
    if labels is not None and labels.max() > 0:
        return _joint_matrix(machine, nodes, strategy, path, k, labels, quiet)
    E, B = estimate_and_bound_matrices(machine, nodes, path, quiet=quiet)
    exact = np.zeros((n, n), dtype=bool)
    _exact_neighbours(machine, nodes, strategy, path, k, E, B, exact, quiet=quiet)
    return E, B, exact


def _exact_neighbours(machine, nodes, strategy, path, k, E, B, exact, allowed=None,
                      quiet=True) -> None:  # fmt: skip
    """Every node's k nearest by the estimate ``E`` and `BOUND_NEIGHBOURS` nearest by the
    bound ``B`` timed exactly into ``E`` and ``B`` (and marked), each pair once; ``E`` raised
    to ``B`` elsewhere (an estimate below the bound would be a worse estimate than it).
    ``allowed`` (n, n) bool: the pairs an order can use (the others are not ranked). The
    estimate (s2, raised to the bound) ranks well: on the bundled panel its 32 nearest hold
    99 % of every hole's 24 nearest by s3; the bound's nearest add the moves the estimate
    overrates (s2 is up to 1.9 x s3); 21 pairs a hole in all, where finding the 24 nearest
    by s3 exactly (`candidate_times`) timed 45 a hole and their bounds besides."""
    n = nodes.shape[0]
    k = min(k, n - 1)
    sel = np.zeros((n, n), dtype=bool)
    kb = min(BOUND_NEIGHBOURS, n - 1)
    for s in range(0, n, _RANK_ROWS):  # in slices of rows: no second n x n float matrix
        rows = np.arange(s, min(n, s + _RANK_ROWS))
        for R, kk in ((np.maximum(E[rows], B[rows]), k), (B[rows], kb)):  # (copies)
            R[rows - s, rows] = np.inf
            if allowed is not None:
                R[~allowed[rows]] = np.inf
            top = np.argpartition(R, kk - 1, axis=1)[:, :kk]
            r = np.repeat(rows, kk)
            c = top.ravel()
            keep = np.isfinite(R[r - s, c])
            sel[r[keep], c[keep]] = True
    sel |= sel.T
    a, b = np.nonzero(np.triu(sel, 1))
    t = pair_times(machine, nodes, a, b, strategy, path, quiet=quiet)
    for M in (B, E):
        M[a, b] = M[b, a] = t
    exact[a, b] = exact[b, a] = True
    np.fill_diagonal(exact, True)
    np.maximum(E, B, out=E)


_RANK_ROWS = 512  # rows ranked at a time by `_exact_neighbours`
# and each node's nearest by the bound: on the 300-hole sample part the search wrote 179.19 s
# with the estimate's 32 alone, 179.00 s with these 16 besides (the optimum: 178.97 s)
BOUND_NEIGHBOURS = 16


def _joint_matrix(machine, nodes, strategy, path, k, labels, quiet=True):
    """`_group_matrix` of groups sequenced jointly: a small group's block (and the block to
    the next group, if that is small too) exact, a large one's as a single group's; between
    non-consecutive groups nothing (no order moves there)."""
    n = nodes.shape[0]
    B = np.zeros((n, n))
    E = np.zeros((n, n))
    exact = np.zeros((n, n), dtype=bool)
    idx = [np.flatnonzero(labels == g) for g in range(int(labels.max()) + 1)]
    small = [ig.size <= EXACT_MATRIX_LIMIT for ig in idx]
    for g, ig in enumerate(idx):
        own = np.ix_(ig, ig)
        if small[g]:
            B[own] = E[own] = time_matrix(machine, nodes[ig], strategy, path, quiet=quiet)
            exact[own] = True
        else:
            E[own], B[own] = estimate_and_bound_matrices(machine, nodes[ig], path,
                                                         quiet=quiet)  # fmt: skip
        if g + 1 < len(idx):
            a, b = np.meshgrid(ig, idx[g + 1], indexing="ij")
            both = small[g] and small[g + 1]
            if both:
                t = pair_times(machine, nodes, a.ravel(), b.ravel(), strategy, path)
                t = t.reshape(a.shape)
            else:
                t = _cross_bounds(machine, nodes, a, b, path)
            for M in (B, E):
                M[a, b] = t
                M[b, a] = t
            exact[a, b] = exact[b, a] = both
    if all(small):
        np.fill_diagonal(exact, True)
    else:
        allowed = np.abs(labels[:, None] - labels[None, :]) <= 1
        _exact_neighbours(machine, nodes, strategy, path, k, E, B, exact, allowed, quiet)
    return E, B, exact


# moves between two groups: the path bound (`pair_bounds`) for each hole's this many lowest
# by the joint-space time s1, s1 elsewhere (also a bound, 5x cheaper); one move of an order
# crosses, and those the search and the LP look at are among these (on the bundled panel:
# 0.6 s instead of 2.4 s for the 750 x 750 block, the same orders and bounds)
CROSS_TIGHT = 32


def _cross_bounds(machine, nodes, a, b, path):
    """Lower bounds [s] of the moves ``a[i, j] -> b[i, j]`` (index grids (m, p)) between two
    groups: the joint-space time s1 everywhere, the path bound where s1 is among a row's or
    a column's `CROSS_TIGHT` lowest."""
    t = pair_times(machine, nodes, a.ravel(), b.ravel(), "s1", "joint").reshape(a.shape)
    sel = np.zeros(a.shape, dtype=bool)
    for axis in (0, 1):  # the lowest of each column, then of each row
        if a.shape[axis] <= CROSS_TIGHT:
            sel[:] = True
            break
        low = np.argpartition(t, CROSS_TIGHT - 1, axis=axis)
        low = low[:CROSS_TIGHT] if axis == 0 else low[:, :CROSS_TIGHT]
        np.put_along_axis(sel, low, True, axis=axis)
    t[sel] = pair_bounds(machine, nodes, a[sel], b[sel], path)
    return t


LARGE_K = 10  # candidates per hole in a group above FULL_MATRIX_LIMIT


def _sequence_large(machine, nodes, start, time_limit, strategy, path, quiet):
    """A group above `FULL_MATRIX_LIMIT` holes (`holeseq.sequencing.sparse`): every hole's
    exact ``LARGE_K`` nearest by the joint-space time s1 (cheap to find, and below every
    limit-keeping strategy, so they also give a valid bound for s1, s3 and s4; 0 for the
    others), searched on the s2 estimate from the better of the program's order and a
    nearest-neighbour path. The order is timed exactly afterwards."""

    t0 = time.perf_counter()
    n = nodes.shape[0]
    cand = candidate_times(machine, nodes, k=min(LARGE_K, n - 1), strategy="s1",
                           path="joint", quiet=quiet)  # fmt: skip
    m_s = time.perf_counter() - t0
    initial = np.arange(n) if start is None else np.r_[start, np.delete(np.arange(n), start)]
    est = "s1" if strategy == "s1" else "s2"
    order, _ = sparse_search(cand, max(0.1, time_limit - m_s), start, strategy=est,
                             path="joint" if est == "s1" else path, initial=initial)  # fmt: skip
    lb = candidate_bound(cand) if strategy in ("s1", "s3", "s4") else 0.0
    return order, lb, Status.TIME_LIMIT, m_s


class _ExactPairs:
    """The group's move times, refined where asked (a `CostRefiner`): the exact times of
    the pairs, written into ``E`` and ``B`` (if given) and marked in ``exact``; returned
    with the groups' penalties (``oc``), as the penalised problems see them."""

    def __init__(self, machine, nodes, strategy, path, E, B, exact, oc) -> None:
        self.machine, self.nodes, self.strategy, self.path = machine, nodes, strategy, path
        self.E, self.B, self.exact, self.oc = E, B, exact, oc

    def __call__(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        t = pair_times(self.machine, self.nodes, a, b, self.strategy, self.path)
        for M in (self.E,) if self.B is None else (self.E, self.B):
            M[a, b] = M[b, a] = t
        self.exact[a, b] = self.exact[b, a] = True
        return t if self.oc is None else t + self.oc.extra(a, b)


def _search_group(
    machine: Machine,
    nodes: np.ndarray,
    start: int | None,
    end: int | None,
    method: str,
    time_limit: float,
    seed: int,
    strategy: str,
    path: str,
    E: np.ndarray,
    B: np.ndarray,
    exact: np.ndarray,
    bound: bool = True,
    labels: np.ndarray | None = None,
    free_start: bool = False,
) -> GroupSearch:
    """Order of the rows of ``nodes`` (a start node among them if ``start`` is given; with
    ``labels``, groups visited one after another, `holeseq.sequencing.clusters`). The search
    runs on ``E``; the moves the order uses are timed exactly into ``E`` and ``B`` (shared
    with later calls); the lower bound comes from ``B``. An order that does not keep the
    groups' order (a search that lost it) comes back with status INFEASIBLE. ``free_start``:
    the start node (the last one) is where an earlier search chose to end, so the bound is
    that of a path from any of the holes (valid whatever that search chose)."""
    n = nodes.shape[0]
    if n == 1:
        return GroupSearch(np.zeros(1, dtype=np.int64), 0.0, Status.OPTIMAL, 0.0, False)
    if n <= DP_LIMIT and method == "best":
        method = "exact"  # small enough to be solved, not searched
    elif method == "best" and time_limit < BEST_MIN_S:
        method = "chained-2opt"  # fast-tsp spends ~0.09 s whatever its limit (measured)
    t0 = time.perf_counter()
    separate = E is not B
    free_start = free_start and start is not None
    own_bound = separate or free_start  # computed here, after the search
    joint = labels is not None and labels.max() > 0
    oc = OrderedClusters.around(labels, E) if joint else None
    # zigzag and nn-distance order by the holes' poses (and eq. (5.2) distances), not by E
    distance = weighted_distance(machine, nodes) if method == "nn-distance" else None
    F = None if oc is None else oc.forbidden()
    exact_pairs = _ExactPairs(machine, nodes, strategy, path, E, B if separate else None,
                              exact, oc)  # fmt: skip

    def search_problem() -> Problem:
        """The search's costs as they are now, the groups' penalties on."""
        return Problem(C=E if oc is None else oc.apply(E.copy()), start=start, end=end,
                       forbidden=F, clusters=oc)  # fmt: skip

    def settle(problem: Problem, order: np.ndarray) -> np.ndarray:
        """Time the order's moves exactly and polish it again, until every move it uses is
        exact (at most 10 rounds)."""
        for _ in range(10):
            a, b = order[:-1], order[1:]
            todo = ~exact[a, b]
            if not todo.any():
                break
            a, b = a[todo], b[todo]
            t = exact_pairs(a, b)
            if oc is not None:
                problem.C[a, b] = problem.C[b, a] = t
            order = polish(problem, order)
        return order

    problem = search_problem()
    # the bound's seconds run alongside fast-tsp's (in its thread) where the machine has a
    # second core for it: the LP gets the whole budget, not what the search leaves
    alongside = (method == "best" and own_bound and bound and n >= ALONGSIDE_HOLES
                 and (os.cpu_count() or 1) >= 2)  # fmt: skip
    search = background = None
    # the search waits for the LP's first rounds where the LP is the bound (it then asks
    # `better` after every round) and its first round fits in the delay (`uses_lp`'s
    # estimate; else the search would wait for the round, on large groups at short budgets):
    # their refined costs are the search's too
    deferred = alongside and uses_lp(n + 1, SEARCH_DELAY_MAX * time_limit)
    rounds = 0
    try:
        if alongside:
            search = background = BackgroundBest(problem, time_limit * ALONGSIDE_SHARE,
                                                 deferred=deferred)  # fmt: skip
            r = GroupSearch(search.order, np.nan, Status.TIME_LIMIT, 0.0, False)
        else:
            share = SEARCH_SHARE if own_bound and bound else 1.0
            r = solve(E, method, time_limit=time_limit * share, seed=seed, start=start, end=end,
                      bound=bound and not own_bound, poses=nodes, distance=distance,
                      clusters=labels if joint else None)  # fmt: skip
        order = r.order
        if r.status != Status.INFEASIBLE:
            order = settle(problem, order)
        lb = r.lower_bound
        status = Status.INFEASIBLE if problem.violations(order) else r.status
        interrupted = r.interrupted
        bound_s = r.bound_s

        def searched() -> np.ndarray:
            """The background search's order (started now if it has not been, and waited
            for), settled; the cheaper of it and ``order``, on the costs as they are now."""
            nonlocal problem
            problem = search_problem()  # what the bound refined meanwhile too
            search.begin(problem)  # (a search deferred until now searches those costs)
            found = settle(problem, search.finish())
            if problem.violations(found) or not exact[found[:-1], found[1:]].all():
                return order
            return found if problem.order_cost(found) < problem.order_cost(order) - 1e-9 else order

        if search is not None and (not own_bound or not bound or status == Status.INFEASIBLE):
            order = searched()
            status = Status.INFEASIBLE if problem.violations(order) else status
            search = None
        if own_bound and bound and not interrupted and status != Status.INFEASIBLE:
            if free_start:  # the holes alone, from any of them (the start is node n - 1)
                m = n - 1
                sub = None if oc is None else OrderedClusters(oc.labels[:m], oc.penalty)
                Bs = B[:m, :m].copy() if oc is None else sub.apply(B[:m, :m].copy())
                pb = Problem(C=Bs, end=end, forbidden=None if F is None else F[:m, :m],
                             clusters=sub)  # fmt: skip
                seed_order = order[order != start]
            else:
                pb = Problem(C=B if oc is None else oc.apply(B.copy()), start=start, end=end,
                             forbidden=F, clusters=oc)  # fmt: skip
                seed_order = order
            left = max(0.005, time_limit - (time.perf_counter() - t0))
            tb = time.perf_counter()

            def better() -> np.ndarray | None:
                """The background search's order once it has ended (then None again), in the
                bound problem's holes; a deferred search started after the LP's first
                `SEARCH_AFTER_ROUNDS` rounds (or `SEARCH_DELAY_MAX` of the budget)."""
                nonlocal order, search, rounds
                if search is not None and not search.started:
                    rounds += 1
                    late = time.perf_counter() - t0 >= SEARCH_DELAY_MAX * time_limit
                    if rounds >= SEARCH_AFTER_ROUNDS or late:
                        search.begin(search_problem())  # (`searched` costs its order anew)
                    return None
                if search is None or not search.done():
                    return None
                order = searched()
                search = None
                return order[order != start] if free_start else order

            try:
                res = bound_and_tour(pb, seed_order, left, refine=exact_pairs, stop_gap=STOP_GAP,
                                     better=better)  # fmt: skip
                if search is not None:  # the bound ended first
                    order = searched()
                    search = None
                if res.tour is not None:  # branch and bound finished: its tour may be cheaper
                    found = pb.tour_to_order(res.tour)
                    found = np.r_[start, found] if free_start else found
                    order = _cheaper(search_problem(), order, found, settle, exact)
                a, b = order[:-1], order[1:]  # its cost on the bound's matrix, penalties on
                cost = float(B[a, b].sum()) + (0.0 if oc is None else float(oc.extra(a, b).sum()))
                lb = min(res.lower_bound, cost)
            except INTERRUPTS as exc:  # the order stands, without a bound
                if not is_interrupt(exc):
                    raise
                lb, status, interrupted = np.nan, Status.TIME_LIMIT, True
            else:
                status = Status.OPTIMAL if cost <= lb * (1 + 2e-9) else status
                # a bound of the penalised problem far below its penalties (a subgradient bound
                # in little time) is a valid but negative one: travel times never are
                lb = max(lb - pb.offset, 0.0)
            bound_s += time.perf_counter() - tb
        return GroupSearch(order, lb, status, bound_s, interrupted)
    finally:  # the caller's numba threads back, whatever happened
        if background is not None:
            background.close()


def _cheaper(problem: Problem, order: np.ndarray, other: np.ndarray, settle,
             exact: np.ndarray) -> np.ndarray:  # fmt: skip
    """The cheaper of ``order`` (every move exact) and ``other`` (settled first: its moves
    timed exactly) on ``problem``'s costs; ``order`` where ``other`` breaks a rule of the
    problem or is not exact, and on ties."""
    other = settle(problem, other)
    if problem.violations(other) or not exact[other[:-1], other[1:]].all():
        return order
    return other if problem.order_cost(other) < problem.order_cost(order) - 1e-9 else order


def sequence_group(machine, poses, parts, is_first, is_last, prev, first_hole, last_hole, budget,
                   method, seed, strategy, path, k, quiet, cache, pin_end=False,
                   last_group: int = 0, free_start: bool = False) -> GroupOrder | None:  # fmt: skip
    """Sequence the groups ``parts`` (their holes, in program order) jointly, one after
    another, from ``prev`` (where the machine stands) in ``budget`` [s]; the last hole kept
    last if ``pin_end`` (the last of them is group ``last_group``, 0-based). ``is_first`` /
    ``is_last``: the run holds the program's first / last group (``first_hole`` /
    ``last_hole`` apply). None: the groups are too many holes for a joint search, or it lost
    their order (sequence them one at a time instead). ``free_start``: ``prev`` is where an
    earlier search chose to end (the bound then holds from any hole)."""
    members = np.concatenate(parts)
    labels = np.repeat(np.arange(len(parts)), [len(p) for p in parts])
    sub = poses[members]
    s_local = None
    if prev is not None:
        sub = np.vstack([sub, prev])
        labels = np.r_[labels, 0]
        s_local = len(members)
    elif is_first and first_hole is not None:
        s_local = int(np.flatnonzero(members == first_hole)[0])
    e_local = None
    if is_last and last_hole is not None:
        e_local = int(np.flatnonzero(members == last_hole)[0])
    elif pin_end:
        e_local = len(members) - 1
        if s_local == e_local and prev is None and len(members) > 1:
            raise InputError(f"--start hole:{int(members[-1]) + 1} is the last hole of group "
                             f"{last_group + 1}, which stays last (the next group keeps an "
                             "axis where it leaves it): start at another hole")  # fmt: skip
    if len(parts) > 1 and sub.shape[0] > FULL_MATRIX_LIMIT:
        return None  # the candidate-list search keeps no groups' order: one at a time
    tm = time.perf_counter()
    if sub.shape[0] > FULL_MATRIX_LIMIT and pin_end:
        # no fixed end in the sparse search: the program's order (a later group keeps an
        # axis where this group's last hole leaves it)
        return GroupOrder(np.arange(len(members)), np.nan, Status.CONVERGED, False, 0.0, 0.0,
                          0.0, True)  # fmt: skip
    if sub.shape[0] > FULL_MATRIX_LIMIT:
        if e_local is not None:
            raise InputError(f"--end is not supported in a group of more than "
                             f"{FULL_MATRIX_LIMIT} holes")  # fmt: skip
        o, lb, st, m_s = _sequence_large(machine, sub, s_local, budget, strategy, path, quiet)
        s_s, intr, large, b_s = time.perf_counter() - tm - m_s, False, True, 0.0
    else:
        lab = labels if len(parts) > 1 else None
        E, B, exact = _group_matrix(machine, sub, strategy, path, k, lab, quiet)
        m_s = time.perf_counter() - tm
        if uses_lp(len(members) + 2, budget):
            # outside the clocks: on a cold numba cache (a first run after an install) the
            # LP's kernels compile for ~40 s at their first use, which inside the bound took
            # the deferred search's budget (the bundled panel at 10 s wrote 538.78 s, against
            # 534.69 s warm) and would take later groups' shares of the limit
            lp_warm_up()
        ts = time.perf_counter()
        r = _search_group(machine, sub, s_local, e_local, method, budget, seed, strategy, path,
                          E, B, exact, labels=lab, free_start=free_start)  # fmt: skip
        if r.status == Status.INFEASIBLE and lab is not None:
            return None
        o, lb, st, b_s, intr = r.order, r.lower_bound, r.status, r.bound_s, r.interrupted
        s_s, large = time.perf_counter() - ts, False
        cache.append((members, sub, s_local, E, B, exact, lab))
    free = e_local is None and (prev is not None or s_local is None)
    if intr and free:
        # interrupted: the best order so far, or the program's where that is faster
        mine = (
            np.arange(len(members))
            if prev is None
            else np.r_[len(members), np.arange(len(members))]
        )
        if (
            order_times(machine, sub, mine, strategy, path).sum()
            < order_times(machine, sub, o, strategy, path).sum()
        ):
            o = mine
    if prev is not None:
        o = o[o != len(members)]
    return GroupOrder(o, lb, st, intr, m_s, s_s, b_s, large)
