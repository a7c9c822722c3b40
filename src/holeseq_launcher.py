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


def _nothing_written() -> int:
    print("holeseq: interrupted; nothing written", file=sys.stderr)
    return 130


def main() -> int:
    sys.unraisablehook = _unraisable
    for sig in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, _interrupt)
    try:
        from holeseq.cli import main as cli_main
    except KeyboardInterrupt:
        return _nothing_written()
    if _requested[0]:
        return _nothing_written()
    try:
        return cli_main()
    except KeyboardInterrupt:  # between the import and the command's own handler
        return _nothing_written()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
