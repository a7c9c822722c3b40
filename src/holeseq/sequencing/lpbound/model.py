"""The LP model of the bound: its sparse edge set, cut rows, HiGHS solves, and pricing
over every edge of the complete graph (the reduced costs the bound is summed from)."""

from __future__ import annotations

import highspy
import numpy as np
from numba import njit

from holeseq.highs import silent_highs
from holeseq.sequencing.core import Problem, neighbour_lists
from holeseq.sequencing.lpbound.knobs import EPS, LEAN_NODES, PURGE_ROUNDS


@njit(cache=True)
def _members(sets):
    """The true entries of the sets (M, N) (C order): their set and node indices (k,), in
    row-major order. Eight entries a step (a set's few members among N falses: a row-by-row
    scan took 3.6 ms for 2390 sets of 1502 nodes, this and `_by_node` 0.4 ms)."""
    M, V = sets.shape
    flat = sets.reshape(M * V)
    nw = M * V // 8
    words = flat[: nw * 8].view(np.uint64)
    ones = np.uint64(0x0101010101010101)
    count = 0
    for q in range(nw):
        if words[q]:
            count += int((words[q] * ones) >> np.uint64(56))  # the word's byte sum
    for k in range(nw * 8, M * V):
        count += flat[k]
    ms = np.empty(count, dtype=np.int64)
    vs = np.empty(count, dtype=np.int64)
    c = 0
    for q in range(nw):
        if words[q]:
            for k in range(8 * q, 8 * q + 8):
                if flat[k]:
                    ms[c], vs[c] = k // V, k % V
                    c += 1
    for k in range(nw * 8, M * V):
        if flat[k]:
            ms[c], vs[c] = k // V, k % V
            c += 1
    return ms, vs


@njit(cache=True)
def _node_sets(sets):
    """The sets (M, N) holding each node, in increasing order: CSR (node_start (N+1,),
    node_sets)."""
    ms, vs = _members(sets)
    return _by_node(ms, vs, sets.shape[1])


@njit(cache=True)
def _by_node(ms, vs, V):
    """The entries (set ``ms``, node ``vs``) (k,) in row-major order grouped by node, each
    node's sets in increasing order: CSR (node_start (V+1,), node_sets)."""
    cnt = np.zeros(V + 1, dtype=np.int64)
    for q in range(vs.size):
        cnt[vs[q] + 1] += 1
    node_start = np.cumsum(cnt)
    node_sets = np.empty(vs.size, dtype=np.int64)
    fill = node_start[:-1].copy()
    for q in range(vs.size):
        node_sets[fill[vs[q]]] = ms[q]
        fill[vs[q]] += 1
    return node_start, node_sets


@njit(cache=True)
def _weighted_members(sets, which, w):
    """``w @ sets[which]`` (N,) for the sets (M, N) bool: the weights ``w`` (k,) of the
    sets summed over their members. Not numpy's: a float times a bool matrix converts the
    sets to floats (12 MB at 1000 sets of 1502 nodes) for OpenBLAS, whose worker threads
    then spin on the other core for a while after each call, where the background search
    runs (the panel's LP at 10 s, 8 runs each alternated with the product: bound
    533.169-533.196 s, mean 533.180, against 533.134-533.169 s, mean 533.155)."""
    N = sets.shape[1]
    out = np.zeros(N)
    for q in range(which.size):
        wq = w[q]
        if wq == 0.0:
            continue
        row = sets[which[q]]
        for v in range(N):
            if row[v]:
                out[v] += wq
    return out


@njit(cache=True)
def _entries(sets, cut_form, set_row, first_row, a, b, N):
    """Sparse coefficients of edges (a[q], b[q]) in the cut rows whose node sets are ``sets``
    (M, N), set m in row ``first_row + set_row[m]``: a set in its subtour form counts
    x(E(S)) (1 where both ends are in S), one in its cut form (``cut_form[m]``) counts
    -x(delta(S)) / 2 (-1/2 where one end is); and, when ``N`` > 0, the two degree rows.
    Returns CSR-like (starts (q+1,), rows, values), each edge's rows in increasing order."""
    q = a.size
    M = sets.shape[0]
    node_start, node_sets = _node_sets(sets)  # an edge looks at its two ends' sets only
    cap = q * 2 + 16
    rows = np.empty(cap, dtype=np.int32)
    vals = np.empty(cap)
    starts = np.empty(q + 1, dtype=np.int32)
    er = np.empty(2 * M + 2, dtype=np.int64)  # one edge's (row, value) entries
    ev = np.empty(2 * M + 2)
    k = 0
    for e in range(q):
        starts[e] = k
        if k + 2 + 2 * M > cap:
            cap = 2 * (k + 2 + 2 * M)
            r2 = np.empty(cap, dtype=np.int32)
            v2 = np.empty(cap)
            r2[:k] = rows[:k]
            v2[:k] = vals[:k]
            rows, vals = r2, v2
        if N > 0:
            rows[k], vals[k] = a[e], 1.0
            rows[k + 1], vals[k + 1] = b[e], 1.0
            k += 2
        t = 0
        for end in range(2):
            u, w = (a[e], b[e]) if end == 0 else (b[e], a[e])
            for p in range(node_start[u], node_start[u + 1]):
                m = node_sets[p]
                inside = sets[m, w]
                if cut_form[m] and not inside:
                    er[t], ev[t] = first_row + set_row[m], -0.5
                    t += 1
                elif not cut_form[m] and inside and end == 0:
                    er[t], ev[t] = first_row + set_row[m], 1.0
                    t += 1
        if t:  # merged by row (a comb's sets share one), entries that cancel left out
            for i in range(1, t):  # insertion sort: a handful of entries
                r, v = er[i], ev[i]
                j = i - 1
                while j >= 0 and er[j] > r:
                    er[j + 1], ev[j + 1] = er[j], ev[j]
                    j -= 1
                er[j + 1], ev[j + 1] = r, v
            last = -1
            for i in range(t):
                if er[i] == last:
                    vals[k - 1] += ev[i]
                else:
                    if last >= 0 and vals[k - 1] == 0.0:
                        k -= 1
                    rows[k], vals[k] = er[i], ev[i]
                    k += 1
                    last = er[i]
            if vals[k - 1] == 0.0:
                k -= 1
    starts[q] = k
    return starts, rows[:k].copy(), vals[:k].copy()


@njit(cache=True)
def _cut_form(sets, eu, ev):
    """Per set (M, N) of a new cut row: whether its cut form -x(delta(S)) / 2 has fewer
    entries over the LP's columns (eu, ev) than its subtour form x(E(S)). From each set's
    degree sum (2 |E(S)| + |delta(S)|) and its inner columns, found from the sets of each
    column's first end."""
    M, V = sets.shape
    node_start, node_sets = _node_sets(sets)
    deg = np.zeros(V, dtype=np.int64)
    for c in range(eu.size):
        deg[eu[c]] += 1
        deg[ev[c]] += 1
    degsum = np.zeros(M, dtype=np.int64)
    for v in range(V):
        for p in range(node_start[v], node_start[v + 1]):
            degsum[node_sets[p]] += deg[v]
    inner = np.zeros(M, dtype=np.int64)
    for c in range(eu.size):
        for p in range(node_start[eu[c]], node_start[eu[c] + 1]):
            if sets[node_sets[p], ev[c]]:
                inner[node_sets[p]] += 1
    return degsum - 2 * inner < inner


@njit(cache=True, inline="always")
def _edge(C, n, s, e, a, b):
    """Cost, lower and upper bound of the edge (a < b): the dummy's edges (b = n) cost 0,
    are at 1 to a fixed end and at 0 to the others when both ends are fixed."""
    if b >= n:
        lo = 1.0 if (a == s or a == e) else 0.0
        hi = 0.0 if (s >= 0 and e >= 0 and lo == 0.0) else 1.0
        return 0.0, lo, hi
    return C[a, b], 0.0, 1.0


@njit(cache=True)
def _edges_bounds(C, n, s, e, a, b):
    """`_edge` for edges (a[q], b[q]): cost, lower, upper bound arrays."""
    cost = np.empty(a.size)
    lo = np.empty(a.size)
    hi = np.empty(a.size)
    for q in range(a.size):
        cost[q], lo[q], hi[q] = _edge(C, n, s, e, a[q], b[q])
    return cost, lo, hi


@njit(cache=True, inline="always")
def _heap_push(hu, hv, hr, m, a, b, r):
    """Put (a, b, r) into the max-heap on hr of m entries."""
    i = m
    while i > 0:
        p = (i - 1) // 2
        if hr[p] >= r:
            break
        hu[i], hv[i], hr[i] = hu[p], hv[p], hr[p]
        i = p
    hu[i], hv[i], hr[i] = a, b, r


@njit(cache=True, inline="always")
def _heap_replace_top(hu, hv, hr, m, a, b, r):
    """Replace the max-heap's top (of m entries) by (a, b, r), r below it."""
    i = 0
    while True:
        c = 2 * i + 1
        if c >= m:
            break
        if c + 1 < m and hr[c + 1] > hr[c]:
            c += 1
        if hr[c] <= r:
            break
        hu[i], hv[i], hr[i] = hu[c], hv[c], hr[c]
        i = c
    hu[i], hv[i], hr[i] = a, b, r


@njit(cache=True)
def _price(C, n, N, F, has_f, s, e, y, sets, set_z, zr, inlp, limit, rc_out):
    """The Lagrangian bound over all edges and the ``limit`` most negative reduced costs of
    edges not in the LP (``inlp``).

    sets (M, N) bool: the node sets of the cut rows, set_z (M,) <= 0 the dual of each set's
    row, zr = sum of z_k rhs_k. Fills rc_out (N, N) (upper triangle) unless it is (1, 1).
    Returns (L, edges (m, 2), reduced costs (m,))."""
    # the cut duals' share of each edge, one row at a time (O(N) memory, not N x N):
    # members of every set with a nonzero dual (increasing), and the sets of every node
    M = sets.shape[0]
    ms, vs = _members(sets)
    dual = np.empty(ms.size, dtype=np.bool_)
    for q in range(ms.size):
        dual[q] = set_z[ms[q]] != 0.0
    ms, vs = ms[dual], vs[dual]
    node_start, node_sets = _by_node(ms, vs, N)
    msize = np.zeros(M + 1, dtype=np.int64)
    for q in range(ms.size):
        msize[ms[q] + 1] += 1
    mstart = np.cumsum(msize)
    members = vs  # row-major: each set's members in increasing order, the sets in turn
    Zrow = np.zeros(N)
    L = 2.0 * y.sum() + zr
    full = rc_out.shape[0] == N
    cand_u = np.empty(limit, dtype=np.int64)
    cand_v = np.empty(limit, dtype=np.int64)
    cand_r = np.empty(limit)
    m = 0  # kept, as a max-heap on cand_r: the largest kept reduced cost at 0
    for a in range(N):
        # a set's members after a alone: the edges (a, b > a); a Σ|S|^2 / 2 sweep in all
        for q in range(node_start[a], node_start[a + 1]):
            k = node_sets[q]
            lo = mstart[k] + np.searchsorted(members[mstart[k] : mstart[k + 1]], a, "right")
            for r in range(lo, mstart[k + 1]):
                Zrow[members[r]] += set_z[k]
        for b in range(a + 1, N):
            if b < n and has_f and F[a, b]:
                if full:
                    rc_out[a, b] = np.inf
                continue
            cab, lo_b, hi_b = _edge(C, n, s, e, a, b)
            rc = cab - y[a] - y[b] - Zrow[b]
            if full:
                rc_out[a, b] = rc if hi_b > 0.0 else np.inf
            L += rc * lo_b if rc >= 0.0 else rc * hi_b
            if rc < -1e-9 * max(1.0, abs(cab)) and hi_b > 0.0 and not inlp[a, b] and limit > 0:
                if m < limit:
                    _heap_push(cand_u, cand_v, cand_r, m, a, b, rc)
                    m += 1
                elif rc < cand_r[0]:
                    _heap_replace_top(cand_u, cand_v, cand_r, m, a, b, rc)
        for q in range(node_start[a], node_start[a + 1]):
            k = node_sets[q]
            lo = mstart[k] + np.searchsorted(members[mstart[k] : mstart[k + 1]], a, "right")
            for r in range(lo, mstart[k + 1]):
                Zrow[members[r]] = 0.0
    edges = np.empty((m, 2), dtype=np.int64)
    edges[:, 0] = cand_u[:m]
    edges[:, 1] = cand_v[:m]
    return L, edges, cand_r[:m].copy()


def _nearest_edges(C, n, F, has_f, k, big: float = 0.0) -> np.ndarray:
    """Each real node's k cheapest edges to real nodes (k, 2); forbidden ones rank last
    (cost + ``big``) and are dropped by `_Model.add_edges`."""
    nb = neighbour_lists(C, n, np.zeros(n), F, has_f, big, n, k)
    return np.column_stack([np.repeat(np.arange(n), nb.shape[1]), nb.ravel()])


class _Model:
    """Degree rows, cut rows and edge columns of the problem's closed form, in one HiGHS
    instance. A cut row is ``sum_S x(E(S)) <= rhs`` over its node sets S (a subtour row has
    one set, a comb its handle and its teeth)."""

    def __init__(self, problem: Problem, presolve: bool = False):
        C, _, F, has_f, _big = problem.arrays()
        self.problem = problem
        self.C, self.F, self.has_f = C, F, has_f
        self.n, self.N = problem.n, problem.N
        self.s = -1 if problem.start is None or problem.closed else int(problem.start)
        self.e = -1 if problem.end is None or problem.closed else int(problem.end)
        self.h = silent_highs(presolve)
        self.eu = np.empty(0, dtype=np.int64)
        self.ev = np.empty(0, dtype=np.int64)
        self.inlp = np.zeros((self.N, self.N), dtype=np.bool_)
        self.sets = np.zeros((0, self.N), dtype=np.bool_)
        self.set_row = np.empty(0, dtype=np.int64)  # cut row of each set (0-based)
        # a large set's row is written with x(delta(S)) (`_cut_form`): sparser, the same LP
        # under the degree rows; ``rhs`` is every row's in the subtour form, ``hrhs`` HiGHS'
        self.cut_form = np.empty(0, dtype=np.bool_)
        self.rhs = np.empty(0)
        self.hrhs = np.empty(0)
        self.age = np.empty(0, dtype=np.int64)
        N = self.N
        self.h.addRows(N, np.full(N, 2.0), np.full(N, 2.0), 0, np.zeros(N, dtype=np.int32),
                       np.empty(0, dtype=np.int32), np.empty(0))  # fmt: skip
        self.y = np.zeros(N)
        self.value = -np.inf  # the last solve's optimum (over the LP's own edges)
        self.z = np.empty(0)

    def add_edges(self, edges: np.ndarray) -> int:
        """Add the edges (pairs, any order) not yet in; returns how many were new."""
        a = np.minimum(edges[:, 0], edges[:, 1]).astype(np.int64)
        b = np.maximum(edges[:, 0], edges[:, 1]).astype(np.int64)
        keep = (a != b) & (a >= 0)
        if self.has_f:  # forbidden pairs are no edges at all
            real = b < self.n
            keep[real] &= ~self.F[a[real], b[real]].astype(bool)
        a, b = a[keep], b[keep]
        key = np.unique(a * self.N + b)
        a, b = key // self.N, key % self.N
        new = ~self.inlp[a, b]
        a, b = a[new], b[new]
        if a.size == 0:
            return 0
        cost, lo, hi = _edges_bounds(self.C, self.n, self.s, self.e, a, b)
        starts, rows, vals = _entries(self.sets, self.cut_form, self.set_row, self.N, a, b,
                                      self.N)  # fmt: skip
        self.h.addCols(a.size, cost, lo, hi, rows.size, starts[:-1], rows, vals)
        self.inlp[a, b] = True
        self.eu = np.concatenate([self.eu, a])
        self.ev = np.concatenate([self.ev, b])
        return int(a.size)

    def add_cuts(self, cuts: list[tuple[list[np.ndarray], float]]) -> None:
        """Rows sum_S x(E(S)) <= rhs; each cut is (membership rows (N,) bool, rhs). HiGHS
        gets each set in the sparser of its two forms (x(E(S)) = |S| - x(delta(S)) / 2)."""
        if not cuts:
            return
        R0 = self.rhs.size
        sets = np.array([S for S_list, _r in cuts for S in S_list])
        owner = np.repeat(np.arange(len(cuts)), [len(S_list) for S_list, _r in cuts])
        form = _cut_form(sets, self.eu, self.ev)
        rhs = np.array([r for _S, r in cuts], dtype=float)
        hrhs = rhs - np.bincount(owner, weights=sets.sum(axis=1) * form, minlength=len(cuts))
        # the new rows' entries, column by column, then transposed to rows
        starts, rows, vals = _entries(sets, form, owner, 0, self.eu, self.ev, 0)
        cols = np.repeat(np.arange(self.eu.size, dtype=np.int32), np.diff(starts))
        order = np.lexsort((cols, rows))
        rows, cols, vals = rows[order], cols[order], vals[order]
        rstart = np.searchsorted(rows, np.arange(len(cuts))).astype(np.int32)
        self.h.addRows(len(cuts), np.full(len(cuts), -np.inf), hrhs, cols.size, rstart, cols,
                       vals)  # fmt: skip
        self.sets = np.vstack([self.sets, sets])
        self.cut_form = np.concatenate([self.cut_form, form])
        self.set_row = np.concatenate([self.set_row, R0 + owner])
        self.rhs = np.concatenate([self.rhs, rhs])
        self.hrhs = np.concatenate([self.hrhs, hrhs])
        self.age = np.concatenate([self.age, np.zeros(len(cuts), dtype=np.int64)])

    def purge(self, rounds: int | None = None) -> None:
        """Delete the cut rows slack in the last ``rounds`` solves (default `PURGE_ROUNDS`;
        the LP stays small; a cut needed again is found again)."""
        if self.rhs.size == 0:
            return
        if rounds is None:
            rounds = PURGE_ROUNDS[self.N >= LEAN_NODES]
        act = np.asarray(self.h.getSolution().row_value)[self.N :]
        slack = self.hrhs[: act.size] - act
        self.age[: act.size] = np.where(slack > 1e-3, self.age[: act.size] + 1, 0)
        drop = np.flatnonzero(self.age >= rounds)
        if drop.size == 0:
            return
        self.h.deleteRows(drop.size, (self.N + drop).astype(np.int32))
        keep = np.ones(self.rhs.size, dtype=np.bool_)
        keep[drop] = False
        new_index = np.cumsum(keep) - 1
        ks = keep[self.set_row]
        self.sets = self.sets[ks]
        self.cut_form = self.cut_form[ks]
        self.set_row = new_index[self.set_row[ks]]
        self.rhs = self.rhs[keep]
        self.hrhs = self.hrhs[keep]
        self.age = self.age[keep]
        self.z = self.z[keep[: self.z.size]]

    def solve(self, time_limit: float = np.inf) -> bool:
        # HiGHS' time limit counts its run time since it was made, over every run
        self.h.setOptionValue("time_limit", self.h.getRunTime() + float(max(time_limit, 0.01)))
        self.h.run()
        status = self.h.getModelStatus()
        self.infeasible = status == highspy.HighsModelStatus.kInfeasible
        if status != highspy.HighsModelStatus.kOptimal:
            return False
        self.value = float(self.h.getInfo().objective_function_value)
        sol = self.h.getSolution()
        self.x = np.asarray(sol.col_value)
        dual = np.asarray(sol.row_dual)
        self.z = np.minimum(dual[self.N :], 0.0)  # the sign a <= row's dual can take
        # the duals of the rows in their subtour forms (what `price` sums): a cut form row
        # is its subtour form less half the degree rows of its set's nodes
        self.y = dual[: self.N].copy()
        if self.cut_form.any():
            cf = np.flatnonzero(self.cut_form)
            self.y -= 0.5 * _weighted_members(self.sets, cf, self.z[self.set_row[cf]])
        return True

    def refine(self, refiner, edges: np.ndarray | None = None) -> int:
        """Raise the costs of ``edges`` ((m, 2), a < b; default: the LP's edges in use) that
        ``refiner`` has not refined yet, in the matrix and in the LP; returns how many."""
        if edges is None:
            use = self.x > EPS
            a, b = self.eu[use], self.ev[use]
        else:
            a, b = edges[:, 0], edges[:, 1]
        real = b < self.n
        a, b = a[real], b[real]
        todo = ~refiner.exact[a, b]
        a, b = a[todo], b[todo]
        if a.size == 0:
            return 0
        c = np.asarray(refiner(a, b), dtype=np.float64)
        self.C[a, b] = c
        self.C[b, a] = c
        where = self.inlp[a, b]
        if where.any():  # the LP's own columns: their costs in HiGHS too
            key = self.eu * self.N + self.ev
            srt = np.argsort(key)
            pos = srt[np.searchsorted(key, (a * self.N + b)[where], sorter=srt)]
            self.h.changeColsCost(int(where.sum()), pos.astype(np.int32), c[where])
        return int(a.size)

    def price(self, limit: int, rc_out: np.ndarray | None = None):
        """(L, edges to add, their reduced costs) for the last solve's duals."""
        z = np.zeros(self.rhs.size)  # rows added since the last solve: 0 is a valid dual
        z[: self.z.size] = self.z
        set_z = z[self.set_row] if self.set_row.size else np.empty(0)
        out = np.zeros((1, 1)) if rc_out is None else rc_out
        return _price(self.C, self.n, self.N, self.F, self.has_f, self.s, self.e, self.y,
                      self.sets, set_z, float(z @ self.rhs), self.inlp, limit, out)  # fmt: skip
