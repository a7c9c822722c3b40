"""The ``holeseq`` command's entry point, a module outside the package so that it runs before
``import holeseq``: Ctrl-C and SIGTERM are handled from the first moment (even while numpy,
numba and the package are still being imported), then `holeseq.cli.main`."""

from __future__ import annotations

import signal
import sys

_requested = [False]


def _interrupt(signum, frame) -> None:
    _requested[0] = True  # kept: a KeyboardInterrupt raised inside a ctypes callback is lost
    raise KeyboardInterrupt


def _unraisable(u) -> None:
    """An interrupt raised inside a callback from compiled code cannot propagate; Python would
    print its traceback as "Exception ignored": the flag above keeps it instead."""
    if isinstance(u.exc_value, KeyboardInterrupt):
        return
    sys.__unraisablehook__(u)


def _exit_interrupted(message: str = "holeseq: interrupted; nothing written") -> None:
    """Exit 130 at once (a half-done import may leave a second KeyboardInterrupt pending in
    the interpreter's shutdown, which would end the process by SIGINT instead)."""
    import os

    print(message, file=sys.stderr)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(130)


def main() -> int | None:
    sys.unraisablehook = _unraisable
    for sig in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, _interrupt)
    try:
        from holeseq.cli import main as cli_main
    except KeyboardInterrupt:
        _exit_interrupted()
    if _requested[0]:
        _exit_interrupted()
    try:
        return cli_main()
    except KeyboardInterrupt:  # after the command's own handling: what it wrote stands
        _exit_interrupted("holeseq: interrupted")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
