"""Proof that a re-ordered program is the same job as the original."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from holeseq.errors import VerificationError
from holeseq.nc.dialects import read
from holeseq.nc.holelist import HoleList
from holeseq.nc.program import AXIS_WORDS, Program

__all__ = ["VerifyReport", "verify"]


@dataclass(frozen=True)
class VerifyReport:
    """What `verify` proved: it returns one only when every check held (a difference raises
    `VerificationError`), so the report says what was compared, not whether.

    Attributes
    ----------
    holes, groups : int
        Holes and groups found the same (each group the same multiset of holes).
    blocks : int
        Blocks (lines) of the rewritten program.
    checks : tuple of str
        The properties compared, in words.
    """

    holes: int
    groups: int
    blocks: int
    checks: tuple[str, ...] = ()


def _motion_words(prog: Program, h) -> tuple:
    toks = prog.blocks[h.motion].tokens
    return tuple(
        t.text.upper()
        for t in toks
        if not (t.kind in ("address", "assign") and t.name in AXIS_WORDS)
        and not (t.kind == "address" and t.name in ("N", "G") and (t.name == "N" or t.value == 0))
    )


def _signature(prog: Program, h, pose_key=None) -> tuple:
    body = tuple(prog.blocks[j].body for j in h.body)
    key = h.key() if pose_key is None else pose_key(prog, h)
    # the axes it leaves where a block before its group put them: written out, they would
    # move there
    # with a pose key the direction is the key's: a tool vector and the rotary axis
    # positions giving it are one orientation
    kind = h.orientation if pose_key is None else None
    return (kind, key, _motion_words(prog, h), body, h.state, h.stale)


def verify(original, reordered, firing=None, rotary=("B", "C"), pose_key=None) -> VerifyReport:
    """Check that ``reordered`` is ``original`` with holes re-ordered within their groups.

    Parameters
    ----------
    original, reordered : Program or HoleList (or paths to read)
    firing : iterable of str, optional
        The firing words to read paths with (default: the original's, or `DEFAULT_FIRING`).
    rotary : (str, str)
        The machine's rotary addresses to read paths with (default: the original's).
    pose_key : callable ``(program, hole) -> tuple``, optional
        What identifies a hole's pose instead of its every axis value: the geometric key of
        a rewrite that moved holes to other rotary solutions (`holeseq.pipeline`: the tool
        tip and the beam direction in workpiece coordinates); for a hole list ``(holes,
        index)``.

    Checks: the same header, separators and footer (block for block, N numbers aside); the
    same groups in the same order; in every group the same multiset of holes, a hole being its
    resolved pose (every axis, modal values included), its positioning block's other words,
    its firing blocks verbatim and the control's modal state it fires in (`ModalState`:
    units, frames, transformation, tool, offset, M functions, path and acceleration modes,
    feed, R parameters, every word not understood); every group under the same
    transformation and orientation mode.

    Raises
    ------
    VerificationError
        Naming the first difference found.
    """
    if isinstance(original, (Program, HoleList)):
        a = original
    else:
        a = read(original, firing=firing, rotary=rotary)
    if firing is None and isinstance(a, Program):
        firing = a.firing_words or None
    b = (
        read(reordered, dialect=a.dialect, firing=firing, rotary=a.rotary_axes)
        if not isinstance(reordered, (Program, HoleList))
        else reordered
    )
    where = b.path

    def fail(msg: str) -> VerificationError:
        return VerificationError(f"not the same job: {msg}", path=where)

    if type(a) is not type(b):
        raise fail("different file kinds")
    if a.dialect != b.dialect:  # the same words mean other things in another dialect
        raise fail(f"read as {b.dialect}, the original as {a.dialect}")
    if a.n_holes != b.n_holes:
        raise fail(f"{b.n_holes} holes, the original has {a.n_holes}")
    if len(a.groups) != len(b.groups):
        raise fail(f"{len(b.groups)} groups, the original has {len(a.groups)}")
    if isinstance(a, HoleList):
        for g, (ga, gb) in enumerate(zip(a.groups, b.groups, strict=False)):
            # a pose key takes a hole list's holes by index
            ka = Counter(a.key(i) if pose_key is None else pose_key(a, i) for i in ga)
            kb = Counter(b.key(i) if pose_key is None else pose_key(b, i) for i in gb)
            if ka != kb:
                raise fail(f"group {g + 1} holds other holes")
        poses = "hole poses" if pose_key is None else "hole tool tips and beam directions"
        return VerifyReport(a.n_holes, len(a.groups), a.n_holes, ("groups", poses))

    if a.sections != b.sections:
        raise fail("transformation or orientation mode of a group differs")

    def texts(blocks):
        return [x.body for x in blocks]

    if texts(a.header) != texts(b.header):
        raise fail("header differs")
    if texts(a.footer) != texts(b.footer):
        raise fail("footer differs")
    if [k for k, _ in a.layout] != [k for k, _ in b.layout]:
        raise fail("groups and separators are not in the same places")
    for (ka, ia), (_, ib) in zip(a.layout, b.layout, strict=False):
        if ka == "separator":
            if [a.blocks[j].body for j in ia.blocks] != [b.blocks[j].body for j in ib.blocks]:
                raise fail(f"separator at line {b.blocks[ib.blocks[0]].line} differs")
    for g, (ga, gb) in enumerate(zip(a.groups, b.groups, strict=False)):
        sa = Counter(_signature(a, a.holes[i], pose_key) for i in ga)
        sb = Counter(_signature(b, b.holes[i], pose_key) for i in gb)
        if sa != sb:
            extra = sb - sa
            if extra:
                sig = next(iter(extra))
                i = next(i for i in gb if _signature(b, b.holes[i], pose_key) == sig)
                line = b.blocks[b.holes[i].motion].line
                raise fail(f"group {g + 1}: the hole at line {line} is not in the original")
            raise fail(f"group {g + 1} holds other holes")
    poses = "hole poses" if pose_key is None else "hole tool tips and beam directions"
    checks = ("transformation and orientation mode", "header", "footer", "separators",
              "groups", poses, "positioning words", "firing blocks",
              "modal state of every hole")  # fmt: skip
    return VerifyReport(a.n_holes, len(a.groups), len(b.blocks), checks)
