"""The ``holeseq`` command's entry point, a module outside the package so that it runs before
``import holeseq``: Ctrl-C and SIGTERM are handled from the first moment (even while numpy,
numba and the package are still being imported), then `holeseq.cli.main`."""

from __future__ import annotations

import signal
import sys


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt  # SIGTERM is handled like Ctrl-C


def main() -> int:
    signal.signal(signal.SIGTERM, _terminate)
    try:
        from holeseq.cli import main as cli_main
    except KeyboardInterrupt:
        print("holeseq: interrupted; nothing written", file=sys.stderr)
        return 130
    return cli_main()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
