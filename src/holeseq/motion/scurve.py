"""Rest-to-rest jerk-limited 7-segment ("s-curve") profiles in closed form (thesis section 4.2).

Segments 1, 3, 5, 7 have constant jerk ±J, segments 2 and 6 constant acceleration ±A, segment 4
constant velocity V. Four cases (the thesis' numbering):

======  =====================  ==========================
case    cruise (T4 > 0)        constant acceleration (T2 > 0)
======  =====================  ==========================
1       no                     no
2       no                     yes
3       yes                    no
4       yes                    yes
======  =====================  ==========================
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import float64, njit, vectorize

__all__ = ["SCurve", "scurve_duration"]


@njit(cache=True)
def scurve_segments(L, V, A, J):
    """Durations ``(tj, ta, tv)`` [s]: each jerk phase, each constant-acceleration phase and
    the cruise, of the minimum-time rest-to-rest profile over distance ``L`` (``L >= 0``).
    Total duration ``4 tj + 2 ta + tv``."""
    if L <= 0.0:
        return 0.0, 0.0, 0.0
    if V * J >= A * A:  # V needs the acceleration limit
        tj = A / J
        ta = V / A - A / J
        t_acc = tj * 2.0 + ta
    else:
        tj = math.sqrt(V / J)
        ta = 0.0
        t_acc = 2.0 * tj
    if L >= V * t_acc:  # cases 3 and 4: V is reached, cruise for the rest
        return tj, ta, (L - V * t_acc) / V
    # cases 1 and 2: V is not reached
    if L * J * J >= 2.0 * A * A * A:
        b = A * A / J
        c = L * A
        vp = 2.0 * c / (b + math.sqrt(b * b + 4.0 * c))  # stable root of vp^2 + b vp - c
        return A / J, vp / A - A / J, 0.0
    return (L / (2.0 * J)) ** (1.0 / 3.0), 0.0, 0.0


@njit(cache=True)
def scurve_time(L, V, A, J):
    """Minimum duration [s] of the rest-to-rest profile over ``|L|``."""
    tj, ta, tv = scurve_segments(abs(L), V, A, J)
    return 4.0 * tj + 2.0 * ta + tv


def _scurve_time(L, V, A, J):
    return scurve_time(L, V, A, J)


@functools.cache
def _duration_ufunc():
    """`scurve_time` as a ufunc, made on first use: a signature given at import compiles (or
    loads from the cache) there, 0.2-0.3 s of every start of the command."""
    return vectorize([float64(float64, float64, float64, float64)], cache=True)(_scurve_time)


def scurve_duration(distance, max_velocity, max_acceleration, max_jerk):
    """Minimum rest-to-rest duration [s] under velocity, acceleration and jerk limits.

    Broadcasts over numpy arrays.

    Parameters
    ----------
    distance : array_like
        Travel [mm or deg]; its sign is ignored.
    max_velocity, max_acceleration, max_jerk : array_like
        Limits [unit/s, unit/s^2, unit/s^3], all > 0.

    Returns
    -------
    float or ndarray
    """
    V = np.asarray(max_velocity, dtype=float)
    A = np.asarray(max_acceleration, dtype=float)
    J = np.asarray(max_jerk, dtype=float)
    for name, x in (("max_velocity", V), ("max_acceleration", A), ("max_jerk", J)):
        if not np.all(x > 0):
            raise ValueError(f"{name} must be > 0, got {x.min() if x.size else x}")
    out = _duration_ufunc()(np.asarray(distance, dtype=float), V, A, J)
    return float(out) if np.ndim(out) == 0 else out


@njit(cache=True)
def reduced_velocity(L, T, V, A, J):
    """The velocity limit ``V' <= V`` whose profile over ``L`` lasts exactly ``T`` [s]
    (``T >=`` the minimum duration); used to synchronise an axis to a slower one."""
    if L <= 0.0:
        return 0.0
    if scurve_time(L, V, A, J) >= T:
        return V
    lo, hi = 0.0, V
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= 0.0:
            break
        if scurve_time(L, mid, A, J) > T:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * V:
            break
    return hi


class SCurve:
    """A rest-to-rest 7-segment profile from 0 to ``distance``.

    Parameters
    ----------
    distance : float
        Signed travel [mm or deg]; the profile moves in its direction.
    max_velocity, max_acceleration, max_jerk : float
        Limits (> 0). The profile is the time-optimal one under them.

    Attributes
    ----------
    durations : ndarray, shape (7,)
        Segment durations T1..T7 [s].
    duration : float
    case : int
        1..4, see the module docstring.
    peak_velocity, peak_acceleration : float
        Reached magnitudes.
    """

    def __init__(
        self, distance: float, max_velocity: float, max_acceleration: float, max_jerk: float
    ) -> None:
        for name, x in (
            ("max_velocity", max_velocity),
            ("max_acceleration", max_acceleration),
            ("max_jerk", max_jerk),
        ):
            if not (x > 0 and math.isfinite(x)):
                raise ValueError(f"{name} must be > 0 and finite, got {x}")
        self.distance = float(distance)
        self.max_velocity = float(max_velocity)
        self.max_acceleration = float(max_acceleration)
        self.max_jerk = float(max_jerk)
        tj, ta, tv = scurve_segments(abs(self.distance), max_velocity, max_acceleration, max_jerk)
        self._set(tj, ta, tv, max_jerk)

    @classmethod
    def from_segments(cls, distance: float, tj: float, ta: float, tv: float, jerk: float) -> SCurve:
        """A profile of given jerk, constant-acceleration and cruise durations and jerk."""
        self = cls.__new__(cls)
        self.distance = float(distance)
        self._set(tj, ta, tv, jerk)
        self.max_jerk = jerk
        self.max_acceleration = self.peak_acceleration
        self.max_velocity = self.peak_velocity
        return self

    def _set(self, tj: float, ta: float, tv: float, J: float) -> None:
        self.durations = np.array([tj, ta, tj, tv, tj, ta, tj])
        self.duration = float(self.durations.sum())
        self.case = (1 if ta <= 0 else 2) + (2 if tv > 0 else 0)
        sign = 1.0 if self.distance >= 0 else -1.0
        jerks = sign * J * np.array([1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0])
        if self.duration == 0.0:
            jerks[:] = 0.0
        # state (p, v, a) at every segment start
        st = np.zeros((8, 3))
        for k in range(7):
            d, j = self.durations[k], jerks[k]
            p, v, a = st[k]
            st[k + 1] = (
                p + v * d + a * d * d / 2 + j * d**3 / 6,
                v + a * d + j * d * d / 2,
                a + j * d,
            )
        st[7] = (self.distance, 0.0, 0.0)  # exact at the end
        self._jerks = jerks
        self._states = st
        self._starts = np.concatenate([[0.0], np.cumsum(self.durations)])
        self.peak_velocity = float(abs(st[3, 1]) if self.duration else 0.0)
        self.peak_acceleration = float(np.max(np.abs(st[:, 2])))

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration and jerk at times ``t`` [s] (clipped to the
        profile; at a segment boundary the jerk of the later segment)."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        k = np.clip(np.searchsorted(self._starts, t, side="right") - 1, 0, 6)
        tau = t - self._starts[k]
        p0, v0, a0 = self._states[k].T
        j = self._jerks[k]
        pos = p0 + v0 * tau + a0 * tau**2 / 2 + j * tau**3 / 6
        vel = v0 + a0 * tau + j * tau**2 / 2
        acc = a0 + j * tau
        end = t >= self.duration
        pos = np.where(end, self.distance, pos)
        vel = np.where(end, 0.0, vel)
        acc = np.where(end, 0.0, acc)
        return pos, vel, acc, np.where(end, 0.0, j)

    def __repr__(self) -> str:
        return (
            f"SCurve(distance={self.distance:g}, duration={self.duration:.6g} s, "
            f"case={self.case}, durations={np.round(self.durations, 9).tolist()})"
        )
