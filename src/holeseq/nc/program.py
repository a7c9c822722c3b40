"""The data model of a drilling job read from an NC program: blocks, holes, groups."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from holeseq.errors import NCError
from holeseq.nc.frames import IDENTITY, Frame

__all__ = ["Block", "Hole", "Program", "Separator", "Token"]

LINEAR_AXES = ("X", "Y", "Z")
ANGLE_AXES = ("B", "C")  # the default rotary addresses (the thesis' machine); `Program.rotary_axes`
ROTARY_ADDRESSES = ("A", "B", "C")
VECTOR_AXES = ("A3", "B3", "C3")
AXIS_WORDS = frozenset(LINEAR_AXES + ROTARY_ADDRESSES + VECTOR_AXES)  # every word that positions


@dataclass(frozen=True)
class Token:
    """One word of a block: ``kind`` is address / assign / ident / string; ``name`` is the
    address letter, the assigned name or the identifier (upper case); ``value`` the number
    where there is one; ``text`` the word as written."""

    kind: str
    name: str
    text: str
    value: float | None = None
    arg: str | None = None  # the raw value text of an assignment, or a call's "(...)"
    mode: str | None = None  # DC / AC / ACP / ACN for X=DC(..) and friends


@dataclass
class Block:
    """One line of the program, kept verbatim.

    ``kind`` is ``"motion"`` (axis words), ``"firing"`` (nothing but firing words: what a
    hole fires with), ``"state"`` (anything else with words: a change of the control's modal
    state, or a word not understood) or ``"empty"`` (blank, comment, punch-tape header).
    """

    line: int
    text: str
    kind: str
    tokens: list[Token] = field(default_factory=list)
    number: int | None = None
    number_span: tuple[int, int] | None = None
    comment: str = ""  # the comment with the whitespace before it, e.g. "  ; hole 3"
    prefix: str = ""  # leading whitespace and block-skip slash
    dwell_s: float = 0.0
    dwell_known: bool = True  # False: firing for a time the program does not say (G4 F=R9, a cycle)
    rapid: bool = False  # motion block under G0

    @property
    def body(self) -> str:
        """The text without its N number: what must survive a rewrite unchanged."""
        if self.number_span is None:
            return self.text.strip()
        a, b = self.number_span
        return (self.text[:a] + self.text[b:]).strip()


@dataclass
class Hole:
    """A rapid positioning block and the blocks that follow it up to the next motion.

    ``words`` maps every axis (X Y Z and B C, or A3 B3 C3) to the word text that sets it,
    resolved through modal state; ``values`` holds the same as numbers.
    """

    index: int
    group: int
    motion: int  # index into Program.blocks
    body: list[int]  # indices of the following blocks (the firing), in order
    words: dict[str, str]
    values: dict[str, float]
    orientation: str  # "angles" or "vector"
    state: tuple = ()  # the control's modal state the hole fires in (`ModalState.snapshot`)
    # the axes no hole of its group writes: they stay where the machine is and are never
    # added to the block (3-axis and 3+2 drilling, MCALL position lists)
    implicit: tuple[str, ...] = ()
    never: tuple[str, ...] = ()  # rotary axes the program never wrote (taken as 0)
    stale: tuple[str, ...] = ()  # of `implicit`, those a block before the group moved/re-mapped
    frame: Frame = IDENTITY  # the frames the hole is programmed in (`holeseq.nc.frames`)
    swivel_rotary: bool = False  # its rotary axes are where a CYCLE800 swivel turned them
    modal_cycle: bool = False  # in an MCALL region: the modal cycle fires it
    # what its coordinates mean and how its move runs: "TRAORI" (workpiece coordinates) or
    # "none" (machine axes), and the orientation mode (ORIWKS when never written)
    transformation: str = "TRAORI"
    orientation_mode: str = "ORIWKS"

    def key(self) -> tuple:
        """What identifies the hole's pose, independent of its text."""
        return tuple((k, self.values[k]) for k in sorted(self.values))


@dataclass
class Separator:
    """Blocks between holes that are not holes (a retract or detour, a change of the modal
    state, a word not understood): they stay in place and split the holes into groups
    (stretches); ``reason`` says why, for `inspect`."""

    blocks: list[int]
    reason: str = ""


@dataclass
class Program:
    """A parsed NC program.

    Attributes
    ----------
    path : str
    blocks : list of Block
        Every line of the file.
    holes : list of Hole
        In program order.
    layout : list
        The hole region in order: ``("group", g)`` and ``("separator", Separator)`` items.
    header_end : int
        Blocks ``[0, header_end)`` are the header.
    footer_start : int
        Blocks ``[footer_start, len(blocks))`` are the footer.
    transformation : str
        The first hole's: ``"TRAORI"`` (coordinates are workpiece coordinates) or ``"none"``
        (machine axes); each hole has its own (`Hole.transformation`, `sections`).
    orientation_mode : str
        The first hole's: ``ORIWKS`` / ``ORIMKS`` / ``ORIAXES`` / ``ORIVECT`` (``ORIWKS``
        when not written, Sinumerik's usual default).
    orientation_mode_written : bool
    numbered : bool
        Whether blocks carry N numbers (the writer renumbers them).
    warnings : list of str
    """

    path: str
    blocks: list[Block]
    holes: list[Hole]
    layout: list
    header_end: int
    footer_start: int
    transformation: str
    orientation_mode: str
    orientation_mode_written: bool
    numbered: bool
    number_start: int = 10
    number_step: int = 10
    newline: str = "\n"
    trailing_newline: bool = True
    encoding: str = "utf-8"
    warnings: list[str] = field(default_factory=list)
    dialect: str = "sinumerik"
    # (orientation kind, axis values, line, transformation, frame)
    approach_state: tuple | None = None
    firing_words: tuple[str, ...] = ()  # what was read as firing (the dialect's or [nc] firing)
    bom: bool = False  # the file began with a UTF-8 byte-order mark (written back)
    # groups whose last hole stays last: a later group keeps an axis where it left it
    pinned_last: frozenset = frozenset()
    rotary_axes: tuple[str, str] = ANGLE_AXES  # the machine's rotary addresses it was read with

    # -- structure ----------------------------------------------------------------------
    @property
    def n_holes(self) -> int:
        return len(self.holes)

    @property
    def groups(self) -> list[np.ndarray]:
        """Hole indices of each group, in program order."""
        out: dict[int, list[int]] = {}
        for h in self.holes:
            out.setdefault(h.group, []).append(h.index)
        return [np.array(out[g], dtype=np.int64) for g in sorted(out)]

    @property
    def sections(self) -> list[tuple[str, str]]:
        """``(transformation, orientation mode)`` of each group: how its holes' coordinates
        are meant and how the moves into them run (a program may hold several TRAORI and
        TRAFOOF sections; a group never spans two, the switch is a state change)."""
        first = {}
        for h in self.holes:
            first.setdefault(h.group, (h.transformation, h.orientation_mode))
        return [first[g] for g in sorted(first)]

    @property
    def lines(self) -> list[int]:
        """1-based line of each hole's positioning block."""
        return [self.blocks[h.motion].line for h in self.holes]

    @property
    def firing_time_s(self) -> float:
        """Sum of the known dwell times (``G4 F..``) in the holes' firing blocks [s]; see
        `firing_unknown` for the holes whose dwell the program does not say."""
        return float(sum(self.blocks[i].dwell_s for h in self.holes for i in h.body))

    @property
    def firing_unknown(self) -> int:
        """Holes that fire for a time the program does not say (a drilling cycle or firing
        subprogram, called or MCALLed; ``G4 F=R9`` with R9 not set, ``G4 S`` without a speed,
        ``G4 P``): their firing time is not counted, and the cycle time is unknown."""
        return sum(
            h.modal_cycle or any(not self.blocks[i].dwell_known for i in h.body) for h in self.holes
        )

    @property
    def other_dwell_s(self) -> float:
        """Dwell outside the holes (header, separators, footer) [s]."""
        return float(sum(b.dwell_s for b in self.blocks)) - self.firing_time_s

    @property
    def dwell_blocks(self) -> int:
        """The program's G4 blocks, anywhere (what a control may spend time around)."""
        return sum(
            any(t.kind == "address" and t.name == "G" and t.value == 4 for t in b.tokens)
            for b in self.blocks
        )

    @property
    def header(self) -> list[Block]:
        return self.blocks[: self.header_end]

    @property
    def footer(self) -> list[Block]:
        return self.blocks[self.footer_start :]

    @property
    def name(self) -> str:
        return Path(self.path).name


class Job(Protocol):
    """What every later stage reads of a job, whatever its dialect (`Program`, and the CSV
    `holeseq.nc.HoleList`): no stage probes a job for attributes."""

    path: str
    dialect: str
    encoding: str
    transformation: str  # the first group's (see `sections`)
    orientation_mode: str
    warnings: list[str]
    firing_words: tuple[str, ...]
    layout: list  # ("group", g) and ("separator", Separator) items; [] for a hole list
    pinned_last: frozenset  # groups whose last hole stays last

    @property
    def n_holes(self) -> int: ...
    @property
    def groups(self) -> list[np.ndarray]: ...
    @property
    def sections(self) -> list[tuple[str, str]]: ...
    @property
    def lines(self) -> list[int]: ...
    @property
    def firing_time_s(self) -> float: ...
    @property
    def firing_unknown(self) -> int: ...
    @property
    def other_dwell_s(self) -> float: ...
    @property
    def dwell_blocks(self) -> int: ...


def angle_text(value: float) -> str:
    """A rotary position [deg] as a rewrite writes it: up to ten decimals, no trailing zeros
    (the direction it gives is exact to 1e-12 rad)."""
    text = f"{value:.10f}".rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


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
        if g in prog.pinned_last and chunk[-1] != int(members[-1]):
            line = prog.blocks[prog.holes[int(members[-1])].motion].line
            raise NCError(
                f"order moves the hole at line {line} from the end of group {g + 1}: the next "
                "group keeps an axis where it leaves it",
                path=prog.path,
            )
        pos += len(members)
