"""NC programs in and out: a string-keyed registry of dialects, each with ``parse(text,
path)`` and a formatter, plus `verify`, which proves that a rewrite is the same job.

>>> prog = holeseq.nc.read("panel.mpf")          # doctest: +SKIP
>>> holeseq.nc.write(prog, order, "panel.opt.mpf")  # doctest: +SKIP
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError, NCError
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


def atomic_write(path: str | Path, text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename,
    so that a reader never sees a partial file and a failure leaves none behind."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding=encoding, newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write(
    job: Program | HoleList, order, path: str | Path, *, overwrite_input: bool = False
) -> VerifyReport:
    """Write ``job`` with its holes in ``order`` to ``path``, atomically, after proving with
    `verify` that the text is the same job. Never overwrites the input unless asked.

    Returns
    -------
    VerifyReport
    """
    path = Path(path)
    src = Path(job.path)
    if not overwrite_input and src.exists() and path.exists() and path.resolve() == src.resolve():
        raise InputError(f"refusing to overwrite the input program {str(src)!r}", path=path)
    text = format(job, order)
    again = parse(text, path, job.dialect, getattr(job, "firing_words", None) or None)
    report = verify(job, again)
    try:
        atomic_write(path, text, getattr(job, "encoding", "utf-8"))
    except OSError as exc:
        raise NCError(f"cannot write ({exc.strerror})", path=path) from None
    return report
