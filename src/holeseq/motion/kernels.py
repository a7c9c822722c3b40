"""Numba kernels of the timing laws; shared by `travel_time` and the time-matrix loops.

Strategies
----------
s1
    Joint space: every axis its own time-optimal s-curve, synchronised to the slowest
    (thesis section 4.3). The move time is the slowest axis' minimum time.
s2
    One s-curve on the path parameter u with limits from eq. (4.16) and (4.19): each axis'
    limit divided by ``max_u |q_i'(u)|``. Approximate: the neglected terms of eq. (4.13) may
    push an axis beyond its limit.
s3
    The fastest s-curve on u whose whole move keeps every axis' velocity, acceleration and
    jerk (eq. 4.13, all terms) within its limit. The thesis bisects ``u_dot_max`` and
    ``u_ddot_max``; here the search is exact in the time scale and 2-D in the shape:

    * a rest-to-rest s-curve over L = 1 is fixed by its duration T and two shape numbers,
      ``f = (4 tj + 2 ta) / T`` (the share of T spent accelerating and braking) and
      ``g = 4 tj / (4 tj + 2 ta)`` (the share of that spent in jerk phases);
    * stretching time by ``lam`` divides axis velocities by ``lam``, accelerations by
      ``lam^2`` and jerks by ``lam^3`` (eq. 4.13 is homogeneous), so for a shape the shortest
      feasible duration is ``lam = max(r_v, r_a^(1/2), r_j^(1/3))``, where ``r_*`` are the
      peak/limit ratios of the T = 1 profile;
    * ``lam(f, g)`` is minimised (`s3_shape`) over candidates — the thesis' iteration done
      multiplicatively (push each u-limit until its own family of axis limits is met; the
      first iterate is the s2 shape) and a coarse grid — then by a pattern search in
      ``(f, log10 g)``; the ratios are evaluated on a grid in u (path derivatives and the
      limits folded into one coefficient table per move, the profile's state computed once
      for u and 1 - u) plus the profile's segment boundaries, where the jerk jumps, from both
      sides; a shape is first tried on the few model points that ruled out recent ones, and
      one of them reaching the best time so far rules it out without the whole model, so the
      search takes the same steps as one evaluating every shape in full, at a fraction of
      the cost;
    * the result is checked against the exact path at ``K`` instants of the final
      trajectory and, if a limit is exceeded there, stretched by the exact ratio; a move
      stretched by more than `RETRY_STRETCH` (the model missed a peak between its points,
      as the rotary axis' swing past the pole near an end) is searched again on a grid of
      four times the intervals, and the shorter checked move kept.

    The grid and the check evaluate the path in batches of instants, in loops LLVM
    vectorises (`holeseq.motion.paths.path_derivatives`: to the last bit what `path_eval`
    gives at each), the check's refinements of its peaks in lockstep (`_zoom_peaks`), each
    batch a multiple of the loops' 4 points.

    Measured on the sample panel's moves (``bench/move.py``, 200 moves): within 3e-4 (mean)
    and 2.8 % (worst) of a dense search's optimum on the same model.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from holeseq.machine.kinematics import K_MODULO
from holeseq.motion.paths import (
    BATCH,
    D2R,
    KIND_JOINT,
    NPARAM,
    R2D,
    W_D,
    W_ROWS,
    W_U,
    _wrap,
    build_path,
    path_derivatives,
    path_eval,
)
from holeseq.motion.scurve import scurve_segments, scurve_time

# the joint path's kind as a numpy integer: numba compiles a function once for each Python
# int constant it is called with (and once for int64 variables), so `build_path` twice
JOINT_KIND = np.int64(KIND_JOINT)

EPS_SHAPE = 1e-6
# an axis moving less than this [mm or deg] stands still (no time, no overflow in V / q')
STANDSTILL = 1e-12


@njit(cache=True)
def s1_time(dq, lim):
    """Slowest axis' minimum rest-to-rest time for travels ``dq`` (5,), limits ``lim`` (3, 5)."""
    t = 0.0
    for i in range(5):
        if abs(dq[i]) <= STANDSTILL:
            continue
        ti = scurve_time(abs(dq[i]), lim[0, i], lim[1, i], lim[2, i])
        if ti > t:
            t = ti
    return t


@njit(cache=True)
def path_grid(P, M, D, higher=True, w=None):
    """q', q'', q''' on the uniform grid of M points in u, by `path_derivatives` (``w`` its
    workspace, or None): ``D`` (3, M, 5); without ``higher``, q' alone into ``D[0]`` (s2
    needs no more; q' is the same to the last bit as `path_eval` gives, with or without the
    higher derivatives)."""
    if w is None:
        w = np.empty(W_ROWS * BATCH)
    for c0 in range(0, M, BATCH):
        nb = min(BATCH, M - c0)
        for k in range(nb):
            w[W_U * BATCH + k] = (c0 + k) / (M - 1.0)
        path_derivatives(P, w, nb, higher)
        for r in range(3 if higher else 1):
            for i in range(5):
                row = (W_D + 5 * r + i) * BATCH
                for k in range(nb):
                    D[r, c0 + k, i] = w[row + k]


@njit(cache=True)
def s2_limits(D, lim):
    """Eq. (4.16), (4.19): u-limits ``(V_u, A_u, J_u)`` from max |q_i'| on the grid."""
    vu, au, ju = np.inf, np.inf, np.inf
    M = D.shape[1]
    for i in range(5):
        g = 0.0
        for m in range(M):
            a = abs(D[0, m, i])
            if a > g:
                g = a
        if g > STANDSTILL:
            vu = min(vu, lim[0, i] / g)
            au = min(au, lim[1, i] / g)
            ju = min(ju, lim[2, i] / g)
    return vu, au, ju


@njit(cache=True)
def _shape(f, g):
    """Segment durations and jerk of the T = 1, L = 1 profile of shape (f, g)."""
    tj = f * g / 4.0
    ta = f * (1.0 - g) / 2.0
    tv = 1.0 - f
    J = 1.0 / (tj * (tj + ta) * (2.0 * tj + ta + tv))
    return tj, ta, tv, J


@njit(cache=True)
def _boundaries(tj, ta, J):
    """Peak acceleration and (u, u_dot) at the ends of the first three segments of the T = 1
    profile: ``A, u1, v1, u2, v2, u3, vp``."""
    A = J * tj
    u1 = J * tj**3 / 6.0
    v1 = J * tj * tj / 2.0
    u2 = u1 + v1 * ta + A * ta * ta / 2.0
    v2 = v1 + A * ta
    u3 = u2 + v2 * tj + A * tj * tj / 2.0 - J * tj**3 / 6.0
    vp = v2 + A * tj - J * tj * tj / 2.0
    return A, u1, v1, u2, v2, u3, vp


@njit(cache=True)
def _state_at(u, tj, ta, J, bd):
    """(u_dot, u_ddot, u_dddot) of the T = 1 profile where it passes ``u`` (0 <= u <= 1);
    ``bd`` are its `_boundaries`."""
    mirror = u > 0.5
    if mirror:
        u = 1.0 - u
    A, u1, v1, u2, v2, u3, _ = bd
    if u <= u1:
        tau = (6.0 * u / J) ** (1.0 / 3.0)
        ud, udd, uddd = J * tau * tau / 2.0, J * tau, J
    elif u <= u2:
        du = u - u1
        tau = 2.0 * du / (v1 + math.sqrt(v1 * v1 + 2.0 * A * du))
        ud, udd, uddd = v1 + A * tau, A, 0.0
    elif u <= u3:
        du = u - u2
        tau = min(du / v2, tj)
        for _ in range(30):
            fval = v2 * tau + A * tau * tau / 2.0 - J * tau**3 / 6.0 - du
            fp = v2 + A * tau - J * tau * tau / 2.0
            step = fval / fp
            tau -= step
            if abs(step) <= 1e-15 * (1.0 + tau):
                break
        tau = min(max(tau, 0.0), tj)
        ud, udd, uddd = v2 + A * tau - J * tau * tau / 2.0, A - J * tau, -J
    else:
        ud, udd, uddd = v2 + A * tj - J * tj * tj / 2.0, 0.0, 0.0
    if mirror:
        udd = -udd
    return ud, udd, uddd


# `_model`'s columns: the velocity factor, the cruise's acceleration and jerk factors, then
# five for each moving axis
W_CRUISE_A = 1
W_CRUISE_J = 2
W_AXES = 3


@njit(cache=True)
def _model(D, ilim):
    """The grid model's coefficients ``W`` (M, 3 + 5 n) for the n axes that move: per grid
    point the largest ``|q_i'| / V_i``, ``|q_i''| / A_i`` and ``|q_i'''| / J_i`` (the last two
    the only factors left where u_ddot = u_dddot = 0, the cruise), then per axis
    ``q_i' / A_i, q_i'' / A_i, q_i' / J_i, 3 q_i'' / J_i, q_i''' / J_i`` (eq. 4.13 with the
    limits folded in)."""
    M = D.shape[1]
    moving = np.zeros(5, dtype=np.bool_)
    for k in range(3):
        for m in range(M):
            for i in range(5):
                if D[k, m, i] != 0.0:
                    moving[i] = True
    W = np.zeros((M, W_AXES + 5 * int(moving.sum())))
    for m in range(M):
        c = W_AXES
        for i in range(5):
            W[m, 0] = max(W[m, 0], abs(D[0, m, i]) * ilim[0, i])
            if moving[i]:
                W[m, c] = D[0, m, i] * ilim[1, i]
                W[m, c + 1] = D[1, m, i] * ilim[1, i]
                W[m, c + 2] = D[0, m, i] * ilim[2, i]
                W[m, c + 3] = 3.0 * D[1, m, i] * ilim[2, i]
                W[m, c + 4] = D[2, m, i] * ilim[2, i]
                W[m, W_CRUISE_A] = max(W[m, W_CRUISE_A], abs(W[m, c + 1]))
                W[m, W_CRUISE_J] = max(W[m, W_CRUISE_J], abs(W[m, c + 4]))
                c += 5
    return W


@njit(cache=True)
def _grid_ratios(W, p, ud, udd, uddd):
    """(v, a, j) ratios at grid point ``p`` for the profile state (u_dot, u_ddot, u_dddot)."""
    ud2 = ud * ud
    udu = ud * udd
    ud3 = ud2 * ud
    if udd == 0.0 and uddd == 0.0:
        # the cruise: an axis' terms reduce to |q''| ud^2 / A and |q'''| ud^3 / J (the other
        # products are signed zeros), and the axes' largest factor times the positive power is
        # their largest product: the loop's values to the last bit
        return W[p, 0] * ud, W[p, W_CRUISE_A] * ud2, W[p, W_CRUISE_J] * ud3
    ra, rj = 0.0, 0.0
    for c in range(W_AXES, W.shape[1], 5):
        a = abs(W[p, c] * udd + W[p, c + 1] * ud2)
        j = abs(W[p, c + 2] * uddd + W[p, c + 3] * udu + W[p, c + 4] * ud3)
        ra = max(ra, a)
        rj = max(rj, j)
    return W[p, 0] * ud, ra, rj


@njit(cache=True)
def _boundary_state(k, bd, J):
    """u, u_dot, u_ddot and the jerk before and after the k-th segment boundary (0 .. 5, the
    ends of the jerk and acceleration phases in time order) of the T = 1 profile."""
    A, u1, v1, u2, v2, u3, vp = bd
    if k == 0:
        return u1, v1, A, J, 0.0
    if k == 1:
        return u2, v2, A, 0.0, -J
    if k == 2:
        return u3, vp, 0.0, -J, 0.0
    if k == 3:
        return 1.0 - u3, vp, 0.0, 0.0, -J
    if k == 4:
        return 1.0 - u2, v2, -A, -J, 0.0
    return 1.0 - u1, v1, -A, 0.0, J


@njit(cache=True)
def _boundary_ratios(D, ilim, u, ud, udd, j0, j1):
    """(v, a, j) ratios at ``u`` off the grid, the path's derivatives by cubic Hermite
    interpolation (q' with q'' as slope, q'' with q''', q''' linearly), the jerk the larger
    of the one-sided values ``j0``, ``j1``."""
    M = D.shape[1]
    x = u * (M - 1.0)
    m = min(int(x), M - 2)
    s = x - m
    h = 1.0 / (M - 1.0)
    s2 = s * s
    s3 = s2 * s
    h00 = 2.0 * s3 - 3.0 * s2 + 1.0
    h10 = (s3 - 2.0 * s2 + s) * h
    h01 = 3.0 * s2 - 2.0 * s3
    h11 = (s3 - s2) * h
    ud2 = ud * ud
    udu3 = 3.0 * ud * udd
    ud3 = ud2 * ud
    rv, ra, rj = 0.0, 0.0, 0.0
    for i in range(5):
        d1 = h00 * D[0, m, i] + h10 * D[1, m, i] + h01 * D[0, m + 1, i] + h11 * D[1, m + 1, i]
        d2 = h00 * D[1, m, i] + h10 * D[2, m, i] + h01 * D[1, m + 1, i] + h11 * D[2, m + 1, i]
        d3 = D[2, m, i] * (1.0 - s) + D[2, m + 1, i] * s
        rv = max(rv, abs(d1) * ud * ilim[0, i])
        ra = max(ra, abs(d1 * udd + d2 * ud2) * ilim[1, i])
        jb = d2 * udu3 + d3 * ud3
        rj = max(rj, max(abs(d1 * j0 + jb), abs(d1 * j1 + jb)) * ilim[2, i])
    return rv, ra, rj


@njit(cache=True)
def _axes_ratios(d1, d2, d3, ilim, ud, udd, j0, j1):
    """Largest velocity, acceleration and jerk ratio over the axes at one point of the exact
    path (rows ``d1, d2, d3``: q' to q'''), the jerk the larger for u_dddot ``j0``, ``j1``."""
    rv, ra, rj = 0.0, 0.0, 0.0
    ud2 = ud * ud
    udu3 = 3.0 * ud * udd
    ud3 = ud2 * ud
    for i in range(5):
        rv = max(rv, abs(d1[i]) * ud * ilim[0, i])
        ra = max(ra, abs(d1[i] * udd + d2[i] * ud2) * ilim[1, i])
        jb = d2[i] * udu3 + d3[i] * ud3
        rj = max(rj, max(abs(d1[i] * j0 + jb), abs(d1[i] * j1 + jb)) * ilim[2, i])
    return rv, ra, rj


@njit(cache=True)
def _point_ratios(D, W, ilim, p, tj, ta, J, bd):
    """(v, a, j) ratios of the T = 1 profile at model point ``p``: the grid points
    ``0 .. M - 1`` (the state computed on the first half: the profile is symmetric, u_ddot
    changing sign), then the six segment boundaries."""
    M = W.shape[0]
    if p < M:
        h = min(p, M - 1 - p)
        ud, udd, uddd = _state_at(h / (M - 1.0), tj, ta, J, bd)
        return _grid_ratios(W, p, ud, udd if p == h else -udd, uddd)
    u, ud, udd, j0, j1 = _boundary_state(p - M, bd, J)
    return _boundary_ratios(D, ilim, u, ud, udd, j0, j1)


@njit(cache=True)
def _model_ratios(D, W, ilim, f, g):
    """Peak/limit ratios (v, a, j) of the T = 1 profile of shape (f, g) over every model
    point (the same arithmetic as `_point_ratios`), and the point where each peaks."""
    tj, ta, _, J = _shape(f, g)
    bd = _boundaries(tj, ta, J)
    M = W.shape[0]
    rv, ra, rj = 0.0, 0.0, 0.0
    pv, pa, pj = 0, 0, 0
    for h in range((M + 1) // 2):
        ud, udd, uddd = _state_at(h / (M - 1.0), tj, ta, J, bd)
        for side in range(1 if 2 * h == M - 1 else 2):
            p = h if side == 0 else M - 1 - h
            v, a, j = _grid_ratios(W, p, ud, udd if side == 0 else -udd, uddd)
            if v > rv:
                rv, pv = v, p
            if a > ra:
                ra, pa = a, p
            if j > rj:
                rj, pj = j, p
    for k in range(6):
        u, ud, udd, j0, j1 = _boundary_state(k, bd, J)
        v, a, j = _boundary_ratios(D, ilim, u, ud, udd, j0, j1)
        if v > rv:
            rv, pv = v, M + k
        if a > ra:
            ra, pa = a, M + k
        if j > rj:
            rj, pj = j, M + k
    return rv, ra, rj, pv, pa, pj


@njit(cache=True)
def shape_ratios(D, ilim, f, g, work):
    """Peak/limit ratios (v, a, j) of the T = 1 profile of shape (f, g) on the path whose
    derivatives are ``D`` (on the grid and at the segment boundaries, where the jerk jumps,
    from both sides), into ``work[0, :3]`` (``work`` (1+, 3+)); ``ilim`` holds the inverse
    limits (3, 5)."""
    rv, ra, rj, _, _, _ = _model_ratios(D, _model(D, ilim), ilim, f, g)
    work[0, 0] = rv
    work[0, 1] = ra
    work[0, 2] = rj


@njit(cache=True)
def _scale(rv, ra, rj):
    """The time scale that brings ratios (v, a, j) to 1: ``max(v, a^(1/2), j^(1/3))``."""
    m = max(rv, math.sqrt(ra))
    if rj <= m * m * m:  # the cube root (the dearest part) cannot decide
        return m
    return max(m, rj ** (1.0 / 3.0))


# model points that ruled out recent shapes, tried first on the next (`_lam_below`)
WITNESSES = 6


@njit(cache=True)
def _remember(pts, p):
    """Move point ``p`` to the front of the witness list ``pts`` (-1: empty slot)."""
    k = 0
    while k < pts.shape[0] - 1 and pts[k] != p:
        k += 1
    while k > 0:
        pts[k] = pts[k - 1]
        k -= 1
    pts[0] = p


@njit(cache=True)
def _lam_below(D, W, ilim, f, g, best, pts):
    """The time scale of shape (f, g) if it is below ``best``, else a value >= ``best``.

    The witness points ``pts`` are tried first: one whose own ratio already reaches
    ``best`` rules the shape out without the whole model (the margin keeps the rounding of
    the roots on the safe side), so the search takes exactly the steps a full evaluation of
    every shape would; else the whole model is evaluated and its deciding point remembered.
    """
    tj, ta, _, J = _shape(f, g)
    bd = _boundaries(tj, ta, J)
    b2 = best * best * (1.0 + 1e-12)
    b3 = best * best * best * (1.0 + 1e-12)
    for k in range(pts.shape[0]):
        p = pts[k]
        if p < 0:
            break
        v, a, j = _point_ratios(D, W, ilim, p, tj, ta, J, bd)
        if v >= best or a >= b2 or j >= b3:
            _remember(pts, p)
            return np.inf
    rv, ra, rj, pv, pa, pj = _model_ratios(D, W, ilim, f, g)
    lam = _scale(rv, ra, rj)
    if lam == rv:
        _remember(pts, pv)
    elif lam == math.sqrt(ra):
        _remember(pts, pa)
    else:
        _remember(pts, pj)
    return lam


@njit(cache=True)
def _clip_shape(x):
    return min(max(x, EPS_SHAPE), 1.0)


@njit(cache=True)
def s3_shape(D, lim, fp_iters, step0, tol, gmin):
    """Best shape ``(f, g)`` and its time scale ``lam`` [s].

    Candidates: the fixed-point iterates that push each u-limit until its own family of axis
    limits is met (the first is the s2 shape; the thesis does this by bisection), and a 4 x 4
    grid; then a pattern search in 8 directions from the best, in ``(f, log10 g)`` (optima
    often sit in a narrow valley at small g, where velocity and jerk limits meet), halving
    the step from ``step0`` to ``tol`` [decades of g; a quarter of that in f]. ``g >= gmin``.
    """
    ilim = 1.0 / lim
    vu, au, ju = s2_limits(D, lim)
    if not np.isfinite(vu):
        return 1.0, 0.5, 0.0
    W = _model(D, ilim)
    pts = np.full(WITNESSES, -1, dtype=np.int64)
    best, bf, bg = np.inf, 1.0, 0.5
    for _ in range(fp_iters):
        tj, ta, tv = scurve_segments(1.0, vu, au, ju)
        T = 4.0 * tj + 2.0 * ta + tv
        f = _clip_shape((4.0 * tj + 2.0 * ta) / T)
        g = max(_clip_shape(4.0 * tj / (4.0 * tj + 2.0 * ta)), gmin)
        r0v, r0a, r0j, _, _, _ = _model_ratios(D, W, ilim, f, g)
        rv, ra, rj = r0v / T, r0a / (T * T), r0j / (T * T * T)
        lam = T * _scale(rv, ra, rj)
        if lam < best:
            best, bf, bg = lam, f, g
        vu = min(vu / rv, 1e12)
        au = min(au / ra, 1e12)
        ju = min(ju / rj, 1e12)
    lgmin = math.log10(gmin)
    for fi in (0.25, 0.5, 0.75, 1.0):
        for li in (lgmin * 0.75, lgmin * 0.5, lgmin * 0.25, 0.0):
            gi = 10.0**li
            lam = _lam_below(D, W, ilim, fi, gi, best, pts)
            if lam < best:
                best, bf, bg = lam, fi, gi
    bl = math.log10(bg)
    step = step0
    dirs = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0),
            (1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0))  # fmt: skip
    while step > tol:
        moved = False
        for k in range(8):
            f = _clip_shape(bf + 0.25 * step * dirs[k][0])
            lg = min(max(bl + step * dirs[k][1], lgmin), 0.0)
            if f == bf and lg == bl:
                continue
            lam = _lam_below(D, W, ilim, f, 10.0**lg, best, pts)
            if lam < best:
                best, bf, bl = lam, f, lg
                moved = True
                break
        if not moved:
            step *= 0.5
    return bf, 10.0**bl, best


@njit(cache=True)
def _profile_t1(tj, ta, J, bd, s):
    """u, u_dot, u_ddot, u_dddot at time ``s`` of the T = 1 profile ``(tj, ta, J)`` (its
    `_boundaries` ``bd``)."""
    s = min(max(s, 0.0), 1.0)
    mirror = s > 0.5
    if mirror:
        s = 1.0 - s
    A, u1, v1, u2, v2, u3, vp = bd
    if s <= tj:
        tau = s
        u, ud, udd, uddd = J * tau**3 / 6.0, J * tau * tau / 2.0, J * tau, J
    elif s <= tj + ta:
        tau = s - tj
        u, ud, udd, uddd = u1 + v1 * tau + A * tau * tau / 2.0, v1 + A * tau, A, 0.0
    elif s <= 2.0 * tj + ta:
        tau = s - tj - ta
        u = u2 + v2 * tau + A * tau * tau / 2.0 - J * tau**3 / 6.0
        ud, udd, uddd = v2 + A * tau - J * tau * tau / 2.0, A - J * tau, -J
    else:
        tau = s - 2.0 * tj - ta
        u, ud, udd, uddd = u3 + vp * tau, vp, 0.0, 0.0
    if mirror:
        u = 1.0 - u
        udd = -udd
    return u, ud, udd, uddd


@njit(cache=True)
def profile_u(f, g, lam, t):
    """u, u_dot, u_ddot, u_dddot at time ``t`` of the shape-(f, g) profile stretched to ``lam``."""
    tj, ta, _, J = _shape(f, g)
    u, ud, udd, uddd = _profile_t1(tj, ta, J, _boundaries(tj, ta, J), t / lam)
    return u, ud / lam, udd / lam**2, uddd / lam**3


@njit(cache=True)
def _jerk_at(tj, ta, J, s):
    """The T = 1 profile's jerk at ``s`` (0 < s < 1, off the segment boundaries)."""
    if s > 0.5:
        s = 1.0 - s
    if s < tj:
        return J
    if s < tj + ta:
        return 0.0
    if s < 2.0 * tj + ta:
        return -J
    return 0.0


@njit(cache=True)
def _scale6(rv, ra, rj):
    """`_scale` to the sixth power, ``max(v^6, a^3, j^2)``: as monotone in the ratios, so
    the check compares and maximises it alone and takes one root at the end (no square or
    cube root an instant)."""
    v2 = rv * rv
    return max(v2 * v2 * v2, ra * ra * ra, rj * rj)


# the check's rows after `path_derivatives`' in its workspace: the profile's u_dot, u_ddot
# and the jerk before and after each instant, and the stretches
W_UD = W_ROWS
W_UDD = W_ROWS + 1
W_JL = W_ROWS + 2
W_JR = W_ROWS + 3
CHECK_ROWS = W_ROWS + 4


@njit(cache=True)
def _stretches(P, ilim, tj, ta, J, bd, s, m, w, out):
    """Time scales [s] the exact path needs at the T = 1 profile's instants ``s[:m]`` (the
    stretch of a move of duration lam is this over lam), to the sixth power (`_scale6`),
    into ``out[:m]``; where the jerk jumps (the segment boundaries), the larger of its
    one-sided values. In batches of `BATCH` instants, the path's derivatives and the axes'
    ratios in vectorised loops (`path_derivatives`)."""
    B = BATCH
    for c0 in range(0, m, B):
        nb = min(B, m - c0)
        for k in range(nb):
            sk = s[c0 + k]
            u, ud, udd, _ = _profile_t1(tj, ta, J, bd, sk)
            w[W_U * B + k] = u
            w[W_UD * B + k] = ud
            w[W_UDD * B + k] = udd
            w[W_JL * B + k] = _jerk_at(tj, ta, J, max(sk - 1e-12, 1e-300))
            w[W_JR * B + k] = _jerk_at(tj, ta, J, min(sk + 1e-12, 1.0 - 1e-16))
        path_derivatives(P, w, nb)
        _ratio_rows(ilim, w, nb, out[c0:])


@njit(cache=True, error_model="numpy")
def _ratio_rows(ilim, w, n, out):
    """`_scale6` of `_axes_ratios` at the workspace's n instants (the same operations)."""
    B = BATCH
    for k in range(n):
        ud, udd = w[W_UD * B + k], w[W_UDD * B + k]
        j0, j1 = w[W_JL * B + k], w[W_JR * B + k]
        rv, ra, rj = 0.0, 0.0, 0.0
        ud2 = ud * ud
        udu3 = 3.0 * ud * udd
        ud3 = ud2 * ud
        for i in range(5):
            d1 = w[(W_D + i) * B + k]
            d2 = w[(W_D + 5 + i) * B + k]
            d3 = w[(W_D + 10 + i) * B + k]
            rv = max(rv, abs(d1) * ud * ilim[0, i])
            ra = max(ra, abs(d1 * udd + d2 * ud2) * ilim[1, i])
            jb = d2 * udu3 + d3 * ud3
            rj = max(rj, max(abs(d1 * j0 + jb), abs(d1 * j1 + jb)) * ilim[2, i])
        out[k] = _scale6(rv, ra, rj)


# rounds of `_zoom_peaks`, each one instant a bracket. Against a check of 2048 instants (its
# brackets refined alike), on two sets of panel moves (20 000 with half the pairs among the 8
# nearest, 24 000 with half among the 16 nearest): 5 rounds left 0.010 % and 0.013 % of the
# moves over 0.1 % short, the worst 0.34 % and 0.14 %, a mean shortfall of 1.5 ppm; 4 rounds
# 0.035 % and 0.046 %, the worst 0.46 % and 0.83 %. The halving this replaced (4 rounds of two
# instants a bracket, 80 instants against 50) left 0.035 % and 0.021 %, the worst 0.34 % and
# 0.22 %, 11 ppm, and its check took 10.38 us a move against 9.97 us (1 thread, interleaved).
ZOOM_ROUNDS = 5
# Brent's golden-section step: the share of a bracket's larger side taken where the parabola
# is refused
GOLDEN = 0.3819660112501051
# the least step [of the T = 1 profile's time]: no instant closer than this to one known
ZOOM_TOL = 1e-9


@njit(cache=True)
def _zoom_peaks(P, ilim, tj, ta, J, bd, c, v, zs, S, rounds, w, xs, fs):
    """Largest stretch (to the sixth power) found by refining S brackets around their best
    instants ``c`` (stretch ``v``) by Brent's method for a maximum, in lockstep: each round
    takes one instant a bracket, all in one `_stretches` batch (S instants) — the vertex of
    the parabola through the bracket's ends and its best where that falls inside and moves
    less than half the step before last, else the golden section of the larger side; the
    better of the new instant and the best becomes the best, the other an end.

    ``zs`` (6, S+): per bracket its ends, their stretches (below -1: not known, the golden
    section first), its step before last and last step (0 to start). Parabolic steps
    converge on a smooth peak far faster than halving does, and the golden section keeps
    the bracket shrinking at a kink or where the samples disagree with a parabola."""
    lo, hi, flo, fhi, e, d = zs[0], zs[1], zs[2], zs[3], zs[4], zs[5]
    for _ in range(rounds):
        for j in range(S):
            a, b, x0 = lo[j], hi[j], c[j]
            golden = True
            step = 0.0
            if abs(e[j]) > ZOOM_TOL and flo[j] > -1.0 and fhi[j] > -1.0:
                r = (x0 - a) * (v[j] - fhi[j])
                q = (x0 - b) * (v[j] - flo[j])
                p = (x0 - b) * q - (x0 - a) * r
                q = 2.0 * (q - r)
                if q > 0.0:
                    p = -p
                q = abs(q)
                if abs(p) < abs(0.5 * q * e[j]) and q * (a - x0) < p < q * (b - x0):
                    step = p / q
                    if x0 + step - a < 2.0 * ZOOM_TOL or b - x0 - step < 2.0 * ZOOM_TOL:
                        step = ZOOM_TOL if x0 < 0.5 * (a + b) else -ZOOM_TOL
                    golden = False
            if golden:
                e[j] = (a - x0) if x0 >= 0.5 * (a + b) else (b - x0)
                step = GOLDEN * e[j]
            else:
                e[j] = d[j]
            d[j] = step
            xs[j] = x0 + step
        _stretches(P, ilim, tj, ta, J, bd, xs, S, w, fs)
        for j in range(S):
            x, fx = xs[j], fs[j]
            if fx > v[j]:  # the new best; the old one an end
                if x < c[j]:
                    hi[j], fhi[j] = c[j], v[j]
                else:
                    lo[j], flo[j] = c[j], v[j]
                c[j], v[j] = x, fx
            elif x < c[j]:
                lo[j], flo[j] = x, fx
            else:
                hi[j], fhi[j] = x, fx
    best = 0.0
    for j in range(S):
        best = max(best, v[j])
    return best


# the highest local maxima of the samples refined: against a check of 2048 samples and 8
# peaks of 30 golden-section steps (32 000 panel moves, random and nearest pairs), 6 left
# 0.022 % of the moves over 0.1 % short, the worst 0.38 %; 4 left 0.094 %, the worst 2.55 %
# (a narrow peak below four higher ones). On two more sets (24 000 moves, random and among the
# 16 nearest) 6 left 0.054 %, the worst 1.55 %. Nearly every sampled local maximum is within
# 5 % of the move's binding stretch (the profile rides its limits), so refining only the high
# ones would save nothing. (Those figures are for the golden-section refinement; with the
# halving zoom that followed it, on two sets of 16 000 and 24 000 moves, half random, half
# among the 8 nearest: 0.025 % and 0.029 % over 0.1 % short against 0.019 % and 0.021 %, the
# worst 0.98 % and 0.51 % as before, the mean shortfall 11.2 and 10.8 ppm against 11.6 and
# 11.4 ppm; for today's `_zoom_peaks` see ZOOM_ROUNDS.)
PEAK_COUNT = 6


@njit(cache=True)
def exact_ratio(P, lim, f, g, lam, K, w=None):
    """Largest time stretch the exact path needs (> 1: the grid model let a limit slip).

    Evaluated at K instants and at the segment boundaries (both one-sided jerks); each of
    the `PEAK_COUNT` highest local maxima of those is then refined (`_zoom_peaks`) between
    its neighbours (narrow peaks: the pass by the pole), and so is the stretch around the
    ends of the acceleration phases. ``w``: a workspace of `CHECK_ROWS` rows (`BATCH`
    wide), or None."""
    if w is None:
        w = np.empty(CHECK_ROWS * BATCH)
    ilim = 1.0 / lim
    tj, ta, _, J = _shape(f, g)
    bd = _boundaries(tj, ta, J)
    bnds = (0.0, tj, tj + ta, 2 * tj + ta, 1 - 2 * tj - ta, 1 - tj - ta, 1 - tj, 1.0)
    n = K + 8
    S = PEAK_COUNT + 4
    buf = np.empty(2 * n + 8 + 10 * S)
    ts, vals = buf[: n + 4], buf[n + 4 : 2 * n + 8]
    o = 2 * n + 8
    c, v = buf[o : o + S], buf[o + S : o + 2 * S]
    xs, fs = buf[o + 2 * S : o + 3 * S], buf[o + 3 * S : o + 4 * S]
    zs = buf[o + 4 * S :].reshape((6, S))  # the brackets' ends, their stretches, steps
    zs[4:] = 0.0
    # instants (on the T = 1 profile) in time order: uniform samples merged with the
    # boundaries (both sorted: tv = 1 - f >= 0); then the middles of the brackets on both
    # sides of the ends of the acceleration phases, where |q'| may still grow while u_dot
    # stops growing (narrow velocity peaks), in the same batch
    kb = 0
    for k in range(K):
        x = (k + 0.5) / K
        while kb < 8 and bnds[kb] <= x:
            ts[k + kb] = bnds[kb]
            kb += 1
        ts[k + kb] = x
    while kb < 8:
        ts[K + kb] = bnds[kb]
        kb += 1
    h = 1.0 / K
    for e in range(2):
        tb = bnds[3 + e]
        ts[n + 2 * e] = 0.5 * (max(0.0, tb - 2 * h) + tb)
        ts[n + 2 * e + 1] = 0.5 * (tb + min(1.0, tb + 2 * h))
    _stretches(P, ilim, tj, ta, J, bd, ts, n + 4, w, vals)
    worst = 0.0
    for k in range(n):
        worst = max(worst, vals[k])
    # the highest local maxima in turn (each marked done, so its neighbours may become
    # local maxima)
    m = 0
    for _ in range(PEAK_COUNT):
        kb = -1
        vb = -1.0
        for k in range(n):
            left = vals[k - 1] if k > 0 else -1.0
            right = vals[k + 1] if k + 1 < n else -1.0
            if vals[k] >= left and vals[k] >= right and vals[k] > vb:
                kb, vb = k, vals[k]
        if kb < 0:
            break
        c[m], v[m] = ts[kb], vb
        # the neighbours as the ends (a peak done before counts as not known: it is higher)
        zs[0, m], zs[2, m] = (ts[kb - 1], vals[kb - 1]) if kb > 0 else (ts[kb], -2.0)
        zs[1, m], zs[3, m] = (ts[kb + 1], vals[kb + 1]) if kb + 1 < n else (ts[kb], -2.0)
        m += 1
        vals[kb] = -2.0  # done; the next highest local maximum next
    for e in range(4):  # the middle of each side, a half-width from its end
        c[m], v[m] = ts[n + e], vals[n + e]
        hw = abs(ts[n + e] - bnds[3 + e // 2])
        zs[0, m], zs[1, m], zs[2, m], zs[3, m] = c[m] - hw, c[m] + hw, -2.0, -2.0
        m += 1
    worst = max(worst, _zoom_peaks(P, ilim, tj, ta, J, bd, c, v, zs, m, ZOOM_ROUNDS, w, xs, fs))
    return worst ** (1.0 / 6.0) / lam


@njit(cache=True)
def s3_dense(D, lim, n):
    """Reference search (tests, benchmarks): an n x (n + 1) grid of shapes with the small-g
    edge, then the default search polished to 1e-6 from the best of both."""
    ilim = 1.0 / lim
    W = _model(D, ilim)
    best, bf, bg = np.inf, 1.0, 1.0
    for a in range(n):
        f = (a + 1.0) / n
        for b in range(n + 1):
            g = 10.0 ** (-4.0 * (1.0 - b / n))
            lam = _scale(*_model_ratios(D, W, ilim, f, g)[:3])
            if lam < best:
                best, bf, bg = lam, f, g
    f2, g2, lam2 = s3_shape(D, lim, 8, 0.5, 1e-6, 1e-4)
    return (f2, g2, lam2) if lam2 < best else (bf, bg, best)


# The check stretched a move by more than RETRY_STRETCH: the grid model missed a peak of the
# path between its points, most often the rotary axis' swing past the pole near an end of
# the move (the C axis' |q'| peaking at u < 1 / 64 in one, 44 against 28 at u = 0 and 2.2 at
# u = 1/16), and a shape chosen for the model is then stretched as a whole. The search is
# done again on a grid of RETRY_FACTOR times as many intervals (65 points), and the shorter
# of the two checked moves kept (both keep every limit at the check's instants). On 20 000
# panel moves (half random pairs, half among each hole's 8 nearest) 2.5 % were retried,
# 0.95 % became more than 1 % shorter, the most 44 % (random pairs; 9.7 % among the nearest);
# a threshold of 1.2 retried 1.2 % and shortened 0.63 %.
RETRY_STRETCH = 1.05
RETRY_FACTOR = 4


@njit(cache=True)
def _search_checked(P, lim, M, fp_iters, step0, tol, gmin, K, w):
    """`s3_plan`'s one pass on a grid of M points: shape, duration [s] and the check's
    stretch (1 when not checked)."""
    D = np.empty((3, M, 5))
    path_grid(P, M, D, True, w)
    f, g, lam = s3_shape(D, lim, fp_iters, step0, tol, gmin)
    if lam == 0.0 or K <= 0:
        return f, g, lam, 1.0
    rho = exact_ratio(P, lim, f, g, lam, K, w)
    return f, g, lam * rho if rho > 1.0 else lam, rho


@njit(cache=True)
def s3_plan(P, lim, M, fp_iters, step0, tol, gmin, K):
    """Shape (f, g) and duration [s] of the s3 move along path ``P``: the search on the grid
    model, then the exact check at K instants (stretching the move if a limit is exceeded);
    a move the check stretched by more than `RETRY_STRETCH` is searched again on a finer
    grid, the shorter kept."""
    w = np.empty(CHECK_ROWS * BATCH)
    f, g, lam, rho = _search_checked(P, lim, M, fp_iters, step0, tol, gmin, K, w)
    if rho > RETRY_STRETCH:
        M2 = RETRY_FACTOR * (M - 1) + 1
        f2, g2, lam2, _ = _search_checked(P, lim, M2, fp_iters, step0, tol, gmin, K, w)
        if lam2 < lam:
            return f2, g2, lam2
    return f, g, lam


@njit(cache=True)
def s2_plan(P, lim, M, w=None):
    """u-limits and duration [s] of the s2 move along path ``P`` (``w``: a `path_grid`
    workspace, or None)."""
    D = np.empty((1, M, 5))  # eq. (4.16), (4.19) need q' alone
    path_grid(P, M, D, False, w)
    vu, au, ju = s2_limits(D, lim)
    if not np.isfinite(vu):
        return 1.0, 1.0, 1.0, 0.0
    return vu, au, ju, scurve_time(1.0, vu, au, ju)


# the compiled strategies' codes (`move_time`'s ``strategy``)
CODE_S1, CODE_S2, CODE_S3, CODE_LINUXCNC = 1, 2, 3, 5
STRATEGY_CODES = {"s1": CODE_S1, "s2": CODE_S2, "s3": CODE_S3, "linuxcnc": CODE_LINUXCNC}
OPT_SERVO = 6  # index of the servo period [s] in ``opts`` (`holeseq.motion.spec.Knobs.array`)


@njit(cache=True)
def trapezoid_time(v, a):
    """Rest-to-rest time [s] over a unit path with velocity ``v`` [1/s] and acceleration
    ``a`` [1/s^2] limits (no jerk limit)."""
    if v * v >= a:  # never reaches v: two acceleration phases
        return 2.0 * math.sqrt(1.0 / a)
    return 1.0 / v + v / a


@njit(cache=True)
def linuxcnc_time(d, lim, period):
    """LinuxCNC 2.9's G0 in TCP mode: a straight line in the programmed coordinates ``d``
    (5,) [mm, deg], trapezoidal on the line with the tightest ``[AXIS_*]`` velocity and
    acceleration ``lim`` (rows 0, 1), in whole servo cycles ``period`` [s]: the positions
    change on ``ceil(T / period) + 1`` cycles (measured, tests/data/linuxcnc: the last sample
    at rest and the first at the goal are ``ceil(T / period) + 2`` cycles apart; durations
    here are midway, `holeseq.validation.trace`)."""
    v = math.inf
    a = math.inf
    for i in range(5):
        ad = abs(d[i])
        if ad > STANDSTILL:
            v = min(v, lim[0, i] / ad)
            a = min(a, lim[1, i] / ad)
    if v == math.inf:
        return 0.0
    T = trapezoid_time(v, a)
    if period <= 0.0:
        return T
    return (math.ceil(T / period - 1e-9) + 1.0) * period


@njit(cache=True)
def world_delta(p0, p1, K, out):
    """Programmed-coordinate travel ``[dx, dy, dz, dR1, dR2]`` of a move (a modulo rotary axis
    the shortest way)."""
    for k in range(5):
        out[k] = p1[k] - p0[k]
    for k in range(2):
        if K[K_MODULO + k] > 0.5:
            out[3 + k] = _wrap(out[3 + k] * D2R) * R2D


@njit(cache=True)
def reversed_is_canonical(p0, p1):
    """A move and its reverse take the same time (the limits are symmetric and the profiles
    rest-to-rest); timing the lexicographically smaller direction makes T(a, b) == T(b, a)
    to the last bit."""
    for k in range(5):
        if p1[k] < p0[k]:
            return True
        if p1[k] > p0[k]:
            return False
    return False


@njit(cache=True)
def move_time(strategy, kind, p0, p1, K, pole_limit, lim, opts):
    """Travel time [s] of one move: the kernel behind `travel_time` and the matrix loops,
    timed in the canonical direction (`reversed_is_canonical`).

    ``strategy`` is a `STRATEGY_CODES` value, ``kind`` a path-kind index, ``opts`` the s2/s3
    knobs ``[grid_points, fp_iters, step0, tol, gmin, verify_samples]`` and the servo period
    [s] (linuxcnc, whose ``lim`` are the world limits, the blend's factor applied).
    """
    if reversed_is_canonical(p0, p1):
        p0, p1 = p1, p0
    if strategy == CODE_LINUXCNC:
        d = np.empty(5)
        world_delta(p0, p1, K, d)
        return linuxcnc_time(d, lim, opts[OPT_SERVO])
    P = np.empty(NPARAM)
    if strategy == CODE_S1:
        build_path(JOINT_KIND, p0, p1, K, pole_limit, P)
        return s1_time(P[6:11], lim)
    build_path(kind, p0, p1, K, pole_limit, P)
    M = int(opts[0])
    if strategy == CODE_S2:
        return s2_plan(P, lim, M)[3]
    return s3_plan(P, lim, M, int(opts[1]), opts[2], opts[3], opts[4], int(opts[5]))[2]


# The velocity-only bound uses the midpoint rule on BOUND_INTERVALS intervals, with a margin
# for the quadrature error; a move along the path cannot be faster (no timing law can beat
# every axis' velocity limit everywhere).
BOUND_INTERVALS = 16  # at most BATCH: one `path_derivatives` batch
BOUND_MARGIN = 0.95


@njit(cache=True)
def path_time_bound(kind, p0, p1, K, pole_limit, lim):
    """A lower bound [s] on any velocity-limited move along the path from p0 to p1, and on
    the joint-space time: ``max(s1, margin * integral of max_i |q_i'(u)| / V_i du)``."""
    P = np.empty(NPARAM)
    p0, p1, t1 = _canonical_s1(p0, p1, K, pole_limit, lim, P)
    if kind == KIND_JOINT:
        return t1
    build_path(kind, p0, p1, K, pole_limit, P)
    return _velocity_bound(P, lim, t1)


@njit(cache=True)
def _canonical_s1(p0, p1, K, pole_limit, lim, P):
    """The move's ends in canonical order (the two directions of a move share one path)
    and its joint-space time s1 [s]; leaves the joint path built in ``P``."""
    if reversed_is_canonical(p0, p1):
        p0, p1 = p1, p0
    build_path(JOINT_KIND, p0, p1, K, pole_limit, P)
    return p0, p1, s1_time(P[6:11], lim)


@njit(cache=True)
def _velocity_bound(P, lim, t1, w=None):
    """`path_time_bound` on the built path ``P``, ``t1`` its joint-space time [s]; the
    interval midpoints in one `path_derivatives` batch (``w`` its workspace, or None)."""
    if w is None:
        w = np.empty(W_ROWS * BATCH)
    for m in range(BOUND_INTERVALS):
        w[W_U * BATCH + m] = (m + 0.5) / BOUND_INTERVALS
    path_derivatives(P, w, BOUND_INTERVALS, False)
    total = 0.0
    for m in range(BOUND_INTERVALS):
        g = 0.0
        for i in range(5):
            v = abs(w[(W_D + i) * BATCH + m]) / lim[0, i]
            if v > g:
                g = v
        total += g
    return max(t1, BOUND_MARGIN * total / BOUND_INTERVALS)


@njit(cache=True)
def estimate_and_bound(kind, p0, p1, K, pole_limit, lim, M):
    """The s2 time on a grid of M points in u (the search's estimate) and `path_time_bound`
    of one move [s], from one build of its path: each to the last bit what the two kernels
    give alone (the same operations on the same path)."""
    P = np.empty(NPARAM)
    p0, p1, t1 = _canonical_s1(p0, p1, K, pole_limit, lim, P)
    if kind == KIND_JOINT:
        return s2_plan(P, lim, M)[3], t1
    build_path(kind, p0, p1, K, pole_limit, P)
    w = np.empty(W_ROWS * BATCH)
    return s2_plan(P, lim, M, w)[3], _velocity_bound(P, lim, t1, w)


@njit(cache=True)
def s3_candidate_bound(kind, p0, p1, K, pole_limit, lim):
    """The larger of `path_time_bound` and `scurve_family_bound`: a lower bound of s2 / s3."""
    a = path_time_bound(kind, p0, p1, K, pole_limit, lim)
    if kind == KIND_JOINT:
        return a
    return max(a, scurve_family_bound(kind, p0, p1, K, pole_limit, lim))


@njit(cache=True)
def scurve_family_bound(kind, p0, p1, K, pole_limit, lim):
    """A lower bound [s] of s2 and s3 (one s-curve on u for all axes): at the start and the
    end the jerk is ``q_i'(u) u_dddot`` alone, and the peak ``u_dot`` is reached at u = 1/2,
    so any such profile has ``J_u <= J_i / max(|q_i'(0)|, |q_i'(1)|)`` and
    ``V_u <= V_i / |q_i'(1/2)|``; none is faster than the s-curve with those limits."""
    if reversed_is_canonical(p0, p1):
        p0, p1 = p1, p0
    P = np.empty(NPARAM)
    build_path(kind, p0, p1, K, pole_limit, P)
    q = np.empty((4, 5))
    ju = np.inf
    vu = np.inf
    for u in (0.0, 1.0):
        path_eval(P, u, q, False, False)
        for i in range(5):
            d = abs(q[1, i])
            if d > STANDSTILL:
                ju = min(ju, lim[2, i] / d)
    path_eval(P, 0.5, q, False, False)
    for i in range(5):
        d = abs(q[1, i])
        if d > STANDSTILL:
            vu = min(vu, lim[0, i] / d)
    if not (np.isfinite(ju) and np.isfinite(vu)):
        return 0.0
    return scurve_time(1.0, vu, 1e300, ju)
