"""Hole-to-hole paths: geometry only, apart from any timing law.

A path maps ``u`` in [0, 1] to machine axes ``q(u) = [X, Y, Z, R1, R2]`` with analytic
``q'``, ``q''``, ``q'''`` (no finite differences), on any machine of
`holeseq.machine.kinematics` (the chain in its vector ``K``). Three kinds:

``joint``
    Straight line in machine axes (a modulo axis the shortest way round).
``tcp-great-circle``
    The thesis' eq. (4.4)–(4.12): tool tip on a straight line in workpiece coordinates, tool
    vector on the great circle between start and end (Sinumerik ORIWKS / ORIVECT; default);
    the rotary angles solve the chain's direction equation at every ``u`` (the branch of the
    start pose kept).
``tcp-axes-linear``
    Tool tip straight, the rotary axes linear in ``u`` (ORIMKS / ORIAXES).

The linear axes are ``L = T(r)(p + origin) - H(r)(0)`` (two affine rotations each, one of
them the identity where an axis belongs to the other carrier). Their partial derivatives in
the two angles are ``W1^i R1 W2^j R2 (...)`` (``W`` the cross-product matrix of a line's
direction), so the u-derivatives follow by the chain rule of two variables (Faà di Bruno).
On the great circle the angles' own derivatives come from differentiating ``D(r(u)) = v(u)``
three times, each time a 3×2 linear system in the new derivatives.

Where the rotary lines line up with the tool direction (the pole, where the outer angle is
undetermined) or the two branches of the direction equation meet (the edge of the directions
the machine reaches; on the thesis' machine the same place, b = 0), the great circle's angles
turn arbitrarily fast. Like the control (Sinumerik's TRAFO5_POLE_LIMIT), a great circle that
passes within ``pole_limit`` of either is replaced by axis interpolation (the tool vector
stays within about ``pole_limit`` of the circle). Axis interpolation is also used where the
great circle cannot end at the programmed axis positions (the other rotary solution, or a
whole turn away on a limited axis). `Path.fallback` says why.

The timing laws evaluate many points of one path at a time: `path_derivatives` does the same
operations as `path_eval` (the same bits) in loops over the points that LLVM vectorises.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from holeseq.errors import check_choice
from holeseq.machine.kinematics import (
    K_AI,
    K_AO,
    K_DEN,
    K_DIR,
    K_G,
    K_HEAD,
    K_MODULO,
    K_N,
    K_ORIGIN,
    K_POINT,
    K_QI,
    K_SWAP,
    K_TAU,
    K_TPERP,
    KVEC,
    chain_direction,
    chain_to_machine,
    cross3,
    dot3,
    inner_cs,
    outer_cs,
    rotate3,
    solve_z,
    vec3,
)
from holeseq.machine.model import Machine
from holeseq.motion.trig import sincos

__all__ = ["PATH_KINDS", "Path", "make_path"]

PATH_KINDS = ("joint", "tcp-great-circle", "tcp-axes-linear")
KIND_JOINT, KIND_GREAT, KIND_AXES = 0, 1, 2
KOFF = 24  # P[KOFF:] holds the machine vector K (`holeseq.machine.kinematics`)
NPARAM = KOFF + KVEC
FALLBACKS = {
    0: None,
    1: "passes within the pole limit of a singular tool direction (the pole, or where the "
    "two rotary solutions meet)",
    2: "the great circle ends on the other rotary solution",
    3: "the great circle ends a whole turn of a limited rotary axis away",
    4: "the tool vector turns by 180 deg (no unique great circle)",
    5: "same tool vector, other axis angles",
}
DEFAULT_POLE_LIMIT_DEG = 0.5
D2R = math.pi / 180.0
R2D = 180.0 / math.pi


@njit(cache=True)
def _wrap(a):
    """Angle [rad] wrapped into (-pi, pi]."""
    two_pi = 2.0 * math.pi
    r = (a + math.pi) - two_pi * math.floor((a + math.pi) / two_pi)  # in [0, 2 pi)
    if r <= 0.0:
        r += two_pi
    return r - math.pi


@njit(cache=True)
def _direction_rad(K, a1, a2):
    return chain_direction(K, math.cos(a1), math.sin(a1), math.cos(a2), math.sin(a2))


@njit(cache=True)
def _arc_latitudes(ao, v0, T, theta):
    """Least and greatest ``a_o·v`` on the arc ``v0 cos(theta u) + T sin(theta u)``."""
    A, B = dot3(ao, v0), dot3(ao, T)
    e = A * math.cos(theta) + B * math.sin(theta)
    lo, hi = min(A, e), max(A, e)
    th = math.atan2(B, A)
    for tt in (th, th + math.pi, th - math.pi, th + 2.0 * math.pi):
        if 0.0 <= tt <= theta:
            x = A * math.cos(tt) + B * math.sin(tt)
            lo, hi = min(lo, x), max(hi, x)
    return lo, hi


@njit(cache=True)
def _near_singular(K, lo, hi, pole_limit):
    """Whether latitudes ``a_o·v`` in [lo, hi] come within ``pole_limit`` [rad] of a singular
    one: the poles ``±1`` and the edges of the reach, ``g tau ± sqrt(den (1 - tau^2))``."""
    g, tau, den = K[K_G], K[K_TAU], K[K_DEN]
    w = math.sqrt(max(0.0, den * (1.0 - tau * tau)))
    la = math.acos(min(1.0, max(-1.0, hi)))
    lb = math.acos(min(1.0, max(-1.0, lo)))
    for s in (1.0, -1.0, g * tau - w, g * tau + w):
        if s < -1.0 - 1e-12 or s > 1.0 + 1e-12:
            continue
        ls = math.acos(min(1.0, max(-1.0, s)))
        if la - pole_limit < ls < lb + pole_limit:
            return True
    return False


@njit(cache=True)
def build_path(kind, p0, p1, Kv, pole_limit, P):
    """Fill the parameter vector ``P`` (NPARAM floats) of the path from workpiece pose ``p0`` to
    ``p1`` ([x, y, z, r1, r2] in mm and deg) on the machine of vector ``Kv``. Returns the
    fallback code (0: none)."""
    for k in range(NPARAM):
        P[k] = 0.0
    for k in range(KVEC):
        P[KOFF + k] = Kv[k]
    # the kinematics read the copy, as `path_eval` does: numba compiles a function once per
    # array type, and ``Kv`` is often read-only (`Machine.kinematic_array`)
    K = P[KOFF:]
    a0, b0 = p0[3] * D2R, p0[4] * D2R
    da = _wrap(p1[3] * D2R - a0) if K[K_MODULO] > 0.5 else p1[3] * D2R - a0
    db = _wrap(p1[4] * D2R - b0) if K[K_MODULO + 1] > 0.5 else p1[4] * D2R - b0
    if kind == KIND_JOINT:
        P[0] = KIND_JOINT
        q = np.empty(5)
        chain_to_machine(K, p0, q)
        for i in range(5):
            P[1 + i] = q[i]
        e = p1.copy()
        e[3], e[4] = (a0 + da) * R2D, (b0 + db) * R2D
        chain_to_machine(K, e, q)
        for i in range(5):
            P[6 + i] = q[i] - P[1 + i]
        return 0
    for k in range(3):
        P[1 + k] = p0[k]
        P[4 + k] = p1[k] - p0[k]
    code = 0
    if kind == KIND_GREAT:
        v0 = _direction_rad(K, a0, b0)
        v1 = _direction_rad(K, p1[3] * D2R, p1[4] * D2R)
        dot = dot3(v0, v1)
        cr = cross3(v0, v1)
        theta = math.atan2(math.sqrt(dot3(cr, cr)), dot)
        if theta < 1e-12:
            # the same vector: constant orientation only if the axes do not move at all
            # (any motion of a rotary axis, however small, costs time and is interpolated)
            if da == 0.0 and db == 0.0:
                P[0] = KIND_GREAT
                P[12], P[13], P[14] = v0[0], v0[1], v0[2]
                P[18] = 0.0
                P[20], P[22] = a0, b0
                return 0
            code = 5
        else:
            t = (v1[0] - dot * v0[0], v1[1] - dot * v0[1], v1[2] - dot * v0[2])
            tn = math.sqrt(dot3(t, t))
            if tn < 1e-9:
                # antiparallel: the circle through the axis-interpolated midpoint
                m = _direction_rad(K, a0 + 0.5 * da, b0 + 0.5 * db)
                md = dot3(m, v0)
                t = (m[0] - md * v0[0], m[1] - md * v0[1], m[2] - md * v0[2])
                tn = math.sqrt(dot3(t, t))
                if tn < 1e-9:
                    code = 4
            if code == 0:
                t = (t[0] / tn, t[1] / tn, t[2] / tn)
                lo, hi = _arc_latitudes(vec3(K, K_AO), v0, t, theta)
                if _near_singular(K, lo, hi, pole_limit):
                    code = 1
                else:
                    code = _great_circle(K, a0, b0, da, db, v0, v1, t, theta, P)
                    if code == 0:
                        return 0
    P[0] = KIND_AXES
    P[12], P[13] = a0, da
    P[14], P[15] = b0, db
    return code


@njit(cache=True)
def _angles_at(K, v, sign):
    """Outer and inner angles' (cos, sin) at direction ``v`` on branch ``sign``, and ``z``."""
    z, _, s = solve_z(K, v, sign)
    ci, si = inner_cs(K, z)
    co, so, _ = outer_cs(K, z, v, s)
    return co, so, ci, si, z


@njit(cache=True)
def _great_circle(K, a0, b0, da, db, v0, v1, t, theta, P):
    """The great circle's branch and angle references in ``P``; the fallback code where it
    does not end at the programmed axes (2: the other solution, 3: whole turns away)."""
    swap = K[K_SWAP] > 0.5
    ro0, ri0 = (b0, a0) if swap else (a0, b0)
    ro1, ri1 = (b0 + db, a0 + da) if swap else (a0 + da, b0 + db)
    # the branch the start pose is on
    best, sign = 1e300, 1.0
    for sg in (1.0, -1.0):
        co, so, ci, si, _ = _angles_at(K, v0, sg)
        d = abs(_wrap(math.atan2(so, co) - ro0)) + abs(_wrap(math.atan2(si, ci) - ri0))
        if d < best:
            best, sign = d, sg
    co, so, ci, si, _ = _angles_at(K, v0, sign)
    argo0, argi0 = math.atan2(so, co), math.atan2(si, ci)
    co, so, ci, si, _ = _angles_at(K, v1, sign)
    ro_end = ro0 + _wrap(math.atan2(so, co) - argo0)
    ri_end = ri0 + _wrap(math.atan2(si, ci) - argi0)
    if abs(_wrap(ro_end - ro1)) > 1e-7 or abs(_wrap(ri_end - ri1)) > 1e-7:
        return 2
    mo = K[K_MODULO + (1 if swap else 0)] > 0.5
    mi = K[K_MODULO + (0 if swap else 1)] > 0.5
    if (not mo and abs(ro_end - ro1) > 1e-7) or (not mi and abs(ri_end - ri1) > 1e-7):
        return 3
    P[0] = KIND_GREAT
    P[12], P[13], P[14] = v0[0], v0[1], v0[2]
    P[15], P[16], P[17] = t[0], t[1], t[2]
    P[18] = theta
    P[19] = sign
    P[20], P[21], P[22], P[23] = ro0, argo0, ri0, argi0
    return 0


@njit(cache=True, inline="always")  # inlined: the batched loop vectorises only so
def _solve2(d1, d2, m00, m01, m11, det, r):
    """Least squares ``[d1 d2] x = r`` by the normal equations (``m = J^T J``)."""
    b0, b1 = dot3(d1, r), dot3(d2, r)
    return (m11 * b0 - m01 * b1) / det, (m00 * b1 - m01 * b0) / det


@njit(cache=True, inline="always")  # inlined: the batched loop vectorises only so
def _angle_rates(ao, ai, tau, co, so, z, v, d1, d2, d3, higher):
    """The outer and inner angles' first to third u-derivatives on the great circle (0 for
    the second and third without ``higher``): the direction equation ``D(r(u)) = v(u)``
    differentiated once to three times, each a 3x2 system (`_solve2`); ``z``, ``co``, ``so``
    from `_angles_at`, ``v`` and its derivatives ``d1``-``d3``. Shared by `_great_angles` and
    `_great_batch` (the same operations: the same bits)."""
    # D_mn = A_o^m R_o A_i^n z: the partials of the direction in (outer, inner), with
    # R_o z = v, a_i·z = tau and A^3 = -A (so D30 = -D10, D03 = -D01)
    D01 = rotate3(ao, co, so, cross3(ai, z))
    rai = rotate3(ao, co, so, ai)
    D02 = (tau * rai[0] - v[0], tau * rai[1] - v[1], tau * rai[2] - v[2])
    D10 = cross3(ao, v)
    D20 = _w2(ao, v)
    D11 = cross3(ao, D01)
    D21 = _w2(ao, D01)
    D12 = cross3(ao, D02)
    m00, m01, m11 = dot3(D10, D10), dot3(D10, D01), dot3(D01, D01)
    det = m00 * m11 - m01 * m01
    o1, i1 = _solve2(D10, D01, m00, m01, m11, det, d1)
    if not higher:
        return o1, i1, 0.0, 0.0, 0.0, 0.0
    r2 = (
        d2[0] - (D20[0] * o1 * o1 + 2.0 * D11[0] * o1 * i1 + D02[0] * i1 * i1),
        d2[1] - (D20[1] * o1 * o1 + 2.0 * D11[1] * o1 * i1 + D02[1] * i1 * i1),
        d2[2] - (D20[2] * o1 * o1 + 2.0 * D11[2] * o1 * i1 + D02[2] * i1 * i1),
    )
    o2, i2 = _solve2(D10, D01, m00, m01, m11, det, r2)
    c30, c21, c12, c03 = o1**3, 3.0 * o1 * o1 * i1, 3.0 * o1 * i1 * i1, i1**3
    c20, c11, c02 = 3.0 * o1 * o2, 3.0 * (o1 * i2 + o2 * i1), 3.0 * i1 * i2
    r3 = (
        d3[0] - (-D10[0] * c30 + D21[0] * c21 + D12[0] * c12 - D01[0] * c03
                 + D20[0] * c20 + D11[0] * c11 + D02[0] * c02),
        d3[1] - (-D10[1] * c30 + D21[1] * c21 + D12[1] * c12 - D01[1] * c03
                 + D20[1] * c20 + D11[1] * c11 + D02[1] * c02),
        d3[2] - (-D10[2] * c30 + D21[2] * c21 + D12[2] * c12 - D01[2] * c03
                 + D20[2] * c20 + D11[2] * c11 + D02[2] * c02),
    )  # fmt: skip
    o3, i3 = _solve2(D10, D01, m00, m01, m11, det, r3)
    return o1, i1, o2, i2, o3, i3


@njit(cache=True, inline="always")
def _great_angles(P, u, positions, higher=True):
    """Rotary angles [rad] and their u-derivatives on the great circle (as `_angles`);
    without ``positions`` the angles themselves are 0 (two arc tangents saved), without
    ``higher`` the second and third derivatives (the first is computed as with them)."""
    K = P[KOFF:]
    theta = P[18]
    if theta == 0.0:
        return _linear_angles(P[20], 0.0, P[22], 0.0)  # r1, r2 constant
    st, ct = sincos(theta * u)
    v = (P[12] * ct + P[15] * st, P[13] * ct + P[16] * st, P[14] * ct + P[17] * st)
    d1 = (theta * (-P[12] * st + P[15] * ct), theta * (-P[13] * st + P[16] * ct),
          theta * (-P[14] * st + P[17] * ct))  # fmt: skip
    th2 = theta * theta
    d2 = (-th2 * v[0], -th2 * v[1], -th2 * v[2])
    d3 = (-th2 * d1[0], -th2 * d1[1], -th2 * d1[2])
    co, so, ci, si, z = _angles_at(K, v, P[19])
    ao, ai = vec3(K, K_AO), vec3(K, K_AI)
    o1, i1, o2, i2, o3, i3 = _angle_rates(ao, ai, K[K_TAU], co, so, z, v, d1, d2, d3, higher)
    ro = ri = 0.0
    if positions:
        ro = P[20] + _wrap(math.atan2(so, co) - P[21])
        ri = P[22] + _wrap(math.atan2(si, ci) - P[23])
    if K[K_SWAP] > 0.5:
        return ri, i1, i2, i3, ro, o1, o2, o3, ci, si, co, so
    return ro, o1, o2, o3, ri, i1, i2, i3, co, so, ci, si


@njit(cache=True)
def _angles(P, u, positions=True, higher=True):
    """Rotary angles [rad] and their u-derivatives at ``u``: (r1, r1', r1'', r1''', r2, r2',
    r2'', r2''', cos r1, sin r1, cos r2, sin r2); without ``higher``, r'' and r''' are 0."""
    if int(P[0]) == KIND_AXES:
        return _linear_angles(P[12] + P[13] * u, P[13], P[14] + P[15] * u, P[15])
    return _great_angles(P, u, positions, higher)


@njit(cache=True)
def _linear_angles(a, da, b, db):
    """`_angles` of angles ``a``, ``b`` [rad] moving at the constant rates ``da``, ``db``."""
    sa, ca = sincos(a)
    sb, cb = sincos(b)
    return a, da, 0.0, 0.0, b, db, 0.0, 0.0, ca, sa, cb, sb


@njit(cache=True)
def _rotmat(w, c, s):
    """The rotation matrix (row-major 9-tuple) about the unit ``w`` by the angle of cosine
    ``c`` and sine ``s``: ``c I + s W + (1 - c) w w^T``."""
    k = 1.0 - c
    return (
        c + k * w[0] * w[0], k * w[0] * w[1] - s * w[2], k * w[0] * w[2] + s * w[1],
        k * w[1] * w[0] + s * w[2], c + k * w[1] * w[1], k * w[1] * w[2] - s * w[0],
        k * w[2] * w[0] - s * w[1], k * w[2] * w[1] + s * w[0], c + k * w[2] * w[2],
    )  # fmt: skip


@njit(cache=True)
def _apply(R, v):
    return (
        R[0] * v[0] + R[1] * v[1] + R[2] * v[2],
        R[3] * v[0] + R[4] * v[1] + R[5] * v[2],
        R[6] * v[0] + R[7] * v[1] + R[8] * v[2],
    )


@njit(cache=True)
def _w2(w, m):
    """``W^2 m = w (w·m) - m`` (``W`` the cross-product matrix of the unit ``w``; ``W^3 = -W``)."""
    d = dot3(w, m)
    return (w[0] * d - m[0], w[1] * d - m[1], w[2] * d - m[2])


@njit(cache=True, inline="always")
def _add_part(out, sign, K, use1, use2, c1, s1, c2, s2, x, dx, moving, a1, a2, a3, b1, b2, b3,
              higher=True):  # fmt: skip
    """Add ``sign`` times ``A1(A2(x))`` and its u-derivatives to ``out`` rows 0-3, columns
    0-2: the affine rotations of the axes ``use1``, ``use2`` (the others the identity), ``x``
    moving by ``dx`` per unit u when ``moving``.

    The partials in (r1, r2) are ``W1^i R1 W2^j R2 (...)``; the u-derivatives follow by the
    chain rule of two variables (Faà di Bruno), with ``x`` linear in u. Without ``higher``,
    rows 0 and 1 alone."""
    zero = (0.0, 0.0, 0.0)
    # the inner axis' rotation and its partials: z_j = W2^j R2 (x - q2)
    if use2:
        w2, q2 = vec3(K, K_DIR[1]), vec3(K, K_POINT[1])
        z0 = rotate3(w2, c2, s2, (x[0] - q2[0], x[1] - q2[1], x[2] - q2[2]))
        z1 = cross3(w2, z0)
        z2 = _w2(w2, z0)
        base = (z0[0] + q2[0], z0[1] + q2[1], z0[2] + q2[2])
    else:
        w2 = zero
        z1 = z2 = zero
        base = x
    zz0 = zero
    if use1:
        w1, q1 = vec3(K, K_DIR[0]), vec3(K, K_POINT[0])
        R1 = _rotmat(w1, c1, s1)
        m0 = _apply(R1, (base[0] - q1[0], base[1] - q1[1], base[2] - q1[2]))
        g00 = (m0[0] + q1[0], m0[1] + q1[1], m0[2] + q1[2])
        g10 = cross3(w1, m0)
        m1 = _apply(R1, z1) if use2 else zero
    else:
        R1 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        w1 = m0 = zero
        g00, m1 = base, z1
        g10 = zero
    h00 = zero
    if moving:
        zz0 = rotate3(w2, c2, s2, dx) if use2 else dx
        h00 = _apply(R1, zz0)
    for k in (0, 1, 2):  # unrolled: the tuples are indexed by constants
        out[0, k] += sign * g00[k]
        out[1, k] += sign * (g10[k] * a1 + m1[k] * b1 + h00[k])
    if not higher:
        return
    # the partials the second and third derivatives need
    if use1:
        g20 = _w2(w1, m0)
        m2 = _apply(R1, z2) if use2 else zero
        g11 = cross3(w1, m1)
        g21 = _w2(w1, m1)
        g12 = cross3(w1, m2)
    else:
        m2 = z2
        g20 = g11 = g21 = g12 = zero
    # g30 = -g10 and g03 = -m1 (W^3 = -W)
    h10 = h01 = h20 = h11 = h02 = zero
    if moving:
        if use2:
            h01 = _apply(R1, cross3(w2, zz0))
            h02 = _apply(R1, _w2(w2, zz0))
        if use1:
            h10 = cross3(w1, h00)
            h20 = _w2(w1, h00)
            h11 = cross3(w1, h01)
    # coefficients of the chain rule, common to the three coordinates
    e11, e12, e22 = a1 * a1, 2.0 * a1 * b1, b1 * b1
    f30, f21, f12, f03 = -(a1**3), 3.0 * a1 * a1 * b1, 3.0 * a1 * b1 * b1, -(b1**3)
    f20, f11, f02 = 3.0 * a1 * a2, 3.0 * (a1 * b2 + a2 * b1), 3.0 * b1 * b2
    for k in (0, 1, 2):
        out[2, k] += sign * (
            g20[k] * e11 + g11[k] * e12 + m2[k] * e22 + g10[k] * a2 + m1[k] * b2
            + 2.0 * (h10[k] * a1 + h01[k] * b1)
        )  # fmt: skip
        out[3, k] += sign * (
            g10[k] * (f30 + a3) + g21[k] * f21 + g12[k] * f12 + m1[k] * (f03 + b3)
            + g20[k] * f20 + g11[k] * f11 + m2[k] * f02
            + 3.0 * (h20[k] * e11 + h11[k] * e12 + h02[k] * e22 + h10[k] * a2 + h01[k] * b2)
        )  # fmt: skip


@njit(cache=True)
def path_eval(P, u, out, positions=True, higher=True):
    """Machine axes and their first three derivatives in ``u`` at ``u``.

    ``out`` is (4, 5): rows q, q', q'', q'''; columns X Y Z [mm] and the rotary axes [deg].
    Without ``positions`` the rotary entries of row q are 0 (the timing laws need only the
    derivatives: two arc tangents saved on the great circle). Without ``higher``, rows q''
    and q''' are not computed (left as they are; a joint path's zeros are written): the
    velocity bounds need q' alone, which the same operations compute either way (to the
    last bit).
    """
    kind = int(P[0])
    if kind == KIND_JOINT:
        for i in range(5):
            out[0, i] = P[1 + i] + P[6 + i] * u
            out[1, i] = P[6 + i]
            out[2, i] = 0.0
            out[3, i] = 0.0
        return
    K = P[KOFF:]
    r1, a1, a2, a3, r2, b1, b2, b3, c1, s1, c2, s2 = _angles(P, u, positions, higher)
    x = (P[1] + P[4] * u + K[K_ORIGIN], P[2] + P[5] * u + K[K_ORIGIN + 1],
         P[3] + P[6] * u + K[K_ORIGIN + 2])  # fmt: skip
    for r in range(4 if higher else 2):
        for k in range(3):
            out[r, k] = 0.0
    head1, head2 = K[K_HEAD] > 0.5, K[K_HEAD + 1] > 0.5
    # L = T(r)(p + origin) - H(r)(0)
    _add_part(out, 1.0, K, not head1, not head2, c1, s1, c2, s2, x, (P[4], P[5], P[6]), True,
              a1, a2, a3, b1, b2, b3, higher)  # fmt: skip
    if head1 or head2:
        _add_part(out, -1.0, K, head1, head2, c1, s1, c2, s2, (0.0, 0.0, 0.0), x, False,
                  a1, a2, a3, b1, b2, b3, higher)  # fmt: skip
    out[0, 3], out[1, 3], out[0, 4], out[1, 4] = r1 * R2D, a1 * R2D, r2 * R2D, b1 * R2D
    if higher:
        out[2, 3], out[3, 3], out[2, 4], out[3, 4] = a2 * R2D, a3 * R2D, b2 * R2D, b3 * R2D


# -- batched derivatives ---------------------------------------------------------------------
# `path_derivatives` evaluates q', q'', q''' at up to BATCH points in one go, in loops over the
# points that LLVM vectorises (AVX2: 4 points a step): the same operations as `path_eval`
# (the same values, to the last bit), branch-free (an axis not on the carrier at hand is the
# identity rotation, its W^2 terms masked), on a flat workspace whose rows have the constant
# stride BATCH (the rows of a 2-D array have a run-time stride, and the run-time alias
# checks of that many rows exceed LLVM's limit: the loops would stay scalar). `_solve2` and
# `_part_rows` are inlined in numba's IR (as calls the loops stay scalar); the small vector
# helpers are not (LLVM inlines them anyway, and with them inlined too numba 0.58 takes
# ~10 minutes to compile `path_derivatives`, 56 s without)
BATCH = 64
W_U = 0  # row: the points u
W_TRIG = 1  # rows: cos, sin of theta u (great circle)
W_ANG = 3  # rows: cos r1, sin r1, r1', r1'', r1''', cos r2, sin r2, r2', r2'', r2''' [rad]
W_POS = 13  # rows: the rotated positions z0, m0 of `_add_part` (3 + 3)
W_D = 19  # rows W_D + 5 (k - 1) + i: the k-th u-derivative of axis i (k = 1, 2, 3)
W_ROWS = 34


def workspace() -> np.ndarray:
    """A flat workspace for `path_derivatives`."""
    return np.empty(W_ROWS * BATCH)


@njit(cache=True, inline="always")
def _scaled3(m, a):
    return (a[0] * m, a[1] * m, a[2] * m)


@njit(cache=True, inline="always")
def _part_row1(w1, w2, c1, s1, c2, s2, z0, m0, dx, a1, b1):
    """`_part_rows`' row 1 and the partials it takes: ``R1, g10, m1, zz0, h00, r1``."""
    z1 = cross3(w2, z0)
    R1 = _rotmat(w1, c1, s1)
    g10 = cross3(w1, m0)
    m1 = _apply(R1, z1)
    zz0 = rotate3(w2, c2, s2, dx)
    h00 = _apply(R1, zz0)
    r1 = (g10[0] * a1 + m1[0] * b1 + h00[0], g10[1] * a1 + m1[1] * b1 + h00[1],
          g10[2] * a1 + m1[2] * b1 + h00[2])  # fmt: skip
    return R1, g10, m1, zz0, h00, r1


@njit(cache=True, inline="always")
def _part_rows(w1, w2, m1u, m2u, c1, s1, c2, s2, z0, m0, dx, a1, a2, a3, b1, b2, b3):
    """`_add_part`'s rows 1-3 from its rotated positions ``z0``, ``m0``, its terms in the
    same order (the same values); an axis not used has ``w = 0``, ``c = 1``, ``s = 0`` and
    the mask ``m*u = 0``."""
    R1, g10, m1, zz0, h00, r1 = _part_row1(w1, w2, c1, s1, c2, s2, z0, m0, dx, a1, b1)
    z2 = _scaled3(m2u, _w2(w2, z0))
    g20 = _scaled3(m1u, _w2(w1, m0))
    m2 = _apply(R1, z2)
    g11 = cross3(w1, m1)
    g21 = _scaled3(m1u, _w2(w1, m1))
    g12 = cross3(w1, m2)
    h01 = _apply(R1, cross3(w2, zz0))
    h02 = _apply(R1, _scaled3(m2u, _w2(w2, zz0)))
    h10 = cross3(w1, h00)
    h20 = _scaled3(m1u, _w2(w1, h00))
    h11 = cross3(w1, h01)
    e11, e12, e22 = a1 * a1, 2.0 * a1 * b1, b1 * b1
    f30, f21, f12, f03 = -(a1**3), 3.0 * a1 * a1 * b1, 3.0 * a1 * b1 * b1, -(b1**3)
    f20, f11, f02 = 3.0 * a1 * a2, 3.0 * (a1 * b2 + a2 * b1), 3.0 * b1 * b2
    r2 = (
        g20[0] * e11 + g11[0] * e12 + m2[0] * e22 + g10[0] * a2 + m1[0] * b2
        + 2.0 * (h10[0] * a1 + h01[0] * b1),
        g20[1] * e11 + g11[1] * e12 + m2[1] * e22 + g10[1] * a2 + m1[1] * b2
        + 2.0 * (h10[1] * a1 + h01[1] * b1),
        g20[2] * e11 + g11[2] * e12 + m2[2] * e22 + g10[2] * a2 + m1[2] * b2
        + 2.0 * (h10[2] * a1 + h01[2] * b1),
    )  # fmt: skip
    r3 = (
        g10[0] * (f30 + a3) + g21[0] * f21 + g12[0] * f12 + m1[0] * (f03 + b3)
        + g20[0] * f20 + g11[0] * f11 + m2[0] * f02
        + 3.0 * (h20[0] * e11 + h11[0] * e12 + h02[0] * e22 + h10[0] * a2 + h01[0] * b2),
        g10[1] * (f30 + a3) + g21[1] * f21 + g12[1] * f12 + m1[1] * (f03 + b3)
        + g20[1] * f20 + g11[1] * f11 + m2[1] * f02
        + 3.0 * (h20[1] * e11 + h11[1] * e12 + h02[1] * e22 + h10[1] * a2 + h01[1] * b2),
        g10[2] * (f30 + a3) + g21[2] * f21 + g12[2] * f12 + m1[2] * (f03 + b3)
        + g20[2] * f20 + g11[2] * f11 + m2[2] * f02
        + 3.0 * (h20[2] * e11 + h11[2] * e12 + h02[2] * e22 + h10[2] * a2 + h01[2] * b2),
    )  # fmt: skip
    return r1, r2, r3


@njit(cache=True, error_model="numpy")
def _great_batch(P, K, n, w, higher):
    """`_great_angles` (no positions) at the points whose cos, sin of theta u are in rows
    W_TRIG: the outer angle's rows (c, s, first to third derivative; without ``higher`` the
    second and third 0) into ``W_ANG``, the inner's into ``W_ANG + 5`` (constant rows: the
    loop vectorises only where its rows' distances are known when compiling)."""
    B = BATCH
    theta, sign = P[18], P[19]
    ao, ai, nn, tp = vec3(K, K_AO), vec3(K, K_AI), vec3(K, K_N), vec3(K, K_TPERP)
    g, tau, den, qi = K[K_G], K[K_TAU], K[K_DEN], K[K_QI]
    v0, t0 = (P[12], P[13], P[14]), (P[15], P[16], P[17])
    th2 = theta * theta
    for k in range(n):
        ct, st = w[W_TRIG * B + k], w[(W_TRIG + 1) * B + k]
        v = (v0[0] * ct + t0[0] * st, v0[1] * ct + t0[1] * st, v0[2] * ct + t0[2] * st)
        d1 = (theta * (-v0[0] * st + t0[0] * ct), theta * (-v0[1] * st + t0[1] * ct),
              theta * (-v0[2] * st + t0[2] * ct))  # fmt: skip
        d2 = (-th2 * v[0], -th2 * v[1], -th2 * v[2])
        d3 = (-th2 * d1[0], -th2 * d1[1], -th2 * d1[2])
        # solve_z, inner_cs, outer_cs inline; the pole (the outer angle undetermined) as
        # selects, as a branch would keep the loop scalar
        s = dot3(ao, v)
        alpha = (tau - g * s) / den
        beta = (s - g * tau) / den
        g2 = (1.0 - (tau * tau - 2.0 * g * tau * s + s * s) / den) / den
        gam = sign * math.sqrt(max(0.0, g2))
        z = (alpha * ai[0] + beta * ao[0] + gam * nn[0], alpha * ai[1] + beta * ao[1] + gam * nn[1],
             alpha * ai[2] + beta * ao[2] + gam * nn[2])  # fmt: skip
        zi = (z[0] - tau * ai[0], z[1] - tau * ai[1], z[2] - tau * ai[2])
        ci, si = dot3(tp, zi) / qi, dot3(ai, cross3(tp, zi)) / qi
        zo = (z[0] - s * ao[0], z[1] - s * ao[1], z[2] - s * ao[2])
        vp = (v[0] - s * ao[0], v[1] - s * ao[1], v[2] - s * ao[2])
        q = dot3(vp, vp)
        pole = q < 1e-30
        qq = 1.0 if pole else q
        co, so = dot3(zo, vp) / qq, dot3(ao, cross3(zo, vp)) / qq
        co = 1.0 if pole else co
        so = 0.0 if pole else so
        o1, i1, o2, i2, o3, i3 = _angle_rates(ao, ai, tau, co, so, z, v, d1, d2, d3, higher)
        ro, ri = W_ANG * B + k, (W_ANG + 5) * B + k
        w[ro], w[ro + B], w[ro + 2 * B], w[ro + 3 * B], w[ro + 4 * B] = co, so, o1, o2, o3
        w[ri], w[ri + B], w[ri + 2 * B], w[ri + 3 * B], w[ri + 4 * B] = ci, si, i1, i2, i3


@njit(cache=True, error_model="numpy")
def _linear_batch(P, K, n, w, table, higher):
    """The linear axes' derivative rows from the angle rows: the table's rotations of the
    moving tool tip (``table``: rows set), or the head's of the origin (subtracted); without
    ``higher`` the first derivative's alone."""
    B = BATCH
    zero = (0.0, 0.0, 0.0)
    head1, head2 = K[K_HEAD] > 0.5, K[K_HEAD + 1] > 0.5
    use1 = (not head1) if table else head1
    use2 = (not head2) if table else head2
    w1 = vec3(K, K_DIR[0]) if use1 else zero
    q1 = vec3(K, K_POINT[0]) if use1 else zero
    w2 = vec3(K, K_DIR[1]) if use2 else zero
    q2 = vec3(K, K_POINT[1]) if use2 else zero
    m1u = 1.0 if use1 else 0.0
    m2u = 1.0 if use2 else 0.0
    x0 = (P[1], P[2], P[3])
    dx = (P[4], P[5], P[6]) if table else zero
    org = vec3(K, K_ORIGIN)
    # the rotated positions in a loop of their own: with the rows in the same loop, its
    # run-time alias checks would again exceed LLVM's limit
    for k in range(n):
        u = w[W_U * B + k]
        c1 = w[W_ANG * B + k] * m1u + (1.0 - m1u)
        s1 = w[(W_ANG + 1) * B + k] * m1u
        c2 = w[(W_ANG + 5) * B + k] * m2u + (1.0 - m2u)
        s2 = w[(W_ANG + 6) * B + k] * m2u
        x = (x0[0] + dx[0] * u + org[0], x0[1] + dx[1] * u + org[1], x0[2] + dx[2] * u + org[2])
        if not table:
            x = zero
        z0 = rotate3(w2, c2, s2, (x[0] - q2[0], x[1] - q2[1], x[2] - q2[2]))
        base = (z0[0] + q2[0], z0[1] + q2[1], z0[2] + q2[2])
        m0 = _apply(_rotmat(w1, c1, s1), (base[0] - q1[0], base[1] - q1[1], base[2] - q1[2]))
        p = W_POS * B + k
        w[p], w[p + B], w[p + 2 * B] = z0
        w[p + 3 * B], w[p + 4 * B], w[p + 5 * B] = m0
    for k in range(n):
        a = W_ANG * B + k
        c1 = w[a] * m1u + (1.0 - m1u)
        s1 = w[a + B] * m1u
        c2 = w[a + 5 * B] * m2u + (1.0 - m2u)
        s2 = w[a + 6 * B] * m2u
        p = W_POS * B + k
        z0 = (w[p], w[p + B], w[p + 2 * B])
        m0 = (w[p + 3 * B], w[p + 4 * B], w[p + 5 * B])
        if higher:
            r1, r2, r3 = _part_rows(w1, w2, m1u, m2u, c1, s1, c2, s2, z0, m0, dx,
                                    w[a + 2 * B], w[a + 3 * B], w[a + 4 * B],
                                    w[a + 7 * B], w[a + 8 * B], w[a + 9 * B])  # fmt: skip
        else:
            r1 = _part_row1(w1, w2, c1, s1, c2, s2, z0, m0, dx, w[a + 2 * B], w[a + 7 * B])[5]
            r2 = r3 = zero
        d = W_D * B + k
        if table:
            w[d], w[d + B], w[d + 2 * B] = r1
            if higher:
                w[d + 5 * B], w[d + 6 * B], w[d + 7 * B] = r2
                w[d + 10 * B], w[d + 11 * B], w[d + 12 * B] = r3
        else:
            w[d] -= r1[0]
            w[d + B] -= r1[1]
            w[d + 2 * B] -= r1[2]
            if higher:
                w[d + 5 * B] -= r2[0]
                w[d + 6 * B] -= r2[1]
                w[d + 7 * B] -= r2[2]
                w[d + 10 * B] -= r3[0]
                w[d + 11 * B] -= r3[1]
                w[d + 12 * B] -= r3[2]


@njit(cache=True, error_model="numpy")
def path_derivatives(P, w, n, higher=True):
    """q', q'', q''' of path ``P`` at the ``n <= BATCH`` points ``u`` in row W_U of the
    workspace ``w`` (`workspace`) into its rows W_D: what `path_eval` gives there (the same
    operations), in vectorised loops over the points. Without ``higher``, q' alone (the same
    bits; the rows of q'' and q''' are then left undefined).

    The loops run 4 points a step; a point left over runs alone at ~3 times the cost of one
    in a step, so 2 or 3 left over are padded to a full step (copies of the last point; rows
    beyond ``n`` are then overwritten, up to the next multiple of 4)."""
    B = BATCH
    if n % 4 >= 2:
        for k in range(n, n + 4 - n % 4):
            w[W_U * B + k] = w[W_U * B + n - 1]
        n += 4 - n % 4
    kind = int(P[0])
    if kind == KIND_JOINT:
        for i in range(5):
            for k in range(n):
                w[(W_D + i) * B + k] = P[6 + i]
                w[(W_D + 5 + i) * B + k] = 0.0
                w[(W_D + 10 + i) * B + k] = 0.0
        return
    K = P[KOFF:]
    theta = P[18]
    a = W_ANG * B
    if kind == KIND_AXES or theta == 0.0:
        lin = kind == KIND_AXES
        a0, da = (P[12], P[13]) if lin else (P[20], 0.0)
        b0, db = (P[14], P[15]) if lin else (P[22], 0.0)
        for k in range(n):
            u = w[W_U * B + k]
            ra = a0 + da * u if lin else a0
            rb = b0 + db * u if lin else b0
            w[a + B + k], w[a + k] = sincos(ra)
            w[a + 6 * B + k], w[a + 5 * B + k] = sincos(rb)
            w[a + 2 * B + k], w[a + 3 * B + k], w[a + 4 * B + k] = da, 0.0, 0.0
            w[a + 7 * B + k], w[a + 8 * B + k], w[a + 9 * B + k] = db, 0.0, 0.0
    else:
        for k in range(n):
            tu = theta * w[W_U * B + k]
            w[(W_TRIG + 1) * B + k], w[W_TRIG * B + k] = sincos(tu)
        _great_batch(P, K, n, w, higher)
        if K[K_SWAP] > 0.5:  # the inner rotation is axis 1
            for r in range(5):
                for k in range(n):
                    o, i = a + r * B + k, a + (5 + r) * B + k
                    w[o], w[i] = w[i], w[o]
    _linear_batch(P, K, n, w, True, higher)
    if K[K_HEAD] > 0.5 or K[K_HEAD + 1] > 0.5:
        _linear_batch(P, K, n, w, False, higher)
    d = W_D * B
    for k in range(n):
        w[d + 3 * B + k] = w[a + 2 * B + k] * R2D
        w[d + 8 * B + k] = w[a + 3 * B + k] * R2D
        w[d + 13 * B + k] = w[a + 4 * B + k] * R2D
        w[d + 4 * B + k] = w[a + 7 * B + k] * R2D
        w[d + 9 * B + k] = w[a + 8 * B + k] * R2D
        w[d + 14 * B + k] = w[a + 9 * B + k] * R2D


@njit(cache=True)
def path_pose(P, u, out):
    """Workpiece pose ``[x, y, z, r1, r2]`` [mm, deg] at ``u`` (``out`` shape (5,)); for a joint
    path, the machine axes (the caller transforms them)."""
    kind = int(P[0])
    if kind == KIND_JOINT:
        for i in range(5):
            out[i] = P[1 + i] + P[6 + i] * u
        return
    ang = _angles(P, u, True, True)
    for i in range(3):
        out[i] = P[1 + i] + P[4 + i] * u
    out[3] = ang[0] * R2D
    out[4] = ang[4] * R2D


@njit(cache=True)
def path_eval_many(P, us):
    out = np.empty((4, us.shape[0], 5))
    tmp = np.empty((4, 5))
    for m in range(us.shape[0]):
        path_eval(P, us[m], tmp, True, True)
        for k in range(4):
            for i in range(5):
                out[k, m, i] = tmp[k, i]
    return out


@njit(cache=True)
def path_pose_many(P, us):
    out = np.empty((us.shape[0], 5))
    tmp = np.empty(5)
    for m in range(us.shape[0]):
        path_pose(P, us[m], tmp)
        out[m] = tmp
    return out


@dataclass(frozen=True)
class Path:
    """A hole-to-hole path (geometry only).

    Attributes
    ----------
    kind : str
        The requested kind (one of `PATH_KINDS`).
    params : ndarray, shape (NPARAM,)
        The numba kernels' parameter vector.
    fallback : str or None
        Why axis interpolation replaced the great circle, if it did.
    p0, p1 : ndarray, shape (5,)
        Workpiece poses ``[x, y, z, r1, r2]`` [mm, deg].
    """

    kind: str
    params: np.ndarray
    fallback: str | None
    p0: np.ndarray
    p1: np.ndarray
    machine: Machine

    def evaluate(self, u) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``q, q', q'', q'''`` at ``u`` (array, shape (M,)), each shape (M, 5)."""
        us = np.atleast_1d(np.asarray(u, dtype=float))
        d = path_eval_many(self.params, us)
        return d[0], d[1], d[2], d[3]

    def workpiece(self, u) -> np.ndarray:
        """Workpiece poses ``[x, y, z, r1, r2]`` along the path, shape (M, 5)."""
        us = np.atleast_1d(np.asarray(u, dtype=float))
        out = path_pose_many(self.params, us)
        if int(self.params[0]) == KIND_JOINT:
            out = self.machine.to_workpiece(out)
        return out

    @property
    def q0(self) -> np.ndarray:
        return self.evaluate([0.0])[0][0]

    @property
    def q1(self) -> np.ndarray:
        return self.evaluate([1.0])[0][0]


def make_path(
    machine: Machine,
    p0,
    p1,
    path: str = "tcp-great-circle",
    *,
    pole_limit: float = DEFAULT_POLE_LIMIT_DEG,
) -> Path:
    """The path of the named kind between workpiece poses ``p0`` and ``p1``.

    Parameters
    ----------
    machine : Machine
    p0, p1 : array_like, shape (5,)
        ``[x, y, z, r1, r2]`` [mm, deg].
    path : str
        One of `PATH_KINDS`.
    pole_limit : float
        [deg]; see the module docstring.
    """
    check_choice(path, PATH_KINDS, "path")
    a = np.asarray(p0, dtype=float).reshape(5)
    b = np.asarray(p1, dtype=float).reshape(5)
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError("poses must be finite")
    P = np.zeros(NPARAM)
    code = build_path(
        PATH_KINDS.index(path),
        a,
        b,
        machine.kinematic_array,
        pole_limit * D2R,
        P,
    )
    return Path(path, P, FALLBACKS[code], a, b, machine)
