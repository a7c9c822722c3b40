"""The planners' own orders (thesis section 5.2.1-5.2.2): zig-zag rows and the modified
nearest neighbour on the weighted machine-coordinate distance of eq. (5.2) (given as a matrix)."""

from __future__ import annotations

import numpy as np

from holeseq.sequencing.core import Problem
from holeseq.sequencing.heuristics import Incumbent, nn_order


def _need_poses(problem: Problem, method: str) -> np.ndarray:
    if problem.poses is None:
        raise ValueError(f"method {method!r} needs the holes' poses (poses=...)")
    return np.asarray(problem.poses, dtype=float)


def zigzag_order(poses: np.ndarray, tolerance: float | None = None) -> np.ndarray:
    """Rows along the part's principal direction, alternating direction.

    The tool-tip positions are projected on their principal axes; the axis along which the
    holes spread most is the row direction, the second one splits them into rows wherever
    consecutive holes (sorted across the rows) are more than ``tolerance`` [mm] apart (default:
    half the median spacing of neighbouring holes). Every other row runs back.
    """
    xyz = np.asarray(poses, dtype=float)[:, :3]
    n = xyz.shape[0]
    if n <= 2:
        return np.arange(n)
    centred = xyz - xyz.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    along = centred @ vt[0]
    across = centred @ vt[1]
    if tolerance is None:
        from scipy.spatial import cKDTree

        d, _ = cKDTree(xyz).query(xyz, k=2)
        tolerance = 0.5 * float(np.median(d[:, 1]))
    idx = np.argsort(across, kind="stable")
    gaps = np.diff(across[idx]) > tolerance
    row_of = np.empty(n, dtype=np.int64)
    row_of[idx] = np.concatenate([[0], np.cumsum(gaps)])
    order = []
    for r in range(int(row_of.max()) + 1):
        members = np.flatnonzero(row_of == r)
        members = members[np.argsort(along[members], kind="stable")]
        order.append(members if r % 2 == 0 else members[::-1])
    return np.concatenate(order)


def zigzag(problem: Problem, time_limit: float, seed: int, inc: Incumbent, *, tolerance=None, **_):
    """The planner's zig-zag (section 5.2.1), from the hole coordinates."""
    order = zigzag_order(_need_poses(problem, "zigzag"), tolerance)
    if problem.start is not None:
        # start the rows at the fixed hole's end of the part
        if problem.start != order[0] and problem.start == order[-1]:
            order = order[::-1]
    inc.offer(problem, _fix_ends(problem, order))
    return "converged"


def nn_distance(problem: Problem, time_limit: float, seed: int, inc: Incumbent, **_):
    """The industry's modified nearest neighbour (section 5.2.2, Table 5.1) on the weighted
    machine distance of eq. (5.2): ``problem.distance``, which the caller computes from the
    machine (`holeseq.costs.weighted_distance`)."""
    if problem.distance is None:
        raise ValueError(
            "method 'nn-distance' needs the eq. (5.2) distances (distance=..., see "
            "holeseq.costs.weighted_distance)"
        )
    R = np.ascontiguousarray(problem.distance, dtype=np.float64)
    _, _, F, has_f, big = problem.arrays()
    first = problem.start if problem.start is not None else 0
    last = problem.end if (problem.end is not None and not problem.closed) else -1
    order = nn_order(R, F, has_f, big, int(first), int(last))
    inc.offer(problem, order)
    return "converged"


def _fix_ends(problem: Problem, order: np.ndarray) -> np.ndarray:
    o = [int(x) for x in order]
    if not problem.closed:
        if problem.start is not None and o[0] != problem.start:
            o.remove(problem.start)
            o.insert(0, problem.start)
        if problem.end is not None and o[-1] != problem.end:
            o.remove(problem.end)
            o.append(problem.end)
    return np.array(o, dtype=np.int64)
