"""Controller models: named presets of path and timing law, as the controls really move.

=====================  ==================================================================
``sinumerik-traori``   G0 under TRAORI is linear interpolation (RTLION): ``s3`` on
                       ``tcp-great-circle`` (ORIWKS, ORIVECT) or ``tcp-axes-linear``
                       (ORIMKS, ORIAXES). The machine file's ``controller.g00_accel_factor``
                       and ``g00_jerk_factor`` (Sinumerik machine data $MA_G00_ACCEL_FACTOR,
                       $MA_G00_JERK_FACTOR) multiply the axes' limits for G0.
``sinumerik-rtliof``   G0 without a transformation (RTLIOF): each axis on its own, ``s1``;
                       the G00 factors apply.
``linuxcnc``           LinuxCNC 2.9's G0 with xyzbc-trt kinematics in TCP mode: straight in
                       the programmed coordinates, trapezoidal under the ``[AXIS_*]`` limits,
                       whole servo cycles (``blend`` G61 or G64, see `holeseq.motion.timing`).
``time-optimal``       ``s4``: the fastest any controller could go along the same path.
=====================  ==================================================================
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from holeseq.errors import check_choice
from holeseq.machine.model import Machine

__all__ = [
    "CONTROLLERS",
    "LINUXCNC_DWELL_CYCLES",
    "Controller",
    "ControllerModel",
    "between_blocks_s",
    "controller_model",
]


# LinuxCNC spends time between blocks beyond the moves and the dwells themselves: around a
# G4 dwell, from the end of the move before it to the start of the move after it, the task
# loop's [TASK] CYCLE_TIME comes in. Measured on three whole programs of 150 holes each
# (tests/data/linuxcnc/run-*.ngc: the planner's order and the optimized one with M64/M65, the
# planner's with M62/M63; one G4 per hole): 17.7, 18.0 and 18.5 ms per hole beyond the dwell
# (std 3 ms, the cycle's phase) at CYCLE_TIME 10 ms, whatever the outputs: 1.8 task cycles.
LINUXCNC_DWELL_CYCLES = 1.8


@dataclass(frozen=True)
class Controller:
    """A named controller model: its timing ``strategy``, its ``path`` (None: from the
    program's orientation mode), strategy ``options``, and whether the machine file's G00
    factors apply."""

    name: str
    strategy: str
    path: str | None
    description: str
    g00_factors: bool = False
    options: dict = field(default_factory=dict)


CONTROLLERS: dict[str, Controller] = {
    c.name: c
    for c in (
        Controller("sinumerik-traori", "s3", None,
                   "Sinumerik G0 under TRAORI (RTLION): s3 on the program's orientation path",
                   g00_factors=True),
        Controller("sinumerik-rtliof", "s1", "joint",
                   "Sinumerik G0 without transformation (RTLIOF): every axis on its own, s1",
                   g00_factors=True),
        Controller("linuxcnc", "linuxcnc", "tcp-axes-linear",
                   "LinuxCNC 2.9 G0 in TCP mode (xyzbc-trt): trapezoid under the [AXIS_*] limits"),
        Controller("time-optimal", "s4", None,
                   "s4: the time-optimal law along the same path (what a custom control could do)"),
    )
}  # fmt: skip


@dataclass(frozen=True)
class ControllerModel:
    """A controller model applied to a machine: the machine as it sees it (G00 factors
    applied where it uses them), its strategy and path, and the strategy's options."""

    machine: Machine
    strategy: str
    path: str
    options: dict = field(default_factory=dict)


def g00_machine(machine: Machine) -> Machine:
    """``machine`` with its G00 factors applied to the axes' acceleration and jerk."""
    fa = float(machine.controller.get("g00_accel_factor", 1.0))
    fj = float(machine.controller.get("g00_jerk_factor", 1.0))
    if fa == 1.0 and fj == 1.0:
        return machine
    axes = {
        a: replace(
            machine.axes[a],
            max_acceleration=machine.axes[a].max_acceleration * fa,
            max_jerk=machine.axes[a].max_jerk * fj,
        )
        for a in machine.axis_names
    }
    return replace(machine, axes=axes)


def controller_model(
    name: str, machine: Machine, program_path: str = "tcp-great-circle", blend: str | None = None
) -> ControllerModel:
    """The `ControllerModel` of controller ``name`` for a program whose orientation mode
    implies ``program_path``: the machine with the G00 factors applied where the controller
    uses them."""
    c = CONTROLLERS[check_choice(name, CONTROLLERS, "controller")]
    m = g00_machine(machine) if c.g00_factors else machine
    path = c.path or program_path
    opts = dict(c.options)
    if c.strategy == "linuxcnc" and blend is not None:
        opts["blend"] = blend
    return ControllerModel(m, c.strategy, path, opts)


def between_blocks_s(controller: str, machine: Machine, dwells: int) -> float:
    """The time [s] the control spends between blocks, beyond moves and dwells, in a
    program with ``dwells`` G4 blocks: LinuxCNC's `LINUXCNC_DWELL_CYCLES` task cycles around
    each; 0 for the other models (not measured: not counted)."""
    if controller != "linuxcnc":
        return 0.0
    return dwells * LINUXCNC_DWELL_CYCLES * float(machine.controller.get("task_cycle", 0.010))
