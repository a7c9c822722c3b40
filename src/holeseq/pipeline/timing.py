"""How each group's moves are timed: the controller model of its section (TRAORI or not, the
orientation mode), or the strategy and path given; and the exact times of a walk, every move as
its destination's group runs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from holeseq.costs.retime import move_times
from holeseq.machine.controllers import controller_model
from holeseq.machine.model import Machine
from holeseq.motion.linuxcnc import joint_excess

__all__ = [
    "Timing",
    "choose_timing",
    "group_of",
    "group_timings",
    "joint_warnings",
    "order_times",
    "resolve_timing",
    "walk_times",
]


# what an ISO program's section is called (its transformation is G43.4 / G43.5, `nc.iso`)
ISO_REASONS = {"ORIAXES": "G43.4 tool-centre-point control with rotary words",
               "ORIVECT": "G43.5 tool-centre-point control with I J K vectors"}  # fmt: skip


def choose_timing(job_or_section, dialect: str = "sinumerik") -> tuple[str, str, str]:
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
        why = f"TRAORI with {orientation_mode}"
        if dialect == "iso":
            why = ISO_REASONS.get(orientation_mode, why)
        if orientation_mode in ("ORIMKS", "ORIAXES"):
            return "s3", "tcp-axes-linear", why
        return "s3", "tcp-great-circle", why
    if dialect == "iso":
        return "s1", "joint", "no tool-centre-point control (G0 moves each axis on its own)"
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


def resolve_timing(
    job_or_section, machine: Machine, strategy, path, controller, dialect: str = "sinumerik"
) -> Timing:
    """The `Timing` of a section (or a job's first): the controller's model
    (`holeseq.machine.controllers`; default from the section: TRAORI -> sinumerik-traori, else
    sinumerik-rtliof; a LinuxCNC program: linuxcnc), then ``strategy``/``path`` where
    given."""

    auto_s, auto_p, why = choose_timing(job_or_section, dialect)
    if controller is None and dialect == "linuxcnc":
        controller = "linuxcnc"  # a LinuxCNC program runs as LinuxCNC runs it
        why = "LinuxCNC program (world coordinates, its G0)"
    elif controller is None:
        controller = "sinumerik-traori" if auto_s == "s3" else "sinumerik-rtliof"
    elif controller not in ("sinumerik-traori", "sinumerik-rtliof"):
        why = f"controller {controller}"
    cm = controller_model(controller, machine, auto_p if auto_s == "s3" else "tcp-great-circle")
    given = strategy is not None or path is not None
    strategy = strategy or cm.strategy
    path = "joint" if strategy == "s1" else (path or cm.path)
    return Timing(cm.machine, strategy, path, "given" if given else why, controller)


def group_timings(job, machine: Machine, strategy, path, controller) -> list[Timing]:
    """The `Timing` of each group of ``job``: its section's, or the one given."""
    by_section: dict = {}
    return [
        by_section.setdefault(
            sec, resolve_timing(sec, machine, strategy, path, controller, job.dialect)
        )
        for sec in job.sections
    ]


def describe_timings(timings: list[Timing]) -> dict:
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


def group_of(groups: list[np.ndarray], n_nodes: int) -> np.ndarray:
    """Group of every node, shape (n_nodes,): the holes' groups; a node past the holes (the
    approach) is only ever a move's start, its entry is 0."""
    out = np.zeros(n_nodes, dtype=np.int64)
    for g, members in enumerate(groups):
        out[members] = g
    return out
