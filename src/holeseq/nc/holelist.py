"""CSV hole lists: ``id,x,y,z,b,c[,group]`` with a header row, [mm] and [deg], workpiece
coordinates: the tool tip and the rotary axis positions, the columns named by the machine's
rotary addresses (``a,c`` on an A/C machine). Groups (integers) keep their order; holes are
re-ordered only within a group."""

from __future__ import annotations

import csv
import io
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from holeseq.errors import NCError
from holeseq.files import read_input
from holeseq.nc.program import angle_text, check_order

__all__ = ["HoleList", "format_csv", "parse_csv", "read_csv"]

COLUMNS = ("id", "x", "y", "z", "b", "c")


@dataclass
class HoleList:
    """Holes read from a CSV file.

    Attributes
    ----------
    ids : list of str
    coords : ndarray, shape (N, 5)
        ``[x, y, z, b, c]`` workpiece coordinates [mm, deg].
    group_of : ndarray, shape (N,)
        Group number of each hole (0 when the file has no ``group`` column).
    texts : list of list of str
        Each hole's fields as written, so that a rewrite loses no digit.
    """

    path: str
    ids: list[str]
    coords: np.ndarray
    group_of: np.ndarray
    texts: list[list[str]]
    header: list[str]
    lines: list[int]
    has_group: bool
    warnings: list[str] = field(default_factory=list)
    dialect: str = "csv"
    transformation: str = "TRAORI"
    orientation_mode: str = "ORIWKS"
    # the rest of the `Job` protocol, as a hole list has it
    encoding: str = "utf-8"
    firing_words: tuple[str, ...] = ()
    layout: list = field(default_factory=list)
    pinned_last: frozenset = frozenset()
    rotary_axes: tuple[str, str] = ("B", "C")  # the machine's rotary addresses (columns)
    firing_unknown: int = 0
    other_dwell_s: float = 0.0
    dwell_blocks: int = 0

    @property
    def n_holes(self) -> int:
        return len(self.ids)

    @property
    def groups(self) -> list[np.ndarray]:
        return [np.flatnonzero(self.group_of == g) for g in _ordered_unique(self.group_of)]

    @property
    def sections(self) -> list[tuple[str, str]]:
        """``(transformation, orientation mode)`` of each group: workpiece poses, all alike."""
        return [(self.transformation, self.orientation_mode)] * len(self.groups)

    @property
    def firing_time_s(self) -> float:
        return 0.0

    @property
    def rotary_columns(self) -> tuple[int, int]:
        """The columns of the rotary axes' positions (by the header's names)."""
        names = [h.strip().lower() for h in self.header]
        return tuple(names.index(a.lower()) for a in self.rotary_axes)

    def key(self, i: int) -> tuple:
        return (self.ids[i], *self.coords[i].tolist(), int(self.group_of[i]))


def _ordered_unique(a: np.ndarray) -> list[int]:
    seen: list[int] = []
    for g in a.tolist():
        if g not in seen:
            seen.append(g)
    return seen


def parse_csv(text: str, path: str | Path = "<string>", firing=None, rotary=("B", "C")) -> HoleList:
    """Parse a CSV hole list; `NCError` with file, line and column for bad values. (A hole
    list has no firing blocks: ``firing`` is taken for the dialects' one signature;
    ``rotary``: the machine's rotary addresses, the last two columns' names.)"""
    path = str(path)
    columns = ("id", "x", "y", "z", *(a.lower() for a in rotary))
    rows = list(csv.reader(io.StringIO(text)))
    # Skip blank lines but keep line numbers.
    numbered = [(i + 1, r) for i, r in enumerate(rows) if any(c.strip() for c in r)]
    if not numbered:
        raise NCError("empty hole list (no header row)", path=path)
    hline, header = numbered[0]
    names = [h.strip().lower() for h in header]
    missing = [c for c in columns if c not in names]
    if missing:
        raise NCError(
            f"header must name the columns {','.join(columns)}[,group]; "
            f"missing {', '.join(missing)}",
            path=path,
            line=hline,
        )
    col = {c: names.index(c) for c in columns}
    has_group = "group" in names
    if has_group:
        col["group"] = names.index("group")
    ids, coords, groups, texts, lines = [], [], [], [], []
    seen: dict[str, int] = {}
    for lineno, r in numbered[1:]:
        if len(r) != len(names):
            raise NCError(f"{len(r)} fields, the header has {len(names)}", path=path, line=lineno)
        hid = r[col["id"]].strip()
        if not hid:
            raise NCError("empty id", path=path, line=lineno, field="id")
        if hid in seen:
            raise NCError(
                f"id {hid!r} repeats line {seen[hid]}", path=path, line=lineno, field="id"
            )
        seen[hid] = lineno
        vals = []
        for c in columns[1:]:
            s = r[col[c]].strip()
            try:
                v = float(s)
            except ValueError:
                raise NCError(
                    f"{c} = {s!r} is not a number", path=path, line=lineno, field=c
                ) from None
            if not math.isfinite(v):
                raise NCError(f"{c} = {s!r} is not finite", path=path, line=lineno, field=c)
            vals.append(v)
        g = 0
        if has_group:
            s = r[col["group"]].strip()
            try:
                g = int(s)
            except ValueError:
                raise NCError(
                    f"group = {s!r} is not an integer", path=path, line=lineno, field="group"
                ) from None
        ids.append(hid)
        coords.append(vals)
        groups.append(g)
        texts.append(r)
        lines.append(lineno)
    if not ids:
        raise NCError("no holes (only a header row)", path=path)
    group_of = np.array(groups, dtype=np.int64)
    # A group must be one contiguous run: it is re-ordered as a block.
    order = _ordered_unique(group_of)
    runs = [group_of[0]] + [b for a, b in itertools.pairwise(group_of) if a != b]
    if len(runs) != len(order):
        g = next(x for x in order if runs.count(x) > 1)
        line = lines[int(np.flatnonzero(group_of == g)[-1])]
        raise NCError(f"group {g} is not contiguous", path=path, line=line, field="group")
    return HoleList(
        path=path,
        ids=ids,
        coords=np.array(coords, dtype=float),
        group_of=group_of,
        texts=texts,
        header=header,
        lines=lines,
        has_group=has_group,
        rotary_axes=tuple(rotary),
    )


def read_csv(path: str | Path, firing=None, rotary=("B", "C")) -> HoleList:
    """Read a CSV hole list (``firing``, ``rotary``: see `parse_csv`)."""
    p = Path(path)
    try:
        text = read_input(p, error=NCError).decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise NCError(f"cannot read ({exc})", path=p) from None
    return parse_csv(text, p, firing, rotary)


def format_csv(holes: HoleList, order, rotary: dict | None = None) -> str:
    """The hole list in ``order``, every field as it was written; ``rotary`` maps holes to
    other rotary positions (r1, r2) [deg] of their directions, written in their columns (ten
    decimals, as `sinumerik.rotary_word`; the caller chose them and proves the geometry:
    `holeseq.nc.verify` with a pose key)."""
    order = [int(i) for i in order]
    check_order(holes, order)
    rotary = rotary or {}
    cols = holes.rotary_columns
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(holes.header)
    for i in order:
        row = list(holes.texts[i])
        for c, v in zip(cols, rotary.get(i, ()), strict=False):
            row[c] = angle_text(v)
        w.writerow(row)
    return buf.getvalue()
