"""LinuxCNC machines from their INI files (the joint limits its G0 does not keep:
`holeseq.motion.linuxcnc`).

`read_ini` builds a `Machine` from a LinuxCNC 2.9 configuration with one of the 5-axis
kinematics `KINS` (``xyzbc-trt-kins``, ``xyzac-trt-kins``: tilting rotary tables;
``5axiskins``: a B/C head): the joints' travel and limits from ``[JOINT_0..4]`` (in the order
of ``[TRAJ] COORDINATES``), the programmed coordinates' limits from ``[AXIS_*]`` (what its
planner uses, ``controller.world``), the servo period from ``[EMCMOT]``, and the kinematics'
offsets (pivots, rotation points, pivot length) from the ``setp``/``sets`` of its HAL pins in
``[HAL] HALCMD`` lines and the HAL files the INI names. LinuxCNC 2.9 has no jerk limit: the
axes get `NO_JERK` (the s-curve strategies then plan trapezoids).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from holeseq.errors import MachineFileError
from holeseq.files import read_input
from holeseq.machine.kinematics import OFFSET_NAMES
from holeseq.machine.model import Machine

__all__ = ["KINS", "NO_JERK", "read_ini"]

NO_JERK = 1e9  # [mm/s^3, deg/s^3]: what "no jerk limit" is for the s-curve strategies


@dataclass(frozen=True)
class Kins:
    """A LinuxCNC kinematics module: our kind, its coordinates, its pins' defaults."""

    kind: str
    coordinates: str
    defaults: dict


# the pins are the offsets' names with "-" for "_" (xyzbc-trt-kins.x-rot-point, ...);
# 5axiskins' pivot length is 250 mm unless set (what LinuxCNC 2.9 prints when it loads)
KINS = {
    "xyzbc-trt-kins": Kins("xyzbc-trt", "XYZBC", {}),
    "xyzac-trt-kins": Kins("xyzac-trt", "XYZAC", {}),
    # 5axiskins' sixth coordinate W moves the tool along its axis: a holeseq program never
    # writes it (the NC reader refuses W words), so it stays at 0
    "5axiskins": Kins("5axiskins", "XYZBCW", {"pivot_length": 250.0}),
}


def _parse_ini(path: Path) -> dict[str, list[tuple[str, str, int]]]:
    """Sections -> [(key, value, line)] (LinuxCNC INI files repeat keys)."""
    raw = read_input(path, "LinuxCNC INI file", MachineFileError)
    text = raw.decode("utf-8", errors="replace")
    out: dict[str, list[tuple[str, str, int]]] = {}
    sec = None
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line[0] in "#;":
            continue
        if line.startswith("["):
            if not line.endswith("]"):
                raise MachineFileError(f"bad section header {line!r}", path=path, line=n)
            sec = line[1:-1].strip()
            out.setdefault(sec, [])
            continue
        if "=" not in line or sec is None:
            raise MachineFileError(f"expected KEY = VALUE, got {line!r}", path=path, line=n)
        k, v = line.split("=", 1)
        out[sec].append((k.strip(), v.strip(), n))
    return out


def read_ini(path: str | Path) -> Machine:
    """A `Machine` (kinematics of `KINS`) from a LinuxCNC INI file (see the module)."""
    path = Path(path)
    ini = _parse_ini(path)

    def get(sec: str, key: str, default: str | None = None) -> tuple[str, int | None]:
        for k, v, n in ini.get(sec, []):
            if k == key:
                return v, n
        if default is None:
            raise MachineFileError(f"missing [{sec}] {key}", path=path)
        return default, None

    def num(sec: str, key: str, default: str | None = None) -> float:
        v, n = get(sec, key, default)
        try:
            x = float(v)
        except ValueError:
            raise MachineFileError(
                f"[{sec}] {key} = {v!r} is not a number", path=path, line=n
            ) from None
        if not np.isfinite(x):
            raise MachineFileError(f"[{sec}] {key} = {v!r} is not finite", path=path, line=n)
        return x

    kins, kn = get("KINS", "KINEMATICS")
    module = kins.split()[0] if kins.split() else ""
    if module not in KINS:
        raise MachineFileError(
            f"[KINS] KINEMATICS = {kins!r}: supported are {', '.join(KINS)}", path=path, line=kn
        )
    kin = KINS[module]
    coords, cn = get("TRAJ", "COORDINATES", kin.coordinates)
    if coords.replace(" ", "").upper() != kin.coordinates:
        raise MachineFileError(
            f"[TRAJ] COORDINATES = {coords!r}: {module} needs {kin.coordinates}", path=path, line=cn
        )
    names = tuple(kin.coordinates[:5])
    axes: dict[str, dict] = {}
    world = np.empty((2, 5))
    for i, a in enumerate(names):
        js, asec = f"JOINT_{i}", f"AXIS_{a}"
        lims = {}
        for key, name in (
            ("MAX_VELOCITY", "max_velocity"),
            ("MAX_ACCELERATION", "max_acceleration"),
        ):
            x = num(js, key)
            if x <= 0:
                raise MachineFileError(f"[{js}] {key} must be > 0, got {x:g}", path=path)
            lims[name] = x
        lims["max_jerk"] = num(js, "MAX_JERK", str(NO_JERK))
        wrapped = get(asec, "WRAPPED_ROTARY", "0")[0].strip() in ("1", "true", "TRUE", "yes")
        t = {"min": num(js, "MIN_LIMIT"), "max": num(js, "MAX_LIMIT"), **lims}
        if wrapped:
            if a in "XYZ":
                raise MachineFileError(
                    f"[{asec}] WRAPPED_ROTARY: only a rotary axis may wrap", path=path
                )
            t = {"modulo": True, **lims}  # a wrapped axis turns without end
        axes[a] = t
        world[0, i] = num(asec, "MAX_VELOCITY", str(lims["max_velocity"]))
        world[1, i] = num(asec, "MAX_ACCELERATION", str(lims["max_acceleration"]))
    offsets = _kins_pins(path, ini, module, kin)
    controller = {
        "servo_period": num("EMCMOT", "SERVO_PERIOD", "1000000") * 1e-9,
        "task_cycle": num("TASK", "CYCLE_TIME", "0.010"),
        "world": {
            a: {"max_velocity": world[0, i], "max_acceleration": world[1, i]}
            for i, a in enumerate(names)
        },
    }
    name, _ = get("EMC", "MACHINE", path.stem)
    data = {"name": name, "kinematics": kin.kind, "offsets": offsets, "axes": axes,
            "controller": controller}  # fmt: skip
    return Machine.from_dict(data, source=str(path))


def _kins_pins(path: Path, ini: dict, module: str, kin: Kins) -> dict[str, float]:
    """The kinematics module's pins' values set in HALCMD lines and the INI's own HAL files
    (``setp pin value``; ``sets signal value`` for a signal ``net`` to a pin)."""
    lines: list[str] = [v for k, v, _ in ini.get("HAL", []) if k == "HALCMD"]
    for k, v, _ in ini.get("HAL", []):
        if k in ("HALFILE", "POSTGUI_HALFILE") and not v.startswith("LIB:"):
            f = (path.parent / v.split()[0]).resolve()
            if f.suffix == ".hal" and f.exists():
                lines += f.read_text(encoding="utf-8", errors="replace").splitlines()
    values: dict[str, float] = {}
    signal_pin: dict[str, list[str]] = {}
    signal_val: dict[str, float] = {}
    for raw in lines:
        parts = raw.split("#")[0].split()
        if len(parts) >= 3 and parts[0] == "setp":
            values[parts[1]] = float(parts[2])
        elif len(parts) >= 3 and parts[0] == "sets":
            signal_val[parts[1]] = float(parts[2])
        elif len(parts) >= 3 and parts[0] == "net":
            signal_pin.setdefault(parts[1], []).extend(
                p for p in parts[2:] if p not in ("<=", "=>", "<=>")
            )
    for sig, val in signal_val.items():
        for pin in signal_pin.get(sig, []):
            values.setdefault(pin, val)
    known = OFFSET_NAMES[kin.kind]
    out = {k: kin.defaults.get(k, 0.0) for k in known}
    for pin, val in values.items():
        m = re.fullmatch(re.escape(module) + r"\.([a-z-]+)", pin)
        if m and m.group(1).replace("-", "_") in known:
            out[m.group(1).replace("-", "_")] = val
    return out
