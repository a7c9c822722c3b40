"""HiGHS instances without the banner its constructor prints on the process' stdout (which
would corrupt ``--json`` output)."""

from __future__ import annotations

import os
import sys

import highspy

__all__ = ["silent_highs"]


def silent_highs(presolve: bool = False) -> highspy.Highs:
    """A new HiGHS instance with its output off."""
    sys.stdout.flush()
    saved, null = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)
    h.setOptionValue("output_flag", False)
    if not presolve:
        h.setOptionValue("presolve", "off")
    return h
