"""Cutting-plane lower bound: the subtour LP strengthened by blossom and comb inequalities.

The closed symmetric form of the problem (an open path through the dummy node ``d = n``,
whose edges cost 0) is relaxed to the linear programme

    min  sum c_e x_e   s.t.  x(delta(v)) = 2 for every node,
                             x(E(S)) <= |S| - 1 for the subtour sets S found so far,
                             x(E(H)) + sum_i x(E(T_i)) <= |H| + sum_i (|T_i| - 1) - (k + 1) / 2
                             for the combs found (handle H, an odd number k of pairwise
                             disjoint teeth T_i, each meeting H and its outside; blossoms are
                             the combs with two-node teeth),
                             lo_e <= x_e <= hi_e,

solved by HiGHS' dual simplex on a sparse edge set that grows by pricing. The bound it
returns does not rely on the LP's own optimality or on the edge set: for the row duals
``y`` (degree rows) and ``z <= 0`` (cut rows) of the last solve,

    L = 2 sum y + sum z_k r_k + sum_e min(rc_e lo_e, rc_e hi_e),   rc_e = c_e - (A^T (y, z))_e,

summed over *every* edge of the complete graph, is below every tour's cost (weak duality of
the Lagrangian relaxation with 0 <= x <= 1), whatever the LP solver did. The Held–Karp value is
the subtour LP's optimum; blossoms and combs close part of the rest (pr76: 2.81 % below the
optimum -> 0.9 %; fl1400, holes on grids in far-apart clusters: 1.71 % -> 1.2 % in 3 s, its
combs' teeth being whole clusters), and below `BRANCH_NODES` nodes HiGHS branch and bound on
the edges that reduced-cost fixing leaves closes more (pr76: 0.4 % in 3 s).
"""

from __future__ import annotations

import time

import highspy
import numpy as np
from numba import njit

from holeseq.highs import silent_highs
from holeseq.sequencing.core import Problem, neighbour_lists
from holeseq.sequencing.heuristics import Incumbent, nn

__all__ = ["lp_bound", "solve_lp", "warm_up"]

EPS = 1e-6  # LP values within this of 0 or 1 count as 0 or 1
MAX_NODES = 6000  # N x N booleans (36 MB at 6000) mark the LP's edges
BRANCH_NODES = 400  # branch and bound only below this
THRESHOLDS = (EPS, 0.1, 0.3)  # blossom handles: components of the edges above these
MIN_CUT_NODES = 600  # Stoer–Wagner only on shrunk support graphs up to this size
MAX_TEETH = 128  # blossoms with more teeth are left out (their rows would be (k, N) wide)


@njit(cache=True)
def _find(parent, a):
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@njit(cache=True)
def _components(N, eu, ev, x, lo_thr, hi_thr):
    """Labels (0..c-1) of the components of the edges with lo_thr < x <= hi_thr."""
    parent = np.arange(N)
    for k in range(eu.size):
        if x[k] > lo_thr and x[k] <= hi_thr:
            a, b = _find(parent, eu[k]), _find(parent, ev[k])
            if a != b:
                parent[a] = b
    roots = np.empty(N, dtype=np.int64)
    for v in range(N):
        roots[v] = _find(parent, v)
    return _dense_labels(roots, N)


@njit(cache=True)
def _dense_labels(roots, T):
    """Labels 0..m-1 of the values ``roots`` (N,) (each in 0..T-1), numbered in the order
    they first appear, and m."""
    idx = -np.ones(T, dtype=np.int64)
    lab = np.empty(roots.size, dtype=np.int64)
    m = 0
    for v in range(roots.size):
        if idx[roots[v]] < 0:
            idx[roots[v]] = m
            m += 1
        lab[v] = idx[roots[v]]
    return lab, m


@njit(cache=True)
def _adjacency(N, eu, ev, x):
    """CSR adjacency of the support (x > EPS): start (N+1,), nbr, w (x of the edge), rev
    (the index of the same edge seen from the other end)."""
    deg = np.zeros(N + 1, dtype=np.int64)
    for k in range(eu.size):
        if x[k] > EPS:
            deg[eu[k] + 1] += 1
            deg[ev[k] + 1] += 1
    start = np.cumsum(deg)
    fill = start[:-1].copy()
    m = start[-1]
    nbr = np.empty(m, dtype=np.int64)
    w = np.empty(m)
    rev = np.empty(m, dtype=np.int64)
    for k in range(eu.size):
        if x[k] > EPS:
            a, b = eu[k], ev[k]
            qa, qb = fill[a], fill[b]
            nbr[qa], w[qa], rev[qa] = b, x[k], qb
            nbr[qb], w[qb], rev[qb] = a, x[k], qa
            fill[a] += 1
            fill[b] += 1
    return start, nbr, w, rev


@njit(cache=True)
def _segment_cuts(N, start, nbr, w, tour, max_cuts):
    """Tour intervals whose cut value is below 2: (first position, length) of the most
    violated interval starting at each position, the worst ``max_cuts`` of them."""
    pos = np.empty(N, dtype=np.int64)
    for i in range(N):
        pos[tour[i]] = i
    inS = np.zeros(N, dtype=np.bool_)
    best_len = np.zeros(N, dtype=np.int64)
    best_val = np.full(N, np.inf)
    half = N // 2
    for i in range(N):
        cut = 0.0
        for L in range(1, half + 1):
            v = tour[(i + L - 1) % N]
            inner = 0.0
            for a in range(start[v], start[v + 1]):
                if inS[nbr[a]]:
                    inner += w[a]
            cut += 2.0 - 2.0 * inner
            inS[v] = True
            if L >= 2 and cut < best_val[i]:
                best_val[i] = cut
                best_len[i] = L
        for L in range(half):
            inS[tour[(i + L) % N]] = False
    order = np.argsort(best_val)
    k = 0
    out = np.empty((max_cuts, 2), dtype=np.int64)
    for t in range(N):
        i = order[t]
        if best_val[i] >= 2.0 - 1e-6 or k >= max_cuts:
            break
        out[k, 0] = i
        out[k, 1] = best_len[i]
        k += 1
    return out[:k]


@njit(cache=True)
def _min_cuts(N, eu, ev, x, max_cuts, max_nodes):
    """Violated subtour sets from a Stoer–Wagner pass over the support graph with the
    x = 1 edges contracted (a violated set separating an x = 1 edge's ends stays violated
    with both on one side). Returns membership rows (k, N) of the phases' cuts below 2;
    none if more than ``max_nodes`` remain after contraction (the pass is O(m^3))."""
    lab, m = _components(N, eu, ev, x, 1.0 - EPS, 2.0)
    if m > max_nodes:
        return np.zeros((0, N), dtype=np.bool_), np.empty(0)
    W = np.zeros((m, m))
    for k in range(eu.size):
        if x[k] > EPS:
            a, b = lab[eu[k]], lab[ev[k]]
            if a != b:
                W[a, b] += x[k]
                W[b, a] += x[k]
    # the shrunk nodes merged into each supernode, as linked lists (nxt, tail)
    nxt = -np.ones(m, dtype=np.int64)
    tail = np.arange(m)
    alive = np.ones(m, dtype=np.bool_)
    out = np.zeros((max_cuts, N), dtype=np.bool_)
    vals = np.empty(max_cuts)
    k = 0
    a_w = np.empty(m)
    added = np.zeros(m, dtype=np.bool_)
    for phase in range(m - 1):
        for g in range(m):
            a_w[g] = 0.0
            added[g] = not alive[g]
        prev = -1
        last = -1
        for _ in range(m - phase):
            sel = -1
            bw = -1.0
            for g in range(m):
                if not added[g] and a_w[g] > bw:
                    bw, sel = a_w[g], g
            added[sel] = True
            prev, last = last, sel
            for g in range(m):
                if not added[g]:
                    a_w[g] += W[sel, g]
        cut = a_w[last]  # the cut of the phase: `last` against all the others
        if cut < 2.0 - 1e-6:
            # members of supernode `last`, mapped back to nodes
            inset = np.zeros(m, dtype=np.bool_)
            g = last
            while g >= 0:
                inset[g] = True
                g = nxt[g]
            if k < max_cuts:
                for v in range(N):
                    out[k, v] = inset[lab[v]]
                vals[k] = cut
                k += 1
        # merge last into prev
        for g in range(m):
            W[prev, g] += W[last, g]
            W[g, prev] = W[prev, g]
        W[prev, prev] = 0.0
        alive[last] = False
        nxt[tail[prev]] = last
        tail[prev] = tail[last]
    return out[:k], vals[:k]


@njit(cache=True)
def _best_teeth(N, eu, ev, x, H, teeth_out):
    """For handle H, the odd tooth set T of delta(H) edges that minimises
    x(delta(H) minus T) + sum_T (1 - x_e) (the edges above 1/2, one flipped for parity).
    Fills teeth_out (edge indices, -1 padded); returns (that value, |T|, x(E(H)), x(T))."""
    val = 0.0
    t = 0
    flip = -1
    flip_cost = np.inf
    inner = 0.0
    xt = 0.0
    for k in range(eu.size):
        if x[k] <= EPS:
            continue
        a, b = H[eu[k]], H[ev[k]]
        if a and b:
            inner += x[k]
        elif a != b:
            if x[k] > 0.5:
                teeth_out[t] = k
                t += 1
                val += 1.0 - x[k]
                xt += x[k]
            else:
                val += x[k]
            d = abs(2.0 * x[k] - 1.0)  # what moving it in or out of T costs
            if d < flip_cost:
                flip_cost, flip = d, k
    if t % 2 == 0:
        if flip < 0:
            return np.inf, 0, inner, xt
        val += flip_cost
        pos = -1
        for q in range(t):
            if teeth_out[q] == flip:
                pos = q
        if pos >= 0:  # out of T
            teeth_out[pos] = teeth_out[t - 1]
            t -= 1
            xt -= x[flip]
        else:
            teeth_out[t] = flip
            t += 1
            xt += x[flip]
    teeth_out[t:] = -1
    return val, t, inner, xt


@njit(cache=True)
def _add_blossom(N, eu, ev, x, H, nh, tb, out, teeth, rhs, k):
    """Row k of (out, teeth, rhs) := the blossom of handle H (|H| = nh) with the teeth of
    `_best_teeth`, if it is violated; returns the rows used."""
    val, t, inner, xt = _best_teeth(N, eu, ev, x, H, tb)
    if val < 1.0 - 1e-6 and 1 <= t <= teeth.shape[1]:
        r = nh + (t - 1) // 2
        if inner + xt > r + 1e-6:
            out[k] = H
            teeth[k, :t] = tb[:t]
            rhs[k] = r
            return k + 1
    return k


@njit(cache=True)
def _blossoms(N, eu, ev, x, max_cuts, lo_thr=EPS):
    """Violated blossoms x(E(H)) + x(T) <= |H| + (|T| - 1) / 2 (valid for any odd T in
    delta(H)): handles are the components of the fractional edges, each also with the outer
    nodes two of its x = 1 edges reach; teeth by `_best_teeth`. Returns membership rows
    (k, N), the teeth as edge indices (k, MAX_TEETH) (-1 padded) and the right-hand sides."""
    lab, c = _components(N, eu, ev, x, lo_thr, 1.0 - EPS)
    size = np.zeros(c, dtype=np.int64)
    for v in range(N):
        size[lab[v]] += 1
    out = np.zeros((max_cuts, N), dtype=np.bool_)
    teeth = -np.ones((max_cuts, MAX_TEETH), dtype=np.int64)
    rhs = np.empty(max_cuts)
    k = 0
    hits = np.zeros(N, dtype=np.int64)
    tb = np.empty(2 * N, dtype=np.int64)  # edges above 1/2: at most 1.5 N
    for h in range(c):
        if size[h] < 2 or k >= max_cuts:
            continue
        H = lab == h
        for grow in range(2):
            if grow:
                for v in range(N):
                    hits[v] = 0
                for e in range(eu.size):
                    if x[e] >= 1.0 - EPS:
                        a, b = eu[e], ev[e]
                        if H[a] and not H[b]:
                            hits[b] += 1
                        elif H[b] and not H[a]:
                            hits[a] += 1
                more = False
                for v in range(N):
                    if hits[v] >= 2:
                        H[v] = True
                        more = True
                if not more:
                    break
            nh = 0
            for v in range(N):
                if H[v]:
                    nh += 1
            if nh > N - 2 or k >= max_cuts:
                break
            k = _add_blossom(N, eu, ev, x, H, nh, tb, out, teeth, rhs, k)
    return out[:k], teeth[:k], rhs[:k]


@njit(cache=True)
def _max_flow_cut(N, start, nbr, cap, rev, s, t, flow, level, it, queue, side):
    """Dinic's max flow s -> t on the symmetric arc lists (``cap`` per arc, ``rev`` its
    reverse); fills ``side`` with the nodes reachable from s in the residual graph. ``flow``
    is scratch (arcs,)."""
    for q in range(flow.size):
        flow[q] = 0.0
    total = 0.0
    while True:
        for v in range(N):
            level[v] = -1
        level[s] = 0
        qh, qt = 0, 1
        queue[0] = s
        while qh < qt:
            u = queue[qh]
            qh += 1
            for q in range(start[u], start[u + 1]):
                w = nbr[q]
                if level[w] < 0 and cap[q] - flow[q] > 1e-12:
                    level[w] = level[u] + 1
                    queue[qt] = w
                    qt += 1
        if level[t] < 0:
            break
        for v in range(N):
            it[v] = start[v]
        while True:  # blocking flow by repeated DFS (iterative)
            # find a path s -> t in the level graph
            path_len = 0
            u = s
            stack_u = queue  # reuse as the path's arcs
            found = False
            while True:
                if u == t:
                    found = True
                    break
                advanced = False
                while it[u] < start[u + 1]:
                    q = it[u]
                    w = nbr[q]
                    if level[w] == level[u] + 1 and cap[q] - flow[q] > 1e-12:
                        stack_u[path_len] = q
                        path_len += 1
                        u = w
                        advanced = True
                        break
                    it[u] += 1
                if not advanced:
                    if u == s:
                        break
                    level[u] = -1  # dead end
                    path_len -= 1
                    q = stack_u[path_len]
                    u = nbr[rev[q]]
                    it[u] += 1
            if not found:
                break
            push = np.inf
            for k in range(path_len):
                q = stack_u[k]
                push = min(push, cap[q] - flow[q])
            for k in range(path_len):
                q = stack_u[k]
                flow[q] += push
                flow[rev[q]] -= push
            total += push
    for v in range(N):
        side[v] = level[v] >= 0
    return total


@njit(cache=True)
def _exact_blossoms(N, eu, ev, x, max_cuts):
    """Blossoms from the cuts of a Gomory–Hu tree (Gusfield) under the weights
    min(x, 1 - x) (Letchford, Reinelt and Theis: a most violated blossom is among them),
    teeth by `_best_teeth`. Same returns as `_blossoms`."""
    start, nbr, w, rev = _adjacency(N, eu, ev, x)
    cap = np.minimum(w, 1.0 - w)
    A = nbr.size
    parent = np.zeros(N, dtype=np.int64)
    flow = np.empty(A)
    level = np.empty(N, dtype=np.int64)
    it = np.empty(N, dtype=np.int64)
    queue = np.empty(max(N, A) + 1, dtype=np.int64)
    side = np.zeros(N, dtype=np.bool_)
    out = np.zeros((max_cuts, N), dtype=np.bool_)
    teeth = -np.ones((max_cuts, MAX_TEETH), dtype=np.int64)
    rhs = np.empty(max_cuts)
    tb = np.empty(2 * N, dtype=np.int64)  # edges above 1/2: at most 1.5 N
    k = 0
    for s in range(1, N):
        t = parent[s]
        val = _max_flow_cut(N, start, nbr, cap, rev, s, t, flow, level, it, queue, side)
        for i in range(s + 1, N):
            if side[i] and parent[i] == t:
                parent[i] = s
        if val >= 1.0 - 1e-6 or k >= max_cuts:
            continue
        nh = 0
        for v in range(N):
            if side[v]:
                nh += 1
        if nh < 3 or nh > N - 3:
            continue
        k = _add_blossom(N, eu, ev, x, side, nh, tb, out, teeth, rhs, k)
    return out[:k], teeth[:k], rhs[:k]


@njit(cache=True)
def _single_linkage(C, n, N):
    """The single-linkage merge tree of the nodes under the edge costs: Prim's minimum
    spanning tree of the real nodes, its edges merged cheapest first, the dummy node (if
    N > n) last. Returns parent (2N-1,) (leaves 0..N-1, merges N..2N-2 in merge order, so a
    parent's index is above its children's; -1 at the root), size (2N-1,), height (2N-1,)
    (the cost of the merge, 0 at the leaves, inf for the dummy's) and the spanning tree's
    edges (n-1, 2)."""
    in_tree = np.zeros(n, dtype=np.bool_)
    dist = np.full(n, np.inf)
    src = -np.ones(n, dtype=np.int64)
    dist[0] = 0.0
    tu = np.empty(max(n - 1, 0), dtype=np.int64)
    tv = np.empty(max(n - 1, 0), dtype=np.int64)
    tw = np.empty(max(n - 1, 0))
    k = 0
    for _ in range(n):
        b = -1
        bd = np.inf
        for v in range(n):
            if not in_tree[v] and (b < 0 or dist[v] < bd):
                bd, b = dist[v], v
        in_tree[b] = True
        if src[b] >= 0:
            tu[k], tv[k], tw[k] = src[b], b, bd
            k += 1
        for v in range(n):
            if not in_tree[v]:
                c = min(C[b, v], C[v, b])
                if c < dist[v]:
                    dist[v], src[v] = c, b
    parent = -np.ones(2 * N - 1, dtype=np.int64)
    size = np.ones(2 * N - 1, dtype=np.int64)
    height = np.zeros(2 * N - 1)
    uf = np.arange(2 * N - 1)
    nxt = N
    pairs = [(tu[q], tv[q], tw[q]) for q in np.argsort(tw)]
    if N > n:
        pairs.append((0, n, np.inf))
    for u, v, h in pairs:
        a, b = _find(uf, u), _find(uf, v)
        parent[a] = parent[b] = nxt
        uf[a] = uf[b] = nxt
        size[nxt] = size[a] + size[b]
        height[nxt] = h
        nxt += 1
    return parent, size, height, np.column_stack((tu, tv))


@njit(cache=True)
def _subtree_inner(N, parent, eu, ev, x):
    """x(E(S)) for every set S of the merge tree (2N-1,): each support edge counted at the
    lowest set holding both ends, then summed up the tree."""
    T = parent.size
    depth = np.zeros(T, dtype=np.int64)
    for v in range(T - 2, -1, -1):
        depth[v] = depth[parent[v]] + 1
    inner = np.zeros(T)
    for k in range(eu.size):
        if x[k] <= EPS:
            continue
        a, b = eu[k], ev[k]
        while a != b:
            if depth[a] >= depth[b]:
                a = parent[a]
            else:
                b = parent[b]
        inner[a] += x[k]
    for v in range(T - 1):
        inner[parent[v]] += inner[v]
    return inner


@njit(cache=True)
def _tight_partition(N, parent, size, height, inner, max_size, max_height):
    """Labels (N,) of the partition into the largest tight sets (x(delta(S)) = 2) of the
    merge tree with at most ``max_size`` nodes merged at most at ``max_height`` (single
    nodes where none), and their number."""
    T = parent.size
    top = -np.ones(T, dtype=np.int64)
    for v in range(T - 1, -1, -1):  # parents first
        if parent[v] >= 0 and top[parent[v]] >= 0:
            top[v] = top[parent[v]]
        elif (size[v] <= max_size and height[v] <= max_height
              and 2.0 * size[v] - 2.0 * inner[v] <= 2.0 + 1e-6):  # fmt: skip
            top[v] = v
    roots = np.where(top[:N] >= 0, top[:N], np.arange(N))
    return _dense_labels(roots, T)


@njit(cache=True)
def _entries(sets, set_row, first_row, a, b, N):
    """Sparse coefficients of edges (a[q], b[q]) in the rows sum_S x(E(S)) <= r whose
    node sets are ``sets`` (M, N), set m in row ``first_row + set_row[m]`` (non-decreasing):
    per edge, the two degree rows (when ``N`` > 0) and every cut row holding both ends, with
    the number of its sets that do. Returns CSR-like (starts (q+1,), rows, values)."""
    q = a.size
    M, V = sets.shape
    # the sets of each node, in increasing order (CSR): an edge looks at its first end's only
    cnt = np.zeros(V + 1, dtype=np.int64)
    for m in range(M):
        for v in range(V):
            if sets[m, v]:
                cnt[v + 1] += 1
    node_start = np.cumsum(cnt)
    node_sets = np.empty(node_start[-1], dtype=np.int64)
    fill = node_start[:-1].copy()
    for m in range(M):
        for v in range(V):
            if sets[m, v]:
                node_sets[fill[v]] = m
                fill[v] += 1
    cap = q * 2 + 16
    rows = np.empty(cap, dtype=np.int32)
    vals = np.empty(cap)
    starts = np.empty(q + 1, dtype=np.int32)
    k = 0
    for e in range(q):
        starts[e] = k
        if k + 2 + M > cap:
            cap = 2 * (k + 2 + M)
            r2 = np.empty(cap, dtype=np.int32)
            v2 = np.empty(cap)
            r2[:k] = rows[:k]
            v2[:k] = vals[:k]
            rows, vals = r2, v2
        if N > 0:
            rows[k], vals[k] = a[e], 1.0
            rows[k + 1], vals[k + 1] = b[e], 1.0
            k += 2
        last = -1
        for p in range(node_start[a[e]], node_start[a[e] + 1]):
            m = node_sets[p]
            if sets[m, b[e]]:
                r = first_row + set_row[m]
                if r == last:
                    vals[k - 1] += 1.0
                else:
                    rows[k], vals[k] = r, 1.0
                    k += 1
                    last = r
    starts[q] = k
    return starts, rows[:k].copy(), vals[:k].copy()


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


@njit(cache=True)
def _price(C, n, N, F, has_f, s, e, y, sets, set_z, zr, inlp, limit, rc_out):
    """The Lagrangian bound over all edges and the ``limit`` most negative reduced costs of
    edges not in the LP (``inlp``).

    sets (M, N) bool: the node sets of the cut rows, set_z (M,) <= 0 the dual of each set's
    row, zr = sum of z_k rhs_k. Fills rc_out (N, N) (upper triangle) unless it is (1, 1).
    Returns (L, edges (m, 2), reduced costs (m,))."""
    # the cut duals' share of each edge, one row at a time (O(N) memory, not N x N):
    # members of every set with a nonzero dual, and the sets of every node
    M = sets.shape[0]
    cnt = np.zeros(N + 1, dtype=np.int64)
    msize = np.zeros(M + 1, dtype=np.int64)
    for k in range(M):
        if set_z[k] != 0.0:
            for v in range(N):
                if sets[k, v]:
                    cnt[v + 1] += 1
                    msize[k + 1] += 1
    node_start = np.cumsum(cnt)
    mstart = np.cumsum(msize)
    node_sets = np.empty(node_start[-1], dtype=np.int64)
    members = np.empty(mstart[-1], dtype=np.int64)
    fill = node_start[:-1].copy()
    mfill = mstart[:-1].copy()
    for k in range(M):
        if set_z[k] != 0.0:
            for v in range(N):
                if sets[k, v]:
                    node_sets[fill[v]] = k
                    fill[v] += 1
                    members[mfill[k]] = v
                    mfill[k] += 1
    Zrow = np.zeros(N)
    L = 2.0 * y.sum() + zr
    full = rc_out.shape[0] == N
    cand_u = np.empty(limit, dtype=np.int64)
    cand_v = np.empty(limit, dtype=np.int64)
    cand_r = np.empty(limit)
    m = 0
    worst = 0  # index of the largest reduced cost among the kept ones
    for a in range(N):
        for q in range(node_start[a], node_start[a + 1]):
            k = node_sets[q]
            for r in range(mstart[k], mstart[k + 1]):
                Zrow[members[r]] += set_z[k]
        for b in range(a + 1, N):
            if b < n and has_f and F[a, b]:
                if full:
                    rc_out[a, b] = np.inf
                continue
            cab, lo, hi = _edge(C, n, s, e, a, b)
            rc = cab - y[a] - y[b] - Zrow[b]
            if full:
                rc_out[a, b] = rc if hi > 0.0 else np.inf
            L += rc * lo if rc >= 0.0 else rc * hi
            if rc < -1e-9 * max(1.0, abs(cab)) and hi > 0.0 and not inlp[a, b] and limit > 0:
                if m < limit:
                    cand_u[m], cand_v[m], cand_r[m] = a, b, rc
                    if m == 0 or rc > cand_r[worst]:
                        worst = m
                    m += 1
                elif rc < cand_r[worst]:
                    cand_u[worst], cand_v[worst], cand_r[worst] = a, b, rc
                    worst = 0
                    for q in range(limit):
                        if cand_r[q] > cand_r[worst]:
                            worst = q
        for q in range(node_start[a], node_start[a + 1]):
            k = node_sets[q]
            for r in range(mstart[k], mstart[k + 1]):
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
        self.rhs = np.empty(0)
        self.age = np.empty(0, dtype=np.int64)
        N = self.N
        self.h.addRows(N, np.full(N, 2.0), np.full(N, 2.0), 0, np.zeros(N, dtype=np.int32),
                       np.empty(0, dtype=np.int32), np.empty(0))  # fmt: skip
        self.y = np.zeros(N)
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
        starts, rows, vals = _entries(self.sets, self.set_row, self.N, a, b, self.N)
        self.h.addCols(a.size, cost, lo, hi, rows.size, starts[:-1], rows, vals)
        self.inlp[a, b] = True
        self.eu = np.concatenate([self.eu, a])
        self.ev = np.concatenate([self.ev, b])
        return int(a.size)

    def add_cuts(self, cuts: list[tuple[list[np.ndarray], float]]) -> None:
        """Rows sum_S x(E(S)) <= rhs; each cut is (membership rows (N,) bool, rhs)."""
        if not cuts:
            return
        R0 = self.rhs.size
        sets = np.array([S for S_list, _r in cuts for S in S_list])
        owner = np.repeat(np.arange(len(cuts)), [len(S_list) for S_list, _r in cuts])
        # the new rows' entries, column by column, then transposed to rows
        starts, rows, vals = _entries(sets, owner, 0, self.eu, self.ev, 0)
        cols = np.repeat(np.arange(self.eu.size, dtype=np.int32), np.diff(starts))
        order = np.lexsort((cols, rows))
        rows, cols, vals = rows[order], cols[order], vals[order]
        rstart = np.searchsorted(rows, np.arange(len(cuts))).astype(np.int32)
        rhs = np.array([r for _S, r in cuts], dtype=float)
        self.h.addRows(len(cuts), np.full(len(cuts), -np.inf), rhs, cols.size, rstart, cols,
                       vals)  # fmt: skip
        self.sets = np.vstack([self.sets, sets])
        self.set_row = np.concatenate([self.set_row, R0 + owner])
        self.rhs = np.concatenate([self.rhs, rhs])
        self.age = np.concatenate([self.age, np.zeros(len(cuts), dtype=np.int64)])

    def purge(self, rounds: int = 2) -> None:
        """Delete the cut rows slack in the last ``rounds`` solves (the LP stays small; a cut
        needed again is found again)."""
        if self.rhs.size == 0:
            return
        act = np.asarray(self.h.getSolution().row_value)[self.N :]
        slack = self.rhs[: act.size] - act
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
        self.set_row = new_index[self.set_row[ks]]
        self.rhs = self.rhs[keep]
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
        sol = self.h.getSolution()
        self.x = np.asarray(sol.col_value)
        dual = np.asarray(sol.row_dual)
        self.y = dual[: self.N].copy()
        self.z = np.minimum(dual[self.N :], 0.0)  # the sign a <= row's dual can take
        return True

    def price(self, limit: int, rc_out: np.ndarray | None = None):
        """(L, edges to add, their reduced costs) for the last solve's duals."""
        z = np.zeros(self.rhs.size)  # rows added since the last solve: 0 is a valid dual
        z[: self.z.size] = self.z
        set_z = z[self.set_row] if self.set_row.size else np.empty(0)
        out = np.zeros((1, 1)) if rc_out is None else rc_out
        return _price(self.C, self.n, self.N, self.F, self.has_f, self.s, self.e, self.y,
                      self.sets, set_z, float(z @ self.rhs), self.inlp, limit, out)  # fmt: skip


def _set_of(N: int, nodes) -> np.ndarray:
    S = np.zeros(N, dtype=np.bool_)
    S[nodes] = True
    if S.sum() > N // 2:  # the smaller side: fewer LP entries, the same cut
        S = ~S
    return S


def _unique_rows(S: np.ndarray) -> np.ndarray:
    """Indices of the first of each distinct row of the boolean matrix S, in order."""
    packed = np.ascontiguousarray(np.packbits(S, axis=1))  # rows as bytes: a cheap unique
    _, first = np.unique(packed.view(f"V{packed.shape[1]}").ravel(), return_index=True)
    return np.sort(first)


def _subtour_cuts(lp: _Model, tour: np.ndarray) -> list:
    """Violated subtour rows: the support's components, the tour's intervals, the
    Stoer–Wagner phase cuts (each set on its smaller side, each once)."""
    N = lp.N
    lab, c = _components(N, lp.eu, lp.ev, lp.x, EPS, 2.0)
    sets = [_set_of(N, lab == k) for k in range(c)] if c > 1 else []
    start, nbr, w, _rev = _adjacency(N, lp.eu, lp.ev, lp.x)
    for i, L in _segment_cuts(N, start, nbr, w, tour, max(10, N // 10)):
        sets.append(_set_of(N, tour[(i + np.arange(L)) % N]))
    mc, _vals = _min_cuts(N, lp.eu, lp.ev, lp.x, max(10, N // 10), MIN_CUT_NODES)
    sets += [_set_of(N, np.flatnonzero(S)) for S in mc]
    if not sets:
        return []
    S = np.array(sets)
    return [([row], float(row.sum()) - 1.0) for row in S[_unique_rows(S)]]


def _blossom_search(N: int, eu, ev, x) -> tuple:
    """The violated blossoms of the graph (N nodes, edges (eu, ev) at x) from `_blossoms` at
    each of `THRESHOLDS` and from `_exact_blossoms`, stacked: handles (k, N), teeth (k,
    MAX_TEETH), right-hand sides (k,)."""
    found = [_blossoms(N, eu, ev, x, max(10, N // 10), thr) for thr in THRESHOLDS]
    found.append(_exact_blossoms(N, eu, ev, x, max(10, N // 10)))
    return tuple(np.concatenate([f[i] for f in found]) for i in range(3))


def _blossom_cuts(lp: _Model) -> list:
    """Violated blossom rows: handle H and one two-node set per tooth (`_blossom_search`)."""
    H, teeth, rhs = _blossom_search(lp.N, lp.eu, lp.ev, lp.x)
    if H.shape[0]:  # a handle found at two thresholds once
        keep = _unique_rows(H)
        H, teeth, rhs = H[keep], teeth[keep], rhs[keep]
    cuts = []
    for q in range(H.shape[0]):
        S_list = [H[q]]
        for t in teeth[q]:
            if t < 0:
                break
            T = np.zeros(lp.N, dtype=np.bool_)
            T[[lp.eu[t], lp.ev[t]]] = True
            S_list.append(T)
        cuts.append((S_list, float(rhs[q])))
    return cuts


@njit(cache=True)
def _comb_violations(M, su, sv, sx, Hs, teeth):
    """The violation of each blossom (handle Hs[q], teeth edges teeth[q], -1 padded) of the
    shrunk graph; -inf where two teeth meet (the expanded teeth would overlap)."""
    K = Hs.shape[0]
    viol = np.full(K, -np.inf)
    mark = np.zeros(M, dtype=np.int64)
    for q in range(K):
        ok = True
        k = 0
        tx = 0.0
        for t in range(teeth.shape[1]):
            e = teeth[q, t]
            if e < 0:
                break
            for w in (su[e], sv[e]):
                if mark[w] == q + 1:
                    ok = False
                mark[w] = q + 1
            tx += sx[e]
            k += 1
        if not ok:
            continue
        inner = 0.0
        nh = 0
        for g in range(M):
            nh += Hs[q, g]
        for e in range(su.size):
            if Hs[q, su[e]] and Hs[q, sv[e]]:
                inner += sx[e]
        viol[q] = inner + tx - nh - (k - 1) / 2
    return viol


COMB_LEVELS = 0.5 ** np.arange(1, 9)  # comb search levels, see `_comb_cuts`


def _comb_cuts(lp: _Model, tree: tuple, wide: bool = False) -> list:
    """Violated combs x(E(H)) + sum_i x(E(T_i)) <= |H| + sum_i (|T_i| - 1) - (k + 1) / 2
    whose teeth are unions of tight sets: at each level of `COMB_LEVELS` (f: all but the
    dearest share f of the single-linkage merges, about f N clusters), the graph with the
    largest tight sets of the tree merged below that level shrunk (on fl1400 these are its
    grids of holes), the blossoms of the shrunk graph (`_blossoms`, `_exact_blossoms`) with
    disjoint teeth, expanded. Shrinking a tight set S keeps x(E(S)) = |S| - 1, so a
    blossom's violation there is the comb's. The most violated max(10, N / 10), each once."""
    N = lp.N
    parent, size, height, _mst = tree
    inner = _subtree_inner(N, parent, lp.eu, lp.ev, lp.x)
    merges = np.sort(height[N:])
    # wide: the heights between the usual ones (those found nothing), and size caps
    shares = 0.5 ** (np.arange(3, 17, 2) / 2) if wide else COMB_LEVELS
    levels = [(N // 2, merges[int((1.0 - f) * (merges.size - 1))]) for f in shares]
    if wide:
        levels += [(int(f * N), np.inf) for f in 0.5 ** (np.arange(2, 17) / 2)]
    seen_parts: set = set()
    seen: set = set()
    found: list = []
    for max_size, max_height in levels:
        lab, M = _tight_partition(N, parent, size, height, inner, max_size, max_height)
        if M < 6 or M == N or (key := lab.tobytes()) in seen_parts:
            continue
        seen_parts.add(key)
        a, b = lab[lp.eu], lab[lp.ev]
        keep = (a != b) & (lp.x > EPS)
        lo, hi = np.minimum(a, b)[keep], np.maximum(a, b)[keep]
        pair, inv = np.unique(lo * M + hi, return_inverse=True)
        su, sv = pair // M, pair % M
        sx = np.bincount(inv, weights=lp.x[keep], minlength=pair.size).astype(np.float64)
        first = np.full(M, N)  # a tooth's key: its first node and its size
        np.minimum.at(first, lab, np.arange(N))
        count = np.bincount(lab, minlength=M)
        Hs, teeth, _rhs = _blossom_search(M, su, sv, sx)
        viol = _comb_violations(M, su, sv, sx, Hs, teeth)
        for q in np.flatnonzero(viol > 1e-6):
            tq = teeth[q][teeth[q] >= 0]
            H = Hs[q][lab]
            u, v = su[tq], sv[tq]
            pairs = zip(np.minimum(first[u], first[v]).tolist(), (count[u] + count[v]).tolist(),
                        strict=True)  # fmt: skip
            if (key := (np.packbits(H).tobytes(), tuple(sorted(pairs)))) not in seen:
                seen.add(key)
                found.append((viol[q], lab, H, u, v))
    found.sort(key=lambda f: -f[0])
    cuts = []
    for _viol, lab, H, tu, tv in found[: max(10, N // 10)]:
        sets = [H] + [(lab == u) | (lab == v) for u, v in zip(tu, tv, strict=True)]
        k = tu.size
        cuts.append((sets, sum(float(S.sum()) for S in sets) - k - (k + 1) / 2))
    return cuts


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
        [s]; the bound of the last dual solution is returned when it runs out.
    **options :
        Of `solve_lp`: ``blossoms`` (rows beyond the subtour LP, default True), ``branch``
        (default True), ``neighbours`` (each node's cheapest edges the LP starts from, 8),
        ``max_rounds`` (a cap on the LP solves, for results that do not depend on the clock).
    """
    return solve_lp(problem, tour, upper, time_limit, **options)[0]


def solve_lp(
    problem: Problem,
    tour: np.ndarray | None = None,
    upper: float | None = None,
    time_limit: float = 2.0,
    blossoms: bool = True,
    branch: bool = True,
    neighbours: int = 8,
    branch_nodes: int = BRANCH_NODES,
    lp_share: float = 0.5,
    max_rounds: int | None = None,
) -> tuple[float, np.ndarray | None]:
    """`lp_bound` and, when branch and bound (up to ``branch_nodes`` nodes) finished, the
    optimal closed tour (N,) it found (else None). ``max_rounds`` caps the cutting-plane
    rounds (LP solves) whatever the clock says: with ``time_limit=inf`` the bound is then
    the same on any machine."""
    t0 = time.perf_counter()
    n, N = problem.n, problem.N
    C, _, F, has_f, big = problem.arrays()
    if N > MAX_NODES or N < 4:
        return -np.inf, None
    lp = _Model(problem)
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
    best = -np.inf
    k = neighbours
    bb = branch and upper is not None and N <= branch_nodes
    # where branch and bound follows, the cutting planes stop at half the time at the latest
    lp_limit = lp_share * time_limit if bb else time_limit
    rounds = 0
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
        # every dual solution gives a valid bound: the LP need not be optimal over all edges
        L, add, _rc = lp.price(4 * N)
        best = max(best, L)
        if time.perf_counter() - t0 > lp_limit:
            break
        lp.purge()
        cuts = _subtour_cuts(lp, tour)
        if blossoms:
            cuts += _blossom_cuts(lp) + _comb_cuts(lp, tree)
            if not cuts:  # before giving up: other levels, and tight sets up to sizes
                cuts = _comb_cuts(lp, tree, wide=True)
        added = lp.add_edges(add) if add.shape[0] else 0
        if cuts:
            lp.add_cuts(cuts)
        elif added == 0:  # optimal over every edge, no cut found
            break
    left = time_limit - (time.perf_counter() - t0)
    found = None
    if bb and np.isfinite(best) and left > 0.1:
        rc = np.full((N, N), np.inf)
        L, _add, _rc = lp.price(0, rc)
        bb_bound, found = _branch_and_bound(lp, L, rc, upper, left)
        best = max(best, L, bb_bound)
    return best - 1e-9 * abs(best), found
