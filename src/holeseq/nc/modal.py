"""The control's modal state as a Sinumerik program sets it, block by block, and the words that
fire the laser.

`ModalState` interprets every word that is not an axis position into the modal group it
belongs to (motion mode, dimensions, units, plane, work offset, frames, transformation,
orientation mode, tool and offset, spindle/gas/other M functions, path and acceleration
modes, feed, R parameters, modal cycle call); a word it does not know is kept, in order, as
"other", so that two programs agree on the state only if they executed the same unknown
words too. `verify` compares each hole's `ModalState.snapshot` in the original and the
rewrite: every hole must fire with exactly the state it had.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from holeseq.nc.frames import IDENTITY, Frame, frame_step
from holeseq.nc.program import AXIS_WORDS, Block, Token

__all__ = [
    "FRAME_WORDS",
    "NEUTRAL",
    "REMAPS_AXES",
    "UNDOABLE",
    "WHAT",
    "Firing",
    "ModalState",
    "firing_spec",
]

# Synchronisation words a hole's own blocks may hold: they change no state.
NEUTRAL = frozenset({"STOPRE", "WAITM", "WAITMC", "WAITE"})

_ADDRESS_WORD = re.compile(r"([MHL])(\d+)?\Z")
_NAME = re.compile(r"[A-Z_][A-Z0-9_]*\Z")

# modal groups of G functions (value -> group)
_G_GROUPS = {
    **dict.fromkeys((0, 1, 2, 3), "motion"),
    **dict.fromkeys((90, 91), "dimensions"),
    **dict.fromkeys((70, 71, 700, 710), "units"),
    **dict.fromkeys((17, 18, 19), "plane"),
    **dict.fromkeys((500, 54, 55, 56, 57, *range(505, 600)), "work offset"),
    **dict.fromkeys((60, 64, 641, 642, 643, 644, 645), "path mode"),
    **dict.fromkeys((601, 602, 603), "exact stop"),
    **dict.fromkeys((40, 41, 42), "radius compensation"),
    **dict.fromkeys((9, 53, 153), "non-modal"),
}
_M_GROUPS = {
    **dict.fromkeys((3, 4, 5, 19, 70), "spindle"),
    **dict.fromkeys((7, 8, 9), "gas/coolant"),
    6: "tool change",
}
_IDENT_GROUPS = {
    **dict.fromkeys(("TRAORI", "TRAFOOF", "TRANSMIT", "TRACYL", "TRAANG", "TRACON"),
                    "transformation"),
    # the four the timing reads: the last one written decides (as the program's mode)
    **dict.fromkeys(("ORIWKS", "ORIMKS", "ORIAXES", "ORIVECT"), "orientation mode"),
    **dict.fromkeys(("ORIEULER", "ORIRPY", "ORIRPY2", "ORIVIRT1", "ORIVIRT2", "ORIPLANE",
                     "ORICONCW"), "orientation interpolation"),
    **dict.fromkeys(("SOFT", "BRISK", "DRIVE"), "acceleration mode"),
    **dict.fromkeys(("FFWON", "FFWOF"), "feed forward"),
    **dict.fromkeys(("RTLION", "RTLIOF"), "rapid interpolation"),
    **dict.fromkeys(("CPRECON", "CPRECOF"), "contour precision"),
    **dict.fromkeys(("COMPON", "COMPOF", "COMPCURV", "COMPCAD"), "compressor"),
    **dict.fromkeys(("CFC", "CFTCP", "CFIN"), "feed reference"),
    **dict.fromkeys(("UPATH", "SPATH"), "path reference"),
    **dict.fromkeys(("DIAMON", "DIAMOF"), "diameter programming"),
    **dict.fromkeys(("TOFFON", "TOFFOF"), "tool offset"),
}  # fmt: skip
# words whose effect is a frame: the whole programmable frame is replaced (TRANS, ROT, ...)
# or added to (ATRANS, AROT, ...); CYCLE800 swivels the working plane
_FRAME_SET = {"TRANS", "ROT", "SCALE", "MIRROR"}
_FRAME_ADD = {"ATRANS", "AROT", "ASCALE", "AMIRROR", "CYCLE800", "PAROT", "PAROTOF", "TOROT",
              "TOROTOF"}  # fmt: skip
FRAME_WORDS = frozenset(_FRAME_SET | _FRAME_ADD)
_CALLS = ("CALL", "PCALL", "EXTCALL")
# changes after which the axes' last programmed values are no longer where they are, or no
# longer mean the same place: the frame, transformation, work offset, units and tool offsets
# re-map the coordinates; a tool change, a subprogram call or a word not understood may move
# the axes (CYCLE800 turns the rotary axes and may retract)
REMAPS_AXES = frozenset(
    {"transformation", "frame", "work offset", "units", "tool", "offset", "tool change",
     "other", "diameter programming", "tool offset"}
)  # fmt: skip
# changes a hole may make and undo among its own blocks (gas on .. fire .. gas off): the
# state after them is again the one the hole started in, so it may move with them
UNDOABLE = frozenset({"gas/coolant", "spindle"})
# what each kind of change is called in `inspect`'s reasons
WHAT = {
    "transformation": "changes the transformation",
    "orientation mode": "changes the orientation mode",
    "orientation interpolation": "changes the orientation mode",
    "frame": "changes the frame",
    "work offset": "changes the work offset",
    "units": "changes the units",
    "plane": "changes the working plane",
    "dimensions": "changes absolute/incremental dimensions",
    "tool": "changes the tool",
    "offset": "changes the tool offset",
    "tool change": "changes the tool",
    "spindle": "switches the spindle/laser source",
    "gas/coolant": "switches the assist gas",
    "path mode": "changes the path mode",
    "exact stop": "changes the exact-stop mode",
    "acceleration mode": "changes the acceleration mode",
    "feed forward": "changes feed forward",
    "feed": "changes the feed",
    "speed": "changes the spindle speed",
    "R parameter": "sets an R parameter",
    "modal call": "starts or ends a modal cycle call (MCALL)",
    "declaration": "declares variables",
    "operator stop": "stops for the operator",
    "program end": "ends the program",
}


@dataclass(frozen=True)
class Firing:
    """The words that fire the laser (see `firing_spec`)."""

    words: tuple[str, ...]
    dwell: bool  # G4 blocks fire
    addresses: frozenset  # (letter, value or None for any value), e.g. ("M", 64.0), ("H", None)
    names: frozenset  # identifiers: cycles, subprograms (NAME, NAME(..), CALL "NAME")

    def address(self, t: Token) -> bool:
        return (t.name, t.value) in self.addresses or (t.name, None) in self.addresses

    def fires(self, t: Token, toks: list[Token], k: int) -> bool:
        """Whether word ``t`` (``toks[k]`` of its block) is a firing word, or one a firing
        block may hold besides them (synchronisation, a firing call's repeat count)."""
        if t.kind == "address":
            if self.address(t):
                return True
            # L100 P3: the repeat count of a firing subprogram call; M64 P1, M66 P0 L3 Q5: the
            # output, input, wait mode and timeout of a firing M word (ISO, LinuxCNC)
            if t.name not in ("P", "Q", "L", "E"):
                return False
            j = k - 1
            while j >= 0 and toks[j].kind == "address" and toks[j].name in ("P", "Q", "E", "L"):
                if toks[j].name == "L" and self.address(toks[j]):
                    break  # a firing subprogram call: its P
                j -= 1
            if j < 0 or toks[j].kind != "address" or not self.address(toks[j]):
                return False
            return toks[j].name == "M" or (toks[j].name == "L" and t.name == "P")
        if t.kind == "ident":
            if t.name in NEUTRAL or t.name in self.names:
                return True
            if t.name in _CALLS and k + 1 < len(toks) and toks[k + 1].kind == "string":
                return toks[k + 1].text.strip('"').upper() in self.names  # CALL "PULSE"
            return False
        if t.kind == "string":
            return k > 0 and toks[k - 1].name in _CALLS and self.fires(toks[k - 1], toks, k - 1)
        return False


def firing_spec(words) -> Firing:
    """A `Firing` from words such as ``["G4", "M64", "M65", "H", "CYCLE82", "L100"]``: ``G4``
    (dwell blocks), ``M``/``H``/``L`` with a number (``H`` alone: every H function), or the name
    of a cycle or subprogram. `ValueError` names a word that is none of these."""
    dwell, addresses, names = False, set(), set()
    clean = []
    for w in words:
        u = str(w).strip().upper()
        if not u:
            raise ValueError("empty firing word")
        clean.append(u)
        if u in ("G4", "G04"):
            dwell = True
        elif m := _ADDRESS_WORD.match(u):
            addresses.add((m.group(1), None if m.group(2) is None else float(m.group(2))))
        elif _NAME.match(u):
            names.add(u)
        else:
            raise ValueError(
                f"firing word {w!r} is not G4, an M/H/L function or a cycle/subprogram name"
            )
    return Firing(tuple(clean), dwell, frozenset(addresses), frozenset(names))


class ModalState:
    """The modal state after the blocks given to `apply`, in groups (see the module text)."""

    def __init__(self) -> None:
        self.groups: dict[str, object] = {"motion": 0.0, "dimensions": 90.0}
        self.frames: list[str] = []  # the frame words in effect, as written
        self.frame: Frame = IDENTITY  # and what they do, as numbers
        self.other: list[str] = []
        self.m_other: dict[float, int] = {}
        self.r: dict[str, float | None] = {}

    # -- reading -----------------------------------------------------------------------
    def get(self, group: str, default=None):
        return self.groups.get(group, default)

    def snapshot(self) -> tuple:
        """Everything a hole's firing may depend on, hashable; the motion mode aside (a hole's
        own block is written with G0)."""
        g = tuple(sorted((k, str(v)) for k, v in self.groups.items() if k != "motion"))
        return (g, tuple(self.frames), tuple(self.other), tuple(sorted(self.m_other.items())),
                tuple(sorted((k, str(v)) for k, v in self.r.items())))  # fmt: skip

    @staticmethod
    def frames_of(snapshot: tuple) -> tuple[str, ...]:
        """The frame words (TRANS/ROT/.. and CYCLE800) in effect in a `snapshot`, as written."""
        return snapshot[1] if snapshot else ()

    # -- interpreting ------------------------------------------------------------------
    def apply(self, blk: Block, firing: Firing) -> list[str]:
        """Interpret ``blk``'s words; returns the groups it changed (for `inspect`'s reasons).
        Firing words, neutral synchronisation words and axis words change nothing here."""
        changed: list[str] = []
        toks = blk.tokens
        is_dwell = any(t.kind == "address" and t.name == "G" and t.value == 4 for t in toks)
        for k, t in enumerate(toks):
            group = self._word(t, toks, k, firing, is_dwell)
            if group:
                changed.append(group)
            if group == "frame":  # the rest of the block is the frame's own words
                break
        return changed

    def _set(self, group: str, value) -> str:
        self.groups[group] = value
        return group

    def _word(self, t: Token, toks, k: int, firing: Firing, is_dwell: bool):
        if firing.fires(t, toks, k):
            return None
        if t.kind == "address":
            name, v = t.name, t.value
            if name in ("N", ":") or name in AXIS_WORDS:
                return None
            if name == "G":
                grp = _G_GROUPS.get(int(v) if float(v).is_integer() else -1)
                if v == 4:
                    return None
                if grp == "non-modal":
                    return None
                if grp is None:
                    self.other.append(t.text.upper())
                    return "other"
                return self._set(grp, v)
            if is_dwell and name in ("F", "S", "P"):
                return None  # the dwell's own time
            if name == "L" or (name == "P" and any(u.name == "L" for u in toks[:k])):
                self.other.append(t.text.upper())
                return "other"
            if name == "M":
                if v in (0.0, 1.0):
                    return "operator stop"
                if v in (2.0, 17.0, 30.0):
                    return "program end"
                grp = _M_GROUPS.get(int(v) if float(v).is_integer() else -1)
                if grp == "tool change":
                    self.groups["tool change"] = self.groups.get("tool")
                    return grp
                if grp:
                    return self._set(grp, v)
                self.m_other[v] = self.m_other.get(v, 0) + 1
                return "other"
            if name == "T":
                return self._set("tool", v)
            if name == "D":
                return self._set("offset", v)
            if name == "F":
                return self._set("feed", v)
            if name == "S":
                return self._set("speed", v)
            self.other.append(t.text.upper())
            return "other"
        if t.kind == "assign":
            if t.name in AXIS_WORDS:
                return None
            if is_dwell and t.name == "F":
                return None
            if t.name == "T":
                return self._set("tool", t.arg)
            if t.name == "F":
                return self._set("feed", t.arg)
            if re.fullmatch(r"R\d+", t.name):
                self.r[t.name] = t.value
                return "R parameter"
            self.other.append(t.text.upper())
            return "other"
        if t.kind == "ident":
            name = t.name
            if name in ("DEF", "PROC"):
                return "declaration"
            if name == "MCALL":
                nxt = toks[k + 1] if k + 1 < len(toks) else None
                return self._set("modal call", nxt.text.upper() if nxt is not None else "")
            if k > 0 and toks[k - 1].kind == "ident" and toks[k - 1].name == "MCALL":
                return None  # the cycle a MCALL makes modal: recorded with it
            if name in _IDENT_GROUPS:
                return self._set(_IDENT_GROUPS[name], name)
            if name in FRAME_WORDS:
                plane = float(self.groups.get("plane", 17.0))
                self.frame = frame_step(self.frame, name, t, toks[k + 1 :], plane)
            if name in _FRAME_SET:  # replaces the programmable frame; alone, it resets it
                rest = " ".join(u.text.upper() for u in toks[k:])
                self.frames = [rest] if (t.arg or len(toks) > k + 1) else []
                return "frame"
            if name in _FRAME_ADD:
                self.frames.append(" ".join(u.text.upper() for u in toks[k:]))
                return "frame"
            self.other.append(t.text.upper())
            return "other"
        if t.kind == "string":
            self.other.append(t.text.upper())
            return "other"
        return None
