"""A job written back: its text with the holes in a new order, proven the same job."""

from __future__ import annotations

from pathlib import Path

from holeseq.files import atomic_write, check_distinct
from holeseq.nc.dialects import format, parse
from holeseq.nc.holelist import HoleList
from holeseq.nc.program import Program
from holeseq.nc.verify import VerifyReport, verify

__all__ = ["render", "write"]


def render(
    job: Program | HoleList, order, rotary: dict | None = None, pose_key=None
) -> tuple[str, VerifyReport]:
    """The text of ``job`` with its holes in ``order`` (those of ``rotary`` at other rotary
    positions, proven by ``pose_key``: `verify`), and the `VerifyReport` of `verify` having
    proved it the same job (parsed back from the text itself)."""
    if rotary and pose_key is None:
        raise ValueError("holes at other rotary positions need a pose_key to be proven")
    text = format(job, order, rotary)
    again = parse(text, job.path, job.dialect, job.firing_words or None, job.rotary_axes)
    return text, verify(job, again, pose_key=pose_key)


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
    atomic_write(path, text, job.encoding, force=force)
    return report
