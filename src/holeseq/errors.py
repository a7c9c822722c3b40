"""Errors a user can cause, each rendered as one line naming the file, the line or field and
the value (the CLI prints ``str(err)`` and exits with status 2)."""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = [
    "INTERRUPTS",
    "HoleseqError",
    "InputError",
    "MachineFileError",
    "NCError",
    "ReachError",
    "VerificationError",
    "interrupt_pending",
    "is_interrupt",
    "quiet_unraisable",
    "request_interrupt",
]


MAX_MESSAGE = 400  # characters of an error message, quoted input included


class HoleseqError(Exception):
    """Base class of every error holeseq raises on bad input (CLI exit code 2).

    Parameters
    ----------
    message : str
        What is wrong, naming the quantity and its value.
    path : str or Path, optional
        The file the problem is in.
    line : int, optional
        1-based line number in ``path``.
    field : str, optional
        Key path (machine files) or column name (CSV) when there is no line.
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | Path | None = None,
        line: int | None = None,
        field: str | None = None,
    ) -> None:
        # one line, of a readable length, whatever the input quoted in it (a 1 MB line)
        message = str(message).replace("\n", " ")
        self.message = (
            message if len(message) <= MAX_MESSAGE else message[: MAX_MESSAGE - 3] + "..."
        )
        self.path = None if path is None else str(path)
        self.line = line
        self.field = field
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = self.path or ""
        if self.line is not None:
            where = f"{where}:{self.line}" if where else f"line {self.line}"
        if self.field is not None:
            where = f"{where}: {self.field}" if where else self.field
        return f"{where}: {self.message}" if where else self.message


class InputError(HoleseqError):
    """Bad argument or file that is neither a machine file nor an NC program."""


class MachineFileError(HoleseqError):
    """A machine file that cannot be read or is not valid."""


class NCError(HoleseqError):
    """An NC program or hole list holeseq refuses to read or write."""


class ReachError(HoleseqError):
    """A hole outside an axis' travel."""


class VerificationError(HoleseqError):
    """A rewritten program that is not provably the same job as the original."""


def is_interrupt(exc: BaseException) -> bool:
    """Ctrl-C or SIGTERM: a `KeyboardInterrupt`, or the `SystemError` CPython raises when the
    interrupt arrived inside compiled (numba) code ("returned a result with an exception
    set", caused by the KeyboardInterrupt)."""
    seen = 0
    while exc is not None and seen < 10:
        if isinstance(exc, KeyboardInterrupt):
            return True
        if not isinstance(exc, SystemError):
            return False
        exc = exc.__cause__ or exc.__context__
        seen += 1
    return False


# what the places that handle an interrupt catch (then check with `is_interrupt`)
INTERRUPTS = (KeyboardInterrupt, SystemError)


# Ctrl-C and SIGTERM raise KeyboardInterrupt wherever Python code runs, and also leave a flag:
# an interrupt raised inside a callback from compiled code (numba's compiler, ctypes) is
# swallowed there, and the flag is how the pipeline still learns of it at its next stage.
_PENDING = [False]


def request_interrupt(signum=None, frame=None) -> None:
    """The signal handler of the command line (SIGINT, SIGTERM): flag, then interrupt."""
    _PENDING[0] = True
    raise KeyboardInterrupt


def quiet_unraisable(u) -> None:
    """`sys.unraisablehook` of the command line: an interrupt that landed in a callback from
    compiled code is kept by the flag, not printed as "Exception ignored" with a traceback."""
    if isinstance(u.exc_value, KeyboardInterrupt):
        _PENDING[0] = True
        return
    sys.__unraisablehook__(u)


def interrupt_pending() -> bool:
    """True once an interrupt has been requested in this process."""
    return _PENDING[0]


def check_choice(value, known, what: str, error: type[Exception] = ValueError):
    """``value`` if it is one of ``known`` (a registry's keys), else ``error`` "unknown
    <what> <value> (known: a, b, ...)": one message for every registry."""
    if value not in known:
        raise error(f"unknown {what} {value!r} (known: {', '.join(known)})")
    return value
