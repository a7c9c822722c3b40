"""Kinematics of any 5-axis machine with two rotary axes: table-table, head-head, table-head.

The general form (`Chain`, the machine file's ``kinematics = "generic"``): the two rotary axes
are listed outward, the table axes from the bed to the workpiece, then the head axes; each
turns about its line (a unit ``direction`` through a ``point``, both at all rotary axes zero;
positive is right-handed). A workpiece point ``p`` [mm] is at the machine position

    T(r) (p + origin),        T = A_t1 ∘ A_t2   (the table axis on the bed outermost)

and the tool tip at ``L + H(r)(0)``, where ``L`` is the linear axes' position and
``H = A_h1 ∘ A_h2`` turns about the head lines (their points given relative to the tool tip
at head zero). So the linear axes stand at ``L = T(r)(p + origin) - H(r)(0)``. The beam
direction (from the workpiece towards the head) is ``H·tool`` in the machine and

    v = T(r)^T H(r) tool       (rotations only)

in workpiece coordinates. A *pose* of the job is ``[x, y, z, r1, r2]``: the tool tip in
workpiece coordinates [mm] and the two rotary axis positions [deg] — a program's rotary words,
on every control. On the thesis' machine (``table-tilting-rotary``, eq. 3.8) ``r = (b, c)``,
the direction angles of eq. (4.5).

The named kinds are configurations of this form (`named_chain`): the thesis' machine, and
LinuxCNC's ``xyzbc-trt-kins``, ``xyzac-trt-kins`` and ``5axiskins`` (checked against LinuxCNC's
own joint and world positions, tests/data/linuxcnc).

One implementation: the compiled scalar kernels here (`chain_to_machine`,
`chain_to_workpiece`, `chain_direction`, `solve_rotary`) are what the numpy functions, the
paths and the timing kernels (`holeseq.motion.paths`) all use; they read the machine vector
``K`` (`Chain.vector`, `KVEC` floats).

Direction to rotary axes (Paden–Kahan's subproblem 2): write ``v = R(a_o, r_o) R(a_i, r_i)
tool`` with the *outer* and *inner* rotations (for two table axes the outer is the second
one). ``z = R(a_i, r_i) tool = R(a_o, -r_o) v`` lies on both circles: ``a_i·z = a_i·tool``,
``a_o·z = a_o·v``, ``|z| = 1`` — two solutions (the branches, ``±γ``), none outside the
directions the machine reaches. Where ``v`` is along ``a_o`` (the pole) ``r_o`` is
undetermined and kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = [
    "KINDS",
    "Chain",
    "RotaryAxis",
    "direction_to_angles",
    "machine_to_workpiece",
    "named_chain",
    "tool_direction",
    "workpiece_to_machine",
]

# -- the machine vector K ------------------------------------------------------------------
KVEC = 40
K_HEAD = 0  # [0], [1]: 1.0 when rotary axis 1 / 2 turns the head, 0.0 for the table
K_DIR = (2, 8)  # unit direction of axis 1 / 2
K_POINT = (5, 11)  # a point on its line [mm]
K_TOOL = 14  # the beam direction at rotary zero
K_ORIGIN = 17  # [mm] machine position of the workpiece origin at rotary zero
K_MODULO = 20  # [20], [21]: 1.0 when axis 1 / 2 is modulo (the shortest way round)
# derived, for the direction solver
K_AO, K_AI = 22, 25  # signed outer / inner rotation directions (v = R(a_o) R(a_i) tool)
K_SWAP = 28  # 1.0 when the inner rotation is axis 1 (two table axes), 0.0 when it is axis 2
K_G, K_TAU, K_DEN = 29, 30, 31  # a_i·a_o, a_i·tool, 1 - (a_i·a_o)^2
K_N = 32  # a_i × a_o
K_TPERP, K_QI = 35, 38  # tool - tau a_i, |tool - tau a_i|^2

D2R = math.pi / 180.0
R2D = 180.0 / math.pi
# |sin| of the angle between the two rotary lines, or between the beam and the inner line,
# below which the machine does not orient the tool in two independent ways
PARALLEL_TOL = 1e-6

THESIS_OFFSETS = ("dx", "dy", "dz", "df", "dc")
XYZBC_OFFSETS = ("x_offset", "z_offset", "tool_offset", "x_rot_point", "y_rot_point", "z_rot_point")
XYZAC_OFFSETS = ("y_offset", "z_offset", "tool_offset", "x_rot_point", "y_rot_point", "z_rot_point")
FIVEAXIS_OFFSETS = ("pivot_length",)
# named kinds: their offsets (all default to 0 but the thesis' and 5axiskins' pivot length)
OFFSET_NAMES = {
    "table-tilting-rotary": THESIS_OFFSETS,
    "xyzbc-trt": XYZBC_OFFSETS,
    "xyzac-trt": XYZAC_OFFSETS,
    "5axiskins": FIVEAXIS_OFFSETS,
}
KINDS = (*OFFSET_NAMES, "generic")
CARRIERS = ("table", "head")


@dataclass(frozen=True)
class RotaryAxis:
    """One rotary axis of the chain.

    Attributes
    ----------
    axis : str
        Its NC address, ``"A"``, ``"B"`` or ``"C"``.
    carrier : str
        ``"table"`` (turns the workpiece) or ``"head"`` (turns the beam).
    direction : tuple of 3 float
        Its rotation line's direction at all rotary axes zero (unit; positive right-handed).
    point : tuple of 3 float
        A point on the line [mm]: machine coordinates for a table axis, relative to the tool
        tip at head zero for a head axis.
    """

    axis: str
    carrier: str
    direction: tuple[float, float, float]
    point: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Chain:
    """The kinematic chain: two rotary axes (table ones first), the beam, the work origin.

    Attributes
    ----------
    rotary : tuple of 2 RotaryAxis
    tool : tuple of 3 float
        The beam direction at all rotary axes zero, from the workpiece towards the head.
    origin : tuple of 3 float
        [mm] machine position of the workpiece origin at all rotary axes zero.

    Raises
    ------
    ValueError
        From `check`: not two rotary axes, an address listed twice, a head axis before a table
        axis, a zero direction, parallel lines, the beam along the inner line.
    """

    rotary: tuple[RotaryAxis, RotaryAxis]
    tool: tuple[float, float, float] = (0.0, 0.0, 1.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        self.check()

    def check(self) -> None:
        """Every problem of the chain as a `ValueError` that names the axis and the value."""
        if len(self.rotary) != 2:
            raise ValueError(f"a 5-axis machine has two rotary axes, got {len(self.rotary)}")
        names = [r.axis for r in self.rotary]
        for r in self.rotary:
            if r.axis not in ("A", "B", "C"):
                raise ValueError(f"rotary axis {r.axis!r}: the address must be A, B or C")
            if r.carrier not in CARRIERS:
                raise ValueError(
                    f"rotary axis {r.axis}: carrier {r.carrier!r} is not table or head"
                )
            for what, vec in (("direction", r.direction), ("point", r.point)):
                if len(vec) != 3 or not all(math.isfinite(float(x)) for x in vec):
                    raise ValueError(
                        f"rotary axis {r.axis}: {what} {vec!r} is not 3 finite numbers"
                    )
            if _norm(r.direction) < 1e-12:
                raise ValueError(
                    f"rotary axis {r.axis}: direction {tuple(r.direction)} has zero length"
                )
        if names[0] == names[1]:
            raise ValueError(f"rotary axis {names[0]} is listed twice")
        if self.rotary[0].carrier == "head" and self.rotary[1].carrier == "table":
            raise ValueError("list the table axes first (from the bed outward), then the head axes")
        for what, vec in (("tool direction", self.tool), ("origin", self.origin)):
            if len(vec) != 3 or not all(math.isfinite(float(x)) for x in vec):
                raise ValueError(f"{what} {vec!r} is not 3 finite numbers")
        if _norm(self.tool) < 1e-12:
            raise ValueError(f"tool direction {tuple(self.tool)} has zero length")
        w1, w2 = (_unit(r.direction) for r in self.rotary)
        if _norm(np.cross(w1, w2)) < PARALLEL_TOL:
            raise ValueError(
                f"rotary axes {names[0]} and {names[1]} are parallel: they do not orient the tool"
            )
        inner = self.rotary[0] if self.kind == "table-table" else self.rotary[1]
        if _norm(np.cross(_unit(inner.direction), _unit(self.tool))) < PARALLEL_TOL:
            raise ValueError(
                f"the tool direction is along rotary axis {inner.axis}: that axis does not tilt it"
            )

    @property
    def names(self) -> tuple[str, str]:
        return (self.rotary[0].axis, self.rotary[1].axis)

    @property
    def kind(self) -> str:
        """``"table-table"``, ``"table-head"`` or ``"head-head"``."""
        return f"{self.rotary[0].carrier}-{self.rotary[1].carrier}"

    def vector(self, modulo: tuple[bool, bool] = (False, False)) -> np.ndarray:
        """The machine vector ``K`` (`KVEC`,) the compiled kernels read."""
        K = np.zeros(KVEC)
        for k, r in enumerate(self.rotary):
            K[K_HEAD + k] = 1.0 if r.carrier == "head" else 0.0
            K[K_DIR[k] : K_DIR[k] + 3] = _unit(r.direction)
            K[K_POINT[k] : K_POINT[k] + 3] = r.point
            K[K_MODULO + k] = 1.0 if modulo[k] else 0.0
        t = _unit(self.tool)
        K[K_TOOL : K_TOOL + 3] = t
        K[K_ORIGIN : K_ORIGIN + 3] = self.origin
        w1, w2 = K[K_DIR[0] : K_DIR[0] + 3], K[K_DIR[1] : K_DIR[1] + 3]
        # v = T^T H tool = R2t^T R1t^T R1h R2h tool: a table axis turns the direction back
        if self.kind == "table-table":
            ao, ai, swap = -w2, -w1, 1.0
        else:
            ao = -w1 if self.rotary[0].carrier == "table" else w1
            ai, swap = w2, 0.0
        g, tau = float(ai @ ao), float(ai @ t)
        K[K_AO : K_AO + 3], K[K_AI : K_AI + 3], K[K_SWAP] = ao, ai, swap
        K[K_G], K[K_TAU], K[K_DEN] = g, tau, 1.0 - g * g
        K[K_N : K_N + 3] = np.cross(ai, ao)
        tp = t - tau * ai
        K[K_TPERP : K_TPERP + 3], K[K_QI] = tp, float(tp @ tp)
        K.flags.writeable = False
        return K


def _norm(v) -> float:
    return float(np.linalg.norm(np.asarray(v, dtype=float)))


def _unit(v) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    return a / np.linalg.norm(a)


def named_chain(kind: str, offsets: dict) -> Chain:
    """The `Chain` of a named kinematics ``kind`` with its named ``offsets`` [mm].

    * ``table-tilting-rotary`` (eq. 3.8): ``X = R_y(-b) R_z(-c) (p + (0, 0, dc)) + (dx, dy,
      dz - df)``: B about ``-y`` and C about ``-z``, both through ``(dx, dy, dz - df)``.
    * ``xyzbc-trt`` (LinuxCNC's xyzbc-trt-kins, TCP mode): joints ``R_y(B) (R_z(C) (p - r) -
      d) + d + r``, ``r`` the C rotation point, ``d = (x_offset, 0, z_offset + tool_offset)``.
    * ``xyzac-trt`` (xyzac-trt-kins): the same with A about ``+x``, ``d = (0, y_offset,
      z_offset + tool_offset)``.
    * ``5axiskins`` (LinuxCNC's B/C head): C about ``+z`` and B about ``-y``, both through the
      pivot ``pivot_length`` above the tool tip.
    """
    o = {k: float(v) for k, v in offsets.items()}
    if kind == "table-tilting-rotary":
        t = (o["dx"], o["dy"], o["dz"] - o["df"])
        b = RotaryAxis("B", "table", (0.0, -1.0, 0.0), t)
        c = RotaryAxis("C", "table", (0.0, 0.0, -1.0), t)
        return Chain((b, c), origin=(t[0], t[1], t[2] + o["dc"]))
    if kind in ("xyzbc-trt", "xyzac-trt"):
        r = (o.get("x_rot_point", 0.0), o.get("y_rot_point", 0.0), o.get("z_rot_point", 0.0))
        dz = o.get("z_offset", 0.0) + o.get("tool_offset", 0.0)
        if kind == "xyzbc-trt":
            tilt, d, name = (0.0, 1.0, 0.0), (o.get("x_offset", 0.0), 0.0, dz), "B"
        else:
            tilt, d, name = (1.0, 0.0, 0.0), (0.0, o.get("y_offset", 0.0), dz), "A"
        pivot = tuple(a + b for a, b in zip(r, d, strict=True))
        return Chain(
            (RotaryAxis(name, "table", tilt, pivot), RotaryAxis("C", "table", (0.0, 0.0, 1.0), r))
        )
    if kind == "5axiskins":
        pv = (0.0, 0.0, o.get("pivot_length", 0.0))
        return Chain(
            (
                RotaryAxis("C", "head", (0.0, 0.0, 1.0), pv),
                RotaryAxis("B", "head", (0.0, -1.0, 0.0), pv),
            )
        )
    raise ValueError(f"unknown kinematics {kind!r} (known: {', '.join(KINDS)})")


# -- compiled kernels ------------------------------------------------------------------------
@njit(cache=True, inline="always")  # inlined: else one compiled version per constant i
def vec3(K, i):
    return (K[i], K[i + 1], K[i + 2])


@njit(cache=True)
def cross3(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True)
def dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def rotate3(w, c, s, v):
    """``v`` turned about the unit ``w`` by the angle whose cosine and sine are ``c``, ``s``
    (Rodrigues)."""
    d = dot3(w, v) * (1.0 - c)
    x = cross3(w, v)
    return (
        v[0] * c + x[0] * s + w[0] * d,
        v[1] * c + x[1] * s + w[1] * d,
        v[2] * c + x[2] * s + w[2] * d,
    )


@njit(cache=True)
def _about(K, k, c, s, v):
    """``v`` turned about rotary axis ``k``'s line (the affine rotation)."""
    p = vec3(K, K_POINT[k])
    y = rotate3(vec3(K, K_DIR[k]), c, s, (v[0] - p[0], v[1] - p[1], v[2] - p[2]))
    return (y[0] + p[0], y[1] + p[1], y[2] + p[2])


@njit(cache=True)
def head_offset(K, c1, s1, c2, s2):
    """``H(r)(0)`` [mm]: where the head's rotations put the tool tip, relative to ``L``."""
    h = (0.0, 0.0, 0.0)
    if K[K_HEAD + 1] > 0.5:
        h = _about(K, 1, c2, s2, h)
    if K[K_HEAD] > 0.5:
        h = _about(K, 0, c1, s1, h)
    return h


@njit(cache=True)
def chain_to_machine(K, pose, out):
    """Workpiece pose ``[x, y, z, r1, r2]`` → machine axes ``[X, Y, Z, R1, R2]`` [mm, deg]."""
    a1, a2 = pose[3] * D2R, pose[4] * D2R
    c1, s1, c2, s2 = math.cos(a1), math.sin(a1), math.cos(a2), math.sin(a2)
    x = (pose[0] + K[K_ORIGIN], pose[1] + K[K_ORIGIN + 1], pose[2] + K[K_ORIGIN + 2])
    if K[K_HEAD + 1] < 0.5:
        x = _about(K, 1, c2, s2, x)
    if K[K_HEAD] < 0.5:
        x = _about(K, 0, c1, s1, x)
    h = head_offset(K, c1, s1, c2, s2)
    out[0], out[1], out[2] = x[0] - h[0], x[1] - h[1], x[2] - h[2]
    out[3], out[4] = pose[3], pose[4]


@njit(cache=True)
def chain_to_workpiece(K, q, out):
    """Machine axes ``[X, Y, Z, R1, R2]`` → workpiece pose: the inverse of
    `chain_to_machine`."""
    a1, a2 = q[3] * D2R, q[4] * D2R
    c1, s1, c2, s2 = math.cos(a1), math.sin(a1), math.cos(a2), math.sin(a2)
    h = head_offset(K, c1, s1, c2, s2)
    x = (q[0] + h[0], q[1] + h[1], q[2] + h[2])
    if K[K_HEAD] < 0.5:
        x = _about(K, 0, c1, -s1, x)
    if K[K_HEAD + 1] < 0.5:
        x = _about(K, 1, c2, -s2, x)
    out[0], out[1], out[2] = x[0] - K[K_ORIGIN], x[1] - K[K_ORIGIN + 1], x[2] - K[K_ORIGIN + 2]
    out[3], out[4] = q[3], q[4]


@njit(cache=True)
def chain_direction(K, c1, s1, c2, s2):
    """The beam direction in workpiece coordinates at the rotary angles with cosines and
    sines ``c1, s1, c2, s2``: ``T^T H tool``."""
    v = vec3(K, K_TOOL)
    w1, w2 = vec3(K, K_DIR[0]), vec3(K, K_DIR[1])
    if K[K_HEAD + 1] > 0.5:
        v = rotate3(w2, c2, s2, v)
    v = rotate3(w1, c1, s1 if K[K_HEAD] > 0.5 else -s1, v)
    if K[K_HEAD + 1] < 0.5:
        v = rotate3(w2, c2, -s2, v)
    return v


@njit(cache=True)
def solve_z(K, v, sign):
    """The point ``z = R(a_i, r_i) tool = R(a_o, -r_o) v`` of branch ``sign`` (±1) and
    ``gamma^2`` (negative: ``v`` is out of the machine's reach)."""
    ai, ao, n = vec3(K, K_AI), vec3(K, K_AO), vec3(K, K_N)
    g, tau, den = K[K_G], K[K_TAU], K[K_DEN]
    s = dot3(ao, v)
    alpha = (tau - g * s) / den
    beta = (s - g * tau) / den
    g2 = (1.0 - (tau * tau - 2.0 * g * tau * s + s * s) / den) / den
    gam = sign * math.sqrt(max(0.0, g2))
    z = (
        alpha * ai[0] + beta * ao[0] + gam * n[0],
        alpha * ai[1] + beta * ao[1] + gam * n[1],
        alpha * ai[2] + beta * ao[2] + gam * n[2],
    )
    return z, g2, s


@njit(cache=True)
def inner_cs(K, z):
    """Cosine and sine of the inner angle: from the tool to ``z`` about ``a_i``."""
    ai, tp = vec3(K, K_AI), vec3(K, K_TPERP)
    tau, qi = K[K_TAU], K[K_QI]
    zp = (z[0] - tau * ai[0], z[1] - tau * ai[1], z[2] - tau * ai[2])
    return dot3(tp, zp) / qi, dot3(ai, cross3(tp, zp)) / qi


@njit(cache=True)
def outer_cs(K, z, v, s):
    """Cosine, sine of the outer angle (from ``z`` to ``v`` about ``a_o``) and
    ``|v - (a_o·v) a_o|^2`` (0 on the pole, where the angle is undetermined)."""
    ao = vec3(K, K_AO)
    zp = (z[0] - s * ao[0], z[1] - s * ao[1], z[2] - s * ao[2])
    vp = (v[0] - s * ao[0], v[1] - s * ao[1], v[2] - s * ao[2])
    q = dot3(vp, vp)
    if q < 1e-30:
        return 1.0, 0.0, q
    return dot3(zp, vp) / q, dot3(ao, cross3(zp, vp)) / q, q


@njit(cache=True)
def _many(K, x, inverse):
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        if inverse:
            chain_to_workpiece(K, x[i], out[i])
        else:
            chain_to_machine(K, x[i], out[i])
    return out


@njit(cache=True)
def _directions(K, r):
    out = np.empty((r.shape[0], 3))
    for i in range(r.shape[0]):
        a1, a2 = r[i, 0] * D2R, r[i, 1] * D2R
        v = chain_direction(K, math.cos(a1), math.sin(a1), math.cos(a2), math.sin(a2))
        out[i, 0], out[i, 1], out[i, 2] = v[0], v[1], v[2]
    return out


# -- numpy-facing ------------------------------------------------------------------------------
def to_machine_k(poses, K) -> np.ndarray:
    """Workpiece poses ``[x, y, z, r1, r2]`` (N, 5) or (5,) → machine axes, by the vector
    ``K``."""
    p = np.asarray(poses, dtype=np.float64)
    return _many(K, np.ascontiguousarray(p.reshape(-1, 5)), False).reshape(p.shape)


def to_workpiece_k(axes, K) -> np.ndarray:
    """Machine axes ``[X, Y, Z, R1, R2]`` → workpiece poses: the inverse of `to_machine_k`."""
    q = np.asarray(axes, dtype=np.float64)
    return _many(K, np.ascontiguousarray(q.reshape(-1, 5)), True).reshape(q.shape)


def directions_k(rotary, K) -> np.ndarray:
    """Beam directions in workpiece coordinates at rotary positions ``(..., 2)`` [deg], shape
    ``(..., 3)``."""
    r = np.asarray(rotary, dtype=np.float64)
    return _directions(K, np.ascontiguousarray(r.reshape(-1, 2))).reshape((*r.shape[:-1], 3))


def rotary_solutions_k(vector, K, near=None):
    """Every ``(r1, r2)`` [deg] whose beam direction is ``vector``, one per branch, each angle
    in (-180, 180] or, when ``near`` (r1, r2) is given, unwrapped by whole turns nearest it;
    on the pole the undetermined angle is ``near``'s (or 0). Empty when out of reach."""
    v = np.asarray(vector, dtype=float)
    v = tuple(v / np.linalg.norm(v))
    ref = (0.0, 0.0) if near is None else (float(near[0]), float(near[1]))
    swap = K[K_SWAP] > 0.5
    out = []
    for sign in (1.0, -1.0):
        z, g2, s = solve_z(K, v, sign)
        if g2 < -1e-9:
            return []
        ci, si = inner_cs(K, z)
        co, so, q = outer_cs(K, z, v, s)
        ri = math.degrees(math.atan2(si, ci))
        pole = q < 1e-18
        ro = (ref[0] if not swap else ref[1]) if pole else math.degrees(math.atan2(so, co))
        if pole:
            # z = R(a_o, -r_o) v with r_o kept: the inner angle follows
            a = math.radians(ro)
            z = rotate3(vec3(K, K_AO), math.cos(a), -math.sin(a), v)
            ci, si = inner_cs(K, z)
            ri = math.degrees(math.atan2(si, ci))
        r1, r2 = (ri, ro) if swap else (ro, ri)
        if near is not None:
            r1 = r1 + 360.0 * round((ref[0] - r1) / 360.0)
            r2 = r2 + 360.0 * round((ref[1] - r2) / 360.0)
        if not any(abs(r1 - a) < 1e-9 and abs(r2 - b) < 1e-9 for a, b in out):
            out.append((r1, r2))
        if g2 <= 1e-18:  # the branches meet
            break
    return out


# -- the thesis' machine (eq. 3.8, 4.5): configurations of the general form ----------------
def _offsets(offsets) -> dict[str, float]:
    if isinstance(offsets, dict):
        return {k: float(offsets[k]) for k in THESIS_OFFSETS}
    o = tuple(float(v) for v in offsets)
    if len(o) != 5:
        raise ValueError(f"offsets must be (dx, dy, dz, df, dc), got {len(o)} values")
    return dict(zip(THESIS_OFFSETS, o, strict=True))


def _thesis_vector(offsets) -> np.ndarray:
    return named_chain("table-tilting-rotary", _offsets(offsets)).vector()


def workpiece_to_machine(poses: np.ndarray, offsets) -> np.ndarray:
    """Workpiece poses to machine axes, eq. (3.8), by the general chain of the thesis' machine.

    Parameters
    ----------
    poses : array_like, shape (N, 5) or (5,)
        ``[x, y, z, b, c]`` in [mm] and [deg].
    offsets : dict or sequence
        ``dx, dy, dz, df, dc`` [mm].

    Returns
    -------
    ndarray, shape like ``poses``
        ``[X, Y, Z, B, C]`` in [mm] and [deg].
    """
    return to_machine_k(poses, _thesis_vector(offsets))


def machine_to_workpiece(axes: np.ndarray, offsets) -> np.ndarray:
    """Machine axes to workpiece poses, eq. (3.7) (the exact inverse of eq. 3.8); shapes as
    `workpiece_to_machine`."""
    return to_workpiece_k(axes, _thesis_vector(offsets))


_THESIS = named_chain("table-tilting-rotary", dict.fromkeys(THESIS_OFFSETS, 0.0)).vector()


def tool_direction(b_deg, c_deg) -> np.ndarray:
    """Unit tool vector ``(sin b cos c, sin b sin c, cos b)`` (eq. 4.5) of the thesis'
    machine, shape ``(..., 3)``."""
    b, c = np.broadcast_arrays(np.asarray(b_deg, dtype=float), np.asarray(c_deg, dtype=float))
    return directions_k(np.stack([b, c], axis=-1), _THESIS)


def direction_to_angles(
    vector,
    b_range: tuple[float, float] = (-180.0, 180.0),
    c_range: tuple[float, float] | None = None,
    previous_c: float | None = None,
) -> tuple[float, float]:
    """Tool direction vector (Sinumerik ``A3= B3= C3=``) to the thesis' angles ``(b, c)``
    [deg] (`rotary_choice` on its machine).

    A direction has two solutions, ``(b, c)`` and ``(-b, c + 180)``. The one whose ``b`` lies in
    ``b_range`` is taken; when both do, the one whose ``c`` is nearer ``previous_c`` (else
    ``b >= 0``). ``c`` is unwrapped by whole turns to lie nearest ``previous_c`` and, for a
    limited C axis, inside ``c_range``. On the pole (``b = 0``) ``c`` is undetermined and
    ``previous_c`` (or 0) is kept, so that C does not jump.

    Raises
    ------
    ValueError
        Zero vector, or neither solution inside ``b_range`` / ``c_range`` (the message names
        the value and the range).
    """
    near = None if previous_c is None else (0.0, float(previous_c))
    sols = rotary_choice(vector, _THESIS, ("B", "C"), (b_range, c_range), near, weights=(0.0, 1.0))
    return sols[0]


def rotary_choice(vector, K, names, travel, near=None, weights=(1.0, 1.0)):
    """Every rotary solution ``(r1, r2)`` [deg] of the beam direction ``vector`` inside the
    ``travel`` ((min, max) per axis, None for a modulo axis), nearest ``near`` first (by the
    ``weights``-weighted sum of the angle changes; without ``near`` the first branch first).

    Each branch gives one solution per whole turn that stays in a limited axis' travel (the one
    nearest ``near`` on a modulo axis).

    Raises
    ------
    ValueError
        Zero vector; a direction the machine does not reach; every solution outside the
        travel (the message names the axes, the values and the travel).
    """
    v = np.asarray(vector, dtype=float)
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n == 0.0:
        raise ValueError(f"tool direction vector {tuple(v.tolist())} has zero length")
    base = rotary_solutions_k(v, K, near)
    vr = tuple(np.round(v / n, 6).tolist())
    if not base:
        raise ValueError(
            f"tool direction {vr} is beyond the reach of rotary axes {names[0]}, {names[1]}"
        )
    ref = (0.0, 0.0) if near is None else near
    found = []
    for rank, sol in enumerate(base):
        per_axis = []
        for k in range(2):
            rng = travel[k]
            x = sol[k]
            if rng is None:
                per_axis.append([x])
                continue
            lo, hi = rng
            xs = [x + 360.0 * d for d in range(-3, 4)]
            per_axis.append([y for y in xs if lo - 1e-9 <= y <= hi + 1e-9])
        for a in per_axis[0]:
            for b in per_axis[1]:
                d = weights[0] * abs(a - ref[0]) + weights[1] * abs(b - ref[1])
                found.append(((d, rank) if near is not None else (rank, d), float(a), float(b)))
    if not found:
        sols = " or ".join(f"{names[0]} = {a:.6g}, {names[1]} = {b:.6g}" for a, b in base)
        lim = ", ".join(
            f"{names[k]} travel [{travel[k][0]:g}, {travel[k][1]:g}] deg"
            for k in range(2)
            if travel[k] is not None
        )
        raise ValueError(f"tool direction {vr} needs {sols} deg, outside the {lim}")
    found.sort(key=lambda f: f[0])
    return [(a, b) for _, a, b in found]
