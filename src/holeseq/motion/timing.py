"""Timing laws ("strategies") that put a time on a path: a string-keyed registry of
interchangeable planners with one signature, ``plan(machine, path, **options) -> Plan``.

See `holeseq.motion.kernels` for the methods, `holeseq.motion.plan` for `Plan` and the knobs.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable

import numpy as np

from holeseq.errors import check_choice
from holeseq.machine import Machine
from holeseq.motion import kernels, topp
from holeseq.motion.paths import Path, make_path
from holeseq.motion.plan import (
    FP_ITERS,
    G_MIN,
    GRID_POINTS,
    SHAPE_TOL,
    STEP0,
    VERIFY_SAMPLES,
    Plan,
    canonical,
    chain,
    profile_many,
)
from holeseq.motion.scurve import SCurve, reduced_velocity
from holeseq.motion.spec import world_limits

__all__ = ["KERNEL_STRATEGIES", "STRATEGIES", "Plan", "plan"]


def plan_s1(machine: Machine, path: Path) -> Plan:
    """Joint space, every axis its own s-curve, synchronised to the slowest (section 4.3).

    The path only supplies the end points (a modulo C axis goes the shortest way)."""
    joint = make_path(machine, path.p0, path.p1, "joint")
    q0 = joint.params[1:6].copy()
    dq = joint.params[6:11].copy()
    lim = machine.limits
    T = float(kernels.s1_time(canonical(machine, joint).params[6:11], lim))
    curves: list = []

    def sampler(t):
        if not curves:  # built on first use: timing a move needs only T
            for i in range(5):
                v = reduced_velocity(abs(dq[i]), T, lim[0, i], lim[1, i], lim[2, i])
                curves.append(SCurve(dq[i], v, lim[1, i], lim[2, i]) if dq[i] != 0 else None)
        slow = int(np.argmax([c.duration if c else 0.0 for c in curves]))
        n = t.shape[0]
        out = [np.zeros((n, 5)) for _ in range(4)]
        for i, c in enumerate(curves):
            out[0][:, i] = q0[i]
            if c is not None:
                p, v, a, j = c.evaluate(t)
                out[0][:, i] += p
                out[1][:, i], out[2][:, i], out[3][:, i] = v, a, j
        u = out[0][:, slow] - q0[slow]
        u = u / dq[slow] if dq[slow] != 0 else np.where(t >= T, 1.0, 0.0)
        return (u, *out)

    return Plan("s1", joint, T, sampler, {})


def plan_s2(machine: Machine, path: Path, *, grid_points: int = GRID_POINTS) -> Plan:
    """One s-curve on u with the limits of eq. (4.16) and (4.19) (approximate)."""
    vu, au, ju, T = kernels.s2_plan(canonical(machine, path).params, machine.limits, grid_points)
    curve = SCurve(1.0, vu, au, ju) if T > 0 else None

    def sampler(t):
        if curve is None:
            z = np.zeros_like(t)
            return chain(path, np.where(t > 0, 1.0, 0.0), z, z, z)
        return chain(path, *curve.evaluate(t))

    info = {"u_dot_max": vu, "u_ddot_max": au, "u_dddot_max": ju}
    return Plan("s2", path, float(T), sampler, info)


def plan_s3(
    machine: Machine,
    path: Path,
    *,
    grid_points: int = GRID_POINTS,
    shape_tol: float = SHAPE_TOL,
    verify_samples: int = VERIFY_SAMPLES,
) -> Plan:
    """The fastest s-curve on u within every axis' limits (section 4.4.1.2; searched exactly
    in time scale and by pattern search in shape, see `holeseq.motion.kernels`)."""
    f, g, lam = kernels.s3_plan(
        canonical(machine, path).params,
        machine.limits,
        grid_points,
        FP_ITERS,
        STEP0,
        shape_tol,
        G_MIN,
        verify_samples,
    )

    def sampler(t):
        if lam == 0.0:
            z = np.zeros_like(t)
            return chain(path, np.where(t > 0, 1.0, 0.0), z, z, z)
        pr = profile_many(f, g, lam, t)
        return chain(path, pr[0], pr[1], pr[2], pr[3])

    return Plan("s3", path, float(lam), sampler, {"shape_f": f, "shape_g": g})


def plan_s4(machine: Machine, path: Path, **options) -> Plan:
    """The time-optimal law along the path: linear programs on a B-spline of ``u_dot^2``
    (section 4.4.2, with the changes documented in `holeseq.motion.topp`)."""
    return topp.plan_s4(machine, path, **options)


def plan_linuxcnc(machine: Machine, path: Path, *, blend: str = "G64") -> Plan:
    """LinuxCNC 2.9's G0 in TCP mode (`kernels.linuxcnc_time`): the tool tip straight, B and C
    linear (the ``tcp-axes-linear`` path, whatever ``path`` asked), a trapezoid on the line
    under the world limits, whole servo cycles."""
    lin = make_path(machine, path.p0, path.p1, "tcp-axes-linear")
    lim = world_limits(machine, blend)
    period = float(machine.controller.get("servo_period", 0.001))
    d = np.empty(5)
    kernels.world_delta(path.p0, path.p1, machine.kinematic_array, d)
    T = float(kernels.linuxcnc_time(d, lim, period))
    with np.errstate(divide="ignore"):
        ad = np.abs(d)
        mv = ad > kernels.STANDSTILL
        v = float(np.min(lim[0, mv] / ad[mv])) if mv.any() else np.inf
        a = float(np.min(lim[1, mv] / ad[mv])) if mv.any() else np.inf
    Tc = float(kernels.trapezoid_time(v, a)) if mv.any() else 0.0
    # sampled as the continuous trapezoid stretched over the whole cycles it occupies, so a
    # trace of it and LinuxCNC's own are alike to within a cycle
    r = Tc / T if T > 0 else 1.0

    def sampler(t):
        tau = np.clip(t * r, 0.0, Tc)
        ta = min(v / a, 0.5 * Tc) if Tc > 0 else 0.0
        vp = a * ta
        rise = 0.5 * a * tau**2
        cruise = 0.5 * a * ta**2 + vp * (tau - ta)
        fall = 1.0 - 0.5 * a * (Tc - tau) ** 2
        u = np.where(tau < ta, rise, np.where(tau <= Tc - ta, cruise, fall))
        ud = np.where(tau < ta, a * tau, np.where(tau <= Tc - ta, vp, a * (Tc - tau))) * r
        udd = np.where(tau < ta, a, np.where(tau <= Tc - ta, 0.0, -a)) * r * r
        udd = np.where((t <= 0) | (t >= T), 0.0, udd)
        u = np.where(Tc > 0, u, np.where(t > 0, 1.0, 0.0))
        return chain(lin, u, ud, udd, np.zeros_like(u))

    info = {"blend": blend, "continuous_s": Tc, "servo_period_s": period, "u_dot_max": v,
            "u_ddot_max": a}  # fmt: skip
    return Plan("linuxcnc", lin, T, sampler, info)


STRATEGIES: dict[str, Callable[..., Plan]] = {
    "s1": plan_s1,
    "s2": plan_s2,
    "s3": plan_s3,
    "s4": plan_s4,
    "linuxcnc": plan_linuxcnc,
}
# strategies the compiled kernels (`kernels.move_time`, the time matrix) run
KERNEL_STRATEGIES = ("s1", "s2", "s3", "linuxcnc")


def plan(machine: Machine, path: Path, strategy: str = "s3", **options) -> Plan:
    """Time ``path`` with the named strategy; an option it does not take is an error (named,
    with the ones it takes), never swallowed."""
    fn = STRATEGIES[check_choice(strategy, STRATEGIES, "strategy")]
    params = inspect.signature(fn).parameters
    if not any(p.kind is p.VAR_KEYWORD for p in params.values()):  # s4 checks its own
        takes = [n for n, p in params.items() if p.kind is p.KEYWORD_ONLY]
        for name in options:
            if name not in takes:
                raise ValueError(f"strategy {strategy!r} takes no option {name!r} "
                                 f"(it takes: {', '.join(takes) or 'none'})")  # fmt: skip
    return fn(machine, path, **options)
