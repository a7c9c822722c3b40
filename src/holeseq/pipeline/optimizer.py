"""The main job: from the planner's program to a shorter one, verified, with its numbers.

Pipeline: read -> reach check -> travel times -> time of the planner's order -> sequence each
group -> write -> verify -> summary (and report).

Travel times for sequencing. A full s3 matrix of a 1500-hole part is a million s3 moves; the
order needs only short ones. So each group gets two matrices, both exact for every hole's k
nearest holes (`candidate_times`): one to search on, with the s2 estimate elsewhere; one for the
bound, with lower bounds elsewhere (the larger of the joint-space time s1 and the
velocity-limited time along the path, `matrix.bound_matrix`). The sequencer works on the first;
every move of the order it returns is then timed exactly, written into both, and the order
polished again, until every move it uses is exact. The lower bound of the second
(`sequencing.lower_bound`) is a valid lower bound of the true problem (no entry exceeds the
true time), and the reported travel time
is the exact time of the written order.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from holeseq.costs import weighted_distance
from holeseq.costs.matrix import (
    FULL_MATRIX_LIMIT,
    bound_matrix,
    candidate_times,
    pair_times,
    time_matrix,
)
from holeseq.costs.retime import move_times
from holeseq.errors import INTERRUPTS, InputError, check_choice, interrupt_pending, is_interrupt
from holeseq.machine import approach_pose, hole_poses
from holeseq.machine.controllers import controller_model
from holeseq.machine.model import Machine
from holeseq.motion.linuxcnc import joint_excess
from holeseq.sequencing import METHODS, Status, lower_bound, solve
from holeseq.sequencing.core import Problem
from holeseq.sequencing.exact import DP_LIMIT
from holeseq.sequencing.heuristics import polish
from holeseq.sequencing.sparse import candidate_bound, sparse_search

__all__ = [
    "OptimizeResult",
    "Timing",
    "choose_timing",
    "estimate",
    "group_timings",
    "optimize",
    "order_times",
    "walk_times",
]

# below this budget [s] a group is searched by chained 2-opt, not fast-tsp (which takes about
# 0.09 s on any group, whatever its time limit: measured on 20-hole groups)
BEST_MIN_S = 0.15
# the search time a group costs besides its search: setting up its bound and search (1.8 ms
# median, 2.7 ms mean on 21-hole groups, measured); reserved from the limit for every group
GROUP_OVERHEAD_S = 0.003
EXACT_MATRIX_LIMIT = 120  # holes in a group: below it, the full exact matrix is cheap


def choose_timing(job_or_section) -> tuple[str, str, str]:
    """Strategy, path and why, from a section's transformation and orientation mode
    (``(transformation, orientation_mode)``, or a job: its first section).

    Sinumerik G0 under TRAORI is linear interpolation: s3 on the great circle (ORIWKS,
    ORIVECT) or with axis-interpolated angles (ORIMKS, ORIAXES); without a transformation each
    axis runs on its own: s1.
    """
    if isinstance(job_or_section, tuple):
        transformation, orientation_mode = job_or_section
    else:
        transformation = job_or_section.transformation
        orientation_mode = job_or_section.orientation_mode
    if transformation == "TRAORI":
        if orientation_mode in ("ORIMKS", "ORIAXES"):
            return "s3", "tcp-axes-linear", f"TRAORI with {orientation_mode}"
        return "s3", "tcp-great-circle", f"TRAORI with {orientation_mode}"
    return "s1", "joint", "no transformation (G0 moves each axis on its own)"


@dataclass(frozen=True)
class Timing:
    """How the moves of one section are timed: the machine as its controller model sees it
    (G00 factors applied), the strategy and path, why, and the controller model."""

    machine: Machine
    strategy: str
    path: str
    reason: str
    controller: str

    @property
    def key(self) -> tuple[str, str, str]:
        return (self.strategy, self.path, self.controller)


def resolve_timing(job_or_section, machine: Machine, strategy, path, controller) -> Timing:
    """The `Timing` of a section (or a job's first): the controller's model
    (`holeseq.machine.controllers`; default from the section: TRAORI -> sinumerik-traori, else
    sinumerik-rtliof), then ``strategy``/``path`` where given."""

    auto_s, auto_p, why = choose_timing(job_or_section)
    if controller is None:
        controller = "sinumerik-traori" if auto_s == "s3" else "sinumerik-rtliof"
    elif controller not in ("sinumerik-traori", "sinumerik-rtliof"):
        why = f"controller {controller}"
    m, c_s, c_p, _ = controller_model(controller, machine, auto_p if auto_s == "s3" else
                                      "tcp-great-circle")  # fmt: skip
    given = strategy is not None or path is not None
    strategy = strategy or c_s
    path = "joint" if strategy == "s1" else (path or c_p)
    return Timing(m, strategy, path, "given" if given else why, controller)


def group_timings(job, machine: Machine, strategy, path, controller) -> list[Timing]:
    """The `Timing` of each group of ``job``: its section's, or the one given."""
    by_section: dict = {}
    return [
        by_section.setdefault(sec, resolve_timing(sec, machine, strategy, path, controller))
        for sec in job.sections
    ]


def _describe(timings: list[Timing]) -> dict:
    """The summary's timing keys: one value each when every group is timed alike, else the
    sections' values in first-seen order (joined by "+", the reasons by "; "), and
    ``sections``: runs of groups timed alike, ``groups`` [first, last] (1-based)."""

    def joined(attr: str, sep: str = "+") -> str:
        return sep.join(dict.fromkeys(getattr(t, attr) for t in timings))

    runs: list[dict] = []
    for g, t in enumerate(timings):
        if g and (t.key, t.reason) == (timings[g - 1].key, timings[g - 1].reason):
            runs[-1]["groups"][1] = g + 1
            continue
        runs.append({"groups": [g + 1, g + 1], "strategy": t.strategy, "path": t.path,
                     "controller": t.controller, "timing_reason": t.reason})  # fmt: skip
    return {"strategy": joined("strategy"), "path": joined("path"),
            "timing_reason": joined("reason", "; "), "controller": joined("controller"),
            "sections": runs}  # fmt: skip


def walk_times(timings: list[Timing], group_of: np.ndarray, nodes, walk, strategy=None,
               quiet: bool = True) -> np.ndarray:  # fmt: skip
    """Exact time of every move along ``walk`` (indices into ``nodes``), shape (len - 1,):
    each move timed as its destination's group runs (``timings[group]``; ``group_of`` maps a
    node to its group, shape (len(nodes),)); ``strategy`` replaces every group's (s4
    re-timing on the same paths)."""
    w = np.asarray(walk, dtype=np.int64)
    if w.size < 2:
        return np.zeros(0)
    ids: dict = {}
    kinds = np.array([ids.setdefault(t.key, len(ids)) for t in timings], dtype=np.int64)
    first = {k: timings[int(np.flatnonzero(kinds == k)[0])] for k in ids.values()}
    dest = kinds[group_of[w[1:]]]
    out = np.empty(w.size - 1)
    for k in np.unique(dest):
        t = first[int(k)]
        sel = np.flatnonzero(dest == k)
        out[sel] = move_times(t.machine, nodes, w[sel], w[sel + 1], strategy or t.strategy,
                              t.path, quiet=quiet)  # fmt: skip
    return out


def joint_warnings(machine: Machine, nodes, order, limit: int = 20) -> dict:
    """LinuxCNC drives joints beyond their ``[JOINT_*]`` limits without a word: every move
    along ``order`` that will (`holeseq.motion.linuxcnc.joint_excess`), the first ``limit``
    listed."""
    o = np.asarray(order)
    moves = []
    for k in range(o.size - 1):
        ex = joint_excess(machine, nodes[o[k]], nodes[o[k + 1]])
        if ex:
            ax, r = max(ex.items(), key=lambda kv: max(kv[1].values()))
            moves.append({"move": k + 1, "axis": ax, "velocity_ratio": r["velocity"],
                          "acceleration_ratio": r["acceleration"]})  # fmt: skip
    worst = max((max(m["velocity_ratio"], m["acceleration_ratio"]) for m in moves), default=0.0)
    return {"moves": len(moves), "worst_ratio": worst, "first": moves[:limit]}


def order_times(machine, nodes: np.ndarray, order, strategy: str, path: str) -> np.ndarray:
    """Exact time of every move along ``order`` (indices into ``nodes``), shape (len - 1,)."""
    o = np.asarray(order, dtype=np.int64)
    if o.size < 2:
        return np.zeros(0)
    return move_times(machine, nodes, o[:-1], o[1:], strategy, path, quiet=True)


@dataclass
class OptimizeResult:
    """What `optimize` found. ``summary`` holds the documented JSON keys."""

    summary: dict
    order: np.ndarray  # global hole order written
    original_order: np.ndarray
    poses: np.ndarray
    approach: np.ndarray | None
    original_move_s: np.ndarray  # per move, program order (approach move first, if any)
    optimized_move_s: np.ndarray
    strategy: str
    path: str
    machine: Machine
    interrupted: bool = False
    comparison: dict = field(default_factory=dict)
    time_optimal_move_s: np.ndarray | None = None  # s4, optimized order


def _resolve_end(spec: str, n: int, what: str) -> int | None:
    spec = spec.strip().lower()
    if spec in ("free", "program") and what == "start":
        return None
    if spec == "free":
        return None
    if spec.startswith("hole:"):
        try:
            k = int(spec[5:])
        except ValueError:
            raise InputError(f"--{what} {spec!r}: hole:N needs a hole number") from None
        if not 1 <= k <= n:
            raise InputError(f"--{what} {spec!r}: the program has holes 1..{n}")
        return k - 1
    choices = "program, free or hole:N" if what == "start" else "free or hole:N"
    raise InputError(f"--{what} {spec!r}: give {choices}")


def _group_matrix(machine, nodes, strategy, path, k, quiet):
    """The group's matrices (see the module docstring): ``E`` to search on (exact times of
    the k nearest, the s2 estimate elsewhere), ``B`` for the bound (exact times of the k
    nearest, lower bounds elsewhere), and which entries are exact."""
    n = nodes.shape[0]
    # cheap timings are exact everywhere; and the bound matrix keeps the axes' limits, which
    # LinuxCNC does not and s2 need not (it would be no bound for them)
    if n <= EXACT_MATRIX_LIMIT or strategy in ("s1", "s2", "linuxcnc"):
        H = time_matrix(machine, nodes, strategy, path, quiet=True)
        return H, H, np.ones((n, n), dtype=bool)
    B = bound_matrix(machine, nodes, path, quiet=True)
    E = time_matrix(machine, nodes, "s2", path, quiet=True)
    cand = candidate_times(machine, nodes, k=min(k, n - 1), strategy=strategy, path=path,
                           quiet=quiet)  # fmt: skip
    rows = np.repeat(np.arange(n), cand.k)
    cols = cand.neighbors.ravel()
    t = cand.times.ravel()
    for M in (B, E):
        M[rows, cols] = M[cols, rows] = t
    exact = np.zeros((n, n), dtype=bool)
    exact[rows, cols] = exact[cols, rows] = True
    np.fill_diagonal(exact, True)
    # an estimate below the bound would be a worse estimate than the bound
    np.maximum(E, B, out=E)
    return E, B, exact


LARGE_K = 10  # candidates per hole in a group above FULL_MATRIX_LIMIT


def _sequence_large(machine, nodes, start, time_limit, strategy, path, quiet):
    """A group above `FULL_MATRIX_LIMIT` holes (`holeseq.sequencing.sparse`): every hole's
    exact ``LARGE_K`` nearest by the joint-space time s1 (cheap to find, and below every
    limit-keeping strategy, so they also give a valid bound for s1, s3 and s4; 0 for the
    others), searched on the s2 estimate from the better of the program's order and a
    nearest-neighbour path. The order is timed exactly afterwards."""

    t0 = time.perf_counter()
    n = nodes.shape[0]
    cand = candidate_times(machine, nodes, k=min(LARGE_K, n - 1), strategy="s1",
                           path="joint", quiet=quiet)  # fmt: skip
    m_s = time.perf_counter() - t0
    initial = np.arange(n) if start is None else np.r_[start, np.delete(np.arange(n), start)]
    est = "s1" if strategy == "s1" else "s2"
    order, _ = sparse_search(cand, max(0.1, time_limit - m_s), start, strategy=est,
                             path="joint" if est == "s1" else path, initial=initial)  # fmt: skip
    lb = candidate_bound(cand) if strategy in ("s1", "s3", "s4") else 0.0
    return order, lb, Status.TIME_LIMIT, m_s


def _sequence_group(
    machine: Machine,
    nodes: np.ndarray,
    start: int | None,
    end: int | None,
    method: str,
    time_limit: float,
    seed: int,
    strategy: str,
    path: str,
    E: np.ndarray,
    B: np.ndarray,
    exact: np.ndarray,
    bound: bool = True,
) -> tuple[np.ndarray, float, Status, int, bool]:
    """Order of the rows of ``nodes`` (a start node among them if ``start`` is given). The
    search runs on ``E``; the moves the order uses are timed exactly into ``E`` and ``B``
    (shared with later calls); the lower bound comes from ``B``."""
    n = nodes.shape[0]
    if n == 1:
        return np.zeros(1, dtype=np.int64), 0.0, Status.OPTIMAL, 0, False
    if n <= DP_LIMIT and method == "best":
        method = "exact"  # small enough to be solved, not searched
    elif method == "best" and time_limit < BEST_MIN_S:
        method = "chained-2opt"  # fast-tsp spends ~0.09 s whatever its limit (measured)
    t0 = time.perf_counter()
    separate = E is not B
    # zigzag and nn-distance order by the holes' poses (and eq. (5.2) distances), not by E
    distance = weighted_distance(machine, nodes) if method == "nn-distance" else None
    r = solve(E, method, time_limit=time_limit * (0.8 if separate and bound else 1.0),
              seed=seed, start=start, end=end, bound=bound and not separate, poses=nodes,
              distance=distance)  # fmt: skip
    order = r.order
    rounds = 0
    problem = Problem(C=E, start=start, end=end)
    while rounds < 10:
        a, b = order[:-1], order[1:]
        todo = ~exact[a, b]
        if not todo.any():
            break
        t = pair_times(machine, nodes, a[todo], b[todo], strategy, path)
        for M in (E, B) if separate else (E,):
            M[a[todo], b[todo]] = M[b[todo], a[todo]] = t
        exact[a[todo], b[todo]] = exact[b[todo], a[todo]] = True
        order = polish(problem, order)
        rounds += 1
    lb = r.lower_bound
    status = r.status
    interrupted = r.interrupted
    bound_s = r.bound_s
    if separate and bound and not interrupted:
        pb = Problem(C=B, start=start, end=end)
        cost = pb.order_cost(order)
        left = max(0.005, time_limit - (time.perf_counter() - t0))
        tb = time.perf_counter()
        try:
            lb = min(lower_bound(pb, order, left), cost)
        except INTERRUPTS as exc:  # the order stands, without a bound
            if not is_interrupt(exc):
                raise
            lb, status, interrupted = np.nan, Status.TIME_LIMIT, True
        else:
            status = Status.OPTIMAL if cost <= lb * (1 + 2e-9) else status
        bound_s += time.perf_counter() - tb
    return order, lb, status, bound_s, interrupted


def _one_group(machine, poses, members, g, n_groups, prev, first_hole, last_hole, budget,
               method, seed, strategy, path, k, quiet, cache, pin_end=False):  # fmt: skip
    """Sequence group ``g`` (its holes ``members``) from ``prev`` (where the machine stands)
    in ``budget`` [s], its last hole kept last if ``pin_end``: (order of ``members``, bound,
    status, interrupted, matrix [s], search [s], large, of the search the bound's [s])."""
    sub = poses[members]
    s_local = None
    if prev is not None:
        sub = np.vstack([sub, prev])
        s_local = len(members)
    elif g == 0 and first_hole is not None:
        s_local = int(np.flatnonzero(members == first_hole)[0])
    e_local = None
    if g == n_groups - 1 and last_hole is not None:
        e_local = int(np.flatnonzero(members == last_hole)[0])
    elif pin_end:
        e_local = len(members) - 1
    tm = time.perf_counter()
    if sub.shape[0] > FULL_MATRIX_LIMIT and pin_end:
        # no fixed end in the sparse search: the program's order (a later group keeps an
        # axis where this group's last hole leaves it)
        return np.arange(len(members)), np.nan, Status.CONVERGED, False, 0.0, 0.0, True, 0.0
    if sub.shape[0] > FULL_MATRIX_LIMIT:
        if e_local is not None:
            raise InputError(f"--end is not supported in a group of more than "
                             f"{FULL_MATRIX_LIMIT} holes")  # fmt: skip
        o, lb, st, m_s = _sequence_large(machine, sub, s_local, budget, strategy, path, quiet)
        s_s, intr, large, b_s = time.perf_counter() - tm - m_s, False, True, 0.0
    else:
        E, B, exact = _group_matrix(machine, sub, strategy, path, k, quiet)
        m_s = time.perf_counter() - tm
        ts = time.perf_counter()
        o, lb, st, b_s, intr = _sequence_group(machine, sub, s_local, e_local, method, budget,
                                               seed, strategy, path, E, B, exact)  # fmt: skip
        s_s, large = time.perf_counter() - ts, False
        cache.append((sub, s_local, E, B, exact))
    free = e_local is None and (prev is not None or s_local is None)
    if intr and free:
        # interrupted: the best order so far, or the program's where that is faster
        mine = (
            np.arange(len(members))
            if prev is None
            else np.r_[len(members), np.arange(len(members))]
        )
        if (
            order_times(machine, sub, mine, strategy, path).sum()
            < order_times(machine, sub, o, strategy, path).sum()
        ):
            o = mine
    if prev is not None:
        o = o[o != len(members)]
    return o, lb, st, intr, m_s, s_s, large, b_s


def optimize(
    job,
    machine: Machine,
    *,
    strategy: str | None = None,
    path: str | None = None,
    method: str = "best",
    time_limit: float = 30.0,
    start: str = "program",
    end: str = "free",
    seed: int = 0,
    k: int = 16,
    quiet: bool = False,
    compare: bool = False,
    time_optimal: bool = False,
    controller: str | None = None,
) -> OptimizeResult:
    """Re-order ``job``'s holes (within their groups) to minimise the travel time.

    Parameters
    ----------
    job : Program or HoleList
    machine : Machine
    strategy, path : str, optional
        Default: `choose_timing` from the program.
    method : str
        Sequencer (`holeseq.sequencing.METHODS`).
    time_limit : float
        [s] of search, shared by the groups in proportion to their size.
    start : "program", "free" or "hole:N"
        ``program``: the move from the header's last positioning to the first hole counts.
    end : "free" or "hole:N"
    compare : bool
        Also time the zig-zag, eq. (5.2) nearest-neighbour and chained 2-opt orders (report).
    time_optimal : bool
        Also re-time the written order with s4 on the same path (`holeseq.costs.retime`): what a
        time-optimal controller would take (``time_optimal_travel_s``).
    controller : str, optional
        A controller model of `holeseq.machine.controllers` (default: from the program).
    """
    t_all = time.perf_counter()
    check_choice(method, METHODS, "method", InputError)
    timings = group_timings(job, machine, strategy, path, controller)
    machine, strategy, path = timings[0].machine, timings[0].strategy, timings[0].path
    poses = hole_poses(job, machine)
    n = poses.shape[0]
    lines = job.lines
    machine.check_reach(poses, lines, job.path)
    groups = job.groups
    approach = None
    if start.strip().lower() == "program":
        a = approach_pose(job, machine)
        approach = None if a is None else a[0]
    first_hole = _resolve_end(start, n, "start")
    last_hole = _resolve_end(end, n, "end")
    if first_hole is not None and first_hole not in groups[0]:
        raise InputError(f"--start hole:{first_hole + 1} is not in the first group")
    if last_hole is not None and last_hole not in groups[-1]:
        raise InputError(f"--end hole:{last_hole + 1} is not in the last group")

    # the planner's order, exactly timed
    nodes_all = poses if approach is None else np.vstack([poses, approach])
    group_of = _group_of(groups, nodes_all.shape[0])
    prog_order = np.concatenate(groups)
    walk = prog_order if approach is None else np.concatenate([[n], prog_order])
    t0 = time.perf_counter()
    original_moves = walk_times(timings, group_of, nodes_all, walk)

    order_parts: list[np.ndarray] = []
    lb_total = 0.0
    statuses = []
    interrupted = False
    solve_s = 0.0
    matrix_s = time.perf_counter() - t0
    prev = approach
    cache: list = []
    large = False
    solved_any = False
    holes_left = n
    bound_s = 0.0
    for g, members in enumerate(groups):
        # an interrupt swallowed inside compiled code still stops the search here
        interrupted = interrupted or interrupt_pending()
        if interrupted:  # keep the program's order for the groups not reached
            order_parts.append(members)
            continue
        # one budget for all groups, of search time (the matrices are not counted): each
        # group gets its share of what the groups before it left, less every group's fixed
        # cost (its bound's set-up), so that many small groups keep to the limit too
        left = time_limit - solve_s - GROUP_OVERHEAD_S * (len(groups) - g)
        budget = max(1e-3, left * len(members) / holes_left)
        holes_left -= len(members)
        tg = timings[g]
        try:
            o, lb, st, intr, m_s, s_s, is_large, b_s = _one_group(
                tg.machine, poses, members, g, len(groups), prev, first_hole, last_hole,
                budget, method, seed, tg.strategy, tg.path, k, quiet, cache,
                g in job.pinned_last,
            )  # fmt: skip
        except INTERRUPTS as exc:  # Ctrl-C / SIGTERM outside the search: this group as it was
            if not is_interrupt(exc):
                raise
            interrupted = True
            order_parts.append(members)
            continue
        matrix_s += m_s
        solve_s += s_s
        bound_s += b_s
        large = large or is_large
        solved_any = True
        interrupted = interrupted or intr
        order_parts.append(members[o])
        lb_total += lb if np.isfinite(lb) else 0.0  # a group without a bound adds none
        statuses.append(st)
        prev = poses[members[o[-1]]]
    interrupted = interrupted or interrupt_pending()
    if interrupted and not solved_any:
        raise KeyboardInterrupt  # no group was sequenced: nothing to write
    order = np.concatenate(order_parts)
    walk = order if approach is None else np.concatenate([[n], order])
    optimized_moves = walk_times(timings, group_of, nodes_all, walk)
    # the moves between groups go from one group's last hole to the next's first; the bound
    # holds for each group from where the previous one ended, so the sum is a bound
    orig = float(original_moves.sum())
    opt = float(optimized_moves.sum())
    if opt > orig:
        # never hand back a slower program, interrupted or not: the planner's order is a valid
        # answer too
        order, optimized_moves, opt = prog_order, original_moves, orig
    firing = float(job.firing_time_s)
    unknown = int(job.firing_unknown)  # holes whose dwell time is not known
    summary = {
        "holes": int(n),
        "groups": len(groups),
        **_describe(timings),
        "original_travel_s": orig,
        "optimized_travel_s": opt,
        "reduction_pct": 100.0 * (orig - opt) / orig if orig > 0 else 0.0,
        "lower_bound_s": float(min(lb_total, opt)),
        # the bound may exceed the order's time by rounding, never by more: the gap is >= 0
        "gap_pct": 100.0 * max(0.0, opt - lb_total) / lb_total if lb_total > 0 else None,
        "firing_time_s": firing,
        "firing_unknown_holes": unknown,
        "original_cycle_s": None if unknown else orig + firing,
        "optimized_cycle_s": None if unknown else opt + firing,
        "time_optimal_travel_s": None,
        "time_optimal_pct": None,
        "matrix_s": matrix_s,
        "solve_s": solve_s,
        "bound_s": bound_s,  # of solve_s: the lower bounds' seconds
        "method": method,
        "status": [s.value for s in statuses],
        # what ended the search: the clock (results may differ run to run), or the methods
        # themselves (converged or proven optimal: the same seed gives the same order)
        "stopped_by": "interrupt"
        if interrupted
        else "time-limit"
        if any(st == Status.TIME_LIMIT for st in statuses)
        else "search",
        "interrupted": interrupted,
        "verified": False,
        "output": None,
        "elapsed_s": None,
    }
    res = OptimizeResult(summary, order, prog_order, poses, approach, original_moves,
                         optimized_moves, strategy, path, machine, interrupted)  # fmt: skip
    if time_optimal and not interrupted:
        try:
            s4 = walk_times(timings, group_of, nodes_all, walk, strategy="s4", quiet=quiet)
        except INTERRUPTS as exc:
            if not is_interrupt(exc):
                raise
            res.interrupted = summary["interrupted"] = True
        else:
            res.time_optimal_move_s = s4
            summary["time_optimal_travel_s"] = float(s4.sum())
            summary["time_optimal_pct"] = 100.0 * (opt - s4.sum()) / opt if opt > 0 else 0.0
    if compare and not res.interrupted and not large:
        try:
            res.comparison = _compare(timings, poses, approach, groups,
                                      min(10.0, 0.2 * time_limit + 1.0), seed, cache)  # fmt: skip
        except INTERRUPTS as exc:  # the order stands; the report goes without the comparison
            if not is_interrupt(exc):
                raise
            res.interrupted = summary["interrupted"] = True
        else:
            res.comparison["planner"] = orig
            res.comparison["best"] = opt
            res.comparison["lower bound"] = summary["lower_bound_s"]
    if strategy == "linuxcnc":
        summary["joint_limit_warnings"] = joint_warnings(machine, nodes_all, walk)
    summary["elapsed_s"] = time.perf_counter() - t_all
    return res


def _compare(timings, poses, approach, groups, budget, seed, cache) -> dict:
    """Travel times of the other methods' orders on this part, each group on its own and from
    the same start as the written order (``cache``: the groups' nodes and matrices)."""
    n = poses.shape[0]
    nodes_all = poses if approach is None else np.vstack([poses, approach])
    group_of = _group_of(groups, nodes_all.shape[0])
    out = {}
    for name in ("zigzag", "nn-distance", "chained-2opt"):
        parts = []
        for g, (members, (sub, s_local, E, B, exact)) in enumerate(zip(groups, cache, strict=True)):
            machine, strategy, path = timings[g].machine, timings[g].strategy, timings[g].path
            m = len(members)
            if m == 1:
                parts.append(members)
                continue
            if name == "chained-2opt":
                o, *_ = _sequence_group(machine, sub, s_local, None, name, budget * m / n,
                                        seed, strategy, path, E, B, exact, bound=False)  # fmt: skip
                o = o[o != m]
            else:
                dist = weighted_distance(machine, poses[members]) if name == "nn-distance" else None
                o = solve(np.zeros((m, m)), name, poses=poses[members], distance=dist,
                          time_limit=1.0, bound=False).order  # fmt: skip
            parts.append(members[o])
        order = np.concatenate(parts)
        walk = order if approach is None else np.concatenate([[n], order])
        out[name] = float(walk_times(timings, group_of, nodes_all, walk).sum())
    return out


def _group_of(groups: list[np.ndarray], n_nodes: int) -> np.ndarray:
    """Group of every node, shape (n_nodes,): the holes' groups; a node past the holes (the
    approach) is only ever a move's start, its entry is 0."""
    out = np.zeros(n_nodes, dtype=np.int64)
    for g, members in enumerate(groups):
        out[members] = g
    return out


def estimate(job, machine: Machine, *, strategy: str | None = None, path: str | None = None,
             start: str = "program", controller: str | None = None) -> dict:  # fmt: skip
    """Cycle-time estimate of the program as it stands: travel (program order) + firing."""
    timings = group_timings(job, machine, strategy, path, controller)
    machine, strategy = timings[0].machine, timings[0].strategy
    poses = hole_poses(job, machine)
    machine.check_reach(poses, job.lines, job.path)
    approach = None
    if start == "program":
        a = approach_pose(job, machine)
        approach = None if a is None else a[0]
    n = poses.shape[0]
    nodes = poses if approach is None else np.vstack([poses, approach])
    order = np.concatenate(job.groups)
    walk = order if approach is None else np.concatenate([[n], order])
    moves = walk_times(timings, _group_of(job.groups, nodes.shape[0]), nodes, walk)
    travel = float(moves.sum())
    firing = float(job.firing_time_s)
    unknown = int(job.firing_unknown)
    k = int(np.argmax(moves)) if moves.size else 0
    return {
        "holes": int(n),
        "groups": len(job.groups),
        **_describe(timings),
        "travel_s": travel,
        "firing_time_s": firing,
        "firing_unknown_holes": unknown,
        "cycle_s": None if unknown else travel + firing,
        "moves": int(moves.size),
        "mean_move_s": float(moves.mean()) if moves.size else 0.0,
        "slowest_move_s": float(moves.max()) if moves.size else 0.0,
        "slowest_move_index": k,
        **(
            {"joint_limit_warnings": joint_warnings(machine, nodes, walk)}
            if strategy == "linuxcnc"
            else {}
        ),
    }
