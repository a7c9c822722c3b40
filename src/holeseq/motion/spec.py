"""One timing specification: which law on which path, with which knobs, validated once, and
packed once for the compiled kernels (`KernelArgs`; no positional tuples between modules).

>>> spec = TimingSpec("s3", "tcp-great-circle")            # doctest: +SKIP
>>> kernels.move_time(*spec.pack(machine).flat(a, b))       # doctest: +SKIP
"""

from __future__ import annotations

import enum
import functools
from dataclasses import dataclass

import numpy as np

from holeseq.errors import check_choice
from holeseq.machine import Machine
from holeseq.motion import kernels
from holeseq.motion.paths import D2R, DEFAULT_POLE_LIMIT_DEG, PATH_KINDS
from holeseq.motion.plan import FP_ITERS, G_MIN, GRID_POINTS, SHAPE_TOL, STEP0, VERIFY_SAMPLES

__all__ = ["BLENDS", "KernelArgs", "Knobs", "PathKind", "Strategy", "TimingSpec"]


class Strategy(str, enum.Enum):  # noqa: UP042 (StrEnum would change str(strategy))
    """The timing laws (section 4): joint space (s1), the straight tool path with an s-curve
    on u, approximate (s2) or iterated to every limit (s3), time-optimal (s4), and LinuxCNC's
    trapezoid in the programmed coordinates."""

    S1 = "s1"
    S2 = "s2"
    S3 = "s3"
    S4 = "s4"
    LINUXCNC = "linuxcnc"

    @property
    def compiled(self) -> bool:
        """Whether the compiled kernels run it (s4 solves linear programs instead)."""
        return self is not Strategy.S4


class PathKind(str, enum.Enum):  # noqa: UP042
    """The geometry of a move (`holeseq.motion.paths`)."""

    JOINT = "joint"  # in the order of PATH_KINDS, which the kernels index
    TCP_GREAT_CIRCLE = "tcp-great-circle"
    TCP_AXES_LINEAR = "tcp-axes-linear"


BLENDS = {"G61": 1.0, "G64": 0.5}  # LinuxCNC: share of [AXIS_*] acceleration a G0 gets


@dataclass(frozen=True)
class Knobs:
    """The accuracy knobs of s2 and s3 (documented in `holeseq.motion.kernels`), each with why
    it has its value."""

    grid_points: int = GRID_POINTS  # odd, so that u = 1/2 (the peak without cruise) is on it
    fp_iters: int = FP_ITERS  # s3 fixed-point iterations on the time scale
    step0: float = STEP0  # s3 pattern search: first step [decades of g]
    shape_tol: float = SHAPE_TOL  # s3 pattern search: last step [decades of g]
    g_min: float = G_MIN  # smallest shape parameter g
    verify_samples: int = VERIFY_SAMPLES  # instants the exact limit check samples

    def array(self, servo_period: float = 0.001) -> np.ndarray:
        """As `kernels.move_time` takes them; the servo period [s] at `kernels.OPT_SERVO`
        (one array per knobs and period, shared: never write to it)."""
        return _options(self, float(servo_period))


@functools.lru_cache(maxsize=64)
def _options(knobs: Knobs, servo_period: float) -> np.ndarray:
    a = np.array([knobs.grid_points, knobs.fp_iters, knobs.step0, knobs.shape_tol, knobs.g_min,
                  knobs.verify_samples, 0.0], dtype=np.float64)  # fmt: skip
    a[kernels.OPT_SERVO] = servo_period
    return a  # shared: the kernels only read it


@dataclass(frozen=True)
class KernelArgs:
    """What `kernels.move_time` takes besides the two poses, by name; `flat` puts them in the
    kernels' order (the one place that knows it)."""

    code: int  # `kernels.STRATEGY_CODES` value
    kind: int  # index of the path kind
    K: np.ndarray  # the machine vector (`Machine.kinematic_array`)
    pole_limit: float  # [rad]
    limits: np.ndarray  # (3, 5): velocity, acceleration, jerk per axis
    options: np.ndarray  # `Knobs.array`

    def head(self) -> tuple:
        return (self.code, self.kind)

    def tail(self) -> tuple:
        return (self.K, self.pole_limit, self.limits, self.options)

    def flat(self, *between) -> tuple:
        """``(code, kind, *between, K, pole_limit, limits, options)``: the poses (or
        pose arrays) of a call go ``between``."""
        return (*self.head(), *between, *self.tail())


@dataclass(frozen=True)
class TimingSpec:
    """A timing law on a path: strategy and path (names or enums, checked here), LinuxCNC's
    blending mode, the knobs."""

    strategy: Strategy
    path: PathKind
    blend: str = "G64"
    knobs: Knobs = Knobs()

    def __post_init__(self) -> None:
        # the enums' own lookup first (fast: a single move is timed in microseconds), the
        # registry's message where it fails
        for name, enum_ in (("strategy", Strategy), ("path", PathKind)):
            value = getattr(self, name)
            try:
                object.__setattr__(self, name, enum_(value))
            except ValueError:
                check_choice(value, [e.value for e in enum_], name)
        if self.blend not in BLENDS:
            check_choice(self.blend, BLENDS, "blend")

    def pack(self, machine: Machine) -> KernelArgs:
        """The kernels' arguments for ``machine``: LinuxCNC gets the world limits of the
        blend and the machine's servo period."""
        if not self.strategy.compiled:
            raise ValueError(f"strategy {self.strategy.value!r} has no compiled kernel")
        lim = machine.limits
        servo = 0.001
        if self.strategy is Strategy.LINUXCNC:
            lim = world_limits(machine, self.blend)
            servo = float(machine.controller.get("servo_period", 0.001))
        return KernelArgs(
            kernels.STRATEGY_CODES[self.strategy.value],
            PATH_KINDS.index(self.path.value),
            machine.kinematic_array,
            DEFAULT_POLE_LIMIT_DEG * D2R,
            lim,
            self.knobs.array(servo),
        )


def world_limits(machine: Machine, blend: str = "G64") -> np.ndarray:
    """LinuxCNC's limits of the programmed coordinates (3, 5): ``[AXIS_*]`` velocity and
    acceleration (the machine file's ``controller.world``, else the axes' own), the
    acceleration scaled for ``blend`` (G64 blending plans a G0 with half of it, even one
    that ends in a dwell: measured), no jerk limit."""
    check_choice(blend, BLENDS, "blend")
    w = machine.controller.get("world")
    lim = np.array(machine.limits[:2] if w is None else w, dtype=float)
    lim[1] *= BLENDS[blend]
    return np.vstack([lim, np.full(5, np.inf)])
