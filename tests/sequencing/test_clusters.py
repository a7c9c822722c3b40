"""Ordered clusters (groups visited one after another) and refined costs: every method keeps
the groups' order, the exact methods find the brute-force optimum, every bound stays below it;
the LP bound raises only the costs it looks at and stays valid."""

import itertools

import numpy as np
import pytest

from holeseq.sequencing import OrderedClusters, Status, lower_bound, solve
from holeseq.sequencing.core import Problem
from holeseq.sequencing.heuristics import CROSSING, _uint16_matrix
from holeseq.sequencing.lpbound import model as lp_model
from holeseq.sequencing.lpbound import solve_lp


def points(n, seed):
    rng = np.random.default_rng(seed)
    P = rng.uniform(0, 10, (n, 2))
    return np.sqrt(((P[:, None] - P[None]) ** 2).sum(-1))


def brute(C, labels, start=None, end=None):
    """The cheapest order visiting the clusters one after another."""
    best = np.inf
    for perm in itertools.permutations(range(C.shape[0])):
        o = list(perm)
        if (start is not None and o[0] != start) or (end is not None and o[-1] != end):
            continue
        if np.any(np.diff(labels[o]) < 0):
            continue
        best = min(best, float(C[o[:-1], o[1:]].sum()))
    return best


@pytest.mark.parametrize("seed", range(12))
def test_tiny_clustered_parts_against_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 9))
    G = int(rng.integers(2, 4))
    labels = np.sort(np.r_[np.arange(G), rng.integers(0, G, n - G)])
    C = points(n, seed)
    start = 0 if seed % 3 == 0 else None
    end = n - 1 if seed % 3 == 1 else None
    opt = brute(C, labels, start, end)
    for method in ("exact", "best", "chained-2opt", "two-opt", "nn"):
        r = solve(C, method, clusters=labels, start=start, end=end, time_limit=1.0)
        assert np.all(np.diff(labels[r.order]) >= 0), method  # in the groups' order
        assert r.cost == pytest.approx(float(C[r.order[:-1], r.order[1:]].sum()), abs=1e-9)
        assert r.lower_bound <= opt + 1e-9, method
        if method in ("exact", "best"):
            assert r.cost == pytest.approx(opt, abs=1e-9), method
    # the unclustered optimum is no dearer: the groups' order is a constraint
    assert solve(C, "exact", start=start, end=end).cost <= opt + 1e-9


def test_the_groups_order_is_kept_where_mixing_would_be_cheaper():
    """Two interleaved rows: the free optimum zig-zags between the groups, the clustered one
    visits one row, then the other; both proven optimal, the bound below."""
    x = np.arange(20, dtype=float)
    P = np.column_stack([x, np.where(np.arange(20) % 2, 1.0, 0.0)])
    C = np.sqrt(((P[:, None] - P[None]) ** 2).sum(-1))
    labels = (np.arange(20) % 2).astype(np.int64)
    order = np.argsort(labels, kind="stable")
    free = solve(C, "best", time_limit=2.0)
    C2 = C[np.ix_(order, order)]
    r = solve(C2, "best", clusters=labels[order], time_limit=2.0)
    assert np.all(np.diff(labels[order][r.order]) >= 0)
    assert r.cost == pytest.approx(18.0 + 18.0 + np.sqrt(2.0), abs=1e-9)  # rows + a crossing
    assert free.cost < r.cost - 10
    assert r.lower_bound <= r.cost + 1e-9 and r.lower_bound > 0.95 * r.cost
    assert r.status in (Status.OPTIMAL, Status.TIME_LIMIT, Status.CONVERGED)


def test_clusters_errors():
    C = points(5, 0)
    with pytest.raises(ValueError, match=r"one label per hole \(5\), got shape \(4,\)"):
        solve(C, clusters=[0, 0, 1, 1])
    with pytest.raises(ValueError, match=r"labelled 0, 1, \.\.\. with no label left out"):
        solve(C, clusters=[0, 0, 2, 2, 2])
    with pytest.raises(
        ValueError, match="clusters are for open paths ordered by cost, not 'zigzag'"
    ):
        solve(C, "zigzag", clusters=[0, 0, 1, 1, 1], poses=np.zeros((5, 5)))


def test_fast_tsp_sees_each_crossing_at_a_fixed_price():
    """The integer form takes the float penalty off and puts `CROSSING` on: a crossing is
    its own scaled cost plus CROSSING, whatever the float penalty."""
    C = points(12, 3)
    labels = np.repeat([0, 1], 6)
    oc = OrderedClusters.around(labels, C)
    M = _uint16_matrix(Problem(C=oc.apply(C.copy()), clusters=oc))
    plain = _uint16_matrix(Problem(C=C.copy(), start=0))  # penalties on: the same scale
    cross = labels[:, None] != labels[None, :]
    n = 12
    assert np.all(M[:n, :n][cross] >= CROSSING)
    assert np.abs(M[:n, :n][cross] - CROSSING - plain[:n, :n][cross]).max() <= 1
    assert np.array_equal(M[:n, :n][~cross], plain[:n, :n][~cross])


class Refiner:
    """True costs ``T`` behind lower bounds; counts what it is asked."""

    def __init__(self, T, exact):
        self.T, self.exact, self.asked = T, exact, 0

    def __call__(self, a, b):
        self.asked += a.size
        assert not self.exact[a, b].any()  # never asked twice
        self.exact[a, b] = self.exact[b, a] = True
        return self.T[a, b]


def test_the_lp_bound_refines_only_what_it_looks_at():
    """Costs known as half their true value but near each hole's 6 nearest: the LP with a
    refiner proves nearly what it proves on the true matrix, asks for a small share of the
    pairs, and stays below the optimum (a valid bound whatever it refined)."""
    rng = np.random.default_rng(7)
    P = rng.uniform(0, 100, (120, 2))
    T = np.sqrt(((P[:, None] - P[None]) ** 2).sum(-1))
    n = T.shape[0]
    exact = np.zeros((n, n), dtype=bool)
    near = np.argsort(T, axis=1)[:, :7]
    exact[np.repeat(np.arange(n), 7), near.ravel()] = True
    exact |= exact.T
    L0 = np.where(exact, T, 0.5 * T)
    ref = solve(T, "best", time_limit=2.0)
    kw = dict(upper=ref.cost, time_limit=np.inf, branch=False, max_rounds=200)
    on_true = solve_lp(Problem(C=T.copy()), **kw)[0]
    on_low = solve_lp(Problem(C=L0.copy()), **kw)[0]
    r = Refiner(T, exact.copy())
    C = L0.copy()
    refined = solve_lp(Problem(C=C), refine=r, **kw)[0]
    # and through lower_bound, as the pipeline asks (the clock ends it there)
    r2 = Refiner(T, exact.copy())
    assert lower_bound(Problem(C=L0.copy()), ref.order, 2.0, refine=r2) <= ref.cost + 1e-9
    assert r2.asked > 0
    assert refined <= ref.cost + 1e-9
    assert on_low < refined
    assert refined >= on_true - 0.005 * on_true
    assert 0 < r.asked < 0.2 * n * (n - 1) / 2
    changed = C != L0
    assert np.array_equal(changed, r.exact & ~exact)  # refined pairs hold the true costs
    assert np.allclose(C[changed], T[changed])


def test_the_lp_stops_once_the_order_is_proven_close(monkeypatch):
    """``stop_gap``: the cutting planes end when the order is proven within the gap (fewer LP
    solves than without), and the bound stays valid."""
    C = points(60, 11) * 10
    ref = solve(C, "best", time_limit=1.0)
    solves = []
    real = lp_model._Model.solve

    def spy(self, *a, **k):
        solves.append(1)
        return real(self, *a, **k)

    monkeypatch.setattr(lp_model._Model, "solve", spy)
    p = Problem(C=C.copy())
    full, _ = solve_lp(p, upper=ref.cost, time_limit=np.inf, branch=False, max_rounds=60)
    n_full = len(solves)
    solves.clear()
    loose, _ = solve_lp(p, upper=ref.cost, time_limit=np.inf, branch=False, max_rounds=60,
                        stop_gap=0.05)  # fmt: skip
    assert len(solves) < n_full
    assert loose <= full + 1e-9 and ref.cost - loose <= 0.05 * loose + 1e-9


@pytest.mark.parametrize("start", [None, 0])
def test_lp_pays_the_groups_penalties_from_its_first_solve(start):
    """The LP starts with the subtour rows of the groups' unions on either side of each
    boundary: its first solve already pays the penalty of every crossing, so one round's
    bound (less the offset) is within 6 % of the order found, not far below zero (without
    those rows -425 and -426 here, against orders of 110 and 112)."""
    rng = np.random.default_rng(7)
    G, per = 4, 30
    P = np.concatenate([rng.normal(0, 1.5, (per, 2)) + np.array([12.0 * g, 0.0]) for g in range(G)])
    C = np.sqrt(((P[:, None] - P[None]) ** 2).sum(-1))
    labels = np.repeat(np.arange(G), per)
    oc = OrderedClusters.around(labels, C)
    problem = Problem(C=oc.apply(C.copy()), start=start, forbidden=oc.forbidden(), clusters=oc)
    r = solve(C, "best", clusters=labels, start=start, time_limit=1.0, bound=False)
    lb = solve_lp(problem, problem.order_to_tour(r.order), time_limit=np.inf, branch=False,
                  max_rounds=1)[0] - problem.offset  # fmt: skip
    assert 0.8 * r.cost <= lb <= r.cost


def test_priced_edges_refined_give_what_pricing_again_gives():
    """`_refine_priced`: after the priced-in edges' costs are raised, its bound and its edges
    still negative are what a second pass of pricing over every edge gives (the limit on
    priced edges not reached), round after round of a refining LP."""
    from holeseq.sequencing.lpbound import bound as lpbound
    from holeseq.sequencing.lpbound.model import _Model

    rng = np.random.default_rng(11)
    P = rng.uniform(0, 100, (90, 2))
    T = np.sqrt(((P[:, None] - P[None]) ** 2).sum(-1))
    n = T.shape[0]
    exact = np.zeros((n, n), dtype=bool)
    near = np.argsort(T, axis=1)[:, :4]
    exact[np.repeat(np.arange(n), 4), near.ravel()] = True
    exact |= exact.T
    lp = _Model(Problem(C=np.where(exact, T, 0.6 * T), start=0))
    lp.add_edges(np.column_stack([np.repeat(np.arange(n), 4), near.ravel()]))
    lp.add_edges(np.column_stack([np.arange(n), np.full(n, n)]))
    lp.add_edges(np.column_stack([np.arange(n), np.roll(np.arange(n), -1)]))
    r = Refiner(T, exact.copy())
    compared = 0
    for _ in range(6):
        assert lp.solve()
        lp.refine(r)
        L, add, rc = lp.price(4 * lp.N)
        if not add.shape[0]:
            break
        L1, add1, count = lpbound._refine_priced(lp, r, L, add, rc)
        L2, add2, _rc2 = lp.price(4 * lp.N)
        assert L1 == pytest.approx(L2, rel=1e-12, abs=1e-9)
        key = lambda e: sorted(map(tuple, e.tolist()))  # noqa: E731
        assert key(add1) == key(add2)
        compared += count > 0
        lp.add_edges(add1)
    assert compared >= 2  # rounds where edges were refined
