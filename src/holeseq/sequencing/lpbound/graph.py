"""Support-graph kernels of the LP bound: components, adjacency, minimum cuts (Stoer–Wagner
on the shrunk graph, segment cuts along a tour, max flow), single-linkage trees."""

from __future__ import annotations

import numpy as np
from numba import njit

from holeseq.sequencing.lpbound.knobs import EPS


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
    violated interval starting at each position (up to N / 2 long), the worst ``max_cuts``
    of them.

    The inner weights x(E(S)) of all intervals by a recurrence over their first position,
    from the last down: the interval of length L at position i holds the one of length
    L - 1 at i + 1 and the edges from i's node into it, a prefix sum over their offsets
    along the tour. O(N^2 / 2) additions in all, where growing each interval node by node
    and testing every neighbour took O(N^2 deg / 2) (1501 nodes: 3-4 against 13-25 ms a
    round)."""
    half = N // 2
    pos = np.empty(N, dtype=np.int64)
    for p in range(N):
        pos[tour[p]] = p
    row = np.zeros(half + 1)  # row[L]: x(E) of the interval of length L at position i
    delta = np.zeros(half + 1)  # x from i's node to the node d positions on
    best_len = np.zeros(N, dtype=np.int64)
    best_val = np.full(N, np.inf)
    # positions past N - 1 (the intervals that wrap) first; row[L] at i needs rows i .. i + L - 1
    for i in range(N + half - 2, -1, -1):
        v = tour[i % N]
        for a in range(start[v], start[v + 1]):
            d = (pos[nbr[a]] - i) % N
            if d < half:
                delta[d] += w[a]
        c = 0.0
        prev = 0.0  # row[L - 1] at i + 1
        bv = np.inf
        bl = 0
        for L in range(1, half + 1):
            c += delta[L - 1]  # x from i's node to positions i + 1 .. i + L - 1
            delta[L - 1] = 0.0
            cur = row[L]
            row[L] = prev + c
            prev = cur
            cut = 2.0 * L - 2.0 * row[L]
            if L >= 2 and cut < bv:
                bv = cut
                bl = L
        if i < N:
            best_val[i] = bv
            best_len[i] = bl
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
def _max_flow_cut(start, nbr, cap, rev, s, t, nodes, flow, level, it, queue, side):
    """Dinic's max flow s -> t on the symmetric arc lists (``cap`` per arc, ``rev`` its
    reverse) within ``nodes``, the component of s and t under the arcs with capacity (no
    other arc is ever used, so the work is the component's, not the graph's); fills
    ``side[nodes]`` with whether each is reachable from s in the residual graph. ``flow``
    (arcs,) is zero outside the component's arcs (scratch within). A phase's search stops
    labelling levels once t has one: a node it would reach later lies at t's level or beyond,
    where no shortest path to t passes, so the augmenting paths, the flow and the final side
    (the last search, which does not reach t, labels all it reaches) are what a full search
    gives; 2.5 times faster on the blossom search late in the bundled panel's bound."""
    for v in nodes:
        for q in range(start[v], start[v + 1]):
            flow[q] = 0.0
    total = 0.0
    while True:
        for v in nodes:
            level[v] = -1
        level[s] = 0
        qh, qt = 0, 1
        queue[0] = s
        while qh < qt and level[t] < 0:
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
        for v in nodes:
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
    for v in nodes:
        side[v] = level[v] >= 0
    return total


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
