"""The problem every sequencer solves, and the compiled local-search kernels they share.

An open path (the machine does not return), fixed first / last holes and forbidden pairs are
all mapped onto one closed symmetric tour problem: a dummy node ``d = n`` joins the path's two
ends. Its edge costs are ``dcost[j]``: 0 for a free end, ``-BIG`` for a fixed start or end (a
tour that does not use that edge pays ``BIG`` more, so no improving move drops it). A forbidden
pair costs ``BIG`` extra. ``BIG`` dwarfs any real difference, and cancels exactly in the moves
that keep those edges.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numba import njit, prange

from holeseq.sequencing.clusters import OrderedClusters

__all__ = ["CostRefiner", "Problem"]


class CostRefiner(Protocol):
    """Costs known only as lower bounds until asked (a cost oracle, as OR-Tools' transit
    callback): the LP bound asks for the pairs it uses or prices in, and so needs the true
    cost only where it matters.

    ``exact`` (n, n) bool marks the pairs whose cost is final; a call returns the final
    costs of the pairs ``a[m], b[m]`` (never below the costs they replace) and marks them."""

    exact: np.ndarray

    def __call__(self, a: np.ndarray, b: np.ndarray) -> np.ndarray: ...


@dataclass
class Problem:
    """A sequencing problem on a dense cost matrix.

    Attributes
    ----------
    C : ndarray, shape (n, n)
        Costs [s]; symmetric.
    closed : bool
        A tour (TSPLIB) rather than an open path.
    start, end : int or None
        Fixed first / last hole of an open path.
    forbidden : ndarray of bool, shape (n, n), or None
        Pairs that must never follow each other.
    poses : ndarray, shape (n, 5), or None
        For zig-zag (rows by position).
    distance : ndarray, shape (n, n), or None
        Eq. (5.2) distances, for the industry's nearest neighbour.
    clusters : OrderedClusters or None
        Groups visited one after another; ``C`` then holds their penalties and
        ``forbidden`` the pairs of non-consecutive groups (`holeseq.sequencing.clusters`):
        costs and bounds of this problem exceed the unpenalised ones by ``offset``.
    """

    C: np.ndarray
    closed: bool = False
    start: int | None = None
    end: int | None = None
    forbidden: np.ndarray | None = None
    poses: np.ndarray | None = None
    distance: np.ndarray | None = None
    clusters: OrderedClusters | None = None
    _arrays: tuple | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def n(self) -> int:
        return self.C.shape[0]

    @property
    def N(self) -> int:
        """Nodes of the closed tour (with the dummy for an open path)."""
        return self.n if self.closed else self.n + 1

    @property
    def offset(self) -> float:
        """[s] of penalties every valid order pays (0 without clusters)."""
        return 0.0 if self.clusters is None else self.clusters.offset

    @property
    def big(self) -> float:
        finite = self.C[np.isfinite(self.C)]
        m = float(np.abs(finite).max()) if finite.size else 1.0
        return 1e3 * max(m, 1e-12) * max(self.n, 1) + 1.0

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool, float]:
        """What the kernels take: C, dcost (n,), F (n, n) uint8, has_forbidden, BIG.

        Built once (BIG scans the whole matrix); ``C`` is the problem's own array, so costs
        written into it later (exact times replacing estimates) are seen."""
        if self._arrays is None:
            self._arrays = self._build_arrays()
        return self._arrays

    def _build_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool, float]:
        big = self.big
        dcost = np.zeros(self.n)
        for s in (self.start, self.end):
            if s is not None:
                dcost[s] = -big
        if self.forbidden is not None:
            F = np.ascontiguousarray(self.forbidden, dtype=np.uint8)
            has = True
        else:
            F = np.zeros((1, 1), dtype=np.uint8)
            has = False
        return np.ascontiguousarray(self.C, dtype=np.float64), dcost, F, has, big

    def tour_to_order(self, tour: np.ndarray) -> np.ndarray:
        """The hole order of a closed tour over N nodes."""
        tour = np.asarray(tour, dtype=np.int64)
        if self.closed:
            first = 0 if self.start is None else self.start
            return np.roll(tour, -int(np.flatnonzero(tour == first)[0]))
        d = int(np.flatnonzero(tour == self.n)[0])
        order = np.concatenate([tour[d + 1 :], tour[:d]])
        if self.start is not None and order[0] != self.start:
            order = order[::-1]
        elif self.start is None and self.end is not None and order[-1] != self.end:
            order = order[::-1]
        elif self.start is None and self.end is None and self.clusters is not None:
            order = self.clusters.oriented(order)
        return order

    def order_to_tour(self, order) -> np.ndarray:
        order = np.asarray(order, dtype=np.int64)
        return order.copy() if self.closed else np.concatenate([order, [self.n]])

    def order_cost(self, order) -> float:
        """Cost of a hole order in float, from ``C`` (closing edge only for a tour)."""
        o = np.asarray(order, dtype=np.int64)
        c = float(self.C[o[:-1], o[1:]].sum()) if len(o) > 1 else 0.0
        if self.closed and len(o) > 1:
            c += float(self.C[o[-1], o[0]])
        return c

    def violations(self, order) -> list[str]:
        """What the order breaks: fixed ends, forbidden pairs."""
        o = np.asarray(order, dtype=np.int64)
        out = []
        if not self.closed:
            if self.start is not None and o[0] != self.start:
                out.append(f"does not start at hole {self.start}")
            if self.end is not None and o[-1] != self.end:
                out.append(f"does not end at hole {self.end}")
        if self.forbidden is not None and len(o) > 1:
            pairs = list(itertools.pairwise(o))
            if self.closed:
                pairs.append((o[-1], o[0]))
            bad = [(int(a), int(b)) for a, b in pairs if self.forbidden[a, b]]
            if bad:
                out.append(f"uses {len(bad)} forbidden pair(s), e.g. {bad[0]}")
        if self.clusters is not None and not self.clusters.in_order(o):
            out.append("does not visit the groups one after another, in their order")
        return out


@njit(cache=True, inline="always")
def cost(C, n, dcost, F, has_f, big, a, b):
    """Edge cost in the closed-tour form (dummy node ``n``)."""
    if a == n:
        return dcost[b]
    if b == n:
        return dcost[a]
    c = C[a, b]
    if has_f and F[a, b]:
        c += big
    return c


@njit(cache=True)
def tour_cost(C, n, dcost, F, has_f, big, tour):
    N = tour.shape[0]
    s = 0.0
    for k in range(N):
        s += cost(C, n, dcost, F, has_f, big, tour[k], tour[(k + 1) % N])
    return s


@njit(cache=True)
def _reverse(tour, pos, i, j):
    """Reverse tour[i..j] (i <= j) and keep ``pos`` in step."""
    while i < j:
        a, b = tour[i], tour[j]
        tour[i], tour[j] = b, a
        pos[b], pos[a] = i, j
        i += 1
        j -= 1


@njit(cache=True)
def two_opt_rows(C, n, dcost, F, has_f, big, tour, eps, i0, i1):
    """2-opt over all pairs of edges (first improvement), the thesis' Table 5.2 inner loop,
    for the first edges at tour positions i0..i1-1 (a full pass is 0..N-2; the caller
    checks the clock between slices). Returns the number of moves made."""
    N = tour.shape[0]
    pos = np.empty(N, dtype=np.int64)
    for k in range(N):
        pos[tour[k]] = k
    moves = 0
    for i in range(i0, min(i1, N - 1)):
        a, b = tour[i], tour[i + 1]
        cab = cost(C, n, dcost, F, has_f, big, a, b)
        for j in range(i + 2, N if i > 0 else N - 1):
            c, d = tour[j], tour[(j + 1) % N]
            delta = (
                cost(C, n, dcost, F, has_f, big, a, c)
                + cost(C, n, dcost, F, has_f, big, b, d)
                - cab
                - cost(C, n, dcost, F, has_f, big, c, d)
            )
            if delta < -eps:
                _reverse(tour, pos, i + 1, j)
                moves += 1
                b = tour[i + 1]
                cab = cost(C, n, dcost, F, has_f, big, a, b)
    return moves


@njit(cache=True, parallel=True)
def neighbour_lists(C, n, dcost, F, has_f, big, N, k):
    """The k cheapest partners of every node (the dummy's and its partners' included),
    cheapest first; O(N^2 k) by insertion into a sorted list of k (no full sort), rows in
    parallel."""
    k = min(k, N - 1)
    nb = np.empty((N, k), dtype=np.int64)
    for i in prange(N):
        bestc = np.empty(k)
        bestj = np.empty(k, dtype=np.int64)
        m = 0
        for j in range(N):
            if j == i:
                continue
            c = cost(C, n, dcost, F, has_f, big, i, j)
            if m < k:
                p = m
                m += 1
            elif c < bestc[k - 1]:
                p = k - 1
            else:
                continue
            while p > 0 and bestc[p - 1] > c:
                bestc[p] = bestc[p - 1]
                bestj[p] = bestj[p - 1]
                p -= 1
            bestc[p] = c
            bestj[p] = j
        for q in range(k):
            nb[i, q] = bestj[q]
    return nb


@njit(cache=True)
def _seg_reverse_closed(tour, pos, i, j):
    """Reverse the cyclic segment from position i to position j (inclusive)."""
    N = tour.shape[0]
    length = (j - i) % N + 1
    for s in range(length // 2):
        p = (i + s) % N
        q = (j - s) % N
        a, b = tour[p], tour[q]
        tour[p], tour[q] = b, a
        pos[b], pos[a] = p, q


@njit(cache=True)
def local_search(C, n, dcost, F, has_f, big, tour, nb, eps, max_moves):
    """2-opt and Or-opt (segments of 1-3 nodes, either orientation) over neighbour lists with
    don't-look bits, to a local optimum. Returns the number of moves."""
    N = tour.shape[0]
    pos = np.empty(N, dtype=np.int64)
    for k in range(N):
        pos[tour[k]] = k
    active = np.ones(N, dtype=np.bool_)
    queue = np.empty(N * 4 + 16, dtype=np.int64)
    qh, qt = 0, 0
    for k in range(N):
        queue[qt] = tour[k]
        qt += 1
    qn = queue.shape[0]
    moves = 0
    K = nb.shape[1]
    while qh != qt and moves < max_moves:
        a = queue[qh % qn]
        qh += 1
        active[a] = False
        improved = False
        for direction in (1, -1):
            pa = pos[a]
            b = tour[(pa + direction) % N]  # a's successor (or predecessor)
            cab = cost(C, n, dcost, F, has_f, big, a, b)
            for m in range(K):
                c = nb[a, m]
                cac = cost(C, n, dcost, F, has_f, big, a, c)
                if cac >= cab - eps:
                    break
                pc = pos[c]
                d = tour[(pc + direction) % N]
                if c == b or d == a:
                    continue
                # 2-opt: edges (a,b), (c,d) -> (a,c), (b,d)
                delta = (
                    cac
                    + cost(C, n, dcost, F, has_f, big, b, d)
                    - cab
                    - cost(C, n, dcost, F, has_f, big, c, d)
                )
                if delta < -eps:
                    if direction == 1:
                        _seg_reverse_closed(tour, pos, (pa + 1) % N, pc)
                    else:
                        _seg_reverse_closed(tour, pos, pc, (pa - 1) % N)
                    improved = True
                    for x in (a, b, c, d):
                        if not active[x]:
                            active[x] = True
                            queue[qt % qn] = x
                            qt += 1
                    break
            if improved:
                break
        if not improved:
            # Or-opt: move a segment starting at a (length L) between c and its successor
            pa = pos[a]
            for L in (1, 2, 3):
                if L >= N - 2:
                    break
                s0 = a
                s1 = tour[(pa + L - 1) % N]
                p = tour[(pa - 1) % N]
                nx = tour[(pa + L) % N]
                remove_gain = (
                    cost(C, n, dcost, F, has_f, big, p, s0)
                    + cost(C, n, dcost, F, has_f, big, s1, nx)
                    - cost(C, n, dcost, F, has_f, big, p, nx)
                )
                if remove_gain <= eps:
                    continue
                done = False
                for end_node in (s0, s1):
                    for m in range(K):
                        c = nb[end_node, m]
                        pc = pos[c]
                        # c must lie outside the segment and not be p (no-op)
                        off = (pc - pa) % N
                        if off < L:
                            continue
                        for side in (1, -1):
                            e = tour[(pc + side) % N]
                            offe = (pos[e] - pa) % N
                            if offe < L:
                                continue
                            # insert between c and e; the segment end nearest c is end_node
                            other = s1 if end_node == s0 else s0
                            add = (
                                cost(C, n, dcost, F, has_f, big, c, end_node)
                                + cost(C, n, dcost, F, has_f, big, other, e)
                                - cost(C, n, dcost, F, has_f, big, c, e)
                            )
                            if add < remove_gain - eps:
                                _or_move(tour, pos, pa, L, c, e, end_node == s0)
                                improved = True
                                for x in (p, nx, c, e, s0, s1):
                                    if not active[x]:
                                        active[x] = True
                                        queue[qt % qn] = x
                                        qt += 1
                                done = True
                                break
                        if done:
                            break
                    if done:
                        break
                if done:
                    break
        if improved:
            moves += 1
            if not active[a]:
                active[a] = True
                queue[qt % qn] = a
                qt += 1
        if qt - qh > qn - 8:  # queue full: rebuild from active flags
            qh, qt = 0, 0
            for x in range(N):
                if active[x]:
                    queue[qt] = x
                    qt += 1
    return moves


@njit(cache=True)
def _or_move(tour, pos, pa, L, c, e, head_at_c):
    """Move tour[pa .. pa+L-1] (cyclic) between the adjacent nodes c and e; the segment's
    head goes next to c if ``head_at_c`` (else its tail)."""
    N = tour.shape[0]
    seg = np.empty(L, dtype=np.int64)
    for k in range(L):
        seg[k] = tour[(pa + k) % N]
    rest = np.empty(N - L, dtype=np.int64)
    for k in range(N - L):
        rest[k] = tour[(pa + L + k) % N]
    # position of c and e in rest
    ic = -1
    for k in range(N - L):
        if rest[k] == c:
            ic = k
            break
    ie = (ic + 1) % (N - L)
    forward = rest[ie] == e  # e follows c in rest
    out = np.empty(N, dtype=np.int64)
    w = 0
    # write rest starting after the insertion point
    if forward:
        # ... c [segment] e ...
        for k in range(N - L):
            out[w] = rest[(ie + k) % (N - L)]
            w += 1
        # now out ends with c; append segment oriented with head next to c
        if head_at_c:
            for k in range(L):
                out[w] = seg[k]
                w += 1
        else:
            for k in range(L):
                out[w] = seg[L - 1 - k]
                w += 1
    else:
        # e precedes c: ... e [segment] c ...
        for k in range(N - L):
            out[w] = rest[(ic + k) % (N - L)]
            w += 1
        # out ends with e; the segment end next to c comes last
        if head_at_c:
            for k in range(L):
                out[w] = seg[L - 1 - k]
                w += 1
        else:
            for k in range(L):
                out[w] = seg[k]
                w += 1
    for k in range(N):
        tour[k] = out[k]
        pos[out[k]] = k


@njit(cache=True)
def double_bridge(tour, rng_state):
    """Random double-bridge kick (four edges exchanged), with an xorshift generator whose
    state (uint64 array of 1) the caller owns, for reproducible runs."""
    N = tour.shape[0]
    if N < 4:
        return tour.copy()
    cuts = np.empty(3, dtype=np.int64)
    while True:
        for k in range(3):
            x = rng_state[0]
            x ^= (x << np.uint64(13)) & np.uint64(0xFFFFFFFFFFFFFFFF)
            x ^= x >> np.uint64(7)
            x ^= (x << np.uint64(17)) & np.uint64(0xFFFFFFFFFFFFFFFF)
            rng_state[0] = x
            cuts[k] = 1 + np.int64(x % np.uint64(N - 1))
        cuts.sort()
        if cuts[0] < cuts[1] < cuts[2]:
            break
    a, b, c = cuts[0], cuts[1], cuts[2]
    out = np.empty(N, dtype=np.int64)
    w = 0
    for k in range(0, a):
        out[w] = tour[k]
        w += 1
    for k in range(b, c):
        out[w] = tour[k]
        w += 1
    for k in range(a, b):
        out[w] = tour[k]
        w += 1
    for k in range(c, N):
        out[w] = tour[k]
        w += 1
    return out


def rng_state(seed: int) -> np.ndarray:
    """A non-zero xorshift state from a seed."""
    x = (int(seed) * 0x9E3779B97F4A7C15 + 0x2545F4914F6CDD1D) % (1 << 64)
    return np.array([x or 1], dtype=np.uint64)


def symmetric(C) -> np.ndarray:
    """``C`` itself if symmetric (to ``np.allclose``'s tolerances), else ``max(C, C.T)``;
    one compiled pass (``np.allclose(C, C.T)`` took 1.9 s at 6000 holes)."""
    C = np.ascontiguousarray(C, dtype=np.float64)
    return C if _is_symmetric(C) else _sym_max(C)


@njit(cache=True)
def _is_symmetric(C):
    n = C.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            a, b = C[i, j], C[j, i]
            if abs(a - b) > 1e-8 + 1e-5 * abs(b):
                return False
    return True


@njit(cache=True)
def _sym_max(C):
    n = C.shape[0]
    out = np.empty_like(C)
    for i in range(n):
        out[i, i] = C[i, i]
        for j in range(i + 1, n):
            v = max(C[i, j], C[j, i])
            out[i, j] = v
            out[j, i] = v
    return out
