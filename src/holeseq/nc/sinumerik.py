"""Sinumerik 840D NC programs: the subset that 5-axis percussion drilling programs use.

Read: ``N`` numbers, ``;`` comments, block skip ``/``, ``G0``/``G00`` (and G1/G2/G3 as
non-hole motion) with ``X Y Z B C`` (also ``X=``, ``C=DC(..)``, ``AC``, ``ACP``, ``ACN``) or the
tool vector ``A3= B3= C3=``; modal axis words; ``TRAORI``/``TRAORI(n)``/``TRAFOOF``;
``ORIWKS``/``ORIMKS``/``ORIAXES``/``ORIVECT``; ``G90``; ``G4 F..`` dwell; M and H functions;
subprogram calls (``L100``, ``NAME``, ``NAME(..)``, ``CALL "..."``); R-parameter assignments.

Refused (file, line and reason): control flow, labels, R-parameter expressions in a hole's
coordinates, ``G91``/``IC()`` or a transformation change inside the hole region, malformed
numbers, unknown address words, NaN/inf, a program with no holes.
"""

from __future__ import annotations

import itertools
import math
import re
from collections import Counter
from pathlib import Path

from ..errors import NCError
from .program import (
    ANGLE_AXES,
    LINEAR_AXES,
    VECTOR_AXES,
    Block,
    Hole,
    Program,
    Separator,
    Token,
)

__all__ = ["format_program", "parse", "read"]

EXTENSIONS = (".mpf", ".spf", ".nc", ".txt", ".arc", ".cnc")

_NUM = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:EX[+-]?\d+)?\Z")
_IDENT = re.compile(r"[A-Z_$][A-Z0-9_$]*")
_LABEL = re.compile(r"\s*[A-Z_][A-Z0-9_]*:(?!=)")
_MODE_CALL = re.compile(r"(DC|AC|ACP|ACN|IC)\((.*)\)\Z")

KNOWN_ADDRESSES = set("NGMHTDFSXYZBCIJKLP")
UNKNOWN_AXES = set("AUVW")
CONTROL_FLOW = {
    "GOTO", "GOTOF", "GOTOB", "GOTOC", "GOTOS", "IF", "ELSE", "ENDIF", "WHILE", "ENDWHILE",
    "FOR", "ENDFOR", "LOOP", "ENDLOOP", "REPEAT", "REPEATB", "UNTIL", "CASE", "DEFAULT",
}  # fmt: skip
TRANSFORMATIONS = {"TRAORI", "TRAFOOF", "TRANSMIT", "TRACYL", "TRAANG", "TRACON"}
ORI_MODES = {"ORIWKS", "ORIMKS", "ORIAXES", "ORIVECT"}
ORI_OTHER = {"ORIEULER", "ORIRPY", "ORIRPY2", "ORIVIRT1", "ORIVIRT2", "ORIPLANE", "ORICONCW"}
# Words that change no motion and fire nothing: a block of only these is a "setting".
SETTINGS = {
    "MSG", "SOFT", "BRISK", "DRIVE", "FFWON", "FFWOF", "SUPA", "CFC", "CFTCP", "CFIN",
    "G64", "G60", "G601", "G602", "G603", "G641", "G642", "G643", "G644", "G645", "RTLION",
    "RTLIOF", "CPRECON", "CPRECOF", "COMPON", "COMPOF", "COMPCURV", "COMPCAD", "UPATH",
    "SPATH", "TRANS", "ATRANS", "ROT", "AROT", "SCALE", "ASCALE", "MIRROR", "AMIRROR",
    "DIAMOF", "DIAMON", "PTP", "CP", "STOPRE", "WAITM", "SETMS", "PAROT", "PAROTOF",
    "TOROT", "TOROTOF", "ORIC", "ORID", "OSOF", "ORISOF", "CUT2D", "CUT3DC", "DEF", "PROC",
    "SAVE", "DISPLON", "DISPLOF", "TOFFON", "TOFFOF", "FGROUP", "FGREF", "FNORM", "FLIN",
    "FCUB", "G17", "G18", "G19", "G500", "G53", "G153", "G70", "G71", "G700", "G710",
    "G40", "G41", "G42", "SBLON", "SBLOF", "EXECUTE", "G331", "G332",
} | ORI_OTHER  # fmt: skip
CALL_WORDS = {"CALL", "PCALL", "EXTCALL"}
TERMINATORS_M = {30, 2, 17}
TERMINATOR_WORDS = {"RET", "M30", "M2", "M02", "M17"}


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


def _number(text: str) -> float | None:
    """A Sinumerik number (with optional ``EX`` exponent), or None if not a plain number."""
    t = text.strip().upper()
    if not _NUM.match(t):
        return None
    return float(t.replace("EX", "E"))


class _Lexer:
    def __init__(self, path: str) -> None:
        self.path = path

    def err(self, line: int, msg: str) -> NCError:
        return NCError(msg, path=self.path, line=line)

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
        if not upper.strip():
            return blk
        if upper.lstrip().startswith("DEF ") or upper.lstrip().startswith("PROC "):
            blk.kind = "setting"
            blk.tokens = [Token("ident", upper.split()[0], stripped.strip())]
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
                    raise self.err(lineno, f"unterminated string {stripped[i:]!r}")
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
                raise self.err(lineno, f"unexpected character {stripped[i]!r} in {text.strip()!r}")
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
                    raise self.err(lineno, f"unbalanced parenthesis in {stripped[i:]!r}")
                tokens.append(Token("ident", name, stripped[i:end], arg=stripped[j:end]))
                i = end
            else:
                if len(name) == 1 and name in KNOWN_ADDRESSES | {"R"}:
                    raise self.err(lineno, f"address {name} has no value")
                if len(name) == 1:
                    raise self.err(lineno, f"unknown address word {name!r}")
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
        if letter in UNKNOWN_AXES:
            raise self.err(lineno, f"axis word {text!r}: axis {letter} is not a machine axis")
        if letter not in KNOWN_ADDRESSES:
            raise self.err(lineno, f"unknown address word {text!r}")
        if not math.isfinite(value):
            raise self.err(lineno, f"{letter} value {text[1:]!r} is not finite")
        return Token("address", letter, text, value)

    def _assign(self, lineno: int, name: str, text: str, arg: str) -> Token:
        up = arg.upper().strip()
        mode = None
        inner = up
        m = _MODE_CALL.match(up)
        if m:
            mode, inner = m.group(1), m.group(2)
        value = _number(inner)
        if name in ("NAN", "INF"):
            raise self.err(lineno, f"{text!r}: not a number")
        if value is not None and not math.isfinite(value):
            raise self.err(lineno, f"{name} value {arg!r} is not finite")
        if name in UNKNOWN_AXES:
            raise self.err(lineno, f"axis word {text!r}: axis {name} is not a machine axis")
        if value is None and name in LINEAR_AXES + ANGLE_AXES + VECTOR_AXES:
            if re.fullmatch(r"[+-]?[0-9.]+[0-9.EX+-]*", inner):
                raise self.err(lineno, f"malformed number {arg!r} for {name}")
            if up in ("NAN", "INF", "-INF", "+INF"):
                raise self.err(lineno, f"{name} value {arg!r} is not finite")
        return Token("assign", name, text, value, arg=arg, mode=mode)

    @staticmethod
    def _classify(blk: Block) -> None:
        axis_names = set(LINEAR_AXES + ANGLE_AXES + VECTOR_AXES)
        has_axis = any(t.name in axis_names and t.kind in ("address", "assign") for t in blk.tokens)
        gs = [t for t in blk.tokens if t.kind == "address" and t.name == "G"]
        is_dwell = any(g.value == 4 for g in gs)
        if is_dwell:
            # In a G4 block, F is seconds and S spindle revolutions; no motion.
            blk.kind = "action"
            for t in blk.tokens:
                if t.kind == "address" and t.name == "F":
                    blk.dwell_s += float(t.value)
            return
        if has_axis:
            blk.kind = "motion"
            return
        action = False
        for t in blk.tokens:
            if t.kind == "address" and t.name in ("M", "H", "L"):
                action = True
            elif t.kind == "ident" and t.name not in SETTINGS | TRANSFORMATIONS | ORI_MODES:
                action = True  # a subprogram call by name, CALL, or an unknown command
        blk.kind = "action" if action else ("setting" if blk.tokens else "empty")


# --------------------------------------------------------------------------------------
# Parsing: modal state, holes, groups
# --------------------------------------------------------------------------------------
def _is_terminator(blk: Block) -> bool:
    for t in blk.tokens:
        if t.kind == "address" and t.name == "M" and t.value in TERMINATORS_M:
            return True
        if t.kind == "ident" and t.name == "RET":
            return True
    return False


def _barrier(blk: Block) -> str | None:
    """Why this block may not stand inside the hole region (None if it may)."""
    for t in blk.tokens:
        if t.kind == "ident" and t.name in TRANSFORMATIONS:
            return f"transformation change ({t.text})"
        if t.kind == "ident" and t.name in ORI_MODES:
            return f"orientation mode change ({t.text})"
        if t.kind == "address" and t.name == "G" and t.value == 91:
            return "incremental dimensions (G91)"
        if t.kind == "ident" and t.name == "MCALL":
            return "modal subprogram call (MCALL)"
    return None


def parse(text: str, path: str | Path = "<string>") -> Program:
    """Parse a Sinumerik program from its text (see the module docstring for the subset)."""
    path = str(path)
    lexer = _Lexer(path)
    newline = "\r\n" if "\r\n" in text else "\n"
    trailing = text.endswith(("\n", "\r"))
    raw_lines = text.splitlines()
    blocks = [lexer.block(i + 1, raw) for i, raw in enumerate(raw_lines)]
    for b in blocks:
        for t in b.tokens:
            if t.kind == "ident" and t.name == "MCALL":
                raise lexer.err(b.line, "modal subprogram calls (MCALL) are not supported")

    # Modal state, block by block: motion mode, absolute/incremental, transformation,
    # orientation mode and the word that last set each axis (None: an expression).
    motion_g = 0
    incremental = False
    trafo = "none"
    ori_mode = None
    words: dict[str, tuple[str, float | None, int]] = {}
    orient_kind: str | None = None
    resolved: dict[int, tuple] = {}  # motion block index -> state snapshot
    block_state: list[tuple[str, str | None, bool]] = []
    for bi, b in enumerate(blocks):
        for t in b.tokens:
            if t.kind == "address" and t.name == "G":
                g = t.value
                if g in (0, 1, 2, 3):
                    motion_g = int(g)
                elif g == 90:
                    incremental = False
                elif g == 91:
                    incremental = True
            elif t.kind == "ident" and t.name in TRANSFORMATIONS:
                trafo = (
                    "TRAORI" if t.name == "TRAORI" else ("none" if t.name == "TRAFOOF" else t.name)
                )
            elif t.kind == "ident" and t.name in ORI_MODES:
                ori_mode = t.name
        block_state.append((trafo, ori_mode, incremental))
        if b.kind != "motion":
            continue
        b.rapid = motion_g == 0
        own = {}
        for t in b.tokens:
            if t.kind in ("address", "assign") and t.name in LINEAR_AXES + ANGLE_AXES + VECTOR_AXES:
                if t.name in own:
                    raise lexer.err(b.line, f"axis {t.name} written twice in one block")
                own[t.name] = t
        has_vec = any(k in own for k in VECTOR_AXES)
        has_ang = any(k in own for k in ANGLE_AXES)
        if has_vec and has_ang:
            raise lexer.err(b.line, "tool orientation given both as B/C and as A3/B3/C3")
        for name, t in own.items():
            value = t.value
            if t.mode == "IC" or (incremental and t.name in LINEAR_AXES + ANGLE_AXES):
                value = None  # position depends on where the machine was: not resolvable
            words[name] = (t.text, value, b.line, "IC" if (t.mode == "IC" or incremental) else "")
        if has_vec:
            for name in VECTOR_AXES:  # Sinumerik: components not written are zero
                if name not in own:
                    words[name] = (f"{name}=0", 0.0, b.line, "")
            orient_kind = "vector"
        elif has_ang:
            orient_kind = "angles"
        resolved[bi] = (dict(words), orient_kind)

    # Candidate holes: a rapid positioning block followed by a firing before the next
    # motion, a barrier or a program end.
    motion_idx = [i for i, b in enumerate(blocks) if b.kind == "motion"]
    spans = {}  # motion index -> body indices
    is_hole = {}
    for k, mi in enumerate(motion_idx):
        nxt = motion_idx[k + 1] if k + 1 < len(motion_idx) else len(blocks)
        body = []
        for j in range(mi + 1, nxt):
            if _is_terminator(blocks[j]) or _barrier(blocks[j]):
                break
            body.append(j)
        spans[mi] = body
        is_hole[mi] = blocks[mi].rapid and any(blocks[j].kind == "action" for j in body)
    hole_motions = [mi for mi in motion_idx if is_hole[mi]]
    if not hole_motions:
        raise NCError(
            "no holes found (a hole is a G0 positioning block followed by a firing block: "
            "dwell G4, M/H function or subprogram call)",
            path=path,
        )
    first = hole_motions[0]
    last = hole_motions[-1]
    region_end = (spans[last][-1] + 1) if spans[last] else last + 1
    header_end, footer_start = first, region_end

    for j in range(first, region_end):
        why = _barrier(blocks[j])
        if why:
            raise lexer.err(blocks[j].line, f"{why} inside the hole region is not supported")
        if _is_terminator(blocks[j]):
            raise lexer.err(blocks[j].line, "program end inside the hole region")

    holes: list[Hole] = []
    layout: list = []
    group = -1
    prev_was_hole = False
    trafo0, ori0, _ = block_state[first]
    for mi in [m for m in motion_idx if first <= m < region_end]:
        b = blocks[mi]
        if is_hole[mi]:
            if not prev_was_hole:
                group += 1
                layout.append(("group", group))
            w, kind = resolved[mi]
            hw, hv = {}, {}
            needed = LINEAR_AXES + (VECTOR_AXES if kind == "vector" else ANGLE_AXES)
            if kind is None:
                raise lexer.err(b.line, "hole has no tool orientation (B C or A3 B3 C3)")
            for name in needed:
                if name not in w:
                    raise lexer.err(b.line, f"hole: axis {name} was never programmed")
                text_, value, line_, flag = w[name]
                if value is None:
                    own_here = line_ == b.line
                    what = (
                        "incremental coordinate"
                        if flag == "IC"
                        else "R-parameter expression"
                        if own_here
                        else "value from an expression"
                    )
                    where = "" if own_here else f" (set at line {line_})"
                    raise lexer.err(
                        b.line, f"hole coordinate {text_!r}{where}: {what} is not supported"
                    )
                hw[name], hv[name] = text_, value
            if kind == "vector" and trafo0 != "TRAORI":
                raise lexer.err(b.line, "tool vector A3/B3/C3 needs TRAORI")
            holes.append(Hole(len(holes), group, mi, spans[mi], hw, hv, kind))
            prev_was_hole = True
        else:
            layout.append(("separator", Separator([mi, *spans[mi]])))
            prev_was_hole = False
    # Blocks between a separator's end and the next motion that spans[] cut short cannot
    # exist inside the region (barriers and terminators were refused above).

    # where the machine is when the first hole's move starts: the last header motion
    before = [mi for mi in motion_idx if mi < first]
    approach = None
    if before and block_state[before[-1]][0] == trafo0:
        w, kind = resolved[before[-1]]
        needed = LINEAR_AXES + (VECTOR_AXES if kind == "vector" else ANGLE_AXES)
        if kind is not None and all(k in w and w[k][1] is not None for k in needed):
            approach = (kind, {k: w[k][1] for k in needed}, blocks[before[-1]].line)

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
    prog = Program(
        path=path,
        blocks=blocks,
        holes=holes,
        layout=layout,
        header_end=header_end,
        footer_start=footer_start,
        transformation="TRAORI" if trafo0 == "TRAORI" else "none",
        orientation_mode=ori0 or "ORIWKS",
        orientation_mode_written=ori0 is not None,
        numbered=numbered,
        number_start=start,
        number_step=max(1, step),
        newline=newline,
        trailing_newline=trailing,
        approach_state=approach,
    )
    _warn(prog)
    return prog


def _warn(prog: Program) -> None:
    keys = Counter(h.key() for h in prog.holes)
    dups = [k for k, c in keys.items() if c > 1]
    if dups:
        n = sum(keys[k] for k in dups)
        prog.warnings.append(f"{n} holes share {len(dups)} positions (duplicate holes)")
    for kind, item in prog.layout:
        if kind == "separator":
            b = prog.blocks[item.blocks[0]]
            written = {t.name for t in b.tokens if t.kind in ("address", "assign")}
            missing = [a for a in ("X", "Y", "Z") if a not in written]
            if missing:
                prog.warnings.append(
                    f"line {b.line}: separator does not write {' '.join(missing)}; "
                    "it starts from wherever the previous group ends"
                )
    for b in prog.blocks:
        for t in b.tokens:
            if (
                t.kind == "address"
                and t.name == "S"
                and any(u.name == "G" and u.value == 4 for u in b.tokens if u.kind == "address")
            ):
                prog.warnings.append(
                    f"line {b.line}: dwell in spindle revolutions ({t.text}) not counted"
                )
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


def read(path: str | Path) -> Program:
    """Read a Sinumerik program file; `NCError` (file, line, reason) for what is refused."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise NCError("file not found", path=p) from None
    except OSError as exc:
        raise NCError(f"cannot read ({exc.strerror})", path=p) from None
    if b"\x00" in data:
        raise NCError("not a text file (NUL byte)", path=p)
    text, enc = _decode(data)
    prog = parse(text, p)
    prog.encoding = enc
    return prog


# --------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------
def _motion_text(prog: Program, hole: Hole) -> str:
    """The hole's positioning block with every axis explicit and G0 written."""
    b = prog.blocks[hole.motion]
    axis_names = set(LINEAR_AXES + ANGLE_AXES + VECTOR_AXES)
    parts = []
    has_g0 = False
    for t in b.tokens:
        if t.kind == "address" and t.name == "N":
            continue
        if t.kind in ("address", "assign") and t.name in axis_names:
            continue
        if t.kind == "address" and t.name == "G" and t.value == 0:
            has_g0 = True
        parts.append(t.text)
    if not has_g0:
        parts.insert(0, "G0")
    order = LINEAR_AXES + (VECTOR_AXES if hole.orientation == "vector" else ANGLE_AXES)
    parts += [hole.words[a] for a in order]
    return " ".join(parts)


def _with_number(prefix: str, number: int | None, body: str, comment: str) -> str:
    head = prefix + (f"N{number} " if number is not None else "")
    return (head + body).rstrip() + comment if body else (head.rstrip() + comment)


def format_program(prog: Program, order) -> str:
    """The program's text with its holes in ``order`` (a permutation of hole indices that
    keeps every group's holes together and the groups in program order)."""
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
                out_blocks.append((prog.blocks[h.motion], _motion_text(prog, h)))
                out_blocks.extend((prog.blocks[j], None) for j in h.body)
            pos += sizes[item]
        else:
            out_blocks.extend((prog.blocks[j], None) for j in item.blocks)
    for b in prog.footer:
        out_blocks.append((b, None))

    lines = []
    n = prog.number_start
    for b, body in out_blocks:
        if body is None and (not prog.numbered or b.number is None):
            lines.append(b.text)
            continue
        number = None
        if prog.numbered and b.number is not None:
            number = n
            n += prog.number_step
        if body is None:
            a, e = b.number_span
            text_wo = (b.text[:a] + b.text[e:]).strip()
            code, comment = _split_comment(text_wo)
            lines.append(_with_number(b.prefix, number, code.strip(), comment))
        else:
            lines.append(_with_number(b.prefix, number, body, b.comment))
    text = prog.newline.join(lines)
    if prog.trailing_newline:
        text += prog.newline
    return text


def check_order(prog, order: list[int]) -> None:
    """`NCError` unless ``order`` is a permutation keeping groups together and in order."""
    n = prog.n_holes
    if sorted(order) != list(range(n)):
        raise NCError(f"order is not a permutation of the {n} holes", path=prog.path)
    pos = 0
    for g, members in enumerate(prog.groups):
        chunk = order[pos : pos + len(members)]
        if set(chunk) != set(members.tolist()):
            raise NCError(
                f"order mixes holes of group {g + 1} with other groups (holes are re-ordered "
                "only within their group)",
                path=prog.path,
            )
        pos += len(members)
