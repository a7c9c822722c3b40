"""ISO programs: Fanuc-style G-code (dialect ``iso``) and LinuxCNC's RS274NGC (``linuxcnc``),
read as the control runs them, on the job model of the Sinumerik dialect (the same modal
state, holes, groups, writer and verify; `holeseq.nc.sinumerik.Syntax`).

The two differ in how a program says tool-centre-point control: on a Fanuc-style control by
``G43.4`` / ``G43.5`` (below); LinuxCNC 2.9 has neither: its 5-axis kinematics
(xyzbc-trt-kins, xyzac-trt-kins, 5axiskins) work in world coordinates from the start, so a
LinuxCNC program's coordinates are always the tool tip and the rotary joints
(`LinuxCNCState`), and ``G43.4``, ``G43.5`` and ``I J K`` vectors are refused there.

Read: ``( )`` and ``;`` comments, ``%`` framing, an ``O`` program number on the first block,
block skip ``/``, ``N`` numbers, ``G0``/``G00`` with ``X Y Z`` and the machine's rotary words
or, under tool-centre-point control, the tool vector ``I J K``; ``G90``/``G91`` (incremental
hole coordinates refused), ``G20``/``G21`` (inch holes refused), ``G17``-``G19``, work offsets
``G54``-``G59.3``, tool length ``G43 H``, tool-centre-point control ``G43.4`` (rotary words:
the tool tip straight, the axes linear) and ``G43.5`` (``I J K`` vectors: the great circle),
``G49``; dwells ``G4 P`` (seconds) or ``G4 X``; the firing M words (`DEFAULT_FIRING`: LinuxCNC's
digital outputs ``M62``-``M65`` with their ``P``, or the machine file's ``[nc] firing``);
canned drilling cycles ``G81``-``G89`` with ``R Z P Q F`` and ``G80``, ``G98``/``G99``: the
block that starts a cycle drills where it stands and stays where it is; every position after
it, up to ``G80`` or a motion word, is a hole. ``#`` parameters set to a number are constants
(``X#1``); ``M2``/``M30`` end.

A block whose G word moves the axes by itself (``G28``, ``G30``, ``G53``, ``G92``, ``G10``) is a
state change, never a hole. Refused (file, line and reason): ``o``-word subprograms, loops and
conditions (but ``o<name> call`` of a firing subprogram listed in ``[nc] firing``), a
computed ``#`` parameter or ``[ ]`` expression in a hole's coordinates, an ``O`` number after
the first block, unknown words.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from holeseq.errors import NCError
from holeseq.files import read_input
from holeseq.nc.modal import ModalState
from holeseq.nc.program import ANGLE_AXES, Block, Program, Token
from holeseq.nc.sinumerik import (
    MAX_COORDINATE,
    Syntax,
    _Lexer,
    format_program,
)
from holeseq.nc.sinumerik import parse as _parse

__all__ = [
    "DEFAULT_FIRING",
    "EXTENSIONS",
    "LINUXCNC",
    "LINUXCNC_EXTENSIONS",
    "SYNTAX",
    "format_program",
    "parse",
    "parse_linuxcnc",
    "read",
    "read_linuxcnc",
    "sniff",
]

EXTENSIONS = (".tap", ".iso", ".gcode", ".g")
LINUXCNC_EXTENSIONS = (".ngc",)
# LinuxCNC's synchronized and immediate digital outputs (the usual laser gate) and dwells
DEFAULT_FIRING = ("G4", "M62", "M63", "M64", "M65")
CYCLES = frozenset(f"G{k}" for k in range(81, 90))
# G words that move or re-map the axes in their own block: such a block is never a hole
MOVES_BY_ITSELF = frozenset({28.0, 28.1, 30.0, 30.1, 53.0, 92.0, 92.1, 92.2, 92.3, 10.0})
ISO_ADDRESSES = set("NGMXYZABCIJKFSTHDPQRLEUVW")
_NUM = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)")
_PARAM = re.compile(r"#(\d+|<[A-Za-z_][A-Za-z0-9_]*>)")
_O_WORD = re.compile(r"O(?:\d+|<[^>]*>)\s*(\w+)?", re.IGNORECASE)

_G_GROUPS = {
    **dict.fromkeys((0.0, 1.0, 2.0, 3.0), "motion"),
    **dict.fromkeys((90.0, 91.0), "dimensions"),
    **dict.fromkeys((90.1, 91.1), "arc dimensions"),
    **dict.fromkeys((20.0, 21.0), "units"),
    **dict.fromkeys((17.0, 18.0, 19.0, 17.1, 18.1, 19.1), "plane"),
    **dict.fromkeys((54.0, 55.0, 56.0, 57.0, 58.0, 59.0, 59.1, 59.2, 59.3), "work offset"),
    **dict.fromkeys((61.0, 61.1, 64.0), "path mode"),
    **dict.fromkeys((40.0, 41.0, 42.0, 41.1, 42.1), "radius compensation"),
    **dict.fromkeys((93.0, 94.0, 95.0), "feed mode"),
    **dict.fromkeys((98.0, 99.0), "retract plane"),
    **dict.fromkeys((43.0, 43.1, 43.2, 44.0), "offset"),
    **dict.fromkeys((43.4, 43.5, 49.0), "transformation"),
    **dict.fromkeys((4.0, 9.0), "non-modal"),
}


class IsoState(ModalState):
    """The modal state as an ISO control sets it: the same groups (so that the job model,
    the timing and verify read them alike), ISO's G words, ``H`` as a tool length register,
    tool-centre-point control as the transformation (``G43.4``: rotary words, axis-linear;
    ``G43.5``: vectors, great circle), canned cycles as the modal call."""

    def _word(self, t: Token, toks, k: int, firing, is_dwell: bool):
        if firing.fires(t, toks, k):
            return None
        if t.kind == "address" and t.name == "G":
            v = round(float(t.value), 3)
            if v in MOVES_BY_ITSELF:
                self.other.append(t.text.upper())
                return "other"
            if v == 80.0:
                return self._set("modal call", "")
            if 81.0 <= v <= 89.0 and v.is_integer():
                cycle = " ".join(u.text.upper() for u in toks if u.name not in "XYZABCN")
                self._set("motion", 0.0)  # between its holes the axes move at rapid
                return self._set("modal call", f"G{int(v)} {cycle}")
            grp = _G_GROUPS.get(v)
            if grp == "non-modal":
                return None
            if grp is None:
                self.other.append(t.text.upper())
                return "other"
            if grp == "motion" and self.groups.get("modal call"):
                self.groups["modal call"] = ""  # a motion word ends a canned cycle
            if grp == "transformation":
                self._set("orientation mode", {43.4: "ORIAXES", 43.5: "ORIVECT"}.get(v, "ORIAXES"))
                return self._set("transformation", "TRAORI" if v != 49.0 else "TRAFOOF")
            return self._set(grp, v)
        if t.kind == "address" and t.name == "H":
            return self._set("offset", t.value)
        if t.kind == "address" and t.name in ("R", "P", "Q") and self.groups.get("modal call"):
            if any(u.kind == "address" and u.name == "G" and 81 <= u.value <= 89 for u in toks):
                return None  # the cycle's own words, recorded with it
        if t.kind == "ident" and t.name.startswith("#"):
            self.r[t.name] = t.value
            return "R parameter"
        return super()._word(t, toks, k, firing, is_dwell)


class LinuxCNCState(IsoState):
    """LinuxCNC 2.9's modal state: its 5-axis kinematics (xyzbc-trt, xyzac-trt, 5axiskins)
    run in world coordinates, the tool tip and the rotary joints, from the start: a program's
    coordinates are tool-centre-point ones, its G0 straight in them (axis-linear). G49 only
    cancels the tool length offset."""

    def __init__(self) -> None:
        super().__init__()
        self.groups["transformation"] = "TRAORI"
        self.groups["orientation mode"] = "ORIAXES"

    def _word(self, t: Token, toks, k: int, firing, is_dwell: bool):
        if t.kind == "address" and t.name == "G" and round(float(t.value), 3) == 49.0:
            return self._set("offset", 49.0)
        return super()._word(t, toks, k, firing, is_dwell)


class IsoLexer(_Lexer):
    """Blocks and tokens of ISO G-code (see the module docstring)."""

    expression_word = "expression or computed # parameter"
    vector_needs = "tool vector I J K needs G43.5 (tool-centre-point control)"
    linuxcnc = False

    def __init__(self, path: str, firing, rotary=ANGLE_AXES) -> None:
        super().__init__(path, firing, rotary)
        self.params: dict[str, float | None] = {}
        self.first_code = True

    def block(self, lineno: int, raw: str) -> Block:
        code, comment = _comments(raw, lambda msg: self.err(lineno, msg))
        stripped = code.lstrip(" \t")
        prefix = code[: len(code) - len(stripped)]
        if stripped.startswith("/"):
            prefix += "/"
            stripped = stripped[1:]
        offset = len(prefix)
        upper = stripped.upper().rstrip()
        blk = Block(line=lineno, text=raw, kind="empty", comment=comment, prefix=prefix)
        if not upper.strip() or upper.strip() == "%":
            return blk  # blank, comment only, the % framing
        if upper.startswith("O"):
            return self._o_word(blk, lineno, upper)
        self.first_code = False
        if upper.startswith("#"):
            return self._parameter(blk, lineno, stripped)
        tokens: list[Token] = []
        i, n = 0, len(upper)
        while i < n:
            ch = upper[i]
            if ch in " \t":
                i += 1
                continue
            if not ch.isalpha():
                raise self.err(lineno, f"unexpected character {stripped[i]!r} in {raw.strip()!r}")
            letter = ch
            j = i + 1
            while j < n and upper[j] in " \t":
                j += 1
            if j < n and upper[j] == "#":
                m = _PARAM.match(upper, j)
                if not m:
                    raise self.err(lineno, f"malformed parameter in {stripped[i:].strip()!r}")
                name = "#" + m.group(1)
                value = self.params.get(name)
                text = stripped[i : m.end()]
                tokens.append(self._iso_address(lineno, letter, text, value, name))
                i = m.end()
                continue
            if j < n and upper[j] == "[":
                depth, k = 0, j
                while k < n:
                    depth += upper[k] == "["
                    depth -= upper[k] == "]"
                    k += 1
                    if depth == 0:
                        break
                if depth:
                    raise self.err(lineno, f"unbalanced [ in {stripped[i:].strip()!r}")
                tokens.append(self._iso_address(lineno, letter, stripped[i:k], None, "expression"))
                i = k
                continue
            m = _NUM.match(upper, j)
            if not m:
                raise self.err(lineno, f"address {letter} has no value in {raw.strip()!r}")
            value = float(m.group(0))
            tokens.append(self._iso_address(lineno, letter, stripped[i : m.end()], value, None))
            i = m.end()
        if any(t.name == "G" and t.value == 4.0 for t in tokens):
            # G4 X1.5 (Fanuc): X is the dwell's time, not an axis
            tokens = [Token(t.kind, "P", t.text, t.value) if t.name == "X" else t for t in tokens]
        if self.linuxcnc:
            tcp = next(
                (t for t in tokens if t.name == "G" and round(t.value, 3) in (43.4, 43.5)), None
            )
            if tcp is not None:
                raise self.err(lineno, f"{tcp.text}: LinuxCNC 2.9 has no G43.4/G43.5; its "
                               "tool-centre-point control is the kinematics (xyzbc-trt-kins, "
                               "...): write the program without it, or read it as ISO "
                               "(--dialect iso)")  # fmt: skip
        vec = [t for t in tokens if t.name in "IJK"]
        arc = any(t.name == "G" and t.value in (2.0, 3.0) for t in tokens)
        if vec and not arc and self.linuxcnc:
            words = " ".join(t.text for t in vec)
            raise self.err(lineno, f"{words!r}: LinuxCNC programs give the rotary axes, not a "
                           "tool vector (I J K are arc centres)")  # fmt: skip
        if vec and not arc:
            # I J K outside an arc: the tool vector (G43.5), all three together
            if sorted(t.name for t in vec) != ["I", "J", "K"]:
                raise self.err(lineno, f"tool vector {' '.join(t.text for t in vec)!r}: write "
                               "I, J and K together")  # fmt: skip
            tokens = [_as_vector(t) if t.name in "IJK" else t for t in tokens]
        blk.tokens = tokens
        if tokens and tokens[0].name == "N":
            t0 = tokens[0]
            start = offset + upper.index(t0.text.upper())
            blk.number = int(t0.value)
            blk.number_span = (start, start + len(t0.text))
        self._classify(blk)
        if blk.kind == "motion" and any(
            t.name == "G" and round(t.value, 3) in MOVES_BY_ITSELF for t in tokens
        ):
            blk.kind = "state"  # G28/G30/G53/G92/G10: not a positioning of the job's axes
        if any(t.name == "G" and 81 <= t.value <= 89 for t in tokens):
            blk.kind = "state"  # a cycle's first block drills where it stands and stays put
        return blk

    def _iso_address(self, lineno: int, letter: str, text: str, value, source) -> Token:
        if letter not in ISO_ADDRESSES:
            raise self.err(lineno, f"unknown address word {text!r}")
        if letter in self.unknown_axes:
            raise self.err(lineno, f"axis word {text!r}: axis {letter} is not a machine axis"
                           + self._axes_hint())  # fmt: skip
        if value is not None and not math.isfinite(value):
            raise self.err(lineno, f"{letter} value {text[1:]!r} is not finite")
        if value is not None and letter in "XYZABC" and abs(value) > MAX_COORDINATE:
            raise self.err(lineno, f"{letter} value {text[1:]!r} is beyond any travel")
        if value is None and letter in "GMN":
            raise self.err(lineno, f"{text!r}: a computed {letter} word is not supported")
        if value is None and letter in "XYZABCIJK":
            # an expression or a parameter not set to a number: the control computes it
            return Token("assign", letter, text, None, arg=text[1:])
        if value is None:
            return Token("address", letter, text, math.nan)
        return Token("address", letter, text, value)

    def _parameter(self, blk: Block, lineno: int, stripped: str) -> Block:
        """``#1 = 5.0`` or ``#<depth> = 2``: a constant when the value is a number; anything
        computed is unknown (refused where a hole's coordinate uses it)."""
        m = re.fullmatch(r"\s*(#(?:\d+|<[A-Za-z_][A-Za-z0-9_]*>))\s*=\s*(.*?)\s*", stripped)
        if not m:
            raise self.err(lineno, f"malformed parameter assignment {stripped.strip()!r}")
        name = m.group(1).upper()
        num = _NUM.fullmatch(m.group(2))
        value = float(num.group(0)) if num else None
        self.params[name] = value
        blk.kind = "state"
        blk.tokens = [Token("ident", name, stripped.strip(), value=value)]
        return blk

    def _o_word(self, blk: Block, lineno: int, upper: str) -> Block:
        m = _O_WORD.match(upper)
        keyword = (m.group(1) or "").lower() if m else ""
        if m and not keyword and re.fullmatch(r"O\d+", upper.strip()) and self.first_code:
            self.first_code = False
            return blk  # the program number
        if keyword == "call":
            name = upper.strip().split(">")[0].split("<")[-1].upper() if "<" in upper else ""
            if name and name in self.firing.names:
                blk.kind = "firing"
                blk.tokens = [Token("ident", name, upper.strip())]
                blk.dwell_known = False
                return blk
            raise self.err(
                lineno,
                f"subprogram call {upper.strip()!r}: list its name in [nc] firing if it fires "
                "the laser; other calls are not supported",
            )
        what = keyword or "program number after the first block"
        raise self.err(lineno, f"o-word {upper.strip()!r} ({what}): subprograms, loops and "
                       "conditions are not supported")  # fmt: skip


def _as_vector(t: Token) -> Token:
    """An ``I J K`` word as the job model's tool vector component (``A3 B3 C3``), its text
    kept."""
    name = {"I": "A3", "J": "B3", "K": "C3"}[t.name]
    return Token(t.kind, name, t.text, t.value, arg=t.arg, mode=t.mode)


def _comments(raw: str, err) -> tuple[str, str]:
    """The code with its ``( )`` comments blanked, and the comments (``;`` to the end of the
    line too), as written."""
    out, parts = [], []
    i, n = 0, len(raw)
    while i < n:
        ch = raw[i]
        if ch == "(":
            j = raw.find(")", i + 1)
            if j < 0:
                raise err(f"unterminated comment {raw[i:].strip()!r}")
            parts.append(raw[i : j + 1])
            out.append(" " * (j + 1 - i))
            i = j + 1
            continue
        if ch == ";":
            parts.append(raw[i:])
            break
        out.append(ch)
        i += 1
    code = "".join(out)
    comment = (" " + " ".join(parts)) if parts else ""
    return code.rstrip(), comment


def _dwell(blk: Block, state) -> None:
    """The dwell of a ``G4`` block [s]: ``P`` or ``X`` seconds (LinuxCNC; Fanuc's X)."""
    for t in blk.tokens:
        if t.kind == "address" and t.name in ("P", "X") and math.isfinite(t.value):
            blk.dwell_s, blk.dwell_known = float(t.value), True
            return
    blk.dwell_known = False


class LinuxCNCLexer(IsoLexer):
    linuxcnc = True


SYNTAX = Syntax("iso", IsoLexer, IsoState, _dwell, DEFAULT_FIRING, CYCLES)
LINUXCNC = Syntax("linuxcnc", LinuxCNCLexer, LinuxCNCState, _dwell, DEFAULT_FIRING, CYCLES)


def parse(text: str, path: str | Path = "<string>", firing=None, rotary=ANGLE_AXES) -> Program:
    """Parse an ISO program (Fanuc-style: TCP by G43.4/G43.5) from its text (see the
    module)."""
    prog = _checked(_parse(text, path, firing, rotary, syntax=SYNTAX), path)
    ms = [b for b in prog.blocks if b.dwell_known and b.dwell_s >= 100.0
          and any(t.name == "P" and float(t.value).is_integer() for t in b.tokens)]  # fmt: skip
    if ms:
        prog.warnings.append(
            f"line {ms[0].line}: G4 P{ms[0].dwell_s:g} read as seconds; a Fanuc control "
            f"reads an integer P as milliseconds ({len(ms)} such dwell(s))"
        )
    return prog


def parse_linuxcnc(
    text: str, path: str | Path = "<string>", firing=None, rotary=ANGLE_AXES
) -> Program:
    """Parse a LinuxCNC RS274NGC program: ISO words, world (tool-centre-point) coordinates
    from the start (`LinuxCNCState`), no G43.4/G43.5 or I J K tool vectors."""
    return _checked(_parse(text, path, firing, rotary, syntax=LINUXCNC), path)


def _checked(prog: Program, path) -> Program:
    for h in prog.holes:
        if h.modal_cycle:
            # in a canned cycle Z (and R, P, Q) are the cycle's own: a position that writes
            # them changes the cycle, and one that leaves X or Y to the block before it would
            # take them from the cycle's first block, which the job model does not track
            b = prog.blocks[h.motion]
            own = {t.name for t in b.tokens if t.name not in ("N", "G")}
            if own != {"X", "Y"}:
                raise NCError(
                    f"a position in a canned cycle writes {' '.join(sorted(own)) or 'nothing'}:"
                    " write X and Y alone in each (the depth and planes in the cycle's block)",
                    path=path,
                    line=b.line,
                )
        groups = dict(h.state[0]) if h.state else {}
        if groups.get("units") == "20.0":
            line = prog.blocks[h.motion].line
            raise NCError("hole under G20 (inch): holeseq works in mm (G21)", path=path, line=line)
    return prog


def read(path: str | Path, firing=None, rotary=ANGLE_AXES) -> Program:
    """Read an ISO program file (see `parse`)."""
    return _read(path, firing, rotary, parse)


def read_linuxcnc(path: str | Path, firing=None, rotary=ANGLE_AXES) -> Program:
    """Read a LinuxCNC program file (see `parse_linuxcnc`)."""
    return _read(path, firing, rotary, parse_linuxcnc)


def _read(path, firing, rotary, parser) -> Program:
    p = Path(path)
    data = read_input(p, error=NCError)
    if b"\x00" in data:
        raise NCError("not a text file (NUL byte)", path=p)
    try:
        text, enc = data.decode("utf-8"), "utf-8"
    except UnicodeDecodeError:
        text, enc = data.decode("latin-1"), "latin-1"
    prog = parser(text, p, firing, rotary)
    prog.encoding = enc
    return prog


def sniff(text: str) -> bool:
    """Whether a program of an ambiguous extension (``.nc``) reads as ISO: ``%`` framing, an
    ``O`` number, ``( )`` comments or ``#`` parameters, and no Sinumerik words."""
    head = [ln.strip().upper() for ln in text.splitlines()[:200] if ln.strip()]
    if not head:
        return False
    if any(w in ln for ln in head for w in ("TRAORI", "TRAFOOF", "MCALL", "CYCLE8", "%_N_")):
        return False
    iso = head[0] == "%" or bool(re.match(r"O\d+", head[0]))
    iso |= any(ln.startswith("(") or ln.startswith("#") or "G43.4" in ln for ln in head)
    return iso
