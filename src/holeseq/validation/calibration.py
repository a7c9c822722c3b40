"""Calibration: the effective limits that make a controller model match a measured trace.

The thesis could not disclose its machine's limits, and planners often do not know theirs.
`calibrate` fits, for one controller model, either

* ``fit="limits"``: every axis' velocity, acceleration and jerk (s1-s4; for ``linuxcnc`` the
  ``[AXIS_*]`` velocity and acceleration of the programmed coordinates), or
* ``fit="factors"``: the G00 acceleration and jerk factors (Sinumerik models),

by least squares on the moves' durations (log-parameters, a weak pull to the start so that
limits no move depends on stay where they were, and no velocity or acceleration limit below
the trace's own peak: a controller keeps its limits). The start is the machine file's value,
or the trace's peak where that is higher (the file is then wrong). Every move is fitted
(which ones matured early only the unknown limits could tell; the report after the fit flags
them). A fit that times the moves worse than the start is not taken. LinuxCNC's whole servo
cycles are steps in the limits, so its continuous time is fitted (the cycles' effect held
from the previous round).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from holeseq.costs.retime import move_times
from holeseq.errors import check_choice
from holeseq.machine.controllers import CONTROLLERS, controller_model
from holeseq.machine.model import Machine
from holeseq.motion.trajectory import travel_time
from holeseq.validation.comparison import Validation, validate
from holeseq.validation.trace import Trace, peaks, split_moves

__all__ = ["Calibration", "calibrate"]

FITS = ("limits", "factors")
ROUNDS = 3  # fits, the thresholds' effect on the model renewed between them (noisy traces)
PULL = 1e-3  # weight of the pull to the start, per log-parameter
SEEN_MARGIN = 0.97  # the trace's peaks, less their noise, bound the limits from below
SPAN = np.log(20.0)  # a fitted parameter stays within 1/20 .. 20 times its start


@dataclass
class Calibration:
    """``machine``: the calibrated machine (write it with ``machine.to_toml()``);
    ``before`` / ``after``: validations of the model with the given and the fitted machine;
    ``parameters``: name -> (start, fitted)."""

    machine: Machine
    before: Validation
    after: Validation
    parameters: dict[str, tuple[float, float]]
    controller: str

    def summary(self) -> dict:
        b, a = self.before.table(), self.after.table()
        name = next(iter(b))
        return {
            "controller": self.controller,
            "moves": len(self.before.moves),
            "before": b[name]["all"],
            "after": a[name]["all"],
            "parameters": {k: {"start": s, "fitted": f} for k, (s, f) in self.parameters.items()},
        }


def _world_peaks(machine: Machine, trace: Trace, moves) -> np.ndarray:
    """Peak velocity and acceleration (2, 5) of the programmed coordinates over the moves."""
    w = machine.to_workpiece(trace.q)  # the programmed coordinates (TCP mode)
    out = np.zeros((2, 5))
    for m in moves:
        v, a = peaks(trace.t[m.samples], w[m.samples])
        out[0] = np.maximum(out[0], v)
        out[1] = np.maximum(out[1], a)
    return out


def calibrate(
    machine: Machine,
    trace: Trace,
    controller: str = "sinumerik-traori",
    *,
    path: str = "tcp-great-circle",
    blend: str | None = None,
    fit: str = "limits",
    max_evaluations: int = 200,
) -> Calibration:
    """Fit ``controller``'s model to ``trace`` (see the module); ``path`` is the program's
    orientation path for the controllers that follow it."""
    check_choice(fit, FITS, "fit")
    check_choice(controller, CONTROLLERS, "controller")
    c = CONTROLLERS[controller]
    if fit == "factors" and not c.g00_factors:
        raise ValueError(f"controller {controller!r} has no G00 factors to fit")
    moves = split_moves(trace)
    if not moves:
        raise ValueError("the trace has no rest-to-rest move")

    def spec(m: Machine) -> tuple[Machine, dict]:
        cm = controller_model(controller, m, path, blend)
        return cm.machine, {controller: {"strategy": cm.strategy, "path": cm.path, **cm.options}}

    mm0, models0 = spec(machine)
    before = validate(mm0, trace, models0, moves=moves)
    # every move is fitted: which ones matured early (reached no limit) only the limits
    # being fitted could tell
    idx = np.arange(len(moves))
    measured = before.measured[idx]
    # the thresholds' effect on the model (noisy traces), taken as fixed during the fit
    cm0 = controller_model(controller, machine, path, blend)
    strategy, p, opts = cm0.strategy, cm0.path, cm0.options
    q0 = np.array([m.q0 for m in moves])[idx]
    q1 = np.array([m.q1 for m in moves])[idx]
    nodes = np.vstack([machine.to_workpiece(q0), machine.to_workpiece(q1)])
    ii, jj = np.arange(idx.size), idx.size + np.arange(idx.size)

    def raw_times(m: Machine) -> np.ndarray:
        mm = controller_model(controller, m, path, blend).machine
        if strategy == "linuxcnc":  # whole servo cycles are steps: fit the continuous time
            mm = replace(mm, controller={**mm.controller, "servo_period": 0.0})
        if opts:
            return np.array([travel_time(mm, nodes[a], nodes[b], strategy, p, **opts)
                             for a, b in zip(ii, jj, strict=True)])  # fmt: skip
        return move_times(mm, nodes, ii, jj, strategy, p, quiet=True)

    names, start, floor, build = _parameters(machine, trace, moves, strategy, fit)
    x0 = np.log(start)
    # a controller keeps its limits: none is below what the trace shows (less the noise)
    lo = np.maximum(x0 - SPAN, np.log(np.maximum(floor * SEEN_MARGIN, 1e-300)))
    lo = np.minimum(lo, x0 - 1e-9)
    x, fitted, shift = x0, build(start), before.model[controller][idx] - raw_times(machine)
    for rnd in range(ROUNDS):
        if rnd:  # the thresholds' effect depends on the model: again at the latest fit
            mm, models = spec(fitted)
            seen = validate(mm, trace, models, moves=moves).model[controller][idx]
            shift = seen - raw_times(fitted)

        # the solver works in y = x - x0 + 1: its finite-difference step is relative to y, so
        # 0.5 % in log space whatever the start (at x = 0, a factor of 1, a step relative to x
        # would be 1e-8, where s3's shape search can jump by tens of microseconds: steps
        # must be larger than those jumps' reach)
        def residual(y, shift=shift):
            x = y - 1.0 + x0
            m = build(np.exp(x))
            r = (raw_times(m) + shift - measured) / max(trace.period, 1e-3)
            return np.concatenate([r, PULL * np.sqrt(idx.size) * (x - x0)])

        from scipy.optimize import least_squares  # 0.7 s to import: here, not at start-up

        sol = least_squares(
            residual,
            np.clip(x, lo, x0 + SPAN) - x0 + 1.0,
            bounds=(lo - x0 + 1.0, SPAN + 1.0),
            diff_step=5e-3,
            max_nfev=max_evaluations,
        )
        x = sol.x - 1.0 + x0
        fitted = build(np.exp(x))
        if not before.noise_corrected:
            break
    mm1, models1 = spec(fitted)
    after = validate(mm1, trace, models1, moves=moves)
    start_m = build(start)
    mm0s, models0s = spec(start_m)
    at_start = validate(mm0s, trace, models0s, moves=moves)
    sq = lambda v: float(np.sum(v.error[controller][idx] ** 2))  # noqa: E731
    if sq(after) > sq(at_start):
        fitted, after, x = start_m, at_start, x0
    params = {n: (float(s), float(f)) for n, s, f in zip(names, start, np.exp(x), strict=True)}
    return Calibration(fitted, before, after, params, controller)


def _parameters(machine: Machine, trace: Trace, moves, strategy: str, fit: str):
    """Names, start values and ``build(values) -> Machine`` of the fitted parameters."""
    if fit == "factors":
        ctl = machine.controller
        names = ["g00_accel_factor", "g00_jerk_factor"]
        start = np.array([ctl.get(n, 1.0) for n in names], dtype=float)

        def build(v):
            return replace(machine, controller={**machine.controller, names[0]: float(v[0]),
                                                names[1]: float(v[1])})  # fmt: skip

        return names, start, np.zeros(2), build
    if strategy == "linuxcnc":
        w0 = np.array(machine.controller.get("world", machine.limits[:2]), dtype=float)
        seen = _world_peaks(machine, trace, moves)
        w = np.maximum(seen, w0)
        names = [
            f"world.{a}.{k}"
            for k in ("max_velocity", "max_acceleration")
            for a in machine.axis_names
        ]

        def build(v):
            ww = np.asarray(v).reshape(2, 5)
            return replace(machine, controller={**machine.controller, "world": ww.tolist()})

        return names, w.ravel(), seen.ravel(), build
    lim = np.array(machine.limits, dtype=float)
    vseen = np.max([m.peak_velocity for m in moves], axis=0)
    aseen = np.max([m.peak_acceleration for m in moves], axis=0)
    lim[0] = np.maximum(vseen, lim[0])
    lim[1] = np.maximum(aseen, lim[1])
    keys = ("max_velocity", "max_acceleration", "max_jerk")
    names = [f"{a}.{k}" for k in keys for a in machine.axis_names]

    def build(v):
        vv = np.asarray(v).reshape(3, 5)
        return machine.with_limits(**{a: {k: float(vv[r, i]) for r, k in enumerate(keys)}
                                      for i, a in enumerate(machine.axis_names)})  # fmt: skip

    floor = np.concatenate([vseen, aseen, np.zeros(5)])
    return names, lim.ravel(), floor, build
