"""The main job: from the planner's program to a shorter one, verified, with its numbers.

Pipeline: read -> reach check -> travel times -> time of the planner's order -> sequence each
group -> write -> verify -> summary (and report).

Travel times for sequencing. A full s3 matrix of a 1500-hole part is a million s3 moves; the
order needs only short ones. So each group gets two matrices, both exact for every hole's k
nearest holes (by the s2 estimate, `groups._exact_neighbours`): one to search on, with the s2
estimate elsewhere; one for the bound, with lower bounds elsewhere (the larger of the
joint-space time s1 and the velocity-limited time along the path, `matrix.bound_matrix`;
between groups s1 where no order is likely to cross, `groups._cross_bounds`). The sequencer
works on the first; every move of the order it returns is then timed exactly, written into
both, and the order polished again, until every move it uses is exact. The lower bound of the
second (`sequencing.lower_bound`) is a valid lower bound of the true problem (no entry exceeds
the true time), and the reported travel time is the exact time of the written order. On large
groups the bound runs alongside the search (fast-tsp in a thread of its own,
`sequencing.heuristics.ALONGSIDE_HOLES`), not after it; the search starts after the LP's
first rounds (`groups.SEARCH_AFTER_ROUNDS`), on the costs they timed exactly.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from holeseq.costs import weighted_distance
from holeseq.errors import INTERRUPTS, InputError, check_choice, interrupt_pending, is_interrupt
from holeseq.machine import approach_pose, control_chosen, follow_control, hole_poses
from holeseq.machine.controllers import between_blocks_s
from holeseq.machine.model import Machine
from holeseq.nc import Program
from holeseq.pipeline.configurations import (
    choosable,
    choose_along,
    choose_bound,
    rotary_candidates,
)
from holeseq.pipeline.groups import (
    EXACT_NEIGHBOURS,
    GROUP_OVERHEAD_S,
    JOINT_LIMIT,
    _search_group,
    sequence_group,
)
from holeseq.pipeline.timing import (
    Timing,
    describe_timings,
    group_of,
    group_timings,
    joint_warnings,
    walk_times,
)
from holeseq.sequencing import METHODS, Status, solve

__all__ = ["AUTO_BASE_S", "AUTO_MAX_S", "AUTO_PER_HOLE_S", "OptimizeResult", "auto_time_limit",
           "optimize"]  # fmt: skip

# The default search time: the order is final within about a second on parts of 1500 holes
# and the bound a few tenths of a percent from it within a few (bench/quality.py), so the
# planner waits what the part needs, not a fixed half minute: 3 s + 2 ms a hole (the
# bundled panel: 6 s), at most 30 s
AUTO_BASE_S = 3.0
AUTO_PER_HOLE_S = 0.002
AUTO_MAX_S = 30.0


def auto_time_limit(holes: int) -> float:
    """The default search time [s] for a part of ``holes`` holes."""
    return min(AUTO_MAX_S, AUTO_BASE_S + AUTO_PER_HOLE_S * holes)


@dataclass
class OptimizeResult:
    """What `optimize` found: the orders, the move times, how each group was timed, and the
    search's figures; `summary` is the JSON (the documented keys, in their order)."""

    order: np.ndarray  # global hole order written
    original_order: np.ndarray
    poses: np.ndarray
    approach: np.ndarray | None
    original_move_s: np.ndarray  # per move, program order (approach move first, if any)
    optimized_move_s: np.ndarray
    timings: list[Timing]  # per group
    groups: int
    method: str
    lower_bound_s: float  # the groups' bounds summed (groups without a bound add none)
    statuses: list[Status]
    stopped_by: str  # what ended the search: "interrupt", "time-limit" or "search"
    firing_time_s: float
    firing_unknown_holes: int
    matrix_s: float
    solve_s: float
    bound_s: float  # of solve_s: the lower bounds' seconds
    interrupted: bool = False
    comparison: dict = field(default_factory=dict)
    time_optimal_move_s: np.ndarray | None = None  # s4, optimized order
    joint_limit_warnings: dict | None = None  # LinuxCNC: moves beyond the joints' limits
    elapsed_s: float | None = None
    between_blocks_s: float = 0.0  # the control's time between blocks (the same either order)
    time_limit_s: float | None = None  # the search's budget (given, or `auto_time_limit`)
    configurations: str = "program"  # the rotary solutions: as programmed, or chosen
    rotary: dict = field(default_factory=dict)  # hole -> (r1, r2) [deg] where chosen otherwise
    configuration_alternatives: int = 0  # holes with more than one rotary solution
    program_configurations_travel_s: float | None = None  # the first order, as programmed
    write_axes: bool = False  # tool vectors written as rotary axis positions
    axes_written: dict = field(default_factory=dict)  # hole -> (r1, r2) [deg]: its vector's
    control_chosen: int = 0  # holes whose rotary positions the control chooses (in order)

    @property
    def machine(self) -> Machine:
        """The machine as the first group's controller model sees it."""
        return self.timings[0].machine

    @property
    def strategy(self) -> str:
        return self.timings[0].strategy

    @property
    def path(self) -> str:
        return self.timings[0].path

    def summary(self) -> dict:
        """The JSON summary: holes, groups, timing, travel before/after, bound and gap,
        firing and cycle, the search's seconds and status (``verified`` and ``output`` are
        the writer's to set)."""
        orig = float(self.original_move_s.sum())
        opt = float(self.optimized_move_s.sum())
        lb = self.lower_bound_s
        unknown = self.firing_unknown_holes
        firing = self.firing_time_s
        s4 = self.time_optimal_move_s
        out = {
            "holes": int(self.poses.shape[0]),
            "groups": self.groups,
            **describe_timings(self.timings),
            "original_travel_s": orig,
            "optimized_travel_s": opt,
            "reduction_pct": 100.0 * (orig - opt) / orig if orig > 0 else 0.0,
            "lower_bound_s": float(min(lb, opt)),
            # the bound may exceed the order's time by rounding, never by more: the gap is >= 0
            "gap_pct": 100.0 * max(0.0, opt - lb) / lb if lb > 0 else None,
            "firing_time_s": firing,
            "firing_unknown_holes": unknown,
            "between_blocks_s": self.between_blocks_s,
            "original_cycle_s": None if unknown else orig + firing + self.between_blocks_s,
            "optimized_cycle_s": None if unknown else opt + firing + self.between_blocks_s,
            "time_optimal_travel_s": None if s4 is None else float(s4.sum()),
            "time_optimal_pct": None
            if s4 is None
            else (100.0 * (opt - s4.sum()) / opt if opt > 0 else 0.0),
            "matrix_s": self.matrix_s,
            "solve_s": self.solve_s,
            "bound_s": self.bound_s,
            "time_limit_s": self.time_limit_s,
            "configurations": self.configurations,
            "configurations_changed": len(self.rotary),
            "configuration_alternatives": self.configuration_alternatives,
            "program_configurations_travel_s": self.program_configurations_travel_s,
            "write_axes": self.write_axes,
            "control_chosen_holes": self.control_chosen,
            "method": self.method,
            "status": [st.value for st in self.statuses],
            # the clock (results may differ run to run), or the methods themselves (converged
            # or proven optimal: the same seed gives the same order)
            "stopped_by": self.stopped_by,
            "interrupted": self.interrupted,
            "verified": False,
            "output": None,
            "elapsed_s": self.elapsed_s,
        }
        if self.joint_limit_warnings is not None:
            out["joint_limit_warnings"] = self.joint_limit_warnings
        return out


@dataclass(frozen=True)
class _Setup:
    """The job on this machine, before any search: how each group is timed, the holes' poses
    (and the approach's, appended as the last node), the fixed first and last holes."""

    timings: list[Timing]
    poses: np.ndarray  # (n, 5)
    approach: np.ndarray | None
    groups: list[np.ndarray]
    first_hole: int | None
    last_hole: int | None
    nodes: np.ndarray  # poses, and the approach as node n
    node_group: np.ndarray
    program_order: np.ndarray

    def walk(self, order: np.ndarray) -> np.ndarray:
        """The nodes visited by ``order``: from the approach, if there is one."""
        n = self.poses.shape[0]
        return order if self.approach is None else np.concatenate([[n], order])


@dataclass
class _Search:
    """What sequencing the groups gave."""

    order: np.ndarray
    lower_bound_s: float
    statuses: list[Status]
    interrupted: bool
    matrix_s: float
    solve_s: float
    bound_s: float
    large: bool
    cache: list  # the groups' nodes and matrices, for the comparison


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


def optimize(
    job,
    machine: Machine,
    *,
    strategy: str | None = None,
    path: str | None = None,
    method: str = "best",
    time_limit: float | None = None,
    start: str = "program",
    end: str = "free",
    seed: int = 0,
    k: int = EXACT_NEIGHBOURS,
    quiet: bool = False,
    compare: bool = False,
    time_optimal: bool = False,
    controller: str | None = None,
    configurations: str = "program",
    write_axes: bool = False,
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
    time_limit : float, optional
        [s] of search, shared by the groups in proportion to their size; default
        `auto_time_limit` of the part's holes.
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
    configurations : "program" or "choose"
        ``choose``: every hole's rotary solution too (`holeseq.pipeline.configurations`):
        the order searched on the programmed solutions and the cheapest solutions along it;
        the same from one branch of the tilting axis for every hole (`_one_branch`), then
        from the best choice so far; the best of the three; the bound over every order and solution
        (`choose_bound`). The time limit goes 40 / 20 / 20 % to the searches, 20 % to the
        bound.
    write_axes : bool
        Write Sinumerik tool vectors (``A3 B3 C3``) as the rotary axis positions timed (and,
        with ``choose``, chosen). Otherwise the control chooses them (`control_chosen`), and
        they follow the order: the written order is timed at the positions it takes along it
        (each nearest the previous hole's), and where it has a choice the bound holds for
        every choice (`choose_bound`, 20 % of the time limit).
    """
    t_all = time.perf_counter()
    check_choice(method, METHODS, "method", InputError)
    check_choice(configurations, CONFIGURATIONS, "configurations", InputError)
    if time_limit is None:
        time_limit = auto_time_limit(job.n_holes)
    setup = _setup(job, machine, strategy, path, controller, start, end)
    m = setup.timings[0].machine
    written = _axes_written(job, m, write_axes)
    ctrl = control_chosen(job) & ~written
    t0 = time.perf_counter()
    original_moves = walk_times(setup.timings, setup.node_group, setup.nodes,
                                setup.walk(setup.program_order))  # fmt: skip
    choose = configurations == "choose"
    # holes the control places: a bound over every choice it has
    ctrl_cand = rotary_candidates(job, m, setup.poses, holes=ctrl) if ctrl.any() else None
    ctrl_bound = ctrl_cand is not None and ctrl_cand.alternatives > 0
    share = CHOOSE_FIRST_SHARE if choose else 1.0 - CONTROL_BOUND_SHARE if ctrl_bound else 1.0
    search = _sequence_groups(job, setup, method, time_limit * share, seed, k, quiet,
                              time.perf_counter() - t0)  # fmt: skip
    chosen = None
    if choose and not search.interrupted:
        chosen = _choose(job, setup, search, method, time_limit, seed, k, quiet,
                         choosable(job, m, write_axes), ctrl)  # fmt: skip
        setup, search = chosen.setup, chosen.search
    elif ctrl_bound and not search.interrupted:
        lb = _bound_over(setup, ctrl_cand, search.order, CONTROL_BOUND_SHARE * time_limit)
        search = replace(search, lower_bound_s=lb.bound, bound_s=search.bound_s + lb.seconds,
                         solve_s=search.solve_s + lb.seconds)  # fmt: skip
    order = search.order
    program_setup = setup if chosen is None else chosen.program_setup
    start_rotary = _control_start(job, m)
    if ctrl.any():  # as the control drills them in this order
        setup = _with_poses(setup, follow_control(m, setup.poses, ctrl, order, start_rotary))
    optimized_moves = walk_times(setup.timings, setup.node_group, setup.nodes, setup.walk(order))
    # groups sequenced jointly (one run, the usual case) have one bound, valid for every
    # order; a run after another has the bound of a path from any of its holes (or from the
    # program's own pinned end): the sum bounds every order
    if optimized_moves.sum() > original_moves.sum():
        # never hand back a slower program, interrupted or not: the planner's order is a valid
        # answer too
        order, optimized_moves = setup.program_order, original_moves
        setup = program_setup
        if chosen is not None:  # with the programmed solutions (the bound still holds)
            chosen = replace(chosen, rotary={})
    statuses = search.statuses
    res = OptimizeResult(
        order, setup.program_order, setup.poses, setup.approach, original_moves,
        optimized_moves, setup.timings, len(setup.groups), method, search.lower_bound_s,
        statuses,
        "interrupt" if search.interrupted
        else "time-limit" if any(st == Status.TIME_LIMIT for st in statuses)
        else "search",
        float(job.firing_time_s), int(job.firing_unknown), search.matrix_s, search.solve_s,
        search.bound_s, search.interrupted,
    )  # fmt: skip
    res.time_limit_s = float(time_limit)
    res.configurations = configurations
    if chosen is not None:
        res.rotary = chosen.rotary
        res.configuration_alternatives = chosen.alternatives
        res.program_configurations_travel_s = chosen.program_travel
        res.lower_bound_s = chosen.lower_bound
    res.write_axes = bool(write_axes)
    res.axes_written = {int(i): (float(setup.poses[i, 3]), float(setup.poses[i, 4]))
                        for i in np.flatnonzero(written)}  # fmt: skip
    res.control_chosen = int(ctrl.sum())
    res.between_blocks_s = between_blocks_s(setup.timings[0].controller, setup.timings[0].machine,
                                            job.dwell_blocks)  # fmt: skip
    _extras(res, setup, search, time_optimal, compare, time_limit, seed, quiet)
    res.elapsed_s = time.perf_counter() - t_all
    return res


CONFIGURATIONS = ("program", "choose")
# of the time limit, where the control chooses some holes' rotary positions among several
# (tool vectors): the bound over every choice (the search has the rest)
CONTROL_BOUND_SHARE = 0.2


def _axes_written(job, machine: Machine, write_axes: bool) -> np.ndarray:
    """The holes whose tool vector is written as rotary axis positions, shape (n,); an ISO
    program's vectors (G43.5 I J K) cannot be: its rotary words need G43.4."""
    if not write_axes or not isinstance(job, Program):
        return np.zeros(job.n_holes, dtype=bool)
    vec = np.array([h.orientation == "vector" for h in job.holes], dtype=bool)
    if vec.any() and job.dialect != "sinumerik":
        h = job.holes[int(np.argmax(vec))]
        raise InputError(
            "--write-axes: an ISO program's tool vectors (G43.5 I J K) stay as written: "
            "rotary axis words need G43.4",
            path=job.path, line=job.blocks[h.motion].line,
        )  # fmt: skip
    return choosable(job, machine, True) & vec


def _control_start(job, machine: Machine) -> np.ndarray | None:
    """Where the rotary axes stand before the first hole [deg] (2,), or None: the control's
    choice for the first hole it places is the solution nearest there."""
    a = approach_pose(job, machine)
    return None if a is None else a[0][3:]


@dataclass(frozen=True)
class _Bound:
    bound: float
    seconds: float


def _bound_over(setup: _Setup, cand, order: np.ndarray, budget: float) -> _Bound:
    """`choose_bound` over the candidates ``cand`` for ``setup``'s groups and ends."""
    t = setup.timings[0]
    n = setup.poses.shape[0]
    tb = time.perf_counter()
    lb = choose_bound(t.machine, cand, setup.node_group[:n], setup.approach, order, t.strategy,
                      t.path, max(0.05, budget),
                      first=setup.first_hole if setup.approach is None else None,
                      last=setup.last_hole)  # fmt: skip
    return _Bound(lb, time.perf_counter() - tb)


# of the time limit with ``choose``: the first search's (on the programmed solutions: where
# none changes, the order is as good as without), each later one's; the bound has the rest
CHOOSE_FIRST_SHARE = 0.4
CHOOSE_SHARE = 0.2


@dataclass(frozen=True)
class _Chosen:
    """What choosing the rotary solutions gave: the setup at the chosen poses and the search
    whose order is written, the holes moved to other solutions, the bound over every order
    and solution, the first order's travel with the programmed solutions."""

    setup: _Setup
    program_setup: _Setup
    search: _Search
    rotary: dict
    alternatives: int
    lower_bound: float
    program_travel: float


def _with_poses(setup: _Setup, poses: np.ndarray) -> _Setup:
    nodes = poses if setup.approach is None else np.vstack([poses, setup.approach])
    return replace(setup, poses=poses, nodes=nodes)


def _choose(job, setup: _Setup, search: _Search, method, time_limit, seed, k, quiet,
            holes: np.ndarray, ctrl: np.ndarray) -> _Chosen:  # fmt: skip
    """`optimize`'s ``configurations="choose"`` after the first search (see there): the
    solutions of ``holes`` (n,) chosen, the bound over those and the ones the control
    chooses (``ctrl`` (n,))."""
    t = setup.timings[0]
    m = t.machine
    cand = rotary_candidates(job, m, setup.poses, holes=holes)
    walk = setup.walk(search.order)
    program_travel = float(walk_times(setup.timings, setup.node_group, setup.nodes, walk).sum())
    choice, cost = choose_along(m, cand, search.order, setup.approach, t.strategy, t.path)
    best, total = search, search
    # the next searches start from one branch for every hole (`_one_branch`: the program's
    # may alternate hole by hole, and an order searched on those keeps them), then from the
    # best choice so far
    ref = setup.poses[0, 3:] if setup.approach is None else setup.approach[3:]
    starts = [_one_branch(setup, cand, search.order, ref), None]
    while cand.alternatives and starts and not total.interrupted:
        start_choice = starts.pop(0)
        poses = cand.choose(choice if start_choice is None else start_choice)
        again = _sequence_groups(job, _with_poses(setup, poses), method,
                                 CHOOSE_SHARE * time_limit, seed, k, quiet, 0.0)  # fmt: skip
        total = replace(total, matrix_s=total.matrix_s + again.matrix_s,
                        solve_s=total.solve_s + again.solve_s,
                        bound_s=total.bound_s + again.bound_s,
                        interrupted=again.interrupted)  # fmt: skip
        if not again.interrupted:
            c2, cost2 = choose_along(m, cand, again.order, setup.approach, t.strategy, t.path)
            if cost2 < cost:
                choice, cost, best = c2, cost2, again
    best = replace(best, matrix_s=total.matrix_s, solve_s=total.solve_s, bound_s=total.bound_s,
                   interrupted=total.interrupted)  # fmt: skip
    poses = cand.choose(choice)
    changed = np.flatnonzero(np.any(poses[:, 3:] != setup.poses[:, 3:], axis=1))
    rotary = {int(i): (float(poses[i, 3]), float(poses[i, 4])) for i in changed}
    bcand = rotary_candidates(job, m, setup.poses, holes=holes | ctrl) if ctrl.any() else cand
    if not bcand.alternatives:  # nothing to choose: the search's own bound is the bound
        return _Chosen(setup, setup, best, rotary, 0, search.lower_bound_s, program_travel)
    lb = _bound_over(setup, bcand, best.order,
                     (1.0 - CHOOSE_FIRST_SHARE - 2 * CHOOSE_SHARE) * time_limit)  # fmt: skip
    best = replace(best, bound_s=best.bound_s + lb.seconds, solve_s=best.solve_s + lb.seconds)
    return _Chosen(_with_poses(setup, poses), setup, best, rotary, cand.alternatives, lb.bound,
                   program_travel)  # fmt: skip


def _one_branch(setup: _Setup, cand, order: np.ndarray, ref) -> np.ndarray:
    """The second search's solutions (n,): one sign of the tilting axis for all
    (`RotaryCandidates.branches`), the one drilling ``order`` faster; else every hole's
    nearest the start's (``ref`` (2,) [deg]). Not the best poses in themselves, but a search
    on them and the cheapest choice along its order leave the programmed ones' basin: a ring
    of 500 tool vectors on the head-table machine, 10 s: 142.9 s from the nearest ones (the
    best of their own orders: 141.6 s or more), 130.3 s from one branch (155.2 s or more)."""
    t = setup.timings[0]
    choices = cand.branches(ref, t.machine.modulo)
    if not choices:
        return cand.nearest(ref, t.machine.modulo)
    walk = setup.walk(order)

    def travel(choice):
        s = _with_poses(setup, cand.choose(choice))
        return float(walk_times(s.timings, s.node_group, s.nodes, walk).sum())

    return min(choices, key=travel)


def _setup(job, machine, strategy, path, controller, start, end) -> _Setup:
    """Timings, poses, approach and fixed ends of ``job``; reach checked."""
    timings = group_timings(job, machine, strategy, path, controller)
    machine = timings[0].machine
    poses = hole_poses(job, machine)
    n = poses.shape[0]
    machine.check_reach(poses, job.lines, job.path)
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
    nodes = poses if approach is None else np.vstack([poses, approach])
    return _Setup(timings, poses, approach, groups, first_hole, last_hole, nodes,
                  group_of(groups, nodes.shape[0]), np.concatenate(groups))  # fmt: skip


# sequencers that order by the costs, and so can keep groups in order (`solve`'s clusters)
JOINT_METHODS = ("best", "chained-2opt", "two-opt", "nn", "exact")


# below this budget a hole [s], groups are sequenced one at a time: a joint search of
# thousands of holes then gets too little time (300 groups of 20 holes at 1 s: 12 081 s of
# travel jointly, 9 813 s one at a time; at 3 s 9 548 s against 9 692 s; 60 groups of 20 at
# 1 s 1 910 s against 1 937 s; 2 cores, measured)
JOINT_MIN_S_PER_HOLE = 3e-4
# and a joint run's fixed costs grow with its square (fast-tsp's integer matrix, the LP's
# first round: ~3e-8 N^2 s each, several of them): a run of n holes needs about this x n^2 [s]
# of its budget, so runs hold at most (budget a hole) / this holes (300 groups of 20 at 3 s:
# runs of 3000 holes took 4.5 s and proved 31 %; the bundled panel joins up to 1 s)
JOINT_S_PER_HOLE_SQUARED = 3e-7
# groups in one run: each boundary is a cluster the LP bound must learn (a cut a boundary),
# and with many its first rounds prove little (300 groups of 20 at 3 s, runs of 83 groups:
# bound 1 593 s against 9 543 s of travel, 10.5 % from it in runs of 16; 60 groups of 20 in
# runs of 16 within 0.4 % at 1 and 3 s, 0.1 % in one run: bench/timelimit.py, 2 cores)
JOINT_MAX_GROUPS = 16


def _runs(job, setup: _Setup, method: str, time_limit: float = np.inf) -> list[list[int]]:
    """The groups in runs sequenced jointly (`holeseq.sequencing.clusters`): consecutive
    groups timed alike, where the earlier one's last hole may change (not pinned), up to
    `JOINT_LIMIT` holes in all, when and as far as the budget allows
    (`JOINT_MIN_S_PER_HOLE`, `JOINT_S_PER_HOLE_SQUARED`, `JOINT_MAX_GROUPS`); every group its
    own run for methods that order by position."""
    runs: list[list[int]] = []
    size = 0
    per_hole = time_limit / max(setup.poses.shape[0], 1)
    joint = per_hole >= JOINT_MIN_S_PER_HOLE
    most = min(JOINT_LIMIT, per_hole / JOINT_S_PER_HOLE_SQUARED)
    for g, members in enumerate(setup.groups):
        prev = runs[-1][-1] if runs else None
        if (
            prev is not None
            and joint
            and method in JOINT_METHODS
            and prev not in job.pinned_last
            and setup.timings[prev].key == setup.timings[g].key
            and size + len(members) <= most
            and len(runs[-1]) < JOINT_MAX_GROUPS
        ):
            runs[-1].append(g)
            size += len(members)
        else:
            runs.append([g])
            size = len(members)
    return runs


def _sequence_groups(job, setup: _Setup, method, time_limit, seed, k, quiet,
                     matrix_s: float) -> _Search:  # fmt: skip
    """Every run of groups in turn (`_runs`), from where the previous one ended, in one
    shared budget; an interrupt keeps the program's order for the groups not reached."""
    groups, poses, timings = setup.groups, setup.poses, setup.timings
    order_parts: list[np.ndarray] = []
    lb_total = 0.0
    statuses = []
    interrupted = False
    solve_s = 0.0
    prev = setup.approach
    cache: list = []
    large = False
    solved_any = False
    holes_left = poses.shape[0]
    bound_s = 0.0
    todo = _runs(job, setup, method, time_limit)
    # the approach, or a pinned end, is the program's: a run's bound from there holds; from
    # where an earlier search chose to end, only a bound from any hole does
    prev_chosen = False
    n_groups = len(groups)
    while todo:
        run = todo.pop(0)
        parts = [groups[g] for g in run]
        size = sum(len(p) for p in parts)
        # an interrupt swallowed inside compiled code still stops the search here
        interrupted = interrupted or interrupt_pending()
        if interrupted:  # keep the program's order for the groups not reached
            order_parts.extend(parts)
            continue
        # one budget for all groups, of search time (the matrices are not counted): each
        # run gets its share of what the runs before it left, less every group's fixed
        # cost (its bound's set-up), so that many small groups keep to the limit too
        left = time_limit - solve_s - GROUP_OVERHEAD_S * (n_groups - run[0])
        budget = max(1e-3, left * size / holes_left)
        tg = timings[run[0]]
        try:
            r = sequence_group(
                tg.machine, poses, parts, run[0] == 0, run[-1] == n_groups - 1, prev,
                setup.first_hole, setup.last_hole, budget, method, seed, tg.strategy, tg.path,
                k, quiet, cache, run[-1] in job.pinned_last, run[-1], prev_chosen,
            )  # fmt: skip
        except INTERRUPTS as exc:  # Ctrl-C / SIGTERM outside the search: this run as it was
            if not is_interrupt(exc):
                raise
            interrupted = True
            order_parts.extend(parts)
            continue
        if r is None:  # the joint search lost the groups' order: one group at a time
            todo[:0] = [[g] for g in run]
            continue
        holes_left -= size
        matrix_s += r.matrix_s
        solve_s += r.search_s
        bound_s += r.bound_s
        large = large or r.large
        solved_any = True
        interrupted = interrupted or r.interrupted
        members = np.concatenate(parts)
        order_parts.append(members[r.order])
        # a run without a bound adds none
        lb_total += r.lower_bound if np.isfinite(r.lower_bound) else 0.0
        statuses.append(r.status)
        prev = poses[members[r.order[-1]]]
        prev_chosen = run[-1] not in job.pinned_last
    interrupted = interrupted or interrupt_pending()
    if interrupted and not solved_any:
        raise KeyboardInterrupt  # no group was sequenced: nothing to write
    return _Search(np.concatenate(order_parts), lb_total, statuses, interrupted, matrix_s,
                   solve_s, bound_s, large, cache)  # fmt: skip


def _extras(res: OptimizeResult, setup: _Setup, search: _Search, time_optimal: bool,
            compare: bool, time_limit: float, seed: int, quiet: bool) -> None:  # fmt: skip
    """What the written order is also measured by: s4 on the same paths, the other methods'
    orders, LinuxCNC's joint excess. An interrupt here keeps the order, without the figure."""
    walk = setup.walk(res.order)
    if time_optimal and not res.interrupted:
        try:
            res.time_optimal_move_s = walk_times(setup.timings, setup.node_group, setup.nodes,
                                                 walk, strategy="s4", quiet=quiet)  # fmt: skip
        except INTERRUPTS as exc:
            if not is_interrupt(exc):
                raise
            res.interrupted = True
    if compare and not res.interrupted and not search.large:
        try:
            budget = min(10.0, 0.2 * time_limit + 1.0)
            res.comparison = _compare(setup.timings, setup.poses, setup.approach, setup.groups,
                                      budget, seed, search.cache)  # fmt: skip
        except INTERRUPTS as exc:  # the order stands; the report goes without the comparison
            if not is_interrupt(exc):
                raise
            res.interrupted = True
        else:
            s = res.summary()
            res.comparison["planner"] = s["original_travel_s"]
            res.comparison["best"] = s["optimized_travel_s"]
            res.comparison["lower bound"] = s["lower_bound_s"]
    if res.strategy == "linuxcnc":
        res.joint_limit_warnings = joint_warnings(res.machine, setup.nodes, walk)


def _compare(timings, poses, approach, groups, budget, seed, cache) -> dict:
    """Travel times of the other methods' orders on this part, each group on its own and from
    the same start as the written order (``cache``: the groups' nodes and matrices)."""
    n = poses.shape[0]
    nodes_all = poses if approach is None else np.vstack([poses, approach])
    node_group = group_of(groups, nodes_all.shape[0])
    out = {}
    for name in ("zigzag", "nn-distance", "chained-2opt"):
        parts = []
        if name == "chained-2opt":  # on the runs' matrices, groups kept in order
            for members, sub, s_local, E, B, exact, lab in cache:
                t = timings[int(node_group[members[0]])]
                m = len(members)
                if m == 1:
                    parts.append(members)
                    continue
                o = _search_group(t.machine, sub, s_local, None, name, budget * m / n, seed,
                                  t.strategy, t.path, E, B, exact, bound=False,
                                  labels=lab).order  # fmt: skip
                parts.append(members[o[o != m]])
        for g, members in enumerate(groups if name != "chained-2opt" else ()):
            m = len(members)
            if m == 1:
                parts.append(members)
                continue
            near = name == "nn-distance"
            dist = weighted_distance(timings[g].machine, poses[members]) if near else None
            o = solve(np.zeros((m, m)), name, poses=poses[members], distance=dist,
                      time_limit=1.0, bound=False).order  # fmt: skip
            parts.append(members[o])
        order = np.concatenate(parts)
        walk = order if approach is None else np.concatenate([[n], order])
        out[name] = float(walk_times(timings, node_group, nodes_all, walk).sum())
    return out
