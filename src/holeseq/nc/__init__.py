"""NC programs in and out: a string-keyed registry of dialects, each with ``parse(text,
path)`` and a formatter, plus `verify`, which proves that a rewrite is the same job.

>>> prog = holeseq.nc.read("panel.mpf")          # doctest: +SKIP
>>> holeseq.nc.write(prog, order, "panel.opt.mpf")  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..files import atomic_write, check_distinct
from . import holelist, sinumerik
from .holelist import HoleList, read_csv
from .program import Block, Hole, Program, Separator
from .sinumerik import DEFAULT_FIRING
from .verify import VerifyReport, verify

__all__ = [
    "DEFAULT_FIRING",
    "DIALECTS",
    "Block",
    "Hole",
    "HoleList",
    "Program",
    "Separator",
    "VerifyReport",
    "atomic_write",
    "parse",
    "read",
    "read_csv",
    "render",
    "verify",
    "write",
]


@dataclass(frozen=True)
class Dialect:
    name: str
    extensions: tuple[str, ...]
    parse: Callable
    format: Callable


DIALECTS: dict[str, Dialect] = {
    "sinumerik": Dialect(
        "sinumerik", sinumerik.EXTENSIONS, sinumerik.parse, sinumerik.format_program
    ),
    "csv": Dialect("csv", (".csv",), holelist.parse_csv, holelist.format_csv),
}


def dialect_for(path: str | Path, dialect: str | None = None) -> Dialect:
    if dialect is not None:
        if dialect not in DIALECTS:
            raise InputError(f"unknown NC dialect {dialect!r} (known: {', '.join(DIALECTS)})")
        return DIALECTS[dialect]
    ext = Path(path).suffix.lower()
    for d in DIALECTS.values():
        if ext in d.extensions:
            return d
    return DIALECTS["sinumerik"]


def parse(text: str, path: str | Path = "<string>", dialect: str | None = None, firing=None):
    """Parse program text in the dialect named (or guessed from ``path``'s extension);
    ``firing``: the words that fire the laser (Sinumerik; default `DEFAULT_FIRING`)."""
    d = dialect_for(path, dialect)
    return d.parse(text, path) if d.name == "csv" else d.parse(text, path, firing)


def read(path: str | Path, dialect: str | None = None, firing=None) -> Program | HoleList:
    """Read an NC program (Sinumerik: ``.mpf .spf .nc ...``) or a CSV hole list (``.csv``);
    ``firing``: the words that fire the laser (default `DEFAULT_FIRING`; a machine file's
    ``[nc] firing`` or the CLI's ``--firing`` replace it)."""
    d = dialect_for(path, dialect)
    return read_csv(path) if d.name == "csv" else sinumerik.read(path, firing)


def format(job: Program | HoleList, order) -> str:
    """The text of ``job`` with its holes in ``order``."""
    return DIALECTS[job.dialect].format(job, order)


def render(job: Program | HoleList, order) -> tuple[str, VerifyReport]:
    """The text of ``job`` with its holes in ``order``, and the `VerifyReport` of `verify`
    having proved it the same job (parsed back from the text itself)."""
    text = format(job, order)
    again = parse(text, job.path, job.dialect, getattr(job, "firing_words", None) or None)
    return text, verify(job, again)


def write(
    job: Program | HoleList, order, path: str | Path, *, overwrite_input: bool = False,
    force: bool = False,
) -> VerifyReport:  # fmt: skip
    """Write ``job`` with its holes in ``order`` to ``path``, atomically (`atomic_write`),
    after proving with `verify` that the text is the same job. Never overwrites the input
    unless asked, nor a read-only file unless ``force``.

    Returns
    -------
    VerifyReport
    """
    if not overwrite_input:
        check_distinct({"input program": job.path}, {"output": path})
    text, report = render(job, order)
    atomic_write(path, text, getattr(job, "encoding", "utf-8"), force=force)
    return report
