"""The machine model: kinematics kind, offsets and per-axis travel and limits (TOML files)."""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field, replace
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from holeseq.errors import MachineFileError, ReachError
from holeseq.files import read_input
from holeseq.machine.kinematics import (
    KINDS,
    OFFSET_NAMES,
    Chain,
    RotaryAxis,
    directions_k,
    named_chain,
    rotary_choice,
    to_machine_k,
    to_workpiece_k,
)
from holeseq.nc.modal import firing_spec

__all__ = ["AXES", "KINEMATICS", "Axis", "Machine"]

AXES = ("X", "Y", "Z", "B", "C")  # the thesis' machine's; a machine's own are `axis_names`
LINEAR = ("X", "Y", "Z")
KINEMATICS = KINDS
_UNITS = {"X": "mm", "Y": "mm", "Z": "mm", "A": "deg", "B": "deg", "C": "deg"}


@dataclass(frozen=True)
class Axis:
    """One machine axis: travel [mm or deg] and kinematic limits (symmetric, ±)."""

    name: str
    min: float
    max: float
    max_velocity: float  # [mm/s] or [deg/s]
    max_acceleration: float  # [mm/s^2] or [deg/s^2]
    max_jerk: float  # [mm/s^3] or [deg/s^3]
    modulo: bool = False  # rotary axis that may go the shortest way round

    @property
    def unit(self) -> str:
        return _UNITS[self.name]


@dataclass(frozen=True)
class Machine:
    """A 5-axis laser drilling machine.

    Attributes
    ----------
    name : str
    kinematics : str
        ``"generic"``: the chain given in the machine file (`holeseq.machine.kinematics`: any
        table-table, table-head or head-head machine). Named kinds expand to it (`chain`):
        ``"table-tilting-rotary"`` (the thesis' machine, eq. 3.8: B tilts the table about y,
        C turns it about its normal), and LinuxCNC's ``"xyzbc-trt"``, ``"xyzac-trt"`` and
        ``"5axiskins"`` (a B/C head).
    offsets : dict
        A named kind's constants [mm]: ``table-tilting-rotary``: ``dx, dy, dz, df, dc`` of
        eq. (3.8); LinuxCNC's kinds: their HAL pins of that name (``x_offset``,
        ``x_rot_point``, ..., ``pivot_length``). Empty for ``generic``.
    controller : dict
        Optional controller data: ``g00_accel_factor``, ``g00_jerk_factor`` (Sinumerik
        machine data multiplying the axis limits for G0, default 1), ``servo_period`` [s]
        (LinuxCNC, default 0.001), ``task_cycle`` [s] (LinuxCNC's ``[TASK] CYCLE_TIME``,
        default 0.010: around a dwell it spends 1.8 of them between the moves), and ``world``
        — the limits of the programmed coordinates (LinuxCNC's ``[AXIS_*]``; shape (2, 5)
        velocity / acceleration, order `axis_names`) — where they differ from the axes'
        (LinuxCNC's ``[JOINT_*]``).
    axes : dict of Axis
        Keyed by `axis_names`: ``"X" "Y" "Z"`` and the two rotary addresses.
    geometry : Chain or None
        The chain of a ``generic`` machine (None for the named kinds).
    """

    name: str
    kinematics: str
    offsets: dict[str, float]
    axes: dict[str, Axis]
    source: str | None = field(default=None, compare=False)
    controller: dict = field(default_factory=dict)
    firing: tuple[str, ...] | None = None  # [nc] firing: the words that fire the laser
    geometry: Chain | None = None

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_toml(cls, path: str | Path) -> Machine:
        """Read a machine file; every problem is a `MachineFileError` naming file and field."""
        path = Path(path)
        try:
            text = read_input(path, "machine file", MachineFileError).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise MachineFileError(f"cannot read machine file ({exc})", path=path) from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            msg = str(exc)
            line = None
            if "(at line " in msg:
                try:
                    line = int(msg.split("(at line ")[1].split(",")[0])
                except ValueError:
                    line = None
            raise MachineFileError(f"not valid TOML: {msg}", path=path, line=line) from None
        return cls.from_dict(data, source=str(path))

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str | None = None) -> Machine:
        """Build from the parsed TOML structure (see `from_toml` for the schema)."""

        def err(fieldname: str, message: str) -> MachineFileError:
            return MachineFileError(message, path=source, field=fieldname)

        def number(table: dict, key: str, prefix: str, default: float | None = None) -> float:
            if key not in table:
                if default is not None:
                    return default
                raise err(f"{prefix}{key}", "missing field")
            v = table[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise err(f"{prefix}{key}", f"must be a number, got {v!r}")
            v = float(v)
            if not math.isfinite(v):
                raise err(f"{prefix}{key}", f"must be finite, got {v!r}")
            return v

        if not isinstance(data, dict):
            raise err("(top level)", "must be a table")
        _known_keys(data, TOP_KEYS, "", err)
        name = data.get("name", "unnamed")
        if not isinstance(name, str):
            raise err("name", f"must be a string, got {name!r}")
        if "kinematics" not in data:
            raise err("kinematics", "missing field")
        kin = data["kinematics"]
        if kin not in KINEMATICS:
            raise err("kinematics", f"unknown kinematics {kin!r} (known: {', '.join(KINEMATICS)})")
        geometry = None
        if kin == "generic":
            for key in ("offsets",):
                if key in data:
                    raise err(
                        key, "a generic machine has no [offsets]: its lines are in [[rotary]]"
                    )
            geometry = _chain(data, err, number)
            offsets: dict[str, float] = {}
            chain = geometry
        else:
            for key in GENERIC_KEYS:
                if key in data:
                    raise err(key, f'[{key}] belongs to kinematics = "generic", not {kin}')
            off_t = data.get("offsets")
            if off_t is None and kin == "table-tilting-rotary":
                raise err("offsets", "missing table [offsets]")
            off_t = {} if off_t is None else off_t
            if not isinstance(off_t, dict):
                raise err("offsets", "must be a table")
            known = OFFSET_NAMES[kin]
            defaults = {} if kin == "table-tilting-rotary" else dict.fromkeys(known, 0.0)
            extra = sorted(set(off_t) - set(known))
            if extra:
                raise err(
                    f"offsets.{extra[0]}", f"not an offset of {kin} (known: {', '.join(known)})"
                )
            offsets = {k: number(off_t, k, "offsets.", defaults.get(k)) for k in known}
            chain = named_chain(kin, offsets)
        names = (*LINEAR, *chain.names)
        axes_t = data.get("axes")
        if not isinstance(axes_t, dict):
            raise err("axes", f"missing table [axes.X] ... [axes.{names[-1]}]")
        unknown = sorted(set(axes_t) - set(names))
        if unknown:
            have = " ".join(names)
            raise err(f"axes.{unknown[0]}", f"unknown axis {unknown[0]!r} (the axes are {have})")
        axes = {}
        for a in names:
            t = axes_t.get(a)
            if t is None:
                raise err(f"axes.{a}", "missing table")
            if not isinstance(t, dict):
                raise err(f"axes.{a}", "must be a table")
            pre = f"axes.{a}."
            _known_keys(t, AXIS_KEYS, pre, err)
            modulo = t.get("modulo", False)
            if not isinstance(modulo, bool):
                raise err(pre + "modulo", f"must be true or false, got {modulo!r}")
            if modulo and a in LINEAR:
                raise err(pre + "modulo", "only a rotary axis may be modulo")
            if modulo and ("min" in t or "max" in t):
                raise err(
                    pre + ("min" if "min" in t else "max"),
                    "a modulo axis turns without end: no min/max (or modulo = false)",
                )
            lo = number(t, "min", pre, -math.inf if modulo else None)
            hi = number(t, "max", pre, math.inf if modulo else None)
            if lo >= hi:
                raise err(pre + "min", f"min {lo:g} must be below max {hi:g}")
            lims = {}
            for k in ("max_velocity", "max_acceleration", "max_jerk"):
                v = number(t, k, pre)
                if v <= 0:
                    raise err(pre + k, f"must be > 0, got {v:g}")
                lo_, hi_ = LIMIT_RANGE
                if not lo_ <= v <= hi_:
                    raise err(pre + k, f"{v:g} is outside [{lo_:g}, {hi_:g}] (mm, deg, s)")
                lims[k] = v
            axes[a] = Axis(a, lo, hi, modulo=modulo, **lims)
        controller = _controller(data.get("controller", {}), err, number, names)
        firing = None
        nc_t = data.get("nc", {})
        if not isinstance(nc_t, dict):
            raise err("nc", "must be a table")
        _known_keys(nc_t, ("firing",), "nc.", err)
        if "firing" in nc_t:
            words = nc_t["firing"]
            if not isinstance(words, list) or not all(isinstance(w, str) for w in words):
                raise err("nc.firing", f"must be a list of words, got {words!r}")
            try:
                firing = firing_spec(words).words
            except ValueError as exc:
                raise err("nc.firing", str(exc)) from None
        return cls(
            name=name,
            kinematics=kin,
            offsets=offsets,
            axes=axes,
            source=source,
            controller=controller,
            firing=firing,
            geometry=geometry,
        )

    @classmethod
    def default(cls) -> Machine:
        """The bundled machine with the thesis' Table 5.3 limits."""
        text = resources.files("holeseq").joinpath("data/default.toml").read_text("utf-8")
        return cls.from_dict(tomllib.loads(text), source="<default machine>")

    def with_limits(self, **changes: dict[str, float]) -> Machine:
        """A copy with some axis fields replaced, e.g. ``with_limits(X={"max_jerk": 1e4})``."""
        axes = dict(self.axes)
        for a, fields in changes.items():
            axes[a] = replace(axes[a], **fields)
        return replace(self, axes=axes)

    def to_toml(self) -> str:
        """The machine as a TOML text that `from_toml` reads back."""
        lines = [f"name = {_toml_str(self.name)}", f'kinematics = "{self.kinematics}"', ""]
        if self.geometry is None:
            lines.append("[offsets]")
            lines += [f"{k} = {self.offsets[k]!r}" for k in OFFSET_NAMES[self.kinematics]]
        else:
            g = self.geometry
            lines += ["[work]", f"origin = {_toml_vec(g.origin)}"]
            for r in g.rotary:
                lines += ["", "[[rotary]]", f'axis = "{r.axis}"', f'carrier = "{r.carrier}"']
                lines += [f"direction = {_toml_vec(r.direction)}", f"point = {_toml_vec(r.point)}"]
            lines += ["", "[tool]", f"direction = {_toml_vec(g.tool)}"]
        ctl = {k: v for k, v in self.controller.items() if k != "world"}
        if ctl or "world" in self.controller:
            lines += ["", "[controller]"]
            lines += [f"{k} = {v!r}" for k, v in ctl.items()]
        if "world" in self.controller:
            w = self.controller["world"]
            for i, a in enumerate(self.axis_names):
                lines += ["", f"[controller.world.{a}]"]
                lines += [
                    f"max_velocity = {float(w[0][i])!r}",
                    f"max_acceleration = {float(w[1][i])!r}",
                ]
        if self.firing is not None:
            lines += ["", "[nc]", "firing = [" + ", ".join(_toml_str(w) for w in self.firing) + "]"]
        for a in self.axis_names:
            ax = self.axes[a]
            lines += ["", f"[axes.{a}]"]
            if math.isfinite(ax.min):
                lines.append(f"min = {ax.min!r}")
            if math.isfinite(ax.max):
                lines.append(f"max = {ax.max!r}")
            if ax.modulo:
                lines.append("modulo = true")
            lines += [
                f"max_velocity = {ax.max_velocity!r}",
                f"max_acceleration = {ax.max_acceleration!r}",
                f"max_jerk = {ax.max_jerk!r}",
            ]
        return "\n".join(lines) + "\n"

    # -- the chain ------------------------------------------------------------------------
    @cached_property
    def chain(self) -> Chain:
        """The kinematic chain (`holeseq.machine.kinematics.Chain`) of any kind."""
        if self.geometry is not None:
            return self.geometry
        return named_chain(self.kinematics, self.offsets)

    @cached_property
    def axis_names(self) -> tuple[str, str, str, str, str]:
        """``("X", "Y", "Z", r1, r2)``: the order of every machine-axis array."""
        return (*LINEAR, *self.chain.names)

    @property
    def rotary_names(self) -> tuple[str, str]:
        """The rotary axes' NC addresses, e.g. ``("B", "C")`` or ``("A", "C")``."""
        return self.chain.names

    @cached_property
    def modulo(self) -> tuple[bool, bool]:
        """Whether each rotary axis is modulo (turns without end, the shortest way)."""
        return tuple(self.axes[a].modulo for a in self.rotary_names)

    @property
    def rotary_travel(self) -> tuple[tuple[float, float] | None, tuple[float, float] | None]:
        """Each rotary axis' travel [deg], None for a modulo one."""
        return tuple(
            None if self.axes[a].modulo else (self.axes[a].min, self.axes[a].max)
            for a in self.rotary_names
        )

    # -- arrays -------------------------------------------------------------------------
    @cached_property
    def kinematic_array(self) -> np.ndarray:
        """The machine vector ``K`` (`holeseq.machine.kinematics.KVEC`,) the kernels take:
        the chain and the rotary axes' modulo flags."""
        return self.chain.vector(self.modulo)

    @cached_property
    def max_velocity(self) -> np.ndarray:
        """Per-axis velocity limits [mm/s, deg/s], shape (5,), order `axis_names`."""
        return _frozen([self.axes[a].max_velocity for a in self.axis_names])

    @cached_property
    def max_acceleration(self) -> np.ndarray:
        """Per-axis acceleration limits [mm/s^2, deg/s^2], shape (5,)."""
        return _frozen([self.axes[a].max_acceleration for a in self.axis_names])

    @cached_property
    def max_jerk(self) -> np.ndarray:
        """Per-axis jerk limits [mm/s^3, deg/s^3], shape (5,)."""
        return _frozen([self.axes[a].max_jerk for a in self.axis_names])

    @cached_property
    def limits(self) -> np.ndarray:
        """Rows velocity, acceleration, jerk; columns `axis_names`; shape (3, 5)."""
        return _frozen([self.max_velocity, self.max_acceleration, self.max_jerk])

    # -- kinematics ---------------------------------------------------------------------
    def to_machine(self, poses: np.ndarray) -> np.ndarray:
        """Workpiece poses ``[x, y, z, r1, r2]`` → machine axes ``[X, Y, Z, R1, R2]``.

        Parameters
        ----------
        poses : array_like, shape (N, 5) or (5,)
            The tool tip in workpiece coordinates [mm] and the rotary positions [deg].
        """
        return to_machine_k(poses, self.kinematic_array)

    def to_workpiece(self, axes: np.ndarray) -> np.ndarray:
        """Machine axes ``[X, Y, Z, R1, R2]`` → workpiece poses (the inverse of `to_machine`)."""
        return to_workpiece_k(axes, self.kinematic_array)

    def tool_direction(self, poses: np.ndarray) -> np.ndarray:
        """The beam direction in workpiece coordinates of poses (N, 5) or (5,), shape (N, 3)
        or (3,) (unit, from the workpiece towards the head)."""
        p = np.asarray(poses, dtype=float)
        return directions_k(p[..., 3:5], self.kinematic_array)

    def rotary_for_direction(self, vector, near=None) -> list[tuple[float, float]]:
        """Every rotary solution ``(r1, r2)`` [deg] of a beam direction in workpiece
        coordinates inside the axes' travel: both branches, and every whole turn a limited
        axis allows (on a modulo axis the turn nearest ``near``), nearest ``near`` first
        (the sum of the two angle changes; without ``near`` the first branch first).

        Raises
        ------
        ValueError
            A zero vector, a direction out of the machine's reach, or every solution outside
            the travel (the message names the axes, the values and the travel).
        """
        return rotary_choice(vector, self.kinematic_array, self.rotary_names,
                             self.rotary_travel, near)  # fmt: skip

    def reach_problems(self, axes: np.ndarray) -> list[tuple[int, str, float, str, float]]:
        """Every (hole index, axis, value, 'min'/'max', limit) outside the travel.

        ``axes`` are machine positions, shape (N, 5). A modulo axis has no travel limit.
        """
        q = np.atleast_2d(np.asarray(axes, dtype=float))
        out = []
        for j, a in enumerate(self.axis_names):
            ax = self.axes[a]
            if ax.modulo:
                continue
            tol = 1e-9 * max(1.0, abs(ax.min), abs(ax.max))
            for i in np.flatnonzero(q[:, j] < ax.min - tol):
                out.append((int(i), a, float(q[i, j]), "min", ax.min))
            for i in np.flatnonzero(q[:, j] > ax.max + tol):
                out.append((int(i), a, float(q[i, j]), "max", ax.max))
        out.sort()
        return out

    def check_reach(
        self, poses: np.ndarray, lines: list[int] | None = None, path: str | None = None
    ) -> np.ndarray:
        """Machine positions of ``poses`` (N, 5); `ReachError` for the first hole out of travel.

        The error names the hole (its line in ``path`` when ``lines`` is given), the axis, the
        value and the limit.
        """
        q = self.to_machine(np.atleast_2d(poses))
        problems = self.reach_problems(q)
        if problems:
            i, a, v, side, lim = problems[0]
            unit = self.axes[a].unit
            more = f" ({len(problems) - 1} more)" if len(problems) > 1 else ""
            hole = f"hole {i + 1}" if lines is None else "hole"
            raise ReachError(
                f"{hole} needs {a} = {v:.6g} {unit}, beyond the {side} travel "
                f"{lim:g} {unit} of machine {self.name!r}{more}",
                path=path,
                line=None if lines is None else lines[i],
            )
        return q


def _chain(data: dict, err, number) -> Chain:
    """The ``[work]``, ``[[rotary]]`` and ``[tool]`` tables of a generic machine, checked."""

    def vec(table: dict, key: str, prefix: str, default=None) -> tuple[float, float, float]:
        if key not in table:
            if default is not None:
                return default
            raise err(prefix + key, "missing field")
        v = table[key]
        if not isinstance(v, list) or len(v) != 3:
            raise err(prefix + key, f"must be 3 numbers [x, y, z], got {v!r}")
        t = {str(i): x for i, x in enumerate(v)}
        return tuple(number(t, str(i), prefix + key + "[") for i in range(3))

    work = data.get("work", {})
    if not isinstance(work, dict):
        raise err("work", "must be a table")
    _known_keys(work, ("origin",), "work.", err)
    origin = vec(work, "origin", "work.", (0.0, 0.0, 0.0))
    rot = data.get("rotary")
    if not isinstance(rot, list) or not all(isinstance(r, dict) for r in rot):
        raise err("rotary", "missing [[rotary]] tables (two: the rotary axes, listed outward)")
    if len(rot) != 2:
        raise err("rotary", f"a 5-axis machine has two [[rotary]] axes, got {len(rot)}")
    axes = []
    for k, r in enumerate(rot):
        pre = f"rotary[{k + 1}]."
        _known_keys(r, ROTARY_KEYS, pre, err)
        for key in ("axis", "carrier", "direction"):
            if key not in r:
                raise err(pre + key, "missing field")
        if r["axis"] not in ("A", "B", "C"):
            raise err(pre + "axis", f"must be A, B or C, got {r['axis']!r}")
        if r["carrier"] not in ("table", "head"):
            raise err(pre + "carrier", f'must be "table" or "head", got {r["carrier"]!r}')
        d = vec(r, "direction", pre)
        if math.hypot(*d) < 1e-12:
            raise err(pre + "direction", f"{list(d)} has zero length")
        axes.append(RotaryAxis(r["axis"], r["carrier"], d, vec(r, "point", pre, (0.0, 0.0, 0.0))))
    if axes[0].axis == axes[1].axis:
        raise err("rotary[2].axis", f"axis {axes[0].axis} is listed twice")
    tool_t = data.get("tool", {})
    if not isinstance(tool_t, dict):
        raise err("tool", "must be a table")
    _known_keys(tool_t, ("direction",), "tool.", err)
    tool = vec(tool_t, "direction", "tool.", (0.0, 0.0, 1.0))
    try:
        return Chain(tuple(axes), tool=tool, origin=origin)
    except ValueError as exc:
        raise err("rotary", str(exc)) from None


CONTROLLER_FACTORS = ("g00_accel_factor", "g00_jerk_factor")


def _controller(t, err, number, names=AXES) -> dict:
    """The optional ``[controller]`` table, checked (see `Machine`)."""
    if not isinstance(t, dict):
        raise err("controller", "must be a table")
    out: dict = {}
    for k, v in t.items():
        if k in CONTROLLER_FACTORS or k in ("servo_period", "task_cycle"):
            x = number(t, k, "controller.")
            if x <= 0:
                raise err(f"controller.{k}", f"must be > 0, got {x:g}")
            out[k] = x
        elif k == "world":
            if not isinstance(v, dict):
                raise err("controller.world", f"must be a table of axes {' '.join(names)}")
            w = np.full((2, 5), np.nan)
            for i, a in enumerate(names):
                at = v.get(a)
                if not isinstance(at, dict):
                    raise err(f"controller.world.{a}", "missing table")
                for r, key in enumerate(("max_velocity", "max_acceleration")):
                    x = number(at, key, f"controller.world.{a}.")
                    if x <= 0:
                        raise err(f"controller.world.{a}.{key}", f"must be > 0, got {x:g}")
                    w[r, i] = x
            out["world"] = w.tolist()
        else:
            known = ", ".join((*CONTROLLER_FACTORS, "servo_period", "task_cycle", "world"))
            raise err(f"controller.{k}", f"unknown field (known: {known})")
    return out


# the keys a machine file may hold, per table (anything else is a typo: an error)
GENERIC_KEYS = ("work", "rotary", "tool")
TOP_KEYS = ("name", "kinematics", "offsets", "axes", "controller", "nc", *GENERIC_KEYS)
ROTARY_KEYS = ("axis", "carrier", "direction", "point")
AXIS_KEYS = ("min", "max", "modulo", "max_velocity", "max_acceleration", "max_jerk")
# every axis limit [mm or deg per s, s^2, s^3] lies in this range: below it a move of a
# millimetre would take longer than the age of the universe, above it it takes no time at all
# in float arithmetic; either is a typo, not a machine
LIMIT_RANGE = (1e-6, 1e15)


def _known_keys(table: dict, known, prefix: str, err) -> None:
    """A `MachineFileError` naming the first unknown key and the nearest known one."""
    for key in table:
        if key not in known:
            near = difflib.get_close_matches(str(key), known, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else f" (known: {', '.join(known)})"
            raise err(f"{prefix}{key}", f"unknown field{hint}")


def _frozen(values) -> np.ndarray:
    """A read-only float array: cached machine data must not be changed by a caller."""
    a = np.array(values, dtype=np.float64)
    a.flags.writeable = False
    return a


def _toml_vec(v) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'
