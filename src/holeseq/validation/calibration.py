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
them). The fit starts each velocity and acceleration limit at the trace's peak (less its
noise) where that is near the given one, first scales each family of limits (every axis'
velocity, ...) as one, then frees every limit, searches out of the kinks where Gauss-Newton
stalls (`_compass`) and polishes; a limit whose standard error is above `UNDETERMINED` is not
determined by the trace and keeps its given value (each `Parameter` tells its uncertainty).
A fit that times the moves worse than the start is not taken. LinuxCNC's whole servo
cycles are steps in the limits, so its continuous time is fitted (the cycles' effect held
from the previous round).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from holeseq.costs.retime import move_times
from holeseq.errors import check_choice
from holeseq.machine.controllers import CONTROLLERS, controller_model
from holeseq.machine.model import Machine
from holeseq.motion.trajectory import travel_time
from holeseq.validation.comparison import Validation, validate
from holeseq.validation.trace import Trace, peaks, position_noise, split_moves

__all__ = ["Calibration", "Parameter", "calibrate"]

FITS = ("limits", "factors")
ROUNDS = 3  # fits, the thresholds' effect on the model renewed between them (noisy traces)
PULL = 1e-3  # weight of the pull to the start, per log-parameter
# the trace's peaks, less their noise, bound the limits from below: less this share (the
# peak of the sampled motion is not the motion's) and this many standard deviations of the
# differentiation noise (the largest of thousands of samples of Gaussian noise rarely
# exceeds 4; a Z acceleration peak came out 4.6 % over the truth at 4 ms, 1e-4 mm noise)
SEEN_MARGIN = 0.97
SEEN_SIGMAS = 4.0
SPAN = np.log(20.0)  # a fitted parameter stays within 1/20 .. 20 times its start
# a trace's peak this close to the given limit or closer starts the fit (`calibrate`)
SEEN_START = 0.5
# a fitted parameter whose standard error (of its logarithm: about the relative one) is
# above this is not determined by the trace and goes back to its given value (`_keep_given`):
# of the limits fitted to 40 simulated moves at 4 ms (11 files, their limits off alike or
# axis by axis), those below it came back within 2.6 standard errors: velocities within
# 0.1 % (se <= 0.2 %), accelerations 5.1 % (se <= 9 %), jerks 14 % (se <= 8.6 %); those
# above, left free, came back up to 58 % .. 145 % off
UNDETERMINED = 0.1
# a first fit whose moves are off by more than this many sampling periods (RMS) stalled:
# the sampling alone puts a move's duration within about 0.4 of one (both ends to half a
# period); the compass search goes on from it
STALLED = 1.0
# the compass search after a stalled fit: 30 evaluations a halving of its step for 15
# limits, more where it moves; of the 11 fits above, one stalled (its mean error -6.3 ms
# without), none took 1000 (`_compass`)
COMPASS_EVALUATIONS = 1000


@dataclass(frozen=True)
class Parameter:
    """One fitted parameter: its ``start`` (given) and ``fitted`` value, and the standard
    error of its logarithm, ``uncertainty`` (about the relative one where it is small).
    Not `determined` (above `UNDETERMINED`), it is back at the start unless that would time
    the moves worse than the noise allows."""

    start: float
    fitted: float
    uncertainty: float

    @property
    def determined(self) -> bool:
        return self.uncertainty <= UNDETERMINED

    def as_dict(self) -> dict:
        return {"start": self.start, "fitted": self.fitted, "uncertainty": self.uncertainty,
                "determined": self.determined}  # fmt: skip


@dataclass
class Calibration:
    """``machine``: the calibrated machine (write it with ``machine.to_toml()``);
    ``before`` / ``after``: validations of the model with the given and the fitted machine;
    ``parameters``: name -> `Parameter`."""

    machine: Machine
    before: Validation
    after: Validation
    parameters: dict[str, Parameter]
    controller: str

    def summary(self) -> dict:
        b, a = self.before.table(), self.after.table()
        name = next(iter(b))
        return {
            "controller": self.controller,
            "moves": len(self.before.moves),
            "before": b[name]["all"],
            "after": a[name]["all"],
            "parameters": {k: p.as_dict() for k, p in self.parameters.items()},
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

    ps = _parameters(machine, trace, moves, strategy, fit)
    names, start, floor, build, family, axis = (ps.names, ps.start, ps.floor, ps.build,
                                                ps.family, ps.axis)  # fmt: skip
    x0 = np.log(start)

    def values(x):  # a parameter at its start is the given value to the last bit
        return np.where(x == x0, start, np.exp(x))

    # a controller keeps its limits: none is below what the trace shows (less the noise)
    lo = np.maximum(x0 - SPAN, np.log(np.maximum(floor, 1e-300)))
    lo = np.minimum(lo, x0 - 1e-9)
    # the fit starts where the trace shows a limit (velocity, acceleration) near the given
    # one: there the model reaches it, and it has a gradient to rise by; a limit above the
    # truth has none to come down by (an axis' jerk too low then stands in for its velocity
    # too high). Far below the given limit, the axis was not limited: started at its peak,
    # it would be, and other limits would make up for it
    near = floor >= SEEN_START * start
    x = np.where(near, np.maximum(np.log(np.maximum(floor, 1e-300)), lo), x0)
    fitted, shift = build(start), before.model[controller][idx] - raw_times(machine)
    hi = x0 + SPAN
    for rnd in range(ROUNDS):
        if rnd:  # the thresholds' effect depends on the model: again at the latest fit
            mm, models = spec(fitted)
            seen = validate(mm, trace, models, moves=moves).model[controller][idx]
            shift = seen - raw_times(fitted)

        def residual(x, shift=shift):
            m = build(np.exp(x))
            r = (raw_times(m) + shift - measured) / max(trace.period, 1e-3)
            return np.concatenate([r, PULL * np.sqrt(idx.size) * (x - x0)])

        if rnd == 0:
            x = _family_fit(residual, x, lo, hi, family, max_evaluations)
        x = _least_squares(residual, x, lo, hi, x0, max_evaluations)
        if rnd == 0 and np.sqrt(np.mean(residual(x)[: idx.size] ** 2)) > STALLED:
            # out of the kink Gauss-Newton stalled in, then polished again; a fit within
            # the sampling noise is not moved by what the noise cannot tell
            x = _compass(residual, x, lo, hi, axis, COMPASS_EVALUATIONS)
            x = _least_squares(residual, x, lo, hi, x0, max_evaluations)
        fitted = build(values(x))
        if not before.noise_corrected:
            break
    sigma = _log_uncertainty(residual, x, idx.size)
    kept = _keep_given(residual, x, x0, sigma, idx.size)
    if not np.array_equal(kept, x):  # the errors where the fit now stands
        x, sigma = kept, _log_uncertainty(residual, kept, idx.size)
    fitted = build(values(x))
    mm1, models1 = spec(fitted)
    after = validate(mm1, trace, models1, moves=moves)
    start_m = build(start)
    mm0s, models0s = spec(start_m)
    at_start = validate(mm0s, trace, models0s, moves=moves)
    sq = lambda v: float(np.sum(v.error[controller][idx] ** 2))  # noqa: E731
    if sq(after) > sq(at_start):  # not taken: the trace tells nothing of the given values
        fitted, after, x, sigma = start_m, at_start, x0, np.full(x0.size, np.inf)
    params = {n: Parameter(float(s), float(f), float(u))
              for n, s, f, u in zip(names, start, values(x), sigma, strict=True)}  # fmt: skip
    return Calibration(fitted, before, after, params, controller)


def _least_squares(residual, x: np.ndarray, lo: np.ndarray, hi: np.ndarray, origin,
                   max_evaluations: int) -> np.ndarray:  # fmt: skip
    """`scipy.optimize.least_squares` of ``residual(x)`` within ``lo <= x <= hi``.

    The solver works in ``y = x - origin + 1``: its finite-difference step is 0.5 % of
    ``max(1, |y|)``, so 0.5 % in log space near the origin whatever its value (at x = 0, a
    factor of 1, a step relative to x would be 1e-8, where s3's shape search can jump by
    tens of microseconds: steps must be larger than those jumps' reach)."""
    from scipy.optimize import least_squares  # 0.7 s to import: here, not at start-up

    off = origin - 1.0
    sol = least_squares(lambda y: residual(y + off), np.clip(x, lo, hi) - off,
                        bounds=(lo - off, hi - off), diff_step=5e-3,
                        max_nfev=max_evaluations)  # fmt: skip
    return sol.x + off


def _family_fit(residual, x: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                family: np.ndarray, max_evaluations: int) -> np.ndarray:  # fmt: skip
    """``x`` with each family of parameters (every axis' velocity, ...) scaled as one to fit
    ``residual``: a few parameters that every move determines, where all of them from far
    off stall in a kink of the max over axes (the trust region shrinks below the
    finite-difference step and `least_squares` stops on xtol)."""
    nf = int(family.max()) + 1
    if nf < 2:
        return x
    zlo = np.array([np.max((lo - x)[family == k]) for k in range(nf)])
    zhi = np.array([np.min((hi - x)[family == k]) for k in range(nf)])

    z = _least_squares(lambda z: residual(x + z[family]), np.zeros(nf), zlo, zhi, 0.0,
                       max_evaluations)  # fmt: skip
    return x + z[family]


def _compass(residual, x: np.ndarray, lo: np.ndarray, hi: np.ndarray, axis: np.ndarray,
             max_evaluations: int, step: float = np.log(2.0),
             tol: float = 2e-3) -> np.ndarray:  # fmt: skip
    """Compass search of ``sum(residual(x)^2)`` from ``x``: each parameter up and down by
    ``step`` (log space), then each two of one axis (same ``axis`` index) together, both
    ways each (a jerk too low that stands in for a velocity too high is fixed by both at
    once only), the first direction that lowers the sum taken, the step halved when none
    does, down to ``tol`` or ``max_evaluations``."""
    n = x.size
    e = np.eye(n)
    dirs = [e[k] * sign for k in range(n) for sign in (1.0, -1.0)]
    for k in range(n):
        for m in range(k + 1, n):
            if axis[k] == axis[m]:
                dirs += [e[k] * a + e[m] * b for a in (1.0, -1.0) for b in (1.0, -1.0)]
    c = float(np.sum(residual(x) ** 2))
    evaluations = 0
    while step > tol and evaluations < max_evaluations:
        moved = False
        for d in dirs:
            t = np.clip(x + step * d, lo, hi)
            if np.array_equal(t, x):
                continue
            ct = float(np.sum(residual(t) ** 2))
            evaluations += 1
            if ct < c:
                x, c, moved = t, ct, True
                break
        if not moved:
            step *= 0.5
    return x


def _log_uncertainty(residual, x: np.ndarray, n: int, step: float = 0.02) -> np.ndarray:
    """Standard errors of the fitted log-parameters ``x`` (the first ``n`` residuals are the
    moves', the rest the pull to the start): the Gauss-Newton covariance ``s^2 (J^T J)^-1``
    with the pull as the prior, ``s^2`` the moves' residual variance, from forward and from
    backward differences of ``step`` (log space), the larger of the two: a limit the fit left
    where the move that reached it shows its peak moves the residuals one way only (lower,
    that move is slower; higher, nothing changes), and is not determined."""
    r0 = residual(x)
    up = np.empty((r0.size, x.size))
    down = np.empty((r0.size, x.size))
    for k in range(x.size):
        e = np.zeros(x.size)
        e[k] = step
        up[:, k] = (residual(x + e) - r0) / step
        down[:, k] = (r0 - residual(x - e)) / step
    s2 = float(np.sum(r0[:n] ** 2)) / max(n - x.size, 1)
    se = [np.sqrt(s2 * np.diag(np.linalg.inv(J.T @ J))) for J in (up, down)]
    return np.maximum(*se)


def _keep_given(residual, x: np.ndarray, x0: np.ndarray, sigma: np.ndarray,
                n: int) -> np.ndarray:  # fmt: skip
    """``x`` with each parameter back at its given value ``x0`` where that keeps the moves'
    sum of squares within one residual variance of the fit's (indistinguishable in the
    noise), the least determined (largest ``sigma``) first: a limit no move depends on, or
    one that the fit's start (the trace's peak) left just reached by the move that showed
    it, goes back; one that matters, alone or together with others, stays fitted."""
    r = residual(x)[:n]
    ssr = float(np.sum(r**2))
    limit = ssr + ssr / max(n - x.size, 1)
    for k in np.argsort(-sigma):
        t = x.copy()
        t[k] = x0[k]
        st = float(np.sum(residual(t)[:n] ** 2))
        if st <= limit:
            x = t
    return x


def _peak_floor(peak: np.ndarray, sigma: np.ndarray, period: float) -> np.ndarray:
    """Lower bounds (2, 5) of the velocity and acceleration limits from the trace's peaks
    ``peak`` (2, 5) by central differences (`peaks`) of positions with noise ``sigma``
    (5,) sampled every ``period`` [s]: the noise of a difference quotient is
    ``sigma sqrt(2) / (2 dt)``, of the second ``sigma sqrt(6) / (4 dt^2)``."""
    dt = max(period, 1e-9)
    noise = np.vstack([sigma * np.sqrt(2.0) / (2.0 * dt), sigma * np.sqrt(6.0) / (4.0 * dt * dt)])
    return np.maximum(SEEN_MARGIN * peak - SEEN_SIGMAS * noise, 0.0)


@dataclass(frozen=True)
class _Parameters:
    """The fitted parameters: ``names``, ``start`` values, lower bounds ``floor`` (0: none),
    ``build(values) -> Machine``, each one's ``family`` (an index: the limits of one kind
    over the axes; all one family where there is nothing to scale together) and ``axis``
    (an index; all one where the parameters are not an axis')."""

    names: list[str]
    start: np.ndarray
    floor: np.ndarray
    build: Callable[[np.ndarray], Machine]
    family: np.ndarray
    axis: np.ndarray


def _parameters(machine: Machine, trace: Trace, moves, strategy: str, fit: str) -> _Parameters:
    """The parameters `calibrate` fits (`_Parameters`)."""
    if fit == "factors":
        ctl = machine.controller
        names = ["g00_accel_factor", "g00_jerk_factor"]
        start = np.array([ctl.get(n, 1.0) for n in names], dtype=float)

        def build(v):
            return replace(machine, controller={**machine.controller, names[0]: float(v[0]),
                                                names[1]: float(v[1])})  # fmt: skip

        one = np.zeros(2, dtype=np.int64)
        return _Parameters(names, start, np.zeros(2), build, one, one)
    if strategy == "linuxcnc":
        w0 = np.array(machine.controller.get("world", machine.limits[:2]), dtype=float)
        seen = _world_peaks(machine, trace, moves)
        w = np.maximum(seen, w0)
        floor = _peak_floor(seen, position_noise(machine.to_workpiece(trace.q)), trace.period)
        names = [
            f"world.{a}.{k}"
            for k in ("max_velocity", "max_acceleration")
            for a in machine.axis_names
        ]

        def build(v):
            ww = np.asarray(v).reshape(2, 5)
            return replace(machine, controller={**machine.controller, "world": ww.tolist()})

        return _Parameters(names, w.ravel(), floor.ravel(), build, np.repeat(np.arange(2), 5),
                           np.tile(np.arange(5), 2))  # fmt: skip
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

    floor = _peak_floor(np.vstack([vseen, aseen]), position_noise(trace.q), trace.period)
    floor = np.concatenate([floor.ravel(), np.zeros(5)])
    return _Parameters(names, lim.ravel(), floor, build, np.repeat(np.arange(3), 5),
                       np.tile(np.arange(5), 3))  # fmt: skip
