"""Sequencers on the time matrix: nearest neighbour, 2-opt, the thesis' chained 2-opt, and
``best`` (fast-tsp's Lin–Kernighan search, then 2-opt/Or-opt on the exact float costs)."""

from __future__ import annotations

import threading
import time

import numba
import numpy as np
from numba import njit

from holeseq.sequencing.core import (
    Problem,
    double_bridge,
    local_search,
    neighbour_lists,
    rng_state,
    tour_cost,
    two_opt_rows,
)

EPS = 1e-12


@njit(cache=True)
def nn_order(C, F, has_f, big, first, last):
    """Nearest neighbour from ``first``; ``last`` (>= 0) is kept for the end."""
    n = C.shape[0]
    order = np.empty(n, dtype=np.int64)
    used = np.zeros(n, dtype=np.bool_)
    cur = first
    order[0] = cur
    used[cur] = True
    for k in range(1, n):
        best = np.inf
        bj = -1
        for j in range(n):
            if used[j] or (j == last and k < n - 1):
                continue
            c = C[cur, j]
            if has_f and F[cur, j]:
                c += big
            if bj < 0 or c < best:
                best, bj = c, j
        order[k] = bj
        used[bj] = True
        cur = bj
    return order


class Incumbent:
    """The best order so far, kept where an interrupt can find it."""

    def __init__(self) -> None:
        self.order: np.ndarray | None = None
        self.cost = np.inf
        self.bound = -np.inf  # a lower bound a method proved on its way (exact's LP)

    def offer(self, problem: Problem, order: np.ndarray) -> None:
        order = np.asarray(order, dtype=np.int64)
        c = _aug_cost(problem, order)
        if self.order is None or c < self.cost - EPS * abs(self.cost):
            self.order, self.cost = order.copy(), c


def _aug_cost(problem: Problem, order) -> float:
    """Cost including penalties (forbidden pairs, broken fixed ends): what the search minimises."""
    C, dcost, F, has_f, big = problem.arrays()
    return float(tour_cost(C, problem.n, dcost, F, has_f, big, problem.order_to_tour(order)))


def _first(problem: Problem) -> tuple[int, int]:
    first = problem.start if problem.start is not None else 0
    last = problem.end if (problem.end is not None and not problem.closed) else -1
    if problem.start is None and problem.end is not None and not problem.closed:
        # only the end is fixed: build backwards from it
        return int(problem.end), -2
    return int(first), int(last)


def nn(problem: Problem, time_limit: float, seed: int, inc: Incumbent, **_) -> str:
    """Nearest neighbour on the time matrix (from the fixed start, else the first hole)."""
    C, _, F, has_f, big = problem.arrays()
    first, last = _first(problem)
    order = nn_order(C, F, has_f, big, first, max(last, -1))
    if last == -2:
        order = order[::-1]
    inc.offer(problem, order)
    return "converged"


def _two_opt_until(problem: Problem, tour: np.ndarray, deadline: float) -> bool:
    """2-opt over all pairs of edges on ``tour`` (in place) in full passes from position 0,
    a slice of positions at a time so that the clock is read every ~2e6 pairs (a pass over
    5915 holes takes about a second); True once a whole pass is without a move (a local
    optimum), False at ``deadline`` [perf_counter s]."""
    C, dcost, F, has_f, big = problem.arrays()
    rows = tour.shape[0] - 1
    step = max(1, 2_000_000 // max(rows, 1))
    i = quiet = 0  # quiet: positions scanned since the last move
    while time.perf_counter() < deadline:
        i1 = min(i + step, rows)
        moved = two_opt_rows(C, problem.n, dcost, F, has_f, big, tour, EPS, i, i1)
        quiet = 0 if moved else quiet + (i1 - i)
        if quiet >= rows:
            return True
        i = 0 if i1 >= rows else i1
    return False


def two_opt(problem: Problem, time_limit: float, seed: int, inc: Incumbent, **_) -> str:
    """Nearest neighbour, then 2-opt over all pairs of edges to a local optimum."""
    t0 = time.perf_counter()
    nn(problem, time_limit, seed, inc)
    tour = problem.order_to_tour(inc.order)
    done = _two_opt_until(problem, tour, t0 + time_limit)
    inc.offer(problem, problem.tour_to_order(tour))
    return "converged" if done else "time-limit"


def chained_two_opt(
    problem: Problem,
    time_limit: float,
    seed: int,
    inc: Incumbent,
    *,
    max_kicks: int | None = None,
    **_,
) -> str:
    """The thesis' Table 5.2: nearest-neighbour start; repeat until the time limit: random
    double bridge on the current tour, 2-opt to a local optimum, keep the best. (The current
    tour walks on from each local optimum; it is not reset to the best.)"""
    t0 = time.perf_counter()
    nn(problem, time_limit, seed, inc)
    C, dcost, F, has_f, big = problem.arrays()
    n = problem.n
    cur = problem.order_to_tour(inc.order)

    def local_optimum(tour) -> bool:
        return _two_opt_until(problem, tour, t0 + time_limit)

    done = local_optimum(cur)
    best = tour_cost(C, n, dcost, F, has_f, big, cur)
    inc.offer(problem, problem.tour_to_order(cur))
    if not done:
        return "time-limit"
    rng = rng_state(seed)
    kicks = 0
    while time.perf_counter() - t0 < time_limit:
        if max_kicks is not None and kicks >= max_kicks:
            return "converged"
        if cur.shape[0] < 4:
            return "converged"
        cur = double_bridge(cur, rng)
        local_optimum(cur)
        kicks += 1
        c = tour_cost(C, n, dcost, F, has_f, big, cur)
        if c < best - EPS * abs(best):
            best = c
            inc.offer(problem, problem.tour_to_order(cur))
    return "time-limit"


# fast-tsp's cost of a move between consecutive clusters on top of its scaled cost (<= 21 000):
# 1.5 x that and more keeps 2-opt and Or-opt moves from crossing again; with 21 000 it stays
# below the forbidden pairs' 63 001 and within 16 bits
CROSSING = 32000


def _uint16_matrix(problem: Problem) -> np.ndarray:
    """The closed-tour form as fast-tsp's integers (< 65 536), scaled linearly.

    Without fixed ends or forbidden pairs the largest cost maps to 65 000 (no clipping: the
    search's candidate lists need the true order of the costs). With them, penalties must fit
    too: costs map so that their 99th percentile is 21 000 (the rare longer ones, which no good
    order uses, are capped there) and a dropped fixed-end edge or a forbidden pair costs
    3 x 21 000 + 1. With ordered clusters the penalty comes off before the scaling and
    `CROSSING` goes on after it: above any one move's cost, so that 2-opt and Or-opt moves
    never cross more often (`holeseq.sequencing.clusters`), below the forbidden pairs'.
    The exact float costs are used again in the polish afterwards.
    """
    C, _, F, has_f, _ = problem.arrays()
    n = problem.n
    N = problem.N
    fixed = [] if problem.closed else [x for x in (problem.start, problem.end) if x is not None]
    oc = problem.clusters
    penalties = bool(fixed) or has_f or oc is not None
    lab = np.zeros(n, dtype=np.int64) if oc is None else oc.labels
    pen = 0.0 if oc is None else oc.penalty
    if n < 2:
        return np.zeros((N, N), dtype=np.int64)
    cap = 21000 if penalties else 65000
    if penalties:  # the 99th percentile of the off-diagonal costs (a sample: only a scale)
        rng = np.random.default_rng(0)
        m = min(n * (n - 1), 400_000)
        i = rng.integers(0, n, m)
        j = (i + rng.integers(1, n, m)) % n
        keep = (F[i, j] == 0) if has_f else np.ones(m, dtype=bool)
        base = C[i, j] - pen * (lab[i] != lab[j])
        ref = float(np.percentile(base[keep], 99)) if keep.any() else 1.0
    else:
        ref = float(_offdiag_max(C, n))
    if not ref > 0:
        ref = 1.0
    penalty = 3 * 21000 + 1
    M = _scaled(C, n, N, cap / ref, cap, F, has_f, penalty, lab, pen, CROSSING)
    if not problem.closed:
        dummy = np.zeros(n, dtype=np.int64) if not fixed else np.full(n, penalty)
        for x in fixed:
            dummy[x] = 0
        M[n, :n] = dummy
        M[:n, n] = dummy
        M[n, n] = 0
    return M


@njit(cache=True)
def _offdiag_max(C, n):
    m = 0.0
    for i in range(n):
        for j in range(n):
            if i != j and C[i, j] > m:
                m = C[i, j]
    return m


@njit(cache=True)
def _scaled(C, n, N, scale, cap, F, has_f, penalty, lab, pen, crossing):
    """Symmetric (the larger of the two directions) integer costs, capped; forbidden pairs
    at ``penalty``; moves between clusters (``lab``) without their float ``pen`` and with
    ``crossing``; the dummy row and column left 0 for the caller."""
    M = np.zeros((N, N), dtype=np.int64)
    for i in range(n):
        for j in range(i + 1, n):
            c = max(C[i, j], C[j, i])
            cross = lab[i] != lab[j]
            if cross:
                c -= pen
            v = min(round(c * scale), cap)
            if cross:
                v += crossing
            if has_f and (F[i, j] or F[j, i]):
                v = penalty
            v = min(max(v, 0), 65535)
            M[i, j] = v
            M[j, i] = v
    return M


def _repair(problem: Problem, tour: np.ndarray) -> np.ndarray:
    """A closed tour over N nodes -> a valid order (fixed ends honoured)."""
    order = problem.tour_to_order(tour)
    if problem.closed:
        return order
    o = list(order)
    for x, at_end in ((problem.start, False), (problem.end, True)):
        if x is None:
            continue
        if (o[-1] if at_end else o[0]) != x:
            o.remove(x)
            if at_end:
                o.append(x)
            else:
                o.insert(0, x)
    return np.array(o, dtype=np.int64)


def polish(problem: Problem, order: np.ndarray, neighbours: int = 12, nb=None) -> np.ndarray:
    """2-opt + Or-opt over neighbour lists on the exact float costs (``nb``: lists to reuse)."""
    C, dcost, F, has_f, big = problem.arrays()
    tour = problem.order_to_tour(order)
    if nb is None:
        nb = neighbour_lists(C, problem.n, dcost, F, has_f, big, tour.shape[0], neighbours)
    local_search(C, problem.n, dcost, F, has_f, big, tour, nb, EPS, 50 * tour.shape[0])
    return problem.tour_to_order(tour)


# Problems of `ALONGSIDE_HOLES` holes and more are bounded alongside their `best` search, on 2
# cores and more (`holeseq.sequencing.solve`, `pipeline.groups._search_group`): fast-tsp in a
# thread of its own (`BackgroundBest`) for `ALONGSIDE_SHARE` of the budget, the bound all of
# it. One thread of fast-tsp needs about twice the time of two (the panel's joint group, 10
# runs each: the best order 8 times in 3 s on 2 threads, 4 times in 3 s and 8 in 6 s on one),
# and the bound has one core either way (the second one's parallel kernels gain it little):
# 0.9 instead of 0.6 found the best known orders in 6 of 6 runs at 10 s (panel and ring),
# against 5 of 7, with the same bounds. Below, the search comes first: branch and bound (up to
# `lpbound.BRANCH_NODES` nodes) needs its order from the start
ALONGSIDE_SHARE = 0.9
ALONGSIDE_HOLES = 500


class BackgroundBest:
    """`best` with its Lin–Kernighan search (fast-tsp) in a thread of its own, so that the
    caller's thread can compute a bound meanwhile. fast-tsp's C++ runs without the GIL and is
    all that runs in that thread: numba's kernels stay on the caller's (its workqueue layer
    takes one parallel launch at a time). The nearest-neighbour order and its polish are made
    at once (`order`); `finish` waits for the search and polishes its tour.

    Parameters
    ----------
    problem : Problem
        What to search; its costs may be raised meanwhile (exact times for estimates): the
        polish in `finish` uses them as they are then.
    time_limit : float
        [s] for the whole search, polish included.
    threads : int
        fast-tsp's threads; with 1 (the caller computes meanwhile) the caller's thread runs
        numba's parallel kernels on one thread fewer until `finish` or `close` (numba's count
        is per thread): the search's core is its own.
    inc : Incumbent, optional
        Where the orders go (a new one if not given).
    deferred : bool
        Make the nearest-neighbour order at once but start the search only at `begin` (or
        `finish`), on the costs of then: a bound that refines costs first gives the search
        better ones (`holeseq.pipeline.groups`). ``time_limit`` still counts from here.
    """

    def __init__(self, problem: Problem, time_limit: float, threads: int = 1,
                 inc: Incumbent | None = None, deferred: bool = False) -> None:  # fmt: skip
        self._t0 = time.perf_counter()
        self._time_limit = time_limit
        self._threads = threads
        self.problem = problem
        self.inc = Incumbent() if inc is None else inc
        self._tour: np.ndarray | None = None
        self._error: BaseException | None = None
        self._thread: threading.Thread | None = None
        self._numba_threads = 0  # the caller's count to restore, 0: none lowered
        self.started = False
        # a quick incumbent first: what Ctrl-C returns if it comes early
        nn(problem, time_limit, 0, self.inc)
        self._nb = self._neighbours(problem)
        tp = time.perf_counter()
        if problem.n <= 2000:  # on large parts the time is better spent in fast-tsp
            self.inc.offer(problem, polish(problem, self.inc.order, nb=self._nb))
        self._polish_s = time.perf_counter() - tp
        if not deferred:
            self.begin()

    @staticmethod
    def _neighbours(problem: Problem) -> np.ndarray:
        C, dcost, F, has_f, big = problem.arrays()
        return neighbour_lists(C, problem.n, dcost, F, has_f, big, problem.N, 12)

    def begin(self, problem: Problem | None = None) -> None:
        """Start the search (once; later calls do nothing), on ``problem``'s costs if given
        (the same holes and rules as the first, its costs raised or lowered meanwhile: the
        best order so far is costed on it again), for what is left of the time limit."""
        if self.started:
            return
        self.started = True
        if problem is not None:
            self.problem = problem
            self._nb = self._neighbours(problem)
            self.inc.cost = _aug_cost(problem, self.inc.order)
        if self.problem.n <= 3:
            return
        M = _uint16_matrix(self.problem)
        remaining = self._time_limit - (time.perf_counter() - self._t0)
        # keep time for the final polish (from a good tour it is quicker than from NN's)
        budget = max(0.05, remaining - min(0.5, 0.05 * self._time_limit) - 0.5 * self._polish_s)
        self._thread = threading.Thread(target=self._search, args=(M, budget, self._threads),
                                        name="holeseq-fast-tsp", daemon=True)  # fmt: skip
        self._thread.start()
        if self._threads == 1 and numba.get_num_threads() > 1:
            self._numba_threads = numba.get_num_threads()
            numba.set_num_threads(self._numba_threads - 1)

    def _search(self, M: np.ndarray, budget: float, threads: int) -> None:
        import fast_tsp

        # fast-tsp's default candidates ('auto': alpha-nearness from a subgradient ascent
        # fitted to a tenth of the budget, else the nearest) against 'alpha' (LKH's whole
        # ascent, up to half the budget), 2026-12-24: on the panel's joint problem (1 thread,
        # 534.69 s the best known) 29 of 44 runs against 34 of 44 at 2-6 s, 20 of 20 each at
        # 9 s, 3 of 8 against 2 of 8 at 1 s; in the pipeline at 10 s 24 of 28 against 26 of
        # 28; TSPLIB at 1 and 3 s mixed (fl1400, pr1002, u1432 better, nrw1379 worse in 4 of
        # 4): no case for 'alpha'
        try:
            self._tour = np.asarray(fast_tsp.find_tour(M, budget, max_threads=threads),
                                    dtype=np.int64)  # fmt: skip
        except BaseException as exc:  # raised again in the caller's thread
            self._error = exc

    @property
    def order(self) -> np.ndarray:
        """The best order so far (the polished nearest-neighbour order until `finish`)."""
        return self.inc.order

    def done(self) -> bool:
        """Whether the search has ended (`finish` then returns without waiting); False
        before `begin`."""
        return self.started and (self._thread is None or not self._thread.is_alive())

    def close(self) -> None:
        """Give the caller's thread its numba threads back without waiting for the search
        (after Ctrl-C: the search runs out its time in the background)."""
        if self._numba_threads:
            numba.set_num_threads(self._numba_threads)
            self._numba_threads = 0

    def finish(self) -> np.ndarray:
        """Wait for the search (started now if it was deferred), polish its tour on the costs
        as they are now; the best order."""
        self.begin()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
            self.close()
            if self._error is not None:
                raise self._error
            order = _repair(self.problem, self._tour)
            self.inc.offer(self.problem, order)
            self.inc.offer(self.problem, polish(self.problem, order, nb=self._nb))
        return self.inc.order


def best(problem: Problem, time_limit: float, seed: int, inc: Incumbent, **_) -> str:
    """fast-tsp (MIT; Lin–Kernighan steps on alpha-nearness candidates, both cores) on the
    scaled integer form, then 2-opt + Or-opt on the exact float costs."""
    search = BackgroundBest(problem, time_limit, threads=2, inc=inc)
    search.finish()
    return "converged" if problem.n <= 3 else "time-limit"
