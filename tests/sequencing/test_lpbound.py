"""The cutting-plane LP bound: never above the optimum (tours, open paths, fixed ends, forbidden
pairs), whatever duals it prices; strong where the Held–Karp bound is weak."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from holeseq.sequencing import Status, held_karp_bound, lp_bound, solve
from holeseq.sequencing.core import Problem
from holeseq.sequencing.exact import _dp
from holeseq.sequencing.lpbound.model import _Model, _nearest_edges

from ..helpers import OPTIMA, tsplib_matrix

# cutting-plane rounds, not seconds, end the LPs of these tests: the same bound on any machine
ROUNDS = 100


def tsplib_problem(name: str) -> tuple[Problem, float]:
    return Problem(C=tsplib_matrix(name), closed=True), float(OPTIMA[name])


def optimum(problem: Problem) -> float:
    """Dynamic programming; inf when the forbidden pairs leave no order."""
    C, _, F, has_f, big = problem.arrays()
    s = -1 if problem.start is None else int(problem.start)
    e = -1 if problem.end is None or problem.closed else int(problem.end)
    _, v = _dp(C, F, has_f, big, problem.closed, s, e)
    return float(v) if v < big / 2 else np.inf


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(5, 11),
    mode=st.sampled_from(["closed", "open", "start", "end", "both"]),
    metric=st.booleans(),
    n_forbidden=st.integers(0, 6),
)
def test_bound_never_above_the_optimum_and_exact_on_tiny_parts(seed, n, mode, metric, n_forbidden):
    rng = np.random.default_rng(seed)
    if metric:
        P = rng.uniform(0, 100, (n, 3))
        C = np.linalg.norm(P[:, None] - P[None], axis=2)
    else:  # any symmetric costs: the LP does not rely on the triangle inequality
        C = rng.uniform(1, 100, (n, n))
        C = np.triu(C, 1) + np.triu(C, 1).T
    F = np.zeros((n, n), dtype=bool)
    for _ in range(n_forbidden):
        i, j = rng.choice(n, 2, replace=False)
        F[i, j] = F[j, i] = True
    start = 0 if mode in ("start", "both") else None
    end = n - 1 if mode in ("end", "both") else None
    problem = Problem(C=C, closed=mode == "closed", start=start, end=end,
                      forbidden=F if F.any() else None)  # fmt: skip
    opt = optimum(problem)
    lb = lp_bound(problem, time_limit=np.inf, max_rounds=ROUNDS, branch=False)
    if not np.isfinite(opt):
        assert lb == -np.inf or lb <= C.sum()  # no order: nothing to certify
        return
    assert lb <= opt * (1 + 1e-9) + 1e-9
    # with the optimum as the upper cost, branch and bound closes the gap
    lb_bb = lp_bound(problem, upper=opt, time_limit=np.inf, max_rounds=ROUNDS)
    assert opt * (1 - 1e-6) - 1e-6 <= lb_bb <= opt * (1 + 1e-9) + 1e-9


def test_any_duals_give_a_valid_bound():
    """The returned bound is the Lagrangian of the duals over every edge: perturbed duals
    (and an LP on a deliberately poor edge set) stay below the optimum."""
    problem, opt = tsplib_problem("pr76")
    C, _, F, has_f, _ = problem.arrays()
    lp = _Model(problem)
    lp.add_edges(_nearest_edges(C, problem.n, F, has_f, 2))
    lp.add_edges(np.column_stack([np.arange(76), np.roll(np.arange(76), -1)]))
    assert lp.solve()
    S = np.zeros(76, dtype=bool)
    S[:10] = True
    T = np.zeros(76, dtype=bool)
    T[[9, 10]] = True
    lp.add_cuts([([S], 9.0), ([S, T], 10.0)])  # a subtour row and a one-tooth blossom row
    assert lp.solve()
    rng = np.random.default_rng(1)
    y0, z0 = lp.y.copy(), lp.z.copy()
    for _ in range(20):
        lp.y = y0 + rng.normal(0, 200, y0.size)
        lp.z = np.minimum(z0 + rng.normal(0, 200, z0.size), 0.0)
        L, _e, _r = lp.price(10)
        assert L <= opt
    lp.y, lp.z = y0, z0
    L, edges, rc = lp.price(10)
    assert L <= opt and np.all(rc < 0) and edges.shape[0] <= 10


def test_blossoms_close_most_of_pr76s_held_karp_gap():
    """pr76's Held–Karp (subtour LP) bound is 2.81 % below the optimum; the subgradient
    ascent approaches it from below, and the blossom and comb rows bring the LP within 1.5 %
    (0.92 % measured after 20 rounds)."""
    problem, opt = tsplib_problem("pr76")
    hk = held_karp_bound(problem, opt, np.inf)
    subtour = lp_bound(problem, branch=False, blossoms=False, time_limit=np.inf,
                       max_rounds=ROUNDS)  # fmt: skip
    assert hk <= subtour * (1 + 1e-9) and subtour <= 0.975 * opt
    lb = lp_bound(problem, time_limit=np.inf, max_rounds=20, branch=False)
    assert 0.985 * opt <= lb <= opt and lb > subtour


def test_large_instance_within_target():
    """d1291: the subgradient ascent stops 1.78 % below the optimum; the LP bound is within
    1.5 % after 10 rounds (0.82 % measured)."""
    problem, opt = tsplib_problem("d1291")
    lb = lp_bound(problem, time_limit=np.inf, max_rounds=10)
    assert 0.985 * opt <= lb <= opt


def test_solve_reports_a_proof_only_where_the_bound_meets_the_cost():
    """kroA100 with `best`: the tour is never shorter than the optimum, the bound never above
    it, and "optimal" is claimed only where the two meet (the bound keeps a 1e-9 margin)."""
    D = tsplib_matrix("kroA100")
    r = solve(D, "best", time_limit=2.0, closed=True)
    assert r.cost >= OPTIMA["kroA100"] >= r.lower_bound
    assert (r.status == Status.OPTIMAL) == (r.cost <= r.lower_bound * (1 + 2e-9))


def test_exact_proves_kroa100_optimal():
    """`exact` beyond dynamic programming: the LP with branch and bound proves the optimum
    (the plain subtour MILP took 7.4 s here); with no time limit it always finishes."""
    r = solve(tsplib_matrix("kroA100"), "exact", time_limit=np.inf, closed=True)
    assert r.status == Status.OPTIMAL and r.cost == OPTIMA["kroA100"]


@pytest.mark.parametrize("seed", [0, 1])
def test_agrees_with_the_plain_milp_beyond_dynamic_programming(seed):
    """An open path with both ends fixed and forbidden pairs, 26 holes: the subtour MILP on
    every edge (an independent formulation) gives the optimum; the LP bound's branch and
    bound meets it, and stays below it without branching."""
    from holeseq.sequencing.exact import _milp
    from holeseq.sequencing.heuristics import Incumbent

    rng = np.random.default_rng(seed)
    P = rng.uniform(0, 100, (26, 2))
    C = np.linalg.norm(P[:, None] - P[None], axis=2)
    F = np.zeros((26, 26), dtype=bool)
    for i, j in rng.choice(26, (12, 2)):
        if i != j:
            F[i, j] = F[j, i] = True
    problem = Problem(C=C, start=3, end=17, forbidden=F)
    inc = Incumbent()
    assert _milp(problem, np.inf, inc)
    assert not problem.violations(inc.order)
    opt = problem.order_cost(inc.order)
    assert lp_bound(problem, branch=False, time_limit=np.inf, max_rounds=ROUNDS) <= opt * (1 + 1e-9)
    lb = lp_bound(problem, upper=opt, time_limit=np.inf, max_rounds=ROUNDS)
    assert opt * (1 - 1e-6) <= lb <= opt * (1 + 1e-9)


def test_exact_blossom_separation_finds_the_classic_violation():
    """Two triangles at x = 1/2 joined by three edges at x = 1: degrees and subtours hold,
    the blossom with a triangle as handle and the three edges as teeth is violated
    (1.5 + 3 > 3 + 1); weights min(x, 1 - x) cut the triangles apart at 0."""
    from holeseq.sequencing.lpbound.separation import _exact_blossoms

    eu = np.array([0, 1, 0, 3, 4, 3, 0, 1, 2])
    ev = np.array([1, 2, 2, 4, 5, 5, 3, 4, 5])
    x = np.array([0.5] * 6 + [1.0] * 3)
    H, teeth, rhs = _exact_blossoms(6, eu, ev, x, 10)
    assert H.shape[0] >= 1
    handle = set(np.flatnonzero(H[0]).tolist())
    assert handle in ({0, 1, 2}, {3, 4, 5})
    assert sorted(t for t in teeth[0] if t >= 0) == [6, 7, 8] and rhs[0] == 4
    # the tour 0-1-2-5-4-3-0 keeps every blossom: nothing to find
    tour = np.array([1.0, 1, 0, 1, 1, 0, 1, 0, 1])
    assert _exact_blossoms(6, eu, ev, tour, 10)[0].shape[0] == 0


def _two_triangles_of_clusters():
    """Six clusters of two nodes (x = 1 inside each): the two-triangle point one level up.
    Clusters A0 A1 A2 form a triangle at x = 1/2, so do B0 B1 B2, and A_i-B_i is at 1 split
    over two edges at 1/2, so that every node edge outside a cluster is at 1/2."""
    P = np.array([[0, 0], [20, 0], [10, 17]], dtype=float)
    centres = np.vstack([P, P + np.array([0.0, 100.0])])
    xy = np.repeat(centres, 2, axis=0) + np.tile([[0, 0], [1, 0]], (6, 1))
    p, q = np.arange(0, 12, 2), np.arange(1, 12, 2)  # the two nodes of each cluster
    edges = [(p[i], q[i], 1.0) for i in range(6)]
    edges += [(p[i], p[i + 3], 0.5) for i in range(3)] + [(q[i], q[i + 3], 0.5) for i in range(3)]
    for side in (0, 3):
        for i in range(3):
            a, b = side + i, side + (i + 1) % 3
            edges.append((p[a], q[b], 0.5))
    eu, ev, x = (np.array(c) for c in zip(*edges, strict=True))
    C = np.linalg.norm(xy[:, None] - xy[None], axis=2)
    return C, eu.astype(np.int64), ev.astype(np.int64), x.astype(float)


def test_comb_with_cluster_teeth():
    """No blossom of single edges is violated at the two-triangle point of clusters, the comb
    with the A side as handle and A_i + B_i as teeth is (13.5 > 6 + 3 * 3 - 2): the search
    shrinks the tight clusters of the single-linkage tree and finds it."""
    from types import SimpleNamespace

    from holeseq.sequencing.lpbound.graph import _single_linkage
    from holeseq.sequencing.lpbound.separation import _comb_cuts, _exact_blossoms

    C, eu, ev, x = _two_triangles_of_clusters()
    deg = np.bincount(eu, weights=x, minlength=12) + np.bincount(ev, weights=x, minlength=12)
    assert np.allclose(deg, 2.0)
    assert _exact_blossoms(12, eu, ev, x, 10)[0].shape[0] == 0
    lp = SimpleNamespace(N=12, eu=eu, ev=ev, x=x)
    cuts = _comb_cuts(lp, _single_linkage(C, 12, 12))
    assert cuts
    sets, rhs = cuts[0]
    H = set(np.flatnonzero(sets[0]).tolist())
    assert H in (set(range(6)), set(range(6, 12)))
    teeth = sorted(sorted(np.flatnonzero(T).tolist()) for T in sets[1:])
    assert teeth == [[0, 1, 6, 7], [2, 3, 8, 9], [4, 5, 10, 11]] and rhs == 13.0
    lhs = sum(float(x[S[eu] & S[ev]].sum()) for S in sets)
    assert lhs == pytest.approx(13.5)


def _spy_combs(monkeypatch) -> list:
    """The combs `_comb_cuts` returns during the test, as (sets, rhs)."""
    from holeseq.sequencing.lpbound import bound as lpbound

    found: list = []
    search = lpbound._comb_cuts

    def spy(lp, tree, **options):
        cuts = search(lp, tree, **options)
        found.extend(cuts)
        return cuts

    monkeypatch.setattr(lpbound, "_comb_cuts", spy)
    return found


def test_every_comb_found_holds_for_every_tour(monkeypatch):
    """Clustered parts of 7-10 holes: every comb the LP adds is checked against all tours."""
    import itertools

    found = _spy_combs(monkeypatch)
    rng = np.random.default_rng(1)
    checked = 0
    for _ in range(400):
        sizes = rng.integers(1, 4, rng.integers(4, 7))
        n = int(sizes.sum())
        if not 7 <= n <= 10:
            continue
        xy = np.concatenate([rng.uniform(0, 10, 2) + rng.uniform(0, 0.7, (s, 2)) for s in sizes])
        C = np.linalg.norm(xy[:, None] - xy[None], axis=2)
        found.clear()
        lp_bound(Problem(C=C, closed=True), time_limit=np.inf, max_rounds=ROUNDS, branch=False)
        if not found:
            continue
        tours = np.array([(0, *t) for t in itertools.permutations(range(1, n)) if t[0] < t[-1]])
        a, b = tours, np.roll(tours, -1, axis=1)
        for sets, rhs in found:
            S = np.array(sets)
            lhs = (S[:, a] & S[:, b]).sum(axis=(0, 2))
            assert lhs.max() <= rhs + 1e-9
            checked += 1
    assert checked >= 3


def test_clustered_instance_within_target(monkeypatch):
    """fl1400: holes on grids in clusters far apart; the subtour LP stops 1.71 % below the
    optimum, blossoms of single edges 1.59 %; combs whose teeth are clusters reach
    1.2-1.4 % after 30 rounds (measured). Every comb added is one: teeth pairwise apart, each
    meeting the handle and its outside, an odd number of them, the right-hand side
    |H| + sum (|T_i| - 1) - (k + 1) / 2."""
    found = _spy_combs(monkeypatch)
    problem, opt = tsplib_problem("fl1400")
    lb = lp_bound(problem, time_limit=np.inf, max_rounds=30)
    assert 0.985 * opt <= lb <= opt
    assert len(found) > 100
    for sets, rhs in found:
        H, teeth = sets[0], np.array(sets[1:])
        k = len(teeth)
        assert k % 2 == 1 and teeth.sum(axis=0).max() == 1
        assert np.all((teeth & H).any(axis=1)) and np.all((teeth & ~H).any(axis=1))
        assert rhs == H.sum() + (teeth.sum(axis=1) - 1).sum() - (k + 1) / 2


@pytest.mark.parametrize("closed", [True, False])
def test_cut_forms_are_the_same_lp(monkeypatch, closed):
    """A cut row's set in its subtour form x(E(S)) or its cut form -x(delta(S)) / 2 (HiGHS
    gets the sparser): the same LP under the degree rows, so the same optimum, and pricing
    over every edge (all in the LP) gives back exactly that optimum in either form. The
    rows are those a cutting-plane run found on clustered points (binding ones among them)."""
    from holeseq.sequencing.lpbound import bound, model

    rng = np.random.default_rng(4)
    P = (rng.uniform(0, 100, (8, 1, 2)) + rng.normal(0, 3, (8, 5, 2))).reshape(-1, 2)
    C = np.sqrt(((P[:, None] - P[None]) ** 2).sum(axis=2))
    problem = Problem(C=C, closed=closed, start=None if closed else 3)
    made = []
    monkeypatch.setattr(bound, "_Model", lambda *a, **k: made.append(model._Model(*a, **k))
                        or made[-1])  # fmt: skip
    lp_bound(problem, time_limit=np.inf, max_rounds=6, branch=False)
    monkeypatch.undo()
    run = made[0]
    cuts = [(list(run.sets[run.set_row == r]), float(run.rhs[r])) for r in range(run.rhs.size)]
    a, b = np.triu_indices(problem.N, 1)
    values = []
    for form in (False, True, None):  # all subtour forms, all cut forms, the sparser
        if form is not None:
            monkeypatch.setattr(model, "_cut_form", lambda S, eu, ev, f=form: np.full(len(S), f))
        lp = model._Model(problem)
        lp.add_cuts(cuts[::2])  # rows before the columns, and after
        lp.add_edges(np.column_stack([a, b]))
        lp.add_cuts(cuts[1::2])
        monkeypatch.undo()
        assert lp.solve()
        assert (lp.z < -1e-6).sum() >= 3  # the cuts bind: their form matters
        if form is not None:
            assert lp.cut_form.all() == form and lp.cut_form.any() == form
        obj = lp.h.getInfo().objective_function_value
        assert lp.price(0)[0] == pytest.approx(obj, rel=1e-9)
        values.append(obj)
    assert values[1] == pytest.approx(values[0], rel=1e-9)
    assert values[2] == pytest.approx(values[0], rel=1e-9)


def _half_integral_mix(rng):
    """A point with every degree 2 off the tour polytope, (n, eu, ev, x): an even number of
    odd cycles at x = 1/2 whose nodes a perfect matching at 1 joins (the two triangles'
    point, bigger and random), nodes beside them on a cycle at 1, mixed with a random
    2-factor (unions of disjoint cycles of 3+ nodes) at a random weight."""
    while True:
        lengths = rng.choice([3, 5], size=2 * int(rng.integers(1, 3)))
        m = int(lengths.sum())
        n = m + int(rng.choice([0, 3, 4]))
        if n <= 12:
            break
    x: dict = {}

    def add(a, b, v):
        e = (min(a, b), max(a, b))
        x[e] = x.get(e, 0.0) + v

    perm = rng.permutation(n)
    cyc_edges, at = set(), 0
    for L in lengths:
        cyc = perm[at : at + L]
        at += L
        for i in range(L):
            a, b = int(cyc[i]), int(cyc[(i + 1) % L])
            cyc_edges.add((min(a, b), max(a, b)))
    while True:  # a perfect matching of the cycles' nodes off their edges
        mt = rng.permutation(perm[:m]).reshape(-1, 2)
        if not any((min(a, b), max(a, b)) in cyc_edges for a, b in mt.tolist()):
            break
    lam = float(rng.uniform(0.0, 0.4))
    for a, b in cyc_edges:
        add(a, b, 0.5 * (1 - lam))
    for a, b in mt.tolist():
        add(a, b, 1.0 - lam)
    rest = perm[m:]
    for i in range(rest.size):
        add(int(rest[i]), int(rest[(i + 1) % rest.size]), 1.0 - lam)
    tour = rng.permutation(n)
    for i in range(n):
        add(int(tour[i]), int(tour[(i + 1) % n]), lam)
    eu, ev = (np.array(c, dtype=np.int64) for c in zip(*x, strict=True))
    return n, eu, ev, np.minimum(np.array(list(x.values())), 1.0)


def test_exact_blossoms_find_the_most_violated():
    """Against every handle of small graphs (each with its best teeth): the most violated
    blossom is found, whatever the fractional components (Letchford, Reinelt and Theis)."""
    import itertools

    from holeseq.sequencing.lpbound.knobs import MAX_TEETH
    from holeseq.sequencing.lpbound.separation import _best_teeth, _exact_blossoms

    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(100):
        n, eu, ev, x = _half_integral_mix(rng)
        best = 0.0
        tb = np.empty(2 * n, dtype=np.int64)
        for r in range(3, n - 2):
            for H in itertools.combinations(range(n), r):
                h = np.zeros(n, dtype=np.bool_)
                h[list(H)] = True
                val, t, _inner, _xt = _best_teeth(n, eu, ev, x, h, tb)
                if 1 <= t <= MAX_TEETH:
                    best = max(best, (1.0 - val) / 2.0)  # the violation, degrees at 2
        H, teeth, rhs = _exact_blossoms(n, eu, ev, x, 10 * n)
        found = 0.0
        for q in range(H.shape[0]):
            inner = x[H[q][eu] & H[q][ev]].sum()
            found = max(found, inner + x[teeth[q][teeth[q] >= 0]].sum() - rhs[q])
        assert found == pytest.approx(best, abs=1e-9)
        checked += best > 1e-6
    assert checked > 30  # about half of them off the polytope


def test_max_flow_gives_the_minimum_cut_and_its_smallest_source_side():
    """Against every cut of small random graphs (capacities min(x, 1 - x), as the blossom
    search uses): `_max_flow_cut` returns the minimum s-t cut's value and, as side, the
    source side contained in every minimum cut's (what Gusfield's tree is built from), for
    every pair of a component; stopping each phase's search at t must not change either."""
    import itertools

    from holeseq.sequencing.lpbound.graph import _adjacency, _components, _max_flow_cut

    rng = np.random.default_rng(12)
    pairs = 0
    for _ in range(60):
        n = int(rng.integers(4, 10))
        E = np.unique(np.sort(rng.integers(0, n, (3 * n, 2)), axis=1), axis=0)
        E = E[E[:, 0] != E[:, 1]]
        x = rng.choice([0.25, 0.5, 0.75, 1.0, float(rng.uniform())], size=len(E))
        eu, ev = E[:, 0].astype(np.int64), E[:, 1].astype(np.int64)
        start, nbr, w, rev = _adjacency(n, eu, ev, x)
        cap = np.minimum(w, 1.0 - w)
        lab, _c = _components(n, eu, ev, x, 1e-12, 1.0 - 1e-12)
        weight = np.minimum(x, 1.0 - x)
        flow = np.zeros(nbr.size)
        level = np.empty(n, dtype=np.int64)
        it = np.empty(n, dtype=np.int64)
        queue = np.empty(max(n, nbr.size) + 1, dtype=np.int64)
        side = np.zeros(n, dtype=np.bool_)
        for s, t in itertools.permutations(range(n), 2):
            if lab[s] != lab[t]:
                continue
            nodes = np.flatnonzero(lab == lab[s])
            val = _max_flow_cut(start, nbr, cap, rev, s, t, nodes, flow, level, it, queue, side)
            cuts = []
            rest = [v for v in nodes if v not in (s, t)]
            for r in range(len(rest) + 1):
                for extra in itertools.combinations(rest, r):
                    S = np.zeros(n, dtype=np.bool_)
                    S[[s, *extra]] = True
                    cuts.append((float(weight[S[eu] != S[ev]].sum()), S))
            best = min(c for c, _S in cuts)
            smallest = np.logical_and.reduce([S for c, S in cuts if c <= best + 1e-9])
            assert val == pytest.approx(best, abs=1e-9)
            assert np.array_equal(side[nodes], smallest[nodes])
            pairs += 1
    assert pairs > 300


def test_segment_cuts_are_each_starts_most_violated_interval():
    """Against every interval of random supports (each start's most violated tour interval
    up to N / 2 long, its cut value from its nodes' edges): the same starts, the same
    values, the worst first; ties of half-integral values and wrapping intervals included."""
    from holeseq.sequencing.lpbound.graph import _adjacency, _segment_cuts

    rng = np.random.default_rng(11)
    violated = 0
    for _ in range(150):
        N = int(rng.integers(4, 50))
        tour = rng.permutation(N)
        chords = [rng.choice(N, 2, replace=False) for _ in range(N // 2)]
        E = np.array([(tour[k], tour[(k + 1) % N]) for k in range(N)] + chords)
        E = np.unique(np.sort(E, axis=1), axis=0)
        x = rng.choice([0.0, 0.5, 1.0, float(rng.uniform())], size=len(E))
        start, nbr, w, _rev = _adjacency(N, E[:, 0], E[:, 1], x)

        def cut(i: int, L: int, N=N, tour=tour, E=E, x=x) -> float:
            S = np.zeros(N, dtype=np.bool_)
            S[tour[(i + np.arange(L)) % N]] = True
            return 2.0 * L - 2.0 * x[S[E[:, 0]] & S[E[:, 1]]].sum()

        best = np.array([min(cut(i, L) for L in range(2, N // 2 + 1)) for i in range(N)])
        want = np.flatnonzero(best < 2.0 - 1e-6)
        got = _segment_cuts(N, start, nbr, w, tour, N)
        assert sorted(got[:, 0]) == sorted(want)
        vals = np.array([cut(i, L) for i, L in got])
        assert vals == pytest.approx(best[got[:, 0]], abs=1e-9)
        assert np.all(np.diff(vals) >= -1e-9)
        assert np.all((got[:, 1] >= 2) & (got[:, 1] <= N // 2))
        cap = _segment_cuts(N, start, nbr, w, tour, 3)
        assert cap.shape[0] == min(3, want.size)
        violated += want.size > 0
    assert violated > 30


@pytest.mark.parametrize("shape", [(0, 7), (1, 1), (3, 5), (7, 13), (5, 8), (40, 1502)])
def test_node_sets_of_any_shape(shape):
    """The sets holding each node (`_node_sets`, eight entries a step) against a plain scan,
    for sizes that are and are not multiples of eight (the tail), dense and sparse rows."""
    from holeseq.sequencing.lpbound.model import _node_sets

    rng = np.random.default_rng(sum(shape))
    for density in (0.02, 0.5, 1.0):
        sets = rng.random(shape) < density
        start, node_sets = _node_sets(sets)
        assert start.tolist() == [0, *np.cumsum(sets.sum(axis=0)).tolist()]
        for v in range(shape[1]):
            assert (
                node_sets[start[v] : start[v + 1]].tolist() == np.flatnonzero(sets[:, v]).tolist()
            )


class IterationClock:
    """A clock for the cutting-plane loop (`bound.time`) that HiGHS' simplex iterations move,
    10 ms each, and separation ``separation_s`` a round: a solve past its time limit is cut
    short, as by HiGHS. Records each finished solve's (rows, edges)."""

    def __init__(self, monkeypatch, separation_s: float = 0.0):
        import types

        from holeseq.sequencing.lpbound import bound, model

        self.now = 0.0
        self.solves: list[tuple[int, int]] = []
        solve, subtours = model._Model.solve, bound._subtour_cuts

        def timed_solve(lp, time_limit=np.inf):
            it0 = lp.h.getInfo().simplex_iteration_count
            ok = solve(lp)
            took = 1e-2 * (lp.h.getInfo().simplex_iteration_count - it0)
            if took > time_limit:
                self.now += time_limit
                return False
            self.now += took
            self.solves.append((lp.rhs.size, lp.eu.size))
            return ok

        def timed_subtours(*args):
            self.now += separation_s
            return subtours(*args)

        monkeypatch.setattr(model._Model, "solve", timed_solve)
        monkeypatch.setattr(bound, "_subtour_cuts", timed_subtours)
        monkeypatch.setattr(bound, "time", types.SimpleNamespace(perf_counter=lambda: self.now))

    def reset(self) -> None:
        self.now = 0.0
        self.solves.clear()


def test_the_last_round_that_fits_solves_the_priced_edges_without_new_rows(monkeypatch):
    """Near its time limit the cutting-plane loop solves the edges it just priced in again,
    without new rows, instead of a round the clock would cut short: kroA100 on a clock of
    10 ms a simplex iteration (`IterationClock`), at 40 time limits across its rounds. The
    bound is never lower than without that end and never above the optimum; higher at 9 of
    the limits (measured), each time with a solve of the same rows and more edges than the
    one before, which the loop without that end does not make."""
    import itertools

    from holeseq.sequencing.lpbound import bound

    problem, opt = tsplib_problem("kroA100")
    end_game = bound.END_GAME
    clock = IterationClock(monkeypatch)

    def run(time_limit: float, factor: float) -> tuple[float, bool]:
        """The bound, and whether a solve had the same rows and more edges than the last."""
        clock.reset()
        monkeypatch.setattr(bound, "END_GAME", factor)
        lb = lp_bound(problem, time_limit=time_limit, branch=False)
        pairs = itertools.pairwise(clock.solves)
        return lb, any(r == r0 and c > c0 for (r0, c0), (r, c) in pairs)

    higher = 0
    for limit in np.linspace(2.0, 3.7, 40):
        lb, columns_only = run(limit, end_game)
        lb0, columns_only0 = run(limit, 0.0)
        assert lb0 <= lb <= opt
        assert not columns_only0
        if lb > lb0:
            higher += 1
            assert columns_only
    assert higher >= 5


def test_no_round_starts_whose_cuts_could_not_be_solved(monkeypatch):
    """Where less time is left than the last round's separation took, the loop stops rather
    than separate past its time limit: kroA100 on `IterationClock` with 0.3 s of separation
    a round ends within every one of 20 limits (0.004-0.29 s past 13 of them when a round
    started whenever any time was left)."""
    from holeseq.sequencing.lpbound import bound

    problem, opt = tsplib_problem("kroA100")
    clock = IterationClock(monkeypatch, separation_s=0.3)
    monkeypatch.setattr(bound, "END_GAME", 0.0)
    for limit in np.linspace(2.5, 5.0, 20):
        clock.reset()
        assert lp_bound(problem, time_limit=limit, branch=False) <= opt
        assert clock.now <= limit


def test_weighted_members_is_the_weighted_sum_of_the_sets():
    """`_weighted_members` (the cut-form rows' share of the node duals, without BLAS) is
    ``w @ sets[which]``: random sets, zero weights among them, none chosen."""
    from holeseq.sequencing.lpbound.model import _weighted_members

    rng = np.random.default_rng(7)
    sets = rng.random((40, 30)) < 0.3
    which = np.flatnonzero(rng.random(40) < 0.6)
    w = np.minimum(rng.normal(size=which.size), 0.0)
    assert (w == 0.0).any()
    assert np.allclose(_weighted_members(sets, which, w), w @ sets[which], rtol=0, atol=1e-12)
    none = np.empty(0, dtype=np.int64)
    assert (_weighted_members(sets, none, np.empty(0)) == 0.0).all()
