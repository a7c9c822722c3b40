"""Hole-to-hole paths: geometry only, apart from any timing law.

A path maps ``u`` in [0, 1] to machine axes ``q(u) = [X, Y, Z, B, C]`` with analytic
``q'``, ``q''``, ``q'''`` (no finite differences). Three kinds:

``joint``
    Straight line in machine axes (C the shortest way round on a modulo axis).
``tcp-great-circle``
    The thesis' eq. (4.4)–(4.12): tool tip on a straight line in workpiece coordinates, tool
    vector on the great circle between start and end (Sinumerik ORIWKS / ORIVECT; default).
``tcp-axes-linear``
    Tool tip straight, ``b`` and ``c`` linear in ``u`` (ORIMKS / ORIAXES).

The machine transform (eq. 3.8, or any kinematics of `holeseq.machine.kinematics`' vector ``K``) is
two plane rotations, ``R(b, c) = M_B(b) M_C(c)``, and constant shifts, so the
derivatives of ``q`` follow from Leibniz' rule on ``e^{i phi(u)} r(u)`` in complex arithmetic.
The tool angles on the great circle follow from ``cos b = v_z`` and ``c = arg(v_x + i v_y)``,
with derivatives of ``log(v_x + i v_y)``.

Near the pole ``b = 0`` the great circle's ``c`` turns arbitrarily fast. Like the control
(Sinumerik's TRAFO5_POLE_LIMIT), a great circle that passes within ``pole_limit`` of the pole
is replaced by axis interpolation of ``b`` and ``c`` (the tool vector stays within about
``pole_limit`` of the circle). Axis interpolation is also used where the great circle cannot
end at the programmed axis positions (the other sign of B, or C a whole turn away on a
limited C axis). `Path.fallback` says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from holeseq.errors import check_choice
from holeseq.machine.model import Machine

__all__ = ["PATH_KINDS", "Path", "make_path"]

PATH_KINDS = ("joint", "tcp-great-circle", "tcp-axes-linear")
KIND_JOINT, KIND_GREAT, KIND_AXES = 0, 1, 2
NPARAM = 34  # [24:34] hold the kinematic vector K (`holeseq.machine.kinematics`)
KOFF = 24
FALLBACKS = {
    0: None,
    1: "passes within the pole limit of b = 0",
    2: "the great circle ends on the other sign of B",
    3: "the great circle ends a whole turn of C away (limited C axis)",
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
def _dir(b, c):
    sb = math.sin(b)
    return sb * math.cos(c), sb * math.sin(c), math.cos(b)


@njit(cache=True)
def build_path(kind, p0, p1, offsets, c_modulo, pole_limit, P):
    """Fill the parameter vector ``P`` (NPARAM floats) of the path from workpiece pose ``p0`` to
    ``p1`` ([x, y, z, b, c] in mm and deg). Returns the fallback code (0: none)."""
    for k in range(NPARAM):
        P[k] = 0.0
    K = offsets  # the kinematic vector (10,)
    for k in range(10):
        P[KOFF + k] = K[k]
    b0, c0 = p0[3] * D2R, p0[4] * D2R
    b1, c1 = p1[3] * D2R, p1[4] * D2R
    dcw = _wrap(c1 - c0) if c_modulo else c1 - c0
    if kind == KIND_JOINT:
        P[0] = KIND_JOINT
        for j in range(2):
            pp = p0 if j == 0 else p1
            bb = pp[3] * D2R
            cc = pp[4] * D2R if j == 0 else c0 + dcw
            sb, cb, sc, ccs = math.sin(bb), math.cos(bb), math.sin(cc), math.cos(cc)
            x, y, z = pp[0] + K[0], pp[1] + K[1], pp[2] + K[2]
            x1 = ccs * x + sc * y - K[3]
            z1 = z - K[4]
            base = 1 if j == 0 else 6
            P[base] = cb * x1 - sb * z1 + K[5]
            P[base + 1] = -sc * x + ccs * y + K[6]
            P[base + 2] = sb * x1 + cb * z1 + K[7]
            P[base + 3], P[base + 4] = K[8] * pp[3], K[9] * cc * R2D
        for k in range(5):
            P[6 + k] -= P[1 + k]
        return 0
    for k in range(3):
        P[1 + k] = p0[k]
        P[4 + k] = p1[k] - p0[k]
    code = 0
    if kind == KIND_GREAT:
        v0x, v0y, v0z = _dir(b0, c0)
        v1x, v1y, v1z = _dir(b1, c1)
        dot = v0x * v1x + v0y * v1y + v0z * v1z
        cx = v0y * v1z - v0z * v1y
        cy = v0z * v1x - v0x * v1z
        cz = v0x * v1y - v0y * v1x
        theta = math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), dot)
        if theta < 1e-12:
            # the same vector: constant orientation only if the axes do not move at all
            # (any motion of B or C, however small, costs time and is interpolated)
            if b1 == b0 and dcw == 0.0:
                P[0] = KIND_GREAT
                P[12], P[13], P[14] = v0x, v0y, v0z
                P[18] = 0.0
                P[19] = 1.0
                P[20] = c0
                P[22] = b0
                return 0
            code = 5
        else:
            tx, ty, tz = v1x - dot * v0x, v1y - dot * v0y, v1z - dot * v0z
            tn = math.sqrt(tx * tx + ty * ty + tz * tz)
            if tn < 1e-9:
                # antiparallel: the circle through the axis-interpolated midpoint
                mx, my, mz = _dir(0.5 * (b0 + b1), c0 + 0.5 * dcw)
                md = mx * v0x + my * v0y + mz * v0z
                tx, ty, tz = mx - md * v0x, my - md * v0y, mz - md * v0z
                tn = math.sqrt(tx * tx + ty * ty + tz * tz)
                if tn < 1e-9:
                    code = 4
            if code == 0:
                tx, ty, tz = tx / tn, ty / tn, tz / tn
                # closest approach of the arc to either pole (|v_z| largest)
                best = max(abs(v0z), abs(v1z))
                th = math.atan2(tz, v0z)
                for tt in (th, th + math.pi, th - math.pi):
                    if 0.0 <= tt <= theta:
                        best = max(best, abs(v0z * math.cos(tt) + tz * math.sin(tt)))
                rho_min = math.sqrt(max(0.0, 1.0 - best * best))
                if rho_min < math.sin(pole_limit):
                    code = 1
                else:
                    s = 1.0 if b0 > 0.0 else -1.0
                    b_end = s * math.acos(min(1.0, max(-1.0, v1z)))
                    arg0 = math.atan2(s * v0y, s * v0x)
                    c_end = c0 + _wrap(math.atan2(s * v1y, s * v1x) - arg0)
                    if abs(b_end - b1) > 1e-7:
                        code = 2
                    elif not c_modulo and abs(c_end - c1) > 1e-7:
                        code = 3
                    else:
                        P[0] = KIND_GREAT
                        P[12], P[13], P[14] = v0x, v0y, v0z
                        P[15], P[16], P[17] = tx, ty, tz
                        P[18] = theta
                        P[19] = s
                        P[20] = c0
                        P[21] = arg0
                        P[22] = b0
                        return 0
    P[0] = KIND_AXES
    P[12], P[13] = b0, b1 - b0
    P[14], P[15] = c0, dcw
    return code


@njit(cache=True)
def _angles(P, u, positions=True):
    """Tool angles [rad] and their u-derivatives at ``u``: (b, b1, b2, b3, c, c1, c2, c3,
    cos b, sin b, cos c, sin c); without ``positions`` b and c themselves are 0 on the great
    circle (the derivatives need only their sines and cosines: two arc tangents saved)."""
    kind = int(P[0])
    if kind == KIND_AXES:
        b, c = P[12] + P[13] * u, P[14] + P[15] * u
        cs = (math.cos(b), math.sin(b), math.cos(c), math.sin(c))
        return b, P[13], 0.0, 0.0, c, P[15], 0.0, 0.0, cs[0], cs[1], cs[2], cs[3]
    theta = P[18]
    if theta == 0.0:
        b, c = P[22], P[20]
        cs = (math.cos(b), math.sin(b), math.cos(c), math.sin(c))
        return b, 0.0, 0.0, 0.0, c, 0.0, 0.0, 0.0, cs[0], cs[1], cs[2], cs[3]
    s = P[19]
    ct, st = math.cos(theta * u), math.sin(theta * u)
    th2 = theta * theta
    # v = v0 cos(theta u) + T sin(theta u); v'' = -theta^2 v, v''' = -theta^2 v'
    vx = P[12] * ct + P[15] * st
    vy = P[13] * ct + P[16] * st
    vz = P[14] * ct + P[17] * st
    vx1 = theta * (-P[12] * st + P[15] * ct)
    vy1 = theta * (-P[13] * st + P[16] * ct)
    vz1 = theta * (-P[14] * st + P[17] * ct)
    rho = math.sqrt(vx * vx + vy * vy)
    cb = vz
    sb = s * rho
    b = math.atan2(sb, cb) if positions else 0.0
    b1 = -vz1 / sb
    b2 = -(-th2 * vz + cb * b1 * b1) / sb
    b3 = -(-th2 * vz1 - sb * b1**3 + 3.0 * cb * b1 * b2) / sb
    # c = arg(z), z = s (v_x + i v_y): derivatives of log z, with z''/z = -theta^2
    z0 = complex(s * vx, s * vy)
    l1 = complex(s * vx1, s * vy1) / z0
    l2 = -th2 - l1 * l1
    l3 = -th2 * l1 + 3.0 * th2 * l1 + 2.0 * l1 * l1 * l1
    c = P[20] + _wrap(math.atan2(z0.imag, z0.real) - P[21]) if positions else 0.0
    # cos c + i sin c = z0 / |z0| (c differs from arg z0 by whole turns)
    return b, b1, b2, b3, c, l1.imag, l2.imag, l3.imag, cb, sb, z0.real / rho, z0.imag / rho


@njit(cache=True)
def path_eval(P, u, out, positions=True):
    """Machine axes and their first three derivatives in ``u`` at ``u``.

    ``out`` is (4, 5): rows q, q', q'', q'''; columns X Y Z [mm] and B C [deg]. Without
    ``positions`` the B and C entries of row q are 0 (the timing laws need only the
    derivatives: two arc tangents saved).
    """
    kind = int(P[0])
    if kind == KIND_JOINT:
        for i in range(5):
            out[0, i] = P[1 + i] + P[6 + i] * u
            out[1, i] = P[6 + i]
            out[2, i] = 0.0
            out[3, i] = 0.0
        return
    b0, b1, b2, b3, c0, c1, c2, c3, cb, sb, cc, sc = _angles(P, u, positions)
    wx = P[1] + P[4] * u + P[KOFF]
    wy = P[2] + P[5] * u + P[KOFF + 1]
    wz = P[3] + P[6] * u + P[KOFF + 2]
    # z1 = (wx + i wy) e^{-ic}: the C rotation
    e0 = complex(cc, -sc)
    g0 = complex(cb, sb)
    f1, f2, f3 = -c1, -c2, -c3
    e1 = 1j * f1 * e0
    e2 = complex(-f1 * f1, f2) * e0
    e3 = complex(-3.0 * f1 * f2, f3 - f1**3) * e0
    r0 = complex(wx, wy)
    r1 = complex(P[4], P[5])
    z10 = e0 * r0
    z11 = e1 * r0 + e0 * r1
    z12 = e2 * r0 + 2.0 * e1 * r1
    z13 = e3 * r0 + 3.0 * e2 * r1
    # z2 = (Re z1 + i wz) e^{ib}: the B rotation
    g1 = 1j * b1 * g0
    g2 = complex(-b1 * b1, b2) * g0
    g3 = complex(-3.0 * b1 * b2, b3 - b1**3) * g0
    s0 = complex(z10.real - P[KOFF + 3], wz - P[KOFF + 4])
    s1 = complex(z11.real, P[6])
    s2 = complex(z12.real, 0.0)
    s3 = complex(z13.real, 0.0)
    z20 = g0 * s0
    z21 = g1 * s0 + g0 * s1
    z22 = g2 * s0 + 2.0 * g1 * s1 + g0 * s2
    z23 = g3 * s0 + 3.0 * g2 * s1 + 3.0 * g1 * s2 + g0 * s3
    out[0, 0] = z20.real + P[KOFF + 5]
    out[0, 1] = z10.imag + P[KOFF + 6]
    out[0, 2] = z20.imag + P[KOFF + 7]
    out[1, 0], out[1, 1], out[1, 2] = z21.real, z11.imag, z21.imag
    out[2, 0], out[2, 1], out[2, 2] = z22.real, z12.imag, z22.imag
    out[3, 0], out[3, 1], out[3, 2] = z23.real, z13.imag, z23.imag
    sB, sC = P[KOFF + 8] * R2D, P[KOFF + 9] * R2D
    out[0, 3], out[1, 3], out[2, 3], out[3, 3] = b0 * sB, b1 * sB, b2 * sB, b3 * sB
    out[0, 4], out[1, 4], out[2, 4], out[3, 4] = c0 * sC, c1 * sC, c2 * sC, c3 * sC


@njit(cache=True)
def path_pose(P, u, out):
    """Workpiece pose ``[x, y, z, b, c]`` [mm, deg] at ``u`` (``out`` shape (5,)); for a joint
    path, the machine axes (the caller transforms them)."""
    kind = int(P[0])
    if kind == KIND_JOINT:
        for i in range(5):
            out[i] = P[1 + i] + P[6 + i] * u
        return
    ang = _angles(P, u)
    for i in range(3):
        out[i] = P[1 + i] + P[4 + i] * u
    out[3] = ang[0] * R2D
    out[4] = ang[4] * R2D


@njit(cache=True)
def path_eval_many(P, us):
    out = np.empty((4, us.shape[0], 5))
    tmp = np.empty((4, 5))
    for m in range(us.shape[0]):
        path_eval(P, us[m], tmp)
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
        Workpiece poses [mm, deg].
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
        """Workpiece poses ``[x, y, z, b, c]`` along the path, shape (M, 5)."""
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
        ``[x, y, z, b, c]`` [mm, deg].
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
        machine.offset_array,
        machine.c_modulo,
        pole_limit * D2R,
        P,
    )
    return Path(path, P, FALLBACKS[code], a, b, machine)
