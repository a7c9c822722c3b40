"""Travel times between holes at scale: the full matrix, and k-nearest candidates for parts too
large for one.

Every entry is `travel_time` of that pair, computed by the same kernel (`timing.kernels.
move_time`) in compiled, parallel loops over the pairs (numba ``prange``), the symmetric half
only.
"""

from __future__ import annotations

import hashlib
import itertools
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numba
import numpy as np
from numba import njit, prange

from holeseq.errors import check_choice
from holeseq.machine.model import Machine
from holeseq.motion import kernels
from holeseq.motion.paths import D2R, DEFAULT_POLE_LIMIT_DEG, PATH_KINDS
from holeseq.motion.spec import Knobs, TimingSpec
from holeseq.motion.timing import KERNEL_STRATEGIES, STRATEGIES
from holeseq.version import __version__

__all__ = [
    "FULL_MATRIX_LIMIT",
    "CandidateTimes",
    "TimeOracle",
    "bound_matrix",
    "candidate_times",
    "estimate_and_bound_matrices",
    "pair_times",
    "time_matrix",
]

FULL_MATRIX_LIMIT = 6000  # holes; above it, `candidate_times` (n x n would not fit or finish)
_CHUNK = 1 << 15  # pairs per parallel call: progress granularity
_PAIR_CHUNK = 1 << 12  # the same for `pair_times` (s3 pairs: ~0.1 s a chunk on 2 cores)


@njit(parallel=True, cache=True)
def _pairs_kernel(poses, ii, jj, strategy, kind, K, pole, lim, opts, out):
    for k in prange(ii.shape[0]):
        out[k] = kernels.move_time(strategy, kind, poses[ii[k]], poses[jj[k]], K, pole, lim, opts)


@njit(parallel=True, cache=True)
def _bounds_kernel(poses, ii, jj, kind, K, pole, lim, scurve, out):
    for k in prange(ii.shape[0]):
        a, b = poses[ii[k]], poses[jj[k]]
        if scurve:
            out[k] = kernels.s3_candidate_bound(kind, a, b, K, pole, lim)
        else:
            out[k] = kernels.path_time_bound(kind, a, b, K, pole, lim)


@njit(parallel=True, cache=True)
def _estimate_bound_kernel(poses, ii, jj, kind, K, pole, lim, M, est, low):
    for k in prange(ii.shape[0]):
        est[k], low[k] = kernels.estimate_and_bound(kind, poses[ii[k]], poses[jj[k]], K, pole,
                                                    lim, M)  # fmt: skip


def pair_bounds(
    machine: Machine, poses, i, j, path: str = "tcp-great-circle", scurve: bool = False
) -> np.ndarray:
    """Lower bounds [s] of the pairs' travel times on ``path``: `kernels.path_time_bound`
    (any timing law keeping the velocity limits), or with ``scurve`` also
    `kernels.scurve_family_bound` (s2 and s3 only)."""
    p = _poses(poses)
    ii = np.ascontiguousarray(np.asarray(i, dtype=np.int64).ravel())
    jj = np.ascontiguousarray(np.asarray(j, dtype=np.int64).ravel())
    out = np.empty(ii.shape[0])
    if ii.size:
        _bounds_kernel(p, ii, jj, PATH_KINDS.index(path), machine.kinematic_array,
                       DEFAULT_POLE_LIMIT_DEG * D2R, machine.limits, scurve, out)  # fmt: skip
    return out.reshape(np.shape(i))


@njit(cache=True)
def _upper_pairs(n, start, count, ii, jj):
    """Pairs number ``start .. start + count`` of the upper triangle in row order."""
    # row i holds n - 1 - i pairs; find the row of `start`
    i = 0
    first = 0
    while first + (n - 1 - i) <= start:
        first += n - 1 - i
        i += 1
    j = i + 1 + (start - first)
    for k in range(count):
        ii[k] = i
        jj[k] = j
        j += 1
        if j == n:
            i += 1
            j = i + 1


def _check(strategy: str, path: str) -> None:
    if strategy in STRATEGIES and strategy not in KERNEL_STRATEGIES:
        raise ValueError(
            f"strategy {strategy!r} is not for matrices (~20 ms a move); "
            "time a sequence with holeseq.costs.retime instead"
        )
    check_choice(strategy, STRATEGIES, "strategy")
    check_choice(path, PATH_KINDS, "path")


def _poses(poses) -> np.ndarray:
    p = np.ascontiguousarray(np.asarray(poses, dtype=np.float64))
    if p.ndim != 2 or p.shape[1] != 5:
        raise ValueError(f"poses must have shape (n, 5), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("poses must be finite")
    return p


def _kernel_args(machine: Machine, strategy: str, path: str) -> tuple:
    return TimingSpec(strategy, path).pack(machine).flat()


def pair_times(
    machine: Machine,
    poses,
    i,
    j,
    strategy: str = "s3",
    path: str = "tcp-great-circle",
    *,
    quiet: bool = True,
) -> np.ndarray:
    """Travel times [s] of the pairs ``(i[k], j[k])``, in parallel. Shape of ``i``. Not
    ``quiet``: a progress bar on a terminal for work over ~2 s."""
    _check(strategy, path)
    p = _poses(poses)
    ii = np.ascontiguousarray(np.asarray(i, dtype=np.int64).ravel())
    jj = np.ascontiguousarray(np.asarray(j, dtype=np.int64).ravel())
    out = np.empty(ii.shape[0])
    args = _kernel_args(machine, strategy, path)
    step = ii.size if quiet else _PAIR_CHUNK
    bar = _Progress(ii.size, f"{strategy} times", quiet)
    try:
        for s in range(0, ii.size, max(step, 1)):
            e = min(ii.size, s + step)
            _pairs_kernel(p, ii[s:e], jj[s:e], *args, out[s:e])
            bar.advance(e - s)
    finally:
        bar.close()
    return out.reshape(np.shape(i))


class _Progress:
    """A rich progress bar for work that runs longer than ~2 s, on a terminal only."""

    def __init__(self, total: int, label: str, quiet: bool) -> None:
        self.total, self.label = total, label
        self.enabled = not quiet and sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.bar = None
        self.done = 0

    def advance(self, n: int) -> None:
        self.done += n
        if not self.enabled:
            return
        if self.bar is None and time.perf_counter() - self.t0 > 2.0:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TimeRemainingColumn,
            )

            self.bar = Progress(
                "[progress.description]{task.description}",
                BarColumn(),
                MofNCompleteColumn(),
                TimeRemainingColumn(),
                transient=True,
            )
            self.bar.start()
            self.task = self.bar.add_task(self.label, total=self.total)
        if self.bar is not None:
            self.bar.update(self.task, completed=self.done)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def cache_key(machine: Machine, poses: np.ndarray, strategy: str, path: str) -> str:
    """Hash of everything a matrix depends on (machine data, poses, method, knobs, version)."""

    h = hashlib.sha256()
    h.update(machine.to_toml().encode())
    h.update(np.ascontiguousarray(poses, dtype=np.float64).tobytes())
    h.update(f"{strategy}|{path}|{__version__}|{DEFAULT_POLE_LIMIT_DEG}".encode())
    h.update(Knobs().array().tobytes())
    return h.hexdigest()[:32]


def default_cache_dir() -> FsPath:
    env = os.environ.get("HOLESEQ_CACHE_DIR")
    if env:
        return FsPath(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return FsPath(base) / "holeseq"


def time_matrix(
    machine: Machine,
    poses,
    strategy: str = "s3",
    path: str = "tcp-great-circle",
    *,
    quiet: bool = False,
    cache: bool | str | FsPath = False,
    progress: Callable[[int, int], None] | None = None,
) -> np.ndarray:
    """Hole-to-hole travel times [s], shape (n, n): symmetric, zero diagonal, every entry
    `travel_time` of its pair.

    Parameters
    ----------
    machine : Machine
    poses : array_like, shape (n, 5)
        Workpiece poses ``[x, y, z, b, c]`` [mm, deg].
    strategy, path : str
        As for `travel_time`.
    quiet : bool
        No progress bar (one is shown on a terminal for work over ~2 s).
    cache : bool or path
        Keep the matrix on disk keyed by (machine, poses, strategy, path): True for
        `default_cache_dir` (``$HOLESEQ_CACHE_DIR`` or ``~/.cache/holeseq``), or a folder.
    progress : callable, optional
        Called as ``progress(done_pairs, total_pairs)``.
    """
    _check(strategy, path)
    p = _poses(poses)
    n = p.shape[0]
    if n > FULL_MATRIX_LIMIT:
        raise ValueError(
            f"{n} holes: a full {n} x {n} matrix is not built above {FULL_MATRIX_LIMIT} holes; "
            "use candidate_times"
        )
    cache_file = None
    if cache:
        folder = default_cache_dir() if cache is True else FsPath(cache)
        cache_file = folder / f"matrix-{cache_key(machine, p, strategy, path)}.npy"
        if cache_file.exists():
            try:
                T = np.load(cache_file)
                if T.shape == (n, n):
                    return T
            except (OSError, ValueError):
                pass  # a damaged cache file is recomputed
    args = _kernel_args(machine, strategy, path)

    def fill(ii, jj, out):
        _pairs_kernel(p, ii, jj, *args, out)

    T = _symmetric(n, fill, f"{strategy} time matrix", quiet, progress)
    if cache_file is not None:
        _save_npy(cache_file, T)
    return T


def bound_matrix(
    machine: Machine, poses, path: str = "tcp-great-circle", *, quiet: bool = False
) -> np.ndarray:
    """Lower bounds [s] of every pair's travel time on ``path``, shape (n, n): the larger of
    the joint-space time and the velocity-limited time along the path
    (`kernels.path_time_bound`); a few microseconds a pair."""
    p = _poses(poses)
    args = (PATH_KINDS.index(path), machine.kinematic_array,
            DEFAULT_POLE_LIMIT_DEG * D2R, machine.limits)  # fmt: skip

    def fill(ii, jj, out):
        _bounds_kernel(p, ii, jj, *args, False, out)

    return _symmetric(p.shape[0], fill, "time bounds", quiet)


def estimate_and_bound_matrices(
    machine: Machine, poses, path: str = "tcp-great-circle", *, quiet: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """`time_matrix` of s2 (the estimate a search runs on) and `bound_matrix`, each (n, n),
    in one pass over the pairs (one path build a pair; `kernels.estimate_and_bound`): the
    same values to the last bit as the two computed apart, in about two thirds of their time
    (a 748-hole group: 1.13-1.39 s against 1.76-1.95 s, 2 cores)."""
    check_choice(path, PATH_KINDS, "path")
    p = _poses(poses)
    args = (PATH_KINDS.index(path), machine.kinematic_array,
            DEFAULT_POLE_LIMIT_DEG * D2R, machine.limits, int(Knobs().grid_points))  # fmt: skip

    def fill(ii, jj, est, low):
        _estimate_bound_kernel(p, ii, jj, *args, est, low)

    return _symmetric(p.shape[0], fill, "time estimates and bounds", quiet, count=2)


def _symmetric(n: int, fill, label: str, quiet: bool, progress=None, count: int = 1):
    """An (n, n) symmetric matrix, zero diagonal, its upper half computed chunk by chunk by
    ``fill(ii, jj, out)`` (the parallel kernels), with progress; ``count`` > 1: that many
    matrices at once, ``fill(ii, jj, out_1, .., out_count)``, returned as a tuple."""
    total = n * (n - 1) // 2
    Ms = [np.zeros((n, n)) for _ in range(count)]
    ii = np.empty(min(_CHUNK, max(total, 1)), dtype=np.int64)
    jj = np.empty_like(ii)
    outs = [np.empty(ii.shape[0]) for _ in range(count)]
    bar = _Progress(total, label, quiet)
    try:
        for start in range(0, total, _CHUNK):
            cnt = min(_CHUNK, total - start)
            _upper_pairs(n, start, cnt, ii, jj)
            fill(ii[:cnt], jj[:cnt], *(o[:cnt] for o in outs))
            for M, o in zip(Ms, outs, strict=True):
                M[ii[:cnt], jj[:cnt]] = o[:cnt]
            bar.advance(cnt)
            if progress:
                progress(start + cnt, total)
    finally:
        bar.close()
    full = tuple(M + M.T for M in Ms)
    return full[0] if count == 1 else full


def _save_npy(path: FsPath, a: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            np.save(f, a)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


# --------------------------------------------------------------------------------------
# Large parts: k best neighbours without an n x n matrix
# --------------------------------------------------------------------------------------
@njit(cache=True)
def _axis_reach(T, V, A, J):
    """The longest distance one axis can travel rest-to-rest in time T (inverse of the
    s-curve time, by bisection; the time is increasing in the distance)."""
    if T <= 0.0:
        return 0.0
    lo, hi = 0.0, max(V * T, 1e-12)
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if kernels.scurve_time(mid, V, A, J) <= T:
            lo = mid
        else:
            hi = mid
    return hi


@dataclass
class CandidateTimes:
    """For every hole its ``k`` best neighbours by exact travel time.

    Attributes
    ----------
    neighbors : ndarray, shape (n, k), int
        Neighbour indices, nearest first.
    times : ndarray, shape (n, k)
        Their travel times [s] (``strategy`` on ``path``); no hole outside a row's list is
        nearer than its last entry.
    evaluated : int
        Exact travel times computed to find them.
    """

    machine: Machine
    poses: np.ndarray
    strategy: str
    path: str
    neighbors: np.ndarray
    times: np.ndarray
    evaluated: int = 0
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        return self.poses.shape[0]

    @property
    def k(self) -> int:
        return self.neighbors.shape[1]

    def time(self, i: int, j: int) -> float:
        """Travel time of any pair [s] (cached)."""
        if i == j:
            return 0.0
        key = (i, j) if i < j else (j, i)
        t = self._cache.get(key)
        if t is None:
            t = float(
                pair_times(self.machine, self.poses, [key[0]], [key[1]], self.strategy, self.path)[
                    0
                ]
            )
            self._cache[key] = t
        return t

    def times_of(self, i, j) -> np.ndarray:
        """Travel times of many pairs at once [s] (parallel, cached)."""
        i = np.asarray(i, dtype=np.int64).ravel()
        j = np.asarray(j, dtype=np.int64).ravel()
        lo, hi = np.minimum(i, j), np.maximum(i, j)
        out = np.empty(i.size)
        todo = []
        for k, key in enumerate(zip(lo.tolist(), hi.tolist(), strict=True)):
            t = 0.0 if key[0] == key[1] else self._cache.get(key)
            if t is None:
                todo.append(k)
            else:
                out[k] = t
        if todo:
            t = pair_times(self.machine, self.poses, lo[todo], hi[todo], self.strategy, self.path)
            out[todo] = t
            for k, v in zip(todo, t.tolist(), strict=True):
                self._cache[(int(lo[k]), int(hi[k]))] = v
        return out

    def oracle(self, strategy: str | None = None, path: str | None = None):
        """What a compiled search needs to time any pair ``strategy`` on ``path`` (default:
        the candidates' own), and the candidate lists in those terms (nearest first again):
        ``(TimeOracle, neighbors (n, k), times (n, k))``."""
        strategy = strategy or self.strategy
        path = path or self.path
        args = TimingSpec(strategy, path).pack(self.machine).flat()
        oracle = TimeOracle(np.ascontiguousarray(self.poses, dtype=np.float64), args)
        nb = np.ascontiguousarray(self.neighbors, dtype=np.int64)
        if (strategy, path) == (self.strategy, self.path):
            return oracle, nb, np.ascontiguousarray(self.times, dtype=np.float64)
        rows = np.repeat(np.arange(self.n), nb.shape[1])
        nt = pair_times(self.machine, self.poses, rows, nb.ravel(), strategy, path).reshape(
            nb.shape
        )
        srt = np.argsort(nt, axis=1, kind="stable")
        nb = np.ascontiguousarray(np.take_along_axis(nb, srt, axis=1))
        return oracle, nb, np.ascontiguousarray(np.take_along_axis(nt, srt, axis=1))


@dataclass(frozen=True)
class TimeOracle:
    """Any pair's travel time inside compiled code: ``oracle_time(poses, i, j, *args)`` [s],
    ``args`` the packed kernel arguments of one strategy and path (what a search carries
    instead of a machine)."""

    poses: np.ndarray  # (n, 5) workpiece poses [mm, deg]
    args: tuple

    def cost(self, i: int, j: int) -> float:
        return float(oracle_time(self.poses, int(i), int(j), *self.args))


@njit(cache=True)
def oracle_time(poses, i, j, code, kind, K, pole, lim, opts):
    """Travel time [s] from hole ``i`` to ``j`` (0 for ``i == j``)."""
    if i == j:
        return 0.0
    return kernels.move_time(code, kind, poses[i], poses[j], K, pole, lim, opts)


@njit(parallel=True, cache=True)
def _reach_rows(tk, lim, out):
    """Per row of ``tk`` (R,) [s] the distance each axis covers in that time (R, 5)."""
    for r in prange(tk.shape[0]):
        for a in range(5):
            out[r, a] = _axis_reach(tk[r], lim[0, a], lim[1, a], lim[2, a])


@njit(parallel=True, cache=True)
def _best_first(poses, rows, ptr, cand, lb, strategy, kind, K, pole, lim, opts,
                nb, tm, count):  # fmt: skip
    """Best-first exact timing: row ``r`` (hole ``rows[r]``) times its candidates
    ``cand[ptr[r]:ptr[r + 1]]`` in increasing order of their lower bounds ``lb`` until the
    next bound exceeds its k-th best time so far, keeping the k best ``(time, index)`` in
    ``tm``, ``nb`` (R, k) (ascending; inf / -1 where empty) and counting in ``count``."""
    k = nb.shape[1]
    for r in prange(rows.shape[0]):
        i = rows[r]
        seg = lb[ptr[r] : ptr[r + 1]]
        for e in np.argsort(seg, kind="mergesort"):
            if seg[e] > tm[r, k - 1] * (1.0 + 1e-12):
                break
            j = cand[ptr[r] + e]
            if j == i:
                continue
            t = kernels.move_time(strategy, kind, poses[i], poses[j], K, pole, lim,
                                  opts)  # fmt: skip
            count[r] += 1
            if t > tm[r, k - 1] or (t == tm[r, k - 1] and j >= nb[r, k - 1] >= 0):
                continue
            p = k - 1
            while p > 0 and (tm[r, p - 1] > t or (tm[r, p - 1] == t and nb[r, p - 1] > j)):
                tm[r, p] = tm[r, p - 1]
                nb[r, p] = nb[r, p - 1]
                p -= 1
            tm[r, p] = t
            nb[r, p] = j


# candidate search (`candidate_times`): holes per batch; nearest holes in the first round, and
# how much larger each further round's query is; rounds at most
_BATCH = 2048
_GROW = 4
_ROUNDS = 4


def candidate_times(
    machine: Machine,
    poses,
    k: int = 10,
    strategy: str = "s3",
    path: str = "tcp-great-circle",
    *,
    quiet: bool = False,
) -> CandidateTimes:
    """The ``k`` best neighbours of every hole by exact travel time, in O(n k) memory.

    Pruning: the joint-space time s1 bounds every strategy from below (a move cannot be faster
    than its slowest axis alone), and s1 <= t needs every axis' travel within what that axis
    covers in t. A second, tighter bound follows the path: no move along it beats every axis'
    velocity limit everywhere (`kernels.path_time_bound`), and for s2 / s3 no single s-curve
    on u beats the path's end and middle (`kernels.scurve_family_bound`). Every hole's
    candidates are timed best first, in increasing order of that bound, until the next bound
    exceeds its k-th best time so far: first its nearest holes in a k-d tree of scaled
    machine positions (more of them, in rounds, while what the k-th time leaves open is large:
    near the pole, holes next to each other may be a half turn of C apart), then every hole
    whose axis travels fit in the k-th time (a box query; C periodic on a modulo axis). No
    hole left out could have been in the top k (up to the path bound's 5 % quadrature margin),
    and ties go to the lower index.
    """
    from scipy.spatial import cKDTree

    _check(strategy, path)
    p = _poses(poses)
    n = p.shape[0]
    if n < 2:
        raise ValueError("candidate_times needs at least 2 holes")
    k = int(min(k, n - 1))
    q = machine.to_machine(p)
    lim = machine.limits
    # scale each axis by the distance it covers in a typical short move, so that a box query
    # "every axis within reach(t)" is a Chebyshev ball of radius max_a reach_a(t) / scale_a
    t_ref = 0.2
    scale = np.array([_axis_reach(t_ref, *lim[:, a]) for a in range(5)])
    pts = q / scale
    boxsize = None
    if any(machine.modulo):
        lo = pts.min(axis=0)
        pts = pts - lo
        span = pts.max(axis=0)
        boxsize = np.maximum(2.0 * span + 1.0, 1.0)
        for r, mod in enumerate(machine.modulo):
            if mod:
                boxsize[3 + r] = 360.0 / scale[3 + r]
                pts[:, 3 + r] = np.mod(q[:, 3 + r], 360.0) / scale[3 + r]
    tree = cKDTree(pts, boxsize=boxsize)
    bpath = "joint" if strategy == "s1" else path
    scurve = strategy in ("s2", "s3")  # one s-curve on u: the tighter bound holds
    args = _kernel_args(machine, strategy, path)
    nb = np.full((n, k), -1, dtype=np.int64)
    tm = np.full((n, k), np.inf)
    count = np.zeros(n, dtype=np.int64)
    bar = _Progress(n, f"{strategy} candidates", quiet)

    def time_best_first(rows, ii, jj):
        """Bounds of the pairs (ii, jj) (grouped by row, in the order of ``rows``), then the
        best-first timing of each row's group."""
        if not ii.size:
            return
        lb = pair_bounds(machine, p, ii, jj, bpath, scurve)
        ptr = np.r_[0, np.cumsum(np.bincount(np.searchsorted(rows, ii), minlength=rows.size))]
        sub_nb, sub_tm, sub_c = nb[rows], tm[rows], count[rows]
        _best_first(p, rows, ptr, jj, lb, *args, sub_nb, sub_tm, sub_c)
        nb[rows], tm[rows], count[rows] = sub_nb, sub_tm, sub_c

    def reach_box(rows):
        """Per row the axes' reach in its k-th time so far (R, 5) and the Chebyshev radius
        of that box in the tree's scaled space."""
        reach = np.empty((rows.size, 5))
        _reach_rows(np.where(np.isfinite(tm[rows, -1]), tm[rows, -1], 1e6), lim, reach)
        return reach, np.max(reach / scale, axis=1) * (1 + 1e-9)

    try:
        for s in range(0, n, _BATCH):
            rows = np.arange(s, min(n, s + _BATCH))
            seen = np.empty(0, dtype=np.int64)  # keys i * n + j already offered to best-first
            m = min(n, 4 * k + 1)
            active = rows
            for rnd in range(_ROUNDS):
                # the nearest m holes in the tree, less those of the last round
                _, near = tree.query(pts[active], k=m, p=np.inf)
                near = np.atleast_2d(near)
                ii = np.repeat(active, near.shape[1])
                jj = near.ravel()
                keep = (jj < n) & ~np.isin(ii * n + jj, seen)  # (jj == n: fewer than m holes)
                time_best_first(active, ii[keep], jj[keep])
                seen = np.union1d(seen, ii[keep] * n + jj[keep])
                if m >= n or rnd == _ROUNDS - 1:
                    break
                # another, larger round where the box around the k-th time holds many more
                # holes than this round offered
                _, radius = reach_box(active)
                sizes = tree.query_ball_point(pts[active], radius, p=np.inf, return_length=True)
                active = active[sizes > _GROW * m]
                if not active.size:
                    break
                m = min(n, _GROW * m)
            # the box: every hole whose axis travels fit in the k-th time
            reach, radius = reach_box(rows)
            box = tree.query_ball_point(pts[rows], radius, p=np.inf, return_sorted=False)
            sizes = np.fromiter(map(len, box), dtype=np.int64, count=rows.size)
            jj = np.fromiter(itertools.chain.from_iterable(box), dtype=np.int64,
                             count=int(sizes.sum()))  # fmt: skip
            ii = np.repeat(rows, sizes)
            d = np.abs(q[jj] - q[ii])
            for r, mod in enumerate(machine.modulo):
                if mod:
                    d[:, 3 + r] = np.abs((d[:, 3 + r] + 180.0) % 360.0 - 180.0)
            inside = np.all(d <= np.repeat(reach, sizes, axis=0) * (1 + 1e-9), axis=1)
            inside &= ~np.isin(ii * n + jj, seen)
            order = np.argsort(ii[inside], kind="stable")
            time_best_first(rows, ii[inside][order], jj[inside][order])
            bar.advance(rows.size)
    finally:
        bar.close()
    return CandidateTimes(machine, p, strategy, path, nb, tm, int(count.sum()))


def threads() -> int:
    """Worker threads the parallel loops use."""
    return int(numba.get_num_threads())
