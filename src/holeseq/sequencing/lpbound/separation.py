"""Separation of violated inequalities from an LP solution: subtour cuts, blossoms (exact and
heuristic), combs on single-linkage trees."""

from __future__ import annotations

import numpy as np
from numba import njit

from holeseq.sequencing.lpbound.graph import (
    _adjacency,
    _components,
    _max_flow_cut,
    _min_cuts,
    _segment_cuts,
    _subtree_inner,
    _tight_partition,
)
from holeseq.sequencing.lpbound.knobs import COMB_LEVELS, EPS, MAX_TEETH, MIN_CUT_NODES, THRESHOLDS
from holeseq.sequencing.lpbound.model import _Model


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
def _exact_blossoms(N, eu, ev, x, max_cuts):
    """Blossoms from the cuts of a Gomory–Hu tree (Gusfield) under the weights
    min(x, 1 - x) (Letchford, Reinelt and Theis: a most violated blossom is among them),
    teeth by `_best_teeth`. Same returns as `_blossoms`. The weights vanish on integral
    edges, so the tree is one per component of the fractional edges, joined by cuts of
    value 0 around each component: the components are handles, and each one's own tree is
    built on it alone (a few hundred fractional nodes of 1500, late in a cutting-plane run)."""
    start, nbr, w, rev = _adjacency(N, eu, ev, x)
    cap = np.minimum(w, 1.0 - w)
    A = nbr.size
    # the components under the arcs with capacity (what the flows can use), node by node
    lab, c = _components(N, eu, ev, x, 1e-12, 1.0 - 1e-12)
    members = np.argsort(lab, kind="mergesort")  # stable: each component in index order
    first = np.searchsorted(lab[members], np.arange(c + 1))
    flow = np.zeros(A)
    level = np.empty(N, dtype=np.int64)
    it = np.empty(N, dtype=np.int64)
    queue = np.empty(max(N, A) + 1, dtype=np.int64)
    side = np.zeros(N, dtype=np.bool_)
    H = np.zeros(N, dtype=np.bool_)
    out = np.zeros((max_cuts, N), dtype=np.bool_)
    teeth = -np.ones((max_cuts, MAX_TEETH), dtype=np.int64)
    rhs = np.empty(max_cuts)
    tb = np.empty(2 * N, dtype=np.int64)  # edges above 1/2: at most 1.5 N
    k = 0
    for comp in range(c):
        nodes = members[first[comp] : first[comp + 1]]
        size = nodes.size
        if size < 2:
            continue  # a node alone: its cuts are single nodes
        if 3 <= size <= N - 3 and k < max_cuts:  # the cut of value 0 around it
            H[nodes] = True
            k = _add_blossom(N, eu, ev, x, H, size, tb, out, teeth, rhs, k)
            H[nodes] = False
        parent = np.zeros(size, dtype=np.int64)  # Gusfield, in the component's indices
        for a in range(1, size):
            s, t = nodes[a], nodes[parent[a]]
            val = _max_flow_cut(start, nbr, cap, rev, s, t, nodes, flow, level, it, queue, side)
            for i in range(a + 1, size):
                if side[nodes[i]] and parent[i] == parent[a]:
                    parent[i] = a
            if val >= 1.0 - 1e-6 or k >= max_cuts:
                continue
            nh = 0
            for v in nodes:
                if side[v]:
                    nh += 1
            if nh < 3 or nh > N - 3:
                continue
            for v in nodes:
                H[v] = side[v]
            k = _add_blossom(N, eu, ev, x, H, nh, tb, out, teeth, rhs, k)
            H[nodes] = False
    return out[:k], teeth[:k], rhs[:k]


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
    # on the edges with x above 1e-12 alone (no search looks at the others: `_blossoms` and
    # `_best_teeth` skip x <= EPS, `_exact_blossoms` takes x > 1e-12), the same edges in the
    # same order, so the same cuts: a fifth of the LP's columns late in a run, 3.6 -> 1.9 ms
    # at 1502 nodes; the teeth mapped back to the columns' indices
    sup = np.flatnonzero(x > 1e-12)
    eu, ev, x = eu[sup], ev[sup], x[sup]
    found = [_blossoms(N, eu, ev, x, max(10, N // 10), thr) for thr in THRESHOLDS]
    found.append(_exact_blossoms(N, eu, ev, x, max(10, N // 10)))
    H, teeth, rhs = (np.concatenate([f[i] for f in found]) for i in range(3))
    return H, np.where(teeth >= 0, sup[np.maximum(teeth, 0)], -1), rhs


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
        T = (lab == tu[:, None]) | (lab == tv[:, None])  # the teeth (k, N) in one pass
        k = tu.size
        cuts.append(([H, *T], float(H.sum()) + float(T.sum()) - k - (k + 1) / 2))
    return cuts
