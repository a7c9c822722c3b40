"""The programmable frame as numbers: where a hole programmed in a shifted, rotated or swivelled
coordinate system really is.

Sinumerik's frame words (Programming Manual, "Coordinate transformations (frames)"): ``TRANS``
and ``ROT`` replace the programmable frame (alone, they reset it), ``ATRANS`` and ``AROT`` add
to it in the current coordinates; ``ROT``/``AROT`` with several angles turn in RPY order
(Z, Y', X'': MD10600 ``FRAME_ANGLE_INPUT_MODE`` = 1, the default), ``RPL=`` turns in the
working plane (G17: about Z). ``CYCLE800`` swivels the working plane: in its axis-by-axis
mode (``_MODE`` bits 7-6 = 0; bits 1-0, 3-2, 5-4 name the axis each of ``_A _B _C`` turns
about: 1 X, 2 Y, 3 Z) the frame is ``TRANS _X0 _Y0 _Z0 : rotations : ATRANS _X1 _Y1 _Z1``,
new or added to (``_ST`` units digit 0 or 1), and the rotary axes turn the tool along the new
Z; ``CYCLE800()`` or ``_TC`` "0" resets it.

What is not computed here (``SCALE``, ``MIRROR`` and their A-forms, ``PAROT``, ``TOROT``,
CYCLE800's solid-angle, projection-angle and direct modes, values from R parameters) makes
the frame *unknown*: its `Frame.unknown` names it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["IDENTITY", "Frame", "Part", "frame_step"]

_AXIS = {"X": 0, "Y": 1, "Z": 2}
# the axis RPL= turns about, by working plane (G17, G18, G19)
_PLANE_NORMAL = {17.0: 2, 18.0: 1, 19.0: 0}


def _rot(axis: int, deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


@dataclass(frozen=True)
class Part:
    """One frame of the chain: a point ``p`` programmed in it is at ``R @ p + t`` [mm] in the
    coordinates without it; ``unknown`` names the word whose effect is not computed."""

    rotation: tuple = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)  # row-major 3x3
    translation: tuple = (0.0, 0.0, 0.0)
    unknown: str = ""

    @property
    def R(self) -> np.ndarray:
        return np.array(self.rotation).reshape(3, 3)

    @property
    def t(self) -> np.ndarray:
        return np.array(self.translation)

    def then(self, R: np.ndarray, t=(0.0, 0.0, 0.0)) -> Part:
        """This frame followed by a rotation ``R`` and translation ``t`` in its coordinates."""
        return Part(tuple((self.R @ R).ravel()), tuple(self.R @ np.asarray(t, float) + self.t),
                    self.unknown)  # fmt: skip

    def unknown_by(self, what: str) -> Part:
        return Part(self.rotation, self.translation, self.unknown or what)


NO_PART = Part()


@dataclass(frozen=True)
class Frame:
    """The frames a hole is programmed in: the swivel (CYCLE800; None when none is active)
    and, inside it, the programmable frame (TRANS, ROT, ...)."""

    programmable: Part = NO_PART
    swivel: Part | None = None

    @property
    def unknown(self) -> str:
        """The first word whose effect is not computed, or ""."""
        return (self.swivel.unknown if self.swivel else "") or self.programmable.unknown

    @property
    def total(self) -> Part:
        sw = self.swivel or NO_PART
        p = self.programmable
        return Part(tuple((sw.R @ p.R).ravel()), tuple(sw.R @ p.t + sw.t), self.unknown)

    def apply(self, p: np.ndarray) -> np.ndarray:
        """Points ``p`` (..., 3) [mm] in the coordinates without the frames."""
        t = self.total
        return np.asarray(p, float) @ t.R.T + t.t

    def tool_direction(self) -> np.ndarray | None:
        """The tool direction the swivel turned the rotary axes to (its Z), or None."""
        return None if self.swivel is None else self.swivel.R[:, 2].copy()


IDENTITY = Frame()


def _values(toks) -> dict[str, float] | None:
    """``{X: .., Y: .., Z: .., RPL: ..}`` of a frame word's arguments; None when one is not
    a plain number."""
    out = {}
    for u in toks:
        if u.kind in ("address", "assign") and (u.name in _AXIS or u.name == "RPL"):
            if u.value is None:
                return None
            out[u.name] = float(u.value)
        elif u.kind != "address" or u.name != "N":
            return None
    return out


def _rpy(v: dict[str, float], plane: float) -> np.ndarray:
    if "RPL" in v:
        return _rot(_PLANE_NORMAL.get(plane, 2), v["RPL"])
    return _rot(2, v.get("Z", 0.0)) @ _rot(1, v.get("Y", 0.0)) @ _rot(0, v.get("X", 0.0))


def _cycle800(frame: Frame, arg: str | None, text: str) -> Frame:
    args = [a.strip() for a in (arg or "()")[1:-1].split(",")]
    if args == [""] or (len(args) > 1 and args[1].strip("\"'") == "0"):
        return Frame(frame.programmable, None)  # deselected
    try:
        nums = [float(a) if a else 0.0 for a in args[2:13]]
    except ValueError:
        return Frame(frame.programmable, (frame.swivel or NO_PART).unknown_by(text))
    nums += [0.0] * (11 - len(nums))
    st, mode, x0, y0, z0, a, b, c, x1, y1, z1 = nums
    mode_i = int(mode)
    axes = [(mode_i >> s) & 3 for s in (0, 2, 4)]
    if mode != mode_i or (mode_i >> 6) & 3 != 0 or 0 in axes:
        # solid angle, projection angle, direct: not computed
        return Frame(frame.programmable, (frame.swivel or NO_PART).unknown_by(text))
    R = np.eye(3)
    for ax, ang in zip(axes, (a, b, c), strict=True):
        R = R @ _rot(ax - 1, ang)
    base = (frame.swivel or NO_PART) if int(st) % 10 == 1 else NO_PART
    sw = base.then(np.eye(3), (x0, y0, z0)).then(R).then(np.eye(3), (x1, y1, z1))
    return Frame(frame.programmable, sw)


def frame_step(frame: Frame, name: str, tok, rest, plane: float) -> Frame:
    """The frame after the frame word ``name`` (token ``tok``, the block's words after it
    ``rest``) in working plane ``plane`` (17, 18, 19)."""
    text = " ".join([tok.text, *(u.text for u in rest)]).upper()
    if name == "CYCLE800":
        return _cycle800(frame, tok.arg, text)
    prog = frame.programmable
    if name in ("TRANS", "ROT", "SCALE", "MIRROR") and not rest:
        return Frame(NO_PART, frame.swivel)  # alone, they reset the programmable frame
    if name in ("TRANS", "ROT", "ATRANS", "AROT"):
        v = _values(rest)
        if v is None:
            return Frame(prog.unknown_by(text), frame.swivel)
        shift = [v.get(k, 0.0) for k in "XYZ"]
        if name == "TRANS":
            prog = NO_PART.then(np.eye(3), shift)
        elif name == "ROT":
            prog = NO_PART.then(_rpy(v, plane))
        elif name == "ATRANS":
            prog = prog.then(np.eye(3), shift)
        else:
            prog = prog.then(_rpy(v, plane))
        return Frame(prog, frame.swivel)
    return Frame(prog.unknown_by(text), frame.swivel)
