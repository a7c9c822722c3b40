"""Kinematics of the tilting-rotary-table machine of the thesis (chapter 3).

Workpiece coordinates ``[x, y, z, b, c]`` (tool tip [mm] and tool direction angles [deg]) map to
machine axes ``[X, Y, Z, B, C]`` by eq. (3.8)::

    [X, Y, Z]^T = R(b, c) [x, y, z + dc]^T + [dx, dy, dz - df]^T,   B = b,  C = c

    R = [[ cB cC,  cB sC, -sB],
         [   -sC,     cC,   0],
         [ sB cC,  sB sC,  cB]]

and back by eq. (3.7), ``[x, y, z] = R^T ([X, Y, Z] - [dx, dy, dz - df]) - [0, 0, dc]``.
The tool direction in workpiece coordinates is ``v = (sin b cos c, sin b sin c, cos b)``
(eq. 4.5).

One implementation of the transform: the kinematic vector ``K`` (`kinematic_vector`) that
every kernel takes (`to_machine_k`, and in compiled form `holeseq.motion.paths`); eq. (3.8)
is its thesis special case (`workpiece_to_machine`).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "direction_to_angles",
    "machine_to_workpiece",
    "tool_direction",
    "workpiece_to_machine",
]


def _offsets(offsets) -> dict[str, float]:
    if isinstance(offsets, dict):
        return {k: float(offsets[k]) for k in THESIS_OFFSETS}
    o = tuple(float(v) for v in offsets)
    if len(o) != 5:
        raise ValueError(f"offsets must be (dx, dy, dz, df, dc), got {len(o)} values")
    return dict(zip(THESIS_OFFSETS, o, strict=True))


def workpiece_to_machine(poses: np.ndarray, offsets) -> np.ndarray:
    """Workpiece poses to machine axes, eq. (3.8): the kinematic form every kernel uses
    (`to_machine_k`) with the thesis machine's vector.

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
    return to_machine_k(poses, kinematic_vector("table-tilting-rotary", _offsets(offsets)))


def machine_to_workpiece(axes: np.ndarray, offsets) -> np.ndarray:
    """Machine axes to workpiece poses, eq. (3.7) (the exact inverse of eq. 3.8), by
    `to_workpiece_k`; shapes as `workpiece_to_machine`."""
    return to_workpiece_k(axes, kinematic_vector("table-tilting-rotary", _offsets(offsets)))


def tool_direction(b_deg, c_deg) -> np.ndarray:
    """Unit tool vector ``(sin b cos c, sin b sin c, cos b)`` (eq. 4.5), shape ``(..., 3)``."""
    b = np.radians(np.asarray(b_deg, dtype=float))
    c = np.radians(np.asarray(c_deg, dtype=float))
    return np.stack([np.sin(b) * np.cos(c), np.sin(b) * np.sin(c), np.cos(b)], axis=-1)


# |v_xy| below this, the direction is the pole b = 0 and c is undetermined.
POLE_TOL = 1e-12


def direction_to_angles(
    vector,
    b_range: tuple[float, float] = (-180.0, 180.0),
    c_range: tuple[float, float] | None = None,
    previous_c: float | None = None,
) -> tuple[float, float]:
    """Tool direction vector (Sinumerik ``A3= B3= C3=``) to angles ``(b, c)`` [deg].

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
    v = np.asarray(vector, dtype=float)
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n == 0.0:
        raise ValueError(f"tool direction vector {tuple(v.tolist())} has zero length")
    v = v / n
    b0 = float(np.degrees(np.arccos(np.clip(v[2], -1.0, 1.0))))
    ref_c = 0.0 if previous_c is None else float(previous_c)
    if np.hypot(v[0], v[1]) <= POLE_TOL * 10 or b0 < 1e-9:
        candidates = [(b0 if v[2] > 0 else 180.0, ref_c)]
        if v[2] < 0:
            candidates.append((-180.0, ref_c))
    else:
        c0 = float(np.degrees(np.arctan2(v[1], v[0])))
        candidates = [(b0, c0), (-b0, c0 + 180.0)]
    lo, hi = b_range
    options = []
    for b, c in candidates:
        if not (lo - 1e-9 <= b <= hi + 1e-9):
            continue
        c = _unwrap_near(c, ref_c, c_range)
        if c is None:
            continue
        options.append((abs(c - ref_c) if previous_c is not None else (b < 0), b, c))
    if not options:
        raise ValueError(
            f"tool direction {tuple(np.round(v, 6).tolist())} needs B = {b0:.6g} or "
            f"{-b0:.6g} deg, outside the B travel [{lo:g}, {hi:g}] deg"
            + ("" if c_range is None else f" (or C outside [{c_range[0]:g}, {c_range[1]:g}])")
        )
    options.sort(key=lambda o: o[0])
    _, b, c = options[0]
    return float(b), float(c)


def _unwrap_near(c: float, ref: float, c_range: tuple[float, float] | None) -> float | None:
    """``c + 360 k`` nearest ``ref`` that lies in ``c_range`` (None if no such k)."""
    k = np.round((ref - c) / 360.0)
    best = c + 360.0 * k
    if c_range is None:
        return float(best)
    lo, hi = c_range
    cands = [best + 360.0 * d for d in (-2, -1, 0, 1, 2)]
    inside = [x for x in cands if lo - 1e-9 <= x <= hi + 1e-9]
    if not inside:
        return None
    return float(min(inside, key=lambda x: abs(x - ref)))


# -- the kinematic vector: one affine form for every table-tilting-rotary machine --------------
#
# Both kinematics kinds are ``[X, Y, Z] = M_B(b) (M_C(c) (p + e) - d) + t`` with the plane
# rotations ``M_C(c) = R_z(-c)`` and ``M_B(b) = R_y(-b)`` of eq. (3.8) (``R = M_B M_C``), and
# machine angles ``B = s_B b``, ``C = s_C c``, where ``(b, c)`` are always the tool-direction
# angles of eq. (4.5). The vector ``K = [e_x, e_y, e_z, d_x, d_z, t_x, t_y, t_z, s_B, s_C]``:
#
# * ``table-tilting-rotary`` (eq. 3.8): ``e = (0, 0, dc)``, ``d = 0``,
#   ``t = (dx, dy, dz - df)``, ``s = (1, 1)``;
# * ``xyzbc-trt`` (LinuxCNC's xyzbc-trt-kins in TCP mode): joints ``J = R_y(B) (R_z(C) (p - r)
#   - d) + d + r`` with the C rotation point ``r`` and the offsets ``d = (x_offset, 0,
#   z_offset + tool_offset)`` of the B centre from the C centre; its rotations turn the other
#   way, so ``B = -b``, ``C = -c``: ``e = -r``, ``t = d + r``, ``s = (-1, -1)``. (Checked
#   against LinuxCNC's own joint and world positions in tests/data/linuxcnc.)

KVEC = 10

THESIS_OFFSETS = ("dx", "dy", "dz", "df", "dc")
XYZBC_OFFSETS = ("x_offset", "z_offset", "tool_offset", "x_rot_point", "y_rot_point", "z_rot_point")
OFFSET_NAMES = {"table-tilting-rotary": THESIS_OFFSETS, "xyzbc-trt": XYZBC_OFFSETS}


def kinematic_vector(kind: str, offsets: dict) -> np.ndarray:
    """The vector ``K`` (10,) of kinematics ``kind`` with its named ``offsets`` [mm]."""
    if kind == "table-tilting-rotary":
        dx, dy, dz, df, dc = (float(offsets[k]) for k in THESIS_OFFSETS)
        return np.array([0.0, 0.0, dc, 0.0, 0.0, dx, dy, dz - df, 1.0, 1.0])
    if kind == "xyzbc-trt":
        xo, zo, to, rx, ry, rz = (float(offsets[k]) for k in XYZBC_OFFSETS)
        dz = zo + to
        return np.array([-rx, -ry, -rz, xo, dz, xo + rx, ry, dz + rz, -1.0, -1.0])
    raise ValueError(f"unknown kinematics {kind!r}")


def to_machine_k(poses, K) -> np.ndarray:
    """Workpiece ``[x, y, z, b, c]`` → machine ``[X, Y, Z, B, C]`` by the vector ``K``."""
    p = np.asarray(poses, dtype=float)
    b = np.radians(p[..., 3])
    c = np.radians(p[..., 4])
    sb, cb, sc, cc = np.sin(b), np.cos(b), np.sin(c), np.cos(c)
    x, y, z = p[..., 0] + K[0], p[..., 1] + K[1], p[..., 2] + K[2]
    x1 = cc * x + sc * y - K[3]
    y1 = -sc * x + cc * y
    z1 = z - K[4]
    out = np.empty_like(p)
    out[..., 0] = cb * x1 - sb * z1 + K[5]
    out[..., 1] = y1 + K[6]
    out[..., 2] = sb * x1 + cb * z1 + K[7]
    out[..., 3] = K[8] * p[..., 3]
    out[..., 4] = K[9] * p[..., 4]
    return out


def to_workpiece_k(axes, K) -> np.ndarray:
    """Machine ``[X, Y, Z, B, C]`` → workpiece ``[x, y, z, b, c]``: the inverse of
    `to_machine_k`."""
    q = np.asarray(axes, dtype=float)
    bd, cd = K[8] * q[..., 3], K[9] * q[..., 4]
    b, c = np.radians(bd), np.radians(cd)
    sb, cb, sc, cc = np.sin(b), np.cos(b), np.sin(c), np.cos(c)
    X, Y, Z = q[..., 0] - K[5], q[..., 1] - K[6], q[..., 2] - K[7]
    x1 = cb * X + sb * Z + K[3]
    y1 = Y
    z1 = -sb * X + cb * Z + K[4]
    out = np.empty_like(q)
    out[..., 0] = cc * x1 - sc * y1 - K[0]
    out[..., 1] = sc * x1 + cc * y1 - K[1]
    out[..., 2] = z1 - K[2]
    out[..., 3] = bd
    out[..., 4] = cd
    return out
