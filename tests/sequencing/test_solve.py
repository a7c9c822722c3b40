import itertools

import numpy as np
import pytest

from holeseq.sequencing import METHODS, Status, lp_bound, solve, zigzag_order
from holeseq.sequencing.core import Problem

from ..helpers import OPTIMA, spy_background_finish, tsplib_matrix

HEURISTICS = ["nn", "two-opt", "chained-2opt", "best", "exact"]


def random_costs(n, seed, dims=3):
    rng = np.random.default_rng(seed)
    p = rng.uniform(0, 100, (n, dims))
    return np.sqrt(((p[:, None] - p[None]) ** 2).sum(-1)), p


def brute(C, start=None, end=None, closed=False, forbidden=()):
    n = len(C)
    bad = {(a, b) for a, b in forbidden} | {(b, a) for a, b in forbidden}
    best, best_o = np.inf, None
    for perm in itertools.permutations(range(n)):
        if closed and perm[0] != 0:
            continue
        if start is not None and perm[0] != start:
            continue
        if end is not None and perm[-1] != end:
            continue
        edges = list(itertools.pairwise(perm)) + ([(perm[-1], perm[0])] if closed else [])
        if any(e in bad for e in edges):
            continue
        c = sum(C[a, b] for a, b in edges)
        if c < best:
            best, best_o = c, perm
    return best, best_o


@pytest.mark.parametrize("method", HEURISTICS)
@pytest.mark.parametrize(
    "kw",
    [{}, {"start": 2}, {"end": 4}, {"start": 1, "end": 6}, {"closed": True},
     {"forbidden": [(0, 1), (2, 3), (1, 5)]}],
)  # fmt: skip
def test_tiny_instances_against_brute_force(method, kw):
    for seed in range(3):
        C, _ = random_costs(7, seed)
        ref, _ = brute(C, **kw)
        # chained 2-opt: its kick count, not the clock, decides
        extra = {"max_kicks": 300} if method == "chained-2opt" else {}
        limit = np.inf if method in ("chained-2opt", "exact") else 1.0
        r = solve(C, method, time_limit=limit, seed=seed, **kw, **extra)
        assert sorted(r.order.tolist()) == list(range(7))
        assert r.cost == pytest.approx(_cost(C, r.order, kw.get("closed", False)), rel=1e-12)
        assert r.lower_bound <= ref * (1 + 1e-9)
        assert not r.problems
        if "start" in kw:
            assert r.order[0] == kw["start"]
        if "end" in kw:
            assert r.order[-1] == kw["end"]
        for a, b in kw.get("forbidden", []):
            pairs = set(itertools.pairwise(r.order.tolist()))
            assert (a, b) not in pairs and (b, a) not in pairs
        if method in ("best", "exact", "chained-2opt"):
            assert r.cost == pytest.approx(ref, rel=1e-9)
        if method == "exact":
            assert r.status == Status.OPTIMAL
        assert r.cost >= ref * (1 - 1e-12)


def _cost(C, order, closed):
    o = np.asarray(order)
    c = C[o[:-1], o[1:]].sum()
    return c + (C[o[-1], o[0]] if closed else 0.0)


def test_exact_dp_agrees_with_milp():
    C, _ = random_costs(14, 7)
    dp = solve(C, "exact", time_limit=np.inf)
    from holeseq.sequencing.exact import _milp
    from holeseq.sequencing.heuristics import Incumbent

    inc = Incumbent()
    assert _milp(Problem(C=C), np.inf, inc)
    assert dp.status == Status.OPTIMAL
    assert dp.cost == pytest.approx(Problem(C=C).order_cost(inc.order), rel=1e-9)


def test_exact_milp_beyond_dp():
    C, _ = random_costs(22, 3, dims=2)
    r = solve(C, "exact", time_limit=np.inf)
    assert r.status == Status.OPTIMAL
    assert r.lower_bound == r.cost and r.gap == 0
    heur = solve(C, "two-opt", time_limit=1)
    assert r.cost <= heur.cost * (1 + 1e-12)


def test_infeasible_is_reported():
    C, _ = random_costs(5, 1)
    # hole 0 may follow nobody: no open path exists through 5 holes
    forbidden = [(0, j) for j in range(1, 5)]
    r = solve(C, "best", time_limit=0.5, forbidden=forbidden)
    assert r.status == Status.INFEASIBLE and r.problems


def test_same_seed_same_order():
    C, _ = random_costs(120, 5)
    for method in ("nn", "two-opt", "exact"):
        if method == "exact":
            continue
        a = solve(C, method, time_limit=2, seed=3)
        b = solve(C, method, time_limit=2, seed=3)
        assert np.array_equal(a.order, b.order)
    a = solve(C, "chained-2opt", time_limit=np.inf, seed=3, max_kicks=25)
    b = solve(C, "chained-2opt", time_limit=np.inf, seed=3, max_kicks=25)
    c = solve(C, "chained-2opt", time_limit=np.inf, seed=4, max_kicks=25)
    assert np.array_equal(a.order, b.order) and a.status == Status.CONVERGED
    assert c.cost != a.cost or not np.array_equal(a.order, c.order)


@pytest.mark.parametrize("closed", [False, True])
def test_orders_come_back_in_one_orientation(closed):
    """fast-tsp has no seed and returns a tour from any node in either direction: `solve`
    returns every order in one orientation, so runs that find the same tour repeat exactly.
    A path and its reversal (a tour from its first hole either way) give the same order."""
    from holeseq.sequencing import _canonical

    C, _ = random_costs(12, 5)
    problem = Problem(C=C, closed=closed)
    o = np.random.default_rng(0).permutation(12)
    variants = [o, np.concatenate([o[:1], o[:0:-1]]) if closed else o[::-1]]
    got = {tuple(_canonical(problem, v).tolist()) for v in variants}
    assert len(got) == 1
    c = np.array(next(iter(got)))
    assert (c[1] < c[-1]) if closed else (c[0] < c[-1])
    r = solve(C, "best", time_limit=0.5, closed=closed)
    assert (r.order[1] < r.order[-1]) if closed else (r.order[0] < r.order[-1])


class FakeClock:
    """`time.perf_counter` that moves ``step`` seconds at every read: a search must stop by
    the clock, whatever the machine's speed."""

    def __init__(self, step: float) -> None:
        self.now, self.step, self.reads = 0.0, step, 0

    def __call__(self) -> float:
        self.now += self.step
        self.reads += 1
        return self.now


def test_time_limit_stops_chained_2opt(monkeypatch):
    """The mechanism, not a figure: chained 2-opt reads the clock and stops with status
    time-limit and a whole order (the measured overrun is `bench/tsplib.py`'s)."""
    import holeseq.sequencing.heuristics as heuristics

    C, _ = random_costs(60, 2)
    clock = FakeClock(0.01)
    monkeypatch.setattr(heuristics.time, "perf_counter", clock)
    r = solve(C, "chained-2opt", time_limit=1.0, bound=False)
    assert r.status == Status.TIME_LIMIT and sorted(r.order.tolist()) == list(range(60))
    assert 50 <= clock.reads <= 1000  # every kick reads the clock; it stopped near 1 s


def test_best_gives_fast_tsp_what_is_left_of_the_limit(monkeypatch):
    import fast_tsp

    budgets = []
    real = fast_tsp.find_tour

    def spy(M, duration, **kw):
        budgets.append(duration)
        return real(M, 0.05, **kw)

    monkeypatch.setattr(fast_tsp, "find_tour", spy)
    C, _ = random_costs(50, 2)
    r = solve(C, "best", time_limit=4.0, bound=False)
    assert r.status == Status.TIME_LIMIT and sorted(r.order.tolist()) == list(range(50))
    assert len(budgets) == 1 and 0.05 <= budgets[0] <= 4.0 - min(0.5, 0.05 * 4.0)


def test_background_search_runs_beside_the_caller_and_reports_its_errors(monkeypatch):
    """`BackgroundBest`: the polished nearest-neighbour order at once, fast-tsp's in a thread
    of its own while the caller works (here: it waits on an event the caller sets), its
    tour polished by `finish`; an error in the thread is raised in the caller's."""
    import threading

    import fast_tsp

    from holeseq.sequencing.heuristics import BackgroundBest

    C, _ = random_costs(60, 4)
    problem = Problem(C=C, start=0)
    real = fast_tsp.find_tour
    go = threading.Event()
    seen = []

    def waits(M, duration, **kw):
        seen.append((threading.current_thread() is not threading.main_thread(), kw))
        assert go.wait(10.0)  # the caller runs meanwhile
        return real(M, 0.05, **kw)

    monkeypatch.setattr(fast_tsp, "find_tour", waits)
    search = BackgroundBest(problem, 2.0)
    first = search.order.copy()
    assert sorted(first.tolist()) == list(range(60)) and first[0] == 0
    assert not search.done()
    go.set()
    order = search.finish()
    assert search.done() and seen == [(True, {"max_threads": 1})]
    assert order[0] == 0 and sorted(order.tolist()) == list(range(60))
    assert problem.order_cost(order) <= problem.order_cost(first)

    def fails(M, duration, **kw):
        raise MemoryError("fast-tsp ran out")

    monkeypatch.setattr(fast_tsp, "find_tour", fails)
    with pytest.raises(MemoryError, match="fast-tsp ran out"):
        BackgroundBest(problem, 2.0).finish()


def test_a_deferred_background_search_starts_at_begin_on_the_costs_of_then(monkeypatch):
    """`BackgroundBest(deferred=True)`: the nearest-neighbour order at once, no search until
    `begin` (`done` False meanwhile), which searches the costs it is given; `finish` starts a
    search never begun."""
    import fast_tsp

    from holeseq.sequencing.heuristics import BackgroundBest

    C, _ = random_costs(40, 5)
    calls = []
    real = fast_tsp.find_tour

    def spy(M, duration, **kw):
        calls.append(np.asarray(M).copy())
        return real(M, 0.05, **kw)

    monkeypatch.setattr(fast_tsp, "find_tour", spy)
    search = BackgroundBest(Problem(C=C, start=0), 2.0, deferred=True)
    assert sorted(search.order.tolist()) == list(range(40))
    assert not search.started and not search.done() and calls == []
    # new costs: a path 0, 1, ..., 39 far cheaper than any other order
    D = C + 10.0
    k = np.arange(39)
    D[k, k + 1] = D[k + 1, k] = 0.01
    search.begin(Problem(C=D, start=0))
    search.begin(Problem(C=C, start=0))  # once only
    order = search.finish()
    assert search.done() and len(calls) == 1
    assert order.tolist() == list(range(40))  # found on the costs given to begin
    later = BackgroundBest(Problem(C=C, start=0), 2.0, deferred=True)
    assert sorted(later.finish().tolist()) == list(range(40)) and later.done()
    assert len(calls) == 2


def test_best_is_bounded_alongside_its_search_on_large_problems(monkeypatch):
    """From `ALONGSIDE_HOLES` holes, `solve(..., "best")` bounds while fast-tsp runs in its
    thread: the bound sees the search's order when it has ended, the result is that order
    (or better) with a bound below it, and the caller's numba threads are as they were, also
    when the bound fails."""
    import numba

    import holeseq.sequencing as seq

    monkeypatch.setattr(seq, "ALONGSIDE_HOLES", 120)
    finished = spy_background_finish(monkeypatch)
    pts = np.random.default_rng(3).uniform(0, 100, (150, 2))
    C = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    threads = numba.get_num_threads()
    r = solve(C, "best", time_limit=2.0, start=0)
    assert numba.get_num_threads() == threads and len(finished) == 1
    assert r.order[0] == 0 and sorted(r.order.tolist()) == list(range(150))
    problem = Problem(C=C, start=0)
    assert r.cost <= problem.order_cost(finished[0]) + 1e-9
    assert r.lower_bound <= r.cost + 1e-9 and r.lower_bound > 0.95 * r.cost

    def fails(*a, **k):
        raise RuntimeError("the LP failed")

    monkeypatch.setattr(seq, "bound_and_tour", fails)
    with pytest.raises(RuntimeError, match="the LP failed"):
        solve(C, "best", time_limit=2.0, start=0)
    assert numba.get_num_threads() == threads


def test_result_fields():
    C, _ = random_costs(30, 0)
    r = solve(C, "best", time_limit=1)
    assert set(vars(r)) >= {"order", "cost", "lower_bound", "gap", "status", "method", "elapsed_s"}
    assert r.method == "best" and r.gap >= 0 and r.lower_bound <= r.cost
    assert r.gap == pytest.approx((r.cost - r.lower_bound) / r.lower_bound)


def test_registry_and_errors():
    assert set(METHODS) == {
        "zigzag",
        "nn-distance",
        "nn",
        "two-opt",
        "chained-2opt",
        "best",
        "exact",
    }
    C, _ = random_costs(5, 0)
    with pytest.raises(ValueError, match="unknown method 'lkh'"):
        solve(C, "lkh")
    with pytest.raises(ValueError, match=r"cost must be a square matrix, got shape \(5, 4\)"):
        solve(C[:, :4])
    with pytest.raises(ValueError, match=r"start must be a hole index 0\.\.4, got 9"):
        solve(C, start=9)
    with pytest.raises(ValueError, match="needs the holes' poses"):
        solve(C, "zigzag")
    with pytest.raises(ValueError, match=r"method 'nn-distance' needs the eq\. \(5\.2\) distances"):
        solve(C, "nn-distance")
    with pytest.raises(ValueError, match="a closed tour has no end"):
        solve(C, closed=True, end=2)


def test_zigzag_rows():
    # a 4 x 5 grid, rows along x: the planner's order runs row by row, alternating
    xs, ys = np.meshgrid(np.arange(5) * 10.0, np.arange(4) * 3.0)
    poses = np.zeros((20, 5))
    poses[:, 0], poses[:, 1] = xs.ravel(), ys.ravel()
    order = zigzag_order(poses)
    rows = poses[order, 1].reshape(4, 5)
    assert np.all(rows == rows[:, :1])
    xs_in_order = poses[order, 0].reshape(4, 5)
    assert np.all(np.diff(xs_in_order[0]) > 0) and np.all(np.diff(xs_in_order[1]) < 0)
    C = np.sqrt(((poses[:, None, :3] - poses[None, :, :3]) ** 2).sum(-1))
    r = solve(C, "zigzag", poses=poses, time_limit=1)
    assert np.array_equal(r.order, order) or np.array_equal(r.order, order[::-1])


def test_nn_distance_uses_eq_5_2():
    from holeseq import Machine
    from holeseq.costs import weighted_distance

    m = Machine.default()
    rng = np.random.default_rng(0)
    poses = np.c_[rng.uniform(-50, 50, (40, 3)), rng.uniform(0, 60, 40), rng.uniform(-180, 180, 40)]
    C = np.ones((40, 40)) - np.eye(40)  # times carry no information: the order comes from poses
    a = solve(C, "nn-distance", distance=weighted_distance(m, poses, beta=0.0), time_limit=1)
    q = m.to_machine(poses)
    # with beta = 0, each step goes to the nearest unvisited hole in machine X Y Z
    cur = a.order[0]
    left = set(range(40)) - {cur}
    for nxt in a.order[1:]:
        d = {j: np.linalg.norm(q[j, :3] - q[cur, :3]) for j in left}
        assert d[nxt] == min(d.values())
        left.remove(nxt)
        cur = nxt


@pytest.mark.parametrize("name", ["pr76", "kroA100", "ch150", "a280", "pcb442"])
def test_tsplib_bound_and_best_against_the_optimum(name):
    """The LP bound after 30 rounds (no clock) is below TSPLIB's optimum and within 1 %
    of it (measured 0.0-0.9 %; pr76 at 20 rounds 0.9 % or 1.0 %, as HiGHS' degenerate
    solutions fall); `best`'s tour is never shorter than the optimum, and its bound never
    above it. How close `best` gets in a given time is `bench/tsplib.py`'s."""
    D = tsplib_matrix(name)
    opt = OPTIMA[name]
    lb = lp_bound(Problem(C=D, closed=True), time_limit=np.inf, max_rounds=30, branch=False)
    assert 0.99 * opt <= lb <= opt
    r = solve(D, "best", time_limit=1.0, closed=True)
    assert r.cost >= opt and r.lower_bound <= opt
    assert r.cost == pytest.approx(D[r.order, np.roll(r.order, -1)].sum(), rel=1e-12)


@pytest.mark.parametrize("name", ["pr136", "pr226"])
def test_patient_ascent_on_small_instances(name):
    """Below 300 nodes the subgradient steps are halved only after 100 without progress:
    the bound then reaches within 1 % of the optimum here (an impatient ascent stopped at
    1.38 % and 1.79 %), and never above it. Its own iteration cap ends it, not the clock."""
    from holeseq.sequencing import held_karp_bound

    lb = held_karp_bound(Problem(C=tsplib_matrix(name), closed=True), OPTIMA[name], np.inf)
    assert 0.99 * OPTIMA[name] <= lb <= OPTIMA[name]


def test_ctrl_c_returns_best_so_far(monkeypatch):
    import holeseq.sequencing as seq

    C, _ = random_costs(40, 9)

    def interrupted(problem, time_limit, seed, inc, **_):
        seq.nn(problem, time_limit, seed, inc)  # an order exists ...
        raise KeyboardInterrupt  # ... when the user presses Ctrl-C

    monkeypatch.setitem(seq.METHODS, "best", interrupted)
    r = seq.solve(C, "best", time_limit=5)
    assert r.interrupted and r.status == Status.TIME_LIMIT
    assert sorted(r.order.tolist()) == list(range(40))

    def early(problem, time_limit, seed, inc, **_):
        raise KeyboardInterrupt

    monkeypatch.setitem(seq.METHODS, "best", early)
    with pytest.raises(KeyboardInterrupt):
        seq.solve(C, "best", time_limit=5, bound=False)


def test_ctrl_c_during_the_bound(monkeypatch):
    import holeseq.sequencing as seq

    C, _ = random_costs(40, 9)

    def pressed(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(seq, "lower_bound", pressed)
    r = seq.solve(C, "two-opt", time_limit=5)
    assert r.interrupted and r.status == Status.TIME_LIMIT
    assert sorted(r.order.tolist()) == list(range(40)) and np.isnan(r.lower_bound)


def test_unknown_options_are_errors():
    C, _ = random_costs(8, 0)
    with pytest.raises(
        ValueError,
        match=r"method 'chained-2opt' has no option 'max_kick' \(its options: max_kicks\)",
    ):
        solve(C, "chained-2opt", time_limit=1, max_kick=3)
    with pytest.raises(
        ValueError, match=r"method 'best' has no option 'seeds' \(its options: none\)"
    ):
        solve(C, "best", time_limit=1, seeds=3)
    assert solve(C, "chained-2opt", time_limit=np.inf, max_kicks=3).cost > 0
