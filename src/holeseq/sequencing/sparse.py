"""Large parts: sequencing on candidate lists, never an n x n matrix.

Above `holeseq.costs.FULL_MATRIX_LIMIT` holes a matrix neither fits nor finishes. The
search then runs on `holeseq.costs.CandidateTimes` (every hole's k nearest by exact time)
with a compiled time oracle for the other pairs it asks about:

1. a nearest-neighbour path along the candidate lists (when every candidate of the current
   hole is taken, the next untaken hole of a zig-zag order of the part);
2. 2-opt and Or-opt (segments of 1-3 holes, either way round) on the open path, every move
   built from a candidate edge (the classic neighbour-list restriction), repeated until no
   move improves; edges on the path are cached, the one new edge a move needs beyond its
   candidate edge comes from the oracle;
3. then, until the time is up, iterated local search: two nearby segments swapped (a local
   double bridge), descent again, kept if better.

The lower bound uses only exact candidate data: on an open path every hole has at most two
and at least one incident edge, each no shorter than its nearest and second-nearest
candidate, so ``sum_i (t1_i + t2_i) / 2 - max_i t2_i`` is below any order's cost.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from holeseq.costs.matrix import oracle_time
from holeseq.sequencing.industry import zigzag_order

__all__ = ["candidate_bound", "sparse_search"]

KICK_WINDOW = 30  # positions: how far apart the two swapped segments of a kick may reach


@njit(cache=True)
def _nn_path(neighbors, fallback, start):
    n = neighbors.shape[0]
    taken = np.zeros(n, dtype=np.bool_)
    order = np.empty(n, dtype=np.int64)
    cur = start
    taken[cur] = True
    order[0] = cur
    fb = 0
    for k in range(1, n):
        nxt = -1
        for c in neighbors[cur]:
            if not taken[c]:
                nxt = c
                break
        if nxt < 0:
            while taken[fallback[fb]]:
                fb += 1
            nxt = fallback[fb]
        taken[nxt] = True
        order[k] = nxt
        cur = nxt
    return order


@njit(cache=True)
def _reverse(o, pos, ec, a, b):
    """Reverse positions a..b (inclusive) of the path, with their edge costs."""
    i, j = a, b
    while i < j:
        o[i], o[j] = o[j], o[i]
        pos[o[i]] = i
        pos[o[j]] = j
        i += 1
        j -= 1
    if i == j:
        pos[o[i]] = i
    # edges a..b-1 lie inside the segment: reversed
    i, j = a, b - 1
    while i < j:
        ec[i], ec[j] = ec[j], ec[i]
        i += 1
        j -= 1


@njit(cache=True)
def _two_opt_pass(o, pos, ec, neighbors, ntimes, poses, fixed_start, act, code, kind, K,
                  pole, lim, opts):  # fmt: skip
    """Neighbour-list 2-opt from every hole of ``act``."""
    n = o.shape[0]
    gain_total = 0.0
    for a in act:
        for kk in range(neighbors.shape[1]):
            c = neighbors[a, kk]
            tac = ntimes[a, kk]
            ia, ic = pos[a], pos[c]
            # successor form: a -> b ... c -> d  becomes  a -> c ... b -> d
            if ic > ia + 1 and ia < n - 1:
                old = ec[ia] + (ec[ic] if ic < n - 1 else 0.0)
                if tac < old - 1e-12:
                    b = o[ia + 1]
                    tbd = (
                        oracle_time(poses, b, o[ic + 1], code, kind, K, pole, lim, opts)
                        if ic < n - 1
                        else 0.0
                    )
                    if tac + tbd < old - 1e-12:
                        _reverse(o, pos, ec, ia + 1, ic)
                        ec[ia] = tac
                        if ic < n - 1:
                            ec[ic] = tbd
                        gain_total += old - tac - tbd
                        continue
            # predecessor form: d -> c ... b -> a  becomes  d -> b ... c -> a
            if ic < ia - 1:
                if ic == 0 and fixed_start:
                    continue
                old = ec[ia - 1] + (ec[ic - 1] if ic > 0 else 0.0)
                if tac < old - 1e-12:
                    b = o[ia - 1]
                    tdb = (
                        oracle_time(poses, o[ic - 1], b, code, kind, K, pole, lim, opts)
                        if ic > 0
                        else 0.0
                    )
                    if tac + tdb < old - 1e-12:
                        _reverse(o, pos, ec, ic, ia - 1)
                        ec[ia - 1] = tac
                        if ic > 0:
                            ec[ic - 1] = tdb
                        gain_total += old - tac - tdb
    return gain_total


@njit(cache=True)
def _or_opt_pass(o, pos, ec, neighbors, ntimes, poses, fixed_start, act, code, kind, K,
                 pole, lim, opts):  # fmt: skip
    """Move a segment of 1-3 holes next to a candidate ``c`` of its first hole ``s0``: after
    ``c`` (``c -> s0 ... s1 -> d``) or, reversed, before it (``d -> s1 ... s0 -> c``)."""
    n = o.shape[0]
    gain_total = 0.0
    tmp = np.empty(n, dtype=np.int64)
    ec_new = np.empty(max(n - 1, 0))
    for L in (1, 2, 3):
        for s0 in act:
            i = pos[s0]
            j = i + L - 1
            if j >= n or (i == 0 and fixed_start):
                continue
            s1 = o[j]
            p = o[i - 1] if i > 0 else -1
            nx = o[j + 1] if j < n - 1 else -1
            removed = (ec[i - 1] if i > 0 else 0.0) + (ec[j] if j < n - 1 else 0.0)
            joined = 0.0
            if p >= 0 and nx >= 0:
                joined = oracle_time(poses, p, nx, code, kind, K, pole, lim, opts)
            base = removed - joined
            if base <= 1e-12:
                continue
            best, bc, after = 1e-12, -1, True
            for kk in range(neighbors.shape[1]):
                c = neighbors[s0, kk]
                ic = pos[c]
                if i <= ic <= j:
                    continue
                tcs = ntimes[s0, kk]
                if tcs >= base:
                    break  # nearest first: no later candidate can gain
                if ic == n - 1:  # after the last hole
                    if base - tcs > best:
                        best, bc, after = base - tcs, c, True
                elif not (i <= ic + 1 <= j):
                    d = o[ic + 1]
                    add = tcs + oracle_time(poses, s1, d, code, kind, K, pole, lim, opts) - ec[ic]
                    if base - add > best:
                        best, bc, after = base - add, c, True
                if ic == 0:  # before the first hole, reversed
                    if not fixed_start and base - tcs > best:
                        best, bc, after = base - tcs, c, False
                elif not (i <= ic - 1 <= j):
                    d = o[ic - 1]
                    add = (
                        tcs + oracle_time(poses, d, s1, code, kind, K, pole, lim, opts) - ec[ic - 1]
                    )
                    if base - add > best:
                        best, bc, after = base - add, c, False
            if bc < 0:
                continue
            m = 0
            for k in range(n):
                if i <= k <= j:
                    continue
                if o[k] == bc and not after:
                    for x in range(j, i - 1, -1):
                        tmp[m] = o[x]
                        m += 1
                tmp[m] = o[k]
                m += 1
                if o[k] == bc and after:
                    for x in range(i, j + 1):
                        tmp[m] = o[x]
                        m += 1
            # edge costs: the old ones where the pair was an edge, the oracle for the new few
            for k in range(n - 1):
                ec_new[k] = _kept(o, pos, ec, tmp[k], tmp[k + 1], poses, code, kind, K,
                                  pole, lim, opts)  # fmt: skip
            for k in range(n):
                o[k] = tmp[k]
                pos[o[k]] = k
            for k in range(n - 1):
                ec[k] = ec_new[k]
            gain_total += best
    return gain_total


@njit(cache=True)
def _segment_swap(o, pos, ec, p1, p2, p3, poses, code, kind, K, pole, lim, opts):
    """``A B C D -> A C B D`` with ``B = o[p1+1..p2]``, ``C = o[p2+1..p3]``; edge costs kept
    but for the three new ones."""
    n = o.shape[0]
    old = o.copy()
    old_ec = ec.copy()
    old_pos = pos.copy()
    m = p1 + 1
    for k in range(p2 + 1, p3 + 1):
        o[m] = old[k]
        m += 1
    for k in range(p1 + 1, p2 + 1):
        o[m] = old[k]
        m += 1
    for k in range(n):
        pos[o[k]] = k
    for k in range(max(p1, 0), min(p3 + 1, n - 1)):
        ec[k] = _kept(old, old_pos, old_ec, o[k], o[k + 1], poses, code, kind, K, pole,
                      lim, opts)  # fmt: skip


@njit(cache=True)
def _kept(o, pos, ec, a, b, poses, code, kind, K, pole, lim, opts):
    """Cost of the move ``a -> b``: the path's own where it was an edge of ``o``, else the
    oracle's."""
    n = o.shape[0]
    pa = pos[a]
    if pa < n - 1 and o[pa + 1] == b:
        return ec[pa]
    if pa > 0 and o[pa - 1] == b:
        return ec[pa - 1]
    return oracle_time(poses, a, b, code, kind, K, pole, lim, opts)


@njit(cache=True)
def _edges(o, poses, code, kind, K, pole, lim, opts):
    ec = np.empty(max(o.shape[0] - 1, 0))
    for k in range(o.shape[0] - 1):
        ec[k] = oracle_time(poses, o[k], o[k + 1], code, kind, K, pole, lim, opts)
    return ec


def candidate_bound(cand) -> float:
    """``sum_i (t1_i + t2_i) / 2 - max_i t2_i`` (see the module): below any open path's
    cost, from exact candidate times."""
    t = cand.times
    if t.shape[0] < 2:
        return 0.0
    t1 = t[:, 0]
    t2 = t[:, 1] if t.shape[1] > 1 else t[:, 0]
    return float(max(0.0, 0.5 * np.sum(t1 + t2) - np.max(t2)))


def sparse_search(
    cand,
    time_limit: float,
    start: int | None = None,
    *,
    strategy: str | None = None,
    path: str | None = None,
    initial: np.ndarray | None = None,
    seed: int = 0,
    max_kicks: int | None = None,
) -> tuple[np.ndarray, float]:
    """Order (n,) and its cost [s] by the search of the module docstring, within
    ``time_limit`` [s].

    The candidate lists give the moves tried; their costs, and every other pair's, are
    ``strategy`` on ``path`` (default: the candidates' own), so cheap exact candidates (s1)
    can steer a search on a closer estimate (s2). ``initial`` (a permutation; with ``start``
    first) competes with the nearest-neighbour path as the starting point. The kicks are
    seeded (``seed``); with ``max_kicks`` (and time enough) a run is reproducible.
    """
    t0 = time.perf_counter()
    n = cand.n
    if n == 1:
        return np.zeros(1, dtype=np.int64), 0.0
    oracle, nb, nt = cand.oracle(strategy, path)
    poses, args = oracle.poses, oracle.args
    zz = np.ascontiguousarray(zigzag_order(poses), dtype=np.int64)
    first = int(start) if start is not None else int(zz[0])
    o = _nn_path(nb, zz, first)
    ec = _edges(o, poses, *args)
    if initial is not None:
        o2 = np.ascontiguousarray(initial, dtype=np.int64)
        ec2 = _edges(o2, poses, *args)
        if ec2.sum() < ec.sum():
            o, ec = o2.copy(), ec2
    pos = np.empty(n, dtype=np.int64)
    pos[o] = np.arange(n)
    fixed = start is not None

    everyone = np.arange(n, dtype=np.int64)

    def descend(act) -> bool:
        """Passes from the holes ``act`` to a local optimum; False if the time ran out."""
        while time.perf_counter() - t0 < time_limit:
            g = _two_opt_pass(o, pos, ec, nb, nt, poses, fixed, act, *args)
            if time.perf_counter() - t0 >= time_limit:
                return False
            g += _or_opt_pass(o, pos, ec, nb, nt, poses, fixed, act, *args)
            if g <= 1e-9:
                return True
        return False

    descend(everyone)
    # iterated local search: a local double bridge (two nearby segments swapped), descent,
    # kept if better; seeded, so a run is reproducible but for where the time cuts it
    rng = np.random.default_rng(seed)
    best_o, best_ec, best = o.copy(), ec.copy(), float(ec.sum())
    lo = 1 if fixed else 0
    kicks = 0
    while n - lo > 8 and time.perf_counter() - t0 < time_limit:
        if max_kicks is not None and kicks >= max_kicks:
            break
        w = int(min(KICK_WINDOW, (n - lo) // 4))
        p1 = int(rng.integers(lo, n - 2 * w - 1))
        p2 = p1 + 1 + int(rng.integers(0, w))
        p3 = p2 + 1 + int(rng.integers(0, w))
        _segment_swap(o, pos, ec, p1, p2, p3, poses, *args)
        # the holes around the kick, and their candidates, are where moves may now gain
        near = o[max(p1 - 2, 0) : min(p3 + 3, n)]
        done = descend(np.unique(np.concatenate([near, nb[near].ravel()])))
        kicks += 1
        c = float(ec.sum())
        if c < best - 1e-12:
            best_o[:], best_ec[:], best = o, ec, c
        else:
            o[:], ec[:] = best_o, best_ec
            pos[o] = np.arange(n)
        if not done:
            break
    return best_o, float(_edges(best_o, poses, *args).sum())
