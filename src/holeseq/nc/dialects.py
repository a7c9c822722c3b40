"""The dialect registry: every NC dialect with one signature, and reading, parsing and
formatting through it (a dialect is named, or guessed from the file's extension)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from holeseq.errors import InputError, check_choice
from holeseq.nc import holelist, iso, sinumerik
from holeseq.nc.holelist import HoleList
from holeseq.nc.program import ANGLE_AXES, Program

__all__ = ["DIALECTS", "Dialect", "dialect_for", "format", "parse", "read"]


@dataclass(frozen=True)
class Dialect:
    """One NC dialect: its file extensions and its three functions, each of one signature:
    ``parse(text, path, firing, rotary)``, ``read(path, firing, rotary)``, ``format(job,
    order)`` (``rotary``: the machine's rotary addresses, ``Machine.rotary_names``)."""

    name: str
    extensions: tuple[str, ...]
    parse: Callable
    read: Callable
    format: Callable


DIALECTS: dict[str, Dialect] = {
    "sinumerik": Dialect(
        "sinumerik", sinumerik.EXTENSIONS, sinumerik.parse, sinumerik.read,
        sinumerik.format_program,
    ),
    "iso": Dialect("iso", iso.EXTENSIONS, iso.parse, iso.read, iso.format_program),
    "linuxcnc": Dialect("linuxcnc", iso.LINUXCNC_EXTENSIONS, iso.parse_linuxcnc,
                        iso.read_linuxcnc, iso.format_program),
    "csv": Dialect("csv", (".csv",), holelist.parse_csv, holelist.read_csv, holelist.format_csv),
}  # fmt: skip
# extensions both ISO and Sinumerik programs use: the content decides (`iso.sniff`)
AMBIGUOUS = (".nc", ".txt", ".cnc")


def dialect_for(path: str | Path, dialect: str | None = None, text: str | None = None) -> Dialect:
    """The dialect named, else the one of the file's extension; for an extension several use
    (`AMBIGUOUS`), the text's (`iso.sniff`), read from ``path`` when not given."""
    if dialect is not None:
        check_choice(dialect, DIALECTS, "NC dialect", InputError)
        return DIALECTS[dialect]
    ext = Path(path).suffix.lower()
    if ext in AMBIGUOUS:
        if text is None:
            try:
                text = Path(path).read_bytes()[:20000].decode("utf-8", errors="replace")
            except OSError:
                text = ""
        return DIALECTS["iso" if iso.sniff(text) else "sinumerik"]
    for d in DIALECTS.values():
        if ext in d.extensions:
            return d
    return DIALECTS["sinumerik"]


def parse(
    text: str,
    path: str | Path = "<string>",
    dialect: str | None = None,
    firing=None,
    rotary: tuple[str, str] = ANGLE_AXES,
):
    """Parse program text in the dialect named (or guessed from ``path``'s extension);
    ``firing``: the words that fire the laser (Sinumerik; default `DEFAULT_FIRING`);
    ``rotary``: the machine's rotary addresses (default B, C)."""
    return dialect_for(path, dialect, text).parse(text, path, firing, rotary)


def read(
    path: str | Path,
    dialect: str | None = None,
    firing=None,
    rotary: tuple[str, str] = ANGLE_AXES,
) -> Program | HoleList:
    """Read an NC program (Sinumerik: ``.mpf .spf .nc ...``) or a CSV hole list (``.csv``);
    ``firing``: the words that fire the laser (default `DEFAULT_FIRING`; a machine file's
    ``[nc] firing`` or the CLI's ``--firing`` replace it); ``rotary``: the machine's rotary
    addresses (`Machine.rotary_names`; default B, C)."""
    return dialect_for(path, dialect).read(path, firing, rotary)


def format(job: Program | HoleList, order, rotary: dict | None = None) -> str:
    """The text of ``job`` with its holes in ``order`` (and the holes of ``rotary`` at those
    rotary positions: `sinumerik.format_program`, `holelist.format_csv`)."""
    if rotary:
        return DIALECTS[job.dialect].format(job, order, rotary)
    return DIALECTS[job.dialect].format(job, order)
