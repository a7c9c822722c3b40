"""Sinumerik 840D NC programs: the subset that 5-axis percussion drilling programs use, read
as the control runs it.

Read: punch-tape headers (``%_N_..``), ``N`` numbers, ``;`` comments, block skip ``/``,
``G0``/``G00`` (and G1/G2/G3 as non-hole motion) with ``X Y Z B C`` (also ``X=``, ``C=DC(..)``,
``AC``, ``ACP``, ``ACN``) or the tool vector ``A3= B3= C3=``; modal axis words; every other word
as a change of the control's modal state (`ModalState`): transformation (``TRAORI``/
``TRAFOOF``, several sections in one file), orientation mode, units, plane, work offset,
frames (``TRANS ROT SCALE MIRROR`` and their A-forms, ``CYCLE800``), tool and offset (``T D
M6``), spindle/laser/gas M functions, path and acceleration modes, feed, R parameters, ``DEF``
declarations, subprogram calls, ``MCALL`` regions.

A *firing block* holds nothing but firing words (`DEFAULT_FIRING`, or the machine file's ``[nc]
firing``): ``G4`` dwells, ``M64``/``M65``, ``H`` functions, ``CYCLE81``–``CYCLE89``. A *hole* is
a positioning block (``G0`` and axis words only) followed by firing blocks, or any positioning
block inside an ``MCALL CYCLE8x(..)`` region. Every other block stays where it is and splits the
holes into stretches that are re-ordered separately (`Separator.reason` says why). Only LF (or
CR LF) ends a block.

Axes that no hole of a group writes stay where the machine is (never added to a block); a
hole that writes an axis the holes before it kept where a state change left it starts a new
group. Frames (TRANS, ROT, ATRANS, AROT, CYCLE800 axis by axis) place the holes
(`holeseq.nc.frames`); under a CYCLE800 swivel, holes without rotary words point the tool
along the swivelled Z.

Refused (file, line and reason): control flow, labels, R-parameter expressions in a hole's
coordinates, incremental hole coordinates, holes without rotary words under a frame holeseq
does not compute (SCALE, MIRROR, PAROT, CYCLE800 in its other modes), rotary words under a
swivel without TRAORI, malformed numbers, unknown address words, NaN/inf, a program with no
holes.
"""

from __future__ import annotations

import itertools
import math
import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from holeseq.errors import NCError
from holeseq.files import read_input
from holeseq.nc.modal import (
    FRAME_WORDS,
    NEUTRAL,
    REMAPS_AXES,
    UNDOABLE,
    WHAT,
    Firing,
    ModalState,
    firing_spec,
)
from holeseq.nc.program import (
    ANGLE_AXES,
    AXIS_WORDS,
    LINEAR_AXES,
    ROTARY_ADDRESSES,
    VECTOR_AXES,
    Block,
    Hole,
    Program,
    Separator,
    Token,
    angle_text,
    check_order,
)

__all__ = ["DEFAULT_FIRING", "format_program", "parse", "read", "rotary_word"]

EXTENSIONS = (".mpf", ".spf", ".nc", ".txt", ".arc", ".cnc")

_NUM = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:EX[+-]?\d+)?\Z")
_IDENT = re.compile(r"[A-Z_$][A-Z0-9_$]*")
_LABEL = re.compile(r"\s*[A-Z_][A-Z0-9_]*:(?!=)")
_MODE_CALL = re.compile(r"(DC|AC|ACP|ACN|IC)\((.*)\)\Z")
_DECL = re.compile(r"(N\d+\s+)?(DEF|PROC)\b")

KNOWN_ADDRESSES = set("NGMHTDFSXYZABCIJKLP")
UNKNOWN_AXES = set("UVW")
CONTROL_FLOW = {
    "GOTO", "GOTOF", "GOTOB", "GOTOC", "GOTOS", "IF", "ELSE", "ENDIF", "WHILE", "ENDWHILE",
    "FOR", "ENDFOR", "LOOP", "ENDLOOP", "REPEAT", "REPEATB", "UNTIL", "CASE", "DEFAULT",
}  # fmt: skip
# What fires the laser when the machine file does not say (`[nc] firing` replaces it): dwells,
# the digital outputs that usually gate the laser, H functions, the drilling cycles.
DEFAULT_FIRING = ("G4", "M64", "M65", "H", *(f"CYCLE{k}" for k in range(81, 90)))
_NAN_INF = {"NAN", "INF", "INFINITY"}
TERMINATORS_M = {30, 2, 17}


# --------------------------------------------------------------------------------------
# Lexing
# --------------------------------------------------------------------------------------
def _split_comment(text: str) -> tuple[str, str]:
    in_str = False
    for i, ch in enumerate(text):
        if ch == '"':
            in_str = not in_str
        elif ch == ";" and not in_str:
            j = i
            while j > 0 and text[j - 1] in " \t":
                j -= 1
            return text[:j], text[j:]
    return text, ""


def _scan_value(code: str, i: int) -> int:
    """End of an assignment's value starting at ``i``: up to whitespace at depth 0."""
    depth = 0
    in_str = False
    n = len(code)
    while i < n:
        ch = code[i]
        if in_str:
            in_str = ch != '"'
        elif ch == '"':
            in_str = True
        elif ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        elif ch in " \t" and depth <= 0:
            break
        i += 1
    return i


def _scan_parens(code: str, i: int) -> int:
    """``code[i] == '('``; index after its matching ``)``."""
    depth = 0
    in_str = False
    while i < len(code):
        ch = code[i]
        if in_str:
            in_str = ch != '"'
        elif ch == '"':
            in_str = True
        elif ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
            if depth == 0:
                return i + 1
        i += 1
    return -1


# |coordinate| above this [mm, deg] is no machine's travel (1 km; 2778 turns): a typo, and
# beyond float precision for the timing of a millimetre's move
MAX_COORDINATE = 1e6
CLIP = 80  # characters of a bad line quoted in an error


def _clip(text: str) -> str:
    """At most `CLIP` characters of ``text`` for an error message."""
    return text if len(text) <= CLIP else text[: CLIP - 3] + "..."


def _number(text: str) -> float | None:
    """A Sinumerik number (with optional ``EX`` exponent), or None if not a plain number."""
    t = text.strip().upper()
    if not _NUM.match(t):
        return None
    return float(t.replace("EX", "E"))


class _Lexer:
    expression_word = "R-parameter expression"  # what a computed coordinate is called
    vector_needs = "tool vector A3/B3/C3 needs TRAORI"

    def __init__(self, path: str, firing: Firing, rotary: tuple[str, str] = ANGLE_AXES) -> None:
        self.path = path
        self.firing = firing
        self.rotary = tuple(rotary)
        # A, B, C words the machine does not have are errors, as are U V W
        self.unknown_axes = (UNKNOWN_AXES | set(ROTARY_ADDRESSES)) - set(self.rotary)

    def err(self, line: int, msg: str) -> NCError:
        return NCError(msg, path=self.path, line=line)

    def _axes_hint(self) -> str:
        return f" (the machine's axes are X Y Z {' '.join(self.rotary)}; see the machine file)"

    def block(self, lineno: int, raw: str) -> Block:
        text = raw
        code, comment = _split_comment(text)
        stripped = code.lstrip(" \t")
        prefix = code[: len(code) - len(stripped)]
        if stripped.startswith("/"):
            prefix += "/"
            stripped = stripped[1:]
        offset = len(prefix)
        upper = stripped.upper()
        blk = Block(line=lineno, text=text, kind="empty", comment=comment, prefix=prefix)
        if not upper.strip() or (not prefix and upper.startswith("%")):
            return blk  # blank, comment only, or a punch-tape header (%_N_PART_MPF)
        decl = _DECL.match(upper)
        if decl:  # N5 DEF REAL A, B: a declaration, kept as a state change
            blk.kind = "state"
            if decl.group(1):
                num = decl.group(1).strip()
                blk.tokens = [Token("address", "N", stripped[: len(num)], float(num[1:]))]
                blk.number = int(num[1:])
                blk.number_span = (offset, offset + len(num))
            blk.tokens.append(Token("ident", decl.group(2), stripped[decl.start(2) :].strip()))
            return blk
        if _LABEL.match(upper):
            label = upper.strip().split(":")[0]
            raise self.err(lineno, f"label {label!r}: control flow is not supported")
        tokens: list[Token] = []
        i, n = 0, len(upper)
        while i < n:
            ch = upper[i]
            if ch in " \t":
                i += 1
                continue
            if ch == '"':
                j = upper.find('"', i + 1)
                if j < 0:
                    raise self.err(lineno, f"unterminated string {_clip(stripped[i:])!r}")
                tokens.append(Token("string", "", stripped[i : j + 1]))
                i = j + 1
                continue
            if ch == ":" and i + 1 < n and upper[i + 1].isdigit():  # main block number :10
                j = i + 1
                while j < n and upper[j].isdigit():
                    j += 1
                tokens.append(Token("address", ":", stripped[i:j], float(upper[i + 1 : j])))
                i = j
                continue
            m = _IDENT.match(upper, i)
            if not m:
                raise self.err(
                    lineno, f"unexpected character {stripped[i]!r} in {_clip(text.strip())!r}"
                )
            name = m.group(0)
            j = m.end()
            # assignment NAME=value (also NAME[..]=value)
            k = j
            if k < n and upper[k] == "[":
                kk = upper.find("]", k)
                if kk > 0:
                    k = kk + 1
            while k < n and upper[k] in " \t":
                k += 1
            if k < n and upper[k] == "=" and not (k + 1 < n and upper[k + 1] == "="):
                vstart = k + 1
                while vstart < n and upper[vstart] in " \t":
                    vstart += 1
                vend = _scan_value(upper, vstart)
                arg = stripped[vstart:vend]
                if not arg:
                    raise self.err(lineno, f"{name}= has no value")
                tokens.append(self._assign(lineno, name, stripped[i:vend], arg))
                i = vend
                continue
            # address word: one letter followed by a number (G0X10 needs no spaces)
            letter = name[0]
            if i + 1 < n and (upper[i + 1].isdigit() or upper[i + 1] in "+-."):
                k = i + 1
                while k < n and (upper[k].isdigit() or upper[k] in "+-."):
                    k += 1
                if upper.startswith("EX", k):
                    k += 2
                    while k < n and (upper[k].isdigit() or upper[k] in "+-"):
                        k += 1
                numtext = upper[i + 1 : k]
                value = _number(numtext)
                if value is None:
                    raise self.err(
                        lineno, f"malformed number {stripped[i + 1 : k]!r} for address {letter}"
                    )
                tokens.append(self._address(lineno, letter, stripped[i:k], value))
                i = k
                continue
            # identifier, maybe with (args)
            if j < n and upper[j] == "(":
                end = _scan_parens(upper, j)
                if end < 0:
                    raise self.err(lineno, f"unbalanced parenthesis in {_clip(stripped[i:])!r}")
                tokens.append(Token("ident", name, stripped[i:end], arg=stripped[j:end]))
                i = end
            else:
                if len(name) == 1 and name in KNOWN_ADDRESSES | {"R"}:
                    raise self.err(lineno, f"address {name} has no value")
                if len(name) == 1:
                    raise self.err(lineno, f"unknown address word {name!r}")
                if name[0] in "XYZABCUVW" and name[1:] in _NAN_INF:
                    raise self.err(
                        lineno, f"{name[0]} value {stripped[i + 1 : j]!r} is not a number"
                    )
                tokens.append(Token("ident", name, stripped[i:j]))
                i = j
            if name in CONTROL_FLOW:
                raise self.err(lineno, f"control flow ({name}) is not supported")
        blk.tokens = tokens
        if tokens and tokens[0].kind == "address" and tokens[0].name == "N":
            t0 = tokens[0]
            start = offset + upper.index(t0.text.upper())
            blk.number = int(t0.value)
            blk.number_span = (start, start + len(t0.text))
        self._classify(blk)
        return blk

    def _address(self, lineno: int, letter: str, text: str, value: float) -> Token:
        if letter in self.unknown_axes:
            raise self.err(lineno, f"axis word {text!r}: axis {letter} is not a machine axis"
                           + self._axes_hint())  # fmt: skip
        if letter not in KNOWN_ADDRESSES:
            raise self.err(lineno, f"unknown address word {text!r}")
        if not math.isfinite(value):
            raise self.err(lineno, f"{letter} value {text[1:]!r} is not finite")
        if letter in "XYZABC" and abs(value) > MAX_COORDINATE:
            raise self.err(lineno, f"{letter} value {_clip(text[1:])!r} is beyond any travel")
        return Token("address", letter, text, value)

    def _assign(self, lineno: int, name: str, text: str, arg: str) -> Token:
        up = arg.upper().strip()
        mode = None
        inner = up
        m = _MODE_CALL.match(up)
        if m:
            mode, inner = m.group(1), m.group(2)
        value = _number(inner)
        if name in _NAN_INF:
            raise self.err(lineno, f"{text!r}: not a number")
        if value is not None and not math.isfinite(value):
            raise self.err(lineno, f"{name} value {_clip(arg)!r} is not finite")
        if value is not None and name in AXIS_WORDS and abs(value) > MAX_COORDINATE:
            raise self.err(lineno, f"{name} value {_clip(arg)!r} is beyond any travel")
        if name in self.unknown_axes:
            raise self.err(lineno, f"axis word {text!r}: axis {name} is not a machine axis"
                           + self._axes_hint())  # fmt: skip
        if value is None and name in AXIS_WORDS:
            if re.fullmatch(r"[+-]?[0-9.]+[0-9.EX+-]*", inner):
                raise self.err(lineno, f"malformed number {arg!r} for {name}")
            if up.lstrip("+-") in _NAN_INF:
                raise self.err(lineno, f"{name} value {arg!r} is not finite")
        return Token("assign", name, text, value, arg=arg, mode=mode)

    def _classify(self, blk: Block) -> None:
        """motion (axis words), firing (nothing but firing words), state (anything else with
        words) or empty (a number alone, blank, comment)."""
        toks = [t for t in blk.tokens if not (t.kind == "address" and t.name in ("N", ":"))]
        if not toks:
            blk.kind = "empty"
            return
        if any(t.kind == "ident" and t.name in FRAME_WORDS for t in toks):
            blk.kind = "state"  # TRANS X10: axis words of a frame, not a motion
            return
        if any(g.kind == "address" and g.name == "G" and g.value == 4 for g in toks):
            own = [t for t in toks if not (t.kind == "address" and t.name == "G" and t.value == 4)]
            dwell_only = all(
                (t.kind == "address" and t.name in ("F", "S", "P"))
                or (t.kind == "assign" and t.name == "F")
                or (t.kind == "ident" and t.name in NEUTRAL)
                for t in own
            )
            blk.kind = "firing" if (self.firing.dwell and dwell_only) else "state"
            return
        if any(t.name in AXIS_WORDS and t.kind in ("address", "assign") for t in toks):
            blk.kind = "motion"
            return
        blk.kind = (
            "firing" if all(self.firing.fires(t, toks, k) for k, t in enumerate(toks)) else "state"
        )


# --------------------------------------------------------------------------------------
# Parsing: modal state, holes, stretches
# --------------------------------------------------------------------------------------
DRILL_CYCLES = {f"CYCLE{k}" for k in range(81, 90)}


def _is_terminator(blk: Block) -> bool:
    for t in blk.tokens:
        if t.kind == "address" and t.name == "M" and t.value in TERMINATORS_M:
            return True
        if t.kind == "ident" and t.name == "RET":
            return True
    return False


def _other_words(blk: Block) -> list[str]:
    """The words of ``blk`` besides its number, G0 and axis words."""
    return [
        t.text
        for t in blk.tokens
        if not (t.kind in ("address", "assign") and t.name in AXIS_WORDS)
        and not (t.kind == "address" and t.name in ("N", ":"))
        and not (t.kind == "address" and t.name == "G" and t.value == 0)
    ]


def _is_positioning(blk: Block) -> bool:
    """Nothing but G0 and axis words: a block that may move with its hole."""
    return not _other_words(blk)


def _why(blk: Block, changed: list[str], firing: Firing) -> str:
    """Why ``blk`` splits the holes, for `inspect`."""
    if blk.kind == "motion":
        if not blk.rapid:
            return (
                f"line {blk.line}: a feed motion (not G0) is not a hole; holes are not moved "
                "across it"
            )
        extra = _other_words(blk)
        if extra:
            return (
                f"line {blk.line}: the positioning block also holds {' '.join(extra)}; "
                "it is not a hole and holes are not moved across it"
            )
        return (
            f"line {blk.line}: a positioning block not followed by a firing block (a retract or "
            "detour) stays in place"
        )
    known = [g for g in changed if g != "other"]
    if known:
        what = WHAT.get(known[0], f"changes the {known[0]}")
        word = next((t.text for t in blk.tokens if t.kind != "address" or t.name != "N"), "")
        return f"line {blk.line}: {word} {what} — holes are not moved across it"
    words = " ".join(t.text for t in blk.tokens if not (t.kind == "address" and t.name == "N"))
    return (
        f"line {blk.line}: {words} is not a firing word, holes are not moved across it; if it "
        "fires the laser, add it to [nc] firing (now: " + ", ".join(firing.words) + ")"
    )


def parse(
    text: str,
    path: str | Path = "<string>",
    firing=None,
    rotary=ANGLE_AXES,
    *,
    syntax: Syntax | None = None,
) -> Program:
    """Parse a Sinumerik program from its text (see the module docstring for the subset).

    Parameters
    ----------
    firing : iterable of str, optional
        The words that fire the laser (the syntax's default when not given); they replace
        the defaults.
    rotary : (str, str)
        The machine's rotary axis addresses (``Machine.rotary_names``), e.g. ``("A", "C")``.
    syntax : Syntax, optional
        Another dialect's lexer, modal state and dwell rule on this job model
        (`holeseq.nc.iso`); default Sinumerik's.
    """
    syn = syntax or SINUMERIK
    rotary_axes = tuple(rotary)
    path = str(path)
    fire = firing_spec(syn.default_firing if firing is None else firing)
    bom = text.startswith("\ufeff")  # a UTF-8 byte-order mark: read past it, kept on write
    if bom:
        text = text[1:]
    lexer = syn.lexer(path, fire, rotary_axes)
    newline = "\r\n" if "\r\n" in text else "\n"
    trailing = text.endswith("\n")
    # only LF ends a block (CR LF too); FF, VT, NEL, U+2028 are characters of the line
    raw_lines = text.split("\n")
    if trailing:
        raw_lines.pop()
    raw_lines = [r[:-1] if r.endswith("\r") else r for r in raw_lines]
    blocks = [lexer.block(i + 1, raw) for i, raw in enumerate(raw_lines)]

    # Modal state, block by block, and the word that last set each axis (None: an expression)
    state = syn.state()
    words: dict[str, tuple] = {}
    orient_kind: str | None = None
    resolved: dict[int, tuple] = {}  # motion block index -> axis words, orientation kind
    snapshots: list[tuple] = []  # per block: the modal state it runs in
    changes: list[list[str]] = []
    trafo_at: list[tuple[str, str | None]] = []
    mcall_at: list[bool] = []
    # axes whose last programmed value a later block made stale (`REMAPS_AXES`): the block
    stale: dict[str, str] = {}
    for bi, b in enumerate(blocks):
        if b.kind == "firing" and any(
            t.kind == "address" and t.name == "G" and t.value == 4 for t in b.tokens
        ):
            syn.dwell(b, state)
        elif b.kind == "firing" and any(
            (t.kind == "ident" and t.name in fire.names)
            or (t.kind == "address" and t.name == "L")
            or t.kind == "string"
            for t in b.tokens
        ):
            b.dwell_known = False  # a cycle or subprogram: how long it runs is not known
        changed = state.apply(b, fire) if b.kind != "empty" else []
        changes.append(changed)
        snapshots.append(state.snapshot())
        if b.kind == "state" and REMAPS_AXES.intersection(changed):
            what = next((t.text for t in b.tokens if t.kind != "address" or t.name != "N"), "")
            for a in words:
                stale[a] = f"{what} at line {b.line}"
        tr = state.get("transformation", "TRAFOOF")
        tr = "TRAORI" if tr == "TRAORI" else "none" if tr == "TRAFOOF" else tr
        trafo_at.append((tr, state.get("orientation mode")))
        mc = state.get("modal call", "")
        mcall_at.append(bool(mc) and any(c in str(mc) for c in syn.cycles | fire.names))
        if b.kind != "motion":
            continue
        b.rapid = state.get("motion") == 0
        incremental = state.get("dimensions") == 91
        own = {}
        for t in b.tokens:
            if t.kind in ("address", "assign") and t.name in AXIS_WORDS:
                if t.name in own:
                    raise lexer.err(b.line, f"axis {t.name} written twice in one block")
                own[t.name] = t
        has_vec = any(k in own for k in VECTOR_AXES)
        has_ang = any(k in own for k in rotary_axes)
        if has_vec and has_ang:
            raise lexer.err(
                b.line, f"tool orientation given both as {'/'.join(rotary_axes)} and as A3/B3/C3"
            )
        for name, t in own.items():
            value = t.value
            if t.mode == "IC" or (incremental and t.name in LINEAR_AXES + rotary_axes):
                value = None  # position depends on where the machine was: not resolvable
            words[name] = (t.text, value, b.line, "IC" if (t.mode == "IC" or incremental) else "")
        if has_vec:
            for name in VECTOR_AXES:  # Sinumerik: components not written are zero
                if name not in own:
                    words[name] = (f"{name}=0", 0.0, b.line, "")
            orient_kind = "vector"
        elif has_ang:
            orient_kind = "angles"
        for name in (*own, *(VECTOR_AXES if has_vec else ())):
            stale.pop(name, None)
        resolved[bi] = (dict(words), orient_kind, frozenset(own), dict(stale), state.frame)

    # Holes: a G0 positioning block followed by firing blocks (blank and comment lines
    # between them belong to the hole), or any positioning block of an MCALL region.
    n_blocks = len(blocks)
    spans: dict[int, list[int]] = {}
    for mi, b in enumerate(blocks):
        if b.kind != "motion":
            continue
        body, fired = [], False
        j = mi + 1
        while j < n_blocks and blocks[j].kind in ("empty", "firing"):
            fired |= blocks[j].kind == "firing"
            body.append(j)
            j += 1
        # state changes the hole undoes itself (M8 .. fire .. M9) are its own: up to the last
        # block after which the state is again the one it started in
        ext, k, best = list(body), j, None
        while k < n_blocks and (
            blocks[k].kind in ("empty", "firing")
            or (blocks[k].kind == "state" and changes[k] and set(changes[k]) <= UNDOABLE)
        ):
            ext.append(k)
            if (
                blocks[k].kind != "empty"
                and snapshots[k] == snapshots[mi]
                and any(blocks[i].kind == "state" for i in ext)
                and any(blocks[i].kind == "firing" for i in ext)
            ):
                best = len(ext)
            k += 1
        if best is not None:
            body, fired = ext[:best], True
            while best < len(ext) and blocks[ext[best]].kind == "empty":
                body.append(ext[best])  # the comments after it, as after any hole
                best += 1
        if b.rapid and _is_positioning(b) and (fired or mcall_at[mi]):
            spans[mi] = body
    if not spans:
        raise NCError(
            "no holes found (a hole is a G0 positioning block followed by a firing block: "
            f"one of {', '.join(fire.words)}; see [nc] firing)",
            path=path,
        )
    hole_motions = sorted(spans)
    first, last = hole_motions[0], hole_motions[-1]
    region_end = (spans[last][-1] + 1) if spans[last] else last + 1

    holes: list[Hole] = []
    layout: list = []
    group = -1
    j = first
    trafo0 = trafo_at[first]
    # per group: the axes a hole left where an earlier block put them (axis -> line), so that
    # a later hole writing one of them starts a new group (moved before it, the holes would
    # run where that hole left the axis)
    kept_stale: dict[str, int] = {}
    stale_at_first: dict[str, str] = {}
    while j < region_end:
        if j in spans:
            b = blocks[j]
            w, kind, own, stale_at, frame = resolved[j]
            clash = [a for a in own if a in kept_stale]
            if clash and layout and layout[-1][0] == "group":
                a = clash[0]
                layout.append(("separator", Separator([], (
                    f"line {b.line}: writes {a}, which the holes before it (from line "
                    f"{kept_stale[a]}) do not write and keep where {stale_at_first[a]} left "
                    "it — holes are not moved across it"))))  # fmt: skip
            if not layout or layout[-1][0] != "group":
                group += 1
                layout.append(("group", group))
                kept_stale, stale_at_first = {}, {}
            for a, why_stale in stale_at.items():
                if a not in own and a in w:
                    kept_stale.setdefault(a, b.line)
                    stale_at_first.setdefault(a, why_stale)
            h = _hole(lexer, blocks, j, spans[j], resolved[j], group, trafo_at[j], snapshots[j])
            h.modal_cycle = mcall_at[j]
            h.index = len(holes)
            holes.append(h)
            j = (spans[j][-1] + 1) if spans[j] else j + 1
            continue
        k = j
        while k < region_end and k not in spans:
            k += 1
        items = list(range(j, k))
        # the reason a planner acts on: the first state change, else the first motion
        real = [i for i in items if blocks[i].kind != "empty"] or items
        first_real = next((i for i in real if blocks[i].kind == "state"), real[0])
        why = _why(blocks[first_real], changes[first_real], fire)
        for i in items:
            if _is_terminator(blocks[i]):
                raise lexer.err(blocks[i].line, "program end inside the hole region")
        layout.append(("separator", Separator(items, why)))
        j = k
    pinned = _keep_unwritten_axes(lexer, blocks, holes, resolved)
    # where the machine is when the first hole's move starts: the last header motion, unless
    # a block after it re-maps or may move the axes
    before = [mi for mi in resolved if mi < first]
    approach = None
    if before and not any(
        blocks[i].kind == "state" and REMAPS_AXES.intersection(changes[i])
        for i in range(before[-1] + 1, first)
    ):
        # machine axes without a transformation, workpiece coordinates under TRAORI: the
        # pose is known either way
        w, kind, _, stale_at, frame = resolved[before[-1]]
        trafo = "TRAORI" if trafo_at[before[-1]][0] == "TRAORI" else "none"
        needed = LINEAR_AXES + (VECTOR_AXES if kind == "vector" else rotary_axes)
        if (
            kind is not None
            and (kind != "vector" or trafo == "TRAORI")
            and not frame.unknown
            and frame.swivel is None
            and all(k in w and w[k][1] is not None and k not in stale_at for k in needed)
        ):
            approach = (kind, {k: w[k][1] for k in needed}, blocks[before[-1]].line, trafo,
                        frame)  # fmt: skip

    numbered_blocks = [b for b in blocks if b.number is not None]
    nonempty = [b for b in blocks if b.kind != "empty"]
    numbered = bool(nonempty) and len(numbered_blocks) >= 0.5 * len(nonempty)
    start, step = 10, 10
    if numbered_blocks:
        start = numbered_blocks[0].number
        diffs = [
            b2.number - b1.number
            for b1, b2 in itertools.pairwise(numbered_blocks)
            if b2.number > b1.number
        ]
        if diffs:
            step = Counter(diffs).most_common(1)[0][0]
    ori0 = trafo0[1]
    prog = Program(
        path=path,
        blocks=blocks,
        holes=holes,
        layout=layout,
        header_end=first,
        footer_start=region_end,
        transformation="TRAORI" if trafo0[0] == "TRAORI" else "none",
        orientation_mode=ori0 or "ORIWKS",
        orientation_mode_written=ori0 is not None,
        numbered=numbered,
        number_start=start,
        number_step=max(1, step),
        newline=newline,
        trailing_newline=trailing,
        approach_state=approach,
        firing_words=fire.words,
        bom=bom,
        pinned_last=frozenset(pinned),
        rotary_axes=rotary_axes,
        dialect=syn.name,
    )
    _warn(prog)
    return prog


def _hole(lexer, blocks, mi, body, res, group, mode, snapshot) -> Hole:
    b = blocks[mi]
    trafo, ori = mode
    w, kind, own, stale_at, frame = res
    if kind is None:
        # 3-axis and 3+2 drilling: the rotary axes stay where they are
        kind = "angles"
        w = {**w}
        for a in lexer.rotary:
            w.setdefault(a, (f"{a}0", 0.0, b.line, "implicit"))
    hw, hv = {}, {}
    needed = LINEAR_AXES + (VECTOR_AXES if kind == "vector" else lexer.rotary)
    for name in needed:
        if name not in w:
            raise lexer.err(b.line, f"hole: axis {name} was never programmed")
        text_, value, line_, flag = w[name]
        if value is None:
            own_here = line_ == b.line
            what = (
                "incremental coordinate"
                if flag == "IC"
                else lexer.expression_word
                if own_here
                else "value from an expression"
            )
            where = "" if own_here else f" (set at line {line_})"
            raise lexer.err(b.line, f"hole coordinate {text_!r}{where}: {what} is not supported")
        hw[name], hv[name] = text_, value
    if kind == "vector" and trafo != "TRAORI":
        raise lexer.err(b.line, lexer.vector_needs)
    never = tuple(a for a in lexer.rotary if w[a][3] == "implicit") if kind == "angles" else ()
    return Hole(-1, group, mi, body, hw, hv, kind, state=snapshot, never=never,
                transformation="TRAORI" if trafo == "TRAORI" else "none",
                orientation_mode=ori or "ORIWKS", frame=frame,
                stale=tuple(a for a in needed if a in stale_at and a not in own))  # fmt: skip


def _keep_unwritten_axes(lexer, blocks, holes: list[Hole], resolved) -> set[int]:
    """The axes no hole of a group writes stay where the machine is: they are never added to
    a hole's block (`Hole.implicit`), and where a block before the group moved or re-mapped
    them (`Hole.stale`) they are timed at the last value programmed, or, under a CYCLE800
    swivel, where the swivel turned them (`Hole.swivel_rotary`).

    Where such an axis was last written by the holes of an earlier group, in more than one
    value, where it stands depends on that group's order: it is written out (the value the
    program gave it) or, when a block since re-mapped it, that group's last hole stays last
    (the groups returned). Refused: rotary axes left where a frame holeseq does not compute
    put them; rotary words under a swivel without TRAORI."""
    by_group: dict[int, list[Hole]] = {}
    for h in holes:
        by_group.setdefault(h.group, []).append(h)
    hole_at = {h.motion: h for h in holes}
    pinned: set[int] = set()
    for members in by_group.values():
        written = set().union(*(resolved[h.motion][2] for h in members))
        if any(h.orientation == "vector" for h in members):
            written |= set(VECTOR_AXES)
        for h in members:
            axes = LINEAR_AXES + (VECTOR_AXES if h.orientation == "vector" else lexer.rotary)
            kept = []
            for a in axes:
                if a in written:
                    continue
                src = resolved[h.motion][0].get(a)
                writer = hole_at.get(src[2] - 1) if src is not None else None
                if (
                    writer is not None
                    and len({x.values.get(a) for x in by_group[writer.group]}) > 1
                ):
                    if a not in h.stale:
                        continue  # written out: its value is the one the program gave it
                    pinned.add(writer.group)
                kept.append(a)
            h.implicit = tuple(kept)
            h.stale = tuple(a for a in h.stale if a in h.implicit)
            line = blocks[h.motion].line
            rotary_kept = h.orientation == "angles" and any(
                a in h.implicit and (a in h.stale or a in h.never) for a in lexer.rotary
            )
            if h.frame.unknown and rotary_kept:
                raise lexer.err(line, (
                    f"hole without rotary words under a frame holeseq does not compute "
                    f"({h.frame.unknown}): write the rotary axes (or A3 B3 C3) in its block, or "
                    "the frame as TRANS/ROT/AROT or CYCLE800 axis by axis"))  # fmt: skip
            if h.frame.swivel is not None:
                if h.orientation == "vector" or not set(lexer.rotary) <= set(h.implicit):
                    if h.transformation != "TRAORI":
                        raise lexer.err(line, (
                            "rotary words under a swivelled plane (CYCLE800) without TRAORI "
                            "are not supported: the swivel's frame assumes the rotary axes "
                            "where it turned them"))  # fmt: skip
                else:
                    h.swivel_rotary = True
    return pinned


def _dwell(blk: Block, state: ModalState) -> None:
    """The dwell of a G4 block [s]: F seconds, F=R1 with R1's value, S revolutions at the
    programmed speed; otherwise unknown (``dwell_known`` False)."""
    for t in blk.tokens:
        if t.kind == "address" and t.name == "F":
            blk.dwell_s, blk.dwell_known = float(t.value), True
            return
        if t.kind == "assign" and t.name == "F":
            r = state.r.get(t.arg.strip().upper()) if t.arg else None
            if t.value is not None:
                blk.dwell_s, blk.dwell_known = float(t.value), True
            elif r is not None:
                blk.dwell_s, blk.dwell_known = float(r), True
            else:
                blk.dwell_known = False
            return
        if t.kind == "address" and t.name == "S":
            speed = state.get("speed")
            if speed:
                blk.dwell_s, blk.dwell_known = 60.0 * float(t.value) / float(speed), True
            else:
                blk.dwell_known = False
            return
    blk.dwell_known = False


def _warn(prog: Program) -> None:
    if prog.firing_unknown:
        prog.warnings.append(
            f"{prog.firing_unknown} hole(s) fire for a time the program does not say (a drilling "
            "cycle or subprogram, G4 F=R.. with the R parameter not set in the header, G4 S.. "
            "without a speed, G4 P..): their firing time is unknown, not counted"
        )
    never = [h for h in prog.holes if h.never]
    if never:
        prog.warnings.append(
            f"{len(never)} hole(s) without rotary words (3-axis or 3+2 drilling): the rotary "
            "axes keep where they are (0 where never programmed)"
        )
    # an axis no hole of a group moves costs no time between them, except under TRAORI,
    # where where they stand shapes every move
    stale = [h for h in prog.holes if h.stale and not h.swivel_rotary and
             h.transformation == "TRAORI"]  # fmt: skip
    if stale:
        h = stale[0]
        prog.warnings.append(
            f"{len(stale)} hole(s) (the first at line {prog.blocks[h.motion].line}) keep "
            f"{' '.join(h.stale)} where a block before them left it: timed at the last value "
            "programmed"
        )
    unknown = [h for h in prog.holes if h.frame.unknown]
    if unknown:
        h = unknown[0]
        prog.warnings.append(
            f"{len(unknown)} hole(s) (the first at line {prog.blocks[h.motion].line}) are "
            f"programmed in a frame holeseq does not compute ({h.frame.unknown}): timed as if "
            "it were not there"
        )
    keys = Counter(h.key() for h in prog.holes)
    dups = [k for k, c in keys.items() if c > 1]
    if dups:
        n = sum(keys[k] for k in dups)
        prog.warnings.append(f"{n} holes share {len(dups)} positions (duplicate holes)")
    for kind, item in prog.layout:
        motions = (
            [] if kind == "group" else [i for i in item.blocks if prog.blocks[i].kind == "motion"]
        )
        if kind == "separator" and motions:
            # its first move starts from the group's last hole, which the re-ordering changes
            b = prog.blocks[motions[0]]
            written = {t.name for t in b.tokens if t.kind in ("address", "assign")}
            missing = [a for a in ("X", "Y", "Z") if a not in written]
            if missing:
                prog.warnings.append(
                    f"line {b.line}: separator does not write {' '.join(missing)}; "
                    "it starts from wherever the previous group ends"
                )
    for b in prog.blocks:
        for t in b.tokens:
            if t.mode in ("ACP", "ACN"):
                prog.warnings.append(
                    f"line {b.line}: {t.text} forces a direction of rotation; "
                    "timing assumes the shortest way"
                )


def _decode(data: bytes) -> tuple[str, str]:
    try:
        return data.decode("utf-8"), "utf-8"
    except UnicodeDecodeError:
        return data.decode("latin-1"), "latin-1"


def read(path: str | Path, firing=None, rotary=ANGLE_AXES) -> Program:
    """Read a Sinumerik program file; `NCError` (file, line, reason) for what is refused.
    ``firing``: the words that fire the laser, ``rotary`` the machine's rotary addresses (see
    `parse`)."""
    p = Path(path)
    data = read_input(p, error=NCError)
    if b"\x00" in data:
        raise NCError("not a text file (NUL byte)", path=p)
    text, enc = _decode(data)
    prog = parse(text, p, firing, rotary)
    prog.encoding = enc
    return prog


@dataclass(frozen=True)
class Syntax:
    """What a dialect brings to this job model: its lexer (blocks and tokens), its modal state
    (what each word changes), its dwell rule, its default firing words and the modal
    drilling cycles whose positions are holes."""

    name: str
    lexer: type
    state: type
    dwell: object
    default_firing: tuple[str, ...]
    cycles: frozenset


SINUMERIK = Syntax("sinumerik", _Lexer, ModalState, _dwell, DEFAULT_FIRING, frozenset(DRILL_CYCLES))


# --------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------
def rotary_word(name: str, value: float) -> str:
    """An axis word ``name`` at ``value`` [deg] as a rotary solution is written
    (`angle_text`)."""
    return f"{name}{angle_text(value)}"


def _motion_text(prog: Program, hole: Hole, rotary: tuple[float, float] | None = None) -> str:
    """The hole's positioning block with G0 and every axis explicit: its own words in their
    order, the axes it did not write (modal values) after them; with ``rotary``, the rotary
    axes at those positions (another solution of the same direction; a tool vector's words
    replaced by them)."""
    b = prog.blocks[hole.motion]
    parts, own = [], set()
    names = tuple(prog.rotary_axes)
    for t in b.tokens:
        if t.kind == "address" and t.name == "N":
            continue
        if t.kind in ("address", "assign") and t.name in AXIS_WORDS:
            own.add(t.name)
        if rotary is not None and t.kind in ("address", "assign") and t.name in names:
            parts.append(rotary_word(t.name, rotary[names.index(t.name)]))
            continue
        if rotary is not None and t.kind in ("address", "assign") and t.name in VECTOR_AXES:
            continue  # a tool vector written as the rotary axes' positions (below)
        parts.append(t.text)
    # G0 written where the block relied on the modal G0; not in an ISO canned cycle, where
    # G0 would end the cycle
    in_cycle = hole.modal_cycle and prog.dialect != "sinumerik"
    has_g0 = any(t.kind == "address" and t.name == "G" and t.value == 0 for t in b.tokens)
    if not in_cycle and not has_g0:
        parts.insert(0, "G0")
    vector = hole.orientation == "vector" and rotary is None
    order = LINEAR_AXES + (VECTOR_AXES if vector else prog.rotary_axes)
    parts += [
        rotary_word(a, rotary[names.index(a)]) if rotary is not None and a in names
        else hole.words[a]
        for a in order
        if a not in own and a not in hole.implicit
    ]  # fmt: skip
    return " ".join(parts)


def _with_number(prefix: str, number: int | None, body: str, comment: str) -> str:
    head = prefix + (f"N{number} " if number is not None else "")
    return (head + body).rstrip() + comment if body else (head.rstrip() + comment)


def format_program(prog: Program, order, rotary: dict | None = None) -> str:
    """The program's text with its holes in ``order`` (a permutation of hole indices that
    keeps every group's holes together and the groups in program order); ``rotary`` maps
    holes to other rotary axis positions (r1, r2) [deg] of their directions (the caller
    chose them; `holeseq.nc.verify` with a pose key proves the geometry)."""
    rotary = rotary or {}
    order = [int(i) for i in order]
    check_order(prog, order)
    out_blocks: list[tuple[Block, str | None]] = []  # (block, replacement body or None)
    for b in prog.header:
        out_blocks.append((b, None))
    pos = 0
    sizes = [len(g) for g in prog.groups]
    for kind, item in prog.layout:
        if kind == "group":
            for hi in order[pos : pos + sizes[item]]:
                h = prog.holes[hi]
                out_blocks.append((prog.blocks[h.motion], _motion_text(prog, h, rotary.get(hi))))
                out_blocks.extend((prog.blocks[j], None) for j in h.body)
            pos += sizes[item]
        else:
            out_blocks.extend((prog.blocks[j], None) for j in item.blocks)
    for b in prog.footer:
        out_blocks.append((b, None))

    # N numbers stay where they were and the blocks move: the i-th block written takes the
    # i-th block's number (header and footer untouched, ascending where the input was);
    # where numbered and unnumbered blocks would trade places, the program is renumbered
    positional = all(
        (ob.number is None) == (ib.number is None)
        for (ob, _), ib in zip(out_blocks, prog.blocks, strict=True)
    )
    lines = []
    n = prog.number_start
    for pos, (b, body) in enumerate(out_blocks):
        number = None
        if positional:
            number = prog.blocks[pos].number
            if body is None and number == b.number:
                lines.append(b.text)
                continue
        elif prog.numbered and b.number is not None:
            number = n
            n += prog.number_step
        if body is None and number is None and (not prog.numbered or b.number is None):
            lines.append(b.text)
            continue
        if body is None:
            # what stands before the number is the prefix (blanks, block skip): not the body
            code, comment = _split_comment(b.text[b.number_span[1] :].strip())
            lines.append(_with_number(b.prefix, number, code.strip(), comment))
        else:
            lines.append(_with_number(b.prefix, number, body, b.comment))
    text = ("\ufeff" if prog.bom else "") + prog.newline.join(lines)
    if prog.trailing_newline:
        text += prog.newline
    return text
