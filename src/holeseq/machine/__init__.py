"""Stage 2, the machine: its axes and limits (`Machine`), its kinematics (workpiece <-> machine
coordinates on any table-table, table-head or head-head chain; the thesis' eq. (3.8) one
configuration of it), its files (TOML, LinuxCNC INI), the controller presets, and where a
program's holes are on it (`poses`).

Imports only from the stages before it (`holeseq.nc`) and the foundation modules.
"""

from __future__ import annotations

from holeseq.machine.controllers import CONTROLLERS, Controller, controller_model, g00_machine
from holeseq.machine.kinematics import Chain, RotaryAxis, direction_to_angles, tool_direction
from holeseq.machine.linuxcnc import NO_JERK, read_ini
from holeseq.machine.model import AXES, KINEMATICS, Axis, Machine
from holeseq.machine.poses import (
    approach_pose,
    control_chosen,
    follow_control,
    hole_axes,
    hole_poses,
    programmed_coordinates,
)

__all__ = [
    "AXES",
    "CONTROLLERS",
    "KINEMATICS",
    "NO_JERK",
    "Axis",
    "Chain",
    "Controller",
    "Machine",
    "RotaryAxis",
    "approach_pose",
    "control_chosen",
    "controller_model",
    "direction_to_angles",
    "follow_control",
    "g00_machine",
    "hole_axes",
    "hole_poses",
    "programmed_coordinates",
    "read_ini",
    "tool_direction",
]
