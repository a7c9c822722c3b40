"""Large parts: the candidate-list search and its bound."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from holeseq import Machine, candidate_times, solve, time_matrix
from holeseq.costs.matrix import pair_times
from holeseq.sequencing.sparse import candidate_bound, sparse_search

M = Machine.default()


def poses(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-60, 60, (n, 2)), rng.uniform(-5, 5, n),
                            rng.uniform(10, 40, n), rng.uniform(-90, 90, n)])  # fmt: skip


def path_cost(P, o, strategy="s1", path="joint"):
    return float(pair_times(M, P, o[:-1], o[1:], strategy, path).sum())


def test_permutation_cost_and_fixed_start():
    P = poses(300)
    c = candidate_times(M, P, k=8, strategy="s1", path="joint", quiet=True)
    # a fixed amount of work (not the clock: a cold numba cache compiles inside the limit)
    o, cost = sparse_search(c, 600.0, max_kicks=300)
    assert sorted(o.tolist()) == list(range(300))
    again, _ = sparse_search(c, 600.0, max_kicks=300)
    assert np.array_equal(o, again)  # seeded: reproducible
    assert cost == pytest.approx(path_cost(P, o), rel=1e-12)
    o2, _ = sparse_search(c, 1.0, start=17)
    assert o2[0] == 17 and sorted(o2.tolist()) == list(range(300))
    # near what the dense search finds on the full matrix
    dense = solve(time_matrix(M, P, "s1", "joint", quiet=True), "best", time_limit=3).cost
    assert cost <= 1.08 * dense


def test_bound_below_the_optimum():
    for seed in range(4):
        P = poses(8, seed)
        c = candidate_times(M, P, k=3, strategy="s1", path="joint", quiet=True)
        T = time_matrix(M, P, "s1", "joint", quiet=True)
        best = min(
            sum(T[p[k], p[k + 1]] for k in range(7)) for p in itertools.permutations(range(8))
        )
        assert candidate_bound(c) <= best + 1e-12


def test_solve_takes_candidate_lists():
    P = poses(200, 3)
    c = candidate_times(M, P, k=8, strategy="s1", path="joint", quiet=True)
    r = solve(c, time_limit=1, start=4)
    assert r.order[0] == 4 and r.lower_bound <= r.cost and r.method == "best (candidate lists)"
    assert r.cost == pytest.approx(path_cost(P, r.order), rel=1e-12)
    with pytest.raises(ValueError, match="end is not supported on candidate lists"):
        solve(c, end=3)
    with pytest.raises(ValueError, match="method 'exact' needs a cost matrix"):
        solve(c, "exact")


def test_search_on_another_estimate():
    """s1 candidates steering a search on s2: the order's s2 cost is what it reports."""
    P = poses(150, 5)
    c = candidate_times(M, P, k=8, strategy="s1", path="joint", quiet=True)
    o, cost = sparse_search(c, 1.0, strategy="s2", path="tcp-great-circle",
                            initial=np.arange(150))  # fmt: skip
    assert cost == pytest.approx(path_cost(P, o, "s2", "tcp-great-circle"), rel=1e-12)
    assert cost <= path_cost(P, np.arange(150), "s2", "tcp-great-circle")
