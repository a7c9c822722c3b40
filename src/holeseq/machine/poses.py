"""Where a job's holes are on a machine: the job model (`holeseq.nc`) knows what the program
says; this turns it into workpiece poses and machine axis positions.

Under TRAORI a program's coordinates are workpiece coordinates; without a transformation,
machine axes; frames (`holeseq.nc.frames`) place them, and a CYCLE800 swivel points the tool
of holes without rotary words along its Z. Tool vectors (``A3 B3 C3``) become the rotary
axis positions inside their travel nearest the previous hole's (`Machine.rotary_for_direction`:
the control's choice of the nearer solution; on the pole the undetermined axis stays), the
first hole's nearest the approach's: where the control chooses, a hole's axes depend on the
order the holes are drilled in (``order=``), and so does the travel.
"""

from __future__ import annotations

import numpy as np

from holeseq.errors import ReachError
from holeseq.machine.model import Machine
from holeseq.nc import HoleList, Program
from holeseq.nc.frames import IDENTITY

__all__ = [
    "approach_pose",
    "control_chosen",
    "follow_control",
    "hole_axes",
    "hole_poses",
    "programmed_coordinates",
]


def control_chosen(job: Program | HoleList) -> np.ndarray:
    """Which holes' rotary axis positions the control chooses (a tool vector, a swivel's
    plane), shape (N,): they follow the order the holes are drilled in."""
    if isinstance(job, HoleList):
        return np.zeros(job.n_holes, dtype=bool)
    return np.array([h.orientation == "vector" or h.swivel_rotary for h in job.holes], dtype=bool)


def follow_control(
    machine: Machine, poses: np.ndarray, chosen: np.ndarray, order, start=None
) -> np.ndarray:
    """``poses`` (N, 5) [mm, deg] with the holes ``chosen`` (N,) bool (`control_chosen`) at
    the rotary positions the control takes drilling in ``order`` (N,): each the solution of
    its direction nearest the previous hole's, the first's nearest ``start`` (2,) [deg]
    (where the axes stand before it), as `programmed_coordinates` places them."""
    out = np.array(poses, dtype=float)
    chosen = np.asarray(chosen, dtype=bool)
    if not chosen.any():
        return out
    dirs = machine.tool_direction(out)
    prev = None if start is None else (float(start[0]), float(start[1]))
    for i in (int(i) for i in order):
        if chosen[i]:
            out[i, 3:] = machine.rotary_for_direction(dirs[i], prev)[0]
        prev = (float(out[i, 3]), float(out[i, 4]))
    return out


def programmed_coordinates(
    job: Program | HoleList, machine: Machine | None = None, order=None
) -> np.ndarray:
    """The coordinates as programmed ``[X, Y, Z, R1, R2]`` per hole (the machine's rotary
    addresses), frames applied, shape (N, 5): workpiece coordinates under TRAORI (and under a
    swivel), else machine axes. A hole list's are its workpiece poses. ``order`` (N,): the
    order the holes are drilled in (default the program's), which decides the rotary positions
    the control chooses (`control_chosen`): each nearest the previous hole's, the first
    nearest the approach's."""
    if isinstance(job, HoleList):
        return job.coords.copy()
    machine = machine or Machine.default()
    r1, r2 = machine.rotary_names
    if tuple(job.rotary_axes) != (r1, r2):
        raise ReachError(
            f"the program was read for rotary axes {' '.join(job.rotary_axes)}, machine "
            f"{machine.name!r} has {r1} {r2}: read it with the machine's (rotary=)",
            path=job.path,
        )
    out = np.empty((len(job.holes), 5))
    a0 = approach_pose(job, machine)
    prev: tuple[float, float] | None = None if a0 is None else tuple(a0[0][3:])
    for i in range(len(job.holes)) if order is None else (int(i) for i in order):
        h = job.holes[i]
        v = h.values
        xyz = np.array((v["X"], v["Y"], v["Z"]))
        framed = not h.frame.unknown and h.frame != IDENTITY
        out[i, :3] = h.frame.apply(xyz) if framed else xyz
        if h.orientation == "vector" or h.swivel_rotary:
            if h.swivel_rotary:
                vec = h.frame.tool_direction()
            else:
                vec = np.array((v["A3"], v["B3"], v["C3"]))
                vec = h.frame.total.R @ vec if framed else vec
            try:
                a, b = machine.rotary_for_direction(vec, prev)[0]
            except ValueError as exc:
                raise ReachError(str(exc), path=job.path, line=job.blocks[h.motion].line) from None
        else:
            a, b = v[r1], v[r2]
        out[i, 3:] = (a, b)
        prev = (a, b)
    return out


def _in_machine_axes(job: Program) -> np.ndarray:
    """Which holes are programmed in machine axes (no transformation, no swivel), shape (N,)."""
    return np.array(
        [h.transformation != "TRAORI" and not h.swivel_rotary for h in job.holes], dtype=bool
    )


def hole_poses(job: Program | HoleList, machine: Machine | None = None, order=None) -> np.ndarray:
    """Workpiece poses ``[x, y, z, r1, r2]`` [mm, deg] of the holes, shape (N, 5), drilled in
    ``order`` (default the program's; see `programmed_coordinates`)."""
    machine = machine or Machine.default()
    p = programmed_coordinates(job, machine, order)
    if isinstance(job, HoleList):
        return p
    axes = _in_machine_axes(job)
    if axes.any():
        p[axes] = machine.to_workpiece(p[axes])
    return p


def hole_axes(job: Program | HoleList, machine: Machine | None = None) -> np.ndarray:
    """Machine axis positions ``[X, Y, Z, R1, R2]`` of the holes, shape (N, 5)."""
    machine = machine or Machine.default()
    p = programmed_coordinates(job, machine)
    tcp = np.ones(len(p), dtype=bool) if isinstance(job, HoleList) else ~_in_machine_axes(job)
    if tcp.any():
        p[tcp] = machine.to_machine(p[tcp])
    return p


def approach_pose(
    job: Program | HoleList, machine: Machine | None = None
) -> tuple[np.ndarray, int] | None:
    """Workpiece pose [mm, deg] where the machine stands before the first hole (the last
    positioning block of the header, modal values resolved) and its line; None when the
    header does not position every axis, or for a hole list."""
    if isinstance(job, HoleList) or job.approach_state is None:
        return None
    machine = machine or Machine.default()
    kind, v, line, trafo, frame = job.approach_state
    p = np.empty(5)
    p[:3] = frame.apply(np.array((v["X"], v["Y"], v["Z"])))
    if kind == "vector":
        try:
            vec = frame.total.R @ np.array((v["A3"], v["B3"], v["C3"]))
            p[3:] = machine.rotary_for_direction(vec)[0]
        except ValueError:
            return None
    else:
        p[3:] = (v[machine.rotary_names[0]], v[machine.rotary_names[1]])
    if trafo != "TRAORI":
        p = machine.to_workpiece(p)
    return p, line
