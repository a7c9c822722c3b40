"""Re-time a finished sequence with any strategy, s4 (time-optimal, LP) included.

A full s4 matrix is out of reach (~20 ms a move), but a sequence has only n - 1 moves:
`retime` times them in worker processes (HiGHS holds the interpreter lock for much of a
solve, so threads would gain little), which says what a time-optimal controller would
save on the whole part (the thesis' future work).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from holeseq.costs.matrix import _Progress, pair_times
from holeseq.errors import check_choice
from holeseq.machine.model import Machine
from holeseq.motion.paths import PATH_KINDS
from holeseq.motion.timing import KERNEL_STRATEGIES, STRATEGIES
from holeseq.motion.trajectory import travel_time

__all__ = ["move_times", "retime"]

# below this many moves the worker start-up (~1-2 s) costs more than it saves
PARALLEL_MIN_MOVES = 64


def _chunk(args) -> np.ndarray:

    machine, a, b, strategy, path = args
    return np.array([travel_time(machine, p, q, strategy, path) for p, q in zip(a, b, strict=True)])


def move_times(
    machine: Machine,
    poses,
    i,
    j,
    strategy: str = "s4",
    path: str = "tcp-great-circle",
    *,
    workers: int | None = None,
    quiet: bool = False,
) -> np.ndarray:
    """Travel times [s] of the moves ``poses[i[k]] -> poses[j[k]]``, shape (len(i),).

    Kernel strategies (s1-s3) run in the compiled pair loop; s4 in ``workers`` processes
    (default: one per core).
    """
    check_choice(strategy, STRATEGIES, "strategy")
    check_choice(path, PATH_KINDS, "path")
    p = np.asarray(poses, dtype=float)
    ii = np.asarray(i, dtype=np.int64).ravel()
    jj = np.asarray(j, dtype=np.int64).ravel()
    if strategy in KERNEL_STRATEGIES:
        return pair_times(machine, p, ii, jj, strategy, path)
    workers = workers or os.cpu_count() or 1
    if ii.size == 0:
        return np.zeros(0)
    bar = _Progress(int(ii.size), f"{strategy} re-timing", quiet)
    if workers == 1 or ii.size < PARALLEL_MIN_MOVES:
        out = np.empty(ii.size)
        for k0 in range(0, ii.size, 16):
            sl = slice(k0, k0 + 16)
            out[sl] = _chunk((machine, p[ii[sl]], p[jj[sl]], strategy, path))
            bar.advance(out[sl].size)
        bar.close()
        return out
    # the first move here: compiles (and caches) the kernels once, not in every worker
    out = np.empty(ii.size)
    out[0] = _chunk((machine, p[ii[:1]], p[jj[:1]], strategy, path))[0]
    bar.advance(1)
    parts = np.array_split(np.arange(1, ii.size), workers * 8)
    jobs = [(machine, p[ii[s]], p[jj[s]], strategy, path) for s in parts]
    ctx = multiprocessing.get_context("spawn")  # numba's threads do not survive fork
    ex = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init)
    try:
        for s, r in zip(parts, ex.map(_chunk, jobs), strict=True):
            out[s] = r
            bar.advance(s.size)
    except BaseException:
        ex.shutdown(wait=False, cancel_futures=True)
        raise
    ex.shutdown()
    bar.close()
    return out


def _worker_init() -> None:
    """Ctrl-C and SIGTERM are the parent's to handle (it keeps what it has and stops the
    pool): a worker ignores them rather than print a traceback each."""

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def retime(
    machine: Machine,
    nodes,
    order,
    strategy: str = "s4",
    path: str = "tcp-great-circle",
    *,
    workers: int | None = None,
    quiet: bool = False,
) -> np.ndarray:
    """Time of every move along ``order`` (indices into ``nodes`` (n, 5) [mm, deg]) with
    ``strategy`` on ``path``, shape (len(order) - 1,) [s]."""
    o = np.asarray(order, dtype=np.int64)
    if o.size < 2:
        return np.zeros(0)
    return move_times(machine, nodes, o[:-1], o[1:], strategy, path, workers=workers, quiet=quiet)
