"""The matrices a group is searched and bounded on (`holeseq.pipeline.groups`)."""

import numpy as np
import pytest

from holeseq import Machine, nc
from holeseq.costs.matrix import bound_matrix, pair_bounds, pair_times, time_matrix
from holeseq.fixtures.sample import PanelSpec, panel_program
from holeseq.machine import hole_poses
from holeseq.pipeline import groups

from ..helpers import spy_background_finish


@pytest.fixture(scope="module")
def poses():
    m = Machine.default()
    job = nc.parse(panel_program(PanelSpec(holes=90, seed=3)), "p.mpf")
    return m, np.asarray(hole_poses(job, m), dtype=float)


def test_exact_neighbours_are_each_holes_nearest_by_the_estimate_and_the_bound(poses, monkeypatch):
    m, p = poses
    n, k, kb = p.shape[0], 5, 3
    monkeypatch.setattr(groups, "BOUND_NEIGHBOURS", kb)
    B = bound_matrix(m, p, quiet=True)
    E = time_matrix(m, p, "s2", quiet=True)
    rank = np.maximum(E, B) + np.diag(np.full(n, np.inf))
    by_bound = B + np.diag(np.full(n, np.inf))
    exact = np.zeros((n, n), dtype=bool)
    groups._exact_neighbours(m, p, "s3", "tcp-great-circle", k, E, B, exact)
    want = np.zeros((n, n), dtype=bool)
    want[np.repeat(np.arange(n), k), np.argsort(rank, axis=1)[:, :k].ravel()] = True
    want[np.repeat(np.arange(n), kb), np.argsort(by_bound, axis=1)[:, :kb].ravel()] = True
    want |= want.T
    np.fill_diagonal(want, True)
    assert np.array_equal(exact, want)  # each pair once, both ways, nothing else
    a, b = np.nonzero(np.triu(want, 1))
    t = pair_times(m, p, a, b)
    assert np.array_equal(E[a, b], t) and np.array_equal(B[b, a], t)
    assert np.all(E >= B)  # the estimate never below the bound


def test_exact_neighbours_only_where_an_order_can_move(poses):
    m, p = poses
    n = p.shape[0]
    labels = np.repeat([0, 1, 2], n // 3)
    allowed = np.abs(labels[:, None] - labels[None, :]) <= 1
    B = np.where(allowed, bound_matrix(m, p, quiet=True), 0.0)
    E = np.where(allowed, time_matrix(m, p, "s2", quiet=True), 0.0)
    exact = np.zeros((n, n), dtype=bool)
    groups._exact_neighbours(m, p, "s3", "tcp-great-circle", 6, E, B, exact, allowed)
    assert not exact[~allowed].any() and not E[~allowed].any()  # groups 1 and 3: untouched
    assert exact[labels == 0][:, labels == 1].any()  # consecutive groups' moves are timed


def test_cross_bounds_are_bounds_tight_where_an_order_crosses(poses, monkeypatch):
    m, p = poses
    monkeypatch.setattr(groups, "CROSS_TIGHT", 4)
    ia, ib = np.arange(40), np.arange(40, 90)
    a, b = np.meshgrid(ia, ib, indexing="ij")
    t = groups._cross_bounds(m, p, a, b, "tcp-great-circle")
    s1 = pair_times(m, p, a.ravel(), b.ravel(), "s1", "joint").reshape(a.shape)
    path = pair_bounds(m, p, a, b)
    exact = pair_times(m, p, a.ravel(), b.ravel()).reshape(a.shape)
    assert np.all(t <= exact) and np.all(t >= s1)  # a lower bound everywhere
    # each hole's 4 cheapest crossings by s1 (ties at the 4th may go either way)
    row_cut = np.sort(s1, axis=1)[:, 3:4]
    col_cut = np.sort(s1, axis=0)[3:4]
    low = (s1 < row_cut) | (s1 < col_cut)
    high = (s1 > row_cut) & (s1 > col_cut)
    assert np.array_equal(t[low], path[low])  # each hole's cheapest crossings: the path bound
    assert np.array_equal(t[high], s1[high])
    tie = ~low & ~high
    assert np.all((t[tie] == s1[tie]) | (t[tie] == path[tie]))
    assert np.any(path[low] > s1[low])  # (where it is tighter)


def test_the_bounds_branch_and_bound_tour_is_taken_where_it_is_cheaper():
    """Where the bound's branch and bound finishes, its tour is optimal on the bound's costs;
    timed exactly, it replaces a worse search result (two-opt here: 128.59 s before, with a
    bound of 123.79 s), and the order is then proven optimal."""
    from holeseq.pipeline import optimize

    m = Machine.default()
    job = nc.parse(panel_program(PanelSpec(holes=160, seed=3)), "p.mpf")
    res = optimize(job, m, method="two-opt", time_limit=20, quiet=True)
    s = res.summary()
    assert s["status"] == ["optimal"]
    assert s["optimized_travel_s"] == pytest.approx(s["lower_bound_s"], rel=1e-8)
    assert s["optimized_travel_s"] < 124.0
    nc.render(job, res.order)  # the same job (verified)


def test_the_bound_runs_alongside_the_search_on_large_groups(monkeypatch):
    """Groups of `ALONGSIDE_HOLES` and more (lowered here) are bounded while fast-tsp runs in
    its thread: the LP takes the search's order when it has ended (`better`), the written
    order is that one or better, every move of it timed exactly, the bound below its travel,
    and numba's thread count is back as it was."""
    import numba

    from holeseq.pipeline import optimize

    monkeypatch.setattr(groups, "ALONGSIDE_HOLES", 100)
    finished = spy_background_finish(monkeypatch)
    m = Machine.default()
    job = nc.parse(panel_program(PanelSpec(holes=160, seed=3)), "p.mpf")
    threads = numba.get_num_threads()
    res = optimize(job, m, time_limit=3, quiet=True)
    assert numba.get_num_threads() == threads
    assert len(finished) == 1  # one group, one background search
    s = res.summary()
    assert s["lower_bound_s"] <= s["optimized_travel_s"]
    poses = hole_poses(job, m)
    order = np.asarray(res.order)
    t = pair_times(res.machine, poses, order[:-1], order[1:], res.strategy, res.path)
    assert np.allclose(res.optimized_move_s[-t.size :], t, rtol=1e-12, atol=1e-12)
    nc.render(job, res.order)  # the same job (verified)


def test_a_cold_lp_compiles_before_the_groups_clock(monkeypatch):
    """On a cold numba cache the LP's kernels compile for ~40 s at their first use (here a
    stand-in that sleeps 1.5 s on its first call, as `lpbound.warm_up` compiles once): that
    happens before the group's clock starts, so the search deferred for the LP's first
    rounds still gets most of its budget (inside the bound it was left 0.05 s)."""
    import time

    from holeseq import sequencing
    from holeseq.pipeline import optimize
    from holeseq.sequencing import heuristics

    monkeypatch.setattr(groups, "ALONGSIDE_HOLES", 100)
    cold = {"left": True}

    def compile_once():
        if cold["left"]:
            cold["left"] = False
            time.sleep(1.5)

    monkeypatch.setattr(groups, "lp_warm_up", compile_once)
    monkeypatch.setattr(sequencing, "lp_warm_up", compile_once)
    budgets = []
    search = heuristics.BackgroundBest._search

    def spy(self, M, budget, threads):
        budgets.append(budget)
        search(self, M, budget, threads)

    monkeypatch.setattr(heuristics.BackgroundBest, "_search", spy)
    job = nc.parse(panel_program(PanelSpec(holes=160, seed=3)), "p.mpf")
    limit = 2.0
    optimize(job, Machine.default(), time_limit=limit, quiet=True)
    assert not cold["left"] and len(budgets) == 1
    assert budgets[0] > 0.6 * heuristics.ALONGSIDE_SHARE * limit


def test_the_search_alongside_starts_on_the_costs_the_lps_first_rounds_refined(monkeypatch):
    """Alongside its bound, a group's search waits for the LP's first `SEARCH_AFTER_ROUNDS`
    rounds and searches the costs as they then are: the pairs those rounds timed exactly are
    exact in what it searches (not the estimates they were when the group was set up)."""
    from holeseq.pipeline import optimize
    from holeseq.sequencing import heuristics

    monkeypatch.setattr(groups, "ALONGSIDE_HOLES", 100)
    seen = {"refined": []}
    init, begin = heuristics.BackgroundBest.__init__, heuristics.BackgroundBest.begin
    refine = groups._ExactPairs.__call__

    def spy_init(self, problem, *a, **kw):
        seen["deferred"] = kw.get("deferred")
        seen["C0"] = problem.C.copy()
        init(self, problem, *a, **kw)

    def spy_begin(self, problem=None):
        if not self.started:
            seen["C1"] = None if problem is None else problem.C.copy()
            seen["pairs"] = list(seen["refined"])
        begin(self, problem)

    def spy_refine(self, a, b):
        t = refine(self, a, b)
        if "C0" in seen and "pairs" not in seen:  # from the set-up until the search begins
            seen["refined"].append((a.copy(), b.copy(), t.copy()))
        return t

    monkeypatch.setattr(heuristics.BackgroundBest, "__init__", spy_init)
    monkeypatch.setattr(heuristics.BackgroundBest, "begin", spy_begin)
    monkeypatch.setattr(groups._ExactPairs, "__call__", spy_refine)
    m = Machine.default()
    job = nc.parse(panel_program(PanelSpec(holes=300, seed=5)), "p.mpf")
    res = optimize(job, m, time_limit=3, quiet=True)
    assert seen["deferred"] is True and seen["C1"] is not None
    a = np.concatenate([p[0] for p in seen["pairs"]])
    b = np.concatenate([p[1] for p in seen["pairs"]])
    t = np.concatenate([p[2] for p in seen["pairs"]])
    assert (np.abs(seen["C0"][a, b] - t) > 1e-9).sum() >= 10  # estimates the LP corrected
    assert np.allclose(seen["C1"][a, b], t, rtol=0, atol=1e-12)  # and the search has them
    s = res.summary()
    assert s["lower_bound_s"] <= s["optimized_travel_s"]


def test_a_search_still_deferred_when_the_bound_ends_searches_the_costs_of_then(monkeypatch):
    """Where the LP ends before its first `SEARCH_AFTER_ROUNDS` rounds (here: never reached),
    the deferred search starts when the bound has ended, on the costs as they are then."""
    from holeseq.pipeline import optimize
    from holeseq.sequencing import heuristics

    monkeypatch.setattr(groups, "ALONGSIDE_HOLES", 100)
    monkeypatch.setattr(groups, "SEARCH_AFTER_ROUNDS", 10**9)
    monkeypatch.setattr(groups, "SEARCH_DELAY_MAX", 1e9)
    begun = []
    begin = heuristics.BackgroundBest.begin

    def spy_begin(self, problem=None):
        if not self.started:
            begun.append(problem)
        begin(self, problem)

    monkeypatch.setattr(heuristics.BackgroundBest, "begin", spy_begin)
    m = Machine.default()
    job = nc.parse(panel_program(PanelSpec(holes=300, seed=5)), "p.mpf")
    res = optimize(job, m, time_limit=2, quiet=True)
    assert len(begun) == 1 and begun[0] is not None  # the costs of then, not the first ones
    s = res.summary()
    assert s["lower_bound_s"] <= s["optimized_travel_s"]
    nc.render(job, res.order)


def test_the_search_starts_at_once_where_the_lps_first_round_would_not_fit_the_delay(
    monkeypatch,
):
    """No deferral where `uses_lp` says the LP's first round takes longer than
    `SEARCH_DELAY_MAX` of the budget (large groups at short budgets): the search would wait
    for that round."""
    from holeseq.pipeline import optimize
    from holeseq.sequencing import heuristics

    monkeypatch.setattr(groups, "ALONGSIDE_HOLES", 100)
    monkeypatch.setattr(groups, "SEARCH_DELAY_MAX", 1e-6)  # 2 us: no LP round fits
    seen = []
    init = heuristics.BackgroundBest.__init__

    def spy_init(self, problem, *a, **kw):
        init(self, problem, *a, **kw)
        seen.append((kw.get("deferred"), self.started))

    monkeypatch.setattr(heuristics.BackgroundBest, "__init__", spy_init)
    m = Machine.default()
    job = nc.parse(panel_program(PanelSpec(holes=300, seed=5)), "p.mpf")
    res = optimize(job, m, time_limit=2, quiet=True)
    assert seen == [(False, True)]  # started in the constructor
    assert res.summary()["lower_bound_s"] <= res.summary()["optimized_travel_s"]
