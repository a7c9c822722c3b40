"""Hole-to-hole moves: `travel_time` and sampled `trajectory` for any strategy on any path."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np

from holeseq.errors import check_choice
from holeseq.files import atomic_write
from holeseq.machine.model import Machine
from holeseq.motion import kernels
from holeseq.motion.paths import PATH_KINDS, make_path
from holeseq.motion.spec import KernelArgs, TimingSpec
from holeseq.motion.timing import KERNEL_STRATEGIES, STRATEGIES, Plan, plan

__all__ = ["Trajectory", "trajectory", "travel_time"]


def _check(strategy: str, path: str) -> None:
    check_choice(strategy, STRATEGIES, "strategy")
    check_choice(path, PATH_KINDS, "path")


def move_plan(
    machine: Machine, p0, p1, strategy: str = "s3", path: str = "tcp-great-circle", **options
) -> Plan:
    """The timed move from workpiece pose ``p0`` to ``p1`` (see `travel_time`)."""
    _check(strategy, path)
    return plan(machine, make_path(machine, p0, p1, path), strategy, **options)


def travel_time(
    machine: Machine, p0, p1, strategy: str = "s3", path: str = "tcp-great-circle", **options
) -> float:
    """Hole-to-hole travel time [s].

    Parameters
    ----------
    machine : Machine
    p0, p1 : array_like, shape (5,)
        Workpiece poses ``[x, y, z, b, c]`` [mm, deg].
    strategy : {"s1", "s2", "s3", "s4", "linuxcnc"}
        Timing law (see `holeseq.motion.kernels`; ``s4`` in `holeseq.motion.topp`); ``s1``
        plans in joint space and ignores ``path``.
    path : {"joint", "tcp-great-circle", "tcp-axes-linear"}
        Geometry (see `holeseq.motion.paths`); ``linuxcnc`` always runs ``tcp-axes-linear``.
    **options
        Strategy knobs; ``blend="G61"|"G64"`` for ``linuxcnc`` (default G64, LinuxCNC's).
    """
    blend = options.pop("blend", "G64") if strategy == "linuxcnc" else "G64"
    if options or strategy not in KERNEL_STRATEGIES:
        return move_plan(machine, p0, p1, strategy, path, **options).duration
    _check(strategy, path)
    a = np.asarray(p0, dtype=np.float64).reshape(5)
    b = np.asarray(p1, dtype=np.float64).reshape(5)
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError("poses must be finite")
    return float(kernels.move_time(*_packed(machine, strategy, path, blend).flat(a, b)))


_PACKED: dict = {}  # (id(machine), strategy, path, blend) -> (machine, KernelArgs)


def _packed(machine: Machine, strategy: str, path: str, blend: str) -> KernelArgs:
    """The kernels' arguments of one machine and timing, packed once: a single move is timed
    in microseconds, packing would double it."""
    key = (id(machine), strategy, path, blend)
    hit = _PACKED.get(key)
    if hit is not None and hit[0] is machine:
        return hit[1]
    if len(_PACKED) > 256:
        _PACKED.clear()
    args = TimingSpec(strategy, path, blend).pack(machine)
    _PACKED[key] = (machine, args)
    return args


@dataclass
class Trajectory:
    """A sampled move. Arrays: ``t (N,)`` [s]; ``axes``, ``velocity``, ``acceleration``,
    ``jerk`` (N, 5) machine X Y Z [mm...] B C [deg...]; ``workpiece (N, 5)`` [mm, deg];
    ``u (N,)`` the path parameter. The first and last samples are exactly the two holes
    (C of a modulo axis up to whole turns)."""

    t: np.ndarray
    axes: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    workpiece: np.ndarray
    u: np.ndarray
    duration: float
    strategy: str
    path: str
    machine: Machine = field(repr=False)
    fallback: str | None = None
    info: dict = field(default_factory=dict)

    def peak_ratios(self) -> dict[str, dict[str, float]]:
        """Peak |value| / limit per axis for velocity, acceleration and jerk."""
        m = self.machine
        out = {}
        for i, a in enumerate(m.axis_names):
            out[a] = {
                "velocity": float(np.max(np.abs(self.velocity[:, i])) / m.max_velocity[i]),
                "acceleration": float(
                    np.max(np.abs(self.acceleration[:, i])) / m.max_acceleration[i]
                ),
                "jerk": float(np.max(np.abs(self.jerk[:, i])) / m.max_jerk[i]),
            }
        return out

    @property
    def limiting_axis(self) -> str | None:
        """The axis closest to (or furthest beyond) one of its limits."""
        if self.duration == 0:
            return None
        r = self.peak_ratios()
        return max(r, key=lambda a: max(r[a].values()))

    def to_csv(self, path: str | FsPath) -> None:
        """Write the samples (t, machine axes and derivatives, workpiece, u) atomically."""

        names = self.machine.axis_names
        cols = ["t_s"]
        cols += [f"{a}" for a in names]
        cols += [f"v{a}" for a in names] + [f"a{a}" for a in names] + [f"j{a}" for a in names]
        cols += ["x", "y", "z", *(a.lower() for a in names[3:]), "u"]
        data = np.column_stack(
            [
                self.t,
                self.axes,
                self.velocity,
                self.acceleration,
                self.jerk,
                self.workpiece,
                self.u,
            ]
        )
        lines = [",".join(cols)]
        lines += [",".join(f"{x:.10g}" for x in row) for row in data]
        atomic_write(path, "\n".join(lines) + "\n")


def _exact_end(value: float, target: float, modulo: bool) -> float:
    if not modulo:
        return target
    return target + 360.0 * round((value - target) / 360.0)


def trajectory(
    machine: Machine,
    p0,
    p1,
    strategy: str = "s3",
    path: str = "tcp-great-circle",
    dt: float = 0.002,
    **options,
) -> Trajectory:
    """Sample the move from ``p0`` to ``p1`` every ``dt`` [s] (the last sample at the end).

    See `travel_time` for the parameters.
    """
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt}")
    pl = move_plan(machine, p0, p1, strategy, path, **options)
    T = pl.duration
    n = int(np.floor(T / dt + 1e-9))
    t = np.arange(n + 1) * dt
    if t[-1] < T - 1e-12:
        t = np.append(t, T)
    t[-1] = T
    u, q, v, a, j = pl.sample(t)
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    if pl.path.kind == "joint":
        wp = machine.to_workpiece(q)
    else:
        wp = pl.path.workpiece(u)
    q[0] = machine.to_machine(p0)
    wp[0] = p0
    q_end = machine.to_machine(p1)
    w_end = p1.copy()
    for k, mod in enumerate(machine.modulo):
        q_end[3 + k] = _exact_end(q[-1, 3 + k], p1[3 + k], mod)
        w_end[3 + k] = _exact_end(wp[-1, 3 + k], p1[3 + k], mod)
    q[-1], wp[-1] = q_end, w_end
    u[0], u[-1] = 0.0, 1.0
    return Trajectory(
        t=t,
        axes=q,
        velocity=v,
        acceleration=a,
        jerk=j,
        workpiece=wp,
        u=u,
        duration=T,
        strategy=strategy,
        path=pl.path.kind if strategy != "s1" else "joint",
        machine=machine,
        fallback=pl.path.fallback if strategy != "s1" else None,
        info=pl.info,
    )
